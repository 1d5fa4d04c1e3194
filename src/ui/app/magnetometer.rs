//! The magnetometer of a live session: its samples (the log), each pose's mean field, the
//! job the fit carries, the expected field from the settings, and the Magnetometer screen's
//! logic (MotionCal's workflow: turn the IMU freely while the worker refits as points arrive).

use super::*;
use crate::calib::mag::{Expected, MagCalibration, MagOptions, MagUnits};
use crate::worker::MagJob;

/// Samples of magnetic field the wizard keeps for a live session (20 bytes each: 40 MB);
/// beyond, the oldest go (each pose keeps its own mean).
pub const MAX_MAG_LOG: usize = 2_000_000;

/// The log is thinned in place each time it grows by this many samples: its older part
/// (more than [`MAG_KEEP_S`] back) to at most 4 × the fit's cap per cell, so that an hour
/// at 1 kHz holds tens of thousands of samples, not millions, and the fit's own thinning
/// still has its choice.
pub const MAG_COMPACT_EVERY: usize = 50_000;
/// Seconds of the newest samples never thinned (a pose being captured takes its mean there).
pub const MAG_KEEP_S: f64 = 30.0;

/// Shortest wait between two live refits of the Magnetometer screen, s of stream time.
pub const MAG_REFIT_S: f64 = 0.5;

/// A live device's magnetic field on the wizard's time line, as the source sent it.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct MagLog {
    pub times: Vec<f64>,
    pub values: Vec<[f32; 3]>,
    /// The units the source states (`None`: guessed from the radius where it is fitted).
    pub units: Option<MagUnits>,
    /// Samples pushed in all (the oldest beyond [`MAX_MAG_LOG`] are let go).
    pub given: usize,
}

impl MagLog {
    pub fn push(&mut self, t: f64, v: [f64; 3]) {
        self.times.push(t);
        self.values.push(v.map(|x| x as f32));
        self.given += 1;
        if self.given.is_multiple_of(MAG_COMPACT_EVERY) {
            self.compact();
        }
        if self.times.len() > MAX_MAG_LOG + MAX_MAG_LOG / 8 {
            let k = self.times.len() - MAX_MAG_LOG;
            self.times.drain(..k);
            self.values.drain(..k);
        }
    }

    /// Thin the samples older than [`MAG_KEEP_S`] (see [`MAG_COMPACT_EVERY`]).
    pub fn compact(&mut self) {
        let Some(&last) = self.times.last() else { return };
        let old = self.times.partition_point(|t| *t < last - MAG_KEEP_S);
        let pts: Vec<[f64; 3]> = self.values[..old].iter().map(|v| v.map(f64::from)).collect();
        let keep = crate::calib::mag::coverage::thin_indices(&pts, 4 * crate::calib::mag::coverage::CELL_CAP);
        if keep.len() == old {
            return;
        }
        let times: Vec<f64> = keep.iter().map(|&i| self.times[i]).chain(self.times[old..].iter().copied()).collect();
        let values: Vec<[f32; 3]> =
            keep.iter().map(|&i| self.values[i]).chain(self.values[old..].iter().copied()).collect();
        self.times = times;
        self.values = values;
    }

    pub fn clear(&mut self) {
        *self = MagLog::default();
    }

    pub fn is_empty(&self) -> bool {
        self.times.is_empty()
    }

    /// The mean field between two times (`None` without a sample there).
    pub fn mean(&self, start: f64, end: f64) -> Option<[f64; 3]> {
        let a = self.times.partition_point(|t| *t < start);
        let b = self.times.partition_point(|t| *t <= end);
        (b > a).then(|| {
            let n = (b - a) as f64;
            std::array::from_fn(|k| self.values[a..b].iter().map(|v| v[k] as f64).sum::<f64>() / n)
        })
    }

    /// The samples kept for a fit: at most [`crate::calib::mag::coverage::CELL_CAP`] per cell
    /// of the sphere, as the fit thins them, in the log's single precision.
    pub fn thinned(&self) -> Vec<[f32; 3]> {
        let all: Vec<[f64; 3]> = self.values.iter().map(|v| v.map(f64::from)).collect();
        crate::calib::mag::coverage::thin(&all, crate::calib::mag::coverage::CELL_CAP)
            .into_iter()
            .map(|v| v.map(|x| x as f32))
            .collect()
    }
}

/// How the expected field is given.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum FieldMode {
    /// The World Magnetic Model at the place (latitude and height as for gravity, longitude).
    Model,
    /// A value measured on site, µT.
    Value,
    /// Not known: the calibrated field is in units of the fitted radius (or the input's).
    Unknown,
}

/// The expected field's settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct FieldSettings {
    pub mode: FieldMode,
    /// Degrees east (west negative).
    pub longitude_deg: f64,
    /// µT, for [`FieldMode::Value`].
    pub value_ut: f64,
    /// YYYY-MM-DD for the model (empty: today).
    pub date: String,
}

impl Default for FieldSettings {
    fn default() -> Self {
        Self { mode: FieldMode::Unknown, longitude_deg: 0.0, value_ut: 48.0, date: String::new() }
    }
}

/// The Magnetometer screen: the live refits and what they said.
#[derive(Debug, Clone, Default)]
pub struct MagScreen {
    /// The refit in flight.
    pub job: Option<u64>,
    /// The log's length and stream time when the last refit was sent.
    pub sent_at: Option<(usize, f64)>,
    pub result: Option<MagCalibration>,
    pub error: Option<String>,
    pub fits: usize,
    /// The last refit's time on the worker, s.
    pub seconds: f64,
    /// Every gate passed: the result joined the session.
    pub done: bool,
    /// The (thinned) points of the last refit sent, for the sphere.
    pub points: Vec<[f64; 3]>,
    /// What the session keeps of the refit sent (its samples and expected field).
    pub kept: Option<crate::io::session::SessionMag>,
}

impl MagScreen {
    /// Every acceptance check passed, with soft iron and a full pass (gaps under 15 %).
    pub fn passes(&self) -> bool {
        self.result.as_ref().is_some_and(|c| {
            use crate::calib::mag::coverage::{FIT_ERROR_LIMIT, GAPS_FULL, VARIANCE_GATE, WOBBLE_GATE};
            let m = &c.coverage;
            c.soft_iron
                && m.gaps < GAPS_FULL
                && m.variance < VARIANCE_GATE
                && m.wobble < WOBBLE_GATE
                && m.fit_error < FIT_ERROR_LIMIT
                && c.checks.iter().all(|k| k.passed)
        })
    }
}

impl Settings {
    /// The expected field these settings give, or why there is none.
    pub fn expected_field(&self) -> Result<Option<Expected>, String> {
        let f = &self.field;
        match f.mode {
            FieldMode::Unknown => Ok(None),
            FieldMode::Value => {
                if !(f.value_ut.is_finite() && f.value_ut > 0.0) {
                    return Err(format!("the expected field must be positive, not {} µT", f.value_ut));
                }
                Ok(Some(Expected {
                    f_ut: f.value_ut,
                    inclination_deg: None,
                    source: "given on the Source step".into(),
                }))
            }
            FieldMode::Model => {
                let date = if f.date.trim().is_empty() { crate::calib::mag::field::today() } else { f.date.clone() };
                crate::calib::mag::field::EarthField::at(self.latitude_deg, f.longitude_deg, self.height_m, &date)
                    .map(|e| Some(e.expected()))
            }
        }
    }

    /// The magnetometer's options: the expected field (a bad one said, and unknown instead).
    pub fn mag_options(&self) -> MagOptions {
        match self.expected_field() {
            Ok(expected) => MagOptions {
                expected,
                no_expected: "unknown (no expected field on the Source step)".into(),
                ..Default::default()
            },
            Err(e) => MagOptions { no_expected: format!("unknown ({e})"), ..Default::default() },
        }
    }
}

impl PlumbApp {
    /// A live session's magnetometer as the session file keeps it (`None` without one).
    pub fn session_mag(&self) -> Option<crate::io::session::SessionMag> {
        if self.settings.source == SourceKind::Recording || self.mag_log.is_empty() {
            return None;
        }
        let o = self.settings.mag_options();
        Some(crate::io::session::SessionMag {
            units: self.mag_log.units,
            expected: o.expected,
            no_expected: o.no_expected,
            points: self.mag_log.thinned(),
            given: self.mag_log.given,
        })
    }

    /// The magnetometer's part of a live fit, from what the session file keeps, so that
    /// `plumb refit` fits the same; with the samples as they are now.
    pub fn mag_job(&self) -> Option<(crate::io::session::SessionMag, Box<MagJob>)> {
        let m = self.session_mag()?;
        let job = Box::new(MagJob::from_session(&m, &self.fit_poses()));
        Some((m, job))
    }

    /// What the session file keeps of the magnetometer: once a result has one, the samples
    /// it was fitted from (so that a refit gives it again), else the log as it is.
    pub(super) fn session_mag_to_save(&self) -> Option<crate::io::session::SessionMag> {
        match (&self.mag_used, self.result.as_ref().and_then(|r| r.magnetometer.as_ref())) {
            (Some(used), Some(_)) => Some(used.clone()),
            _ => self.session_mag(),
        }
    }

    /// At most `n` of the log's samples, evenly through it (for the Capture sphere).
    pub fn mag_sample(&self, n: usize) -> Vec<[f64; 3]> {
        let step = self.mag_log.values.len().div_ceil(n.max(1)).max(1);
        self.mag_log.values.iter().step_by(step).map(|v| v.map(f64::from)).collect()
    }

    /// The magnetometer's samples of the last few seconds (for the live sphere).
    pub fn recent_mag(&self, seconds: f64) -> &[[f32; 3]] {
        let Some(&last) = self.mag_log.times.last() else { return &[] };
        let a = self.mag_log.times.partition_point(|t| *t < last - seconds);
        &self.mag_log.values[a..]
    }

    pub(super) fn mag_action(&mut self, action: Action) {
        match action {
            Action::OpenMag => {
                self.mag_screen.get_or_insert_with(MagScreen::default);
                self.compare = None;
                self.history = None;
                self.show_noise = false;
                if let Some(sim) = self.sim.as_mut() {
                    // A hand turning freely turns about the vertical too.
                    sim.set_yaw_deg(180.0);
                }
            }
            Action::CloseMag => {
                self.mag_screen = None;
                if let Some(sim) = self.sim.as_mut() {
                    sim.set_yaw_deg(SimConfig::default().yaw_deg);
                }
            }
            Action::MagUse => self.mag_joins_session(),
            Action::CaptureShowsField(on) => self.capture_shows_field = on,
            _ => {}
        }
    }

    /// The Magnetometer screen's result joins the session's result (when there is one) and
    /// the session is saved; a later fit of the session refits it with the poses' alignment.
    fn mag_joins_session(&mut self) {
        let Some(c) = self.mag_screen.as_ref().and_then(|s| s.result.clone()) else { return };
        if let Some(r) = self.result.as_mut() {
            r.magnetometer = Some(crate::io::result_mag::Magnetometer::from_calibration(&c));
            self.mag_used = self.mag_screen.as_ref().and_then(|s| s.kept.clone());
            self.mag_points = self.mag_screen.as_ref().map(|s| s.points.clone()).unwrap_or_default();
            self.mag_calibration = Some(c.clone());
        }
        if let Some(s) = self.mag_screen.as_mut() {
            s.done = true;
        }
        self.notify(
            Level::Info,
            format!(
                "magnetometer calibrated: {:.1} % gaps, fit error {:.2} %; it joins the session{}",
                c.coverage.gaps,
                c.coverage.fit_error,
                if self.result.is_some() { "'s result" } else { " (the fit of the poses aligns it)" }
            ),
        );
        self.autosave();
    }

    /// Each frame on the Magnetometer screen: a refit on the worker when enough new field
    /// samples have come and none is in flight. The UI thread only copies the thinned log.
    pub(super) fn update_mag_screen(&mut self) {
        let Some(s) = self.mag_screen.as_ref() else { return };
        let (n, Some(&now)) = (self.mag_log.times.len(), self.mag_log.times.last()) else { return };
        if s.job.is_some() || n < crate::calib::mag::MIN_POINTS {
            return;
        }
        if let Some((n0, t0)) = s.sent_at
            && (n == n0 || now - t0 < MAG_REFIT_S)
        {
            return;
        }
        let Some((kept, mag)) = self.mag_job() else { return };
        let acc = self.fit.as_ref().map(|f| f.params);
        let points = mag.points.clone();
        let job = self.submit(|job| Command::MagFit { job, mag, acc });
        if let Some(s) = self.mag_screen.as_mut() {
            s.job = job;
            s.sent_at = Some((n, now));
            s.points = points;
            s.kept = Some(kept);
        }
    }

    pub(super) fn mag_fit_done(&mut self, job: u64, result: Result<Box<MagCalibration>, String>, seconds: f64) {
        let Some(s) = self.mag_screen.as_mut().filter(|s| s.job == Some(job)) else { return };
        s.job = None;
        s.fits += 1;
        s.seconds = seconds;
        match result {
            Ok(c) => {
                s.result = Some(*c);
                s.error = None;
            }
            Err(e) => s.error = Some(e),
        }
        if !s.done && s.passes() {
            self.mag_joins_session();
        }
    }

    /// A fit's magnetometer into the result (or its failure into the warnings); whether
    /// there was one.
    pub(super) fn attach_mag(&mut self, mag: Option<Result<Box<MagCalibration>, String>>) -> bool {
        let Some(r) = self.result.as_mut() else { return false };
        let had = mag.is_some();
        match mag {
            Some(Ok(c)) => {
                r.magnetometer = Some(crate::io::result_mag::Magnetometer::from_calibration(&c));
                self.mag_calibration = Some(*c);
            }
            Some(Err(e)) => r.warnings.push(e),
            None => {}
        }
        had
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_log_thins_its_older_samples_and_keeps_the_newest_whole() {
        let mut log = MagLog::default();
        // An hour at 100 Hz of a field turning slowly about two axes, 48 µT.
        let n = 360_000;
        for i in 0..n {
            let t = i as f64 / 100.0;
            let (a, b) = (t * 0.05, t * 0.013);
            log.push(t, [48.0 * a.cos() * b.cos(), 48.0 * a.sin() * b.cos(), 48.0 * b.sin()]);
        }
        assert_eq!(log.given, n);
        assert!(log.times.len() < 40 * 1000 + MAG_COMPACT_EVERY, "{} samples kept", log.times.len());
        // Time order kept, and the last 30 s whole.
        assert!(log.times.windows(2).all(|w| w[0] < w[1]));
        let last = *log.times.last().unwrap();
        let recent = log.times.iter().filter(|t| **t >= last - MAG_KEEP_S).count();
        assert_eq!(recent, (MAG_KEEP_S * 100.0) as usize + 1);
        // A pose's mean over its span comes from every sample of it.
        let m = log.mean(last - 2.0, last).unwrap();
        assert!((crate::calib::model::norm3(m) - 48.0).abs() < 0.1, "{m:?}");
    }
}
