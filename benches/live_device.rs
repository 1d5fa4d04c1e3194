//! The wizard on a live device for one hour at 1 kHz: a simulated one-hour session written
//! as a file and replayed at 100× through the real source thread (line protocol, recorder
//! beside the session) into the wizard's logic, 60 ticks per second of wall time.
//! Prints the memory after 10 and 60 minutes of stream and the CPU used per second of
//! stream: `cargo bench --bench live_device`.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::time::{Duration, Instant};

use common::rss_kib;
use plumb::calib::simulate::{Script, SimConfig, random_truth, simulate_session};
use plumb::ui::Clock;
use plumb::ui::app::{Action, PlumbApp, Settings, SourceKind};
use plumb::ui::device::DeviceKind;
use plumb::ui::dialogs::ScriptedDialogs;

const SPEED: f64 = 100.0;

fn main() {
    let dir = std::env::temp_dir().join(format!("plumb-live-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("hour.csv");
    let config = SimConfig { rate_hz: 1000.0, ..Default::default() };
    let rec = simulate_session(config, random_truth(1), Script { pose_s: 116.0, ..Default::default() }, None);
    plumb::io::text::write_recording(&file, &rec, "plumb live_device bench", "m/s^2").unwrap();
    let stream_s = rec.duration_s();
    eprintln!("{} samples, {:.0} s of stream, replayed at {SPEED}×", rec.len(), stream_s);
    drop(rec);

    let mut settings = Settings { sessions_dir: Some(dir.clone()), source: SourceKind::Device, ..Default::default() };
    settings.device.kind = DeviceKind::Replay;
    settings.device.replay_path = file.display().to_string();
    settings.device.replay_speed = SPEED;
    let mut app = PlumbApp::new(settings, Clock::real(), Box::new(ScriptedDialogs::default()), None);
    let rss_start = rss_kib();
    let cpu_start = cpu_s();
    let wall = Instant::now();
    app.handle(Action::ConnectDevice);
    let mut at_10_min = None;
    loop {
        app.tick();
        let t = app.buffer.last_time().unwrap_or(0.0);
        if at_10_min.is_none() && t >= 600.0 {
            at_10_min = Some(rss_kib());
        }
        if app.device.as_ref().is_some_and(|d| d.status.finished) && app.device_down().is_some() {
            break;
        }
        std::thread::sleep(Duration::from_millis(16));
    }
    let (cpu, wall) = (cpu_s() - cpu_start, wall.elapsed().as_secs_f64());
    let dev = app.device.as_ref().unwrap();
    eprintln!(
        "samples received {}, recorded {}, dropped {}; live buffer {} (capacity {})",
        dev.samples,
        dev.status.recorded,
        dev.status.dropped_samples,
        app.buffer.len(),
        app.buffer.capacity()
    );
    eprintln!(
        "RSS: {rss_start} KiB at start, {} KiB after 10 min of stream, {} KiB after 60 min",
        at_10_min.unwrap_or(0),
        rss_kib()
    );
    eprintln!(
        "CPU: {cpu:.2} s over {wall:.1} s wall for {stream_s:.0} s of stream = {:.3} % of one core per 1 kHz stream",
        100.0 * cpu / stream_s
    );
    drop(app);
    let _ = std::fs::remove_dir_all(&dir);
}

/// User + system CPU time of this process, s.
fn cpu_s() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let after = stat.rsplit_once(')').map(|x| x.1).unwrap_or("");
    let f: Vec<&str> = after.split_whitespace().collect();
    let ticks = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    // Fields 14 and 15 of the stat line (utime, stime), in clock ticks of 1/100 s.
    (ticks(11) + ticks(12)) / 100.0
}
