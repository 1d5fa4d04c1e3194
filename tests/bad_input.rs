//! Every kind of bad input gives a clear error naming what and where, never a panic.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

use plumb::io::text::{ReadOptions, read_recording, read_recording_from};

fn plumb() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_plumb"));
    c.env("PLUMB_HOME", concat!(env!("CARGO_TARGET_TMPDIR"), "/plumb-home"));
    c
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, bytes).expect("write test file");
    p
}

fn calibrate(path: &Path, extra: &[&str]) -> (i32, String) {
    let out = plumb().arg("calibrate").arg(path).args(extra).output().expect("run plumb");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn empty_file() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = write(dir.path(), "empty.csv", b"");
    let (code, err) = calibrate(&p, &[]);
    assert_eq!(code, 2);
    assert!(err.contains("empty.csv") && err.contains("the file is empty"), "{err}");
}

#[test]
fn header_only() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = write(dir.path(), "header.csv", b"t,ax,ay,az\n");
    let (code, err) = calibrate(&p, &[]);
    assert_eq!(code, 2);
    assert!(err.contains("header but no data rows"), "{err}");
}

#[test]
fn binary_garbage_never_panics() {
    // Deterministic pseudo-random bytes, with and without newlines.
    let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut bytes = Vec::new();
    for _ in 0..200_000 {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        bytes.push((x >> 24) as u8);
    }
    for opts in
        [ReadOptions::default(), ReadOptions { skip_bad_lines: true, rate_hz: Some(100.0), ..Default::default() }]
    {
        let r = read_recording_from(&bytes[..], "noise.bin", &opts);
        let e = r.expect_err("garbage must not read as a recording").to_string();
        assert!(e.starts_with("noise.bin"), "{e}");
    }
    let no_newline = vec![b'7'; 200_000];
    let e = read_recording_from(&no_newline[..], "long.txt", &ReadOptions::default())
        .expect_err("overlong line")
        .to_string();
    assert!(e.contains("longer than 64 KiB"), "{e}");
    let dir = tempfile::tempdir().expect("tempdir");
    let p = write(dir.path(), "noise.bin", &bytes);
    let (code, err) = calibrate(&p, &[]);
    assert_eq!(code, 2, "{err}");
}

#[test]
fn nan_is_rejected_with_line_and_column() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = write(dir.path(), "nan.csv", b"t,ax,ay,az\n0,1,2,3\n0.01,1,NaN,3\n");
    let (code, err) = calibrate(&p, &[]);
    assert_eq!(code, 2);
    assert!(err.contains("nan.csv:3:8:") && err.contains("'NaN' is not a finite number"), "{err}");
}

#[test]
fn ragged_rows_name_the_missing_column() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = write(dir.path(), "ragged.csv", b"t,ax,ay,az\n0,1,2,3\n0.01,1,2\n0.02,1,2,3\n");
    let (code, err) = calibrate(&p, &[]);
    assert_eq!(code, 2);
    assert!(err.contains("ragged.csv:3:") && err.contains("column 4 is missing"), "{err}");
    // With --skip-bad-lines the row is counted and skipped (and the file is then too short to calibrate).
    let r = read_recording(&p, &ReadOptions { skip_bad_lines: true, skip_plausibility: true, ..Default::default() })
        .expect("skip");
    assert_eq!(r.len(), 2);
    assert!(r.notices.iter().any(|n| n.contains("skipped 1 bad line")));
}

#[test]
fn too_few_poses_exits_3() {
    let dir = tempfile::tempdir().expect("tempdir");
    let rec = dir.path().join("few.csv");
    let out = plumb().args(["simulate", "--poses", "6", "--out"]).arg(&rec).output().expect("simulate");
    assert!(out.status.success());
    let (code, err) = calibrate(&rec, &[]);
    assert_eq!(code, 3, "{err}");
    assert!(err.contains("usable poses") && err.contains("at least 9"), "{err}");
}

#[test]
fn missing_file_and_bad_options() {
    let (code, err) = calibrate(Path::new("no/such/file.csv"), &[]);
    assert_eq!(code, 2);
    assert!(err.contains("no/such/file.csv") && err.contains("cannot read"), "{err}");
    assert_eq!(err.matches("os error 2").count(), 1, "the cause once: {err}");
    let dir = tempfile::tempdir().expect("tempdir");
    let p = write(dir.path(), "ok.csv", b"ax,ay,az\n1,2,3\n");
    let (code, err) = calibrate(&p, &[]);
    assert_eq!(code, 2);
    assert!(err.contains("no time column") && err.contains("--rate"), "{err}");
    let (code, err) = calibrate(&p, &["--initial-guess", "1,2,3"]);
    assert_eq!(code, 2);
    assert!(err.contains("9 comma-separated"), "{err}");
    let (code, err) = calibrate(&p, &["--gravity", "98"]);
    assert_eq!(code, 2);
    assert!(err.contains("not a plausible local gravity"), "{err}");
}

#[test]
fn backwards_timestamps_need_a_rate() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = write(dir.path(), "back.csv", b"t,ax,ay,az\n0,1,2,3\n1,1,2,3\n0.5,1,2,3\n");
    let e = read_recording(&p, &ReadOptions::default()).expect_err("backwards").to_string();
    assert!(e.contains("timestamps go backwards") && e.contains("--rate"), "{e}");
    let lenient = ReadOptions { skip_plausibility: true, ..Default::default() };
    let r = read_recording(&p, &ReadOptions { rate_hz: Some(10.0), ..lenient.clone() }).expect("with rate");
    assert_eq!(r.times.to_vec(), vec![0.0, 0.1, 0.2]);
    // Repeated (quantised) timestamps are fine: the rate comes from the overall span.
    let q = write(dir.path(), "quant.csv", b"t,ax,ay,az\n0,1,2,3\n0,1,2,3\n0.02,1,2,3\n0.02,1,2,3\n0.04,1,2,3\n");
    let r = read_recording(&q, &lenient).expect("quantised");
    assert!((r.rate_hz - 100.0).abs() < 1e-9);
}

/// Binary files are named for what they are, with what to do, never "a header but no data".
#[test]
fn binary_files_are_named_for_what_they_are() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut mat73 =
        b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: Mon Jan  5 10:00:00 2026 HDF5 schema 1.00 .".to_vec();
    mat73.resize(512, b' ');
    mat73.extend(b"\x89HDF\r\n\x1a\n\0\0\0\0");
    let elf = b"\x7fELF\x02\x01\x01\0\0\0\0\0\0\0\0\0\x03\0>\0\x01\0\0\0t,ax,ay,az\n".to_vec();
    let png = b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR\0\0\0\x10t,ax,ay,az\n".to_vec();
    let hdf5 = b"\x89HDF\r\n\x1a\n\0\0\0\0\0\x08\x08\0".to_vec();
    for (name, bytes, words) in [
        ("rec.mat", mat73, "MATLAB v7.3"),
        ("plumb", elf, "executable"),
        ("shot.png", png, "PNG image"),
        ("rec.h5", hdf5, "HDF5"),
    ] {
        let p = write(dir.path(), name, &bytes);
        let (code, err) = calibrate(&p, &[]);
        assert_eq!(code, 2, "{name}: {err}");
        assert!(err.contains(name) && err.contains(words), "{name}: {err}");
        assert!(!err.contains("no data rows"), "{name}: {err}");
    }
}

/// `--window 0` has no variance, `--acc-cols 1,1,1` names one column three times: refused.
#[test]
fn out_of_range_durations_and_repeated_columns_are_refused() {
    let xsens = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/imu_tk_xsens/xsens_acc.mat");
    for (args, words) in [
        (&["--window", "0"][..], "--window must be"),
        (&["--min-still=-1"][..], "--min-still must be"),
        (&["--window", "nan"][..], "--window must be"),
    ] {
        let (code, err) = calibrate(&xsens, args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert!(err.contains(words), "{args:?}: {err}");
    }
    let (code, err) = calibrate(&xsens, &["--acc-cols", "1,1,1"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("names a column twice"), "{err}");
    let (code, err) = calibrate(&xsens, &["--acc-cols", "1,2,3", "--time-col", "1"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("column 1 is chosen twice"), "{err}");
}

/// A time column in milliseconds (as Arduino `millis()` writes) with no unit in its header:
/// read in ms with a notice, so the same poses are found as in seconds.
#[test]
fn a_millisecond_time_column_is_read_in_milliseconds() {
    let dir = tempfile::tempdir().expect("tempdir");
    let sim = dir.path().join("sim.csv");
    assert!(plumb().args(["simulate", "--seed", "3", "--out"]).arg(&sim).status().unwrap().success());
    let text = std::fs::read_to_string(&sim).unwrap();
    let mut ms = String::from("time,ax,ay,az\n");
    for line in text.lines().filter(|l| l.starts_with(|c: char| c.is_ascii_digit())) {
        let f: Vec<&str> = line.split(',').collect();
        let t: f64 = f[0].parse().unwrap();
        ms += &format!("{},{},{},{}\n", (t * 1000.0).round() as u64, f[1], f[2], f[3]);
    }
    let p = write(dir.path(), "millis.csv", ms.as_bytes());
    let poses = |path: &Path| {
        let out = plumb().arg("calibrate").arg(path).arg("--json").output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        (v["poses"].as_array().unwrap().len(), String::from_utf8_lossy(&out.stderr).into_owned())
    };
    let (want, _) = poses(&sim);
    let (got, err) = poses(&p);
    assert_eq!(got, want);
    assert!(err.contains("read in ms"), "{err}");
}

/// As many poses as parameters leaves no degrees of freedom: no σ is printed as if it were
/// known, and the warning says why in words.
#[test]
fn a_fit_with_no_degrees_of_freedom_prints_no_sigma() {
    let dir = tempfile::tempdir().expect("tempdir");
    let sim = dir.path().join("p9.csv");
    assert!(plumb().args(["simulate", "--poses", "9", "--seed", "2", "--out"]).arg(&sim).status().unwrap().success());
    let out = plumb().arg("calibrate").arg(&sim).arg("--no-gyro").output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(text.contains("no degrees of freedom") && text.contains("no uncertainty can be given"), "{text}");
    for name in ["sx", "a_yz", "bz"] {
        let row = text.lines().find(|l| l.starts_with(name)).unwrap();
        assert!(row.contains("unknown") && !row.contains("0.000e0"), "{row}");
    }
    let result = dir.path().join("p9.json");
    let out = plumb().arg("calibrate").arg(&sim).args(["--no-gyro", "--json", "--out"]).arg(&result).output().unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["accelerometer"]["sigma"]["sx"].is_null(), "{}", v["accelerometer"]["sigma"]);
    // The printable report says the same, not "held".
    let html = dir.path().join("p9.html");
    let out = plumb().arg("report").arg(&result).arg("--out").arg(&html).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let text = std::fs::read_to_string(&html).unwrap();
    assert!(text.contains("unknown (no degrees of freedom)") && !text.contains("held (not estimated)"), "report");
}

/// Gyroscope columns before the accelerometer's in a file without a header: physics refuses
/// the reading by position (the "accelerometer" reads 0 at rest, the "gyroscope" 9.8), `inspect`
/// shows the reading it refused (which columns were taken as what) and exits 2, and the
/// columns given by flag read it.
#[test]
fn swapped_triads_are_refused_by_physics_and_inspect_shows_the_reading() {
    let dir = tempfile::tempdir().unwrap();
    let text: String = (0..3000)
        .map(|i| {
            let n = |k: u32| ((i * 7919 + k * 104_729) % 1000) as f64 * 1e-5;
            format!(
                "{:.2} {:.5} {:.5} {:.5} {:.4} {:.4} {:.4}\n",
                i as f64 / 100.0,
                n(1),
                n(2),
                n(3),
                0.1,
                0.2,
                9.8 + n(4)
            )
        })
        .collect();
    let file = write(dir.path(), "swapped.txt", text.as_bytes());
    let (code, err) = calibrate(&file, &[]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("the roles look swapped") && err.contains("--acc-cols"), "{err}");
    let out = plumb().arg("inspect").arg(&file).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("accelerometer: columns 1, 2, 3") && stdout.contains("refused as read"), "{stdout}");
    let out = plumb().arg("inspect").arg(&file).arg("--json").output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["accelerometer"]["columns"], serde_json::json!([1, 2, 3]));
    assert!(v["refused"].as_str().is_some_and(|r| r.contains("the roles look swapped")), "{v}");
    let out = plumb()
        .arg("inspect")
        .arg(&file)
        .args(["--time-col", "0", "--acc-cols", "4,5,6", "--gyro-cols", "1,2,3", "--json"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["accelerometer"]["columns"], serde_json::json!([4, 5, 6]));
    assert!(v.get("refused").is_none());
}

/// `--rate` is a sample rate: positive and at most 1 MHz, else refused in words (exit 2).
#[test]
fn a_rate_out_of_range_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "xyz.txt", b"0.1 0.2 9.8\n0.1 0.2 9.8\n0.1 0.2 9.8\n");
    for rate in ["0", "-5", "1e9", "NaN"] {
        let (code, err) = calibrate(&file, &[&format!("--rate={rate}")]);
        assert_eq!(code, 2, "--rate {rate}: {err}");
        assert!(err.contains("--rate must be a positive number of Hz up to 1000000 (1 MHz)"), "{err}");
    }
}
