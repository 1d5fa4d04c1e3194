//! Step 5 — Results: parameters ± 1σ with units, RMS before/after, warnings in plain
//! words, residuals per pose, the sphere coloured by residual, a pose table where a
//! pose can be excluded (which re-fits at once), export and save.

use egui::{RichText, Ui, vec2};

use super::figure;
use crate::calib::model::PARAM_NAMES;
use crate::io::result_file::mg;
use crate::ui::app::{Action, FitState, PlumbApp};
use crate::ui::sphere::{self, Marker};
use crate::ui::{plots, theme};

pub fn show(ui: &mut Ui, app: &mut PlumbApp, actions: &mut Vec<Action>) {
    let (Some(fit), Some(result)) = (app.fit.clone(), app.result.clone()) else {
        ui.label("No result yet.");
        return;
    };
    let g = app.gravity().value;
    let units = app.units();
    egui::ScrollArea::vertical().show(ui, |ui| {
        ui.horizontal(|ui| {
            ui.heading("5  Results");
            if matches!(app.fit_state, FitState::Running { .. }) {
                ui.spinner();
                ui.label("re-fitting…");
            }
            // The actions on the heading's line: the figures below keep their room.
            ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
                if ui.button("Verify  ▶").clicked() {
                    actions.push(Action::Goto(crate::ui::app::Step::Verify));
                }
                if ui.button("Save session…").clicked() {
                    actions.push(Action::SaveSession);
                }
                if ui
                    .button("Certificate…")
                    .on_hover_text("a calibration certificate (PDF) with U and k, numbered by the lab's register")
                    .clicked()
                {
                    actions.push(Action::OpenCertificate);
                }
                if ui.button("Export report…").clicked() {
                    actions.push(Action::ExportAs(crate::ui::dialogs::DialogKind::SaveReport));
                }
                if app.spec.is_some() && ui.button("✕").on_hover_text("judge against no specification").clicked() {
                    actions.push(Action::ClearSpec);
                }
                if ui
                    .button("Specification…")
                    .on_hover_text("judge each parameter against a device model's specification (TOML), with its U")
                    .clicked()
                {
                    actions.push(Action::ChooseSpec);
                }
                let format = crate::io::export::Format::parse(&app.settings.export_format)
                    .unwrap_or(crate::io::export::Format::Json);
                if ui.button("Export…").on_hover_text("json, yaml, csv, imu_tk, ArduPilot, PX4 or a C header").clicked()
                {
                    actions.push(Action::ExportAs(crate::ui::dialogs::DialogKind::SaveExport(format)));
                }
                egui::ComboBox::from_label("Format").selected_text(app.settings.export_format.clone()).show_ui(
                    ui,
                    |ui| {
                        for (_, name) in crate::io::export::Format::ALL {
                            ui.selectable_value(&mut app.settings.export_format, name.to_string(), name);
                        }
                    },
                );
            });
        });
        if app.certificate.is_some() {
            certificate_panel(ui, app, actions);
        }
        ui.horizontal(|ui| {
            figure(ui, "RMS of ‖f‖ − g before", format!("{:.2} mg", result.fit.rms_before_mg), theme::GREY);
            ui.add_space(24.0);
            figure(ui, "after", format!("{:.3} mg", result.fit.rms_after_mg), theme::OK);
            ui.add_space(24.0);
            figure(ui, "poses", format!("{}", result.poses.len()), ui.visuals().strong_text_color());
            ui.add_space(24.0);
            figure(ui, "fit", format!("{} iterations", fit.solve.iterations), ui.visuals().strong_text_color());
        });
        ui.add_space(6.0);
        ui.columns(2, |cols| {
            let ui = &mut cols[0];
            ui.label(RichText::new("Parameters  (f = (K T)⁻¹ (f_m − b))").strong());
            let big_u = result.accelerometer.uncertainty.as_ref();
            let conformity = result.conformity.as_ref();
            egui::Grid::new("params").num_columns(6).striped(true).spacing([18.0, 4.0]).show(ui, |ui| {
                for h in ["", "value", "± 1σ", "U (k = 2)", "unit"] {
                    ui.label(RichText::new(h).color(theme::GREY));
                }
                if conformity.is_some() {
                    ui.label(RichText::new("verdict").color(theme::GREY));
                }
                ui.end_row();
                let p = fit.params.to_array();
                for i in 0..9 {
                    // Display: misalignments in mrad; m/s² biases in mg.
                    let (k, unit) = crate::io::result_file::acc_shown(i, units, g);
                    ui.label(RichText::new(PARAM_NAMES[i]).monospace());
                    ui.label(RichText::new(format!("{:.6}", p[i] * k)).monospace());
                    let s = fit.sigma[i];
                    ui.label(
                        RichText::new(if s.is_finite() {
                            format!("{:.2e}", s * k)
                        } else {
                            crate::calib::fit::missing_sigma_word(fit.solve.residual_variance).into()
                        })
                        .monospace(),
                    );
                    ui.label(RichText::new(super::expanded_text(big_u, PARAM_NAMES[i], k)).monospace());
                    ui.label(unit);
                    super::verdict_cell(ui, conformity, "accelerometer", PARAM_NAMES[i]);
                    ui.end_row();
                }
            });
            if let Some(sx) = big_u.and_then(|u| u.get("sx")) {
                // What the scales' U rests on beyond the fit: the gravity term above all.
                let beyond: Vec<&str> =
                    sx.budget.iter().skip(1).map(|t| t.name.split(':').next().unwrap_or(&t.name)).collect();
                ui.label(
                    RichText::new(format!(
                        "U = k·u, k = 2 (about 95 %); u combines the fit's 1σ with {}.",
                        if beyond.is_empty() { "nothing else".to_string() } else { beyond.join(", ") }
                    ))
                    .small()
                    .color(theme::GREY),
                )
                .on_hover_text(sx.budget.iter().map(|t| t.name.clone()).collect::<Vec<_>>().join("\n"));
            }
            ui.label(
                RichText::new(format!(
                    "Gravity {}. Biases in mg of this gravity; misalignment signs as in T.",
                    app.gravity().describe()
                ))
                .small()
                .color(theme::GREY),
            );
            if let (Some(m), Some(o)) = (&result.mount, &result.orientations) {
                ui.label(
                    RichText::new(format!(
                        "Mount Q (fixture → sensor, from the list {}): roll {:+.3} ± {:.3}, pitch {:+.3} ± {:.3}, yaw {:+.3} ± {:.3} mrad (1σ) — the vector estimate of the listed poses; the parameters above are the norm estimate.",
                        o.list, m.roll, m.sigma.roll, m.pitch, m.sigma.pitch, m.yaw, m.sigma.yaw
                    ))
                    .small(),
                );
            }
            if let Some(c) = conformity {
                super::conformity_summary(ui, c);
            }
            ui.add_space(6.0);
            if fit.warnings.is_empty() {
                ui.label(RichText::new("✓ every parameter is well determined by these poses").color(theme::OK));
            }
            for w in &fit.warnings {
                ui.label(RichText::new(format!("⚠ {w}")).color(theme::WARN));
            }
            ui.add_space(6.0);
            ui.label(RichText::new("‖f‖ − g per pose, before and after calibration").strong());
            let before: Vec<f64> = app.fit_before_mps2.iter().map(|v| mg(*v, g)).collect();
            let after: Vec<f64> = fit.norm_errors_mps2.iter().map(|v| mg(*v, g)).collect();
            plots::residuals(ui, "residuals_before", "before", &before, theme::GREY, 140.0);
            plots::residuals(ui, "residuals_after", "after", &after, theme::ORANGE, 140.0);
            if let Some(g) = &result.gyroscope {
                ui.add_space(10.0);
                super::gyro::show(ui, g, result.conformity.as_ref());
                super::gyro::turns(ui, app, g, actions);
            }

            let ui = &mut cols[1];
            let max_mg = after.iter().fold(0.0f64, |a, b| a.max(b.abs())).max(1e-6);
            let kept: Vec<usize> = (0..app.poses.len()).filter(|i| !app.poses[*i].excluded).collect();
            let markers: Vec<([f64; 3], Marker)> = kept
                .iter()
                .enumerate()
                .map(|(k, &i)| {
                    (
                        crate::calib::plan::normalize(fit.params.apply(app.poses[i].mean)),
                        Marker::Pose(theme::residual_colour(after.get(k).copied().unwrap_or(0.0).abs(), max_mg)),
                    )
                })
                .collect();
            sphere::show(
                ui,
                &mut app.results_view,
                &sphere::Scene {
                    arrow_up: None,
                    markers: &markers,
                    title: "Poses coloured by |‖f‖ − g|  (blue 0 → yellow max)",
                    legend: false,
                },
                vec2(ui.available_width(), 330.0),
            );
            ui.label(RichText::new(format!("colour scale 0 … {max_mg:.3} mg")).small().color(theme::GREY));
            ui.add_space(6.0);
            ui.label(RichText::new("Poses — untick to leave one out (re-fits at once)").strong());
            egui::ScrollArea::vertical().id_salt("pose_table").max_height(ui.available_height().max(200.0)).show(
                ui,
                |ui| {
                    egui::Grid::new("pose_table_grid").num_columns(3).striped(true).show(ui, |ui| {
                        for h in ["use", "mean reading", "‖f‖ − g"] {
                            ui.label(RichText::new(h).color(theme::GREY));
                        }
                        ui.end_row();
                        let mut k = 0;
                        for (i, p) in app.poses.iter().enumerate() {
                            let mut used = !p.excluded;
                            if ui.checkbox(&mut used, format!("use pose {}", i + 1)).changed() {
                                actions.push(Action::ToggleExclude(i));
                            }
                            ui.label(
                                RichText::new(format!("({:+.3}, {:+.3}, {:+.3})", p.mean[0], p.mean[1], p.mean[2]))
                                    .monospace(),
                            );
                            if p.excluded {
                                ui.label(RichText::new("excluded").color(theme::GREY));
                            } else {
                                ui.label(
                                    RichText::new(format!("{:+.3} mg", after.get(k).copied().unwrap_or(f64::NAN)))
                                        .monospace(),
                                );
                                k += 1;
                            }
                            ui.end_row();
                        }
                    });
                },
            );
        });
        if let Some(m) = &result.magnetometer {
            super::mag::results_section(ui, app, m);
        }
    });
}

/// The certificate panel: the lab's settings, the customer, an amendment and its reason,
/// and what the last issue said.
fn certificate_panel(ui: &mut Ui, app: &mut PlumbApp, actions: &mut Vec<Action>) {
    let lab = app.settings.lab_path();
    let lab_name = lab.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let Some(form) = app.certificate.as_mut() else { return };
    egui::Frame::group(ui.style()).show(ui, |ui| {
        ui.horizontal(|ui| {
            ui.label(RichText::new("Calibration certificate").strong());
            ui.label(
                RichText::new("PDF with every triad's values, U (k = 2) and budget; numbered by the lab's register")
                    .small()
                    .color(theme::GREY),
            );
            ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
                if ui.button("Close").clicked() {
                    actions.push(Action::CloseCertificate);
                }
            });
        });
        egui::Grid::new("certificate_form").num_columns(2).spacing([12.0, 6.0]).show(ui, |ui| {
            ui.label("Lab settings");
            ui.horizontal(|ui| {
                let found = form.lab_found;
                ui.label(
                    RichText::new(if found { lab_name.clone() } else { format!("{lab_name} (not found)") })
                        .monospace()
                        .color(if found { ui.visuals().text_color() } else { theme::WARN }),
                )
                .on_hover_text("name, address, accreditation, logo (PNG), prefix, traceability, [signatory]");
                if ui.button("Choose…").clicked() {
                    actions.push(Action::ChooseLab);
                }
            });
            ui.end_row();
            ui.label("Customer");
            ui.add(
                egui::TextEdit::singleline(&mut app.settings.customer).hint_text("name; address").desired_width(360.0),
            );
            ui.end_row();
            ui.label("");
            ui.horizontal(|ui| {
                ui.checkbox(&mut form.amend, "amends this result's certificate");
                if form.amend {
                    ui.add(egui::TextEdit::singleline(&mut form.reason).hint_text("why").desired_width(220.0));
                }
            });
            ui.end_row();
        });
        ui.horizontal(|ui| {
            let ready = !app.settings.customer.trim().is_empty() && form.issuing.is_none();
            if ui.add_enabled(ready, egui::Button::new("Issue certificate…")).clicked() {
                actions.push(Action::IssueCertificate);
            }
            if form.issuing.is_some() {
                ui.spinner();
                ui.label("issuing…");
            } else if app.settings.customer.trim().is_empty() {
                ui.label(RichText::new("a certificate names its customer").small().color(theme::GREY));
            }
            match &form.said {
                Some(Ok(t)) => {
                    ui.label(RichText::new(format!("✓ {t}")).color(theme::OK));
                }
                Some(Err(e)) => {
                    ui.label(RichText::new(format!("⚠ {e}")).color(theme::BAD));
                }
                None => {}
            }
        });
    });
    ui.add_space(4.0);
}
