//! Session files: everything a wizard session captured (metadata, every pose with its
//! raw samples, the fit result), saved atomically after every capture so that a crash
//! or a kill loses nothing. `"format": "plumb.session/1"`, one JSON file per session in
//! the sessions folder.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::result_file::{Metadata, ResultFile, write_atomically};
use crate::calib::capture::{CaptureSettings, NoiseFloor, Pose};
use crate::calib::gravity::Gravity;
use crate::calib::recording::Units;

/// Format tag of session files.
pub const SESSION_FORMAT: &str = "plumb.session/1";

/// How far a session got.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SessionStatus {
    /// Poses are being captured: offered for resumption on start.
    Capturing,
    /// A calibration was fitted.
    Fitted,
    /// Closed by the user (finished or discarded).
    Closed,
}

/// A verification pose: a fresh reading with the calibration applied.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VerifyPose {
    pub mean: [f64; 3],
    /// ‖f‖ − g, milli-g.
    pub error_mg: f64,
    pub pass: bool,
    /// When it was held, s on the session's time line (0 in older sessions).
    #[serde(default)]
    pub t_start: f64,
    #[serde(default)]
    pub t_end: f64,
    /// The calibrated gyroscope over the turn from the pose before: the angle between the
    /// direction it integrates and the one the accelerometer sees, and the angle turned, degrees.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub turn_error_deg: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub turn_deg: Option<f64>,
}

/// A live session's gyroscope: the samples its fit used (the still check's, then the log
/// over the poses and the turns between them, bounded as the wizard bounds it) and which
/// poses they cover, so `plumb refit` fits both triads with the wizard's numbers.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SessionGyro {
    pub units: Option<crate::calib::recording::GyroUnits>,
    /// The first samples are the still check's, this long (s): the bias is their mean.
    pub still_s: Option<f64>,
    /// Sample times, s on the session's time line, and angular rates as the device sent them.
    pub times: Vec<f64>,
    pub rates: Vec<[f32; 3]>,
    /// Start times of the poses these samples cover.
    pub poses: Vec<f64>,
    /// Turns left out of the fit, by the end time of the pose they start from.
    #[serde(default)]
    pub leave_out_after: Vec<f64>,
}

/// A live session's magnetometer as the wizard fitted it: the samples kept for the fit
/// (thinned as the fit thins them, as the device sent them) and the expected field; each
/// pose's mean field is in its pose.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SessionMag {
    pub units: Option<crate::calib::mag::MagUnits>,
    /// The expected field the wizard was given (`None`: unknown, for the reason in `no_expected`).
    pub expected: Option<crate::calib::mag::Expected>,
    #[serde(default)]
    pub no_expected: String,
    /// The field samples of the session (poses, turns and the Magnetometer screen), at most
    /// [`crate::calib::mag::coverage::CELL_CAP`] per cell of the sphere.
    pub points: Vec<[f32; 3]>,
    /// Samples the device sent in all (before thinning).
    pub given: usize,
}

/// A wizard session on disk.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SessionFile {
    pub format: String,
    pub id: String,
    pub status: SessionStatus,
    pub updated: String,
    pub metadata: Metadata,
    pub units: Units,
    pub gravity: Gravity,
    pub capture: CaptureSettings,
    /// Guided towards targets, or free (every still interval): `capture.mode`, named here too.
    #[serde(default)]
    pub capture_mode: crate::calib::capture::CaptureMode,
    /// The pose list the targets came from (a built-in set's name or a file's path), so that
    /// `plumb refit` gives the vector estimate beside the norm fit, as the wizard did.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pose_list: Option<String>,
    pub noise: Option<NoiseFloor>,
    pub poses: Vec<Pose>,
    #[serde(default)]
    pub skipped: Vec<bool>,
    #[serde(default)]
    pub result: Option<ResultFile>,
    #[serde(default)]
    pub verify: Vec<VerifyPose>,
    /// The gyroscope's samples and poses, when the live source had one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gyro: Option<SessionGyro>,
    /// The magnetometer's samples, when the live device has one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub magnetometer: Option<SessionMag>,
    /// The live source and the file its raw stream was recorded to, when it came from a device.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stream: Option<StreamRecord>,
}

/// Where a session's samples came from and where they were recorded.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StreamRecord {
    /// The source description, e.g. `serial:/dev/ttyUSB0@115200` (the last one connected).
    pub source: String,
    /// Every CSV recording (t, ax, ay, az in m/s²) of this session's streams, one per
    /// connection, oldest first; `plumb calibrate` re-fits any of them offline.
    #[serde(default)]
    pub files: Vec<std::path::PathBuf>,
}

impl SessionFile {
    /// Path of this session in `dir`.
    pub fn path_in(&self, dir: &Path) -> PathBuf {
        dir.join(format!("{}.plumb-session.json", self.id))
    }

    /// Save atomically into `dir` (created if needed); returns the path.
    pub fn save(&mut self, dir: &Path) -> std::io::Result<PathBuf> {
        std::fs::create_dir_all(dir)?;
        self.updated = humantime::format_rfc3339_seconds(std::time::SystemTime::now()).to_string();
        let path = self.path_in(dir);
        let text = serde_json::to_string(self).map_err(std::io::Error::other)?;
        write_atomically(&path, text.as_bytes())?;
        Ok(path)
    }

    /// Load one session file.
    pub fn load(path: &Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
        let s: SessionFile = serde_json::from_str(&text)
            .map_err(|e| format!("{}:{}:{}: not a Plumb session: {e}", path.display(), e.line(), e.column()))?;
        if s.format != SESSION_FORMAT {
            return Err(format!("{}: format '{}' is not '{SESSION_FORMAT}'", path.display(), s.format));
        }
        Ok(s)
    }
}

/// A new session id that is not `taken` and has no file in `dir` yet: the time, then
/// `-2`, `-3`, … for sessions started within the same second.
pub fn unique_session_id(dir: &Path, taken: &str) -> String {
    first_free(&time_id(), |id| id == taken || dir.join(format!("{id}.plumb-session.json")).exists())
}

/// `base`, else `base-2`, `base-3`, … : the first name not `taken` (session ids, and the
/// stream files of a session, which are never written over).
pub fn first_free(base: &str, taken: impl Fn(&str) -> bool) -> String {
    std::iter::once(base.to_string())
        .chain((2u32..).map(|n| format!("{base}-{n}")))
        .find(|name| !taken(name))
        .unwrap_or_else(|| base.to_string())
}

/// The current time as a session id, e.g. `20261213-124107`.
fn time_id() -> String {
    let now = humantime::format_rfc3339_seconds(std::time::SystemTime::now()).to_string();
    now.chars().filter(|c| c.is_ascii_digit()).take(14).enumerate().fold(String::new(), |mut s, (i, c)| {
        if i == 8 {
            s.push('-');
        }
        s.push(c);
        s
    })
}

/// All readable sessions in `dir`, newest first, with the files that could not be read.
pub fn list_sessions(dir: &Path) -> (Vec<(PathBuf, SessionFile)>, Vec<String>) {
    let mut ok = Vec::new();
    let mut bad = Vec::new();
    let Ok(entries) = std::fs::read_dir(dir) else { return (ok, bad) };
    for e in entries.flatten() {
        let p = e.path();
        if p.to_string_lossy().ends_with(".plumb-session.json") {
            match SessionFile::load(&p) {
                Ok(s) => ok.push((p, s)),
                Err(m) => bad.push(m),
            }
        }
    }
    ok.sort_by(|a, b| b.1.updated.cmp(&a.1.updated).then(b.1.id.cmp(&a.1.id)));
    (ok, bad)
}

/// The newest session still capturing with at least one pose, if any.
pub fn unfinished_session(dir: &Path) -> Option<(PathBuf, SessionFile)> {
    list_sessions(dir).0.into_iter().find(|(_, s)| s.status == SessionStatus::Capturing && !s.poses.is_empty())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn session_ids_never_repeat_within_a_second() {
        let dir = tempfile::tempdir().unwrap();
        let a = unique_session_id(dir.path(), "");
        std::fs::write(dir.path().join(format!("{a}.plumb-session.json")), "{}").unwrap();
        let b = unique_session_id(dir.path(), "");
        let c = unique_session_id(dir.path(), &b);
        assert!(a != b && b != c && a != c, "{a} {b} {c}");
        assert_eq!(a.len(), "20261213-124107".len());
    }

    #[test]
    fn save_load_and_find_unfinished() {
        let dir = tempfile::tempdir().unwrap();
        let mut s = SessionFile {
            format: SESSION_FORMAT.into(),
            id: "20260101-000000".into(),
            status: SessionStatus::Capturing,
            updated: String::new(),
            metadata: Metadata::default(),
            units: Units::Mps2,
            gravity: Gravity::standard(),
            capture: CaptureSettings::default(),
            capture_mode: Default::default(),
            pose_list: None,
            noise: None,
            poses: vec![Pose::from_samples(0.0, 2.0, vec![[0.0, 0.0, 9.8]; 4], Some(4))],
            skipped: vec![false; 30],
            result: None,
            verify: vec![],
            gyro: None,
            magnetometer: None,
            stream: None,
        };
        let p = s.save(dir.path()).unwrap();
        assert_eq!(SessionFile::load(&p).unwrap().poses, s.poses);
        assert_eq!(unfinished_session(dir.path()).map(|x| x.1.id), Some(s.id.clone()));
        s.status = SessionStatus::Closed;
        s.save(dir.path()).unwrap();
        assert!(unfinished_session(dir.path()).is_none());
        std::fs::write(dir.path().join("broken.plumb-session.json"), "{").unwrap();
        let (ok, bad) = list_sessions(dir.path());
        assert_eq!((ok.len(), bad.len()), (1, 1));
        assert!(bad[0].contains("broken.plumb-session.json"));
    }
}
