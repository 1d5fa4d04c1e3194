//! The wizard driven headless from an "Xsens": the virtual MTi on a socat pty pair, chosen
//! in the device list, configured, captured pose by pose (a clipped stretch never enters a
//! pose, each pose keeps its temperature), fitted, and left as it was found; its stream
//! file re-fits both triads on the command line.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::time::Duration;

use common::*;
use egui_kittest::kittest::Queryable;
use plumb::calib::simulate::{Script, SimConfig, random_truth, simulate_session};
use plumb::source::virtual_mti::{Faults, VirtualMti, VirtualMtiOptions};
use plumb::ui::app::{Action, FitState, SourceKind, Step};
use plumb::ui::device::DeviceKind;

/// A simulated session for the virtual MTi, played 12 times faster, after 12 s still.
fn session_at_12x() -> (SimConfig, VirtualMtiOptions) {
    let c = SimConfig::default();
    let script = Script { initial_still_s: 12.0, ..Default::default() };
    let rec = simulate_session(c, random_truth(c.seed), script, None);
    let mut o = VirtualMtiOptions::new(rec);
    o.speed = 12.0;
    (c, o)
}

/// The wizard set up for an MTi on `port` (the pty's other end), with a 4 s still check.
fn mti_settings(sessions: &std::path::Path, port: &std::path::Path) -> plumb::ui::Settings {
    let mut s = settings(sessions);
    s.source = SourceKind::Device;
    s.still_check_s = 4.0;
    s.device.kind = DeviceKind::Xsens;
    s.device.serial_port = port.display().to_string();
    s.device.xsens_baud = 921_600;
    s
}

#[test]
fn a_whole_calibration_from_an_xsens_mti() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("mti"), dir.path().join("ttyMTi"));
    if !have_socat() {
        return;
    }
    let mut socat = socat_pair(&a, &b);
    let (c, mut o) = session_at_12x();
    // Four seconds of clipping flags over one of the held orientations.
    let clip = (40.0, 44.0);
    // And damage: one frame in 97 garbled, flipped or cut.
    o.faults = Faults { clip_between_s: Some(clip), every: 97, ..Default::default() };
    let initial = o.initial_config.clone();
    let mti = VirtualMti::spawn(&a, o).unwrap();

    let mut s = mti_settings(&dir.path().join("sessions"), &b);
    s.capture.auto_capture = false;
    let mut h = harness(app(s, vec![]));
    connect(&mut h);
    // The device panel names the MTi.
    h.step();
    assert!(h.query_by_label_contains("MTi-300-2A5G4").is_some(), "the panel names the device");
    h.get_by_label("Next: still check  ▶").click();
    h.step();
    assert!(run_until(&mut h, Duration::from_secs(10), |_| {}, |a| a.step == Step::Capture), "{:?}", h.state().notices);
    run_until(&mut h, Duration::from_secs(40), space_in_each_new_orientation, |_| mti.state().finished);
    for _ in 0..20 {
        h.step();
    }
    let app = h.state();
    let poses = app.poses.len();
    assert!((27..=30).contains(&poses), "{poses} poses; {:?}", app.notices);
    let x = app.device.as_ref().unwrap().status.xsens.clone().unwrap();
    assert!(x.clipped_samples >= 300, "{x:?}");
    assert!(x.bad_frames >= 20 && x.dropped_samples >= 20, "the damage is counted: {x:?}");
    for p in &app.poses {
        assert!(p.t_end < clip.0 || p.t_start > clip.1, "a pose holds clipped samples: {} – {}", p.t_start, p.t_end);
        let t = p.temp_c.expect("each pose keeps the MTi's temperature");
        assert!((31.0..33.0).contains(&t), "{t}");
    }
    assert!(app.temperature().is_some_and(|(_, drift)| drift > 0.5), "the warm-up shows");
    h.key_press(egui::Key::F);
    h.step(); // (the key is taken by this frame: the fit waited for is the one it starts)
    assert!(step_until(&mut h, 3000, |a| a.fit_state == FitState::Done));
    let result = h.state().result.clone().unwrap();
    assert!(result.fit.rms_after_mg < 2.0, "{} mg", result.fit.rms_after_mg);
    // Both triads: the gyroscope from the turns between the poses captured by hand.
    let gyro = result.gyroscope.clone().unwrap_or_else(|| panic!("no gyroscope: {:?}", result.warnings));
    let truth = plumb::calib::simulate::random_gyro_truth(c.seed);
    let (got, sigma) = (gyro.params, gyro.sigma);
    for (k, v, s, want) in
        [("sx", got.sx, sigma.sx, truth.sx), ("sy", got.sy, sigma.sy, truth.sy), ("sz", got.sz, sigma.sz, truth.sz)]
    {
        assert!((v - want).abs() < 4.0 * s, "{k}: {v} ± {s}, truth {want}");
    }
    assert!(h.query_by_label_contains("Gyroscope").is_some(), "the Results step shows the gyroscope");

    // Leaving: the MTi is put back as it was found, and the user is told.
    h.state_mut().handle(Action::Goto(Step::Source));
    h.step();
    h.get_by_label("Disconnect").click();
    h.step();
    assert!(h.state().notices.iter().any(|n| n.text.contains("put back as found")), "{:?}", h.state().notices);
    assert_eq!(mti.state().config, initial);

    // The stream went to the session's CSV with both triads and the temperature.
    let file = h.state().session.stream.clone().unwrap().files[0].clone();
    drop(mti);
    let _ = socat.kill();
    let _ = socat.wait();
    let text = std::fs::read_to_string(&file).unwrap();
    // The MTi sends its MagneticField too (in its arbitrary units).
    assert!(text.lines().nth(1) == Some("t,ax,ay,az,gx,gy,gz,temp,mx,my,mz"), "{}", &text[..300]);
    let out = plumb_command().args(["calibrate", "--json"]).arg(&file).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(j["gyroscope"]["params"]["sx"].as_f64().is_some_and(|s| (s - 1.0).abs() < 0.05), "{}", j["gyroscope"]);
}

/// Free capture from the virtual MTi: after "Next" nothing is pressed — its poses are taken
/// by themselves, the fit starts when the session has its poses and the MTi holds still (or
/// goes quiet), and the Results step shows both triads.
#[test]
fn free_capture_from_an_xsens_mti_needs_no_click() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("mti"), dir.path().join("ttyMTi"));
    if !have_socat() {
        return;
    }
    let mut socat = socat_pair(&a, &b);
    let (_, o) = session_at_12x();
    let mti = VirtualMti::spawn(&a, o).unwrap();
    let mut s = mti_settings(&dir.path().join("sessions"), &b);
    s.capture.mode = plumb::calib::capture::CaptureMode::Free;
    let mut h = harness(app(s, vec![]));
    connect(&mut h);
    hands_off_to_results(&mut h);
    let app = h.state();
    assert!((30..=31).contains(&app.poses.len()), "{} poses (30 and the still start)", app.poses.len());
    assert!(app.result.as_ref().is_some_and(|r| r.gyroscope.is_some() && r.fit.rms_after_mg < 2.0));
    drop(mti);
    let _ = socat.kill();
    let _ = socat.wait();
}
