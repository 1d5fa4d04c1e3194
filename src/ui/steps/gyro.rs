//! The gyroscope's part of the Results step: its parameters ± 1σ with units, how its
//! bias was found, its warnings in words, and the direction error after each turn
//! between poses, before and after calibration (degrees).

use egui::{RichText, Ui};

use crate::calib::gyro::GYRO_PARAM_NAMES;
use crate::io::result_file::Gyroscope;
use crate::ui::{plots, theme};

use crate::io::result_file::gyro_shown as shown;

pub fn show(ui: &mut Ui, g: &Gyroscope, conformity: Option<&crate::calib::conformity::Conformity>) {
    ui.label(RichText::new("Gyroscope  (ω = (K T)⁻¹ (ω_m − b), ω in rad/s)").strong());
    egui::Grid::new("gyro_params").num_columns(6).striped(true).spacing([18.0, 4.0]).show(ui, |ui| {
        for h in ["", "value", "± 1σ", "U (k = 2)", "unit"] {
            ui.label(RichText::new(h).color(theme::GREY));
        }
        if conformity.is_some_and(|c| c.judgements.iter().any(|j| j.triad == "gyroscope")) {
            ui.label(RichText::new("verdict").color(theme::GREY));
        }
        ui.end_row();
        let (p, s) = (g.params.to_array(), g.sigma.to_array());
        for i in 0..GYRO_PARAM_NAMES.len() {
            let (k, unit) = shown(i, g.input_units);
            ui.label(RichText::new(GYRO_PARAM_NAMES[i]).monospace());
            ui.label(RichText::new(format!("{:.6}", p[i] * k)).monospace());
            let sigma = if s[i].is_finite() {
                format!("{:.2e}", s[i] * k)
            } else {
                crate::calib::fit::missing_sigma_word(g.fit.solve.residual_variance).into()
            };
            ui.label(RichText::new(sigma).monospace());
            ui.label(RichText::new(super::expanded_text(g.uncertainty.as_ref(), GYRO_PARAM_NAMES[i], k)).monospace());
            ui.label(unit);
            super::verdict_cell(ui, conformity, "gyroscope", GYRO_PARAM_NAMES[i]);
            ui.end_row();
        }
    });
    ui.label(
        RichText::new(format!(
            "Bias: {}. Input in {}; misalignment signs as in T = [[1, −a_yz, a_zy], [a_xz, 1, −a_zx], [−a_xy, a_yx, 1]].",
            g.bias_source.describe(),
            g.input_units.label()
        ))
        .small()
        .color(theme::GREY),
    );
    if g.warnings.is_empty() {
        ui.label(RichText::new("✓ every gyroscope parameter is well determined by these turns").color(theme::OK));
    }
    for w in &g.warnings {
        ui.label(RichText::new(format!("⚠ {w}")).color(theme::WARN));
    }
    ui.add_space(6.0);
    ui.label(
        RichText::new(format!(
            "Direction after each of the {} turns, RMS {:.3}° before → {:.4}° after",
            g.transitions.len(),
            g.fit.rms_before_deg,
            g.fit.rms_after_deg
        ))
        .strong(),
    );
    let before: Vec<f64> = g.transitions.iter().map(|t| t.residual_before_deg).collect();
    let after: Vec<f64> = g.transitions.iter().map(|t| t.residual_deg).collect();
    plots::bars(ui, "gyro_turns_before", "before", &before, theme::GREY, 120.0, ("turn", "degrees"));
    plots::bars(ui, "gyro_turns_after", "after", &after, theme::ORANGE, 120.0, ("turn", "degrees"));
}

/// The turns between the poses, each with a tick: unticking leaves it out of the
/// gyroscope's fit (which runs again at once); a turn left out can be ticked back.
pub fn turns(ui: &mut Ui, app: &crate::ui::app::PlumbApp, g: &Gyroscope, actions: &mut Vec<crate::ui::app::Action>) {
    let turns = app.turns();
    egui::CollapsingHeader::new(format!(
        "Turns — untick to leave one out of the gyroscope's fit ({} of {} used)",
        turns.iter().filter(|t| t.1).count(),
        turns.len()
    ))
    .id_salt("gyro_turns")
    .show(ui, |ui| {
        egui::Grid::new("gyro_turn_list").num_columns(3).spacing([14.0, 2.0]).show(ui, |ui| {
            for (k, (key, used)) in turns.iter().enumerate() {
                let mut on = *used;
                if ui.checkbox(&mut on, format!("turn {}→{}", k + 1, k + 2)).changed() {
                    actions.push(crate::ui::app::Action::ToggleTurn(*key));
                }
                match g.transitions.iter().find(|t| t.from == k + 1) {
                    Some(t) => {
                        ui.label(RichText::new(format!("{:.0}°", t.angle_deg)).monospace());
                        ui.label(RichText::new(format!("{:.3}° after", t.residual_deg)).monospace());
                    }
                    None => {
                        ui.label(RichText::new("—").color(theme::GREY));
                        ui.label(RichText::new(if *used { "not usable" } else { "left out" }).color(theme::GREY));
                    }
                }
                ui.end_row();
            }
        });
    });
}
