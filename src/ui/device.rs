//! A live device in the wizard: a serial port, a UDP or TCP stream, or a recording replayed
//! as one. The source runs on its own thread (`source::run`); here its samples are put on
//! one monotonic time line, its sample rate is estimated, and changes of its connection
//! are turned into events the wizard can tell the user about.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::source::line::{LineConfig, LiveUnits, TimeUnit, UnitsKind, parse_remap};
use crate::source::run::{OpenError, SourceHandle, SourceOptions, Status, open};
use crate::source::spec::SourceSpec;
use crate::source::xsens::{XsensOptions, XsensOutput};

/// The kinds of live device.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum DeviceKind {
    Serial,
    Udp,
    Tcp,
    Replay,
    /// An Xsens MTi on a serial port, speaking its binary protocol.
    Xsens,
}

impl DeviceKind {
    pub const ALL: [DeviceKind; 5] =
        [DeviceKind::Serial, DeviceKind::Xsens, DeviceKind::Udp, DeviceKind::Tcp, DeviceKind::Replay];

    pub fn label(self) -> &'static str {
        match self {
            DeviceKind::Serial => "Serial port",
            DeviceKind::Udp => "UDP",
            DeviceKind::Tcp => "TCP",
            DeviceKind::Replay => "Replay a file",
            DeviceKind::Xsens => "Xsens MTi",
        }
    }
}

/// How to reach a device and read its lines (remembered between runs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct DeviceSettings {
    pub kind: DeviceKind,
    pub serial_port: String,
    pub baud: u32,
    /// UDP port to listen on.
    pub udp_port: u16,
    /// Listen on every interface instead of loopback only (the user's explicit choice).
    pub udp_all_interfaces: bool,
    /// TCP server to connect to, `address:port`.
    pub tcp_addr: String,
    pub replay_path: String,
    pub replay_speed: f64,
    pub units: UnitsKind,
    pub counts_per_g: f64,
    pub counts_zero: f64,
    /// Columns from the header or the column count; otherwise the ones below.
    pub auto_columns: bool,
    pub time_col: Option<usize>,
    pub time_unit: TimeUnit,
    pub acc_cols: [usize; 3],
    /// Sensor x, y, z from the device's axes, e.g. `y,-x,z`.
    pub remap: String,
    /// Record the stream beside the session file.
    pub record: bool,
    /// Units of the stream's gyroscope columns, if it has them (`None`: guessed from the turns).
    pub gyro_units: Option<crate::calib::recording::GyroUnits>,
    /// Counts per °/s of a raw-count gyroscope (0: its scale is found from the turns).
    pub gyro_counts_per_dps: f64,
    /// An Xsens MTi's output, rate and baud rate (the port is `serial_port`).
    pub xsens_output: XsensOutput,
    pub xsens_rate_hz: u16,
    pub xsens_baud: u32,
}

impl Default for DeviceSettings {
    fn default() -> Self {
        Self {
            kind: DeviceKind::Serial,
            serial_port: String::new(),
            baud: 115_200,
            udp_port: 5555,
            udp_all_interfaces: false,
            tcp_addr: "127.0.0.1:5555".into(),
            replay_path: String::new(),
            replay_speed: 1.0,
            units: UnitsKind::Mps2,
            counts_per_g: 16384.0,
            counts_zero: 0.0,
            auto_columns: true,
            time_col: Some(0),
            time_unit: TimeUnit::Auto,
            acc_cols: [1, 2, 3],
            remap: "x,y,z".into(),
            record: true,
            gyro_units: None,
            gyro_counts_per_dps: 0.0,
            xsens_output: XsensOutput::Calibrated,
            xsens_rate_hz: 100,
            xsens_baud: crate::source::spec::XSENS_DEFAULT_BAUD,
        }
    }
}

impl DeviceSettings {
    /// The source description, e.g. `serial:/dev/ttyUSB0@115200`, or why there is none.
    pub fn spec(&self) -> Result<SourceSpec, String> {
        let text = match self.kind {
            DeviceKind::Serial if self.serial_port.trim().is_empty() => {
                return Err("choose a serial port (plug the board in and press Refresh)".into());
            }
            DeviceKind::Serial => format!("serial:{}@{}", self.serial_port.trim(), self.baud),
            DeviceKind::Xsens if self.serial_port.trim().is_empty() => {
                return Err("choose the MTi's serial port (plug it in and press Refresh)".into());
            }
            DeviceKind::Xsens => format!("xsens:{}@{}", self.serial_port.trim(), self.xsens_baud),
            DeviceKind::Udp => {
                let ip = if self.udp_all_interfaces { "0.0.0.0" } else { "127.0.0.1" };
                format!("udp:{ip}:{}", self.udp_port)
            }
            DeviceKind::Tcp => format!("tcp:{}", self.tcp_addr.trim()),
            DeviceKind::Replay if self.replay_path.trim().is_empty() => return Err("choose a file to replay".into()),
            DeviceKind::Replay => format!("replay:{}@{}", self.replay_path.trim(), self.replay_speed),
        };
        text.parse::<SourceSpec>().map_err(|e| e.to_string())
    }

    /// Point these settings at a source description (units and columns stay as they are);
    /// `false` for `sim`, which is not a device.
    pub fn set_spec(&mut self, spec: &SourceSpec) -> bool {
        match spec {
            SourceSpec::Serial { path, baud } => {
                self.kind = DeviceKind::Serial;
                self.serial_port = path.clone();
                self.baud = *baud;
            }
            SourceSpec::Udp { bind } => {
                self.kind = DeviceKind::Udp;
                self.udp_port = bind.port();
                self.udp_all_interfaces = !bind.ip().is_loopback();
            }
            SourceSpec::Tcp { connect } => {
                self.kind = DeviceKind::Tcp;
                self.tcp_addr = connect.to_string();
            }
            SourceSpec::Replay { path, speed } => {
                self.kind = DeviceKind::Replay;
                self.replay_path = path.display().to_string();
                self.replay_speed = *speed;
            }
            SourceSpec::Xsens { path, baud } => {
                self.kind = DeviceKind::Xsens;
                self.serial_port = path.clone();
                self.xsens_baud = *baud;
            }
            SourceSpec::Sim => return false,
        }
        true
    }

    /// How an Xsens MTi is set up.
    pub fn xsens_options(&self) -> XsensOptions {
        XsensOptions {
            output: self.xsens_output,
            rate_hz: self.xsens_rate_hz,
            raw_counts_per_g: self.counts_per_g,
            ..Default::default()
        }
    }

    /// The line protocol settings, or what is wrong with them.
    pub fn line_config(&self) -> Result<LineConfig, String> {
        let units = LiveUnits::of(self.units, self.counts_per_g, self.counts_zero)?;
        let remap = parse_remap(&self.remap).map_err(|e| format!("axis remap '{}': {e}", self.remap))?;
        let (time_col, acc_cols) = if self.auto_columns { (None, None) } else { (self.time_col, Some(self.acc_cols)) };
        Ok(LineConfig {
            time_col,
            time_scale: self.time_unit.scale(),
            acc_cols,
            units,
            remap,
            gyro_units: self.gyro_units,
            gyro_counts_per_dps: (self.gyro_counts_per_dps > 0.0).then_some(self.gyro_counts_per_dps),
        })
    }
}

/// When a stream's readings (their smoothed magnitude, m/s² after the units chosen) cannot
/// be an IMU's acceleration in those units, what they probably are. A still IMU reads about
/// 9.8 m/s²; a hand moves it by a few m/s² more.
pub fn units_hint(units: UnitsKind, norm_mps2: f64) -> Option<String> {
    if !norm_mps2.is_finite() || (2.0..=40.0).contains(&norm_mps2) {
        return None;
    }
    let g = crate::calib::gravity::STANDARD_GRAVITY_MPS2;
    let seen = format!("the readings are about {norm_mps2:.3} m/s² in magnitude");
    Some(match units {
        UnitsKind::Mps2 if norm_mps2 > 40.0 => {
            format!("{seen}, far more than any acceleration in m/s²: are they raw counts? Set Units sent to raw counts")
        }
        UnitsKind::Mps2 if (0.5..2.0).contains(&norm_mps2) => {
            format!("{seen}, about 1: are they in g? Set Units sent to g")
        }
        UnitsKind::G if (60.0..160.0).contains(&(norm_mps2)) => {
            format!("{seen} ({:.2} g): are they in m/s² already? Set Units sent to m/s²", norm_mps2 / g)
        }
        UnitsKind::G if norm_mps2 > 160.0 => {
            format!("{seen}: are they raw counts? Set Units sent to raw counts")
        }
        UnitsKind::Counts => format!("{seen}: check counts per g and the zero (a still IMU reads 9.8 m/s²)"),
        _ => format!("{seen}: a still IMU reads 9.8 m/s²; check Units sent"),
    })
}

/// A change of the connection worth telling the user about.
#[derive(Debug, Clone, PartialEq)]
pub enum Change {
    Lost(String),
    Back,
    Finished,
}

/// A running device.
pub struct Device {
    pub spec: SourceSpec,
    handle: SourceHandle,
    pub status: Status,
    /// Where the stream is being recorded.
    pub record_path: Option<PathBuf>,
    offset: f64,
    last_t: Option<f64>,
    /// (time, samples so far) about once a second since the last break in the time line,
    /// the last [`RATE_WINDOW`] of them: the rate follows a device that changes its rate.
    marks: std::collections::VecDeque<(f64, u64)>,
    rate_hz: Option<f64>,
    /// Times the time line had to be mended (time running back, or a jump), on the time line.
    breaks: std::collections::VecDeque<f64>,
    pub samples: u64,
}

/// A jump in the device's time larger than this (s) starts a new time line.
const MAX_GAP_S: f64 = 5.0;
/// Seconds of marks the rate is measured over.
const RATE_WINDOW: usize = 5;
/// This many breaks within [`BREAK_WINDOW_S`] mean something is wrong with the stream.
const MANY_BREAKS: usize = 5;
const BREAK_WINDOW_S: f64 = 10.0;

impl Device {
    /// Open the source; `record_to` receives every sample as it arrives.
    pub fn open(spec: SourceSpec, line: LineConfig, record_to: Option<PathBuf>) -> Result<Self, OpenError> {
        Self::open_with(spec, line, XsensOptions::default(), record_to)
    }

    /// [`Device::open`] with the set-up of an Xsens MTi.
    pub fn open_with(
        spec: SourceSpec,
        line: LineConfig,
        xsens: XsensOptions,
        record_to: Option<PathBuf>,
    ) -> Result<Self, OpenError> {
        let handle = open(&spec, SourceOptions { line, record_to: record_to.clone(), xsens })?;
        let status = handle.status();
        Ok(Self {
            spec,
            handle,
            status,
            record_path: record_to,
            offset: 0.0,
            last_t: None,
            marks: Default::default(),
            rate_hz: None,
            breaks: Default::default(),
            samples: 0,
        })
    }

    /// Continue the time line after `t` (s): a first sample at or before it starts just after.
    pub fn continue_after(&mut self, t: f64) {
        self.last_t = Some(t);
    }

    /// The source's status, shared: it stays readable after the device is dropped.
    pub fn status_cell(&self) -> std::sync::Arc<std::sync::Mutex<Status>> {
        self.handle.status.clone()
    }

    /// The sample rate measured from the samples' times, once a second of them has arrived.
    pub fn rate_hz(&self) -> Option<f64> {
        self.rate_hz
    }

    /// When the samples' own times disagree with how fast they arrive (a time column in
    /// milliseconds read as seconds, say), what to do about it. Not for replays, whose
    /// speed is meant to differ.
    pub fn time_warning(&self) -> Option<String> {
        let (times, arrival) = (self.rate_hz?, self.status.rate_hz);
        if matches!(self.spec, SourceSpec::Replay { .. }) || arrival < 1.0 || !self.status.connected {
            return None;
        }
        let ratio = arrival / times;
        (!(1.0 / 3.0..=3.0).contains(&ratio)).then(|| {
            format!(
                "the sample times say {times:.3} Hz but samples arrive at {arrival:.0} Hz: set the time unit (is the time column in ms?)"
            )
        })
    }

    /// Hand every sample that has arrived to `push`, on a time line that never runs
    /// backwards: a device that restarts its clock, or a gap over `MAX_GAP_S`, continues
    /// from the last time.
    pub fn drain(&mut self, mut push: impl FnMut(f64, &crate::source::run::TimedSample)) {
        while let Ok(batch) = self.handle.samples.try_recv() {
            for s in batch {
                let mut t = s.t_s + self.offset;
                if let Some(last) = self.last_t
                    && (t <= last || t > last + MAX_GAP_S)
                {
                    let dt = self.rate_hz.map(|r| 1.0 / r).unwrap_or(0.01);
                    self.offset = last + dt - s.t_s;
                    t = last + dt;
                    self.marks.clear();
                    self.breaks.push_back(t);
                    while self.breaks.front().is_some_and(|b| *b < t - BREAK_WINDOW_S) {
                        self.breaks.pop_front();
                    }
                }
                self.last_t = Some(t);
                self.samples += 1;
                self.mark(t);
                push(t, &s);
            }
        }
    }

    /// Count a sample at `t` towards the rate.
    fn mark(&mut self, t: f64) {
        let n = self.samples;
        match self.marks.back() {
            None => self.marks.push_back((t, n)),
            Some(&(last, _)) if t - last >= 1.0 => {
                self.marks.push_back((t, n));
                if self.marks.len() > RATE_WINDOW + 1 {
                    self.marks.pop_front();
                }
                if let (Some(&(t0, n0)), Some(&(t1, n1))) = (self.marks.front(), self.marks.back())
                    && n1 - n0 >= 3
                {
                    self.rate_hz = Some((n1 - n0) as f64 / (t1 - t0));
                }
            }
            Some(_) => {}
        }
    }

    /// When the time line keeps breaking (two senders on one port, a time column that is
    /// not a time), what it looks like.
    pub fn breaks_warning(&self) -> Option<String> {
        (self.breaks.len() >= MANY_BREAKS).then(|| {
            format!(
                "the samples' times jump back and forth ({} times in {BREAK_WINDOW_S:.0} s): are two senders on this port, or is the time column wrong?",
                self.breaks.len()
            )
        })
    }

    /// Read the source's status; say what changed since the last call.
    pub fn refresh(&mut self) -> Option<Change> {
        let now = self.handle.status();
        let change = match (self.status.connected, now.connected) {
            (true, false) if now.finished => Some(Change::Finished),
            (true, false) => Some(Change::Lost(now.last_error.clone().unwrap_or_else(|| "no data".into()))),
            (false, true) => Some(Change::Back),
            _ => None,
        };
        if change.is_some() {
            // The IMU may have moved while nothing arrived: the time line starts afresh.
            self.marks.clear();
        }
        self.status = now;
        change
    }
}

#[cfg(test)]
mod units_hint_tests {
    use super::*;

    #[test]
    fn readings_that_cannot_be_the_chosen_units_are_named() {
        assert!(units_hint(UnitsKind::Mps2, 9.81).is_none());
        assert!(units_hint(UnitsKind::Mps2, 60_000.0).unwrap().contains("raw counts"));
        assert!(units_hint(UnitsKind::Mps2, 1.0).unwrap().contains("in g?"));
        assert!(units_hint(UnitsKind::G, 96.2).unwrap().contains("m/s² already"));
        assert!(units_hint(UnitsKind::Counts, 0.01).unwrap().contains("counts per g"));
    }
}
