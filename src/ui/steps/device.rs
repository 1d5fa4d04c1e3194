//! The live device on the Source step: where it is, how its lines read, and how it is doing
//! (rate, bad and dropped lines, the last error, the last lines as they arrived).

use egui::{Color32, RichText, Ui};

use crate::source::line::{TimeUnit, UnitsKind};
use crate::source::spec::BAUD_RATES;
use crate::source::xsens::XsensOutput;
use crate::ui::app::{Action, PlumbApp};
use crate::ui::device::DeviceKind;
use crate::ui::theme;

/// Where the device is and how to read it.
pub fn setup(ui: &mut Ui, app: &mut PlumbApp, actions: &mut Vec<Action>) {
    let open = app.device.is_some();
    ui.horizontal_wrapped(|ui| {
        for k in DeviceKind::ALL {
            ui.add_enabled_ui(!open, |ui| ui.radio_value(&mut app.settings.device.kind, k, k.label()));
        }
    });
    ui.add_space(4.0);
    let ports = app.ports.clone();
    let d = &mut app.settings.device;
    ui.add_enabled_ui(!open, |ui| {
        egui::Grid::new("device_where").num_columns(2).spacing([10.0, 6.0]).show(ui, |ui| {
            match d.kind {
                DeviceKind::Serial => {
                    port_rows(ui, &mut d.serial_port, &ports, actions);
                    let l = ui.label("Baud rate");
                    ui.horizontal(|ui| {
                        egui::ComboBox::from_id_salt("baud")
                            .selected_text(d.baud.to_string())
                            .show_ui(ui, |ui| {
                                for b in BAUD_RATES {
                                    ui.selectable_value(&mut d.baud, b, b.to_string());
                                }
                            })
                            .response
                            .labelled_by(l.id);
                        let o = ui.label("or");
                        ui.add(egui::DragValue::new(&mut d.baud).range(50..=4_000_000).speed(100.0))
                            .labelled_by(o.id)
                            .on_hover_text("any rate the board uses, e.g. 250000 or 1000000");
                    });
                    ui.end_row();
                }
                DeviceKind::Udp => {
                    let l = ui.label("Listen on port");
                    ui.add(egui::DragValue::new(&mut d.udp_port).range(1..=65535)).labelled_by(l.id);
                    ui.end_row();
                    ui.label("");
                    ui.checkbox(&mut d.udp_all_interfaces, "all network interfaces (else this computer only)");
                    ui.end_row();
                }
                DeviceKind::Xsens => {
                    port_rows(ui, &mut d.serial_port, &ports, actions);
                    let l = ui.label("Baud rate");
                    egui::ComboBox::from_id_salt("xsens_baud")
                        .selected_text(d.xsens_baud.to_string())
                        .show_ui(ui, |ui| {
                            for b in BAUD_RATES.iter().filter(|b| **b >= 115_200) {
                                ui.selectable_value(&mut d.xsens_baud, *b, b.to_string());
                            }
                        })
                        .response
                        .labelled_by(l.id);
                    ui.end_row();
                    let l = ui.label("Output");
                    ui.horizontal(|ui| {
                        for o in XsensOutput::ALL {
                            ui.radio_value(&mut d.xsens_output, o, o.label()).labelled_by(l.id);
                        }
                    });
                    ui.end_row();
                    if d.xsens_output != XsensOutput::Keep {
                        let l = ui.label("Rate");
                        ui.add(egui::DragValue::new(&mut d.xsens_rate_hz).range(1..=2000).suffix(" Hz"))
                            .labelled_by(l.id)
                            .on_hover_text("asked for; the device answers with the rate it really set");
                        ui.end_row();
                    }
                    if d.xsens_output == XsensOutput::Raw {
                        let l = ui.label("Counts per g");
                        ui.add(egui::DragValue::new(&mut d.counts_per_g).range(1.0..=1.0e7).speed(1.0))
                            .labelled_by(l.id)
                            .on_hover_text("nominal, for the live view: the fit finds the real scale and bias");
                        ui.end_row();
                    }
                }
                DeviceKind::Tcp => {
                    let l = ui.label("Server");
                    ui.add(
                        egui::TextEdit::singleline(&mut d.tcp_addr).hint_text("192.168.1.20:5555").desired_width(220.0),
                    )
                    .labelled_by(l.id);
                    ui.end_row();
                }
                DeviceKind::Replay => {
                    let l = ui.label("File");
                    ui.horizontal(|ui| {
                        ui.add(egui::TextEdit::singleline(&mut d.replay_path).desired_width(220.0)).labelled_by(l.id);
                        if ui.button("Browse…").clicked() {
                            actions.push(Action::BrowseReplay);
                        }
                    });
                    ui.end_row();
                    let l = ui.label("Speed");
                    ui.add(egui::DragValue::new(&mut d.replay_speed).range(0.1..=1000.0).speed(0.5).suffix(" ×"))
                        .labelled_by(l.id);
                    ui.end_row();
                }
            }
            if d.kind == DeviceKind::Xsens {
                // The MTi's binary protocol says its own units and fields.
                ui.label("");
                ui.checkbox(&mut d.record, "Record the stream beside the session");
                ui.end_row();
                return;
            }
            let l = ui.label("Units sent");
            ui.horizontal(|ui| {
                ui.radio_value(&mut d.units, UnitsKind::Mps2, "m/s²").labelled_by(l.id);
                ui.radio_value(&mut d.units, UnitsKind::G, "g");
                ui.radio_value(&mut d.units, UnitsKind::Counts, "raw counts");
            });
            ui.end_row();
            if d.units == UnitsKind::Counts {
                let l = ui.label("Counts per g");
                ui.horizontal(|ui| {
                    ui.add(egui::DragValue::new(&mut d.counts_per_g).range(1.0..=1.0e7).speed(1.0)).labelled_by(l.id);
                    let z = ui.label("zero at");
                    ui.add(egui::DragValue::new(&mut d.counts_zero).speed(1.0)).labelled_by(z.id);
                });
                ui.end_row();
            }
            let l = ui.label("Columns");
            ui.horizontal(|ui| {
                ui.radio_value(&mut d.auto_columns, true, "from the header or count").labelled_by(l.id);
                ui.radio_value(&mut d.auto_columns, false, "set:");
                if !d.auto_columns {
                    let mut has_time = d.time_col.is_some();
                    ui.checkbox(&mut has_time, "time");
                    match (has_time, d.time_col) {
                        (true, None) => d.time_col = Some(0),
                        (false, Some(_)) => d.time_col = None,
                        _ => {}
                    }
                    if let Some(t) = d.time_col.as_mut() {
                        ui.add(egui::DragValue::new(t).range(0..=63));
                    }

                    for (name, c) in ["x", "y", "z"].iter().zip(d.acc_cols.iter_mut()) {
                        let l = ui.label(*name);
                        ui.add(egui::DragValue::new(c).range(0..=63)).labelled_by(l.id);
                    }
                }
            });
            ui.end_row();
            let l = ui.label("Time unit");
            ui.horizontal(|ui| {
                for u in TimeUnit::ALL {
                    ui.radio_value(&mut d.time_unit, u, u.label()).labelled_by(l.id);
                }
            });
            ui.end_row();
            let l = ui.label("Gyroscope");
            ui.horizontal(|ui| {
                use crate::calib::recording::GyroUnits;
                ui.radio_value(&mut d.gyro_units, None, "units from the turns").labelled_by(l.id);
                ui.radio_value(&mut d.gyro_units, Some(GyroUnits::Rad), "rad/s");
                ui.radio_value(&mut d.gyro_units, Some(GyroUnits::Deg), "°/s");
                ui.radio_value(&mut d.gyro_units, Some(GyroUnits::Raw), "counts");
                if d.gyro_units == Some(GyroUnits::Raw) {
                    let l = ui.label("per °/s");
                    ui.add(egui::DragValue::new(&mut d.gyro_counts_per_dps).range(0.0..=100_000.0).speed(0.1))
                        .labelled_by(l.id)
                        .on_hover_text("the datasheet's sensitivity (131 for an MPU-6050 at ±250 °/s): counts become °/s as they arrive; 0 finds the scale from the turns");
                }
            })
            .response
            .on_hover_text("gx, gy, gz in the header, or numbers 5–7 of 7 or more: t, acceleration, gyroscope");
            ui.end_row();
            let l = ui.label("Axis remap");
            ui.horizontal(|ui| {
                ui.add(egui::TextEdit::singleline(&mut d.remap).desired_width(90.0)).labelled_by(l.id);
                ui.label(RichText::new("sensor x,y,z from the device's axes, e.g. y,-x,z").small().color(theme::GREY));
            });
            ui.end_row();
            ui.label("");
            ui.checkbox(&mut d.record, "Record the stream beside the session");
            ui.end_row();
        });
    });
    if let Err(e) = d.line_config() {
        ui.colored_label(theme::BAD, e);
    }
    ui.add_space(6.0);
    ui.horizontal(|ui| {
        if open {
            if ui.button("Disconnect").clicked() {
                actions.push(Action::DisconnectDevice);
            }
        } else if ui
            .add(egui::Button::new(RichText::new("Connect").strong()).min_size(egui::vec2(120.0, 30.0)))
            .clicked()
        {
            actions.push(Action::ConnectDevice);
        }
        if let Some(dev) = &app.device {
            ui.label(RichText::new(dev.spec.to_string()).monospace());
        }
    });
}

/// The serial port's rows: the ports found, and the path typed by hand.
fn port_rows(ui: &mut Ui, port: &mut String, ports: &[(String, String)], actions: &mut Vec<Action>) {
    let l = ui.label("Port");
    ui.horizontal(|ui| {
        let shown = if port.is_empty() { "choose…".to_string() } else { port.clone() };
        egui::ComboBox::from_id_salt("serial_port")
            .selected_text(shown)
            .width(220.0)
            .show_ui(ui, |ui| {
                for (path, name) in ports {
                    let text = if name.is_empty() { path.clone() } else { format!("{path} — {name}") };
                    ui.selectable_value(port, path.clone(), text);
                }
                if ports.is_empty() {
                    ui.label(RichText::new("no ports found").color(theme::GREY));
                }
            })
            .response
            .labelled_by(l.id);
        if ui.button("⟳ Refresh").on_hover_text("List the serial ports again").clicked() {
            actions.push(Action::RefreshPorts);
        }
    });
    ui.end_row();
    let l = ui.label("Path");
    ui.add(egui::TextEdit::singleline(port).hint_text("/dev/ttyUSB0").desired_width(220.0)).labelled_by(l.id);
    ui.end_row();
}

/// How the open device is doing, in one block.
pub fn status(ui: &mut Ui, app: &PlumbApp) {
    let Some(dev) = &app.device else { return };
    let st = &dev.status;
    let (dot, colour, words) = match (st.connected, st.finished) {
        (true, _) => ("●", theme::OK, "connected"),
        (false, true) => ("■", theme::GREY, "ended"),
        (false, false) => ("●", theme::BAD, "disconnected — reconnecting"),
    };
    egui::Frame::group(ui.style()).show(ui, |ui| {
        ui.set_width(ui.available_width());
        ui.horizontal(|ui| {
            ui.label(RichText::new(dot).color(colour));
            ui.label(RichText::new(words).strong().color(colour));
            ui.label(RichText::new(format!("{:.1} Hz", st.rate_hz)).strong());
            if let Some(r) = dev.rate_hz() {
                ui.label(RichText::new(format!("(sample times: {r:.1} Hz)")).color(theme::GREY));
            }
        });
        if let Some(a) = st.listening {
            ui.label(RichText::new(format!("listening on UDP {a}")).small().color(theme::GREY));
        }
        let warn = |n: u64| if n > 0 { theme::ORANGE } else { Color32::PLACEHOLDER };
        if let Some(x) = &st.xsens {
            xsens_status(ui, x, st);
            error_and_recording(ui, dev);
            return;
        }
        if matches!(dev.spec, crate::source::spec::SourceSpec::Xsens { .. }) {
            ui.label(RichText::new("configuring the MTi…").color(theme::GREY));
        }
        let bad = st.line.bad + st.line.too_long;
        ui.horizontal_wrapped(|ui| {
            ui.label(format!("{} lines, {} samples", st.line.lines, st.line.samples));
            ui.label(RichText::new(format!("{bad} bad")).color(warn(bad)));
            ui.label(RichText::new(format!("{} dropped", st.dropped_samples)).color(warn(st.dropped_samples)));
            ui.label(format!("{} reconnects", st.reconnects));
        });
        for w in [dev.time_warning(), dev.breaks_warning(), app.units_hint()].into_iter().flatten() {
            ui.label(RichText::new(w).color(theme::WARN));
        }
        // What the reading of the stream rests on a guess for (the time unit told from its steps).
        for n in &st.line.notices {
            ui.label(RichText::new(format!("notice: {n}")).small().color(theme::WARN));
        }
        error_and_recording(ui, dev);
        ui.add_space(4.0);
        ui.label(RichText::new("Last lines received").small().color(theme::GREY));
        egui::Frame::new().fill(ui.visuals().extreme_bg_color).inner_margin(6.0).show(ui, |ui| {
            ui.set_width(ui.available_width());
            if st.preview.is_empty() {
                ui.label(RichText::new("nothing yet").monospace().color(theme::GREY));
            }
            // One line each, cut at the panel's edge (a wrapped line is justified into gaps).
            for l in &st.preview {
                ui.add(egui::Label::new(RichText::new(l).monospace().size(12.0)).truncate());
            }
        });
    });
}

/// The device's last error, and the file its stream is recorded to.
fn error_and_recording(ui: &mut Ui, dev: &crate::ui::device::Device) {
    let st = &dev.status;
    if let Some(e) = &st.last_error {
        let colour = if st.connected { theme::ORANGE } else { theme::BAD };
        ui.label(RichText::new(format!("last error: {e}")).color(colour));
    }
    if let Some(p) = &dev.record_path {
        ui.label(
            RichText::new(format!("recording to {} ({} samples)", p.display(), st.recorded)).small().color(theme::GREY),
        );
    }
}

/// An MTi's identity, output and counts.
fn xsens_status(ui: &mut Ui, x: &crate::source::xsens::XsensInfo, st: &crate::source::run::Status) {
    let warn = |n: u64| if n > 0 { theme::ORANGE } else { Color32::PLACEHOLDER };
    let or = |v: &Option<String>| v.clone().unwrap_or_else(|| "?".into());
    ui.label(
        RichText::new(format!(
            "{}   device id {}   firmware {}",
            or(&x.product_code),
            or(&x.device_id),
            or(&x.firmware)
        ))
        .strong(),
    );
    ui.label(RichText::new("output in force").small().color(theme::GREY));
    for line in &x.output_by_rate {
        ui.label(RichText::new(format!("  {line}")).small());
    }
    ui.horizontal_wrapped(|ui| {
        ui.label(format!("{} frames", x.frames));
        ui.label(RichText::new(format!("{} bad frames", x.bad_frames)).color(warn(x.bad_frames)));
        ui.label(
            RichText::new(format!("{} dropped", x.dropped_samples + st.dropped_samples))
                .color(warn(x.dropped_samples + st.dropped_samples)),
        );
        ui.label(RichText::new(format!("{} clipped", x.clipped_samples)).color(warn(x.clipped_samples)))
            .on_hover_text("samples the MTi flags as clipped are never averaged into a pose");
        ui.label(format!("{} reconnects", st.reconnects));
    });
    if let (Some(t0), Some(t)) = (x.temp_start_c, x.temp_c) {
        ui.label(format!("temperature {t:.2} °C ({:+.2} °C since connecting)", t - t0));
    }
    if x.clipped_samples > 0 {
        ui.label(RichText::new("clipped samples break the stillness: no pose contains one").small().color(theme::GREY));
    }
    for w in &x.warnings {
        ui.label(RichText::new(w).color(theme::WARN));
    }
}
