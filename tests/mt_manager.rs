//! Xsens MT Manager `.txt` exports, written here from the simulator in both header styles
//! (the older `// Update Rate:` lines and the 2022 `// Device information:` block): tab
//! separated, empty and NaN fields for missing values, time from SampleTimeFine (across its
//! 2³² wrap), else the header's rate, else a request for `--rate` — never a guess.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;
use common::plumb_command;

use std::fmt::Write as _;
use std::path::Path;

use plumb::calib::recording::{GyroUnits, Recording};
use plumb::calib::simulate::{Script, SimConfig, random_truth, simulate_session};
use plumb::io::text::{ReadOptions, read_recording};

#[derive(Clone, Copy, PartialEq)]
enum Style {
    Old,
    New2022,
}

fn session() -> Recording {
    let c = SimConfig::default();
    simulate_session(c, random_truth(c.seed), Script { initial_still_s: 10.0, ..Default::default() }, None)
}

/// An export of `rec`: SampleTimeFine (starting 40 s before its wrap) when `stf`, temperature
/// at a tenth of the rate (empty fields between), a NaN acceleration every 500 rows.
fn export(rec: &Recording, style: Style, stf: bool) -> String {
    let mut s = String::new();
    match style {
        Style::Old => s.push_str(
            "// Start Time: Unknown\n// Update Rate: 100.0Hz\n// Filter Profile: General (39.15)\n// Option Flags: AHS Disabled, ICC Disabled\n// Firmware Version: 1.8.2\n",
        ),
        Style::New2022 => s.push_str(
            "// General information:\n//  MT Manager version: 2022.0.0\n//  XDA version: 2022.0.0 build 1401 rev 117153\n// Device information:\n//  DeviceId: 037003F8\n//  ProductCode: MTi-300-2A5G4\n//  Firmware Version: 1.8.2\n//  Hardware Version: 2.0.0\n// Device settings:\n//  Filter Profile: general(39.15)\n//  Option Flags: None\n// Post processing settings:\n//  Filter Profile: general(39.15)\n",
        ),
    }
    s.push_str("PacketCounter\t");
    if stf {
        s.push_str("SampleTimeFine\t");
    }
    s.push_str("Acc_X\tAcc_Y\tAcc_Z\tGyr_X\tGyr_Y\tGyr_Z\tTemperature\tQuat_q0\tQuat_q1\tQuat_q2\tQuat_q3\n");
    let start = (u32::MAX - 400_000) as u64;
    for i in 0..rec.len() {
        let (a, g) = (rec.acc[i], rec.gyro.as_ref().unwrap()[i]);
        write!(s, "{}\t", i % 65536).unwrap();
        if stf {
            write!(s, "{}\t", ((start + i as u64 * 100) % (1u64 << 32))).unwrap();
        }
        if i % 500 == 250 {
            s.push_str("NaN\tNaN\tNaN\t");
        } else {
            write!(s, "{:.6}\t{:.6}\t{:.6}\t", a[0], a[1], a[2]).unwrap();
        }
        write!(s, "{:.6}\t{:.6}\t{:.6}\t", g[0], g[1], g[2]).unwrap();
        if i % 10 == 3 {
            write!(s, "{:.2}\t", 31.0 + i as f64 * 1e-4).unwrap();
        } else {
            s.push('\t');
        }
        s.push_str("0.999\t0.01\t0.02\t0.03\n");
    }
    s
}

fn write(dir: &Path, name: &str, text: &str) -> std::path::PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn an_older_export_reads_with_its_time_line_missing_values_and_units_said() {
    let dir = tempfile::tempdir().unwrap();
    let rec = session();
    let file = write(dir.path(), "MT_old.txt", &export(&rec, Style::Old, true));
    let r = read_recording(&file, &ReadOptions::default()).unwrap();
    let missing = (0..rec.len()).filter(|i| i % 500 == 250).count();
    assert_eq!(r.len(), rec.len() - missing);
    // SampleTimeFine across its wrap: 100 ticks a sample, so 10 ms steps (one gap per NaN row).
    let steps: Vec<f64> = r.times.to_vec().windows(2).map(|w| w[1] - w[0]).collect();
    assert!(steps.iter().all(|d| (d - 0.01).abs() < 1e-9 || (d - 0.02).abs() < 1e-9), "{steps:?}");
    assert!((r.rate_hz - 100.0).abs() < 0.1, "{}", r.rate_hz);
    // The values as printed (6 decimals); the row after a NaN row is the next sample.
    let mut k = 0;
    for i in 0..rec.len() {
        if i % 500 == 250 {
            continue;
        }
        for a in 0..3 {
            assert!((r.acc[k][a] - rec.acc[i][a]).abs() <= 5.1e-7, "row {i}");
            assert!((r.gyro.as_ref().unwrap()[k][a] - rec.gyro.as_ref().unwrap()[i][a]).abs() <= 5.1e-7);
        }
        k += 1;
    }
    assert_eq!(r.gyro_units, Some(GyroUnits::Rad));
    let temps = r.temp_c.as_ref().unwrap();
    assert_eq!(temps[0], 31.0, "before the first value, the first value");
    assert!(temps.iter().all(|t| (31.0..33.0).contains(t)));
    let said = r.notices.join("\n");
    for words in [
        "MT Manager export",
        "left out (missing values)",
        "rad/s",
        "nearest earlier value held",
        "gap(s) in SampleTimeFine",
    ] {
        assert!(said.contains(words), "'{words}' not in:\n{said}");
    }
}

#[test]
fn a_2022_export_takes_its_time_from_sample_time_fine_and_calibrates_both_triads() {
    let dir = tempfile::tempdir().unwrap();
    let rec = session();
    let file = write(dir.path(), "MT_2022.txt", &export(&rec, Style::New2022, true));
    let r = read_recording(&file, &ReadOptions::default()).unwrap();
    assert!((r.rate_hz - 100.0).abs() < 0.1);
    assert!(r.times.to_vec().windows(2).all(|w| w[1] > w[0]));
    let out = plumb_command().args(["calibrate", "--json"]).arg(&file).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    // The same session straight from the simulator gives the same accelerometer result, to
    // a small part of its uncertainty (the export prints 6 decimals and lacks its NaN rows).
    let direct = plumb::calib::pipeline::calibrate_recording(
        &rec,
        plumb::calib::gravity::STANDARD_GRAVITY_MPS2,
        &Default::default(),
        &|_| {},
    )
    .unwrap();
    let want = direct.fit.params.to_array();
    for (i, k) in ["sx", "sy", "sz", "a_yz", "a_zy", "a_zx", "bx", "by", "bz"].iter().enumerate() {
        let got = j["accelerometer"]["params"][k].as_f64().unwrap();
        let sigma = direct.fit.sigma[i];
        assert!((got - want[i]).abs() < 0.3 * sigma, "{k}: {got} vs {} (σ {sigma})", want[i]);
    }
    assert_eq!(j["gyroscope"]["input_units"], "rad", "{}", j["gyroscope"]);
}

#[test]
fn without_sample_time_fine_the_header_rate_is_used_or_asked_for() {
    let dir = tempfile::tempdir().unwrap();
    let rec = session();
    // The older header states the rate: it is used, and said.
    let old = write(dir.path(), "old_nostf.txt", &export(&rec, Style::Old, false));
    let r = read_recording(&old, &ReadOptions::default()).unwrap();
    assert_eq!(r.rate_hz, 100.0);
    assert!(r.notices.iter().any(|n| n.contains("sample rate 100 Hz from the file's metadata")), "{:?}", r.notices);
    // The 2022 header does not: a clear request, exit code 2, never a silent guess.
    let new = write(dir.path(), "new_nostf.txt", &export(&rec, Style::New2022, false));
    let e = read_recording(&new, &ReadOptions::default()).unwrap_err().to_string();
    assert!(e.contains("no SampleTimeFine") && e.contains("--rate"), "{e}");
    let out = plumb_command().arg("calibrate").arg(&new).output().unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("new_nostf.txt"));
    let r = read_recording(&new, &ReadOptions { rate_hz: Some(100.0), ..Default::default() }).unwrap();
    assert_eq!(r.rate_hz, 100.0);
}

/// The wizard opens an export like any recording: both triads, the export's notices shown.
#[test]
fn the_wizard_opens_an_export_and_calibrates_both_triads() {
    use egui_kittest::kittest::Queryable;
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "MT_2022.txt", &export(&session(), Style::New2022, true));
    let mut h = common::harness(common::app(common::settings(dir.path()), vec![Some(file)]));
    assert!(common::open_recording(&mut h), "{:?}", h.state().notices);
    h.step();
    let app = h.state();
    let r = app.result.as_ref().unwrap();
    assert!(r.gyroscope.as_ref().is_some_and(|g| g.input_units == GyroUnits::Rad), "{:?}", r.warnings);
    assert!(app.notices.iter().any(|n| n.text.contains("MT Manager export")), "{:?}", app.notices);
    assert!(h.query_by_label_contains("Gyroscope").is_some());
}

/// An export without SampleTimeFine (timed by its header's rate) is read block by block for
/// the noise analysis like a whole read: its rate of turn taken in rad/s, as MT Manager
/// exports it, on both paths.
#[test]
fn a_still_export_read_block_by_block_keeps_its_rad_per_second() {
    let dir = tempfile::tempdir().unwrap();
    let c = SimConfig::default();
    let rec = simulate_session(c, random_truth(c.seed), Script { poses: 1, pose_s: 0.0, initial_still_s: 120.0 }, None);
    let file = write(dir.path(), "MT_still.txt", &export(&rec, Style::Old, false));
    let run = |stream: &str| {
        let out =
            plumb_command().env("PLUMB_NOISE_STREAM", stream).arg("noise").arg(&file).arg("--json").output().unwrap();
        assert!(out.status.success(), "PLUMB_NOISE_STREAM={stream}: {}", String::from_utf8_lossy(&out.stderr));
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()
    };
    let (streamed, whole) = (run("1"), run("0"));
    assert_eq!(streamed["gyroscope"]["units"], "rad/s");
    let (a, b) = (
        streamed["gyroscope"]["axes"]["x"]["N"].as_f64().unwrap(),
        whole["gyroscope"]["axes"]["x"]["N"].as_f64().unwrap(),
    );
    assert!((a / b - 1.0).abs() < 1e-9, "{a} vs {b}");
}

#[test]
fn an_export_with_mag_columns_calibrates_the_magnetometer_in_the_devices_units() {
    let dir = tempfile::tempdir().unwrap();
    // A 9-axis session (µT), written as MT Manager writes it: the field in the MTi's
    // arbitrary units, normalised to about 1 (here µT / 50).
    let csv = dir.path().join("nine.csv");
    let out = plumb_command().args(["simulate", "--mag", "--seed", "6", "--out"]).arg(&csv).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let rec = read_recording(&csv, &ReadOptions::default()).unwrap();
    let (gyro, mag) = (rec.gyro.as_ref().unwrap(), rec.mag.as_ref().unwrap());
    let mut s = String::from(
        "// General information:\n//  MT Manager version: 2022.0.0\n// Device information:\n//  ProductCode: MTi-G-710\n",
    );
    s.push_str("PacketCounter\tSampleTimeFine\tAcc_X\tAcc_Y\tAcc_Z\tGyr_X\tGyr_Y\tGyr_Z\tMag_X\tMag_Y\tMag_Z\n");
    for i in 0..rec.len() {
        let (a, g, m) = (rec.acc[i], gyro[i], mag[i].map(|v| v / 50.0));
        writeln!(
            s,
            "{}\t{}\t{:.6}\t{:.6}\t{:.6}\t{:.6}\t{:.6}\t{:.6}\t{:.6}\t{:.6}\t{:.6}",
            i % 65536,
            1_000_000 + i as u64 * 100,
            a[0],
            a[1],
            a[2],
            g[0],
            g[1],
            g[2],
            m[0],
            m[1],
            m[2]
        )
        .unwrap();
    }
    let file = write(dir.path(), "MT_9axis.txt", &s);
    let out = plumb_command().args(["calibrate", "--json", "--field", "48uT"]).arg(&file).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let m = &j["magnetometer"];
    // The arbitrary units are read as such (raw), the output scaled to the field given.
    assert_eq!(m["input_units"], "raw", "{m}");
    assert_eq!(m["output_unit"], "µT", "{m}");
    let radius = m["field"]["radius"].as_f64().unwrap();
    assert!((0.8..1.2).contains(&radius), "radius {radius} a.u.");
    assert!((m["field"]["inclination_deg"].as_f64().unwrap() - 64.0).abs() < 0.5, "{m}");
    // The reading says where that unit comes from.
    let out = plumb_command().args(["inspect", "--json"]).arg(&file).output().unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let ev = v["magnetometer"]["evidence"].as_str().unwrap();
    assert!(ev.contains("MT Manager export (the MTi's arbitrary units)"), "{ev}");
}
