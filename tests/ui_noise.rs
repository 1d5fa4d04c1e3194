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
    // The writer finishes the file on its own thread: the UI waited for nothing.
    let on_disk = |a: &PlumbApp| a.noise_screen.as_ref().and_then(|s| s.run.as_ref()).is_some_and(|r| r.is_written());
    assert!(run_until(&mut h, Duration::from_secs(10), |_| {}, on_disk));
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
    let out = plumb_command()
        .args(["simulate", "--poses", "1", "--initial-still", "300", "--pose-seconds", "0", "--out"])
        .arg(&still)
        .output()
        .unwrap();
    assert!(out.status.success());
    let moving = dir.path().join("moving.csv");
    let out = plumb_command().args(["simulate", "--initial-still", "60", "--out"]).arg(&moving).output().unwrap();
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
    let cli = plumb_command().arg("noise").arg(&still).arg("--json").output().unwrap();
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

/// A still file timed in ms whose steps two units fit (100: 10 Hz in ms, 10 kHz in µs) is
/// refused in words; the Noise screen's time-unit list settles it, and a file whose unit the
/// steps tell is analysed with the notice that says so.
#[test]
fn the_noise_screen_reads_time_units_as_the_source_step_does() {
    let dir = tempfile::tempdir().unwrap();
    // A still simulated IMU at `rate`, its times rewritten in ms under a header that states
    // no unit (the comment line keeps the units of the triads, not the time's).
    let still_ms = |rate: &str| {
        let sim = dir.path().join(format!("sim{rate}.csv"));
        let out = plumb_command()
            .args([
                "simulate",
                "--poses",
                "1",
                "--initial-still",
                "200",
                "--pose-seconds",
                "0",
                "--rate",
                rate,
                "--out",
            ])
            .arg(&sim)
            .output()
            .unwrap();
        assert!(out.status.success());
        let text = std::fs::read_to_string(&sim).unwrap();
        assert!(text.starts_with("# plumb simulate;") && text.lines().next().unwrap().ends_with("; time in s"));
        let ms: String = text
            .lines()
            .map(|l| l.replace("; time in s", ""))
            .map(|l| match l.split_once(',') {
                Some((t, rest)) if t.parse::<f64>().is_ok() => {
                    format!("{},{rest}\n", (t.parse::<f64>().unwrap() * 1e3).round())
                }
                _ => format!("{l}\n"),
            })
            .collect();
        let file = dir.path().join(format!("still_ms_{rate}.csv"));
        std::fs::write(&file, ms).unwrap();
        file
    };
    let (ten, hundred) = (still_ms("10"), still_ms("100"));
    let mut h = harness(noise_app(dir.path(), vec![Some(hundred), Some(ten.clone()), Some(ten)]));
    h.step();
    h.get_by_label("Noise (Allan deviation)").click();
    h.step();
    h.step();
    // Steps of 10: 100 Hz in ms (in µs 100 kHz, the edge of what is plausible): read in ms, and said.
    load(&mut h);
    let s = h.state().noise_screen.as_ref().unwrap();
    let r = s.report.clone().unwrap_or_else(|| panic!("no report: {:?}", s.status));
    assert!((r.rate_hz - 100.0).abs() < 1e-6, "{} Hz", r.rate_hz);
    assert!(r.notices[0].ends_with("still_ms_100.csv: time column 0 states no unit: read in ms, which gives 100 Hz (the only unit that gives an IMU's rate); give --time-unit s|ms|us|ns otherwise"), "{:?}", r.notices);
    // Steps of 100: 10 Hz in ms or 10 kHz in µs, both usual: refused in words.
    load(&mut h);
    let s = h.state().noise_screen.as_ref().unwrap();
    let status = s.status.clone().unwrap_or_default();
    assert!(s.report.is_none() && status.contains("more than one fits") && status.contains("--time-unit"), "{status}");
    h.get_by_label("Time unit").click();
    h.step();
    h.step();
    h.get_by_label("ms").click();
    h.step();
    assert_eq!(h.state().settings.reading.time_unit, plumb::ui::app::TimeUnitChoice::Ms);
    load(&mut h);
    let s = h.state().noise_screen.as_ref().unwrap();
    let r = s.report.clone().unwrap_or_else(|| panic!("no report: {:?}", s.status));
    assert!((r.rate_hz - 10.0).abs() < 1e-6, "{} Hz", r.rate_hz);
    assert!(r.duration_s > 150.0 && !r.notices.iter().any(|n| n.contains("states no unit")), "{:?}", r.notices);
}

/// imu_tk's pair on the Noise screen (the accelerometer's file, then the gyroscope's, its
/// unit from the list): the same N, axis by axis, as `plumb noise --gyro` on the same files.
#[test]
fn the_noise_screen_opens_an_accelerometer_and_gyroscope_pair() {
    let dir = tempfile::tempdir().unwrap();
    // A still simulated IMU written as imu_tk's two files (`t x y z`, no header): the
    // accelerometer in m/s², the gyroscope in rad/s.
    let sim = dir.path().join("still.csv");
    let out = common::plumb_command()
        .args(["simulate", "--poses", "1", "--initial-still", "200", "--pose-seconds", "0", "--out"])
        .arg(&sim)
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = std::fs::read_to_string(&sim).unwrap();
    let rows: Vec<Vec<&str>> =
        text.lines().filter(|l| l.starts_with(|c: char| c.is_ascii_digit())).map(|l| l.split(',').collect()).collect();
    let write = |name: &str, cols: [usize; 4]| {
        let p = dir.path().join(name);
        let body: String =
            rows.iter().map(|r| format!("{} {} {} {}\n", r[cols[0]], r[cols[1]], r[cols[2]], r[cols[3]])).collect();
        std::fs::write(&p, body).unwrap();
        p
    };
    let (acc, gyro) = (write("acc.txt", [0, 1, 2, 3]), write("gyro.txt", [0, 4, 5, 6]));
    let mut s = common::settings(dir.path());
    s.units = plumb::ui::app::UnitsChoice::Mps2;
    s.reading.gyro_units = Some(plumb::calib::recording::GyroUnits::Rad);
    let mut h = harness(noise_app_with(s, vec![Some(acc.clone()), Some(gyro.clone())]));
    h.step();
    h.get_by_label("Noise (Allan deviation)").click();
    h.step();
    h.step();
    h.get_by_label("Load a pair…").click();
    h.step();
    h.step();
    let done = |a: &PlumbApp| {
        a.noise_screen.as_ref().is_some_and(|s| s.job.is_none() && (s.report.is_some() || s.status.is_some()))
    };
    assert!(run_until(&mut h, Duration::from_secs(30), |_| {}, done));
    let s = h.state().noise_screen.as_ref().unwrap();
    let r = s.report.clone().unwrap_or_else(|| panic!("no report: {:?}", s.status));
    assert!(r.gyroscope().is_some() && s.source.contains(" + "), "{}", s.source);
    let cli = common::plumb_command()
        .arg("noise")
        .arg(&acc)
        .arg("--gyro")
        .arg(&gyro)
        .args(["--units", "mps2", "--gyro-units", "rad", "--json"])
        .output()
        .unwrap();
    assert!(cli.status.success(), "{}", String::from_utf8_lossy(&cli.stderr));
    let v: serde_json::Value = serde_json::from_slice(&cli.stdout).unwrap();
    for (i, ax) in ["x", "y", "z"].iter().enumerate() {
        assert_eq!(r.gyroscope().unwrap().axes[i].n, v["gyroscope"]["axes"][ax]["N"].as_f64(), "gyro {ax}");
        assert_eq!(r.accelerometer().unwrap().axes[i].n, v["accelerometer"]["axes"][ax]["N"].as_f64(), "acc {ax}");
    }
}

fn noise_app_with(s: plumb::ui::app::Settings, answers: Vec<Option<PathBuf>>) -> PlumbApp {
    PlumbApp::new(s, Clock::virtual_steps(1.0), Box::new(ScriptedDialogs::new(answers)), None)
}
