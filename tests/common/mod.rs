//! Shared helpers for the UI tests: the real app on virtual time in a kittest harness.

#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

pub mod compare_fixture;
pub mod noise_fixture;

use std::path::{Path, PathBuf};

use egui_kittest::Harness;
use plumb::ui::app::{FitState, PlumbApp, Settings, Step};
use plumb::ui::dialogs::ScriptedDialogs;
use plumb::ui::{Clock, theme};

/// Virtual seconds per frame.
pub const FRAME_S: f64 = 0.1;

pub fn settings(sessions: &Path) -> Settings {
    // The catalogue beside the sessions: no test touches the user's data folder.
    Settings {
        sessions_dir: Some(sessions.to_path_buf()),
        catalogue: Some(sessions.join("catalogue.sqlite")),
        ..Default::default()
    }
}

pub fn app(settings: Settings, answers: Vec<Option<PathBuf>>) -> PlumbApp {
    PlumbApp::new(settings, Clock::virtual_steps(FRAME_S), Box::new(ScriptedDialogs::new(answers)), None)
}

pub fn harness(app: PlumbApp) -> Harness<'static, PlumbApp> {
    harness_sized(app, egui::vec2(1400.0, 880.0))
}

pub fn harness_sized(app: PlumbApp, size: egui::Vec2) -> Harness<'static, PlumbApp> {
    Harness::builder().with_size(size).build_ui_state(
        {
            let mut themed = false;
            move |ui, app: &mut PlumbApp| {
                if !themed {
                    theme::apply(ui.ctx());
                    themed = true;
                }
                app.ui_contents(ui)
            }
        },
        app,
    )
}

/// Step frames until `done` or `max` frames; returns whether `done` became true.
pub fn step_until(h: &mut Harness<'static, PlumbApp>, max: usize, done: impl Fn(&PlumbApp) -> bool) -> bool {
    for _ in 0..max {
        if done(h.state()) {
            return true;
        }
        h.step();
        if matches!(h.state().fit_state, FitState::Running { .. }) || h.state().analysing.is_some() {
            std::thread::sleep(std::time::Duration::from_millis(2));
        }
    }
    done(h.state())
}

/// Step until the app has handed `path` to the worker (or written it), then wait for the
/// worker to finish writing; whether the file is there.
pub fn written(h: &mut Harness<'static, PlumbApp>, path: &Path) -> bool {
    step_until(h, 20, |a| a.writes_in_flight > 0 || path.exists());
    h.state_mut().wait_for_writes(std::time::Duration::from_secs(10)) && path.exists()
}

/// Click through source and still check to the capture step.
pub fn to_capture(h: &mut Harness<'static, PlumbApp>) {
    use egui_kittest::kittest::Queryable;
    h.step();
    h.get_by_label("Next: still check  ▶").click();
    h.step();
    assert_eq!(h.state().step, Step::StillCheck);
    assert!(step_until(h, 200, |a| a.step == Step::Capture), "still check did not finish");
    assert!(h.state().noise.is_some());
}

/// Choose "Recording file" on the Source step and open the file the dialog answers with;
/// whether the analysis finished with a fit.
pub fn open_recording(h: &mut Harness<'static, PlumbApp>) -> bool {
    use egui_kittest::kittest::Queryable;
    h.step();
    h.get_by_label("Recording file").click();
    h.step();
    h.step();
    h.get_by_label("Open recording…").click();
    step_until(h, 3000, |a| a.fit.is_some())
}

/// Step frames (real time passes between them) until `done` or `timeout`; `each` runs after
/// every frame (a technician's key presses, say).
pub fn run_until(
    h: &mut Harness<'static, PlumbApp>,
    timeout: std::time::Duration,
    mut each: impl FnMut(&mut Harness<'static, PlumbApp>),
    done: impl Fn(&PlumbApp) -> bool,
) -> bool {
    let end = std::time::Instant::now() + timeout;
    while std::time::Instant::now() < end {
        if done(h.state()) {
            return true;
        }
        h.step();
        each(h);
        std::thread::sleep(std::time::Duration::from_millis(4));
    }
    done(h.state())
}

/// Click Connect on the Source step and wait until the device's samples arrive.
pub fn connect(h: &mut Harness<'static, PlumbApp>) {
    use egui_kittest::kittest::Queryable;
    h.step();
    h.get_by_label("Connect").click();
    h.step();
    assert!(h.state().device.is_some(), "{:?}", h.state().notices);
    assert!(
        run_until(h, std::time::Duration::from_secs(5), |_| {}, |a| a.buffer.len() > 50),
        "{:?}",
        h.state().device.as_ref().map(|d| d.status.clone())
    );
}

/// "Next: still check", then no input at all until the fit is done (free capture): the
/// Results step must be where it ends.
pub fn hands_off_to_results(h: &mut Harness<'static, PlumbApp>) {
    use egui_kittest::kittest::Queryable;
    h.get_by_label("Next: still check  ▶").click();
    h.step();
    assert!(
        run_until(h, std::time::Duration::from_secs(60), |_| {}, |a| a.fit_state == FitState::Done),
        "{} poses; {:?}",
        h.state().poses.len(),
        h.state().notices
    );
    h.step();
    assert_eq!(h.state().step, Step::Results);
}

/// Whether socat is installed (CI must have it; elsewhere its tests are skipped, saying so).
pub fn have_socat() -> bool {
    let ok = std::process::Command::new("socat").arg("-V").output().is_ok();
    if !ok {
        assert!(std::env::var_os("CI").is_none(), "CI must have socat for this test");
        eprintln!("socat not installed: skipped");
    }
    ok
}

/// A socat pty pair linked at `a` (the device's end) and `b` (the port Plumb opens).
pub fn socat_pair(a: &Path, b: &Path) -> std::process::Child {
    let _ = std::fs::remove_file(a);
    let _ = std::fs::remove_file(b);
    let child = std::process::Command::new("socat")
        .args([format!("pty,raw,echo=0,link={}", a.display()), format!("pty,raw,echo=0,link={}", b.display())])
        .spawn()
        .unwrap();
    let end = std::time::Instant::now() + std::time::Duration::from_secs(5);
    while !(a.exists() && b.exists()) && std::time::Instant::now() < end {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child
}

/// A technician capturing by hand: Space once in each new orientation, when it has been
/// held long enough (for `run_until`'s `each`).
pub fn space_in_each_new_orientation(h: &mut Harness<'static, PlumbApp>) {
    let a = h.state();
    let turned = match (a.poses.last(), a.live_up()) {
        (Some(p), Some(u)) => plumb::calib::plan::angle_deg(p.direction(), u) > 1.0,
        _ => true,
    };
    if a.buffer.still_for_s() >= a.settings.capture.capture_s + 0.2 && turned {
        h.key_press(egui::Key::Space);
    }
}

/// `plumb refit --json SESSION`: the result file a headless refit of a saved session gives.
pub fn refit(session: &Path) -> plumb::io::result_file::ResultFile {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_plumb"))
        .env("PLUMB_HOME", concat!(env!("CARGO_TARGET_TMPDIR"), "/plumb-home"))
        .args(["refit", "--json"])
        .arg(session)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

/// The built `plumb` with a data folder (catalogue) of the tests' own: no test touches the
/// user's.
pub fn plumb_command() -> std::process::Command {
    let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_plumb"));
    c.env("PLUMB_HOME", concat!(env!("CARGO_TARGET_TMPDIR"), "/plumb-home"));
    c
}

/// `plumb ARGS…` as [`plumb_command`] runs it: (exit code, standard output, standard error).
pub fn run_plumb(args: &[&str]) -> (i32, String, String) {
    let o = plumb_command().args(args).output().unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// A simulated six-axis session written without a header, the gyroscope's columns (1–3)
/// before the accelerometer's (4–6): what physics refuses as read by position.
pub fn write_swapped_triads(file: &Path, seed: u64) {
    use plumb::calib::simulate::{SimConfig, random_gyro_truth, random_truth, simulate_imu_session};
    let rec = simulate_imu_session(
        SimConfig { seed, ..Default::default() },
        random_truth(seed),
        random_gyro_truth(seed),
        Default::default(),
        None,
    );
    let g = rec.gyro.as_ref().unwrap();
    let text: String = (0..rec.len())
        .map(|i| {
            let (a, w) = (rec.acc[i], g[i]);
            format!("{:.5} {:.6} {:.6} {:.6} {:.5} {:.5} {:.5}\n", rec.times.at(i), w[0], w[1], w[2], a[0], a[1], a[2])
        })
        .collect();
    std::fs::write(file, text).unwrap();
}

/// One simulated IMU calibrated once per date by `plumb calibrate --out` into `dir` (the
/// catalogue in `home`), its z bias `bz[i]` m/s² at each: a device's history.
pub fn calibrate_series(dir: &Path, home: &Path, device: &str, serial: &str, dates: &[&str], bz: &[f64]) {
    let run = |args: &[&str]| {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_plumb"))
            .env("PLUMB_HOME", home)
            .args(args)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    };
    for (i, (date, bz)) in dates.iter().zip(bz).enumerate() {
        let rec = dir.join(format!("s{i}.csv")).display().to_string();
        let res = dir.join(format!("r{i}.json")).display().to_string();
        let p = format!("1.01,0.99,1.005,0.002,-0.001,0.003,0.1,-0.05,{bz}");
        run(&["simulate", "--seed", &(i + 1).to_string(), "--params", &p, "--out", &rec]);
        run(&[
            "calibrate",
            &rec,
            "--no-gyro",
            "--device",
            device,
            "--serial",
            serial,
            "--operator",
            "J. E.",
            "--procedure",
            "hand",
            "--date",
            date,
            "--latitude",
            "-26.3",
            "--out",
            &res,
        ]);
    }
}

/// PX4's magnetometer test recording (`../shared/data/px4_mag/mag.csv`, Gauss) as points.
pub fn px4_mag_points() -> Vec<[f64; 3]> {
    let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/px4_mag/mag.csv");
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|f| f.parse().unwrap()).collect();
            [v[0], v[1], v[2]]
        })
        .collect()
}
