//! The magnetometer's views: the Results section (parameters ± 1σ, the field sphere with
//! MotionCal's 100 regions, |m| and the dip per pose, the metrics against their gates, the
//! expected field) and the Magnetometer screen (turn the IMU freely; the worker refits as
//! points arrive; it ends when every gate passes).

use egui::{RichText, Ui, vec2};

use super::figure;
use crate::calib::mag::coverage::{self, Coverage};
use crate::calib::mag::{MAG_PARAM_NAMES, MagUnits};
use crate::io::result_mag::Magnetometer;
use crate::ui::app::{Action, PlumbApp};
use crate::ui::sphere::{self, FieldScene};
use crate::ui::{plots, theme};

/// A metric, its value (%), its gate and where the gate comes from.
struct Gauge {
    name: &'static str,
    value: f64,
    limit: f64,
    why: &'static str,
}

fn gauges(c: &Coverage) -> [Gauge; 4] {
    [
        Gauge {
            name: "gaps",
            value: c.gaps,
            limit: coverage::GAPS_FULL,
            why: "regions of 100 with no point: a full pass",
        },
        Gauge {
            name: "variance",
            value: c.variance,
            limit: coverage::VARIANCE_GATE,
            why: "spread of |m| about its mean (MotionCal's gate)",
        },
        Gauge {
            name: "wobble",
            value: c.wobble,
            limit: coverage::WOBBLE_GATE,
            why: "how far the regions' means sit off a centred sphere (MotionCal's gate)",
        },
        Gauge {
            name: "fit error",
            value: c.fit_error,
            limit: coverage::FIT_ERROR_LIMIT,
            why: "RMS of the radius residual of the fitted points",
        },
    ]
}

/// The four metrics as bars against their gates (green under, orange over).
fn gauge_rows(ui: &mut Ui, c: &Coverage) {
    egui::Grid::new(ui.next_auto_id()).num_columns(3).spacing([10.0, 4.0]).show(ui, |ui| {
        for g in gauges(c) {
            let ok = g.value < g.limit;
            ui.label(g.name).on_hover_text(g.why);
            // The bar is full at twice the gate, so the gate sits in its middle.
            let f = (g.value / (2.0 * g.limit)).clamp(0.0, 1.0) as f32;
            ui.add(
                egui::ProgressBar::new(f)
                    .desired_width(150.0)
                    .fill(if ok { theme::OK } else { theme::WARN })
                    .text(format!("{:.1} %", g.value)),
            )
            .on_hover_text(g.why);
            ui.label(RichText::new(format!("{} {:.1} %", if ok { "✓ <" } else { "✗ ≥" }, g.limit)).color(if ok {
                theme::OK
            } else {
                theme::WARN
            }));
            ui.end_row();
        }
    });
}

/// The raw points about the sphere's centre in units of its radius, and the calibrated ones
/// in units of their median (both for the sphere), with the regions of the directions turned
/// through (about the sphere's centre: the gaps reported are theirs).
fn field_points(m: &Magnetometer, raw: &[[f64; 3]]) -> (Vec<[f64; 3]>, Vec<[f64; 3]>, [usize; 100]) {
    let r = m.field.radius.max(1e-300);
    let before: Vec<[f64; 3]> = raw.iter().map(|p| std::array::from_fn(|a| (p[a] - m.sphere_offset[a]) / r)).collect();
    let mut after: Vec<[f64; 3]> = raw.iter().map(|p| m.apply(*p)).collect();
    let cells = coverage::histogram(&before);
    let mut norms: Vec<f64> = after.iter().map(|v| crate::calib::model::norm3(*v)).collect();
    norms.sort_by(f64::total_cmp);
    let median = norms.get(norms.len() / 2).copied().unwrap_or(1.0).max(1e-300);
    for v in &mut after {
        *v = v.map(|x| x / median);
    }
    (before, after, cells)
}

/// The magnetometer's section of the Results step.
pub fn results_section(ui: &mut Ui, app: &mut PlumbApp, m: &Magnetometer) {
    ui.add_space(10.0);
    ui.separator();
    ui.horizontal(|ui| {
        ui.label(RichText::new("Magnetometer").heading());
        ui.label(
            RichText::new(format!(
                "m = R S (m_raw − b), in {}; S relative to the fitted radius, R into the accelerometer's frame",
                m.output_unit
            ))
            .color(theme::GREY),
        );
    });
    let f = &m.field;
    ui.horizontal(|ui| {
        let radius = match (f.radius_ut, m.input_units) {
            (Some(r), MagUnits::Ut) | (Some(r), _) => format!("{r:.2} µT"),
            (None, u) => format!("{:.4} {}", f.radius, u.label()),
        };
        figure(ui, "radius (measured)", radius, ui.visuals().strong_text_color());
        ui.add_space(20.0);
        let expected = f.expected_ut.map(|v| format!("{v:.2} µT")).unwrap_or_else(|| "unknown".into());
        figure(ui, "expected field", expected, theme::GREY);
        ui.add_space(20.0);
        let incl = match (f.inclination_deg, f.expected_inclination_deg) {
            (Some(a), Some(b)) => format!("{a:.1}° / {b:.1}°"),
            (Some(a), None) => format!("{a:.1}° / unknown"),
            (None, _) => "not measured".into(),
        };
        figure(ui, "inclination measured / expected", incl, ui.visuals().strong_text_color());
        ui.add_space(20.0);
        figure(
            ui,
            "RMS after (before)",
            format!("{:.2} % ({:.1} %)", m.rms_percent, m.rms_before_percent),
            if m.rms_percent < coverage::FIT_ERROR_LIMIT { theme::OK } else { theme::WARN },
        );
    });
    ui.label(RichText::new(format!("Expected field: {}", f.source)).small().color(theme::GREY));
    if !m.soft_iron {
        ui.label(
            RichText::new("Hard iron only: the coverage is too thin to claim S (it is kept as fitted, σ not given, not exported). The Magnetometer screen (left, below the steps) fills the missing directions.")
                .color(theme::WARN),
        );
    }
    ui.columns(2, |cols| {
        let ui = &mut cols[0];
        ui.label(RichText::new(format!("Parameters ({} samples, {} fitted)", m.samples, m.samples_fitted)).strong());
        let p = m.params.to_array();
        egui::Grid::new("mag_params").num_columns(4).striped(true).spacing([18.0, 3.0]).show(ui, |ui| {
            for h in ["", "value", "± 1σ", "unit"] {
                ui.label(RichText::new(h).color(theme::GREY));
            }
            ui.end_row();
            for i in 0..MAG_PARAM_NAMES.len() {
                ui.label(RichText::new(MAG_PARAM_NAMES[i]).monospace());
                ui.label(RichText::new(format!("{:.6}", p[i])).monospace());
                ui.label(RichText::new(m.sigma_text(i, |s| format!("{s:.2e}"))).monospace());
                ui.label(m.input_units.param_unit(i));
                ui.end_row();
            }
        });
        ui.label(
            RichText::new(format!(
                "alignment R {:.2}° in all{}; b in input units ({}), subtracted",
                m.params.alignment_deg(),
                if m.aligned { "" } else { " (not estimated: no still poses with an accelerometer)" },
                m.input_units.label()
            ))
            .small()
            .color(theme::GREY),
        );
        ui.add_space(6.0);
        ui.label(RichText::new("Coverage (MotionCal's metrics, %)").strong());
        gauge_rows(ui, &m.coverage);
        for c in m.checks.iter().filter(|c| !c.passed) {
            ui.label(RichText::new(format!("✗ {}: {}", c.name, c.detail)).color(theme::BAD));
        }
        if m.checks.iter().all(|c| c.passed) {
            ui.label(RichText::new(format!("✓ all {} checks pass", m.checks.len())).color(theme::OK));
        }
        // The failing checks are said above, each pose's departure beside its plot.
        let said_elsewhere =
            |w: &String| w.starts_with("gaps failed") || m.poses.iter().any(|p| p.disturbed.as_ref() == Some(w));
        for w in m.warnings.iter().filter(|w| !said_elsewhere(w)) {
            ui.label(RichText::new(format!("⚠ {w}")).color(theme::WARN));
        }

        let ui = &mut cols[1];
        let (before, after, cells) = field_points(m, &app.mag_points);
        let title = if app.mag_points.is_empty() {
            "Field regions (the points are not kept for a saved session)"
        } else {
            "Field: 100 regions, raw (grey) and calibrated (blue)"
        };
        sphere::show_field(
            ui,
            &mut app.mag_view,
            &FieldScene { title, cells: &cells, before: &before, after: &after, arrow: None },
            vec2(ui.available_width(), 300.0),
        );
        if !m.poses.is_empty() {
            let after: Vec<f64> = m.poses.iter().map(|p| p.magnitude).collect();
            let before: Vec<f64> = m.poses.iter().map(|p| p.magnitude_raw).collect();
            let dip: Vec<f64> = m.poses.iter().map(|p| p.inclination_deg).collect();
            ui.label(RichText::new("|m| per still pose, before (input units) and after").strong());
            plots::bars(ui, "mag_before", "before", &before, theme::GREY, 90.0, ("pose", m.input_units.label()));
            plots::bars(ui, "mag_after", "after", &after, theme::SKY, 90.0, ("pose", &m.output_unit));
            ui.label(RichText::new("Dip (inclination) per still pose").strong());
            plots::bars(ui, "mag_dip", "inclination", &dip, theme::PURPLE, 90.0, ("pose", "°"));
            for d in m.poses.iter().filter_map(|p| p.disturbed.as_ref()) {
                ui.label(RichText::new(format!("⚠ {d}")).color(theme::WARN));
            }
        }
    });
}

/// The Magnetometer screen.
pub fn screen(ui: &mut Ui, app: &mut PlumbApp, actions: &mut Vec<Action>) {
    let Some(s) = app.mag_screen.clone() else { return };
    ui.horizontal(|ui| {
        ui.heading("Magnetometer");
        ui.label(
            RichText::new("turn the IMU slowly through every direction, away from steel and magnets")
                .color(theme::GREY),
        );
        ui.with_layout(egui::Layout::right_to_left(egui::Align::Center), |ui| {
            if ui.button("Close").clicked() {
                actions.push(Action::CloseMag);
            }
            let can_use = s.result.is_some() && !s.done;
            if ui
                .add_enabled(can_use, egui::Button::new("Use this calibration"))
                .on_hover_text("let this result join the session now, gates passed or not")
                .clicked()
            {
                actions.push(Action::MagUse);
            }
            if s.job.is_some() {
                ui.spinner();
            }
        });
    });
    if app.mag_log.is_empty() {
        ui.add_space(20.0);
        ui.label(
            RichText::new(
                "No magnetic field arrives from this source. The simulator, an Xsens MTi (MagneticField) and line devices with 9 or 10 numbers a row (acc, gyro, mag) send one.",
            )
            .color(theme::WARN),
        );
        return;
    }
    let n = app.mag_log.times.len();
    ui.horizontal(|ui| {
        figure(ui, "field samples", format!("{n}"), ui.visuals().strong_text_color());
        ui.add_space(20.0);
        figure(ui, "refits", format!("{} ({:.0} ms the last)", s.fits, 1000.0 * s.seconds), theme::GREY);
        ui.add_space(20.0);
        if let Some(c) = &s.result {
            figure(
                ui,
                "radius",
                match c.field.radius_ut {
                    Some(r) => format!("{r:.2} µT"),
                    None => format!("{:.4} {}", c.field.radius, c.units.label()),
                },
                ui.visuals().strong_text_color(),
            );
        }
        ui.add_space(20.0);
        let (text, colour) = if s.done {
            ("✓ every gate passed: the calibration joined the session".to_string(), theme::OK)
        } else if s.result.is_some() {
            ("keep turning: not every gate passes yet".to_string(), theme::WARN)
        } else {
            (format!("collecting (a fit needs {} samples)", crate::calib::mag::MIN_POINTS), theme::GREY)
        };
        ui.label(RichText::new(text).color(colour).size(16.0));
    });
    ui.add_space(6.0);
    ui.columns(2, |cols| {
        let ui = &mut cols[0];
        // The live cells: the latest result's calibration of the log's last minute and its
        // fitted points, or the raw points about their linear sphere's centre before a fit.
        let section = s.result.as_ref().map(Magnetometer::from_calibration);
        let recent: Vec<[f64; 3]> = app.recent_mag(60.0).iter().map(|v| v.map(f64::from)).collect();
        let pts: Vec<[f64; 3]> = if s.points.is_empty() { recent.clone() } else { s.points.clone() };
        let (before, after, cells) = match &section {
            Some(m) => field_points(m, &pts),
            None => {
                let c = crate::calib::mag::fit::linear_sphere(&pts).map(|(c, _)| c).unwrap_or([0.0; 3]);
                let centred: Vec<[f64; 3]> = pts.iter().map(|p| std::array::from_fn(|a| p[a] - c[a])).collect();
                let cells = coverage::histogram(&centred);
                (centred.iter().map(|v| crate::calib::plan::normalize(*v)).collect(), Vec::new(), cells)
            }
        };
        let arrow = recent.last().map(|raw| match &s.result {
            Some(c) => c.calibrate(*raw),
            None => *raw,
        });
        let filled = cells.iter().filter(|&&k| k > 0).count();
        let title = format!("Field regions filled: {filled} of 100");
        sphere::show_field(
            ui,
            &mut app.mag_view,
            &FieldScene { title: &title, cells: &cells, before: &before, after: &after, arrow },
            vec2(ui.available_width(), (ui.available_height() - 10.0).max(420.0)),
        );
        let ui = &mut cols[1];
        match &s.result {
            Some(c) => {
                ui.label(RichText::new("Gates").strong());
                gauge_rows(ui, &c.coverage);
                ui.add_space(6.0);
                if c.coverage.gaps >= coverage::GAPS_FULL {
                    let calibrated: Vec<[f64; 3]> = pts.iter().map(|p| c.calibrate(*p)).collect();
                    ui.label(
                        RichText::new(format!("Still missing: {}", coverage::missing_words(&calibrated)))
                            .color(theme::WARN),
                    );
                }
                for k in c.checks.iter().filter(|k| !k.passed) {
                    ui.label(RichText::new(format!("✗ {}: {}", k.name, k.detail)).color(theme::BAD));
                }
                // The failing checks are said above; the other warnings here.
                for w in c.warnings.iter().filter(|w| !w.starts_with("gaps failed")) {
                    ui.label(RichText::new(format!("⚠ {w}")).small().color(theme::WARN));
                }
                ui.add_space(6.0);
                let b = c.params.offset();
                ui.label(
                    RichText::new(format!("hard iron b = ({:+.3}, {:+.3}, {:+.3}) {}", b.x, b.y, b.z, c.units.label()))
                        .monospace(),
                );
                ui.label(if c.soft_iron {
                    RichText::new("soft iron S fitted").color(theme::OK)
                } else {
                    RichText::new("soft iron S not claimed yet (gaps above 35 %)").color(theme::WARN)
                });
                ui.label(RichText::new(format!("expected field: {}", c.field.source)).small().color(theme::GREY));
            }
            None => {
                ui.label(RichText::new("The fit re-runs on its own thread as points arrive.").color(theme::GREY));
            }
        }
        if let Some(e) = &s.error {
            ui.label(RichText::new(format!("⚠ {e}")).color(theme::WARN));
        }
    });
}
