//! The gyroscope triad, calibrated from the turns between static poses (Tedaldi,
//! Pretto & Menegatti 2014; the method of imu_tk).
//!
//! # Model
//! ```text
//! ω = (K_g T_g)⁻¹ (ω_m − b_g)
//! K_g = diag(sx, sy, sz)                          input units per rad/s
//! T_g = [[ 1,    −a_yz,  a_zy],
//!        [ a_xz,  1,    −a_zx],
//!        [−a_xy,  a_yx,  1   ]]                   six small angles, rad
//! X_g = [sx, sy, sz, a_yz, a_zy, a_zx, a_xz, a_xy, a_yx, bx, by, bz]
//! ```
//! `T_g` is general (unit diagonal) because the gyroscope triad is aligned to the
//! accelerometer's frame, which is the body frame. `ω` is in rad/s; the biases are in
//! input units.
//!
//! # Residual
//! For consecutive static poses k, k+1 with unit "up" directions `u_k`, `u_{k+1}` from
//! the **calibrated** accelerometer means, the calibrated rate is integrated from the
//! last sample of pose k to the first of pose k+1 (fourth-order Runge–Kutta on the unit
//! quaternion, `q̇ = ½ q ⊗ (0, ω)`, ω linear between samples, `dt` from the time
//! stamps, renormalised every step) into the rotation `R_k` of body k+1 in body k; the
//! residual is `R_kᵀ u_k − u_{k+1}` (three components, dimensionless). Because each
//! step is `q ← q ⊗ p(ω_i, ω_{i+1}, dt)` with a unit increment `p`, the normalised RK4
//! step is written as that product (see [`rk4_increment`]).
//!
//! The Jacobian is forward-mode automatic differentiation ([`super::dual`]), exact to
//! rounding; it is checked against numerical differentiation in the tests.

use std::cell::Cell;

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::{DMatrix, DVector, Dyn, Matrix3, OMatrix, OVector, storage::Owned};
use serde::{Deserialize, Serialize};

use super::detect::Interval;
use super::dual::{Dual, Real};
use super::fit::{describe_termination, uncertainty};
use super::model::Params;
use super::recording::GyroUnits;

/// Number of gyroscope parameters.
pub const N_GYRO: usize = 12;

/// Parameter names in the order of X_g; keys in files and tables.
pub const GYRO_PARAM_NAMES: [&str; N_GYRO] =
    ["sx", "sy", "sz", "a_yz", "a_zy", "a_zx", "a_xz", "a_xy", "a_yx", "bx", "by", "bz"];

/// The twelve gyroscope parameters (also used for their 1σ, NaN as `null`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GyroParams {
    #[serde(with = "super::model::nan_as_null")]
    pub sx: f64,
    #[serde(with = "super::model::nan_as_null")]
    pub sy: f64,
    #[serde(with = "super::model::nan_as_null")]
    pub sz: f64,
    #[serde(with = "super::model::nan_as_null")]
    pub a_yz: f64,
    #[serde(with = "super::model::nan_as_null")]
    pub a_zy: f64,
    #[serde(with = "super::model::nan_as_null")]
    pub a_zx: f64,
    #[serde(with = "super::model::nan_as_null")]
    pub a_xz: f64,
    #[serde(with = "super::model::nan_as_null")]
    pub a_xy: f64,
    #[serde(with = "super::model::nan_as_null")]
    pub a_yx: f64,
    #[serde(with = "super::model::nan_as_null")]
    pub bx: f64,
    #[serde(with = "super::model::nan_as_null")]
    pub by: f64,
    #[serde(with = "super::model::nan_as_null")]
    pub bz: f64,
}

impl GyroParams {
    /// From X_g in the order of [`GYRO_PARAM_NAMES`].
    pub fn from_array(x: [f64; N_GYRO]) -> Self {
        let [sx, sy, sz, a_yz, a_zy, a_zx, a_xz, a_xy, a_yx, bx, by, bz] = x;
        Self { sx, sy, sz, a_yz, a_zy, a_zx, a_xz, a_xy, a_yx, bx, by, bz }
    }

    /// X_g in the order of [`GYRO_PARAM_NAMES`].
    pub fn to_array(&self) -> [f64; N_GYRO] {
        [
            self.sx, self.sy, self.sz, self.a_yz, self.a_zy, self.a_zx, self.a_xz, self.a_xy, self.a_yx, self.bx,
            self.by, self.bz,
        ]
    }

    /// Equal scales, no misalignment, the given bias.
    pub fn nominal(scale: f64, bias: [f64; 3]) -> Self {
        Self::from_array([scale, scale, scale, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, bias[0], bias[1], bias[2]])
    }

    /// The bias vector (input units).
    pub fn bias(&self) -> [f64; 3] {
        [self.bx, self.by, self.bz]
    }

    /// K_g T_g.
    pub fn kt_matrix(&self) -> Matrix3<f64> {
        let m = kt(&self.to_array());
        Matrix3::from_fn(|r, c| m[r][c])
    }

    /// (K_g T_g)⁻¹, the matrix a firmware applies to `ω_m − b`; `None` when singular.
    pub fn correction_matrix(&self) -> Option<Matrix3<f64>> {
        self.kt_matrix().try_inverse()
    }

    /// The calibrated rate (rad/s) of one raw reading.
    pub fn apply(&self, raw: [f64; 3]) -> [f64; 3] {
        let x = self.to_array();
        let Some(m) = inverse3(&kt(&x)) else { return [f64::NAN; 3] };
        calibrate(&m, &[x[9], x[10], x[11]], raw)
    }

    /// The forward model: the raw reading of a true rate ω (rad/s), `K T ω + b`.
    pub fn distort(&self, w: [f64; 3]) -> [f64; 3] {
        let m = kt(&self.to_array());
        std::array::from_fn(|r| m[r][0] * w[0] + m[r][1] * w[1] + m[r][2] * w[2] + self.bias()[r])
    }
}

/// K T for parameters in the order of X_g.
fn kt<T: Real>(x: &[T; N_GYRO]) -> [[T; 3]; 3] {
    let one = T::c(1.0);
    let t = [[one, -x[3], x[4]], [x[6], one, -x[5]], [-x[7], x[8], one]];
    std::array::from_fn(|r| std::array::from_fn(|c| x[r] * t[r][c]))
}

/// The inverse of a 3×3 matrix by cofactors; `None` when the determinant is zero.
fn inverse3<T: Real>(a: &[[T; 3]; 3]) -> Option<[[T; 3]; 3]> {
    let c = |r0: usize, r1: usize, c0: usize, c1: usize| a[r0][c0] * a[r1][c1] - a[r0][c1] * a[r1][c0];
    let cof = [
        [c(1, 2, 1, 2), -c(1, 2, 0, 2), c(1, 2, 0, 1)],
        [-c(0, 2, 1, 2), c(0, 2, 0, 2), -c(0, 2, 0, 1)],
        [c(0, 1, 1, 2), -c(0, 1, 0, 2), c(0, 1, 0, 1)],
    ];
    let det = a[0][0] * cof[0][0] + a[0][1] * cof[0][1] + a[0][2] * cof[0][2];
    if det.value() == 0.0 || !det.value().is_finite() {
        return None;
    }
    // inverse = adjugate / det, adjugate = cofactorᵀ.
    Some(std::array::from_fn(|r| std::array::from_fn(|col| cof[col][r] / det)))
}

fn calibrate<T: Real>(m: &[[T; 3]; 3], b: &[T; 3], raw: [f64; 3]) -> [T; 3] {
    let u = [T::c(raw[0]) - b[0], T::c(raw[1]) - b[1], T::c(raw[2]) - b[2]];
    std::array::from_fn(|r| m[r][0] * u[0] + m[r][1] * u[1] + m[r][2] * u[2])
}

/// Hamilton product a ⊗ b of quaternions (w, x, y, z).
#[inline]
fn qmul<T: Real>(a: [T; 4], b: [T; 4]) -> [T; 4] {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

/// a ⊗ (0, w) · k, a quaternion times a pure one, scaled.
#[inline]
fn qmul_pure<T: Real>(a: [T; 4], w: [T; 3], k: f64) -> [T; 4] {
    [
        (-(a[1] * w[0]) - a[2] * w[1] - a[3] * w[2]).scale(k),
        (a[0] * w[0] + a[2] * w[2] - a[3] * w[1]).scale(k),
        (a[0] * w[1] - a[1] * w[2] + a[3] * w[0]).scale(k),
        (a[0] * w[2] + a[1] * w[1] - a[2] * w[0]).scale(k),
    ]
}

fn normalise<T: Real>(q: [T; 4]) -> [T; 4] {
    let inv = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).inv_sqrt();
    q.map(|v| v * inv)
}

/// One normalised RK4 step of `q̇ = ½ q ⊗ (0, ω)` from ω0 to ω1 over `dt` (ω linear in
/// between), as the unit increment `p` with `q_next = q ⊗ p`. Equal to imu_tk's
/// `quatIntegrationStepRK4` followed by its normalisation: every RK4 stage is `q` times
/// something on the right, and ‖q ⊗ p‖ = ‖q‖‖p‖.
pub fn rk4_increment<T: Real>(w0: [T; 3], w1: [T; 3], dt: f64) -> [T; 4] {
    let one = [T::c(1.0), T::c(0.0), T::c(0.0), T::c(0.0)];
    let w01: [T; 3] = std::array::from_fn(|i| (w0[i] + w1[i]).scale(0.5));
    let k1 = [T::c(0.0), w0[0].scale(0.5), w0[1].scale(0.5), w0[2].scale(0.5)];
    let add = |a: [T; 4], b: [T; 4], k: f64| -> [T; 4] { std::array::from_fn(|i| a[i] + b[i].scale(k)) };
    let k2 = qmul_pure(add(one, k1, 0.5 * dt), w01, 0.5);
    let k3 = qmul_pure(add(one, k2, 0.5 * dt), w01, 0.5);
    let k4 = qmul_pure(add(one, k3, dt), w1, 0.5);
    let p: [T; 4] = std::array::from_fn(|i| one[i] + (k1[i] + k4[i]).scale(dt / 6.0) + (k2[i] + k3[i]).scale(dt / 3.0));
    normalise(p)
}

/// Integrate the calibrated rate over samples `start..=end`: the rotation of the body at
/// `end` in the body at `start`, as a unit quaternion.
fn integrate<T: Real>(
    m: &[[T; 3]; 3],
    b: &[T; 3],
    times: &[f64],
    gyro: &[[f64; 3]],
    start: usize,
    end: usize,
    stride: usize,
) -> [T; 4] {
    let mut q = [T::c(1.0), T::c(0.0), T::c(0.0), T::c(0.0)];
    let (Some(&g0), true) = (gyro.get(start), end < gyro.len().min(times.len())) else { return q };
    let mut w0 = calibrate(m, b, g0);
    let mut i = start;
    while i < end {
        let j = (i + stride.max(1)).min(end);
        let w1 = calibrate(m, b, gyro[j]);
        q = qmul(q, rk4_increment(w0, w1, times[j] - times[i]));
        w0 = w1;
        i = j;
    }
    normalise(q)
}

/// R(q)ᵀ u for a unit quaternion (w, x, y, z).
fn rotate_back<T: Real>(q: [T; 4], u: [f64; 3]) -> [T; 3] {
    let [w, x, y, z] = q;
    let two = |v: T| v.scale(2.0);
    let one = T::c(1.0);
    let r = [
        [one - two(y * y + z * z), two(x * y - w * z), two(x * z + w * y)],
        [two(x * y + w * z), one - two(x * x + z * z), two(y * z - w * x)],
        [two(x * z - w * y), two(y * z + w * x), one - two(x * x + y * y)],
    ];
    std::array::from_fn(|c| r[0][c].scale(u[0]) + r[1][c].scale(u[1]) + r[2][c].scale(u[2]))
}

/// One turn between consecutive static poses.
#[derive(Debug, Clone, PartialEq)]
pub struct Transition {
    /// Poses (0-based) before and after.
    pub from: usize,
    pub to: usize,
    /// Unit up-directions of the two poses from the calibrated accelerometer (sensor frame).
    pub u_from: [f64; 3],
    pub u_to: [f64; 3],
    /// Gyroscope samples integrated: `start..=end`.
    pub start: usize,
    pub end: usize,
}

/// The transitions between consecutive intervals, mapped onto the gyroscope's time line.
/// Returns them and the number left out because the gyroscope does not cover them.
pub fn transitions(
    acc: &Params,
    intervals: &[Interval],
    acc_times: &[f64],
    gyro_times: &[f64],
    shared_time_line: bool,
) -> (Vec<Transition>, usize) {
    let mut out = Vec::new();
    let mut left_out = 0;
    let unit = |m: [f64; 3]| super::plan::normalize(acc.apply(m));
    for (k, pair) in intervals.windows(2).enumerate() {
        let [a, b] = pair else { continue };
        let (start, end) = if shared_time_line {
            (a.end_index, b.start_index)
        } else {
            let (t0, t1) = (
                acc_times.get(a.end_index).copied().unwrap_or(a.t_end),
                acc_times.get(b.start_index).copied().unwrap_or(b.t_start),
            );
            let first_after = gyro_times.partition_point(|&t| t < t1);
            let last_before = gyro_times.partition_point(|&t| t <= t0);
            if last_before == 0 || first_after >= gyro_times.len() {
                left_out += 1;
                continue;
            }
            (last_before - 1, first_after)
        };
        if end <= start || end >= gyro_times.len() {
            left_out += 1;
            continue;
        }
        out.push(Transition { from: k, to: k + 1, u_from: unit(a.mean), u_to: unit(b.mean), start, end });
    }
    (out, left_out)
}

/// The residual `Rᵀ u_from − u_to` of one transition for parameters X_g.
fn residual<T: Real>(
    x: &[T; N_GYRO],
    m: &[[T; 3]; 3],
    tr: &Transition,
    times: &[f64],
    gyro: &[[f64; 3]],
    stride: usize,
) -> [T; 3] {
    let b = [x[9], x[10], x[11]];
    let q = integrate(m, &b, times, gyro, tr.start, tr.end, stride);
    let v = rotate_back(q, tr.u_from);
    [v[0] - T::c(tr.u_to[0]), v[1] - T::c(tr.u_to[1]), v[2] - T::c(tr.u_to[2])]
}

/// The angle (degrees) between the integrated and the observed direction after a turn,
/// and the angle turned (degrees), for parameters `p`.
pub fn transition_angles(p: &GyroParams, tr: &Transition, times: &[f64], gyro: &[[f64; 3]]) -> (f64, f64) {
    let x = p.to_array();
    let Some(m) = inverse3(&kt(&x)) else { return (f64::NAN, f64::NAN) };
    let q = integrate(&m, &[x[9], x[10], x[11]], times, gyro, tr.start, tr.end, 1);
    let v = rotate_back(q, tr.u_from);
    let c = [
        v[1] * tr.u_to[2] - v[2] * tr.u_to[1],
        v[2] * tr.u_to[0] - v[0] * tr.u_to[2],
        v[0] * tr.u_to[1] - v[1] * tr.u_to[0],
    ];
    let dot = v[0] * tr.u_to[0] + v[1] * tr.u_to[1] + v[2] * tr.u_to[2];
    let err = super::model::norm3(c).atan2(dot).to_degrees();
    let turned = 2.0 * super::model::norm3([q[1], q[2], q[3]]).atan2(q[0].abs()).to_degrees();
    (err, turned)
}

/// The whole cost ½·Σ‖r‖²… as Σ‖r‖² (dimensionless) for parameters `p`, every `stride`-th sample.
pub fn cost(p: &GyroParams, transitions: &[Transition], times: &[f64], gyro: &[[f64; 3]], stride: usize) -> f64 {
    let x = p.to_array();
    let Some(m) = inverse3(&kt(&x)) else { return f64::INFINITY };
    transitions.iter().map(|tr| residual(&x, &m, tr, times, gyro, stride).iter().map(|r| r * r).sum::<f64>()).sum()
}

/// Where the gyroscope bias comes from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum GyroBiasSource {
    /// Mean over the initial still interval (imu_tk's way).
    InitialStill { seconds: f64, samples: usize },
    /// Mean over every static pose (the start was not still).
    StaticPoses { poses: usize, samples: usize },
    /// Estimated in the fit with the other nine parameters.
    Fitted,
}

impl GyroBiasSource {
    /// In words.
    pub fn describe(&self) -> String {
        match self {
            GyroBiasSource::InitialStill { seconds, samples } => {
                format!("mean of the first {seconds:.1} s (still start, {samples} samples)")
            }
            GyroBiasSource::StaticPoses { poses, samples } => {
                format!("mean over the {poses} static poses ({samples} samples)")
            }
            GyroBiasSource::Fitted => "estimated in the fit".into(),
        }
    }
}

/// How the bias is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GyroBiasMode {
    /// The initial still interval when the start is still, else the static poses.
    #[default]
    Auto,
    /// The initial interval, even when it was not still (with a warning).
    Initial,
    /// The mean over the static poses.
    Poses,
    /// Fitted (12 parameters), starting from the static poses' mean.
    Fit,
}

/// Settings of the gyroscope calibration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GyroOptions {
    pub bias: GyroBiasMode,
    /// Length of the initial interval, s (as for the accelerometer's noise level).
    pub init_static_s: f64,
    /// Whether the accelerometer found the start still.
    pub start_is_still: bool,
}

/// Why the gyroscope could not be calibrated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GyroError {
    #[error(
        "{found} turns between static poses, but the gyroscope's {params} parameters need at least {need}: capture more orientations"
    )]
    TooFewTransitions { found: usize, params: usize, need: usize },
    #[error("the gyroscope file does not cover any turn between the static poses")]
    NoOverlap,
    #[error("a gyroscope reading is not a finite number (sample {0})")]
    NonFinite(usize),
    #[error("the gyroscope fit did not converge: {0}")]
    Failed(String),
    #[error("the gyroscope fit was cancelled")]
    Cancelled,
}

/// One transition in the result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TransitionRecord {
    /// Poses, 1-based as in the pose table.
    pub from: usize,
    pub to: usize,
    /// Gyroscope samples integrated.
    pub samples: usize,
    /// Angle turned, degrees (calibrated).
    pub angle_deg: f64,
    /// Direction error after the turn with the starting parameters and with the fit, degrees.
    pub residual_before_deg: f64,
    pub residual_deg: f64,
}

/// The result of a gyroscope calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct GyroCalibration {
    pub params: GyroParams,
    /// 1σ in the order of X_g (NaN: held, not estimated).
    pub sigma: [f64; N_GYRO],
    pub correlation: [[f64; N_GYRO]; N_GYRO],
    pub units: GyroUnits,
    pub bias_source: GyroBiasSource,
    /// Σ‖r‖² at the solution (dimensionless) and its variance per residual component.
    pub cost: f64,
    pub residual_variance: f64,
    pub iterations: usize,
    pub evaluations: usize,
    pub termination: String,
    pub condition: f64,
    pub transitions: Vec<TransitionRecord>,
    /// Plain-word observability and quality warnings.
    pub warnings: Vec<String>,
    /// How the result was reached (units guessed, bias chosen).
    pub notices: Vec<String>,
}

impl GyroCalibration {
    /// RMS of the per-transition direction errors, degrees (before, after).
    pub fn rms_deg(&self) -> (f64, f64) {
        let b: Vec<f64> = self.transitions.iter().map(|t| t.residual_before_deg).collect();
        let a: Vec<f64> = self.transitions.iter().map(|t| t.residual_deg).collect();
        (super::fit::rms(&b), super::fit::rms(&a))
    }
}

/// The LM problem over the active parameters.
struct GyroProblem<'a> {
    transitions: &'a [Transition],
    times: &'a [f64],
    gyro: &'a [[f64; 3]],
    full: [f64; N_GYRO],
    active: Vec<usize>,
    x: DVector<f64>,
    jacobian_calls: Cell<usize>,
    cancelled: Cell<bool>,
    progress: Option<&'a dyn Fn(usize, f64) -> bool>,
}

impl GyroProblem<'_> {
    fn full_params(&self) -> [f64; N_GYRO] {
        let mut a = self.full;
        for (k, &i) in self.active.iter().enumerate() {
            a[i] = self.x[k];
        }
        a
    }

    /// The full 12-column Jacobian and the cost, by forward-mode differentiation.
    fn full_jacobian(&self) -> Option<(DMatrix<f64>, f64)> {
        let x = self.full_params();
        let xd: [Dual<N_GYRO>; N_GYRO] = std::array::from_fn(|i| Dual::var(x[i], i));
        let m = inverse3(&kt(&xd))?;
        let rows = self.transitions.len() * 3;
        let parts = parallel_map(self.transitions, |tr| residual(&xd, &m, tr, self.times, self.gyro, 1));
        let mut j = DMatrix::<f64>::zeros(rows, N_GYRO);
        let mut cost = 0.0;
        for (k, r) in parts.iter().enumerate() {
            for (c, v) in r.iter().enumerate() {
                cost += v.v * v.v;
                for p in 0..N_GYRO {
                    j[(3 * k + c, p)] = v.d[p];
                }
            }
        }
        Some((j, cost))
    }
}

/// Map over transitions on every core (they are independent), keeping the order.
fn parallel_map<R: Send>(items: &[Transition], f: impl Fn(&Transition) -> R + Sync) -> Vec<R> {
    let threads = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1).min(8);
    if threads < 2 || items.len() < 8 {
        return items.iter().map(&f).collect();
    }
    let per = items.len().div_ceil(threads);
    std::thread::scope(|s| {
        let f = &f;
        let handles: Vec<_> = items[per..]
            .chunks(per)
            .map(|c| {
                std::thread::Builder::new()
                    .name("plumb-gyro".into())
                    .spawn_scoped(s, move || c.iter().map(f).collect::<Vec<R>>())
            })
            .collect();
        let mut out: Vec<R> = items[..per].iter().map(f).collect();
        for (h, c) in handles.into_iter().zip(items[per..].chunks(per)) {
            match h.ok().and_then(|h| h.join().ok()) {
                Some(v) => out.extend(v),
                None => out.extend(c.iter().map(f)),
            }
        }
        out
    })
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for GyroProblem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        self.x.copy_from(x);
    }

    fn params(&self) -> DVector<f64> {
        self.x.clone()
    }

    fn residuals(&self) -> Option<OVector<f64, Dyn>> {
        let x = self.full_params();
        let m = inverse3(&kt(&x))?;
        let parts = parallel_map(self.transitions, |tr| residual(&x, &m, tr, self.times, self.gyro, 1));
        Some(OVector::<f64, Dyn>::from_iterator(parts.len() * 3, parts.into_iter().flatten()))
    }

    fn jacobian(&self) -> Option<OMatrix<f64, Dyn, Dyn>> {
        let n = self.jacobian_calls.get() + 1;
        self.jacobian_calls.set(n);
        let (full, cost) = self.full_jacobian()?;
        if let Some(progress) = self.progress
            && !progress(n, cost)
        {
            self.cancelled.set(true);
            return None;
        }
        Some(full.select_columns(&self.active))
    }
}

/// Mean of `gyro` over samples whose time lies in `[t0, t1]`.
fn mean_between(times: &[f64], gyro: &[[f64; 3]], t0: f64, t1: f64) -> ([f64; 3], usize) {
    let a = times.partition_point(|&t| t < t0);
    let b = times.partition_point(|&t| t <= t1);
    let slice = gyro.get(a..b.max(a)).unwrap_or(&[]);
    let mut s = [0.0; 3];
    for v in slice {
        for i in 0..3 {
            s[i] += v[i];
        }
    }
    let n = slice.len().max(1) as f64;
    (s.map(|v| v / n), slice.len())
}

/// The common scale (input units per rad/s) that best explains the turns, by a search
/// over a log grid then golden-section refinement, on every 4th sample. `None` when the
/// turns are too small to tell.
pub fn best_common_scale(transitions: &[Transition], times: &[f64], gyro: &[[f64; 3]], bias: [f64; 3]) -> Option<f64> {
    let f = |log_s: f64| cost(&GyroParams::nominal(10f64.powf(log_s), bias), transitions, times, gyro, 4);
    // Grid over 1e-2 … 1e6 input units per rad/s, 6 points per decade.
    let grid: Vec<(f64, f64)> = (0..=48).map(|i| -2.0 + i as f64 / 6.0).map(|l| (l, f(l))).collect();
    let (best, _) = grid.iter().enumerate().min_by(|a, b| a.1.1.total_cmp(&b.1.1))?;
    let (mut lo, mut hi) = (grid[best.saturating_sub(1)].0, grid[(best + 1).min(grid.len() - 1)].0);
    let phi = (5f64.sqrt() - 1.0) / 2.0;
    let (mut c, mut d) = (hi - phi * (hi - lo), lo + phi * (hi - lo));
    let (mut fc, mut fd) = (f(c), f(d));
    for _ in 0..24 {
        if fc < fd {
            hi = d;
            d = c;
            fd = fc;
            c = hi - phi * (hi - lo);
            fc = f(c);
        } else {
            lo = c;
            c = d;
            fc = fd;
            d = lo + phi * (hi - lo);
            fd = f(d);
        }
    }
    let s = 10f64.powf(0.5 * (lo + hi));
    // A flat cost (no turns) leaves nothing to tell.
    let worst = grid.iter().map(|g| g.1).fold(0.0, f64::max);
    (s.is_finite() && f(0.5 * (lo + hi)) < 0.5 * worst).then_some(s)
}

/// Units a common scale points to.
pub fn units_of_scale(s: f64) -> GyroUnits {
    if (0.75..=1.33).contains(&s) {
        GyroUnits::Rad
    } else if (0.75 * 57.2958..=1.33 * 57.2958).contains(&s) {
        GyroUnits::Deg
    } else {
        GyroUnits::Raw
    }
}

/// Calibrate the gyroscope from the turns between the accelerometer's static poses.
/// `acc` is the accelerometer calibration (its poses give the directions); `intervals`
/// index `acc_times`; the gyroscope has its own `gyro_times` (the same slice when shared).
#[allow(clippy::too_many_arguments)]
pub fn calibrate_gyro(
    acc: &Params,
    intervals: &[Interval],
    acc_times: &[f64],
    gyro_times: &[f64],
    gyro: &[[f64; 3]],
    units: Option<GyroUnits>,
    options: &GyroOptions,
    progress: Option<&dyn Fn(usize, f64) -> bool>,
) -> Result<GyroCalibration, GyroError> {
    if let Some(i) = gyro.iter().position(|v| v.iter().any(|x| !x.is_finite())) {
        return Err(GyroError::NonFinite(i));
    }
    let shared = std::ptr::eq(acc_times, gyro_times) || acc_times == gyro_times;
    let (transitions, left_out) = transitions(acc, intervals, acc_times, gyro_times, shared);
    let mut notices = Vec::new();
    if transitions.is_empty() && left_out > 0 {
        return Err(GyroError::NoOverlap);
    }
    if left_out > 0 {
        notices.push(format!("{left_out} turn(s) lie outside the gyroscope's time line and are left out"));
    }
    let fit_bias = options.bias == GyroBiasMode::Fit;
    let n_params: usize = if fit_bias { 12 } else { 9 };
    // Three residual components per turn, but only two are independent (unit vectors).
    let need = n_params.div_ceil(2) + 1;
    if transitions.len() < need {
        return Err(GyroError::TooFewTransitions { found: transitions.len(), params: n_params, need });
    }
    let t0 = gyro_times.first().copied().unwrap_or(0.0);
    let poses_mean = || {
        let mut s = [0.0; 3];
        let mut n = 0;
        for iv in intervals {
            let t = |i: usize, d: f64| acc_times.get(i).copied().unwrap_or(d);
            let (m, k) = mean_between(gyro_times, gyro, t(iv.start_index, iv.t_start), t(iv.end_index, iv.t_end));
            for a in 0..3 {
                s[a] += m[a] * k as f64;
            }
            n += k;
        }
        (s.map(|v| v / n.max(1) as f64), n)
    };
    let mut warnings = Vec::new();
    let (bias, bias_source) = match (options.bias, options.start_is_still) {
        (GyroBiasMode::Auto, true) | (GyroBiasMode::Initial, _) => {
            let (m, k) = mean_between(gyro_times, gyro, t0, t0 + options.init_static_s);
            if !options.start_is_still {
                warnings.push(format!(
                    "the recording does not start still, yet the gyroscope bias is the mean of its first {:.1} s: use --gyro-bias poses or fit",
                    options.init_static_s
                ));
            }
            (m, GyroBiasSource::InitialStill { seconds: options.init_static_s, samples: k })
        }
        (GyroBiasMode::Auto, false) | (GyroBiasMode::Poses, _) => {
            let (m, k) = poses_mean();
            if options.bias == GyroBiasMode::Auto {
                notices.push(
                    "the recording does not start still: the gyroscope bias is the mean over the static poses".into(),
                );
            }
            (m, GyroBiasSource::StaticPoses { poses: intervals.len(), samples: k })
        }
        (GyroBiasMode::Fit, _) => (poses_mean().0, GyroBiasSource::Fitted),
    };
    let scale = match units.and_then(GyroUnits::per_rad_s) {
        Some(s) => s,
        None => {
            let s = best_common_scale(&transitions, gyro_times, gyro, bias).ok_or_else(|| {
                GyroError::Failed("the turns between poses are too small to tell the gyroscope's scale".into())
            })?;
            if units.is_none() {
                notices.push(format!(
                    "gyroscope units taken as {} (the turns fit best with {s:.4} input units per rad/s); set --gyro-units to override",
                    units_of_scale(s).label()
                ));
            }
            s
        }
    };
    let units = units.unwrap_or_else(|| units_of_scale(scale));
    let start = GyroParams::nominal(scale, bias);
    let active: Vec<usize> = (0..n_params).collect();
    let full = start.to_array();
    let problem = GyroProblem {
        transitions: &transitions,
        times: gyro_times,
        gyro,
        x: DVector::from_iterator(active.len(), active.iter().map(|&i| full[i])),
        full,
        active,
        jacobian_calls: Cell::new(0),
        cancelled: Cell::new(false),
        progress,
    };
    let (problem, report) = LevenbergMarquardt::new().with_patience(200).minimize(problem);
    if problem.cancelled.get() {
        return Err(GyroError::Cancelled);
    }
    let termination = describe_termination(&report.termination);
    if !report.termination.was_successful() {
        return Err(GyroError::Failed(termination));
    }
    let params = GyroParams::from_array(problem.full_params());
    if params.to_array().iter().any(|v| !v.is_finite()) || params.correction_matrix().is_none() {
        return Err(GyroError::Failed("the solution is not finite".into()));
    }
    let (jac, cost) = problem.full_jacobian().ok_or_else(|| GyroError::Failed("the solution is singular".into()))?;
    let dof = (2 * transitions.len()).saturating_sub(n_params);
    let residual_variance = if dof > 0 { cost / dof as f64 } else { f64::NAN };
    let (sigma, correlation, condition) = uncertainty::<N_GYRO>(&jac, &problem.active, residual_variance);
    let records: Vec<TransitionRecord> = transitions
        .iter()
        .map(|tr| {
            let (before, _) = transition_angles(&start, tr, gyro_times, gyro);
            let (after, angle) = transition_angles(&params, tr, gyro_times, gyro);
            TransitionRecord {
                from: tr.from + 1,
                to: tr.to + 1,
                samples: tr.end - tr.start + 1,
                angle_deg: angle,
                residual_before_deg: before,
                residual_deg: after,
            }
        })
        .collect();
    let mut out = GyroCalibration {
        params,
        sigma,
        correlation,
        units,
        bias_source,
        cost,
        residual_variance,
        iterations: problem.jacobian_calls.get(),
        evaluations: report.number_of_evaluations,
        termination,
        condition,
        transitions: records,
        warnings,
        notices,
    };
    out.warnings.extend(observability_warnings(&out, &transitions, gyro_times, gyro, n_params));
    Ok(out)
}

/// Relative 1σ above which a gyroscope scale counts as poorly determined.
pub const GYRO_SCALE_REL_SIGMA_LIMIT: f64 = 5e-3;
/// 1σ (rad) above which a gyroscope misalignment counts as poorly determined (≈ 0.3°).
pub const GYRO_MISALIGNMENT_SIGMA_LIMIT_RAD: f64 = 5e-3;
/// The largest turn about an axis must exceed this for its scale to be seen, degrees.
pub const MIN_TURN_DEG: f64 = 30.0;

fn observability_warnings(
    c: &GyroCalibration,
    transitions: &[Transition],
    times: &[f64],
    gyro: &[[f64; 3]],
    n_params: usize,
) -> Vec<String> {
    let mut w = Vec::new();
    let axis = ['x', 'y', 'z'];
    let p = c.params.to_array();
    // The largest turn about each axis, from the calibrated rates.
    let mut max_turn = [0.0f64; 3];
    let mut axes: Vec<[f64; 3]> = Vec::new();
    for tr in transitions {
        let mut acc = [0.0; 3];
        for i in tr.start..tr.end.min(gyro.len().saturating_sub(1)) {
            let wv = c.params.apply(gyro[i]);
            let dt = times.get(i + 1).copied().unwrap_or(0.0) - times.get(i).copied().unwrap_or(0.0);
            for a in 0..3 {
                acc[a] += wv[a] * dt;
            }
        }
        for a in 0..3 {
            max_turn[a] = max_turn[a].max(acc[a].abs().to_degrees());
        }
        let n = super::model::norm3(acc);
        if n.to_degrees() > 10.0 {
            axes.push(acc.map(|v| v / n));
        }
    }
    for a in 0..3 {
        let rel = c.sigma[a] / p[a].abs();
        if max_turn[a] < MIN_TURN_DEG {
            w.push(format!(
                "gyro {} scale poorly determined: no turn about {} over {MIN_TURN_DEG:.0}° (largest {:.0}°)",
                axis[a], axis[a], max_turn[a]
            ));
        } else if !(rel < GYRO_SCALE_REL_SIGMA_LIMIT) {
            w.push(format!("gyro {} scale poorly determined: 1σ is {:.2} % of it", axis[a], 100.0 * rel));
        }
    }
    for i in 3..9 {
        if !(c.sigma[i] < GYRO_MISALIGNMENT_SIGMA_LIMIT_RAD) {
            w.push(format!(
                "gyro misalignment {} poorly determined: 1σ {:.2} mrad",
                GYRO_PARAM_NAMES[i],
                1e3 * c.sigma[i]
            ));
        }
    }
    let independent = (0..axes.len()).any(|i| {
        (i + 1..axes.len()).any(|j| {
            (j + 1..axes.len()).any(|k| {
                let (a, b, d) = (axes[i], axes[j], axes[k]);
                let cross = [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
                (cross[0] * d[0] + cross[1] * d[1] + cross[2] * d[2]).abs() > 0.3
            })
        })
    });
    if !independent {
        w.push(format!(
            "the {} turns do not span three independent rotation axes: the gyroscope's {n_params} parameters are not all determined; turn about x, y and z",
            transitions.len()
        ));
    }
    // Saturation: a turn where some axis sits at its largest raw value seen for 3 samples or more.
    let mut hi = [f64::NEG_INFINITY; 3];
    let mut lo = [f64::INFINITY; 3];
    for v in gyro {
        for a in 0..3 {
            hi[a] = hi[a].max(v[a]);
            lo[a] = lo[a].min(v[a]);
        }
    }
    let b = c.params.bias();
    for tr in transitions {
        for a in 0..3 {
            let near = |x: f64| {
                let top = hi[a] - b[a];
                let bottom = b[a] - lo[a];
                (top > 0.0 && x - b[a] >= 0.99 * top) || (bottom > 0.0 && b[a] - x >= 0.99 * bottom)
            };
            let mut run = 0;
            let mut longest = 0;
            for v in gyro.get(tr.start..=tr.end).unwrap_or(&[]) {
                run = if near(v[a]) { run + 1 } else { 0 };
                longest = longest.max(run);
            }
            if longest >= 3 {
                w.push(format!(
                    "gyro {} may saturate in the turn from pose {} to {} ({longest} samples at its extreme): turn more slowly",
                    axis[a],
                    tr.from + 1,
                    tr.to + 1
                ));
            }
        }
    }
    if let Some(s) = c.units.per_rad_s() {
        for a in 0..3 {
            if (p[a] / s - 1.0).abs() > 0.2 {
                let likely = units_of_scale(p[a]);
                w.push(format!(
                    "gyro {} scale {:.4} is far from the {s:.4} that {} imply: are the gyroscope units right? (the data look like {})",
                    axis[a],
                    p[a],
                    c.units.label(),
                    likely.label()
                ));
                break;
            }
        }
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rk4_matches_a_constant_rate_rotation() {
        // A constant rate about a fixed axis: exactly exp(½ θ n).
        let w = [0.3, -0.8, 0.5];
        let dt = 0.01;
        let steps = 300;
        let mut q = [1.0, 0.0, 0.0, 0.0];
        for _ in 0..steps {
            q = qmul(q, rk4_increment(w, w, dt));
        }
        let n = super::super::model::norm3(w);
        let th = n * dt * steps as f64;
        let exact =
            [(th / 2.0).cos(), w[0] / n * (th / 2.0).sin(), w[1] / n * (th / 2.0).sin(), w[2] / n * (th / 2.0).sin()];
        for i in 0..4 {
            assert!((q[i] - exact[i]).abs() < 1e-10, "{q:?} vs {exact:?}");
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

    /// A synthetic turn sequence: rotations about varied axes at 100 Hz, raw = distort(ω).
    fn synthetic(truth: &GyroParams, n: usize, turns: usize) -> (Vec<f64>, Vec<[f64; 3]>, Vec<Transition>) {
        let rate = 100.0;
        let axes =
            [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.6, 0.8, 0.0], [0.0, 0.6, -0.8], [0.57, -0.57, 0.59]];
        let mut times = Vec::new();
        let mut gyro = Vec::new();
        let mut transitions = Vec::new();
        let mut u = [0.1, 0.2, 0.97];
        let nu = super::super::model::norm3(u);
        u = u.map(|v| v / nu);
        let mut i = 0usize;
        for (k, a) in axes.iter().cycle().take(turns).enumerate() {
            let na = super::super::model::norm3(*a);
            let a = a.map(|v| v / na);
            let start = i;
            // A turn of n samples with a smooth rate profile, peak 2 rad/s.
            let mut q = [1.0, 0.0, 0.0, 0.0];
            let mut prev: Option<[f64; 3]> = None;
            for s in 0..=n {
                let phase = s as f64 / n as f64;
                let mag = 2.0 * (std::f64::consts::PI * phase).sin().powi(2) * if k % 2 == 0 { 1.0 } else { -1.0 };
                let w = a.map(|v| v * mag);
                if let Some(p) = prev {
                    q = qmul(q, rk4_increment(p, w, 1.0 / rate));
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

    #[test]
    fn analytic_jacobian_matches_numerical_differentiation() {
        let truth = GyroParams::from_array([57.0, 58.0, 56.5, 0.01, -0.02, 0.015, 0.005, -0.01, 0.02, 0.3, -0.2, 0.1]);
        let (times, gyro, transitions) = synthetic(&truth, 20, 6);
        let start = GyroParams::nominal(57.2958, [0.25, -0.25, 0.05]);
        let full = start.to_array();
        let active: Vec<usize> = (0..N_GYRO).collect();
        let mut problem = GyroProblem {
            transitions: &transitions,
            times: &times,
            gyro: &gyro,
            x: DVector::from_iterator(N_GYRO, full.iter().copied()),
            full,
            active,
            jacobian_calls: Cell::new(0),
            cancelled: Cell::new(false),
            progress: None,
        };
        let analytic = problem.jacobian().unwrap();
        let numeric = levenberg_marquardt::differentiate_numerically(&mut problem).unwrap();
        for c in 0..N_GYRO {
            let scale = numeric.column(c).amax().max(1e-12);
            let diff = (analytic.column(c) - numeric.column(c)).amax();
            assert!(diff / scale < 1e-5, "column {c}: relative difference {}", diff / scale);
        }
    }

    #[test]
    fn noise_free_turns_recover_the_truth() {
        let truth = GyroParams::from_array([57.0, 58.0, 56.5, 0.01, -0.02, 0.015, 0.005, -0.01, 0.02, 0.3, -0.2, 0.1]);
        let (times, gyro, transitions) = synthetic(&truth, 150, 12);
        let start = GyroParams::nominal(57.2958, truth.bias());
        let full = start.to_array();
        let problem = GyroProblem {
            transitions: &transitions,
            times: &times,
            gyro: &gyro,
            x: DVector::from_iterator(9, full[..9].iter().copied()),
            full,
            active: (0..9).collect(),
            jacobian_calls: Cell::new(0),
            cancelled: Cell::new(false),
            progress: None,
        };
        let (problem, report) = LevenbergMarquardt::new().minimize(problem);
        assert!(report.termination.was_successful(), "{:?}", report.termination);
        let got = problem.full_params();
        let want = truth.to_array();
        for i in 0..9 {
            let tol = if i < 3 { 1e-7 * want[i] } else { 1e-8 };
            assert!((got[i] - want[i]).abs() < tol, "param {i}: {} vs {}", got[i], want[i]);
        }
        let s = best_common_scale(&transitions, &times, &gyro, truth.bias()).unwrap();
        assert!((s / 57.2 - 1.0).abs() < 0.05, "{s}");
        assert_eq!(units_of_scale(s), GyroUnits::Deg);
    }
}
