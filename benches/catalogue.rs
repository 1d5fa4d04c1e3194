//! The catalogue's figures: 10 000 calibrations (100 devices, 100 each) written as result
//! files, the catalogue rebuilt from them from nothing, refreshed when nothing changed, and a
//! device's history answered. `cargo bench --bench catalogue` (targets: rebuild ≤ 10 s,
//! history ≤ 10 ms).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::time::Instant;

use plumb::calib::fit::{FitOptions, fit};
use plumb::calib::gravity::Gravity;
use plumb::calib::plan::targets;
use plumb::calib::recording::Units;
use plumb::calib::simulate::{pose_means, random_truth};
use plumb::io::catalogue::Catalogue;
use plumb::io::result_file::{Metadata, ResultFile, ResultInputs};
use rand::SeedableRng;

fn main() {
    let dir = tempfile::tempdir().unwrap();
    let results = dir.path().join("results");
    std::fs::create_dir_all(&results).unwrap();
    // One fitted calibration of 30 poses, its metadata varied: the files are real result files.
    let mut rng = rand::rngs::StdRng::seed_from_u64(1);
    let means = pose_means(&random_truth(1), &targets(30), 9.80665, 0.015, 250, &mut rng);
    let out = fit(&means, 9.80665, &FitOptions::default()).unwrap();
    let intervals: Vec<plumb::calib::detect::Interval> = means
        .iter()
        .enumerate()
        .map(|(i, m)| plumb::calib::detect::Interval {
            start_index: 0,
            end_index: 0,
            t_start: i as f64 * 3.0,
            t_end: i as f64 * 3.0 + 2.0,
            samples: 250,
            mean: *m,
            std: [0.015; 3],
        })
        .collect();
    let base = ResultFile::new(ResultInputs {
        fit: &out,
        intervals: &intervals,
        before_mps2: &vec![0.0; means.len()],
        gravity: Gravity::standard(),
        units: Units::Mps2,
        residual: Default::default(),
        detector: None,
        notices: vec![],
        metadata: Metadata::default().stamped(),
    });
    let t = Instant::now();
    let mut bytes = 0;
    for d in 0..100 {
        for k in 0..100 {
            let mut r = base.clone();
            r.metadata.serial = format!("SN{d:03}");
            r.metadata.device = "MTi-300".into();
            r.metadata.calibrated = format!("20{:02}-{:02}-{:02}T10:00:00Z", 20 + k / 12 % 60, 1 + k % 12, 1 + d % 28);
            r.accelerometer.params.bz += 1e-4 * k as f64;
            let text = r.to_json();
            bytes += text.len();
            std::fs::write(results.join(format!("SN{d:03}-{k:03}.json")), text).unwrap();
        }
    }
    println!("wrote 10 000 result files ({:.0} MB) in {:.2} s", bytes as f64 / 1e6, t.elapsed().as_secs_f64());
    let db = dir.path().join("catalogue.sqlite");
    let t = Instant::now();
    let mut c = Catalogue::open(&db, &dir.path().join("sessions")).unwrap();
    let r = c.add_folder(&results).unwrap();
    let rebuild = t.elapsed().as_secs_f64();
    assert_eq!(c.len(), 10_000, "{:?}", r.errors.first());
    println!("catalogue rebuilt from nothing: {} calibrations in {rebuild:.2} s (target ≤ 10 s)", c.len());
    let t = Instant::now();
    let r = c.refresh().unwrap();
    println!("refresh with nothing changed: {} files looked at in {:.3} s", r.seen, t.elapsed().as_secs_f64());
    let mut times = Vec::new();
    for i in 0..200 {
        let t = Instant::now();
        let h = c.history(&format!("SN{:03}", i % 100)).unwrap();
        times.push(t.elapsed().as_secs_f64() * 1e3);
        assert_eq!(h.len(), 100);
    }
    times.sort_by(f64::total_cmp);
    println!(
        "a device's history (100 calibrations): median {:.3} ms, max {:.3} ms (target ≤ 10 ms)",
        times[times.len() / 2],
        times[times.len() - 1]
    );
}
