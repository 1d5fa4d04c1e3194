//! A virtual Xsens MTi on one end of a serial line (a pseudo-terminal pair): it answers
//! the configuration messages as the protocol says and streams MTData2 generated from a
//! recording (the simulator's, in the tests), optionally with damage — garbage, flipped
//! bits, truncated frames, a pause — so that the source and the wizard can be tested
//! without hardware. Device time runs `speed` times faster than the wall clock.

use std::io::{Read, Write};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use super::xbus::{self, Decoder, Mtdata2, OutputConfig, RawImu, did, mid};
use crate::calib::gravity::STANDARD_GRAVITY_MPS2;
use crate::calib::recording::Recording;

/// Damage put into the stream.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Faults {
    /// Every this many frames one is damaged (0: none), in turn with garbage before it,
    /// a flipped bit, and cut to half its length.
    pub every: usize,
    /// After this much device time the stream stops for `pause_s` of wall time; the samples
    /// of the pause are never sent (the packet counter shows the gap).
    pub pause_after_s: Option<f64>,
    pub pause_s: f64,
    /// Samples in this device-time span carry the StatusWord's clipping flags.
    pub clip_between_s: Option<(f64, f64)>,
}

/// How the virtual device behaves.
#[derive(Debug, Clone)]
pub struct VirtualMtiOptions {
    /// Acceleration (m/s²), rate of turn (rad/s) and, when present, temperature (°C).
    pub recording: Recording,
    pub speed: f64,
    pub faults: Faults,
    /// Send WakeUp when the line opens (a device powering up).
    pub wake_up: bool,
    /// Already measuring with `initial_config` when the line opens.
    pub start_measuring: bool,
    pub initial_config: OutputConfig,
    /// Answer SetOutputConfiguration with Error and this code.
    pub refuse_output_config: Option<u8>,
    /// Never answer anything.
    pub mute: bool,
    /// Restart after this much device time: back to `initial_config`, a WakeUp, measuring.
    pub restart_after_s: Option<f64>,
}

impl VirtualMtiOptions {
    pub fn new(recording: Recording) -> Self {
        Self {
            recording,
            speed: 1.0,
            faults: Faults::default(),
            wake_up: true,
            start_measuring: true,
            // As shipped: orientation and a few others at 100 Hz.
            initial_config: vec![
                (did::PACKET_COUNTER, 0xFFFF),
                (did::SAMPLE_TIME_FINE, 0xFFFF),
                (did::QUATERNION, 100),
                (did::STATUS_WORD, 0xFFFF),
            ],
            refuse_output_config: None,
            mute: false,
            restart_after_s: None,
        }
    }
}

/// What the virtual device did, for the tests to check.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct VirtualState {
    /// Message ids received, in order.
    pub received: Vec<u8>,
    pub config: OutputConfig,
    pub measuring: bool,
    /// MTData2 frames sent (damaged ones included).
    pub sent: u64,
    /// Samples skipped by the pause.
    pub paused_samples: u64,
    /// The recording has been streamed to its end.
    pub finished: bool,
}

/// A running virtual MTi; dropping it stops its thread.
pub struct VirtualMti {
    pub state: Arc<Mutex<VirtualState>>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl Drop for VirtualMti {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl VirtualMti {
    /// Open the device's end of the line at `path` and start answering on it.
    pub fn spawn(path: &Path, options: VirtualMtiOptions) -> Result<Self, String> {
        let port = serialport::new(path.to_string_lossy(), 115_200)
            .timeout(Duration::from_millis(2))
            .open()
            .map_err(|e| format!("{}: {e}", path.display()))?;
        let state = Arc::new(Mutex::new(VirtualState {
            config: options.initial_config.clone(),
            measuring: options.start_measuring,
            ..Default::default()
        }));
        let stop = Arc::new(AtomicBool::new(false));
        let (st, sp) = (state.clone(), stop.clone());
        let thread = std::thread::Builder::new()
            .name("virtual-mti".into())
            .spawn(move || run(port, options, st, sp))
            .map_err(|e| e.to_string())?;
        Ok(Self { state, stop, thread: Some(thread) })
    }

    /// The line closed (the thread has ended).
    pub fn is_stopped(&self) -> bool {
        self.thread.as_ref().is_none_or(|t| t.is_finished())
    }

    pub fn state(&self) -> VirtualState {
        self.state.lock().map(|s| s.clone()).unwrap_or_default()
    }
}

/// Rates the virtual device can produce: the divisors of 400 Hz (it sets the nearest below).
fn supported_rate(hz: u16) -> u16 {
    const RATES: [u16; 15] = [1, 2, 4, 5, 8, 10, 16, 20, 25, 40, 50, 80, 100, 200, 400];
    if hz == 0xFFFF {
        return hz;
    }
    RATES.iter().rev().find(|r| **r <= hz).copied().unwrap_or(1)
}

struct Stream {
    rate: f64,
    started: Instant,
    k: u64,
    pause_until: Option<Instant>,
    paused: bool,
}

impl Stream {
    /// Measuring from now at `rate` Hz.
    fn new(rate: f64) -> Self {
        Self { rate, started: Instant::now(), k: 0, pause_until: None, paused: false }
    }
}

fn run(
    mut port: Box<dyn serialport::SerialPort>,
    o: VirtualMtiOptions,
    state: Arc<Mutex<VirtualState>>,
    stop: Arc<AtomicBool>,
) {
    let mut decoder = Decoder::new();
    let mut buf = [0u8; 1024];
    let mut out: Vec<u8> = Vec::with_capacity(1 << 16);
    if o.wake_up && !o.mute {
        out.extend(xbus::frame(mid::WAKE_UP, &[]));
    }
    let rate_of = |c: &OutputConfig| {
        c.iter()
            .find(|(id, _)| matches!(id & 0xFFF0, did::ACCELERATION | did::RAW_ACC_GYR_MAG_TEMP | did::QUATERNION))
            .map(|(_, hz)| *hz as f64)
            .unwrap_or(100.0)
    };
    let mut stream = o.start_measuring.then(|| Stream::new(rate_of(&o.initial_config)));
    let mut config = o.initial_config.clone();
    let rec = &o.recording;
    let mut restarted = false;
    while !stop.load(Ordering::SeqCst) {
        match port.read(&mut buf) {
            Ok(0) => return,
            Ok(n) => {
                let mut requests: Vec<(u8, Vec<u8>)> = Vec::new();
                decoder.feed(&buf[..n], |f| requests.push((f.mid, f.data.to_vec())));
                for (m, data) in requests {
                    if let Ok(mut s) = state.lock() {
                        s.received.push(m);
                    }
                    if o.mute {
                        continue;
                    }
                    let reply = |d: &[u8]| xbus::frame(m.wrapping_add(1), d);
                    match m {
                        mid::GO_TO_CONFIG => {
                            stream = None;
                            out.extend(reply(&[]));
                        }
                        mid::GO_TO_MEASUREMENT => {
                            stream = Some(Stream::new(rate_of(&config)));
                            out.extend(reply(&[]));
                        }
                        mid::REQ_DID => out.extend(reply(&[0x03, 0x70, 0x03, 0xF8])),
                        mid::REQ_PRODUCT_CODE => out.extend(reply(b"MTi-300-2A5G4       ")),
                        mid::REQ_FW_REV => out.extend(reply(&[1, 8, 2, 0, 0, 0, 0x25, 0, 1, 0x15, 0x34])),
                        mid::SET_OUTPUT_CONFIGURATION if data.is_empty() => {
                            out.extend(reply(&xbus::encode_output_config(&config)))
                        }
                        mid::SET_OUTPUT_CONFIGURATION => match o.refuse_output_config {
                            Some(code) => out.extend(xbus::frame(mid::ERROR, &[code])),
                            None => match xbus::decode_output_config(&data) {
                                Some(c) => {
                                    config = c.into_iter().map(|(id, hz)| (id, supported_rate(hz))).collect();
                                    out.extend(reply(&xbus::encode_output_config(&config)));
                                }
                                None => out.extend(xbus::frame(mid::ERROR, &[0x04])),
                            },
                        },
                        mid::WAKE_UP_ACK => {}
                        _ => out.extend(xbus::frame(mid::ERROR, &[0x04])),
                    }
                }
            }
            Err(e) if matches!(e.kind(), std::io::ErrorKind::TimedOut | std::io::ErrorKind::WouldBlock) => {}
            Err(_) => return,
        }
        if !restarted
            && let (Some(after), Some(s)) = (o.restart_after_s, stream.as_ref())
            && s.k as f64 / s.rate >= after
        {
            restarted = true;
            config = o.initial_config.clone();
            out.extend(xbus::frame(mid::WAKE_UP, &[]));
            stream = Some(Stream::new(rate_of(&config)));
        }
        if let Some(s) = stream.as_mut() {
            let due = (s.started.elapsed().as_secs_f64() * s.rate * o.speed) as u64;
            while s.k < due {
                let t = s.k as f64 / s.rate;
                let idx = (t * rec.rate_hz).round() as usize;
                if idx >= rec.len() {
                    if let Ok(mut st) = state.lock() {
                        st.finished = true;
                    }
                    break;
                }
                if let Some(until) = s.pause_until {
                    if Instant::now() < until {
                        // Samples of the pause are lost; the counter moves on.
                        s.k += 1;
                        if let Ok(mut st) = state.lock() {
                            st.paused_samples += 1;
                        }
                        continue;
                    }
                    s.pause_until = None;
                }
                if !s.paused
                    && let Some(after) = o.faults.pause_after_s
                    && t >= after
                {
                    s.paused = true;
                    s.pause_until = Some(Instant::now() + Duration::from_secs_f64(o.faults.pause_s));
                    continue;
                }
                let f = sample_frame(rec, idx, s.k, t, &config, &o.faults);
                let every = o.faults.every;
                if every > 0 && s.k as usize % every == every - 1 {
                    match (s.k as usize / every) % 3 {
                        0 => {
                            out.extend([0x13, 0xFA, 0x00, 0xFA, 0xFF, 0x36]);
                            out.extend(&f);
                        }
                        1 => {
                            let mut bad = f.clone();
                            let at = bad.len() / 2;
                            bad[at] ^= 0x04;
                            out.extend(bad);
                        }
                        _ => out.extend(&f[..f.len() / 2]),
                    }
                } else {
                    out.extend(&f);
                }
                s.k += 1;
                if let Ok(mut st) = state.lock() {
                    st.sent += 1;
                }
            }
        }
        if let Ok(mut st) = state.lock() {
            st.config = config.clone();
            st.measuring = stream.is_some();
        }
        if !out.is_empty() {
            if port.write_all(&out).is_err() {
                return;
            }
            out.clear();
        }
    }
}

/// One MTData2 frame for sample `k` (recording index `idx`, device time `t`).
fn sample_frame(rec: &Recording, idx: usize, k: u64, t: f64, config: &OutputConfig, faults: &Faults) -> Vec<u8> {
    let acc = rec.acc[idx];
    let gyro = rec.gyro.as_ref().map(|g| g[idx]).unwrap_or([0.0; 3]);
    // A unit warming up: 31 °C rising 0.5 °C a minute, unless the recording says.
    let temp = rec.temp_c.as_ref().map(|c| c[idx]).unwrap_or(31.0 + 0.5 * t / 60.0);
    let clipped = faults.clip_between_s.is_some_and(|(a, b)| t >= a && t <= b);
    let mut m = Mtdata2::default();
    for (id, _) in config {
        match id & 0xFFF0 {
            // Counters start near their wrap, so that both wraps are exercised.
            did::PACKET_COUNTER => m.packet_counter = Some((k as u16).wrapping_add(65_000)),
            did::SAMPLE_TIME_FINE => {
                m.sample_time_fine = Some(((t * 10_000.0).round() as u64 as u32).wrapping_add(u32::MAX - 30_000))
            }
            did::ACCELERATION => m.acc = Some(acc),
            did::RATE_OF_TURN => m.gyro = Some(gyro),
            did::TEMPERATURE => m.temp_c = Some(temp),
            // The recording's field (µT) in the device's units, normalised to 50 µT; a
            // recording without one: a 48 µT field dipping 64°, seen by a hand that never
            // turns about the vertical.
            did::MAGNETIC_FIELD => {
                let field = rec.mag.as_ref().and_then(|v| v.get(idx)).copied().unwrap_or_else(|| held_field(acc));
                m.mag = Some(field.map(|x| x / 50.0));
            }
            did::STATUS_WORD => m.status = Some(0x0000_0003 | if clipped { 1 << 9 | 1 << 19 } else { 0 }),
            did::RAW_ACC_GYR_MAG_TEMP => {
                // Nominal raw scales: 4096 counts per g, 2000 counts per rad/s, zero at 32768.
                let c = |v: f64, k: f64| (32768.0 + v * k).round().clamp(0.0, 65535.0) as u16;
                let ka = 4096.0 / STANDARD_GRAVITY_MPS2;
                m.raw = Some(RawImu {
                    acc: acc.map(|a| c(a, ka)),
                    gyro: gyro.map(|g| c(g, 2000.0)),
                    mag: [32768; 3],
                    temp_raw: (temp * 256.0).round() as i16,
                });
            }
            _ => {}
        }
    }
    xbus::frame(mid::MTDATA2, &m.payload())
}

/// The field (µT, body frame) of an IMU whose up direction is along the reading `acc`, turned
/// there from lying flat by the smallest rotation (no turn about the vertical).
fn held_field(acc: [f64; 3]) -> [f64; 3] {
    let world = crate::calib::simulate::MagSim::field(48.0, 64.0);
    let u = nalgebra::Vector3::from(acc).try_normalize(1e-12).unwrap_or_else(nalgebra::Vector3::z);
    let r = nalgebra::Rotation3::rotation_between(&nalgebra::Vector3::z(), &u)
        .unwrap_or_else(|| nalgebra::Rotation3::from_axis_angle(&nalgebra::Vector3::x_axis(), std::f64::consts::PI));
    let b = r * nalgebra::Vector3::from(world);
    [b.x, b.y, b.z]
}
