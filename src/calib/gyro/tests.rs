//! The gyroscope's tests: the integrator against closed forms and RK4, the Jacobian
//! against numerics, and fits of simulated sessions.

use super::*;
use levenberg_marquardt::LeastSquaresProblem;

/// imu_tk's step (`quatIntegrationStepRK4`, then normalised), written as the
/// increment p with q_next = q ⊗ p: the reference the Magnus step is held against.
fn rk4_increment(w0: [f64; 3], w1: [f64; 3], dt: f64) -> [f64; 4] {
    let pure = |w: [f64; 3]| [0.0, w[0], w[1], w[2]];
    let w01: [f64; 3] = std::array::from_fn(|i| 0.5 * (w0[i] + w1[i]));
    let one = [1.0, 0.0, 0.0, 0.0];
    let add = |a: [f64; 4], b: [f64; 4], k: f64| -> [f64; 4] { std::array::from_fn(|i| a[i] + k * b[i]) };
    let half = |q: [f64; 4]| q.map(|v| 0.5 * v);
    let k1 = half(pure(w0));
    let k2 = half(qmul(add(one, k1, 0.5 * dt), pure(w01)));
    let k3 = half(qmul(add(one, k2, 0.5 * dt), pure(w01)));
    let k4 = half(qmul(add(one, k3, dt), pure(w1)));
    normalise(std::array::from_fn(|i| one[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])))
}

fn integrate_with(
    step: impl Fn([f64; 3], [f64; 3], f64) -> [f64; 4],
    w: &dyn Fn(f64) -> [f64; 3],
    dt: f64,
    n: usize,
) -> [f64; 4] {
    let mut q = [1.0, 0.0, 0.0, 0.0];
    for i in 0..n {
        q = qmul(q, step(w(i as f64 * dt), w((i + 1) as f64 * dt), dt));
    }
    q
}

/// The angle of the rotation between two unit quaternions, rad (atan2: exact near 0).
fn angle_between(a: [f64; 4], b: [f64; 4]) -> f64 {
    let d = qmul([a[0], -a[1], -a[2], -a[3]], b);
    2.0 * super::super::model::norm3([d[1], d[2], d[3]]).atan2(d[0].abs())
}

#[test]
fn rk4_and_magnus_match_a_constant_rate_rotation() {
    let w = [0.3, -0.8, 0.5];
    let (dt, n) = (0.01, 300);
    let nw = super::super::model::norm3(w);
    let th = nw * dt * n as f64;
    let exact =
        [(th / 2.0).cos(), w[0] / nw * (th / 2.0).sin(), w[1] / nw * (th / 2.0).sin(), w[2] / nw * (th / 2.0).sin()];
    let rk4 = integrate_with(rk4_increment, &|_| w, dt, n);
    let magnus = integrate_with(|a, b, h| exp_quat(magnus_step(a, b, h)), &|_| w, dt, n);
    assert!(angle_between(rk4, exact) < 1e-10, "RK4 off by {:e} rad", angle_between(rk4, exact));
    assert!(angle_between(magnus, exact) < 1e-12, "Magnus off by {:e} rad", angle_between(magnus, exact));
}

#[test]
fn magnus_is_as_accurate_as_rk4_on_a_coning_motion() {
    // R(t) = Rz(a t)·Rx(b t): body rate ω(t) = (b, a sin(bt), a cos(bt)), closed form.
    let (a, b) = (1.3, 2.1);
    let w = |t: f64| [b, a * (b * t).sin(), a * (b * t).cos()];
    let t_end = 3.0;
    let exact = qmul(
        [(a * t_end / 2.0).cos(), 0.0, 0.0, (a * t_end / 2.0).sin()],
        [(b * t_end / 2.0).cos(), (b * t_end / 2.0).sin(), 0.0, 0.0],
    );
    for rate in [100.0, 400.0] {
        let (dt, n) = (1.0 / rate, (t_end * rate) as usize);
        let q_rk4 = integrate_with(rk4_increment, &w, dt, n);
        let q_mag = integrate_with(|p, q, h| exp_quat(magnus_step(p, q, h)), &w, dt, n);
        let (e_rk4, e_mag) = (angle_between(q_rk4, exact), angle_between(q_mag, exact));
        // Both are limited alike by ω being taken as linear between samples (0.008° over
        // 3 s of coning at 100 Hz); the two integrators differ by far less than that.
        assert!(e_mag <= 1.001 * e_rk4 + 1e-12, "rate {rate}: Magnus {e_mag:e} rad, RK4 {e_rk4:e} rad");
        assert!(angle_between(q_rk4, q_mag) < 1e-3 * e_rk4, "rate {rate}: {:e} rad apart", angle_between(q_rk4, q_mag));
    }
}

#[test]
fn series_agree_with_the_functions_they_replace() {
    for th in [1e-9, 1e-4, 0.01, 0.05, 0.0999] {
        let phi = [th * 0.6, -th * 0.8, 0.0];
        let q = exp_quat(phi);
        let (s, c) = (0.5 * th).sin_cos();
        assert!((q[0] - c).abs() < 1e-16 && (q[1] - 0.6 * s).abs() < 1e-16, "θ = {th}");
        let j = right_jacobian(phi);
        let (a, b) = if th > 1e-3 {
            ((1.0 - th.cos()) / (th * th), (th - th.sin()) / th.powi(3))
        } else {
            (0.5 - th * th / 24.0, 1.0 / 6.0 - th * th / 120.0)
        };
        // J_r[0][1] = −a·[φ]×[0][1] + b·([φ]×²)[0][1] = −a·(−φz) + b·φx·φy.
        let want = a * phi[2] + b * phi[0] * phi[1];
        assert!((j[0][1] - want).abs() < 1e-12, "θ = {th}: {} vs {want}", j[0][1]);
    }
}

#[test]
fn model_inverts_its_forward_form() {
    let p = GyroParams::from_array([
        4778.0, 4765.0, 4774.0, 0.006, -0.0014, -0.053, -0.009, 0.025, 0.0027, 32777.0, 32459.0, 32511.0,
    ]);
    let w = [0.3, -1.2, 0.7];
    let back = p.apply(p.distort(w));
    for i in 0..3 {
        assert!((back[i] - w[i]).abs() < 1e-12);
    }
    let m = p.correction_matrix().unwrap();
    let raw = p.distort(w);
    let u = nalgebra::Vector3::new(raw[0] - p.bx, raw[1] - p.by, raw[2] - p.bz);
    assert!(((m * u)[1] - w[1]).abs() < 1e-12);
}

/// A synthetic turn sequence at 100 Hz about varied axes, raw = distort(ω), the true
/// end directions from the same integrator.
fn synthetic(truth: &GyroParams, n: usize, turns: usize) -> (Times, Vec<[f64; 3]>, Vec<Transition>) {
    let rate = 100.0;
    let axes =
        [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.6, 0.8, 0.0], [0.0, 0.6, -0.8], [0.57, -0.57, 0.59]];
    let (mut times, mut gyro, mut transitions) = (Times::new(), Vec::new(), Vec::new());
    let nu = super::super::model::norm3([0.1, 0.2, 0.97]);
    let mut u = [0.1 / nu, 0.2 / nu, 0.97 / nu];
    let mut i = 0usize;
    for (k, a) in axes.iter().cycle().take(turns).enumerate() {
        let na = super::super::model::norm3(*a);
        let start = i;
        let mut q = [1.0, 0.0, 0.0, 0.0];
        let mut prev: Option<[f64; 3]> = None;
        for s in 0..=n {
            let phase = s as f64 / n as f64;
            let mag = 2.0 * (std::f64::consts::PI * phase).sin().powi(2) * if k % 2 == 0 { 1.0 } else { -1.0 };
            let w = a.map(|v| v / na * mag);
            if let Some(p) = prev {
                q = qmul(q, exp_quat(magnus_step(p, w, 1.0 / rate)));
            }
            prev = Some(w);
            times.push(i as f64 / rate);
            gyro.push(truth.distort(w));
            i += 1;
        }
        let v = rotate_back(normalise(q), u);
        transitions.push(Transition { from: k, to: k + 1, u_from: u, u_to: v, start, end: i - 1 });
        u = v;
    }
    (times, gyro, transitions)
}

fn problem<'a>(
    t: &'a [Transition],
    times: &'a Times,
    gyro: &'a [[f64; 3]],
    start: GyroParams,
    n: usize,
) -> crate::calib::lm::Problem<'a, GyroModel<'a>> {
    let model = GyroModel::new(t, times, gyro);
    crate::calib::lm::Problem::new(model, &start.to_array(), (0..n).collect(), None)
}

#[test]
fn analytic_jacobian_matches_numerical_differentiation() {
    let truth = GyroParams::from_array([57.0, 58.0, 56.5, 0.01, -0.02, 0.015, 0.005, -0.01, 0.02, 0.3, -0.2, 0.1]);
    let (times, gyro, transitions) = synthetic(&truth, 20, 6);
    let start =
        GyroParams::from_array([57.2958, 57.0, 57.9, 0.002, 0.003, -0.004, 0.001, 0.0, -0.002, 0.25, -0.25, 0.05]);
    let mut p = problem(&transitions, &times, &gyro, start, N_GYRO);
    let analytic = p.jacobian().unwrap();
    let numeric = levenberg_marquardt::differentiate_numerically(&mut p).unwrap();
    for c in 0..N_GYRO {
        let scale = numeric.column(c).amax().max(1e-12);
        let diff = (analytic.column(c) - numeric.column(c)).amax();
        assert!(diff / scale < 1e-6, "column {c} ({}): relative difference {:e}", GYRO_PARAM_NAMES[c], diff / scale);
    }
}

#[test]
fn parabola_vertex_finds_the_lowest_point_or_says_there_is_none() {
    let f = |x: f64| 3.0 * (x - 0.37).powi(2) + 1.0;
    let v = parabola_vertex([0.2, 0.3, 0.5], [f(0.2), f(0.3), f(0.5)]).unwrap();
    assert!((v - 0.37).abs() < 1e-12, "{v}");
    // Kept within the three points.
    let v = parabola_vertex([0.0, 0.1, 0.2], [f(0.0), f(0.1), f(0.2)]).unwrap();
    assert_eq!(v, 0.2);
    // Opening downwards, or a straight line: no lowest point.
    assert_eq!(parabola_vertex([0.0, 1.0, 2.0], [1.0, 2.0, 1.0]), None);
    assert_eq!(parabola_vertex([0.0, 1.0, 2.0], [1.0, 2.0, 3.0]), None);
}

#[test]
fn noise_free_turns_recover_the_truth() {
    let truth = GyroParams::from_array([57.0, 58.0, 56.5, 0.01, -0.02, 0.015, 0.005, -0.01, 0.02, 0.3, -0.2, 0.1]);
    let (times, gyro, transitions) = synthetic(&truth, 150, 12);
    for n in [9, N_GYRO] {
        let start = GyroParams::nominal(57.2958, if n == 9 { truth.bias() } else { [0.0; 3] });
        let (p, report) = LevenbergMarquardt::new().minimize(problem(&transitions, &times, &gyro, start, n));
        assert!(report.termination.was_successful(), "{:?}", report.termination);
        let (got, want) = (gyro_params_of(&p.full()), truth.to_array());
        for i in 0..N_GYRO {
            let tol = if i < 3 { 1e-7 * want[i] } else { 1e-7 };
            assert!(
                (got[i] - want[i]).abs() < tol,
                "{n} parameters, {}: {} vs {}",
                GYRO_PARAM_NAMES[i],
                got[i],
                want[i]
            );
        }
    }
    let s = best_common_scale(&transitions, &times, &gyro, truth.bias()).unwrap();
    assert!((s / 57.2 - 1.0).abs() < 0.05, "{s}");
    assert_eq!(units_of_scale(s), GyroUnits::Deg);
}
