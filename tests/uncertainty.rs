//! Expanded uncertainties (GUM): the budget in the result file and the table, and Monte Carlo
//! checks (GUM Supplement 1) of the linearised terms on the simulator.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::process::Command;

use plumb::calib::fit::{FitOptions, fit};
use plumb::calib::gravity::{Gravity, STANDARD_GRAVITY_MPS2};
use plumb::calib::model::N_PARAMS;
use plumb::calib::plan::targets;
use plumb::calib::simulate::{SimConfig, pose_means, random_truth};
use plumb::calib::uncertainty::{AccInputs, PoseStats, accelerometer};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

fn plumb() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_plumb"));
    c.env("PLUMB_HOME", concat!(env!("CARGO_TARGET_TMPDIR"), "/plumb-home"));
    c
}

/// Standard gravity where the true g is anywhere on Earth (rectangular over 9.780–9.832):
/// the spread of the fitted scales over many calibrations agrees with the combined u (fit
/// and gravity terms) within 20 %, and the gravity term dominates it, as it must.
#[test]
fn monte_carlo_of_standard_gravity_agrees_with_the_combined_uncertainty() {
    let truth = random_truth(21);
    let dirs = targets(30);
    let sigma_sample = SimConfig::default().noise_sigma_mps2();
    let runs = 400;
    let mut rng = StdRng::seed_from_u64(9);
    let mut scales = Vec::new();
    let mut reported = [0.0; 3];
    for seed in 0..runs {
        let true_g = rng.random_range(9.780..9.832);
        let mut noise = StdRng::seed_from_u64(1000 + seed as u64);
        let means = pose_means(&truth, &dirs, true_g, sigma_sample, 250, &mut noise);
        let out = fit(&means, STANDARD_GRAVITY_MPS2, &FitOptions::default()).unwrap();
        let poses: Vec<PoseStats> = means.iter().map(|m| PoseStats { mean: *m, std: [0.0; 3], samples: 250 }).collect();
        let u = accelerometer(&AccInputs {
            params: &out.params,
            sigma: &out.sigma,
            poses: &poses,
            gravity: &Gravity::standard(),
            residual: Default::default(),
            resolution: None,
            temperature_c: None,
        });
        for k in 0..3 {
            reported[k] += u[k].u / runs as f64;
            assert!(u[k].budget[1].u > 10.0 * u[k].budget[0].u, "gravity dominates the scale's budget");
        }
        scales.push(out.params.to_array());
    }
    for k in 0..3 {
        let mean = scales.iter().map(|s| s[k]).sum::<f64>() / runs as f64;
        let spread = (scales.iter().map(|s| (s[k] - mean).powi(2)).sum::<f64>() / (runs - 1) as f64).sqrt();
        let ratio = reported[k] / spread;
        assert!((0.8..=1.2).contains(&ratio), "scale {k}: u {:.3e} vs spread {spread:.3e} ({ratio:.2})", reported[k]);
    }
}

/// `plumb calibrate --out`: each triad's parameters carry u, k = 2, U = k·u and a budget;
/// the scales' U with standard gravity is ~0.3 % of the scale (its spread over the Earth),
/// a measured gravity with its stated uncertainty shrinks it to the fit's, and the table
/// prints U beside 1σ.
#[test]
fn the_result_file_and_table_carry_the_expanded_uncertainty() {
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("sim.csv");
    assert!(plumb().args(["simulate", "--seed", "3", "--out"]).arg(&rec).status().unwrap().success());
    let run = |args: &[&str]| {
        let out = plumb().arg("calibrate").arg(&rec).args(args).arg("--json").output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()
    };
    let v = run(&[]);
    for triad in ["accelerometer", "gyroscope"] {
        let u = &v[triad]["uncertainty"];
        let names = u.as_object().unwrap_or_else(|| panic!("{triad}: no uncertainty"));
        assert_eq!(names.len(), if triad == "accelerometer" { N_PARAMS } else { 12 });
        for (name, p) in names {
            let (small, k, big) = (p["u"].as_f64().unwrap(), p["k"].as_f64().unwrap(), p["U"].as_f64().unwrap());
            assert_eq!(k, 2.0);
            assert!((big - k * small).abs() <= 1e-15 * big.abs().max(1e-300), "{triad} {name}");
            let sigma = v[triad]["sigma"][name].as_f64().unwrap();
            assert_eq!(p["budget"][0]["u"].as_f64(), Some(sigma), "{triad} {name}: the Type A term is the fit's 1σ");
            assert!(small >= sigma);
        }
    }
    let (sx, usx) = (v["accelerometer"]["params"]["sx"].as_f64().unwrap(), &v["accelerometer"]["uncertainty"]["sx"]);
    let rel = usx["U"].as_f64().unwrap() / sx;
    assert!((rel - 2.0 * 0.052 / (2.0 * 3f64.sqrt()) / STANDARD_GRAVITY_MPS2).abs() < 2e-5, "U(sx)/sx = {rel}");
    assert!(usx["budget"][1]["name"].as_str().unwrap().contains("standard gravity"), "{usx}");
    // Biases and misalignments do not move with g.
    assert_eq!(v["accelerometer"]["uncertainty"]["bx"]["budget"].as_array().unwrap().len(), 1);
    // A measured g with its stated uncertainty: the fit's scatter is most of it again.
    let v = run(&["--gravity", "9.80665±0.00002"]);
    let usx = &v["accelerometer"]["uncertainty"]["sx"];
    let sigma = v["accelerometer"]["sigma"]["sx"].as_f64().unwrap();
    assert!(usx["u"].as_f64().unwrap() < 1.2 * sigma, "{usx}");
    assert_eq!(v["gravity"]["u_mps2"], 2e-5);
    let table = plumb().arg("calibrate").arg(&rec).output().unwrap();
    let text = String::from_utf8_lossy(&table.stdout);
    assert!(
        text.contains("U (k=2)") && text.contains("Uncertainty budget") && text.contains("local gravity"),
        "{text}"
    );
}

#[test]
fn gravity_uncertainty_and_dates_are_read_or_refused_in_words() {
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("sim.csv");
    assert!(plumb().args(["simulate", "--out"]).arg(&rec).status().unwrap().success());
    let err = |args: &[&str]| {
        let out = plumb().arg("calibrate").arg(&rec).args(args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    assert!(err(&["--gravity", "9.81±x"]).contains("'x' is not a standard uncertainty"));
    assert!(err(&["--gravity", "9.81+-0"]).contains("not a standard uncertainty"));
    assert!(err(&["--date", "yesterday"]).contains("is not a date"));
    assert!(err(&["--date", "2999-01-01"]).contains("lies in the future"));
    let out = plumb()
        .arg("calibrate")
        .arg(&rec)
        .args(["--gravity", "9.81+-1e-4", "--date", "2026-03-02", "--json"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["metadata"]["calibrated"], "2026-03-02T00:00:00Z");
    assert_eq!(v["gravity"]["u_mps2"], 1e-4);
}

/// A session whose IMU warmed up by 3 °C: the budget names temperature (of unknown size,
/// not in U) and a warning says U leaves it out.
#[test]
fn a_temperature_that_varied_is_named_in_the_budget_and_warned_about() {
    use plumb::io::result_file::ResultFile;
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("sim.csv");
    let res = dir.path().join("r.json");
    assert!(plumb().args(["simulate", "--out"]).arg(&rec).status().unwrap().success());
    assert!(plumb().arg("calibrate").arg(&rec).arg("--out").arg(&res).status().unwrap().success());
    let mut r = ResultFile::read(&res).unwrap();
    let before = r.accelerometer.uncertainty.clone().unwrap();
    r.assess_uncertainty(Some((24.0, 27.0)));
    let after = r.accelerometer.uncertainty.clone().unwrap();
    let t = after["sx"].budget.last().unwrap();
    assert!(t.name.starts_with("temperature") && t.name.contains("3.0 °C") && t.u.is_nan(), "{}", t.name);
    assert_eq!(after["sx"].u, before["sx"].u, "a term of unknown size is not added");
    assert!(r.warnings.iter().any(|w| w.contains("U leave out temperature")), "{:?}", r.warnings);
    let g = r.gyroscope.as_ref().unwrap().uncertainty.as_ref().unwrap();
    assert!(g["bx"].budget.iter().any(|t| t.name.starts_with("temperature")));
}
