//! The gyroscope's fit: its options, bias, Levenberg–Marquardt on the turns, and the
//! calibration it gives ([`calibrate_gyro`], in the steps it takes).

use super::*;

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
        (crate::calib::fit::rms(&b), crate::calib::fit::rms(&a))
    }
}

/// The gyroscope fit's relative cost tolerance (see [`calibrate_gyro`]).
pub(super) const GYRO_FTOL: f64 = 1e-12;

/// The turns' least-squares model over the twelve parameters.
pub(super) struct GyroModel<'a> {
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
pub(super) struct Solved {
    params: Vec<f64>,
    turns: Vec<([f64; 3], f64)>,
    jacobian: DMatrix<f64>,
    cost: f64,
}

impl<'a> GyroModel<'a> {
    pub(super) fn new(transitions: &'a [Transition], times: &'a Times, gyro: &'a [[f64; 3]]) -> Self {
        Self { transitions, times, gyro, first: Default::default(), last: Default::default() }
    }
}

/// The angle between two unit vectors from their difference `r`, degrees.
pub(super) fn angle_of_residual(r: &[f64]) -> f64 {
    let n = r.iter().map(|v| v * v).sum::<f64>().sqrt();
    2.0 * (0.5 * n).min(1.0).asin().to_degrees()
}

pub(super) fn gyro_params_of(full: &[f64]) -> [f64; N_GYRO] {
    let mut a = [0.0; N_GYRO];
    for (slot, v) in a.iter_mut().zip(full) {
        *slot = *v;
    }
    a
}

impl crate::calib::lm::Model for GyroModel<'_> {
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
pub(super) fn parallel_map<R: Send>(items: &[Transition], f: impl Fn(&Transition) -> R + Sync + Send) -> Vec<R> {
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

/// Calibrate the gyroscope from the turns between the accelerometer's static poses.
/// `acc` is the accelerometer calibration (its poses give the directions); `intervals`
/// index `acc_times`; the gyroscope has its own `gyro_times` (the same slice when shared).
///
/// The steps: the turns that can be used ([`usable_turns`]), the bias ([`choose_bias`]), the
/// scale ([`choose_scale`]), the turns a clipped gyroscope spoils left out
/// ([`without_saturated`]), the fit ([`fit_turns`]), and each turn's error before and after.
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
    let n_params: usize = if options.bias == GyroBiasMode::Fit { 12 } else { 9 };
    // Three residual components per turn, but only two are independent (unit vectors).
    let need = n_params.div_ceil(2) + 1;
    let (mut warnings, mut notices) = (Vec::new(), Vec::new());
    let data = GyroData { intervals, acc_times, gyro_times, gyro };
    let transitions = usable_turns(acc, &data, options, need, &mut notices)?;
    let bias = choose_bias(&data, options, &mut warnings, &mut notices);
    let (scale, units) = choose_scale(&transitions, &data, bias.value, units, &mut notices)?;
    let transitions = without_saturated(transitions, gyro, bias.value, need, &mut warnings);
    let start = GyroParams::nominal(scale, bias.value);
    let fitted = fit_turns(&transitions, &data, &start, n_params, progress)?;
    let mut out = GyroCalibration {
        params: fitted.params,
        sigma: fitted.sigma,
        correlation: fitted.correlation,
        units,
        bias_source: bias.source,
        solve: fitted.solve,
        transitions: fitted.records,
        warnings,
        notices,
    };
    out.warnings.extend(observability_warnings(&out, &transitions, gyro_times, gyro, n_params));
    // A bias taken as a mean has the standard error of that mean where the fit does not
    // estimate it.
    if let Some(sem) = bias.sigma {
        for i in 0..3 {
            if out.sigma[9 + i].is_nan() {
                out.sigma[9 + i] = sem[i];
            }
        }
    }
    Ok(out)
}

/// What the gyroscope's calibration reads: the accelerometer's poses on its time line and
/// the gyroscope's samples on theirs.
struct GyroData<'a> {
    intervals: &'a [Interval],
    acc_times: &'a Times,
    gyro_times: &'a Times,
    gyro: &'a [[f64; 3]],
}

impl GyroData<'_> {
    /// Each pose's span on the gyroscope's time line, s.
    fn pose_spans(&self) -> Vec<(f64, f64)> {
        let t = |i: usize, d: f64| self.acc_times.get(i).unwrap_or(d);
        self.intervals.iter().map(|iv| (t(iv.start_index, iv.t_start), t(iv.end_index, iv.t_end))).collect()
    }
}

/// The turns between consecutive poses that can be fitted: those on the gyroscope's time
/// line, across no gap in its samples and not left out by choice, each exclusion said.
fn usable_turns(
    acc: &Params,
    d: &GyroData,
    options: &GyroOptions,
    need: usize,
    notices: &mut Vec<String>,
) -> Result<Vec<Transition>, GyroError> {
    let shared = std::ptr::eq(d.acc_times, d.gyro_times) || d.acc_times == d.gyro_times;
    let (transitions, left_out) = transitions(acc, d.intervals, d.acc_times, d.gyro_times, shared);
    let (transitions, gapped) = drop_gapped(transitions, d.gyro_times);
    let (transitions, chosen): (Vec<Transition>, Vec<Transition>) =
        transitions.into_iter().partition(|t| !options.leave_out.contains(&t.from));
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
    let params = if options.bias == GyroBiasMode::Fit { 12 } else { 9 };
    if transitions.len() < need {
        return Err(GyroError::TooFewTransitions { found: transitions.len(), params, need });
    }
    Ok(transitions)
}

/// The bias the fit starts from (or holds): its value in input units, where it comes from,
/// and the standard error of the mean it is (`None` when fitted).
struct Bias {
    value: [f64; 3],
    source: GyroBiasSource,
    sigma: Option<[f64; 3]>,
}

/// The bias as the options ask: the mean of the still start, of the static poses, or the
/// poses' mean as the fit's start.
fn choose_bias(d: &GyroData, options: &GyroOptions, warnings: &mut Vec<String>, notices: &mut Vec<String>) -> Bias {
    let t0 = d.gyro_times.first().unwrap_or(0.0);
    let spans = d.pose_spans();
    let poses_mean = || {
        let mut s = [0.0; 3];
        let mut n = 0;
        for &(a, b) in &spans {
            let (m, k) = mean_between(d.gyro_times, d.gyro, a, b);
            for i in 0..3 {
                s[i] += m[i] * k as f64;
            }
            n += k;
        }
        (s.map(|v| v / n.max(1) as f64), n)
    };
    let (value, source) = match (options.bias, options.start_is_still) {
        (GyroBiasMode::Auto, true) | (GyroBiasMode::Initial, _) => {
            let (m, k) = mean_between(d.gyro_times, d.gyro, t0, t0 + options.init_static_s);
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
            (m, GyroBiasSource::StaticPoses { poses: d.intervals.len(), samples: k })
        }
        (GyroBiasMode::Fit, _) => (poses_mean().0, GyroBiasSource::Fitted),
    };
    // A mean has the standard error of that mean (the samples' scatter, taken as white).
    let windows: Vec<(f64, f64)> = match source {
        GyroBiasSource::InitialStill { .. } => vec![(t0, t0 + options.init_static_s)],
        GyroBiasSource::StaticPoses { .. } => spans,
        GyroBiasSource::Fitted => Vec::new(),
    };
    let (mut sq, mut n) = ([0.0; 3], 0usize);
    for (a, b) in windows {
        let (s, k) = squares_between(d.gyro_times, d.gyro, a, b, value);
        for i in 0..3 {
            sq[i] += s[i];
        }
        n += k;
    }
    let sigma = (n > 1).then(|| sq.map(|s| (s / (n - 1) as f64).sqrt() / (n as f64).sqrt()));
    Bias { value, source, sigma }
}

/// The scale the fit starts from (input units per rad/s) and the units: as stated, or the
/// common scale the turns fit best with (said).
fn choose_scale(
    transitions: &[Transition],
    d: &GyroData,
    bias: [f64; 3],
    units: Option<GyroUnits>,
    notices: &mut Vec<String>,
) -> Result<(f64, GyroUnits), GyroError> {
    let scale = match units.and_then(GyroUnits::per_rad_s) {
        Some(s) => s,
        None => {
            let s = best_common_scale(transitions, d.gyro_times, d.gyro, bias).ok_or_else(|| {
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
    Ok((scale, units.unwrap_or_else(|| units_of_scale(scale))))
}

/// A turn the gyroscope clipped in says nothing true about its scale: left out while enough
/// remain (each one said either way).
fn without_saturated(
    transitions: Vec<Transition>,
    gyro: &[[f64; 3]],
    bias: [f64; 3],
    need: usize,
    warnings: &mut Vec<String>,
) -> Vec<Transition> {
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
    if keep_clipped {
        transitions
    } else {
        transitions.into_iter().enumerate().filter(|(k, _)| !clipped.contains(k)).map(|(_, t)| t).collect()
    }
}

/// The fit's outcome: parameters, 1σ, correlations, the solve's report and each turn's error.
struct FittedTurns {
    params: GyroParams,
    sigma: [f64; N_GYRO],
    correlation: [[f64; N_GYRO]; N_GYRO],
    solve: crate::calib::lm::SolveReport,
    records: Vec<TransitionRecord>,
}

/// Levenberg–Marquardt over the first `n_params` parameters from `start`, σ from its last
/// Jacobian, and each turn's error at the start and at the solution.
fn fit_turns(
    transitions: &[Transition],
    d: &GyroData,
    start: &GyroParams,
    n_params: usize,
    progress: Option<&dyn Fn(usize, f64) -> bool>,
) -> Result<FittedTurns, GyroError> {
    let (gyro_times, gyro) = (d.gyro_times, d.gyro);
    let model = GyroModel::new(transitions, gyro_times, gyro);
    let problem = crate::calib::lm::Problem::new(model, &start.to_array(), (0..n_params).collect(), progress);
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
                None => transition_angles(start, tr, gyro_times, gyro).0,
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
    let solve = problem.report(&report, cost, residual_variance, condition);
    Ok(FittedTurns { params, sigma, correlation, solve, records })
}
