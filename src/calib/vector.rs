//! The vector estimator, for poses of known orientation: minimise
//! Σ‖h(f̄_k, X) − g·Q u_k‖² over the nine parameters X and the rotation Q of the fixture
//! into the sensor frame, where u_k is pose k's up direction in the fixture's frame
//! ([`super::orientations`]). Unlike the norm cost, which sees only ‖h‖, it makes the
//! sensor's mounting rotation observable, and with it pins the biases and scales down.
//!
//! Q = R_z(yaw) R_y(pitch) R_x(roll) maps fixture-frame vectors into the sensor frame
//! (angles in rad). K T Q together is a general 3×3 matrix (an RQ decomposition), so the
//! twelve unknowns are identifiable from four or more poses not in one plane.
//!
//! Also here: the textbook closed form of the six-position test, per axis
//! bias = (f₊ + f₋)/2 and scale = (f₊ − f₋)/(2g), as a cross-check.

use levenberg_marquardt::LevenbergMarquardt;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use super::fit::{FitError, uncertainty};
use super::lm::{SolveReport, describe_termination};
use super::model::{N_PARAMS, Params};

/// Unknowns of the vector fit: X, then roll, pitch, yaw.
pub const N_VECTOR: usize = N_PARAMS + 3;

/// Q = R_z(yaw) R_y(pitch) R_x(roll).
pub fn rotation(roll: f64, pitch: f64, yaw: f64) -> Matrix3<f64> {
    rz(yaw) * ry(pitch) * rx(roll)
}

fn rx(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}
fn ry(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}
fn rz(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}
fn drx(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(0.0, 0.0, 0.0, 0.0, -s, -c, 0.0, c, -s)
}
fn dry(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(-s, 0.0, c, 0.0, 0.0, 0.0, -c, 0.0, -s)
}
fn drz(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(-s, -c, 0.0, c, -s, 0.0, 0.0, 0.0, 0.0)
}

/// Roll, pitch and yaw (rad) of a rotation Q = R_z(yaw) R_y(pitch) R_x(roll).
pub fn angles(q: &Matrix3<f64>) -> [f64; 3] {
    let pitch = (-q[(2, 0)]).clamp(-1.0, 1.0).asin();
    let roll = q[(2, 1)].atan2(q[(2, 2)]);
    let yaw = q[(1, 0)].atan2(q[(0, 0)]);
    [roll, pitch, yaw]
}

/// The rotation that best carries the directions `from` onto `to` (Kabsch: the SVD of
/// Σ to_k from_kᵀ, its determinant kept +1).
pub fn best_rotation(from: &[[f64; 3]], to: &[[f64; 3]]) -> Matrix3<f64> {
    let mut m = Matrix3::zeros();
    for (a, b) in from.iter().zip(to) {
        m += Vector3::from(*b) * Vector3::from(*a).transpose();
    }
    let svd = m.svd(true, true);
    let (Some(u), Some(vt)) = (svd.u, svd.v_t) else { return Matrix3::identity() };
    let d = (u * vt).determinant().signum();
    u * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * vt
}

/// One pose's vector residual h − g Q u: its size (mg of g) and the angle between h and
/// Q u (mrad).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PoseResidual {
    pub mg: f64,
    pub mrad: f64,
}

/// The vector fit's outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct VectorFit {
    pub params: Params,
    /// 1σ of X, then of roll, pitch, yaw (rad).
    pub sigma: [f64; N_VECTOR],
    pub correlation: [[f64; N_VECTOR]; N_VECTOR],
    /// Roll, pitch, yaw of Q (rad).
    pub mount: [f64; 3],
    pub q: Matrix3<f64>,
    /// Cost Σ‖r‖² (input units… m²/s⁴ after calibration), its variance per degree of freedom.
    pub solve: SolveReport,
    pub residuals: Vec<PoseResidual>,
}

struct VectorModel<'a> {
    means: &'a [[f64; 3]],
    ups: &'a [[f64; 3]],
    g: f64,
}

fn split(full: &[f64]) -> (Params, [f64; 3]) {
    let mut x = [0.0; N_PARAMS];
    x.copy_from_slice(&full[..N_PARAMS]);
    (Params::from_array(x), [full[N_PARAMS], full[N_PARAMS + 1], full[N_PARAMS + 2]])
}

impl super::lm::Model for VectorModel<'_> {
    fn residuals(&self, full: &[f64]) -> Option<DVector<f64>> {
        let (p, [r, pi, y]) = split(full);
        let q = rotation(r, pi, y);
        let mut out = DVector::zeros(3 * self.means.len());
        for (k, (m, u)) in self.means.iter().zip(self.ups).enumerate() {
            let h = p.apply(*m);
            let e = q * Vector3::from(*u) * self.g;
            for i in 0..3 {
                out[3 * k + i] = h[i] - e[i];
            }
        }
        Some(out)
    }

    /// The analytic Jacobian: ∂h/∂X from the model, −g (∂Q/∂angle) u for the angles.
    fn jacobian(&self, full: &[f64]) -> Option<(DMatrix<f64>, f64)> {
        let (p, [r, pi, y]) = split(full);
        let q = rotation(r, pi, y);
        let dq = [rz(y) * ry(pi) * drx(r), rz(y) * dry(pi) * rx(r), drz(y) * ry(pi) * rx(r)];
        let mut j = DMatrix::zeros(3 * self.means.len(), N_VECTOR);
        let mut cost = 0.0;
        for (k, (m, u)) in self.means.iter().zip(self.ups).enumerate() {
            let (h, d) = p.apply_with_jacobian(*m);
            let u = Vector3::from(*u);
            let e = q * u * self.g;
            for i in 0..3 {
                let res = h[i] - e[i];
                cost += res * res;
                for (c, col) in d.iter().enumerate() {
                    j[(3 * k + i, c)] = col[i];
                }
                for (a, dqa) in dq.iter().enumerate() {
                    j[(3 * k + i, N_PARAMS + a)] = -self.g * (dqa * u)[i];
                }
            }
        }
        Some((j, cost))
    }
}

/// The fewest poses for the twelve unknowns (three equations each).
pub const MIN_VECTOR_POSES: usize = 4;

/// Fit X and Q to pose means (input units) whose up directions in the fixture's frame are
/// `ups`, for gravity `g` (m/s²), starting from `start` (the norm fit's, or the data's guess).
pub fn fit_vector(means: &[[f64; 3]], ups: &[[f64; 3]], g: f64, start: &Params) -> Result<VectorFit, FitError> {
    if means.len() != ups.len() {
        return Err(FitError::Failed(format!("{} poses but {} listed directions", means.len(), ups.len())));
    }
    if means.len() < MIN_VECTOR_POSES {
        return Err(FitError::TooFewPoses { found: means.len() });
    }
    // Q's start: the rotation that carries the listed ups onto the start's calibrated ones.
    let dirs: Vec<[f64; 3]> = means.iter().map(|m| super::plan::normalize(start.apply(*m))).collect();
    let q0 = best_rotation(ups, &dirs);
    let mut x0 = start.to_array().to_vec();
    x0.extend(angles(&q0));
    let model = VectorModel { means, ups, g };
    let problem = super::lm::Problem::new(model, &x0, (0..N_VECTOR).collect(), None);
    let (problem, report) = LevenbergMarquardt::new().with_patience(200).minimize(problem);
    if !report.termination.was_successful() {
        return Err(FitError::Failed(describe_termination(&report.termination)));
    }
    let full = problem.full();
    if full.iter().any(|v| !v.is_finite()) {
        return Err(FitError::Failed("the solution is not finite".into()));
    }
    let (params, mount) = split(&full);
    let q = rotation(mount[0], mount[1], mount[2]);
    let (jac, cost) = problem.full_jacobian().ok_or_else(|| FitError::Failed("the Jacobian is not finite".into()))?;
    let dof = (3 * means.len()).saturating_sub(N_VECTOR);
    let variance = if dof > 0 { cost / dof as f64 } else { f64::NAN };
    let (sigma, correlation, condition) = uncertainty::<N_VECTOR>(&jac, &problem.active, variance);
    let residuals = means
        .iter()
        .zip(ups)
        .map(|(m, u)| {
            let h = Vector3::from(params.apply(*m));
            let e = q * Vector3::from(*u) * g;
            PoseResidual { mg: (h - e).norm() / g * 1000.0, mrad: h.angle(&e) * 1000.0 }
        })
        .collect();
    Ok(VectorFit {
        params,
        sigma,
        correlation,
        mount,
        q,
        solve: problem.report(&report, cost, variance, condition),
        residuals,
    })
}

/// The six-position test's closed form: per axis, the means with that axis up (f₊) and
/// down (f₋), bias = (f₊ + f₋)/2 and scale = (f₊ − f₋)/(2g) (input units, input units per
/// m/s²); `axes[i] = [index of +i up, index of −i up]`.
pub fn closed_form_six(means: &[[f64; 3]], axes: [[usize; 2]; 3], g: f64) -> ([f64; 3], [f64; 3]) {
    let mut scale = [0.0; 3];
    let mut bias = [0.0; 3];
    for i in 0..3 {
        let (up, down) = (means[axes[i][0]][i], means[axes[i][1]][i]);
        bias[i] = 0.5 * (up + down);
        scale[i] = (up - down) / (2.0 * g);
    }
    (scale, bias)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::lm::Model;

    fn truth() -> Params {
        Params::from_array([1.01, 0.985, 1.004, 0.004, -0.006, 0.003, 0.12, -0.08, 0.2])
    }

    /// Noise-free means of poses `ups` (fixture frame) with the fixture mounted at `q`.
    fn means(p: &Params, ups: &[[f64; 3]], q: &Matrix3<f64>, g: f64) -> Vec<[f64; 3]> {
        ups.iter()
            .map(|u| {
                let f = q * Vector3::from(*u) * g;
                p.distort([f[0], f[1], f[2]])
            })
            .collect()
    }

    #[test]
    fn angles_invert_the_rotation() {
        let q = rotation(0.01, -0.02, 0.3);
        let a = angles(&q);
        assert!((a[0] - 0.01).abs() < 1e-12 && (a[1] + 0.02).abs() < 1e-12 && (a[2] - 0.3).abs() < 1e-12);
        let from = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        let to: Vec<[f64; 3]> = from.iter().map(|v| (q * Vector3::from(*v)).into()).collect();
        assert!((best_rotation(&from, &to) - q).norm() < 1e-12);
    }

    #[test]
    fn the_jacobian_is_the_numerical_one() {
        let g = 9.80665;
        let ups = crate::calib::orientations::PoseList::built_in("18").unwrap().ups;
        let q = rotation(0.004, -0.002, 0.003);
        let m = means(&truth(), &ups, &q, g);
        let model = VectorModel { means: &m, ups: &ups, g };
        let mut x = truth().to_array().to_vec();
        x.extend([0.01, 0.02, -0.015]);
        let (analytic, _) = model.jacobian(&x).unwrap();
        for c in 0..N_VECTOR {
            let h = 1e-6 * x[c].abs().max(1.0);
            let (mut a, mut b) = (x.clone(), x.clone());
            a[c] += h;
            b[c] -= h;
            let numeric = (model.residuals(&a).unwrap() - model.residuals(&b).unwrap()) / (2.0 * h);
            let err = (analytic.column(c) - &numeric).amax();
            assert!(err < 1e-5 * numeric.amax().max(1.0), "column {c}: {err}");
        }
    }

    #[test]
    fn noise_free_poses_give_the_parameters_and_the_mount_back() {
        let g = 9.80665;
        let q = rotation(0.0123, -0.0081, 0.0305);
        for set in ["6", "12", "18", "robot30"] {
            let ups = crate::calib::orientations::PoseList::built_in(set).unwrap().ups;
            let m = means(&truth(), &ups, &q, g);
            let start = super::super::fit::initial_guess(&m, g).unwrap();
            let v = fit_vector(&m, &ups, g, &start).unwrap();
            for (a, b) in v.params.to_array().iter().zip(truth().to_array()) {
                assert!((a - b).abs() < 1e-8, "{set}: {:?}", v.params);
            }
            for (a, b) in v.mount.iter().zip([0.0123, -0.0081, 0.0305]) {
                assert!((a - b).abs() < 1e-9, "{set}: {:?}", v.mount);
            }
        }
    }

    #[test]
    fn the_six_position_closed_form_agrees_with_the_fit() {
        let g = 9.80665;
        // No misalignment and no mount: the closed form is exact then.
        let p = Params::from_array([1.02, 0.99, 1.005, 0.0, 0.0, 0.0, 0.3, -0.1, 0.05]);
        let list = crate::calib::orientations::PoseList::built_in("6").unwrap();
        let m = means(&p, &list.ups, &Matrix3::identity(), g);
        let (scale, bias) = closed_form_six(&m, list.six_position_axes().unwrap(), g);
        let v = fit_vector(&m, &list.ups, g, &super::super::fit::initial_guess(&m, g).unwrap()).unwrap();
        let x = v.params.to_array();
        for i in 0..3 {
            assert!((scale[i] - x[i]).abs() < 1e-9 && (bias[i] - x[6 + i]).abs() < 1e-9, "{scale:?} {bias:?} {x:?}");
        }
    }
}
