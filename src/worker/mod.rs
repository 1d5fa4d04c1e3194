//! The boundary between the UI and background work: [`Command`] values go in,
//! [`Event`] values come out, over bounded channels, on one named thread.
//!
//! The worker never touches the UI: it calls a waker (the UI passes
//! `ctx.request_repaint`) after each event. Progress events are dropped when the
//! UI is behind (the channel is bounded); results are always delivered. Dropping
//! the [`Worker`] stops and joins its thread.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;

use crossbeam_channel::{Receiver, Sender, bounded};

use crate::calib::fit::{FitError, FitOptions, FitOutcome, Residual, fit};
use crate::calib::model::Params;
use crate::calib::pipeline::{CalibrateOptions, RecordingCalibration, calibrate_recording};
use crate::calib::recording::Recording;
use crate::io::text::{ReadOptions, read_recording};

/// Work for the background thread.
#[derive(Debug, Clone)]
pub enum Command {
    /// Fit pose means (input units) for gravity `g` (m/s²).
    Fit {
        job: u64,
        means: Vec<[f64; 3]>,
        g: f64,
        residual: Residual,
        initial_guess: Option<Params>,
        /// A live session's gyroscope, calibrated from the turns between its poses once the
        /// accelerometer is fitted.
        gyro: Option<Box<GyroJob>>,
        /// With a pose list: the list and each pose's listed pose, for the vector estimator
        /// beside the norm fit (poses with none are left out of it).
        known: Option<Box<(crate::calib::orientations::PoseList, Vec<Option<usize>>)>>,
        /// A live session's magnetometer, calibrated (and aligned by the poses) once the
        /// accelerometer is fitted.
        mag: Option<Box<MagJob>>,
    },
    /// Fit the magnetometer alone (the Magnetometer screen's live refits), aligned by the
    /// accelerometer `acc` when one is fitted.
    MagFit { job: u64, mag: Box<MagJob>, acc: Option<Params> },
    /// Read a recording and calibrate it.
    /// A recording with a magnetometer calibrates it too, with `mag` (the expected field).
    Analyse {
        job: u64,
        path: PathBuf,
        read: ReadOptions,
        g: f64,
        options: CalibrateOptions,
        mag: Box<crate::calib::mag::MagOptions>,
    },
    /// Read every session file in a folder.
    LoadSessions { job: u64, dir: PathBuf },
    /// Save a session atomically into a folder (saves run in the order they were sent).
    SaveSession { dir: PathBuf, session: Box<crate::io::session::SessionFile> },
    /// Write a file the user asked for (an export, the report, a comparison), atomically.
    WriteFile { path: PathBuf, bytes: Vec<u8> },
    /// The noise analysis of a live run's samples so far, or of a still recording or bag.
    Noise { job: u64, input: NoiseInput },
    /// Read an unfinished noise run back (its recording can be hours long) to resume it.
    ResumeNoise { job: u64, csv: PathBuf },
    /// Look for the newest unfinished noise run in a folder (its side files are read).
    FindNoiseRun { job: u64, dir: PathBuf },
    /// Read a device model's specification.
    ReadSpec { job: u64, path: PathBuf },
    /// Open the catalogue (brought up to its files), list its devices and the history of
    /// one (`None`: the first).
    LoadHistory { job: u64, db: PathBuf, sessions: PathBuf, serial: Option<String> },
    /// Look for the newest unfinished session (with poses) in a folder.
    FindUnfinishedSession { job: u64, dir: PathBuf },
    /// Issue a certificate of the wizard's result (see [`crate::io::certificate::issue_from_wizard`]).
    IssueCertificate {
        job: u64,
        result: Box<crate::io::result_file::ResultFile>,
        lab: PathBuf,
        request: crate::io::certificate::Request,
        out: PathBuf,
        catalogue: PathBuf,
        sessions: PathBuf,
    },
}

/// What the Noise screen analyses.
#[derive(Debug, Clone)]
pub enum NoiseInput {
    Live(Box<crate::io::noise_run::Snapshot>),
    /// A recording, and the gyroscope's file of its own when there is one (imu_tk's pair).
    File {
        path: PathBuf,
        gyro: Option<PathBuf>,
        read: Box<ReadOptions>,
    },
}

/// The gyroscope of a live session: its samples on the wizard's time line and each fitted
/// pose's span and mean reading (in capture order or not: they are put in time order).
#[derive(Debug, Clone, Default)]
pub struct GyroJob {
    pub times: crate::calib::recording::Times,
    pub rates: Vec<[f64; 3]>,
    pub units: Option<crate::calib::recording::GyroUnits>,
    /// (start s, end s, mean accelerometer reading) of each pose.
    pub poses: Vec<(f64, f64, [f64; 3])>,
    /// The samples begin with the still check, this long (s): the bias is their mean.
    pub still_s: Option<f64>,
    /// Turns left out by choice, by the end time of the pose they start from (s).
    pub leave_out_after: Vec<f64>,
}

impl GyroJob {
    /// The job a saved session's gyroscope makes with its (kept) poses.
    pub fn from_session(g: &crate::io::session::SessionGyro, poses: &[&crate::calib::capture::Pose]) -> Self {
        Self {
            times: g.times.clone().into(),
            rates: g.rates.iter().map(|r| r.map(f64::from)).collect(),
            units: g.units,
            poses: poses
                .iter()
                .filter(|p| g.poses.contains(&p.t_start))
                .map(|p| (p.t_start, p.t_end, p.mean))
                .collect(),
            still_s: g.still_s,
            leave_out_after: g.leave_out_after.clone(),
        }
    }

    /// Calibrate the gyroscope with the fitted accelerometer `acc`.
    pub fn run(&self, acc: &Params) -> Result<crate::calib::gyro::GyroCalibration, String> {
        let mut poses = self.poses.clone();
        poses.sort_by(|a, b| a.0.total_cmp(&b.0));
        let t = &self.times;
        let intervals: Vec<crate::calib::detect::Interval> = poses
            .iter()
            .filter_map(|&(t_start, t_end, mean)| {
                let start_index = t.partition_point(|x| x < t_start);
                let end_index = t.partition_point(|x| x <= t_end).checked_sub(1)?;
                (end_index >= start_index).then_some(crate::calib::detect::Interval {
                    start_index,
                    end_index,
                    t_start,
                    t_end,
                    samples: end_index - start_index + 1,
                    mean,
                    std: [0.0; 3],
                })
            })
            .collect();
        let leave_out = (0..intervals.len())
            .filter(|&k| self.leave_out_after.iter().any(|t| (t - intervals[k].t_end).abs() < 1e-9))
            .collect();
        let options = crate::calib::gyro::GyroOptions {
            bias: crate::calib::gyro::GyroBiasMode::Auto,
            init_static_s: self.still_s.unwrap_or(0.0),
            start_is_still: self.still_s.is_some(),
            leave_out,
        };
        crate::calib::gyro::calibrate_gyro(acc, &intervals, t, t, &self.rates, self.units, &options, None)
            .map_err(|e| format!("gyroscope not calibrated: {e}"))
    }
}

/// The magnetometer of a live session: the samples kept for its fit, each pose's span,
/// mean accelerometer reading and mean field, and the expected field.
#[derive(Debug, Clone, Default)]
pub struct MagJob {
    pub points: Vec<[f64; 3]>,
    /// (start s, end s, mean accelerometer reading, mean field) of each pose.
    pub poses: Vec<(f64, f64, [f64; 3], [f64; 3])>,
    pub options: crate::calib::mag::MagOptions,
    /// Samples the device sent in all (the points are thinned from them).
    pub given: usize,
}

impl MagJob {
    /// The job a saved session's magnetometer makes with its (kept) poses.
    pub fn from_session(m: &crate::io::session::SessionMag, poses: &[&crate::calib::capture::Pose]) -> Self {
        Self {
            points: m.points.iter().map(|p| p.map(f64::from)).collect(),
            poses: poses.iter().filter_map(|p| Some((p.t_start, p.t_end, p.mean, p.mag?))).collect(),
            options: crate::calib::mag::MagOptions {
                units: m.units,
                expected: m.expected.clone(),
                no_expected: m.no_expected.clone(),
                ..Default::default()
            },
            given: m.given,
        }
    }

    /// Calibrate the magnetometer; the poses align it when the accelerometer `acc` is fitted.
    pub fn run(&self, acc: Option<&Params>) -> Result<crate::calib::mag::MagCalibration, String> {
        let statics: Vec<crate::calib::mag::StaticPair> = match acc {
            Some(a) => self
                .poses
                .iter()
                .map(|&(t_start, t_end, mean, raw)| crate::calib::mag::StaticPair {
                    up: a.apply(mean),
                    raw,
                    t_start,
                    t_end,
                })
                .collect(),
            None => Vec::new(),
        };
        let mut c = crate::calib::mag::calibrate(&self.points, &statics, &self.options)
            .map_err(|e| format!("magnetometer not calibrated: {e}"))?;
        if self.given > c.given {
            c.notices.push(format!(
                "magnetometer: the session kept {} of the device's {} field samples (at most {} per cell of the sphere)",
                c.given,
                self.given,
                crate::calib::mag::coverage::CELL_CAP
            ));
            c.given = self.given;
        }
        Ok(c)
    }
}

/// A recording read and calibrated.
#[derive(Debug, Clone)]
pub struct Analysis {
    pub path: PathBuf,
    pub recording: Recording,
    pub calibration: RecordingCalibration,
    /// The gyroscope from the turns between the poses, when the recording has one.
    pub gyro: Option<Result<crate::calib::gyro::GyroCalibration, String>>,
    /// The magnetometer, when the recording has one.
    pub mag: Option<Result<crate::calib::mag::MagCalibration, String>>,
}

/// What the background thread reports.
#[derive(Debug, Clone)]
pub enum Event {
    /// A recording of an analysis was read: how, before anything is computed from it (sent
    /// whether or not the calibration that follows succeeds).
    Read {
        job: u64,
        path: PathBuf,
        reading: Box<crate::calib::reading::Reading>,
        /// Why the file was refused as read (physics contradicts the reading), if it was:
        /// the reading comes so that the user can give the columns other roles.
        refused: Option<String>,
    },
    FitProgress {
        job: u64,
        iteration: usize,
        cost: f64,
    },
    FitDone {
        job: u64,
        result: Result<Box<FitOutcome>, FitError>,
        /// The gyroscope, when the fit carried one.
        gyro: Option<Result<Box<crate::calib::gyro::GyroCalibration>, String>>,
        /// The vector estimate of the listed poses (and the list), when the fit had one.
        vector: Option<Result<Box<(crate::calib::known::KnownOutcome, crate::calib::orientations::PoseList)>, String>>,
        /// The magnetometer, when the fit carried one.
        mag: Option<Result<Box<crate::calib::mag::MagCalibration>, String>>,
    },
    /// A magnetometer fit of the Magnetometer screen, with how long it took (s).
    MagFitDone {
        job: u64,
        result: Result<Box<crate::calib::mag::MagCalibration>, String>,
        seconds: f64,
    },
    AnalyseProgress {
        job: u64,
        fraction: f32,
        stage: &'static str,
    },
    /// On failure the message names the file and what went wrong.
    AnalyseDone {
        job: u64,
        result: Result<Box<Analysis>, String>,
    },
    /// A session save finished: its `updated` time, or what went wrong (naming the folder).
    SessionSaved {
        result: Result<String, String>,
    },
    /// A file the user asked for was written, or why not.
    FileWritten {
        path: PathBuf,
        result: Result<(), String>,
    },
    /// An unfinished noise run read back, or why it cannot be resumed.
    NoiseResumed {
        job: u64,
        result: Result<crate::io::noise_run::Handover, String>,
    },
    /// A noise analysis, with how long it took (s); on failure, why (naming the file).
    NoiseDone {
        job: u64,
        result: Result<Box<crate::calib::noise::NoiseReport>, String>,
        seconds: f64,
    },
    /// The newest unfinished session of a folder, to offer for resuming.
    UnfinishedSessionFound {
        job: u64,
        offer: Option<(PathBuf, Box<crate::io::session::SessionFile>)>,
    },
    /// The catalogue's devices and one device's history.
    HistoryLoaded {
        job: u64,
        result: Result<Box<crate::io::catalogue::HistoryData>, String>,
    },
    /// A certificate issued, or why not.
    CertificateIssued {
        job: u64,
        out: PathBuf,
        result: Result<crate::io::certificate::Issued, String>,
    },
    /// A specification read, or why it could not be.
    SpecRead {
        path: PathBuf,
        result: Result<Box<crate::io::spec::Spec>, String>,
    },
    /// The newest unfinished noise run of a folder: its recording and its side file's figures.
    NoiseRunFound {
        job: u64,
        offer: Option<(PathBuf, crate::io::noise_run::RunInfo)>,
    },
    /// The sessions of a folder, newest first, and the files that could not be read.
    SessionsLoaded {
        job: u64,
        sessions: Vec<(PathBuf, crate::io::session::SessionFile)>,
        errors: Vec<String>,
    },
}

enum Message {
    Work(Box<Command>),
    Shutdown,
}

/// Handle to the worker thread.
pub struct Worker {
    commands: Sender<Message>,
    events: Receiver<Event>,
    cancel: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    next_job: u64,
}

impl Worker {
    /// Start the thread `plumb-worker`; `wake` is called after every event.
    pub fn spawn(wake: Box<dyn Fn() + Send>) -> std::io::Result<Self> {
        let (ctx, crx) = bounded::<Message>(16);
        let (etx, erx) = bounded::<Event>(64);
        let cancel = Arc::new(AtomicBool::new(false));
        let flag = cancel.clone();
        let thread = std::thread::Builder::new().name("plumb-worker".into()).spawn(move || {
            while let Ok(Message::Work(cmd)) = crx.recv() {
                flag.store(false, Ordering::SeqCst);
                run(*cmd, &etx, &flag, &*wake);
            }
        })?;
        Ok(Self { commands: ctx, events: erx, cancel, thread: Some(thread), next_job: 1 })
    }

    /// A fresh job id.
    fn job_id(&mut self) -> u64 {
        self.next_job += 1;
        self.next_job
    }

    /// Queue the work `make` builds around a fresh job number: the number, or `None`
    /// when the queue is full or the thread is gone.
    pub fn submit(&mut self, make: impl FnOnce(u64) -> Command) -> Option<u64> {
        let job = self.job_id();
        self.send(make(job)).then_some(job)
    }

    /// Queue work; `false` when the queue is full or the thread is gone.
    pub fn send(&self, cmd: Command) -> bool {
        self.try_send(cmd).is_ok()
    }

    /// Queue work, or get it back when the queue is full or the thread is gone.
    pub fn try_send(&self, cmd: Command) -> Result<(), Box<Command>> {
        match self.commands.try_send(Message::Work(Box::new(cmd))) {
            Ok(()) => Ok(()),
            Err(e) => match e.into_inner() {
                Message::Work(c) => Err(c),
                // Only work goes through here; a shutdown has nothing to give back.
                Message::Shutdown => Ok(()),
            },
        }
    }

    /// Ask the running job to stop.
    pub fn cancel(&self) {
        self.cancel.store(true, Ordering::SeqCst);
    }

    /// Events that have arrived, without waiting.
    pub fn poll(&self) -> Vec<Event> {
        self.events.try_iter().collect()
    }

    /// Wait for the next event, up to `timeout`.
    pub fn wait(&self, timeout: std::time::Duration) -> Option<Event> {
        self.events.recv_timeout(timeout).ok()
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        self.cancel();
        let _ = self.commands.send(Message::Shutdown);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn run(cmd: Command, events: &Sender<Event>, cancel: &AtomicBool, wake: &dyn Fn()) {
    match cmd {
        Command::Fit { job, means, g, residual, initial_guess, gyro, known, mag } => {
            let progress = |iteration: usize, cost: f64| {
                if events.try_send(Event::FitProgress { job, iteration, cost }).is_ok() {
                    wake();
                }
                !cancel.load(Ordering::SeqCst)
            };
            let result = fit(&means, g, &FitOptions { residual, initial_guess, progress: Some(&progress) });
            let gyro = match (&result, gyro) {
                // On one of the pool's threads, as `plumb calibrate` runs: the fit's
                // parallel loops then start at home instead of being handed over each time.
                (Ok(out), Some(job)) => Some(rayon::scope(|_| job.run(&out.params)).map(Box::new)),
                _ => None,
            };
            let vector = match (&result, known) {
                (Ok(out), Some(k)) => {
                    let (list, matched) = *k;
                    Some(
                        crate::calib::known::listed_outcome(out, &means, matched, &list, g)
                            .map(|o| Box::new((o, list))),
                    )
                }
                _ => None,
            };
            let mag = match (&result, mag) {
                (Ok(out), Some(m)) => Some(m.run(Some(&out.params)).map(Box::new)),
                _ => None,
            };
            let _ = events.send(Event::FitDone { job, result: result.map(Box::new), gyro, vector, mag });
            wake();
        }
        Command::MagFit { job, mag, acc } => {
            let started = std::time::Instant::now();
            let result = mag.run(acc.as_ref()).map(Box::new);
            let seconds = started.elapsed().as_secs_f64();
            let _ = events.send(Event::MagFitDone { job, result, seconds });
            wake();
        }
        Command::SaveSession { dir, mut session } => {
            let result =
                session.save(&dir).map(|_| session.updated.clone()).map_err(|e| format!("{}: {e}", dir.display()));
            let _ = events.send(Event::SessionSaved { result });
            wake();
        }
        Command::WriteFile { path, bytes } => {
            let result = crate::io::result_file::write_atomically(&path, &bytes).map_err(|e| e.to_string());
            let _ = events.send(Event::FileWritten { path, result });
            wake();
        }
        Command::Noise { job, input } => {
            let started = std::time::Instant::now();
            let result = match input {
                NoiseInput::Live(snapshot) => snapshot.analyse().map_err(|e| e.to_string()),
                NoiseInput::File { path, gyro, read } => {
                    let rec = match &gyro {
                        Some(g) => crate::io::text::read_pair(&path, g, &read),
                        None => read_recording(&path, &read),
                    };
                    rec.map_err(|e| e.to_string()).and_then(|rec| {
                        crate::calib::noise::analyse(&rec, None).map_err(|e| format!("{}: {e}", path.display()))
                    })
                }
            };
            let seconds = started.elapsed().as_secs_f64();
            let _ = events.send(Event::NoiseDone { job, result: result.map(Box::new), seconds });
            wake();
        }
        Command::ResumeNoise { job, csv } => {
            let result = crate::io::noise_run::NoiseRun::resume(&csv).map(crate::io::noise_run::Handover::new);
            let _ = events.send(Event::NoiseResumed { job, result });
            wake();
        }
        Command::FindUnfinishedSession { job, dir } => {
            let offer = crate::io::session::unfinished_session(&dir).map(|(p, s)| (p, Box::new(s)));
            let _ = events.send(Event::UnfinishedSessionFound { job, offer });
            wake();
        }
        Command::LoadHistory { job, db, sessions, serial } => {
            let result = crate::io::catalogue::HistoryData::load(&db, &sessions, serial).map(Box::new);
            let _ = events.send(Event::HistoryLoaded { job, result });
            wake();
        }
        Command::IssueCertificate { job, result, lab, request, out, catalogue, sessions } => {
            let result =
                crate::io::certificate::issue_from_wizard(&result, &lab, &request, &out, &catalogue, &sessions);
            let _ = events.send(Event::CertificateIssued { job, out, result });
            wake();
        }
        Command::ReadSpec { job: _, path } => {
            let result = crate::io::spec::Spec::read(&path).map(Box::new);
            let _ = events.send(Event::SpecRead { path, result });
            wake();
        }
        Command::FindNoiseRun { job, dir } => {
            let offer = crate::io::noise_run::unfinished_run(&dir);
            let _ = events.send(Event::NoiseRunFound { job, offer });
            wake();
        }
        Command::LoadSessions { job, dir } => {
            let (sessions, errors) = crate::io::session::list_sessions(&dir);
            let _ = events.send(Event::SessionsLoaded { job, sessions, errors });
            wake();
        }
        Command::Analyse { job, path, read, g, options, mag } => {
            let _ = events.try_send(Event::AnalyseProgress { job, fraction: 0.0, stage: "reading" });
            wake();
            let refused = |e: crate::io::text::ReadError| {
                if let Some(r) = e.reading() {
                    let (reading, refused) = (Box::new(r.clone()), Some(e.to_string()));
                    let _ = events.send(Event::Read { job, path: path.clone(), reading, refused });
                }
                e.to_string()
            };
            let result = read_recording(&path, &read).map_err(refused).and_then(|recording| {
                if let Some(r) = recording.reading.clone() {
                    let _ = events.send(Event::Read { job, path: path.clone(), reading: r, refused: None });
                }
                let _ =
                    events.try_send(Event::AnalyseProgress { job, fraction: 0.3, stage: "finding static intervals" });
                wake();
                let progress = |f: f32| {
                    if events
                        .try_send(Event::AnalyseProgress { job, fraction: 0.3 + 0.7 * f, stage: "fitting" })
                        .is_ok()
                    {
                        wake();
                    }
                };
                calibrate_recording(&recording, g, &options, &progress)
                    .map(|calibration| {
                        let gyro = rayon::scope(|_| {
                            crate::calib::pipeline::calibrate_recording_gyro(
                                &recording,
                                &calibration,
                                crate::calib::gyro::GyroBiasMode::Auto,
                                options.detect.init_static_s,
                                None,
                            )
                        })
                        .map(|r| r.map_err(|e| format!("gyroscope not calibrated: {e}")));
                        let mag = crate::calib::pipeline::calibrate_recording_mag(
                            &recording,
                            Some(&calibration),
                            &options.detect,
                            &mag,
                        )
                        .map(|r| r.map_err(|e| format!("magnetometer not calibrated: {e}")));
                        Box::new(Analysis { path: path.clone(), recording, calibration, gyro, mag })
                    })
                    .map_err(|e| format!("{}: {e}", path.display()))
            });
            let _ = events.send(Event::AnalyseDone { job, result });
            wake();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::plan::targets;
    use std::time::Duration;

    #[test]
    fn fit_runs_on_the_named_thread_and_reports() {
        let woke = Arc::new(std::sync::atomic::AtomicUsize::new(0));
        let w2 = woke.clone();
        let mut w = Worker::spawn(Box::new(move || {
            assert_eq!(std::thread::current().name(), Some("plumb-worker"));
            w2.fetch_add(1, Ordering::SeqCst);
        }))
        .unwrap();
        let truth = Params::from_array([1.01, 0.99, 1.0, 0.001, 0.002, -0.001, 0.1, 0.0, -0.1]);
        let means: Vec<[f64; 3]> =
            targets(30).iter().map(|d| truth.distort([9.8 * d[0], 9.8 * d[1], 9.8 * d[2]])).collect();
        let job = w
            .submit(|job| Command::Fit {
                job,
                means,
                g: 9.8,
                residual: Residual::Squared,
                initial_guess: None,
                gyro: None,
                known: None,
                mag: None,
            })
            .expect("queued");
        let mut done = None;
        while let Some(e) = w.wait(Duration::from_secs(10)) {
            if let Event::FitDone { job: j, result, .. } = e {
                done = Some((j, result));
                break;
            }
        }
        let (j, r) = done.expect("fit finished");
        assert_eq!(j, job);
        assert!((r.unwrap().params.sx - 1.01).abs() < 1e-9);
        assert!(woke.load(Ordering::SeqCst) >= 1);
    }

    #[test]
    fn analyse_reports_a_missing_file_by_name() {
        let mut w = Worker::spawn(Box::new(|| {})).unwrap();
        let queued = w.submit(|job| Command::Analyse {
            job,
            path: "nope/missing.csv".into(),
            read: ReadOptions::default(),
            g: 9.8,
            options: CalibrateOptions::default(),
            mag: Default::default(),
        });
        assert!(queued.is_some());
        loop {
            match w.wait(Duration::from_secs(10)) {
                Some(Event::AnalyseDone { result, .. }) => {
                    let e = result.err().unwrap();
                    assert!(e.contains("nope/missing.csv"), "{e}");
                    break;
                }
                Some(_) => continue,
                None => panic!("no answer"),
            }
        }
    }
}
