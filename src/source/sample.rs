//! A live sample on its time line: what every source (the line protocol, the simulator, a
//! replay, an Xsens MTi) hands the wizard and the recorder.

/// A sample with its time: the device's when it sends one, else the arrival time (s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimedSample {
    pub t_s: f64,
    pub acc_mps2: [f64; 3],
    /// Angular rate, in the units the source states ([`super::run::Channels::gyro_units`]), when it has a gyroscope.
    pub gyro: Option<[f64; 3]>,
    /// Magnetic field, in the units the source states ([`super::run::Channels::mag_units`]), when it has a magnetometer.
    pub mag: Option<[f64; 3]>,
    /// Sensor temperature, °C.
    pub temp_c: Option<f64>,
    /// The device flagged this sample as clipped (a sensor at the end of its range).
    pub clipped: bool,
}

impl TimedSample {
    /// An accelerometer-only sample.
    pub fn acc(t_s: f64, acc_mps2: [f64; 3]) -> Self {
        Self { t_s, acc_mps2, gyro: None, mag: None, temp_c: None, clipped: false }
    }
}
