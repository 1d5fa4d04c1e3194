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

impl Rows for SphereModel<'_> {
    const N: usize = 4;

    fn points(&self) -> &[[f64; 3]] {
        self.points
    }

    fn row(&self, x: &[f64], p: &[f64; 3], j: &mut [f64]) -> Option<f64> {
        let v = Vector3::from(*p) - Vector3::new(x[1], x[2], x[3]);
        let n = v.norm();
        if n == 0.0 {
            return None;
        }
        j[0] = -1.0;
        for a in 0..3 {
            j[1 + a] = -v[a] / n;
        }
        Some(n - x[0])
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

impl Rows for EllipsoidModel<'_> {
    const N: usize = 9;

    fn points(&self) -> &[[f64; 3]] {
        self.points
    }

    fn row(&self, x: &[f64], p: &[f64; 3], j: &mut [f64]) -> Option<f64> {
        let s = s_of(x);
        let v = Vector3::from(*p) - Vector3::new(x[6], x[7], x[8]);
        let w = s * v;
        let n = w.norm();
        if n == 0.0 {
            return None;
        }
        let u = w / n; // dr/dw
        j[0] = u.x * v.x;
        j[1] = u.y * v.y;
        j[2] = u.z * v.z;
        j[3] = u.x * v.y + u.y * v.x;
        j[4] = u.x * v.z + u.z * v.x;
        j[5] = u.y * v.z + u.z * v.y;
        let db = -(s * u); // S symmetric: Sᵀ u = S u
        j[6] = db.x;
        j[7] = db.y;
        j[8] = db.z;
        Some(n - self.radius)
    }
}

/// A model of one residual per point, with its analytic Jacobian row: the full residual
/// vector and Jacobian, and the normal equations in one pass, come from it.
pub(super) trait Rows {
    /// Parameters.
    const N: usize;
    fn points(&self) -> &[[f64; 3]];
    /// The residual of point `p` at `x`, its derivatives written into `j` (`None`: not
    /// defined there).
    fn row(&self, x: &[f64], p: &[f64; 3], j: &mut [f64]) -> Option<f64>;
}

impl<R: Rows> Model for R {
    fn residuals(&self, x: &[f64]) -> Option<DVector<f64>> {
        let mut j = vec![0.0; R::N];
        let r: Option<Vec<f64>> = self.points().iter().map(|p| self.row(x, p, &mut j)).collect();
        r.map(DVector::from_vec)
    }

    fn jacobian(&self, x: &[f64]) -> Option<(DMatrix<f64>, f64)> {
        let pts = self.points();
        let mut jac = DMatrix::zeros(pts.len(), R::N);
        let mut row = vec![0.0; R::N];
        let mut cost = 0.0;
        for (i, p) in pts.iter().enumerate() {
            let r = self.row(x, p, &mut row)?;
            cost += r * r;
            for (k, v) in row.iter().enumerate() {
                jac[(i, k)] = *v;
            }
        }
        Some((jac, cost))
    }
}

/// A model handed to the solver in its reduced form: at each point x, with J = Q R the
/// Jacobian of the `inner` model (n columns, one row per point), the residual
/// `[Qᵀ r ; ‖(I − Q Qᵀ) r‖]` and the Jacobian `[R ; 0]` (n + 1 rows).
///
/// The solver's model `‖r̃ + J̃ p‖²` is then exactly `‖r + J p‖²`, its cost `‖r̃‖²` exactly
/// `‖r‖²`, `J̃ᵀ r̃ = Jᵀ r` and the column norms the same: every step, ratio and convergence
/// test of Levenberg–Marquardt is the full problem's, while the solver's own pivoted QR runs
/// on n + 1 rows instead of one per point. R comes from the Cholesky factor of JᵀJ (a
/// matrix product, fast); where JᵀJ is not positive definite the full rows are handed over.
struct Reduced<M> {
    inner: M,
    /// The last point reduced, its residual and Jacobian.
    cache: std::cell::RefCell<Option<ReducedAt>>,
}

/// A point, the reduced residual and Jacobian there, and the full cost Σ r².
type ReducedAt = (Vec<f64>, DVector<f64>, DMatrix<f64>, f64);

impl<M: Rows> Reduced<M> {
    fn new(inner: M) -> Self {
        Self { inner, cache: std::cell::RefCell::new(None) }
    }

    fn at(&self, x: &[f64]) -> Option<(DVector<f64>, DMatrix<f64>, f64)> {
        if let Some((cx, r, j, cost)) = self.cache.borrow().as_ref()
            && cx.as_slice() == x
        {
            return Some((r.clone(), j.clone(), *cost));
        }
        // JᵀJ, Jᵀr and rᵀr in one pass over the points, J never stored.
        let n = M::N;
        let mut ata = DMatrix::<f64>::zeros(n, n);
        let mut atr = DVector::<f64>::zeros(n);
        let mut cost = 0.0;
        let mut row = vec![0.0; n];
        for p in self.inner.points() {
            let r = self.inner.row(x, p, &mut row)?;
            cost += r * r;
            for a in 0..n {
                atr[a] += row[a] * r;
                for b in a..n {
                    ata[(a, b)] += row[a] * row[b];
                }
            }
        }
        for a in 0..n {
            for b in 0..a {
                ata[(a, b)] = ata[(b, a)];
            }
        }
        let (rr, jj) = match ata.cholesky() {
            Some(ch) => {
                let l = ch.l();
                let y = l.solve_lower_triangular(&atr).unwrap_or_else(|| DVector::zeros(n));
                let mut rr = DVector::zeros(n + 1);
                rr.rows_mut(0, n).copy_from(&y);
                rr[n] = (cost - y.norm_squared()).max(0.0).sqrt();
                let mut jj = DMatrix::zeros(n + 1, n);
                jj.view_mut((0, 0), (n, n)).copy_from(&l.transpose());
                (rr, jj)
            }
            // Not positive definite (degenerate points): the full rows, as they are.
            None => (self.inner.residuals(x)?, self.inner.jacobian(x)?.0),
        };
        *self.cache.borrow_mut() = Some((x.to_vec(), rr.clone(), jj.clone(), cost));
        Some((rr, jj, cost))
    }
}

impl<M: Rows> Model for Reduced<M> {
    fn residuals(&self, x: &[f64]) -> Option<DVector<f64>> {
        self.at(x).map(|(r, _, _)| r)
    }

    fn jacobian(&self, x: &[f64]) -> Option<(DMatrix<f64>, f64)> {
        self.at(x).map(|(_, j, cost)| (j, cost))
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
fn solve<M: Rows, const N: usize>(model: M, start: &[f64; N]) -> Result<Solved<N>, MagError> {
    let problem = Problem::new(Reduced::new(model), start, (0..N).collect(), None);
    let (problem, report) = LevenbergMarquardt::new().with_patience(200).minimize(problem);
    if !report.termination.was_successful() {
        return Err(MagError::Failed(describe_termination(&report.termination)));
    }
    let x = problem.full();
    if x.iter().any(|v| !v.is_finite()) {
        return Err(MagError::Failed("the solution is not finite".into()));
    }
    // σ from the reduced Jacobian at the solution: its JᵀJ is the full one's.
    let (_, jac, cost) = problem.model.at(&x).ok_or_else(|| MagError::Failed("the Jacobian is not finite".into()))?;
    let residuals: Vec<f64> =
        problem.model.inner.residuals(&x).map(|r| r.iter().copied().collect()).unwrap_or_default();
    let dof = residuals.len().saturating_sub(N);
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
