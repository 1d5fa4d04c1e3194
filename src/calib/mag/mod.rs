//! The magnetometer: hard iron, soft iron and the alignment to the accelerometer, checked
//! against the Earth's field.
//!
//! # Model
//! `m = M (m_raw − b)`, `M = R·S`:
//! - `b` the hard-iron offset, in input units, **subtracted** from the raw reading;
//! - `S` symmetric positive definite (soft iron, scale and non-orthogonality: six values
//!   `s_xx s_yy s_zz s_xy s_xz s_yz`), dimensionless and relative to the fitted radius:
//!   `‖S (m_raw − b)‖ ≈ radius` in input units, as PX4's and ArduPilot's soft-iron matrices are;
//! - `R = exp([r]×)` the rotation of the magnetometer triad into the accelerometer's frame (the
//!   body frame), from the rotation vector `r = (r_x, r_y, r_z)` (small angles, rad).
//!
//! Keys and order everywhere: `s_xx s_yy s_zz s_xy s_xz s_yz r_x r_y r_z bx by bz`. The
//! calibrated field is in µT when the expected field is known or the input is in physical
//! units (`k·R·S (m_raw − b)`, `k` the factor to µT: `F / radius` when F is known), else in
//! units of the fitted radius (`k = 1 / radius`).
//!
//! # Fit
//! 1. The points are thinned so that a long still stretch does not outweigh a turn: at most
//!    [`CELL_CAP`] points in each of 1 000 equal-area cells of the sphere of directions, kept
//!    evenly in time ([`coverage::thin`]); a recording already spread out keeps every point.
//! 2. A sphere (b and the radius) from the linear least-squares start, then the ellipsoid (b and
//!    S, the radius held at the sphere's), both by Levenberg–Marquardt with analytic
//!    Jacobians, residual `r = ‖S (m_raw − b)‖ − radius` ([`fit`]).
//! 3. R from the dip-angle invariance: at rest the angle between the specific force (up) and
//!    the field is the same for every attitude (90° + inclination), so R minimises the spread
//!    of `f̂ · (R m̂)` over the static samples ([`align`]).
//!
//! Coverage is judged as MotionCal does ([`coverage`]), and the expected field comes from the
//! World Magnetic Model ([`field`]).

pub mod align;
pub mod coverage;
pub mod field;
pub mod fit;
#[cfg(test)]
mod tests;

use nalgebra::{Matrix3, Rotation3, Vector3};
use serde::{Deserialize, Serialize};

pub use coverage::{CELL_CAP, Coverage};
pub use field::EarthField;

/// Number of magnetometer parameters.
pub const N_MAG: usize = 12;

/// Parameter names, in the order of the parameter vector; keys in files and tables.
pub const MAG_PARAM_NAMES: [&str; N_MAG] =
    ["s_xx", "s_yy", "s_zz", "s_xy", "s_xz", "s_yz", "r_x", "r_y", "r_z", "bx", "by", "bz"];

/// Fewest points a magnetometer calibration takes.
pub const MIN_POINTS: usize = 30;

/// The ellipsoid's RMS, as a fraction of the radius, above which the points are no field
/// (a real magnetometer's lie within a few % of their ellipsoid; twice the fit-error gate).
pub const NOT_A_SPHERE: f64 = 0.10;

/// The twelve magnetometer parameters (also their 1σ, NaN written as `null`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MagParams {
    #[serde(with = "crate::calib::model::nan_as_null")]
    pub s_xx: f64,
    #[serde(with = "crate::calib::model::nan_as_null")]
    pub s_yy: f64,
    #[serde(with = "crate::calib::model::nan_as_null")]
    pub s_zz: f64,
    #[serde(with = "crate::calib::model::nan_as_null")]
    pub s_xy: f64,
    #[serde(with = "crate::calib::model::nan_as_null")]
    pub s_xz: f64,
    #[serde(with = "crate::calib::model::nan_as_null")]
    pub s_yz: f64,
    #[serde(with = "crate::calib::model::nan_as_null")]
    pub r_x: f64,
    #[serde(with = "crate::calib::model::nan_as_null")]
    pub r_y: f64,
    #[serde(with = "crate::calib::model::nan_as_null")]
    pub r_z: f64,
    #[serde(with = "crate::calib::model::nan_as_null")]
    pub bx: f64,
    #[serde(with = "crate::calib::model::nan_as_null")]
    pub by: f64,
    #[serde(with = "crate::calib::model::nan_as_null")]
    pub bz: f64,
}

impl Default for MagParams {
    /// No correction: S = I, R = I, b = 0.
    fn default() -> Self {
        Self::from_array([1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    }
}

impl MagParams {
    /// From the array in the order of [`MAG_PARAM_NAMES`].
    pub fn from_array(x: [f64; N_MAG]) -> Self {
        let [s_xx, s_yy, s_zz, s_xy, s_xz, s_yz, r_x, r_y, r_z, bx, by, bz] = x;
        Self { s_xx, s_yy, s_zz, s_xy, s_xz, s_yz, r_x, r_y, r_z, bx, by, bz }
    }

    /// The array in the order of [`MAG_PARAM_NAMES`].
    pub fn to_array(&self) -> [f64; N_MAG] {
        [
            self.s_xx, self.s_yy, self.s_zz, self.s_xy, self.s_xz, self.s_yz, self.r_x, self.r_y, self.r_z, self.bx,
            self.by, self.bz,
        ]
    }

    /// The soft-iron matrix S (symmetric).
    pub fn s_matrix(&self) -> Matrix3<f64> {
        Matrix3::new(self.s_xx, self.s_xy, self.s_xz, self.s_xy, self.s_yy, self.s_yz, self.s_xz, self.s_yz, self.s_zz)
    }

    /// The alignment R = exp([r]×).
    pub fn r_matrix(&self) -> Matrix3<f64> {
        Rotation3::new(Vector3::new(self.r_x, self.r_y, self.r_z)).into_inner()
    }

    /// The hard-iron offset b (input units).
    pub fn offset(&self) -> Vector3<f64> {
        Vector3::new(self.bx, self.by, self.bz)
    }

    /// `S (raw − b)`: the corrected field in the magnetometer's frame, input units (≈ radius).
    pub fn soft(&self, raw: [f64; 3]) -> [f64; 3] {
        let v = self.s_matrix() * (Vector3::from(raw) - self.offset());
        [v.x, v.y, v.z]
    }

    /// `R S (raw − b)`: the corrected field in the body frame, input units.
    pub fn apply(&self, raw: [f64; 3]) -> [f64; 3] {
        let v = self.r_matrix() * self.s_matrix() * (Vector3::from(raw) - self.offset());
        [v.x, v.y, v.z]
    }

    /// The alignment's angle, degrees.
    pub fn alignment_deg(&self) -> f64 {
        Vector3::new(self.r_x, self.r_y, self.r_z).norm().to_degrees()
    }
}

/// Units of magnetometer values (kept as read; the calibrated field is in µT).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MagUnits {
    /// Microtesla.
    Ut,
    /// Nanotesla.
    Nt,
    /// Gauss (100 µT).
    Gauss,
    /// Milligauss (0.1 µT).
    MilliGauss,
    /// Tesla.
    Tesla,
    /// Raw counts (or the arbitrary units of a device that normalises its field).
    Raw,
}

impl MagUnits {
    /// Every unit, in the order the guess tries them.
    pub const ALL: [MagUnits; 6] =
        [MagUnits::Ut, MagUnits::Gauss, MagUnits::MilliGauss, MagUnits::Nt, MagUnits::Tesla, MagUnits::Raw];

    /// Short name as on the command line (`--mag-units`).
    pub fn name(self) -> &'static str {
        match self {
            MagUnits::Ut => "uT",
            MagUnits::Nt => "nT",
            MagUnits::Gauss => "G",
            MagUnits::MilliGauss => "mG",
            MagUnits::Tesla => "T",
            MagUnits::Raw => "raw",
        }
    }

    /// Label next to a value.
    pub fn label(self) -> &'static str {
        match self {
            MagUnits::Ut => "µT",
            MagUnits::Raw => "counts",
            u => u.name(),
        }
    }

    /// From a name as written on the command line or in a header (`uT`, `µT`, `gauss`, …).
    pub fn parse(s: &str) -> Option<MagUnits> {
        let t = s.trim().replace(['µ', 'μ'], "u");
        Some(match t.to_ascii_lowercase().as_str() {
            "ut" | "microtesla" => MagUnits::Ut,
            "nt" | "nanotesla" => MagUnits::Nt,
            "g" | "gs" | "gauss" => MagUnits::Gauss,
            "mg" | "mgauss" | "milligauss" => MagUnits::MilliGauss,
            "t" | "tesla" => MagUnits::Tesla,
            "raw" | "counts" | "lsb" | "au" | "a.u." => MagUnits::Raw,
            _ => return None,
        })
    }

    /// µT per input unit (`None` for raw).
    pub fn to_ut(self) -> Option<f64> {
        match self {
            MagUnits::Ut => Some(1.0),
            MagUnits::Nt => Some(1e-3),
            MagUnits::Gauss => Some(100.0),
            MagUnits::MilliGauss => Some(0.1),
            MagUnits::Tesla => Some(1e6),
            MagUnits::Raw => None,
        }
    }

    /// The unit a field radius reads as the Earth's field ([`earth_range_ut`]), `None` when
    /// no unit does.
    pub fn guess(radius: f64) -> Option<MagUnits> {
        let range = earth_range_ut();
        MagUnits::ALL[..5].iter().copied().find(|u| u.to_ut().is_some_and(|k| range.contains(&(radius * k))))
    }

    /// Unit of parameter `i` (order of [`MAG_PARAM_NAMES`]).
    pub fn param_unit(self, i: usize) -> &'static str {
        match i {
            0..=5 => "1 (relative to the radius)",
            6..=8 => "rad",
            _ => self.label(),
        }
    }
}

/// The weakest total intensity of the Earth's field, µT (WMM: about 22 µT over South America).
pub const EARTH_MIN_UT: f64 = 20.0;
/// The strongest, µT (about 67 µT near the south magnetic pole).
pub const EARTH_MAX_UT: f64 = 70.0;

/// The radius, µT, that can be the Earth's field where nothing is expected: 20–70 µT with a
/// margin of 1.5 below (a local anomaly, a lab's steel) and 1.2 above, so that a sensor
/// normalised to about 1 (an MTi's arbitrary units) is not 100 µT in gauss. The units guess
/// and the radius check without an expected field both use it.
pub fn earth_range_ut() -> std::ops::RangeInclusive<f64> {
    EARTH_MIN_UT / 1.5..=EARTH_MAX_UT * 1.2
}

/// Where the expected field came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Expected {
    /// Total intensity F, µT.
    pub f_ut: f64,
    /// Inclination, degrees (positive: the field points below the horizon), when known.
    pub inclination_deg: Option<f64>,
    /// In words: `WMM2025 at 48.20° N, 16.37° E, 200 m, 2026-05-04` or `given (--field)`.
    pub source: String,
}

/// How to calibrate the magnetometer.
#[derive(Debug, Clone)]
pub struct MagOptions {
    /// The units of the raw values (decided by the reader or the user).
    pub units: Option<MagUnits>,
    /// The expected field, when known.
    pub expected: Option<Expected>,
    /// Why there is no expected field, in words (the result's `field.source` then).
    pub no_expected: String,
    /// At most this many points per thinning cell.
    pub cell_cap: usize,
}

impl Default for MagOptions {
    fn default() -> Self {
        Self {
            units: None,
            expected: None,
            no_expected: "unknown (no --field, no place given)".into(),
            cell_cap: CELL_CAP,
        }
    }
}

/// A static sample for the alignment: the accelerometer's up direction (calibrated, body
/// frame) and the raw field at the same time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StaticPair {
    /// Specific force (any scale: only its direction is used), body frame.
    pub up: [f64; 3],
    /// Mean raw field over the same interval, input units.
    pub raw: [f64; 3],
    /// The interval, s (for the messages).
    pub t_start: f64,
    pub t_end: f64,
}

/// A pose's field against the session and the expected field.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PoseField {
    pub t_start: f64,
    pub t_end: f64,
    /// |m| calibrated, µT (or radius units).
    pub magnitude: f64,
    /// |m| before calibration (raw), input units.
    pub magnitude_raw: f64,
    /// The measured inclination of this pose, degrees.
    #[serde(with = "crate::calib::model::nan_as_null")]
    pub inclination_deg: f64,
    /// Named when the pose is more than 5 % or 3° off (`None`: in line).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub disturbed: Option<String>,
}

/// What the field measured, beside what was expected.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FieldSummary {
    /// Expected total intensity, µT (`None`: unknown, output normalised to the radius).
    pub expected_ut: Option<f64>,
    /// Where the expectation came from (or why there is none).
    pub source: String,
    /// The fitted radius, input units.
    pub radius: f64,
    /// The fitted radius in µT (`None` for raw input).
    pub radius_ut: Option<f64>,
    /// Measured inclination (median over the static poses), degrees.
    pub inclination_deg: Option<f64>,
    /// Expected inclination, degrees.
    pub expected_inclination_deg: Option<f64>,
}

/// The checks a magnetometer calibration must pass, each by name.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Check {
    pub name: String,
    pub passed: bool,
    /// What was measured against what limit.
    pub detail: String,
}

/// A magnetometer calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct MagCalibration {
    pub params: MagParams,
    /// 1σ in the order of [`MAG_PARAM_NAMES`] (NaN: not determined).
    pub sigma: [f64; N_MAG],
    pub units: MagUnits,
    /// Whether S is claimed (coverage thick enough); otherwise hard iron only.
    pub soft_iron: bool,
    /// Whether R was estimated (there was an accelerometer and enough still moments).
    pub aligned: bool,
    /// k, the factor from `R S (raw − b)` (input units) to the calibrated output.
    pub k: f64,
    /// The unit of the calibrated output: `µT` or `radius`.
    pub output_unit: &'static str,
    pub field: FieldSummary,
    pub coverage: Coverage,
    /// The sphere fit's offset, input units (PX4's first step; its radius is `field.radius`).
    pub sphere_offset: [f64; 3],
    /// RMS of ‖S (raw − b)‖ − radius, in the output unit and as % of the radius.
    pub rms_out: f64,
    pub rms_percent: f64,
    /// The same for the raw points about the sphere's centre before any correction.
    pub rms_before_percent: f64,
    /// The acceptance checks.
    pub checks: Vec<Check>,
    pub poses: Vec<PoseField>,
    pub solve: crate::calib::lm::SolveReport,
    pub warnings: Vec<String>,
    pub notices: Vec<String>,
    /// Points used (after thinning) and points given.
    pub used: usize,
    pub given: usize,
}

impl MagCalibration {
    /// The matrix k·R·S (with S = I when soft iron is not claimed): maps `raw − b` to the
    /// calibrated field.
    pub fn matrix(&self) -> Matrix3<f64> {
        let s = if self.soft_iron { self.params.s_matrix() } else { Matrix3::identity() };
        self.params.r_matrix() * s * self.k
    }

    /// The calibrated field of one raw sample (µT or radius units), body frame.
    pub fn calibrate(&self, raw: [f64; 3]) -> [f64; 3] {
        let v = self.matrix() * (Vector3::from(raw) - self.params.offset());
        [v.x, v.y, v.z]
    }
}

/// Why the magnetometer could not be calibrated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MagError {
    #[error(
        "{found} magnetometer samples: a calibration needs at least {MIN_POINTS}, spread over the sphere (turn the IMU through every direction)"
    )]
    TooFewPoints { found: usize },
    #[error("magnetometer sample {} (counted from 1) is not a finite number (NaN or infinite)", index + 1)]
    NonFinite { index: usize },
    #[error(
        "the magnetometer reads a constant field (every axis varies by less than {range:.3e}): it was not turned, or the columns are not a magnetometer"
    )]
    Constant { range: f64 },
    #[error(
        "the magnetometer's {axis} column hardly changes ({range:.3e} against {other:.3e} on the others): is it really a field axis (a temperature, a counter)? Choose the columns with --mag-cols"
    )]
    DeadAxis { axis: char, range: f64, other: f64 },
    #[error("the expected field must be a positive number of µT, not {0}")]
    BadField(f64),
    #[error(
        "the magnetometer's points do not lie on an ellipsoid (RMS {percent:.0} % of the radius): are these three columns the magnetometer's (not a temperature, an accelerometer)? Choose them with --mag-cols"
    )]
    NotASphere { percent: f64 },
    #[error("the magnetometer fit failed: {0}")]
    Failed(String),
}

/// Calibrate from `raw` samples (input units) and, when there is an accelerometer, the
/// static pairs for the alignment.
pub fn calibrate(raw: &[[f64; 3]], statics: &[StaticPair], options: &MagOptions) -> Result<MagCalibration, MagError> {
    check_points(raw)?;
    if let Some(e) = &options.expected
        && !(e.f_ut.is_finite() && e.f_ut > 0.0)
    {
        return Err(MagError::BadField(e.f_ut));
    }
    let mut notices = Vec::new();
    let points = coverage::thin(raw, options.cell_cap);
    if points.len() < raw.len() {
        notices.push(format!(
            "magnetometer: {} of {} samples kept for the fit (at most {} per cell of the sphere, evenly in time), so that still stretches do not outweigh the turns",
            points.len(),
            raw.len(),
            options.cell_cap
        ));
    }
    let sphere = fit::sphere(&points)?;
    let radius = sphere.radius;
    // The directions turned through, about the sphere's centre: their gaps decide whether
    // soft iron can be claimed, and are the gaps reported either way.
    let centred: Vec<[f64; 3]> = points.iter().map(|p| std::array::from_fn(|a| p[a] - sphere.offset[a])).collect();
    let gaps = coverage::gaps_of(&coverage::histogram(&centred));
    // The ellipsoid; where it cannot be fitted (directions missing), the sphere's hard iron.
    let ellipsoid = fit::ellipsoid(&points, &sphere);
    let best_rms = match &ellipsoid {
        Ok(e) => crate::calib::fit::rms(&e.residuals),
        Err(_) => crate::calib::fit::rms(&sphere.residuals),
    } / radius;
    let limit = if ellipsoid.is_ok() { NOT_A_SPHERE } else { 2.5 * NOT_A_SPHERE };
    if best_rms > limit {
        return Err(MagError::NotASphere { percent: best_rms * 100.0 });
    }
    let units = decide_units(options.units, radius, &mut notices);
    let radius_ut = units.to_ut().map(|k| radius * k);
    let (k, output_unit) = match (&options.expected, units.to_ut()) {
        (Some(e), _) => (e.f_ut / radius, "µT"),
        (None, Some(f)) => (f, "µT"),
        (None, None) => {
            notices.push("no expected field and raw input: the calibrated field is in units of the fitted radius (give --field or --latitude/--longitude for µT)".into());
            (1.0 / radius, "radius")
        }
    };

    let mut warnings = Vec::new();
    let soft_iron = ellipsoid.is_ok() && gaps <= coverage::GAPS_HARD_IRON_ONLY;
    let (mut params, mut sigma, residuals, coverage, solve) = match &ellipsoid {
        Ok(e) if soft_iron => {
            let pts: Vec<[f64; 3]> = points.iter().map(|p| e.params.soft(*p)).collect();
            if gaps >= coverage::GAPS_FULL {
                warnings.push(format!(
                    "coverage: {gaps:.0} % gaps (a full pass has under {:.0} %): soft iron fitted, but directions are missing — {}",
                    coverage::GAPS_FULL,
                    coverage::missing_words(&pts)
                ));
            }
            (
                e.params,
                e.sigma,
                e.residuals.clone(),
                coverage::Coverage::of(&pts, gaps, radius, &e.residuals),
                e.solve.clone(),
            )
        }
        fitted => {
            // Hard iron only: the sphere's centre, which does not lean on the shape of the
            // directions that are missing; S kept as fitted (when it could be) but not claimed.
            let mut why = Vec::new();
            if gaps > coverage::GAPS_HARD_IRON_ONLY {
                why.push(format!("gaps failed: {gaps:.0} % gaps, above {:.0} %", coverage::GAPS_HARD_IRON_ONLY));
            }
            if fitted.is_err() {
                why.push("the ellipsoid does not converge on the directions turned through".to_string());
            }
            warnings.push(format!(
                "{}: coverage too thin for soft iron, hard iron only — S is {} but not claimed (no σ, not exported); {}",
                why.join("; "),
                if fitted.is_ok() { "kept as fitted" } else { "the identity" },
                coverage::missing_words(&centred)
            ));
            let mut p = fitted.as_ref().map(|e| e.params).unwrap_or_default();
            [p.bx, p.by, p.bz] = sphere.offset;
            let mut s = [f64::NAN; N_MAG];
            s[9..].copy_from_slice(&sphere.sigma_offset);
            let c = coverage::Coverage::of(&centred, gaps, radius, &sphere.residuals);
            (p, s, sphere.residuals.clone(), c, sphere.solve.clone())
        }
    };

    // Alignment.
    let mut aligned = false;
    if statics.is_empty() {
        notices.push("no accelerometer still moments: the magnetometer gets S and b only, its alignment R to the body frame is not estimated (identity)".into());
    } else {
        match align::fit(statics, &params, soft_iron) {
            Ok(a) => {
                [params.r_x, params.r_y, params.r_z] = a.r;
                sigma[6..9].copy_from_slice(&a.sigma);
                aligned = true;
                warnings.extend(a.warnings);
            }
            Err(why) => notices.push(format!("magnetometer alignment R not estimated: {why} (identity)")),
        }
    }

    let rms_in: f64 = crate::calib::fit::rms(&residuals);
    let mut cal = MagCalibration {
        params,
        sigma,
        units,
        soft_iron,
        aligned,
        k,
        output_unit,
        field: FieldSummary {
            expected_ut: options.expected.as_ref().map(|e| e.f_ut),
            source: options.expected.as_ref().map(|e| e.source.clone()).unwrap_or_else(|| options.no_expected.clone()),
            radius,
            radius_ut,
            inclination_deg: None,
            expected_inclination_deg: options.expected.as_ref().and_then(|e| e.inclination_deg),
        },
        coverage,
        sphere_offset: sphere.offset,
        rms_out: rms_in * k,
        rms_percent: rms_in / radius * 100.0,
        rms_before_percent: crate::calib::fit::rms(&sphere.residuals) / radius * 100.0,
        checks: Vec::new(),
        poses: Vec::new(),
        solve,
        warnings,
        notices,
        used: points.len(),
        given: raw.len(),
    };
    align::judge_poses(&mut cal, statics);
    cal.checks = acceptance(&cal);
    // A failing check is a warning; the gaps' is said above with what it costs.
    for c in cal.checks.iter().filter(|c| !c.passed && c.name != "gaps") {
        cal.warnings.push(format!("{} failed: {}", c.name, c.detail));
    }
    cal.warnings.extend(fit::observability_warnings(&cal));
    Ok(cal)
}

/// The units: as given, else guessed from the field's radius (with a notice).
fn decide_units(given: Option<MagUnits>, radius: f64, notices: &mut Vec<String>) -> MagUnits {
    if let Some(u) = given {
        return u;
    }
    match MagUnits::guess(radius) {
        Some(u) => {
            notices.push(format!(
                "magnetometer units guessed as {} from the field's radius ({radius:.4} = {:.1} µT, the Earth's field is {EARTH_MIN_UT:.0}–{EARTH_MAX_UT:.0} µT); give --mag-units otherwise",
                u.name(),
                radius * u.to_ut().unwrap_or(1.0)
            ));
            u
        }
        None => {
            notices.push(format!(
                "magnetometer values read as raw counts: the field's radius ({radius:.4}) is the Earth's field in no unit (µT, G, mG, nT, T); give --mag-units otherwise"
            ));
            MagUnits::Raw
        }
    }
}

/// The acceptance checks, each by name.
pub fn acceptance(cal: &MagCalibration) -> Vec<Check> {
    let mut checks = Vec::new();
    let p = &cal.params;
    match (cal.field.expected_ut, cal.field.radius_ut) {
        (Some(f), Some(r)) => checks.push(Check {
            name: "radius".into(),
            passed: (f / 1.5..=f * 1.5).contains(&r),
            detail: format!("{r:.2} µT, within [{:.2}, {:.2}] µT (F/1.5 … 1.5 F)", f / 1.5, f * 1.5),
        }),
        (None, Some(r)) => checks.push(Check {
            name: "radius".into(),
            passed: earth_range_ut().contains(&r),
            detail: format!(
                "{r:.2} µT, within the Earth's field range [{:.1}, {:.1}] µT (no expected field given)",
                earth_range_ut().start(),
                earth_range_ut().end()
            ),
        }),
        _ => {}
    }
    let diag = [p.s_xx, p.s_yy, p.s_zz];
    let off = [p.s_xy, p.s_xz, p.s_yz];
    // S is judged only where it is claimed.
    if cal.soft_iron {
        checks.push(Check {
            name: "soft-iron diagonal".into(),
            passed: diag.iter().all(|d| *d > 0.2 && *d < 5.0),
            detail: format!("({:.4}, {:.4}, {:.4}), each within (0.2, 5)", diag[0], diag[1], diag[2]),
        });
        checks.push(Check {
            name: "soft-iron off-diagonal".into(),
            passed: off.iter().all(|d| d.abs() <= 1.0),
            detail: format!("({:.4}, {:.4}, {:.4}), each within ±1", off[0], off[1], off[2]),
        });
    }
    checks.push(Check {
        name: "fit error".into(),
        passed: cal.coverage.fit_error < coverage::FIT_ERROR_LIMIT,
        detail: format!("{:.2} %, below {:.0} %", cal.coverage.fit_error, coverage::FIT_ERROR_LIMIT),
    });
    checks.push(Check {
        name: "gaps".into(),
        passed: cal.coverage.gaps <= coverage::GAPS_HARD_IRON_ONLY,
        detail: format!(
            "{:.1} %, at most {:.0} % for soft iron (under {:.0} % a full pass{})",
            cal.coverage.gaps,
            coverage::GAPS_HARD_IRON_ONLY,
            coverage::GAPS_FULL,
            if cal.coverage.gaps < coverage::GAPS_FULL || cal.coverage.gaps > coverage::GAPS_HARD_IRON_ONLY {
                ""
            } else {
                "; fitted with a coverage warning"
            }
        ),
    });
    checks
}

/// Refuse what cannot be a magnetometer's samples, with the reason.
pub fn check_points(raw: &[[f64; 3]]) -> Result<(), MagError> {
    if let Some(index) = raw.iter().position(|p| p.iter().any(|v| !v.is_finite())) {
        return Err(MagError::NonFinite { index });
    }
    if raw.len() < MIN_POINTS {
        return Err(MagError::TooFewPoints { found: raw.len() });
    }
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in raw {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    let range: [f64; 3] = std::array::from_fn(|a| hi[a] - lo[a]);
    let biggest = range.iter().copied().fold(0.0, f64::max);
    let scale = (0..3).map(|a| lo[a].abs().max(hi[a].abs())).fold(0.0, f64::max);
    // Nothing moves beyond the last digits the values carry.
    if biggest <= 1e-9 * scale {
        return Err(MagError::Constant { range: biggest });
    }
    for a in 0..3 {
        let others = (0..3).filter(|&b| b != a).map(|b| range[b]).fold(f64::INFINITY, f64::min);
        if range[a] < 0.02 * others {
            return Err(MagError::DeadAxis { axis: ['x', 'y', 'z'][a], range: range[a], other: others });
        }
    }
    Ok(())
}
