//! Conformity to a device model's specification: `plumb calibrate --spec`, its verdicts with
//! U, the decision rules, the exit codes and a specification that is wrong.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

fn plumb() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_plumb"));
    c.env("PLUMB_HOME", concat!(env!("CARGO_TARGET_TMPDIR"), "/plumb-home"));
    c
}

fn sim(dir: &Path) -> PathBuf {
    let rec = dir.join("sim.csv");
    assert!(plumb().args(["simulate", "--seed", "7", "--out"]).arg(&rec).output().unwrap().status.success());
    rec
}

fn spec(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// Seed 7's accelerometer: a_zy = −7.687 mrad with U = 0.124 mrad, a_yz = 5.317 mrad, bz = −29.6 mg.
#[test]
fn verdicts_follow_the_decision_rule_and_a_failure_exits_4() {
    let dir = tempfile::tempdir().unwrap();
    let rec = sim(dir.path());
    let run = |spec: &Path, out: &Path| {
        plumb().arg("calibrate").arg(&rec).arg("--spec").arg(spec).arg("--out").arg(out).output().unwrap()
    };
    let verdict = |out: &Path, param: &str| -> String {
        let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out).unwrap()).unwrap();
        let j = v["conformity"]["judgements"].as_array().unwrap();
        j.iter().find(|j| j["triad"] == "accelerometer" && j["param"] == param).unwrap()["verdict"]
            .as_str()
            .unwrap()
            .to_string()
    };
    // 7.7 mrad: |a_zy| + U = 7.811 > 7.7 ≥ |a_zy| − U = 7.562: conditional under the guarded rule.
    let guarded =
        spec(dir.path(), "g.toml", "model = \"sim\"\n[accelerometer]\nmisalignment_mrad = 7.7\nbias_mg = 40\n");
    let out = dir.path().join("g.json");
    let res = run(&guarded, &out);
    let stderr = String::from_utf8_lossy(&res.stderr);
    assert_eq!(res.status.code(), Some(0), "{stderr}");
    assert!(stderr.contains("conditional") && stderr.contains("exit 0"), "{stderr}");
    assert_eq!(verdict(&out, "a_zy"), "conditional");
    assert_eq!(verdict(&out, "a_yz"), "pass");
    assert_eq!(verdict(&out, "bz"), "pass");
    assert_eq!(verdict(&out, "sx"), "not_judged");
    let stdout = String::from_utf8_lossy(&res.stdout);
    assert!(stdout.contains("Decision rule: guarded acceptance") && stdout.contains("conditional"), "{stdout}");
    // The same limit by simple acceptance: the value alone passes, noted as within U.
    let simple = spec(
        dir.path(),
        "s.toml",
        "model = \"sim\"\ndecision_rule = \"simple\"\n[accelerometer]\nmisalignment_mrad = 7.7\nbias_mg = 40\n",
    );
    let out = dir.path().join("s.json");
    assert_eq!(run(&simple, &out).status.code(), Some(0));
    assert_eq!(verdict(&out, "a_zy"), "pass");
    // bz = −29.6 mg against 20 mg fails by any rule: exit 4, the result still written.
    let tight = spec(dir.path(), "t.toml", "model = \"sim\"\n[accelerometer]\nbias_mg = 20\n");
    let out = dir.path().join("t.json");
    let res = run(&tight, &out);
    assert_eq!(res.status.code(), Some(4));
    let stderr = String::from_utf8_lossy(&res.stderr);
    assert!(stderr.contains("does not conform") && stderr.contains("accelerometer bz"), "{stderr}");
    assert_eq!(verdict(&out, "bz"), "fail");
    // The gyroscope is judged in °/s and ppm of its nominal scale.
    let gyro = spec(dir.path(), "gy.toml", "model = \"sim\"\n[gyroscope]\nbias_dps = 0.6\nscale_ppm = 25000\n");
    let out = dir.path().join("gy.json");
    assert_eq!(run(&gyro, &out).status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let bx = v["conformity"]["judgements"]
        .as_array()
        .unwrap()
        .iter()
        .find(|j| j["triad"] == "gyroscope" && j["param"] == "bx")
        .cloned()
        .unwrap();
    let b = v["gyroscope"]["params"]["bx"].as_f64().unwrap().to_degrees();
    assert!((bx["deviation"].as_f64().unwrap() - b).abs() < 1e-12 && bx["unit"] == "°/s", "{bx}");
}

#[test]
fn a_wrong_specification_is_refused_with_its_line_and_column() {
    let dir = tempfile::tempdir().unwrap();
    let rec = sim(dir.path());
    let err = |text: &str| {
        let p = spec(dir.path(), "bad.toml", text);
        let out = plumb().arg("calibrate").arg(&rec).arg("--spec").arg(&p).output().unwrap();
        assert_eq!(out.status.code(), Some(2));
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    let e = err("model = \"x\"\n[accelerometer]\nbias_mgg = 5\n");
    assert!(e.contains("bad.toml:3:1") && e.contains("bias_mgg"), "{e}");
    assert!(err("model = \"x\"\n[accelerometer]\nbias_mg = -5\n").contains("positive"));
    assert!(err("[accelerometer]\nbias_mg = 5\n").contains("model"));
    // A specification for another model than the device is said.
    let p = spec(dir.path(), "other.toml", "model = \"MTi-300\"\n[accelerometer]\nbias_mg = 100\n");
    let out = plumb().arg("calibrate").arg(&rec).args(["--device", "BMI088", "--spec"]).arg(&p).output().unwrap();
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("is for the model 'MTi-300', the device is 'BMI088'"));
}

/// `plumb noise --spec`: each axis's N against the `[noise]` limits with its interval as U;
/// a density over its limit fails (exit 4), the JSON carries the verdicts.
#[test]
fn noise_densities_are_judged_against_the_specification() {
    let dir = tempfile::tempdir().unwrap();
    let still = dir.path().join("still.csv");
    assert!(
        plumb()
            .args(["simulate", "--poses", "1", "--pose-seconds", "0", "--initial-still", "300", "--out"])
            .arg(&still)
            .output()
            .unwrap()
            .status
            .success()
    );
    // The simulator's 150 µg/√Hz and 0.01 (°/s)/√Hz: a wide accelerometer limit passes, a
    // gyroscope limit of half its density fails.
    let p = spec(
        dir.path(),
        "n.toml",
        "model = \"sim\"\n[noise]\naccelerometer_ug_per_sqrt_hz = 200\ngyroscope_dps_per_sqrt_hz = 0.005\n",
    );
    let out = plumb().arg("noise").arg(&still).arg("--spec").arg(&p).arg("--json").output().unwrap();
    assert_eq!(out.status.code(), Some(4), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let j = v["conformity"]["judgements"].as_array().unwrap();
    assert_eq!(j.len(), 6);
    for k in j {
        let want = if k["triad"] == "accelerometer" { "pass" } else { "fail" };
        assert_eq!(k["verdict"], want, "{k}");
    }
    let n = j[0]["deviation"].as_f64().unwrap();
    assert!((n - 150.0).abs() < 10.0 && j[0]["unit"] == "µg/√Hz", "{}", j[0]);
    // A wrong specification is refused before the analysis, with its line.
    let bad = spec(dir.path(), "bad.toml", "model = \"sim\"\n[noise]\ngyro_density = 1\n");
    let out = plumb().arg("noise").arg(&still).arg("--spec").arg(&bad).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("bad.toml:3:1"), "{}", String::from_utf8_lossy(&out.stderr));
}

/// Raw counts (the Xsens recording): scales and biases have no nominal to judge against —
/// no figure is shown for them, and the summary says how many were not judged.
#[test]
fn raw_counts_are_not_judged_and_the_summary_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/imu_tk_xsens/xsens_acc.mat");
    let p = spec(
        dir.path(),
        "mti.toml",
        "model = \"MTi\"\n[accelerometer]\nbias_mg = 20\nscale_ppm = 5000\nmisalignment_mrad = 30\n",
    );
    let out = plumb()
        .arg("calibrate")
        .arg(&data)
        .args(["--units", "raw", "--gravity", "9.81744", "--spec"])
        .arg(&p)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("3 pass, 0 conditional, 0 fail, 6 with a limit not judged: conforms"), "{text}");
    let sx = text.lines().find(|l| l.starts_with("accelerometer  sx")).unwrap();
    assert!(sx.contains("—") && sx.contains("not judged (raw counts"), "{sx}");
}
