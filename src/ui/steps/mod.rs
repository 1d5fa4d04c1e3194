//! The frame layout (header, step list, notices) and one view per wizard step. A view
//! is a function of `(ui, &PlumbApp, &mut Vec<Action>)`, or `&mut PlumbApp` where it
//! edits settings; actions are handled by the app after drawing.

mod capture;
mod compare;
mod device;
mod fit;
mod gyro;
mod history;
mod mag;
mod noise;
mod reading;
mod results;
mod source;
mod still;
mod verify;

use egui::{Align, Color32, Layout, RichText, Ui};

use super::app::{Action, Level, PlumbApp, Step};
use super::theme;

/// Keyboard shortcuts, shown in the help panel.
pub const SHORTCUTS: [(&str, &str); 6] = [
    ("Space", "capture now (capture and verify steps)"),
    ("S", "skip the highlighted target"),
    ("Ctrl+Z", "undo the last pose"),
    ("F", "fit now (from 12 poses)"),
    ("F1", "show or hide this help"),
    ("drag / double-click", "turn / reset the 3D view"),
];

/// Draw the whole window.
pub fn frame(ui: &mut Ui, app: &mut PlumbApp, actions: &mut Vec<Action>) {
    egui::Panel::top("header").show(ui, |ui| header(ui, app));
    egui::Panel::left("steps").exact_size(230.0).resizable(false).show(ui, |ui| step_list(ui, app, actions));
    if !app.notices.is_empty() || app.resume_offer.is_some() {
        egui::Panel::bottom("notices").show(ui, |ui| notices(ui, app, actions));
    }
    if app.settings.show_help {
        egui::Panel::right("help").exact_size(300.0).show(ui, help);
    }
    if app.compare.is_some() {
        egui::CentralPanel::default().show(ui, |ui| compare::show(ui, app, actions));
        return;
    }
    if app.history.is_some() {
        egui::CentralPanel::default().show(ui, |ui| history::show(ui, app, actions));
        return;
    }
    if app.mag_screen.is_some() {
        egui::CentralPanel::default().show(ui, |ui| mag::screen(ui, app, actions));
        return;
    }
    if app.show_noise && app.noise_screen.is_some() {
        egui::CentralPanel::default().show(ui, |ui| noise::show(ui, app, actions));
        return;
    }
    egui::CentralPanel::default().show(ui, |ui| match app.step {
        Step::Source => source::show(ui, app, actions),
        Step::StillCheck => still::show(ui, app, actions),
        Step::Capture => capture::show(ui, app, actions),
        Step::Fit => fit::show(ui, app, actions),
        Step::Results => results::show(ui, app, actions),
        Step::Verify => verify::show(ui, app, actions),
    });
}

fn header(ui: &mut Ui, app: &PlumbApp) {
    ui.horizontal(|ui| {
        ui.add_space(6.0);
        ui.label(RichText::new("Plumb").heading().strong());
        ui.label(RichText::new("IMU calibration").color(theme::GREY));
        ui.separator();
        let src = match (&app.sim, &app.analysis) {
            (Some(s), _) => format!("source: simulator (virtual hand) · {:.0} Hz", s.config().rate_hz),
            (None, Some(a)) => format!(
                "source: {} · {:.1} Hz",
                a.path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default(),
                a.recording.rate_hz
            ),
            _ => match &app.device {
                Some(d) if d.status.connected => format!("source: {} · {:.0} Hz", d.spec, d.status.rate_hz),
                Some(d) => format!("source: {} · disconnected", d.spec),
                None => "source: none".into(),
            },
        };
        ui.label(src);
        ui.separator();
        ui.label(app.gravity().describe());
        ui.with_layout(Layout::right_to_left(Align::Center), |ui| {
            ui.add_space(6.0);
            match &app.last_autosave {
                Some(t) => ui.label(
                    RichText::new(format!("session {} autosaved {}", app.session.id, t.get(11..19).unwrap_or(t)))
                        .color(theme::GREY),
                ),
                None => ui.label(RichText::new(format!("session {}", app.session.id)).color(theme::GREY)),
            };
        });
    });
}

fn step_list(ui: &mut Ui, app: &PlumbApp, actions: &mut Vec<Action>) {
    ui.add_space(8.0);
    for (i, step) in Step::ALL.iter().enumerate() {
        let (done, status) = app.step_status(*step);
        let current = app.step == *step;
        let mark = if done {
            "✓"
        } else if current {
            "▶"
        } else {
            " "
        };
        let text = RichText::new(format!("{mark} {}  {}", i + 1, step.title())).size(15.5);
        let text = if done { text.color(theme::OK) } else { text };
        let enabled = app.can_go(*step);
        let resp = ui.add_enabled(enabled, egui::Button::selectable(current, text).min_size(egui::vec2(212.0, 30.0)));
        if resp.clicked() {
            actions.push(Action::Goto(*step));
        }
        ui.label(RichText::new(format!("      {status}")).small().color(theme::GREY));
        ui.add_space(2.0);
    }
    ui.add_space(14.0);
    ui.separator();
    ui.with_layout(Layout::bottom_up(Align::Min), |ui| {
        ui.add_space(8.0);
        if ui
            .button("Device history")
            .on_hover_text("every calibration of a device from the catalogue: each parameter over time with its U, E_n, the due date")
            .clicked()
        {
            actions.push(if app.history.is_some() { Action::CloseHistory } else { Action::OpenHistory });
        }
        if ui.button("Compare sessions").on_hover_text("compare saved calibrations, e.g. by hand vs by robot").clicked()
        {
            actions.push(if app.compare.is_some() { Action::CloseCompare } else { Action::OpenCompare });
        }
        let noise_label = match app.noise_screen.as_ref().and_then(|s| s.run.as_ref()).filter(|r| !r.info.done) {
            Some(r) => format!("Noise (recording {:.0} %)", 100.0 * r.elapsed_s() / r.info.target_s.max(1e-9)),
            None => "Noise (Allan deviation)".to_string(),
        };
        if ui
            .button(noise_label)
            .on_hover_text(
                "the random errors of a still IMU: noise density, bias instability, random walk; Kalibr's imu.yaml",
            )
            .clicked()
        {
            actions.push(if app.show_noise { Action::CloseNoise } else { Action::OpenNoise });
        }
        if ui
            .button("Magnetometer")
            .on_hover_text("turn the IMU freely while the fit re-runs: hard and soft iron, as MotionCal does")
            .clicked()
        {
            actions.push(if app.mag_screen.is_some() { Action::CloseMag } else { Action::OpenMag });
        }
        if ui.button("New session").on_hover_text("close this session and start again").clicked() {
            actions.push(Action::NewSession);
        }
        if ui.button("Help (F1)").clicked() {
            actions.push(Action::ToggleHelp);
        }
        // What is left above the buttons: the session's particulars, scrolled rather than
        // drawn under the buttons when the window is short (1280×720).
        ui.with_layout(Layout::top_down(Align::Min), |ui| {
            egui::ScrollArea::vertical().id_salt("session_fields").auto_shrink([false, false]).show(ui, |ui| {
                    let m = &app.settings.metadata;
                    let field = |ui: &mut Ui, k: &str, v: &str| {
                        ui.label(RichText::new(k).small().color(theme::GREY));
                        ui.label(if v.is_empty() { "—" } else { v });
                        ui.add_space(4.0);
                    };
                    field(ui, "Device", format!("{} {}", m.device, m.serial).trim());
                    field(
                        ui,
                        "Operator · procedure",
                        &[m.operator.as_str(), m.procedure.as_str()]
                            .iter()
                            .filter(|s| !s.is_empty())
                            .copied()
                            .collect::<Vec<_>>()
                            .join(" · "),
                    );
                    field(ui, "Gravity", &app.gravity().describe());
                    field(ui, "Noise floor", &app.noise.map(|n| format!("{:.4} m/s² rms", n.rms())).unwrap_or_default());
            });
        });
    });
}

fn notices(ui: &mut Ui, app: &PlumbApp, actions: &mut Vec<Action>) {
    ui.add_space(4.0);
    if let Some((_, s)) = &app.resume_offer {
        ui.horizontal(|ui| {
            ui.label(
                RichText::new(format!(
                    "An unfinished session {} with {} poses was found (saved {}).",
                    s.id,
                    s.poses.len(),
                    s.updated
                ))
                .color(theme::YELLOW),
            );
            if ui.button("Resume").clicked() {
                actions.push(Action::Resume);
            }
            if ui.button("Discard").clicked() {
                actions.push(Action::DiscardResume);
            }
        });
    }
    for (i, n) in app.notices.iter().enumerate().rev().take(3) {
        ui.horizontal(|ui| {
            let (c, tag) = match n.level {
                Level::Info => (theme::GREY, "ℹ"),
                Level::Warning => (theme::WARN, "⚠"),
                Level::Error => (theme::BAD, "✖"),
            };
            ui.label(RichText::new(format!("{tag} {}", n.text)).color(c));
            if ui.small_button("dismiss").clicked() {
                actions.push(Action::DismissNotice(i));
            }
        });
    }
    ui.add_space(2.0);
}

fn help(ui: &mut Ui) {
    ui.heading("Help");
    ui.label("Hold the IMU still for the still check, then turn it until the orange gravity arrow reaches the highlighted target and hold it there: the pose is captured by itself after 2 s.");
    ui.add_space(8.0);
    ui.label(RichText::new("Keyboard").strong());
    egui::Grid::new("shortcuts").num_columns(2).striped(true).show(ui, |ui| {
        for (k, what) in SHORTCUTS {
            ui.label(RichText::new(k).monospace());
            ui.label(what);
            ui.end_row();
        }
    });
    ui.add_space(8.0);
    ui.label(RichText::new("Conventions").strong());
    ui.label("f = (K T)⁻¹ (f_m − b); K = diag(sx, sy, sz); T = [[1, −a_yz, a_zy], [0, 1, −a_zx], [0, 0, 1]]. Misalignments in rad, biases in input units. The arrow shows gravity (down) in the sensor frame, the opposite of the reading.");
}

/// A labelled single-line text field (the label names the field for screen readers).
pub fn text_field(ui: &mut Ui, label: &str, value: &mut String) {
    let l = ui.label(label);
    ui.add(egui::TextEdit::singleline(value).desired_width(200.0)).labelled_by(l.id);
}

/// A labelled number field.
pub fn number_field(
    ui: &mut Ui,
    label: &str,
    value: &mut f64,
    range: std::ops::RangeInclusive<f64>,
    speed: f64,
    suffix: &str,
) {
    let l = ui.label(label);
    ui.add(egui::DragValue::new(value).range(range).speed(speed).suffix(suffix)).labelled_by(l.id);
}

/// A big, clear key figure.
pub fn figure(ui: &mut Ui, label: &str, value: String, colour: Color32) {
    ui.vertical(|ui| {
        ui.label(RichText::new(label).small().color(theme::GREY));
        ui.label(RichText::new(value).size(20.0).strong().color(colour));
    });
}

/// A parameter's expanded uncertainty U in the table's display units (`k` converts from
/// the parameter's own), or "—" where there is none.
pub fn expanded_text(u: Option<&crate::io::result_file::Uncertainty>, name: &str, k: f64) -> String {
    match u.and_then(|u| u.get(name)) {
        Some(p) if p.expanded.is_finite() => format!("{:.2e}", p.expanded * k),
        _ => "—".into(),
    }
}

/// A parameter's verdict against the specification (coloured), where it was judged.
pub fn verdict_cell(ui: &mut Ui, c: Option<&crate::calib::conformity::Conformity>, triad: &str, param: &str) {
    use crate::calib::conformity::Verdict;
    let Some(j) = c.and_then(|c| c.judgements.iter().find(|j| j.triad == triad && j.param == param)) else { return };
    let colour = match j.verdict {
        Verdict::Pass => theme::OK,
        Verdict::Conditional => theme::WARN,
        Verdict::Fail => theme::BAD,
        Verdict::NotJudged => theme::GREY,
    };
    let limit = if j.limit.is_finite() { format!("|x| ≤ {} {}", j.limit, j.unit) } else { String::new() };
    let hover = [limit, j.note.clone()].into_iter().filter(|s| !s.is_empty()).collect::<Vec<_>>().join("; ");
    let r = ui.label(RichText::new(j.verdict.word()).color(colour));
    if !hover.is_empty() {
        r.on_hover_text(hover);
    }
}

/// The decision rule and the verdicts summed up, under the parameters.
pub fn conformity_summary(ui: &mut Ui, c: &crate::calib::conformity::Conformity) {
    use crate::calib::conformity::Verdict;
    let (pass, cond, fail) = (c.count(Verdict::Pass), c.count(Verdict::Conditional), c.count(Verdict::Fail));
    let (text, colour) = match (fail, cond) {
        (0, 0) => (format!("Conforms to {}: {pass} pass.", c.model), theme::OK),
        (0, _) => (
            format!("{pass} pass, {cond} conditional against {}: conformity cannot be stated for those.", c.model),
            theme::WARN,
        ),
        _ => (format!("Does not conform to {}: {fail} fail, {cond} conditional, {pass} pass.", c.model), theme::BAD),
    };
    ui.label(RichText::new(text).color(colour));
    if c.unjudged() > 0 {
        ui.label(
            RichText::new(format!(
                "{} parameter(s) with a limit not judged: raw counts have no nominal sensitivity or zero.",
                c.unjudged()
            ))
            .color(theme::WARN),
        );
    }
    ui.label(RichText::new(format!("Decision rule: {}.", c.rule)).small().color(theme::GREY));
}
