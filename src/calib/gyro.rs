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
//! last sample of pose k to the first of pose k+1 on the unit quaternion
//! (`q̇ = ½ q ⊗ (0, ω)`, Hamilton; ω linear between samples, `dt` from the time stamps)
//! into the rotation `R_k` of body k+1 in body k; the residual is `R_kᵀ u_k − u_{k+1}`
//! (three components, dimensionless; two of them independent).
//!
//! # Integrator
//! Each step is `q ← q ⊗ exp(½ φ)` with the fourth-order Magnus rotation vector
//! `φ = dt (ω_i + ω_{i+1})/2 + dt²/12 · ω_i × ω_{i+1}` ([`magnus_step`]): exact for a
//! constant rate, a unit quaternion by construction, and of the order of imu_tk's RK4
//! (the tests hold it against that RK4 and against closed-form motions).
//!
//! # Jacobian
//! Closed form (`residual_derivatives`): a change δφ_n of step n moves the end by
//! `R(B_n)ᵀ J_r(φ_n) δφ_n` (B_n the rest of the turn, J_r the right Jacobian of SO(3)),
//! and δφ_n is linear in the step's two rates, which are linear in `(K T)⁻¹` and `b`.
//! It is exact for this integrator and checked against numerical differentiation.

use levenberg_marquardt::LevenbergMarquardt;
use nalgebra::{DMatrix, DVector, Matrix3};
use serde::{Deserialize, Serialize};

use super::detect::Interval;
use super::fit::{SolveReport, uncertainty};
use super::lm::describe_termination;
use super::model::Params;
use super::recording::{GyroUnits, Times};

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

pub(crate) type M3 = [[f64; 3]; 3];

/// K T for parameters in the order of X_g.
fn kt(x: &[f64; N_GYRO]) -> M3 {
    let t = [[1.0, -x[3], x[4]], [x[6], 1.0, -x[5]], [-x[7], x[8], 1.0]];
    std::array::from_fn(|r| std::array::from_fn(|c| x[r] * t[r][c]))
}

/// ∂(K T)/∂θ_p for the nine scale and misalignment parameters.
fn d_kt(x: &[f64; N_GYRO], p: usize) -> M3 {
    let mut d = [[0.0; 3]; 3];
    match p {
        0..=2 => {
            let t = [[1.0, -x[3], x[4]], [x[6], 1.0, -x[5]], [-x[7], x[8], 1.0]];
            d[p] = t[p];
        }
        3 => d[0][1] = -x[0],
        4 => d[0][2] = x[0],
        5 => d[1][2] = -x[1],
        6 => d[1][0] = x[1],
        7 => d[2][0] = -x[2],
        8 => d[2][1] = x[2],
        _ => {}
    }
    d
}

/// The inverse of a 3×3 matrix by cofactors; `None` when it is singular.
fn inverse3(a: &M3) -> Option<M3> {
    let c = |r0: usize, r1: usize, c0: usize, c1: usize| a[r0][c0] * a[r1][c1] - a[r0][c1] * a[r1][c0];
    let cof = [
        [c(1, 2, 1, 2), -c(1, 2, 0, 2), c(1, 2, 0, 1)],
        [-c(0, 2, 1, 2), c(0, 2, 0, 2), -c(0, 2, 0, 1)],
        [c(0, 1, 1, 2), -c(0, 1, 0, 2), c(0, 1, 0, 1)],
    ];
    let det = a[0][0] * cof[0][0] + a[0][1] * cof[0][1] + a[0][2] * cof[0][2];
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    Some(std::array::from_fn(|r| std::array::from_fn(|col| cof[col][r] / det)))
}

#[inline]
pub(crate) fn mat_vec(m: &M3, v: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|r| m[r][0] * v[0] + m[r][1] * v[1] + m[r][2] * v[2])
}

#[inline]
fn matmul(a: &M3, b: &M3) -> M3 {
    std::array::from_fn(|r| std::array::from_fn(|c| a[r][0] * b[0][c] + a[r][1] * b[1][c] + a[r][2] * b[2][c]))
}

#[inline]
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

/// [v]×, so that [v]× w = v × w.
fn skew(v: [f64; 3]) -> M3 {
    [[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]]
}

#[inline]
fn calibrate(m: &M3, b: &[f64; 3], raw: [f64; 3]) -> [f64; 3] {
    mat_vec(m, [raw[0] - b[0], raw[1] - b[1], raw[2] - b[2]])
}

/// Hamilton product a ⊗ b of quaternions (w, x, y, z).
#[inline]
fn qmul(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

fn normalise(q: [f64; 4]) -> [f64; 4] {
    let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
    q.map(|v| v / n)
}

/// The rotation matrix of a unit quaternion: v_start = R v_end.
#[inline]
pub(crate) fn rotation_matrix(q: [f64; 4]) -> M3 {
    let [w, x, y, z] = q;
    [
        [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
        [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
        [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
    ]
}

/// The body-frame rotation vector of one step with ω linear from `w0` to `w1` over `dt`,
/// to fourth order (Magnus: `φ = dt (ω0 + ω1)/2 + dt²/12 · ω0 × ω1`). Exact for a constant
/// rate; its error per step is O(dt⁵), the order of classical RK4's (a test compares the
/// two on a closed-form coning motion and on the Xsens recording).
#[inline]
pub fn magnus_step(w0: [f64; 3], w1: [f64; 3], dt: f64) -> [f64; 3] {
    let c = cross(w0, w1);
    std::array::from_fn(|i| 0.5 * dt * (w0[i] + w1[i]) + dt * dt / 12.0 * c[i])
}

/// The unit quaternion exp(½ φ) of a rotation vector.
#[inline]
pub fn exp_quat(phi: [f64; 3]) -> [f64; 4] {
    let th2 = phi[0] * phi[0] + phi[1] * phi[1] + phi[2] * phi[2];
    let (c, k) = if th2 < 0.01 {
        // θ < 0.1 rad (every step below 10 rad/s at 100 Hz): the series, exact to rounding
        // (the first term left out is below 1e-20), and no sin/cos.
        let h2 = 0.25 * th2;
        let r = |n: f64| h2 * (1.0 / n);
        let c = 1.0 - r(2.0) * (1.0 - r(12.0) * (1.0 - r(30.0) * (1.0 - r(56.0) * (1.0 - r(90.0)))));
        // sin(θ/2)/θ = ½ · sin(h)/h with h = θ/2.
        let k = 0.5 * (1.0 - r(6.0) * (1.0 - r(20.0) * (1.0 - r(42.0) * (1.0 - r(72.0) * (1.0 - r(110.0))))));
        (c, k)
    } else {
        let th = th2.sqrt();
        let (s, c) = (0.5 * th).sin_cos();
        (c, s / th)
    };
    [c, k * phi[0], k * phi[1], k * phi[2]]
}

/// The right Jacobian of SO(3): exp(φ + δ) = exp(φ) exp(J_r(φ) δ) to first order.
#[inline]
pub(crate) fn right_jacobian(phi: [f64; 3]) -> M3 {
    let th2 = phi[0] * phi[0] + phi[1] * phi[1] + phi[2] * phi[2];
    let (a, b) = if th2 < 0.01 {
        // (1 − cos θ)/θ² and (θ − sin θ)/θ³ by their series below 0.1 rad (exact to rounding).
        let r = |n: f64| th2 * (1.0 / n);
        let a = 0.5 * (1.0 - r(12.0) * (1.0 - r(30.0) * (1.0 - r(56.0) * (1.0 - r(90.0) * (1.0 - r(132.0))))));
        let b = (1.0 - r(20.0) * (1.0 - r(42.0) * (1.0 - r(72.0) * (1.0 - r(110.0) * (1.0 - r(156.0)))))) * (1.0 / 6.0);
        (a, b)
    } else {
        let th = th2.sqrt();
        ((1.0 - th.cos()) / th2, (th - th.sin()) / (th2 * th))
    };
    // I − a [φ]× + b [φ]×², with [φ]×² = φφᵀ − θ² I, entry by entry.
    let [x, y, z] = phi;
    [
        [1.0 - b * (y * y + z * z), a * z + b * x * y, -a * y + b * x * z],
        [-a * z + b * x * y, 1.0 - b * (x * x + z * z), a * x + b * y * z],
        [a * y + b * x * z, -a * x + b * y * z, 1.0 - b * (x * x + y * y)],
    ]
}

/// Integrate the calibrated rate over samples `start..=end` (every `stride`-th): the
/// rotation of the body at `end` in the body at `start`, as a unit quaternion.
fn integrate(
    m: &M3,
    b: &[f64; 3],
    times: &Times,
    gyro: &[[f64; 3]],
    start: usize,
    end: usize,
    stride: usize,
) -> [f64; 4] {
    let one = [1.0, 0.0, 0.0, 0.0];
    if gyro.get(start).is_none() || end >= gyro.len().min(times.len()) || end <= start {
        return one;
    }
    let stride = stride.max(1);
    if stride > 1 {
        let mut q = one;
        let mut w0 = calibrate(m, b, gyro[start]);
        let (mut i, mut t0) = (start, times.at(start));
        while i < end {
            let j = (i + stride).min(end);
            let (w1, t1) = (calibrate(m, b, gyro[j]), times.at(j));
            q = qmul(q, exp_quat(magnus_step(w0, w1, t1 - t0)));
            (w0, t0) = (w1, t1);
            i = j;
        }
        return normalise(q);
    }
    // Every sample: the ordered product of the steps in two halves built side by side (two
    // independent chains of quaternion products keep the FPU busy), then joined.
    let steps = end - start;
    let (a0, b0) = (start, start + steps / 2);
    let (mut qa, mut qb) = (one, one);
    let (mut wa, mut wb) = (calibrate(m, b, gyro[a0]), calibrate(m, b, gyro[b0]));
    // Each time read once (a tick count is a division away from its seconds).
    let (mut ta, mut tb) = (times.at(a0), times.at(b0));
    for k in 0..steps / 2 {
        let (ia, ib) = (a0 + k, b0 + k);
        let (wa1, wb1) = (calibrate(m, b, gyro[ia + 1]), calibrate(m, b, gyro[ib + 1]));
        let (ta1, tb1) = (times.at(ia + 1), times.at(ib + 1));
        qa = qmul(qa, exp_quat(magnus_step(wa, wa1, ta1 - ta)));
        qb = qmul(qb, exp_quat(magnus_step(wb, wb1, tb1 - tb)));
        (wa, wb, ta, tb) = (wa1, wb1, ta1, tb1);
    }
    if steps % 2 == 1 {
        let wb1 = calibrate(m, b, gyro[end]);
        qb = qmul(qb, exp_quat(magnus_step(wb, wb1, times.at(end) - tb)));
    }
    normalise(qmul(qa, qb))
}

/// A residual with its derivatives: `dr/dM_jk` for the nine entries of M = (K T)⁻¹
/// (row-major) and `dr/db` (columns per bias component).
struct ResidualDerivatives {
    r: [f64; 3],
    /// The angle the calibrated gyroscope turned through, degrees.
    turned_deg: f64,
    d_m: [[f64; 3]; 9],
    d_b: M3,
}

/// The residual of one transition and its exact derivatives, in two passes: forward, the
/// increments p_n = exp(½φ_n); backward, the suffix rotations B_n, so that a change δφ_n
/// of step n moves the end by `R(B_n)ᵀ J_r(φ_n) δφ_n` (in the end frame), and δφ_n is
/// linear in the two rates of the step. With `v = Rᵀ u_from`, `δr = v × δφ_end`.
fn residual_derivatives(
    m: &M3,
    b: &[f64; 3],
    tr: &Transition,
    times: &Times,
    gyro: &[[f64; 3]],
) -> ResidualDerivatives {
    let (s, e) = (tr.start, tr.end.min(gyro.len().saturating_sub(1)).min(times.len().saturating_sub(1)));
    let raw: Vec<[f64; 3]> =
        gyro.get(s..=e).unwrap_or(&[]).iter().map(|g| [g[0] - b[0], g[1] - b[1], g[2] - b[2]]).collect();
    let w: Vec<[f64; 3]> = raw.iter().map(|v| mat_vec(m, *v)).collect();
    let steps = w.len().saturating_sub(1);
    // (No samples when the turn lies past either line: then no times either.)
    let t = if w.is_empty() { Vec::new() } else { times.to_vec_range(s..s + w.len()) };
    let dts: Vec<f64> = t.windows(2).map(|p| p[1] - p[0]).collect();
    let mut p = Vec::with_capacity(steps);
    let mut phi = Vec::with_capacity(steps);
    let mut q = [1.0, 0.0, 0.0, 0.0];
    for n in 0..steps {
        let f = magnus_step(w[n], w[n + 1], dts[n]);
        let pn = exp_quat(f);
        q = qmul(q, pn);
        p.push(pn);
        phi.push(f);
    }
    let q = normalise(q);
    let turned_deg = 2.0 * super::model::norm3([q[1], q[2], q[3]]).atan2(q[0].abs()).to_degrees();
    let v = mat_vec(&transpose(&rotation_matrix(q)), tr.u_from);
    let r = [v[0] - tr.u_to[0], v[1] - tr.u_to[1], v[2] - tr.u_to[2]];
    // Backward: G_i = ∂φ_end/∂ω_i, accumulated into P_jk = Σ G_i[:, j] v_i[k] and ΣG.
    let mut pmat = [[0.0; 3]; 9];
    let mut sum_g = [[0.0; 3]; 3];
    let mut suffix = [1.0, 0.0, 0.0, 0.0];
    let mut g_next = [[0.0; 3]; 3];
    let add_sample = |g: &M3, i: usize, pmat: &mut [[f64; 3]; 9], sum_g: &mut M3| {
        let vi = raw[i];
        for j in 0..3 {
            for k in 0..3 {
                for row in 0..3 {
                    pmat[3 * j + k][row] += g[row][j] * vi[k];
                }
            }
        }
        for row in 0..3 {
            for c in 0..3 {
                sum_g[row][c] += g[row][c];
            }
        }
    };
    for n in (0..steps).rev() {
        let dt = dts[n];
        let d = matmul(&transpose(&rotation_matrix(suffix)), &right_jacobian(phi[n]));
        let h = dt * dt / 12.0;
        // δφ_n = [dt/2 I − h [ω_{n+1}]×] δω_n + [dt/2 I + h [ω_n]×] δω_{n+1}; a row dᵀ
        // times [ω]× is (d × ω)ᵀ.
        let times_skew = |w: [f64; 3], k: f64| -> M3 {
            std::array::from_fn(|r| {
                let c = cross(d[r], w);
                std::array::from_fn(|col| 0.5 * dt * d[r][col] + k * c[col])
            })
        };
        let to_next = times_skew(w[n], h);
        let g_done: M3 = std::array::from_fn(|r| std::array::from_fn(|c| g_next[r][c] + to_next[r][c]));
        add_sample(&g_done, n + 1, &mut pmat, &mut sum_g);
        g_next = times_skew(w[n + 1], -h);
        suffix = qmul(p[n], suffix);
    }
    if steps > 0 {
        add_sample(&g_next, 0, &mut pmat, &mut sum_g);
    }
    let vx = skew(v);
    let d_m: [[f64; 3]; 9] = std::array::from_fn(|jk| mat_vec(&vx, pmat[jk]));
    let gm = matmul(&sum_g, m);
    let vgm = matmul(&vx, &gm);
    let d_b: M3 = std::array::from_fn(|r| std::array::from_fn(|c| -vgm[r][c]));
    ResidualDerivatives { r, turned_deg, d_m, d_b }
}

#[inline]
pub(crate) fn transpose(a: &M3) -> M3 {
    std::array::from_fn(|r| std::array::from_fn(|c| a[c][r]))
}

/// R(q)ᵀ u for a unit quaternion.
fn rotate_back(q: [f64; 4], u: [f64; 3]) -> [f64; 3] {
    mat_vec(&transpose(&rotation_matrix(q)), u)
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
    acc_times: &Times,
    gyro_times: &Times,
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
            let (t0, t1) =
                (acc_times.get(a.end_index).unwrap_or(a.t_end), acc_times.get(b.start_index).unwrap_or(b.t_start));
            let first_after = gyro_times.partition_point(|t| t < t1);
            let last_before = gyro_times.partition_point(|t| t <= t0);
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

/// Leave out the turns whose gyroscope samples have a gap (a step over ten times the
/// median sample interval, and over 50 ms): the rotation through a gap is unknown.
/// Returns the kept turns and the (from, to) pose numbers of those left out.
pub fn drop_gapped(transitions: Vec<Transition>, gyro_times: &Times) -> (Vec<Transition>, Vec<(usize, usize)>) {
    let n = gyro_times.len();
    if n < 3 {
        return (transitions, Vec::new());
    }
    // The median step of a sample of steps across the recording.
    let Some(median) = super::recording::median_step(gyro_times, n / 2000) else { return (transitions, Vec::new()) };
    let limit = (10.0 * median).max(0.05);
    let mut gapped = Vec::new();
    let kept = transitions
        .into_iter()
        .filter(|tr| {
            let gap = (tr.start..tr.end.min(n - 1)).any(|i| gyro_times.at(i + 1) - gyro_times.at(i) > limit);
            if gap {
                gapped.push((tr.from, tr.to));
            }
            !gap
        })
        .collect();
    (kept, gapped)
}

/// The residual `Rᵀ u_from − u_to` of one transition for parameters X_g.
fn residual(x: &[f64; N_GYRO], m: &M3, tr: &Transition, times: &Times, gyro: &[[f64; 3]], stride: usize) -> [f64; 3] {
    let q = integrate(m, &[x[9], x[10], x[11]], times, gyro, tr.start, tr.end, stride);
    let v = rotate_back(q, tr.u_from);
    [v[0] - tr.u_to[0], v[1] - tr.u_to[1], v[2] - tr.u_to[2]]
}

/// The angle (degrees) between the integrated and the observed direction after a turn,
/// and the angle turned (degrees), for parameters `p`.
pub fn transition_angles(p: &GyroParams, tr: &Transition, times: &Times, gyro: &[[f64; 3]]) -> (f64, f64) {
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
pub fn cost(p: &GyroParams, transitions: &[Transition], times: &Times, gyro: &[[f64; 3]], stride: usize) -> f64 {
    let x = p.to_array();
    let Some(m) = inverse3(&kt(&x)) else { return f64::INFINITY };
    parallel_map(transitions, |tr| residual(&x, &m, tr, times, gyro, stride).iter().map(|r| r * r).sum::<f64>())
        .iter()
        .sum()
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
#[derive(Debug, Clone, PartialEq)]
pub struct GyroOptions {
    pub bias: GyroBiasMode,
    /// Length of the initial interval, s (as for the accelerometer's noise level).
    pub init_static_s: f64,
    /// Whether the accelerometer found the start still.
    pub start_is_still: bool,
    /// Turns left out by choice, by the index of the pose they start from (0-based, time order).
    pub leave_out: Vec<usize>,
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
    /// Σ‖r‖² at the solution (dimensionless), its variance per independent component, …
    pub solve: SolveReport,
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

/// The gyroscope fit's relative cost tolerance (see [`calibrate_gyro`]).
const GYRO_FTOL: f64 = 1e-12;

/// The turns' least-squares model over the twelve parameters.
struct GyroModel<'a> {
    transitions: &'a [Transition],
    times: &'a Times,
    gyro: &'a [[f64; 3]],
    /// The first residuals asked for (the solver's start) with their parameters, and the
    /// last Jacobian with its residuals and turned angles (the solution's): each turn's
    /// error before and after comes from them, and the σ from that Jacobian, with no more
    /// integration.
    first: std::sync::OnceLock<(Vec<f64>, Vec<f64>)>,
    last: std::sync::Mutex<Option<Solved>>,
}

/// A Jacobian evaluation: its parameters, each turn's residual and turned angle (°) there,
/// the Jacobian and the cost.
#[derive(Clone)]
struct Solved {
    params: Vec<f64>,
    turns: Vec<([f64; 3], f64)>,
    jacobian: DMatrix<f64>,
    cost: f64,
}

impl<'a> GyroModel<'a> {
    fn new(transitions: &'a [Transition], times: &'a Times, gyro: &'a [[f64; 3]]) -> Self {
        Self { transitions, times, gyro, first: Default::default(), last: Default::default() }
    }
}

/// The angle between two unit vectors from their difference `r`, degrees.
fn angle_of_residual(r: &[f64]) -> f64 {
    let n = r.iter().map(|v| v * v).sum::<f64>().sqrt();
    2.0 * (0.5 * n).min(1.0).asin().to_degrees()
}

fn gyro_params_of(full: &[f64]) -> [f64; N_GYRO] {
    let mut a = [0.0; N_GYRO];
    for (slot, v) in a.iter_mut().zip(full) {
        *slot = *v;
    }
    a
}

impl super::lm::Model for GyroModel<'_> {
    fn residuals(&self, full: &[f64]) -> Option<DVector<f64>> {
        let x = gyro_params_of(full);
        let m = inverse3(&kt(&x))?;
        let parts = parallel_map(self.transitions, |tr| residual(&x, &m, tr, self.times, self.gyro, 1));
        let r = DVector::from_iterator(parts.len() * 3, parts.into_iter().flatten());
        let _ = self.first.set((full.to_vec(), r.as_slice().to_vec()));
        Some(r)
    }

    /// The full 12-column Jacobian and the cost: per transition the derivatives with
    /// respect to M = (K T)⁻¹ and b (`residual_derivatives`), then the chain rule
    /// `∂M/∂θ = −M (∂(K T)/∂θ) M`.
    fn jacobian(&self, full: &[f64]) -> Option<(DMatrix<f64>, f64)> {
        // The solution's Jacobian (for σ) is often the solver's last one: not integrated again.
        if let Ok(last) = self.last.lock()
            && let Some(l) = last.as_ref().filter(|l| l.params == full)
        {
            return Some((l.jacobian.clone(), l.cost));
        }
        let x = gyro_params_of(full);
        let m = inverse3(&kt(&x))?;
        let b = [x[9], x[10], x[11]];
        let dm: [M3; 9] = std::array::from_fn(|p| {
            let t = matmul(&m, &matmul(&d_kt(&x, p), &m));
            std::array::from_fn(|r| std::array::from_fn(|c| -t[r][c]))
        });
        let parts = parallel_map(self.transitions, |tr| residual_derivatives(&m, &b, tr, self.times, self.gyro));
        let mut j = DMatrix::<f64>::zeros(self.transitions.len() * 3, N_GYRO);
        let mut cost = 0.0;
        for (k, d) in parts.iter().enumerate() {
            for row in 0..3 {
                cost += d.r[row] * d.r[row];
                for p in 0..9 {
                    let mut v = 0.0;
                    for jk in 0..9 {
                        v += d.d_m[jk][row] * dm[p][jk / 3][jk % 3];
                    }
                    j[(3 * k + row, p)] = v;
                }
                for c in 0..3 {
                    j[(3 * k + row, 9 + c)] = d.d_b[row][c];
                }
            }
        }
        if let Ok(mut last) = self.last.lock() {
            let turns = parts.iter().map(|d| (d.r, d.turned_deg)).collect();
            *last = Some(Solved { params: full.to_vec(), turns, jacobian: j.clone(), cost });
        }
        Some((j, cost))
    }
}

/// Map over transitions on every core (they are independent), keeping the order. The
/// turns are split into as many runs of equal sample counts as there are threads (a turn's
/// cost is its samples; they vary tenfold), each run one task: no thread waits on a long
/// turn, and a fit of a few milliseconds does not pay for many small tasks.
fn parallel_map<R: Send>(items: &[Transition], f: impl Fn(&Transition) -> R + Sync + Send) -> Vec<R> {
    fn run<R: Send>(items: &[Transition], parts: usize, f: &(impl Fn(&Transition) -> R + Sync)) -> Vec<R> {
        if parts <= 1 || items.len() < 2 {
            return items.iter().map(f).collect();
        }
        let weight = |t: &Transition| (t.end.saturating_sub(t.start) + 1) as f64;
        let total: f64 = items.iter().map(weight).sum();
        let left_parts = parts / 2;
        let want = total * left_parts as f64 / parts as f64;
        let (mut acc, mut cut) = (0.0, 0);
        while cut < items.len() - 1 && acc + 0.5 * weight(&items[cut]) < want {
            acc += weight(&items[cut]);
            cut += 1;
        }
        let cut = cut.clamp(1, items.len() - 1);
        let (a, b) = rayon::join(|| run(&items[..cut], left_parts, f), || run(&items[cut..], parts - left_parts, f));
        let mut out = a;
        out.extend(b);
        out
    }
    run(items, rayon::current_num_threads(), &f)
}

/// Mean of `gyro` over samples whose time lies in `[t0, t1]`.
/// The sum of squared deviations from `mean` per axis, and the count, of the samples in
/// `[t0, t1]` (for the standard error of a bias taken as a mean).
fn squares_between(times: &Times, gyro: &[[f64; 3]], t0: f64, t1: f64, mean: [f64; 3]) -> ([f64; 3], usize) {
    let a = times.partition_point(|t| t < t0);
    let b = times.partition_point(|t| t <= t1);
    let slice = gyro.get(a..b.max(a)).unwrap_or(&[]);
    let mut s = [0.0; 3];
    for v in slice {
        for i in 0..3 {
            s[i] += (v[i] - mean[i]).powi(2);
        }
    }
    (s, slice.len())
}

fn mean_between(times: &Times, gyro: &[[f64; 3]], t0: f64, t1: f64) -> ([f64; 3], usize) {
    let a = times.partition_point(|t| t < t0);
    let b = times.partition_point(|t| t <= t1);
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

/// The common scale (input units per rad/s) that best explains the turns: a first
/// estimate from the angles (each turn's ∫‖ω_m − b‖dt against the angle between its two
/// gravity directions, which can only underestimate the turn), then a log grid around it
/// (the cost in steps of about 0.1 s), a parabola through the lowest three, and one through
/// the cost in steps of about 0.05 s 5 % either side of that vertex: a starting point for
/// the fit, which then uses every sample (and starts further than that from the truth
/// anyway, each axis having its own scale). `None` when the turns are too small to tell.
pub fn best_common_scale(transitions: &[Transition], times: &Times, gyro: &[[f64; 3]], bias: [f64; 3]) -> Option<f64> {
    let mut ratios: Vec<f64> = transitions
        .iter()
        .filter_map(|tr| {
            let dot = (0..3).map(|i| tr.u_from[i] * tr.u_to[i]).sum::<f64>().clamp(-1.0, 1.0);
            let seen = dot.acos();
            let raw: f64 = (tr.start..tr.end.min(gyro.len().saturating_sub(1)))
                .map(|i| {
                    let g = gyro[i];
                    let dt = times.get(i + 1).unwrap_or(0.0) - times.get(i).unwrap_or(0.0);
                    super::model::norm3([g[0] - bias[0], g[1] - bias[1], g[2] - bias[2]]) * dt
                })
                .sum();
            (seen > 20f64.to_radians() && raw > 0.0).then(|| raw / seen)
        })
        .collect();
    ratios.sort_by(f64::total_cmp);
    // The turns with the least rotation about the vertical give the tightest bound.
    let estimate = *ratios.get(ratios.len() / 5)?;
    // Steps of a given length in samples (at 100 Hz: every 10th and every 5th).
    let dt = super::recording::median_step(times, (times.len() / 2000).max(1)).filter(|d| *d > 0.0).unwrap_or(0.01);
    let every = |seconds: f64| ((seconds / dt).round() as usize).max(1);
    let (coarse, fine) = (every(0.1), every(0.05));
    let costs = |points: &[f64], stride: usize| -> Vec<f64> {
        use rayon::prelude::*;
        points
            .par_iter()
            .map(|&l| cost(&GyroParams::nominal(10f64.powf(l), bias), transitions, times, gyro, stride))
            .collect()
    };
    // The grid: 0.1 decades apart, 0.8 either side of the estimate.
    let centre = estimate.log10();
    let grid: Vec<f64> = (0..=10).map(|i| centre - 0.8 + 0.1 * i as f64).collect();
    let at_grid = costs(&grid, coarse);
    let best = (0..grid.len()).min_by(|&a, &b| at_grid[a].total_cmp(&at_grid[b]))?;
    let k = best.clamp(1, grid.len() - 2);
    let first = parabola_vertex([grid[k - 1], grid[k], grid[k + 1]], [at_grid[k - 1], at_grid[k], at_grid[k + 1]])
        .unwrap_or(grid[best]);
    // Then a parabola through the finer cost 0.02 decades (5 %) either side of that.
    let around = [first - 0.02, first, first + 0.02];
    let at = costs(&around, fine);
    let refined = parabola_vertex(around, [at[0], at[1], at[2]]).unwrap_or_else(|| {
        let i = (0..3).min_by(|&a, &b| at[a].total_cmp(&at[b])).unwrap_or(1);
        around[i]
    });
    let s = 10f64.powf(refined);
    s.is_finite().then_some(s)
}

/// The x of the lowest point of the parabola through three points with `x[0] < x[1] <
/// x[2]`, kept within `x[0]..=x[2]`; `None` when the parabola opens downwards or is flat.
fn parabola_vertex(x: [f64; 3], f: [f64; 3]) -> Option<f64> {
    let (a, b) = (x[1] - x[0], x[1] - x[2]);
    let (p, q) = (a * (f[1] - f[2]), b * (f[1] - f[0]));
    let den = p - q;
    // Upwards: the middle point lies below the chord between the outer two.
    let chord = f[0] + (f[2] - f[0]) * (x[1] - x[0]) / (x[2] - x[0]);
    if !(den.is_finite() && den != 0.0 && f[1] < chord) {
        return None;
    }
    let v = x[1] - 0.5 * (a * p - b * q) / den;
    v.is_finite().then(|| v.clamp(x[0], x[2]))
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
    acc_times: &Times,
    gyro_times: &Times,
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
    let (transitions, gapped) = drop_gapped(transitions, gyro_times);
    let (transitions, chosen): (Vec<Transition>, Vec<Transition>) =
        transitions.into_iter().partition(|t| !options.leave_out.contains(&t.from));
    let mut notices = Vec::new();
    if transitions.is_empty() && left_out > 0 {
        return Err(GyroError::NoOverlap);
    }
    if left_out > 0 {
        notices.push(format!("{left_out} turn(s) lie outside the gyroscope's time line and are left out"));
    }
    if !chosen.is_empty() {
        let which: Vec<String> = chosen.iter().map(|t| format!("{}→{}", t.from + 1, t.to + 1)).collect();
        notices.push(format!("{} turn(s) left out by choice: {}", chosen.len(), which.join(", ")));
    }
    if !gapped.is_empty() {
        let which: Vec<String> = gapped.iter().map(|(a, b)| format!("{}→{}", a + 1, b + 1)).collect();
        notices.push(format!(
            "{} turn(s) span a gap in the gyroscope's samples (lost samples cannot be integrated) and are left out: {}",
            gapped.len(),
            which.join(", ")
        ));
    }
    let fit_bias = options.bias == GyroBiasMode::Fit;
    let n_params: usize = if fit_bias { 12 } else { 9 };
    // Three residual components per turn, but only two are independent (unit vectors).
    let need = n_params.div_ceil(2) + 1;
    if transitions.len() < need {
        return Err(GyroError::TooFewTransitions { found: transitions.len(), params: n_params, need });
    }
    let t0 = gyro_times.first().unwrap_or(0.0);
    let poses_mean = || {
        let mut s = [0.0; 3];
        let mut n = 0;
        for iv in intervals {
            let t = |i: usize, d: f64| acc_times.get(i).unwrap_or(d);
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
    // A bias taken as a mean has the standard error of that mean (the samples' scatter,
    // taken as white): its 1σ, where the fit does not estimate it.
    let bias_sigma = {
        let windows: Vec<(f64, f64)> = match bias_source {
            GyroBiasSource::InitialStill { .. } => vec![(t0, t0 + options.init_static_s)],
            GyroBiasSource::StaticPoses { .. } => intervals
                .iter()
                .map(|iv| {
                    let t = |i: usize, d: f64| acc_times.get(i).unwrap_or(d);
                    (t(iv.start_index, iv.t_start), t(iv.end_index, iv.t_end))
                })
                .collect(),
            GyroBiasSource::Fitted => Vec::new(),
        };
        let (mut sq, mut n) = ([0.0; 3], 0usize);
        for (a, b) in windows {
            let (s, k) = squares_between(gyro_times, gyro, a, b, bias);
            for i in 0..3 {
                sq[i] += s[i];
            }
            n += k;
        }
        (n > 1).then(|| sq.map(|s| (s / (n - 1) as f64).sqrt() / (n as f64).sqrt()))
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
    // A turn the gyroscope clipped in says nothing true about its scale: leave it out,
    // while enough remain.
    let saturated = saturated_turns(&transitions, gyro, bias);
    let mut clipped: Vec<usize> = saturated.iter().map(|s| s.0).collect();
    clipped.dedup();
    let keep_clipped = transitions.len() - clipped.len() < need;
    for &(k, a, n) in &saturated {
        let tr = &transitions[k];
        warnings.push(format!(
            "gyro {} saturates in the turn from pose {} to {} ({n} samples stuck at its extreme): {}",
            ['x', 'y', 'z'][a],
            tr.from + 1,
            tr.to + 1,
            if keep_clipped {
                "kept, since too few turns would remain; turn more slowly or use a wider range"
            } else {
                "left out of the fit; turn more slowly or use a wider range"
            }
        ));
    }
    let transitions: Vec<Transition> = if keep_clipped {
        transitions
    } else {
        transitions.into_iter().enumerate().filter(|(k, _)| !clipped.contains(k)).map(|(_, t)| t).collect()
    };
    let start = GyroParams::nominal(scale, bias);
    let model = GyroModel::new(&transitions, gyro_times, gyro);
    let problem = super::lm::Problem::new(model, &start.to_array(), (0..n_params).collect(), progress);
    // Converged when a step lowers the cost by less than 1e-12 of itself: the parameters
    // then lie within about 1e-5 σ of the minimum. (The crate's default, 30 ε, spent half
    // the Xsens pair's evaluations on rejected steps of rounding size, which moved no
    // parameter by more than 1e-7 of its σ.)
    let (problem, report) = LevenbergMarquardt::new().with_patience(200).with_ftol(GYRO_FTOL).minimize(problem);
    if problem.was_cancelled() {
        return Err(GyroError::Cancelled);
    }
    let termination = describe_termination(&report.termination);
    if !report.termination.was_successful() {
        return Err(GyroError::Failed(termination));
    }
    let params = GyroParams::from_array(gyro_params_of(&problem.full()));
    if params.to_array().iter().any(|v| !v.is_finite()) || params.correction_matrix().is_none() {
        return Err(GyroError::Failed("the solution is not finite".into()));
    }
    let (jac, cost) = problem.full_jacobian().ok_or_else(|| GyroError::Failed("the solution is singular".into()))?;
    let dof = (2 * transitions.len()).saturating_sub(n_params);
    let residual_variance = if dof > 0 { cost / dof as f64 } else { f64::NAN };
    let (sigma, correlation, condition) = uncertainty::<N_GYRO>(&jac, &problem.active, residual_variance);
    // Each turn's error at the start and at the solution, from the residuals the solve
    // already has (integrated again only where it has not).
    let first = problem.model.first.get().filter(|(p, _)| p.as_slice() == start.to_array().as_slice());
    let last = problem.model.last.lock().ok().and_then(|l| l.clone()).filter(|l| l.params == problem.full());
    let records: Vec<TransitionRecord> = transitions
        .iter()
        .enumerate()
        .map(|(k, tr)| {
            let before = match first {
                Some((_, r)) => angle_of_residual(&r[3 * k..3 * k + 3]),
                None => transition_angles(&start, tr, gyro_times, gyro).0,
            };
            let (after, angle) = match &last {
                Some(l) => (angle_of_residual(&l.turns[k].0), l.turns[k].1),
                None => transition_angles(&params, tr, gyro_times, gyro),
            };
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
        solve: problem.report(&report, cost, residual_variance, condition),
        transitions: records,
        warnings,
        notices,
    };
    out.warnings.extend(observability_warnings(&out, &transitions, gyro_times, gyro, n_params));
    if let Some(sem) = bias_sigma {
        for i in 0..3 {
            if out.sigma[9 + i].is_nan() {
                out.sigma[9 + i] = sem[i];
            }
        }
    }
    Ok(out)
}

/// Turns in which the gyroscope saturates: a flat top at the extreme, 3 or more
/// consecutive samples within 1 % of the largest (or smallest) raw value seen on the axis
/// (measured from the bias) and equal to each other, where a clipped converter sits; a
/// smooth peak has no such run. Returns (transition index, axis, samples stuck).
pub fn saturated_turns(transitions: &[Transition], gyro: &[[f64; 3]], bias: [f64; 3]) -> Vec<(usize, usize, usize)> {
    let mut hi = [f64::NEG_INFINITY; 3];
    let mut lo = [f64::INFINITY; 3];
    for v in gyro {
        for a in 0..3 {
            hi[a] = hi[a].max(v[a]);
            lo[a] = lo[a].min(v[a]);
        }
    }
    let mut out = Vec::new();
    for (k, tr) in transitions.iter().enumerate() {
        for a in 0..3 {
            let (top, bottom) = (hi[a] - bias[a], bias[a] - lo[a]);
            let near =
                |x: f64| (top > 0.0 && x - bias[a] >= 0.99 * top) || (bottom > 0.0 && bias[a] - x >= 0.99 * bottom);
            let flat = 1e-9 * (hi[a] - lo[a]).abs();
            let (mut run, mut longest, mut last) = (0, 0, f64::NAN);
            for v in gyro.get(tr.start..=tr.end).unwrap_or(&[]) {
                run = match (near(v[a]), (v[a] - last).abs() <= flat) {
                    (true, true) => run + 1,
                    (true, false) => 1,
                    _ => 0,
                };
                last = v[a];
                longest = longest.max(run);
            }
            if longest >= 3 {
                out.push((k, a, longest));
            }
        }
    }
    out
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
    times: &Times,
    gyro: &[[f64; 3]],
    n_params: usize,
) -> Vec<String> {
    let mut w = Vec::new();
    let axis = ['x', 'y', 'z'];
    let p = c.params.to_array();
    // Each turn gives two independent residuals (a direction on the unit sphere).
    let dof = (2 * transitions.len()).saturating_sub(n_params);
    if dof < 12 {
        w.push(format!(
            "only {} turns for the gyroscope's {n_params} parameters ({dof} degrees of freedom): its uncertainties themselves are uncertain; 30 poses are recommended",
            transitions.len()
        ));
    }
    // The largest turn about each axis, from the calibrated rates.
    let mut max_turn = [0.0f64; 3];
    let mut axes: Vec<[f64; 3]> = Vec::new();
    let Some(m) = inverse3(&kt(&p)) else { return w };
    let bias = c.params.bias();
    for tr in transitions {
        let mut acc = [0.0; 3];
        for i in tr.start..tr.end.min(gyro.len().saturating_sub(1)) {
            let wv = calibrate(&m, &bias, gyro[i]);
            let dt = times.get(i + 1).unwrap_or(0.0) - times.get(i).unwrap_or(0.0);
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
        } else if !rel.is_finite() || rel >= GYRO_SCALE_REL_SIGMA_LIMIT {
            w.push(format!("gyro {} scale poorly determined: 1σ is {:.2} % of it", axis[a], 100.0 * rel));
        }
    }
    for i in 3..9 {
        if !c.sigma[i].is_finite() || c.sigma[i] >= GYRO_MISALIGNMENT_SIGMA_LIMIT_RAD {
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
        let exact = [
            (th / 2.0).cos(),
            w[0] / nw * (th / 2.0).sin(),
            w[1] / nw * (th / 2.0).sin(),
            w[2] / nw * (th / 2.0).sin(),
        ];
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
            assert!(
                angle_between(q_rk4, q_mag) < 1e-3 * e_rk4,
                "rate {rate}: {:e} rad apart",
                angle_between(q_rk4, q_mag)
            );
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
            assert!(
                diff / scale < 1e-6,
                "column {c} ({}): relative difference {:e}",
                GYRO_PARAM_NAMES[c],
                diff / scale
            );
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
}
