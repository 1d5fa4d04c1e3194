//! The Noise screen driven headless: a live run of the simulator recorded to disk and
//! analysed as it grows, its exports, a crash and its resume, and a still file loaded.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::{Path, PathBuf};
use std::time::Duration;

use common::*;
use egui_kittest::kittest::Queryable;
use plumb::ui::Clock;
use plumb::ui::app::PlumbApp;
use plumb::ui::dialogs::ScriptedDialogs;

/// The wizard on a virtual clock of one second per frame (the simulator makes 100 samples a frame).
fn noise_app(dir: &Path, answers: Vec<Option<PathBuf>>) -> PlumbApp {
    PlumbApp::new(settings(dir), Clock::virtual_steps(1.0), Box::new(ScriptedDialogs::new(answers)), None)
}

#[test]
fn a_live_run_records_analyses_exports_and_resumes_after_a_crash() {
    let dir = tempfile::tempdir().unwrap();
    let (yaml, html) = (dir.path().join("imu.yaml"), dir.path().join("noise.html"));
    let mut h = harness(noise_app(dir.path(), vec![Some(yaml.clone()), Some(html.clone())]));
    h.step();
    h.get_by_label("Noise (Allan deviation)").click();
    h.step();
    h.step();
    assert!(h.state().show_noise && h.query_by_label_contains("the random errors of a still IMU").is_some());
    h.state_mut().noise_screen.as_mut().unwrap().minutes = 3.0;
    h.get_by_label("▶ Start the run").click();
    h.step();
    assert!(h.state().noise_screen.as_ref().unwrap().recording());
    // The curve appears while the run goes on, then the run ends by itself at 3 min.
    assert!(run_until(
        &mut h,
        Duration::from_secs(60),
        |_| {},
        |a| { a.noise_screen.as_ref().is_some_and(|s| s.report.is_some() && s.recording()) }
    ));
    assert!(run_until(
        &mut h,
        Duration::from_secs(60),
        |_| {},
        |a| {
            let s = a.noise_screen.as_ref().unwrap();
            !s.recording() && s.job.is_none() && s.report.as_ref().is_some_and(|r| r.duration_s >= 179.0)
        }
    ));
    h.step();
    let s = h.state().noise_screen.as_ref().unwrap();
    let run = s.run.as_ref().unwrap();
    assert!(run.info.done && (run.elapsed_s() - 180.0).abs() < 1.0, "{}", run.elapsed_s());
    let r = s.report.as_ref().unwrap();
    // The simulator's densities: 150 µg/√Hz and 0.01 °/s/√Hz.
    for a in &r.accelerometer().unwrap().axes {
        let n = a.n.unwrap();
        assert!((n / (150e-6 * 9.80665) - 1.0).abs() < 0.1, "acc N {n}");
    }
    for a in &r.gyroscope().unwrap().axes {
        let n = a.n.unwrap();
        assert!((n / 0.01f64.to_radians() - 1.0).abs() < 0.1, "gyro N {n}");
    }
    assert!(h.query_by_label_contains("N, white noise").is_some());
    assert!(h.query_all_by_label_contains("µg/√Hz").count() >= 3);
    // The recording on disk reads back with the command line's reader, all of it.
    let rec = plumb::io::text::read_recording(&run.path, &Default::default()).unwrap();
    assert_eq!(rec.len(), run.len());
    h.state_mut().noise_screen.as_mut().unwrap().rostopic = "/mti/imu".into();
    h.get_by_label("Kalibr imu.yaml…").click();
    assert!(written(&mut h, &yaml));
    let y = std::fs::read_to_string(&yaml).unwrap();
    assert!(y.contains("rostopic: /mti/imu\nupdate_rate: 100.000"), "{y}");
    assert!(y.contains("accelerometer_noise_density:") && y.contains("gyroscope_random_walk:"), "{y}");
    assert!(y.contains("NOT SEEN"), "three minutes show no random walk: a bound, said so\n{y}");
    h.get_by_label("Report (HTML)…").click();
    assert!(written(&mut h, &html));
    let page = std::fs::read_to_string(&html).unwrap();
    assert!(page.contains("Noise (Allan deviation)") && page.contains("<svg") && page.contains("µg/√Hz"));

    // A second run, cut short by a crash (the app dropped mid-run).
    let csv = {
        let mut h = harness(noise_app(dir.path(), vec![]));
        h.step();
        h.get_by_label("Noise (Allan deviation)").click();
        h.step();
        h.step();
        h.state_mut().noise_screen.as_mut().unwrap().minutes = 10.0;
        h.get_by_label("▶ Start the run").click();
        for _ in 0..40 {
            h.step();
        }
        h.state().noise_screen.as_ref().unwrap().run.as_ref().unwrap().path.clone()
    };
    let mut h = harness(noise_app(dir.path(), vec![]));
    h.step();
    h.get_by_label("Noise (Allan deviation)").click();
    h.step();
    // The worker looks for it (the UI thread reads no folder).
    let offered = |a: &PlumbApp| a.noise_screen.as_ref().is_some_and(|s| s.resume_offer.is_some());
    assert!(run_until(&mut h, Duration::from_secs(10), |_| {}, offered));
    h.step();
    assert!(h.query_by_label_contains("An unfinished noise run of 10 min").is_some());
    h.get_by_label("Resume").click();
    h.step();
    // The recording is read back on the worker.
    let resumed = |a: &PlumbApp| a.noise_screen.as_ref().is_some_and(|s| s.run.is_some());
    assert!(run_until(&mut h, Duration::from_secs(20), |_| {}, resumed));
    let before = h.state().noise_screen.as_ref().unwrap().run.as_ref().unwrap().elapsed_s();
    assert!((38.0..41.0).contains(&before), "{before}");
    for _ in 0..20 {
        h.step();
    }
    let run = h.state().noise_screen.as_ref().unwrap().run.as_ref().unwrap();
    assert_eq!(run.path, csv);
    assert!(run.recording_since_resume() && run.elapsed_s() > before + 15.0, "{}", run.elapsed_s());
    // Leaving the screen keeps the run recording; the button says how far it is.
    h.get_by_label("Close").click();
    h.step();
    h.step();
    assert!(h.state().noise_screen.as_ref().unwrap().recording() && !h.state().show_noise);
    assert!(h.query_by_label_contains("Noise (recording").is_some());
    h.get_by_label_contains("Noise (recording").click();
    h.step();
    h.step();
    h.get_by_label("Stop the run").click();
    h.step();
    h.step();
    assert!(!h.state().noise_screen.as_ref().unwrap().recording());
}

/// Click "Load a recording or bag…" and wait for the worker's answer (a report or a status).
fn load(h: &mut egui_kittest::Harness<'static, PlumbApp>) {
    h.get_by_label("Load a recording or bag…").click();
    h.step();
    h.step();
    let done = |a: &PlumbApp| a.noise_screen.as_ref().is_some_and(|s| s.job.is_none());
    assert!(run_until(h, Duration::from_secs(30), |_| {}, done));
    h.step();
}

#[test]
fn a_still_file_is_analysed_and_a_moving_one_is_warned_about() {
    let dir = tempfile::tempdir().unwrap();
    let still = dir.path().join("still.csv");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_plumb"))
        .args(["simulate", "--poses", "1", "--initial-still", "300", "--pose-seconds", "0", "--out"])
        .arg(&still)
        .output()
        .unwrap();
    assert!(out.status.success());
    let moving = dir.path().join("moving.csv");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_plumb"))
        .args(["simulate", "--initial-still", "60", "--out"])
        .arg(&moving)
        .output()
        .unwrap();
    assert!(out.status.success());
    let nothing = dir.path().join("nothing.csv");
    std::fs::write(&nothing, "t,ax,ay,az\n0,0,0,9.8\n0.01,0,0,9.8\n").unwrap();
    let mut h = harness(noise_app(dir.path(), vec![Some(still.clone()), Some(moving), Some(nothing)]));
    h.step();
    h.get_by_label("Noise (Allan deviation)").click();
    h.step();
    h.step();
    load(&mut h);
    let r = h.state().noise_screen.as_ref().unwrap().report.clone().unwrap();
    // The same numbers as the command line on the same file.
    let cli = std::process::Command::new(env!("CARGO_BIN_EXE_plumb"))
        .arg("noise")
        .arg(&still)
        .arg("--json")
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&cli.stdout).unwrap();
    for (i, ax) in ["x", "y", "z"].iter().enumerate() {
        assert_eq!(r.accelerometer().unwrap().axes[i].n, v["accelerometer"]["axes"][ax]["N"].as_f64());
        assert_eq!(r.gyroscope().unwrap().axes[i].n, v["gyroscope"]["axes"][ax]["N"].as_f64());
    }
    assert!(h.state().noise_screen.as_ref().unwrap().source.ends_with("still.csv"));
    load(&mut h);
    let status = h.state().noise_screen.as_ref().unwrap().status.clone().unwrap_or_default();
    assert!(status.contains("moving.csv") && status.contains("not still"), "{status}");
    load(&mut h);
    let status = h.state().noise_screen.as_ref().unwrap().status.clone().unwrap();
    assert!(status.contains("nothing.csv") && status.contains("too short"), "{status}");
    assert!(h.state().notices.iter().any(|n| n.text.contains("too short")));
}
