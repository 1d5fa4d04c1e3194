//! Image snapshots of the real screens into `screenshots/` (feature `snapshot`; needs a
//! wgpu adapter — Mesa's lavapipe or llvmpipe is enough). `UPDATE_SNAPSHOTS=1` rewrites them.

#![cfg(feature = "snapshot")]
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::*;
use egui_kittest::SnapshotOptions;
use plumb::ui::app::{FitState, Step, UnitsChoice};

fn options() -> SnapshotOptions {
    // A little slack for rasteriser differences between software renderers.
    SnapshotOptions::new().output_path("screenshots").max_failed_pixels(6000)
}

/// The screen as it stands, frozen (see [`freeze`]), two frames drawn, compared with
/// `snapshots/NAME.png`.
fn shoot(h: &mut egui_kittest::Harness<'static, plumb::ui::PlumbApp>, name: &str) {
    freeze(h);
    h.step();
    h.step();
    h.snapshot_options(name, &options());
}

/// Make the text that depends on the wall clock stable.
fn freeze(h: &mut egui_kittest::Harness<'static, plumb::ui::PlumbApp>) {
    // Let the worker confirm the saves first, or a late confirmation would stamp the header;
    // waiting draws no frame, so the virtual hand is where the test left it however slow the disk.
    assert!(h.state_mut().wait_for_writes(std::time::Duration::from_secs(20)));
    h.set_render_cursor(false);
    let app = h.state_mut();
    app.session.id = "20261213-101500".into();
    app.last_autosave = Some("2026-12-13T10:21:07Z".into());
    app.notices.clear();
    app.resume_offer = None;
    // Nor a late answer from the worker's look for an unfinished session.
    app.resume_looking = None;
}

fn fixed_settings() -> plumb::ui::Settings {
    let mut s = settings(std::path::Path::new("target/snapshot-sessions"));
    s.metadata.device = "MTi-G-700".into();
    s.metadata.serial = "#0370A1".into();
    s.metadata.operator = "J. E.".into();
    s.metadata.procedure = "hand".into();
    s.gravity_mode = plumb::ui::app::GravityMode::Latitude;
    s.latitude_deg = -26.30;
    s.height_m = 4.0;
    s
}

#[test]
fn capture_screen_half_way() {
    let _ = std::fs::remove_dir_all("target/snapshot-sessions");
    let mut h = harness(app(fixed_settings(), vec![]));
    to_capture(&mut h);
    assert!(step_until(&mut h, 2000, |a| a.poses.len() == 15));
    // Part-way into the move to the next target, so that the arrow and the guidance show.
    assert!(step_until(&mut h, 200, |a| a.sim.as_ref().is_some_and(|s| !s.is_holding())));
    h.step();
    h.step();
    freeze(&mut h);
    h.step();
    h.snapshot_options("capture", &options());
}

#[test]
fn results_screen() {
    let _ = std::fs::remove_dir_all("target/snapshot-sessions-r");
    let mut s = fixed_settings();
    s.sessions_dir = Some("target/snapshot-sessions-r".into());
    let mut h = harness(app(s, vec![]));
    to_capture(&mut h);
    assert!(step_until(&mut h, 4000, |a| a.step == Step::Results && a.fit_state == FitState::Done));
    shoot(&mut h, "results");
}

#[test]
fn recording_view() {
    let xsens = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/imu_tk_xsens/xsens_acc.mat");
    // A folder of its own: the capture test leaves an unfinished session in the shared one.
    let _ = std::fs::remove_dir_all("target/snapshot-sessions-v");
    let mut s = fixed_settings();
    s.sessions_dir = Some("target/snapshot-sessions-v".into());
    s.units = UnitsChoice::Raw;
    s.gravity_mode = plumb::ui::app::GravityMode::Value;
    s.gravity_mps2 = 9.81744;
    let mut h = harness(app(s, vec![Some(xsens)]));
    assert!(open_recording(&mut h));
    h.state_mut().step = Step::Source;
    shoot(&mut h, "recording");
}

/// A public recording nobody made for Plumb (EuRoC's `mav0/imu0/data.csv`): read right and
/// shown with its columns' roles, though a flight has no static poses to calibrate from.
#[test]
fn recording_read_from_a_public_dataset() {
    use egui_kittest::kittest::Queryable;
    let euroc =
        std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/formats/euroc_mav0_imu0/data.csv");
    let _ = std::fs::remove_dir_all("target/snapshot-sessions-e");
    let mut s = fixed_settings();
    s.sessions_dir = Some("target/snapshot-sessions-e".into());
    let mut h = harness(app(s, vec![Some(euroc)]));
    h.step();
    h.get_by_label("Recording file").click();
    h.step();
    h.step();
    h.get_by_label("Open recording…").click();
    assert!(step_until(&mut h, 3000, |a| a.analysing.is_none() && a.reading.is_some()));
    h.step();
    h.get_by_label("Columns and their roles (7)").click();
    h.get_by_label_contains("No calibration: no threshold gave a usable calibration");
    shoot(&mut h, "recording_euroc");
}

/// A file physics refuses as read (no header, the gyroscope's columns before the
/// accelerometer's): why, and the roles open to change.
#[test]
fn recording_refused_by_physics() {
    use egui_kittest::kittest::Queryable;

    let _ = std::fs::remove_dir_all("target/snapshot-sessions-r");
    std::fs::create_dir_all("target/snapshot-sessions-r").unwrap();
    let file = std::path::PathBuf::from("target/snapshot-sessions-r/board.txt");
    write_swapped_triads(&file, 5);
    let mut s = fixed_settings();
    s.sessions_dir = Some("target/snapshot-sessions-r".into());
    let mut h = harness(app(s, vec![Some(file)]));
    h.step();
    h.get_by_label("Recording file").click();
    h.step();
    h.step();
    h.get_by_label("Open recording…").click();
    assert!(step_until(&mut h, 3000, |a| a.analysing.is_none() && a.reading_edit.is_some()));
    shoot(&mut h, "recording_refused");
}

/// The History screen: four calibrations of one device, years ago (so that it is overdue,
/// and stays so), its z bias moved at the last one.
#[test]
fn history_screen() {
    use egui_kittest::kittest::Queryable;
    let dir = std::path::Path::new("target/snapshot-history");
    let _ = std::fs::remove_dir_all(dir);
    std::fs::create_dir_all(dir).unwrap();
    let home = std::fs::canonicalize(dir).unwrap().join("home");
    let dates = ["2019-03-04", "2019-09-02", "2020-03-02", "2020-09-07"];
    calibrate_series(dir, &home, "MTi-G-700", "0370A1", &dates, &[0.2, 0.2003, 0.2006, 0.2196]);
    let mut s = fixed_settings();
    s.sessions_dir = Some(dir.join("sessions"));
    s.catalogue = Some(home.join("catalogue.sqlite"));
    let mut h = harness(app(s, vec![]));
    h.step();
    h.get_by_label("Device history").click();
    assert!(step_until(&mut h, 600, |a| a.history.as_ref().is_some_and(|x| x.loading.is_none() && x.data.is_some())));
    h.state_mut().history.as_mut().unwrap().param = "bz".into();
    shoot(&mut h, "history");
}

#[test]
fn results_with_both_triads() {
    use plumb::calib::simulate::{SimConfig, random_gyro_truth, random_truth, simulate_imu_session};
    let dir = std::path::Path::new("target/snapshot-imu");
    let _ = std::fs::remove_dir_all(dir);
    std::fs::create_dir_all(dir).unwrap();
    let file = dir.join("mti-session.csv");
    let rec = simulate_imu_session(
        SimConfig { seed: 3, ..Default::default() },
        random_truth(3),
        random_gyro_truth(3),
        Default::default(),
        None,
    );
    plumb::io::text::write_recording(&file, &rec, "plumb simulate", "m/s^2").unwrap();
    let mut s = fixed_settings();
    s.sessions_dir = Some(dir.join("sessions"));
    // Judged against a specification of the model: a verdict beside each U.
    let spec = dir.join("MTi-G-700.toml");
    std::fs::write(
        &spec,
        "model = \"MTi-G-700\"\n[accelerometer]\nbias_mg = 20\nscale_ppm = 25000\nmisalignment_mrad = 10\n[gyroscope]\nbias_dps = 0.5\nscale_ppm = 10000\nmisalignment_mrad = 10\n",
    )
    .unwrap();
    let mut h = harness_sized(app(s, vec![Some(file), Some(spec)]), egui::vec2(1280.0, 1500.0));
    assert!(open_recording(&mut h));
    assert!(h.state().result.as_ref().is_some_and(|r| r.gyroscope.is_some()));
    {
        use egui_kittest::kittest::Queryable;
        h.get_by_label("Specification…").click();
    }
    assert!(step_until(&mut h, 600, |a| a.result.as_ref().is_some_and(|r| r.conformity.is_some())));
    shoot(&mut h, "results_imu");
}

#[test]
fn compare_screen() {
    // Six saved sessions made by the CLI path: three "hand", three "robot" with bx 2 mg higher.
    let dir = std::path::Path::new("target/snapshot-sessions-c");
    let _ = std::fs::remove_dir_all(dir);
    for k in 0..3u64 {
        common::compare_fixture::saved_session(dir, &format!("2026120{}-100000", k + 1), "hand", 0.10, k);
        common::compare_fixture::saved_session(dir, &format!("2026121{}-100000", k + 1), "robot", 0.12, 100 + k);
    }
    let mut s = fixed_settings();
    s.sessions_dir = Some(dir.to_path_buf());
    let mut h = harness_sized(app(s, vec![]), egui::vec2(1400.0, 1480.0));
    h.step();
    h.state_mut().handle(plumb::ui::app::Action::OpenCompare);
    assert!(step_until(&mut h, 200, |a| a.compare.as_ref().is_some_and(|c| c.loading.is_none() && c.rows.len() == 6)));
    h.state_mut().handle(plumb::ui::app::Action::CompareGroupByProcedure);
    shoot(&mut h, "compare");
}

#[test]
fn noise_screen() {
    // Six hours of a still IMU at 10 Hz with white noise, bias instability and rate random walk
    // on both triads, loaded from a file: all three coefficients show.
    let dir = std::path::Path::new("target/snapshot-noise");
    let _ = std::fs::remove_dir_all(dir);
    std::fs::create_dir_all(dir).unwrap();
    let rec = common::noise_fixture::still_recording(common::noise_fixture::slow_errors(5), 6.0);
    let file = dir.join("still-6h.csv");
    plumb::io::text::write_recording(&file, &rec, "plumb simulate", "m/s^2").unwrap();
    let mut s = fixed_settings();
    s.sessions_dir = Some(dir.join("sessions"));
    let mut h = harness_sized(app(s, vec![Some(file)]), egui::vec2(1400.0, 900.0));
    h.step();
    h.state_mut().handle(plumb::ui::app::Action::OpenNoise);
    h.state_mut().handle(plumb::ui::app::Action::NoiseLoad);
    h.step();
    h.step();
    let done = |a: &plumb::ui::PlumbApp| a.noise_screen.as_ref().is_some_and(|s| s.job.is_none() && s.report.is_some());
    assert!(run_until(&mut h, std::time::Duration::from_secs(60), |_| {}, done));
    h.state_mut().noise_screen.as_mut().unwrap().source = "still-6h.csv".into();
    shoot(&mut h, "noise");
}

#[test]
fn noise_screen_live_run() {
    // The simulator lying still, 6 of 20 minutes recorded, the curve drawn as it grows.
    let dir = std::path::Path::new("target/snapshot-noise-live");
    let _ = std::fs::remove_dir_all(dir);
    let mut s = fixed_settings();
    s.sessions_dir = Some(dir.join("sessions"));
    let app = plumb::ui::PlumbApp::new(
        s,
        plumb::ui::Clock::virtual_steps(1.0),
        Box::new(plumb::ui::dialogs::ScriptedDialogs::new(vec![])),
        None,
    );
    let mut h = harness_sized(app, egui::vec2(1400.0, 900.0));
    h.step();
    h.state_mut().handle(plumb::ui::app::Action::OpenNoise);
    h.state_mut().noise_screen.as_mut().unwrap().minutes = 20.0;
    h.state_mut().handle(plumb::ui::app::Action::NoiseStart);
    // Each analysis is waited for before the next frame, so the picture does not depend on
    // how fast this machine is.
    let settle = |h: &mut egui_kittest::Harness<'static, plumb::ui::PlumbApp>| {
        let wait = std::time::Instant::now();
        while h.state().noise_screen.as_ref().unwrap().job.is_some() && wait.elapsed().as_secs() < 30 {
            std::thread::sleep(std::time::Duration::from_millis(5));
            h.state_mut().tick_worker_only();
        }
    };
    for _ in 0..362 {
        h.step();
        settle(&mut h);
    }
    // Names that do not carry the day the test ran.
    let fixed = "sessions/noise/noise-20261213102107.csv";
    let screen = h.state_mut().noise_screen.as_mut().unwrap();
    screen.run.as_mut().unwrap().path = fixed.into();
    screen.source = fixed.into();
    if let Some(r) = screen.report.as_mut() {
        r.notices.retain(|n| !n.contains("a live run of"));
    }
    shoot(&mut h, "noise_live");
}

#[test]
fn results_certificate_panel() {
    // The Results screen at 1280×720 with the certificate panel open, just after an issue.
    let dir = std::path::Path::new("target/snapshot-certificate");
    let _ = std::fs::remove_dir_all(dir);
    std::fs::create_dir_all(dir).unwrap();
    let rec = dir.join("sim.csv");
    assert!(plumb_command().args(["simulate", "--seed", "7", "--out"]).arg(&rec).status().unwrap().success());
    let lab = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/lab.example.toml");
    let mut s = fixed_settings();
    s.sessions_dir = Some(dir.join("sessions"));
    s.catalogue = Some(dir.join("sessions/catalogue.sqlite"));
    s.lab = Some(lab);
    s.customer = "ACME Robotics Ltd.; 1 Main Street, Springfield".into();
    let mut h =
        harness_sized(app(s, vec![Some(rec), Some(dir.join("certificate-0370A1.pdf"))]), egui::vec2(1280.0, 720.0));
    assert!(open_recording(&mut h));
    h.state_mut().handle(plumb::ui::app::Action::OpenCertificate);
    h.step();
    {
        use egui_kittest::kittest::Queryable;
        h.get_by_label("Issue certificate…").click();
    }
    assert!(step_until(&mut h, 600, |a| a.certificate.as_ref().is_some_and(|f| f.said.is_some())));
    assert!(matches!(&h.state().certificate.as_ref().unwrap().said, Some(Ok(t)) if t.contains("PML-00001")));
    shoot(&mut h, "results_certificate");
}

#[test]
fn capture_free_mode() {
    // Free capture with the simulator at 1280×720: no targets to follow, the poses so far on
    // the sphere and the hint at the emptiest region; the virtual hand goes there by itself.
    let dir = std::path::Path::new("target/snapshot-sessions-free");
    let _ = std::fs::remove_dir_all(dir);
    let mut s = fixed_settings();
    s.sessions_dir = Some(dir.to_path_buf());
    s.capture.mode = plumb::calib::capture::CaptureMode::Free;
    s.metadata.procedure = "robot".into();
    let mut h = harness_sized(app(s, vec![]), egui::vec2(1280.0, 720.0));
    to_capture(&mut h);
    assert!(step_until(&mut h, 3000, |a| a.poses.len() == 12), "{} poses", h.state().poses.len());
    assert!(step_until(&mut h, 200, |a| a.sim.as_ref().is_some_and(|s| !s.is_holding())));
    h.step();
    freeze(&mut h);
    h.step();
    h.snapshot_options("capture_free", &options());
}

/// The paper's lab in Joinville: the World Magnetic Model's field there on a fixed day.
fn joinville(mut s: plumb::ui::Settings) -> plumb::ui::Settings {
    s.field.mode = plumb::ui::app::FieldMode::Model;
    s.field.longitude_deg = -48.85;
    s.field.date = "2026-12-13".into();
    s
}

#[test]
fn magnetometer_screen_part_way() {
    use egui_kittest::kittest::Queryable;
    let _ = std::fs::remove_dir_all("target/snapshot-sessions-m");
    let mut s = joinville(fixed_settings());
    s.sessions_dir = Some("target/snapshot-sessions-m".into());
    let mut h = harness(app(s, vec![]));
    to_capture(&mut h);
    h.get_by_label("Magnetometer").click();
    h.step();
    // A minute of the hand's tour with the refits held back, then one refit of it all,
    // waited for: the picture does not depend on the worker's timing (nor waits for many
    // refits of an unoptimised build).
    let hold = |h: &mut egui_kittest::Harness<'static, plumb::ui::PlumbApp>| {
        h.state_mut().mag_screen.as_mut().unwrap().sent_at = Some((usize::MAX, f64::INFINITY));
    };
    hold(&mut h);
    for _ in 0..600 {
        h.step();
    }
    assert!(h.state().mag_screen.as_ref().unwrap().job.is_none());
    h.state_mut().mag_screen.as_mut().unwrap().sent_at = None;
    h.step();
    assert!(h.state_mut().wait_for_mag_fit(std::time::Duration::from_secs(120)));
    hold(&mut h);
    let gaps = h.state().mag_screen.as_ref().and_then(|s| s.result.as_ref()).map(|c| c.coverage.gaps);
    assert!(gaps.is_some_and(|g| (10.0..60.0).contains(&g)), "part way: {gaps:?}");
    shoot(&mut h, "magnetometer");
}

#[test]
fn results_with_the_magnetometer() {
    let _ = std::fs::remove_dir_all("target/snapshot-sessions-rm");
    let mut s = joinville(fixed_settings());
    s.sessions_dir = Some("target/snapshot-sessions-rm".into());
    let mut h = harness_sized(app(s, vec![]), egui::vec2(1280.0, 2500.0));
    to_capture(&mut h);
    assert!(step_until(&mut h, 4000, |a| a.step == Step::Results && a.fit_state == FitState::Done));
    assert!(h.state().result.as_ref().is_some_and(|r| r.magnetometer.is_some()));
    shoot(&mut h, "results_magnetometer");
}
