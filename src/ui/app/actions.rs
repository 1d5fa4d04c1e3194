//! Every user action, handled in one place, and what each step needs.

use super::*;
impl PlumbApp {
    /// How the wizard reads a recording: the units chosen, the rest guessed.
    pub(super) fn read_options(&self) -> ReadOptions {
        ReadOptions {
            units: match self.settings.units {
                UnitsChoice::Auto => None,
                UnitsChoice::Mps2 => Some(Units::Mps2),
                UnitsChoice::G => Some(Units::G),
                UnitsChoice::Raw => Some(Units::Raw),
            },
            ..Default::default()
        }
    }

    /// Carry out a user action.
    pub fn handle(&mut self, action: Action) {
        match action {
            Action::Goto(step) => {
                if self.can_go(step) {
                    self.step = step;
                    self.compare = None;
                    self.show_noise = false;
                }
            }
            Action::ChooseSource(kind) => {
                self.settings.source = kind;
                match kind {
                    SourceKind::Simulator => {
                        self.disconnect_device();
                        self.analysis = None;
                        if self.sim.is_none() {
                            self.start_simulator();
                        }
                    }
                    SourceKind::Recording => {
                        self.disconnect_device();
                        self.sim = None;
                    }
                    SourceKind::Device => {
                        self.sim = None;
                        self.analysis = None;
                        if self.ports.is_empty() && self.settings.device.kind == crate::ui::device::DeviceKind::Serial {
                            self.refresh_ports();
                        }
                    }
                }
            }
            Action::OpenRecording => self.dialogs.request(DialogKind::OpenRecording, ""),
            Action::ReadAgain(choice) => {
                if let Some(path) = self.reading_edit.as_ref().map(|e| e.path.clone()) {
                    self.settings.reading = *choice;
                    self.handle(Action::LoadRecording(path));
                }
            }
            Action::LoadRecording(path) => {
                self.settings.source = SourceKind::Recording;
                self.sim = None;
                self.disconnect_device();
                if self.settings.last_recording.as_ref() != Some(&path) {
                    // Columns belong to the file they were chosen for.
                    self.settings.reading = self.settings.reading.for_another_file();
                }
                // Kept at once, so that a file refused for its time unit can be reopened
                // after the unit is chosen; the reading of the same file stays until the new
                // one arrives (a read refused for its roles can be mended from it).
                if self.reading_edit.as_ref().is_some_and(|e| e.path != path) {
                    self.reading = None;
                    self.reading_edit = None;
                }
                self.settings.last_recording = Some(path.clone());
                let read = self.settings.reading.apply(self.read_options());
                let g = self.gravity().value;
                let mag = Box::new(self.settings.mag_options());
                let analyse =
                    |job| Command::Analyse { job, path: path.clone(), read, g, options: Default::default(), mag };
                if let Some(job) = self.submit(analyse) {
                    self.analysing = Some((job, 0.0, "reading"));
                    // What came of the last file is gone with its poses (its reading stays
                    // until the new one arrives, to mend roles from).
                    self.analysis = None;
                    self.analysis_error = None;
                    self.poses.clear();
                    self.gyro_leave_out.clear();
                    self.fit = None;
                    self.result = None;
                    self.step = Step::Source;
                } else {
                    self.notify(Level::Warning, "the worker is busy: try again in a moment");
                }
            }
            Action::StartStillCheck => {
                if !self.is_live() {
                    self.notify(
                        Level::Warning,
                        "the still check needs a live source: choose the simulator (or a device)",
                    );
                    return;
                }
                if let Some(why) = self.device_down() {
                    return self.notify(Level::Warning, format!("the device sends nothing ({why}): check the cable"));
                }
                if self.device.is_some() && self.buffer.is_empty() {
                    return self.notify(
                        Level::Warning,
                        "no samples from the device yet: check the port, the baud rate and the preview",
                    );
                }
                // The targets: the wizard's own, or the known orientations of a pose list.
                let list = self.settings.pose_list.trim().to_string();
                if list.is_empty() {
                    self.pose_list = None;
                    self.targets = crate::calib::plan::icosidodecahedron();
                } else {
                    match crate::calib::orientations::PoseList::read(&list) {
                        Ok(l) => {
                            self.targets = l.ups.clone();
                            self.pose_list = Some(l);
                        }
                        Err(e) => return self.notify(Level::Error, e),
                    }
                }
                if self.poses.is_empty() {
                    self.skipped = vec![false; self.targets.len()];
                }
                self.step = Step::StillCheck;
                self.still_check = Some(StillCheck { started_s: self.buffer.last_time().unwrap_or(0.0) });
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
                    let t = p.target.or_else(|| self.nearest_target(p.direction(), 180.0)).unwrap_or(0);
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
                if means.len() < 30 && self.settings.source != SourceKind::Recording {
                    self.notify(
                        Level::Warning,
                        format!(
                            "fitting with {} of 30 poses: coverage is incomplete, the result may be weak",
                            means.len()
                        ),
                    );
                }
                let g = self.gravity().value;
                // Always from the data-derived guess, so `plumb refit` of the saved session
                // reproduces this fit to the last digit.
                // A live device's gyroscope is fitted from the turns between these poses.
                let gyro = self.gyro_job();
                // With a pose list, each pose's listed pose (guided: its target; free: the
                // list's order) for the vector estimator beside the norm fit.
                let known = self.pose_list.as_ref().map(|list| {
                    let free = self.settings.capture.mode == crate::calib::capture::CaptureMode::Free;
                    let targets: Vec<Option<usize>> = self.fit_poses().iter().map(|p| p.target).collect();
                    Box::new((list.clone(), crate::calib::known::wizard_matches(&targets, free, list.len())))
                });
                // A live device's magnetometer, aligned by these poses once the accelerometer is fitted.
                let mag = self.mag_job().map(|(kept, job)| {
                    self.mag_points = job.points.clone();
                    self.mag_used = Some(kept);
                    job
                });
                let fit = |job| Command::Fit {
                    job,
                    means,
                    g,
                    residual: Residual::Squared,
                    initial_guess: None,
                    gyro,
                    known,
                    mag,
                };
                if let Some(job) = self.submit(fit) {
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
            Action::ToggleTurn(key) => {
                match self.gyro_leave_out.iter().position(|k| (k - key).abs() < 1e-9) {
                    Some(i) => {
                        self.gyro_leave_out.remove(i);
                    }
                    None => self.gyro_leave_out.push(key),
                }
                self.handle(Action::StartFit);
            }
            Action::ToggleExclude(i) => {
                if let Some(p) = self.poses.get_mut(i) {
                    p.excluded = !p.excluded;
                    self.handle(Action::StartFit);
                }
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
                if let Some(window) = self.last_still_window() {
                    self.add_verify(window, params);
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
                    self.save_session(s);
                }
            }
            Action::NewSession => self.start_session(new_session(&self.settings, &self.session.id)),
            Action::DismissNotice(i) => {
                if i < self.notices.len() {
                    self.notices.remove(i);
                }
            }
            Action::OpenCompare => {
                let dir = self.settings.sessions_dir();
                let loading = self.submit(|job| Command::LoadSessions { job, dir });
                self.compare = Some(super::super::compare::CompareScreen { loading, ..Default::default() });
                self.history = None;
                self.mag_screen = None;
                self.show_noise = false;
            }
            Action::CloseCompare => self.compare = None,
            Action::OpenHistory => {
                self.compare = None;
                self.show_noise = false;
                self.mag_screen = None;
                let screen = self.history.take().unwrap_or_default();
                self.history = Some(screen);
                self.load_history(None);
            }
            Action::HistoryDevice(serial) => self.load_history(Some(serial)),
            Action::CloseHistory => self.history = None,
            Action::CompareGroupByProcedure => {
                if let Some(c) = self.compare.as_mut() {
                    c.group_by_procedure();
                }
            }
            Action::CompareSetGroup(i, g) => {
                if let Some(r) = self.compare.as_mut().and_then(|c| c.rows.get_mut(i)) {
                    r.group = g;
                }
            }
            Action::CompareSort(k) => {
                if let Some(c) = self.compare.as_mut() {
                    c.sort_by(k);
                }
            }
            Action::ExportAs(kind) => {
                let name = match kind {
                    DialogKind::SaveExport(f) => format!("{}-calibration.{}", self.session.id, f.extension()),
                    _ => format!("{}-report.html", self.session.id),
                };
                self.dialogs.request(kind, &name);
            }
            Action::ChooseSpec => self.dialogs.request(DialogKind::OpenSpec, ""),
            Action::OpenCertificate => {
                let lab_found = self.settings.lab_path().is_file();
                self.certificate = Some(crate::ui::app::CertificateForm { lab_found, ..Default::default() });
            }
            Action::CloseCertificate => self.certificate = None,
            Action::ChooseLab => self.dialogs.request(DialogKind::OpenLab, ""),
            Action::IssueCertificate => {
                let serial = self.settings.metadata.serial.trim();
                let name =
                    if serial.is_empty() { "certificate.pdf".to_string() } else { format!("certificate-{serial}.pdf") };
                self.dialogs.request(DialogKind::SaveCertificate, &name);
            }
            Action::ClearSpec => {
                self.spec = None;
                if let Some(r) = self.result.as_mut() {
                    r.conformity = None;
                }
            }
            Action::ExportCompare(kind) => {
                let ext = if kind == DialogKind::SaveCompareCsv { "csv" } else { "md" };
                self.dialogs.request(kind, &format!("comparison.{ext}"));
            }
            Action::ToggleHelp => self.settings.show_help = !self.settings.show_help,
            Action::SetSimDirection(d) => {
                if let Some(sim) = self.sim.as_mut() {
                    sim.set_direction(d);
                }
            }
            Action::ConnectDevice => self.connect_device(),
            Action::DisconnectDevice => self.disconnect_device(),
            Action::RefreshPorts => self.refresh_ports(),
            Action::BrowseReplay => self.dialogs.request(DialogKind::OpenReplay, ""),
            a @ (Action::OpenNoise
            | Action::CloseNoise
            | Action::NoiseStart
            | Action::NoiseStop
            | Action::NoiseResume
            | Action::NoiseDiscardResume
            | Action::NoiseLoad
            | Action::NoiseLoadPair
            | Action::NoiseExport(_)) => self.noise_action(a),
            a @ (Action::OpenMag | Action::CloseMag | Action::MagUse | Action::CaptureShowsField(_)) => {
                self.mag_action(a)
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
                if let Some(d) = &self.device {
                    if d.status.connected { d.spec.to_string() } else { "disconnected".into() }
                } else if self.is_live() {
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
                    } else if self.settings.source == SourceKind::Device {
                        "connect the device".into()
                    } else {
                        "live sources only".into()
                    },
                ),
            },
            Step::Capture if !self.is_live() && self.settings.source == SourceKind::Recording => {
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

    /// Ask the worker for the catalogue's devices and a device's history.
    fn load_history(&mut self, serial: Option<String>) {
        let (db, sessions) = (self.settings.catalogue_path(), self.settings.sessions_dir());
        let job = self.submit(|job| Command::LoadHistory { job, db, sessions, serial });
        if let Some(h) = self.history.as_mut() {
            h.loading = job;
        }
    }

    /// Ask the worker to issue a certificate of the result to `out`.
    pub(super) fn issue_certificate(&mut self, out: PathBuf) {
        let Some(result) = self.result.clone() else {
            self.notify(Level::Warning, "no result to certify yet: run the fit first");
            return;
        };
        let Some(form) = self.certificate.clone() else { return };
        let request = crate::io::certificate::Request {
            customer: self.settings.customer.clone(),
            amend: form.amend.then_some(None),
            reason: if form.amend { form.reason.clone() } else { String::new() },
            issued: None,
        };
        let (lab, catalogue, sessions) =
            (self.settings.lab_path(), self.settings.catalogue_path(), self.settings.sessions_dir());
        let job = self.submit(|job| Command::IssueCertificate {
            job,
            result: Box::new(result),
            lab,
            request,
            out,
            catalogue,
            sessions,
        });
        if let Some(f) = self.certificate.as_mut() {
            f.issuing = job;
            f.said = None;
        }
    }
}
