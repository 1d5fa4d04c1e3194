//! One frame of the capture screen (the `ui` pass, headless) with the simulator
//! streaming at 1 kHz and the 10 s plot: `cargo bench --bench ui_frame`. Then the
//! Magnetometer screen while its fit re-runs on the worker as points arrive: every frame's
//! time, the longest and the 99th percentile (target: no frame over 16 ms).

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;
/// The UI tests' harness: the real app themed once, as the window does at start-up.
#[path = "../tests/common/mod.rs"]
mod ui_tests;

use common::rss_kib;
use criterion::{Criterion, criterion_group, criterion_main};
use egui_kittest::Harness;
use plumb::ui::Clock;
use plumb::ui::app::{PlumbApp, Settings, Step};
use plumb::ui::dialogs::ScriptedDialogs;

fn capture_screen() -> Harness<'static, PlumbApp> {
    let dir = std::env::temp_dir().join(format!("plumb-bench-{}", std::process::id()));
    let settings = Settings { sim_rate_hz: 1000.0, sessions_dir: Some(dir), ..Default::default() };
    // 60 frames per second of virtual time: about 17 new samples per frame at 1 kHz.
    let app = PlumbApp::new(settings, Clock::virtual_steps(1.0 / 60.0), Box::new(ScriptedDialogs::default()), None);
    let mut h = ui_tests::harness(app);
    h.step();
    h.state_mut().handle(plumb::ui::app::Action::StartStillCheck);
    for _ in 0..1200 {
        h.step();
        if h.state().step == Step::Capture && h.state().poses.len() >= 5 {
            break;
        }
    }
    assert_eq!(h.state().step, Step::Capture);
    h
}

/// Frames of the Magnetometer screen in real time (the worker refits meanwhile): the longest,
/// the 99th percentile and the refits done.
fn magnetometer_frames(h: &mut Harness<'static, PlumbApp>) {
    h.state_mut().handle(plumb::ui::app::Action::OpenMag);
    let mut ms = Vec::new();
    let start = std::time::Instant::now();
    while start.elapsed().as_secs_f64() < 20.0 {
        let t = std::time::Instant::now();
        h.step();
        ms.push(t.elapsed().as_secs_f64() * 1e3);
        // 60 frames a second of wall time, as a window would draw them.
        std::thread::sleep(std::time::Duration::from_secs_f64((1.0 / 60.0 - t.elapsed().as_secs_f64()).max(0.0)));
    }
    let s = h.state().mag_screen.clone().unwrap();
    ms.sort_by(f64::total_cmp);
    eprintln!(
        "magnetometer screen: {} frames, longest {:.2} ms, 99th percentile {:.2} ms, median {:.2} ms (target: none over 16 ms); {} refits on the worker, the last {:.1} ms, {} field samples, gates {}",
        ms.len(),
        ms[ms.len() - 1],
        ms[ms.len() * 99 / 100],
        ms[ms.len() / 2],
        s.fits,
        1e3 * s.seconds,
        h.state().mag_log.times.len(),
        if s.done { "passed" } else { "not yet passed" }
    );
    h.state_mut().handle(plumb::ui::app::Action::CloseMag);
}

fn bench(c: &mut Criterion) {
    let mut h = capture_screen();
    c.bench_function("capture_frame_1khz", |b| b.iter(|| h.step()));
    magnetometer_frames(&mut h);
    // Memory over one hour of a 1 kHz stream: logic ticks only (no drawing), 60 per second.
    let rss_before = rss_kib();
    for i in 0..(3600 * 60) {
        h.state_mut().tick();
        if i == 600 * 60 {
            eprintln!("after 10 min: RSS {} KiB", rss_kib());
        }
    }
    eprintln!(
        "one hour at 1 kHz: RSS {rss_before} KiB before, {} KiB after; live buffer {} samples (capacity {})",
        rss_kib(),
        h.state().buffer.len(),
        h.state().buffer.capacity()
    );
}

criterion_group! {
    name = ui;
    config = Criterion::default().sample_size(200).measurement_time(std::time::Duration::from_secs(5));
    targets = bench
}
criterion_main!(ui);
