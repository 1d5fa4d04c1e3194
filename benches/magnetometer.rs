//! The magnetometer's figures (`cargo bench --bench magnetometer`):
//! - the ellipsoid fit (sphere, then ellipsoid) of 10 000 thinned points (target ≤ 5 ms);
//! - a 1 h 1 kHz 9-axis recording calibrated end to end in-process: the accelerometer's k
//!   sweep, the gyroscope's turns, the magnetometer's thinning, fit and alignment (target ≤ 1 s).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::time::Instant;

use plumb::calib::mag::{self, MagOptions, MagUnits};
use plumb::calib::simulate::{MagSim, Script, SimConfig, random_gyro_truth, random_mag_truth, random_truth};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    // 10 000 points over the sphere of directions (a long free-rotation capture, thinned).
    let truth = random_mag_truth(3);
    let s_inv = truth.s_matrix().try_inverse().unwrap();
    let r = truth.r_matrix();
    let mut state = 12345u64;
    let mut uniform = || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let points: Vec<[f64; 3]> = (0..10_000)
        .map(|_| {
            let z = 2.0 * uniform() - 1.0;
            let lon = std::f64::consts::TAU * uniform();
            let d = nalgebra::Vector3::new((1.0 - z * z).sqrt() * lon.cos(), (1.0 - z * z).sqrt() * lon.sin(), z);
            let raw = s_inv * (r.transpose() * d * 48.0) + truth.offset();
            [raw.x + 0.1 * (uniform() - 0.5), raw.y + 0.1 * (uniform() - 0.5), raw.z + 0.1 * (uniform() - 0.5)]
        })
        .collect();
    let mut fit_ms = Vec::new();
    let mut whole_ms = Vec::new();
    for _ in 0..30 {
        let t = Instant::now();
        let s = mag::fit::sphere(&points).unwrap();
        let ts = t.elapsed().as_secs_f64() * 1e3;
        let e = mag::fit::ellipsoid(&points, &s).unwrap();
        fit_ms.push(t.elapsed().as_secs_f64() * 1e3);
        if fit_ms.len() == 1 {
            println!(
                "  sphere {ts:.2} ms ({} iterations), ellipsoid {} iterations",
                s.solve.iterations, e.solve.iterations
            );
        }
        assert!(e.params.s_xx > 0.5);
        let t = Instant::now();
        let c = mag::calibrate(&points, &[], &MagOptions { units: Some(MagUnits::Ut), ..Default::default() }).unwrap();
        whole_ms.push(t.elapsed().as_secs_f64() * 1e3);
        assert!(c.soft_iron);
    }
    println!(
        "magnetometer: sphere + ellipsoid fit of 10 000 points: {:.2} ms median (target 5 ms); the whole magnetometer calibration (thinning, coverage, checks): {:.2} ms",
        median(fit_ms),
        median(whole_ms)
    );

    // A 1 h 1 kHz 9-axis session: 30 poses held about 2 minutes each.
    let config = SimConfig {
        seed: 9,
        rate_hz: 1000.0,
        yaw_deg: 180.0,
        mag: Some(MagSim { truth, field_world_ut: MagSim::field(48.0, 64.0), noise_ut: 0.1 }),
        ..Default::default()
    };
    let script = Script { poses: 30, pose_s: 115.0, initial_still_s: 30.0 };
    let t = Instant::now();
    let rec = plumb::calib::simulate::simulate_imu_session(config, random_truth(9), random_gyro_truth(9), script, None);
    println!("  (simulated {} samples, {:.0} s, in {:.1} s)", rec.len(), rec.duration_s(), t.elapsed().as_secs_f64());
    let options = plumb::calib::pipeline::CalibrateOptions::default();
    let mut total = Vec::new();
    let mut mag_only = Vec::new();
    for _ in 0..5 {
        let t = Instant::now();
        let cal = plumb::calib::pipeline::calibrate_recording(&rec, 9.80665, &options, &|_| {}).unwrap();
        let gyro = plumb::calib::pipeline::calibrate_recording_gyro(
            &rec,
            &cal,
            plumb::calib::gyro::GyroBiasMode::Auto,
            options.detect.init_static_s,
            None,
        );
        let tm = Instant::now();
        let m =
            plumb::calib::pipeline::calibrate_recording_mag(&rec, Some(&cal), &options.detect, &MagOptions::default())
                .unwrap()
                .unwrap();
        mag_only.push(tm.elapsed().as_secs_f64());
        total.push(t.elapsed().as_secs_f64());
        assert!(gyro.is_some_and(|g| g.is_ok()) && m.aligned);
    }
    println!(
        "1 h 1 kHz 9-axis recording ({} samples) calibrated end to end: {:.3} s median (target 1 s), of which the magnetometer {:.3} s",
        rec.len(),
        median(total),
        median(mag_only)
    );
}
