//! The sphere and the ellipsoid, by Levenberg–Marquardt with analytic Jacobians.
//!
//! Residual of a point `x` (raw, input units): `r = ‖S (x − b)‖ − R`. The sphere fits
//! `[R, b]` with S = I from the linear least-squares sphere (`‖x‖² = 2 x·c + d`, which has
//! one closed-form solution and never a negative radius); the ellipsoid then fits `[b, S]`
//! with R held at the sphere's value, so that S is dimensionless and relative to the radius,
//! as PX4's `lm_mag_fit` does (its own start, R = 0.2 G from b = 0, gives a negative radius on
//! its test recording in the first two steps).

use levenberg_marquardt::LevenbergMarquardt;
use nalgebra::{DMatrix, DVector, Matrix4, Vector3, Vector4};

use super::{MagCalibration, MagError, MagParams, N_MAG};
use crate::calib::lm::{Model, Problem, SolveReport, describe_termination};

/// The sphere: centre, radius, their 1σ and each point's residual (input units).
#[derive(Debug, Clone, PartialEq)]
pub struct Sphere {
    pub offset: [f64; 3],
    pub radius: f64,
    pub sigma_offset: [f64; 3],
    pub sigma_radius: f64,
    pub residuals: Vec<f64>,
    pub solve: SolveReport,
}

/// The ellipsoid: b and S (R = identity), their 1σ (order of the magnetometer's parameters,
/// R's NaN), and each point's residual (input units).
#[derive(Debug, Clone, PartialEq)]
pub struct Ellipsoid {
    pub params: MagParams,
    pub sigma: [f64; N_MAG],
    pub residuals: Vec<f64>,
    pub solve: SolveReport,
}

/// The linear least-squares sphere through `points`: (centre, radius); `None` when the
/// points do not span 3-D.
pub fn linear_sphere(points: &[[f64; 3]]) -> Option<([f64; 3], f64)> {
    // ‖x‖² = 2 c·x + d, unknowns (c, d): normal equations accumulated in one pass.
    let mut ata = Matrix4::<f64>::zeros();
    let mut atb = Vector4::<f64>::zeros();
    // Centred on the mean for conditioning.
    let n = points.len() as f64;
    let mean = points.iter().fold(Vector3::zeros(), |s, p| s + Vector3::from(*p)) / n;
    for p in points {
        let x = Vector3::from(*p) - mean;
        let row = Vector4::new(2.0 * x.x, 2.0 * x.y, 2.0 * x.z, 1.0);
        ata += row * row.transpose();
        atb += row * x.norm_squared();
    }
    let sol = ata.lu().solve(&atb)?;
    let c = Vector3::new(sol[0], sol[1], sol[2]);
    let r2 = sol[3] + c.norm_squared();
    if !(r2.is_finite() && r2 > 0.0) {
        return None;
    }
    let centre = c + mean;
    Some(([centre.x, centre.y, centre.z], r2.sqrt()))
}

/// The sphere model over `[R, bx, by, bz]`.
pub(super) struct SphereModel<'a> {
    pub(super) points: &'a [[f64; 3]],
}

impl Model for SphereModel<'_> {
    fn residuals(&self, x: &[f64]) -> Option<DVector<f64>> {
        let b = Vector3::new(x[1], x[2], x[3]);
        Some(DVector::from_iterator(
            self.points.len(),
            self.points.iter().map(|p| (Vector3::from(*p) - b).norm() - x[0]),
        ))
    }

    fn jacobian(&self, x: &[f64]) -> Option<(DMatrix<f64>, f64)> {
        let b = Vector3::new(x[1], x[2], x[3]);
        let mut j = DMatrix::zeros(self.points.len(), 4);
        let mut cost = 0.0;
        for (i, p) in self.points.iter().enumerate() {
            let v = Vector3::from(*p) - b;
            let n = v.norm();
            if n == 0.0 {
                return None;
            }
            let r = n - x[0];
            cost += r * r;
            j[(i, 0)] = -1.0;
            for a in 0..3 {
                j[(i, 1 + a)] = -v[a] / n;
            }
        }
        Some((j, cost))
    }
}

/// The ellipsoid model over `[s_xx, s_yy, s_zz, s_xy, s_xz, s_yz, bx, by, bz]`, radius held.
pub(super) struct EllipsoidModel<'a> {
    pub(super) points: &'a [[f64; 3]],
    pub(super) radius: f64,
}

fn s_of(x: &[f64]) -> nalgebra::Matrix3<f64> {
    nalgebra::Matrix3::new(x[0], x[3], x[4], x[3], x[1], x[5], x[4], x[5], x[2])
}

impl Model for EllipsoidModel<'_> {
    fn residuals(&self, x: &[f64]) -> Option<DVector<f64>> {
        let s = s_of(x);
        let b = Vector3::new(x[6], x[7], x[8]);
        Some(DVector::from_iterator(
            self.points.len(),
            self.points.iter().map(|p| (s * (Vector3::from(*p) - b)).norm() - self.radius),
        ))
    }

    fn jacobian(&self, x: &[f64]) -> Option<(DMatrix<f64>, f64)> {
        let s = s_of(x);
        let b = Vector3::new(x[6], x[7], x[8]);
        let mut j = DMatrix::zeros(self.points.len(), 9);
        let mut cost = 0.0;
        for (i, p) in self.points.iter().enumerate() {
            let v = Vector3::from(*p) - b;
            let w = s * v;
            let n = w.norm();
            if n == 0.0 {
                return None;
            }
            let r = n - self.radius;
            cost += r * r;
            let u = w / n; // dr/dw
            j[(i, 0)] = u.x * v.x;
            j[(i, 1)] = u.y * v.y;
            j[(i, 2)] = u.z * v.z;
            j[(i, 3)] = u.x * v.y + u.y * v.x;
            j[(i, 4)] = u.x * v.z + u.z * v.x;
            j[(i, 5)] = u.y * v.z + u.z * v.y;
            let db = -(s * u); // S symmetric: Sᵀ u = S u
            j[(i, 6)] = db.x;
            j[(i, 7)] = db.y;
            j[(i, 8)] = db.z;
        }
        Some((j, cost))
    }
}

/// A solve's outcome: the solution, its residuals, the 1σ of each parameter and the report.
struct Solved<const N: usize> {
    x: Vec<f64>,
    residuals: Vec<f64>,
    sigma: [f64; N],
    report: SolveReport,
}

/// Levenberg–Marquardt over every parameter of `model` from `start` (`N` parameters), with σ
/// and the condition of JᵀJ at the solution.
fn solve<M: Model, const N: usize>(model: M, start: &[f64; N]) -> Result<Solved<N>, MagError> {
    let problem = Problem::new(model, start, (0..N).collect(), None);
    let (problem, report) = LevenbergMarquardt::new().with_patience(200).minimize(problem);
    if !report.termination.was_successful() {
        return Err(MagError::Failed(describe_termination(&report.termination)));
    }
    let x = problem.full();
    if x.iter().any(|v| !v.is_finite()) {
        return Err(MagError::Failed("the solution is not finite".into()));
    }
    let (jac, cost) = problem.full_jacobian().ok_or_else(|| MagError::Failed("the Jacobian is not finite".into()))?;
    let residuals: Vec<f64> = problem.model.residuals(&x).map(|r| r.iter().copied().collect()).unwrap_or_default();
    let dof = jac.nrows().saturating_sub(N);
    let rv = if dof > 0 { cost / dof as f64 } else { f64::NAN };
    let (sigma, _, condition) = crate::calib::fit::uncertainty::<N>(&jac, &(0..N).collect::<Vec<_>>(), rv);
    Ok(Solved { x, residuals, sigma, report: problem.report(&report, cost, rv, condition) })
}

/// The sphere through `points` (input units).
pub fn sphere(points: &[[f64; 3]]) -> Result<Sphere, MagError> {
    let (c, r) =
        linear_sphere(points).ok_or_else(|| MagError::Failed("the points do not span three dimensions".into()))?;
    sphere_from(points, [r, c[0], c[1], c[2]])
}

/// The sphere from a given start `[R, bx, by, bz]`.
pub fn sphere_from(points: &[[f64; 3]], start: [f64; 4]) -> Result<Sphere, MagError> {
    let Solved { x, residuals, sigma, report: solve } = self::solve(SphereModel { points }, &start)?;
    let radius = x[0].abs();
    if radius.is_nan() || radius <= 0.0 {
        return Err(MagError::Failed("the sphere has no radius".into()));
    }
    Ok(Sphere {
        offset: [x[1], x[2], x[3]],
        radius,
        sigma_offset: [sigma[1], sigma[2], sigma[3]],
        sigma_radius: sigma[0],
        residuals,
        solve,
    })
}

/// The ellipsoid through `points`, starting from (and with the radius of) `sphere`.
pub fn ellipsoid(points: &[[f64; 3]], sphere: &Sphere) -> Result<Ellipsoid, MagError> {
    let start = [1.0, 1.0, 1.0, 0.0, 0.0, 0.0, sphere.offset[0], sphere.offset[1], sphere.offset[2]];
    let model = EllipsoidModel { points, radius: sphere.radius };
    let Solved { x, residuals, sigma: s9, report: solve } = self::solve(model, &start)?;
    let params = MagParams::from_array([x[0], x[1], x[2], x[3], x[4], x[5], 0.0, 0.0, 0.0, x[6], x[7], x[8]]);
    if params.s_matrix().symmetric_eigenvalues().iter().any(|e| *e <= 0.0) {
        return Err(MagError::Failed(
            "the soft-iron matrix is not positive definite (the points are not an ellipsoid about one centre)".into(),
        ));
    }
    let mut sigma = [f64::NAN; N_MAG];
    sigma[..6].copy_from_slice(&s9[..6]);
    sigma[9..].copy_from_slice(&s9[6..]);
    Ok(Ellipsoid { params, sigma, residuals, solve })
}

/// 1σ of a soft-iron term above which it is reported as not pinned down.
pub const SOFT_SIGMA_LIMIT: f64 = 0.02;
/// 1σ of the offset, as a fraction of the radius, above which it is reported.
pub const OFFSET_SIGMA_LIMIT: f64 = 0.02;
/// 1σ of an alignment angle above which it is reported, rad (≈ 1°).
pub const ALIGN_SIGMA_LIMIT: f64 = 0.0175;

/// Plain-word warnings for terms that the data do not pin down.
pub(super) fn observability_warnings(cal: &MagCalibration) -> Vec<String> {
    let names = super::MAG_PARAM_NAMES;
    let mut w = Vec::new();
    let p = cal.params.to_array();
    for i in 0..N_MAG {
        let s = cal.sigma[i];
        if !s.is_finite() {
            continue;
        }
        let (limit, what) = match i {
            0..=5 => (SOFT_SIGMA_LIMIT, "soft-iron term"),
            6..=8 => (ALIGN_SIGMA_LIMIT, "alignment angle"),
            _ => (OFFSET_SIGMA_LIMIT * cal.field.radius, "hard-iron offset"),
        };
        if s > limit {
            w.push(format!(
                "{} ({what}) is not pinned down: {:.4} ± {:.4} (1σ); the directions turned through do not determine it",
                names[i], p[i], s
            ));
        }
    }
    w
}
