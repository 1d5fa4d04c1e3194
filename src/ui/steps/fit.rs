//! Step 4 — Fit: runs on the worker thread; progress, cancel, failure.

use egui::{RichText, Ui};

use crate::ui::app::{Action, FitState, MIN_POSES_FOR_FIT, PlumbApp};
use crate::ui::theme;

pub fn show(ui: &mut Ui, app: &PlumbApp, actions: &mut Vec<Action>) {
    ui.heading("4  Fit");
    let n = app.fit_poses().len();
    ui.label(
        RichText::new(format!(
            "Levenberg–Marquardt over {n} pose means, cost Σ(‖h‖² − g²)² (paper eq. 8), on a background thread."
        ))
        .color(theme::GREY),
    );
    if n < 30 {
        ui.label(
            RichText::new(format!(
                "Only {n} of 30 poses: parameters that need the missing orientations may be weakly determined."
            ))
            .color(theme::WARN),
        );
    }
    ui.add_space(10.0);
    match &app.fit_state {
        FitState::Running { iteration, cost, .. } => {
            ui.horizontal(|ui| {
                ui.spinner();
                ui.label(format!("iteration {iteration}, cost {cost:.4e}"));
            });
            if ui.button("Cancel fit").clicked() {
                actions.push(Action::CancelFit);
            }
        }
        FitState::Failed(e) => {
            ui.label(RichText::new(format!("The fit failed: {e}")).color(theme::BAD));
            if ui.button("Fit again").clicked() {
                actions.push(Action::StartFit);
            }
        }
        _ => {
            if ui.add_enabled(n >= MIN_POSES_FOR_FIT, egui::Button::new("Start fit")).clicked() {
                actions.push(Action::StartFit);
            }
        }
    }
}
