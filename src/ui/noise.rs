//! The Noise screen's state: a live run ([`crate::io::noise_run`]) or a recording or bag
//! loaded from a file; the analysis comes from the worker ([`crate::calib::noise::analyse`],
//! the command line's own function, or a run's snapshot of it).

use std::path::PathBuf;

use crate::calib::noise::NoiseReport;
use crate::io::noise_run::{NoiseRun, RunInfo};

/// The Noise screen.
pub struct NoiseScreen {
    /// The length of a live run chosen, minutes.
    pub minutes: f64,
    pub run: Option<NoiseRun>,
    /// The analysis on show and what it is of.
    pub report: Option<NoiseReport>,
    pub source: String,
    /// The job in the worker, and when it was sent (the clock, s).
    pub job: Option<u64>,
    pub sent_at_s: f64,
    /// The samples of the run the last analysis sent had.
    pub sent_len: usize,
    /// How long the last analysis took, s (the next waits at least twice that).
    pub last_cost_s: f64,
    /// Why there is no analysis (yet).
    pub status: Option<String>,
    /// An unfinished run found in the folder.
    pub resume_offer: Option<(PathBuf, RunInfo)>,
    /// The worker's job looking for one (the folder is not read on the UI thread).
    pub looking: Option<u64>,
    /// The rostopic written into Kalibr's imu.yaml.
    pub rostopic: String,
    /// The accelerometer's file of a pair, while the gyroscope's is being chosen.
    pub pair_acc: Option<PathBuf>,
}

impl Default for NoiseScreen {
    /// A screen with nothing on it yet; the worker looks for an unfinished run
    /// ([`crate::worker::Command::FindNoiseRun`]).
    fn default() -> Self {
        Self {
            minutes: 60.0,
            run: None,
            report: None,
            source: String::new(),
            job: None,
            sent_at_s: f64::NEG_INFINITY,
            sent_len: 0,
            last_cost_s: 0.0,
            status: None,
            resume_offer: None,
            looking: None,
            rostopic: "/imu0".into(),
            pair_acc: None,
        }
    }
}

impl NoiseScreen {
    /// Whether a live run is recording.
    pub fn recording(&self) -> bool {
        self.run.as_ref().is_some_and(|r| !r.info.done)
    }
}
