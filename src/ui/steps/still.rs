//! Step 2 — Still check: hold the IMU still to measure the noise floor per axis.

use egui::{RichText, Ui};

use crate::ui::app::{Action, PlumbApp};
use crate::ui::{plots, theme};

pub fn show(ui: &mut Ui, app: &PlumbApp, actions: &mut Vec<Action>) {
    ui.heading("2  Still check");
    ui.label(
        RichText::new(
            "Lay the IMU down and keep it still: its noise floor sets the stillness threshold for capturing poses.",
        )
        .color(theme::GREY),
    );
    ui.add_space(10.0);
    match (&app.still_check, &app.noise) {
        (Some(c), _) if c.started_s.is_nan() => {
            ui.label(RichText::new("Waiting for the device to send again…").color(theme::WARN));
        }
        (Some(c), _) => {
            let elapsed = (app.stream_now() - c.started_s).max(0.0);
            let f = (elapsed / app.settings.still_check_s).clamp(0.0, 1.0) as f32;
            ui.add(
                egui::ProgressBar::new(f)
                    .text(format!("holding still… {:.1} / {:.0} s", elapsed, app.settings.still_check_s))
                    .desired_width(420.0),
            );
        }
        (None, Some(n)) => {
            ui.label(format!(
                "Noise floor: σ = ({:.4}, {:.4}, {:.4}) m/s² per axis, {:.4} m/s² rms",
                n.std[0],
                n.std[1],
                n.std[2],
                n.rms()
            ));
            if let Some(d) = &app.still_density {
                let show = |v: &[Option<f64>; 3]| {
                    v.iter()
                        .map(|x| x.map_or("not seen".into(), |n| format!("{n:.2e}")))
                        .collect::<Vec<String>>()
                        .join(", ")
                };
                // Datasheets state it in µg/√Hz (of standard gravity).
                let ug = d.acc.map(|n| n.map(|v| v / (crate::calib::gravity::STANDARD_GRAVITY_MPS2 * 1e-6)));
                let ug: Vec<String> = ug.iter().map(|x| x.map_or("not seen".into(), |v| format!("{v:.0}"))).collect();
                ui.label(format!(
                    "Noise density (white noise, from the Allan deviation): ({}) m/s²/√Hz = ({}) µg/√Hz",
                    show(&d.acc),
                    ug.join(", ")
                ));
                if let (Some(gd), Some(g)) = (&d.gyro, &app.still_gyro) {
                    let unit = g.units.map(|u| u.label()).unwrap_or("input units");
                    ui.label(format!("Gyroscope noise density: ({}) {unit}/√Hz", show(gd)));
                }
            }
            if let Some(g) = &app.still_gyro {
                let unit = g.units.map(|u| u.label()).unwrap_or("input units");
                ui.label(format!(
                    "Gyroscope bias: ({:+.5}, {:+.5}, {:+.5}) {unit} — its calibration's bias, as imu_tk takes it",
                    g.mean[0], g.mean[1], g.mean[2]
                ));
                ui.label(format!(
                    "Gyroscope noise: σ = ({:.5}, {:.5}, {:.5}) {unit} per axis",
                    g.std[0], g.std[1], g.std[2]
                ));
            }
            ui.label(format!(
                "Stillness threshold: window variance norm < {:.2e} (m/s²)² = {} × the noise floor, over {:.1} s windows",
                app.buffer.threshold(),
                app.settings.capture.still_k,
                app.settings.capture.window_s
            ));
            ui.horizontal(|ui| {
                if ui.button("Check again").clicked() {
                    actions.push(Action::StartStillCheck);
                }
                if ui.button("Capture poses  ▶").clicked() {
                    actions.push(Action::Goto(crate::ui::app::Step::Capture));
                }
            });
        }
        (None, None) => {
            if ui
                .add(egui::Button::new(RichText::new("Start still check").strong()).min_size(egui::vec2(200.0, 34.0)))
                .clicked()
            {
                actions.push(Action::StartStillCheck);
            }
        }
    }
    ui.add_space(12.0);
    plots::live(ui, &app.buffer, app.stale.as_ref(), 10.0, &[], "m/s²", 300.0);
}
