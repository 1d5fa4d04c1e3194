//! The Noise screen's logic: starting, feeding, resuming and ending a live run, asking the
//! worker for the analysis (of the run so far, every few seconds, or of a file), and the
//! exports (Kalibr's imu.yaml, the curves as CSV, the HTML report).

use super::*;
use crate::io::noise_run::NoiseRun;
use crate::ui::noise::NoiseScreen;
use crate::worker::NoiseInput;

/// Shortest wait between two analyses of a growing run, s.
const REFRESH_S: f64 = 3.0;

impl PlumbApp {
    /// Where live noise runs are recorded.
    pub fn noise_dir(&self) -> PathBuf {
        self.settings.sessions_dir().join("noise")
    }

    pub(super) fn noise_action(&mut self, action: Action) {
        match action {
            Action::OpenNoise => {
                if self.noise_screen.is_none() {
                    // An unfinished run to offer: the worker reads the folder's side files.
                    let dir = self.noise_dir();
                    let looking = self.submit(|job| Command::FindNoiseRun { job, dir });
                    self.noise_screen = Some(NoiseScreen { looking, ..Default::default() });
                }
                self.show_noise = true;
                self.mag_screen = None;
                self.compare = None;
                self.history = None;
            }
            Action::CloseNoise => {
                if self.noise_screen.as_ref().is_some_and(|s| s.recording()) {
                    self.notify(Level::Info, "the noise run goes on recording: open Noise again to see it");
                } else {
                    self.noise_screen = None;
                }
                self.show_noise = false;
            }
            Action::NoiseStart => self.start_noise_run(),
            Action::NoiseStop => self.end_noise_run("stopped"),
            Action::NoiseResume => {
                // The recording is read back on the worker: it can be hours long.
                let Some((csv, _)) = self.noise_screen.as_mut().and_then(|s| s.resume_offer.take()) else { return };
                if let Some(job) = self.submit(|job| Command::ResumeNoise { job, csv: csv.clone() })
                    && let Some(s) = self.noise_screen.as_mut()
                {
                    s.job = Some(job);
                    s.status = Some(format!("reading {} back", csv.display()));
                }
            }
            Action::NoiseDiscardResume => {
                if let Some(s) = self.noise_screen.as_mut() {
                    s.resume_offer = None;
                }
            }
            Action::NoiseLoad => self.dialogs.request(DialogKind::OpenNoiseRecording, ""),
            Action::NoiseLoadPair => self.dialogs.request(DialogKind::OpenNoisePairAcc, ""),
            Action::NoiseExport(kind) => {
                let name = match kind {
                    DialogKind::SaveKalibr => "imu.yaml",
                    DialogKind::SaveNoiseCsv => "allan.csv",
                    _ => "noise-report.html",
                };
                self.dialogs.request(kind, name);
            }
            _ => {}
        }
    }

    fn start_noise_run(&mut self) {
        if !self.is_live() {
            self.notify(Level::Warning, "a live run needs a live source: choose the simulator or a device first");
            return;
        }
        let dir = self.noise_dir();
        let source = match (&self.sim, &self.device) {
            (Some(_), _) => "simulator".to_string(),
            (_, Some(d)) => d.spec.to_string(),
            _ => String::new(),
        };
        let Some(s) = self.noise_screen.as_mut() else { return };
        let started = humantime::format_rfc3339_seconds(std::time::SystemTime::now()).to_string();
        match NoiseRun::start(&dir, s.minutes * 60.0, &source, &started) {
            Ok(run) => {
                let text = format!("recording {:.0} min of a still IMU to {}", s.minutes, run.path.display());
                s.source = run.path.display().to_string();
                s.report = None;
                s.status = Some("keep the IMU still: the curve appears after about a minute".into());
                s.resume_offer = None;
                s.sent_len = 0;
                s.run = Some(run);
                self.notify(Level::Info, text);
            }
            Err(e) => self.notify(Level::Error, format!("the noise run cannot start: {e}")),
        }
    }

    fn end_noise_run(&mut self, how: &str) {
        let Some(s) = self.noise_screen.as_mut() else { return };
        let Some(run) = s.run.as_mut().filter(|r| !r.info.done) else { return };
        let text = match run.finish() {
            Ok(()) => Ok(format!(
                "the noise run {how} after {:.1} min ({} samples); kept in {}",
                run.elapsed_s() / 60.0,
                run.len(),
                run.path.display()
            )),
            Err(e) => Err(format!("the noise run ended, but {e}")),
        };
        match text {
            Ok(t) => self.notify(Level::Info, t),
            Err(t) => self.notify(Level::Error, t),
        }
        self.noise_refresh(true);
    }

    /// A live sample for the noise run, if one is recording.
    pub(super) fn feed_noise(
        run: &mut Option<NoiseScreen>,
        t: f64,
        acc: [f64; 3],
        gyro: Option<[f64; 3]>,
        units: Option<crate::calib::recording::GyroUnits>,
    ) {
        if let Some(r) = run.as_mut().and_then(|s| s.run.as_mut()) {
            r.push(t, acc, gyro, units);
        }
    }

    /// Each frame: end a run that is complete, and ask for a fresh analysis now and then.
    pub(super) fn update_noise(&mut self) {
        let Some(s) = self.noise_screen.as_mut() else { return };
        if let Some(e) = s.run.as_mut().and_then(|r| r.take_write_error()) {
            self.notify(Level::Error, format!("{e}; the run goes on in memory"));
        }
        let Some(s) = self.noise_screen.as_ref() else { return };
        if s.run.as_ref().is_some_and(|r| r.is_complete() && !r.info.done) {
            self.end_noise_run("is complete");
            return;
        }
        self.noise_refresh(false);
    }

    /// Send the run's samples so far to the worker, when none is in flight and the last one
    /// is old enough (or `now`).
    fn noise_refresh(&mut self, now: bool) {
        let clock = self.clock.now_s();
        let Some(s) = self.noise_screen.as_ref() else { return };
        let Some(run) = s.run.as_ref() else { return };
        let due = clock - s.sent_at_s >= REFRESH_S.max(2.0 * s.last_cost_s);
        // An ended run gets one last analysis of all its samples.
        let stale = run.info.done && s.sent_len != run.len();
        if s.job.is_some() || !(now || stale || (due && !run.info.done)) || run.len() < 100 {
            return;
        }
        let snapshot = Box::new(run.snapshot());
        let snapshot_len = run.len();
        if let Some(job) = self.submit(|job| Command::Noise { job, input: NoiseInput::Live(snapshot) })
            && let Some(s) = self.noise_screen.as_mut()
        {
            s.job = Some(job);
            s.sent_at_s = clock;
            s.sent_len = snapshot_len;
        }
    }

    /// Analyse a recording or bag chosen on the Noise screen (with the gyroscope's file of
    /// its own when the pair was asked for).
    pub(super) fn load_noise_file(&mut self, path: PathBuf, gyro: Option<PathBuf>) {
        if self.noise_screen.as_ref().is_some_and(|s| s.recording()) {
            self.notify(Level::Warning, "a noise run is recording: stop it before loading a file");
            return;
        }
        // The Source step's choices (the time unit, a rate for a file without times) apply here too.
        let read = self.settings.reading.apply(self.read_options());
        if let Some(job) = self.submit(|job| Command::Noise {
            job,
            input: NoiseInput::File { path: path.clone(), gyro: gyro.clone(), read: Box::new(read) },
        }) && let Some(s) = self.noise_screen.as_mut()
        {
            s.run = None;
            s.report = None;
            s.job = Some(job);
            s.source = match &gyro {
                Some(g) => format!("{} + {}", path.display(), g.display()),
                None => path.display().to_string(),
            };
            s.status = Some(format!("reading {}", path.display()));
        }
    }

    /// The worker's answer to [`Command::FindNoiseRun`]: offered unless a run has started since.
    pub(super) fn noise_run_found(&mut self, job: u64, offer: Option<(PathBuf, crate::io::noise_run::RunInfo)>) {
        if let Some(s) = self.noise_screen.as_mut()
            && s.looking == Some(job)
        {
            s.looking = None;
            if s.run.is_none() {
                s.resume_offer = offer;
            }
        }
    }

    pub(super) fn noise_resumed(&mut self, job: u64, result: Result<crate::io::noise_run::Handover, String>) {
        let Some(s) = self.noise_screen.as_mut().filter(|s| s.job == Some(job)) else { return };
        s.job = None;
        s.status = None;
        match result.and_then(|h| h.take().ok_or_else(|| "it was handed over already".to_string())) {
            Ok(run) => {
                let text = format!(
                    "resumed the noise run {} at {:.1} of {:.0} min: keep the IMU still",
                    run.path.display(),
                    run.elapsed_s() / 60.0,
                    run.info.target_s / 60.0
                );
                s.minutes = run.info.target_s / 60.0;
                s.source = run.path.display().to_string();
                s.sent_len = 0;
                s.run = Some(run);
                self.notify(Level::Info, text);
                self.noise_refresh(true);
            }
            Err(e) => self.notify(Level::Error, format!("the run cannot be resumed: {e}")),
        }
    }

    pub(super) fn noise_done(
        &mut self,
        job: u64,
        result: Result<Box<crate::calib::noise::NoiseReport>, String>,
        seconds: f64,
    ) {
        let Some(s) = self.noise_screen.as_mut().filter(|s| s.job == Some(job)) else { return };
        s.job = None;
        s.last_cost_s = seconds;
        match result {
            Ok(r) => {
                s.report = Some(*r);
                s.status = None;
            }
            Err(e) if s.run.is_some() => s.status = Some(e),
            Err(e) => {
                s.status = Some(e.clone());
                self.notify(Level::Error, e);
            }
        }
    }

    /// The text of a Noise screen export.
    pub(super) fn noise_export(&mut self, kind: DialogKind) -> Result<String, String> {
        let s = self.noise_screen.as_ref().ok_or("the Noise screen is closed")?;
        let r = s.report.as_ref().ok_or("no noise analysis yet: record or load a still IMU first")?;
        match kind {
            DialogKind::SaveKalibr => {
                let mut warnings = Vec::new();
                let topic = if s.rostopic.trim().is_empty() { "/imu0" } else { s.rostopic.trim() };
                let text = crate::io::noise::kalibr_yaml(r, topic, &mut warnings)?;
                for w in warnings {
                    self.notify(Level::Warning, w);
                }
                Ok(text)
            }
            DialogKind::SaveNoiseCsv => Ok(crate::io::noise::csv(r)),
            _ => Ok(crate::io::report::html_noise(self.result.as_ref(), r, &s.source)),
        }
    }
}
