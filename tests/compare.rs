//! `plumb compare` on result files made by the simulator with known differences.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

fn plumb() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_plumb"));
    c.env("PLUMB_HOME", concat!(env!("CARGO_TARGET_TMPDIR"), "/plumb-home"));
    c
}

/// Simulate with `params` and `seed`, calibrate, and return the result file.
fn session(dir: &Path, name: &str, seed: u64, params: &str, extra: &[&str]) -> PathBuf {
    let rec = dir.join(format!("{name}.csv"));
    let res = dir.join(format!("{name}.json"));
    let sim = plumb()
        .args(["simulate", "--seed", &seed.to_string(), "--params", params, "--out"])
        .arg(&rec)
        .args(extra)
        .output()
        .unwrap();
    assert!(sim.status.success(), "{}", String::from_utf8_lossy(&sim.stderr));
    let cal = plumb().arg("calibrate").arg(&rec).args(["--device", "sim-1", "--out"]).arg(&res).output().unwrap();
    assert!(cal.status.success(), "{}", String::from_utf8_lossy(&cal.stderr));
    res
}

const HAND: &str = "1.01,0.99,1.02,0.002,-0.003,0.001,0.10,-0.2,0.05";
// The same device, but bx differs by 0.02 m/s² (≈ 2 mg), far beyond the run-to-run spread.
const ROBOT: &str = "1.01,0.99,1.02,0.002,-0.003,0.001,0.12,-0.2,0.05";

#[test]
fn compare_finds_the_bias_that_differs_and_only_that() {
    let dir = tempfile::tempdir().unwrap();
    let hand: Vec<PathBuf> = (1..=3).map(|s| session(dir.path(), &format!("h{s}"), s, HAND, &[])).collect();
    let robot: Vec<PathBuf> = (11..=13).map(|s| session(dir.path(), &format!("r{s}"), s, ROBOT, &[])).collect();
    let out = plumb()
        .args(["compare", "--group", "hand"])
        .args(&hand)
        .args(["--group", "robot"])
        .args(&robot)
        .arg("--json")
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["groups"]["hand"]["n"], 3);
    let bx = v["groups"]["robot"]["params"]["bx"]["mean"].as_f64().unwrap();
    assert!((bx - 0.12).abs() < 0.002, "robot bx mean {bx}");
    let rep = v["groups"]["hand"]["params"]["bx"]["repeatability"].as_f64().unwrap();
    let sd = v["groups"]["hand"]["params"]["bx"]["sd"].as_f64().unwrap();
    assert!((rep / sd - 4.302_652_7).abs() < 1e-4, "repeatability = t(0.975, 2)·s");
    let test = &v["tests"][0];
    assert_eq!((test["a"].as_str(), test["b"].as_str()), (Some("hand"), Some("robot")));
    let p = |name: &str| test["params"][name]["t_p"].as_f64().unwrap();
    assert!(p("bx") < 0.01, "bx differs: p = {}", p("bx"));
    for name in ["sx", "sy", "sz", "by", "bz"] {
        assert!(p(name) > 0.001, "{name} should not differ: p = {}", p(name));
    }
    for name in ["sx", "sy", "sz", "a_yz", "a_zy", "a_zx", "bx", "by", "bz"] {
        let f_p = test["params"][name]["f_p"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&f_p));
    }
    // The readable tables name the units and mark the significant test.
    let out = plumb()
        .args(["compare", "--group", "hand"])
        .args(&hand)
        .args(["--group", "robot"])
        .args(&robot)
        .arg("--welch")
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("Table 1") && text.contains("Table 2") && text.contains("Welch"), "{text}");
    let bx_row = text.lines().filter(|l| l.starts_with("bx ")).nth(1).unwrap();
    assert!(bx_row.contains('*'), "{bx_row}");
    // Each group's files are listed with their device, and the numbers read as numbers.
    assert!(text.contains("Group hand:") && text.contains("device 'sim-1'"), "{text}");
    assert!(text.lines().any(|l| l.starts_with("bx ") && l.contains(" mg ")), "{text}");
    assert!(!text.contains("e0 "), "{text}");
    // Every session has a gyroscope: its twelve parameters are compared too.
    assert!(
        v["groups"]["hand"]["params"]["gyro sx"]["mean"].as_f64().is_some_and(|m| (m - 1.0).abs() < 0.05),
        "{}",
        v["groups"]["hand"]
    );
    assert!(text.lines().any(|l| l.starts_with("gyro a_xy ")), "{text}");
}

#[test]
fn refuses_mixed_units_and_tiny_groups() {
    let dir = tempfile::tempdir().unwrap();
    let a: Vec<PathBuf> = (1..=2).map(|s| session(dir.path(), &format!("a{s}"), s, HAND, &[])).collect();
    let raw = session(dir.path(), "raw", 5, HAND, &["--units", "raw"]);
    let out = plumb()
        .args(["compare", "--group", "a"])
        .args(&a)
        .args(["--group", "b"])
        .arg(&raw)
        .arg(&a[0])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("cannot be compared") && err.contains("--force"), "{err}");
    let out = plumb().args(["compare", "--group", "a"]).arg(&a[0]).args(["--group", "b"]).args(&a).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("group 'a': a group needs at least 2 sessions"));
}
