//! A printable calibration report: one self-contained HTML file (inline CSS and SVG, no
//! scripts, no external resources) that any browser prints to PDF on A4.

use std::fmt::Write as _;

use super::result_file::{ResultFile, mg};
use crate::calib::model::{PARAM_NAMES, norm3};
use crate::calib::recording::Units;

fn esc(s: &str) -> String {
    if s.trim().is_empty() {
        return "—".into();
    }
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// The page's head, style and the calibration's particulars (`gravity` in words, or what
/// stands for it).
fn head(m: &super::result_file::Metadata, gravity: &str) -> String {
    let mut s = String::new();
    let _ = write!(
        s,
        r#"<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>IMU calibration — {device}</title>
<style>
@page {{ size: A4; margin: 14mm; }}
body {{ font-family: "DejaVu Sans", Arial, sans-serif; font-size: 10pt; color: #1b1f26; max-width: 182mm; margin: 0 auto; }}
h1 {{ font-size: 17pt; margin: 0 0 2mm; }} h2 {{ font-size: 12pt; margin: 6mm 0 2mm; border-bottom: 1px solid #bbb; }}
table {{ border-collapse: collapse; width: 100%; }} td, th {{ padding: 1px 6px; text-align: right; }}
th {{ background: #eef1f5; }} td:first-child, th:first-child {{ text-align: left; }}
tr:nth-child(even) td {{ background: #f7f8fa; }} .mono {{ font-family: "DejaVu Sans Mono", monospace; }}
.meta td {{ text-align: left; }} .warn {{ color: #a64b00; }} .ok {{ color: #00734f; }}
.figs {{ display: flex; gap: 4mm; flex-wrap: wrap; }} .fig {{ flex: 1 1 80mm; }} .fig svg {{ width: 100%; height: auto; }}
.small {{ font-size: 8.5pt; color: #555; }} .poses td, .poses th {{ font-size: 8pt; white-space: nowrap; }}
</style></head><body>
<h1>IMU calibration report</h1>
<table class="meta"><tr><td>Device</td><td>{device} · {serial}</td><td>Operator</td><td>{operator}</td></tr>
<tr><td>Procedure</td><td>{procedure}</td><td>Created</td><td>{created}</td></tr>
<tr><td>Source</td><td colspan="3">{source}</td></tr>
<tr><td>Notes</td><td colspan="3">{notes}</td></tr>
<tr><td>Gravity</td><td colspan="3">{gravity}</td></tr>
<tr><td>Software</td><td colspan="3">{software}</td></tr></table>
"#,
        device = esc(&m.device),
        serial = esc(&m.serial),
        operator = esc(&m.operator),
        procedure = esc(&m.procedure),
        created = esc(&m.created),
        source = esc(&m.source),
        notes = esc(&m.notes),
        gravity = esc(gravity),
        software = esc(&m.software),
    );
    s
}

/// The report for a result file.
pub fn html(r: &ResultFile) -> String {
    let units = r.accelerometer.input_units;
    let g = r.gravity.value;
    let mut s = head(&r.metadata, &r.gravity.describe());
    let _ = write!(
        s,
        r#"<h2>Result</h2>
<p>Model <span class="mono">f = (K T)<sup>−1</sup> (f<sub>m</sub> − b)</span>, K = diag(sx, sy, sz), T = [[1, −a_yz, a_zy], [0, 1, −a_zx], [0, 0, 1]]; f in m/s², raw readings and biases in {u}, misalignments in rad. {n} poses.
RMS of ‖f‖ − g over the poses: <b>{before:.3} mg before</b>, <b class="ok">{after:.4} mg after</b>.</p>
<table><tr><th>parameter</th><th>value</th><th>± 1σ</th><th>unit</th></tr>
"#,
        u = units.label(),
        n = r.poses.len(),
        before = r.fit.rms_before_mg,
        after = r.fit.rms_after_mg
    );
    let (p, sg) = (r.accelerometer.params.to_array(), r.accelerometer.sigma.to_array());
    param_rows(&mut s, &PARAM_NAMES, &p, &sg, r.fit.solve.residual_variance, |i| units.param_unit(i));
    warning_list(&mut s, &r.warnings, "Every parameter is well determined by these poses.");
    known_section(&mut s, r);
    if let Some(gy) = &r.gyroscope {
        gyro_section(&mut s, gy);
    }
    if let Some(mag) = &r.magnetometer {
        mag_section(&mut s, mag);
    }
    let _ = write!(
        s,
        r#"<h2>Figures</h2><div class="figs"><div class="fig">{}<p class="small">Coverage: each pose's reading direction (up in the sensor frame), upper (z ≥ 0) and lower hemisphere seen from above and from below.</p></div>
<div class="fig">{}{}<p class="small">‖f‖ − g per pose in mg, before and after calibration (each on its own scale).</p></div></div>
"#,
        coverage_svg(r),
        bars_svg("before", &r.poses.iter().map(|p| mg(p.residual_before, g)).collect::<Vec<_>>(), "#8a909c"),
        bars_svg("after", &r.poses.iter().map(|p| mg(p.residual, g)).collect::<Vec<_>>(), "#d98c00"),
    );
    s.push_str(r#"<h2>Poses</h2><table class="poses"><tr><th>#</th><th>t start (s)</th><th>t end (s)</th><th>samples</th><th>mean reading x, y, z</th><th>before (mg)</th><th>after (mg)</th></tr>"#);
    for (i, q) in r.poses.iter().enumerate() {
        let _ = write!(
            s,
            r#"<tr><td>{}</td><td>{:.2}</td><td>{:.2}</td><td>{}</td><td class="mono">{:.3}, {:.3}, {:.3}</td><td class="mono">{:+.3}</td><td class="mono">{:+.4}</td></tr>"#,
            i + 1,
            q.t_start,
            q.t_end,
            q.samples,
            q.mean[0],
            q.mean[1],
            q.mean[2],
            mg(q.residual_before, g),
            mg(q.residual, g)
        );
    }
    s.push_str("</table>\n");
    if units == Units::Raw {
        s.push_str(r#"<p class="small">Raw counts: "before" uses the data-derived per-axis scale and offset.</p>"#);
    }
    s.push_str("</body></html>\n");
    s
}

/// The report with a noise section: the calibration's report with the section before its
/// end, or, without a calibration, a page of its own.
pub fn html_noise(r: Option<&ResultFile>, noise: &crate::calib::noise::NoiseReport, source: &str) -> String {
    let section = super::noise::html_section(noise, source);
    match r {
        Some(r) => html(r).replacen("</body></html>", &format!("{section}</body></html>"), 1),
        None => format!(
            r#"<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>IMU noise report</title>
<style>
@page {{ size: A4; margin: 14mm; }}
body {{ font-family: "DejaVu Sans", Arial, sans-serif; font-size: 10pt; color: #1b1f26; max-width: 182mm; margin: 0 auto; }}
h1 {{ font-size: 17pt; margin: 0 0 2mm; }} h2 {{ font-size: 12pt; margin: 6mm 0 2mm; border-bottom: 1px solid #bbb; }}
table {{ border-collapse: collapse; width: 100%; margin-bottom: 3mm; }} td, th {{ padding: 1px 6px; text-align: right; }}
th {{ background: #eef1f5; }} td:first-child, th:first-child {{ text-align: left; }}
.figs {{ display: flex; gap: 4mm; flex-wrap: wrap; }} .fig {{ flex: 1 1 80mm; }} .fig svg {{ width: 100%; height: auto; }}
</style></head><body>
<h1>IMU noise report</h1>
{section}</body></html>
"#
        ),
    }
}

/// The rows of a parameter table (value, ± 1σ or the word for a σ that is not a number,
/// unit), and its end; `residual_variance` is the fit's (NaN: no degrees of freedom).
fn param_rows(
    s: &mut String,
    names: &[&str],
    p: &[f64],
    sigma: &[f64],
    residual_variance: f64,
    unit: impl Fn(usize) -> &'static str,
) {
    for (i, name) in names.iter().enumerate() {
        let sg = match crate::calib::fit::missing_sigma_word(residual_variance) {
            _ if sigma[i].is_finite() => format!("{:.3e}", sigma[i]),
            "held" => "held (not estimated)".into(),
            word => format!("{word} (no degrees of freedom)"),
        };
        let _ = writeln!(
            s,
            r#"<tr><td class="mono">{name}</td><td class="mono">{:.9}</td><td class="mono">{sg}</td><td>{}</td></tr>"#,
            p[i],
            unit(i)
        );
    }
    s.push_str("</table>\n");
}

/// Poses of known orientation: the list, the mount Q, both estimates of the same poses and
/// the vector residual per pose.
fn known_section(s: &mut String, r: &ResultFile) {
    let (Some(e), Some(o)) = (&r.estimates, &r.orientations) else { return };
    let _ = write!(
        s,
        r#"<h2>Known orientations</h2>
<p>Pose list <b>{}</b>, matched {}; the parameters above are the <b>{}</b> estimate.</p>
"#,
        esc(&o.list),
        if o.matched_by == crate::calib::orientations::Match::Order {
            "in capture order"
        } else {
            "by nearest direction"
        },
        esc(r.estimator.as_deref().unwrap_or("norm"))
    );
    if let Some(m) = &r.mount {
        let _ = writeln!(
            s,
            r#"<p>Mount Q (fixture → sensor, Q = R<sub>z</sub>(yaw) R<sub>y</sub>(pitch) R<sub>x</sub>(roll)): roll <span class="mono">{:+.3} ± {:.3}</span> mrad, pitch <span class="mono">{:+.3} ± {:.3}</span> mrad, yaw <span class="mono">{:+.3} ± {:.3}</span> mrad (± 1σ).</p>"#,
            m.roll, m.sigma.roll, m.pitch, m.sigma.pitch, m.yaw, m.sigma.yaw
        );
    }
    s.push_str("<table><tr><th>parameter</th><th>norm</th><th>± 1σ</th><th>vector</th><th>± 1σ</th></tr>\n");
    let cell = |x: Option<&super::result_file::Estimate>, i: usize| match x {
        Some(e) => (format!("{:.9}", e.params.to_array()[i]), format!("{:.3e}", e.sigma.to_array()[i])),
        None => ("—".into(), "—".into()),
    };
    for (i, name) in PARAM_NAMES.iter().enumerate() {
        let ((n, ns), (v, vs)) = (cell(e.norm.as_ref(), i), cell(e.vector.as_ref(), i));
        let _ = writeln!(
            s,
            r#"<tr><td class="mono">{name}</td><td class="mono">{n}</td><td class="mono">{ns}</td><td class="mono">{v}</td><td class="mono">{vs}</td></tr>"#
        );
    }
    s.push_str("</table>\n");
    if let Some(why) = &e.norm_note {
        let _ = writeln!(s, r#"<p class="small">No norm estimate: {}.</p>"#, esc(why));
    }
    s.push_str(r#"<table class="poses"><tr><th>pose</th><th>listed</th><th>listed direction</th><th>‖h − g Q u‖ (mg)</th><th>angle (mrad)</th></tr>"#);
    for p in &o.poses {
        let num = |v: f64| if v.is_finite() { format!("{v:.4}") } else { "—".into() };
        let _ = write!(
            s,
            r#"<tr><td>{}</td><td>{}</td><td>{}</td><td class="mono">{}</td><td class="mono">{}</td></tr>"#,
            p.pose,
            p.listed.map(|l| l.to_string()).unwrap_or_else(|| "—".into()),
            esc(&p.label),
            num(p.residual_mg),
            num(p.residual_mrad)
        );
    }
    s.push_str("</table>\n");
}

/// Warnings as a list, or the sentence that says there are none.
fn warning_list(s: &mut String, warnings: &[String], none: &str) {
    if warnings.is_empty() {
        let _ = write!(s, r#"<p class="ok">{none}</p>"#);
    } else {
        s.push_str("<ul>");
        for w in warnings {
            let _ = write!(s, r#"<li class="warn">{}</li>"#, esc(w));
        }
        s.push_str("</ul>");
    }
}

/// The gyroscope: model, parameters ± 1σ, bias source, warnings, the error after each turn.
fn gyro_section(s: &mut String, g: &super::result_file::Gyroscope) {
    use crate::calib::gyro::GYRO_PARAM_NAMES;
    let _ = write!(
        s,
        r#"<h2>Gyroscope</h2>
<p>Model <span class="mono">ω = (K T)<sup>−1</sup> (ω<sub>m</sub> − b)</span>, T = [[1, −a_yz, a_zy], [a_xz, 1, −a_zx], [−a_xy, a_yx, 1]]; ω in rad/s, raw readings and biases in {u}, misalignments in rad. Bias: {b}. Direction after each of the {n} turns between poses, RMS: <b>{before:.3}° before</b>, <b class="ok">{after:.4}° after</b>.</p>
<table><tr><th>parameter</th><th>value</th><th>± 1σ</th><th>unit</th></tr>
"#,
        u = g.input_units.label(),
        b = esc(&g.bias_source.describe()),
        n = g.transitions.len(),
        before = g.fit.rms_before_deg,
        after = g.fit.rms_after_deg
    );
    let (p, sg) = (g.params.to_array(), g.sigma.to_array());
    param_rows(s, &GYRO_PARAM_NAMES, &p, &sg, g.fit.solve.residual_variance, |i| g.input_units.param_unit(i));
    warning_list(s, &g.warnings, "Every gyroscope parameter is well determined by these turns.");
    let before: Vec<f64> = g.transitions.iter().map(|t| t.residual_before_deg).collect();
    let after: Vec<f64> = g.transitions.iter().map(|t| t.residual_deg).collect();
    let _ = writeln!(
        s,
        r#"<div class="figs"><div class="fig" style="max-width: 90mm">{}{}<p class="small">Direction error after each turn, degrees, before and after calibration (each on its own scale).</p></div></div>"#,
        bars_svg("before", &before, "#8a909c"),
        bars_svg("after", &after, "#d98c00")
    );
}

fn coverage_svg(r: &ResultFile) -> String {
    let p = r.accelerometer.params;
    let dirs: Vec<[f64; 3]> = r
        .poses
        .iter()
        .map(|q| {
            let f = p.apply(q.mean);
            let n = norm3(f).max(1e-12);
            [f[0] / n, f[1] / n, f[2] / n]
        })
        .collect();
    let mut s = String::from(
        r#"<svg viewBox="0 0 300 160" xmlns="http://www.w3.org/2000/svg" role="img" aria-label="pose coverage">"#,
    );
    for (cx, label, upper) in [(78.0, "z up (seen from +z)", true), (222.0, "z down (seen from −z)", false)] {
        let _ = write!(
            s,
            r##"<circle cx="{cx}" cy="80" r="62" fill="#eef1f5" stroke="#8a909c"/><circle cx="{cx}" cy="80" r="31" fill="none" stroke="#c9ced6" stroke-dasharray="3 3"/>"##
        );
        let _ = write!(
            s,
            r##"<line x1="{}" y1="80" x2="{}" y2="80" stroke="#d55e00"/><text x="{}" y="84" font-size="9" fill="#d55e00">x</text>"##,
            cx,
            cx + 62.0,
            cx + 64.0
        );
        let ysign = if upper { -1.0 } else { 1.0 };
        let _ = write!(
            s,
            r##"<line x1="{cx}" y1="80" x2="{cx}" y2="{}" stroke="#009e73"/><text x="{}" y="{}" font-size="9" fill="#009e73">y</text>"##,
            80.0 + ysign * 62.0,
            cx + 3.0,
            80.0 + ysign * 66.0 + 3.0
        );
        let _ =
            write!(s, r##"<text x="{cx}" y="156" font-size="10" text-anchor="middle" fill="#1b1f26">{label}</text>"##);
        for d in dirs.iter().filter(|d| (d[2] >= 0.0) == upper) {
            let (x, y) = (cx + 62.0 * d[0], 80.0 + ysign * 62.0 * d[1]);
            let _ = write!(
                s,
                r##"<circle cx="{x:.1}" cy="{y:.1}" r="3.2" fill="#009e73" stroke="#fff" stroke-width="0.8"/>"##
            );
        }
    }
    s.push_str("</svg>");
    s
}

fn bars_svg(name: &str, v: &[f64], colour: &str) -> String {
    // A title band above the bars (so the name never sits on one), the scale in the left
    // margin inside the plot band, and a gap below (so stacked charts' labels never meet).
    let (w, h, left, top, bottom) = (300.0, 90.0, 38.0, 13.0, 84.0);
    let max = v.iter().fold(0.0f64, |a, b| a.max(b.abs())).max(1e-9);
    let n = v.len().max(1) as f64;
    let bw = (w - left - 4.0) / n;
    let mut s = format!(
        r#"<svg viewBox="0 0 {w} {h}" xmlns="http://www.w3.org/2000/svg" role="img" aria-label="residuals {name}">"#
    );
    // Values that are never negative (angles) stand on the bottom line; others on the middle.
    let signed = v.iter().any(|x| *x < 0.0);
    let (mid, half) = if signed { ((top + bottom) / 2.0, (bottom - top) / 2.0) } else { (bottom, bottom - top) };
    let low = if signed { format!("−{max:.3}") } else { "0".into() };
    let _ = write!(
        s,
        r##"<text x="{left}" y="10" font-size="9" font-weight="bold">{name}</text><line x1="{left}" y1="{mid}" x2="{w}" y2="{mid}" stroke="#8a909c" stroke-width="0.6"/><text x="{}" y="{}" font-size="8" text-anchor="end">{max:.3}</text><text x="{}" y="{bottom}" font-size="8" text-anchor="end">{low}</text>"##,
        left - 3.0,
        top + 7.0,
        left - 3.0
    );
    for (i, r) in v.iter().enumerate() {
        let bh = (r.abs() / max) * half;
        let y = if *r >= 0.0 { mid - bh } else { mid };
        let _ = write!(
            s,
            r#"<rect x="{:.2}" y="{y:.2}" width="{:.2}" height="{bh:.2}" fill="{colour}"/>"#,
            left + i as f64 * bw + 0.15 * bw,
            0.7 * bw
        );
    }
    s.push_str("</svg>");
    s
}

/// The report of a magnetometer alone (a file with no accelerometer).
pub fn html_mag(r: &super::result_file::MagResultFile) -> String {
    let mut s = head(&r.metadata, "not used (a magnetometer alone)");
    mag_section(&mut s, &r.magnetometer);
    s.push_str("</body></html>\n");
    s
}

/// The magnetometer: model, parameters ± 1σ, the field expected and measured, MotionCal's
/// metrics against their gates, the checks, the warnings, |m| and the dip per still pose.
fn mag_section(s: &mut String, m: &super::result_mag::Magnetometer) {
    use crate::calib::mag::MAG_PARAM_NAMES;
    use crate::calib::mag::coverage::{FIT_ERROR_LIMIT, GAPS_FULL, VARIANCE_GATE, WOBBLE_GATE};
    let f = &m.field;
    let _ = write!(
        s,
        r#"<h2>Magnetometer</h2>
<p>Model <span class="mono">m = R S (m<sub>raw</sub> − b)</span>: b the hard-iron offset in {u} (subtracted), S symmetric soft iron relative to the fitted radius, R = exp([r]×) into the accelerometer's frame (r in rad{aligned}); m in {out}. {n} samples, {k} fitted.{hard}</p>
<p>Expected field: {exp}. Measured radius {radius}. Inclination: {incl}. RMS of the radius residual <b>{before:.2} % before</b> (about the sphere), <b class="ok">{after:.3} % after</b> ({rms:.4} {out}).</p>
<table><tr><th>parameter</th><th>value</th><th>± 1σ</th><th>unit</th></tr>
"#,
        u = esc(m.input_units.label()),
        aligned = if m.aligned { "" } else { "; not estimated: no still poses with an accelerometer" },
        out = esc(&m.output_unit),
        n = m.samples,
        k = m.samples_fitted,
        hard = if m.soft_iron {
            String::new()
        } else {
            r#" <b class="warn">Hard iron only: the coverage is too thin to claim S (kept as fitted, σ not given, not exported).</b>"#.into()
        },
        exp = esc(&f.expected_ut.map(|v| format!("{v:.3} µT ({})", f.source)).unwrap_or_else(|| f.source.clone())),
        radius = esc(&match f.radius_ut {
            Some(r) => format!("{:.6} {} = {r:.3} µT", f.radius, m.input_units.label()),
            None => format!("{:.6} {}", f.radius, m.input_units.label()),
        }),
        incl = esc(&format!(
            "measured {}, expected {}",
            f.inclination_deg.map(|v| format!("{v:.2}°")).unwrap_or_else(|| "not measured".into()),
            f.expected_inclination_deg.map(|v| format!("{v:.2}°")).unwrap_or_else(|| "unknown".into())
        )),
        before = m.rms_before_percent,
        after = m.rms_percent,
        rms = m.rms,
    );
    let p = m.params.to_array();
    for i in 0..MAG_PARAM_NAMES.len() {
        let sigma = m.sigma_text(i, |s| format!("{s:.3e}"));
        let _ = writeln!(
            s,
            r#"<tr><td class="mono">{}</td><td class="mono">{:.9}</td><td class="mono">{sigma}</td><td>{}</td></tr>"#,
            MAG_PARAM_NAMES[i],
            p[i],
            esc(m.input_units.param_unit(i))
        );
    }
    s.push_str("</table>\n");
    let c = &m.coverage;
    s.push_str(r#"<table><tr><th>coverage (MotionCal)</th><th>value</th><th>gate</th><th></th></tr>"#);
    for (name, v, gate) in [
        ("gaps", c.gaps, GAPS_FULL),
        ("variance", c.variance, VARIANCE_GATE),
        ("wobble", c.wobble, WOBBLE_GATE),
        ("fit error", c.fit_error, FIT_ERROR_LIMIT),
    ] {
        let (word, class) = if v < gate { ("passes", "ok") } else { ("over", "warn") };
        let _ = write!(
            s,
            r#"<tr><td>{name}</td><td class="mono">{v:.2} %</td><td class="mono">&lt; {gate:.1} %</td><td class="{class}">{word}</td></tr>"#
        );
    }
    s.push_str("</table>\n<ul>");
    for k in &m.checks {
        let _ = write!(
            s,
            r#"<li class="{}">{} {}: {}</li>"#,
            if k.passed { "ok" } else { "warn" },
            if k.passed { "✓" } else { "✗" },
            esc(&k.name),
            esc(&k.detail)
        );
    }
    s.push_str("</ul>");
    warning_list(s, &m.warnings, "No magnetometer warning.");
    if !m.poses.is_empty() {
        let before: Vec<f64> = m.poses.iter().map(|p| p.magnitude_raw).collect();
        let after: Vec<f64> = m.poses.iter().map(|p| p.magnitude).collect();
        let dip: Vec<f64> = m.poses.iter().map(|p| p.inclination_deg).filter(|d| d.is_finite()).collect();
        let _ = writeln!(
            s,
            r#"<div class="figs"><div class="fig">{}{}<p class="small">|m| per still pose: before in {}, after in {} (each on its own scale).</p></div><div class="fig">{}<p class="small">Dip (inclination) per still pose, degrees.</p></div></div>"#,
            bars_svg("before", &before, "#8a909c"),
            bars_svg("after", &after, "#3d8fd1"),
            esc(m.input_units.label()),
            esc(&m.output_unit),
            bars_svg("dip", &dip, "#b05aa0")
        );
    }
}
