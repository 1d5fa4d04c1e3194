//! From a recording to a calibration: detect static intervals for a sweep of
//! threshold multiples k, fit each pose set, and keep the best one.
//!
//! The kept k has the lowest residual variance G/(N − 9) among the fits that
//! succeeded, whose scales and biases are well determined
//! ([`fit::well_determined`]), and whose poses still cover every half-axis
//! (±x, ±y, ±z within 60°) that the union of all successful pose sets covers — a
//! strict threshold can drop every pose of a noisier direction and still score
//! well per pose. When no fit meets all three, the best successful one is kept
//! and a warning says why.

use serde::{Deserialize, Serialize};

use super::detect::{self, DetectOptions, Interval, NoiseLevel};
use super::fit::{self, FitError, FitOptions, FitOutcome, Residual};
use super::gyro::{GyroBiasMode, GyroCalibration, GyroError, GyroOptions, calibrate_gyro};
use super::model::{N_PARAMS, Params};
use super::recording::{Recording, Units};

/// Settings of a recording calibration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrateOptions {
    pub detect: DetectOptions,
    /// Threshold multiples to sweep.
    pub k_values: Vec<f64>,
    pub residual: Residual,
    pub initial_guess: Option<Params>,
}

impl Default for CalibrateOptions {
    fn default() -> Self {
        Self {
            detect: DetectOptions::default(),
            k_values: (2..=10).map(f64::from).collect(),
            residual: Residual::Squared,
            initial_guess: None,
        }
    }
}

/// One k of the sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepEntry {
    pub k: f64,
    /// Threshold on the variance norm, input units².
    pub threshold: f64,
    pub poses: usize,
    /// Residual variance G/(N − 9) when the fit succeeded.
    pub residual_variance: Option<f64>,
    /// Scales and biases all well determined.
    pub well_determined: bool,
    /// Poses cover every half-axis the union of pose sets covers.
    pub directions_complete: bool,
    /// Why the fit failed, when it did.
    pub error: Option<String>,
}

/// A calibration of a recording.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordingCalibration {
    pub noise: NoiseLevel,
    pub k: f64,
    pub intervals: Vec<Interval>,
    pub fit: FitOutcome,
    pub sweep: Vec<SweepEntry>,
    /// RMS of ‖f‖ − g before calibration, m/s² (see [`baseline_params`]).
    pub rms_before_mps2: f64,
    /// Per pose ‖f‖ − g before calibration, m/s².
    pub norm_errors_before_mps2: Vec<f64>,
    /// Notices about how the result was reached.
    pub notices: Vec<String>,
}

/// Why a recording gave no calibration.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CalibrateError {
    #[error("the recording has only {0} samples")]
    TooShort(usize),
    #[error("no threshold gave a usable calibration; with the most poses ({poses} at k = {k}): {error}")]
    NoFit { k: f64, poses: usize, error: FitError },
}

/// "Before calibration" means the identity for readings in m/s², and for raw counts
/// the data-derived per-axis scale and offset (the initial guess), since counts have
/// no physical magnitude of their own.
pub fn baseline_params(units: Units, means: &[[f64; 3]], g: f64) -> Params {
    match units {
        Units::Raw => fit::initial_guess(means, g).unwrap_or_default(),
        _ => Params::default(),
    }
}

/// A warning when the fitted scales sit far from what the units imply: ≈ 1 for m/s² (and
/// g, converted at read time), a plausible count per m/s² (above 1) for raw counts.
pub fn units_warning(p: &Params, units: Units, read_as: Option<Units>) -> Option<String> {
    let mean = (p.sx.abs() + p.sy.abs() + p.sz.abs()) / 3.0;
    let read = read_as.unwrap_or(units);
    match units {
        Units::Raw if mean < 1.0 => Some(format!(
            "the scale factors ({mean:.4} counts per m/s² on average) are too small for raw counts: the values look like {} read as raw counts; set --units",
            if mean < 0.5 { "g" } else { "m/s²" }
        )),
        Units::Raw => None,
        _ if (0.8..=1.25).contains(&mean) => None,
        _ => {
            let likely = if (8.0..=12.0).contains(&mean) {
                "m/s²"
            } else if (0.08..=0.125).contains(&mean) {
                "g"
            } else {
                "raw counts"
            };
            Some(format!(
                "the scale factors ({mean:.4} on average) are far from the 1 that {} values imply: the data look like {likely}; set --units (or --counts-per-g)",
                read.label()
            ))
        }
    }
}

/// Which of the six half-axes (+x, −x, +y, −y, +z, −z) some calibrated pose points within 60° of.
pub fn half_axes_covered(params: &Params, means: &[[f64; 3]]) -> [bool; 6] {
    let mut c = [false; 6];
    for m in means {
        let f = super::plan::normalize(params.apply(*m));
        for a in 0..3 {
            c[2 * a] |= f[a] > 0.5;
            c[2 * a + 1] |= f[a] < -0.5;
        }
    }
    c
}

/// Calibrate a recording for gravity `g` (m/s²). `progress` receives the fraction done.
pub fn calibrate_recording(
    rec: &Recording,
    g: f64,
    options: &CalibrateOptions,
    progress: &dyn Fn(f32),
) -> Result<RecordingCalibration, CalibrateError> {
    let fit_one = |means: &[[f64; 3]]| {
        fit::fit(
            means,
            g,
            &FitOptions { residual: options.residual, initial_guess: options.initial_guess, progress: None },
        )
    };
    sweep(rec, g, options, progress, &fit_one)
}

/// [`calibrate_recording`] for poses of known orientation: every pose set of the sweep is
/// matched to the list and fitted by [`super::known::fit_known`]; the kept set's outcome
/// (both estimates, the match, the closed form) comes back beside the calibration.
pub fn calibrate_recording_known(
    rec: &Recording,
    g: f64,
    options: &CalibrateOptions,
    known: &super::known::KnownOptions,
    progress: &dyn Fn(f32),
) -> Result<(RecordingCalibration, super::known::KnownOutcome), CalibrateError> {
    let fit_one = |means: &[[f64; 3]]| super::known::fit_known(means, g, known).map(|(f, _)| f);
    let cal = sweep(rec, g, options, progress, &fit_one)?;
    let means: Vec<[f64; 3]> = cal.intervals.iter().map(|iv| iv.mean).collect();
    let (_, outcome) = super::known::fit_known(&means, g, known).map_err(|error| CalibrateError::NoFit {
        k: cal.k,
        poses: means.len(),
        error,
    })?;
    Ok((cal, outcome))
}

/// A fit of one pose set's means.
type PoseFit<'a> = dyn Fn(&[[f64; 3]]) -> Result<FitOutcome, FitError> + Sync + 'a;

/// The detector sweep over k, each pose set fitted by `fit_one`, the best set kept.
fn sweep(
    rec: &Recording,
    g: f64,
    options: &CalibrateOptions,
    progress: &dyn Fn(f32),
    fit_one: &PoseFit<'_>,
) -> Result<RecordingCalibration, CalibrateError> {
    let w = detect::window_samples(options.detect.window_s, rec.rate_hz);
    if rec.len() < 2 * w {
        return Err(CalibrateError::TooShort(rec.len()));
    }
    let noise = detect::noise_level(&rec.acc, rec.rate_hz, &options.detect);
    let mut notices = Vec::new();
    if let detect::NoiseSource::QuietestWindows { reason } = &noise.source {
        notices.push(format!("noise level from the quietest windows: {reason}"));
    }
    let min_samples = (options.detect.min_still_s * rec.rate_hz).ceil() as usize;
    progress(0.1);
    struct Candidate {
        k: f64,
        intervals: Vec<Interval>,
        fit: Result<FitOutcome, FitError>,
        covered: [bool; 6],
    }
    // One variance pass and one pass for the runs serve every k; the fits of the sweep
    // run in parallel.
    let thresholds: Vec<f64> = options.k_values.iter().map(|k| k * noise.value).collect();
    let pose_sets = detect::static_intervals_for(&rec.acc, &rec.times, w, &thresholds, min_samples);
    let candidate = |(k, intervals): (f64, Vec<Interval>)| {
        let means: Vec<[f64; 3]> = intervals.iter().map(|iv| iv.mean).collect();
        let fit = fit_one(&means);
        let covered = fit.as_ref().map(|f| half_axes_covered(&f.params, &means)).unwrap_or([false; 6]);
        Candidate { k, intervals, fit, covered }
    };
    let mut candidates: Vec<Candidate> = {
        use rayon::prelude::*;
        options.k_values.iter().copied().zip(pose_sets).collect::<Vec<_>>().into_par_iter().map(candidate).collect()
    };
    progress(1.0);
    let mut union = [false; 6];
    for c in candidates.iter().filter(|c| c.fit.is_ok()) {
        for a in 0..6 {
            union[a] |= c.covered[a];
        }
    }
    let complete = |c: &Candidate| (0..6).all(|a| !union[a] || c.covered[a]);
    let scales_biases_ok = |c: &Candidate| match &c.fit {
        Ok(f) => {
            let ok = fit::well_determined(f, g);
            (0..3).chain(6..N_PARAMS).all(|i| ok[i])
        }
        Err(_) => false,
    };
    let sweep: Vec<SweepEntry> = candidates
        .iter()
        .map(|c| SweepEntry {
            k: c.k,
            threshold: c.k * noise.value,
            poses: c.intervals.len(),
            residual_variance: c.fit.as_ref().ok().map(|f| f.solve.residual_variance),
            well_determined: scales_biases_ok(c),
            directions_complete: c.fit.is_ok() && complete(c),
            error: c.fit.as_ref().err().map(|e| e.to_string()),
        })
        .collect();
    let rv = |c: &Candidate| c.fit.as_ref().map(|f| f.solve.residual_variance).unwrap_or(f64::INFINITY);
    let best_by = |pred: &dyn Fn(&Candidate) -> bool| {
        candidates
            .iter()
            .enumerate()
            .filter(|(_, c)| c.fit.is_ok() && pred(c))
            .min_by(|a, b| rv(a.1).total_cmp(&rv(b.1)))
            .map(|(i, _)| i)
    };
    let chosen = if let Some(i) = best_by(&|c| complete(c) && scales_biases_ok(c)) {
        i
    } else if let Some(i) = best_by(&complete) {
        notices.push("no threshold gave well-determined scales and biases; kept the lowest residual variance among complete pose sets".into());
        i
    } else if let Some(i) = best_by(&|_| true) {
        notices
            .push("every pose set misses a direction that another one has; kept the lowest residual variance".into());
        i
    } else {
        let most = candidates.iter().max_by_key(|c| c.intervals.len());
        return Err(match most {
            Some(c) => CalibrateError::NoFit {
                k: c.k,
                poses: c.intervals.len(),
                error: c.fit.clone().err().unwrap_or(FitError::TooFewPoses { found: c.intervals.len() }),
            },
            None => CalibrateError::NoFit { k: 0.0, poses: 0, error: FitError::TooFewPoses { found: 0 } },
        });
    };
    let mut c = candidates.swap_remove(chosen);
    detect::fill_std(&mut c.intervals, &rec.acc);
    let Ok(fit) = c.fit else {
        return Err(CalibrateError::NoFit {
            k: c.k,
            poses: c.intervals.len(),
            error: FitError::Failed("lost the chosen fit".into()),
        });
    };
    let mut fit = fit;
    if let Some(w) = units_warning(&fit.params, rec.units(), rec.read_units) {
        fit.warnings.insert(0, w);
    }
    let means: Vec<[f64; 3]> = c.intervals.iter().map(|iv| iv.mean).collect();
    let base = baseline_params(rec.units(), &means, g);
    let before = fit::norm_errors(&base, &means, g);
    Ok(RecordingCalibration {
        noise,
        k: c.k,
        rms_before_mps2: fit::rms(&before),
        norm_errors_before_mps2: before,
        intervals: c.intervals,
        fit,
        sweep,
        notices,
    })
}

/// Calibrate the gyroscope of `rec` (when it has one) from the turns between the poses of
/// its accelerometer calibration `cal`: the bias by `bias` (the initial interval of
/// `init_static_s` when the start was still), the units as the recording states them or
/// guessed from the turns. `None` when the recording has no gyroscope.
pub fn calibrate_recording_gyro(
    rec: &Recording,
    cal: &RecordingCalibration,
    bias: GyroBiasMode,
    init_static_s: f64,
    progress: Option<&dyn Fn(usize, f64) -> bool>,
) -> Option<Result<GyroCalibration, GyroError>> {
    let (times, gyro) = rec.gyro_channel()?;
    let options = GyroOptions {
        bias,
        init_static_s,
        start_is_still: matches!(cal.noise.source, detect::NoiseSource::InitialInterval { .. }),
        leave_out: Vec::new(),
    };
    Some(calibrate_gyro(&cal.fit.params, &cal.intervals, &rec.times, times, gyro, rec.gyro_units, &options, progress))
}

/// The threshold multiple k of the still moments that align a magnetometer when the
/// accelerometer gave no calibration: the middle of the sweep's 2–10.
pub const MAG_STILL_K: f64 = 4.0;

/// The magnetometer of a recording, when it has one: every sample (thinned in the fit) for
/// the hard and soft iron, and the still moments for the alignment — the accelerometer's
/// calibrated poses when `acc` is given, else the still intervals its raw samples show (their
/// direction is all the alignment uses), none without an accelerometer.
pub fn calibrate_recording_mag(
    rec: &Recording,
    acc: Option<&RecordingCalibration>,
    detect_options: &detect::DetectOptions,
    options: &super::mag::MagOptions,
) -> Option<Result<super::mag::MagCalibration, super::mag::MagError>> {
    let (mag_times, mag) = rec.mag_channel()?;
    let mut options = options.clone();
    if options.units.is_none() {
        options.units = rec.mag_units;
    }
    let intervals: Vec<(Interval, [f64; 3])> = match acc {
        Some(c) => c.intervals.iter().map(|iv| (iv.clone(), c.fit.params.apply(iv.mean))).collect(),
        None if rec.acc.len() >= 3 => {
            let w = detect::window_samples(detect_options.window_s, rec.rate_hz);
            let noise = detect::noise_level(&rec.acc, rec.rate_hz, detect_options);
            let min_samples = (detect_options.min_still_s * rec.rate_hz).ceil() as usize;
            let k = MAG_STILL_K;
            let sets = detect::static_intervals_for(&rec.acc, &rec.times, w, &[k * noise.value], min_samples);
            sets.into_iter().next().unwrap_or_default().into_iter().map(|iv| (iv.clone(), iv.mean)).collect()
        }
        None => Vec::new(),
    };
    let statics: Vec<super::mag::StaticPair> = intervals
        .iter()
        .filter_map(|(iv, up)| {
            let (a, b) = (mag_times.partition_point(|t| t < iv.t_start), mag_times.partition_point(|t| t <= iv.t_end));
            let seg = mag.get(a..b.min(mag.len()))?;
            if seg.is_empty() {
                return None;
            }
            Some(super::mag::StaticPair { up: *up, raw: detect::mean(seg), t_start: iv.t_start, t_end: iv.t_end })
        })
        .collect();
    Some(super::mag::calibrate(mag, &statics, &options))
}
