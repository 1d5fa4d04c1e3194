//! Step 3 — Capture: the sphere with the live gravity arrow and the targets, the
//! guidance in words, the stillness meter, the capture controls, the pose list and
//! the last 10 s of the signal.

use egui::{Align2, FontId, RichText, Sense, Stroke, Ui, vec2};

use crate::calib::capture::TargetState;
use crate::calib::plan::angle_deg;
use crate::ui::app::{Action, MIN_POSES_FOR_FIT, PlumbApp};
use crate::ui::sphere::{self, Marker};
use crate::ui::{plots, theme};

pub fn show(ui: &mut Ui, app: &mut PlumbApp, actions: &mut Vec<Action>) {
    let free = app.settings.capture.mode == crate::calib::capture::CaptureMode::Free;
    let states = app.target_states();
    // A pose list's directions are the fixture's: drawn in the sensor frame through the
    // mount Q once a fit has estimated it (before that, Q is taken as the identity).
    let q = app.pose_list.as_ref().and(app.result.as_ref()).and_then(|r| r.mount.as_ref()).map(|m| m.matrix);
    let in_sensor_frame = |t: [f64; 3]| match q {
        Some(q) => std::array::from_fn(|r| q[r][0] * t[0] + q[r][1] * t[1] + q[r][2] * t[2]),
        None => t,
    };
    let mut markers: Vec<([f64; 3], Marker)> = app
        .targets
        .iter()
        .map(|t| in_sensor_frame(*t))
        .zip(&states)
        .enumerate()
        .map(|(i, (t, s))| {
            let m = if app.next.as_ref().is_some_and(|n| n.index == i) {
                Marker::Next
            } else {
                match s {
                    TargetState::Pending => Marker::Pending,
                    TargetState::Captured => Marker::CoveredTarget,
                    TargetState::Skipped => Marker::Skipped,
                }
            };
            (t, m)
        })
        // Free capture follows no targets: only the emptiest region's ring is drawn.
        .filter(|(_, m)| !free || matches!(m, Marker::Next))
        .collect();
    markers.extend(app.poses.iter().map(|p| (p.direction(), Marker::Pose(theme::CAPTURED))));
    let plot_h = 210.0;
    let avail = ui.available_size();
    let top_h = (avail.y - plot_h - 30.0).max(360.0);
    let side_w = 400.0f32.min(avail.x * 0.42);
    ui.horizontal_top(|ui| {
        let sphere_size = vec2((avail.x - side_w - 12.0).max(300.0), top_h);
        let up = app.live_up();
        if let (Some(next), Some(u)) = (&app.next, up) {
            let t = app.targets[next.index];
            app.view.follow(crate::calib::plan::normalize([t[0] + u[0], t[1] + u[1], t[2] + u[2]]));
        }
        let title = "Gravity in the sensor frame";
        let resp = if app.capture_shows_field && !app.mag_log.is_empty() {
            field_coverage(ui, app, sphere_size)
        } else {
            sphere::show(
                ui,
                &mut app.view,
                &sphere::Scene { arrow_up: up, markers: &markers, title, legend: true },
                sphere_size,
            )
        };
        // Shift+drag turns the simulated IMU when the virtual hand does not follow by itself.
        if resp.dragged()
            && ui.input(|i| i.modifiers.shift)
            && app.sim.is_some()
            && !app.settings.sim_follows
            && let Some(u) = up
        {
            actions.push(Action::SetSimDirection(turned(u, resp.drag_delta())));
        }
        ui.allocate_ui_with_layout(vec2(side_w, top_h), egui::Layout::top_down(egui::Align::Min), |ui| {
            ui.set_width(side_w);
            side(ui, app, actions)
        });
    });
    ui.add_space(4.0);
    let spans: Vec<(f64, f64)> = app.poses.iter().map(|p| (p.t_start, p.t_end)).collect();
    let now = app.buffer.last_time().unwrap_or(0.0);
    if !app.has_live_gyro() {
        ui.label(RichText::new("Last 10 s  (captured intervals shaded)").color(theme::GREY));
        plots::live(ui, &app.buffer, app.stale.as_ref(), 10.0, &spans, app.units().label(), plot_h);
        return;
    }
    // With a gyroscope: the rate of turn beside the acceleration, on the same 10 s.
    let (unit, scale) = match app.gyro_log.units {
        Some(crate::calib::recording::GyroUnits::Rad) => ("°/s", 180.0 / std::f64::consts::PI),
        Some(u) => (u.label(), 1.0),
        None => ("input units", 1.0),
    };
    let w = ui.available_width();
    ui.horizontal_top(|ui| {
        ui.vertical(|ui| {
            ui.set_width(w * 0.6 - 6.0);
            ui.label(RichText::new("Last 10 s  (captured intervals shaded)").color(theme::GREY));
            plots::live(ui, &app.buffer, app.stale.as_ref(), 10.0, &spans, app.units().label(), plot_h);
        });
        ui.vertical(|ui| {
            ui.set_width(w * 0.4 - 6.0);
            // One line, as the plot beside it has: a wrapped title would push the axis off a
            // 720-pixel screen.
            ui.add(
                egui::Label::new(
                    RichText::new("Rate of turn — the turns between poses calibrate the gyroscope").color(theme::GREY),
                )
                .truncate(),
            );
            plots::rate_of_turn(ui, &app.gyro_log, now, 10.0, unit, scale, plot_h);
        });
    });
}

fn side(ui: &mut Ui, app: &PlumbApp, actions: &mut Vec<Action>) {
    let total = app.targets.len();
    let n = app.poses.len();
    let free = app.settings.capture.mode == crate::calib::capture::CaptureMode::Free;
    if free {
        ui.label(RichText::new(format!("Free capture — {n} poses")).size(22.0).strong());
    } else {
        ui.label(RichText::new(format!("Pose {} of {total}", (n + 1).min(total))).size(22.0).strong());
    }
    ui.add(
        egui::ProgressBar::new((n as f32 / total as f32).min(1.0))
            .text(if free {
                format!("{n} captured · a session aims at {total}")
            } else {
                format!("{n} / {total} captured")
            })
            .desired_width(ui.available_width()),
    );
    if !app.mag_log.is_empty() {
        ui.horizontal(|ui| {
            ui.label(RichText::new("Sphere shows").color(theme::GREY));
            if ui.selectable_label(!app.capture_shows_field, "gravity").clicked() {
                actions.push(Action::CaptureShowsField(false));
            }
            if ui
                .selectable_label(app.capture_shows_field, "field coverage")
                .on_hover_text("the magnetometer's directions so far, in MotionCal's 100 regions")
                .clicked()
            {
                actions.push(Action::CaptureShowsField(true));
            }
        });
    }
    ui.add_space(8.0);
    if let Some(why) = app.device_down() {
        egui::Frame::new().fill(theme::BAD.gamma_multiply(0.25)).inner_margin(8.0).corner_radius(4.0).show(ui, |ui| {
            ui.set_width(ui.available_width());
            let ended = app.device.as_ref().is_some_and(|d| d.status.finished);
            ui.label(RichText::new(if ended { "Stream ended" } else { "Disconnected" }).size(17.0).strong());
            ui.label(format!("{why}."));
            ui.label(if ended {
                format!("{}: fit them, or connect another source.", crate::ui::app::poses_kept(n))
            } else {
                format!("Reconnecting by itself; {}.", crate::ui::app::poses_kept(n))
            });
        });
        ui.add_space(6.0);
    }
    let up = app.live_up();
    match (&app.next, up) {
        (Some(next), Some(_)) if app.settings.capture.mode == crate::calib::capture::CaptureMode::Free => {
            ui.label(RichText::new("Hold each orientation still; each is taken by itself").size(17.0));
            let hint = match &app.pose_list {
                Some(_) => format!("next: {}", next.reason.trim_start_matches("is ")),
                None => format!("still empty: around the ringed direction, {}", next.reason),
            };
            ui.label(RichText::new(hint).color(theme::GREY));
        }
        (Some(next), Some(up)) => {
            let to_go = angle_deg(up, app.targets[next.index]);
            let on = to_go <= app.settings.capture.tolerance_deg;
            let text = if on {
                "On target — hold still".to_string()
            } else {
                format!("Tilt until the arrow reaches the highlighted target — {to_go:.0}° to go")
            };
            ui.label(RichText::new(text).size(17.0).color(if on {
                theme::OK
            } else {
                ui.visuals().strong_text_color()
            }));
            ui.label(RichText::new(format!("chosen because it {}", next.reason)).color(theme::GREY));
        }
        (None, _) if n >= MIN_POSES_FOR_FIT => {
            ui.label(RichText::new("All targets done: fit the calibration").size(17.0));
        }
        _ => {
            ui.label(RichText::new("Waiting for samples…").size(17.0));
        }
    }
    ui.add_space(8.0);
    stillness_meter(ui, app);
    ui.label(
        RichText::new(
            if app.settings.capture.auto_capture
                && app.settings.capture.mode == crate::calib::capture::CaptureMode::Free
            {
                format!(
                    "Free capture: every still {:.1} s at least {:.0}° from the poses so far is taken",
                    app.settings.capture.capture_s, app.settings.capture.min_separation_deg
                )
            } else if app.settings.capture.auto_capture {
                format!(
                    "Auto-capture: hold still {:.1} s within {:.0}° of the target",
                    app.settings.capture.capture_s, app.settings.capture.tolerance_deg
                )
            } else {
                "Auto-capture is off: press Space to capture".into()
            },
        )
        .small()
        .color(theme::GREY),
    );
    if let Some(r) = &app.last_refusal {
        ui.label(RichText::new(r).color(theme::WARN));
    }
    if let Some(h) = app.units_hint() {
        ui.label(RichText::new(h).color(theme::WARN));
    }
    if let Some((now, drift)) = app.temperature() {
        // A MEMS bias moves with temperature: a warm-up still under way shows here.
        let colour = if drift.abs() > 2.0 { theme::WARN } else { theme::GREY };
        ui.label(RichText::new(format!("IMU temperature {now:.2} °C ({drift:+.2} °C since connecting)")).color(colour));
    }
    if let Some(x) = app.device.as_ref().and_then(|d| d.status.xsens.as_ref()).filter(|x| x.clipped_samples > 0) {
        ui.label(
            RichText::new(format!(
                "{} samples flagged as clipped by the MTi: none is averaged into a pose",
                x.clipped_samples
            ))
            .small()
            .color(theme::ORANGE),
        );
    }
    ui.add_space(6.0);
    ui.horizontal(|ui| {
        let b = |t: &str, k: &str| egui::Button::new(RichText::new(format!("{t}\n{k}"))).min_size(vec2(118.0, 44.0));
        if ui.add(b("Capture now", "Space")).clicked() {
            actions.push(Action::CaptureNow);
        }
        if !free && ui.add_enabled(app.next.is_some(), b("Skip target", "S")).clicked() {
            actions.push(Action::SkipTarget);
        }
        if ui.add_enabled(n > 0, b("Undo last", "Ctrl+Z")).clicked() {
            actions.push(Action::Undo);
        }
    });
    let fit_label = if n >= total { "Fit now  (F)".to_string() } else { format!("Fit now with {n} poses  (F)") };
    let fit =
        ui.add_enabled(n >= MIN_POSES_FOR_FIT, egui::Button::new(fit_label).min_size(vec2(ui.available_width(), 30.0)));
    let fit = if n < total {
        fit.on_hover_text("fewer than 30 poses: coverage is incomplete and the result may be weak")
    } else {
        fit
    };
    if fit.clicked() {
        actions.push(Action::StartFit);
    }
    ui.add_space(6.0);
    ui.label(
        RichText::new(format!(
            "Captured poses — mean reading ({}), {:.1} s each",
            app.units().label(),
            app.settings.capture.capture_s
        ))
        .color(theme::GREY),
    );
    egui::ScrollArea::vertical().id_salt("pose_list").show(ui, |ui| {
        for (i, p) in app.poses.iter().enumerate().rev() {
            ui.horizontal(|ui| {
                ui.label(
                    RichText::new(format!(
                        "#{:<2} ({:+6.2}, {:+6.2}, {:+6.2})",
                        i + 1,
                        p.mean[0],
                        p.mean[1],
                        p.mean[2]
                    ))
                    .monospace(),
                );
                if let Some(c) = p.temp_c {
                    ui.label(RichText::new(format!("{c:.1} °C")).small().color(theme::GREY));
                }
                if ui.small_button("redo").on_hover_text(format!("re-capture pose {}", i + 1)).clicked() {
                    actions.push(Action::Recapture(i));
                }
                if ui.small_button("delete").on_hover_text(format!("delete pose {}", i + 1)).clicked() {
                    actions.push(Action::DeletePose(i));
                }
            });
        }
    });
}

/// A reading direction turned by a mouse drag (pixels): yaw about z, then tilt about x.
pub fn turned(u: [f64; 3], d: egui::Vec2) -> [f64; 3] {
    let (yaw, pitch) = ((d.x as f64) * 0.01, (d.y as f64) * 0.01);
    let v = [u[0] * yaw.cos() - u[1] * yaw.sin(), u[0] * yaw.sin() + u[1] * yaw.cos(), u[2]];
    [v[0], v[1] * pitch.cos() - v[2] * pitch.sin(), v[1] * pitch.sin() + v[2] * pitch.cos()]
}

fn stillness_meter(ui: &mut Ui, app: &PlumbApp) {
    let var = app.buffer.variance_norm();
    let thr = app.buffer.threshold();
    let still_s = app.buffer.still_for_s();
    let ratio = if var.is_finite() && thr.is_finite() && thr > 0.0 { var / thr } else { f64::INFINITY };
    ui.horizontal(|ui| {
        ui.label("Stillness");
        let (state, c) = if app.buffer.is_empty() {
            ("no data".to_string(), theme::GREY)
        } else if ratio < 1.0 {
            (format!("still {:.1} s", still_s), theme::OK)
        } else {
            ("moving".to_string(), theme::WARN)
        };
        ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
            ui.label(RichText::new(state).color(c).strong())
        });
    });
    let (rect, _) = ui.allocate_exact_size(vec2(ui.available_width(), 18.0), Sense::hover());
    let p = ui.painter_at(rect);
    p.rect_filled(rect, 3.0, theme::PANEL_DARK);
    // Log scale: threshold at 60 %; 100× below it at 0 %, 10× above at 100 %.
    let frac = if app.buffer.is_empty() {
        0.0
    } else if ratio.is_finite() {
        ((ratio.max(1e-9).log10() + 2.0) / (10f64.log10() + 2.0)).clamp(0.0, 1.0) as f32
    } else {
        1.0
    };
    let mut fill = rect;
    fill.set_width(rect.width() * frac);
    p.rect_filled(fill, 3.0, if ratio < 1.0 { theme::OK } else { theme::WARN });
    let tx = rect.left() + rect.width() * (2.0 / 3.0);
    p.line_segment(
        [egui::pos2(tx, rect.top() - 2.0), egui::pos2(tx, rect.bottom() + 2.0)],
        Stroke::new(2.0, egui::Color32::WHITE),
    );
    ui.painter().text(
        egui::pos2(tx, rect.bottom() + 3.0),
        Align2::CENTER_TOP,
        "threshold",
        FontId::proportional(11.0),
        theme::GREY,
    );
    ui.add_space(14.0);
}

/// The Capture sphere's other face: the field's directions so far about the fitted centre
/// (the last calibration's, else the linear sphere's), in MotionCal's 100 regions, with the
/// live field's arrow.
fn field_coverage(ui: &mut Ui, app: &mut PlumbApp, size: egui::Vec2) -> egui::Response {
    let pts = app.mag_sample(5000);
    let centre = match &app.mag_calibration {
        Some(c) => c.sphere_offset,
        None => crate::calib::mag::fit::linear_sphere(&pts).map(|(c, _)| c).unwrap_or([0.0; 3]),
    };
    let dirs: Vec<[f64; 3]> =
        pts.iter().map(|p| crate::calib::plan::normalize(std::array::from_fn(|a| p[a] - centre[a]))).collect();
    let cells = crate::calib::mag::coverage::histogram(&dirs);
    let filled = cells.iter().filter(|&&n| n > 0).count();
    let arrow = app.recent_mag(0.2).last().map(|v| std::array::from_fn(|a| v[a] as f64 - centre[a]));
    let title = format!("Field directions in the sensor frame: {filled} of 100 regions");
    sphere::show_field(
        ui,
        &mut app.mag_view,
        &sphere::FieldScene { title: &title, cells: &cells, before: &dirs, after: &[], arrow },
        size,
    )
}
