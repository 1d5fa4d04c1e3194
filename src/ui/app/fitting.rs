//! What happens when a fit or a recording analysis comes back from the worker.

use super::*;
impl PlumbApp {
    /// Judge the result against the chosen specification, if there is one.
    pub(super) fn judge_result(&mut self) {
        if let (Some(r), Some((spec, path))) = (self.result.as_mut(), &self.spec) {
            crate::io::spec::judge_into(r, spec, path);
        }
    }

    /// The vector estimate of a pose-list session beside the norm fit the result keeps: the
    /// mount Q, both estimates and each pose's vector residual.
    pub(super) fn attach_vector(
        &mut self,
        vector: Option<Result<Box<(crate::calib::known::KnownOutcome, crate::calib::orientations::PoseList)>, String>>,
    ) {
        let Some(r) = self.result.as_mut() else { return };
        match vector {
            Some(Ok(k)) => {
                let (outcome, list) = *k;
                r.attach_known(&outcome, &crate::calib::known::KnownOptions::wizard(list));
            }
            Some(Err(e)) => r.warnings.push(e),
            None => {}
        }
    }

    pub(super) fn fit_finished(
        &mut self,
        result: Result<Box<FitOutcome>, FitError>,
        gyro: Option<Result<Box<crate::calib::gyro::GyroCalibration>, String>>,
    ) {
        match result {
            Ok(out) => {
                let g = self.gravity();
                let poses: Vec<&Pose> = self.fit_poses();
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
                        let mut r = ResultFile::from_recording(&a.calibration, ctx);
                        // A fit that carried the gyroscope (turns left out) has its own.
                        match (&gyro, &a.gyro) {
                            (Some(Ok(g)), _) => {
                                r.gyroscope = Some(crate::io::result_file::Gyroscope::from_calibration(g));
                            }
                            (Some(Err(e)), _) => r.warnings.push(e.clone()),
                            (None, Some(Ok(g))) => {
                                r.gyroscope = Some(crate::io::result_file::Gyroscope::from_calibration(g));
                            }
                            (None, Some(Err(e))) => r.warnings.push(e.clone()),
                            (None, None) => {}
                        }
                        // The magnetometer as `plumb calibrate` gives it.
                        match &a.mag {
                            Some(Ok(m)) => {
                                r.magnetometer = Some(crate::io::result_mag::Magnetometer::from_calibration(m));
                            }
                            Some(Err(e)) => r.warnings.push(e.clone()),
                            None => {}
                        }
                        r.assess_uncertainty(crate::calib::uncertainty::interval_temperatures(
                            &a.recording,
                            &a.calibration.intervals,
                        ));
                        r
                    }
                    _ => {
                        let mut r = ResultFile::from_poses(&poses, &out, g, self.units(), metadata);
                        match &gyro {
                            Some(Ok(c)) => {
                                r.gyroscope = Some(crate::io::result_file::Gyroscope::from_calibration(c));
                            }
                            Some(Err(e)) => r.warnings.push(e.clone()),
                            None => {}
                        }
                        r.assess_uncertainty(crate::calib::uncertainty::temperature_range(
                            poses.iter().filter_map(|p| p.temp_c),
                        ));
                        r
                    }
                };
                let before = result.poses.iter().map(|p| p.residual_before).collect();
                self.fit_before_mps2 = before;
                self.result = Some(result);
                self.judge_result();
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

    pub(super) fn source_label(&self) -> String {
        match (self.settings.source, &self.analysis) {
            (SourceKind::Recording, Some(a)) => a.path.display().to_string(),
            (SourceKind::Recording, None) => "recording".into(),
            (SourceKind::Simulator, _) => format!("simulator (seed {})", self.settings.sim_seed),
            (SourceKind::Device, _) => match &self.session.stream {
                Some(StreamRecord { source, files }) => match files.last() {
                    Some(f) => format!("{source}, recorded to {}", f.display()),
                    None => source.clone(),
                },
                None => "live device".into(),
            },
        }
    }

    pub(super) fn analysis_finished(&mut self, result: Result<Box<Analysis>, String>) {
        self.analysis_error = None;
        match result {
            Ok(a) => {
                self.poses = a
                    .calibration
                    .intervals
                    .iter()
                    .map(|iv| {
                        // The interval already has its mean and std: no second pass over the samples.
                        let raw =
                            a.recording.acc.get(iv.start_index..=iv.end_index).map(|s| s.to_vec()).unwrap_or_default();
                        Pose {
                            t_start: iv.t_start,
                            t_end: iv.t_end,
                            mean: iv.mean,
                            std: iv.std,
                            target: None,
                            raw,
                            excluded: false,
                            temp_c: a.recording.temp_c.as_ref().and_then(|t| {
                                let v = t.get(iv.start_index..=iv.end_index)?;
                                (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
                            }),
                            mag: None,
                        }
                    })
                    .collect();
                for n in a.recording.notices.iter().chain(&a.calibration.notices) {
                    self.notices.push(Notice { level: Level::Info, text: n.clone() });
                }
                let fit = a.calibration.fit.clone();
                self.mag_calibration = a.mag.as_ref().and_then(|m| m.as_ref().ok()).cloned();
                self.mag_points = match (&self.mag_calibration, a.recording.mag_channel()) {
                    (Some(_), Some((_, m))) => {
                        crate::calib::mag::coverage::thin(m, crate::calib::mag::coverage::CELL_CAP)
                    }
                    _ => Vec::new(),
                };
                self.settings.last_recording = Some(a.path.clone());
                let asked = self.settings.reading.gyro_units;
                self.reading_edit = a.recording.reading.as_deref().map(|r| ReadingEdit::new(a.path.clone(), r, asked));
                self.analysis = Some(a);
                // The analysis already fitted the poses: take its result as it is.
                self.fit_finished(Ok(Box::new(fit)), None);
            }
            Err(e) => {
                self.analysis_error = Some(e.clone());
                self.notify(Level::Error, format!("{e}. Check the file, or set its units and rate on the Source step"))
            }
        }
    }
}
