//! Live sources on loopback and pseudo-terminals only, bounded in count and time.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{have_socat, socat_pair};
use std::io::Write;
use std::net::{TcpListener, UdpSocket};
use std::process::Command;
use std::time::{Duration, Instant};

use plumb::source::line::{LineConfig, LiveUnits};
use plumb::source::run::{SourceHandle, SourceOptions, TimedSample, open};
use plumb::source::spec::SourceSpec;

/// Collect samples until `n` arrived, the source ended or `timeout` passed.
fn collect(src: &SourceHandle, n: usize, timeout: Duration) -> Vec<TimedSample> {
    let end = Instant::now() + timeout;
    let mut out = Vec::new();
    while out.len() < n && Instant::now() < end {
        match src.samples.recv_timeout(Duration::from_millis(50)) {
            Ok(b) => out.extend(b),
            Err(crossbeam_channel::RecvTimeoutError::Disconnected) => break, // a replay ended
            Err(crossbeam_channel::RecvTimeoutError::Timeout) => {}
        }
    }
    out
}

/// A UDP source on a port the system picks (no race with other tests), and its address.
fn udp_source() -> (SourceHandle, std::net::SocketAddr) {
    let src = open(&SourceSpec::Udp { bind: "127.0.0.1:0".parse().unwrap() }, LineConfig::default().into()).unwrap();
    let addr = src.status().listening.unwrap();
    (src, addr)
}

#[test]
fn udp_clean_lines_and_garbage() {
    let (src, addr) = udp_source();
    let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
    for i in 0..200 {
        let line = match i % 20 {
            0 => "garbage line\n".to_string(),
            1 => "\u{0}\u{1}\u{2}\u{ff}\n".to_string(),
            _ => format!("{},0.1,-0.2,9.8\n", i as f64 * 0.01),
        };
        tx.send_to(line.as_bytes(), addr).unwrap();
    }
    let got = collect(&src, 180, Duration::from_secs(5));
    assert_eq!(got.len(), 180);
    assert_eq!(got[0].acc_mps2, [0.1, -0.2, 9.8]);
    assert!((got[1].t_s - 0.03).abs() < 1e-9, "device time used: {}", got[1].t_s);
    std::thread::sleep(Duration::from_millis(1100));
    let st = src.status();
    assert_eq!(st.line.bad, 20, "{st:?}");
}

#[test]
fn tcp_server_that_drops_the_connection_is_reconnected() {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap();
    let server = std::thread::spawn(move || {
        for round in 0..2 {
            let (mut s, _) = listener.accept().unwrap();
            for i in 0..50 {
                writeln!(s, "{:.3} 0 0 9.81", round as f64 * 10.0 + i as f64 * 0.01).unwrap();
            }
            s.flush().unwrap();
            std::thread::sleep(Duration::from_millis(100));
            // Dropping `s` closes the connection; the source must come back.
        }
    });
    let src = open(&SourceSpec::Tcp { connect: addr }, LineConfig::default().into()).unwrap();
    let got = collect(&src, 100, Duration::from_secs(10));
    server.join().unwrap();
    assert_eq!(got.len(), 100, "samples from both connections");
    assert!(got.iter().any(|s| s.t_s >= 10.0));
    let st = src.status();
    assert!(st.reconnects >= 1, "{st:?}");
}

#[test]
fn serial_through_a_pseudo_terminal_with_garbage_and_a_writer_that_pauses() {
    let (mut master, slave) = serialport::TTYPort::pair().unwrap();
    let path = serialport::SerialPort::name(&slave).unwrap();
    drop(slave);
    let src = open(&SourceSpec::Serial { path, baud: 115_200 }, LineConfig::default().into()).unwrap();
    let mut send = |text: &str| {
        master.write_all(text.as_bytes()).unwrap();
        master.flush().unwrap();
    };
    send("ax,ay,az\n");
    for i in 0..40 {
        send(if i == 7 { "%%%% not data %%%%\n" } else { "0.5,0.25,9.7\n" });
    }
    let first = collect(&src, 39, Duration::from_secs(5));
    assert_eq!(first.len(), 39);
    std::thread::sleep(Duration::from_millis(300)); // the writer pauses; nothing breaks
    for _ in 0..10 {
        send("1,2,3\n");
    }
    let more = collect(&src, 10, Duration::from_secs(5));
    assert_eq!(more.len(), 10);
    assert_eq!(more[0].acc_mps2, [1.0, 2.0, 3.0]);
}

#[test]
fn record_binary_through_socat() {
    if !have_socat() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("ttyA"), dir.path().join("ttyB"));
    let mut socat = socat_pair(&a, &b);
    let out = dir.path().join("rec.csv");
    let rec = Command::new(env!("CARGO_BIN_EXE_plumb"))
        .env("PLUMB_HOME", concat!(env!("CARGO_TARGET_TMPDIR"), "/plumb-home"))
        .args(["record", &format!("serial:{}@115200", b.display()), "--duration", "1.5", "--out"])
        .arg(&out)
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(300));
    let mut w = std::fs::OpenOptions::new().write(true).open(&a).unwrap();
    for i in 0..100 {
        writeln!(w, "{},0.01,0.02,9.80", i as f64 * 0.01).unwrap();
        if i == 50 {
            writeln!(w, "bad,line").unwrap();
        }
    }
    w.flush().unwrap();
    let res = rec.wait_with_output().unwrap();
    let _ = socat.kill();
    let _ = socat.wait();
    assert!(res.status.success());
    let text = String::from_utf8_lossy(&res.stdout);
    assert!(text.contains("Recorded 100 samples") && text.contains("1 bad lines"), "{text}");
    let file = std::fs::read_to_string(&out).unwrap();
    assert_eq!(file.lines().filter(|l| l.ends_with(",9.8")).count(), 100, "{file}");
}

#[test]
fn a_port_that_does_not_exist_is_an_error_in_words() {
    let e = open(&SourceSpec::Serial { path: "/dev/ttyPLUMB-none".into(), baud: 9600 }, LineConfig::default().into())
        .err()
        .unwrap();
    assert!(e.to_string().contains("no such serial port /dev/ttyPLUMB-none"), "{e}");
    let out = Command::new(env!("CARGO_BIN_EXE_plumb"))
        .env("PLUMB_HOME", concat!(env!("CARGO_TARGET_TMPDIR"), "/plumb-home"))
        .args(["record", "serial:/dev/ttyPLUMB-none@9600", "--duration", "1", "--out", "/dev/null"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(4));
    let out = Command::new(env!("CARGO_BIN_EXE_plumb"))
        .env("PLUMB_HOME", concat!(env!("CARGO_TARGET_TMPDIR"), "/plumb-home"))
        .args(["record", "udp:nowhere", "--duration", "1", "--out", "/dev/null"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}

fn xsens() -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/imu_tk_xsens/xsens_acc.mat")
}

/// The Xsens recording as live counts: about 415 counts per m/s², zero at 32768.
fn xsens_counts() -> LineConfig {
    LineConfig { units: LiveUnits::Counts { per_g: 4070.0, zero: 32768.0 }, ..Default::default() }
}

#[test]
fn replay_plays_a_real_recording_at_its_pace_and_records_it() {
    let dir = tempfile::tempdir().unwrap();
    let copy = dir.path().join("rec.csv");
    let spec: SourceSpec = format!("replay:{}@400", xsens().display()).parse().unwrap();
    let started = Instant::now();
    let src = open(&spec, SourceOptions { line: xsens_counts(), record_to: Some(copy.clone()), ..Default::default() })
        .unwrap();
    let got = collect(&src, usize::MAX, Duration::from_secs(20));
    let took = started.elapsed().as_secs_f64();
    let original = plumb::io::text::read_recording(&xsens(), &Default::default()).unwrap();
    assert_eq!(got.len(), original.len());
    // 511.7 s of recording at 400× takes 1.28 s; not faster.
    assert!(took > 0.9 * original.duration_s() / 400.0, "{took} s");
    for i in [0, 1000, got.len() - 1] {
        assert_eq!(got[i].t_s, original.times.at(i));
        for a in 0..3 {
            let want = (original.acc[i][a] - 32768.0) * plumb::calib::gravity::STANDARD_GRAVITY_MPS2 / 4070.0;
            assert!((got[i].acc_mps2[a] - want).abs() < 1e-9);
        }
    }
    let st = src.status();
    assert!(st.finished && !st.connected, "{st:?}");
    drop(src);
    // The recorded copy holds the counts as sent, says so, and reads back as raw counts
    // with every sample, each count the original's.
    let header = std::fs::read_to_string(&copy).unwrap().lines().next().unwrap().to_string();
    assert!(header.contains("acceleration in raw counts, 4070 counts per g, zero at 32768"), "{header}");
    let back = plumb::io::text::read_recording(&copy, &Default::default()).unwrap();
    assert_eq!(back.len(), original.len());
    assert_eq!(back.units(), plumb::calib::recording::Units::Raw);
    assert_eq!(back.acc, original.acc);
    assert!(
        back.notices.iter().any(|n| n.contains("acceleration in counts, as the file's comment line says")),
        "{:?}",
        back.notices
    );
}

#[test]
fn the_simulator_source_streams_a_calibratable_session_in_real_time() {
    let src = open(&SourceSpec::Sim, LineConfig::default().into()).unwrap();
    let got = collect(&src, 50, Duration::from_secs(5));
    assert!(got.len() >= 50);
    let dt = got[49].t_s - got[0].t_s;
    assert!((dt - 0.49).abs() < 1e-6, "100 Hz sample times: {dt}");
    let norm = got[10].acc_mps2.iter().map(|v| v * v).sum::<f64>().sqrt();
    assert!((norm - 9.8).abs() < 0.5, "{norm}");
}

#[test]
fn record_replays_a_file_headless_and_calibrate_reads_the_result() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("rec.csv");
    let res = Command::new(env!("CARGO_BIN_EXE_plumb"))
        .env("PLUMB_HOME", concat!(env!("CARGO_TARGET_TMPDIR"), "/plumb-home"))
        .arg("record")
        .arg(format!("replay:{}@1000", xsens().display()))
        .args(["--units", "counts", "--counts-per-g", "4070", "--zero", "32768", "--duration", "30", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&res.stdout);
    assert!(res.status.success(), "{text}{}", String::from_utf8_lossy(&res.stderr));
    assert!(text.contains("Recorded 51175 samples at 100.0 Hz"), "{text}");
    let calibrate = |file: &std::path::Path| -> serde_json::Value {
        let cal = Command::new(env!("CARGO_BIN_EXE_plumb"))
            .env("PLUMB_HOME", concat!(env!("CARGO_TARGET_TMPDIR"), "/plumb-home"))
            .args(["calibrate", "--gravity", "9.81744", "--json"])
            .arg(file)
            .output()
            .unwrap();
        assert!(cal.status.success(), "{}", String::from_utf8_lossy(&cal.stderr));
        serde_json::from_slice(&cal.stdout).unwrap()
    };
    let (live, raw) = (calibrate(&out), calibrate(&xsens()));
    // The recording is the device's counts (the header says so): the same fit as the
    // original file, in counts, to the last digit.
    assert_eq!(live["accelerometer"]["input_units"], "raw");
    assert_eq!(live["poses"].as_array().unwrap().len(), raw["poses"].as_array().unwrap().len());
    assert_eq!(live["accelerometer"]["params"], raw["accelerometer"]["params"]);
    assert_eq!(live["fit"]["rms_after_mg"], raw["fit"]["rms_after_mg"]);
}

#[test]
fn bad_record_options_are_usage_errors() {
    let run = |args: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_plumb"))
            .env("PLUMB_HOME", concat!(env!("CARGO_TARGET_TMPDIR"), "/plumb-home"))
            .args(args)
            .output()
            .unwrap()
    };
    let out = run(&["record", "sim", "--duration", "1", "--out", "/dev/null", "--remap", "x,x,z"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("each of x, y and z must appear once"));
    let out =
        run(&["record", "sim", "--duration", "1", "--out", "/dev/null", "--units", "counts", "--counts-per-g", "0"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("counts per g must be a positive number"));
    // An output that cannot be written is bad input (2), not a source that failed (4).
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("file"), "").unwrap();
    let blocked = dir.path().join("file").join("rec.csv");
    let out = Command::new(env!("CARGO_BIN_EXE_plumb"))
        .env("PLUMB_HOME", concat!(env!("CARGO_TARGET_TMPDIR"), "/plumb-home"))
        .args(["record", "sim", "--duration", "1", "--out"])
        .arg(&blocked)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot write the recording"));
    // The wizard's --source is checked before any window opens.
    let out = run(&["--source", "bluetooth:imu"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown kind 'bluetooth'"));
    let out = run(&["record", "replay:/nonexistent/rec.csv", "--duration", "1", "--out", "/dev/null"]);
    assert_eq!(out.status.code(), Some(4));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot open /nonexistent/rec.csv"));
}

#[test]
fn a_udp_stream_that_goes_quiet_counts_as_lost_until_data_returns() {
    let (src, addr) = udp_source();
    let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
    tx.send_to(b"0.00,0,0,9.8\n", addr).unwrap();
    assert_eq!(collect(&src, 1, Duration::from_secs(2)).len(), 1);
    assert!(src.status().connected);
    let quiet = Instant::now() + Duration::from_secs(5);
    while src.status().connected && Instant::now() < quiet {
        std::thread::sleep(Duration::from_millis(50));
    }
    let st = src.status();
    assert!(!st.connected && st.last_error.as_deref() == Some("no data for 2 s"), "{st:?}");
    tx.send_to(b"0.01,0,0,9.8\n", addr).unwrap();
    assert_eq!(collect(&src, 1, Duration::from_secs(2)).len(), 1);
    assert!(src.status().connected);
}

#[test]
fn a_serial_board_unplugged_mid_stream_is_reopened_when_it_comes_back() {
    if !have_socat() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("board"), dir.path().join("ttyPLUMB"));
    let mut socat = socat_pair(&a, &b);
    let src = open(&SourceSpec::Serial { path: b.display().to_string(), baud: 115_200 }, LineConfig::default().into())
        .unwrap();
    let write = |n: usize, z: f64| {
        let mut w = std::fs::OpenOptions::new().write(true).open(&a).unwrap();
        for _ in 0..n {
            writeln!(w, "0.1,0.2,{z}").unwrap();
        }
        w.flush().unwrap();
    };
    write(20, 9.8);
    assert_eq!(collect(&src, 20, Duration::from_secs(5)).len(), 20);
    // Unplugged: the port disappears.
    socat.kill().unwrap();
    socat.wait().unwrap();
    let end = Instant::now() + Duration::from_secs(5);
    while src.status().connected && Instant::now() < end {
        std::thread::sleep(Duration::from_millis(20));
    }
    let st = src.status();
    assert!(!st.connected && st.last_error.is_some(), "{st:?}");
    // Plugged in again: the same path comes back and the source reopens it by itself.
    let _ = std::fs::remove_file(&a);
    let _ = std::fs::remove_file(&b);
    let mut socat = socat_pair(&a, &b);
    let end = Instant::now() + Duration::from_secs(10);
    while src.status().reconnects == 0 && Instant::now() < end {
        std::thread::sleep(Duration::from_millis(20));
    }
    assert_eq!(src.status().reconnects, 1, "{:?}", src.status());
    write(20, 9.7);
    let back = collect(&src, 20, Duration::from_secs(5));
    let _ = socat.kill();
    let _ = socat.wait();
    assert_eq!(back.len(), 20);
    assert_eq!(back[0].acc_mps2[2], 9.7);
}

#[test]
fn a_replayed_file_without_times_or_a_last_newline_is_played_whole_at_100_hz() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("plain.txt");
    let mut text: String = (0..50).map(|i| format!("0.{i:02} 0 9.8\n")).collect();
    text.push_str("0.5 0 9.8"); // no newline at the end
    std::fs::write(&file, text).unwrap();
    let spec: SourceSpec = format!("replay:{}@10", file.display()).parse().unwrap();
    let started = Instant::now();
    let src = open(&spec, LineConfig::default().into()).unwrap();
    let got = collect(&src, usize::MAX, Duration::from_secs(5));
    assert_eq!(got.len(), 51);
    assert_eq!(got[50].acc_mps2, [0.5, 0.0, 9.8]);
    assert!((got[50].t_s - 0.5).abs() < 1e-12, "100 Hz: {}", got[50].t_s);
    // 0.5 s of samples at 10×.
    assert!(started.elapsed() >= Duration::from_millis(45));
}

#[test]
fn a_raw_gyroscope_recorded_with_its_sensitivity_calibrates_in_degrees_per_second() {
    let dir = tempfile::tempdir().unwrap();
    let (sim, out) = (dir.path().join("raw.csv"), dir.path().join("rec.csv"));
    let plumb = || {
        let mut c = Command::new(env!("CARGO_BIN_EXE_plumb"));
        c.env("PLUMB_HOME", concat!(env!("CARGO_TARGET_TMPDIR"), "/plumb-home"));
        c
    };
    let s = plumb()
        .args(["simulate", "--seed", "4", "--units", "raw", "--counts-per-g", "16384", "--gyro-counts-per-dps", "16.4"])
        .arg("--out")
        .arg(&sim)
        .output()
        .unwrap();
    assert!(s.status.success(), "{}", String::from_utf8_lossy(&s.stderr));
    let r = plumb()
        .arg("record")
        .arg(format!("replay:{}@1000", sim.display()))
        .args(["--units", "counts", "--counts-per-g", "16384", "--gyro-units", "raw", "--gyro-counts-per-dps", "16.4"])
        .args(["--duration", "30", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let header = std::fs::read_to_string(&out).unwrap().lines().next().unwrap().to_string();
    assert!(header.contains("angular rate in °/s"), "{header}");
    let cal = plumb().arg("calibrate").arg(&out).arg("--json").output().unwrap();
    assert!(cal.status.success(), "{}", String::from_utf8_lossy(&cal.stderr));
    let v: serde_json::Value = serde_json::from_slice(&cal.stdout).unwrap();
    assert_eq!(v["gyroscope"]["input_units"], "deg");
    let sx = v["gyroscope"]["params"]["sx"].as_f64().unwrap();
    assert!((sx / 57.2958 - 1.0).abs() < 0.03, "sx {sx} input units per rad/s");
    // A sensitivity without raw units is refused.
    let bad = plumb()
        .args(["record", "sim", "--duration", "1", "--gyro-units", "deg", "--gyro-counts-per-dps", "16.4", "--out"])
        .arg(dir.path().join("x.csv"))
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2), "{}", String::from_utf8_lossy(&bad.stderr));
}

/// A board's millis() replayed with no unit anywhere: the recording is in seconds, told from
/// the steps as a file's would be, and the notice says so; never 1000 times too slow.
#[test]
fn record_tells_a_live_time_unit_from_its_steps_and_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let (src, out) = (dir.path().join("millis.csv"), dir.path().join("rec.csv"));
    let text: String = (0..400).map(|i| format!("{},0.01,0.02,9.80\n", 20_000 + 2 * i)).collect();
    std::fs::write(&src, text).unwrap();
    let res = Command::new(env!("CARGO_BIN_EXE_plumb"))
        .env("PLUMB_HOME", concat!(env!("CARGO_TARGET_TMPDIR"), "/plumb-home"))
        .args(["record", &format!("replay:{}@8", src.display()), "--duration", "10", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(res.status.success(), "{}", String::from_utf8_lossy(&res.stderr));
    let (stdout, stderr) = (String::from_utf8_lossy(&res.stdout), String::from_utf8_lossy(&res.stderr));
    assert!(stdout.contains("Recorded 400 samples at 500.0 Hz"), "{stdout}");
    assert!(stderr.contains("plumb: notice: time column 0 states no unit: read in ms, which gives 500 Hz"), "{stderr}");
    let times: Vec<f64> = std::fs::read_to_string(&out)
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with('t'))
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(times.len(), 400);
    assert!((times[399] - times[0] - 0.798).abs() < 1e-9, "{} … {}", times[0], times[399]);
}
