//! The noise analysis of a still recording: the Allan deviation and IEEE 952 coefficients
//! of every axis of both triads ([`super::allan`]), in SI units where the input has them.
//! One function for the command line and the wizard, so both give the same numbers.

use serde::{Deserialize, Serialize};

use super::allan::{self, AxisNoise};
use super::gravity::STANDARD_GRAVITY_MPS2;
use super::recording::{GyroUnits, Recording, Units};

/// One sensor's three axes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SensorNoise {
    /// "accelerometer" or "gyroscope".
    pub name: String,
    /// "m/s²", "rad/s" or "counts".
    pub units: String,
    pub rate_hz: f64,
    pub axes: Vec<AxisNoise>,
}

impl SensorNoise {
    pub fn is_gyro(&self) -> bool {
        self.name == "gyroscope"
    }

    /// Whether the values are SI (m/s², rad/s), not raw counts.
    pub fn is_si(&self) -> bool {
        self.units != "counts"
    }
}

/// Every axis of a recording.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NoiseReport {
    pub rate_hz: f64,
    pub duration_s: f64,
    pub samples: usize,
    pub sensors: Vec<SensorNoise>,
    /// What was read and assumed, and warnings (a recording that is not still).
    pub notices: Vec<String>,
}

impl NoiseReport {
    pub fn accelerometer(&self) -> Option<&SensorNoise> {
        self.sensors.iter().find(|s| !s.is_gyro())
    }

    pub fn gyroscope(&self) -> Option<&SensorNoise> {
        self.sensors.iter().find(|s| s.is_gyro())
    }

    /// Whether any axis shows a white-noise density.
    pub fn any_coefficient(&self) -> bool {
        self.sensors.iter().any(|s| s.axes.iter().any(|n| n.n.is_some()))
    }
}

/// Why there is no analysis.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NoiseError {
    /// The input cannot be analysed as given (units unknown, bad τ).
    #[error("{0}")]
    BadInput(String),
    /// Too short for any coefficient: how long it must be.
    #[error("{0}")]
    TooShort(String),
}

/// Cluster sizes for `n` samples at `rate_hz`: the given cluster times (s), or about 10 per
/// decade from one sample to a tenth of the recording.
pub fn cluster_sizes(n: usize, rate_hz: f64, taus: Option<&[f64]>) -> Vec<usize> {
    match taus {
        Some(t) => t.iter().map(|t| (t * rate_hz).round().max(1.0) as usize).collect(),
        None => allan::log_sizes(n, 10),
    }
}

/// The factor that takes gyroscope readings to rad/s (1 for raw counts, which stay counts)
/// and the units they are then in.
pub fn gyro_si(units: Option<GyroUnits>) -> Result<(f64, &'static str), NoiseError> {
    match units {
        Some(GyroUnits::Rad) => Ok((1.0, "rad/s")),
        Some(GyroUnits::Deg) => Ok((std::f64::consts::PI / 180.0, "rad/s")),
        Some(GyroUnits::Raw) => Ok((1.0, "counts")),
        None => Err(NoiseError::BadInput(
            "the gyroscope's units cannot be told from a still recording: give them (rad, deg or raw)".into(),
        )),
    }
}

/// Cluster times must be positive seconds.
pub fn check_taus(taus: Option<&[f64]>) -> Result<(), NoiseError> {
    match taus.and_then(|t| t.iter().find(|t| !(t.is_finite() && **t > 0.0))) {
        Some(t) => Err(NoiseError::BadInput(format!("cluster times are positive seconds, got {t}"))),
        None => Ok(()),
    }
}

/// Both triads taken in block by block, for recordings too long to hold as columns: running
/// Allan sums per axis ([`allan::Streaming`], the axes on the pool) and the stillness
/// figures. The streamed `plumb noise` and a live run's snapshot both use it.
#[derive(Debug, Clone)]
pub struct Running {
    axes: Vec<allan::Streaming>,
    still: Stillness,
    columns: Vec<Vec<f64>>,
}

impl Running {
    /// For cluster sizes `ms`; six axes with a gyroscope, else three.
    pub fn new(ms: &[usize], gyro: bool) -> Self {
        let n = if gyro { 6 } else { 3 };
        Self {
            axes: (0..n).map(|_| allan::Streaming::new(ms)).collect(),
            still: Stillness::default(),
            columns: vec![Vec::new(); n],
        }
    }

    /// The next samples, as read (any units conversion is a scale given to [`Running::sensors`]).
    pub fn push(&mut self, acc: &[[f64; 3]], gyro: &[[f64; 3]]) {
        use rayon::prelude::*;
        self.still.add(acc);
        self.axes.par_iter_mut().zip(self.columns.par_iter_mut()).enumerate().for_each(|(i, (a, col))| {
            col.clear();
            match i {
                0..3 => col.extend(acc.iter().map(|v| v[i])),
                _ => col.extend(gyro.iter().map(|v| v[i - 3])),
            }
            a.push(col);
        });
    }

    /// The sensors at `rate_hz`: the accelerometer in `acc_units` after multiplying by
    /// `acc_scale`, and with `gyro` (scale to rad/s, units) the gyroscope.
    pub fn sensors(
        &self,
        rate_hz: f64,
        acc_units: &str,
        acc_scale: f64,
        gyro: Option<(f64, &str)>,
    ) -> Vec<SensorNoise> {
        let sensor = |name: &str, units: &str, range: std::ops::Range<usize>, k: f64| SensorNoise {
            name: name.into(),
            units: units.into(),
            rate_hz,
            axes: self.axes[range].iter().map(|a| allan::coefficients(a.curve(1.0 / rate_hz, k))).collect(),
        };
        let mut out = vec![sensor("accelerometer", acc_units, 0..3, acc_scale)];
        if let (Some((k, units)), 6) = (gyro, self.axes.len()) {
            out.push(sensor("gyroscope", units, 3..6, k));
        }
        out
    }

    pub fn stillness(&self) -> &Stillness {
        &self.still
    }
}

/// One sensor from `column(axis)` (its samples in the sensor's units), the axes on the pool.
pub fn sensor(
    name: &str,
    units: &str,
    rate_hz: f64,
    n: usize,
    column: &(dyn Fn(usize) -> Vec<f64> + Sync),
    taus: Option<&[f64]>,
) -> SensorNoise {
    use rayon::prelude::*;
    let ms = cluster_sizes(n, rate_hz, taus);
    let axes = (0..3).into_par_iter().map(|i| allan::axis(&column(i), rate_hz, &ms)).collect();
    SensorNoise { name: name.into(), units: units.into(), rate_hz, axes }
}

/// The accelerometer (m/s², or counts for a raw recording) and, when the recording has one,
/// the gyroscope (rad/s, or counts) of a still recording.
pub fn analyse(rec: &Recording, taus: Option<&[f64]>) -> Result<NoiseReport, NoiseError> {
    check_taus(taus)?;
    let rate = rec.rate_hz;
    let notices = rec.notices.clone();
    let acc_units = if rec.units() == Units::Raw { "counts" } else { "m/s²" };
    let acc_col = |i: usize| rec.acc.iter().map(|s| s[i]).collect::<Vec<f64>>();
    let mut sensors = vec![sensor("accelerometer", acc_units, rate, rec.len(), &acc_col, taus)];
    if let Some((times, gyro)) = rec.gyro_channel() {
        let grate = if times.len() >= 2 {
            (times.len() - 1) as f64 / (times.at(times.len() - 1) - times.at(0)).max(f64::MIN_POSITIVE)
        } else {
            rate
        };
        let (k, units) = gyro_si(rec.gyro_units)?;
        let gyro_col = |i: usize| gyro.iter().map(|s| s[i] * k).collect::<Vec<f64>>();
        sensors.push(sensor("gyroscope", units, grate, gyro.len(), &gyro_col, taus));
    }
    let mut still = Stillness::default();
    still.add(&rec.acc);
    let acc_si = acc_units != "counts";
    finish(sensors, rate, rec.duration_s(), rec.len(), notices, &still, acc_si.then_some(1.0))
}

/// Readings averaged per block for the stillness checks.
const STILL_BLOCK: usize = 256;

/// What the stillness checks need of the accelerometer, gathered as it is read: the means
/// of blocks of 256 readings, and the mean and spread of the magnitude.
#[derive(Debug, Clone, Default)]
pub struct Stillness {
    means: Vec<[f64; 3]>,
    part: [f64; 3],
    part_n: usize,
    norm_sum: f64,
    norm_sq: f64,
    n: usize,
}

impl Stillness {
    pub fn add(&mut self, acc: &[[f64; 3]]) {
        for v in acc {
            (0..3).for_each(|i| self.part[i] += v[i]);
            self.part_n += 1;
            if self.part_n == STILL_BLOCK {
                self.means.push(self.part.map(|x| x / STILL_BLOCK as f64));
                (self.part, self.part_n) = ([0.0; 3], 0);
            }
            let norm = super::model::norm3(*v);
            self.norm_sum += norm;
            self.norm_sq += norm * norm;
            self.n += 1;
        }
    }

    /// The largest angle, degrees, between a second's mean reading and the mean of them all.
    pub fn turned_deg(&self, rate_hz: f64) -> f64 {
        let per = ((rate_hz / STILL_BLOCK as f64).round() as usize).max(1);
        let means: Vec<[f64; 3]> = self
            .means
            .chunks(per)
            .map(|c| std::array::from_fn(|i| c.iter().map(|v| v[i]).sum::<f64>() / c.len() as f64))
            .collect();
        let n = means.len().max(1) as f64;
        let all: [f64; 3] = std::array::from_fn(|i| means.iter().map(|v| v[i]).sum::<f64>() / n);
        means
            .iter()
            .map(|m| super::plan::angle_deg(super::plan::normalize(*m), super::plan::normalize(all)))
            .fold(0.0, f64::max)
    }

    /// The magnitude's standard deviation, in the readings' units.
    pub fn magnitude_sd(&self) -> f64 {
        let n = self.n.max(1) as f64;
        let mean = self.norm_sum / n;
        (self.norm_sq / n - mean * mean).max(0.0).sqrt()
    }
}

/// The shortest recording N is read from, s: below it N is not given.
pub const MIN_WHITE_NOISE_S: f64 = 60.0;

/// The report from the sensors' curves, with the stillness warnings; `acc_to_mps2` converts
/// the readings the stillness saw to m/s² (`None`: raw counts, no magnitude check).
pub fn finish(
    sensors: Vec<SensorNoise>,
    rate: f64,
    duration_s: f64,
    samples: usize,
    mut notices: Vec<String>,
    still: &Stillness,
    acc_to_mps2: Option<f64>,
) -> Result<NoiseReport, NoiseError> {
    // An Allan deviation describes a still sensor: it neither turns nor shakes.
    let turned = still.turned_deg(rate);
    if turned > 3.0 {
        notices.push(format!(
            "warning: the IMU turned by up to {turned:.0}° during this recording: it is not still, and its Allan deviation describes the motion, not the sensor"
        ));
    }
    if let Some(k) = acc_to_mps2 {
        let sd = still.magnitude_sd() * k;
        if sd > 0.05 * STANDARD_GRAVITY_MPS2 {
            notices.push(format!(
                "warning: the accelerometer's magnitude varies by {sd:.3} m/s² RMS: this recording is not still, and its Allan deviation describes the motion, not the sensor"
            ));
        }
    }
    let mut sensors = sensors;
    if duration_s < MIN_WHITE_NOISE_S {
        // Too few independent clusters near τ = 1 s for N to be more than a guess.
        let seen = sensors.iter().any(|s| s.axes.iter().any(|a| a.n.is_some()));
        for a in sensors.iter_mut().flat_map(|s| s.axes.iter_mut()) {
            (a.n, a.n_interval) = (None, None);
        }
        if seen {
            notices.push(format!(
                "N not given: {duration_s:.1} s is under the {MIN_WHITE_NOISE_S:.0} s that white noise needs (record at least a minute still)"
            ));
        }
    }
    let report = NoiseReport { rate_hz: rate, duration_s, samples, sensors, notices };
    if !report.any_coefficient() && turned > 3.0 {
        return Err(NoiseError::TooShort(format!(
            "the IMU turned by up to {turned:.0}° during these {:.1} s: no noise coefficient can be read from a recording that is not still; record it lying still",
            report.duration_s
        )));
    }
    if !report.any_coefficient() {
        return Err(NoiseError::TooShort(format!(
            "{:.1} s is too short to show any noise coefficient: record at least 60 s still (white noise), and hours for the bias instability and random walk",
            report.duration_s
        )));
    }
    Ok(report)
}
