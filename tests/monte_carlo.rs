//! Monte-Carlo checks of the fit and its uncertainty on the simulator (seeded).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use plumb::calib::fit::{FitOptions, fit};
use plumb::calib::gravity::STANDARD_GRAVITY_MPS2;
use plumb::calib::model::{N_PARAMS, PARAM_NAMES};
use plumb::calib::pipeline::{CalibrateOptions, calibrate_recording};
use plumb::calib::plan::targets;
use plumb::calib::simulate::{Script, SimConfig, pose_means, random_truth, simulate_session};
use rand::SeedableRng;
use rand::rngs::StdRng;

#[test]
fn truth_within_3_sigma_and_sigma_matches_the_spread() {
    let g = STANDARD_GRAVITY_MPS2;
    let truth = random_truth(11);
    let dirs = targets(30);
    let sigma_sample = SimConfig::default().noise_sigma_mps2();
    let runs = 400;
    let mut estimates = vec![[0.0; N_PARAMS]; runs];
    let mut sigmas = vec![[0.0; N_PARAMS]; runs];
    let mut inside = 0usize;
    for seed in 0..runs {
        let mut rng = StdRng::seed_from_u64(seed as u64);
        let means = pose_means(&truth, &dirs, g, sigma_sample, 250, &mut rng);
        let out = fit(&means, g, &FitOptions::default()).expect("fit");
        estimates[seed] = out.params.to_array();
        sigmas[seed] = out.sigma;
        let t = truth.to_array();
        inside += (0..N_PARAMS).filter(|&i| (estimates[seed][i] - t[i]).abs() <= 3.0 * out.sigma[i]).count();
    }
    let fraction = inside as f64 / (runs * N_PARAMS) as f64;
    assert!(fraction >= 0.97, "truth within 3σ for only {:.1} % of estimates", 100.0 * fraction);
    for i in 0..N_PARAMS {
        let mean = estimates.iter().map(|e| e[i]).sum::<f64>() / runs as f64;
        let spread = (estimates.iter().map(|e| (e[i] - mean).powi(2)).sum::<f64>() / (runs - 1) as f64).sqrt();
        let reported = sigmas.iter().map(|s| s[i]).sum::<f64>() / runs as f64;
        let ratio = reported / spread;
        // GUM Supplement 1's check of the linearised Type A uncertainty: within 20 %.
        assert!(
            (0.8..=1.2).contains(&ratio),
            "{}: reported σ {reported:.3e} vs spread {spread:.3e} (ratio {ratio:.2})",
            PARAM_NAMES[i]
        );
    }
}

#[test]
fn full_simulated_sessions_recover_the_truth() {
    // Sample by sample: virtual hand, tremor, detector, k sweep, fit.
    let mut inside = 0;
    let mut total = 0;
    for seed in 1..=12u64 {
        let truth = random_truth(seed);
        let config = SimConfig { seed, ..Default::default() };
        let rec = simulate_session(config, truth, Script::default(), None);
        let cal =
            calibrate_recording(&rec, config.gravity_mps2, &CalibrateOptions::default(), &|_| {}).expect("calibrate");
        assert_eq!(cal.intervals.len(), 30, "seed {seed}: {} poses", cal.intervals.len());
        let (p, t) = (cal.fit.params.to_array(), truth.to_array());
        for i in 0..N_PARAMS {
            total += 1;
            if (p[i] - t[i]).abs() <= 3.0 * cal.fit.sigma[i] {
                inside += 1;
            }
        }
        assert!(cal.fit.warnings.is_empty(), "seed {seed}: {:?}", cal.fit.warnings);
    }
    assert!(inside as f64 >= 0.95 * total as f64, "{inside}/{total} within 3σ");
}

/// Whole simulated sessions with a gyroscope: the same gyroscope truth, 40 seeds of
/// noise, hand and bias drift; detector, accelerometer sweep, then the gyroscope fit.
#[test]
fn gyroscope_truth_within_3_sigma_and_sigma_matches_the_spread() {
    use plumb::calib::gyro::{GYRO_PARAM_NAMES, GyroBiasMode};
    use plumb::calib::pipeline::calibrate_recording_gyro;
    use plumb::calib::simulate::{random_gyro_truth, simulate_imu_session};
    let truth = random_truth(5);
    let gyro_truth = random_gyro_truth(5);
    let runs = 40;
    let mut estimates = Vec::new();
    let mut sigmas = Vec::new();
    let mut inside = 0;
    for seed in 100..100 + runs {
        let config = SimConfig { seed, ..Default::default() };
        let rec = simulate_imu_session(config, truth, gyro_truth, Script::default(), None);
        let cal = calibrate_recording(&rec, config.gravity_mps2, &CalibrateOptions::default(), &|_| {}).expect("acc");
        let g = calibrate_recording_gyro(&rec, &cal, GyroBiasMode::Auto, 30.0, None).expect("gyro").expect("fit");
        assert!(g.warnings.is_empty(), "seed {seed}: {:?}", g.warnings);
        let (p, t) = (g.params.to_array(), gyro_truth.to_array());
        inside += (0..9).filter(|&i| (p[i] - t[i]).abs() <= 3.0 * g.sigma[i]).count();
        estimates.push(p);
        sigmas.push(g.sigma);
    }
    let fraction = inside as f64 / (runs as usize * 9) as f64;
    eprintln!("gyro: {:.1} % within 3σ", 100.0 * fraction);
    assert!(fraction >= 0.95, "gyro truth within 3σ for only {:.1} % of estimates", 100.0 * fraction);
    for i in 0..9 {
        let n = estimates.len() as f64;
        let mean = estimates.iter().map(|e| e[i]).sum::<f64>() / n;
        let spread = (estimates.iter().map(|e| (e[i] - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        let reported = sigmas.iter().map(|s| s[i]).sum::<f64>() / n;
        let ratio = reported / spread;
        eprintln!("gyro {}: σ/spread {ratio:.2}", GYRO_PARAM_NAMES[i]);
        assert!(
            (0.7..=1.3).contains(&ratio),
            "gyro {}: reported σ {reported:.3e} vs spread {spread:.3e} (ratio {ratio:.2})",
            GYRO_PARAM_NAMES[i]
        );
    }
}

/// Samples lost in the middle of a turn cannot be integrated: that turn is left out and
/// named, the others still calibrate the gyroscope.
#[test]
fn a_turn_across_lost_gyroscope_samples_is_left_out_and_named() {
    use plumb::calib::gyro::GyroBiasMode;
    use plumb::calib::pipeline::calibrate_recording_gyro;
    let c = SimConfig::default();
    let mut rec = simulate_session(c, random_truth(c.seed), Script::default(), None);
    let cal = calibrate_recording(&rec, STANDARD_GRAVITY_MPS2, &CalibrateOptions::default(), &|_| {}).unwrap();
    let clean = calibrate_recording_gyro(&rec, &cal, GyroBiasMode::Auto, 30.0, None).unwrap().unwrap();
    assert!(!clean.notices.iter().any(|n| n.contains("gap")), "{:?}", clean.notices);
    // Half a second missing from the middle of the turn from pose 6 to pose 7.
    let (a, b) = (&cal.intervals[5], &cal.intervals[6]);
    let mid = 0.5 * (a.t_end + b.t_start);
    let keep: Vec<bool> = rec.times.iter().map(|t| (t - mid).abs() > 0.25).collect();
    let pick = |v: &mut Vec<[f64; 3]>| {
        let mut k = keep.iter();
        v.retain(|_| *k.next().unwrap());
    };
    pick(&mut rec.acc);
    pick(rec.gyro.as_mut().unwrap());
    rec.times.retain_index(|i| keep[i]);
    let cal = calibrate_recording(&rec, STANDARD_GRAVITY_MPS2, &CalibrateOptions::default(), &|_| {}).unwrap();
    let g = calibrate_recording_gyro(&rec, &cal, GyroBiasMode::Auto, 30.0, None).unwrap().unwrap();
    let said = g.notices.join("\n");
    assert!(said.contains("1 turn(s) span a gap") && said.contains("6→7"), "{said}");
    assert_eq!(g.transitions.len(), clean.transitions.len() - 1);
    assert!((g.params.sx - clean.params.sx).abs() < 3.0 * clean.sigma[0]);
}

/// The rule on threads (`src/calib/mod.rs`): data-parallel loops run on the caller's rayon
/// pool and combine their pieces in a fixed order, so one thread and four give the same bits.
#[test]
fn the_pipeline_gives_the_same_bits_on_one_thread_and_on_four() {
    use plumb::calib::gyro::GyroBiasMode;
    use plumb::calib::pipeline::calibrate_recording_gyro;
    use plumb::calib::simulate::{random_gyro_truth, simulate_imu_session};
    let config = SimConfig { seed: 8, rate_hz: 400.0, ..Default::default() };
    let rec = simulate_imu_session(config, random_truth(8), random_gyro_truth(8), Script::default(), None);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let cal = calibrate_recording(&rec, config.gravity_mps2, &CalibrateOptions::default(), &|_| {}).unwrap();
            let g = calibrate_recording_gyro(&rec, &cal, GyroBiasMode::Auto, 30.0, None).unwrap().unwrap();
            let noise = plumb::calib::noise::analyse(&rec, None).unwrap();
            (
                cal.fit.params,
                cal.fit.sigma,
                cal.intervals.len(),
                g.params,
                g.sigma,
                noise.sensors[0].axes[0].curve.adev.clone(),
            )
        })
    };
    let (one, four) = (run(1), run(4));
    assert_eq!(one.0.to_array().map(f64::to_bits), four.0.to_array().map(f64::to_bits));
    assert_eq!(one.1.map(f64::to_bits), four.1.map(f64::to_bits));
    assert_eq!(one.2, four.2);
    assert_eq!(one.3.to_array().map(f64::to_bits), four.3.to_array().map(f64::to_bits));
    assert_eq!(one.4.map(f64::to_bits), four.4.map(f64::to_bits));
    assert_eq!(
        one.5.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
        four.5.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
    );
}
