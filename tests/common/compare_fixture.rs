//! A saved, fitted session of a simulated IMU, for the Compare screen tests.

#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

use plumb::calib::detect::Interval;
use plumb::calib::fit::{FitOptions, Residual, fit};
use plumb::calib::gravity::Gravity;
use plumb::calib::model::Params;
use plumb::calib::plan::targets;
use plumb::calib::recording::Units;
use plumb::calib::simulate::{SimConfig, pose_means};
use plumb::io::result_file::{Metadata, ResultFile, ResultInputs};
use plumb::io::session::{SESSION_FORMAT, SessionFile, SessionStatus};
use rand::SeedableRng;

/// A saved, fitted session of a simulated IMU whose bx is `bx`.
pub fn saved_session(dir: &std::path::Path, id: &str, procedure: &str, bx: f64, seed: u64) {
    let truth = Params::from_array([1.01, 0.99, 1.02, 0.002, -0.003, 0.001, bx, -0.2, 0.05]);
    let g = 9.80665;
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let means = pose_means(&truth, &targets(30), g, SimConfig::default().noise_sigma_mps2(), 200, &mut rng);
    let out = fit(&means, g, &FitOptions::default()).unwrap();
    let intervals: Vec<Interval> = means
        .iter()
        .map(|m| Interval {
            start_index: 0,
            end_index: 0,
            t_start: 0.0,
            t_end: 2.0,
            samples: 200,
            mean: *m,
            std: [0.01; 3],
        })
        .collect();
    let metadata = Metadata {
        device: "MTi-G-700".into(),
        operator: "J. E.".into(),
        procedure: procedure.into(),
        ..Default::default()
    };
    let result = ResultFile::new(ResultInputs {
        fit: &out,
        intervals: &intervals,
        before_mps2: &vec![0.0; means.len()],
        gravity: Gravity::standard(),
        units: Units::Mps2,
        residual: Residual::Squared,
        detector: None,
        notices: vec![],
        metadata: metadata.clone(),
    });
    let mut s = SessionFile {
        format: SESSION_FORMAT.into(),
        id: id.into(),
        status: SessionStatus::Fitted,
        updated: String::new(),
        metadata,
        units: Units::Mps2,
        gravity: Gravity::standard(),
        capture: Default::default(),
        capture_mode: Default::default(),
        pose_list: None,
        noise: None,
        poses: vec![],
        skipped: vec![],
        result: Some(result),
        verify: vec![],
        gyro: None,
        magnetometer: None,
        stream: None,
    };
    s.save(dir).unwrap();
    // A fixed date (from the id), so that screens showing it are reproducible.
    s.updated = format!("{}-{}-{}T{}:{}:00Z", &id[0..4], &id[4..6], &id[6..8], &id[9..11], &id[11..13]);
    plumb::io::result_file::write_atomically(&s.path_in(dir), serde_json::to_string(&s).unwrap().as_bytes()).unwrap();
}
