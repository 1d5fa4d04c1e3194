//! A recording of accelerometer samples in memory, and its units.

use serde::{Deserialize, Serialize};

use super::gravity::STANDARD_GRAVITY_MPS2;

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

/// Accelerometer samples with their times. Values are in `units`, which is either
/// m/s² or raw counts (g and counts-per-g inputs are converted to m/s² when read).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Recording {
    /// Sample times, seconds.
    pub times: Vec<f64>,
    /// Accelerometer readings [x, y, z].
    pub acc: Vec<[f64; 3]>,
    /// Sample rate, Hz (from the overall time span, a metadata line or given).
    pub rate_hz: f64,
    /// Units of `acc`: `Mps2` or `Raw`.
    pub units: Option<Units>,
    /// Things worth telling the user about how the file was read.
    pub notices: Vec<String>,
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

    /// The units of `acc`, m/s² unless known to be raw.
    pub fn units(&self) -> Units {
        self.units.unwrap_or(Units::Mps2)
    }
}
