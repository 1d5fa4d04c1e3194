use nalgebra::{Matrix3, Rotation3, Vector3};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, StandardNormal};

use super::fit::{EllipsoidModel, linear_sphere};
use super::*;
use crate::calib::lm::Model;

fn px4() -> Vec<[f64; 3]> {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/px4_mag/mag.csv");
    let text = std::fs::read_to_string(p).expect("PX4's test recording");
    text.lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|f| f.trim().parse().expect("a number")).collect();
            [v[0], v[1], v[2]]
        })
        .collect()
}

#[test]
fn px4s_test_recording_gives_px4s_expected_values() {
    let pts = px4();
    assert_eq!(pts.len(), 231);
    let sphere = fit::sphere(&pts).expect("sphere");
    let want = [-0.18, 0.05, -0.58];
    for a in 0..3 {
        assert!((sphere.offset[a] - want[a]).abs() < 0.01, "sphere offset {a}: {:?}", sphere.offset);
    }
    assert!((sphere.radius - 0.4).abs() < 0.1, "radius {}", sphere.radius);
    // Our converged reference (the data's README): 0.36243 G, (−0.18863, 0.04655, −0.57841).
    assert!((sphere.radius - 0.36243).abs() < 5e-5, "radius {}", sphere.radius);
    let e = fit::ellipsoid(&pts, &sphere).expect("ellipsoid");
    let diag = [e.params.s_xx, e.params.s_yy, e.params.s_zz];
    let want_diag = [1.0, 1.06, 0.94];
    for a in 0..3 {
        assert!((diag[a] - want_diag[a]).abs() < 0.01, "diagonal {diag:?}");
    }
    let off = [e.params.bx, e.params.by, e.params.bz];
    for a in 0..3 {
        assert!((off[a] - want[a]).abs() < 0.01, "ellipsoid offset {off:?}");
    }
    assert!((e.params.s_xy - 0.01266).abs() < 2e-4 && (e.params.s_yz - 0.01363).abs() < 2e-4, "{:?}", e.params);
    // The whole calibration keeps every point (already spread out) and reports ~29 % gaps.
    let cal = calibrate(&pts, &[], &MagOptions { units: Some(MagUnits::Gauss), ..Default::default() }).expect("cal");
    assert_eq!(cal.used, 231);
    assert!((cal.coverage.gaps - 29.0).abs() < 2.0, "gaps {}", cal.coverage.gaps);
    assert!((cal.coverage.fit_error - 3.1).abs() < 0.3, "fit error {}", cal.coverage.fit_error);
    assert!((cal.coverage.variance - 3.1).abs() < 0.5, "variance {}", cal.coverage.variance);
    assert!(cal.soft_iron, "29 % gaps still fits soft iron");
    assert!(cal.warnings.iter().any(|w| w.contains("coverage")), "{:?}", cal.warnings);
    assert!(!cal.aligned);
}

#[test]
fn px4s_naive_start_goes_through_a_negative_radius_and_ours_does_not() {
    let pts = px4();
    // PX4's start: radius 0.2 G about the origin. Its `lm_sphere_fit_iteration` tries the
    // damping λ = 1 and λ/10 on JᵀJ + λI and keeps the step of lower cost (both beat the
    // start's cost of 1e30).
    let model = super::fit::SphereModel { points: &pts };
    let x0 = [0.2, 0.0, 0.0, 0.0];
    let (j, _) = model.jacobian(&x0).expect("jacobian");
    let r = model.residuals(&x0).expect("residuals");
    let step = |lambda: f64| {
        let a = j.transpose() * &j + nalgebra::DMatrix::<f64>::identity(4, 4) * lambda;
        let d = a.lu().solve(&(-(j.transpose() * &r))).expect("step");
        let x: Vec<f64> = (0..4).map(|i| x0[i] + d[i]).collect();
        let cost = model.residuals(&x).expect("residuals").norm();
        (x, cost)
    };
    let ((x1, c1), (x2, c2)) = (step(1.0), step(0.1));
    let first = if c2 < c1 { x2 } else { x1 };
    assert!(first[0] < 0.0, "PX4's first step's radius: {}", first[0]);
    let (_, r) = linear_sphere(&pts).expect("linear");
    assert!(r > 0.3 && r < 0.45, "the linear start's radius {r}");
}

/// `model`'s analytic Jacobian at `x` against central differences, every entry to 1e-7.
fn assert_jacobian(what: &str, model: &impl Model, x: &[f64]) {
    let (j, _) = model.jacobian(x).expect("jacobian");
    let h = 1e-6;
    for c in 0..x.len() {
        let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
        xp[c] += h;
        xm[c] -= h;
        let (rp, rm) = (model.residuals(&xp).expect("r"), model.residuals(&xm).expect("r"));
        for r in 0..rp.len() {
            let num = (rp[r] - rm[r]) / (2.0 * h);
            assert!((num - j[(r, c)]).abs() < 1e-7, "{what} d r{r}/d x{c}: {num} vs {}", j[(r, c)]);
        }
    }
}

fn random_unit(rng: &mut StdRng) -> Vector3<f64> {
    loop {
        let v = Vector3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
        if v.norm() > 0.1 && v.norm() <= 1.0 {
            return v.normalize();
        }
    }
}

/// Raw readings of a field `n` (world, µT) for body attitudes `att` (world→body), with truth
/// S, R, b (µT input, S relative to radius `|n|`), noise σ µT.
fn readings(truth: &MagParams, n: Vector3<f64>, att: &[Rotation3<f64>], sigma: f64, rng: &mut StdRng) -> Vec<[f64; 3]> {
    let s_inv = truth.s_matrix().try_inverse().expect("S invertible");
    let r = truth.r_matrix();
    att.iter()
        .map(|a| {
            let body = a * n;
            let mag = r.transpose() * body;
            let raw = s_inv * mag + truth.offset();
            let z: [f64; 3] = std::array::from_fn(|_| StandardNormal.sample(rng));
            [raw.x + sigma * z[0], raw.y + sigma * z[1], raw.z + sigma * z[2]]
        })
        .collect()
}

/// The still poses as the alignment sees them: the up direction of each attitude (world z in
/// the body) with its raw field, a second each.
fn statics_of(poses: &[Rotation3<f64>], raw: &[[f64; 3]]) -> Vec<StaticPair> {
    poses
        .iter()
        .zip(raw)
        .enumerate()
        .map(|(i, (a, raw))| {
            let up = a * Vector3::z();
            StaticPair { up: [up.x, up.y, up.z], raw: *raw, t_start: i as f64, t_end: i as f64 + 1.0 }
        })
        .collect()
}

fn random_rotation(rng: &mut StdRng) -> Rotation3<f64> {
    // Uniform over the rotations (Haar measure): a unit quaternion of four normal components.
    let q: [f64; 4] = std::array::from_fn(|_| StandardNormal.sample(rng));
    nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3])).to_rotation_matrix()
}

#[test]
fn the_truth_of_s_b_and_r_is_within_3_sigma_for_90_percent_of_seeds() {
    // Inclination 64°, 48 µT: Vienna-like.
    let f = 48.0;
    let inc = 64f64.to_radians();
    let n = Vector3::new(f * inc.cos(), 0.0, -f * inc.sin()); // z up in the world: the field points down
    let mut inside = 0usize;
    let mut total = 0usize;
    let seeds = 40;
    for seed in 0..seeds {
        let mut rng = StdRng::seed_from_u64(100 + seed);
        let truth = crate::calib::simulate::random_mag_truth(100 + seed);
        // 600 turning points and 30 still poses.
        let att: Vec<Rotation3<f64>> = (0..600).map(|_| random_rotation(&mut rng)).collect();
        let pts = readings(&truth, n, &att, 0.15, &mut rng);
        let poses: Vec<Rotation3<f64>> = (0..30).map(|_| random_rotation(&mut rng)).collect();
        let pose_raw = readings(&truth, n, &poses, 0.02, &mut rng);
        let statics = statics_of(&poses, &pose_raw);
        let mut all = pts.clone();
        all.extend(&pose_raw);
        let cal = calibrate(&all, &statics, &MagOptions { units: Some(MagUnits::Ut), ..Default::default() })
            .expect("calibrates");
        assert!(cal.soft_iron && cal.aligned, "{:?}", cal.warnings);
        // S is relative to the fitted radius: the truth scaled by it.
        let scale = cal.field.radius / f;
        let t = truth.to_array();
        let got = cal.params.to_array();
        for i in 0..N_MAG {
            let want = if i < 6 { t[i] * scale } else { t[i] };
            total += 1;
            if (got[i] - want).abs() <= 3.0 * cal.sigma[i] {
                inside += 1;
            }
        }
        assert!((cal.field.inclination_deg.expect("inclination") - 64.0).abs() < 0.5);
    }
    let share = inside as f64 / total as f64;
    assert!(share >= 0.9, "{inside} of {total} within 3σ");
}

#[test]
fn one_hemisphere_gives_the_coverage_warning_and_no_soft_iron_claim() {
    let mut rng = StdRng::seed_from_u64(7);
    let truth = crate::calib::simulate::random_mag_truth(7);
    let n = Vector3::new(20.0, 0.0, -45.0);
    // Only attitudes whose field lies in the upper half (z > 0 in the magnetometer frame).
    let mut att = Vec::new();
    while att.len() < 400 {
        let a = random_rotation(&mut rng);
        if (truth.r_matrix().transpose() * (a * n)).z > 5.0 {
            att.push(a);
        }
    }
    let pts = readings(&truth, n, &att, 0.1, &mut rng);
    let cal = calibrate(&pts, &[], &MagOptions::default()).expect("hard iron at least");
    assert!(!cal.soft_iron, "gaps {}", cal.coverage.gaps);
    assert!(cal.coverage.gaps > 35.0);
    assert!(cal.sigma[..6].iter().all(|s| s.is_nan()));
    assert!(cal.warnings.iter().any(|w| w.contains("hard iron only")), "{:?}", cal.warnings);
    assert!(cal.warnings.iter().any(|w| w.contains("gaps failed")), "{:?}", cal.warnings);
    // The matrix leaves S out.
    let m = cal.matrix();
    assert!((m - Matrix3::identity() * cal.k).norm() < 1e-12);
}

#[test]
fn a_still_stretch_is_thinned_and_a_spread_recording_kept() {
    let mut rng = StdRng::seed_from_u64(9);
    let truth = crate::calib::simulate::random_mag_truth(9);
    let n = Vector3::new(20.0, 0.0, -45.0);
    let att: Vec<Rotation3<f64>> = (0..500).map(|_| random_rotation(&mut rng)).collect();
    let mut pts = readings(&truth, n, &att, 0.1, &mut rng);
    assert_eq!(coverage::thin(&pts, CELL_CAP).len(), pts.len());
    let still = readings(&truth, n, &[att[0]; 20_000], 0.1, &mut rng);
    pts.extend(still);
    let kept = coverage::thin(&pts, CELL_CAP);
    assert!(kept.len() < 600, "kept {}", kept.len());
    let cal = calibrate(&pts, &[], &MagOptions::default()).expect("cal");
    assert!(cal.notices.iter().any(|n| n.contains("kept for the fit")));
    // The still stretch did not pull the centre: b within 0.5 µT of the truth.
    assert!((cal.params.offset() - truth.offset()).norm() < 0.5, "{:?} vs {:?}", cal.params.offset(), truth.offset());
}

#[test]
fn bad_input_is_refused_with_the_reason() {
    assert!(matches!(check_points(&[[0.1, 0.2, 0.3]; 10]), Err(MagError::TooFewPoints { found: 10 })));
    assert!(matches!(check_points(&[[0.0; 3]; 50]), Err(MagError::Constant { .. })));
    let mut pts = px4();
    pts[17][1] = f64::NAN;
    assert!(matches!(check_points(&pts), Err(MagError::NonFinite { index: 17 })));
    // A "z" that is really a temperature: 24–25 °C while x and y swing by tenths of a gauss.
    let pts: Vec<[f64; 3]> = px4().iter().enumerate().map(|(i, p)| [p[0], p[1], 24.0 + i as f64 * 1e-5]).collect();
    let e = check_points(&pts).expect_err("a dead axis");
    assert!(e.to_string().contains("z column hardly changes"), "{e}");
    // A temperature that drifts as much as the field swings: not a sphere.
    let pts: Vec<[f64; 3]> = px4().iter().enumerate().map(|(i, p)| [p[0], p[1], 24.0 + i as f64 * 4e-3]).collect();
    let e = calibrate(&pts, &[], &MagOptions::default()).expect_err("not a sphere");
    assert!(matches!(e, MagError::NotASphere { .. }), "{e}");
    let e = calibrate(
        &px4(),
        &[],
        &MagOptions {
            expected: Some(Expected { f_ut: 0.0, inclination_deg: None, source: "given".into() }),
            ..Default::default()
        },
    )
    .expect_err("zero field");
    assert!(e.to_string().contains("positive"), "{e}");
}

#[test]
fn wmm_matches_the_models_published_test_values() {
    // WMM2025_TestValues.txt (NOAA): year, height km, lat, lon, D, I, H, X, Y, Z, F (nT).
    let cases = [
        (2025, 1, 1, 28.0, 89.0, -121.0, -99.77, 88.47, 1504.298146, 56194.288771, 56214.419888),
        (2025, 1, 1, 65.0, 43.0, 93.0, 0.50, 64.10, 24300.764692, 50037.923998, 55626.621348),
        (2025, 1, 1, 51.0, -33.0, 109.0, -5.49, -67.50, 21838.046477, -52710.003920, 57054.752538),
        (2025, 1, 1, 18.0, 0.0, 21.0, 1.29, -26.06, 29282.246275, -14316.722540, 32594.761714),
    ];
    for (y, m, d, h_km, lat, lon, dec, inc, h, z, f) in cases {
        let e = EarthField::at(lat, lon, h_km * 1000.0, &format!("{y}-{m:02}-{d:02}")).expect("field");
        assert!((e.f_ut * 1000.0 - f).abs() < 2.0, "F {} vs {f}", e.f_ut * 1000.0);
        assert!((e.h_ut * 1000.0 - h).abs() < 2.0, "H {} vs {h}", e.h_ut * 1000.0);
        assert!((e.z_ut * 1000.0 - z).abs() < 2.0, "Z {} vs {z}", e.z_ut * 1000.0);
        assert!((e.inclination_deg - inc).abs() < 0.01, "I {} vs {inc}", e.inclination_deg);
        assert!((e.declination_deg - dec).abs() < 0.01, "D {} vs {dec}", e.declination_deg);
        assert_eq!(e.model, "WMM2025");
    }
    assert!(EarthField::at(48.0, 200.0, 0.0, "2026-01-01").is_err());
    assert!(EarthField::at(48.0, 16.0, 0.0, "2035-01-01").is_err());
    assert!((field::parse_field("48.2uT").expect("uT") - 48.2).abs() < 1e-12);
    assert!((field::parse_field("0.482 G").expect("G") - 48.2).abs() < 1e-9);
    assert!((field::parse_field("482mG").expect("mG") - 48.2).abs() < 1e-9);
    assert!(field::parse_field("0uT").is_err());
}

#[test]
fn units_are_guessed_from_the_radius() {
    assert_eq!(MagUnits::guess(0.36), Some(MagUnits::Gauss));
    assert_eq!(MagUnits::guess(48.0), Some(MagUnits::Ut));
    assert_eq!(MagUnits::guess(480.0), Some(MagUnits::MilliGauss));
    assert_eq!(MagUnits::guess(48_000.0), Some(MagUnits::Nt));
    assert_eq!(MagUnits::guess(4.8e-5), Some(MagUnits::Tesla));
    assert_eq!(MagUnits::guess(3000.0), None);
    // A sensor normalised to about 1 (an MTi's arbitrary units) is no 100 µT field in gauss.
    assert_eq!(MagUnits::guess(0.98), None);
    assert_eq!(MagUnits::guess(1.02), None);
    // One range for the guess and for the radius check without an expected field.
    assert!(earth_range_ut().contains(&83.9) && !earth_range_ut().contains(&84.1));
    assert!(earth_range_ut().contains(&13.4) && !earth_range_ut().contains(&13.3));
}

#[test]
fn a_disturbed_pose_is_named_and_a_scale_off_the_expected_is_said_once() {
    let f = 48.0;
    let inc = 64f64.to_radians();
    let n = Vector3::new(f * inc.cos(), 0.0, -f * inc.sin());
    let mut rng = StdRng::seed_from_u64(7);
    let truth = crate::calib::simulate::random_mag_truth(7);
    let att: Vec<Rotation3<f64>> = (0..600).map(|_| random_rotation(&mut rng)).collect();
    let pts = readings(&truth, n, &att, 0.1, &mut rng);
    let poses: Vec<Rotation3<f64>> = (0..20).map(|_| random_rotation(&mut rng)).collect();
    let mut pose_raw = readings(&truth, n, &poses, 0.01, &mut rng);
    // Pose 5 near steel: 10 % more field. Pose 12: the field turned 6° (the dip off).
    pose_raw[4] = readings(&truth, n * 1.1, &poses[4..5], 0.0, &mut rng)[0];
    let turned = Rotation3::from_axis_angle(&Vector3::y_axis(), 6f64.to_radians()) * n;
    pose_raw[11] = readings(&truth, turned, &poses[11..12], 0.0, &mut rng)[0];
    let statics = statics_of(&poses, &pose_raw);
    let radius_ut = |expected: f64| {
        let o = MagOptions {
            units: Some(MagUnits::Ut),
            expected: Some(Expected { f_ut: expected, inclination_deg: Some(64.0), source: "test".into() }),
            ..Default::default()
        };
        calibrate(&pts, &statics, &o).expect("calibrates")
    };
    // Against the sensor's own radius, only the two disturbed poses are named.
    let first = radius_ut(48.0);
    let own = first.field.radius;
    let cal = radius_ut(own);
    let named: Vec<&PoseField> = cal.poses.iter().filter(|p| p.disturbed.is_some()).collect();
    assert_eq!(named.len(), 2, "{:?}", cal.warnings);
    let w = cal.warnings.join("\n");
    assert!(w.contains("pose 5: field 10 % higher than the session's median"), "{w}");
    assert!(w.contains("pose 12: dip"), "{w}");
    assert!(!w.contains("than the expected"), "{w}");
    // Against a field 20 % above the sensor's: said once for the session, not per pose.
    let cal = radius_ut(own * 1.25);
    let w = cal.warnings.join("\n");
    assert_eq!(w.matches("20 % lower than the expected").count(), 1, "{w}");
    assert_eq!(cal.poses.iter().filter(|p| p.disturbed.is_some()).count(), 2, "{w}");
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]

    /// The three models' analytic Jacobians against central differences at random parameters.
    #[test]
    fn jacobians_match_numerics_at_random_parameters(
        d in [0.8..1.2f64, 0.8..1.2, 0.8..1.2],
        o in [-0.1..0.1f64, -0.1..0.1, -0.1..0.1],
        b in [-0.5..0.5f64, -0.5..0.5, -0.5..0.5],
        radius in 0.2..0.6f64,
        r in [-0.5..0.5f64, -0.5..0.5, -0.5..0.5],
        c in -0.9..0.9f64,
        seed in 0u64..1000,
    ) {
        let pts = px4();
        let ellipsoid = EllipsoidModel { points: &pts[..40], radius };
        assert_jacobian("ellipsoid", &ellipsoid, &[d[0], d[1], d[2], o[0], o[1], o[2], b[0], b[1], b[2]]);
        assert_jacobian("sphere", &super::fit::SphereModel { points: &pts[..40] }, &[radius, b[0], b[1], b[2]]);
        let mut rng = StdRng::seed_from_u64(seed);
        let up: Vec<Vector3<f64>> = (0..10).map(|_| random_unit(&mut rng)).collect();
        let m: Vec<Vector3<f64>> = (0..10).map(|_| random_unit(&mut rng)).collect();
        assert_jacobian("alignment", &super::align::AlignModel { up, m }, &[r[0], r[1], r[2], c]);
    }
}

#[test]
fn the_reduced_solve_lands_where_the_full_problem_does() {
    use levenberg_marquardt::LevenbergMarquardt;
    // PX4's recording and a simulated one: the ellipsoid handed to the solver whole (one row
    // per point) and through the reduced form (fit::ellipsoid) agree to 1e-9.
    let mut rng = StdRng::seed_from_u64(21);
    let truth = crate::calib::simulate::random_mag_truth(21);
    let n = Vector3::new(48.0 * 64f64.to_radians().cos(), 0.0, -48.0 * 64f64.to_radians().sin());
    let att: Vec<Rotation3<f64>> = (0..800).map(|_| random_rotation(&mut rng)).collect();
    for pts in [px4(), readings(&truth, n, &att, 0.1, &mut rng)] {
        let sphere = super::fit::sphere(&pts).expect("sphere");
        let reduced = super::fit::ellipsoid(&pts, &sphere).expect("ellipsoid");
        let start = [1.0, 1.0, 1.0, 0.0, 0.0, 0.0, sphere.offset[0], sphere.offset[1], sphere.offset[2]];
        let model = EllipsoidModel { points: &pts, radius: sphere.radius };
        let problem = crate::calib::lm::Problem::new(model, &start, (0..9).collect(), None);
        let (problem, report) = LevenbergMarquardt::new().with_patience(200).minimize(problem);
        assert!(report.termination.was_successful());
        let full = problem.full();
        let got = reduced.params.to_array();
        let scale = sphere.radius;
        for (k, &i) in [0, 1, 2, 3, 4, 5, 9, 10, 11].iter().enumerate() {
            let tol = if i >= 9 { 1e-9 * scale } else { 1e-9 };
            assert!((got[i] - full[k]).abs() < tol, "{}: reduced {} vs full {}", MAG_PARAM_NAMES[i], got[i], full[k]);
        }
    }
}
