//! Each parameter's uncertainty as the GUM (JCGM 100:2008) combines it: the fit's standard
//! uncertainty (Type A, from the covariance) with the Type B terms of an uncertainty budget,
//! combined in quadrature (the terms are independent), and expanded by k = 2 (about 95 % for
//! a normal distribution).
//!
//! Type B terms of the accelerometer:
//! - **local gravity**: every calibrated reading is made to have the magnitude g, so the
//!   scale factors move with it (s ∝ 1/g): u(s)/|s| = u(g)/g; misalignments and biases do
//!   not depend on g. u(g) is, by where g came from:
//!   - standard gravity 9.80665 m/s²: the spread of normal gravity over the Earth,
//!     9.780–9.832 m/s², as a rectangular distribution: u = 0.052 / (2√3) = 0.0150 m/s²
//!     (0.153 % of g; a lab at the equator or a pole is up to 0.27 % off);
//!   - WGS84 normal gravity at a latitude and height: the gravity anomaly (actual minus
//!     normal gravity) that the formula leaves out, taken as 50 mGal = 5·10⁻⁴ m/s² (1σ,
//!     normal): free-air anomalies have an RMS of about 30 mGal over the Earth and reach
//!     300 mGal in mountains, where g should be measured;
//!   - a measured value: its stated standard uncertainty (`--gravity 9.78541±0.00002`);
//!     without one, the rounding of its last digit (rectangular, half a digit).
//! - **resolution of the input**: counts are whole numbers, so a pose's mean carries a
//!   rounding error of up to half a count on each axis: u = δ/√12 where the pose's noise is
//!   below a count (it does not dither the rounding away), else δ/√(12 n) over its n samples.
//!   It reaches the parameters as the fit's own errors do, through the Gauss–Newton step:
//!   cov = A Σ Aᵀ with A = (JᵀJ)⁻¹ Jᵀ and Σ the residuals' variance from the inputs' errors.
//! - **temperature**: where the IMU's temperature varied over the poses, the budget names it;
//!   Plumb has no temperature model, so its size is not known and it is not in U (a warning
//!   says so).

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use super::fit::{Residual, residual_and_gradient};
use super::gravity::{Gravity, GravitySource};
use super::model::{N_PARAMS, Params};

/// The coverage factor: U = k·u, about 95 % for a normal distribution.
pub const COVERAGE_K: f64 = 2.0;

/// Normal gravity over the Earth, m/s² (WGS84: equator, poles).
pub const NORMAL_GRAVITY_RANGE_MPS2: (f64, f64) = (9.780, 9.832);

/// The standard uncertainty taken for WGS84 normal gravity: the gravity anomaly it leaves
/// out, 50 mGal (m/s²).
pub const GRAVITY_ANOMALY_U_MPS2: f64 = 5e-4;

/// A temperature range over the poses above which the budget names temperature, °C.
pub const TEMPERATURE_VARIED_C: f64 = 0.5;

/// One term of a budget: what it is and its standard uncertainty in the parameter's units
/// (`None`: named, but of no known size, so not in U).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Term {
    pub name: String,
    #[serde(with = "super::model::nan_as_null")]
    pub u: f64,
}

/// A parameter's uncertainty: the combined standard uncertainty `u`, the coverage factor `k`
/// and the expanded uncertainty `U = k·u`, all in the parameter's own units (NaN, written
/// `null`, for a parameter that was held or has no σ), and the budget they come from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParamUncertainty {
    #[serde(with = "super::model::nan_as_null")]
    pub u: f64,
    pub k: f64,
    #[serde(rename = "U", with = "super::model::nan_as_null")]
    pub expanded: f64,
    pub budget: Vec<Term>,
}

impl ParamUncertainty {
    /// Combine independent terms in quadrature; a term of unknown size is listed, not added.
    pub fn combine(budget: Vec<Term>) -> Self {
        let u = budget.iter().filter(|t| !t.u.is_nan()).map(|t| t.u * t.u).sum::<f64>().sqrt();
        let u = if budget.first().is_some_and(|t| t.u.is_finite()) { u } else { f64::NAN };
        Self { u, k: COVERAGE_K, expanded: COVERAGE_K * u, budget }
    }
}

/// The standard uncertainty of the gravity used (m/s²) and how it was taken.
pub fn gravity_u(g: &Gravity) -> (f64, String) {
    match g.source {
        GravitySource::Standard => {
            let (lo, hi) = NORMAL_GRAVITY_RANGE_MPS2;
            let u = (hi - lo) / (2.0 * 3f64.sqrt());
            (
                u,
                format!(
                    "local gravity: standard gravity used; normal gravity spans {lo:.3}–{hi:.3} m/s² over the Earth (rectangular), u(g) = {u:.4} m/s²"
                ),
            )
        }
        GravitySource::Wgs84 { .. } => (
            GRAVITY_ANOMALY_U_MPS2,
            format!(
                "local gravity: WGS84 normal gravity; the gravity anomaly it leaves out, u(g) = {GRAVITY_ANOMALY_U_MPS2:.0e} m/s² (50 mGal)"
            ),
        ),
        GravitySource::Given => match g.u_mps2 {
            Some(u) => (u, format!("local gravity: the given value's stated uncertainty, u(g) = {u:.1e} m/s²")),
            None => {
                let d = decimals(g.value);
                let u = 0.5 * 10f64.powi(-d) / 3f64.sqrt();
                (
                    u,
                    format!(
                        "local gravity: the given value states no uncertainty; the rounding of its last digit (10^-{d} m/s², rectangular), u(g) = {u:.1e} m/s²"
                    ),
                )
            }
        },
    }
}

/// The fewest decimals (0–9) that print `v` back exactly.
fn decimals(v: f64) -> i32 {
    (0..=9).find(|&d| format!("{v:.*}", d as usize).parse::<f64>() == Ok(v)).unwrap_or(9)
}

/// The resolution of the input: a step of `step` input units (1 for counts, 9.80665/N m/s²
/// for counts converted at N counts per g), with the words that say where it comes from.
#[derive(Debug, Clone, PartialEq)]
pub struct Resolution {
    pub step: f64,
    pub what: String,
}

/// A pose as the budget needs it: its mean and standard deviation per axis (input units)
/// and its number of samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseStats {
    pub mean: [f64; 3],
    pub std: [f64; 3],
    pub samples: usize,
}

/// What the accelerometer's budget is made from.
pub struct AccInputs<'a> {
    pub params: &'a Params,
    /// The fit's 1σ, order of X (NaN where held or unknown).
    pub sigma: &'a [f64; N_PARAMS],
    pub poses: &'a [PoseStats],
    pub gravity: &'a Gravity,
    pub residual: Residual,
    pub resolution: Option<&'a Resolution>,
    /// The IMU's temperature over the poses, °C (lowest, highest).
    pub temperature_c: Option<(f64, f64)>,
}

/// The name of the temperature term, where the temperature varied.
pub fn temperature_term(range: Option<(f64, f64)>) -> Option<Term> {
    let (lo, hi) = range?;
    (hi - lo >= TEMPERATURE_VARIED_C).then(|| Term {
        name: format!(
            "temperature: the IMU's varied by {:.1} °C ({lo:.1}–{hi:.1} °C) over the poses; not modelled, of unknown size, not in U",
            hi - lo
        ),
        u: f64::NAN,
    })
}

/// The lowest and highest of the poses' mean temperatures (°C), where there are any.
pub fn temperature_range(temps: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    temps.into_iter().filter(|t| t.is_finite()).fold(None, |r, t| match r {
        None => Some((t, t)),
        Some((lo, hi)) => Some((lo.min(t), hi.max(t))),
    })
}

/// The temperature range over a recording's static intervals (each interval's mean).
pub fn interval_temperatures(
    rec: &super::recording::Recording,
    intervals: &[super::detect::Interval],
) -> Option<(f64, f64)> {
    let t = rec.temp_c.as_ref()?;
    temperature_range(intervals.iter().filter_map(|iv| {
        let v = t.get(iv.start_index..=iv.end_index)?;
        (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
    }))
}

/// The accelerometer's budget, parameter by parameter (order of X).
pub fn accelerometer(i: &AccInputs) -> Vec<ParamUncertainty> {
    let (ug, g_words) = gravity_u(i.gravity);
    let g = i.gravity.value;
    let p = i.params.to_array();
    let res = i.resolution.map(|r| (resolution_sigma(i, r.step), r));
    let temp = temperature_term(i.temperature_c);
    (0..N_PARAMS)
        .map(|k| {
            let mut budget =
                vec![Term { name: "fit: the poses' scatter (Type A, from the covariance)".into(), u: i.sigma[k] }];
            if k < 3 {
                budget.push(Term { name: g_words.clone(), u: p[k].abs() * ug / g });
            }
            // A held parameter has no resolution term (nor any other: it was not estimated).
            if let Some((u, r)) = res.as_ref().filter(|(u, _)| u[k].is_finite()) {
                budget.push(Term { name: format!("resolution of the input: {}", r.what), u: u[k] });
            }
            if let Some(t) = &temp {
                budget.push(t.clone());
            }
            ParamUncertainty::combine(budget)
        })
        .collect()
}

/// The parameters' standard uncertainties from the rounding of the pose means to `step`.
fn resolution_sigma(i: &AccInputs, step: f64) -> [f64; N_PARAMS] {
    let mut out = [f64::NAN; N_PARAMS];
    let active: Vec<usize> = (0..N_PARAMS).filter(|&k| i.sigma[k].is_finite()).collect();
    let Some(m) = i.params.correction_matrix() else { return out };
    let n = i.poses.len();
    if active.is_empty() || n < active.len() {
        return out;
    }
    let mut j = DMatrix::<f64>::zeros(n, active.len());
    let mut var_r = vec![0.0; n];
    for (row, pose) in i.poses.iter().enumerate() {
        let (_, grad) = residual_and_gradient(i.params, pose.mean, i.gravity.value, i.residual);
        for (c, &k) in active.iter().enumerate() {
            j[(row, c)] = grad[k];
        }
        // dr/d(mean): 2 fᵀ M for ‖f‖² − g², fᵀ M / ‖f‖ for ‖f‖ − g.
        let f = i.params.apply(pose.mean);
        let norm = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
        let factor = match i.residual {
            Residual::Squared => 2.0,
            Residual::Norm => 1.0 / norm,
        };
        for a in 0..3 {
            let d = factor * (0..3).map(|r| f[r] * m[(r, a)]).sum::<f64>();
            let dithered = pose.std[a] >= step && pose.samples > 0;
            let u = step / 12f64.sqrt() / if dithered { (pose.samples as f64).sqrt() } else { 1.0 };
            var_r[row] += d * d * u * u;
        }
    }
    let jtj = j.transpose() * &j;
    let Some(inv) = jtj.try_inverse() else { return out };
    let a = inv * j.transpose();
    for (c, &k) in active.iter().enumerate() {
        let v: f64 = (0..n).map(|r| a[(c, r)] * a[(c, r)] * var_r[r]).sum();
        out[k] = v.sqrt();
    }
    out
}

/// The gyroscope's budget: its fit's 1σ (Type A; for a bias taken as the mean of still
/// samples, that mean's standard error) and, where the temperature varied, that. Gravity's
/// magnitude does not enter the gyroscope's fit (it compares directions only).
pub fn gyroscope(sigma: &[f64], bias_is_a_mean: bool, temperature_c: Option<(f64, f64)>) -> Vec<ParamUncertainty> {
    let temp = temperature_term(temperature_c);
    sigma
        .iter()
        .enumerate()
        .map(|(i, &s)| {
            let name = if bias_is_a_mean && i >= 9 {
                "bias mean: the still samples' scatter (Type A, the standard error of the mean the bias is)"
            } else {
                "fit: the turns' scatter (Type A, from the covariance)"
            };
            let mut budget = vec![Term { name: name.into(), u: s }];
            budget.extend(temp.clone());
            ParamUncertainty::combine(budget)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::plan::targets;

    #[test]
    fn gravity_uncertainty_by_source() {
        let (u, w) = gravity_u(&Gravity::standard());
        assert!((u - 0.052 / (2.0 * 3f64.sqrt())).abs() < 1e-12 && w.contains("rectangular"), "{w}");
        // 0.153 % of g, the relative u of every scale factor.
        assert!((u / 9.80665 - 1.531e-3).abs() < 1e-6, "{}", u / 9.80665);
        assert_eq!(gravity_u(&Gravity::wgs84(47.0, 400.0)).0, 5e-4);
        let given = Gravity { u_mps2: Some(2e-5), ..Gravity::given(9.78541) };
        assert_eq!(gravity_u(&given).0, 2e-5);
        // No stated uncertainty: half the last digit, rectangular.
        let (u, w) = gravity_u(&Gravity::given(9.81744));
        assert!((u - 0.5e-5 / 3f64.sqrt()).abs() < 1e-15 && w.contains("10^-5"), "{u} {w}");
    }

    #[test]
    fn terms_combine_in_quadrature_and_an_unknown_one_is_named_not_added() {
        let t = |u: f64| Term { name: "t".into(), u };
        let p = ParamUncertainty::combine(vec![t(3.0), t(4.0), t(f64::NAN)]);
        assert_eq!((p.u, p.k, p.expanded), (5.0, 2.0, 10.0));
        assert_eq!(p.budget.len(), 3);
        // A held parameter (no Type A σ) has no combined uncertainty.
        assert!(ParamUncertainty::combine(vec![t(f64::NAN), t(1.0)]).u.is_nan());
    }

    fn poses(p: &Params, std: f64, samples: usize) -> Vec<PoseStats> {
        // Raw readings of the 30 plan directions under gravity, through the inverse model.
        let m = p.correction_matrix().unwrap().try_inverse().unwrap();
        let b = p.to_array();
        targets(30)
            .iter()
            .map(|d| {
                let f = nalgebra::Vector3::new(d[0], d[1], d[2]) * 9.80665;
                let raw = m * f;
                PoseStats { mean: [raw[0] + b[6], raw[1] + b[7], raw[2] + b[8]], std: [std; 3], samples }
            })
            .collect()
    }

    /// The resolution term against a direct simulation: the pose means rounded to whole
    /// counts (below the noise, so nothing dithers), the spread of the fitted parameters.
    #[test]
    fn the_resolution_term_matches_the_spread_of_fits_of_rounded_means() {
        use rand::{Rng, SeedableRng};
        let truth = Params::from_array([1670.0, 1660.0, 1680.0, 0.002, -0.001, 0.003, 20.0, -15.0, 30.0]);
        let clean = poses(&truth, 0.2, 200);
        let sigma = [1.0; N_PARAMS];
        let g = Gravity::standard();
        let res = Resolution { step: 1.0, what: "1 count".into() };
        let i = AccInputs {
            params: &truth,
            sigma: &sigma,
            poses: &clean,
            gravity: &g,
            residual: Residual::Squared,
            resolution: Some(&res),
            temperature_c: None,
        };
        let predicted = resolution_sigma(&i, 1.0);
        // Each pose mean off by a uniform error of up to half a count on each axis.
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        let runs = 300;
        let mut fits = Vec::new();
        for _ in 0..runs {
            let means: Vec<[f64; 3]> = clean.iter().map(|p| p.mean.map(|v| v + rng.random_range(-0.5..0.5))).collect();
            let out = crate::calib::fit::fit(&means, 9.80665, &Default::default()).unwrap();
            fits.push(out.params.to_array());
        }
        for k in 0..N_PARAMS {
            let mean = fits.iter().map(|f| f[k]).sum::<f64>() / runs as f64;
            let spread = (fits.iter().map(|f| (f[k] - mean).powi(2)).sum::<f64>() / (runs - 1) as f64).sqrt();
            let ratio = predicted[k] / spread;
            assert!((0.8..=1.2).contains(&ratio), "{k}: predicted {:.3e}, spread {spread:.3e}", predicted[k]);
        }
        // Noise above a count dithers the rounding: the term shrinks by √n.
        let noisy = poses(&truth, 3.0, 200);
        let dithered = resolution_sigma(&AccInputs { poses: &noisy, ..i }, 1.0);
        assert!((predicted[0] / dithered[0] - 200f64.sqrt()).abs() < 0.5, "{} {}", predicted[0], dithered[0]);
    }

    #[test]
    fn temperature_is_named_where_it_varied() {
        assert!(temperature_term(Some((24.0, 24.3))).is_none());
        let t = temperature_term(Some((24.0, 26.5))).unwrap();
        assert!(t.u.is_nan() && t.name.contains("2.5 °C"), "{}", t.name);
    }
}
