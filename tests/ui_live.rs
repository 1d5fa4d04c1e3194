//! The wizard driven headless from live sources: a real recording replayed as a live
//! stream through to a fit, and a TCP device that drops the connection mid-capture.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::io::Write;
use std::net::TcpListener;
use std::time::{Duration, Instant};

use common::*;
use egui_kittest::kittest::Queryable;
use plumb::calib::gravity::STANDARD_GRAVITY_MPS2;
use plumb::source::line::UnitsKind;
use plumb::ui::app::{Action, FitState, GravityMode, SourceKind, Step};
use plumb::ui::device::DeviceKind;

const COUNTS_PER_G: f64 = 4070.0;

/// The imu_tk Xsens recording (raw counts) replayed at 40× as a device, with its local
/// gravity and a 5 s still check; every still interval kept (it returns to some
/// orientations within 2°, and each one counts, as the command line's detector has it).
fn xsens_replay(dir: &std::path::Path) -> (std::path::PathBuf, plumb::ui::Settings) {
    let xsens = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/imu_tk_xsens/xsens_acc.mat");
    let mut s = settings(dir);
    s.source = SourceKind::Device;
    s.gravity_mode = GravityMode::Value;
    s.gravity_mps2 = 9.81744;
    s.still_check_s = 5.0;
    s.capture.min_separation_deg = 0.0;
    s.device.kind = DeviceKind::Replay;
    s.device.replay_path = xsens.display().to_string();
    s.device.replay_speed = 40.0;
    s.device.units = UnitsKind::Counts;
    s.device.counts_per_g = COUNTS_PER_G;
    s.device.counts_zero = 32768.0;
    (xsens, s)
}

#[test]
fn a_replayed_recording_is_calibrated_through_the_wizard_like_the_cli_does() {
    let dir = tempfile::tempdir().unwrap();
    let (xsens, mut s) = xsens_replay(dir.path());
    s.capture.auto_capture = false;
    let mut h = harness(app(s, vec![]));
    connect(&mut h);
    h.get_by_label("Next: still check  ▶").click();
    h.step();
    assert_eq!(h.state().step, Step::StillCheck);
    // The recording starts with 50 s on the table.
    assert!(run_until(&mut h, Duration::from_secs(10), |_| {}, |a| a.step == Step::Capture), "{:?}", h.state().notices);
    // A technician presses Space once in each new orientation, when it has been held long enough.
    run_until(&mut h, Duration::from_secs(40), space_in_each_new_orientation, |a| {
        a.device.as_ref().is_some_and(|d| d.status.finished) && a.device_down().is_some()
    });
    h.step();
    let poses = h.state().poses.len();
    assert!((30..=40).contains(&poses), "{poses} poses captured; {:?}", h.state().notices);
    assert!(h.state().notices.iter().any(|n| n.text.contains("the stream ended")), "{:?}", h.state().notices);
    h.key_press(egui::Key::F);
    h.step(); // (the key is taken by this frame: the fit waited for is the one it starts)
    assert!(step_until(&mut h, 3000, |a| a.fit_state == FitState::Done));
    assert_eq!(h.state().step, Step::Results);

    // The same file through the engine as the CLI reads it, in its raw counts: the 2 s
    // windows captured by hand agree with the detector's intervals to within 0.1 σ.
    let rec = plumb::io::text::read_recording(&xsens, &Default::default()).unwrap();
    let cli = plumb::calib::pipeline::calibrate_recording(&rec, 9.81744, &Default::default(), &|_| {}).unwrap();
    let k = STANDARD_GRAVITY_MPS2 / COUNTS_PER_G;
    let (gui, raw) = (h.state().fit.as_ref().unwrap().params.to_array(), cli.fit.params.to_array());
    for a in 0..3 {
        let want = k * raw[a];
        assert!((gui[a] / want - 1.0).abs() < 2e-4, "scale {a}: {} vs {want}", gui[a]);
        let want = k * (raw[6 + a] - 32768.0);
        assert!((gui[6 + a] - want).abs() < 5e-4, "bias {a}: {} vs {want} m/s²", gui[6 + a]);
    }
    let result = h.state().result.clone().unwrap();
    assert!(result.fit.rms_after_mg < 0.3, "{} mg", result.fit.rms_after_mg);
    assert!(result.metadata.source.starts_with("replay:"), "{}", result.metadata.source);

    // The stream was recorded beside the session, and the session says where.
    let stream = h.state().session.stream.clone().unwrap();
    assert_eq!(stream.files.len(), 1);
    let file = stream.files[0].clone();
    assert!(file.starts_with(dir.path()));
    h.state_mut().handle(Action::Goto(Step::Source));
    h.step();
    h.get_by_label("Disconnect").click();
    h.step();
    let copy = plumb::io::text::read_recording(&file, &Default::default()).unwrap();
    assert_eq!(copy.len(), rec.len());
    // Connecting again records to a new file; the first is not touched.
    h.step();
    h.get_by_label("Connect").click();
    h.step();
    let files = h.state().session.stream.clone().unwrap().files;
    assert_eq!(files.len(), 2);
    assert!(files[1].to_string_lossy().ends_with(".stream-2.csv"), "{files:?}");
    h.step();
    h.get_by_label("Disconnect").click();
    h.step();
    assert_eq!(plumb::io::text::read_recording(&file, &Default::default()).unwrap().len(), rec.len());
    assert!(h.state_mut().wait_for_writes(Duration::from_secs(10)));
    let saved = std::fs::read_to_string(h.state().session.path_in(dir.path())).unwrap();
    assert!(saved.contains("\"stream\"") && saved.contains("replay:"), "{saved}");

    // A headless re-fit of the saved session gives the wizard's numbers to the last digit.
    let cli = refit(&h.state().session.path_in(dir.path()));
    assert_eq!(cli.accelerometer.params, result.accelerometer.params);
    assert_eq!(cli.accelerometer.sigma, result.accelerometer.sigma);
    assert_eq!(cli.fit.rms_after_mg, result.fit.rms_after_mg);
    assert_eq!(cli.poses.len(), poses);
}

/// A board on TCP: still, noisy samples at 200 Hz until told to drop the connection.
fn serve(listener: &TcpListener, lines: usize, seed: &mut u64) {
    let (mut s, _) = listener.accept().unwrap();
    let start = Instant::now();
    for i in 0..lines {
        let mut n = || {
            *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((*seed >> 33) as f64 / (1u64 << 31) as f64 - 0.5) * 0.02
        };
        let line = format!("{:.4},{:.5},{:.5},{:.5}\n", i as f64 / 200.0, 0.05 + n(), -0.03 + n(), 9.79 + n());
        if s.write_all(line.as_bytes()).is_err() {
            return;
        }
        // Paced at twenty times real time: 200 Hz of device time in 1/4000 s steps.
        let due = start + Duration::from_secs_f64(i as f64 / 4000.0);
        if let Some(w) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(w);
        }
    }
}

#[test]
fn a_device_that_drops_mid_capture_keeps_the_poses_and_carries_on_when_it_returns() {
    let dir = tempfile::tempdir().unwrap();
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap();
    let (go_tx, go_rx) = std::sync::mpsc::channel::<()>();
    let server = std::thread::spawn(move || {
        let mut seed = 7;
        // 30 s of device time (still check and a pose), then the cable is pulled.
        serve(&listener, 6000, &mut seed);
        go_rx.recv().unwrap();
        serve(&listener, 2000, &mut seed);
    });
    let mut s = settings(dir.path());
    s.source = SourceKind::Device;
    s.still_check_s = 3.0;
    s.capture.auto_capture = false;
    s.device.kind = DeviceKind::Tcp;
    s.device.tcp_addr = addr.to_string();
    let mut h = harness(app(s, vec![]));
    h.step();
    h.get_by_label("Connect").click();
    assert!(run_until(&mut h, Duration::from_secs(5), |_| {}, |a| a.buffer.len() > 50), "{:?}", h.state().notices);
    h.get_by_label("Next: still check  ▶").click();
    assert!(run_until(&mut h, Duration::from_secs(10), |_| {}, |a| a.step == Step::Capture), "{:?}", h.state().notices);
    assert!(run_until(
        &mut h,
        Duration::from_secs(10),
        |h| {
            if h.state().buffer.still_for_s() > 2.2 {
                h.key_press(egui::Key::Space);
            }
        },
        |a| a.poses.len() == 1
    ));
    // The server closes the connection after its lines: the wizard says so and keeps the pose.
    assert!(run_until(&mut h, Duration::from_secs(10), |_| {}, |a| a.device_down().is_some()));
    h.step();
    assert_eq!(h.state().poses.len(), 1);
    assert!(h.state().notices.iter().any(|n| n.text.starts_with("disconnected:")), "{:?}", h.state().notices);
    h.get_by_label("Disconnected");
    assert_eq!(h.state().step, Step::Capture);
    // The last 10 s stay on the plot, greyed, with when the data stopped.
    let stale = h.state().stale.clone().expect("the last samples are kept on screen");
    assert!(stale.buffer.len() > 10 && stale.since.ends_with(" UTC"), "{stale:?}");
    h.get_by_label_contains("no data since");
    // The board comes back: the source reconnects by itself and samples flow again.
    go_tx.send(()).unwrap();
    assert!(run_until(&mut h, Duration::from_secs(10), |_| {}, |a| a.device_down().is_none() && !a.buffer.is_empty()));
    assert!(h.state().stale.is_none(), "live samples again, not the greyed ones");
    assert!(h.state().notices.iter().any(|n| n.text.contains("the device is back")));
    assert_eq!(h.state().device.as_ref().unwrap().status.reconnects, 1);
    assert_eq!(h.state().poses.len(), 1);
    h.state_mut().handle(Action::Goto(Step::Source));
    h.step();
    h.get_by_label("Disconnect").click();
    h.step();
    assert!(h.state().device.is_none());
    server.join().unwrap();
}

#[test]
fn a_device_that_cannot_be_opened_is_a_notice_in_words() {
    let dir = tempfile::tempdir().unwrap();
    let mut s = settings(dir.path());
    s.source = SourceKind::Device;
    s.device.kind = DeviceKind::Serial;
    s.device.serial_port = "/dev/ttyPLUMB-none".into();
    let mut h = harness(app(s, vec![]));
    h.step();
    h.get_by_label("Connect").click();
    h.step();
    assert!(h.state().device.is_none());
    let n = &h.state().notices.last().unwrap().text;
    assert!(n.contains("no such serial port /dev/ttyPLUMB-none"), "{n}");
    // A remap that names an axis twice is refused before anything opens.
    h.state_mut().settings.device.remap = "x,x,z".into();
    h.step();
    h.get_by_label("Connect").click();
    h.step();
    assert!(h.state().notices.last().unwrap().text.contains("each of x, y and z must appear once"));
    // The still check is refused while no device sends anything.
    h.get_by_label("Next: still check  ▶");
    assert!(!h.state().can_go(Step::StillCheck));
}

/// A board printing millis() at 1 kHz for 1.6 s into a UDP device read with `line`.
fn millis_board(line: plumb::source::line::LineConfig) -> plumb::ui::device::Device {
    let spec: plumb::source::spec::SourceSpec = "udp:127.0.0.1:0".parse().unwrap();
    let mut dev = plumb::ui::device::Device::open(spec, line, None).unwrap();
    dev.refresh();
    let addr = dev.status.listening.unwrap();
    let tx = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let start = Instant::now();
    let mut i = 0u64;
    while start.elapsed() < Duration::from_millis(1600) {
        for _ in 0..10 {
            tx.send_to(format!("{i},0.1,0.2,9.8\n").as_bytes(), addr).unwrap();
            i += 1;
        }
        std::thread::sleep(Duration::from_millis(10));
        dev.drain(|_, _| {});
        dev.refresh();
    }
    dev
}

#[test]
fn a_time_column_in_milliseconds_is_told_from_its_steps_or_pointed_out_when_set_wrong() {
    use plumb::source::line::LineConfig;
    // Left to tell it, the parser reads the steps of 1 as ms (1 kHz, the usual IMU rate)
    // and says so; the arrival rate agrees and nothing more is said.
    let dev = millis_board(LineConfig::default());
    assert!(dev.rate_hz().is_some_and(|r| r > 300.0), "{:?}", dev.rate_hz());
    assert!(dev.status.line.notices.iter().any(|n| n.contains("read in ms")), "{:?}", dev.status.line.notices);
    assert_eq!(dev.time_warning(), None);
    // Told seconds, the times disagree with the arrival rate, and the panel says so.
    let w = millis_board(LineConfig { time_scale: Some(1.0), ..Default::default() }).time_warning().expect("a warning");
    assert!(w.contains("set the time unit"), "{w}");
    // With the unit set, the times agree with the arrival rate and nothing is said.
    let dev = millis_board(LineConfig { time_scale: Some(1e-3), ..Default::default() });
    assert!(dev.rate_hz().is_some_and(|r| r > 300.0), "{:?}", dev.rate_hz());
    assert_eq!(dev.time_warning(), None);
}

#[test]
fn connecting_a_device_after_simulated_poses_starts_its_own_session_and_keeps_the_old_one() {
    let dir = tempfile::tempdir().unwrap();
    let xsens = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/imu_tk_xsens/xsens_acc.mat");
    let mut s = settings(dir.path());
    s.device.kind = DeviceKind::Replay;
    s.device.replay_path = xsens.display().to_string();
    let mut h = harness(app(s, vec![]));
    to_capture(&mut h);
    assert!(step_until(&mut h, 600, |a| a.poses.len() == 3));
    let old = h.state().session.id.clone();
    h.state_mut().handle(Action::Goto(Step::Source));
    h.step();
    h.get_by_label("Live device").click();
    h.step();
    h.step();
    h.get_by_label("Connect").click();
    h.step();
    let a = h.state();
    assert!(a.device.is_some(), "{:?}", a.notices);
    assert_ne!(a.session.id, old);
    assert!(a.poses.is_empty() && a.noise.is_none());
    assert!(a.notices.iter().any(|n| n.text.contains(&format!("stay in session {old}"))), "{:?}", a.notices);
    assert!(h.state_mut().wait_for_writes(Duration::from_secs(10)));
    let saved = plumb::io::session::SessionFile::load(&dir.path().join(format!("{old}.plumb-session.json"))).unwrap();
    assert_eq!(saved.poses.len(), 3);
    assert_eq!(saved.status, plumb::io::session::SessionStatus::Closed);
}

/// A UDP device fed these lines as fast as loopback takes them, then drained.
fn udp_device_fed(lines: impl Iterator<Item = String>) -> plumb::ui::device::Device {
    let spec: plumb::source::spec::SourceSpec = "udp:127.0.0.1:0".parse().unwrap();
    let mut dev = plumb::ui::device::Device::open(spec, Default::default(), None).unwrap();
    dev.refresh();
    let addr = dev.status.listening.unwrap();
    let tx = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let mut sent = 0u64;
    for (i, l) in lines.enumerate() {
        tx.send_to(l.as_bytes(), addr).unwrap();
        sent += 1;
        // Small bursts: a loopback socket's buffer holds a few hundred datagrams.
        if i % 50 == 0 {
            std::thread::sleep(Duration::from_millis(2));
            dev.drain(|_, _| {});
        }
    }
    let end = Instant::now() + Duration::from_secs(5);
    while dev.samples < sent && Instant::now() < end {
        std::thread::sleep(Duration::from_millis(10));
        dev.drain(|_, _| {});
    }
    assert_eq!(dev.samples, sent);
    dev
}

#[test]
fn the_rate_follows_a_device_that_changes_it() {
    // 3 s at 100 Hz, then 7 s at 1 kHz, by the device's own clock: the rate is measured
    // over the last 5 s, so it has followed.
    let slow = (0..300).map(|i| format!("{:.3},0,0,9.8\n", i as f64 * 0.01));
    let fast = (0..7000).map(|i| format!("{:.3},0,0,9.8\n", 3.0 + i as f64 * 0.001));
    let dev = udp_device_fed(slow.chain(fast));
    let r = dev.rate_hz().unwrap();
    assert!((r / 1000.0 - 1.0).abs() < 0.05, "{r} Hz");
    assert_eq!(dev.breaks_warning(), None);
}

#[test]
fn two_senders_on_one_port_are_pointed_out() {
    // Two boards at 200 Hz whose clocks are 100 s apart, lines interleaved.
    let lines =
        (0..2000).map(|i| format!("{:.3},0,0,9.8\n", (i / 2) as f64 * 0.005 + if i % 2 == 1 { 100.0 } else { 0.0 }));
    let dev = udp_device_fed(lines);
    let w = dev.breaks_warning().expect("a warning");
    assert!(w.contains("two senders"), "{w}");
}

/// The Xsens recording (raw counts around 32768) replayed as if it were m/s²: the panel
/// says the readings cannot be m/s² and what they probably are.
#[test]
fn a_raw_stream_read_as_mps2_gets_a_hint_to_switch_to_counts() {
    let dir = tempfile::tempdir().unwrap();
    let xsens = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/imu_tk_xsens/xsens_acc.mat");
    let mut s = settings(dir.path());
    s.source = SourceKind::Device;
    s.device.kind = DeviceKind::Replay;
    s.device.replay_path = xsens.display().to_string();
    s.device.replay_speed = 10.0;
    s.device.units = UnitsKind::Mps2;
    let mut h = harness(app(s, vec![]));
    h.step();
    h.get_by_label("Connect").click();
    h.step();
    assert!(run_until(&mut h, Duration::from_secs(5), |_| {}, |a| a.buffer.len() > 100));
    let hint = h.state().units_hint().expect("a hint");
    assert!(hint.contains("raw counts"), "{hint}");
    h.step();
    assert!(h.query_by_label_contains("are they raw counts?").is_some());
    // Told the truth, the hint goes.
    h.get_by_label("Disconnect").click();
    h.step();
    h.state_mut().settings.device.units = UnitsKind::Counts;
    h.state_mut().settings.device.counts_per_g = COUNTS_PER_G;
    h.state_mut().settings.device.counts_zero = 32768.0;
    h.step();
    h.get_by_label("Connect").click();
    h.step();
    assert!(run_until(&mut h, Duration::from_secs(5), |_| {}, |a| a.buffer.len() > 100));
    assert_eq!(h.state().units_hint(), None);
}

/// A board streaming seven numbers a line (t, acceleration, gyroscope), here a simulated
/// six-axis session replayed as a live stream: the wizard calibrates both triads from it,
/// the gyroscope's units found from the turns, and records all six axes.
#[test]
fn a_six_axis_line_stream_calibrates_both_triads_in_the_wizard() {
    use plumb::calib::simulate::{Script, SimConfig, random_gyro_truth, random_truth, simulate_imu_session};
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("board.csv");
    let c = SimConfig::default();
    let truth = random_gyro_truth(c.seed);
    let script = Script { initial_still_s: 12.0, ..Default::default() };
    let rec = simulate_imu_session(c, random_truth(c.seed), truth, script, None);
    // No header: seven numbers a line, as a board prints them.
    let text: String = (0..rec.len())
        .map(|i| {
            let (a, g) = (rec.acc[i], rec.gyro.as_ref().unwrap()[i]);
            format!("{:.3} {} {} {} {} {} {}\n", rec.times.at(i), a[0], a[1], a[2], g[0], g[1], g[2])
        })
        .collect();
    std::fs::write(&file, text).unwrap();
    let mut s = settings(dir.path());
    s.source = SourceKind::Device;
    s.still_check_s = 5.0;
    s.capture.auto_capture = false;
    s.device.kind = DeviceKind::Replay;
    s.device.replay_path = file.display().to_string();
    s.device.replay_speed = 25.0;
    let mut h = harness(app(s, vec![]));
    h.step();
    h.get_by_label("Connect").click();
    h.step();
    assert!(run_until(&mut h, Duration::from_secs(5), |_| {}, |a| a.buffer.len() > 50));
    h.get_by_label("Next: still check  ▶").click();
    h.step();
    assert!(run_until(&mut h, Duration::from_secs(10), |_| {}, |a| a.step == Step::Capture));
    run_until(&mut h, Duration::from_secs(30), space_in_each_new_orientation, |a| {
        a.device.as_ref().is_some_and(|d| d.status.finished)
    });
    h.step();
    assert!(h.state().poses.len() >= 28, "{} poses", h.state().poses.len());
    // (The wizard may have fitted by itself once every target was held: the key is taken
    // by the next frame, and its fit is the one waited for.)
    h.key_press(egui::Key::F);
    h.step();
    assert!(step_until(&mut h, 3000, |a| a.fit_state == FitState::Done));
    let g = h.state().result.as_ref().unwrap().gyroscope.clone().expect("both triads");
    assert_eq!(g.input_units, plumb::calib::recording::GyroUnits::Rad, "found from the turns");
    assert!(g.notices.iter().any(|n| n.contains("rad/s")), "{:?}", g.notices);
    for (k, v, s, want) in [("sx", g.params.sx, g.sigma.sx, truth.sx), ("sz", g.params.sz, g.sigma.sz, truth.sz)] {
        assert!((v - want).abs() < 4.0 * s, "{k}: {v} ± {s}, truth {want}");
    }
    // The stream file has the six axes, its gyroscope's units left to the reader's judgement.
    let stream = h.state().session.stream.clone().unwrap().files[0].clone();
    h.state_mut().handle(Action::Goto(Step::Source));
    h.step();
    h.get_by_label("Disconnect").click();
    h.step();
    let text = std::fs::read_to_string(&stream).unwrap();
    assert!(
        text.contains("units not stated") && text.lines().nth(1) == Some("t,ax,ay,az,gx,gy,gz"),
        "{}",
        &text[..300]
    );
}

/// Free capture on a replayed recording: after "Next" nothing is clicked — every static
/// interval the detector finds in the file is captured by itself (the same count as
/// `plumb calibrate` on it), and the fit starts by itself when the stream ends.
#[test]
fn free_capture_takes_every_still_interval_of_a_replayed_recording_by_itself() {
    let dir = tempfile::tempdir().unwrap();
    let (xsens, mut s) = xsens_replay(dir.path());
    s.capture.mode = plumb::calib::capture::CaptureMode::Free;
    let mut h = harness(app(s, vec![]));
    connect(&mut h);
    hands_off_to_results(&mut h);
    assert_eq!(h.state().settings.metadata.procedure, "robot", "the procedure label defaults from the mode");
    let rec = plumb::io::text::read_recording(&xsens, &Default::default()).unwrap();
    let cli = plumb::calib::pipeline::calibrate_recording(&rec, 9.81744, &Default::default(), &|_| {}).unwrap();
    assert_eq!(h.state().poses.len(), cli.intervals.len(), "free capture against the detector");
    // Each pose lies within the detector's interval of the same number.
    for (p, iv) in h.state().poses.iter().zip(&cli.intervals) {
        assert!(
            p.t_start >= iv.t_start - 1.0 && p.t_end <= iv.t_end + 1.0,
            "{:?} vs {:?}",
            (p.t_start, p.t_end),
            (iv.t_start, iv.t_end)
        );
    }
    assert!(h.state().result.as_ref().unwrap().fit.rms_after_mg < 0.3);
    // The mode is saved with the session.
    assert!(h.state_mut().wait_for_writes(Duration::from_secs(10)));
    let saved = std::fs::read_to_string(h.state().session.path_in(dir.path())).unwrap();
    assert!(
        saved.contains("\"capture_mode\":\"free\"") || saved.contains("\"capture_mode\": \"free\""),
        "the session records its capture mode: {}",
        &saved[..saved.len().min(400)]
    );
}
