//! A live noise run of a still IMU (the wizard's Noise screen), recorded to disk as it goes
//! and resumable after a crash.
//!
//! A live run keeps its samples in memory as single-precision triads (24 bytes a sample:
//! 260 MB for 3 h at 1 kHz with a gyroscope; f32 keeps 7 significant digits, 0.06 ppm of a
//! reading, far below any MEMS noise floor) in shared chunks, so the worker analyses a
//! snapshot without copying the run or holding up the UI, passing it once through running
//! Allan sums (17 MB an axis for 3 h at 1 kHz). The file (`t,ax,ay,az[,gx,gy,gz]`,
//! m/s² and the gyroscope's stated units, as `plumb record` writes) is flushed every second
//! and reads with `plumb noise`; a side file says how long the run was to be and whether it
//! ended, so an unfinished run is offered for resuming.

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::calib::noise::{self, NoiseError, NoiseReport};
use crate::calib::recording::{GyroUnits, Recording, Units};

/// Samples per shared chunk.
pub const CHUNK: usize = 1 << 16;

/// The side file's format name.
pub const RUN_FORMAT: &str = "plumb.noise-run/1";

/// One sample of a run: acceleration, m/s²; angular rate in the run's gyroscope units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunSample {
    pub acc: [f32; 3],
    pub gyro: [f32; 3],
}

/// What the side file keeps.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunInfo {
    pub format: String,
    /// The recording's file name (next to the side file).
    pub file: String,
    /// How long the run was to last, s.
    pub target_s: f64,
    pub source: String,
    pub started: String,
    pub done: bool,
}

/// A run's samples at one moment, for the worker.
#[derive(Debug, Clone)]
pub struct Snapshot {
    chunks: Vec<Arc<Vec<RunSample>>>,
    tail: Vec<RunSample>,
    pub rate_hz: f64,
    pub duration_s: f64,
    pub gyro_units: Option<GyroUnits>,
    pub notices: Vec<String>,
}

impl Snapshot {
    pub fn len(&self) -> usize {
        self.chunks.iter().map(|c| c.len()).sum::<usize>() + self.tail.len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The analysis of the samples so far (the gyroscope's in rad/s when its units are known).
    /// The samples pass once through running Allan sums ([`crate::calib::allan::Streaming`],
    /// a ring of twice the longest cluster per axis): no copy of the run is made, so a
    /// 3-hour run at 1 kHz is analysed in little more memory than it holds.
    pub fn analyse(&self) -> Result<NoiseReport, NoiseError> {
        let n = self.len();
        let gyro = match self.gyro_units {
            Some(u) => Some(noise::gyro_si(Some(u))?),
            None => None,
        };
        let mut running = noise::Running::new(&crate::calib::allan::log_sizes(n, 10), gyro.is_some());
        let (mut acc, mut rates): (Vec<[f64; 3]>, Vec<[f64; 3]>) = (Vec::with_capacity(CHUNK), Vec::new());
        for c in self.chunks.iter().map(|c| c.as_slice()).chain(std::iter::once(self.tail.as_slice())) {
            acc.clear();
            acc.extend(c.iter().map(|s| s.acc.map(f64::from)));
            rates.clear();
            if gyro.is_some() {
                rates.extend(c.iter().map(|s| s.gyro.map(f64::from)));
            }
            running.push(&acc, &rates);
        }
        let sensors = running.sensors(self.rate_hz, "m/s²", 1.0, gyro);
        noise::finish(sensors, self.rate_hz, self.duration_s, n, self.notices.clone(), running.stillness(), Some(1.0))
    }
}

/// A live run.
pub struct NoiseRun {
    pub path: PathBuf,
    pub info: RunInfo,
    chunks: Vec<Arc<Vec<RunSample>>>,
    tail: Vec<RunSample>,
    /// The run's time line, s: first and last sample.
    first_t: Option<f64>,
    last_t: f64,
    /// Source time → run time (a resumed run continues its own time line).
    offset: Option<f64>,
    /// Stretches where the stream lost samples (a step over three sample periods).
    pub gaps: usize,
    /// The run was resumed: its stretches are joined end to end.
    pub resumed: bool,
    pub has_gyro: bool,
    pub gyro_units: Option<GyroUnits>,
    /// The thread that writes the file (never the UI's), and the text not yet handed to it.
    writer: Option<Writer>,
    pending: String,
    /// The writer fell too far behind (its thread stuck): why, for the user.
    stalled: Option<String>,
    header_written: bool,
    last_flush_t: f64,
    /// The writer of a finished run, writing its last pieces (nobody waits for it).
    closing: Option<Writer>,
}

/// What the writer thread is given.
enum Write {
    Text(String),
    Info(RunInfo),
}

/// The thread `plumb-noise-writer`: it opens the recording (a new one in its folder, or an
/// old one for appending) and writes what it is sent, flushing each piece; the file it made
/// and the first failure come back as messages. Every file operation is its own: the UI
/// thread creates, opens and waits for nothing.
struct Writer {
    tx: Option<crossbeam_channel::Sender<Write>>,
    errors: crossbeam_channel::Receiver<String>,
    /// The recording's path once the thread has created it (a new run's name may differ
    /// from the one planned when a file of that name is there already).
    named: crossbeam_channel::Receiver<PathBuf>,
    handle: Option<std::thread::JoinHandle<()>>,
}

/// Which file the writer writes.
enum Target {
    /// A new recording in a folder (made if need be), named as planned or, when that file is
    /// there already, with `-2`, `-3`, … after its stamp.
    New(PathBuf),
    /// An old one, appended to.
    Append(PathBuf),
}

/// A free name beside `planned`: itself, else `noise-STAMP-2.csv`, `-3`, … (created at once,
/// so that two runs never share one).
fn create_free(planned: &Path) -> std::io::Result<(PathBuf, std::fs::File)> {
    let stem = planned.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let dir = planned.parent().unwrap_or(Path::new("."));
    let mut k = 1;
    loop {
        let path = if k == 1 { planned.to_path_buf() } else { dir.join(format!("{stem}-{k}.csv")) };
        match std::fs::OpenOptions::new().write(true).create_new(true).open(&path) {
            Ok(f) => return Ok((path, f)),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && k < 10_000 => k += 1,
            Err(e) => return Err(e),
        }
    }
}

impl Writer {
    fn spawn(target: Target) -> Result<Self, String> {
        let (tx, rx) = crossbeam_channel::bounded::<Write>(16);
        let (etx, errors) = crossbeam_channel::bounded::<String>(1);
        let (ntx, named) = crossbeam_channel::bounded::<PathBuf>(1);
        let handle = std::thread::Builder::new()
            .name("plumb-noise-writer".into())
            .spawn(move || {
                let opened = match &target {
                    Target::New(planned) => {
                        let dir = planned.parent().unwrap_or(Path::new("."));
                        std::fs::create_dir_all(dir)
                            .and_then(|_| create_free(planned))
                            .map_err(|e| format!("{}: cannot create: {e}", planned.display()))
                    }
                    Target::Append(csv) => std::fs::OpenOptions::new()
                        .append(true)
                        .open(csv)
                        .map(|f| (csv.clone(), f))
                        .map_err(|e| format!("{}: cannot write: {e}", csv.display())),
                };
                let (csv, mut file) = match opened {
                    Ok(f) => f,
                    Err(e) => {
                        let _ = etx.send(e);
                        return;
                    }
                };
                let _ = ntx.send(csv.clone());
                let name = csv.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
                for w in rx {
                    let done = match w {
                        Write::Text(t) => file
                            .write_all(t.as_bytes())
                            .and_then(|_| file.flush())
                            .map_err(|e| format!("{}: the recording stopped being written: {e}", csv.display())),
                        Write::Info(mut i) => {
                            i.file = name.clone();
                            write_info(&csv, &i)
                        }
                    };
                    if let Err(e) = done {
                        let _ = etx.send(e);
                        return;
                    }
                }
            })
            .map_err(|e| format!("cannot start the thread that writes the noise run: {e}"))?;
        Ok(Self { tx: Some(tx), errors, named, handle: Some(handle) })
    }

    /// Hand over the last pieces and let the thread finish them on its own.
    fn close_later(&mut self, last: Vec<Write>) {
        if let Some(tx) = self.tx.take() {
            for w in last {
                let _ = tx.send(w);
            }
        }
    }

    /// Whether the thread has written everything and ended.
    fn is_done(&self) -> bool {
        self.handle.as_ref().is_none_or(|h| h.is_finished())
    }

    /// Hand over without waiting; `false` when the thread is behind (or gone).
    fn offer(&self, w: Write) -> Result<(), Write> {
        match self.tx.as_ref() {
            Some(tx) => tx.try_send(w).map_err(|e| e.into_inner()),
            None => Err(w),
        }
    }

    /// Hand over the last pieces, then wait for the thread to write them.
    fn close(&mut self, last: Vec<Write>) -> Option<String> {
        if let Some(tx) = self.tx.take() {
            for w in last {
                let _ = tx.send(w);
            }
        }
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
        self.errors.try_recv().ok()
    }
}

fn side_file(csv: &Path) -> PathBuf {
    csv.with_extension("run.json")
}

fn write_info(csv: &Path, info: &RunInfo) -> Result<(), String> {
    let text = serde_json::to_string_pretty(info).map_err(|e| e.to_string())?;
    crate::io::result_file::write_atomically(&side_file(csv), text.as_bytes())
        .map_err(|e| format!("{}: cannot write: {e}", side_file(csv).display()))
}

impl NoiseRun {
    /// Start a run of `target_s` seconds in `dir`, named by the time it started.
    /// The folder and the file are made by the writer thread: the name is the one planned
    /// unless a file has it, then [`NoiseRun::path`] follows the writer's (see
    /// [`NoiseRun::take_write_error`]).
    pub fn start(dir: &Path, target_s: f64, source: &str, started: &str) -> Result<Self, String> {
        let stamp: String = started.chars().filter(|c| c.is_ascii_digit()).take(14).collect();
        let path = dir.join(format!("noise-{stamp}.csv"));
        let info = RunInfo {
            format: RUN_FORMAT.into(),
            file: path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default(),
            target_s,
            source: source.into(),
            started: started.into(),
            done: false,
        };
        // The file and its side file are made by the writer thread; a failure there comes
        // back as the run's write error (the run goes on in memory).
        let writer = Writer::spawn(Target::New(path.clone()))?;
        let _ = writer.offer(Write::Info(info.clone()));
        Ok(Self::empty(path, info, Some(writer)))
    }

    fn empty(path: PathBuf, info: RunInfo, writer: Option<Writer>) -> Self {
        Self {
            path,
            info,
            chunks: Vec::new(),
            tail: Vec::with_capacity(CHUNK),
            first_t: None,
            last_t: 0.0,
            offset: None,
            gaps: 0,
            resumed: false,
            has_gyro: false,
            gyro_units: None,
            writer,
            pending: String::new(),
            stalled: None,
            header_written: false,
            last_flush_t: f64::NEG_INFINITY,
            closing: None,
        }
    }

    /// Resume the run whose recording is `csv`: its samples are read back, and new ones
    /// are appended to the same file on the same time line.
    pub fn resume(csv: &Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(side_file(csv))
            .map_err(|e| format!("{}: cannot read: {e}", side_file(csv).display()))?;
        let info: RunInfo =
            serde_json::from_str(&text).map_err(|e| format!("{}: not a noise run: {e}", side_file(csv).display()))?;
        let options =
            crate::io::text::ReadOptions { units: Some(Units::Mps2), skip_bad_lines: true, ..Default::default() };
        let rec = crate::io::text::read_recording(csv, &options).map_err(|e| e.to_string())?;
        let writer = Writer::spawn(Target::Append(csv.to_path_buf()))?;
        let mut run = Self::empty(csv.to_path_buf(), info, Some(writer));
        run.header_written = true;
        run.restore(&rec);
        run.resumed = true;
        Ok(run)
    }

    fn restore(&mut self, rec: &Recording) {
        self.has_gyro = rec.gyro.is_some();
        self.gyro_units = rec.gyro_units;
        let zero = [0.0; 3];
        for (i, (t, a)) in rec.times.iter().zip(&rec.acc).enumerate() {
            let g = rec.gyro.as_ref().and_then(|g| g.get(i)).unwrap_or(&zero);
            self.keep(t, *a, *g);
        }
    }

    fn keep(&mut self, t: f64, acc: [f64; 3], gyro: [f64; 3]) {
        let n = self.len();
        if n >= 2 {
            let dt = (self.last_t - self.first_t.unwrap_or(0.0)) / (n - 1) as f64;
            if t - self.last_t > 3.0 * dt {
                self.gaps += 1;
            }
        }
        self.first_t.get_or_insert(t);
        self.last_t = t;
        self.tail.push(RunSample { acc: acc.map(|v| v as f32), gyro: gyro.map(|v| v as f32) });
        if self.tail.len() == CHUNK {
            let full = std::mem::replace(&mut self.tail, Vec::with_capacity(CHUNK));
            self.chunks.push(Arc::new(full));
        }
    }

    /// Samples so far.
    pub fn len(&self) -> usize {
        self.chunks.len() * CHUNK + self.tail.len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Seconds recorded.
    pub fn elapsed_s(&self) -> f64 {
        self.first_t.map(|f| self.last_t - f).unwrap_or(0.0)
    }

    /// The sample rate so far, Hz.
    pub fn rate_hz(&self) -> f64 {
        let span = self.elapsed_s();
        if span > 0.0 { (self.len() - 1) as f64 / span } else { 0.0 }
    }

    /// A resumed run has taken new samples since.
    pub fn recording_since_resume(&self) -> bool {
        self.resumed && self.offset.is_some()
    }

    pub fn is_complete(&self) -> bool {
        self.elapsed_s() >= self.info.target_s
    }

    /// One sample from the live source at its time `t` (s): kept, and written to the file.
    pub fn push(&mut self, t: f64, acc: [f64; 3], gyro: Option<[f64; 3]>, gyro_units: Option<GyroUnits>) {
        if self.is_complete() || self.info.done {
            return;
        }
        if self.is_empty() && !self.resumed {
            self.has_gyro = gyro.is_some();
            self.gyro_units = gyro_units;
        }
        // The run's time line: from 0, or one sample period after a resumed run's last.
        let offset = match self.offset {
            Some(o) => o,
            None => {
                let step = if self.rate_hz() > 0.0 { 1.0 / self.rate_hz() } else { 0.0 };
                let o = if self.is_empty() { -t } else { self.last_t + step - t };
                self.offset = Some(o);
                o
            }
        };
        let t_run = t + offset;
        if t_run <= self.last_t && !self.is_empty() {
            return; // a source that repeats itself
        }
        let g = if self.has_gyro { gyro.unwrap_or([f64::NAN; 3]) } else { [0.0; 3] };
        self.keep(t_run, acc, g);
        self.write(t_run, acc, self.has_gyro.then_some(g));
    }

    fn write(&mut self, t: f64, acc: [f64; 3], gyro: Option<[f64; 3]>) {
        use std::fmt::Write as _;
        if self.writer.is_none() {
            return;
        }
        if !self.header_written {
            self.header_written = true;
            let units = match (gyro, self.gyro_units) {
                (Some(_), Some(u)) => format!("; angular rate in {}", u.label()),
                (Some(_), None) => "; angular rate as sent (units not stated)".into(),
                _ => String::new(),
            };
            let columns = if gyro.is_some() { "t,ax,ay,az,gx,gy,gz" } else { "t,ax,ay,az" };
            let _ = writeln!(
                self.pending,
                "# plumb noise run; source: {}; acceleration in m/s^2{units}; time in s\n{columns}",
                self.info.source
            );
        }
        let [x, y, z] = acc;
        let _ = match gyro {
            Some([a, b, c]) => writeln!(self.pending, "{t:.6},{x},{y},{z},{a},{b},{c}"),
            None => writeln!(self.pending, "{t:.6},{x},{y},{z}"),
        };
        // A second's lines at a time to the writer thread; when it is behind, they wait here.
        if t - self.last_flush_t >= 1.0
            && let Some(w) = self.writer.as_ref()
        {
            match w.offer(Write::Text(std::mem::take(&mut self.pending))) {
                Ok(()) => self.last_flush_t = t,
                Err(Write::Text(back)) => self.pending = back,
                Err(Write::Info(_)) => {}
            }
            // A writer a minute or more behind at 1 kHz is stuck: let it go, keep the run in memory.
            if self.pending.len() > 32 << 20 {
                self.writer = None;
                self.pending = String::new();
                self.stalled = Some(format!(
                    "{}: the disk does not keep up; the recording stopped being written",
                    self.path.display()
                ));
            }
        }
    }

    /// Why the file stopped being written, once, if it did (the run goes on in memory). It
    /// also takes in the file's name once the writer has made it, and the end of a finished
    /// run's writer. Called each frame; it waits for nothing.
    pub fn take_write_error(&mut self) -> Option<String> {
        if let Some(e) = self.stalled.take() {
            return Some(e);
        }
        for w in self.writer.iter().chain(self.closing.iter()) {
            if let Ok(p) = w.named.try_recv() {
                self.info.file = p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
                self.path = p;
                break;
            }
        }
        if let Some(w) = self.closing.as_ref().filter(|w| w.is_done()) {
            let e = w.errors.try_recv().ok();
            if let Some(mut w) = self.closing.take() {
                w.close(Vec::new()); // ended: the join does not wait
            }
            return e;
        }
        let e = self.writer.as_ref()?.errors.try_recv().ok()?;
        // The thread has ended with that error: its join does not wait.
        if let Some(mut w) = self.writer.take() {
            w.close(Vec::new());
        }
        Some(e)
    }

    /// Whether everything of a finished run is on disk (its writer has ended).
    pub fn is_written(&self) -> bool {
        self.writer.is_none() && self.closing.as_ref().is_none_or(Writer::is_done)
    }

    /// Wait until a finished run is on disk, then say how its writing ended (tests and the
    /// command line; the wizard polls [`NoiseRun::take_write_error`] instead).
    pub fn wait_written(&mut self) -> Result<(), String> {
        let mut w = self.closing.take().ok_or_else(|| "the run is not finished".to_string())?;
        match w.close(Vec::new()) {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// The samples so far, for the worker.
    pub fn snapshot(&self) -> Snapshot {
        let mut notices = vec![format!(
            "{}: a live run of {:.1} min at {:.2} Hz",
            self.path.display(),
            self.elapsed_s() / 60.0,
            self.rate_hz()
        )];
        if self.resumed {
            notices.push("the run was resumed: its stretches are joined end to end".into());
        }
        if self.gaps > 0 {
            notices.push(format!(
                "warning: the stream lost samples {} time(s); the curve takes the samples as evenly spaced",
                self.gaps
            ));
        }
        if self.has_gyro && self.gyro_units.is_none() {
            notices.push("the gyroscope's units are not stated: it is left out".into());
        }
        Snapshot {
            chunks: self.chunks.clone(),
            tail: self.tail.clone(),
            rate_hz: self.rate_hz(),
            duration_s: self.elapsed_s(),
            gyro_units: if self.has_gyro { self.gyro_units } else { None },
            notices,
        }
    }

    /// Stop: hand the writer what is left and the run marked as ended (it is no longer
    /// offered for resuming); the writer finishes on its own thread, nobody waits for it
    /// ([`NoiseRun::is_written`], [`NoiseRun::wait_written`]; a failure comes back through
    /// [`NoiseRun::take_write_error`]).
    pub fn finish(&mut self) -> Result<(), String> {
        self.info.done = true;
        match self.writer.take() {
            Some(mut w) => {
                let text = Write::Text(std::mem::take(&mut self.pending));
                w.close_later(vec![text, Write::Info(self.info.clone())]);
                self.closing = Some(w);
                Ok(())
            }
            None => Err(format!("{}: the recording was not being written", self.path.display())),
        }
    }
}

impl Drop for NoiseRun {
    /// What was not yet handed to the writer goes to the file (a run dropped unfinished
    /// stays offered for resuming).
    fn drop(&mut self) {
        if let Some(mut w) = self.writer.take() {
            w.close(vec![Write::Text(std::mem::take(&mut self.pending))]);
        }
        if let Some(mut w) = self.closing.take() {
            w.close(Vec::new());
        }
    }
}

/// A run read back on the worker, handed over to the UI once (events are cloneable; a
/// run, with its open file, is not).
#[derive(Clone)]
pub struct Handover(Arc<std::sync::Mutex<Option<NoiseRun>>>);

impl Handover {
    pub fn new(run: NoiseRun) -> Self {
        Self(Arc::new(std::sync::Mutex::new(Some(run))))
    }

    /// The run, the first time.
    pub fn take(&self) -> Option<NoiseRun> {
        self.0.lock().ok().and_then(|mut r| r.take())
    }
}

impl std::fmt::Debug for Handover {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Handover(NoiseRun)")
    }
}

/// The newest unfinished run in `dir`: its recording and side file.
pub fn unfinished_run(dir: &Path) -> Option<(PathBuf, RunInfo)> {
    let mut found: Vec<(PathBuf, RunInfo)> = std::fs::read_dir(dir)
        .ok()?
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.to_string_lossy().ends_with(".run.json"))
        .filter_map(|p| {
            let info: RunInfo = serde_json::from_str(&std::fs::read_to_string(&p).ok()?).ok()?;
            let csv = p.with_file_name(&info.file);
            (info.format == RUN_FORMAT && !info.done && csv.exists()).then_some((csv, info))
        })
        .collect();
    found.sort_by(|a, b| a.1.started.cmp(&b.1.started));
    found.pop()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_runs_started_in_one_second_get_a_file_each_made_by_the_writer() {
        let dir = tempfile::tempdir().unwrap();
        let folder = dir.path().join("noise"); // not there yet: the writer makes it
        let mut a = NoiseRun::start(&folder, 60.0, "simulator", "2026-12-15T11:00:00").unwrap();
        let mut b = NoiseRun::start(&folder, 60.0, "simulator", "2026-12-15T11:00:00").unwrap();
        for run in [&mut a, &mut b] {
            run.push(0.0, [0.0, 0.0, 9.8], None, None);
            run.finish().unwrap();
            // The writer's name is taken in as the wizard would, each frame.
            let deadline = std::time::Instant::now() + std::time::Duration::from_secs(10);
            while !run.is_written() && std::time::Instant::now() < deadline {
                assert_eq!(run.take_write_error(), None);
            }
            assert_eq!(run.take_write_error(), None);
        }
        // Whichever thread came first has the planned name.
        let mut names: Vec<String> =
            [&a, &b].iter().map(|r| r.path.file_name().unwrap().to_string_lossy().into_owned()).collect();
        names.sort();
        assert_eq!(names, ["noise-20261215110000-2.csv", "noise-20261215110000.csv"]);
        for run in [&a, &b] {
            assert!(run.path.is_file());
            let side: RunInfo = serde_json::from_str(&std::fs::read_to_string(side_file(&run.path)).unwrap()).unwrap();
            assert_eq!(side.file, run.path.file_name().unwrap().to_string_lossy());
            assert!(side.done);
        }
    }

    #[test]
    fn a_run_is_written_as_it_goes_and_resumes_on_its_own_time_line() {
        let dir = tempfile::tempdir().unwrap();
        let mut run = NoiseRun::start(dir.path(), 10.0, "simulator", "2026-12-15T10:00:00").unwrap();
        for i in 0..300 {
            let t = 100.0 + i as f64 * 0.01;
            run.push(t, [0.0, 0.0, 9.8 + (i % 7) as f64 * 1e-3], Some([1e-3, 0.0, -1e-3]), Some(GyroUnits::Rad));
        }
        assert_eq!(run.len(), 300);
        assert!((run.elapsed_s() - 2.99).abs() < 1e-9 && (run.rate_hz() - 100.0).abs() < 1e-6);
        let csv = run.path.clone();
        drop(run); // a crash: the buffer goes to the file on drop, the side file says unfinished
        let (found, info) = unfinished_run(dir.path()).expect("offered for resuming");
        assert_eq!((found.as_path(), info.done, info.target_s), (csv.as_path(), false, 10.0));
        let mut run = NoiseRun::resume(&csv).unwrap();
        assert_eq!(run.len(), 300);
        // A new source clock: the run goes on one period after its last sample.
        for i in 0..100 {
            run.push(5.0 + i as f64 * 0.01, [0.0, 0.0, 9.8], Some([0.0; 3]), Some(GyroUnits::Rad));
        }
        assert!((run.elapsed_s() - 3.99).abs() < 1e-6, "{}", run.elapsed_s());
        assert_eq!(run.gaps, 0);
        run.finish().unwrap();
        run.wait_written().unwrap();
        assert!(unfinished_run(dir.path()).is_none());
        let rec = crate::io::text::read_recording(&csv, &Default::default()).unwrap();
        assert_eq!(rec.len(), 400);
        assert_eq!(rec.gyro_units, Some(GyroUnits::Rad));
        assert!(rec.times.to_vec().windows(2).all(|w| w[1] > w[0]));
        let snap = run.snapshot();
        assert_eq!(snap.len(), 400);
        assert!(snap.notices.iter().any(|n| n.contains("resumed")));
    }

    #[test]
    fn a_snapshot_analyses_like_the_command_line_on_its_file() {
        use crate::calib::simulate::{SimConfig, Simulator, random_truth};
        let dir = tempfile::tempdir().unwrap();
        let mut run = NoiseRun::start(dir.path(), 600.0, "simulator", "2026-12-15T11:00:00").unwrap();
        let mut sim = Simulator::new(SimConfig { seed: 4, ..Default::default() }, random_truth(4));
        for _ in 0..12_000 {
            let (t, a, g) = sim.next_imu_sample();
            run.push(t, a, Some(g), Some(GyroUnits::Rad));
        }
        run.finish().unwrap();
        run.wait_written().unwrap();
        let live = run.snapshot().analyse().unwrap();
        let rec = crate::io::text::read_recording(&run.path, &Default::default()).unwrap();
        let file = crate::calib::noise::analyse(&rec, None).unwrap();
        for (a, b) in live.sensors.iter().zip(&file.sensors) {
            assert_eq!(a.name, b.name);
            for (x, y) in a.axes.iter().zip(&b.axes) {
                let (nx, ny) = (x.n.unwrap(), y.n.unwrap());
                // f32 in memory against the file's printed digits.
                assert!((nx / ny - 1.0).abs() < 1e-4, "{} N {nx} vs {ny}", a.name);
            }
        }
    }

    #[test]
    fn a_disk_that_refuses_the_run_is_said_and_the_run_goes_on_in_memory() {
        // /dev/full takes the file open and refuses every write (no space left).
        let full = std::path::Path::new("/dev/full");
        if !full.exists() {
            eprintln!("no /dev/full here: skipped");
            return;
        }
        let info = RunInfo {
            format: RUN_FORMAT.into(),
            file: "full".into(),
            target_s: 60.0,
            source: "test".into(),
            started: "2026-12-15T12:00:00".into(),
            done: false,
        };
        let mut run =
            NoiseRun::empty(full.to_path_buf(), info, Some(Writer::spawn(Target::Append(full.to_path_buf())).unwrap()));
        let mut said = None;
        for i in 0..1000 {
            run.push(i as f64 * 0.01, [0.0, 0.0, 9.8], None, None);
            if said.is_none() {
                std::thread::sleep(std::time::Duration::from_millis(1));
                said = run.take_write_error();
            }
        }
        let said = said.expect("the refusal is said");
        assert!(said.contains("/dev/full") && said.contains("stopped being written"), "{said}");
        assert_eq!(run.len(), 1000, "the run goes on in memory");
        assert!(run.take_write_error().is_none(), "said once");
    }
}
