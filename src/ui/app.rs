//! The wizard's state and what happens each frame: sources are pumped, worker events
//! and dialog answers handled, captures decided, then the views are drawn. UI actions
//! become [`Action`] values handled in one place ([`PlumbApp::handle`]).

use std::path::PathBuf;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::dialogs::{DialogKind, Dialogs};
use super::steps;
use crate::calib::capture::{
    CaptureSettings, LiveBuffer, NextTarget, NoiseFloor, Pose, Refusal, TargetState, check_separation, next_target,
    target_states,
};
use crate::calib::fit::{FitError, FitOutcome, Residual, norm_errors};
use crate::calib::gravity::Gravity;
use crate::calib::model::{Params, norm3};
use crate::calib::plan::{angle_deg, icosidodecahedron, normalize};
use crate::calib::recording::Units;
use crate::calib::simulate::{SimConfig, Simulator, random_truth};
use crate::io::result_file::{Metadata, RecordingContext, ResultFile, ResultInputs, mg};
use crate::io::session::{SESSION_FORMAT, SessionFile, SessionStatus, VerifyPose, new_session_id, unfinished_session};
use crate::io::text::ReadOptions;
use crate::worker::{Analysis, Command, Event, Worker};

/// Poses needed before a fit may be started by hand.
pub const MIN_POSES_FOR_FIT: usize = 12;
/// Verification poses needed.
pub const MIN_VERIFY_POSES: usize = 3;
/// Seconds of samples kept for the live plot and the capture.
pub const KEEP_S: f64 = 12.0;

/// Repaints the UI from another thread.
pub type Waker = std::sync::Arc<dyn Fn() + Send + Sync>;

/// The wizard steps, in order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Step {
    Source,
    StillCheck,
    Capture,
    Fit,
    Results,
    Verify,
}

impl Step {
    pub const ALL: [Step; 6] = [Step::Source, Step::StillCheck, Step::Capture, Step::Fit, Step::Results, Step::Verify];

    pub fn title(self) -> &'static str {
        match self {
            Step::Source => "Source",
            Step::StillCheck => "Still check",
            Step::Capture => "Capture poses",
            Step::Fit => "Fit",
            Step::Results => "Results",
            Step::Verify => "Verify",
        }
    }
}

/// Where samples come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum SourceKind {
    /// The built-in virtual IMU.
    Simulator,
    /// A recording file.
    Recording,
}

/// How local gravity is given.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum GravityMode {
    Standard,
    Value,
    Latitude,
}

/// Units choice for recordings (`None` = guess).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum UnitsChoice {
    Auto,
    Mps2,
    G,
    Raw,
}

/// Everything remembered between runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Settings {
    pub source: SourceKind,
    pub units: UnitsChoice,
    pub rate_hz: f64,
    pub gravity_mode: GravityMode,
    pub gravity_mps2: f64,
    pub latitude_deg: f64,
    pub height_m: f64,
    pub capture: CaptureSettings,
    pub still_check_s: f64,
    pub verify_tolerance_mg: f64,
    pub sessions_dir: Option<PathBuf>,
    pub metadata: Metadata,
    /// The virtual hand follows the guidance by itself.
    pub sim_follows: bool,
    pub sim_seed: u64,
    pub sim_rate_hz: f64,
    pub last_recording: Option<PathBuf>,
    pub show_help: bool,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            source: SourceKind::Simulator,
            units: UnitsChoice::Auto,
            rate_hz: 100.0,
            gravity_mode: GravityMode::Standard,
            gravity_mps2: 9.80665,
            latitude_deg: 45.0,
            height_m: 0.0,
            capture: CaptureSettings::default(),
            still_check_s: 10.0,
            verify_tolerance_mg: 5.0,
            sessions_dir: None,
            metadata: Metadata::default(),
            sim_follows: true,
            sim_seed: 1,
            sim_rate_hz: 100.0,
            last_recording: None,
            show_help: false,
        }
    }
}

impl Settings {
    /// The gravity these settings give.
    pub fn gravity(&self) -> Gravity {
        match self.gravity_mode {
            GravityMode::Standard => Gravity::standard(),
            GravityMode::Value => Gravity::given(self.gravity_mps2),
            GravityMode::Latitude => Gravity::wgs84(self.latitude_deg, self.height_m),
        }
    }

    /// The sessions folder (the platform data folder unless set).
    pub fn sessions_dir(&self) -> PathBuf {
        self.sessions_dir.clone().unwrap_or_else(|| {
            directories::ProjectDirs::from("org", "Plumb", "plumb")
                .map(|d| d.data_dir().join("sessions"))
                .unwrap_or_else(|| PathBuf::from("plumb-sessions"))
        })
    }
}

/// Wall-clock time, or virtual time that advances a fixed step per frame (tests).
#[derive(Debug, Clone, Copy)]
pub enum Clock {
    Real { start: Instant },
    Virtual { now_s: f64, step_s: f64 },
}

impl Clock {
    pub fn real() -> Self {
        Clock::Real { start: Instant::now() }
    }

    pub fn virtual_steps(step_s: f64) -> Self {
        Clock::Virtual { now_s: 0.0, step_s }
    }

    /// Seconds since start.
    pub fn now_s(&self) -> f64 {
        match self {
            Clock::Real { start } => start.elapsed().as_secs_f64(),
            Clock::Virtual { now_s, .. } => *now_s,
        }
    }

    fn tick(&mut self) {
        if let Clock::Virtual { now_s, step_s } = self {
            *now_s += *step_s;
        }
    }
}

/// A message for the user.
#[derive(Debug, Clone, PartialEq)]
pub struct Notice {
    pub level: Level,
    pub text: String,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Level {
    Info,
    Warning,
    Error,
}

/// The state of the fit.
#[derive(Debug, Clone, PartialEq)]
pub enum FitState {
    Idle,
    Running { job: u64, iteration: usize, cost: f64 },
    Done,
    Failed(String),
}

/// Still-check progress.
#[derive(Debug, Clone, PartialEq)]
pub struct StillCheck {
    pub started_s: f64,
    pub samples: Vec<[f64; 3]>,
}

/// Everything a user can do, handled in [`PlumbApp::handle`].
#[derive(Debug, Clone, PartialEq)]
pub enum Action {
    Goto(Step),
    ChooseSource(SourceKind),
    OpenRecording,
    LoadRecording(PathBuf),
    StartStillCheck,
    CaptureNow,
    SkipTarget,
    Undo,
    DeletePose(usize),
    Recapture(usize),
    StartFit,
    CancelFit,
    ToggleExclude(usize),
    ExportResult,
    SaveSession,
    CaptureVerify,
    ClearVerify,
    Resume,
    DiscardResume,
    NewSession,
    DismissNotice(usize),
    ToggleHelp,
    SetSimDirection([f64; 3]),
}

/// The wizard.
pub struct PlumbApp {
    pub settings: Settings,
    pub step: Step,
    pub clock: Clock,
    pub sim: Option<Simulator>,
    pub buffer: LiveBuffer,
    pub targets: Vec<[f64; 3]>,
    pub skipped: Vec<bool>,
    pub poses: Vec<Pose>,
    pub noise: Option<NoiseFloor>,
    pub still_check: Option<StillCheck>,
    pub next: Option<NextTarget>,
    pub fit_state: FitState,
    pub fit: Option<FitOutcome>,
    pub fit_before_mps2: Vec<f64>,
    pub result: Option<ResultFile>,
    pub analysis: Option<Box<Analysis>>,
    pub analysing: Option<(u64, f32, &'static str)>,
    pub verify: Vec<VerifyPose>,
    pub notices: Vec<Notice>,
    pub session: SessionFile,
    pub resume_offer: Option<(PathBuf, SessionFile)>,
    pub last_refusal: Option<String>,
    pub last_autosave: Option<String>,
    pub view: super::sphere::SphereView,
    pub results_view: super::sphere::SphereView,
    worker: Option<Worker>,
    wake: Option<Waker>,
    dialogs: Box<dyn Dialogs>,
    hand_ready_at: f64,
    hand_goal: Option<[f64; 3]>,
    verify_hand: usize,
    auto_fit_done: bool,
    frame_count: u64,
}

impl PlumbApp {
    /// A wizard with these settings. `wake` repaints the UI from other threads (`None` in tests).
    pub fn new(settings: Settings, clock: Clock, dialogs: Box<dyn Dialogs>, wake: Option<Waker>) -> Self {
        let resume_offer = unfinished_session(&settings.sessions_dir());
        let mut app = Self {
            step: Step::Source,
            clock,
            sim: None,
            buffer: LiveBuffer::new(100.0, KEEP_S, settings.capture.window_s),
            targets: icosidodecahedron(),
            skipped: vec![false; 30],
            poses: Vec::new(),
            noise: None,
            still_check: None,
            next: None,
            fit_state: FitState::Idle,
            fit: None,
            fit_before_mps2: Vec::new(),
            result: None,
            analysis: None,
            analysing: None,
            verify: Vec::new(),
            notices: Vec::new(),
            session: new_session(&settings),
            resume_offer,
            last_refusal: None,
            last_autosave: None,
            view: Default::default(),
            results_view: Default::default(),
            worker: None,
            wake,
            dialogs,
            hand_ready_at: 0.0,
            hand_goal: None,
            verify_hand: 0,
            auto_fit_done: false,
            frame_count: 0,
            settings,
        };
        if app.settings.source == SourceKind::Simulator {
            app.start_simulator();
        }
        app
    }

    /// Say something to the user.
    pub fn notify(&mut self, level: Level, text: impl Into<String>) {
        let text = text.into();
        if self.notices.last().is_some_and(|n| n.text == text) {
            return;
        }
        self.notices.push(Notice { level, text });
        if self.notices.len() > 6 {
            self.notices.remove(0);
        }
    }

    fn worker(&mut self) -> Option<&mut Worker> {
        if self.worker.is_none() {
            let wake = self.wake.clone();
            match Worker::spawn(Box::new(move || {
                if let Some(w) = &wake {
                    w();
                }
            })) {
                Ok(w) => self.worker = Some(w),
                Err(e) => self.notify(Level::Error, format!("could not start the background worker: {e}")),
            }
        }
        self.worker.as_mut()
    }

    /// The units of live samples and poses.
    pub fn units(&self) -> Units {
        match &self.analysis {
            Some(a) if self.settings.source == SourceKind::Recording => a.recording.units(),
            _ => Units::Mps2,
        }
    }

    /// The gravity in use.
    pub fn gravity(&self) -> Gravity {
        self.settings.gravity()
    }

    /// Whether samples arrive live.
    pub fn is_live(&self) -> bool {
        self.sim.is_some()
    }

    fn start_simulator(&mut self) {
        let config = SimConfig {
            seed: self.settings.sim_seed,
            rate_hz: self.settings.sim_rate_hz,
            gravity_mps2: self.gravity().value,
            ..Default::default()
        };
        self.sim = Some(Simulator::new(config, random_truth(self.settings.sim_seed)));
        self.buffer = LiveBuffer::new(config.rate_hz, KEEP_S, self.settings.capture.window_s);
        if let Some(n) = &self.noise {
            self.buffer.set_threshold(self.settings.capture.still_k * n.variance_norm);
        }
        self.hand_ready_at = self.clock.now_s() + 0.5;
    }

    /// The newest smoothed reading's up-direction (unit vector in the sensor frame).
    pub fn live_up(&self) -> Option<[f64; 3]> {
        let n = (0.2 * self.settings.sim_rate_hz).round() as usize;
        self.buffer.smoothed(n.max(1)).map(normalize)
    }

    /// Pose means used by the fit (excluded poses left out), and their poses.
    pub fn fit_poses(&self) -> Vec<&Pose> {
        match (&self.analysis, self.settings.source) {
            (Some(_), SourceKind::Recording) => self.poses.iter().filter(|p| !p.excluded).collect(),
            _ => self.poses.iter().filter(|p| !p.excluded).collect(),
        }
    }

    /// Target states.
    pub fn target_states(&self) -> Vec<TargetState> {
        target_states(&self.targets, &self.poses, &self.skipped, self.settings.capture.tolerance_deg)
    }

    // ------------------------------------------------------------------ frame

    /// Advance one frame of logic (time, sources, worker, dialogs, capture).
    pub fn tick(&mut self) {
        self.frame_count += 1;
        self.clock.tick();
        self.pump_sources();
        self.drive_hand();
        self.poll_worker();
        self.poll_dialogs();
        self.update_still_check();
        self.update_capture();
    }

    fn pump_sources(&mut self) {
        let now = self.clock.now_s();
        let Some(sim) = self.sim.as_mut() else { return };
        // Never more than 2 s of samples per frame, so a stalled UI cannot spiral.
        let max = (2.0 * sim.config().rate_hz) as usize;
        let mut n = 0;
        while sim.time_s() <= now && n < max {
            let (t, v) = sim.next_sample();
            self.buffer.push(t, v);
            n += 1;
        }
        if n == max {
            // Skip what could not be produced in time.
            while sim.time_s() <= now - 0.5 {
                let _ = sim.next_sample();
            }
        }
    }

    /// The virtual hand: in capture it turns to the next target after a short pause
    /// (with a few degrees of hand error); in verify it visits fresh orientations.
    fn drive_hand(&mut self) {
        if !self.settings.sim_follows {
            return;
        }
        let now = self.clock.now_s();
        let goal = match self.step {
            Step::Capture => self.next.as_ref().map(|n| self.targets[n.index]),
            Step::Verify => {
                let dirs =
                    [[0.6, 0.3, 0.74], [-0.5, 0.7, -0.5], [0.2, -0.9, 0.38], [-0.7, -0.2, 0.68], [0.1, 0.5, -0.86]];
                Some(normalize(dirs[self.verify_hand % dirs.len()]))
            }
            _ => None,
        };
        let Some(goal) = goal else { return };
        let Some(sim) = self.sim.as_mut() else { return };
        if !sim.is_holding() {
            self.hand_ready_at = now + 0.6;
            return;
        }
        if self.hand_goal == Some(goal) || now < self.hand_ready_at {
            return;
        }
        // A hand is not exact: aim up to 4° off, deterministically per goal.
        let k = (goal[0] * 7.0 + goal[1] * 13.0 + goal[2] * 17.0).sin();
        let aim = normalize([goal[0] + 0.05 * k, goal[1] - 0.04 * k, goal[2] + 0.03 * k]);
        sim.move_to(aim);
        self.hand_goal = Some(goal);
    }

    fn poll_worker(&mut self) {
        let Some(w) = self.worker.as_ref() else { return };
        for e in w.poll() {
            match e {
                Event::FitProgress { job, iteration, cost } => {
                    if let FitState::Running { job: j, .. } = self.fit_state
                        && j == job
                    {
                        self.fit_state = FitState::Running { job, iteration, cost };
                    }
                }
                Event::FitDone { job, result } => {
                    if matches!(self.fit_state, FitState::Running { job: j, .. } if j == job) {
                        self.fit_finished(result);
                    }
                }
                Event::AnalyseProgress { job, fraction, stage } => {
                    if self.analysing.is_some_and(|a| a.0 == job) {
                        self.analysing = Some((job, fraction, stage));
                    }
                }
                Event::AnalyseDone { job, result } => {
                    if self.analysing.is_some_and(|a| a.0 == job) {
                        self.analysing = None;
                        self.analysis_finished(result);
                    }
                }
            }
        }
    }

    fn poll_dialogs(&mut self) {
        while let Some((kind, path)) = self.dialogs.poll() {
            match (kind, path) {
                (_, None) => self.notify(Level::Info, "no file chosen"),
                (DialogKind::OpenRecording, Some(p)) => self.handle(Action::LoadRecording(p)),
                (DialogKind::SaveResult, Some(p)) => match &self.result {
                    Some(r) => match r.write(&p) {
                        Ok(()) => self.notify(Level::Info, format!("result written to {}", p.display())),
                        Err(e) => self.notify(
                            Level::Error,
                            format!("{}: cannot write the result: {e}; choose another folder", p.display()),
                        ),
                    },
                    None => self.notify(Level::Warning, "no result to export yet: run the fit first"),
                },
                (DialogKind::SaveSession, Some(p)) => {
                    self.sync_session();
                    let text = serde_json::to_string_pretty(&self.session).unwrap_or_default();
                    match crate::io::result_file::write_atomically(&p, text.as_bytes()) {
                        Ok(()) => self.notify(Level::Info, format!("session saved to {}", p.display())),
                        Err(e) => self.notify(Level::Error, format!("{}: cannot save the session: {e}", p.display())),
                    }
                }
            }
        }
    }

    fn update_still_check(&mut self) {
        let Some(check) = self.still_check.as_mut() else { return };
        let since = check.started_s;
        check.samples = self.buffer.since(since).map(|s| s.1).collect();
        let elapsed = self.clock.now_s() - since;
        if elapsed < self.settings.still_check_s {
            return;
        }
        let samples = std::mem::take(&mut check.samples);
        self.still_check = None;
        match NoiseFloor::measure(&samples) {
            Some(n) => {
                // A moving IMU shows in the check: its spread dwarfs a MEMS noise floor.
                let g = self.gravity().value;
                if n.rms() > 0.05 * g {
                    self.notify(
                        Level::Warning,
                        format!(
                            "the IMU moved during the still check (noise {:.3} m/s² rms): lay it down and check again",
                            n.rms()
                        ),
                    );
                    return;
                }
                self.buffer.set_threshold(self.settings.capture.still_k * n.variance_norm);
                self.noise = Some(n);
                self.notify(Level::Info, format!("noise floor {:.4} m/s² rms; stillness threshold set", n.rms()));
                self.step = Step::Capture;
                self.choose_next();
                self.autosave();
            }
            None => self.notify(Level::Error, "no samples arrived during the still check: check the source"),
        }
    }

    fn update_capture(&mut self) {
        if self.step == Step::Verify {
            return self.update_verify();
        }
        if self.step != Step::Capture || self.noise.is_none() {
            return;
        }
        if self.next.is_none() && self.poses.len() < self.targets.len() {
            self.choose_next();
        }
        let s = self.settings.capture;
        if s.auto_capture
            && let (Some(next), Some(up)) = (&self.next, self.live_up())
            && angle_deg(up, self.targets[next.index]) <= s.tolerance_deg
            && self.buffer.still_for_s() >= s.capture_s
        {
            let _ = self.capture(Some(next.index), false);
        }
        let pending = self.target_states().iter().filter(|t| **t == TargetState::Pending).count();
        if pending == 0
            && !self.auto_fit_done
            && self.poses.len() >= MIN_POSES_FOR_FIT
            && self.fit_state == FitState::Idle
        {
            self.auto_fit_done = true;
            self.handle(Action::StartFit);
        }
    }

    fn update_verify(&mut self) {
        let (Some(params), Some(_)) = (self.fit.as_ref().map(|f| f.params), self.live_up()) else { return };
        let s = self.settings.capture;
        if !s.auto_capture || self.buffer.still_for_s() < s.capture_s + 0.5 {
            return;
        }
        let Some(mean) = self.last_still_mean() else { return };
        let dir = normalize(params.apply(mean));
        let fresh = self.verify.iter().all(|v| angle_deg(normalize(params.apply(v.mean)), dir) > s.min_separation_deg)
            && self.poses.iter().all(|p| angle_deg(p.direction(), normalize(mean)) > 3.0);
        if fresh && self.verify.len() < 8 && self.settings.sim_follows {
            self.add_verify(mean, params);
        }
    }

    fn last_still_mean(&self) -> Option<[f64; 3]> {
        let end = self.buffer.last_time()?;
        let raw: Vec<[f64; 3]> = self.buffer.since(end - self.settings.capture.capture_s).map(|s| s.1).collect();
        (raw.len() >= 3).then(|| crate::calib::detect::mean_std(&raw).0)
    }

    fn add_verify(&mut self, mean: [f64; 3], params: Params) {
        let g = self.gravity().value;
        let err = mg(norm3(params.apply(mean)) - g, g);
        self.verify.push(VerifyPose { mean, error_mg: err, pass: err.abs() <= self.settings.verify_tolerance_mg });
        self.verify_hand += 1;
        self.autosave();
    }

    /// Capture a pose from the last `capture_s` seconds; `target` marks which target it was for.
    pub fn capture(&mut self, target: Option<usize>, manual: bool) -> Result<(), Refusal> {
        let s = self.settings.capture;
        let still = self.buffer.still_for_s();
        let result = (|| {
            let end = self.buffer.last_time().ok_or(Refusal::NoData)?;
            if still < s.capture_s {
                return Err(Refusal::NotStill { still_s: still, needed_s: s.capture_s });
            }
            let raw: Vec<[f64; 3]> = self.buffer.since(end - s.capture_s).map(|x| x.1).collect();
            let pose = Pose::from_samples(end - s.capture_s, end, raw, target);
            check_separation(&self.poses, pose.direction(), s.min_separation_deg)?;
            Ok(pose)
        })();
        match result {
            Ok(mut pose) => {
                if manual && pose.target.is_none() {
                    // A manual pose counts for the nearest target within tolerance.
                    let d = pose.direction();
                    pose.target = (0..self.targets.len())
                        .filter(|i| angle_deg(self.targets[*i], d) <= s.tolerance_deg)
                        .min_by(|a, b| angle_deg(self.targets[*a], d).total_cmp(&angle_deg(self.targets[*b], d)));
                }
                self.poses.push(pose);
                self.last_refusal = None;
                self.hand_goal = None;
                self.choose_next();
                self.autosave();
                Ok(())
            }
            Err(r) => {
                if manual || !matches!(r, Refusal::NotStill { .. }) {
                    self.last_refusal = Some(format!("pose refused: {r}"));
                }
                Err(r)
            }
        }
    }

    fn choose_next(&mut self) {
        let states = self.target_states();
        let pending: Vec<usize> = (0..self.targets.len()).filter(|i| states[*i] == TargetState::Pending).collect();
        let up = self.live_up().unwrap_or([0.0, 0.0, 1.0]);
        let params = self.fit.as_ref().map(|f| f.params).unwrap_or_default();
        let means: Vec<[f64; 3]> = self.poses.iter().map(|p| p.mean).collect();
        let n = (self.settings.capture.capture_s * self.settings.sim_rate_hz).max(1.0);
        let sigma = self.noise.map(|n| n.rms()).unwrap_or(0.01) / n.sqrt();
        self.next = next_target(
            &self.targets,
            &pending,
            &means,
            up,
            &params,
            self.gravity().value,
            sigma,
            self.settings.capture.order,
        );
    }

    // ------------------------------------------------------------------ fit

    fn fit_finished(&mut self, result: Result<Box<FitOutcome>, FitError>) {
        match result {
            Ok(out) => {
                let g = self.gravity();
                let poses: Vec<&Pose> = self.fit_poses();
                let means: Vec<[f64; 3]> = poses.iter().map(|p| p.mean).collect();
                let before = norm_errors(
                    &crate::calib::pipeline::baseline_params(self.units(), &means, g.value),
                    &means,
                    g.value,
                );
                let intervals: Vec<crate::calib::detect::Interval> = poses
                    .iter()
                    .map(|p| crate::calib::detect::Interval {
                        start_index: 0,
                        end_index: 0,
                        t_start: p.t_start,
                        t_end: p.t_end,
                        samples: p.raw.len().max(1),
                        mean: p.mean,
                        std: p.std,
                    })
                    .collect();
                let metadata = Metadata { source: self.source_label(), ..self.settings.metadata.clone() }.stamped();
                let result = match (&self.analysis, self.settings.source) {
                    (Some(a), SourceKind::Recording)
                        if poses.len() == a.calibration.intervals.len() && a.calibration.fit.params == out.params =>
                    {
                        let ctx = RecordingContext {
                            rate_hz: a.recording.rate_hz,
                            detect: Default::default(),
                            gravity: g,
                            units: self.units(),
                            residual: Residual::Squared,
                            metadata,
                            notices: a.recording.notices.clone(),
                        };
                        ResultFile::from_recording(&a.calibration, ctx)
                    }
                    _ => ResultFile::new(ResultInputs {
                        fit: &out,
                        intervals: &intervals,
                        before_mps2: &before,
                        gravity: g,
                        units: self.units(),
                        residual: Residual::Squared,
                        detector: None,
                        notices: Vec::new(),
                        metadata,
                    }),
                };
                self.fit_before_mps2 = before;
                self.result = Some(result);
                self.fit = Some(*out);
                self.fit_state = FitState::Done;
                self.session.status = SessionStatus::Fitted;
                self.step = Step::Results;
                self.autosave();
            }
            Err(FitError::Cancelled) => {
                self.fit_state = FitState::Idle;
                self.notify(Level::Info, "fit cancelled");
            }
            Err(e) => {
                self.fit_state = FitState::Failed(e.to_string());
                self.notify(
                    Level::Error,
                    format!("the fit failed: {e}. Capture more varied poses, or delete outliers, then fit again"),
                );
            }
        }
    }

    fn source_label(&self) -> String {
        match (self.settings.source, &self.analysis) {
            (SourceKind::Recording, Some(a)) => a.path.display().to_string(),
            (SourceKind::Recording, None) => "recording".into(),
            (SourceKind::Simulator, _) => format!("simulator (seed {})", self.settings.sim_seed),
        }
    }

    fn analysis_finished(&mut self, result: Result<Box<Analysis>, String>) {
        match result {
            Ok(a) => {
                self.poses = a
                    .calibration
                    .intervals
                    .iter()
                    .map(|iv| {
                        let raw =
                            a.recording.acc.get(iv.start_index..=iv.end_index).map(|s| s.to_vec()).unwrap_or_default();
                        let mut p = Pose::from_samples(iv.t_start, iv.t_end, raw, None);
                        p.mean = iv.mean;
                        p.std = iv.std;
                        p
                    })
                    .collect();
                for n in a.recording.notices.iter().chain(&a.calibration.notices) {
                    self.notices.push(Notice { level: Level::Info, text: n.clone() });
                }
                let fit = a.calibration.fit.clone();
                self.settings.last_recording = Some(a.path.clone());
                self.analysis = Some(a);
                let job = self.worker().map(|w| w.job_id()).unwrap_or(0);
                self.fit_state = FitState::Running { job, iteration: 0, cost: 0.0 };
                self.fit_finished(Ok(Box::new(fit)));
            }
            Err(e) => {
                self.notify(Level::Error, format!("{e}. Check the file, or set its units and rate on the Source step"))
            }
        }
    }

    // ------------------------------------------------------------------ sessions

    fn sync_session(&mut self) {
        self.session.metadata = self.settings.metadata.clone();
        self.session.gravity = self.gravity();
        self.session.capture = self.settings.capture;
        self.session.units = self.units();
        self.session.noise = self.noise;
        self.session.poses = self.poses.clone();
        self.session.skipped = self.skipped.clone();
        self.session.result = self.result.clone();
        self.session.verify = self.verify.clone();
    }

    /// Save the session atomically into the sessions folder.
    pub fn autosave(&mut self) {
        if self.settings.source == SourceKind::Recording {
            return;
        }
        self.sync_session();
        let dir = self.settings.sessions_dir();
        match self.session.save(&dir) {
            Ok(_) => self.last_autosave = Some(self.session.updated.clone()),
            Err(e) => self.notify(
                Level::Error,
                format!(
                    "{}: cannot autosave the session: {e}. Set another sessions folder on the Source step",
                    dir.display()
                ),
            ),
        }
    }

    fn resume(&mut self, s: SessionFile) {
        self.settings.metadata = s.metadata.clone();
        self.settings.capture = s.capture;
        self.poses = s.poses.clone();
        self.skipped =
            if s.skipped.len() == self.targets.len() { s.skipped.clone() } else { vec![false; self.targets.len()] };
        self.noise = s.noise;
        self.verify = s.verify.clone();
        self.session = s;
        self.session.status = SessionStatus::Capturing;
        self.settings.source = SourceKind::Simulator;
        if self.sim.is_none() {
            self.start_simulator();
        }
        if let Some(n) = self.noise {
            self.buffer.set_threshold(self.settings.capture.still_k * n.variance_norm);
            self.step = Step::Capture;
        } else {
            self.step = Step::StillCheck;
        }
        self.choose_next();
        self.notify(Level::Info, format!("resumed session {} with {} poses", self.session.id, self.poses.len()));
    }

    // ------------------------------------------------------------------ actions

    /// Carry out a user action.
    pub fn handle(&mut self, action: Action) {
        match action {
            Action::Goto(step) => {
                if self.can_go(step) {
                    self.step = step;
                }
            }
            Action::ChooseSource(kind) => {
                self.settings.source = kind;
                match kind {
                    SourceKind::Simulator => {
                        self.analysis = None;
                        if self.sim.is_none() {
                            self.start_simulator();
                        }
                    }
                    SourceKind::Recording => self.sim = None,
                }
            }
            Action::OpenRecording => self.dialogs.request(DialogKind::OpenRecording, ""),
            Action::LoadRecording(path) => {
                self.settings.source = SourceKind::Recording;
                self.sim = None;
                let read = ReadOptions {
                    units: match self.settings.units {
                        UnitsChoice::Auto => None,
                        UnitsChoice::Mps2 => Some(Units::Mps2),
                        UnitsChoice::G => Some(Units::G),
                        UnitsChoice::Raw => Some(Units::Raw),
                    },
                    ..Default::default()
                };
                let g = self.gravity().value;
                let Some(w) = self.worker() else { return };
                let job = w.job_id();
                if w.send(Command::Analyse {
                    job,
                    path: path.clone(),
                    read: read.clone(),
                    g,
                    options: Default::default(),
                }) {
                    self.analysing = Some((job, 0.0, "reading"));
                    self.poses.clear();
                    self.fit = None;
                    self.result = None;
                    self.step = Step::Source;
                } else {
                    self.notify(Level::Warning, "the worker is busy: try again in a moment");
                }
                let _ = read;
            }
            Action::StartStillCheck => {
                if !self.is_live() {
                    self.notify(
                        Level::Warning,
                        "the still check needs a live source: choose the simulator (or a device)",
                    );
                    return;
                }
                self.step = Step::StillCheck;
                self.still_check =
                    Some(StillCheck { started_s: self.buffer.last_time().unwrap_or(0.0), samples: Vec::new() });
            }
            Action::CaptureNow => {
                let t = self.next.as_ref().map(|n| n.index).filter(|i| {
                    self.live_up()
                        .is_some_and(|u| angle_deg(u, self.targets[*i]) <= self.settings.capture.tolerance_deg)
                });
                let _ = self.capture(t, true);
            }
            Action::SkipTarget => {
                if let Some(n) = self.next.take() {
                    self.skipped[n.index] = true;
                    self.hand_goal = None;
                    self.choose_next();
                    self.autosave();
                }
            }
            Action::Undo => {
                if self.poses.pop().is_some() {
                    self.choose_next();
                    self.autosave();
                }
            }
            Action::DeletePose(i) => {
                if i < self.poses.len() {
                    self.poses.remove(i);
                    self.choose_next();
                    self.autosave();
                }
            }
            Action::Recapture(i) => {
                if i < self.poses.len() {
                    let p = self.poses.remove(i);
                    let t = p.target.unwrap_or_else(|| {
                        let d = p.direction();
                        (0..self.targets.len())
                            .min_by(|a, b| angle_deg(self.targets[*a], d).total_cmp(&angle_deg(self.targets[*b], d)))
                            .unwrap_or(0)
                    });
                    self.skipped[t] = false;
                    self.next = Some(NextTarget {
                        index: t,
                        angle_deg: self.live_up().map(|u| angle_deg(u, self.targets[t])).unwrap_or(0.0),
                        reason: format!("re-capture of pose #{}", i + 1),
                    });
                    self.hand_goal = None;
                    self.step = Step::Capture;
                    self.autosave();
                }
            }
            Action::StartFit => {
                let means: Vec<[f64; 3]> = self.fit_poses().iter().map(|p| p.mean).collect();
                if means.len() < crate::calib::fit::MIN_POSES {
                    self.notify(Level::Warning, format!("{} poses: the fit needs at least 9", means.len()));
                    return;
                }
                if means.len() < 30 && self.settings.source == SourceKind::Simulator {
                    self.notify(
                        Level::Warning,
                        format!(
                            "fitting with {} of 30 poses: coverage is incomplete, the result may be weak",
                            means.len()
                        ),
                    );
                }
                let g = self.gravity().value;
                let initial_guess = self.fit.as_ref().map(|f| f.params);
                let Some(w) = self.worker() else { return };
                let job = w.job_id();
                if w.send(Command::Fit { job, means, g, residual: Residual::Squared, initial_guess }) {
                    self.fit_state = FitState::Running { job, iteration: 0, cost: 0.0 };
                    if self.step != Step::Results {
                        self.step = Step::Fit;
                    }
                } else {
                    self.notify(Level::Warning, "the worker is busy: try again in a moment");
                }
            }
            Action::CancelFit => {
                if let Some(w) = &self.worker {
                    w.cancel();
                }
            }
            Action::ToggleExclude(i) => {
                if let Some(p) = self.poses.get_mut(i) {
                    p.excluded = !p.excluded;
                    self.handle(Action::StartFit);
                }
            }
            Action::ExportResult => {
                let name = format!("{}-result.json", self.session.id);
                self.dialogs.request(DialogKind::SaveResult, &name);
            }
            Action::SaveSession => {
                let name = format!("{}.plumb-session.json", self.session.id);
                self.dialogs.request(DialogKind::SaveSession, &name);
            }
            Action::CaptureVerify => {
                let Some(params) = self.fit.as_ref().map(|f| f.params) else { return };
                if self.buffer.still_for_s() < self.settings.capture.capture_s {
                    self.last_refusal = Some(format!(
                        "hold still: still for {:.1} s of {:.1} s",
                        self.buffer.still_for_s(),
                        self.settings.capture.capture_s
                    ));
                    return;
                }
                if let Some(mean) = self.last_still_mean() {
                    self.add_verify(mean, params);
                }
            }
            Action::ClearVerify => self.verify.clear(),
            Action::Resume => {
                if let Some((_, s)) = self.resume_offer.take() {
                    self.resume(s);
                }
            }
            Action::DiscardResume => {
                if let Some((_, mut s)) = self.resume_offer.take() {
                    s.status = SessionStatus::Closed;
                    let _ = s.save(&self.settings.sessions_dir());
                }
            }
            Action::NewSession => {
                self.session.status = SessionStatus::Closed;
                self.autosave();
                self.session = new_session(&self.settings);
                self.poses.clear();
                self.skipped = vec![false; self.targets.len()];
                self.fit = None;
                self.result = None;
                self.fit_state = FitState::Idle;
                self.verify.clear();
                self.auto_fit_done = false;
                self.step = Step::Source;
            }
            Action::DismissNotice(i) => {
                if i < self.notices.len() {
                    self.notices.remove(i);
                }
            }
            Action::ToggleHelp => self.settings.show_help = !self.settings.show_help,
            Action::SetSimDirection(d) => {
                if let Some(sim) = self.sim.as_mut() {
                    sim.set_direction(d);
                }
            }
        }
    }

    /// Whether the step list may jump to a step now.
    pub fn can_go(&self, step: Step) -> bool {
        match step {
            Step::Source => true,
            Step::StillCheck => self.is_live(),
            Step::Capture => self.noise.is_some() && self.is_live(),
            Step::Fit => self.fit_poses().len() >= crate::calib::fit::MIN_POSES,
            Step::Results => self.fit.is_some(),
            Step::Verify => self.fit.is_some() && self.is_live(),
        }
    }

    /// What a step still needs, in words (for the step list).
    pub fn step_status(&self, step: Step) -> (bool, String) {
        match step {
            Step::Source => (
                self.is_live() || self.analysis.is_some(),
                if self.is_live() {
                    "simulator".into()
                } else if self.analysis.is_some() {
                    "recording loaded".into()
                } else {
                    "choose a source".into()
                },
            ),
            Step::StillCheck => match self.noise {
                Some(n) => (true, format!("{:.4} m/s² rms", n.rms())),
                None => (
                    false,
                    if self.is_live() {
                        format!("hold still {:.0} s", self.settings.still_check_s)
                    } else {
                        "live sources only".into()
                    },
                ),
            },
            Step::Capture if !self.is_live() => {
                (!self.poses.is_empty(), format!("{} poses from the recording", self.poses.len()))
            }
            Step::Capture => {
                (self.poses.len() >= self.targets.len(), format!("{} / {} poses", self.poses.len(), self.targets.len()))
            }
            Step::Fit => match &self.fit_state {
                FitState::Running { iteration, .. } => (false, format!("running, iteration {iteration}")),
                FitState::Failed(_) => (false, "failed".into()),
                _ if self.fit.is_some() => (true, "done".into()),
                _ => (false, format!("needs {MIN_POSES_FOR_FIT}+ poses")),
            },
            Step::Results => (
                self.fit.is_some(),
                self.result
                    .as_ref()
                    .map(|r| format!("{:.3} mg rms", r.fit.rms_after_mg))
                    .unwrap_or_else(|| "after the fit".into()),
            ),
            Step::Verify => {
                let passed = self.verify.iter().filter(|v| v.pass).count();
                (
                    self.verify.len() >= MIN_VERIFY_POSES && passed == self.verify.len(),
                    format!("{} / {MIN_VERIFY_POSES} poses", self.verify.len()),
                )
            }
        }
    }

    /// The whole UI, inside any `Ui` (the window's, or a test harness's).
    pub fn ui_contents(&mut self, ui: &mut egui::Ui) {
        self.tick();
        self.keyboard(ui.ctx());
        self.dropped_files(ui.ctx());
        let mut actions = Vec::new();
        steps::frame(ui, self, &mut actions);
        for a in actions {
            self.handle(a);
        }
        if self.is_live() || self.analysing.is_some() || matches!(self.fit_state, FitState::Running { .. }) {
            ui.ctx().request_repaint();
        }
    }

    fn keyboard(&mut self, ctx: &egui::Context) {
        use egui::{Key, Modifiers};
        if ctx.memory(|m| m.focused().is_some()) {
            return; // typing into a field
        }
        let (space, skip, undo, fit, help) = ctx.input_mut(|i| {
            (
                i.consume_key(Modifiers::NONE, Key::Space),
                i.consume_key(Modifiers::NONE, Key::S),
                i.consume_key(Modifiers::COMMAND, Key::Z),
                i.consume_key(Modifiers::NONE, Key::F),
                i.consume_key(Modifiers::NONE, Key::F1),
            )
        });
        if space {
            self.handle(if self.step == Step::Verify { Action::CaptureVerify } else { Action::CaptureNow });
        }
        if skip && self.step == Step::Capture {
            self.handle(Action::SkipTarget);
        }
        if undo && self.step == Step::Capture {
            self.handle(Action::Undo);
        }
        if fit && self.fit_poses().len() >= MIN_POSES_FOR_FIT {
            self.handle(Action::StartFit);
        }
        if help {
            self.settings.show_help = !self.settings.show_help;
        }
    }

    fn dropped_files(&mut self, ctx: &egui::Context) {
        let dropped: Vec<PathBuf> = ctx.input(|i| i.raw.dropped_files.iter().map(|f| f.path().to_path_buf()).collect());
        if let Some(p) = dropped.into_iter().next() {
            self.handle(Action::LoadRecording(p));
        }
    }

    /// Frames drawn so far.
    pub fn frames(&self) -> u64 {
        self.frame_count
    }
}

fn new_session(settings: &Settings) -> SessionFile {
    SessionFile {
        format: SESSION_FORMAT.into(),
        id: new_session_id(),
        status: SessionStatus::Capturing,
        updated: String::new(),
        metadata: settings.metadata.clone(),
        units: Units::Mps2,
        gravity: settings.gravity(),
        capture: settings.capture,
        noise: None,
        poses: Vec::new(),
        skipped: vec![false; 30],
        result: None,
        verify: Vec::new(),
    }
}

impl eframe::App for PlumbApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.ui_contents(ui);
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        eframe::set_value(storage, eframe::APP_KEY, &self.settings);
    }
}
