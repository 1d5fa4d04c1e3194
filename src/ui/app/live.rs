//! Each frame's logic: time, the simulated source, the virtual hand, worker events,
//! dialog answers, the still check, captures and the next target.

use super::*;
impl PlumbApp {
    /// Advance one frame of logic (time, sources, worker, dialogs, capture).
    pub fn tick(&mut self) {
        self.frame_count += 1;
        self.clock.tick();
        self.pump_sources();
        self.drive_hand();
        self.poll_worker();
        self.poll_dialogs();
        self.apply_threshold();
        self.update_still_check();
        self.update_capture();
        self.update_noise();
        self.update_mag_screen();
        self.trim_gyro_log();
    }

    /// Every few seconds, let the gyroscope's log forget what no turn can use.
    fn trim_gyro_log(&mut self) {
        let Some(now) = self.gyro_log.times.last().copied() else { return };
        if now - self.gyro_trimmed_at < 5.0 && now >= self.gyro_trimmed_at {
            return;
        }
        self.gyro_trimmed_at = now;
        let anchor = self.poses.iter().map(|p| p.t_end).reduce(f64::max).unwrap_or(f64::NEG_INFINITY);
        self.gyro_log.forget_idle(anchor, now);
    }

    /// Keep the stillness threshold in step with the settings (they can change at any time).
    pub(super) fn apply_threshold(&mut self) {
        if let Some(n) = self.noise {
            let t = self.settings.capture.still_k * n.variance_norm;
            if (self.buffer.threshold() - t).abs() > 1e-9 * t {
                self.buffer.set_threshold(t);
            }
        }
    }

    pub(super) fn pump_sources(&mut self) {
        self.pump_device();
        let now = self.clock.now_s();
        let Some(sim) = self.sim.as_mut() else { return };
        // Never more than 2 s of samples per frame, so a stalled UI cannot spiral.
        let max = (2.0 * sim.config().rate_hz) as usize;
        let mut n = 0;
        // The simulated IMU has a gyroscope (rad/s): it is logged as a device's would be.
        self.gyro_log.units = Some(crate::calib::recording::GyroUnits::Rad);
        while sim.time_s() <= now && n < max {
            let (t, v, w) = sim.next_imu_sample();
            let t = t + self.sim_offset_s;
            self.buffer.push(t, v);
            self.gyro_log.push(t, w);
            if let Some(m) = sim.last_mag() {
                self.mag_log.push(t, m);
            }
            Self::feed_noise(&mut self.noise_screen, t, v, Some(w), self.gyro_log.units);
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
    pub(super) fn drive_hand(&mut self) {
        // A noise run wants the IMU lying still: the virtual hand lets it be meanwhile.
        if !self.settings.sim_follows || self.show_noise || self.noise_screen.as_ref().is_some_and(|s| s.recording()) {
            return;
        }
        let now = self.clock.now_s();
        // On the Magnetometer screen the hand turns on through a spread of attitudes (each
        // with its own turn about the vertical), a short pause at each.
        let holding = self.sim.as_ref().is_some_and(|s| s.is_holding());
        let goal = if self.mag_screen.is_some() {
            // The tour, worked out once: 30 directions in nearest-neighbour order.
            static TOUR: std::sync::OnceLock<Vec<[f64; 3]>> = std::sync::OnceLock::new();
            let dirs = TOUR.get_or_init(|| crate::calib::simulate::visiting_order(&icosidodecahedron()));
            if holding && self.hand_goal == Some(dirs[self.mag_hand % dirs.len()]) && now >= self.hand_ready_at {
                self.mag_hand += 1;
            }
            Some(dirs[self.mag_hand % dirs.len()])
        } else {
            match self.step {
                Step::Capture => self.next.as_ref().map(|n| self.targets[n.index]),
                Step::Verify => {
                    let dirs =
                        [[0.6, 0.3, 0.74], [-0.5, 0.7, -0.5], [0.2, -0.9, 0.38], [-0.7, -0.2, 0.68], [0.1, 0.5, -0.86]];
                    Some(normalize(dirs[self.verify_hand % dirs.len()]))
                }
                _ => None,
            }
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

    /// Take in the worker's events without a frame (tests that must not let time pass).
    pub fn tick_worker_only(&mut self) {
        self.poll_worker();
    }

    pub(super) fn poll_worker(&mut self) {
        let Some(w) = self.worker.as_ref() else { return };
        for e in w.poll() {
            self.worker_event(e);
        }
    }

    /// Block (without drawing a frame or advancing the clock) until every queued session save
    /// and file write has been confirmed by the worker, or `timeout` passes; returns whether
    /// all were. Headless tests use it to reach a state that does not depend on thread timing.
    pub fn wait_for_writes(&mut self, timeout: std::time::Duration) -> bool {
        let deadline = std::time::Instant::now() + timeout;
        while self.saves_in_flight + self.writes_in_flight > 0 {
            let left = deadline.saturating_duration_since(std::time::Instant::now());
            let Some(e) = self.worker.as_ref().and_then(|w| w.wait(left)) else { break };
            self.worker_event(e);
        }
        self.saves_in_flight + self.writes_in_flight == 0
    }

    /// Block (without drawing a frame) until the Magnetometer screen's refit in flight is
    /// back, or `timeout` passes; whether it is. Tests use it for pictures that do not depend
    /// on the worker's timing.
    pub fn wait_for_mag_fit(&mut self, timeout: std::time::Duration) -> bool {
        let deadline = std::time::Instant::now() + timeout;
        while self.mag_screen.as_ref().is_some_and(|s| s.job.is_some()) {
            let left = deadline.saturating_duration_since(std::time::Instant::now());
            let Some(e) = self.worker.as_ref().and_then(|w| w.wait(left)) else { break };
            self.worker_event(e);
        }
        self.mag_screen.as_ref().is_none_or(|s| s.job.is_none())
    }

    fn worker_event(&mut self, e: Event) {
        match e {
            Event::FitProgress { job, iteration, cost } => {
                if let FitState::Running { job: j, .. } = self.fit_state
                    && j == job
                {
                    self.fit_state = FitState::Running { job, iteration, cost };
                }
            }
            Event::FitDone { job, result, gyro, vector, mag } => {
                if matches!(self.fit_state, FitState::Running { job: j, .. } if j == job) {
                    self.fit_finished(result, gyro);
                    self.attach_vector(vector);
                    if self.attach_mag(mag) {
                        self.autosave();
                    }
                }
            }
            Event::MagFitDone { job, result, seconds } => self.mag_fit_done(job, result, seconds),
            Event::HistoryLoaded { job, result } => {
                if let Some(h) = self.history.as_mut().filter(|h| h.loading == Some(job)) {
                    h.loading = None;
                    match result {
                        Ok(d) => {
                            h.error = None;
                            if !d.entries.iter().any(|e| e.params.contains_key(&h.param)) {
                                h.param = "bx".into();
                            }
                            h.data = Some(*d);
                        }
                        Err(e) => h.error = Some(e),
                    }
                }
            }
            Event::CertificateIssued { job, out, result } => {
                let said = match result {
                    Ok(c) => {
                        let replaces = c.replaces.map(|n| format!(", replacing {n}")).unwrap_or_default();
                        let name = out.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
                        let text = format!("Certificate {}{replaces} written to {name}", c.number);
                        self.notify(Level::Info, text.clone());
                        Ok(text)
                    }
                    Err(e) => {
                        self.notify(Level::Error, format!("no certificate: {e}"));
                        Err(e)
                    }
                };
                if let Some(f) = self.certificate.as_mut().filter(|f| f.issuing == Some(job)) {
                    f.issuing = None;
                    f.said = Some(said);
                }
            }
            Event::SpecRead { path, result } => match result {
                Ok(spec) => {
                    self.notify(Level::Info, format!("results judged against {} ({})", spec.model, path.display()));
                    self.spec = Some((*spec, path));
                    self.judge_result();
                }
                Err(e) => self.notify(Level::Error, e),
            },
            Event::Read { job, path, reading, refused } => {
                if self.analysing.is_some_and(|a| a.0 == job) {
                    let asked = self.settings.reading.gyro_units;
                    let edit = ReadingEdit::new(path, &reading, asked);
                    self.reading_edit = Some(ReadingEdit { refused, ..edit });
                    self.reading = Some(reading);
                }
            }
            Event::AnalyseProgress { job, fraction, stage } => {
                if self.analysing.is_some_and(|a| a.0 == job) {
                    self.analysing = Some((job, fraction, stage));
                }
            }
            Event::FileWritten { path, result } => {
                self.writes_in_flight = self.writes_in_flight.saturating_sub(1);
                self.file_written(&path, result);
            }
            Event::SessionSaved { result } => {
                self.saves_in_flight = self.saves_in_flight.saturating_sub(1);
                self.session_saved(result);
            }
            Event::SessionsLoaded { job, sessions, errors } => {
                if let Some(c) = self.compare.as_mut()
                    && c.loading == Some(job)
                {
                    c.loading = None;
                    c.rows = sessions
                        .iter()
                        .filter_map(|(p, s)| super::super::compare::Row::from_session(p.clone(), s))
                        .collect();
                    c.errors = errors;
                }
            }
            Event::NoiseDone { job, result, seconds } => self.noise_done(job, result, seconds),
            Event::NoiseResumed { job, result } => self.noise_resumed(job, result),
            Event::NoiseRunFound { job, offer } => self.noise_run_found(job, offer),
            Event::UnfinishedSessionFound { job, offer } => self.unfinished_session_found(job, offer),
            Event::AnalyseDone { job, result } => {
                if self.analysing.is_some_and(|a| a.0 == job) {
                    self.analysing = None;
                    self.analysis_finished(result);
                }
            }
        }
    }

    pub(super) fn poll_dialogs(&mut self) {
        while let Some((kind, path)) = self.dialogs.poll() {
            match (kind, path) {
                (_, None) => self.notify(Level::Info, "no file chosen"),
                (DialogKind::OpenReplay, Some(p)) => self.settings.device.replay_path = p.display().to_string(),
                (DialogKind::OpenRecording, Some(p)) => self.handle(Action::LoadRecording(p)),
                (DialogKind::OpenNoiseRecording, Some(p)) => self.load_noise_file(p, None),
                // A pair: the accelerometer's file, then the gyroscope's.
                (DialogKind::OpenNoisePairAcc, Some(p)) => {
                    if let Some(s) = self.noise_screen.as_mut() {
                        s.pair_acc = Some(p);
                    }
                    self.dialogs.request(DialogKind::OpenNoisePairGyro, "");
                }
                (DialogKind::OpenNoisePairGyro, Some(g)) => {
                    match self.noise_screen.as_mut().and_then(|s| s.pair_acc.take()) {
                        Some(acc) => self.load_noise_file(acc, Some(g)),
                        None => self.notify(Level::Warning, "choose the accelerometer's file first"),
                    }
                }
                (DialogKind::OpenLab, Some(path)) => {
                    if let Some(f) = self.certificate.as_mut() {
                        f.lab_found = path.is_file();
                    }
                    self.settings.lab = Some(path);
                }
                (DialogKind::SaveCertificate, Some(out)) => self.issue_certificate(out),
                (DialogKind::OpenSpec, Some(path)) => {
                    // A small file, but file work belongs to the worker.
                    self.submit(|job| Command::ReadSpec { job, path });
                }
                (kind @ (DialogKind::SaveKalibr | DialogKind::SaveNoiseCsv | DialogKind::SaveNoiseReport), Some(p)) => {
                    let text = self.noise_export(kind);
                    self.write_and_tell(&p, text);
                }
                (kind @ (DialogKind::SaveExport(_) | DialogKind::SaveReport), Some(p)) => {
                    let text = match (&self.result, kind) {
                        (None, _) => Err("no result to export yet: run the fit first".to_string()),
                        (Some(r), DialogKind::SaveExport(f)) => {
                            crate::io::export::export(r, f, &Default::default()).map_err(|e| e.to_string()).map(|e| {
                                for w in e.warnings {
                                    self.notices.push(Notice { level: Level::Warning, text: w });
                                }
                                e.text
                            })
                        }
                        (Some(r), _) => {
                            Ok(match self.noise_screen.as_ref().and_then(|s| Some((s.report.as_ref()?, &s.source))) {
                                // The noise analysis on the Noise screen goes into the report too.
                                Some((n, source)) => crate::io::report::html_noise(Some(r), n, source),
                                None => crate::io::report::html(r),
                            })
                        }
                    };
                    self.write_and_tell(&p, text);
                }
                (kind @ (DialogKind::SaveCompareCsv | DialogKind::SaveCompareMarkdown), Some(p)) => {
                    let text = match self.compare.as_ref().map(|c| (c.comparison(), c.alpha)) {
                        Some((Ok(c), alpha)) if kind == DialogKind::SaveCompareCsv => {
                            Ok(crate::io::comparison::csv(&c, alpha))
                        }
                        Some((Ok(c), alpha)) => Ok(crate::io::comparison::markdown(&c, alpha)),
                        _ => Err("nothing to export: put sessions into two groups first".to_string()),
                    };
                    self.write_and_tell(&p, text);
                }
                (DialogKind::SaveSession, Some(p)) => {
                    self.sync_session();
                    let text = serde_json::to_string_pretty(&self.session).map_err(|e| e.to_string());
                    self.write_and_tell(&p, text);
                }
            }
        }
    }

    /// Write a file the user asked for (atomically, on the worker) and say how it went, once.
    pub(super) fn write_and_tell(&mut self, path: &std::path::Path, text: Result<String, String>) {
        let text = match text {
            Ok(t) => t,
            Err(why) => return self.notify(Level::Warning, why),
        };
        let cmd = Command::WriteFile { path: path.to_path_buf(), bytes: text.into_bytes() };
        let back = match self.worker() {
            Some(w) => w.try_send(cmd).err().map(|c| *c),
            None => Some(cmd),
        };
        match back {
            None => self.writes_in_flight += 1,
            // The worker cannot take it: write here rather than lose it.
            Some(Command::WriteFile { path, bytes }) => {
                let result = crate::io::result_file::write_atomically(&path, &bytes).map_err(|e| e.to_string());
                self.file_written(&path, result);
            }
            Some(_) => {}
        }
    }

    fn file_written(&mut self, path: &std::path::Path, result: Result<(), String>) {
        match result {
            Ok(()) => self.notify(Level::Info, format!("written to {}", path.display())),
            Err(e) => {
                self.notify(Level::Error, format!("{}: cannot write: {e}; choose another folder", path.display()))
            }
        }
    }

    pub(super) fn update_still_check(&mut self) {
        let Some(check) = &self.still_check else { return };
        let since = check.started_s;
        if since.is_nan() {
            // Restarted after the device came back: from its first new sample.
            if let Some(t) = self.buffer.last_time() {
                self.still_check = Some(StillCheck { started_s: t });
            }
            return;
        }
        if self.stream_now() - since < self.settings.still_check_s {
            return;
        }
        // Collected once, at the end: the live buffer holds more than the longest check.
        let samples: Vec<[f64; 3]> = self.buffer.since(since).map(|s| s.1).collect();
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
                let end = self.stream_now();
                self.still_gyro = StillGyro::from_log(&self.gyro_log, since, end);
                self.still_density =
                    Some(StillDensity::measure(&samples, self.sample_rate_hz(), self.still_gyro.as_ref()));
                self.notify(Level::Info, format!("noise floor {:.4} m/s² rms; stillness threshold set", n.rms()));
                self.step = Step::Capture;
                self.choose_next();
                self.autosave();
            }
            None => self.notify(Level::Error, "no samples arrived during the still check: check the source"),
        }
    }

    pub(super) fn update_capture(&mut self) {
        if self.show_noise || self.compare.is_some() {
            return; // nothing is captured behind another screen
        }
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
        if s.mode == crate::calib::capture::CaptureMode::Free {
            return self.update_free_capture();
        }
        self.buffer.note_still_runs(None);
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

    /// Free capture: every still run of the capture time, as the samples arrived (whatever
    /// the frame rate), at least the minimum separation from every captured pose, is a pose
    /// (its last `capture_s` seconds); the fit starts by itself when the stream ends, or when
    /// the session has as many poses as targets and the IMU holds still at one of them.
    fn update_free_capture(&mut self) {
        let s = self.settings.capture;
        if self.settings.metadata.procedure.trim().is_empty() {
            self.settings.metadata.procedure = s.mode.default_procedure().into();
        }
        if !s.auto_capture {
            self.buffer.note_still_runs(None);
            return;
        }
        // The still check's samples are not a pose: runs count from its end on.
        if let Some(last) = self.buffer.last_time() {
            let from = *self.free_since.get_or_insert(last);
            self.buffer.note_still_runs(Some((s.capture_s, from)));
        }
        let mut added = false;
        for (a, b) in self.buffer.take_still_runs() {
            let start = (b - s.capture_s).max(a);
            let raw: Vec<[f64; 3]> = self.buffer.since(start).filter(|(t, _)| *t <= b).map(|(_, v)| *v).collect();
            if raw.len() < 3 {
                continue;
            }
            let mut pose = Pose::from_samples(start, b, raw, None);
            if check_separation(&self.poses, pose.direction(), s.min_separation_deg).is_err() {
                continue; // a pose already captured, held again
            }
            pose.temp_c = self.mean_temp(start, b);
            pose.mag = self.mag_log.mean(start, b);
            pose.target = self.nearest_target(pose.direction(), s.tolerance_deg);
            if !self.gyro_log.times.is_empty() {
                self.gyro_log.poses.push(pose.t_start);
            }
            self.poses.push(pose);
            added = true;
        }
        if added {
            self.last_refusal = None;
            self.choose_next();
            self.autosave();
        }
        let ended = self.device.as_ref().is_some_and(|d| d.status.finished);
        // A replay ends by itself; a live device is done when the session has as many poses
        // as targets and the IMU holds still at the last, or its stream has gone quiet.
        let replay =
            self.device.as_ref().is_some_and(|d| matches!(d.spec, crate::source::spec::SourceSpec::Replay { .. }));
        let holding = !replay
            && self.poses.len() >= self.targets.len()
            && (self.buffer.still_for_s() >= 3.0 * s.capture_s || self.device_down().is_some());
        if (ended || holding)
            && !self.auto_fit_done
            && self.poses.len() >= MIN_POSES_FOR_FIT
            && self.fit_state == FitState::Idle
        {
            self.auto_fit_done = true;
            self.handle(Action::StartFit);
        }
    }

    pub(super) fn update_verify(&mut self) {
        let (Some(params), Some(_)) = (self.fit.as_ref().map(|f| f.params), self.live_up()) else { return };
        let s = self.settings.capture;
        if !s.auto_capture || self.buffer.still_for_s() < s.capture_s + 0.5 {
            return;
        }
        let Some(window) = self.last_still_window() else { return };
        let mean = window.2;
        let dir = normalize(params.apply(mean));
        let fresh = self.verify.iter().all(|v| angle_deg(normalize(params.apply(v.mean)), dir) > s.min_separation_deg)
            && self.poses.iter().all(|p| angle_deg(p.direction(), normalize(mean)) > 3.0);
        // A real hand (a device) or the virtual one that follows by itself; not the simulated
        // IMU turned by dragging, which rests between drags without meaning a pose.
        let by_hand = self.device.is_some() || self.settings.sim_follows;
        if fresh && self.verify.len() < 8 && by_hand {
            self.add_verify(window, params);
        }
    }

    /// The last `capture_s` seconds: (start s, end s, mean reading).
    pub(super) fn last_still_window(&self) -> Option<(f64, f64, [f64; 3])> {
        let (start, end, raw) = self.recent_samples(self.settings.capture.capture_s)?;
        (raw.len() >= 3).then(|| (start, end, crate::calib::detect::mean_std(&raw).0))
    }

    pub(super) fn add_verify(&mut self, (t_start, t_end, mean): (f64, f64, [f64; 3]), params: Params) {
        let g = self.gravity().value;
        let err = mg(norm3(params.apply(mean)) - g, g);
        let (turn_error_deg, turn_deg) = self.verify_turn(t_start, mean, &params).unzip();
        let pass = err.abs() <= self.settings.verify_tolerance_mg
            && turn_error_deg.is_none_or(|e| e <= self.settings.verify_turn_tolerance_deg);
        self.verify.push(VerifyPose { mean, error_mg: err, pass, t_start, t_end, turn_error_deg, turn_deg });
        self.verify_hand += 1;
        self.autosave();
    }

    /// The calibrated gyroscope over the turn from the pose before (the last verify pose,
    /// else the last captured one) to a verify pose starting at `t_start`: (direction error,
    /// angle turned), degrees; `None` without a gyroscope calibration or its samples.
    fn verify_turn(&self, t_start: f64, mean: [f64; 3], params: &Params) -> Option<(f64, f64)> {
        let gp = self.result.as_ref()?.gyroscope.as_ref()?.params;
        let (prev_end, prev_mean) = match self.verify.last().filter(|v| v.t_end > 0.0) {
            Some(v) => (v.t_end, v.mean),
            None => self.poses.iter().max_by(|a, b| a.t_end.total_cmp(&b.t_end)).map(|p| (p.t_end, p.mean))?,
        };
        let log = &self.gyro_log;
        let a = log.times.partition_point(|t| *t <= prev_end).checked_sub(1)?;
        let b = log.times.partition_point(|t| *t < t_start);
        if b >= log.times.len() || b <= a {
            return None;
        }
        // One turn's times, as they are: ticks would check every time to save a few bytes
        // of a line that lives for one call (and cost a division at every read).
        let times = crate::calib::recording::Times::from_seconds(log.times[a..=b].to_vec());
        let rates: Vec<[f64; 3]> = log.rates[a..=b].iter().map(|r| r.map(f64::from)).collect();
        let tr = crate::calib::gyro::Transition {
            from: 0,
            to: 1,
            u_from: normalize(params.apply(prev_mean)),
            u_to: normalize(params.apply(mean)),
            start: 0,
            end: times.len() - 1,
        };
        // Samples lost on the way (or forgotten after a long pause) leave the turn unknown.
        let (kept, _) = crate::calib::gyro::drop_gapped(vec![tr], &times);
        let tr = kept.first()?;
        let (err, turned) = crate::calib::gyro::transition_angles(&gp, tr, &times, &rates);
        err.is_finite().then_some((err, turned))
    }

    /// Capture a pose from the last `capture_s` seconds; `target` marks which target it was for.
    pub fn capture(&mut self, target: Option<usize>, manual: bool) -> Result<(), Refusal> {
        let s = self.settings.capture;
        let still = self.buffer.still_for_s();
        let result = (|| {
            if self.buffer.is_empty() {
                return Err(Refusal::NoData);
            }
            if still < s.capture_s {
                return Err(Refusal::NotStill { still_s: still, needed_s: s.capture_s });
            }
            let (start, end, raw) = self.recent_samples(s.capture_s).ok_or(Refusal::NoData)?;
            let mut pose = Pose::from_samples(start, end, raw, target);
            pose.temp_c = self.mean_temp(start, end);
            pose.mag = self.mag_log.mean(start, end);
            check_separation(&self.poses, pose.direction(), s.min_separation_deg)?;
            Ok(pose)
        })();
        match result {
            Ok(mut pose) => {
                if manual && pose.target.is_none() {
                    // A manual pose counts for the nearest target within tolerance.
                    pose.target = self.nearest_target(pose.direction(), s.tolerance_deg);
                }
                if !self.gyro_log.times.is_empty() {
                    self.gyro_log.poses.push(pose.t_start);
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

    /// Mean device temperature between two times, °C (`None` without a temperature channel).
    pub fn mean_temp(&self, start: f64, end: f64) -> Option<f64> {
        let v: Vec<f64> = self.temps.iter().filter(|(t, _)| *t >= start && *t <= end).map(|(_, c)| *c).collect();
        (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
    }

    /// The latest device temperature and its drift since the device was connected, °C.
    pub fn temperature(&self) -> Option<(f64, f64)> {
        let now = self.temps.back()?.1;
        Some((now, now - self.temp_start_c?))
    }

    pub(super) fn choose_next(&mut self) {
        // With a pose list, the list's order: the first pose not yet captured or skipped
        // (in free mode, the one after as many as were captured).
        if let Some(list) = &self.pose_list {
            let states = self.target_states();
            let free = self.settings.capture.mode == crate::calib::capture::CaptureMode::Free;
            let index = if free {
                Some(self.poses.len()).filter(|i| *i < list.len())
            } else {
                (0..list.len()).find(|i| states[*i] == TargetState::Pending)
            };
            let up = self.live_up().unwrap_or([0.0, 0.0, 1.0]);
            self.next = index.map(|i| crate::calib::capture::NextTarget {
                index: i,
                angle_deg: angle_deg(up, self.targets[i]),
                reason: format!("is pose {} of {} in the list {} — {}", i + 1, list.len(), list.name, list.labels[i]),
            });
            return;
        }
        if self.settings.capture.mode == crate::calib::capture::CaptureMode::Free {
            // No targets to follow: the hint names the emptiest part of the sphere.
            let dirs: Vec<[f64; 3]> = self.poses.iter().filter(|p| !p.excluded).map(|p| p.direction()).collect();
            self.next = self
                .targets
                .iter()
                .enumerate()
                .map(|(i, t)| (i, dirs.iter().map(|d| angle_deg(*t, *d)).fold(180.0, f64::min)))
                .max_by(|a, b| a.1.total_cmp(&b.1))
                .map(|(index, gap)| crate::calib::capture::NextTarget {
                    index,
                    angle_deg: gap,
                    reason: format!("the emptiest part of the sphere: {gap:.0}° from every pose"),
                });
            return;
        }
        let states = self.target_states();
        let pending: Vec<usize> = (0..self.targets.len()).filter(|i| states[*i] == TargetState::Pending).collect();
        let up = self.live_up().unwrap_or([0.0, 0.0, 1.0]);
        let params = self.fit.as_ref().map(|f| f.params).unwrap_or_default();
        let means: Vec<[f64; 3]> = self.poses.iter().map(|p| p.mean).collect();
        let n = (self.settings.capture.capture_s * self.sample_rate_hz()).max(1.0);
        let sigma = self.noise.map(|n| n.rms()).unwrap_or(0.01) / n.sqrt();
        self.next = crate::calib::capture::next_target(
            &self.targets,
            &pending,
            &means,
            up,
            &params,
            self.gravity().value,
            sigma,
            self.settings.capture.order,
            // With a gyroscope, the turns it has seen least count too.
            self.has_live_gyro(),
        );
    }
}
