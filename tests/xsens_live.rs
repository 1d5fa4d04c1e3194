//! An Xsens MTi as a live source, against the virtual MTi on a socat pseudo-terminal pair:
//! the configuration exchange, the time line, damage and pauses counted, refusals and
//! silence said in words, an unplug survived, the device put back as it was found, and
//! `plumb record` writing a file `plumb calibrate` reads with both triads.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;
use common::plumb_command;

use common::{have_socat, socat_pair};
use std::path::PathBuf;
use std::process::Child;
use std::time::{Duration, Instant};

use plumb::calib::recording::Recording;
use plumb::calib::simulate::{Script, SimConfig, random_truth, simulate_session};
use plumb::source::run::{SourceHandle, SourceOptions, Status, TimedSample, open};
use plumb::source::spec::SourceSpec;
use plumb::source::virtual_mti::{Faults, VirtualMti, VirtualMtiOptions};
use plumb::source::xbus::did;
use plumb::source::xsens::{XsensOptions, XsensOutput};

struct Line {
    _dir: tempfile::TempDir,
    a: PathBuf,
    b: PathBuf,
    socat: Child,
}

impl Line {
    fn new() -> Self {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("mti"), dir.path().join("ttyMTi"));
        let socat = socat_pair(&a, &b);
        Self { _dir: dir, a, b, socat }
    }

    fn spec(&self) -> SourceSpec {
        SourceSpec::Xsens { path: self.b.display().to_string(), baud: 921_600 }
    }
}

impl Drop for Line {
    fn drop(&mut self) {
        let _ = self.socat.kill();
        let _ = self.socat.wait();
    }
}

/// A simulated 30-pose session with a gyroscope, 100 Hz.
fn session(initial_still_s: f64) -> Recording {
    let config = SimConfig::default();
    simulate_session(config, random_truth(config.seed), Script { initial_still_s, ..Default::default() }, None)
}

fn collect_until(
    src: &SourceHandle,
    timeout: Duration,
    done: impl Fn(&[TimedSample], &Status) -> bool,
) -> Vec<TimedSample> {
    let end = Instant::now() + timeout;
    let mut got = Vec::new();
    while Instant::now() < end {
        if let Ok(batch) = src.samples.recv_timeout(Duration::from_millis(20)) {
            got.extend(batch);
        }
        if done(&got, &src.status()) {
            break;
        }
    }
    got
}

/// A line with nothing on it yet, the simulated session and the virtual MTi's options for
/// it (4× real time); `None` without socat.
fn start() -> Option<(Line, Recording, VirtualMtiOptions)> {
    if !have_socat() {
        return None;
    }
    let rec = session(5.0);
    let mut o = VirtualMtiOptions::new(rec.clone());
    o.speed = 4.0;
    Some((Line::new(), rec, o))
}

fn xsens(output: XsensOutput, rate_hz: u16) -> SourceOptions {
    SourceOptions { xsens: XsensOptions { output, rate_hz, ..Default::default() }, ..Default::default() }
}

#[test]
fn an_mti_is_configured_streams_on_its_own_time_line_and_is_put_back_as_found() {
    let Some((line, rec, o)) = start() else { return };
    let initial = o.initial_config.clone();
    let mti = VirtualMti::spawn(&line.a, o).unwrap();
    // 150 Hz is asked for; this device can do 100 and says so.
    let src = open(&line.spec(), xsens(XsensOutput::Calibrated, 150)).unwrap();
    let got = collect_until(&src, Duration::from_secs(10), |s, _| s.len() >= 600);
    assert!(got.len() >= 600, "{} samples; {:?}", got.len(), src.status());
    let st = src.status();
    let x = st.xsens.clone().unwrap();
    assert_eq!(x.device_id.as_deref(), Some("037003F8"));
    assert_eq!(x.product_code.as_deref(), Some("MTi-300-2A5G4"));
    assert_eq!(x.firmware.as_deref(), Some("1.8.2 build 37 rev 70964"));
    assert_eq!(x.rate_hz, Some(100.0));
    assert!(x.output.as_deref().unwrap().contains("Acceleration 100 Hz"), "{:?}", x.output);
    assert_eq!((x.bad_frames, x.dropped_samples, x.clipped_samples), (0, 0, 0), "{x:?}");
    // Device time, 10 kHz ticks unwrapped across 2³² (the virtual clock starts just before it).
    for w in got.windows(2) {
        assert!((w[1].t_s - w[0].t_s - 0.01).abs() < 1e-9, "{} then {}", w[0].t_s, w[1].t_s);
    }
    assert!(got.last().unwrap().t_s > 3.5, "the wrap is crossed after 3 s");
    // The values are the device's, as Float32 carries them, with gyroscope and temperature.
    for (k, s) in got.iter().enumerate().take(600) {
        for a in 0..3 {
            assert!((s.acc_mps2[a] - rec.acc[k][a]).abs() < 1e-5, "sample {k}");
            assert!((s.gyro.unwrap()[a] - rec.gyro.as_ref().unwrap()[k][a]).abs() < 1e-6);
        }
        assert!(s.temp_c.unwrap() > 30.0);
    }
    // Leaving puts the device's own configuration back.
    let cell = src.status.clone();
    drop(src);
    let restored = cell.lock().unwrap().xsens.clone().unwrap().restored.unwrap();
    assert!(restored.contains("put back as found"), "{restored}");
    let v = mti.state();
    assert_eq!(v.config, initial);
    assert!(v.measuring, "back to measuring");
    assert!(v.received.contains(&0x3F), "the WakeUp at power-up is answered: {:?}", v.received);
    let sets = v.received.iter().filter(|m| **m == 0xC0).count();
    assert_eq!(sets, 3, "read, set, restore: {:?}", v.received);
}

#[test]
fn damage_and_a_pause_cost_their_frames_only_and_are_counted() {
    if !have_socat() {
        return;
    }
    let line = Line::new();
    let mut o = VirtualMtiOptions::new(session(5.0));
    o.speed = 5.0;
    o.faults = Faults { every: 40, pause_after_s: Some(6.0), pause_s: 0.3, clip_between_s: Some((2.0, 2.5)) };
    let mti = VirtualMti::spawn(&line.a, o).unwrap();
    let src = open(&line.spec(), xsens(XsensOutput::Calibrated, 100)).unwrap();
    let mut got = collect_until(&src, Duration::from_secs(10), |s, _| s.last().is_some_and(|l| l.t_s > 10.0));
    // The device stops; what is still on its way is taken too.
    let v = mti.state();
    drop(mti);
    std::thread::sleep(Duration::from_millis(300));
    got.extend(collect_until(&src, Duration::from_millis(300), |_, _| false));
    let x = src.status().xsens.unwrap();
    assert!(v.paused_samples > 50, "{v:?}");
    // Of every 40 frames one is damaged, in turn: garbage before it (still decoded), a
    // flipped bit and a cut (both lost). Every sample not received is counted as dropped.
    let first_t = got[0].t_s;
    let span = ((got.last().unwrap().t_s - first_t) * 100.0).round() as u64 + 1;
    assert_eq!(got.len() as u64 + x.dropped_samples, span, "{x:?}");
    let lost_to_damage = x.dropped_samples - v.paused_samples;
    let expected = span / 40 * 2 / 3;
    assert!(lost_to_damage.abs_diff(expected) <= 2, "{lost_to_damage} lost to damage, about {expected} expected");
    assert!(x.bad_frames >= lost_to_damage / 2, "{x:?}");
    assert!(x.skipped_bytes > 0);
    // The time line has the pause's gap, and no sample repeats or goes back.
    assert!(got.windows(2).all(|w| w[1].t_s > w[0].t_s));
    assert!(got.windows(2).any(|w| w[1].t_s - w[0].t_s > 0.5), "the pause shows as a gap");
    // The clipped half-second is flagged, sample by sample.
    let clipped: Vec<f64> = got.iter().filter(|s| s.clipped).map(|s| s.t_s - first_t).collect();
    assert!(clipped.len() >= 40 && x.clipped_samples == clipped.len() as u64, "{x:?}");
    assert!(clipped.iter().all(|t| (1.99..=2.51).contains(t)), "{clipped:?}");
}

#[test]
fn a_device_that_refuses_or_stays_silent_is_said_in_words() {
    if !have_socat() {
        return;
    }
    let line = Line::new();
    let mut o = VirtualMtiOptions::new(session(5.0));
    o.refuse_output_config = Some(0x21);
    let mti = VirtualMti::spawn(&line.a, o).unwrap();
    let src = open(&line.spec(), xsens(XsensOutput::Calibrated, 100)).unwrap();
    collect_until(&src, Duration::from_secs(5), |_, s| s.last_error.is_some());
    let e = src.status().last_error.unwrap();
    assert!(e.contains("refused SetOutputConfiguration") && e.contains("parameter"), "{e}");
    drop(src);
    drop(mti);

    let mut o = VirtualMtiOptions::new(session(5.0));
    o.mute = true;
    o.start_measuring = false;
    let _mti = VirtualMti::spawn(&line.a, o).unwrap();
    let opts =
        SourceOptions { xsens: XsensOptions { reply_timeout_ms: 200, ..Default::default() }, ..Default::default() };
    let src = open(&line.spec(), opts).unwrap();
    collect_until(&src, Duration::from_secs(5), |_, s| s.last_error.is_some());
    let st = src.status();
    let e = st.last_error.unwrap();
    assert!(e.contains("did not answer GoToConfig") && e.contains("baud rate"), "{e}");
    assert!(!st.connected);
}

#[test]
fn an_mti_unplugged_mid_stream_is_configured_again_when_it_returns() {
    if !have_socat() {
        return;
    }
    let mut line = Line::new();
    let mut o = VirtualMtiOptions::new(session(5.0));
    o.speed = 4.0;
    let mti = VirtualMti::spawn(&line.a, o.clone()).unwrap();
    let src = open(&line.spec(), xsens(XsensOutput::Calibrated, 100)).unwrap();
    let before = collect_until(&src, Duration::from_secs(8), |s, _| s.len() >= 200);
    assert!(before.len() >= 200);
    // Unplugged.
    let _ = line.socat.kill();
    let _ = line.socat.wait();
    drop(mti);
    let end = Instant::now() + Duration::from_secs(5);
    while src.status().connected && Instant::now() < end {
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(!src.status().connected);
    // Plugged in again (a device that powers up with its shipped configuration).
    line.socat = socat_pair(&line.a, &line.b);
    let _mti = VirtualMti::spawn(&line.a, o).unwrap();
    let after = collect_until(&src, Duration::from_secs(10), |s, st| st.reconnects >= 1 && s.len() >= 200);
    let st = src.status();
    assert!(st.reconnects >= 1 && st.connected, "{st:?}");
    assert!(after.len() >= 200);
    // The time line carries on after what was captured before.
    assert!(after[0].t_s > before.last().unwrap().t_s);
    assert_eq!(st.xsens.unwrap().rate_hz, Some(100.0));
}

#[test]
fn raw_output_gives_counts_and_keep_changes_nothing() {
    let Some((line, rec, o)) = start() else { return };
    let mti = VirtualMti::spawn(&line.a, o.clone()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("raw.csv");
    let mut opts = xsens(XsensOutput::Raw, 100);
    opts.record_to = Some(file.clone());
    let src = open(&line.spec(), opts).unwrap();
    let got = collect_until(&src, Duration::from_secs(8), |s, _| s.len() >= 300);
    let x = src.status().xsens.unwrap();
    assert_eq!(x.output.as_deref(), Some("RawAccGyrMagTemp 100 Hz"));
    // Counts converted with the nominal 4096 counts per g; the rate of turn stays in counts.
    let k = plumb::calib::gravity::STANDARD_GRAVITY_MPS2 / 4096.0;
    for (i, s) in got.iter().enumerate().take(300) {
        assert!((s.acc_mps2[2] - rec.acc[i][2]).abs() <= k, "sample {i}: {:?} vs {:?}", s.acc_mps2, rec.acc[i]);
        assert!((s.gyro.unwrap()[0] - 32768.0).abs() < 100.0);
        assert!((s.t_s - i as f64 * 0.01).abs() < 1e-9, "timed by the rate");
    }
    drop(src);
    let text = std::fs::read_to_string(&file).unwrap();
    assert!(text.starts_with("# plumb record; source: xsens:"), "{}", &text[..200]);
    assert!(text.contains("angular rate in counts") && text.contains("t,ax,ay,az,gx,gy,gz,temp"));
    drop(mti);

    // keep: the shipped configuration sends orientation only; nothing is changed, and the
    // panel says there is nothing to calibrate from.
    let mti = VirtualMti::spawn(&line.a, o).unwrap();
    let src = open(&line.spec(), xsens(XsensOutput::Keep, 100)).unwrap();
    let got = collect_until(&src, Duration::from_secs(3), |_, s| s.xsens.as_ref().is_some_and(|x| x.without_acc > 50));
    assert!(got.is_empty());
    let x = src.status().xsens.unwrap();
    assert!(x.warnings.iter().any(|w| w.contains("no acceleration")), "{x:?}");
    drop(src);
    let v = mti.state();
    assert_eq!(v.received.iter().filter(|m| **m == 0xC0).count(), 1, "only read: {:?}", v.received);
    assert_eq!(v.config, VirtualMtiOptions::new(rec).initial_config);
    assert_eq!(v.config[2].0, did::QUATERNION);
}

/// `plumb record xsens:…` then `plumb calibrate` of its file: both triads, the summary in words.
#[test]
fn plumb_record_from_an_mti_writes_a_file_calibrate_fits_both_triads_from() {
    if !have_socat() {
        return;
    }
    let line = Line::new();
    let rec = session(20.0);
    let mut o = VirtualMtiOptions::new(rec.clone());
    o.speed = 25.0;
    let mti = VirtualMti::spawn(&line.a, o).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("mti.csv");
    let duration = rec.times.last().unwrap() / 25.0 + 2.0;
    let out = plumb_command()
        .args(["record", &format!("xsens:{}@921600", line.b.display()), "--duration", &format!("{duration:.1}")])
        .arg("--out")
        .arg(&file)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("Xsens MTi-300-2A5G4 (device id 037003F8, firmware 1.8.2 build 37 rev 70964)"), "{stdout}");
    assert!(stdout.contains("0 bad frames") && stdout.contains("put back as found"), "{stdout}");
    assert!(stdout.contains("temperature"), "{stdout}");
    assert!(mti.state().finished);
    let out = plumb_command().args(["calibrate", "--json"]).arg(&file).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(r["accelerometer"]["params"].is_object(), "{r}");
    let gyro = &r["gyroscope"];
    assert!(gyro.is_object(), "{r}");
    assert_eq!(gyro["input_units"], "rad", "the file says rad/s: {gyro}");
    for k in ["sx", "sy", "sz"] {
        let s = gyro["params"][k].as_f64().unwrap();
        assert!((s - 1.0).abs() < 0.05, "{k} = {s}");
    }
}

#[test]
fn an_mti_that_restarts_mid_stream_is_configured_again() {
    if !have_socat() {
        return;
    }
    let line = Line::new();
    let mut o = VirtualMtiOptions::new(session(5.0));
    o.speed = 4.0;
    o.restart_after_s = Some(3.0);
    let mti = VirtualMti::spawn(&line.a, o).unwrap();
    let src = open(&line.spec(), xsens(XsensOutput::Calibrated, 100)).unwrap();
    let got = collect_until(&src, Duration::from_secs(10), |s, _| s.len() >= 700);
    assert!(got.len() >= 700, "samples carry on after the restart: {}", got.len());
    assert!(got.windows(2).all(|w| w[1].t_s > w[0].t_s), "the time line never runs back");
    let v = mti.state();
    // Read, set; after the WakeUp: read, set again.
    assert_eq!(v.received.iter().filter(|m| **m == 0xC0).count(), 4, "{:?}", v.received);
    assert!(v.config.iter().any(|(id, _)| *id == did::ACCELERATION));
}
