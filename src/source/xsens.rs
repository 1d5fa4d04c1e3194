//! An Xsens MTi as a live source: the configuration exchange over XBus, the MTData2
//! stream turned into samples on the device's own time line, and the device put back as
//! it was found when the session ends.
//!
//! On connecting, Plumb sends GoToConfig, asks for the device id, product code, firmware
//! and the output configuration in force (kept to restore it), sets its own (unless
//! `keep`) and sends GoToMeasurement; every step waits for its reply with a timeout and
//! fails in words when the device sends Error or nothing. A WakeUp (the device powering
//! up) is answered and the configuration done again.
//!
//! Units: `calibrated` output is the device's own calibrated acceleration (m/s²) and rate
//! of turn (rad/s) in its sensor frame, temperature in °C. `raw` output is the
//! uncalibrated 16-bit counts (RawAccGyrMagTemp): acceleration converted as
//! (count − 32768) · g / counts-per-g (a nominal factor: the fit finds the real scale and
//! bias), the rate of turn kept in counts, the temperature count in 1/256 °C.
//! Time: SampleTimeFine (10 kHz ticks, unwrapped at 2³²) when the device sends it, else
//! the sample count at the rate in force.

use std::io::{Read, Write};
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};

use super::line::LiveUnits;
use super::sample::TimedSample;
use super::xbus::{self, Decoder, Frame, Mtdata2, OutputConfig, did, mid};

/// The count of an unsigned 16-bit raw output at zero input.
pub const RAW_ZERO: f64 = 32768.0;

/// What to ask the device for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
pub enum XsensOutput {
    /// Calibrated acceleration, rate of turn, temperature, counter, time and status.
    #[default]
    Calibrated,
    /// The uncalibrated counts (RawAccGyrMagTemp), for a lab's own calibration.
    Raw,
    /// Change nothing: decode what the device already sends.
    Keep,
}

impl XsensOutput {
    pub const ALL: [XsensOutput; 3] = [XsensOutput::Calibrated, XsensOutput::Raw, XsensOutput::Keep];

    pub fn label(self) -> &'static str {
        match self {
            XsensOutput::Calibrated => "calibrated",
            XsensOutput::Raw => "raw counts",
            XsensOutput::Keep => "keep as it is",
        }
    }
}

/// How to run an Xsens MTi.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct XsensOptions {
    pub output: XsensOutput,
    /// Output rate asked for, Hz.
    pub rate_hz: u16,
    /// Nominal counts per g of the raw accelerometer (raw output only).
    pub raw_counts_per_g: f64,
    /// How long each configuration step waits for its reply.
    pub reply_timeout_ms: u64,
}

impl Default for XsensOptions {
    fn default() -> Self {
        Self { output: XsensOutput::Calibrated, rate_hz: 100, raw_counts_per_g: 4096.0, reply_timeout_ms: 1000 }
    }
}

impl XsensOptions {
    /// The output configuration Plumb sets (`None` for keep).
    pub fn wanted(&self) -> Option<OutputConfig> {
        let r = self.rate_hz;
        match self.output {
            XsensOutput::Calibrated => Some(vec![
                (did::PACKET_COUNTER, 0xFFFF),
                (did::SAMPLE_TIME_FINE, 0xFFFF),
                (did::ACCELERATION, r),
                (did::RATE_OF_TURN, r),
                (did::TEMPERATURE, r),
                (did::MAGNETIC_FIELD, r),
                (did::STATUS_WORD, 0xFFFF),
            ]),
            // The raw output cannot be combined with others: it is timed by the rate.
            XsensOutput::Raw => Some(vec![(did::RAW_ACC_GYR_MAG_TEMP, r)]),
            XsensOutput::Keep => None,
        }
    }

    /// The accelerometer's units as the device sends them in this output: m/s², or the
    /// raw unsigned counts with their nominal scale and zero at 32768.
    pub fn acc_units(&self) -> LiveUnits {
        match self.output {
            XsensOutput::Raw => LiveUnits::Counts { per_g: self.raw_counts_per_g, zero: RAW_ZERO },
            _ => LiveUnits::Mps2,
        }
    }

    /// The gyroscope's units in this output.
    pub fn gyro_units(&self) -> crate::calib::recording::GyroUnits {
        match self.output {
            XsensOutput::Raw => crate::calib::recording::GyroUnits::Raw,
            _ => crate::calib::recording::GyroUnits::Rad,
        }
    }
}

/// What the device panel shows about an MTi.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct XsensInfo {
    pub device_id: Option<String>,
    pub product_code: Option<String>,
    pub firmware: Option<String>,
    /// The output configuration in force, in words, and as one line per rate.
    pub output: Option<String>,
    pub output_by_rate: Vec<String>,
    /// The rate of the acceleration (or raw) output in force, Hz.
    pub rate_hz: Option<f64>,
    pub frames: u64,
    pub bad_frames: u64,
    pub skipped_bytes: u64,
    /// Samples the PacketCounter says never arrived.
    pub dropped_samples: u64,
    /// Samples the StatusWord flags as clipped (never averaged into a pose).
    pub clipped_samples: u64,
    /// MTData2 messages without acceleration (nothing to calibrate from).
    pub without_acc: u64,
    /// Last temperature, °C, and the first of this connection.
    pub temp_c: Option<f64>,
    pub temp_start_c: Option<f64>,
    /// Things worth saying (a rate the baud rate cannot carry, …).
    pub warnings: Vec<String>,
    /// How the device was left when the session ended.
    pub restored: Option<String>,
}

/// A port to talk to: a serial port in use, anything that reads with a timeout in tests.
pub trait Port: Read + Write {}
impl<T: Read + Write> Port for T {}

/// The state of one MTi across reconnections.
pub struct XsensSession {
    pub options: XsensOptions,
    pub info: XsensInfo,
    pub decoder: Decoder,
    /// The configuration found on the first connection, to put back at the end.
    found: Option<OutputConfig>,
    /// Plumb changed the output configuration (so it must restore it).
    changed: bool,
    last_stf: Option<u32>,
    last_pc: Option<u16>,
    ticks: u64,
    /// Time of the last sample, s, and the time line's offset for a new connection.
    last_t: Option<f64>,
    base_t: f64,
    /// Samples since this connection's first (for the count-timed raw output).
    n: u64,
    /// The device sent WakeUp mid-stream (it restarted): it must be configured again.
    pub woke: bool,
}

pub(crate) fn read_some(port: &mut dyn Port, buf: &mut [u8]) -> Result<usize, String> {
    match port.read(buf) {
        Ok(0) => Err("the port was closed".into()),
        Ok(n) => Ok(n),
        Err(e)
            if matches!(
                e.kind(),
                std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut | std::io::ErrorKind::Interrupted
            ) =>
        {
            Ok(0)
        }
        Err(e) => Err(format!("the connection was lost: {e}")),
    }
}

fn name_of(m: u8) -> &'static str {
    match m {
        mid::GO_TO_CONFIG => "GoToConfig",
        mid::GO_TO_MEASUREMENT => "GoToMeasurement",
        mid::REQ_DID => "ReqDID",
        mid::REQ_PRODUCT_CODE => "ReqProductCode",
        mid::REQ_FW_REV => "ReqFWRev",
        mid::SET_OUTPUT_CONFIGURATION => "SetOutputConfiguration",
        _ => "a request",
    }
}

impl XsensSession {
    pub fn new(options: XsensOptions) -> Self {
        Self {
            options,
            info: XsensInfo::default(),
            decoder: Decoder::new(),
            found: None,
            changed: false,
            last_stf: None,
            last_pc: None,
            ticks: 0,
            last_t: None,
            base_t: 0.0,
            n: 0,
            woke: false,
        }
    }

    /// Send `m` with `data` and wait for the reply `m + 1` (its payload); WakeUps are
    /// answered, measurement frames arriving meanwhile are set aside.
    fn ask(&mut self, port: &mut dyn Port, m: u8, data: &[u8]) -> Result<Vec<u8>, String> {
        let timeout = Duration::from_millis(self.options.reply_timeout_ms);
        let mut buf = [0u8; 4096];
        // A device streaming fast may miss the first GoToConfig: it is sent up to three times.
        let tries = if m == mid::GO_TO_CONFIG { 3 } else { 1 };
        for _ in 0..tries {
            port.write_all(&xbus::frame(m, data)).map_err(|e| format!("cannot write to the port: {e}"))?;
            let _ = port.flush();
            let end = Instant::now() + timeout;
            while Instant::now() < end {
                let n = read_some(port, &mut buf)?;
                let mut reply: Option<Result<Vec<u8>, String>> = None;
                let mut wake = false;
                self.decoder.feed(&buf[..n], |f: Frame<'_>| {
                    if reply.is_some() {
                        return;
                    }
                    if f.mid == m.wrapping_add(1) {
                        reply = Some(Ok(f.data.to_vec()));
                    } else if f.mid == mid::ERROR {
                        reply =
                            Some(Err(format!("the device refused {}: {}", name_of(m), xbus::error_in_words(f.data))));
                    } else if f.mid == mid::WAKE_UP {
                        wake = true;
                    }
                });
                if wake {
                    let _ = port.write_all(&xbus::frame(mid::WAKE_UP_ACK, &[]));
                }
                if let Some(r) = reply {
                    return r;
                }
            }
        }
        Err(format!(
            "the device did not answer {} within {} ms: is it an Xsens MTi, at this baud rate, and powered?",
            name_of(m),
            timeout.as_millis()
        ))
    }

    /// The configuration exchange of a (re)connection; ends in measurement mode.
    pub fn configure(&mut self, port: &mut dyn Port, baud: u32) -> Result<(), String> {
        self.ask(port, mid::GO_TO_CONFIG, &[])?;
        let id = self.ask(port, mid::REQ_DID, &[])?;
        self.info.device_id = xbus::describe_device_id(&id);
        // Product code and firmware are for the panel: a device that does not say them is still usable.
        self.info.product_code =
            self.ask(port, mid::REQ_PRODUCT_CODE, &[]).ok().map(|d| xbus::describe_product_code(&d));
        self.info.firmware = self.ask(port, mid::REQ_FW_REV, &[]).ok().and_then(|d| xbus::describe_firmware(&d));
        let current = self.ask(port, mid::SET_OUTPUT_CONFIGURATION, &[])?;
        let current = xbus::decode_output_config(&current)
            .ok_or_else(|| "the device's output configuration does not decode".to_string())?;
        if self.found.is_none() {
            self.found = Some(current.clone());
        }
        let in_force = match self.options.wanted() {
            Some(w) if w != current => {
                let set = self.ask(port, mid::SET_OUTPUT_CONFIGURATION, &xbus::encode_output_config(&w))?;
                self.changed = true;
                xbus::decode_output_config(&set).unwrap_or(w)
            }
            _ => current,
        };
        self.set_in_force(&in_force, baud);
        self.ask(port, mid::GO_TO_MEASUREMENT, &[])?;
        // A new connection starts its own counters; the time line carries on.
        self.last_stf = None;
        self.last_pc = None;
        self.n = 0;
        self.base_t = self.last_t.map_or(0.0, |t| t + 1.0 / self.info.rate_hz.unwrap_or(100.0));
        Ok(())
    }

    fn set_in_force(&mut self, config: &[(u16, u16)], baud: u32) {
        self.info.output = Some(xbus::describe_output_config(config));
        self.info.output_by_rate = xbus::output_config_by_rate(config);
        let rate = config
            .iter()
            .find(|(id, _)| matches!(id & 0xFFF0, did::ACCELERATION | did::RAW_ACC_GYR_MAG_TEMP))
            .map(|(_, hz)| *hz);
        self.info.rate_hz = rate.filter(|r| *r != 0xFFFF && *r != 0).map(f64::from);
        self.info.warnings.clear();
        if rate.is_none() {
            self.info
                .warnings
                .push("the device is set to send no acceleration: choose the calibrated or raw output".to_string());
        }
        if let Some(r) = self.info.rate_hz {
            // Bytes per frame: header, checksum and each item's id, size and value.
            let bytes: usize = 5 + config
                .iter()
                .map(|(id, _)| {
                    3 + match id & 0xFFF0 {
                        did::PACKET_COUNTER => 2,
                        did::ACCELERATION | did::RATE_OF_TURN | did::MAGNETIC_FIELD | did::DELTA_V => 12,
                        did::QUATERNION | did::DELTA_Q => 16,
                        did::RAW_ACC_GYR_MAG_TEMP => 20,
                        _ => 4,
                    }
                })
                .sum::<usize>();
            let capacity = baud as f64 / 10.0 / bytes as f64;
            if r > capacity {
                self.info.warnings.push(format!(
                    "{r:.0} Hz of {bytes}-byte frames needs {:.0} baud; at {baud} baud at most {capacity:.0} Hz arrive: raise the baud rate",
                    r * bytes as f64 * 10.0
                ));
            }
        }
    }

    /// A decoded frame of the stream: a sample, or `None` (a reply, a status, …).
    pub fn frame(&mut self, f: Frame<'_>, port: &mut dyn Port) -> Option<TimedSample> {
        match f.mid {
            mid::MTDATA2 => {
                let m = Mtdata2::parse(f.data).ok()?;
                self.sample(&m)
            }
            mid::WAKE_UP => {
                let _ = port.write_all(&xbus::frame(mid::WAKE_UP_ACK, &[]));
                self.woke = true;
                None
            }
            mid::ERROR => {
                // Each error once: a device repeating one must not grow the list.
                let said = format!("the device sent {}", xbus::error_in_words(f.data));
                if !self.info.warnings.contains(&said) {
                    self.info.warnings.push(said);
                }
                None
            }
            _ => None,
        }
    }

    /// One MTData2 message as a sample on the time line.
    pub fn sample(&mut self, m: &Mtdata2) -> Option<TimedSample> {
        if let Some(pc) = m.packet_counter {
            if let Some(last) = self.last_pc {
                let step = pc.wrapping_sub(last);
                if step > 1 && step < 0x8000 {
                    self.info.dropped_samples += (step - 1) as u64;
                }
            }
            self.last_pc = Some(pc);
        }
        let temp = m.temp_c.or(m.raw.map(|r| r.temp_c()));
        if let Some(t) = temp {
            self.info.temp_c = Some(t);
            self.info.temp_start_c.get_or_insert(t);
        }
        let (acc, gyro) = match (m.acc, m.raw) {
            (Some(a), _) => (a, m.gyro),
            (None, Some(r)) => {
                let units = self.options.acc_units();
                (r.acc.map(|c| units.to_mps2(c as f64)), Some(r.gyro.map(f64::from)))
            }
            (None, None) => {
                self.info.without_acc += 1;
                return None;
            }
        };
        let t = match m.sample_time_fine {
            Some(stf) => {
                if let Some(last) = self.last_stf {
                    self.ticks += stf.wrapping_sub(last) as u64;
                } else {
                    self.ticks = 0;
                }
                self.last_stf = Some(stf);
                self.base_t + self.ticks as f64 / 10_000.0
            }
            None => self.base_t + self.n as f64 / self.info.rate_hz.unwrap_or(100.0),
        };
        self.n += 1;
        self.last_t = Some(t);
        let clipped = m.clipped();
        if clipped {
            self.info.clipped_samples += 1;
        }
        Some(TimedSample { t_s: t, acc_mps2: acc, gyro, mag: m.mag, temp_c: temp, clipped })
    }

    /// The decoder's counts into the panel's figures.
    pub fn sync_counts(&mut self) {
        let s = self.decoder.stats;
        self.info.frames = s.frames;
        self.info.bad_frames = s.bad_frames();
        self.info.skipped_bytes = s.skipped_bytes;
    }

    /// Put the device back as it was found (when Plumb changed it) and back to measuring.
    pub fn restore(&mut self, port: &mut dyn Port) {
        let Some(found) = self.found.clone().filter(|_| self.changed) else {
            self.info.restored = Some("the device's configuration was not changed".into());
            return;
        };
        let result = (|| {
            self.ask(port, mid::GO_TO_CONFIG, &[])?;
            self.ask(port, mid::SET_OUTPUT_CONFIGURATION, &xbus::encode_output_config(&found))?;
            self.ask(port, mid::GO_TO_MEASUREMENT, &[])?;
            Ok::<(), String>(())
        })();
        self.info.restored = Some(match result {
            Ok(()) => format!(
                "the device's output configuration was put back as found ({})",
                xbus::describe_output_config(&found)
            ),
            Err(e) => format!("could not put the device back as found: {e}"),
        });
    }
}
