//! One place for colours, strokes and sizes. The palette is Okabe–Ito, which stays
//! distinguishable for the common colour-vision deficiencies; states are also told
//! apart by shape (hollow, filled, ring, cross), never by colour alone.

use egui::{Color32, Stroke};

pub const ORANGE: Color32 = Color32::from_rgb(230, 159, 0);
pub const SKY: Color32 = Color32::from_rgb(86, 180, 233);
pub const GREEN: Color32 = Color32::from_rgb(0, 158, 115);
pub const YELLOW: Color32 = Color32::from_rgb(240, 228, 66);
pub const BLUE: Color32 = Color32::from_rgb(0, 114, 178);
pub const VERMILLION: Color32 = Color32::from_rgb(213, 94, 0);
pub const PURPLE: Color32 = Color32::from_rgb(204, 121, 167);
pub const GREY: Color32 = Color32::from_rgb(150, 156, 168);

/// Axis colours x, y, z (and the norm).
pub const AXIS_X: Color32 = VERMILLION;
pub const AXIS_Y: Color32 = GREEN;
pub const AXIS_Z: Color32 = SKY;
pub const NORM: Color32 = Color32::from_rgb(220, 220, 220);

/// The live gravity arrow.
pub const ARROW: Color32 = ORANGE;
/// The next target.
pub const NEXT: Color32 = YELLOW;
/// Captured poses and targets.
pub const CAPTURED: Color32 = GREEN;
/// Pending targets.
pub const PENDING: Color32 = GREY;

pub const OK: Color32 = GREEN;
pub const WARN: Color32 = ORANGE;
pub const BAD: Color32 = VERMILLION;

pub const SPHERE_FILL: Color32 = Color32::from_rgb(38, 46, 60);
pub const PANEL_DARK: Color32 = Color32::from_rgb(27, 31, 38);

pub fn grid_stroke(front: bool) -> Stroke {
    if front {
        Stroke::new(1.0, Color32::from_rgba_unmultiplied(170, 185, 210, 110))
    } else {
        Stroke::new(1.0, Color32::from_rgba_unmultiplied(170, 185, 210, 35))
    }
}

/// Dim a colour for things on the back of the sphere.
pub fn dim(c: Color32) -> Color32 {
    c.gamma_multiply(0.35)
}

/// A colour for |‖f‖ − g| in mg on a 0 … `max_mg` scale (blue → yellow, colour-blind safe).
pub fn residual_colour(abs_mg: f64, max_mg: f64) -> Color32 {
    let t = (abs_mg / max_mg.max(1e-9)).clamp(0.0, 1.0) as f32;
    let lerp = |a: u8, b: u8| (a as f32 + (b as f32 - a as f32) * t).round() as u8;
    Color32::from_rgb(lerp(BLUE.r(), YELLOW.r()), lerp(BLUE.g(), YELLOW.g()), lerp(BLUE.b(), YELLOW.b()))
}

/// DejaVu Sans and Sans Mono (assets/fonts, DejaVu licence): fallbacks after egui's own
/// fonts for the symbols the wizard uses (✓ ⚠ ▶ ‖ ² ⁻ −) that those lack.
pub fn fonts() -> egui::FontDefinitions {
    use std::sync::Arc;
    let mut fonts = egui::FontDefinitions::default();
    fonts.font_data.insert(
        "dejavu".into(),
        Arc::new(egui::FontData::from_static(include_bytes!("../../assets/fonts/DejaVuSans.ttf"))),
    );
    fonts.font_data.insert(
        "dejavu-mono".into(),
        Arc::new(egui::FontData::from_static(include_bytes!("../../assets/fonts/DejaVuSansMono.ttf"))),
    );
    for (family, name) in [(egui::FontFamily::Proportional, "dejavu"), (egui::FontFamily::Monospace, "dejavu-mono")] {
        let list = fonts.families.entry(family).or_default();
        list.push(name.into());
        if name == "dejavu-mono" {
            list.push("dejavu".into());
        }
    }
    fonts
}

/// Apply Plumb's look to a context: dark, a little larger text, roomy buttons, fonts.
pub fn apply(ctx: &egui::Context) {
    ctx.set_fonts(fonts());
    ctx.set_visuals(egui::Visuals::dark());
    let mut style = (*ctx.global_style()).clone();
    style.spacing.button_padding = egui::vec2(10.0, 6.0);
    style.spacing.item_spacing = egui::vec2(8.0, 6.0);
    for (text_style, size) in [
        (egui::TextStyle::Body, 14.5),
        (egui::TextStyle::Button, 14.5),
        (egui::TextStyle::Heading, 21.0),
        (egui::TextStyle::Small, 11.5),
        (egui::TextStyle::Monospace, 13.5),
    ] {
        if let Some(f) = style.text_styles.get_mut(&text_style) {
            f.size = size;
        }
    }
    ctx.set_global_style(style);
}
