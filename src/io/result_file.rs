//! The result file, `"format": "plumb.calibration/3"` (JSON; versions 1, without a
//! gyroscope section, and 2, without a magnetometer section, read too). See the README for every field.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::calib::detect::{DetectOptions, Interval, NoiseLevel};
use crate::calib::fit::{FitOutcome, Residual, SolveReport};
use crate::calib::gravity::{Gravity, STANDARD_GRAVITY_MPS2};
use crate::calib::gyro::{GYRO_PARAM_NAMES, GyroBiasSource, GyroCalibration, GyroParams, N_GYRO, TransitionRecord};
use crate::calib::model::{N_PARAMS, PARAM_NAMES, Params};
use crate::calib::pipeline::{RecordingCalibration, SweepEntry};
use crate::calib::recording::{GyroUnits, Units};

/// Format tag of result files.
pub const FORMAT: &str = "plumb.calibration/3";
/// Earlier format tags that still read.
pub const FORMATS_READ: [&str; 3] = ["plumb.calibration/1", "plumb.calibration/2", FORMAT];

/// The gyroscope's model, written into result files that have one.
pub const GYRO_MODEL: &str = "w = (K T)^-1 (w_m - b); K = diag(sx, sy, sz); T = [[1, -a_yz, a_zy], [a_xz, 1, -a_zx], [-a_xy, a_yx, 1]]; w in rad/s; misalignments in rad; b in input units";

/// The model, written into every result file.
pub const MODEL: &str = "f = (K T)^-1 (f_m - b); K = diag(sx, sy, sz); T = [[1, -a_yz, a_zy], [0, 1, -a_zx], [0, 0, 1]]; f in m/s^2; misalignments in rad; b in input units";

/// A calibration result as stored on disk.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResultFile {
    pub format: String,
    pub model: String,
    pub accelerometer: Accelerometer,
    pub gravity: Gravity,
    pub fit: FitSummary,
    pub poses: Vec<PoseRecord>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub detector: Option<DetectorSummary>,
    /// The gyroscope triad, when the recording had one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gyroscope: Option<Gyroscope>,
    /// The magnetometer triad, when the recording had one (format 3).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub magnetometer: Option<crate::io::result_mag::Magnetometer>,
    /// How the recording was read, so that `apply`, `refit` and `export` read it the same way.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub input: Option<InputRecord>,
    /// The reading of the file: each channel's columns, unit and the evidence for them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reading: Option<crate::calib::reading::Reading>,
    pub warnings: Vec<String>,
    #[serde(default)]
    pub notices: Vec<String>,
    pub metadata: Metadata,
    /// The parameters judged against a specification (`plumb calibrate --spec`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub conformity: Option<crate::calib::conformity::Conformity>,
    /// The conditions of the measurements, where the recording tells them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub conditions: Option<Conditions>,
    /// The estimator whose parameters `accelerometer` holds: `norm` or `vector` (with a
    /// pose list, `plumb calibrate --orientations`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub estimator: Option<String>,
    /// The rotation Q of the fixture into the sensor frame (the vector estimator's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mount: Option<MountRecord>,
    /// Both estimates of the same poses, and the six-position closed form.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub estimates: Option<Estimates>,
    /// The pose list and each pose's match and vector residual.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub orientations: Option<OrientationsRecord>,
}

/// Roll, pitch and yaw, mrad.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Angles {
    #[serde(with = "crate::calib::model::nan_as_null")]
    pub roll: f64,
    #[serde(with = "crate::calib::model::nan_as_null")]
    pub pitch: f64,
    #[serde(with = "crate::calib::model::nan_as_null")]
    pub yaw: f64,
}

/// Q = R_z(yaw) R_y(pitch) R_x(roll), mapping fixture-frame vectors into the sensor frame:
/// its angles and their 1σ in mrad, and the matrix (row-major).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MountRecord {
    pub roll: f64,
    pub pitch: f64,
    pub yaw: f64,
    pub sigma: Angles,
    pub matrix: [[f64; 3]; 3],
}

/// One estimate: the parameters and their 1σ (units as `accelerometer`'s).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Estimate {
    pub params: Params,
    pub sigma: Params,
}

/// Per axis x, y, z.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Axes {
    #[serde(with = "crate::calib::model::nan_as_null")]
    pub x: f64,
    #[serde(with = "crate::calib::model::nan_as_null")]
    pub y: f64,
    #[serde(with = "crate::calib::model::nan_as_null")]
    pub z: f64,
}

impl From<[f64; 3]> for Axes {
    fn from(v: [f64; 3]) -> Self {
        Self { x: v[0], y: v[1], z: v[2] }
    }
}

/// The six-position test's closed form: scale (input units per m/s²) and bias (input units).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClosedForm {
    pub scale: Axes,
    pub bias: Axes,
}

/// Both estimates of the same poses; `norm` null with `norm_note` saying why.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Estimates {
    pub norm: Option<Estimate>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub norm_note: Option<String>,
    pub vector: Option<Estimate>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub closed_form: Option<ClosedForm>,
}

/// The pose list a calibration was matched to.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OrientationsRecord {
    pub list: String,
    #[serde(rename = "match")]
    pub matched_by: crate::calib::orientations::Match,
    pub poses: Vec<ListedPose>,
}

/// One pose: its number (from 1), the list's pose it was matched to (from 1; null for the
/// still start) and its vector residual ‖h − g Q u‖ in mg and the angle in mrad.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ListedPose {
    pub pose: usize,
    pub listed: Option<usize>,
    pub label: String,
    #[serde(with = "crate::calib::model::nan_as_null")]
    pub residual_mg: f64,
    #[serde(with = "crate::calib::model::nan_as_null")]
    pub residual_mrad: f64,
}

/// The conditions of the measurements.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Conditions {
    /// The IMU's own temperature over the poses, lowest and highest, °C.
    pub imu_temperature_c: [f64; 2],
}

/// The parameters and their uncertainty.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Accelerometer {
    pub params: Params,
    pub sigma: Params,
    /// 9×9, order of X; `null` where not computable.
    pub correlation: Vec<Vec<Option<f64>>>,
    pub input_units: Units,
    /// Units of scale, misalignment and bias values.
    pub param_units: ParamUnits,
    /// (K T)⁻¹, row-major: what a firmware applies to (raw − b) to get m/s².
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub matrix: Option<[[f64; 3]; 3]>,
    /// Per parameter: the combined standard uncertainty `u`, `k` and `U = k·u` in the
    /// parameter's units, and the budget they come from (see [`crate::calib::uncertainty`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub uncertainty: Option<Uncertainty>,
}

/// Each parameter's uncertainty, keyed by its name.
pub type Uncertainty = std::collections::BTreeMap<String, crate::calib::uncertainty::ParamUncertainty>;

/// The gyroscope section, shaped like the accelerometer's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Gyroscope {
    pub model: String,
    pub params: GyroParams,
    pub sigma: GyroParams,
    /// 12×12, order of X_g; `null` where not computable.
    pub correlation: Vec<Vec<Option<f64>>>,
    pub input_units: GyroUnits,
    pub param_units: ParamUnits,
    /// (K T)⁻¹, row-major: what a firmware applies to (raw − b) to get rad/s.
    pub matrix: [[f64; 3]; 3],
    pub bias_source: GyroBiasSource,
    pub fit: GyroFitSummary,
    pub transitions: Vec<TransitionRecord>,
    pub warnings: Vec<String>,
    #[serde(default)]
    pub notices: Vec<String>,
    /// As the accelerometer's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub uncertainty: Option<Uncertainty>,
}

/// How the gyroscope fit went.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GyroFitSummary {
    /// Cost Σ‖R_kᵀ u_k − u_{k+1}‖² (dimensionless), residual variance, iterations, …
    #[serde(flatten)]
    pub solve: SolveReport,
    /// RMS over the turns of the direction error after each turn, degrees.
    #[serde(with = "crate::calib::model::nan_as_null")]
    pub rms_before_deg: f64,
    #[serde(with = "crate::calib::model::nan_as_null")]
    pub rms_after_deg: f64,
}

impl Gyroscope {
    /// The section for a gyroscope calibration.
    pub fn from_calibration(c: &GyroCalibration) -> Self {
        let (rms_before_deg, rms_after_deg) = c.rms_deg();
        let matrix = c.params.correction_matrix().map(|m| rows3(&m));
        Self {
            model: GYRO_MODEL.into(),
            params: c.params,
            sigma: GyroParams::from_array(c.sigma),
            correlation: correlation_rows::<N_GYRO>(&c.correlation),
            input_units: c.units,
            param_units: ParamUnits::for_gyro(c.units),
            matrix: matrix.unwrap_or([[f64::NAN; 3]; 3]),
            bias_source: c.bias_source.clone(),
            fit: GyroFitSummary { solve: c.solve.clone(), rms_before_deg, rms_after_deg },
            transitions: c.transitions.clone(),
            warnings: c.warnings.clone(),
            notices: c.notices.clone(),
            uncertainty: None,
        }
    }

    /// A section for parameters that came from elsewhere (an imu_tk `.calib`): no σ, no fit.
    pub fn imported(params: GyroParams, units: GyroUnits, source: &str) -> Self {
        let matrix = params.correction_matrix().map(|m| rows3(&m)).unwrap_or([[f64::NAN; 3]; 3]);
        Self {
            model: GYRO_MODEL.into(),
            params,
            sigma: GyroParams::from_array([f64::NAN; N_GYRO]),
            correlation: vec![vec![None; N_GYRO]; N_GYRO],
            input_units: units,
            param_units: ParamUnits::for_gyro(units),
            matrix,
            bias_source: GyroBiasSource::Fitted,
            fit: GyroFitSummary {
                solve: SolveReport::not_fitted(&format!("imported from {source}")),
                rms_before_deg: f64::NAN,
                rms_after_deg: f64::NAN,
            },
            transitions: Vec::new(),
            uncertainty: None,
            warnings: Vec::new(),
            notices: vec![format!("imported from {source} (no fit information)")],
        }
    }

    /// Parameter names with their units, for tables.
    pub fn param_unit(&self, i: usize) -> &'static str {
        self.input_units.param_unit(i)
    }
}

/// How a recording was read.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct InputRecord {
    /// Units the values were read in (before any conversion): mps2, g or raw.
    pub units: Option<Units>,
    /// Counts per g of a conversion of raw counts to m/s² at read time.
    pub counts_per_g: Option<f64>,
    pub time_col: Option<usize>,
    pub acc_cols: Option<[usize; 3]>,
    pub gyro_cols: Option<[usize; 3]>,
    pub rate_hz: Option<f64>,
    /// The time column's factor to seconds, when given by `--time-unit`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub time_unit: Option<f64>,
    /// Read with `--no-time`.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub no_time: bool,
    /// The gyroscope's own file, when it came in one.
    pub gyro_file: Option<String>,
    pub gyro_units: Option<GyroUnits>,
    /// The IMU topic of a ROS bag, when one was named.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub topic: Option<String>,
    /// The magnetometer's columns, file, bag topic and units as read, when it had them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mag_cols: Option<[usize; 3]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mag_file: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mag_topic: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mag_units: Option<crate::calib::mag::MagUnits>,
}

impl InputRecord {
    /// Reader options that read a file exactly as this one was read.
    pub fn read_options(&self) -> crate::io::text::ReadOptions {
        crate::io::text::ReadOptions {
            time_col: self.time_col,
            acc_cols: self.acc_cols,
            gyro_cols: self.gyro_cols,
            rate_hz: self.rate_hz,
            time_unit: self.time_unit,
            no_time: self.no_time,
            units: self.units,
            counts_per_g: self.counts_per_g,
            gyro_units: self.gyro_units,
            topic: self.topic.clone(),
            mag_cols: self.mag_cols,
            mag_topic: self.mag_topic.clone(),
            mag_units: self.mag_units,
            ..Default::default()
        }
    }

    /// In words, e.g. "raw counts converted with 4060 counts per g".
    pub fn describe(&self) -> String {
        let units = self.units.map(|u| u.label()).unwrap_or("m/s²");
        match self.counts_per_g {
            Some(c) => format!("{units} converted to m/s² with {c} counts per g"),
            None if self.units == Some(Units::G) => "g converted to m/s² with 9.80665".into(),
            None => units.to_string(),
        }
    }
}

/// A matrix as rows.
fn rows3(m: &nalgebra::Matrix3<f64>) -> [[f64; 3]; 3] {
    std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)]))
}

/// A correlation matrix with `null` where not finite.
fn correlation_rows<const N: usize>(c: &[[f64; N]; N]) -> Vec<Vec<Option<f64>>> {
    c.iter().map(|row| row.iter().map(|v| Some(*v).filter(|v| v.is_finite())).collect()).collect()
}

/// Units of each kind of parameter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParamUnits {
    pub scale: String,
    pub misalignment: String,
    pub bias: String,
}

impl ParamUnits {
    /// The parameter units for readings in `units`.
    pub fn for_units(units: Units) -> Self {
        let (scale, bias) = match units {
            Units::Raw => ("counts per m/s^2", "counts"),
            _ => ("1 (m/s^2 per m/s^2)", "m/s^2"),
        };
        Self { scale: scale.into(), misalignment: "rad".into(), bias: bias.into() }
    }

    /// The parameter units of a gyroscope read in `units`.
    pub fn for_gyro(units: GyroUnits) -> Self {
        let (scale, bias) = match units {
            GyroUnits::Raw => ("counts per rad/s", "counts"),
            GyroUnits::Deg => ("(deg/s) per rad/s", "deg/s"),
            GyroUnits::Rad => ("1 (rad/s per rad/s)", "rad/s"),
        };
        Self { scale: scale.into(), misalignment: "rad".into(), bias: bias.into() }
    }
}

/// How the fit went.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitSummary {
    pub residual: Residual,
    /// G = Σ r² at the solution, G / (N − p), iterations, evaluations, termination, condition.
    #[serde(flatten)]
    pub solve: SolveReport,
    /// RMS of ‖f‖ − g over the poses before calibration, m/s².
    #[serde(with = "crate::calib::model::nan_as_null")]
    pub rms_before: f64,
    /// RMS of ‖f‖ − g over the poses after calibration, m/s².
    #[serde(with = "crate::calib::model::nan_as_null")]
    pub rms_after: f64,
    #[serde(with = "crate::calib::model::nan_as_null")]
    pub rms_before_mg: f64,
    #[serde(with = "crate::calib::model::nan_as_null")]
    pub rms_after_mg: f64,
}

/// One static pose.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PoseRecord {
    pub t_start: f64,
    pub t_end: f64,
    pub samples: usize,
    /// Mean raw reading, input units.
    pub mean: [f64; 3],
    /// Standard deviation per axis, input units.
    #[serde(default)]
    pub std: [f64; 3],
    /// ‖f‖ − g after calibration, m/s².
    pub residual: f64,
    /// ‖f‖ − g before calibration, m/s².
    #[serde(default)]
    pub residual_before: f64,
}

/// How the poses were found in a recording.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DetectorSummary {
    pub k: f64,
    pub noise_level: NoiseLevel,
    pub options: DetectOptions,
    pub rate_hz: f64,
    pub sweep: Vec<SweepEntry>,
}

/// Who, what and when.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Metadata {
    pub device: String,
    pub serial: String,
    pub operator: String,
    pub procedure: String,
    pub notes: String,
    /// Where the data came from (a file path or a live source).
    pub source: String,
    /// RFC 3339 time of the fit.
    pub created: String,
    pub software: String,
    /// RFC 3339 time of the calibration (the measurements): the fit's time unless a
    /// calibration made earlier is fitted now (`plumb calibrate --date`).
    pub calibrated: String,
}

impl Metadata {
    /// Fill `created` and `software` with now and this version (and `calibrated` with now
    /// when it is not set).
    pub fn stamped(mut self) -> Self {
        self.created = humantime::format_rfc3339_seconds(std::time::SystemTime::now()).to_string();
        self.software = format!("plumb {}", env!("CARGO_PKG_VERSION"));
        if self.calibrated.is_empty() {
            self.calibrated = self.created.clone();
        }
        self
    }
}

/// A calibration date as given (`2026-03-02`, `2026-03-02T10:15:00Z`, `2026-03-02 10:15`),
/// in RFC 3339 (UTC); refused when it is not a date or lies in the future.
pub fn parse_date(text: &str) -> Result<String, String> {
    let t = text.trim();
    let full = if t.len() == 10 { format!("{t}T00:00:00Z") } else { t.to_string() };
    let when = humantime::parse_rfc3339_weak(&full)
        .map_err(|e| format!("'{t}' is not a date (2026-03-02, or 2026-03-02T10:15:00Z): {e}"))?;
    if when > std::time::SystemTime::now() {
        return Err(format!("'{t}' lies in the future: a calibration date is when the measurements were made"));
    }
    Ok(humantime::format_rfc3339_seconds(when).to_string())
}

/// Everything needed to write a result file from a fit over poses.
pub struct ResultInputs<'a> {
    pub fit: &'a FitOutcome,
    pub intervals: &'a [Interval],
    pub before_mps2: &'a [f64],
    pub gravity: Gravity,
    pub units: Units,
    pub residual: Residual,
    pub detector: Option<DetectorSummary>,
    pub notices: Vec<String>,
    pub metadata: Metadata,
}

/// What a recording calibration ran with, for its result file.
pub struct RecordingContext {
    pub rate_hz: f64,
    pub detect: DetectOptions,
    pub gravity: Gravity,
    pub units: Units,
    pub residual: Residual,
    pub metadata: Metadata,
    pub notices: Vec<String>,
}

impl ResultFile {
    /// The result of a fit over captured poses (the wizard's, and `plumb refit` of a saved
    /// session): "before" is the baseline of [`crate::calib::pipeline::baseline_params`].
    pub fn from_poses(
        poses: &[&crate::calib::capture::Pose],
        fit: &FitOutcome,
        gravity: Gravity,
        units: Units,
        metadata: Metadata,
    ) -> Self {
        let means: Vec<[f64; 3]> = poses.iter().map(|p| p.mean).collect();
        let baseline = crate::calib::pipeline::baseline_params(units, &means, gravity.value);
        let before = crate::calib::fit::norm_errors(&baseline, &means, gravity.value);
        let intervals: Vec<Interval> = poses
            .iter()
            .map(|p| Interval {
                start_index: 0,
                end_index: 0,
                t_start: p.t_start,
                t_end: p.t_end,
                samples: p.raw.len().max(1),
                mean: p.mean,
                std: p.std,
            })
            .collect();
        ResultFile::new(ResultInputs {
            fit,
            intervals: &intervals,
            before_mps2: &before,
            gravity,
            units,
            residual: Residual::Squared,
            detector: None,
            notices: Vec::new(),
            metadata,
        })
    }

    /// Build the file content.
    pub fn new(i: ResultInputs) -> Self {
        let rms_before = crate::calib::fit::rms(i.before_mps2);
        let rms_after = i.fit.rms_mps2();
        let g = i.gravity.value;
        let poses = i
            .intervals
            .iter()
            .enumerate()
            .map(|(k, iv)| PoseRecord {
                t_start: iv.t_start,
                t_end: iv.t_end,
                samples: iv.samples,
                mean: iv.mean,
                std: iv.std,
                residual: i.fit.norm_errors_mps2.get(k).copied().unwrap_or(f64::NAN),
                residual_before: i.before_mps2.get(k).copied().unwrap_or(f64::NAN),
            })
            .collect();
        let correlation = correlation_rows::<N_PARAMS>(&i.fit.correlation);
        let matrix = i.fit.params.correction_matrix().map(|m| rows3(&m));
        let mut file = Self {
            format: FORMAT.into(),
            model: MODEL.into(),
            accelerometer: Accelerometer {
                params: i.fit.params,
                sigma: Params::from_array(i.fit.sigma),
                correlation,
                input_units: i.units,
                param_units: ParamUnits::for_units(i.units),
                matrix,
                uncertainty: None,
            },
            gravity: i.gravity,
            fit: FitSummary {
                residual: i.residual,
                solve: i.fit.solve.clone(),
                rms_before,
                rms_after,
                rms_before_mg: mg(rms_before, g),
                rms_after_mg: mg(rms_after, g),
            },
            poses,
            detector: i.detector,
            gyroscope: None,
            magnetometer: None,
            input: None,
            reading: None,
            warnings: i.fit.warnings.clone(),
            notices: i.notices,
            metadata: i.metadata,
            conformity: None,
            conditions: None,
            estimator: None,
            mount: None,
            estimates: None,
            orientations: None,
        };
        file.assess_uncertainty(None);
        file
    }

    /// Each triad's uncertainty (GUM: the fit's Type A with the Type B terms of
    /// [`crate::calib::uncertainty`]), from what the file holds — the parameters, their σ,
    /// the poses, the gravity and its source, the input's units (whole counts have a
    /// resolution of one count; counts converted at read time, one count at that many per
    /// g) — and the IMU's temperature over the poses (°C, lowest and highest) where known.
    /// Called again whenever a triad or the input is added to the file.
    pub fn assess_uncertainty(&mut self, temperature_c: Option<(f64, f64)>) {
        use crate::calib::uncertainty::{self, AccInputs, PoseStats, Resolution};
        if let Some((lo, hi)) = temperature_c {
            self.conditions = Some(Conditions { imu_temperature_c: [lo, hi] });
        }
        let acc = &self.accelerometer;
        if acc.sigma.to_array().iter().all(|s| s.is_nan()) && self.poses.is_empty() {
            return; // imported parameters: nothing to assess
        }
        let resolution = match (acc.input_units, self.input.as_ref().and_then(|i| i.counts_per_g)) {
            (Units::Raw, _) => Some(Resolution { step: 1.0, what: "whole counts, a step of 1 count".into() }),
            (_, Some(n)) => Some(Resolution {
                step: STANDARD_GRAVITY_MPS2 / n,
                what: format!("counts converted at {n} counts per g, a step of {:.3e} m/s²", STANDARD_GRAVITY_MPS2 / n),
            }),
            _ => None,
        };
        let poses: Vec<PoseStats> =
            self.poses.iter().map(|p| PoseStats { mean: p.mean, std: p.std, samples: p.samples }).collect();
        let sigma = acc.sigma.to_array();
        let per = uncertainty::accelerometer(&AccInputs {
            params: &acc.params,
            sigma: &sigma,
            poses: &poses,
            gravity: &self.gravity,
            residual: self.fit.residual,
            resolution: resolution.as_ref(),
            temperature_c,
        });
        self.accelerometer.uncertainty = Some(PARAM_NAMES.iter().map(|n| n.to_string()).zip(per).collect());
        if let Some(g) = self.gyroscope.as_mut() {
            let mean = g.bias_source != GyroBiasSource::Fitted;
            let per = uncertainty::gyroscope(&g.sigma.to_array(), mean, temperature_c);
            g.uncertainty = Some(GYRO_PARAM_NAMES.iter().map(|n| n.to_string()).zip(per).collect());
        }
        if let (Some(_), Some((lo, hi))) = (uncertainty::temperature_term(temperature_c), temperature_c) {
            let w = format!(
                "the expanded uncertainties U leave out temperature: the IMU's varied by {:.1} °C ({lo:.1}–{hi:.1} °C) over the poses, and Plumb has no model of its effect",
                hi - lo
            );
            if !self.warnings.contains(&w) {
                self.warnings.push(w);
            }
        }
    }

    /// The result of a recording calibration.
    pub fn from_recording(c: &RecordingCalibration, context: RecordingContext) -> Self {
        let mut notices = context.notices;
        notices.extend(c.notices.iter().cloned());
        Self::new(ResultInputs {
            fit: &c.fit,
            intervals: &c.intervals,
            before_mps2: &c.norm_errors_before_mps2,
            gravity: context.gravity,
            units: context.units,
            residual: context.residual,
            detector: Some(DetectorSummary {
                k: c.k,
                noise_level: c.noise.clone(),
                options: context.detect,
                rate_hz: context.rate_hz,
                sweep: c.sweep.clone(),
            }),
            notices,
            metadata: context.metadata,
        })
    }

    /// A result file for parameters that came from elsewhere (e.g. an imu_tk `.calib`):
    /// no uncertainty, no poses, no fit figures (all `null`).
    pub fn imported(params: Params, units: Units, source: &str, how: &str) -> Self {
        Self {
            format: FORMAT.into(),
            model: MODEL.into(),
            accelerometer: Accelerometer {
                params,
                sigma: Params::from_array([f64::NAN; N_PARAMS]),
                correlation: vec![vec![None; N_PARAMS]; N_PARAMS],
                input_units: units,
                param_units: ParamUnits::for_units(units),
                matrix: params.correction_matrix().map(|m| rows3(&m)),
                uncertainty: None,
            },
            gravity: Gravity::standard(),
            fit: FitSummary {
                residual: Residual::Squared,
                solve: SolveReport::not_fitted(how),
                rms_before: f64::NAN,
                rms_after: f64::NAN,
                rms_before_mg: f64::NAN,
                rms_after_mg: f64::NAN,
            },
            poses: Vec::new(),
            detector: None,
            gyroscope: None,
            magnetometer: None,
            input: None,
            reading: None,
            warnings: Vec::new(),
            notices: vec![how.into()],
            metadata: Metadata { source: source.into(), ..Default::default() }.stamped(),
            conformity: None,
            conditions: None,
            estimator: None,
            mount: None,
            estimates: None,
            orientations: None,
        }
    }

    /// A known-orientation calibration's sections: the estimator kept, the mount, both
    /// estimates and the closed form, the list and each pose's match and vector residual.
    pub fn attach_known(&mut self, k: &crate::calib::known::KnownOutcome, o: &crate::calib::known::KnownOptions) {
        self.estimator = Some(o.estimator.kept().into());
        for w in &k.warnings {
            if !self.warnings.contains(w) {
                self.warnings.push(w.clone());
            }
        }
        let estimate = |p: Params, s: &[f64]| Estimate {
            params: p,
            sigma: Params::from_array(std::array::from_fn(|i| s.get(i).copied().unwrap_or(f64::NAN))),
        };
        if let Some(v) = &k.vector {
            let m = |i: usize| v.mount[i] * 1e3;
            let s = |i: usize| v.sigma[N_PARAMS + i] * 1e3;
            self.mount = Some(MountRecord {
                roll: m(0),
                pitch: m(1),
                yaw: m(2),
                sigma: Angles { roll: s(0), pitch: s(1), yaw: s(2) },
                matrix: rows3(&v.q),
            });
        }
        self.estimates = Some(Estimates {
            norm: k.norm.as_ref().ok().map(|f| estimate(f.params, &f.sigma)),
            norm_note: k.norm.as_ref().err().cloned(),
            vector: k.vector.as_ref().map(|v| estimate(v.params, &v.sigma[..N_PARAMS])),
            closed_form: k.closed_form.map(|(scale, bias)| ClosedForm { scale: scale.into(), bias: bias.into() }),
        });
        let mut residuals = k.vector.iter().flat_map(|v| v.residuals.iter());
        let poses = k
            .matched
            .iter()
            .enumerate()
            .map(|(i, m)| {
                let r = m.and_then(|_| residuals.next());
                ListedPose {
                    pose: i + 1,
                    listed: m.map(|j| j + 1),
                    label: m.map(|j| o.list.labels[j].clone()).unwrap_or_else(|| "still start".into()),
                    residual_mg: r.map_or(f64::NAN, |r| r.mg),
                    residual_mrad: r.map_or(f64::NAN, |r| r.mrad),
                }
            })
            .collect();
        self.orientations = Some(OrientationsRecord { list: o.list.name.clone(), matched_by: o.how, poses });
    }

    /// Pretty JSON text.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
    }

    /// Write atomically (temporary file, then rename).
    pub fn write(&self, path: &Path) -> std::io::Result<()> {
        write_atomically(path, self.to_json().as_bytes())
    }

    /// Read and check the format tag.
    pub fn read(path: &Path) -> Result<Self, String> {
        let text =
            std::fs::read_to_string(path).map_err(|e| format!("{}: cannot read the file: {e}", path.display()))?;
        let file: ResultFile = serde_json::from_str(&text).map_err(|e| {
            if serde_json::from_str::<serde_json::Value>(&text).is_ok_and(|v| is_magnetometer_alone(&v)) {
                magnetometer_alone_message(path)
            } else {
                format!("{}:{}:{}: not a Plumb result file: {e}", path.display(), e.line(), e.column())
            }
        })?;
        Self::checked(file, path)
    }

    /// A result file from its parsed JSON.
    fn from_value(v: serde_json::Value, path: &Path) -> Result<Self, String> {
        let file: ResultFile =
            serde_json::from_value(v).map_err(|e| format!("{}: not a Plumb result file: {e}", path.display()))?;
        Self::checked(file, path)
    }

    /// `file` when its format is one Plumb reads.
    fn checked(file: ResultFile, path: &Path) -> Result<Self, String> {
        if !FORMATS_READ.contains(&file.format.as_str()) {
            return Err(format!(
                "{}: format '{}' is not '{FORMAT}' (nor an earlier version)",
                path.display(),
                file.format
            ));
        }
        Ok(file)
    }
}

/// What a command that needs an accelerometer says of a magnetometer's result alone.
fn magnetometer_alone_message(path: &Path) -> String {
    format!(
        "{}: the result of a magnetometer alone (its recording had no accelerometer): `plumb export` takes it (px4, ardupilot, json, yaml, c-header); this command needs a result with an accelerometer",
        path.display()
    )
}

/// How the Results screen and the certificate show accelerometer parameter `i` read in
/// `units`: (factor from the file's unit, unit) — misalignments in mrad, m/s² biases in mg
/// of the gravity in use `g`, scales and counts as they are.
pub fn acc_shown(i: usize, units: Units, g: f64) -> (f64, &'static str) {
    match (i, units) {
        (0..=2, Units::Raw) => (1.0, "counts/(m/s²)"),
        (0..=2, _) => (1.0, "—"),
        (3..=5, _) => (1000.0, "mrad"),
        (_, Units::Raw) => (1.0, "counts"),
        (_, Units::G) => (1000.0, "mg"),
        _ => (1000.0 / g, "mg"),
    }
}

/// As [`acc_shown`], for gyroscope parameter `i`: misalignments in mrad, biases of a rad/s
/// or °/s sensor in °/s.
pub fn gyro_shown(i: usize, units: GyroUnits) -> (f64, &'static str) {
    match (i, units) {
        (0..=2, GyroUnits::Raw) => (1.0, "counts/(rad/s)"),
        (0..=2, GyroUnits::Deg) => (1.0, "(°/s)/(rad/s)"),
        (0..=2, GyroUnits::Rad) => (1.0, "—"),
        (3..=8, _) => (1000.0, "mrad"),
        (_, GyroUnits::Rad) => (180.0 / std::f64::consts::PI, "°/s"),
        (_, GyroUnits::Deg) => (1.0, "°/s"),
        (_, GyroUnits::Raw) => (1.0, "counts"),
    }
}

/// m/s² to milli-g (of the gravity in use).
pub fn mg(v_mps2: f64, g: f64) -> f64 {
    1000.0 * v_mps2 / g
}

/// Write `bytes` to `path` through a temporary file in the same folder and a rename,
/// so a reader never sees half a file and a crash never destroys the old one.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write;
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, path).inspect_err(|_| {
        let _ = std::fs::remove_file(&tmp);
    })
}

/// The result of a magnetometer alone (no accelerometer in the recording).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MagResultFile {
    pub format: String,
    pub magnetometer: crate::io::result_mag::Magnetometer,
    pub metadata: Metadata,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reading: Option<crate::calib::reading::Reading>,
    #[serde(default)]
    pub notices: Vec<String>,
    /// How the input was read, so that `plumb apply` reads a file the same way.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub input: Option<InputRecord>,
}

impl MagResultFile {
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    pub fn write(&self, path: &Path) -> std::io::Result<()> {
        std::fs::write(path, self.to_json() + "\n")
    }
}

/// A result file of either kind: a whole calibration, or a magnetometer alone.
#[derive(Debug, Clone, PartialEq)]
pub enum AnyResult {
    Calibration(Box<ResultFile>),
    MagnetometerAlone(Box<MagResultFile>),
}

/// Whether a result's JSON is that of a magnetometer alone (no accelerometer section).
fn is_magnetometer_alone(v: &serde_json::Value) -> bool {
    v.get("accelerometer").is_none() && v.get("magnetometer").is_some()
}

/// Read a result file of either kind (read and parsed once).
pub fn read_any(path: &Path) -> Result<AnyResult, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: cannot read the file: {e}", path.display()))?;
    let v: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| format!("{}:{}:{}: not a Plumb result file: {e}", path.display(), e.line(), e.column()))?;
    if !is_magnetometer_alone(&v) {
        return ResultFile::from_value(v, path).map(|f| AnyResult::Calibration(Box::new(f)));
    }
    let f: MagResultFile =
        serde_json::from_value(v).map_err(|e| format!("{}: not a Plumb result file: {e}", path.display()))?;
    if f.format != FORMAT {
        return Err(format!("{}: format '{}' is not '{FORMAT}'", path.display(), f.format));
    }
    Ok(AnyResult::MagnetometerAlone(Box::new(f)))
}

/// The magnetometer of a result file, whichever kind it is (a whole calibration with a
/// `magnetometer` section, or a magnetometer alone), with the file's source.
pub fn read_magnetometer(path: &Path) -> Result<(crate::io::result_mag::Magnetometer, String), String> {
    match read_any(path)? {
        AnyResult::MagnetometerAlone(f) => Ok((f.magnetometer, f.metadata.source)),
        AnyResult::Calibration(f) => {
            let source = f.metadata.source.clone();
            f.magnetometer.map(|m| (m, source)).ok_or_else(|| {
                format!(
                    "{}: this result has no magnetometer section (its recording had no magnetometer)",
                    path.display()
                )
            })
        }
    }
}
