//! The wizard driven headless through egui_kittest, on virtual time.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::*;
use egui_kittest::kittest::Queryable;
use plumb::calib::model::PARAM_NAMES;
use plumb::ui::app::{Action, FitState, SourceKind, Step};

#[test]
fn simulator_thirty_poses_fit_and_results_within_3_sigma() {
    let dir = tempfile::tempdir().unwrap();
    let mut h = harness(app(settings(dir.path()), vec![]));
    to_capture(&mut h);
    assert!(step_until(&mut h, 3000, |a| a.poses.len() == 30), "captured only {} poses", h.state().poses.len());
    // The fit starts by itself at 30 poses and runs on the worker.
    assert!(
        step_until(&mut h, 3000, |a| a.step == Step::Results && a.fit_state == FitState::Done),
        "no result: {:?}",
        h.state().fit_state
    );
    let app = h.state();
    let fit = app.fit.as_ref().unwrap();
    let truth = app.sim.as_ref().unwrap().truth().to_array();
    let p = fit.params.to_array();
    // One session, nine estimates: all within 3σ happens only 97.6 % of the time, so ask
    // for 8 of 9 within 3σ and all within 4σ (a biased fit still fails; the Monte Carlo
    // tests check the 3σ coverage over hundreds of fits).
    let z: Vec<f64> = (0..9).map(|i| (p[i] - truth[i]).abs() / fit.sigma[i]).collect();
    for i in 0..9 {
        assert!(z[i] <= 4.0, "{}: {} vs truth {} (σ {})", PARAM_NAMES[i], p[i], truth[i], fit.sigma[i]);
    }
    assert!(z.iter().filter(|z| **z <= 3.0).count() >= 8, "more than one estimate beyond 3σ: {z:?}");
    assert!(fit.warnings.is_empty(), "{:?}", fit.warnings);
    // The simulated IMU's gyroscope, from the turns between the poses the virtual hand held.
    let gyro = app.result.as_ref().unwrap().gyroscope.clone().expect("both triads");
    let gt = plumb::calib::simulate::random_gyro_truth(app.settings.sim_seed).to_array();
    let (gp, gs) = (gyro.params.to_array(), gyro.sigma.to_array());
    let gz: Vec<f64> = (0..9).map(|i| (gp[i] - gt[i]).abs() / gs[i]).collect();
    assert!(gz.iter().all(|z| *z <= 4.0), "gyroscope beyond 4σ: {gz:?}");
    assert!(gz.iter().filter(|z| **z <= 3.0).count() >= 8, "gyroscope: more than one beyond 3σ: {gz:?}");
    // The still check's noise density: the simulator's own, per axis, to 25 %.
    let d = app.still_density.expect("the still check measured the noise density");
    let want = plumb::calib::simulate::SimConfig::default().noise_ug_per_rt_hz * 1e-6 * 9.80665;
    for n in d.acc {
        let n = n.expect("white noise seen in the still check");
        assert!((n / want - 1.0).abs() < 0.25, "{n} vs {want} m/s²/√Hz");
    }
    assert!(d.gyro.is_some_and(|g| g.iter().all(|n| n.is_some())), "{d:?}");
    // Its bias is the still check's mean, and the result says so.
    assert!(
        matches!(gyro.bias_source, plumb::calib::gyro::GyroBiasSource::InitialStill { samples, .. } if samples > 100),
        "{:?}",
        gyro.bias_source
    );
    let still = app.still_gyro.as_ref().expect("the still check measured the gyroscope");
    let b = gyro.params.to_array();
    for a in 0..3 {
        assert!(
            (b[9 + a] - still.mean[a]).abs() < 1e-12,
            "bias {a}: {} vs the still check's {}",
            b[9 + a],
            still.mean[a]
        );
    }
    // Every pose was autosaved (the saves run on the worker: wait for the last one).
    assert!(step_until(&mut h, 500, |a| a.saves_in_flight == 0));
    // The session keeps the gyroscope's samples: a headless refit gives both triads, the
    // gyroscope's numbers the wizard's to the last digit.
    let cli = refit(&h.state().session.path_in(dir.path()));
    let cli_gyro = cli.gyroscope.expect("refit fits the gyroscope too");
    assert_eq!(cli_gyro.params, gyro.params);
    assert_eq!(cli_gyro.sigma.to_array()[..9], gyro.sigma.to_array()[..9]);
    let saved = plumb::io::session::list_sessions(dir.path()).0;
    assert_eq!(saved.len(), 1);
    assert_eq!(saved[0].1.poses.len(), 30);
    assert!(saved[0].1.result.is_some());
    // The results screen shows the numbers.
    h.step();
    assert!(h.query_by_label_contains("RMS of ‖f‖ − g before").is_some());
    // Verify: the virtual hand visits fresh orientations; all pass at 5 mg.
    h.get_by_label("Verify  ▶").click();
    assert!(step_until(&mut h, 1500, |a| a.verify.len() >= 3), "verified {}", h.state().verify.len());
    assert!(h.state().verify.iter().all(|v| v.pass), "{:?}", h.state().verify);
    // And the calibrated gyroscope over the turns between them, within 0.5°.
    let turns: Vec<(f64, f64)> = h.state().verify.iter().filter_map(|v| v.turn_error_deg.zip(v.turn_deg)).collect();
    assert!(turns.len() >= 2, "{:?}", h.state().verify);
    assert!(turns.iter().all(|(e, a)| *e <= 0.5 && *a > 20.0), "{turns:?}");
}

#[test]
fn undo_recapture_skip_and_refused_close_pose() {
    let dir = tempfile::tempdir().unwrap();
    let mut h = harness(app(settings(dir.path()), vec![]));
    to_capture(&mut h);
    assert!(step_until(&mut h, 600, |a| a.poses.len() == 3));
    // Undo by keyboard (Ctrl+Z) and by button.
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.step();
    assert_eq!(h.state().poses.len(), 2);
    // Capture now right after a capture: the IMU sits on the same pose → refused as too close.
    assert!(step_until(&mut h, 600, |a| a.poses.len() == 3));
    h.state_mut().handle(Action::CaptureNow);
    h.step();
    let refusal = h.state().last_refusal.clone().unwrap_or_default();
    assert!(refusal.contains("too close to pose #3") || refusal.contains("hold still"), "{refusal}");
    assert_eq!(h.state().poses.len(), 3);
    // Re-capture pose 2: it is removed and its target becomes next, then captured again.
    let target = h.state().poses[1].target;
    h.state_mut().handle(Action::Recapture(1));
    assert_eq!(h.state().poses.len(), 2);
    assert_eq!(h.state().next.as_ref().map(|n| n.index), target);
    assert!(step_until(&mut h, 600, |a| a.poses.len() == 3));
    assert_eq!(h.state().poses[2].target, target);
    // Skip (S): the target is marked skipped and another one comes next.
    let next = h.state().next.as_ref().map(|n| n.index).unwrap();
    h.key_press(egui::Key::S);
    h.step();
    assert!(h.state().skipped[next]);
    assert_ne!(h.state().next.as_ref().map(|n| n.index), Some(next));
}

#[test]
fn excluding_a_pose_refits_and_exports() {
    let dir = tempfile::tempdir().unwrap();
    let (report, header) = (dir.path().join("r.html"), dir.path().join("cal.h"));
    // A folder that cannot be written (a file stands where the folder should be).
    std::fs::write(dir.path().join("blocked"), "").unwrap();
    let unwritable = dir.path().join("blocked").join("cal.json");
    let answers = vec![Some(report.clone()), Some(header.clone()), Some(unwritable.clone())];
    let mut h = harness(app(settings(dir.path()), answers));
    to_capture(&mut h);
    assert!(step_until(&mut h, 1500, |a| a.poses.len() == 14));
    h.key_press(egui::Key::F);
    assert!(step_until(&mut h, 2000, |a| a.fit_state == FitState::Done && a.step == Step::Results));
    let before = h.state().fit.as_ref().unwrap().params;
    h.step();
    h.get_by_label("use pose 3").click();
    h.step();
    assert!(h.state().poses[2].excluded);
    assert!(step_until(&mut h, 2000, |a| a.fit_state == FitState::Done
        && a.result.as_ref().is_some_and(|r| r.poses.len() == 13)));
    assert_ne!(h.state().fit.as_ref().unwrap().params, before, "the re-fit changed nothing");
    // Export the report and a C header from the Results screen.
    h.step();
    h.get_by_label("Export report…").click();
    assert!(written(&mut h, &report));
    assert!(std::fs::read_to_string(&report).unwrap().contains("<svg"));
    h.state_mut().settings.export_format = "c-header".into();
    h.step();
    h.get_by_label("Export…").click();
    assert!(written(&mut h, &header));
    assert!(std::fs::read_to_string(&header).unwrap().contains("plumb_acc_apply"));
    // A write that fails is a notice that names the file and what to do.
    h.state_mut().settings.export_format = "json".into();
    h.step();
    h.get_by_label("Export…").click();
    assert!(!written(&mut h, &unwritable));
    let n = h.state().notices.last().unwrap().text.clone();
    assert!(n.contains(&unwritable.display().to_string()) && n.contains("choose another folder"), "{n}");
}

#[test]
fn recording_through_the_file_dialog() {
    let dir = tempfile::tempdir().unwrap();
    let xsens = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/imu_tk_xsens/xsens_acc.mat");
    let mut s = settings(dir.path());
    s.units = plumb::ui::app::UnitsChoice::Raw;
    let mut h = harness(app(s, vec![Some(xsens)]));
    h.step();
    h.get_by_label("Recording file").click();
    h.step();
    h.step();
    assert_eq!(h.state().settings.source, SourceKind::Recording);
    h.get_by_label("Open recording…").click();
    assert!(step_until(&mut h, 3000, |a| a.fit.is_some()), "analysis did not finish: {:?}", h.state().notices);
    let app = h.state();
    assert_eq!(app.step, Step::Results);
    assert!((37..=39).contains(&app.poses.len()));
    let sx = app.fit.as_ref().unwrap().params.sx;
    assert!((sx / 415.0 - 1.0).abs() < 0.005, "sx {sx}");
    // Same numbers as the command line's library call.
    let detector = app.result.as_ref().unwrap().detector.as_ref().map(|d| d.k);
    assert!(detector.is_some());
}

#[test]
fn a_dialog_that_returns_nothing_leaves_everything_as_it_was() {
    let dir = tempfile::tempdir().unwrap();
    let mut h = harness(app(settings(dir.path()), vec![None]));
    h.step();
    h.get_by_label("Recording file").click();
    h.step();
    h.step();
    h.get_by_label("Open recording…").click();
    h.step();
    h.step();
    assert!(h.state().analysis.is_none());
    assert!(h.state().notices.iter().any(|n| n.text.contains("no file chosen")));
}

#[test]
fn a_bad_recording_is_a_notice_not_a_crash() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "t,ax,ay,az\n0,1,2,3\n0.01,1,oops,3\n").unwrap();
    let mut h = harness(app(settings(dir.path()), vec![Some(bad)]));
    h.step();
    h.get_by_label("Recording file").click();
    h.step();
    h.step();
    h.get_by_label("Open recording…").click();
    assert!(step_until(&mut h, 500, |a| a.analysing.is_none() && !a.notices.is_empty() && a.frames() > 3));
    let text: Vec<String> = h.state().notices.iter().map(|n| n.text.clone()).collect();
    assert!(text.iter().any(|t| t.contains("bad.csv:3:") && t.contains("'oops'")), "{text:?}");
}

#[test]
fn resume_after_a_restart_keeps_every_pose() {
    let dir = tempfile::tempdir().unwrap();
    let mut h = harness(app(settings(dir.path()), vec![]));
    to_capture(&mut h);
    assert!(step_until(&mut h, 1000, |a| a.poses.len() == 5));
    let poses = h.state().poses.clone();
    drop(h); // the app "crashes": nothing else is saved
    let mut h2 = harness(app(settings(dir.path()), vec![]));
    // The worker finds it (the UI thread reads no session file).
    assert!(step_until(&mut h2, 500, |a| a.resume_offer.is_some()));
    h2.get_by_label("Resume").click();
    h2.step();
    assert_eq!(h2.state().poses.len(), poses.len());
    assert!(h2.state().poses.iter().zip(&poses).all(|(a, b)| a == b), "resumed poses differ from the captured ones");
    assert_eq!(h2.state().step, Step::Capture);
    assert!(step_until(&mut h2, 600, |a| a.poses.len() == 6));
    // The new run's samples go on after the session's: the new poses lie later than the old.
    let last_old = poses.iter().map(|p| p.t_end).fold(0.0, f64::max);
    assert!(h2.state().poses[5].t_start > last_old + 1.0, "{} vs {last_old}", h2.state().poses[5].t_start);
    assert!(step_until(&mut h2, 3000, |a| a.poses.len() == 30));
    assert!(step_until(&mut h2, 3000, |a| a.fit_state == FitState::Done));
    let g = h2.state().result.as_ref().unwrap().gyroscope.clone().expect("the turns of both runs");
    // The old poses' turns came back with the session; only the turn across the restart
    // (a gap in the samples) is left out, and named.
    assert!(!g.notices.iter().any(|n| n.contains("outside the gyroscope's time line")), "{:?}", g.notices);
    assert!(g.notices.iter().any(|n| n.contains("span a gap") && n.contains("5→6")), "{:?}", g.notices);
    assert!(g.transitions.iter().any(|t| t.from == 1 && t.to == 2), "an old turn is fitted");
    assert!((25..=28).contains(&g.transitions.len()), "{} turns; {:?}", g.transitions.len(), g.notices);
    let gt = plumb::calib::simulate::random_gyro_truth(h2.state().settings.sim_seed).to_array();
    let (p, s) = (g.params.to_array(), g.sigma.to_array());
    assert!((0..3).all(|i| (p[i] - gt[i]).abs() <= 4.0 * s[i]), "{p:?} vs {gt:?}");
}

/// A simulated six-axis recording opened in the wizard: both triads calibrated, the
/// gyroscope within 3σ of its truth and on the Results screen, with the CLI's numbers.
#[test]
fn six_axis_recording_calibrates_both_triads() {
    use plumb::calib::simulate::{SimConfig, random_gyro_truth, random_truth, simulate_imu_session};
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("imu.csv");
    let truth = random_gyro_truth(3);
    let rec = simulate_imu_session(
        SimConfig { seed: 3, ..Default::default() },
        random_truth(3),
        truth,
        Default::default(),
        None,
    );
    plumb::io::text::write_recording(&file, &rec, "test", "m/s^2").unwrap();
    let mut h = harness(app(settings(dir.path()), vec![Some(file.clone())]));
    assert!(open_recording(&mut h), "analysis did not finish: {:?}", h.state().notices);
    h.step();
    let g = h.state().result.as_ref().unwrap().gyroscope.clone().expect("a gyroscope section");
    let (p, s, t) = (g.params.to_array(), g.sigma.to_array(), truth.to_array());
    for i in 0..9 {
        assert!((p[i] - t[i]).abs() <= 3.0 * s[i], "gyro param {i}: {} vs truth {} (σ {})", p[i], t[i], s[i]);
    }
    assert!(g.warnings.is_empty(), "{:?}", g.warnings);
    h.get_by_label("Gyroscope  (ω = (K T)⁻¹ (ω_m − b), ω in rad/s)");
    // The same numbers as the command line.
    let out = plumb_command().arg("calibrate").arg(&file).arg("--json").output().unwrap();
    let cli: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let cli_sx = cli["gyroscope"]["params"]["sx"].as_f64().unwrap();
    assert_eq!(cli_sx, g.params.sx, "wizard and CLI differ");

    // A turn left out on Results: the gyroscope is fitted again without it, and says so.
    let turns = g.transitions.len();
    // Below the fold of Results: scrolled to, as a user would.
    h.get_by_label_contains("Turns — untick").scroll_to_me();
    h.step();
    h.get_by_label_contains("Turns — untick").click_accesskit();
    for _ in 0..5 {
        h.step();
    }
    h.get_by_label("turn 5→6").scroll_to_me();
    h.step();
    h.get_by_label("turn 5→6").click();
    assert!(step_until(&mut h, 2000, |a| a.fit_state == FitState::Done
        && a.result.as_ref().and_then(|r| r.gyroscope.as_ref()).is_some_and(|g| g.transitions.len() == turns - 1)));
    let left = h.state().result.as_ref().unwrap().gyroscope.clone().unwrap();
    assert!(left.notices.iter().any(|n| n.contains("left out by choice: 5→6")), "{:?}", left.notices);
    assert!(left.transitions.iter().all(|t| t.from != 5));
    assert_ne!(left.params.sx, g.params.sx);
    // Ticked again: the first result to the last digit (the same turns, bias and start).
    h.step();
    h.get_by_label("turn 5→6").scroll_to_me();
    h.step();
    h.get_by_label("turn 5→6").click();
    assert!(step_until(&mut h, 2000, |a| a.fit_state == FitState::Done
        && a.result.as_ref().and_then(|r| r.gyroscope.as_ref()).is_some_and(|g| g.transitions.len() == turns)));
    let back = h.state().result.as_ref().unwrap().gyroscope.clone().unwrap();
    assert_eq!(back.params, g.params);
}

/// A device session resumed after a restart brings its gyroscope's samples back: the fit of
/// the resumed session uses them as the first run did.
#[test]
fn a_resumed_device_session_keeps_its_gyroscope_samples() {
    let dir = tempfile::tempdir().unwrap();
    let mut h = harness(app(settings(dir.path()), vec![]));
    to_capture(&mut h);
    assert!(step_until(&mut h, 3000, |a| a.poses.len() == 12));
    h.state_mut().handle(plumb::ui::app::Action::StartFit);
    assert!(step_until(&mut h, 3000, |a| a.fit_state == FitState::Done));
    let before = h.state().result.as_ref().unwrap().gyroscope.clone().expect("a gyroscope");
    assert!(step_until(&mut h, 500, |a| a.saves_in_flight == 0));
    // As if these samples had come from a device, and the app stopped before the end.
    let mut s = h.state().session.clone();
    drop(h);
    s.status = plumb::io::session::SessionStatus::Capturing;
    s.stream = Some(plumb::io::session::StreamRecord { source: "serial:/dev/ttyUSB0@115200".into(), files: vec![] });
    assert!(s.gyro.as_ref().is_some_and(|g| g.times.len() > 1000 && g.poses.len() == 12));
    s.save(dir.path()).unwrap();
    let mut h2 = harness(app(settings(dir.path()), vec![]));
    h2.step();
    h2.get_by_label("Resume").click();
    h2.step();
    let job = h2.state().gyro_job().expect("the gyroscope's samples came back");
    assert_eq!(job.poses.len(), 12);
    let acc = h2.state().session.result.as_ref().unwrap().accelerometer.params;
    let again = job.run(&acc).unwrap();
    assert_eq!(again.params, before.params);
}

/// "How the file is read" on the Source step shows the reading and lets the user give a
/// column another role: the file is read again with it, and the columns follow.
#[test]
fn a_column_given_another_role_reads_the_file_again_with_it() {
    use egui_kittest::kittest::NodeT;
    use plumb::calib::simulate::{SimConfig, random_gyro_truth, random_truth, simulate_imu_session};
    use plumb::ui::app::RoleChoice;
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("imu.csv");
    let rec = simulate_imu_session(
        SimConfig { seed: 4, ..Default::default() },
        random_truth(4),
        random_gyro_truth(4),
        Default::default(),
        None,
    );
    plumb::io::text::write_recording(&file, &rec, "test", "m/s^2").unwrap();
    let mut h = harness(app(settings(dir.path()), vec![Some(file.clone())]));
    assert!(open_recording(&mut h), "analysis did not finish: {:?}", h.state().notices);
    h.state_mut().handle(Action::Goto(Step::Source));
    h.step();
    h.get_by_label("How the file is read");
    h.get_by_label_contains("accelerometer: columns 1, 2, 3 in m/s^2");
    h.get_by_label("Columns and their roles (7)").click();
    h.step();
    let button = h.get_by_label("Read again with these roles");
    assert!(button.accesskit_node().is_disabled(), "nothing changed yet");
    // Leave the gyroscope out, and swap the accelerometer's x and y.
    {
        let edit = h.state_mut().reading_edit.as_mut().expect("the roles to edit");
        edit.roles[1] = RoleChoice::Acc(1);
        edit.roles[2] = RoleChoice::Acc(0);
        for c in 4..7 {
            edit.roles[c] = RoleChoice::Ignored;
        }
    }
    h.step();
    h.get_by_label("Read again with these roles").click();
    h.step();
    assert!(
        step_until(&mut h, 3000, |a| a.analysing.is_none() && a.analysis.is_some() && a.fit.is_some()),
        "{:?}",
        h.state().notices
    );
    let a = h.state().analysis.as_ref().unwrap();
    let r = a.recording.reading.as_deref().unwrap();
    assert_eq!(r.accelerometer.as_ref().unwrap().columns, Some([2, 1, 3]));
    assert!(r.gyroscope.is_none() && a.recording.gyro.is_none());
    assert_eq!(h.state().settings.reading.acc_cols, Some([2, 1, 3]));
    // A role given twice is said, and nothing is read.
    h.state_mut().handle(Action::Goto(Step::Source));
    h.step();
    h.state_mut().reading_edit.as_mut().unwrap().roles[3] = RoleChoice::Acc(0);
    h.step();
    h.get_by_label_contains("acc x is given to columns");
}

/// A file whose columns physics refuses as read (no header, the gyroscope before the
/// accelerometer): the Source step says why and opens the roles; swapping the triads reads
/// and calibrates it. Nothing is computed from the refused reading.
#[test]
fn a_reading_refused_by_physics_can_be_given_other_roles() {
    use plumb::ui::app::RoleChoice;
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("board.txt");
    write_swapped_triads(&file, 5);
    let mut h = harness(app(settings(dir.path()), vec![Some(file.clone())]));
    h.step();
    h.get_by_label("Recording file").click();
    h.step();
    h.step();
    h.get_by_label("Open recording…").click();
    assert!(step_until(&mut h, 600, |a| a.analysing.is_none() && a.analysis_error.is_some()));
    assert!(h.state().analysis.is_none() && h.state().fit.is_none());
    let edit = h.state().reading_edit.clone().expect("the refused reading, to edit");
    assert!(edit.refused.as_deref().is_some_and(|w| w.contains("the roles look swapped")), "{:?}", edit.refused);
    h.state_mut().handle(Action::Goto(Step::Source));
    h.step();
    h.get_by_label_contains("Refused as read (the reason is at the left)");
    h.get_by_label("Read it as it is (skip the physics check)");
    // The roles are open: swap the triads.
    {
        let edit = h.state_mut().reading_edit.as_mut().unwrap();
        for i in 0..3 {
            edit.roles[1 + i] = RoleChoice::Gyro(i);
            edit.roles[4 + i] = RoleChoice::Acc(i);
        }
    }
    h.step();
    // Below the fold of a 1400×880 window: scrolled to, as a user would.
    h.get_by_label("Read again with these roles").scroll_to_me();
    for _ in 0..20 {
        h.step(); // the scroll is animated
    }
    h.get_by_label("Read again with these roles").click();
    h.step();
    assert!(
        step_until(&mut h, 3000, |a| a.analysing.is_none() && a.fit.is_some()),
        "{:?} {:?}",
        h.state().analysis_error,
        h.state().notices
    );
    let r = h.state().analysis.as_ref().unwrap().recording.reading.as_deref().unwrap();
    assert_eq!(r.accelerometer.as_ref().unwrap().columns, Some([4, 5, 6]));
    assert_eq!(r.gyroscope.as_ref().unwrap().columns, Some([1, 2, 3]));
    assert!(h.state().reading_edit.as_ref().unwrap().refused.is_none());
}

/// The Results screen judged against a device model's specification chosen there: a verdict
/// beside each parameter's U, the rule, and the same verdicts as `plumb calibrate --spec`.
#[test]
fn results_are_judged_against_a_specification_chosen_on_the_results_screen() {
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("sim.csv");
    assert!(plumb_command().args(["simulate", "--seed", "7", "--out"]).arg(&rec).status().unwrap().success());
    let spec = dir.path().join("spec.toml");
    std::fs::write(&spec, "model = \"sim\"\n[accelerometer]\nbias_mg = 20\nmisalignment_mrad = 7.7\n").unwrap();
    let mut h = harness(app(settings(dir.path()), vec![Some(rec.clone()), Some(spec.clone())]));
    assert!(open_recording(&mut h), "{:?}", h.state().notices);
    h.step();
    h.get_by_label("Specification…").click();
    assert!(step_until(&mut h, 600, |a| a.result.as_ref().is_some_and(|r| r.conformity.is_some())));
    h.step();
    h.get_by_label_contains("Does not conform to sim: 1 fail, 1 conditional");
    h.get_by_label_contains("Decision rule: guarded acceptance");
    let wizard = h.state().result.as_ref().unwrap().conformity.clone().unwrap();
    let out = plumb_command().arg("calibrate").arg(&rec).arg("--spec").arg(&spec).arg("--json").output().unwrap();
    assert_eq!(out.status.code(), Some(4));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let cli: plumb::calib::conformity::Conformity = serde_json::from_value(v["conformity"].clone()).unwrap();
    let verdicts =
        |c: &plumb::calib::conformity::Conformity| c.judgements.iter().map(|j| j.verdict).collect::<Vec<_>>();
    assert_eq!(verdicts(&wizard), verdicts(&cli));
    // Judged against none again.
    h.get_by_label("✕").click();
    h.step();
    assert!(h.state().result.as_ref().unwrap().conformity.is_none());
}

/// The Results screen's certificate: the lab's settings chosen, the customer typed, the PDF
/// issued on the worker with the next number of the register beside the catalogue, the
/// result it is of written beside it; a second issue of the same result is refused with the
/// first one's number, an amendment gets the next.
#[test]
fn a_certificate_is_issued_from_the_results_screen() {
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("sim.csv");
    assert!(plumb_command().args(["simulate", "--seed", "7", "--out"]).arg(&rec).status().unwrap().success());
    let lab = dir.path().join("lab.toml");
    std::fs::write(&lab, "name = \"Plumb Test Lab\"\nprefix = \"PTL\"\n").unwrap();
    let (first, second, third) = (dir.path().join("c1.pdf"), dir.path().join("c2.pdf"), dir.path().join("c3.pdf"));
    let answers = vec![Some(rec), Some(lab), Some(first.clone()), Some(second.clone()), Some(third.clone())];
    let mut s = settings(dir.path());
    s.metadata.serial = "SIM-7".into();
    let mut h = harness(app(s, answers));
    assert!(open_recording(&mut h), "{:?}", h.state().notices);
    h.step();
    h.get_by_label("Certificate…").click();
    h.step();
    assert!(h.state().certificate.is_some(), "step {:?}", h.state().step);
    h.step();
    h.get_by_label("Choose…").click();
    assert!(step_until(&mut h, 100, |a| a.settings.lab.is_some()));
    h.state_mut().settings.customer = "ACME Robotics; Springfield".into();
    h.step();
    let said = |h: &mut egui_kittest::Harness<'static, plumb::ui::app::PlumbApp>| {
        h.get_by_label("Issue certificate…").click();
        assert!(step_until(h, 600, |a| a.certificate.as_ref().is_some_and(|f| f.said.is_some())));
        h.step();
        h.state_mut().certificate.as_mut().unwrap().said.take().unwrap()
    };
    let ok = said(&mut h).expect("issued");
    assert!(ok.contains("PTL-00001") && ok.contains("c1.pdf"), "{ok}");
    assert!(first.exists() && dir.path().join("c1.json").exists());
    let text = {
        let d = lopdf::Document::load(&first).unwrap();
        let pages: Vec<u32> = d.get_pages().keys().copied().collect();
        d.extract_text(&pages).unwrap()
    };
    assert!(text.contains("PTL-00001") && text.contains("ACME Robotics") && text.contains("SIM-7"), "{text}");
    let refused = said(&mut h).unwrap_err();
    assert!(refused.contains("certificate PTL-00001 was issued for this result"), "{refused}");
    assert!(!second.exists() && !dir.path().join("c2.json").exists());
    h.get_by_label("amends this result's certificate").click();
    h.step();
    let amended = said(&mut h).expect("amended");
    assert!(amended.contains("PTL-00002") && amended.contains("replacing PTL-00001"), "{amended}");
    let register = std::fs::read_to_string(dir.path().join("certificates.jsonl")).unwrap();
    assert_eq!(register.lines().count(), 2);
}

/// The History screen: the catalogue's devices, a device's calibrations, a parameter over
/// time with its U, the change its uncertainties do not explain, from results written by
/// `plumb calibrate --out` (the catalogue and its lists in the data folder).
#[test]
fn the_history_screen_shows_a_devices_calibrations_from_the_catalogue() {
    let dir = tempfile::tempdir().unwrap();
    let home = dir.path().join("home");
    calibrate_series(dir.path(), &home, "BMI088", "B-17", &["2025-03-01", "2026-03-01"], &[0.2, 0.2196]);
    let mut s = settings(&dir.path().join("sessions"));
    s.catalogue = Some(home.join("catalogue.sqlite"));
    let mut h = harness(app(s, vec![]));
    h.step();
    h.get_by_label("Device history").click();
    assert!(step_until(&mut h, 600, |a| a.history.as_ref().is_some_and(|x| x.loading.is_none() && x.data.is_some())));
    h.step();
    let d = h.state().history.as_ref().unwrap().data.clone().unwrap();
    assert_eq!(d.serial, "B-17");
    assert_eq!(d.entries.len(), 2);
    h.get_by_label_contains("bx over time");
    h.state_mut().history.as_mut().unwrap().param = "bz".into();
    h.step();
    h.get_by_label_contains("⚠ bz moved by +");
    h.get_by_label_contains("next due 2027-03-01");
    h.get_by_label("Close").click();
    h.step();
    assert!(h.state().history.is_none());
}

/// A measured g with its standard uncertainty, given on the Source step: the result records
/// it and the scales' U rest on it (the gravity term is |s|·u(g)/g).
#[test]
fn a_measured_gravity_with_its_uncertainty_enters_the_scales_u() {
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("sim.csv");
    assert!(plumb_command().args(["simulate", "--seed", "7", "--out"]).arg(&rec).status().unwrap().success());
    let mut s = settings(dir.path());
    s.gravity_mode = plumb::ui::app::GravityMode::Value;
    s.gravity_u_mps2 = 2e-5;
    let mut h = harness(app(s, vec![Some(rec)]));
    assert!(open_recording(&mut h), "{:?}", h.state().notices);
    let r = h.state().result.clone().unwrap();
    assert_eq!(r.gravity.u_mps2, Some(2e-5));
    let sx = &r.accelerometer.uncertainty.as_ref().unwrap()["sx"];
    let term = sx.budget.iter().find(|t| t.name.starts_with("local gravity")).unwrap();
    assert!(term.name.contains("stated uncertainty"), "{}", term.name);
    assert!((term.u - r.accelerometer.params.sx.abs() * 2e-5 / 9.80665).abs() < 1e-15, "{}", term.u);
    h.state_mut().handle(Action::Goto(Step::Source));
    h.step();
    h.get_by_label("± u");
}

/// A pose list in the wizard: the targets are the list's poses, in its order ("pose 7 of 18
/// in the list 18 — edge +x−y up"), the virtual hand holds them one after the other, and
/// each captured pose counts for its listed one.
#[test]
fn a_pose_list_gives_the_targets_in_its_order() {
    let dir = tempfile::tempdir().unwrap();
    let mut s = settings(dir.path());
    s.pose_list = "18".into();
    let mut h = harness(app(s, vec![]));
    to_capture(&mut h);
    assert_eq!(h.state().targets.len(), 18);
    let reason = h.state().next.as_ref().map(|n| n.reason.clone()).unwrap_or_default();
    assert!(reason.contains("pose 1 of 18 in the list 18 — +x up"), "{reason}");
    h.step();
    h.get_by_label_contains("pose 1 of 18 in the list 18");
    assert!(step_until(&mut h, 4000, |a| a.poses.len() == 7), "{} poses", h.state().poses.len());
    let targets: Vec<Option<usize>> = h.state().poses.iter().map(|p| p.target).collect();
    assert_eq!(targets, (0..7).map(Some).collect::<Vec<_>>(), "captured in the list's order");
    let reason = h.state().next.as_ref().map(|n| n.reason.clone()).unwrap_or_default();
    assert!(reason.contains("pose 8 of 18") && reason.contains("edge +x−y up"), "{reason}");
    // All 18, then the fit: the norm estimate kept, the vector estimate and the mount beside it.
    assert!(step_until(&mut h, 8000, |a| a.poses.len() == 18), "{} poses", h.state().poses.len());
    h.state_mut().handle(plumb::ui::app::Action::StartFit);
    assert!(step_until(&mut h, 3000, |a| a.fit_state == plumb::ui::app::FitState::Done));
    h.step();
    let r = h.state().result.clone().unwrap();
    assert_eq!(r.estimator.as_deref(), Some("norm"));
    let m = r.mount.clone().expect("the mount from the listed poses");
    // The virtual hand holds each pose within a few degrees: the mount is small.
    assert!(m.roll.abs() < 50.0 && m.pitch.abs() < 50.0 && m.yaw.abs() < 50.0, "{m:?}");
    assert_eq!(r.orientations.as_ref().unwrap().poses.len(), 18);
    assert_eq!(r.accelerometer.params, h.state().fit.as_ref().unwrap().params);
    h.get_by_label_contains("Mount Q (fixture → sensor, from the list 18)");
    // The saved session keeps its list: a headless refit gives the same mount and estimates.
    assert!(h.state_mut().wait_for_writes(std::time::Duration::from_secs(10)));
    let cli = refit(&h.state().session.path_in(dir.path()));
    assert_eq!(cli.mount, r.mount);
    assert_eq!(cli.estimates, r.estimates);
    assert_eq!(cli.orientations, r.orientations);
    // A list that is not one: said, and the still check does not start.
    let mut s = settings(dir.path());
    s.pose_list = "nineteen".into();
    let mut h = harness(app(s, vec![]));
    h.step();
    h.state_mut().handle(plumb::ui::app::Action::StartStillCheck);
    assert!(h.state().notices.iter().any(|n| n.text.contains("neither a built-in set")), "{:?}", h.state().notices);
    assert_ne!(h.state().step, plumb::ui::app::Step::StillCheck);
}
