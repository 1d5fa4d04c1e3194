//! Step 1 — Source: simulator or recording, units, local gravity, device and session details.

use egui::{RichText, Ui};

use super::{number_field, text_field};
use crate::ui::app::{Action, GravityMode, PlumbApp, SourceKind, UnitsChoice};
use crate::ui::{plots, sphere, theme};

pub fn show(ui: &mut Ui, app: &mut PlumbApp, actions: &mut Vec<Action>) {
    egui::ScrollArea::vertical().show(ui, |ui| {
        ui.heading("1  Source");
        ui.label(
            RichText::new("Where the accelerometer samples come from, and what the result should record.")
                .color(theme::GREY),
        );
        ui.add_space(10.0);
        ui.columns(2, |cols| {
            let ui = &mut cols[0];
            ui.label(RichText::new("Samples").strong());
            ui.horizontal(|ui| {
                if ui
                    .selectable_label(app.settings.source == SourceKind::Simulator, "Simulator (virtual hand)")
                    .clicked()
                {
                    actions.push(Action::ChooseSource(SourceKind::Simulator));
                }
                if ui.selectable_label(app.settings.source == SourceKind::Recording, "Recording file").clicked() {
                    actions.push(Action::ChooseSource(SourceKind::Recording));
                }
                if ui.selectable_label(app.settings.source == SourceKind::Device, "Live device").clicked() {
                    actions.push(Action::ChooseSource(SourceKind::Device));
                }
            });
            ui.add_space(6.0);
            match app.settings.source {
                SourceKind::Simulator => {
                    ui.checkbox(&mut app.settings.sim_follows, "Virtual hand follows the guidance by itself");
                    ui.label(
                        RichText::new("Off: drag the small sphere on the right to turn the simulated IMU.")
                            .small()
                            .color(theme::GREY),
                    );
                    ui.horizontal(|ui| {
                        let l = ui.label("Seed");
                        ui.add(egui::DragValue::new(&mut app.settings.sim_seed).range(0..=u64::MAX)).labelled_by(l.id);
                    });
                    ui.add_space(8.0);
                    if ui
                        .add(
                            egui::Button::new(RichText::new("Next: still check  ▶").strong())
                                .min_size(egui::vec2(200.0, 34.0)),
                        )
                        .clicked()
                    {
                        actions.push(Action::StartStillCheck);
                    }
                }
                SourceKind::Device => {
                    super::device::setup(ui, app, actions);
                    ui.add_space(8.0);
                    let ready = app.device.as_ref().is_some_and(|d| d.status.connected) && !app.buffer.is_empty();
                    let next = ui.add_enabled(
                        ready,
                        egui::Button::new(RichText::new("Next: still check  ▶").strong())
                            .min_size(egui::vec2(200.0, 34.0)),
                    );
                    if next.clicked() {
                        actions.push(Action::StartStillCheck);
                    }
                }
                SourceKind::Recording => {
                    ui.horizontal(|ui| {
                        if ui.button("Open recording…").clicked() {
                            actions.push(Action::OpenRecording);
                        }
                        ui.label(RichText::new("or drop a file onto the window").color(theme::GREY));
                    });
                    if let Some(last) = app.settings.last_recording.clone()
                        && app.analysis.is_none()
                        && app.analysing.is_none()
                    {
                        let name = last.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
                        if ui.button(format!("Reopen {name}")).on_hover_text(last.display().to_string()).clicked() {
                            actions.push(Action::LoadRecording(last));
                        }
                    }
                    ui.horizontal(|ui| {
                        let l = ui.label("Units");
                        egui::ComboBox::from_id_salt("units")
                            .selected_text(match app.settings.units {
                                UnitsChoice::Auto => "guess from magnitude",
                                UnitsChoice::Mps2 => "m/s²",
                                UnitsChoice::G => "g",
                                UnitsChoice::Raw => "raw counts",
                            })
                            .show_ui(ui, |ui| {
                                ui.selectable_value(&mut app.settings.units, UnitsChoice::Auto, "guess from magnitude");
                                ui.selectable_value(&mut app.settings.units, UnitsChoice::Mps2, "m/s²");
                                ui.selectable_value(&mut app.settings.units, UnitsChoice::G, "g");
                                ui.selectable_value(&mut app.settings.units, UnitsChoice::Raw, "raw counts");
                            })
                            .response
                            .labelled_by(l.id);
                    });
                    super::reading::time_unit(ui, &mut app.settings.reading);
                    if let Some((_, f, stage)) = app.analysing {
                        ui.add(egui::ProgressBar::new(f).text(format!("analysing: {stage}")).show_percentage());
                    }
                    if let (Some(e), None) = (&app.analysis_error, &app.analysing) {
                        // The file is named above: its path is not said again.
                        let shown = app
                            .settings
                            .last_recording
                            .as_ref()
                            .and_then(|p| e.strip_prefix(&format!("{}: ", p.display())))
                            .unwrap_or(e);
                        let read = app.reading.as_deref().filter(|_| app.analysis.is_none()).map(|r| {
                            format!("Read: {} rows, {:.1} s at {:.2} Hz. ", r.rows, r.duration_s, r.rate_hz)
                        });
                        // A left-aligned layout: the column's justified one would stretch the words.
                        ui.with_layout(egui::Layout::top_down(egui::Align::LEFT), |ui| {
                            ui.label(
                                RichText::new(format!("{}No calibration: {shown}", read.unwrap_or_default()))
                                    .color(theme::BAD),
                            );
                        });
                    }
                    if let Some(a) = &app.analysis {
                        ui.label(format!(
                            "{} — {} samples, {:.1} s at {:.2} Hz, {} static intervals",
                            a.path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default(),
                            a.recording.len(),
                            a.recording.duration_s(),
                            a.recording.rate_hz,
                            a.calibration.intervals.len()
                        ));
                        ui.horizontal(|ui| {
                            if ui.button("Results  ▶").clicked() {
                                actions.push(Action::Goto(crate::ui::app::Step::Results));
                            }
                        });
                    }
                }
            }
            ui.add_space(14.0);
            ui.collapsing("Capture settings", |ui| {
                let c = &mut app.settings.capture;
                egui::Grid::new("capture_settings").num_columns(2).spacing([10.0, 6.0]).show(ui, |ui| {
                    number_field(ui, "Target tolerance", &mut c.tolerance_deg, 2.0..=30.0, 0.5, "°");
                    ui.end_row();
                    number_field(ui, "Capture duration", &mut c.capture_s, 0.5..=20.0, 0.1, " s");
                    ui.end_row();
                    number_field(ui, "Minimum separation", &mut c.min_separation_deg, 0.0..=30.0, 0.5, "°");
                    ui.end_row();
                    number_field(ui, "Stillness threshold", &mut c.still_k, 1.5..=50.0, 0.1, " × noise");
                    ui.end_row();
                    number_field(
                        ui,
                        "Still check",
                        &mut app.settings.still_check_s,
                        2.0..=crate::ui::app::KEEP_S - 1.0,
                        0.5,
                        " s",
                    );
                    ui.end_row();
                });
                ui.horizontal(|ui| {
                    use crate::calib::capture::CaptureMode;
                    ui.label("Capture");
                    ui.radio_value(&mut c.mode, CaptureMode::Guided, "guided")
                        .on_hover_text("towards Plumb's targets, one after the other: by hand");
                    ui.radio_value(&mut c.mode, CaptureMode::Free, "free").on_hover_text(
                        "every still interval far enough from the poses so far, with no targets: a robot, a fixture, a replayed recording",
                    );
                });
                ui.horizontal(|ui| {
                    ui.label("Pose list").on_hover_text(
                        "known orientations (a robot's program, a fixture's faces): the targets in the list's order; a CSV file of ux,uy,uz or roll,pitch rows can be typed too",
                    );
                    let shown = if app.settings.pose_list.is_empty() { "none (30 targets)".to_string() } else { app.settings.pose_list.clone() };
                    egui::ComboBox::from_id_salt("pose_list").selected_text(shown).show_ui(ui, |ui| {
                        ui.selectable_value(&mut app.settings.pose_list, String::new(), "none (30 targets)");
                        for name in crate::calib::orientations::BUILT_IN {
                            ui.selectable_value(&mut app.settings.pose_list, name.to_string(), name);
                        }
                    });
                    ui.add(egui::TextEdit::singleline(&mut app.settings.pose_list).hint_text("or a CSV file").desired_width(160.0));
                });
                ui.checkbox(
                    &mut c.auto_capture,
                    if c.mode == crate::calib::capture::CaptureMode::Free {
                        "Auto-capture every still interval"
                    } else {
                        "Auto-capture when on target and still"
                    },
                );
                ui.checkbox(&mut app.settings.smooth_live_view, "Smooth live view (15 frames a second; more CPU)")
                    .on_hover_text("off: 10 frames a second while the IMU moves and 3 while it is still, which a software renderer can afford");
                ui.horizontal(|ui| {
                    ui.label("Next target");
                    ui.radio_value(&mut c.order, crate::calib::capture::TargetOrder::Informative, "most informative");
                    ui.radio_value(&mut c.order, crate::calib::capture::TargetOrder::Nearest, "nearest first");
                });
            });
            ui.add_space(10.0);
            ui.label(RichText::new("Local gravity").strong());
            ui.horizontal(|ui| {
                ui.radio_value(&mut app.settings.gravity_mode, GravityMode::Standard, "standard 9.80665");
                ui.radio_value(&mut app.settings.gravity_mode, GravityMode::Value, "value");
                ui.radio_value(&mut app.settings.gravity_mode, GravityMode::Latitude, "latitude + height (WGS84)");
            });
            match app.settings.gravity_mode {
                GravityMode::Standard => {}
                GravityMode::Value => {
                    ui.horizontal(|ui| {
                        number_field(ui, "g", &mut app.settings.gravity_mps2, 9.7..=9.9, 0.0001, " m/s²");
                        // A measured g's standard uncertainty (0: none stated: the rounding of
                        // its last digit is taken), for the scales' U.
                        let l = ui.label("± u");
                        ui.add(
                            egui::DragValue::new(&mut app.settings.gravity_u_mps2)
                                .range(0.0..=0.01)
                                .speed(1e-6)
                                .max_decimals(6)
                                .suffix(" m/s²"),
                        )
                        .labelled_by(l.id)
                        .on_hover_text("the measured value's standard uncertainty (1σ); 0 when none is stated");
                    });
                }
                GravityMode::Latitude => {
                    ui.horizontal(|ui| {
                        number_field(ui, "Latitude", &mut app.settings.latitude_deg, -90.0..=90.0, 0.01, "°");
                        number_field(ui, "Height", &mut app.settings.height_m, -500.0..=10000.0, 1.0, " m");
                    });
                }
            }
            ui.label(RichText::new(app.gravity().describe()).color(theme::GREY));
            ui.add_space(10.0);
            field_settings(ui, app);
            if app.device.is_some() {
                ui.add_space(10.0);
                ui.label(RichText::new("Last 10 s from the device").strong());
                plots::live(ui, &app.buffer, app.stale.as_ref(), 10.0, &[], "m/s²", 230.0);
            }

            let ui = &mut cols[1];
            ui.label(RichText::new("Device and session").strong());
            egui::Grid::new("meta").num_columns(2).spacing([10.0, 6.0]).show(ui, |ui| {
                let m = &mut app.settings.metadata;
                for (label, value) in [
                    ("Device", &mut m.device),
                    ("Serial", &mut m.serial),
                    ("Operator", &mut m.operator),
                    ("Procedure", &mut m.procedure),
                    ("Notes", &mut m.notes),
                ] {
                    text_field(ui, label, value);
                    ui.end_row();
                }
            });
            ui.label(
                RichText::new("Procedure: e.g. hand or robot — used to group sessions when comparing.")
                    .small()
                    .color(theme::GREY),
            );
            ui.add_space(10.0);
            ui.label(
                RichText::new(format!("Sessions are autosaved to {}", app.settings.sessions_dir().display()))
                    .small()
                    .color(theme::GREY),
            );
            if app.settings.source == SourceKind::Recording {
                ui.add_space(10.0);
                super::reading::show(ui, app, actions);
            }
            if app.device.is_some() {
                ui.add_space(10.0);
                ui.label(RichText::new("The device").strong());
                super::device::status(ui, app);
            }
            if app.settings.source == SourceKind::Simulator && !app.settings.sim_follows {
                let up = app.live_up();
                let mut view = app.view;
                let resp = sphere::show(
                    ui,
                    &mut view,
                    &sphere::Scene { arrow_up: up, markers: &[], title: "Turn the simulated IMU", legend: false },
                    egui::vec2(320.0, 300.0),
                );
                if resp.dragged()
                    && let Some(u) = up
                {
                    actions.push(Action::SetSimDirection(super::capture::turned(u, resp.drag_delta())));
                }
            }
        });
        if let (Some(a), crate::ui::app::SourceKind::Recording) = (&app.analysis, app.settings.source) {
            ui.add_space(10.0);
            ui.label(RichText::new("The recording, with the static intervals found (shaded)").strong());
            let spans: Vec<(f64, f64)> = a.calibration.intervals.iter().map(|i| (i.t_start, i.t_end)).collect();
            plots::recording(ui, &a.recording, &spans, (ui.available_height() - 10.0).max(260.0));
        }
    });
}

/// The Earth's field the magnetometer is checked against and scaled to: the World Magnetic
/// Model at the place and date, a value measured on site, or unknown.
fn field_settings(ui: &mut Ui, app: &mut PlumbApp) {
    use crate::ui::app::FieldMode;
    ui.label(RichText::new("Expected magnetic field").strong());
    let s = &mut app.settings;
    ui.horizontal(|ui| {
        ui.radio_value(&mut s.field.mode, FieldMode::Unknown, "unknown");
        ui.radio_value(&mut s.field.mode, FieldMode::Value, "value");
        ui.radio_value(&mut s.field.mode, FieldMode::Model, "World Magnetic Model at the place");
    });
    match s.field.mode {
        FieldMode::Unknown => {}
        FieldMode::Value => {
            ui.horizontal(|ui| number_field(ui, "F", &mut s.field.value_ut, 0.1..=100.0, 0.01, " µT"));
        }
        FieldMode::Model => {
            ui.horizontal(|ui| {
                number_field(ui, "Latitude", &mut s.latitude_deg, -90.0..=90.0, 0.01, "°");
                number_field(ui, "Longitude", &mut s.field.longitude_deg, -180.0..=180.0, 0.01, "° E");
                number_field(ui, "Height", &mut s.height_m, -500.0..=10000.0, 1.0, " m");
            });
            ui.horizontal(|ui| {
                let l = ui.label("Date");
                ui.add(
                    egui::TextEdit::singleline(&mut s.field.date).hint_text("today (YYYY-MM-DD)").desired_width(110.0),
                )
                .labelled_by(l.id);
            });
        }
    }
    let (text, colour) = match s.expected_field() {
        Ok(Some(e)) => (
            format!(
                "F = {:.2} µT{} ({})",
                e.f_ut,
                e.inclination_deg.map(|i| format!(", inclination {i:.2}°")).unwrap_or_default(),
                e.source
            ),
            theme::GREY,
        ),
        Ok(None) => (
            "unknown: the calibrated field is in µT when the input states its unit, else in units of the fitted radius"
                .into(),
            theme::GREY,
        ),
        Err(e) => (format!("⚠ {e}"), theme::WARN),
    };
    ui.label(RichText::new(text).color(colour));
}
