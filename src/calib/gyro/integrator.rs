//! The turn between two poses integrated on the unit quaternion (fourth-order Magnus steps),
//! and the residual's closed-form derivatives (see the module docs of the gyroscope).

use super::*;

/// Hamilton product a ⊗ b of quaternions (w, x, y, z).
///
/// This file's quaternion and 3×3 helpers stand beside nalgebra because the integration of
/// every turn at every Jacobian is the gyroscope fit's hot loop: on a turn of 10 000 steps,
/// `qmul(q, exp_quat(φ))` against nalgebra's `q * UnitQuaternion::from_scaled_axis(φ)` is
/// measured by `cargo bench --bench engine -- gyro_helpers` (figures in docs/figures.md).
#[inline]
pub fn qmul(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

pub(super) fn normalise(q: [f64; 4]) -> [f64; 4] {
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
pub(super) fn integrate(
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
pub(super) struct ResidualDerivatives {
    pub(super) r: [f64; 3],
    /// The angle the calibrated gyroscope turned through, degrees.
    pub(super) turned_deg: f64,
    pub(super) d_m: [[f64; 3]; 9],
    pub(super) d_b: M3,
}

/// The residual of one transition and its exact derivatives, in two passes: forward, the
/// increments p_n = exp(½φ_n); backward, the suffix rotations B_n, so that a change δφ_n
/// of step n moves the end by `R(B_n)ᵀ J_r(φ_n) δφ_n` (in the end frame), and δφ_n is
/// linear in the two rates of the step. With `v = Rᵀ u_from`, `δr = v × δφ_end`.
pub(super) fn residual_derivatives(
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
    let turned_deg = 2.0 * crate::calib::model::norm3([q[1], q[2], q[3]]).atan2(q[0].abs()).to_degrees();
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

/// R(q)ᵀ u for a unit quaternion.
pub(super) fn rotate_back(q: [f64; 4], u: [f64; 3]) -> [f64; 3] {
    mat_vec(&transpose(&rotation_matrix(q)), u)
}
