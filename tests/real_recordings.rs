//! The fit and the whole pipeline on the real recordings in `../shared/data`.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use plumb::calib::fit::{FitOptions, fit};
use plumb::calib::model::{PARAM_NAMES, Params};
use plumb::calib::pipeline::{CalibrateOptions, calibrate_recording};
use plumb::calib::recording::Units;
use plumb::io::text::{ReadOptions, read_recording};

fn data(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data").join(rel)
}

#[test]
fn fit_alone_reproduces_the_imu_tk_reference_to_1e_5() {
    let text = std::fs::read_to_string(data("imu_tk_xsens/reference_fit.json")).expect("reference file");
    let v: serde_json::Value = serde_json::from_str(&text).expect("json");
    let g = v["gravity"].as_f64().expect("gravity");
    let means: Vec<[f64; 3]> = v["intervals"]
        .as_array()
        .expect("intervals")
        .iter()
        .map(|iv| {
            let m = iv["mean"].as_array().expect("mean");
            [m[0].as_f64().unwrap_or(f64::NAN), m[1].as_f64().unwrap_or(f64::NAN), m[2].as_f64().unwrap_or(f64::NAN)]
        })
        .collect();
    assert_eq!(means.len(), 38);
    let reference: Params = serde_json::from_value(v["params"].clone()).expect("params");
    let out = fit(&means, g, &FitOptions::default()).expect("fit");
    let (got, want) = (out.params.to_array(), reference.to_array());
    for i in 0..9 {
        let rel = ((got[i] - want[i]) / want[i]).abs();
        assert!(rel < 1e-5, "{}: {} vs reference {} (relative {rel:.2e})", PARAM_NAMES[i], got[i], want[i]);
    }
}

#[test]
fn xsens_recording_finds_its_poses_and_datasheet_sensitivities() {
    let rec = read_recording(
        &data("imu_tk_xsens/xsens_acc.mat"),
        &ReadOptions { units: Some(Units::Raw), ..Default::default() },
    )
    .expect("read");
    assert_eq!(rec.len(), 51_175);
    let cal = calibrate_recording(&rec, 9.81744, &CalibrateOptions::default(), &|_| {}).expect("calibrate");
    assert!((37..=39).contains(&cal.intervals.len()), "{} poses", cal.intervals.len());
    let p = cal.fit.params;
    for (got, sheet) in [(p.sx, 415.0), (p.sy, 413.0), (p.sz, 415.0)] {
        assert!(((got - sheet) / sheet).abs() < 0.005, "sensitivity {got} vs datasheet {sheet}");
    }
    assert!(
        cal.fit.rms_mps2() < 0.1 * cal.rms_before_mps2,
        "after {} before {}",
        cal.fit.rms_mps2(),
        cal.rms_before_mps2
    );
    assert!(cal.fit.warnings.is_empty(), "{:?}", cal.fit.warnings);
    // The first interval is the initial 50 s on the table, as imu_tk finds it.
    assert!((cal.intervals[0].t_start - 0.53).abs() < 0.05 && (cal.intervals[0].t_end - 52.0).abs() < 0.1);
}

#[test]
fn imucal_recording_calibrates_although_it_does_not_start_still() {
    let rec = read_recording(
        &data("imucal/example_ferraris_session.csv"),
        &ReadOptions { rate_hz: Some(102.4), ..Default::default() },
    )
    .expect("read");
    assert_eq!(rec.units(), Units::Mps2);
    let cal = calibrate_recording(&rec, 9.80665, &CalibrateOptions::default(), &|_| {}).expect("calibrate");
    assert!(matches!(cal.noise.source, plumb::calib::detect::NoiseSource::QuietestWindows { .. }), "{:?}", cal.noise);
    assert!(cal.notices.iter().any(|n| n.contains("quietest windows")), "{:?}", cal.notices);
    assert!(cal.intervals.len() >= 9);
    assert!(cal.fit.rms_mps2() < 0.01 && cal.rms_before_mps2 > 0.1);
    // A six-position session cannot determine the misalignments: they are held and named.
    assert_eq!(cal.fit.held, vec![3, 4, 5]);
    assert!(cal.fit.warnings.iter().any(|w| w.contains("a_yz not estimated")));
}

#[test]
fn ten_pose_mpu6050_result_warns_about_weak_parameters() {
    let rec = read_recording(&data("tomisuarez2_mpu6050/example_data_calibration.csv"), &ReadOptions::default())
        .expect("read");
    assert_eq!(rec.rate_hz, 100.0, "rate from the Fs metadata line");
    assert_eq!(rec.units(), Units::Raw);
    let cal = calibrate_recording(&rec, 9.80665, &CalibrateOptions::default(), &|_| {}).expect("calibrate");
    assert_eq!(cal.intervals.len(), 10);
    // About 16384 counts per g: 1671 counts per m/s², within a few percent.
    for s in [cal.fit.params.sx, cal.fit.params.sy, cal.fit.params.sz] {
        assert!((s / 1670.7 - 1.0).abs() < 0.05, "scale {s}");
    }
    assert!(cal.fit.warnings.iter().any(|w| w.contains("10 poses")), "{:?}", cal.fit.warnings);
    assert!(cal.fit.warnings.iter().any(|w| w.contains("a_yz")), "{:?}", cal.fit.warnings);
}
