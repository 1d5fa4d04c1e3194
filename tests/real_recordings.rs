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

/// The Xsens pair (raw counts) as imu_tk's test program calibrates it: the bias from the
/// first 50 s, 37 turns. `reference_gyro.json` holds imu_tk's own result.
#[test]
fn xsens_gyroscope_agrees_with_imu_tk() {
    use plumb::calib::gyro::GyroBiasMode;
    use plumb::calib::pipeline::calibrate_recording_gyro;
    use plumb::calib::recording::GyroUnits;
    let raw = ReadOptions { units: Some(Units::Raw), ..Default::default() };
    let mut rec = read_recording(&data("imu_tk_xsens/xsens_acc.mat"), &raw).expect("acc");
    let gyro = read_recording(&data("imu_tk_xsens/xsens_gyro.mat"), &raw).expect("gyro");
    plumb::io::text::attach_gyro(&mut rec, gyro, "xsens_gyro.mat", Some(GyroUnits::Raw)).expect("attach");
    assert!(rec.gyro_times.is_none(), "the two files share one time line");
    let mut options = CalibrateOptions::default();
    options.detect.init_static_s = 50.0;
    let cal = calibrate_recording(&rec, 9.81744, &options, &|_| {}).expect("acc calibration");
    let g =
        calibrate_recording_gyro(&rec, &cal, GyroBiasMode::Auto, 50.0, None).expect("has a gyro").expect("gyro fit");
    let text = std::fs::read_to_string(data("imu_tk_xsens/reference_gyro.json")).expect("reference");
    let v: serde_json::Value = serde_json::from_str(&text).expect("json");
    let want: Vec<Vec<f64>> = serde_json::from_value(v["matrix"].clone()).expect("matrix");
    let m = g.params.correction_matrix().expect("invertible");
    let diag = (want[0][0] + want[1][1] + want[2][2]) / 3.0;
    for r in 0..3 {
        for c in 0..3 {
            let d = (m[(r, c)] - want[r][c]).abs();
            assert!(
                d < 1e-3 * diag,
                "matrix[{r}][{c}] {} vs imu_tk {} ({:.2e} of the diagonal)",
                m[(r, c)],
                want[r][c],
                d / diag
            );
        }
    }
    let b: Vec<f64> = serde_json::from_value(v["imu_tk"]["bias_B"].clone()).expect("bias");
    for (got, want) in g.params.bias().iter().zip(&b) {
        assert!((got - want).abs() < 0.5, "bias {got} vs imu_tk {want}");
    }
    assert_eq!(g.transitions.len(), cal.intervals.len() - 1);
    let (before, after) = g.rms_deg();
    assert!(after < 0.5 * before && after < 1.0, "direction error RMS before {before:.3}° after {after:.3}°");
}

/// imucal's Ferraris session: °/s, not still at the start. The units are found from the
/// turns, the bias comes from the static poses (or the fit), and the result says so.
#[test]
fn imucal_gyroscope_in_degrees_per_second_with_a_moving_start() {
    use plumb::calib::gyro::{GyroBiasMode, GyroBiasSource};
    use plumb::calib::pipeline::calibrate_recording_gyro;
    use plumb::calib::recording::GyroUnits;
    let rec = read_recording(
        &data("imucal/example_ferraris_session.csv"),
        &ReadOptions { rate_hz: Some(102.4), ..Default::default() },
    )
    .expect("read");
    assert!(rec.gyro.is_some(), "gyr_x, gyr_y, gyr_z are read");
    let cal = calibrate_recording(&rec, 9.80665, &CalibrateOptions::default(), &|_| {}).expect("calibrate");
    let g = calibrate_recording_gyro(&rec, &cal, GyroBiasMode::Auto, 30.0, None).expect("gyro").expect("fit");
    assert_eq!(g.units, GyroUnits::Deg);
    assert!(matches!(g.bias_source, GyroBiasSource::StaticPoses { .. }), "{:?}", g.bias_source);
    assert!(g.notices.iter().any(|n| n.contains("does not start still")), "{:?}", g.notices);
    assert!(g.notices.iter().any(|n| n.contains("units taken as °/s")), "{:?}", g.notices);
    for s in [g.params.sx, g.params.sy, g.params.sz] {
        assert!((s / 57.2958 - 1.0).abs() < 0.05, "scale {s} (°/s)/(rad/s)");
    }
    let (before, after) = g.rms_deg();
    assert!(after < 0.5 * before, "before {before}° after {after}°");
    // Twelve parameters: the bias fitted too, and said so.
    let f = calibrate_recording_gyro(&rec, &cal, GyroBiasMode::Fit, 30.0, None).expect("gyro").expect("fit");
    assert_eq!(f.bias_source, GyroBiasSource::Fitted);
    assert!(f.sigma[9].is_finite() && f.sigma[9] > 0.0);
    assert!((f.params.bx - g.params.bx).abs() < 0.2, "fitted bias {} vs poses' {} °/s", f.params.bx, g.params.bx);
}

/// The MPU-6050 set: raw counts, 10 poses, a ±250 °/s range that clips in two turns.
#[test]
fn mpu6050_gyroscope_warns_about_clipping_and_weak_parameters() {
    use plumb::calib::gyro::GyroBiasMode;
    use plumb::calib::pipeline::calibrate_recording_gyro;
    use plumb::calib::recording::GyroUnits;
    let rec = read_recording(&data("tomisuarez2_mpu6050/example_data_calibration.csv"), &ReadOptions::default())
        .expect("read");
    let cal = calibrate_recording(&rec, 9.80665, &CalibrateOptions::default(), &|_| {}).expect("calibrate");
    let g = calibrate_recording_gyro(&rec, &cal, GyroBiasMode::Auto, 30.0, None).expect("gyro").expect("fit");
    assert_eq!(g.units, GyroUnits::Raw);
    // 131 counts per °/s on its ±250 °/s range: 7506 counts per rad/s.
    for s in [g.params.sx, g.params.sy, g.params.sz] {
        assert!((s / 7506.0 - 1.0).abs() < 0.05, "scale {s} counts per rad/s");
    }
    assert!(g.warnings.iter().any(|w| w.contains("saturates")), "{:?}", g.warnings);
    assert!(g.warnings.iter().any(|w| w.contains("only 7 turns for the gyroscope's 9 parameters")), "{:?}", g.warnings);
    assert_eq!(g.transitions.len(), 7, "the two clipped turns are left out");
}
