//! Shared helpers for the UI tests: the real app on virtual time in a kittest harness.

#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

pub mod compare_fixture;

use std::path::{Path, PathBuf};

use egui_kittest::Harness;
use plumb::ui::app::{FitState, PlumbApp, Settings, Step};
use plumb::ui::dialogs::ScriptedDialogs;
use plumb::ui::{Clock, theme};

/// Virtual seconds per frame.
pub const FRAME_S: f64 = 0.1;

pub fn settings(sessions: &Path) -> Settings {
    Settings { sessions_dir: Some(sessions.to_path_buf()), ..Default::default() }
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
