//! A calibration from poses of known orientation: the captured poses matched to a pose
//! list ([`super::orientations`]), then the vector estimator ([`super::vector`]) and the
//! norm estimator on the same poses, side by side; the six-position closed form as a
//! cross-check; and the poses that do not sit where the list says, named.

use serde::{Deserialize, Serialize};

use super::fit::{self, FitError, FitOptions, FitOutcome, Residual};
use super::model::{N_PARAMS, Params};
use super::orientations::{Match, PoseList, match_poses};
use super::plan::normalize;
use super::vector::{N_VECTOR, VectorFit, closed_form_six, fit_vector};

/// Which estimate the result holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Estimator {
    Norm,
    Vector,
    /// Both computed, the vector one kept (the default with a pose list).
    #[default]
    Both,
}

impl Estimator {
    /// The estimate the result holds.
    pub fn kept(self) -> &'static str {
        match self {
            Estimator::Norm => "norm",
            Estimator::Vector | Estimator::Both => "vector",
        }
    }
}

/// What a known-orientation calibration runs with.
#[derive(Debug, Clone, PartialEq)]
pub struct KnownOptions {
    pub list: PoseList,
    pub how: Match,
    pub estimator: Estimator,
    pub residual: Residual,
}

impl KnownOptions {
    /// A wizard session's: its list matched by target or order, the norm estimate kept.
    pub fn wizard(list: PoseList) -> Self {
        Self { list, how: Match::Order, estimator: Estimator::Norm, residual: Residual::Squared }
    }
}

/// A pose more than this far from its listed direction is named, degrees.
pub const OFF_LIST_DEG: f64 = 5.0;

/// Everything a known-orientation calibration found.
#[derive(Debug, Clone, PartialEq)]
pub struct KnownOutcome {
    /// The list's pose of each captured pose (`None`: the still start, not a list pose).
    pub matched: Vec<Option<usize>>,
    pub vector: Option<VectorFit>,
    /// The norm estimate of the same poses, or why there is none (fewer than nine poses).
    pub norm: Result<FitOutcome, String>,
    /// The six-position closed form (scale, bias per axis), for the six-position set.
    pub closed_form: Option<([f64; 3], [f64; 3])>,
    pub warnings: Vec<String>,
}

/// Fit the poses' means (input units) against the list: the norm fit first (its
/// directions match a cube's poses), the match, then the vector fit; `Err` when the list
/// does not fit the poses.
pub fn fit_known(means: &[[f64; 3]], g: f64, o: &KnownOptions) -> Result<(FitOutcome, KnownOutcome), FitError> {
    let norm = fit::fit(means, g, &FitOptions { residual: o.residual, ..Default::default() });
    let start = match &norm {
        Ok(f) => f.params,
        Err(_) => fit::initial_guess(means, g)?,
    };
    let directions: Vec<[f64; 3]> = means.iter().map(|m| normalize(start.apply(*m))).collect();
    let matched = match_poses(&o.list, &directions, o.how).map_err(FitError::PoseList)?;
    let used: Vec<usize> = (0..means.len()).filter(|k| matched[*k].is_some()).collect();
    let used_means: Vec<[f64; 3]> = used.iter().map(|k| means[*k]).collect();
    // The norm estimate of the same poses as the vector one.
    let norm_same = if used.len() == means.len() {
        norm.clone()
    } else {
        fit::fit(&used_means, g, &FitOptions { residual: o.residual, ..Default::default() })
    };
    let start = norm_same.as_ref().map(|f| f.params).unwrap_or(start);
    let (vector, mut warnings) = vector_of_listed(means, &matched, &o.list, g, &start)?;
    if matched.first() == Some(&None) {
        warnings.push(
            "pose 1 (the still start before the list's first pose) is not a list pose: left out of the vector fit"
                .into(),
        );
    }
    let closed_form = o.list.six_position_axes().map(|axes| {
        let ordered: Vec<[f64; 3]> = (0..6)
            .map(|i| used.iter().position(|k| matched[*k] == Some(i)).map(|j| used_means[j]).unwrap_or([f64::NAN; 3]))
            .collect();
        closed_form_six(&ordered, axes, g)
    });
    let norm_for_record = norm_same.clone().map_err(|e| e.to_string());
    let chosen = match o.estimator {
        Estimator::Norm => {
            let mut f = norm_same?;
            f.norm_errors_mps2 = fit::norm_errors(&f.params, means, g);
            f
        }
        Estimator::Vector | Estimator::Both => as_outcome(&vector, means, g, &norm_same),
    };
    let mut chosen = chosen;
    chosen.warnings.extend(warnings.iter().cloned());
    Ok((chosen, KnownOutcome { matched, vector: Some(vector), norm: norm_for_record, closed_form, warnings }))
}

/// The vector fit of the poses that have a listed pose (`matched`), from `start`, and the
/// poses that do not sit where the list says, named; `Err` when the fit fails or the list
/// does not fit the poses. Shared by the command line's and the wizard's paths.
fn vector_of_listed(
    means: &[[f64; 3]],
    matched: &[Option<usize>],
    list: &PoseList,
    g: f64,
    start: &Params,
) -> Result<(VectorFit, Vec<String>), FitError> {
    let (m, u): (Vec<[f64; 3]>, Vec<[f64; 3]>) =
        means.iter().zip(matched).filter_map(|(m, i)| i.and_then(|i| list.ups.get(i)).map(|u| (*m, *u))).unzip();
    let vector = fit_vector(&m, &u, g, start)?;
    // A robot that skipped a pose shifts the rest: said, or refused, never fitted silently.
    let off = off_list(means, matched, list, &vector).map_err(FitError::PoseList)?;
    Ok((vector, off))
}

/// Each listed pose against its listed direction through the fitted Q: those more than
/// [`OFF_LIST_DEG`] off, in words ("pose 9 looks like the list's pose 7 …"); `Err` when more
/// than a third are — the list does not fit these poses.
fn off_list(
    means: &[[f64; 3]],
    matched: &[Option<usize>],
    list: &PoseList,
    vector: &VectorFit,
) -> Result<Vec<String>, String> {
    let mut off = Vec::new();
    let mut used = 0;
    for (k, listed) in matched.iter().enumerate() {
        let Some(listed) = *listed else { continue };
        used += 1;
        let h = nalgebra::Vector3::from(vector.params.apply(means[k]));
        let angle = |i: usize| h.angle(&(vector.q * nalgebra::Vector3::from(list.ups[i]))).to_degrees();
        let a = angle(listed);
        if a > OFF_LIST_DEG {
            let nearest = (0..list.len()).min_by(|x, y| angle(*x).total_cmp(&angle(*y))).unwrap_or(listed);
            off.push(if nearest != listed && angle(nearest) < OFF_LIST_DEG {
                format!(
                    "pose {} looks like the list's pose {} ({}), not its pose {} ({a:.1}° away)",
                    k + 1,
                    nearest + 1,
                    list.labels[nearest],
                    listed + 1
                )
            } else {
                format!("pose {} is {a:.1}° from the list's pose {} ({})", k + 1, listed + 1, list.labels[listed])
            });
        }
    }
    if off.len() * 3 > used {
        return Err(format!(
            "the list {} does not fit these poses: {} of {used} poses lie more than {OFF_LIST_DEG}° from their listed direction ({})",
            list.name,
            off.len(),
            off.iter().take(3).cloned().collect::<Vec<_>>().join("; ")
        ));
    }
    Ok(off)
}

/// The vector fit as the accelerometer's outcome: X with its σ and correlations (the
/// 9×9 block of the 12×12), the solve, and ‖h‖ − g of every pose.
fn as_outcome(v: &VectorFit, means: &[[f64; 3]], g: f64, norm: &Result<FitOutcome, FitError>) -> FitOutcome {
    let mut sigma = [f64::NAN; N_PARAMS];
    sigma.copy_from_slice(&v.sigma[..N_PARAMS]);
    let correlation: [[f64; N_PARAMS]; N_PARAMS] =
        std::array::from_fn(|r| std::array::from_fn(|c| v.correlation[r][c]));
    let mut warnings = Vec::new();
    // The vector fit pins every parameter down with the mount; say where σ is large.
    let p: Params = v.params;
    let ok = |i: usize| v.sigma[i].is_finite();
    if !(0..N_VECTOR).all(ok) {
        warnings.push("the vector fit could not give every parameter a σ: the poses may lie in one plane".into());
    }
    if let Ok(n) = norm {
        let worse: Vec<&str> = (6..9)
            .filter(|&i| v.sigma[i] > n.sigma[i] * 1.0001 && n.sigma[i].is_finite())
            .map(|i| super::model::PARAM_NAMES[i])
            .collect();
        if !worse.is_empty() {
            warnings.push(format!(
                "the vector fit's σ of {} is larger than the norm fit's on these poses: the mount's three angles take information from them too; the norm estimate is beside it (estimates.norm)",
                worse.join(", ")
            ));
        }
    }
    FitOutcome {
        params: p,
        sigma,
        correlation,
        solve: v.solve.clone(),
        norm_errors_mps2: fit::norm_errors(&p, means, g),
        held: Vec::new(),
        warnings,
    }
}

/// The vector estimate of poses whose listed pose each already knows (a wizard session: its
/// target, or its place in a free session's order), beside the norm fit `norm` the result
/// keeps: the outcome [`crate::io::result_file::ResultFile::attach_known`] writes.
pub fn listed_outcome(
    norm: &FitOutcome,
    means: &[[f64; 3]],
    matched: Vec<Option<usize>>,
    list: &PoseList,
    g: f64,
) -> Result<KnownOutcome, String> {
    let (vector, warnings) =
        vector_of_listed(means, &matched, list, g, &norm.params).map_err(|e| format!("no vector estimate: {e}"))?;
    Ok(KnownOutcome { matched, vector: Some(vector), norm: Ok(norm.clone()), closed_form: None, warnings })
}

/// Which listed pose each of a wizard session's poses is: in guided capture its target, in
/// free capture its place in the order.
pub fn wizard_matches(targets: &[Option<usize>], free: bool, list_len: usize) -> Vec<Option<usize>> {
    targets.iter().enumerate().map(|(k, t)| if free { Some(k).filter(|k| *k < list_len) } else { *t }).collect()
}
