//! The 3D view: a shaded unit sphere with a light grid (back side dimmed), the sensor
//! axes, the live gravity arrow, the targets and the captured poses — painted with
//! egui's painter in an orthographic projection. Drag to turn, double-click to reset.
//!
//! Everything is drawn as the direction of **gravity** in the sensor frame, i.e. the
//! opposite of the accelerometer reading (a reading points up): lying flat with z
//! up, the arrow points down along −z.

use egui::{Align2, Color32, FontId, Pos2, Rect, Sense, Shape, Stroke, Ui, Vec2, pos2, vec2};

use super::theme;

/// The view's orientation, degrees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SphereView {
    pub yaw_deg: f32,
    pub pitch_deg: f32,
    /// The user turned the view: stop following the target until a double-click.
    pub manual: bool,
}

impl Default for SphereView {
    fn default() -> Self {
        Self { yaw_deg: -35.0, pitch_deg: 18.0, manual: false }
    }
}

/// How a marker looks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Marker {
    /// A pending target: hollow circle.
    Pending,
    /// The next target: double ring with a dot.
    Next,
    /// A target already covered: small filled disc.
    CoveredTarget,
    /// A skipped target: a cross.
    Skipped,
    /// A captured pose: filled dot in a colour.
    Pose(Color32),
}

/// What to draw: directions are *readings* (up) and are drawn negated (gravity).
pub struct Scene<'a> {
    pub arrow_up: Option<[f64; 3]>,
    pub markers: &'a [([f64; 3], Marker)],
    pub title: &'a str,
    /// Draw the capture legend (arrow, pending, next, captured).
    pub legend: bool,
}

impl SphereView {
    /// Ease the view (unless turned by hand) so that the point of the sphere showing the
    /// reading direction `up` faces the viewer, keeping the pitch modest so that z stays up.
    pub fn follow(&mut self, up: [f64; 3]) {
        if self.manual {
            return;
        }
        let p = [-up[0], -up[1], -up[2]]; // drawn as gravity
        let yaw = (-p[0]).atan2(-p[1]).to_degrees() as f32;
        let y1 = -(p[0] * p[0] + p[1] * p[1]).sqrt();
        let pitch = (p[2].atan2(-y1).to_degrees() as f32).clamp(-35.0, 35.0);
        let wrap = |a: f32| (a + 540.0).rem_euclid(360.0) - 180.0;
        self.yaw_deg = wrap(self.yaw_deg + 0.08 * wrap(yaw - self.yaw_deg));
        self.pitch_deg += 0.08 * (pitch - self.pitch_deg);
    }

    fn rotate(&self, p: [f64; 3]) -> (f32, f32, f32) {
        // Yaw about the sensor z axis, then pitch about the screen's horizontal axis.
        let (y, t) = (self.yaw_deg.to_radians() as f64, self.pitch_deg.to_radians() as f64);
        let (x1, y1, z1) = (p[0] * y.cos() - p[1] * y.sin(), p[0] * y.sin() + p[1] * y.cos(), p[2]);
        let (y2, z2) = (y1 * t.cos() - z1 * t.sin(), y1 * t.sin() + z1 * t.cos());
        // Screen x = x1, screen up = z2, depth = y2 (positive = away from the viewer).
        (x1 as f32, z2 as f32, y2 as f32)
    }
}

/// The orthographic projection of a sphere view into its rectangle.
#[derive(Debug, Clone, Copy)]
pub struct Projection {
    pub view: SphereView,
    pub center: Pos2,
    pub radius: f32,
}

impl Projection {
    /// A point of the sensor frame (unit sphere) on screen, and whether it faces the viewer.
    pub fn project(&self, p: [f64; 3]) -> (Pos2, bool) {
        let (x, y, d) = self.view.rotate(p);
        (self.center + vec2(x, -y) * self.radius, d <= 0.0)
    }
}

/// Allocate the view, turn it by dragging (double-click resets), and draw its panel, title,
/// hint, the shaded body, the grid and the sensor axes.
fn backdrop(ui: &mut Ui, view: &mut SphereView, size: Vec2, title: &str, hint: &str) -> (egui::Response, Projection) {
    let (rect, response) = ui.allocate_exact_size(size, Sense::click_and_drag());
    let response = response.on_hover_text("drag to turn the view · double-click to reset");
    // Shift+drag is left to the caller (it turns the simulated IMU).
    if response.dragged() && !ui.input(|i| i.modifiers.shift) {
        let d = response.drag_delta();
        view.yaw_deg -= d.x * 0.4;
        view.pitch_deg = (view.pitch_deg + d.y * 0.4).clamp(-89.0, 89.0);
        view.manual = true;
    }
    if response.double_clicked() {
        *view = SphereView::default();
    }
    let painter = ui.painter_at(rect);
    painter.rect_filled(rect, 6.0, theme::PANEL_DARK);
    painter.text(
        rect.left_top() + vec2(12.0, 10.0),
        Align2::LEFT_TOP,
        title,
        FontId::proportional(15.0),
        ui.visuals().strong_text_color(),
    );
    painter.text(rect.left_top() + vec2(12.0, 30.0), Align2::LEFT_TOP, hint, FontId::proportional(11.5), theme::GREY);

    let radius = 0.38 * rect.width().min(rect.height() - 30.0);
    let center = rect.center() + vec2(0.0, 16.0);
    let pr = Projection { view: *view, center, radius };
    let project = |p: [f64; 3]| pr.project(p);

    // Body: a disc shaded towards a light at the upper left.
    painter.circle_filled(center, radius, theme::SPHERE_FILL);
    for k in 1..=6 {
        let f = k as f32 / 6.0;
        let c = center + vec2(-0.28, -0.32) * radius * f;
        painter.circle_filled(c, radius * (1.0 - 0.75 * f), Color32::from_rgba_unmultiplied(120, 140, 175, 7));
    }
    painter.circle_stroke(center, radius, Stroke::new(1.2, Color32::from_rgba_unmultiplied(170, 185, 210, 140)));

    // Grid: parallels every 30°, meridians every 30°, split into front and back segments.
    let draw_curve = |pts: Vec<[f64; 3]>| {
        for w in pts.windows(2) {
            let (a, fa) = project(w[0]);
            let (b, fb) = project(w[1]);
            painter.line_segment([a, b], theme::grid_stroke(fa && fb));
        }
    };
    for lat in [-60.0f64, -30.0, 0.0, 30.0, 60.0] {
        let (c, z) = (lat.to_radians().cos(), lat.to_radians().sin());
        draw_curve((0..=72).map(|i| (i as f64 * 5.0).to_radians()).map(|a| [c * a.cos(), c * a.sin(), z]).collect());
    }
    for lon in (0..6).map(|i| i as f64 * 30.0) {
        let (c, s) = (lon.to_radians().cos(), lon.to_radians().sin());
        draw_curve(
            (0..=72).map(|i| (i as f64 * 5.0).to_radians()).map(|a| [a.cos() * c, a.cos() * s, a.sin()]).collect(),
        );
    }

    // Sensor axes, labelled.
    for (axis, colour, label) in [
        ([1.0, 0.0, 0.0], theme::AXIS_X, "X"),
        ([0.0, 1.0, 0.0], theme::AXIS_Y, "Y"),
        ([0.0, 0.0, 1.0], theme::AXIS_Z, "Z"),
    ] {
        let (tip, front) = project([axis[0] * 1.12, axis[1] * 1.12, axis[2] * 1.12]);
        let c = if front { colour } else { theme::dim(colour) };
        painter.arrow(center, tip - center, Stroke::new(1.6, c));
        let (lab, _) = project([axis[0] * 1.22, axis[1] * 1.22, axis[2] * 1.22]);
        painter.text(lab, Align2::CENTER_CENTER, label, FontId::proportional(15.0), c);
    }
    (response, pr)
}

/// Draw the sphere into `size`; returns the response (drag and double-click handled here).
pub fn show(ui: &mut Ui, view: &mut SphereView, scene: &Scene, size: Vec2) -> egui::Response {
    let hint = match (scene.legend, view.manual) {
        (false, _) => "drag to turn · double-click to reset",
        (true, true) => "drag to turn · double-click to follow the target again",
        (true, false) => "follows the target · drag to turn · double-click to reset",
    };
    let (response, pr) = backdrop(ui, view, size, scene.title, hint);
    let rect = response.rect;
    let painter = ui.painter_at(rect);
    let (center, project) = (pr.center, |p: [f64; 3]| pr.project(p));

    // Markers: back ones first (dimmed), then front ones.
    let neg = |d: [f64; 3]| {
        let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt().max(1e-12);
        [-d[0] / n, -d[1] / n, -d[2] / n]
    };
    let mut items: Vec<(Pos2, bool, Marker)> = scene
        .markers
        .iter()
        .map(|(d, m)| {
            let (p, f) = project(neg(*d));
            (p, f, *m)
        })
        .collect();
    items.sort_by_key(|i| i.1);
    let t = ui.input(|i| i.time) as f32;
    for (p, front, m) in items {
        let fade = |c: Color32| if front { c } else { theme::dim(c) };
        match m {
            Marker::Pending => {
                painter.circle_stroke(p, 5.0, Stroke::new(1.5, fade(theme::PENDING)));
            }
            Marker::CoveredTarget => {
                painter.circle_stroke(p, 5.0, Stroke::new(1.0, fade(theme::CAPTURED)));
            }
            Marker::Skipped => {
                let s = 4.0;
                let st = Stroke::new(1.5, fade(theme::GREY));
                painter.line_segment([p + vec2(-s, -s), p + vec2(s, s)], st);
                painter.line_segment([p + vec2(-s, s), p + vec2(s, -s)], st);
            }
            Marker::Next => {
                let pulse = 9.0 + 2.0 * (t * 3.0).sin().abs();
                painter.circle_stroke(p, pulse, Stroke::new(2.5, fade(theme::NEXT)));
                painter.circle_stroke(p, 5.0, Stroke::new(1.5, fade(theme::NEXT)));
                painter.circle_filled(p, 2.5, fade(theme::NEXT));
            }
            Marker::Pose(c) => {
                painter.circle_filled(p, 5.5, fade(c));
                painter.circle_stroke(p, 5.5, Stroke::new(1.0, fade(Color32::from_gray(235))));
            }
        }
    }

    // The live gravity arrow.
    if let Some(up) = scene.arrow_up {
        let (tip, front) = project(neg(up));
        let c = if front { theme::ARROW } else { theme::ARROW.gamma_multiply(0.7) };
        let dir = (tip - center).normalized();
        let shaft_end = tip - dir * 12.0;
        painter.line_segment([center, shaft_end], Stroke::new(5.0, c));
        let side = vec2(-dir.y, dir.x) * 7.0;
        painter.add(Shape::convex_polygon(vec![tip, shaft_end + side, shaft_end - side], c, Stroke::NONE));
    }
    if scene.legend {
        // Free capture has no targets: no pending ones, and the ring marks the emptiest region.
        let targets = scene.markers.iter().any(|(_, m)| matches!(m, Marker::Pending | Marker::CoveredTarget));
        legend(&painter, rect, targets);
    }
    response
}

fn legend(painter: &egui::Painter, rect: Rect, targets: bool) {
    let x = rect.right() - 150.0;
    let mut y = rect.bottom() - if targets { 92.0 } else { 74.0 };
    let font = FontId::proportional(12.0);
    let row = |y: f32, draw: &dyn Fn(Pos2), text: &str| {
        draw(pos2(x, y));
        painter.text(pos2(x + 14.0, y), Align2::LEFT_CENTER, text, font.clone(), theme::GREY);
    };
    row(
        y,
        &|p| {
            painter.line_segment([p - vec2(6.0, 0.0), p + vec2(6.0, 0.0)], Stroke::new(4.0, theme::ARROW));
        },
        "gravity (live)",
    );
    y += 18.0;
    if targets {
        row(
            y,
            &|p| {
                painter.circle_stroke(p, 5.0, Stroke::new(1.5, theme::PENDING));
            },
            "pending target",
        );
        y += 18.0;
    }
    row(
        y,
        &|p| {
            painter.circle_stroke(p, 7.0, Stroke::new(2.0, theme::NEXT));
            painter.circle_filled(p, 2.5, theme::NEXT);
        },
        if targets { "next target" } else { "emptiest region" },
    );
    y += 18.0;
    row(
        y,
        &|p| {
            painter.circle_filled(p, 5.0, theme::CAPTURED);
        },
        "captured pose",
    );
}

/// What the field sphere draws: directions as they are (the field, not negated).
pub struct FieldScene<'a> {
    pub title: &'a str,
    /// Samples of each of MotionCal's 100 regions (the calibrated points).
    pub cells: &'a [usize; 100],
    /// The raw points about the fitted centre, in units of the radius (grey).
    pub before: &'a [[f64; 3]],
    /// The calibrated points in units of the field (coloured).
    pub after: &'a [[f64; 3]],
    /// The live field direction (an arrow).
    pub arrow: Option<[f64; 3]>,
}

/// The field's sphere: the 100 regions shaded by how many points fell in each (empty ones
/// an outline), the points before and after calibration, the live field's arrow.
pub fn show_field(ui: &mut Ui, view: &mut SphereView, scene: &FieldScene, size: Vec2) -> egui::Response {
    let (response, pr) = backdrop(ui, view, size, scene.title, "drag to turn · double-click to reset");
    let rect = response.rect;
    let painter = ui.painter_at(rect);
    // A region's disc: 100 equal areas of 4π/100 sr each have a radius of about 0.2 rad.
    let disc = 0.1 * pr.radius;
    let mut cells: Vec<(Pos2, bool, usize)> = (0..100)
        .map(|r| {
            let (p, f) = pr.project(crate::calib::mag::coverage::ideal(r));
            (p, f, scene.cells[r])
        })
        .collect();
    cells.sort_by_key(|c| c.1);
    for (p, front, n) in cells {
        let fade = |c: Color32| if front { c } else { theme::dim(c) };
        if n == 0 {
            painter.circle_stroke(p, disc, Stroke::new(1.2, fade(theme::WARN)));
        } else {
            let k = (n as f32 / 10.0).min(1.0);
            let c = Color32::from_rgb((40.0 + 20.0 * k) as u8, (110.0 + 90.0 * k) as u8, (90.0 + 40.0 * k) as u8);
            painter.circle_filled(p, disc, fade(c).gamma_multiply(0.55));
        }
    }
    let dot = |d: &[f64; 3], c: Color32| {
        let (p, front) = pr.project(*d);
        painter.circle_filled(p, 1.6, if front { c } else { theme::dim(c) });
    };
    // At most 2 000 of each: enough to see the shape, cheap to draw.
    let every = |n: usize| n.div_ceil(2000).max(1);
    for d in scene.before.iter().step_by(every(scene.before.len())) {
        dot(d, theme::GREY);
    }
    for d in scene.after.iter().step_by(every(scene.after.len())) {
        dot(d, theme::SKY);
    }
    if let Some(m) = scene.arrow {
        let n = (m[0] * m[0] + m[1] * m[1] + m[2] * m[2]).sqrt();
        if n > 0.0 {
            let (tip, front) = pr.project(m.map(|v| v / n));
            let c = if front { theme::NEXT } else { theme::NEXT.gamma_multiply(0.7) };
            let dir = (tip - pr.center).normalized();
            let shaft_end = tip - dir * 12.0;
            painter.line_segment([pr.center, shaft_end], Stroke::new(4.0, c));
            let side = vec2(-dir.y, dir.x) * 7.0;
            painter.add(Shape::convex_polygon(vec![tip, shaft_end + side, shaft_end - side], c, Stroke::NONE));
        }
    }
    let font = FontId::proportional(12.0);
    let (x, mut y) = (rect.right() - 168.0, rect.bottom() - 74.0);
    for (draw, text) in
        [(0, "region with points"), (1, "empty region"), (2, "calibrated field"), (3, "raw, about the centre")]
    {
        let p = pos2(x, y);
        match draw {
            0 => painter.circle_filled(p, 5.0, Color32::from_rgb(60, 200, 130).gamma_multiply(0.55)),
            1 => painter.circle_stroke(p, 5.0, Stroke::new(1.2, theme::WARN)),
            2 => painter.circle_filled(p, 2.5, theme::SKY),
            _ => painter.circle_filled(p, 2.5, theme::GREY),
        };
        painter.text(pos2(x + 14.0, y), Align2::LEFT_CENTER, text, font.clone(), theme::GREY);
        y += 17.0;
    }
    response
}
