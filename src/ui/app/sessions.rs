//! Autosave, resume and the session record.

use super::*;
impl PlumbApp {
    pub(super) fn sync_session(&mut self) {
        self.session.metadata = self.settings.metadata.clone();
        self.session.gravity = self.gravity();
        self.session.capture = self.settings.capture;
        self.session.capture_mode = self.settings.capture.mode;
        self.session.pose_list = self.pose_list.as_ref().map(|_| self.settings.pose_list.trim().to_string());
        self.session.units = self.units();
        self.session.noise = self.noise;
        self.session.poses = self.poses.clone();
        self.session.skipped = self.skipped.clone();
        self.session.result = self.result.clone();
        self.session.verify = self.verify.clone();
        // The samples the gyroscope's fit uses, so that a refit has them.
        self.session.gyro = self.session_gyro();
        self.session.magnetometer = self.session_mag_to_save();
    }

    /// Save the session atomically into the sessions folder.
    pub fn autosave(&mut self) {
        if self.settings.source == SourceKind::Recording {
            return;
        }
        self.sync_session();
        let session = self.session.clone();
        self.save_session(session);
    }

    /// Save a session file on the worker (atomically, in order); if the worker cannot take
    /// it, save here rather than lose anything.
    pub(super) fn save_session(&mut self, session: SessionFile) {
        let dir = self.settings.sessions_dir();
        let cmd = Command::SaveSession { dir: dir.clone(), session: Box::new(session) };
        let back = match self.worker() {
            Some(w) => w.try_send(cmd).err().map(|c| *c),
            None => Some(cmd),
        };
        match back {
            None => self.saves_in_flight += 1,
            Some(Command::SaveSession { mut session, .. }) => {
                let result =
                    session.save(&dir).map(|_| session.updated.clone()).map_err(|e| format!("{}: {e}", dir.display()));
                self.session_saved(result);
            }
            Some(_) => {}
        }
    }

    /// A save finished.
    pub(super) fn session_saved(&mut self, result: Result<String, String>) {
        match result {
            Ok(updated) => self.last_autosave = Some(updated),
            Err(e) => self.notify(
                Level::Error,
                format!("cannot autosave the session: {e}. Set another sessions folder on the Source step"),
            ),
        }
    }

    /// Close the current session (saved as closed, with all it holds) and carry on in `next`.
    pub(super) fn start_session(&mut self, next: SessionFile) {
        self.session.status = SessionStatus::Closed;
        self.autosave();
        self.session = next;
        self.poses.clear();
        // The turns of the last session's poses are no use to this one's.
        self.gyro_log.clear();
        self.mag_log.clear();
        self.mag_calibration = None;
        self.mag_used = None;
        self.mag_points.clear();
        self.mag_screen = None;
        self.gyro_leave_out.clear();
        self.skipped = vec![false; self.targets.len()];
        self.fit = None;
        self.result = None;
        self.fit_state = FitState::Idle;
        self.verify.clear();
        self.auto_fit_done = false;
        self.free_since = None;
        self.step = Step::Source;
    }

    /// The session's gyroscope samples back into the log (and the still check's part).
    fn restore_gyro(&mut self) {
        self.gyro_log.clear();
        self.mag_log.clear();
        // The field samples the session kept (each pose has its own mean): before anything
        // the device sends now, so that they count for the coverage and the fit.
        if let Some(m) = self.session.magnetometer.clone() {
            self.mag_log.times = vec![f64::NEG_INFINITY; m.points.len()];
            self.mag_log.values = m.points;
            self.mag_log.units = m.units;
            self.mag_log.given = m.given;
        }
        self.still_gyro = None;
        if let Some(g) = self.session.gyro.clone() {
            self.gyro_log.times = g.times;
            self.gyro_log.rates = g.rates;
            self.gyro_log.units = g.units;
            self.gyro_log.poses = g.poses;
            self.gyro_leave_out = g.leave_out_after;
            if let (Some(s), Some(&t0)) = (g.still_s, self.gyro_log.times.first()) {
                // The still samples end at t0 + s (1 ns of slack for the sum's rounding).
                self.still_gyro = crate::ui::app::StillGyro::from_log(&self.gyro_log, t0, t0 + s + 1e-9);
            }
        }
    }

    /// The latest time anything in the session was captured at (s on its time line).
    fn session_last_time(&self) -> f64 {
        let poses = self.poses.iter().map(|p| p.t_end);
        let verify = self.verify.iter().map(|v| v.t_end);
        let gyro = self.gyro_log.times.last().copied();
        poses.chain(verify).chain(gyro).fold(0.0, f64::max)
    }

    pub(super) fn resume(&mut self, s: SessionFile) {
        self.settings.metadata = s.metadata.clone();
        self.settings.capture = s.capture;
        self.poses = s.poses.clone();
        self.skipped =
            if s.skipped.len() == self.targets.len() { s.skipped.clone() } else { vec![false; self.targets.len()] };
        self.noise = s.noise;
        self.verify = s.verify.clone();
        self.session = s;
        self.session.status = SessionStatus::Capturing;
        // The gyroscope's samples come back with the session, and the time line goes on
        // after them, so the turns captured before stay usable.
        self.restore_gyro();
        if self.session.stream.is_some() {
            // Carry on with the same device: the user connects it on the Source step;
            // connecting again carries its time line on after the session's.
            self.settings.source = SourceKind::Device;
            self.sim = None;
        } else {
            self.settings.source = SourceKind::Simulator;
            if self.sim.is_none() {
                self.start_simulator();
            }
            // The simulator's clock starts again: its samples go on a second after the
            // session's last (the turn across the break is a gap, left out and named).
            let last = self.session_last_time();
            let local = self.sim.as_ref().map_or(0.0, |s| s.time_s());
            self.sim_offset_s = (last + 1.0 - local).max(self.sim_offset_s);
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
}
