//! "How the file is read" on the Source step: the reading of the recording (each column's
//! role and each channel's unit with the evidence, the guesses in orange), and lists to give
//! a column another role, the time and the gyroscope another unit, then read it again.

use egui::{RichText, Ui};

use crate::calib::recording::GyroUnits;
use crate::ui::app::{Action, PlumbApp, ReadingChoice, RoleChoice, TimeUnitChoice};
use crate::ui::theme;

/// The time unit's list (shown beside the accelerometer's units, also before a file is
/// read, and on the Noise screen: one choice for every file the wizard reads).
pub fn time_unit(ui: &mut Ui, reading: &mut ReadingChoice) {
    ui.horizontal(|ui| {
        let l = ui.label("Time unit");
        let t = &mut reading.time_unit;
        egui::ComboBox::from_id_salt("time_unit")
            .selected_text(t.label())
            .show_ui(ui, |ui| {
                for c in TimeUnitChoice::ALL {
                    ui.selectable_value(t, c, c.label());
                }
            })
            .response
            .labelled_by(l.id);
        if *t == TimeUnitChoice::NoTime {
            let rate = reading.rate_hz.get_or_insert(100.0);
            super::number_field(ui, "rate", rate, 0.1..=100_000.0, 1.0, " Hz");
        }
    });
}

/// The gyroscope unit's list (a still recording cannot tell it: the Noise screen asks).
pub fn gyro_unit(ui: &mut Ui, reading: &mut ReadingChoice) {
    gyro_units_list(ui, "noise_gyro_units", "Gyroscope", "as stated", &mut reading.gyro_units);
}

/// A list of the gyroscope's units, `unset` naming what `None` means where it is shown.
fn gyro_units_list(ui: &mut Ui, id: &str, label: &str, unset: &'static str, value: &mut Option<GyroUnits>) {
    ui.horizontal(|ui| {
        let l = ui.label(label);
        let name = |u: Option<GyroUnits>| u.map(|u| u.label()).unwrap_or(unset);
        egui::ComboBox::from_id_salt(id)
            .selected_text(name(*value))
            .show_ui(ui, |ui| {
                for u in [None, Some(GyroUnits::Rad), Some(GyroUnits::Deg), Some(GyroUnits::Raw)] {
                    ui.selectable_value(value, u, name(u));
                }
            })
            .response
            .labelled_by(l.id);
    });
}

pub fn show(ui: &mut Ui, app: &mut PlumbApp, actions: &mut Vec<Action>) {
    let Some(reading) = app.reading.as_deref() else { return };
    let Some(edit) = app.reading_edit.as_mut() else { return };
    ui.label(RichText::new("How the file is read").strong());
    let mut format = reading.format.clone();
    if let Some(d) = &reading.delimiter {
        format += &format!(", delimiter '{d}'");
    }
    ui.label(RichText::new(format).small().color(theme::GREY));
    // The file line and the delimiter are said above; a guess is orange (the notices say the
    // same with the command line's flags, which the lists below stand for here).
    for line in reading.describe().into_iter().skip(1).filter(|l| !l.starts_with("delimiter")) {
        let guess = line.ends_with("; a guess)");
        ui.label(RichText::new(line).small().color(if guess { theme::WARN } else { theme::GREY }));
    }
    // Refused as read: why, and the roles open to change (or the file read as it is).
    if edit.refused.is_some() {
        ui.label(
            RichText::new(
                "Refused as read (the reason is at the left): give the columns other roles, or read it as it is.",
            )
            .color(theme::BAD),
        );
    }
    egui::CollapsingHeader::new(format!("Columns and their roles ({})", reading.columns.len()))
        .id_salt("reading_roles")
        .default_open(edit.refused.is_some())
        .show(ui, |ui| roles(ui, reading, edit, &app.settings.reading, actions));
}

fn roles(
    ui: &mut Ui,
    reading: &crate::calib::reading::Reading,
    edit: &mut crate::ui::app::ReadingEdit,
    choice: &crate::ui::app::ReadingChoice,
    actions: &mut Vec<Action>,
) {
    egui::ScrollArea::vertical().id_salt("reading_columns").max_height(260.0).show(ui, |ui| {
        egui::Grid::new("reading_columns_grid").num_columns(4).striped(true).spacing([10.0, 3.0]).show(ui, |ui| {
            for h in ["col", "header", "role", "evidence"] {
                ui.label(RichText::new(h).small().color(theme::GREY));
            }
            ui.end_row();
            for (c, role) in reading.columns.iter().zip(edit.roles.iter_mut()) {
                ui.label(RichText::new(c.index.to_string()).monospace());
                ui.label(RichText::new(c.name.as_deref().unwrap_or("—")).monospace());
                egui::ComboBox::from_id_salt(("role", c.index))
                    .selected_text(role.label())
                    .width(80.0)
                    .show_ui(ui, |ui| {
                        for r in RoleChoice::ALL {
                            ui.selectable_value(role, r, r.label());
                        }
                    })
                    .response
                    .on_hover_text(format!("column {}: {}", c.index, c.role));
                let said = if c.role == role.label() { c.evidence.clone() } else { format!("was {}", c.role) };
                ui.label(RichText::new(said).small().color(theme::GREY));
                ui.end_row();
            }
        });
    });
    if edit.roles.iter().any(|r| matches!(r, RoleChoice::Gyro(_))) {
        gyro_units_list(ui, "gyro_units", "Gyroscope unit", "as stated, or from the turns", &mut edit.gyro_units);
    }
    if edit.refused.is_some() {
        ui.checkbox(&mut edit.skip_plausibility, "Read it as it is (skip the physics check)").on_hover_text(
            "the accelerometer's readings at rest are taken whatever they are: --skip-plausibility on the command line",
        );
    }
    match edit.choice(choice) {
        Ok(choice) => {
            if ui.add_enabled(edit.changed(), egui::Button::new("Read again with these roles")).clicked() {
                actions.push(Action::ReadAgain(Box::new(choice)));
            }
        }
        Err(e) => {
            ui.label(RichText::new(e).color(theme::BAD));
        }
    }
}
