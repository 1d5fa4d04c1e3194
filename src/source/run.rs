//! A live source on its own named thread: it reads bytes (serial port, UDP, TCP) or
//! replays a recording, turns them into samples with the line protocol, and hands them
//! over a bounded channel. A lost connection is retried with backoff (0.2 s doubling to
//! 5 s) and reported; while the consumer is behind, samples wait up to [`MAX_PENDING`]
//! and the oldest beyond that are dropped and counted, so memory never grows without limit.

use std::io::Read;
use std::net::{TcpStream, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crossbeam_channel::{Receiver, Sender, bounded};

use super::line::{LineConfig, LineParser, LineStats, LiveSample};
use super::spec::SourceSpec;

/// A sample with its time: the device's when it sends one, else the arrival time (s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimedSample {
    pub t_s: f64,
    pub acc_mps2: [f64; 3],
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
    /// Samples per second over the last second.
    pub rate_hz: f64,
}

/// A source that could not be opened, in words.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{source_text}: {why}")]
pub struct OpenError {
    pub source_text: String,
    pub why: String,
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
        SourceSpec::Serial { path, baud } => {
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

/// Open a byte-stream source (serial, UDP, TCP) and start its thread `plumb-source`.
pub fn open(spec: &SourceSpec, config: LineConfig) -> Result<SourceHandle, OpenError> {
    let text = spec.to_string();
    let first = connect(spec).map_err(|why| OpenError { source_text: text.clone(), why })?;
    let (tx, rx) = bounded::<Vec<TimedSample>>(64);
    let status = Arc::new(Mutex::new(Status { connected: true, ..Default::default() }));
    let stop = Arc::new(AtomicBool::new(false));
    let (st, sp, spec2) = (status.clone(), stop.clone(), spec.clone());
    let thread = std::thread::Builder::new()
        .name("plumb-source".into())
        .spawn(move || run(spec2, first, config, tx, st, sp))
        .map_err(|e| OpenError { source_text: text, why: format!("cannot start the source thread: {e}") })?;
    Ok(SourceHandle { samples: rx, status, stop, thread: Some(thread) })
}

fn run(
    spec: SourceSpec,
    first: Conn,
    config: LineConfig,
    tx: Sender<Vec<TimedSample>>,
    status: Arc<Mutex<Status>>,
    stop: Arc<AtomicBool>,
) {
    let start = Instant::now();
    let mut parser = LineParser::new(config);
    let mut conn = Some(first);
    let mut buf = vec![0u8; 8192];
    let mut batch: Vec<LiveSample> = Vec::new();
    let mut pending: Vec<TimedSample> = Vec::new();
    let mut backoff = Duration::from_millis(200);
    let mut next_attempt = Instant::now();
    let mut window = (Instant::now(), 0u64);
    let update = |f: &mut dyn FnMut(&mut Status)| {
        if let Ok(mut s) = status.lock() {
            f(&mut s);
        }
    };
    while !stop.load(Ordering::SeqCst) {
        let Some(c) = conn.as_mut() else {
            if Instant::now() >= next_attempt {
                match connect(&spec) {
                    Ok(c) => {
                        conn = Some(c);
                        backoff = Duration::from_millis(200);
                        update(&mut |s| {
                            s.connected = true;
                            s.reconnects += 1;
                        });
                    }
                    Err(e) => {
                        next_attempt = Instant::now() + backoff;
                        backoff = (backoff * 2).min(Duration::from_secs(5));
                        update(&mut |s| s.last_error = Some(e.clone()));
                    }
                }
            } else {
                std::thread::sleep(POLL);
            }
            continue;
        };
        match read(c, &mut buf) {
            Ok(Some(n)) => {
                parser.feed(&buf[..n], &mut batch);
                if !batch.is_empty() {
                    let now = start.elapsed().as_secs_f64();
                    window.1 += batch.len() as u64;
                    pending.extend(
                        batch
                            .drain(..)
                            .map(|s| TimedSample { t_s: s.device_time_s.unwrap_or(now), acc_mps2: s.acc_mps2 }),
                    );
                }
            }
            Ok(None) => {}
            Err(e) => {
                conn = None;
                next_attempt = Instant::now() + backoff;
                update(&mut |s| {
                    s.connected = false;
                    s.last_error = Some(e.clone());
                });
            }
        }
        // Hand over what is pending; while the consumer is behind keep at most MAX_PENDING
        // samples (the oldest are dropped and counted).
        if !pending.is_empty() {
            match tx.try_send(std::mem::take(&mut pending)) {
                Ok(()) => {}
                Err(crossbeam_channel::TrySendError::Full(back)) => {
                    pending = back;
                    if pending.len() > MAX_PENDING {
                        let excess = pending.len() - MAX_PENDING;
                        pending.drain(..excess);
                        update(&mut |s| s.dropped_samples += excess as u64);
                    }
                }
                Err(crossbeam_channel::TrySendError::Disconnected(_)) => break,
            }
        }
        let elapsed = window.0.elapsed().as_secs_f64();
        if elapsed >= 1.0 {
            let rate = window.1 as f64 / elapsed;
            window = (Instant::now(), 0);
            let (line, preview) = (parser.stats.clone(), parser.preview());
            update(&mut |s| {
                s.rate_hz = rate;
                s.line = line.clone();
                s.preview = preview.clone();
                if line.last_error.is_some() && s.connected {
                    s.last_error = line.last_error.clone();
                }
            });
        }
    }
    let (line, preview) = (parser.stats.clone(), parser.preview());
    update(&mut |s| {
        s.line = line.clone();
        s.preview = preview.clone();
    });
}
