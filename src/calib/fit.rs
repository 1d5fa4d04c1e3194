//! The multi-position fit: a Levenberg–Marquardt problem over static-pose means, with
//! its analytic Jacobian, the parameter covariance and the observability checks.
//!
//! Cost (paper eq. 8, the default): `G(X) = Σ_k r_k²` with `r_k = ‖h(f̄_k, X)‖² − g²`
//! (m⁴/s⁴). With [`Residual::Norm`] `r_k = ‖h(f̄_k, X)‖ − g` (m/s², the form of the
//! imu_tk library). The solver is the `levenberg-marquardt` crate; the outcome is
//! data ([`FitOutcome`] or [`FitError`]), never a panic.
//!
//! Uncertainty: `cov = σ² (JᵀJ)⁻¹` with `σ² = G/(N − 9)` at the solution, so a
//! 1σ value per parameter and the correlation matrix.
//!
//! Sign: the cost depends only on norms, so the sign of each scale factor is not
//! observable; LM keeps the signs of the initial guess.

use levenberg_marquardt::LevenbergMarquardt;
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

pub use super::lm::SolveReport;
use super::lm::describe_termination;
use super::model::{N_PARAMS, PARAM_NAMES, Params, norm3};

/// Which residual the cost sums.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Residual {
    /// `‖h‖² − g²` (paper eq. 8).
    #[default]
    Squared,
    /// `‖h‖ − g` (imu_tk).
    Norm,
}

impl Residual {
    /// The residual of one calibrated pose vector `f` against gravity magnitude `g`.
    pub fn of(self, f: [f64; 3], g: f64) -> f64 {
        match self {
            Residual::Squared => f[0] * f[0] + f[1] * f[1] + f[2] * f[2] - g * g,
            Residual::Norm => norm3(f) - g,
        }
    }
}

/// Minimum number of poses for the nine parameters.
pub const MIN_POSES: usize = N_PARAMS;

/// Options of one fit.
#[derive(Clone, Copy, Default)]
pub struct FitOptions<'a> {
    /// Residual form of the cost.
    pub residual: Residual,
    /// Starting point; `None` derives one from the data ([`initial_guess`]).
    pub initial_guess: Option<Params>,
    /// Called once per LM iteration with (iteration, current cost G); return `false` to cancel.
    pub progress: Option<&'a dyn Fn(usize, f64) -> bool>,
}

/// Why no calibration came out.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    #[error("{found} usable poses, but the nine parameters need at least {MIN_POSES}: capture more orientations")]
    TooFewPoses { found: usize },
    #[error(
        "the {axis} axis barely changes between poses (spread {spread:.3e}): turn the IMU so that {axis} points up and down"
    )]
    NoSpread { axis: char, spread: f64 },
    #[error("a pose mean is not a finite number (pose {index})")]
    NonFinite { index: usize },
    #[error("gravity magnitude must be a positive number of m/s², got {0}")]
    BadGravity(f64),
    #[error("the fit was cancelled")]
    Cancelled,
    #[error("the fit did not converge: {0}")]
    Failed(String),
    /// The poses do not fit the list of known orientations (how, in words).
    #[error("{0}")]
    PoseList(String),
}

/// The result of a fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitOutcome {
    /// Estimated parameters.
    pub params: Params,
    /// 1σ of each parameter, order of X (NaN when not computable).
    pub sigma: [f64; N_PARAMS],
    /// Correlation matrix of the estimates, order of X.
    pub correlation: [[f64; N_PARAMS]; N_PARAMS],
    /// Cost (G = Σ r², m⁴/s⁴ for `squared`, m²/s⁴ for `norm`), G/(N − p), iterations, …
    #[serde(flatten)]
    pub solve: SolveReport,
    /// Per pose: ‖h(f̄_k)‖ − g in m/s² at the solution.
    pub norm_errors_mps2: Vec<f64>,
    /// Indices of parameters held at their initial value because the poses cannot determine them.
    pub held: Vec<usize>,
    /// Observability and quality warnings in plain words.
    pub warnings: Vec<String>,
}

impl FitOutcome {
    /// RMS of ‖h(f̄_k)‖ − g over the poses, m/s².
    pub fn rms_mps2(&self) -> f64 {
        rms(&self.norm_errors_mps2)
    }
}

/// Root mean square of a slice (0 for an empty one).
pub fn rms(v: &[f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
}

/// ‖h(f̄_k, X)‖ − g for every pose mean, m/s².
pub fn norm_errors(params: &Params, means: &[[f64; 3]], g: f64) -> Vec<f64> {
    means.iter().map(|m| norm3(params.apply(*m)) - g).collect()
}

/// A starting point from the data: per axis, scale = spread of the pose means / 2g and
/// bias = midpoint of the spread; no misalignment. Works for m/s², g and raw counts alike.
pub fn initial_guess(means: &[[f64; 3]], g: f64) -> Result<Params, FitError> {
    let mut x = [0.0; N_PARAMS];
    for axis in 0..3 {
        let (lo, hi) =
            means.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), m| (lo.min(m[axis]), hi.max(m[axis])));
        let spread = hi - lo;
        let scale_of_values = lo.abs().max(hi.abs()).max(f64::MIN_POSITIVE);
        if spread.is_nan() || spread <= 1e-6 * scale_of_values {
            return Err(FitError::NoSpread { axis: ['x', 'y', 'z'][axis], spread });
        }
        x[axis] = spread / (2.0 * g);
        x[6 + axis] = 0.5 * (hi + lo);
    }
    Ok(Params::from_array(x))
}

/// One pose's residual and its gradient with respect to X (a row of the Jacobian):
/// `dr/dX_j = 2 f·df/dX_j` for `squared`, `f·df/dX_j / ‖f‖` for `norm`.
pub fn residual_and_gradient(p: &Params, mean: [f64; 3], g: f64, residual: Residual) -> (f64, [f64; N_PARAMS]) {
    let (f, d) = p.apply_with_jacobian(mean);
    let factor = match residual {
        Residual::Squared => 2.0,
        Residual::Norm => 1.0 / norm3(f),
    };
    (residual.of(f, g), d.map(|dcol| factor * (f[0] * dcol[0] + f[1] * dcol[1] + f[2] * dcol[2])))
}

/// The poses' least-squares model over the nine parameters.
struct PoseModel<'a> {
    means: &'a [[f64; 3]],
    g: f64,
    residual: Residual,
}

fn params_of(full: &[f64]) -> Params {
    let mut a = [0.0; N_PARAMS];
    for (slot, v) in a.iter_mut().zip(full) {
        *slot = *v;
    }
    Params::from_array(a)
}

impl super::lm::Model for PoseModel<'_> {
    fn residuals(&self, full: &[f64]) -> Option<DVector<f64>> {
        let p = params_of(full);
        Some(DVector::from_iterator(self.means.len(), self.means.iter().map(|m| self.residual.of(p.apply(*m), self.g))))
    }

    /// The 9-column Jacobian, analytic, and the cost.
    fn jacobian(&self, full: &[f64]) -> Option<(DMatrix<f64>, f64)> {
        let p = params_of(full);
        let mut j = DMatrix::<f64>::zeros(self.means.len(), N_PARAMS);
        let mut cost = 0.0;
        for (k, m) in self.means.iter().enumerate() {
            let (r, row) = residual_and_gradient(&p, *m, self.g, self.residual);
            cost += r * r;
            for (col, v) in row.iter().enumerate() {
                j[(k, col)] = *v;
            }
        }
        Some((j, cost))
    }
}

/// Misalignments that the pose geometry cannot determine: `a_yz` needs a pose that loads
/// x and y together (|u_x u_y| ≥ 0.15 for the unit direction u), `a_zy` x and z, `a_zx`
/// y and z. With only poses near the six axis directions they enter the cost at second
/// order only, and the fit would wander along a flat valley.
pub fn unobservable_misalignments(params: &Params, means: &[[f64; 3]]) -> Vec<usize> {
    let dirs: Vec<[f64; 3]> = means.iter().map(|m| super::plan::normalize(params.apply(*m))).collect();
    [(3usize, (0usize, 1usize)), (4, (0, 2)), (5, (1, 2))]
        .into_iter()
        .filter(|(_, (a, b))| dirs.iter().map(|d| (d[*a] * d[*b]).abs()).fold(0.0, f64::max) < COUPLING_LIMIT)
        .map(|(i, _)| i)
        .collect()
}

/// Smallest |u_a u_b| over the best pose for a misalignment to count as observable.
pub const COUPLING_LIMIT: f64 = 0.15;

/// Fit the nine parameters to static-pose means (input units) for gravity `g` (m/s²).
pub fn fit(means: &[[f64; 3]], g: f64, options: &FitOptions) -> Result<FitOutcome, FitError> {
    if !(g.is_finite() && g > 0.0) {
        return Err(FitError::BadGravity(g));
    }
    if let Some(index) = means.iter().position(|m| m.iter().any(|v| !v.is_finite())) {
        return Err(FitError::NonFinite { index });
    }
    if means.len() < MIN_POSES {
        return Err(FitError::TooFewPoses { found: means.len() });
    }
    let start = match options.initial_guess {
        Some(p) => p,
        None => initial_guess(means, g)?,
    };
    let held = unobservable_misalignments(&start, means);
    let active: Vec<usize> = (0..N_PARAMS).filter(|i| !held.contains(i)).collect();
    let model = PoseModel { means, g, residual: options.residual };
    let problem = super::lm::Problem::new(model, &start.to_array(), active, options.progress);
    let (problem, report) = LevenbergMarquardt::new().with_patience(200).minimize(problem);
    if problem.was_cancelled() {
        return Err(FitError::Cancelled);
    }
    let termination = describe_termination(&report.termination);
    if !report.termination.was_successful() {
        return Err(FitError::Failed(termination));
    }
    let params = params_of(&problem.full());
    if params.to_array().iter().any(|v| !v.is_finite()) || params.correction_matrix().is_none() {
        return Err(FitError::Failed("the solution is not finite".into()));
    }
    let residuals: Vec<f64> = means.iter().map(|m| options.residual.of(params.apply(*m), g)).collect();
    let cost: f64 = residuals.iter().map(|r| r * r).sum();
    let dof = means.len().saturating_sub(problem.active.len());
    let residual_variance = if dof > 0 { cost / dof as f64 } else { f64::NAN };

    let (jac, _) = problem.full_jacobian().ok_or_else(|| FitError::Failed("the Jacobian is not finite".into()))?;
    let (sigma, correlation, condition) = uncertainty::<N_PARAMS>(&jac, &problem.active, residual_variance);
    let norm_errors_mps2 = norm_errors(&params, means, g);
    let mut outcome = FitOutcome {
        params,
        sigma,
        correlation,
        solve: problem.report(&report, cost, residual_variance, condition),
        held: held.clone(),
        norm_errors_mps2,
        warnings: Vec::new(),
    };
    outcome.warnings = observability_warnings(&outcome, means, g, &held);
    Ok(outcome)
}

/// The word shown for a 1σ that is not a number: "unknown" when the fit had no degrees of
/// freedom left (its residual variance, and so every σ, is unknown), else "held" (the
/// parameter was not estimated). Shared by every table of parameters.
pub fn missing_sigma_word(residual_variance: f64) -> &'static str {
    if residual_variance.is_finite() { "held" } else { "unknown" }
}

/// σ, correlation and condition number from the Jacobian at the solution (`N` columns),
/// over the active parameters (held ones get NaN): `cov = σ² (JᵀJ)⁻¹`. Shared by the
/// accelerometer's and the gyroscope's fits.
pub(crate) fn uncertainty<const N: usize>(
    j: &DMatrix<f64>,
    active: &[usize],
    residual_variance: f64,
) -> ([f64; N], [[f64; N]; N], f64) {
    let mut sigma = [f64::NAN; N];
    let mut corr = [[f64::NAN; N]; N];
    let ja = j.select_columns(active);
    let jtj = ja.transpose() * &ja;
    let n = active.len();
    let d: Vec<f64> = (0..n).map(|i| jtj[(i, i)].sqrt()).collect();
    if d.iter().any(|v| v.is_nan() || *v <= 0.0) {
        return (sigma, corr, f64::INFINITY);
    }
    // Column-normalised normal matrix: well scaled whatever the units of each parameter.
    let normalised = DMatrix::<f64>::from_fn(n, n, |r, c| jtj[(r, c)] / (d[r] * d[c]));
    let sv = normalised.clone().singular_values();
    let (smax, smin) = (sv.max(), sv.min());
    let condition = if smin > 0.0 { smax / smin } else { f64::INFINITY };
    let Some(inv_n) = normalised.try_inverse() else {
        return (sigma, corr, condition);
    };
    if !residual_variance.is_finite() {
        // No degrees of freedom left: the residual variance, and so every σ, is unknown
        // (`f64::max` would turn a NaN variance into a σ of 0).
        return (sigma, corr, condition);
    }
    let cov = DMatrix::<f64>::from_fn(n, n, |r, c| inv_n[(r, c)] / (d[r] * d[c]) * residual_variance);
    for (k, &i) in active.iter().enumerate() {
        sigma[i] = cov[(k, k)].max(0.0).sqrt();
    }
    for (r, &i) in active.iter().enumerate() {
        for (c, &j) in active.iter().enumerate() {
            corr[i][j] = cov[(r, c)] / (sigma[i] * sigma[j]);
        }
    }
    (sigma, corr, condition)
}

/// Relative 1σ above which a scale factor counts as poorly determined.
pub const SCALE_REL_SIGMA_LIMIT: f64 = 2e-3;
/// 1σ (rad) above which a misalignment counts as poorly determined (≈ 0.1°).
pub const MISALIGNMENT_SIGMA_LIMIT_RAD: f64 = 1.75e-3;
/// 1σ, as a fraction of g in input units (|s|·g), above which a bias counts as poorly determined (≈ 2 mg).
pub const BIAS_REL_SIGMA_LIMIT: f64 = 2e-3;
/// |correlation| above which two estimates are reported as hard to tell apart.
pub const CORRELATION_LIMIT: f64 = 0.98;
/// Condition number of the normalised JᵀJ above which the problem is reported as ill-conditioned.
pub const CONDITION_LIMIT: f64 = 1e6;

/// Whether each parameter's σ is below its limit (`true` = well determined), order of X.
pub fn well_determined(outcome: &FitOutcome, g: f64) -> [bool; N_PARAMS] {
    let p = outcome.params.to_array();
    std::array::from_fn(|i| {
        let s = outcome.sigma[i];
        s.is_finite()
            && match i {
                0..=2 => s < SCALE_REL_SIGMA_LIMIT * p[i].abs(),
                3..=5 => s < MISALIGNMENT_SIGMA_LIMIT_RAD,
                _ => s < BIAS_REL_SIGMA_LIMIT * p[i - 6].abs() * g,
            }
    })
}

/// Plain-word warnings about parameters the poses do not pin down, judged from σ, from
/// the correlations and from the pose geometry.
fn observability_warnings(outcome: &FitOutcome, means: &[[f64; 3]], g: f64, held: &[usize]) -> Vec<String> {
    let mut w = Vec::new();
    let n = means.len();
    let p_active = N_PARAMS - held.len();
    if n <= p_active {
        w.push(format!(
            "no degrees of freedom: {n} poses for {p_active} parameters, so the fit passes through every pose exactly and no uncertainty can be given (σ unknown); capture more poses (30 are recommended)"
        ));
    } else if n.saturating_sub(p_active) < 6 {
        w.push(format!(
            "only {n} poses for {p_active} parameters ({} degrees of freedom): the uncertainties themselves are uncertain; 30 poses are recommended",
            n.saturating_sub(p_active)
        ));
    }
    if outcome.solve.condition > CONDITION_LIMIT {
        w.push(format!(
            "the fit is ill-conditioned (condition number {:.1e}): the poses do not separate all nine parameters",
            outcome.solve.condition
        ));
    }
    // Pose directions after calibration, unit vectors in the sensor frame.
    let dirs: Vec<[f64; 3]> = means
        .iter()
        .map(|m| {
            let f = outcome.params.apply(*m);
            let n = norm3(f).max(f64::MIN_POSITIVE);
            [f[0] / n, f[1] / n, f[2] / n]
        })
        .collect();
    let axis = ['x', 'y', 'z'];
    let mut geometry_named = [false; N_PARAMS];
    for i in 0..3 {
        let up = dirs.iter().any(|d| d[i] > 0.5);
        let down = dirs.iter().any(|d| d[i] < -0.5);
        if !(up && down) {
            let missing = if up { "down" } else { "up" };
            w.push(format!(
                "s{a} and b{a} poorly separated: no pose has {a} pointing {missing} (within 60°), so scale and bias of {a} trade off",
                a = axis[i]
            ));
            geometry_named[i] = true;
            geometry_named[6 + i] = true;
        }
    }
    // a_yz couples x with y, a_zy couples x with z, a_zx couples y with z.
    for (idx, (a, b)) in [(3usize, (0usize, 1usize)), (4, (0, 2)), (5, (1, 2))] {
        let load = dirs.iter().map(|d| (d[a] * d[b]).abs()).fold(0.0, f64::max);
        if held.contains(&idx) || load < COUPLING_LIMIT {
            let fate = if held.contains(&idx) {
                format!("not estimated, held at {:.4}", outcome.params.to_array()[idx])
            } else {
                "poorly determined".into()
            };
            w.push(format!(
                "{} {fate}: no pose loads {} and {} together (every pose sits near a single axis); add poses tilted about 45° between them",
                PARAM_NAMES[idx], axis[a], axis[b]
            ));
            geometry_named[idx] = true;
        }
    }
    let ok = well_determined(outcome, g);
    let p = outcome.params.to_array();
    for i in 0..N_PARAMS {
        // With no degrees of freedom every σ is unknown, which the first warning says once.
        if ok[i] || geometry_named[i] || held.contains(&i) || n <= p_active {
            continue;
        }
        let s = outcome.sigma[i];
        let what = match i {
            0..=2 => format!("1σ = {:.2} % of the scale", 100.0 * s / p[i].abs()),
            3..=5 => format!("1σ = {:.3}°", s.to_degrees()),
            _ => format!("1σ = {:.1} mg", 1000.0 * s / (p[i - 6].abs() * g)),
        };
        w.push(format!(
            "{} poorly determined: {what}; more poses in varied orientations would pin it down",
            PARAM_NAMES[i]
        ));
    }
    for r in 0..N_PARAMS {
        for c in (r + 1)..N_PARAMS {
            let rho = outcome.correlation[r][c];
            if rho.abs() > CORRELATION_LIMIT {
                w.push(format!(
                    "{} and {} are strongly correlated (ρ = {rho:+.3}): the poses hardly tell them apart",
                    PARAM_NAMES[r], PARAM_NAMES[c]
                ));
            }
        }
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::plan::targets;
    use levenberg_marquardt::LeastSquaresProblem;
    use levenberg_marquardt::differentiate_numerically;

    fn truth() -> Params {
        Params::from_array([1.013, 0.987, 1.004, 0.0021, -0.0043, 0.0035, 0.12, -0.21, 0.07])
    }

    fn exact_means(p: &Params, n: usize, g: f64) -> Vec<[f64; 3]> {
        targets(n).iter().map(|d| p.distort([g * d[0], g * d[1], g * d[2]])).collect()
    }

    fn problem<'a>(
        means: &'a [[f64; 3]],
        residual: Residual,
        at: Params,
    ) -> crate::calib::lm::Problem<'a, PoseModel<'a>> {
        let model = PoseModel { means, g: 9.81, residual };
        crate::calib::lm::Problem::new(model, &at.to_array(), (0..N_PARAMS).collect(), None)
    }

    #[test]
    fn analytic_jacobian_matches_numerical_differentiation() {
        let means = exact_means(&truth(), 30, 9.81);
        let away = Params::from_array([1.05, 0.95, 0.97, 0.01, -0.02, 0.015, 0.3, -0.1, 0.2]);
        for residual in [Residual::Squared, Residual::Norm] {
            let mut pr = problem(&means, residual, away);
            let numeric = differentiate_numerically(&mut pr).expect("numerical Jacobian");
            let analytic = pr.jacobian().expect("analytic Jacobian");
            let scale = analytic.amax();
            let diff = (&numeric - &analytic).amax();
            assert!(diff < 1e-6 * scale, "{residual:?}: max difference {diff} (scale {scale})");
        }
    }

    #[test]
    fn recovers_exact_truth_from_noise_free_poses() {
        let t = truth();
        let means = exact_means(&t, 30, 9.81);
        let out = fit(&means, 9.81, &FitOptions::default()).expect("fit");
        for (a, b) in out.params.to_array().iter().zip(t.to_array()) {
            assert!((a - b).abs() < 1e-9, "{:?} vs {t:?}", out.params);
        }
        assert!(out.rms_mps2() < 1e-9);
    }

    #[test]
    fn scale_signs_follow_the_initial_guess() {
        // The paper's guess has negative scales; the cost only sees norms.
        let means = exact_means(&truth(), 30, 9.81);
        let paper = Params::from_array([-1.0006, -0.9992, -0.9972, 0.0, 0.0, 0.0, 0.0270, 0.0075, -0.0060]);
        let positive = Params::from_array([1.0006, 0.9992, 0.9972, 0.0, 0.0, 0.0, 0.0270, 0.0075, -0.0060]);
        let neg =
            fit(&means, 9.81, &FitOptions { initial_guess: Some(paper), ..Default::default() }).expect("paper guess");
        let pos = fit(&means, 9.81, &FitOptions { initial_guess: Some(positive), ..Default::default() })
            .expect("positive guess");
        assert!((neg.solve.cost - pos.solve.cost).abs() < 1e-12, "costs {} vs {}", neg.solve.cost, pos.solve.cost);
        let (n, p) = (neg.params.to_array(), pos.params.to_array());
        for i in 0..3 {
            assert!(n[i] < 0.0 && p[i] > 0.0);
            assert!((n[i] + p[i]).abs() < 1e-9, "scale {i}: {} vs {}", n[i], p[i]);
        }
        for i in 3..N_PARAMS {
            assert!((n[i] - p[i]).abs() < 1e-9, "param {i}: {} vs {}", n[i], p[i]);
        }
    }

    #[test]
    fn too_few_poses_is_an_error() {
        let means = exact_means(&truth(), 8, 9.81);
        assert_eq!(fit(&means, 9.81, &FitOptions::default()), Err(FitError::TooFewPoses { found: 8 }));
    }

    #[test]
    fn axis_only_poses_hold_misalignments_and_say_why() {
        let t = truth();
        let dirs =
            [[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0]];
        let mut means: Vec<[f64; 3]> =
            dirs.iter().map(|d| t.distort([9.81 * d[0], 9.81 * d[1], 9.81 * d[2]])).collect();
        means.extend(means.clone());
        let out = fit(&means, 9.81, &FitOptions::default()).expect("fit");
        assert_eq!(out.held, vec![3, 4, 5]);
        assert!(
            out.warnings
                .iter()
                .any(|w| w.starts_with("a_zy not estimated") && w.contains("no pose loads x and z together")),
            "{:?}",
            out.warnings
        );
        assert!(out.sigma[4].is_nan() && out.sigma[0].is_finite());
    }

    #[test]
    fn cancel_from_progress_stops_the_fit() {
        let means = exact_means(&truth(), 30, 9.81);
        let stop = |_: usize, _: f64| false;
        let r = fit(&means, 9.81, &FitOptions { progress: Some(&stop), ..Default::default() });
        assert_eq!(r, Err(FitError::Cancelled));
    }
}
