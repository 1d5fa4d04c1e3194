//! Plots (egui_plot): the live last 10 s, a whole recording with its static intervals
//! shaded, and the per-pose residuals before and after calibration.

use egui::{Color32, Ui};
use egui_plot::{Bar, BarChart, Corner, Legend, Line, Plot, PlotPoints, Span, VLine};

use super::theme;
use crate::calib::capture::LiveBuffer;
use crate::calib::recording::Recording;
use crate::ui::app::Stale;

/// Most points drawn per line (longer series are decimated by taking every n-th).
const MAX_POINTS: usize = 1500;

/// The lines of samples `v` at times `t(i)`, s, from `t0` on.
fn lines<'a>(t: impl Fn(usize) -> f64, v: &[[f64; 3]], t0: f64) -> [Line<'a>; 4] {
    let stride = (v.len() / MAX_POINTS).max(1);
    let pts = |f: &dyn Fn(&[f64; 3]) -> f64| -> PlotPoints<'a> {
        (0..v.len()).step_by(stride).map(|i| [t(i) - t0, f(&v[i])]).collect()
    };
    [
        Line::new("x", pts(&|v| v[0])).color(theme::AXIS_X),
        Line::new("y", pts(&|v| v[1])).color(theme::AXIS_Y),
        Line::new("z", pts(&|v| v[2])).color(theme::AXIS_Z),
        Line::new("‖f‖", pts(&|v| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt())).color(theme::NORM),
    ]
}

/// A shaded time span (a captured pose or a static interval).
fn shade(name: &str, range: std::ops::RangeInclusive<f64>) -> Span {
    Span::new(name, range).fill(Color32::from_rgba_unmultiplied(0, 158, 115, 42)).border_width(0.0)
}

/// A plot of the last `seconds` up to now (x in s, 0 = now), fixed: no drag, zoom or scroll.
/// Its legend sits over the oldest samples (top left), never over the newest.
fn last_seconds<'a>(id: &'a str, seconds: f64, unit: &'a str, height: f32) -> Plot<'a> {
    Plot::new(id)
        .height(height)
        .legend(Legend::default().position(Corner::LeftTop))
        .x_axis_label("s (0 = now)")
        .y_axis_label(unit)
        .include_x(-seconds)
        .include_x(0.0)
        .allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false)
}

/// The last `seconds` of the live buffer, time relative to now; `spans` are captured
/// intervals (absolute times).
pub fn live(
    ui: &mut Ui,
    buffer: &LiveBuffer,
    stale: Option<&Stale>,
    seconds: f64,
    spans: &[(f64, f64)],
    unit: &str,
    height: f32,
) {
    if let Some(st) = stale.filter(|_| buffer.is_empty()) {
        // No data: the last samples greyed, 0 = when they stopped.
        let now = st.buffer.last_time().unwrap_or(0.0);
        let (t, v): (Vec<f64>, Vec<[f64; 3]>) = st.buffer.since(now - seconds).map(|s| (s.0, s.1)).unzip();
        let [x, y, z, n] = lines(|i| t[i], &v, now);
        last_seconds("live_plot", seconds, unit, height).show(ui, |p| {
            for (line, k) in [(x, 0.55), (y, 0.45), (z, 0.35), (n, 0.65)] {
                p.line(line.color(theme::GREY.gamma_multiply(k)));
            }
            p.vline(VLine::new(format!("no data since {}", st.since), 0.0).color(theme::BAD).width(2.0));
        });
        return;
    }
    let now = buffer.last_time().unwrap_or(0.0);
    let (t, v): (Vec<f64>, Vec<[f64; 3]>) = buffer.since(now - seconds).map(|s| (s.0, s.1)).unzip();
    let [x, y, z, n] = lines(|i| t[i], &v, now);
    last_seconds("live_plot", seconds, unit, height).show(ui, |p| {
        for (a, b) in spans {
            if *b >= now - seconds {
                p.add(shade("captured", (a - now)..=(b - now)));
            }
        }
        p.line(x);
        p.line(y);
        p.line(z);
        p.line(n);
    });
}

/// The rate of turn over the last `seconds` up to `now` (the acceleration plot's time):
/// per axis and its magnitude, in `scale` × the log's units (°/s from rad/s).
pub fn rate_of_turn(
    ui: &mut Ui,
    log: &crate::ui::app::GyroLog,
    now: f64,
    seconds: f64,
    unit: &str,
    scale: f64,
    height: f32,
) {
    let from = log.times.partition_point(|t| *t < now - seconds);
    let to = log.times.partition_point(|t| *t <= now);
    let t = &log.times[from..to];
    let v: Vec<[f64; 3]> = log.rates[from..to].iter().map(|r| r.map(|x| x as f64 * scale)).collect();
    let [x, y, z, n] = lines(|i| t[i], &v, now);
    last_seconds("rate_plot", seconds, unit, height).include_y(0.0).show(ui, |p| {
        p.line(x);
        p.line(y);
        p.line(z);
        p.line(n.name("‖ω‖"));
    });
}

/// A whole recording with its static intervals shaded.
pub fn recording(ui: &mut Ui, rec: &Recording, intervals: &[(f64, f64)], height: f32) {
    let t0 = rec.times.first().unwrap_or(0.0);
    let [x, y, z, n] = lines(|i| rec.times.at(i), &rec.acc[..rec.acc.len().min(rec.times.len())], t0);
    Plot::new("recording_plot")
        .height(height)
        .legend(Legend::default().position(Corner::RightTop))
        .x_axis_label("s")
        .y_axis_label(rec.units().label())
        .show_grid(egui::Vec2b::new(false, true))
        .show(ui, |p| {
            for (a, b) in intervals {
                p.add(shade("static interval", (a - t0)..=(b - t0)));
            }
            p.line(x);
            p.line(y);
            p.line(z);
            p.line(n);
        });
}

/// Per-pose ‖f‖ − g in mg as bars, one chart per series so that each has its own scale.
pub fn residuals(ui: &mut Ui, id: &str, name: &str, values_mg: &[f64], colour: Color32, height: f32) {
    bars(ui, id, name, values_mg, colour, height, ("pose", "mg"));
}

/// One bar per item (numbered from 1), with the axes named `(x, y)`.
pub fn bars(ui: &mut Ui, id: &str, name: &str, values: &[f64], colour: Color32, height: f32, axes: (&str, &str)) {
    let bars: Vec<Bar> =
        values.iter().enumerate().map(|(i, r)| Bar::new(i as f64 + 1.0, *r).width(0.7).fill(colour)).collect();
    Plot::new(id)
        .height(height)
        .legend(Legend::default().position(Corner::RightTop))
        .x_axis_label(axes.0)
        .y_axis_label(axes.1)
        .allow_drag(false)
        .allow_scroll(false)
        .show(ui, |p| p.add(BarChart::new(name, bars).color(colour)));
}
