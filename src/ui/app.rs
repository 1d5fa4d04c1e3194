//! The wizard's state and what happens each frame: sources are pumped, worker events
//! and dialog answers handled, captures decided, then the views are drawn. UI actions
//! become [`Action`] values handled in one place ([`PlumbApp::handle`]).

use std::path::PathBuf;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use super::dialogs::{DialogKind, Dialogs};
use super::steps;
use crate::calib::capture::{
    CaptureSettings, LiveBuffer, NextTarget, NoiseFloor, Pose, Refusal, TargetState, check_separation, target_states,
};
use crate::calib::fit::{FitError, FitOutcome, Residual};
use crate::calib::gravity::Gravity;
use crate::calib::model::{Params, norm3};
use crate::calib::plan::{angle_deg, icosidodecahedron, normalize};
use crate::calib::recording::Units;
use crate::calib::simulate::{SimConfig, Simulator, random_truth};
use crate::io::result_file::{Metadata, RecordingContext, ResultFile, mg};
use crate::io::session::{SESSION_FORMAT, SessionFile, SessionStatus, StreamRecord, VerifyPose};
use crate::io::text::ReadOptions;
use crate::worker::{Analysis, Command, Event, Worker};

mod actions;
mod connection;
mod fitting;
mod live;
mod magnetometer;
mod noise;
mod reading;
mod sessions;

pub use magnetometer::{FieldMode, FieldSettings, MagLog, MagScreen};
pub use reading::{ReadingChoice, ReadingEdit, RoleChoice, TimeUnitChoice};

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
    /// A live device: serial port, UDP, TCP, or a file replayed as a live stream.
    Device,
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
    /// The stated standard uncertainty of a measured `gravity_mps2`, m/s² (0: none stated).
    pub gravity_u_mps2: f64,
    pub latitude_deg: f64,
    pub height_m: f64,
    pub capture: CaptureSettings,
    pub still_check_s: f64,
    pub verify_tolerance_mg: f64,
    /// A verify turn passes when the calibrated gyroscope's direction is within this, degrees.
    pub verify_turn_tolerance_deg: f64,
    pub sessions_dir: Option<PathBuf>,
    /// The catalogue of calibrations (`PLUMB_HOME`'s, or the platform data folder's, unless set).
    pub catalogue: Option<PathBuf>,
    pub metadata: Metadata,
    /// The virtual hand follows the guidance by itself.
    pub sim_follows: bool,
    pub sim_seed: u64,
    pub sim_rate_hz: f64,
    pub last_recording: Option<PathBuf>,
    pub show_help: bool,
    /// The export format last chosen on the Results step (a name from `Format::ALL`).
    pub export_format: String,
    /// The live device last set up.
    pub device: super::device::DeviceSettings,
    /// Draw live screens at 15 frames a second while the IMU moves and 5 while it is still
    /// (a GPU makes that cheap); otherwise 10 and 3, which a software renderer can afford.
    pub smooth_live_view: bool,
    /// How the recording is read beyond its units: time unit, columns, gyroscope unit.
    pub reading: ReadingChoice,
    /// Known orientations for capture: a built-in set (6, 12, 18, 24, robot30) or a CSV
    /// file's path; empty: the wizard's own 30 targets.
    pub pose_list: String,
    /// The lab's settings for certificates (`None`: lab.toml in the data folder).
    pub lab: Option<PathBuf>,
    /// The last customer a certificate was issued to.
    pub customer: String,
    /// The Earth's field the magnetometer is checked against (and scaled to).
    pub field: FieldSettings,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            source: SourceKind::Simulator,
            units: UnitsChoice::Auto,
            rate_hz: 100.0,
            gravity_mode: GravityMode::Standard,
            gravity_mps2: 9.80665,
            gravity_u_mps2: 0.0,
            latitude_deg: 45.0,
            height_m: 0.0,
            capture: CaptureSettings::default(),
            still_check_s: 10.0,
            verify_tolerance_mg: 5.0,
            verify_turn_tolerance_deg: 0.5,
            sessions_dir: None,
            catalogue: None,
            metadata: Metadata::default(),
            sim_follows: true,
            sim_seed: 1,
            sim_rate_hz: 100.0,
            last_recording: None,
            show_help: false,
            export_format: "json".into(),
            device: Default::default(),
            smooth_live_view: false,
            reading: ReadingChoice::default(),
            pose_list: String::new(),
            lab: None,
            customer: String::new(),
            field: FieldSettings::default(),
        }
    }
}

impl Settings {
    /// The gravity these settings give.
    pub fn gravity(&self) -> Gravity {
        match self.gravity_mode {
            GravityMode::Standard => Gravity::standard(),
            GravityMode::Value => Gravity {
                u_mps2: (self.gravity_u_mps2 > 0.0).then_some(self.gravity_u_mps2),
                ..Gravity::given(self.gravity_mps2)
            },
            GravityMode::Latitude => Gravity::wgs84(self.latitude_deg, self.height_m),
        }
    }

    /// The catalogue's file (`PLUMB_HOME`'s, or the platform data folder's, unless set).
    pub fn catalogue_path(&self) -> PathBuf {
        self.catalogue.clone().unwrap_or_else(crate::io::home::catalogue_path)
    }

    /// The sessions folder (`PLUMB_HOME`'s, or the platform data folder's, unless set).
    pub fn sessions_dir(&self) -> PathBuf {
        self.sessions_dir.clone().unwrap_or_else(crate::io::home::sessions_dir)
    }

    /// The lab's settings for certificates.
    pub fn lab_path(&self) -> PathBuf {
        self.lab.clone().unwrap_or_else(crate::io::certificate::home_lab_path)
    }
}

/// The last samples of a device that went quiet, kept on screen (greyed) until data returns,
/// with the wall-clock time they stopped.
#[derive(Debug, Clone)]
pub struct Stale {
    pub buffer: LiveBuffer,
    /// "12:04:31 UTC".
    pub since: String,
}

/// The Results screen's certificate panel: who it is for, whether it amends, and what the
/// last issue said.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CertificateForm {
    /// Whether the lab's settings file was there when the panel opened or it was chosen
    /// (looked at then, not at every frame).
    pub lab_found: bool,
    pub amend: bool,
    pub reason: String,
    /// The job of the certificate being issued.
    pub issuing: Option<u64>,
    /// The last issue's outcome: the number and file, or why not.
    pub said: Option<Result<String, String>>,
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
}

/// Everything a user can do, handled in [`PlumbApp::handle`].
#[derive(Debug, Clone, PartialEq)]
pub enum Action {
    Goto(Step),
    ChooseSource(SourceKind),
    OpenRecording,
    LoadRecording(PathBuf),
    /// Read the recording again with the roles and units chosen in "How the file is read".
    ReadAgain(Box<ReadingChoice>),
    StartStillCheck,
    CaptureNow,
    SkipTarget,
    Undo,
    DeletePose(usize),
    Recapture(usize),
    StartFit,
    CancelFit,
    ToggleExclude(usize),
    /// Leave the gyroscope's turn that starts at the pose ending at this time (s) out of its fit, or use it again.
    ToggleTurn(f64),
    SaveSession,
    CaptureVerify,
    ClearVerify,
    Resume,
    DiscardResume,
    NewSession,
    DismissNotice(usize),
    OpenCompare,
    CloseCompare,
    CompareGroupByProcedure,
    CompareSetGroup(usize, Option<String>),
    CompareSort(super::compare::SortKey),
    ExportCompare(DialogKind),
    /// Export the result in a format, or the report.
    ExportAs(DialogKind),
    /// Choose a device model's specification to judge the results against.
    ChooseSpec,
    /// Open the History screen (the catalogue's devices), show a device's history, close it.
    OpenHistory,
    HistoryDevice(String),
    CloseHistory,
    /// Judge the results against no specification.
    ClearSpec,
    /// The certificate panel: open, close, choose the lab's settings, issue (a file dialog).
    OpenCertificate,
    CloseCertificate,
    ChooseLab,
    IssueCertificate,
    ToggleHelp,
    SetSimDirection([f64; 3]),
    /// Open the live device set up in the settings.
    ConnectDevice,
    DisconnectDevice,
    /// List the serial ports again.
    RefreshPorts,
    /// Choose a file to replay.
    BrowseReplay,
    /// Show the Noise screen.
    OpenNoise,
    /// Leave it (a run that is recording goes on).
    CloseNoise,
    /// Start a live run of the chosen length.
    NoiseStart,
    /// End the live run now.
    NoiseStop,
    /// Resume the unfinished run found.
    NoiseResume,
    NoiseDiscardResume,
    /// Choose a still recording or bag to analyse.
    NoiseLoad,
    /// Load an accelerometer file and its gyroscope file (imu_tk's pair) on the Noise screen.
    NoiseLoadPair,
    /// Export imu.yaml, the curves or the report.
    NoiseExport(DialogKind),
    /// Show the Magnetometer screen (turn the IMU freely; the fit re-runs as points arrive).
    OpenMag,
    /// Leave it.
    CloseMag,
    /// Let the Magnetometer screen's result join the session now.
    MagUse,
    /// The Capture sphere shows the field's coverage (`true`) or gravity.
    CaptureShowsField(bool),
}

/// The wizard.
pub struct PlumbApp {
    pub settings: Settings,
    pub step: Step,
    pub clock: Clock,
    pub sim: Option<Simulator>,
    /// The live device, while one is open.
    pub device: Option<super::device::Device>,
    /// Serial ports found: (path, description).
    pub ports: Vec<(String, String)>,
    pub buffer: LiveBuffer,
    /// The device's temperature over the buffer's time span: (time s, °C).
    pub temps: std::collections::VecDeque<(f64, f64)>,
    /// The first temperature of this device connection, °C (the drift is shown against it).
    pub temp_start_c: Option<f64>,
    /// A live device's angular rate over the session, for its gyroscope's calibration.
    pub gyro_log: GyroLog,
    /// A live device's magnetic field over the session, for its magnetometer's calibration.
    pub mag_log: MagLog,
    /// The Magnetometer screen, when open.
    pub mag_screen: Option<MagScreen>,
    /// The last magnetometer calibration of the session (Results draws it) and the field
    /// samples it was fitted from (raw, thinned).
    pub mag_calibration: Option<crate::calib::mag::MagCalibration>,
    pub mag_points: Vec<[f64; 3]>,
    /// What the session keeps of the magnetometer the result has (the samples it was fitted from).
    pub mag_used: Option<crate::io::session::SessionMag>,
    /// The Capture sphere shows the field's coverage instead of gravity.
    pub capture_shows_field: bool,
    /// The gyroscope during the still check: its samples (for the bias, as imu_tk takes it
    /// from the initial still interval) and per-axis mean and standard deviation.
    pub still_gyro: Option<StillGyro>,
    /// The white-noise density the still check saw (overlapping Allan deviation's −½ stretch),
    /// per axis: accelerometer in m/s²/√Hz, gyroscope in its units/√Hz (`None`: not seen).
    pub still_density: Option<StillDensity>,
    /// Turns the user left out of the gyroscope's fit, by the end time of the pose they start from.
    pub gyro_leave_out: Vec<f64>,
    /// The up-direction drawn in the last frame (whether the picture is moving).
    last_frame_up: Option<[f64; 3]>,
    /// When the gyroscope's log was last trimmed (its time line, s).
    gyro_trimmed_at: f64,
    /// Added to the simulator's sample times: a resumed session's time line goes on after
    /// everything it captured, as a device's does.
    sim_offset_s: f64,
    pub targets: Vec<[f64; 3]>,
    /// The pose list the targets come from, when there is one (each target's words).
    pub pose_list: Option<crate::calib::orientations::PoseList>,
    pub skipped: Vec<bool>,
    pub poses: Vec<Pose>,
    pub noise: Option<NoiseFloor>,
    pub still_check: Option<StillCheck>,
    pub next: Option<NextTarget>,
    pub fit_state: FitState,
    pub fit: Option<FitOutcome>,
    pub fit_before_mps2: Vec<f64>,
    pub result: Option<ResultFile>,
    /// The History screen, when open.
    pub history: Option<crate::ui::history::HistoryScreen>,
    /// The last samples of a device that went quiet, greyed on the live plots until data returns.
    pub stale: Option<Stale>,
    /// The certificate panel of the Results screen, when open.
    pub certificate: Option<CertificateForm>,
    /// The device model's specification the results are judged against, and its file.
    pub spec: Option<(crate::io::spec::Spec, PathBuf)>,
    pub analysis: Option<Box<Analysis>>,
    /// How the last recording was read (kept when its calibration, or a later read, fails,
    /// so that its roles can still be changed), and its roles as the user is editing them.
    pub reading: Option<Box<crate::calib::reading::Reading>>,
    pub reading_edit: Option<ReadingEdit>,
    /// Why the last recording gave no calibration (or could not be read), shown on the Source step.
    pub analysis_error: Option<String>,
    pub analysing: Option<(u64, f32, &'static str)>,
    pub verify: Vec<VerifyPose>,
    pub notices: Vec<Notice>,
    pub session: SessionFile,
    pub resume_offer: Option<(PathBuf, SessionFile)>,
    /// The worker's job looking for an unfinished session at start (`None`: not looking,
    /// or its answer is no longer wanted). The UI thread reads no session file.
    pub resume_looking: Option<u64>,
    /// Session saves sent to the worker and not yet confirmed.
    pub saves_in_flight: usize,
    /// Files (exports, report, comparisons) sent to the worker and not yet written.
    pub writes_in_flight: usize,
    /// The Compare screen, when open.
    pub compare: Option<super::compare::CompareScreen>,
    /// The Noise screen's state (kept while a run records with the screen hidden).
    pub noise_screen: Option<super::noise::NoiseScreen>,
    /// Whether the Noise screen is on show.
    pub show_noise: bool,
    pub last_refusal: Option<String>,
    pub last_autosave: Option<String>,
    pub view: super::sphere::SphereView,
    pub results_view: super::sphere::SphereView,
    /// The field sphere's view (Results and the Magnetometer screen).
    pub mag_view: super::sphere::SphereView,
    worker: Option<Worker>,
    wake: Option<Waker>,
    dialogs: Box<dyn Dialogs>,
    hand_ready_at: f64,
    hand_goal: Option<[f64; 3]>,
    verify_hand: usize,
    /// The virtual hand's place in its tour on the Magnetometer screen.
    mag_hand: usize,
    auto_fit_done: bool,
    /// Free capture: the stream time from which still runs may be poses (after the still check).
    free_since: Option<f64>,
    frame_count: u64,
}

impl PlumbApp {
    /// A wizard with these settings. `wake` repaints the UI from other threads (`None` in tests).
    pub fn new(settings: Settings, clock: Clock, dialogs: Box<dyn Dialogs>, wake: Option<Waker>) -> Self {
        let mut app = Self {
            step: Step::Source,
            clock,
            sim: None,
            device: None,
            ports: Vec::new(),
            buffer: LiveBuffer::new(100.0, KEEP_S, settings.capture.window_s),
            temps: Default::default(),
            temp_start_c: None,
            gyro_log: GyroLog::default(),
            mag_log: MagLog::default(),
            mag_view: Default::default(),
            mag_screen: None,
            mag_calibration: None,
            mag_points: Vec::new(),
            mag_used: None,
            capture_shows_field: false,
            still_gyro: None,
            still_density: None,
            gyro_leave_out: Vec::new(),
            last_frame_up: None,
            gyro_trimmed_at: f64::NEG_INFINITY,
            sim_offset_s: 0.0,
            targets: icosidodecahedron(),
            pose_list: None,
            skipped: vec![false; 30],
            poses: Vec::new(),
            noise: None,
            still_check: None,
            next: None,
            fit_state: FitState::Idle,
            fit: None,
            fit_before_mps2: Vec::new(),
            result: None,
            spec: None,
            history: None,
            certificate: None,
            stale: None,
            analysis: None,
            reading: None,
            reading_edit: None,
            analysis_error: None,
            analysing: None,
            verify: Vec::new(),
            notices: Vec::new(),
            session: new_session(&settings, ""),
            resume_offer: None,
            resume_looking: None,
            compare: None,
            noise_screen: None,
            show_noise: false,
            saves_in_flight: 0,
            writes_in_flight: 0,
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
            mag_hand: 0,
            auto_fit_done: false,
            free_since: None,
            frame_count: 0,
            settings,
        };
        if app.settings.source == SourceKind::Simulator {
            app.start_simulator();
        }
        // An unfinished session to offer: the worker reads the session files (a folder of
        // them can be many MB), so the first frame does not wait for them.
        let dir = app.settings.sessions_dir();
        app.resume_looking = app.submit(|job| Command::FindUnfinishedSession { job, dir });
        app
    }

    /// The worker's answer to [`Command::FindUnfinishedSession`]: offered unless poses have
    /// been captured since.
    pub(crate) fn unfinished_session_found(&mut self, job: u64, offer: Option<(PathBuf, Box<SessionFile>)>) {
        if self.resume_looking == Some(job) {
            self.resume_looking = None;
            if self.poses.is_empty() {
                self.resume_offer = offer.map(|(p, s)| (p, *s));
            }
        }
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

    /// [`Worker::submit`] to the worker (started if it is not yet): the job, or `None`
    /// when it could not be queued.
    fn submit(&mut self, make: impl FnOnce(u64) -> Command) -> Option<u64> {
        self.worker()?.submit(make)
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
        self.sim.is_some() || self.device.is_some()
    }

    /// Whether the screen on show draws live samples (the arrow, the stillness meter, the
    /// last seconds, the device panel).
    pub fn shows_live_samples(&self) -> bool {
        self.compare.is_none()
            && !self.show_noise
            && (matches!(self.step, Step::StillCheck | Step::Capture | Step::Verify)
                || (self.step == Step::Source && self.device.is_some()))
    }

    /// The rate of the live samples, Hz: the device's measured rate, else the simulator's.
    pub fn sample_rate_hz(&self) -> f64 {
        match &self.device {
            Some(d) => d.rate_hz().unwrap_or(self.buffer.rate_hz()),
            None => self.settings.sim_rate_hz,
        }
    }

    /// Now on the time line of the samples: a device's (its own clock, or arrival times)
    /// when one is open, so that holding still 2 s means 2 s of its samples; else the clock.
    pub fn stream_now(&self) -> f64 {
        match (&self.device, self.buffer.last_time()) {
            (Some(_), Some(t)) => t,
            _ => self.clock.now_s() + self.sim_offset_s,
        }
    }

    /// The live device is open but sends nothing (unplugged, stream lost, replay ended).
    pub fn device_down(&self) -> Option<String> {
        let d = self.device.as_ref()?;
        (!d.status.connected).then(|| d.status.last_error.clone().unwrap_or_else(|| "no data".into()))
    }

    fn start_simulator(&mut self) {
        let config = SimConfig {
            seed: self.settings.sim_seed,
            rate_hz: self.settings.sim_rate_hz,
            gravity_mps2: self.gravity().value,
            // A 9-axis IMU: the expected field of the Source step (the model's inclination
            // with it), else 48 µT dipping 64°; its own iron and alignment drawn from the seed.
            mag: Some(crate::calib::simulate::MagSim {
                truth: crate::calib::simulate::random_mag_truth(self.settings.sim_seed),
                field_world_ut: match self.settings.expected_field() {
                    Ok(Some(e)) => crate::calib::simulate::MagSim::field(e.f_ut, e.inclination_deg.unwrap_or(64.0)),
                    _ => crate::calib::simulate::MagSim::field(48.0, 64.0),
                },
                noise_ut: 0.1,
            }),
            ..Default::default()
        };
        self.sim = Some(Simulator::new(config, random_truth(self.settings.sim_seed)));
        self.gyro_log.clear();
        self.mag_log.clear();
        self.mag_log.units = Some(crate::calib::mag::MagUnits::Ut);
        self.buffer = LiveBuffer::new(config.rate_hz, KEEP_S, self.settings.capture.window_s);
        if let Some(n) = &self.noise {
            self.buffer.set_threshold(self.settings.capture.still_k * n.variance_norm);
        }
        self.hand_ready_at = self.clock.now_s() + 0.5;
    }

    /// What the live device's readings probably are, when they cannot be an acceleration in
    /// the units chosen (a raw stream read as m/s², say).
    pub fn units_hint(&self) -> Option<String> {
        let d = self.device.as_ref()?;
        if matches!(d.spec, crate::source::spec::SourceSpec::Xsens { .. }) {
            return None; // the MTi says its own units
        }
        let n = (0.5 * self.sample_rate_hz()).round() as usize;
        let norm = norm3(self.buffer.smoothed(n.max(1))?);
        super::device::units_hint(self.settings.device.units, norm)
    }

    /// The live samples come with a gyroscope (its last sample within a second of theirs).
    pub fn has_live_gyro(&self) -> bool {
        match (self.gyro_log.times.last(), self.buffer.last_time()) {
            (Some(g), Some(a)) => a - g < 1.0,
            _ => false,
        }
    }

    /// The newest smoothed reading's up-direction (unit vector in the sensor frame).
    pub fn live_up(&self) -> Option<[f64; 3]> {
        let n = (0.2 * self.sample_rate_hz()).round() as usize;
        self.buffer.smoothed(n.max(1)).map(normalize)
    }

    /// The gyroscope's part of a live fit: the angular rate logged over the session and the
    /// fitted poses' spans; `None` without a gyroscope (or for a recording, analysed whole).
    pub fn gyro_job(&self) -> Option<Box<crate::worker::GyroJob>> {
        if self.settings.source == SourceKind::Recording {
            return self.recording_gyro_job();
        }
        // The same samples and poses the session file keeps, so `plumb refit` fits the same.
        let g = self.session_gyro()?;
        Some(Box::new(crate::worker::GyroJob::from_session(&g, &self.fit_poses())))
    }

    /// A live session's gyroscope as the session file keeps it: the still check's samples
    /// first (the bias is their mean), then the log after them; the poses the log covers and
    /// the turns left out. `None` without a gyroscope, or for a recording (analysed whole).
    pub fn session_gyro(&self) -> Option<crate::io::session::SessionGyro> {
        if self.settings.source == SourceKind::Recording || self.gyro_log.times.is_empty() {
            return None;
        }
        let (mut times, mut rates, mut still_s) = (Vec::new(), Vec::new(), None);
        if let Some(s) = &self.still_gyro
            && let (Some(&t0), Some(&t1)) = (s.times.first(), s.times.last())
        {
            times.extend_from_slice(&s.times);
            // The log's own single-precision values, back from the still check's copy.
            rates.extend(s.rates.iter().map(|r| r.map(|v| v as f32)));
            still_s = Some(t1 - t0);
        }
        let after = times.last().copied().unwrap_or(f64::NEG_INFINITY);
        let from = self.gyro_log.times.partition_point(|t| *t <= after);
        times.extend_from_slice(&self.gyro_log.times[from..]);
        rates.extend_from_slice(&self.gyro_log.rates[from..]);
        Some(crate::io::session::SessionGyro {
            units: self.gyro_log.units,
            still_s,
            times,
            rates,
            poses: self.gyro_log.poses.clone(),
            leave_out_after: self.gyro_leave_out.clone(),
        })
    }

    /// A recording's gyroscope for a fit of its (kept) poses: the same turns and bias as its
    /// analysis, less the poses and turns left out.
    fn recording_gyro_job(&self) -> Option<Box<crate::worker::GyroJob>> {
        let a = self.analysis.as_ref()?;
        let (times, rates) = a.recording.gyro_channel()?;
        let still_s = match a.calibration.noise.source {
            crate::calib::detect::NoiseSource::InitialInterval { seconds } => Some(seconds),
            _ => None,
        };
        Some(Box::new(crate::worker::GyroJob {
            times: times.clone(),
            rates: rates.to_vec(),
            units: a.recording.gyro_units,
            poses: self.fit_poses().iter().map(|p| (p.t_start, p.t_end, p.mean)).collect(),
            still_s,
            leave_out_after: self.gyro_leave_out.clone(),
        }))
    }

    /// The fitted poses' turns in time order: (key = the end time of the pose it starts
    /// from, used in the gyroscope's fit).
    pub fn turns(&self) -> Vec<(f64, bool)> {
        let mut ends: Vec<f64> = self.fit_poses().iter().map(|p| p.t_end).collect();
        ends.sort_by(f64::total_cmp);
        ends.pop();
        ends.into_iter().map(|t| (t, !self.gyro_leave_out.iter().any(|k| (k - t).abs() < 1e-9))).collect()
    }

    /// The poses the fit uses (excluded poses left out).
    pub fn fit_poses(&self) -> Vec<&Pose> {
        self.poses.iter().filter(|p| !p.excluded).collect()
    }

    /// The target nearest to a direction, if one lies within `within_deg`.
    pub fn nearest_target(&self, d: [f64; 3], within_deg: f64) -> Option<usize> {
        (0..self.targets.len())
            .map(|i| (i, angle_deg(self.targets[i], d)))
            .filter(|(_, a)| *a <= within_deg)
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| i)
    }

    /// The raw samples of the last `seconds`, with the time span they cover.
    pub fn recent_samples(&self, seconds: f64) -> Option<(f64, f64, Vec<[f64; 3]>)> {
        let end = self.buffer.last_time()?;
        Some((end - seconds, end, self.buffer.since(end - seconds).map(|s| s.1).collect()))
    }

    /// Target states.
    pub fn target_states(&self) -> Vec<TargetState> {
        target_states(&self.targets, &self.poses, &self.skipped, self.settings.capture.tolerance_deg)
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
        // Repaint when something changes, not all the time: worker events and dialogs wake
        // the UI themselves; live samples are drawn 10 times a second on the screens that
        // show them while the IMU moves (the arrow and a 10 s plot move without jumps; a
        // frame of the capture screen costs ~45 ms of CPU under a software renderer), 3 times
        // a second while it is held still (the picture barely changes: the stillness meter
        // and the plot creep), 15 and 5 with the smooth live view setting, and drained twice
        // a second elsewhere.
        let ctx = ui.ctx();
        if self.analysing.is_some() || matches!(self.fit_state, FitState::Running { .. }) {
            ctx.request_repaint_after(std::time::Duration::from_millis(100));
        } else if self.is_live() && self.shows_live_samples() {
            // Moving: the smoothed reading turned more than 0.3° since the last frame.
            let up = self.live_up();
            let moving = match (up, self.last_frame_up) {
                (Some(a), Some(b)) => angle_deg(a, b) > 0.3,
                _ => true,
            };
            self.last_frame_up = up;
            let ms = match (moving, self.settings.smooth_live_view) {
                (true, true) => 66,
                (true, false) => 100,
                (false, true) => 200,
                (false, false) => 333,
            };
            ctx.request_repaint_after(std::time::Duration::from_millis(ms));
        } else if self.is_live() {
            ctx.request_repaint_after(std::time::Duration::from_millis(500));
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

/// "the 3 captured poses are kept", in words that fit the count.
pub fn poses_kept(n: usize) -> String {
    match n {
        0 => "nothing was captured yet".into(),
        1 => "the captured pose is kept".into(),
        n => format!("the {n} captured poses are kept"),
    }
}

/// A new session, its id distinct from the session `current` and from every saved one.
fn new_session(settings: &Settings, current: &str) -> SessionFile {
    SessionFile {
        format: SESSION_FORMAT.into(),
        id: crate::io::session::unique_session_id(&settings.sessions_dir(), current),
        status: SessionStatus::Capturing,
        updated: String::new(),
        metadata: settings.metadata.clone(),
        units: Units::Mps2,
        gravity: settings.gravity(),
        capture: settings.capture,
        capture_mode: settings.capture.mode,
        pose_list: None,
        noise: None,
        poses: Vec::new(),
        skipped: vec![false; 30],
        result: None,
        verify: Vec::new(),
        gyro: None,
        magnetometer: None,
        stream: None,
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

/// Noise densities from the still check.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StillDensity {
    pub acc: [Option<f64>; 3],
    pub gyro: Option<[Option<f64>; 3]>,
}

impl StillDensity {
    /// From still samples at `rate_hz` (and the gyroscope's, at its own rate).
    pub fn measure(acc: &[[f64; 3]], rate_hz: f64, gyro: Option<&StillGyro>) -> Self {
        use crate::calib::allan::{axis, log_sizes};
        let per_axis = |v: &[[f64; 3]], rate: f64| -> [Option<f64>; 3] {
            let ms = log_sizes(v.len(), 5);
            std::array::from_fn(|a| {
                let y: Vec<f64> = v.iter().map(|s| s[a]).collect();
                axis(&y, rate, &ms).n
            })
        };
        let gyro = gyro.and_then(|g| {
            let span = g.times.last()? - g.times.first()?;
            (span > 0.0).then(|| per_axis(&g.rates, (g.times.len() - 1) as f64 / span))
        });
        Self { acc: per_axis(acc, rate_hz), gyro }
    }
}

/// The gyroscope over the still check.
#[derive(Debug, Clone, PartialEq)]
pub struct StillGyro {
    pub times: Vec<f64>,
    pub rates: Vec<[f64; 3]>,
    pub units: Option<crate::calib::recording::GyroUnits>,
    pub mean: [f64; 3],
    pub std: [f64; 3],
}

impl StillGyro {
    /// From the log's samples between two times; `None` for fewer than 10.
    pub fn from_log(log: &GyroLog, since: f64, until: f64) -> Option<Self> {
        let a = log.times.partition_point(|t| *t < since);
        let b = log.times.partition_point(|t| *t <= until);
        if b < a + 10 {
            return None;
        }
        let rates: Vec<[f64; 3]> = log.rates[a..b].iter().map(|r| r.map(f64::from)).collect();
        let (mean, std) = crate::calib::detect::mean_std(&rates);
        Some(Self { times: log.times[a..b].to_vec(), rates, units: log.units, mean, std })
    }
}

/// Longest stretch between two poses whose samples the wizard keeps, s.
pub const MAX_TURN_S: f64 = 60.0;

/// Samples of angular rate the wizard keeps for a live session (20 bytes each: 80 MB, an
/// hour at 1 kHz); beyond, the oldest go, and the fit names the turns that lie before the
/// log as left out.
pub const MAX_GYRO_LOG: usize = 4_000_000;

/// A live device's angular rate on the wizard's time line, in the units the source states.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct GyroLog {
    pub times: Vec<f64>,
    pub rates: Vec<[f32; 3]>,
    pub units: Option<crate::calib::recording::GyroUnits>,
    /// The start times of the poses captured while this log ran: only their turns are in it
    /// (a resumed session's older poses lie on another run's clock).
    pub poses: Vec<f64>,
}

impl GyroLog {
    pub fn push(&mut self, t: f64, rate: [f64; 3]) {
        self.times.push(t);
        self.rates.push(rate.map(|v| v as f32));
        if self.times.len() > MAX_GYRO_LOG + MAX_GYRO_LOG / 8 {
            let k = self.times.len() - MAX_GYRO_LOG;
            self.times.drain(..k);
            self.rates.drain(..k);
        }
    }

    pub fn clear(&mut self) {
        *self = GyroLog::default();
    }

    /// Let go of the samples after `anchor` (the last pose's end) and more than
    /// [`MAX_TURN_S`] before `now`: a turn that long is no turn the fit can use (the
    /// integrated drift dwarfs it), so they are never needed, and an idle hour costs nothing.
    pub fn forget_idle(&mut self, anchor: f64, now: f64) {
        let until = now - MAX_TURN_S;
        if until <= anchor {
            return;
        }
        let a = self.times.partition_point(|t| *t <= anchor);
        let b = self.times.partition_point(|t| *t < until);
        if b > a {
            self.times.drain(a..b);
            self.rates.drain(a..b);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_gyroscope_log_forgets_idle_stretches_and_keeps_poses_and_turns() {
        let mut log = GyroLog::default();
        for i in 0..20_000 {
            log.push(i as f64 * 0.01, [0.0; 3]);
        }
        // Last pose ended at 30 s; now 200 s: 30 s … 140 s is no usable turn any more.
        log.forget_idle(30.0, 200.0);
        assert!(log.times.iter().all(|t| *t <= 30.0 || *t >= 140.0 - 1e-9));
        assert_eq!(log.times.len(), log.rates.len());
        assert!(log.times.windows(2).all(|w| w[1] > w[0]));
        assert_eq!(log.times.partition_point(|t| *t <= 30.0), 3001);
        // Within a minute of the last pose nothing goes.
        let n = log.times.len();
        log.forget_idle(199.0, 200.0);
        assert_eq!(log.times.len(), n);
    }
}
