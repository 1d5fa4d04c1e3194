//! The Noise screen: a live run of a still IMU (length, progress, time left) or a recording
//! or bag; per sensor a log–log Allan deviation plot of the three axes with their confidence
//! bands, the −½ and +½ lines and the bias-instability level; the table of IEEE 952
//! coefficients with units; and the exports (Kalibr's imu.yaml, the curves, the report).

use egui::{Color32, ProgressBar, RichText, Ui};
use egui_plot::{FilledArea, GridMark, Legend, Line, LineStyle, MarkerShape, Plot, PlotPoints, Points};

use crate::calib::allan::{AxisNoise, FLICKER_FACTOR};
use crate::calib::noise::SensorNoise;
use crate::io::noise::quoted;
use crate::ui::app::{Action, PlumbApp};
use crate::ui::dialogs::DialogKind;
use crate::ui::theme;

const COLOURS: [Color32; 3] = [theme::AXIS_X, theme::AXIS_Y, theme::AXIS_Z];
const AXES: [&str; 3] = ["x", "y", "z"];

/// "12:03" or "1:02:03".
fn clock(s: f64) -> String {
    let s = s.max(0.0).round() as u64;
    if s >= 3600 {
        format!("{}:{:02}:{:02}", s / 3600, s / 60 % 60, s % 60)
    } else {
        format!("{}:{:02}", s / 60, s % 60)
    }
}

pub fn show(ui: &mut Ui, app: &mut PlumbApp, actions: &mut Vec<Action>) {
    let live = app.is_live();
    let rate = app.sample_rate_hz();
    let Some(s) = app.noise_screen.as_mut() else { return };
    let reading = &mut app.settings.reading;
    egui::ScrollArea::vertical().show(ui, |ui| {
        ui.horizontal(|ui| {
            ui.heading("Noise — the random errors of a still IMU");
            if s.job.is_some() {
                ui.spinner();
            }
            ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
                if ui.button("Close").clicked() {
                    actions.push(Action::CloseNoise);
                }
            });
        });
        ui.label(
            RichText::new(
                "Set the IMU down on something that does not move and leave it: the Allan deviation of each axis gives the white noise (N), the bias instability (B) and the rate random walk (K) that Kalibr, VINS and OpenVINS need. Minutes show N; B and K need hours.",
            )
            .color(theme::GREY),
        );
        ui.add_space(6.0);
        if let Some((csv, info)) = &s.resume_offer {
            ui.horizontal(|ui| {
                ui.label(
                    RichText::new(format!(
                        "An unfinished noise run of {:.0} min from {} was found ({}).",
                        info.target_s / 60.0,
                        info.started.get(..16).unwrap_or(&info.started).replace('T', " "),
                        csv.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default()
                    ))
                    .color(theme::YELLOW),
                );
                if ui.add_enabled(live, egui::Button::new("Resume")).on_disabled_hover_text("needs a live source").clicked() {
                    actions.push(Action::NoiseResume);
                }
                if ui.button("Leave it").clicked() {
                    actions.push(Action::NoiseDiscardResume);
                }
            });
        }
        let recording = s.recording();
        ui.horizontal(|ui| {
            ui.label(RichText::new("Live").strong());
            ui.add_enabled_ui(!recording, |ui| {
                let l = ui.label("measure for");
                ui.add(egui::DragValue::new(&mut s.minutes).range(1.0..=24.0 * 60.0).speed(1.0).suffix(" min"))
                    .labelled_by(l.id);
            });
            if recording {
                if ui.button("Stop the run").clicked() {
                    actions.push(Action::NoiseStop);
                }
            } else if ui
                .add_enabled(live, egui::Button::new("▶ Start the run"))
                .on_disabled_hover_text("choose the simulator or connect a device first")
                .clicked()
            {
                actions.push(Action::NoiseStart);
            }
            if live && !recording {
                let gb = s.minutes * 60.0 * rate * 24.0 / 1e9;
                ui.label(RichText::new(format!("{rate:.0} Hz · about {:.0} MB in memory", gb * 1e3)).color(theme::GREY));
            }
            ui.separator();
            ui.label(RichText::new("File").strong());
            if ui
                .add_enabled(!recording, egui::Button::new("Load a recording or bag…"))
                .on_hover_text("text, MT Manager exports, ROS 1 .bag, ROS 2 .mcap")
                .clicked()
            {
                actions.push(Action::NoiseLoad);
            }
            if ui
                .add_enabled(!recording, egui::Button::new("Load a pair…"))
                .on_hover_text("the accelerometer's file, then the gyroscope's (imu_tk's layout, as plumb noise --gyro)")
                .clicked()
            {
                actions.push(Action::NoiseLoadPair);
            }
            ui.add_enabled_ui(!recording, |ui| super::reading::time_unit(ui, reading));
            ui.add_enabled_ui(!recording, |ui| super::reading::gyro_unit(ui, reading));
        });
        if let Some(run) = &s.run {
            let (done, target) = (run.elapsed_s(), run.info.target_s);
            let text = if run.info.done {
                format!("{} recorded · {} samples at {:.1} Hz · kept in {}", clock(done), run.len(), run.rate_hz(), run.path.display())
            } else {
                format!(
                    "{} of {} · {} left · {} samples at {:.1} Hz · recording to {}",
                    clock(done),
                    clock(target),
                    clock(target - done),
                    run.len(),
                    run.rate_hz(),
                    run.path.display()
                )
            };
            ui.add(ProgressBar::new((done / target.max(1e-9)) as f32).text(text));
        }
        if let Some(st) = &s.status {
            ui.label(RichText::new(st).color(theme::GREY));
        }
        ui.add_space(6.0);
        let Some(r) = &s.report else {
            if s.run.is_none() && s.job.is_none() {
                ui.label("Start a live run or load a still recording to see its Allan deviation.");
            }
            return;
        };
        ui.label(format!(
            "{} — {} samples at {:.2} Hz ({}). Continuous-time coefficients (Kalibr's convention); per sample σ_d = N·√f_s.",
            s.source,
            r.samples,
            r.rate_hz,
            clock(r.duration_s)
        ));
        let w = ui.available_width();
        let n = r.sensors.len().max(1) as f32;
        ui.horizontal(|ui| {
            for sensor in &r.sensors {
                ui.vertical(|ui| {
                    ui.set_width(w / n - 8.0);
                    let name = if sensor.is_gyro() { "Gyroscope" } else { "Accelerometer" };
                    ui.label(RichText::new(format!("{name} — overlapping Allan deviation, {}", sensor.units)).strong());
                    plot(ui, sensor, 300.0);
                });
            }
        });
        ui.label(
            RichText::new(
                "Bands: each point's interval (its independent clusters). Short dashes: the −½ line N/√τ; long dashes: the +½ line K·√(τ/3); dots: the flat level 0.664·B, ◆ where it was read.",
            )
            .small()
            .color(theme::GREY),
        );
        ui.add_space(6.0);
        table(ui, &r.sensors);
        ui.add_space(6.0);
        ui.horizontal(|ui| {
            if ui.button("Kalibr imu.yaml…").on_hover_text("the worst axis of each coefficient, in SI units").clicked() {
                actions.push(Action::NoiseExport(DialogKind::SaveKalibr));
            }
            let l = ui.label("rostopic");
            ui.add(egui::TextEdit::singleline(&mut s.rostopic).desired_width(110.0)).labelled_by(l.id);
            ui.separator();
            if ui.button("Curves as CSV…").clicked() {
                actions.push(Action::NoiseExport(DialogKind::SaveNoiseCsv));
            }
            if ui
                .button("Report (HTML)…")
                .on_hover_text("with the calibration, when there is one")
                .clicked()
            {
                actions.push(Action::NoiseExport(DialogKind::SaveNoiseReport));
            }
        });
        for n in &r.notices {
            let c = if n.starts_with("warning") { theme::WARN } else { theme::GREY };
            ui.label(RichText::new(n).small().color(c));
        }
    });
}

/// 10ⁿ as people write it.
fn pow10(v: f64) -> String {
    let n = v.round() as i32;
    if (v - n as f64).abs() > 1e-6 {
        return String::new();
    }
    match n {
        -3..=-1 => format!("{}", 10f64.powi(n)),
        0..=4 => format!("{}", 10f64.powi(n) as i64),
        _ => format!("1e{n}"),
    }
}

fn log_points(tau: &[f64], v: &[f64]) -> Vec<[f64; 2]> {
    tau.iter().zip(v).filter(|(t, v)| **t > 0.0 && **v > 0.0).map(|(t, v)| [t.log10(), v.log10()]).collect()
}

/// One sensor's log–log plot.
fn plot(ui: &mut Ui, sensor: &SensorNoise, height: f32) {
    let unit = sensor.units.clone();
    Plot::new(format!("adev_{}", sensor.name))
        .height(height)
        .legend(Legend::default().position(egui_plot::Corner::RightTop))
        .x_axis_label("τ, s")
        .y_axis_label(format!("σ(τ), {unit}"))
        .x_axis_formatter(|m: GridMark, _| pow10(m.value))
        .y_axis_formatter(|m: GridMark, _| pow10(m.value))
        .label_formatter(move |h| {
            let (name, p) = match h {
                egui_plot::HoverPosition::NearDataPoint { plot_name, position, .. } => (*plot_name, position),
                egui_plot::HoverPosition::Elsewhere { position } => ("", position),
            };
            Some(format!("{name}\nτ {:.4} s\nσ {:.3e} {unit}", 10f64.powf(p.x), 10f64.powf(p.y)))
        })
        .allow_scroll(false)
        .show(ui, |p| {
            for (i, a) in sensor.axes.iter().enumerate() {
                let c = &a.curve;
                let (band_t, (lo, hi)): (Vec<f64>, (Vec<f64>, Vec<f64>)) = c
                    .tau
                    .iter()
                    .zip(c.lo.iter().zip(&c.hi))
                    .filter(|(t, (l, h))| **t > 0.0 && **l > 0.0 && **h > 0.0)
                    .map(|(t, (l, h))| (t.log10(), (l.log10(), h.log10())))
                    .unzip();
                p.add(FilledArea::new("", &band_t, &lo, &hi).fill_color(COLOURS[i].gamma_multiply(0.18)));
                p.line(Line::new(AXES[i], PlotPoints::from(log_points(&c.tau, &c.adev))).color(COLOURS[i]).width(1.8));
                fitted_lines(p, a, COLOURS[i]);
            }
        });
}

/// The −½ line through N, the +½ line through K and the B level, over the curve's span.
fn fitted_lines(p: &mut egui_plot::PlotUi, a: &AxisNoise, colour: Color32) {
    let (Some(&t0), Some(&t1)) = (a.curve.tau.first(), a.curve.tau.last()) else { return };
    let span = |f: &dyn Fn(f64) -> f64| -> Vec<[f64; 2]> {
        (0..=16).map(|k| t0 * (t1 / t0).powf(k as f64 / 16.0)).map(|t| [t.log10(), f(t).log10()]).collect()
    };
    let faint = colour.gamma_multiply(0.7);
    if let Some(n) = a.n {
        p.line(Line::new("", PlotPoints::from(span(&|t| n / t.sqrt()))).color(faint).style(LineStyle::dashed_dense()));
    }
    if let Some(k) = a.k {
        p.line(
            Line::new("", PlotPoints::from(span(&|t| k * (t / 3.0).sqrt())))
                .color(faint)
                .style(LineStyle::dashed_loose()),
        );
    }
    if let (Some(b), Some(tb)) = (a.b, a.tau_b) {
        let level = (b * FLICKER_FACTOR).log10();
        p.line(
            Line::new("", PlotPoints::from(vec![[t0.log10(), level], [t1.log10(), level]]))
                .color(faint)
                .style(LineStyle::Dotted { spacing: 6.0 }),
        );
        p.points(
            Points::new("", PlotPoints::from(vec![[tb.log10(), level]]))
                .shape(MarkerShape::Diamond)
                .radius(5.0)
                .color(colour),
        );
    }
}

/// The coefficients, per sensor and axis, with units.
fn table(ui: &mut Ui, sensors: &[SensorNoise]) {
    egui::Grid::new("noise_table").num_columns(5).striped(true).spacing([18.0, 4.0]).show(ui, |ui| {
        for h in [
            "sensor",
            "axis",
            "N, white noise (τ = 1 s)",
            "K, rate random walk (τ = 3 s)",
            "B, bias instability (at τ)",
        ] {
            ui.label(RichText::new(h).strong());
        }
        ui.end_row();
        for s in sensors {
            for (i, a) in s.axes.iter().enumerate() {
                ui.label(if i == 0 { s.name.as_str() } else { "" });
                ui.label(RichText::new(AXES[i]).color(COLOURS[i]));
                let not_seen = || RichText::new(format!("not seen (τ up to {:.0} s)", a.tau_max)).color(theme::GREY);
                ui.label(a.n.map(|v| RichText::new(quoted(s, 'N', v)).monospace()).unwrap_or_else(not_seen));
                ui.label(a.k.map(|v| RichText::new(quoted(s, 'K', v)).monospace()).unwrap_or_else(not_seen));
                match (a.b, a.tau_b) {
                    (Some(b), Some(t)) => {
                        ui.label(RichText::new(format!("{} at {t:.1} s", quoted(s, 'B', b))).monospace())
                    }
                    _ => ui.label(not_seen()),
                };
                ui.end_row();
            }
        }
    });
}
