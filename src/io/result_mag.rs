//! The result file's `magnetometer` section (the result of a magnetometer alone, with no
//! accelerometer, is [`crate::io::result_file::MagResultFile`]).

use serde::{Deserialize, Serialize};

use crate::calib::lm::SolveReport;
use crate::calib::mag::{Check, Coverage, FieldSummary, MagCalibration, MagParams, MagUnits, PoseField};

/// The magnetometer's model, written into every result that has one.
pub const MAG_MODEL: &str = "m = M (m_raw - b), M = R S; S symmetric (soft iron, relative to the fitted radius: |S (m_raw - b)| = radius in input units); R = exp([r]x) rotates the magnetometer into the accelerometer's (body) frame, r in rad; b the hard-iron offset in input units, subtracted; matrix = k R S maps (m_raw - b) to the field in output_unit";

/// The magnetometer's section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Magnetometer {
    pub model: String,
    /// `s_xx s_yy s_zz s_xy s_xz s_yz r_x r_y r_z bx by bz`.
    pub params: MagParams,
    /// 1σ (`null` where undetermined: S without the coverage to claim it, R without still moments).
    pub sigma: MagParams,
    /// k·R·S (row-major), S left out when soft iron is not claimed: maps (m_raw − b) to the field.
    pub matrix: [[f64; 3]; 3],
    /// k, the factor from input units (about the radius) to `output_unit`.
    pub k: f64,
    pub input_units: MagUnits,
    /// `µT`, or `radius` (raw input with no expected field).
    pub output_unit: String,
    /// Whether S is claimed (coverage thick enough); `false`: hard iron only, S not exported.
    pub soft_iron: bool,
    /// Whether R was estimated (an accelerometer's still moments).
    pub aligned: bool,
    /// What was expected (µT, or `null`: unknown), from where, and what was measured (the
    /// fitted radius in input units and in µT, the median inclination of the still poses).
    pub field: FieldSummary,
    /// MotionCal's metrics on the calibrated points, %.
    pub coverage: Coverage,
    /// RMS of the radius residual: in the output unit, as % of the radius, and before (the raw
    /// points about the sphere's centre), %.
    pub rms: f64,
    pub rms_percent: f64,
    pub rms_before_percent: f64,
    /// The sphere fit's offset (PX4's first step), input units; its radius is `field.radius`.
    pub sphere_offset: [f64; 3],
    pub checks: Vec<Check>,
    /// Each still pose's field.
    #[serde(default)]
    pub poses: Vec<PoseField>,
    pub solve: SolveReport,
    /// Samples given and kept for the fit.
    pub samples: usize,
    pub samples_fitted: usize,
    pub warnings: Vec<String>,
    pub notices: Vec<String>,
}

impl Magnetometer {
    /// Parameter `i`'s 1σ as `shown` writes a number, or why there is none: S's when soft
    /// iron is not claimed ("not claimed"), any other not estimated ("not estimated").
    pub fn sigma_text(&self, i: usize, shown: impl Fn(f64) -> String) -> String {
        let s = self.sigma.to_array()[i];
        if s.is_finite() {
            shown(s)
        } else if i < 6 && !self.soft_iron {
            "not claimed".into()
        } else {
            "not estimated".into()
        }
    }

    /// The section of a calibration.
    pub fn from_calibration(c: &MagCalibration) -> Self {
        let m = c.matrix();
        Magnetometer {
            model: MAG_MODEL.into(),
            params: c.params,
            sigma: MagParams::from_array(c.sigma),
            matrix: std::array::from_fn(|r| std::array::from_fn(|k| m[(r, k)])),
            k: c.k,
            input_units: c.units,
            output_unit: c.output_unit.into(),
            soft_iron: c.soft_iron,
            aligned: c.aligned,
            field: c.field.clone(),
            coverage: c.coverage,
            rms: c.rms_out,
            rms_percent: c.rms_percent,
            rms_before_percent: c.rms_before_percent,
            sphere_offset: c.sphere_offset,
            checks: c.checks.clone(),
            poses: c.poses.clone(),
            solve: c.solve.clone(),
            samples: c.given,
            samples_fitted: c.used,
            warnings: c.warnings.clone(),
            notices: c.notices.clone(),
        }
    }

    /// The calibrated field of a raw sample (body frame, `output_unit`).
    pub fn apply(&self, raw: [f64; 3]) -> [f64; 3] {
        let v = [raw[0] - self.params.bx, raw[1] - self.params.by, raw[2] - self.params.bz];
        std::array::from_fn(|r| (0..3).map(|k| self.matrix[r][k] * v[k]).sum())
    }
}
