//! The command line end to end: simulate → calibrate → apply, JSON output, exit codes.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;
use std::process::Command;

use plumb::calib::model::{PARAM_NAMES, Params};
use plumb::io::result_file::ResultFile;

fn plumb() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_plumb"));
    c.env("PLUMB_HOME", concat!(env!("CARGO_TARGET_TMPDIR"), "/plumb-home"));
    c
}

/// `plumb calibrate FILE ARGS… --json`, asserting success; the parsed result file.
fn calibrate_json(file: &std::path::Path, args: &[&str]) -> serde_json::Value {
    let out = plumb().arg("calibrate").arg(file).args(args).arg("--json").output().expect("run");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("--json prints JSON")
}

/// A default simulated recording in `dir`.
fn simulated(dir: &std::path::Path) -> PathBuf {
    let rec = dir.join("sim.csv");
    assert!(plumb().args(["simulate", "--out"]).arg(&rec).status().expect("simulate").success());
    rec
}

fn data(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data").join(rel)
}

#[test]
fn simulate_then_calibrate_recovers_the_truth_within_3_sigma() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (rec, truth, result) =
        (dir.path().join("sim.csv"), dir.path().join("truth.json"), dir.path().join("result.json"));
    let out = plumb()
        .args(["simulate", "--seed", "7", "--out"])
        .arg(&rec)
        .arg("--truth")
        .arg(&truth)
        .output()
        .expect("simulate");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let out = plumb().arg("calibrate").arg(&rec).arg("--out").arg(&result).output().expect("calibrate");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("30 static intervals"), "{stdout}");
    assert!(stdout.contains("standard gravity"), "{stdout}");
    let r = ResultFile::read(&result).expect("result file");
    let t: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&truth).expect("truth")).expect("json");
    let t: Params = serde_json::from_value(t["accelerometer"]["params"].clone()).expect("truth params");
    let (p, s, t) = (r.accelerometer.params.to_array(), r.accelerometer.sigma.to_array(), t.to_array());
    for i in 0..9 {
        assert!((p[i] - t[i]).abs() <= 3.0 * s[i], "{}: {} vs truth {} (σ {})", PARAM_NAMES[i], p[i], t[i], s[i]);
    }
    assert_eq!(r.poses.len(), 30);
    assert!(r.fit.rms_after_mg < 0.5 && r.fit.rms_before_mg > 5.0, "{:?}", r.fit);

    // apply: calibrated poses have the magnitude of gravity.
    let cal = dir.path().join("cal.csv");
    let out = plumb().arg("apply").arg(&result).arg(&rec).arg("--out").arg(&cal).output().expect("apply");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(&cal).expect("calibrated file");
    assert!(text.lines().nth(1) == Some("t,fx,fy,fz,norm,wx,wy,wz"), "{}", &text[..200]);
    let first = text.lines().nth(2).expect("a data row");
    let norm: f64 = first.split(',').nth(4).and_then(|v| v.parse().ok()).expect("norm column");
    assert!((norm - 9.80665).abs() < 0.05, "{first}");
}

#[test]
fn raw_count_simulation_reads_with_no_options() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (rec, truth) = (dir.path().join("raw.csv"), dir.path().join("truth.json"));
    let out = plumb()
        .args(["simulate", "--units", "raw", "--counts-per-g", "16384", "--out"])
        .arg(&rec)
        .arg("--truth")
        .arg(&truth)
        .output()
        .expect("simulate");
    assert!(out.status.success());
    let out = plumb().arg("calibrate").arg(&rec).arg("--json").output().expect("calibrate");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("--json prints JSON");
    assert_eq!(v["format"], "plumb.calibration/3");
    assert_eq!(v["accelerometer"]["input_units"], "raw");
    let sx = v["accelerometer"]["params"]["sx"].as_f64().expect("sx");
    assert!((sx / (16384.0 / 9.80665) - 1.0).abs() < 0.03, "sx = {sx} counts per m/s²");
    for key in ["sigma", "correlation"] {
        assert!(!v["accelerometer"][key].is_null(), "{key}");
    }
    for key in ["residual", "cost", "iterations", "termination", "rms_before", "rms_after"] {
        assert!(!v["fit"][key].is_null(), "fit.{key}");
    }
    assert!(v["detector"]["k"].as_f64().is_some());
    assert!(v["metadata"]["software"].as_str().is_some_and(|s| s.starts_with("plumb ")));
}

#[test]
fn paper_initial_guess_and_norm_residual_on_the_xsens_recording() {
    let f = data("imu_tk_xsens/xsens_acc.mat");
    let v = calibrate_json(&f, &["--units", "raw", "--gravity", "9.81744", "--residual", "norm"]);
    assert_eq!(v["fit"]["residual"], "norm");
    assert!((v["accelerometer"]["params"]["sy"].as_f64().unwrap_or(0.0) - 413.0).abs() < 2.0);
    // The paper's guess (negative scales) on m/s² data from the simulator.
    let dir = tempfile::tempdir().expect("tempdir");
    let v = calibrate_json(
        &simulated(dir.path()),
        &["--initial-guess", "-1.0006,-0.9992,-0.9972,0,0,0,0.0270,0.0075,-0.0060"],
    );
    assert!(v["accelerometer"]["params"]["sx"].as_f64().unwrap_or(0.0) < -0.9);
}

#[test]
fn latitude_gives_wgs84_gravity_in_the_result() {
    let dir = tempfile::tempdir().expect("tempdir");
    let v = calibrate_json(&simulated(dir.path()), &["--latitude", "45", "--height", "100"]);
    assert_eq!(v["gravity"]["source"]["kind"], "wgs84");
    let g = v["gravity"]["value"].as_f64().expect("g");
    assert!((g - 9.80589).abs() < 1e-4, "{g}");
}

#[test]
fn unknown_command_is_a_usage_error() {
    let out = plumb().arg("frobnicate").output().expect("run");
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn refit_says_what_is_wrong_with_a_session_file() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("broken.plumb-session.json");
    std::fs::write(&bad, "{\n  \"format\": \"plumb.session/1\",\n  \"id\": 7\n}\n").unwrap();
    let out = plumb().arg("refit").arg(&bad).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains(&format!("{}:3:", bad.display())) && err.contains("not a Plumb session"), "{err}");
    let out = plumb().args(["refit", "/nonexistent/s.plumb-session.json"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot read"));
}

/// The median of a column of a CSV `plumb apply` wrote.
fn median_column(path: &std::path::Path, col: usize) -> f64 {
    let text = std::fs::read_to_string(path).expect("apply output");
    let mut v: Vec<f64> = text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with('t'))
        .filter_map(|l| l.split(',').nth(col).and_then(|x| x.parse().ok()))
        .collect();
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// A file converted at read time (counts per g, or g) is applied the same way: the
/// result records how it was read, and `apply` reads it so.
#[test]
fn apply_reads_a_file_the_way_calibrate_read_it() {
    let dir = tempfile::tempdir().expect("tempdir");
    let xsens = data("imu_tk_xsens/xsens_acc.mat");
    let result = dir.path().join("rx.json");
    let out =
        plumb().arg("calibrate").arg(&xsens).args(["--counts-per-g", "4060", "--out"]).arg(&result).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let cal = dir.path().join("cal.csv");
    let out = plumb().arg("apply").arg(&result).arg(&xsens).arg("--out").arg(&cal).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(
        String::from_utf8_lossy(&out.stdout).contains("4060 counts per g"),
        "{}",
        String::from_utf8_lossy(&out.stdout)
    );
    let norm = median_column(&cal, 4);
    assert!((norm / 9.80665 - 1.0).abs() < 0.01, "median norm {norm} m/s²");
    // Only the guesses of the reading, each a notice on its own line (the file has no header).
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.lines().all(|l| l.starts_with("plumb: notice: ")), "{err}");
    assert!(err.contains("no header") && err.contains("states no unit"), "{err}");

    // A simulated file in g, with its gyroscope: both triads corrected.
    let g_file = dir.path().join("g.csv");
    assert!(plumb().args(["simulate", "--units", "g", "--out"]).arg(&g_file).status().unwrap().success());
    let rg = dir.path().join("rg.json");
    assert!(plumb().arg("calibrate").arg(&g_file).arg("--out").arg(&rg).status().unwrap().success());
    let cal = dir.path().join("calg.csv");
    let out = plumb().arg("apply").arg(&rg).arg(&g_file).arg("--out").arg(&cal).output().unwrap();
    assert!(out.status.success() && out.stderr.is_empty(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!((median_column(&cal, 4) / 9.80665 - 1.0).abs() < 0.01);
    assert!(std::fs::read_to_string(&cal).unwrap().contains("t,fx,fy,fz,norm,wx,wy,wz"));

    // Told otherwise, the same file reads 1 "m/s²" at rest: refused before anything is applied.
    let out = plumb().arg("apply").arg(&rg).arg(&g_file).args(["--units", "mps2", "--out"]).arg(&cal).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.code() == Some(2) && err.contains("not gravity"), "{err}");
    // Read as it is anyway, the norms far from g are said.
    let out = plumb()
        .arg("apply")
        .arg(&rg)
        .arg(&g_file)
        .args(["--units", "mps2", "--skip-plausibility", "--out"])
        .arg(&cal)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("does not look like the recording"), "{err}");
}

/// m/s² data calibrated as g gives scales near 9.8: said, with the likely units.
#[test]
fn scales_far_from_the_units_are_warned_about() {
    let dir = tempfile::tempdir().expect("tempdir");
    let rec = simulated(dir.path());
    // Physics refuses first: m/s² read as g is 9.8 g at rest, and the flag that overrides is named.
    let out = plumb().arg("calibrate").arg(&rec).args(["--units", "g"]).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("not gravity") && err.contains("--skip-plausibility"), "{err}");
    // Read as it is, the fit still says the scales look like m/s².
    let v = calibrate_json(&rec, &["--units", "g", "--skip-plausibility"]);
    let warnings = v["warnings"].to_string();
    assert!(warnings.contains("look like m/s²"), "{warnings}");
    let v = calibrate_json(&rec, &[]);
    assert!(!v["warnings"].to_string().contains("look like"), "{}", v["warnings"]);
}

/// One vocabulary: `record`'s spellings work for `calibrate` and the other way round, with
/// the same numbers.
#[test]
fn both_spellings_of_units_and_columns_are_accepted() {
    let xsens = data("imu_tk_xsens/xsens_acc.mat");
    let a = calibrate_json(&xsens, &["--units", "raw", "--acc-cols", "1,2,3", "--time-col", "0"]);
    let b = calibrate_json(&xsens, &["--units", "counts", "--acc-columns", "1,2,3", "--time-column", "0"]);
    assert_eq!(a["accelerometer"]["params"], b["accelerometer"]["params"]);
    let dir = tempfile::tempdir().unwrap();
    let src = dir.path().join("tiny.csv");
    std::fs::write(&src, "t,ax,ay,az\n0,100,200,16384\n0.01,101,199,16385\n0.02,99,201,16383\n").unwrap();
    let out = plumb()
        .arg("record")
        .arg(format!("replay:{}@100", src.display()))
        .args([
            "--duration",
            "5",
            "--units",
            "raw",
            "--counts-per-g",
            "16384",
            "--acc-cols",
            "1,2,3",
            "--time-col",
            "0",
            "--out",
        ])
        .arg(dir.path().join("rec.csv"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("Recorded 3 samples") && !stdout.contains("last error"), "{stdout}");
}

/// `--gyro-params` fixes the simulated gyroscope's truth, which `truth.json` then holds.
#[test]
fn simulate_takes_a_gyroscope_truth() {
    let dir = tempfile::tempdir().unwrap();
    let (rec, truth) = (dir.path().join("g.csv"), dir.path().join("t.json"));
    let g = "1.01,0.99,1.02,0.004,-0.003,0.002,0.001,-0.002,0.003,0.005,-0.004,0.002";
    let out =
        plumb().args(["simulate", "--gyro-params", g, "--out"]).arg(&rec).arg("--truth").arg(&truth).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let t: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&truth).unwrap()).unwrap();
    assert_eq!(t["gyroscope"]["params"]["sx"].as_f64(), Some(1.01));
    assert_eq!(t["gyroscope"]["params"]["bz"].as_f64(), Some(0.002));
    let v = calibrate_json(&rec, &[]);
    let sx = v["gyroscope"]["params"]["sx"].as_f64().unwrap();
    let sigma = v["gyroscope"]["sigma"]["sx"].as_f64().unwrap();
    assert!((sx - 1.01).abs() < 4.0 * sigma, "gyro sx {sx} ± {sigma} vs 1.01");
    let out = plumb().args(["simulate", "--gyro-params", "1,2,3", "--out"]).arg(&rec).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
}

/// One name for one thing in the help: `--rate` is the sample rate wherever it is (the MTi's
/// output rate is `--xsens-rate`), every list of sources names `xsens:`, every bag is a ROS 1
/// or ROS 2 bag, and nothing says a unit is guessed from the turns where nothing is.
#[test]
fn the_help_texts_use_one_vocabulary() {
    let help = |args: &[&str]| {
        let out = plumb().args(args).arg("--help").output().expect("help");
        assert!(out.status.success());
        String::from_utf8(out.stdout).expect("utf-8")
    };
    let top = help(&[]);
    let commands = ["inspect", "calibrate", "apply", "noise", "record", "simulate", "export", "compare", "report"];
    for c in commands {
        let h = help(&[c]);
        // The option's description is the paragraph after its name.
        if let Some(at) = h.find("--rate <") {
            let said = h[at..].lines().nth(1).unwrap_or_default().trim().to_lowercase();
            assert!(said.starts_with("sample rate"), "{c} --rate: {said}");
        }
        if h.contains(" bag") {
            assert!(h.contains("ROS 1") && h.contains("ROS 2"), "{c} names bags without saying which");
        }
        assert!(!h.contains("guessed from the turns") && !h.contains("guesses them from the turns"), "{c}");
        if c == "noise" || c == "inspect" || c == "apply" {
            let at = h.find("--no-gyro").expect("--no-gyro");
            let said = h[at..].lines().nth(1).unwrap_or_default();
            assert!(!said.contains("calibrate the accelerometer only"), "{c} --no-gyro: {said}");
        }
    }
    let record = help(&["record"]);
    assert!(record.contains("--xsens-rate <HZ>"), "{record}");
    for h in [&top, &record] {
        for form in ["serial:", "udp:", "tcp:", "sim", "replay:", "xsens:"] {
            assert!(h.contains(form), "a list of sources without {form}:\n{h}");
        }
    }
    assert!(top.contains("Xsens MTi"), "{top}");
}
