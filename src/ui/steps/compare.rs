//! The Compare screen: saved sessions in a sortable list, grouped (by procedure label in
//! one click), the paper's two tables with significant results highlighted, and one plot
//! per parameter — each session a point, each group's mean ± repeatability a bar.

use egui::{RichText, Ui};
use egui_plot::{Line, Plot, PlotPoints, Points};

use crate::calib::stats::Comparison;
use crate::io::comparison::p_text;
use crate::io::comparison::summary_cells;
use crate::ui::app::{Action, PlumbApp};
use crate::ui::compare::{CompareScreen, SortKey};
use crate::ui::dialogs::DialogKind;
use crate::ui::theme;

pub fn show(ui: &mut Ui, app: &mut PlumbApp, actions: &mut Vec<Action>) {
    let dir = app.settings.sessions_dir();
    let Some(c) = app.compare.as_mut() else { return };
    egui::ScrollArea::vertical().show(ui, |ui| {
        ui.horizontal(|ui| {
            ui.heading("Compare sessions");
            if c.loading.is_some() {
                ui.spinner();
            }
            ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
                if ui.button("Close").clicked() {
                    actions.push(Action::CloseCompare);
                }
            });
        });
        ui.label(
            RichText::new(format!(
                "Does the procedure change the parameters? Sessions with a result in {}",
                dir.display()
            ))
            .color(theme::GREY),
        );
        for e in &c.errors {
            ui.label(RichText::new(format!("⚠ {e}")).color(theme::WARN));
        }
        ui.horizontal(|ui| {
            if ui.button("Group by procedure label").clicked() {
                actions.push(Action::CompareGroupByProcedure);
            }
            ui.checkbox(&mut c.welch, "Welch t-test");
            let l = ui.label("α");
            ui.add(egui::DragValue::new(&mut c.alpha).range(0.001..=0.5).speed(0.001)).labelled_by(l.id);
            ui.checkbox(&mut c.force, "compare anyway (different devices or units)");
        });
        ui.add_space(4.0);
        session_list(ui, c, actions);
        ui.add_space(10.0);
        match c.comparison() {
            Ok(cmp) => {
                ui.horizontal(|ui| {
                    if ui.button("Export CSV…").clicked() {
                        actions.push(Action::ExportCompare(DialogKind::SaveCompareCsv));
                    }
                    if ui.button("Export Markdown…").clicked() {
                        actions.push(Action::ExportCompare(DialogKind::SaveCompareMarkdown));
                    }
                });
                table1(ui, &cmp);
                table2(ui, &cmp, c.alpha);
                plots(ui, &cmp);
            }
            Err(why) => {
                ui.label(RichText::new(why.to_string()).color(theme::WARN));
            }
        }
    });
}

fn session_list(ui: &mut Ui, c: &CompareScreen, actions: &mut Vec<Action>) {
    let names = c.group_names();
    egui::Grid::new("compare_sessions").num_columns(6).striped(true).spacing([14.0, 4.0]).show(ui, |ui| {
        ui.label(RichText::new("group").color(theme::GREY));
        for (label, key) in [
            ("date", SortKey::Date),
            ("device", SortKey::Device),
            ("operator", SortKey::Operator),
            ("procedure", SortKey::Procedure),
            ("RMS after", SortKey::Rms),
        ] {
            let arrow = if c.sort == key { if c.descending { " ▼" } else { " ▲" } } else { "" };
            if ui.small_button(format!("{label}{arrow}")).on_hover_text(format!("sort by {label}")).clicked() {
                actions.push(Action::CompareSort(key));
            }
        }
        ui.end_row();
        for (i, r) in c.rows.iter().enumerate() {
            let current = r.group.clone().unwrap_or_else(|| "—".into());
            egui::ComboBox::from_id_salt(("group", i)).selected_text(current).width(110.0).show_ui(ui, |ui| {
                if ui.selectable_label(r.group.is_none(), "— (not compared)").clicked() {
                    actions.push(Action::CompareSetGroup(i, None));
                }
                let mut options = names.clone();
                if !r.procedure.is_empty() && !options.contains(&r.procedure) {
                    options.push(r.procedure.clone());
                }
                for g in options {
                    if ui.selectable_label(r.group.as_deref() == Some(&g), &g).clicked() {
                        actions.push(Action::CompareSetGroup(i, Some(g)));
                    }
                }
            });
            ui.label(&r.date);
            ui.label(if r.device.is_empty() { "—" } else { &r.device });
            ui.label(if r.operator.is_empty() { "—" } else { &r.operator });
            ui.label(if r.procedure.is_empty() { "—" } else { &r.procedure });
            ui.label(RichText::new(format!("{:.3} mg", r.rms_after_mg)).monospace());
            ui.end_row();
        }
    });
    if c.rows.is_empty() && c.loading.is_none() {
        ui.label(
            RichText::new("No saved session with a result yet: calibrate first (sessions are saved by themselves).")
                .color(theme::GREY),
        );
    }
}

fn table1(ui: &mut Ui, c: &Comparison) {
    ui.label(
        RichText::new("Table 1 — mean, standard deviation (n − 1), repeatability (95 %) = t(0.975, n − 1)·s").strong(),
    );
    egui::Grid::new("compare_t1").num_columns(2 + 3 * c.names.len()).striped(true).spacing([14.0, 3.0]).show(
        ui,
        |ui| {
            ui.label("");
            ui.label(RichText::new("unit").color(theme::GREY));
            for (g, n) in c.names.iter().enumerate() {
                for h in ["mean", "sd", "repeatability"] {
                    ui.label(RichText::new(format!("{n} (n = {}) {h}", c.values[g].len())).color(theme::GREY));
                }
            }
            ui.end_row();
            for (i, p) in c.params.iter().enumerate() {
                ui.label(RichText::new(&p.name).monospace());
                ui.label(&p.unit);
                for (g, s) in c.summaries.iter().enumerate() {
                    for cell in summary_cells(p, &s[i], c.values[g].len()) {
                        ui.label(RichText::new(cell).monospace());
                    }
                }
                ui.end_row();
            }
        },
    );
}

fn table2(ui: &mut Ui, c: &Comparison, alpha: f64) {
    for ((a, b), row) in &c.tests {
        ui.add_space(6.0);
        ui.label(
            RichText::new(format!(
                "Table 2 — {} vs {}: F-test of variances and {} t-test of means; highlighted: p < {alpha}",
                c.names[*a],
                c.names[*b],
                if c.welch { "Welch" } else { "pooled" }
            ))
            .strong(),
        );
        egui::Grid::new(("compare_t2", *a, *b)).num_columns(7).striped(true).spacing([14.0, 3.0]).show(ui, |ui| {
            for h in ["", "F", "p (F)", "t", "df", "p (t)", "note"] {
                ui.label(RichText::new(h).color(theme::GREY));
            }
            ui.end_row();
            for (k, (f, t)) in row.iter().enumerate() {
                let cell = |ui: &mut Ui, r: &crate::calib::stats::TestResult| {
                    let text = RichText::new(p_text(r, alpha)).monospace();
                    ui.label(if r.significant(alpha) { text.color(theme::ORANGE).strong() } else { text });
                };
                ui.label(RichText::new(&c.params[k].name).monospace());
                ui.label(
                    RichText::new(f.statistic.map(|v| format!("{v:.3}")).unwrap_or_else(|| "—".into())).monospace(),
                );
                cell(ui, f);
                ui.label(
                    RichText::new(t.statistic.map(|v| format!("{v:.3}")).unwrap_or_else(|| "—".into())).monospace(),
                );
                ui.label(RichText::new(format!("{:.1}", t.df.0)).monospace());
                cell(ui, t);
                let note: Vec<String> = [f.note.clone(), t.note.clone()].into_iter().flatten().collect();
                ui.label(RichText::new(note.join("; ")).small().color(theme::GREY));
                ui.end_row();
            }
        });
    }
}

fn plots(ui: &mut Ui, c: &Comparison) {
    ui.add_space(8.0);
    ui.label(RichText::new("Each session a point; each group's mean ± repeatability (95 %) a bar").strong());
    let colours = [theme::SKY, theme::ORANGE, theme::GREEN, theme::PURPLE, theme::YELLOW];
    let w = (ui.available_width() / 3.0 - 10.0).max(180.0);
    for row in 0..c.params.len().div_ceil(3) {
        ui.horizontal(|ui| {
            for col in 0..3 {
                let i = row * 3 + col;
                let Some(label) = c.params.get(i) else { continue };
                ui.vertical(|ui| {
                    ui.label(RichText::new(format!("{} ({})", label.name, label.unit)).small());
                    Plot::new(("compare_plot", i))
                        .width(w)
                        .height(130.0)
                        .show_axes([false, true])
                        .allow_drag(false)
                        .allow_zoom(false)
                        .allow_scroll(false)
                        .show(ui, |p| {
                            for (g, values) in c.values.iter().enumerate() {
                                let x = g as f64 + 1.0;
                                let colour = colours[g % colours.len()];
                                let n = values.len().max(1) as f64;
                                let pts: PlotPoints = values
                                    .iter()
                                    .enumerate()
                                    .map(|(k, v)| {
                                        [
                                            x + 0.25 * (k as f64 - (n - 1.0) / 2.0) / n,
                                            v.get(i).copied().unwrap_or(f64::NAN),
                                        ]
                                    })
                                    .collect();
                                p.points(Points::new(c.names[g].clone(), pts).radius(3.0).color(colour));
                                let s = c.summaries[g][i];
                                p.line(
                                    Line::new(
                                        format!("{} ± repeatability", c.names[g]),
                                        vec![[x + 0.3, s.mean - s.repeatability], [x + 0.3, s.mean + s.repeatability]],
                                    )
                                    .color(colour)
                                    .width(3.0),
                                );
                                p.line(
                                    Line::new(
                                        format!("{} mean", c.names[g]),
                                        vec![[x + 0.2, s.mean], [x + 0.4, s.mean]],
                                    )
                                    .color(colour)
                                    .width(2.0),
                                );
                            }
                        });
                });
            }
        });
    }
}
