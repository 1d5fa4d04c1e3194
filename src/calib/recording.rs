//! A recording in memory as typed channels: time, accelerometer, and where the source
//! has them gyroscope and temperature; whatever it was read from.

use serde::{Deserialize, Serialize};

use super::gravity::STANDARD_GRAVITY_MPS2;
pub use super::times::Times;

/// Units of accelerometer values.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Units {
    /// Metres per second squared.
    Mps2,
    /// Multiples of standard gravity (converted to m/s² with 9.80665 at read time).
    G,
    /// Raw sensor counts: scale factors are then counts per m/s², biases counts.
    Raw,
}

impl Units {
    /// Short name as used on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            Units::Mps2 => "mps2",
            Units::G => "g",
            Units::Raw => "raw",
        }
    }

    /// Human label of a value in these units, e.g. "m/s²".
    pub fn label(self) -> &'static str {
        match self {
            Units::Mps2 => "m/s²",
            Units::G => "g",
            Units::Raw => "counts",
        }
    }

    /// Unit of parameter `i` of X (0-based) for readings in these units.
    pub fn param_unit(self, i: usize) -> &'static str {
        match (i, self) {
            (0..=2, Units::Raw) => "counts per m/s²",
            (0..=2, _) => "(m/s²)/(m/s²)",
            (3..=5, _) => "rad",
            (_, Units::Raw) => "counts",
            _ => "m/s²",
        }
    }

    /// Guess the units from the typical magnitude of readings: ≈ 9.8 → m/s², ≈ 1 → g, else raw.
    pub fn guess(typical_norm: f64) -> Units {
        if (0.5..=1.5).contains(&typical_norm) {
            Units::G
        } else if (0.5 * STANDARD_GRAVITY_MPS2..=1.5 * STANDARD_GRAVITY_MPS2).contains(&typical_norm) {
            Units::Mps2
        } else {
            Units::Raw
        }
    }
}

/// Units of gyroscope values. They are kept as read (never converted): the gyroscope's
/// scale factors are input units per rad/s (1 for rad/s, 57.2958 for °/s, counts per
/// rad/s for raw counts) and its biases are in input units.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GyroUnits {
    /// Radians per second.
    Rad,
    /// Degrees per second.
    Deg,
    /// Raw sensor counts.
    Raw,
}

impl GyroUnits {
    /// Short name as used on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            GyroUnits::Rad => "rad",
            GyroUnits::Deg => "deg",
            GyroUnits::Raw => "raw",
        }
    }

    /// Human label of a value in these units.
    pub fn label(self) -> &'static str {
        match self {
            GyroUnits::Rad => "rad/s",
            GyroUnits::Deg => "°/s",
            GyroUnits::Raw => "counts",
        }
    }

    /// Input units per rad/s of a perfect sensor, when the units say it (`None` for raw).
    pub fn per_rad_s(self) -> Option<f64> {
        match self {
            GyroUnits::Rad => Some(1.0),
            GyroUnits::Deg => Some(180.0 / std::f64::consts::PI),
            GyroUnits::Raw => None,
        }
    }

    /// Unit of gyroscope parameter `i` (order `sx sy sz a_yz a_zy a_zx a_xz a_xy a_yx bx by bz`).
    pub fn param_unit(self, i: usize) -> &'static str {
        match (i, self) {
            (0..=2, GyroUnits::Raw) => "counts per rad/s",
            (0..=2, GyroUnits::Deg) => "(°/s)/(rad/s)",
            (0..=2, GyroUnits::Rad) => "(rad/s)/(rad/s)",
            (3..=8, _) => "rad",
            (_, u) => u.label(),
        }
    }
}

/// Samples with their times, as typed channels. Accelerometer values are in `units`,
/// which is either m/s² or raw counts (g and counts-per-g inputs are converted to m/s²
/// when read); gyroscope values are kept in their input units.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Recording {
    /// Sample times, seconds (kept as ticks of their last printed decimal where that is
    /// exact: see [`Times`]).
    pub times: Times,
    /// Accelerometer readings [x, y, z].
    pub acc: Vec<[f64; 3]>,
    /// Gyroscope readings [x, y, z], when the source has them.
    pub gyro: Option<Vec<[f64; 3]>>,
    /// Times of `gyro`, s, when it has a time line of its own (a second file);
    /// `None`: the same times as `acc`.
    pub gyro_times: Option<Times>,
    /// Units of `gyro` when stated (`None`: not said; guessed where it is used).
    pub gyro_units: Option<GyroUnits>,
    /// Temperature, °C, at the same times, when the source has it.
    pub temp_c: Option<Vec<f64>>,
    /// Magnetometer readings [x, y, z], in their input units (never converted), when the
    /// source has them. A file with a magnetometer alone has them and no `acc`.
    pub mag: Option<Vec<[f64; 3]>>,
    /// Times of `mag`, s, when it has a time line of its own (a second file or a bag topic);
    /// `None`: the same times as `acc` (or, with no `acc`, as `times`).
    pub mag_times: Option<Times>,
    /// Units of `mag` when stated (`None`: guessed from the field's radius where calibrated).
    pub mag_units: Option<crate::calib::mag::MagUnits>,
    /// Sample rate, Hz (from the overall time span, a metadata line or given).
    pub rate_hz: f64,
    /// Units of `acc`: `Mps2` or `Raw`.
    pub units: Option<Units>,
    /// Units the accelerometer values were read in, before any conversion (g, raw with a
    /// counts-per-g conversion, …); `None` for a recording that was not read from a file.
    pub read_units: Option<Units>,
    /// Things worth telling the user about how the file was read.
    pub notices: Vec<String>,
    /// How the file was read, channel by channel, with the evidence for each role and
    /// unit (`None` for samples that did not come from a file).
    pub reading: Option<Box<super::reading::Reading>>,
}

/// The median step between consecutive times, over every `stride`-th step (a sample of a
/// long time line); `None` with fewer than two times.
pub fn median_step(times: &Times, stride: usize) -> Option<f64> {
    if times.len() < 2 {
        return None;
    }
    let mut steps: Vec<f64> =
        (0..times.len() - 1).step_by(stride.max(1)).map(|i| times.at(i + 1) - times.at(i)).collect();
    let mid = steps.len() / 2;
    let (_, median, _) = steps.select_nth_unstable_by(mid, f64::total_cmp);
    Some(*median)
}

impl Recording {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.acc.len()
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.acc.is_empty()
    }

    /// Duration from first to last sample, seconds.
    pub fn duration_s(&self) -> f64 {
        match (self.times.first(), self.times.last()) {
            (Some(a), Some(b)) => b - a,
            _ => 0.0,
        }
    }

    /// The gyroscope's samples with their times, when there is a gyroscope.
    pub fn gyro_channel(&self) -> Option<(&Times, &[[f64; 3]])> {
        let g = self.gyro.as_deref()?;
        Some((self.gyro_times.as_ref().unwrap_or(&self.times), g))
    }

    /// The magnetometer's samples with their times, when there is a magnetometer.
    pub fn mag_channel(&self) -> Option<(&Times, &[[f64; 3]])> {
        let m = self.mag.as_deref()?;
        Some((self.mag_times.as_ref().unwrap_or(&self.times), m))
    }

    /// The units of `acc`, m/s² unless known to be raw.
    pub fn units(&self) -> Units {
        self.units.unwrap_or(Units::Mps2)
    }
}
