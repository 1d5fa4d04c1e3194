//! A live source on its own named thread: it reads bytes (serial port, UDP, TCP), replays
//! a recording or plays a simulated session, turns them into samples with the line
//! protocol, optionally records them to a file as they arrive, and hands them over a
//! bounded channel. A lost connection is retried with backoff (0.2 s doubling to 5 s) and
//! reported; while the consumer is behind, samples wait up to [`MAX_PENDING`] and the
//! oldest beyond that are dropped and counted, so memory never grows without limit.

use std::io::{BufRead, Read, Write};
use std::net::{TcpStream, UdpSocket};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crossbeam_channel::{Receiver, Sender, bounded};

use super::line::{LineConfig, LineParser, LineStats, LiveSample, LiveUnits, MAX_LIVE_LINE};
pub use super::sample::TimedSample;
use super::spec::SourceSpec;

impl TimedSample {
    /// A line-protocol sample at time `t_s`.
    fn from_line(s: &LiveSample, t_s: f64) -> Self {
        Self { gyro: s.gyro, mag: s.mag, ..Self::acc(t_s, s.acc_mps2) }
    }
}

/// The channels a source delivers besides acceleration.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Channels {
    pub gyro: bool,
    /// The gyroscope's units, when the source states them.
    pub gyro_units: Option<crate::calib::recording::GyroUnits>,
    pub temp: bool,
    pub mag: bool,
    /// The magnetometer's units, when the source states them.
    pub mag_units: Option<crate::calib::mag::MagUnits>,
}

/// What the source reports besides samples.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Status {
    pub connected: bool,
    pub line: LineStats,
    pub preview: Vec<String>,
    /// Samples dropped because the consumer was behind by more than [`MAX_PENDING`].
    pub dropped_samples: u64,
    pub reconnects: u64,
    pub last_error: Option<String>,
    /// Samples per second over the last second (wall clock).
    pub rate_hz: f64,
    /// Samples written to the recording file.
    pub recorded: u64,
    /// A replay or simulated session reached its end (no reconnection follows).
    pub finished: bool,
    /// The address a UDP source listens on (its port when it was asked for port 0).
    pub listening: Option<std::net::SocketAddr>,
    /// An Xsens MTi's identity, output and counts.
    pub xsens: Option<super::xsens::XsensInfo>,
    /// The units of the samples' angular rate, when the source has a gyroscope.
    pub gyro_units: Option<crate::calib::recording::GyroUnits>,
    /// The units of the samples' magnetic field, when the source states them.
    pub mag_units: Option<crate::calib::mag::MagUnits>,
}

/// How to run a source.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SourceOptions {
    pub line: LineConfig,
    /// Record every sample (time and m/s²) to this CSV file as it arrives.
    pub record_to: Option<PathBuf>,
    /// How to set up an Xsens MTi (`xsens:` sources only).
    pub xsens: super::xsens::XsensOptions,
}

impl From<LineConfig> for SourceOptions {
    fn from(line: LineConfig) -> Self {
        Self { line, ..Default::default() }
    }
}

/// A source that could not be opened, or its recording file not created, in words.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{source_text}: {why}")]
pub struct OpenError {
    pub source_text: String,
    pub why: String,
    /// The source was fine; the recording file could not be created.
    pub recording: bool,
}

/// A running source; dropping it stops and joins the thread.
pub struct SourceHandle {
    pub samples: Receiver<Vec<TimedSample>>,
    pub status: Arc<Mutex<Status>>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl SourceHandle {
    /// A copy of the current status.
    pub fn status(&self) -> Status {
        self.status.lock().map(|s| s.clone()).unwrap_or_default()
    }
}

impl Drop for SourceHandle {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

enum Conn {
    Serial(Box<dyn serialport::SerialPort>),
    Udp(UdpSocket),
    Tcp(TcpStream),
}

const POLL: Duration = Duration::from_millis(100);
/// A connection that delivers nothing this long counts as lost until data returns.
pub const SILENT: Duration = Duration::from_secs(2);
/// Longest a paused stream keeps samples waiting for their time unit (see
/// [`LineParser::release`]).
const HOLD_AT_MOST: Duration = Duration::from_millis(300);

/// Samples held for a consumer that is behind (≈ 65 s at 1 kHz, 2 MB).
pub const MAX_PENDING: usize = 65_536;

fn describe_serial(path: &str, e: &serialport::Error) -> String {
    use serialport::ErrorKind;
    match e.kind() {
        ErrorKind::NoDevice => format!("no such serial port {path} (is the board plugged in?)"),
        ErrorKind::Io(std::io::ErrorKind::NotFound) => format!("no such serial port {path} (is the board plugged in?)"),
        ErrorKind::Io(std::io::ErrorKind::PermissionDenied) => {
            format!("not permitted to open {path} (add your user to the dialout group)")
        }
        _ if e.description.contains("busy") || e.description.contains("Resource busy") => {
            format!("{path} is busy: another program has it open")
        }
        _ => format!("cannot open {path}: {}", e.description),
    }
}

fn connect(spec: &SourceSpec) -> Result<Conn, String> {
    match spec {
        SourceSpec::Serial { path, baud } | SourceSpec::Xsens { path, baud } => {
            serialport::new(path, *baud).timeout(POLL).open().map(Conn::Serial).map_err(|e| describe_serial(path, &e))
        }
        SourceSpec::Udp { bind } => {
            let s = UdpSocket::bind(bind).map_err(|e| format!("cannot listen on UDP {bind}: {e}"))?;
            s.set_read_timeout(Some(POLL)).map_err(|e| e.to_string())?;
            Ok(Conn::Udp(s))
        }
        SourceSpec::Tcp { connect } => {
            let s = TcpStream::connect_timeout(connect, Duration::from_secs(2))
                .map_err(|e| format!("cannot connect to TCP {connect}: {e}"))?;
            s.set_read_timeout(Some(POLL)).map_err(|e| e.to_string())?;
            Ok(Conn::Tcp(s))
        }
        SourceSpec::Sim | SourceSpec::Replay { .. } => Err("not a byte stream".into()),
    }
}

/// Read once; `Ok(None)` on a timeout, `Err` when the connection is lost.
fn read(conn: &mut Conn, buf: &mut [u8]) -> Result<Option<usize>, String> {
    let r = match conn {
        Conn::Serial(p) => p.read(buf),
        Conn::Udp(s) => s.recv(buf),
        Conn::Tcp(s) => s.read(buf),
    };
    match r {
        Ok(0) if !matches!(conn, Conn::Udp(_)) => Err("the connection was closed".into()),
        Ok(n) => Ok(Some(n)),
        Err(e)
            if matches!(
                e.kind(),
                std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut | std::io::ErrorKind::Interrupted
            ) =>
        {
            Ok(None)
        }
        Err(e) => Err(format!("the connection was lost: {e}")),
    }
}

/// Sample rate assumed for a replayed file without a time column, Hz.
pub const REPLAY_RATE_WITHOUT_TIME_HZ: f64 = 100.0;

/// Writes samples to a CSV file that `plumb calibrate` reads: a comment line with the
/// source and units, `t,ax,ay,az` (and `gx,gy,gz`, `temp` when the source has them), then
/// one line per sample (s, m/s², the gyroscope's stated units, °C; a missing value is an
/// empty field). Flushed at least twice a second, so a crash loses at most the last half
/// second.
pub struct Recorder {
    path: PathBuf,
    out: std::io::BufWriter<std::fs::File>,
    last_flush: Instant,
    channels: Channels,
    /// The header waits for the first sample (a line stream shows its columns only then):
    /// the source and the device's units it will name.
    pending_header: Option<(String, LiveUnits)>,
    /// A raw-count stream is written in counts again.
    counts: Option<LiveUnits>,
    pub written: u64,
}

impl Recorder {
    /// Create (or replace) the file and write its header; with `from_first_sample` the
    /// gyroscope and temperature columns are those of the first sample, and the header waits
    /// for it.
    pub fn create(
        path: &Path,
        spec: &SourceSpec,
        units: LiveUnits,
        channels: Channels,
        from_first_sample: bool,
    ) -> Result<Self, String> {
        let fail = |e: std::io::Error| format!("{}: cannot write the recording: {e}", path.display());
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(fail)?;
        }
        let out = std::io::BufWriter::new(std::fs::File::create(path).map_err(fail)?);
        let mut r = Self {
            path: path.to_path_buf(),
            out,
            last_flush: Instant::now(),
            channels,
            pending_header: Some((spec.to_string(), units)),
            counts: matches!(units, LiveUnits::Counts { .. }).then_some(units),
            written: 0,
        };
        if !from_first_sample {
            r.write_header()?;
        }
        Ok(r)
    }

    fn write_header(&mut self) -> Result<(), String> {
        let Some((spec, units)) = self.pending_header.take() else { return Ok(()) };
        let c = self.channels;
        let mut said = match units {
            // The counts as the device sent them (remapped), so the file reads as raw counts.
            LiveUnits::Counts { .. } => {
                format!("# plumb record; source: {spec}; acceleration in {units} (axes as remapped)")
            }
            _ => format!("# plumb record; source: {spec}; acceleration in m/s^2 (device units: {units})"),
        };
        let mut columns = String::from("t,ax,ay,az");
        if c.gyro {
            // The words the reader looks for to know the gyroscope's units.
            said += &match c.gyro_units {
                Some(g) => format!("; angular rate in {}", g.label()),
                None => "; angular rate as sent (units not stated)".to_string(),
            };
            columns += ",gx,gy,gz";
        }
        if c.temp {
            said += "; temperature in °C";
            columns += ",temp";
        }
        if c.mag {
            said += &match c.mag_units {
                Some(u) => format!("; magnetic field in {}", u.label()),
                None => "; magnetic field as sent (units not stated)".to_string(),
            };
            columns += ",mx,my,mz";
        }
        said += "; time in s";
        writeln!(self.out, "{said}").and_then(|_| writeln!(self.out, "{columns}")).map_err(|e| self.error(e))
    }

    /// Append samples.
    pub fn write(&mut self, samples: &[TimedSample]) -> Result<(), String> {
        if self.pending_header.is_some()
            && let Some(first) = samples.first()
        {
            self.channels.gyro |= first.gyro.is_some();
            self.channels.temp |= first.temp_c.is_some();
            self.channels.mag |= first.mag.is_some();
            self.write_header()?;
        }
        for s in samples {
            let [x, y, z] = match self.counts {
                Some(u) => s.acc_mps2.map(|a| u.from_mps2(a)),
                None => s.acc_mps2,
            };
            write!(self.out, "{:.6},{x},{y},{z}", s.t_s).map_err(|e| self.error(e))?;
            if self.channels.gyro {
                match s.gyro {
                    Some([a, b, c]) => write!(self.out, ",{a},{b},{c}"),
                    None => write!(self.out, ",,,"),
                }
                .map_err(|e| self.error(e))?;
            }
            if self.channels.temp {
                match s.temp_c {
                    Some(t) => write!(self.out, ",{t}"),
                    None => write!(self.out, ","),
                }
                .map_err(|e| self.error(e))?;
            }
            if self.channels.mag {
                match s.mag {
                    Some([a, b, c]) => write!(self.out, ",{a},{b},{c}"),
                    None => write!(self.out, ",,,"),
                }
                .map_err(|e| self.error(e))?;
            }
            writeln!(self.out).map_err(|e| self.error(e))?;
        }
        self.written += samples.len() as u64;
        if self.last_flush.elapsed() >= Duration::from_millis(500) {
            self.flush()?;
        }
        Ok(())
    }

    /// Push everything to the file (with its header, samples or not).
    pub fn flush(&mut self) -> Result<(), String> {
        self.write_header()?;
        self.last_flush = Instant::now();
        self.out.flush().map_err(|e| self.error(e))
    }

    fn error(&self, e: std::io::Error) -> String {
        format!("{}: recording stopped: {e}", self.path.display())
    }
}

/// Where a running source's samples go: the recorder, the pending queue, the channel,
/// and the once-a-second status figures.
struct Outlet {
    tx: Sender<Vec<TimedSample>>,
    status: Arc<Mutex<Status>>,
    pending: Vec<TimedSample>,
    recorder: Option<Recorder>,
    window: (Instant, u64),
}

impl Outlet {
    fn update(&self, f: impl FnOnce(&mut Status)) {
        if let Ok(mut s) = self.status.lock() {
            f(&mut s);
        }
    }

    fn push(&mut self, samples: impl IntoIterator<Item = TimedSample>) {
        let from = self.pending.len();
        self.pending.extend(samples);
        let new = &self.pending[from..];
        self.window.1 += new.len() as u64;
        if let Some(r) = self.recorder.as_mut()
            && let Err(e) = r.write(new)
        {
            self.recorder = None;
            self.update(|s| s.last_error = Some(e));
        }
    }

    /// Hand over what is pending; while the consumer is behind keep at most MAX_PENDING
    /// samples (the oldest are dropped and counted). `false` once the consumer is gone.
    fn hand_over(&mut self) -> bool {
        if self.pending.is_empty() {
            return true;
        }
        match self.tx.try_send(std::mem::take(&mut self.pending)) {
            Ok(()) => true,
            Err(crossbeam_channel::TrySendError::Full(back)) => {
                self.pending = back;
                if self.pending.len() > MAX_PENDING {
                    let excess = self.pending.len() - MAX_PENDING;
                    self.pending.drain(..excess);
                    self.update(|s| s.dropped_samples += excess as u64);
                }
                true
            }
            Err(crossbeam_channel::TrySendError::Disconnected(_)) => false,
        }
    }

    /// Once a second: the rate and the parser's figures.
    fn figures(&mut self, parser: Option<&LineParser>, force: bool) {
        let elapsed = self.window.0.elapsed().as_secs_f64();
        if elapsed < 1.0 && !force {
            return;
        }
        let rate = if elapsed > 0.0 { self.window.1 as f64 / elapsed } else { 0.0 };
        if elapsed >= 1.0 {
            self.window = (Instant::now(), 0);
        }
        let lines = parser.map(|p| (p.stats.clone(), p.preview()));
        let recorded = self.recorder.as_ref().map(|r| r.written);
        self.update(|s| {
            if elapsed >= 1.0 {
                s.rate_hz = rate;
            }
            if let Some((line, preview)) = lines {
                if line.last_error.is_some() && s.connected {
                    s.last_error = line.last_error.clone();
                }
                s.line = line;
                s.preview = preview;
            }
            if let Some(n) = recorded {
                s.recorded = n;
            }
        });
    }

    fn finish(&mut self, parser: Option<&LineParser>) {
        if let Some(r) = self.recorder.as_mut()
            && let Err(e) = r.flush()
        {
            self.update(|s| s.last_error = Some(e));
        }
        self.figures(parser, true);
    }
}

/// Open a source and start its thread `plumb-source`: a byte stream (serial, UDP, TCP),
/// a recording replayed at its own pace times `speed`, or a simulated 30-pose session.
pub fn open(spec: &SourceSpec, options: SourceOptions) -> Result<SourceHandle, OpenError> {
    let text = spec.to_string();
    let fail = |why: String| OpenError { source_text: text.clone(), why, recording: false };
    let input = match spec {
        SourceSpec::Replay { path, speed } => {
            let f = std::fs::File::open(path).map_err(|e| fail(format!("cannot open {}: {e}", path.display())))?;
            Input::Replay(std::io::BufReader::new(f), *speed)
        }
        SourceSpec::Sim => Input::Sim,
        _ => Input::Bytes(connect(spec).map_err(fail)?),
    };
    let channels = match spec {
        SourceSpec::Xsens { .. } => Channels {
            gyro: true,
            gyro_units: Some(options.xsens.gyro_units()),
            temp: true,
            // MagneticField is in the device's arbitrary units (about 1 where it was calibrated).
            mag: options.xsens.output == super::xsens::XsensOutput::Calibrated,
            mag_units: Some(crate::calib::mag::MagUnits::Raw),
        },
        // The simulated session's gyroscope is in rad/s.
        SourceSpec::Sim => Channels { gyro_units: Some(crate::calib::recording::GyroUnits::Rad), ..Default::default() },
        _ => Channels { gyro_units: options.line.stated_gyro_units(), ..Default::default() },
    };
    // A line stream's columns show in its first sample; an MTi's are set when it opens.
    let from_first_sample = !matches!(spec, SourceSpec::Xsens { .. });
    let units = match spec {
        SourceSpec::Xsens { .. } => options.xsens.acc_units(),
        _ => options.line.units,
    };
    let recorder = match &options.record_to {
        Some(p) => Some(Recorder::create(p, spec, units, channels, from_first_sample).map_err(|why| OpenError {
            source_text: text.clone(),
            why,
            recording: true,
        })?),
        None => None,
    };
    let (tx, rx) = bounded::<Vec<TimedSample>>(64);
    let listening = match &input {
        Input::Bytes(Conn::Udp(sock)) => sock.local_addr().ok(),
        _ => None,
    };
    let status = Arc::new(Mutex::new(Status {
        connected: true,
        listening,
        gyro_units: channels.gyro_units,
        mag_units: channels.mag_units,
        ..Default::default()
    }));
    let stop = Arc::new(AtomicBool::new(false));
    let outlet = Outlet { tx, status: status.clone(), pending: Vec::new(), recorder, window: (Instant::now(), 0) };
    let (sp, spec2, line, xsens) = (stop.clone(), spec.clone(), options.line, options.xsens);
    let thread = std::thread::Builder::new()
        .name("plumb-source".into())
        .spawn(move || match input {
            Input::Bytes(Conn::Serial(port)) if matches!(spec2, SourceSpec::Xsens { .. }) => {
                run_xsens(spec2, port, xsens, outlet, sp)
            }
            Input::Bytes(first) => run_bytes(spec2, first, line, outlet, sp),
            Input::Replay(reader, speed) => run_replay(reader, speed, line, outlet, sp),
            Input::Sim => run_sim(outlet, sp),
        })
        .map_err(|e| fail(format!("cannot start the source thread: {e}")))?;
    Ok(SourceHandle { samples: rx, status, stop, thread: Some(thread) })
}

enum Input {
    Bytes(Conn),
    Replay(std::io::BufReader<std::fs::File>, f64),
    Sim,
}

fn run_bytes(spec: SourceSpec, first: Conn, config: LineConfig, mut out: Outlet, stop: Arc<AtomicBool>) {
    let start = Instant::now();
    let mut parser = LineParser::new(config);
    let mut conn = Some(first);
    let mut buf = vec![0u8; 8192];
    let mut batch: Vec<LiveSample> = Vec::new();
    let mut retry = Reconnect::new();
    let mut last_data = Instant::now();
    let mut silent = false;
    while !stop.load(Ordering::SeqCst) {
        let Some(c) = conn.as_mut() else {
            if let Some(c) = retry.reopen(&spec, &out) {
                conn = Some(c);
                last_data = Instant::now();
                out.update(|s| s.connected = true);
            }
            out.figures(Some(&parser), false);
            continue;
        };
        match read(c, &mut buf) {
            Ok(Some(n)) => {
                last_data = Instant::now();
                if silent {
                    silent = false;
                    out.update(|s| s.connected = true);
                }
                parser.feed(&buf[..n], &mut batch);
                if !batch.is_empty() {
                    let now = start.elapsed().as_secs_f64();
                    out.push(batch.drain(..).map(|s| TimedSample::from_line(&s, s.device_time_s.unwrap_or(now))));
                }
            }
            Ok(None) => {
                // Samples waiting for their time unit are not kept from a stream that paused.
                if parser.holding() && last_data.elapsed() >= HOLD_AT_MOST {
                    parser.release(&mut batch);
                    let now = start.elapsed().as_secs_f64();
                    out.push(batch.drain(..).map(|s| TimedSample::from_line(&s, s.device_time_s.unwrap_or(now))));
                }
                // A stream can go quiet without closing (UDP, a board that hangs): that is
                // a lost stream too, until data returns.
                if !silent && last_data.elapsed() >= SILENT {
                    silent = true;
                    out.update(|s| {
                        s.connected = false;
                        s.last_error = Some(format!("no data for {} s", SILENT.as_secs()));
                    });
                }
            }
            Err(e) => {
                silent = false;
                last_data = Instant::now();
                conn = None;
                retry.lost();
                out.update(|s| {
                    s.connected = false;
                    s.last_error = Some(e);
                });
            }
        }
        if !out.hand_over() {
            break;
        }
        out.figures(Some(&parser), false);
    }
    out.finish(Some(&parser));
}

/// Reopening a lost connection: after 0.2 s, doubling with each failed attempt to 5 s.
struct Reconnect {
    backoff: Duration,
    next: Instant,
}

impl Reconnect {
    fn new() -> Self {
        Self { backoff: Duration::from_millis(200), next: Instant::now() }
    }

    /// The connection was lost: the first attempt after one pause.
    fn lost(&mut self) {
        self.next = Instant::now() + self.backoff;
    }

    /// An attempt failed: the next after a longer pause.
    fn failed(&mut self) {
        self.next = Instant::now() + self.backoff;
        self.backoff = (self.backoff * 2).min(Duration::from_secs(5));
    }

    /// When an attempt is due, try to open `spec` (counted as a reconnect, or its error
    /// reported); otherwise wait a poll interval. The connection when it opened.
    fn reopen(&mut self, spec: &SourceSpec, out: &Outlet) -> Option<Conn> {
        if Instant::now() < self.next {
            std::thread::sleep(POLL);
            return None;
        }
        match connect(spec) {
            Ok(c) => {
                self.backoff = Duration::from_millis(200);
                out.update(|s| s.reconnects += 1);
                Some(c)
            }
            Err(e) => {
                self.failed();
                out.update(|s| s.last_error = Some(e));
                None
            }
        }
    }
}

/// An Xsens MTi: configured on every (re)connection, its frames decoded into samples,
/// put back as it was found when the source stops.
fn run_xsens(
    spec: SourceSpec,
    first: Box<dyn serialport::SerialPort>,
    options: super::xsens::XsensOptions,
    mut out: Outlet,
    stop: Arc<AtomicBool>,
) {
    use super::xsens::XsensSession;
    let baud = match &spec {
        SourceSpec::Xsens { baud, .. } => *baud,
        _ => super::spec::XSENS_DEFAULT_BAUD,
    };
    let mut session = XsensSession::new(options);
    let mut port = Some(first);
    let mut configured = false;
    let mut buf = vec![0u8; 8192];
    let mut batch: Vec<TimedSample> = Vec::new();
    let mut retry = Reconnect::new();
    let mut last_data = Instant::now();
    let mut silent = false;
    let mut last_info = Instant::now();
    let lost = |out: &Outlet, why: String| {
        out.update(|s| {
            s.connected = false;
            s.last_error = Some(why);
        })
    };
    while !stop.load(Ordering::SeqCst) {
        let Some(p) = port.as_mut() else {
            if let Some(Conn::Serial(p)) = retry.reopen(&spec, &out) {
                port = Some(p);
                configured = false;
            }
            out.figures(None, false);
            continue;
        };
        if !configured {
            match session.configure(p, baud) {
                Ok(()) => {
                    configured = true;
                    last_data = Instant::now();
                    silent = false;
                    let info = session.info.clone();
                    out.update(|s| {
                        s.connected = true;
                        s.last_error = None;
                        s.xsens = Some(info);
                    });
                }
                Err(e) => {
                    // A port that answers nothing (or refuses) is tried again after a pause.
                    lost(&out, e);
                    port = None;
                    retry.failed();
                }
            }
            continue;
        }
        match super::xsens::read_some(p, &mut buf) {
            Ok(0) => {
                if !silent && last_data.elapsed() >= SILENT {
                    silent = true;
                    lost(&out, format!("no data for {} s", SILENT.as_secs()));
                }
            }
            Ok(n) => {
                last_data = Instant::now();
                if silent {
                    silent = false;
                    out.update(|s| s.connected = true);
                }
                // Frames are handled in place, as the decoder finds them.
                let mut decoder = std::mem::take(&mut session.decoder);
                decoder.feed(&buf[..n], |f| {
                    if let Some(s) = session.frame(f, p) {
                        batch.push(s);
                    }
                });
                session.decoder = decoder;
                out.push(batch.drain(..));
                if std::mem::take(&mut session.woke) {
                    // Restarted (power dip, reset): its configuration is its default again.
                    configured = false;
                    out.update(|s| s.last_error = Some("the device restarted (WakeUp): configuring it again".into()));
                }
            }
            Err(e) => {
                // Unplugged: the port is reopened (and the device configured again) when it returns.
                silent = false;
                port = None;
                configured = false;
                retry.lost();
                lost(&out, e);
            }
        }
        if !out.hand_over() {
            break;
        }
        if last_info.elapsed() >= Duration::from_millis(250) {
            last_info = Instant::now();
            session.sync_counts();
            let info = session.info.clone();
            out.update(|s| s.xsens = Some(info));
        }
        out.figures(None, false);
    }
    if let Some(p) = port.as_mut()
        && configured
    {
        session.restore(p);
    }
    session.sync_counts();
    let info = session.info.clone();
    out.update(|s| s.xsens = Some(info));
    out.finish(None);
}

/// Samples produced at their own pace: a replayed file or a simulated session.
trait Paced {
    /// Append the next samples (about 10 ms of stream time); `false` at the end.
    fn next(&mut self, batch: &mut Vec<TimedSample>) -> bool;
    /// The line parser, for sources that read lines.
    fn parser(&self) -> Option<&LineParser>;
}

/// Play paced samples `speed` times faster than their own times; once the consumer has
/// been handed everything, mark the source finished.
fn play(mut src: impl Paced, speed: f64, mut out: Outlet, stop: Arc<AtomicBool>) {
    let start = Instant::now();
    let mut t0 = None;
    let mut batch = Vec::new();
    let mut more = true;
    while more && !stop.load(Ordering::SeqCst) {
        more = src.next(&mut batch);
        if let Some(last) = batch.last() {
            let due = (last.t_s - *t0.get_or_insert(batch[0].t_s)) / speed;
            // Sleep in short steps, so that stopping is quick even at slow speeds.
            loop {
                let wait = due - start.elapsed().as_secs_f64();
                if wait <= 0.0 || stop.load(Ordering::SeqCst) {
                    break;
                }
                if !out.hand_over() {
                    return;
                }
                std::thread::sleep(Duration::from_secs_f64(wait.min(0.02)));
            }
        }
        out.push(batch.drain(..));
        if !out.hand_over() {
            return;
        }
        out.figures(src.parser(), false);
    }
    // Everything is handed over before the end is announced, so a consumer that sees
    // `finished` finds every sample already in the channel.
    while !out.pending.is_empty() && !stop.load(Ordering::SeqCst) {
        if !out.hand_over() {
            return;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    // A replay that reaches its end finished normally: `finished` says so, and it is no error.
    out.update(|s| {
        s.connected = false;
        s.finished = true;
    });
    out.finish(src.parser());
}

/// A recording read line by line through the live line protocol (so units, columns and
/// remap apply as for a device); its time column paces it, else [`REPLAY_RATE_WITHOUT_TIME_HZ`].
struct ReplayFile {
    reader: std::io::BufReader<std::fs::File>,
    parser: LineParser,
    line: Vec<u8>,
    samples: Vec<LiveSample>,
    count: u64,
}

impl Paced for ReplayFile {
    fn next(&mut self, batch: &mut Vec<TimedSample>) -> bool {
        let from = batch.len();
        loop {
            self.line.clear();
            // A line longer than the protocol's limit is read in pieces and dropped by the parser.
            let more = match self.reader.by_ref().take(MAX_LIVE_LINE as u64 + 1).read_until(b'\n', &mut self.line) {
                Ok(0) | Err(_) => false,
                Ok(_) => true,
            };
            // At the end, a last line without its newline still counts.
            self.parser.feed(if more { &self.line } else { b"\n" }, &mut self.samples);
            if !more {
                self.parser.release(&mut self.samples);
            }
            for s in self.samples.drain(..) {
                let t = s.device_time_s.unwrap_or(self.count as f64 / REPLAY_RATE_WITHOUT_TIME_HZ);
                self.count += 1;
                batch.push(TimedSample::from_line(&s, t));
            }
            if !more {
                return false;
            }
            if batch.len() > from && batch[batch.len() - 1].t_s - batch[from].t_s >= 0.01 {
                return true;
            }
        }
    }

    fn parser(&self) -> Option<&LineParser> {
        Some(&self.parser)
    }
}

fn run_replay(
    reader: std::io::BufReader<std::fs::File>,
    speed: f64,
    config: LineConfig,
    out: Outlet,
    stop: Arc<AtomicBool>,
) {
    let src = ReplayFile { reader, parser: LineParser::new(config), line: Vec::new(), samples: Vec::new(), count: 0 };
    play(src, speed, out, stop);
}

/// The simulator's scripted 30-pose session (seed 1, 100 Hz, m/s²), in real time.
struct SimSession {
    rec: crate::calib::recording::Recording,
    at: usize,
}

impl Paced for SimSession {
    fn next(&mut self, batch: &mut Vec<TimedSample>) -> bool {
        let end = (self.at + 1).max(self.at + (0.01 * self.rec.rate_hz).ceil() as usize).min(self.rec.len());
        let gyro = self.rec.gyro.as_deref();
        let mag = self.rec.mag.as_deref().filter(|m| m.len() == self.rec.len());
        batch.extend((self.at..end).map(|i| TimedSample {
            gyro: gyro.map(|g| g[i]),
            mag: mag.map(|m| m[i]),
            ..TimedSample::acc(self.rec.times.at(i), self.rec.acc[i])
        }));
        self.at = end;
        self.at < self.rec.len()
    }

    fn parser(&self) -> Option<&LineParser> {
        None
    }
}

fn run_sim(out: Outlet, stop: Arc<AtomicBool>) {
    use crate::calib::simulate::{Script, SimConfig, random_truth, simulate_session};
    let config = SimConfig::default();
    let rec = simulate_session(config, random_truth(config.seed), Script::default(), None);
    play(SimSession { rec, at: 0 }, 1.0, out, stop);
}
