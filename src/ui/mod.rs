//! The egui wizard. The only module of Plumb that uses egui.
//!
//! `app` holds the state and the logic of a frame; each wizard step is a view in
//! `steps/`, live devices are `device`, the 3D sphere is `sphere`, the plots are `plots`, colours are `theme`.
//! Dialogs and the clock are abstracted so that tests drive the real app headless on
//! virtual time ([`app::Clock::Virtual`]) with scripted dialog answers.

pub mod app;
pub mod compare;
pub mod device;
pub mod dialogs;
pub mod history;
pub mod noise;
pub mod plots;
pub mod sphere;
pub mod steps;
pub mod theme;

pub use app::{Clock, PlumbApp, Settings, Step};

/// Open the wizard window, connected to `source` when one is given.
pub fn run(
    source: Option<crate::source::spec::SourceSpec>,
    capture: Option<crate::calib::capture::CaptureMode>,
) -> eframe::Result {
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("Plumb")
            .with_inner_size([1400.0, 880.0])
            .with_min_inner_size([1000.0, 680.0]),
        ..Default::default()
    };
    eframe::run_native(
        "Plumb",
        options,
        Box::new(|cc| {
            theme::apply(&cc.egui_ctx);
            let mut settings: Settings =
                cc.storage.and_then(|s| eframe::get_value(s, eframe::APP_KEY)).unwrap_or_default();
            if let Some(mode) = capture {
                settings.capture.mode = mode;
            }
            let ctx = cc.egui_ctx.clone();
            let mut app = PlumbApp::new(
                settings,
                Clock::real(),
                Box::new(dialogs::NativeDialogs::default()),
                Some(std::sync::Arc::new(move || ctx.request_repaint())),
            );
            if let Some(spec) = &source {
                app.open_source(spec);
            }
            Ok(Box::new(app))
        }),
    )
}
