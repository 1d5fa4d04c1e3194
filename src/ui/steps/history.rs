//! The History screen: a device's calibrations from the catalogue, one parameter over time
//! with its U, the changes the uncertainties do not explain (E_n), the due date.

use egui::{RichText, Ui};
use egui_plot::{Line, Plot, PlotPoints, Points};

use crate::io::catalogue::{YEAR_S, day, epoch_s, param_order, shown};
use crate::ui::app::{Action, PlumbApp};
use crate::ui::theme;

/// A date as a decimal year, for the plot's axis.
fn year(date: &str) -> Option<f64> {
    epoch_s(date).map(|t| 1970.0 + t / YEAR_S)
}

pub fn show(ui: &mut Ui, app: &mut PlumbApp, actions: &mut Vec<Action>) {
    let Some(h) = app.history.as_mut() else { return };
    ui.horizontal(|ui| {
        ui.heading("Device history");
        if h.loading.is_some() {
            ui.spinner();
        }
        ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
            if ui.button("Close").clicked() {
                actions.push(Action::CloseHistory);
            }
        });
    });
    egui::ScrollArea::vertical().show(ui, |ui| body(ui, h, actions));
}

fn body(ui: &mut Ui, h: &mut crate::ui::history::HistoryScreen, actions: &mut Vec<Action>) {
    if let Some(e) = &h.error {
        ui.label(RichText::new(e).color(theme::BAD));
    }
    let Some(d) = &h.data else { return };
    ui.label(
        RichText::new(
            "Every calibration in the catalogue (the sessions folder, every result written, the folders added with plumb catalogue add).",
        )
        .small()
        .color(theme::GREY),
    )
    .on_hover_text(d.db.display().to_string());
    if d.devices.is_empty() {
        ui.label("No calibration with a serial number yet: give the device's serial on the Source step (or --serial) and fit.");
        return;
    }
    ui.horizontal(|ui| {
        let l = ui.label("Device");
        egui::ComboBox::from_id_salt("history_device")
            .selected_text(format!(
                "{} {}",
                d.serial,
                d.devices.iter().find(|x| x.0 == d.serial).map_or("", |x| x.1.as_str())
            ))
            .show_ui(ui, |ui| {
                for (serial, model, n) in &d.devices {
                    if ui.selectable_label(*serial == d.serial, format!("{serial} {model} ({n})")).clicked() {
                        actions.push(Action::HistoryDevice(serial.clone()));
                    }
                }
            })
            .response
            .labelled_by(l.id);
        let Some(last) = d.entries.last() else { return };
        let l = ui.label("Parameter");
        let mut keys: Vec<&String> = last.params.keys().collect();
        keys.sort_by_key(|k| param_order(k));
        egui::ComboBox::from_id_salt("history_param")
            .selected_text(h.param.clone())
            .show_ui(ui, |ui| {
                for k in keys {
                    ui.selectable_value(&mut h.param, k.clone(), k.as_str());
                }
            })
            .response
            .labelled_by(l.id);
        if let Some(due) = &d.due {
            let left = due.days_left;
            let (text, colour, hover) = if left < 0.0 {
                (format!("overdue since {}", day(&due.date)), theme::BAD, format!("{:.0} days ago", -left))
            } else {
                (format!("next due {}", day(&due.date)), theme::GREY, format!("in {left:.0} days"))
            };
            ui.label(RichText::new(text).color(colour))
                .on_hover_text(format!("{hover}; interval {:.0} days (plumb catalogue interval)", d.interval_days));
        }
    });
    let param = h.param.clone();
    let unit = d.entries.last().and_then(|e| e.units.get(&param)).cloned().unwrap_or_default();
    let pts: Vec<(f64, f64, Option<f64>)> = d
        .entries
        .iter()
        .filter_map(|e| {
            let v = shown(&param, &unit, *e.params.get(&param)?, false).0;
            Some((year(&e.date)?, v, e.expanded.get(&param).map(|u| shown(&param, &unit, *u, true).0)))
        })
        .collect();
    let shown_unit = shown(&param, &unit, 0.0, false).1;
    ui.label(RichText::new(format!("{param} over time, ± U (k = 2), {shown_unit}")).strong());
    Plot::new("history_plot").height(300.0).x_axis_label("year").y_axis_label(shown_unit).allow_scroll(false).show(
        ui,
        |p| {
            p.line(
                Line::new(param.as_str(), PlotPoints::from(pts.iter().map(|x| [x.0, x.1]).collect::<Vec<_>>()))
                    .color(theme::ORANGE),
            );
            for (t, v, u) in &pts {
                if let Some(u) = u {
                    p.line(
                        Line::new("", PlotPoints::from(vec![[*t, v - u], [*t, v + u]])).color(theme::GREY).width(2.0),
                    );
                }
            }
            p.points(
                Points::new("", PlotPoints::from(pts.iter().map(|x| [x.0, x.1]).collect::<Vec<_>>()))
                    .radius(4.0)
                    .color(theme::ORANGE),
            );
        },
    );
    if let Some(dr) = d.drift.get(&param) {
        ui.label(
            RichText::new(format!(
                "drift {:+.3} {shown_unit} per year (least squares)",
                shown(&param, &unit, *dr, true).0
            ))
            .color(theme::GREY),
        );
    }
    // Changes the uncertainties do not explain.
    for c in &d.changes {
        ui.label(RichText::new(format!("⚠ {}", c.describe())).color(theme::BAD));
    }
    ui.add_space(6.0);
    ui.label(RichText::new(format!("{} calibration(s)", d.entries.len())).strong());
    egui::Grid::new("history_table").num_columns(5).striped(true).spacing([14.0, 3.0]).show(ui, |ui| {
        for head in ["date", "operator", "procedure", "certificate", "file"] {
            ui.label(RichText::new(head).color(theme::GREY));
        }
        ui.end_row();
        for e in d.entries.iter().rev() {
            ui.label(day(&e.date));
            ui.label(&e.operator);
            ui.label(&e.procedure);
            ui.label(e.certificate.as_deref().unwrap_or("—"));
            // The file's name; its folder on hover.
            let name = std::path::Path::new(&e.path).file_name().map(|n| n.to_string_lossy().into_owned());
            ui.add(egui::Label::new(RichText::new(name.unwrap_or_default()).small().color(theme::GREY)))
                .on_hover_text(&e.path);
            ui.end_row();
        }
    });
}
