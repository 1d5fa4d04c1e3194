//! Step 6 — Verify: fresh poses with the calibration applied, each judged against a tolerance.

use egui::{RichText, Ui};

use super::figure;
use crate::ui::app::{Action, MIN_VERIFY_POSES, PlumbApp};
use crate::ui::{plots, theme};

pub fn show(ui: &mut Ui, app: &mut PlumbApp, actions: &mut Vec<Action>) {
    ui.heading("6  Verify");
    ui.label(RichText::new(format!(
        "Hold the IMU in at least {MIN_VERIFY_POSES} fresh orientations. Each is averaged over {:.1} s with the calibration applied; ‖f‖ − g must stay within the tolerance, and with a gyroscope the direction it integrates over each turn within {:.1}° of the accelerometer's.",
        app.settings.capture.capture_s,
        app.settings.verify_turn_tolerance_deg
    ))
    .color(theme::GREY));
    ui.horizontal(|ui| {
        super::number_field(ui, "Tolerance", &mut app.settings.verify_tolerance_mg, 0.01..=100.0, 0.1, " mg");
        if ui.button("Capture now  (Space)").clicked() {
            actions.push(Action::CaptureVerify);
        }
        if ui.button("Clear").clicked() {
            actions.push(Action::ClearVerify);
        }
    });
    if let Some(r) = &app.last_refusal {
        ui.label(RichText::new(r).color(theme::WARN));
    }
    let tol = app.settings.verify_tolerance_mg;
    let turn_tol = app.settings.verify_turn_tolerance_deg;
    let ok_turn = |v: &crate::io::session::VerifyPose| v.turn_error_deg.is_none_or(|e| e <= turn_tol);
    let passed = app.verify.iter().filter(|v| v.error_mg.abs() <= tol && ok_turn(v)).count();
    ui.horizontal(|ui| {
        figure(ui, "verified poses", format!("{}", app.verify.len()), ui.visuals().strong_text_color());
        ui.add_space(20.0);
        let ok = app.verify.len() >= MIN_VERIFY_POSES && passed == app.verify.len();
        figure(
            ui,
            "verdict",
            if app.verify.len() < MIN_VERIFY_POSES {
                "need more poses".into()
            } else if ok {
                "PASS".into()
            } else {
                "FAIL".into()
            },
            if ok { theme::OK } else { theme::WARN },
        );
    });
    egui::Grid::new("verify").num_columns(4).striped(true).show(ui, |ui| {
        for h in ["pose", "‖f‖ − g", "gyroscope over the turn", "result"] {
            ui.label(RichText::new(h).color(theme::GREY));
        }
        ui.end_row();
        for (i, v) in app.verify.iter().enumerate() {
            let pass = v.error_mg.abs() <= tol && ok_turn(v);
            ui.label(format!("#{}", i + 1));
            ui.label(RichText::new(format!("{:+.3} mg", v.error_mg)).monospace());
            match (v.turn_error_deg, v.turn_deg) {
                (Some(e), Some(a)) => ui.label(RichText::new(format!("{e:.3}° after {a:.0}°")).monospace()),
                _ => ui.label(RichText::new("—").color(theme::GREY)),
            };
            ui.label(RichText::new(if pass { "✓ pass" } else { "✖ fail" }).color(if pass {
                theme::OK
            } else {
                theme::BAD
            }));
            ui.end_row();
        }
    });
    ui.add_space(8.0);
    plots::live(ui, &app.buffer, app.stale.as_ref(), 10.0, &[], "m/s²", 220.0);
}
