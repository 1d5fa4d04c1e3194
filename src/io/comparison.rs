//! A [`Comparison`] written out: JSON (the `plumb compare --json` shape), the readable
//! tables, CSV and Markdown (the wizard's exports). One table layout for all of them.

use std::fmt::Write as _;

use serde_json::{Map, Value, json};

use crate::calib::gravity::STANDARD_GRAVITY_MPS2;
use crate::calib::gyro::GYRO_PARAM_NAMES;
use crate::calib::model::PARAM_NAMES;
use crate::calib::recording::{GyroUnits, Units};
use crate::calib::stats::{Comparison, ParamLabel, TestResult};
use crate::io::result_file::ResultFile;

/// The compared parameters with the units the tables show them in (misalignments in
/// mrad, m/s² biases in mg, rad/s or °/s gyroscope biases in °/s; raw counts as they
/// are) and the factor from the file's units to those: the accelerometer's nine, then
/// the gyroscope's twelve (`gyro: Some(units)`).
pub fn labels(acc: Units, gyro: Option<GyroUnits>) -> Vec<(ParamLabel, f64)> {
    let label = |name: String, unit: &str, scale: f64, file_unit: &str| {
        (ParamLabel { name, unit: unit.into(), scale, file_unit: file_unit.into() }, scale)
    };
    let mut out: Vec<(ParamLabel, f64)> = (0..PARAM_NAMES.len())
        .map(|i| {
            let (unit, k) = match (i, acc) {
                (0..=2, Units::Raw) => ("counts/(m/s²)", 1.0),
                (0..=2, _) => ("(m/s²)/(m/s²)", 1.0),
                (3..=5, _) => ("mrad", 1000.0),
                (_, Units::Raw) => ("counts", 1.0),
                _ => ("mg", 1000.0 / STANDARD_GRAVITY_MPS2),
            };
            label(PARAM_NAMES[i].into(), unit, k, acc.param_unit(i))
        })
        .collect();
    if let Some(g) = gyro {
        out.extend((0..GYRO_PARAM_NAMES.len()).map(|i| {
            let (unit, k) = match (i, g) {
                (3..=8, _) => ("mrad", 1000.0),
                (9.., GyroUnits::Rad) => ("°/s", 180.0 / std::f64::consts::PI),
                _ => (g.param_unit(i), 1.0),
            };
            label(format!("gyro {}", GYRO_PARAM_NAMES[i]), unit, k, g.param_unit(i))
        }));
    }
    out
}

/// A result's parameters in the order of [`labels`], scaled to the units shown.
pub fn values(r: &ResultFile, labels: &[(ParamLabel, f64)]) -> Vec<f64> {
    scaled(&r.accelerometer.params.to_array(), r.gyroscope.as_ref().map(|g| g.params.to_array()).as_ref(), labels)
}

/// The accelerometer's (and the gyroscope's) parameters in the order of [`labels`], scaled.
pub fn scaled(acc: &[f64], gyro: Option<&[f64; 12]>, labels: &[(ParamLabel, f64)]) -> Vec<f64> {
    let mut v: Vec<f64> = acc.to_vec();
    if labels.len() > PARAM_NAMES.len()
        && let Some(g) = gyro
    {
        v.extend(g);
    }
    v.iter().zip(labels).map(|(x, (_, k))| x * k).collect()
}

/// The magnetometer's compared parameters: S when every result claims it (soft iron), R in
/// mrad when every result estimated it, b always (input units); each with its index in
/// [`crate::calib::mag::MAG_PARAM_NAMES`].
pub fn mag_labels(units: crate::calib::mag::MagUnits, soft: bool, aligned: bool) -> Vec<(ParamLabel, f64, usize)> {
    use crate::calib::mag::MAG_PARAM_NAMES;
    (0..MAG_PARAM_NAMES.len())
        .filter(|&i| match i {
            0..=5 => soft,
            6..=8 => aligned,
            _ => true,
        })
        .map(|i| {
            let (unit, k) = match i {
                6..=8 => ("mrad", 1000.0),
                _ => (units.param_unit(i), 1.0),
            };
            let p = ParamLabel {
                name: format!("mag {}", MAG_PARAM_NAMES[i]),
                unit: unit.into(),
                scale: k,
                file_unit: units.param_unit(i).into(),
            };
            (p, k, i)
        })
        .collect()
}

/// A magnetometer's parameters in the order of [`mag_labels`], scaled.
pub fn mag_values(m: &crate::io::result_mag::Magnetometer, labels: &[(ParamLabel, f64, usize)]) -> Vec<f64> {
    let p = m.params.to_array();
    labels.iter().map(|(_, k, i)| p[*i] * k).collect()
}

/// A value as people read it: six significant digits, fixed-point from 10⁻⁴ to 10⁶.
pub fn readable(v: f64) -> String {
    if !v.is_finite() {
        return "—".into();
    }
    if v == 0.0 {
        return "0".into();
    }
    let e = v.abs().log10().floor() as i32;
    if (-4..6).contains(&e) { format!("{v:.*}", (5 - e).max(0) as usize) } else { format!("{v:.5e}") }
}

/// `v` to `sig` significant digits, fixed-point where that reads well.
fn significant(v: f64, sig: i32) -> String {
    if !v.is_finite() {
        return "—".into();
    }
    if v == 0.0 {
        return "0".into();
    }
    let e = v.abs().log10().floor() as i32;
    // Rounded to its significant digits first, so that 12 908 shows as 12 900.
    let unit = 10f64.powi(e - sig + 1);
    let r = (v / unit).round() * unit;
    if (-4..6).contains(&e) {
        format!("{r:.*}", (sig - 1 - e).max(0) as usize)
    } else {
        format!("{v:.*e}", (sig - 1).max(0) as usize)
    }
}

/// The nominal value of a dimensionless scale (1, or 180/π for a gyroscope in °/s), whose
/// spreads are shown in ppm of it; `None` for every other parameter.
pub fn ppm_nominal(p: &ParamLabel) -> Option<f64> {
    let scale = matches!(p.name.trim_start_matches("gyro "), "sx" | "sy" | "sz");
    match p.unit.as_str() {
        "(m/s²)/(m/s²)" | "(rad/s)/(rad/s)" if scale => Some(1.0),
        "(°/s)/(rad/s)" if scale => Some(180.0 / std::f64::consts::PI),
        _ => None,
    }
}

/// Table 1's cells of a parameter in a group of `n`: the mean to the digits its standard
/// error (sd/√n) supports (two significant digits of it), the standard deviation and the
/// repeatability to three significant digits — in ppm of the nominal value for a
/// dimensionless scale. The same on screen, in the text tables and in the exports.
pub fn summary_cells(p: &ParamLabel, s: &crate::calib::stats::Summary, n: usize) -> [String; 3] {
    let se = s.sd / (n.max(1) as f64).sqrt();
    let mean = if se.is_finite() && se > 0.0 && s.mean.is_finite() {
        let decimals = (1 - se.log10().floor() as i32).clamp(0, 12) as usize;
        format!("{:.*}", decimals, s.mean)
    } else {
        readable(s.mean)
    };
    match ppm_nominal(p) {
        Some(nominal) => [
            mean,
            format!("{} ppm", significant(s.sd / nominal * 1e6, 3)),
            format!("{} ppm", significant(s.repeatability / nominal * 1e6, 3)),
        ],
        None => [mean, significant(s.sd, 3), significant(s.repeatability, 3)],
    }
}

fn num(v: Option<f64>) -> Value {
    v.filter(|x| x.is_finite()).map(Value::from).unwrap_or(Value::Null)
}

fn notes(f: &TestResult, t: &TestResult) -> String {
    [f.note.clone(), t.note.clone()].into_iter().flatten().collect::<Vec<_>>().join("; ")
}

/// In the result files' own units: `{"groups": {NAME: {"n", "params": {P: {"mean", "sd", "repeatability", "unit"}}}}, "tests": [{"a", "b", "params": {P: {"f", "f_p", "t", "t_df", "t_p", "note"}}}], "anova"?, "alpha", "t_test"}`.
pub fn to_json(c: &Comparison, alpha: f64) -> Value {
    let mut gs = Map::new();
    for (g, name) in c.names.iter().enumerate() {
        let mut ps = Map::new();
        for (i, s) in c.summaries[g].iter().enumerate() {
            // In the result files' own units.
            let p = &c.params[i];
            ps.insert(
                p.name.clone(),
                json!({"mean": s.mean / p.scale, "sd": s.sd / p.scale, "repeatability": s.repeatability / p.scale, "unit": p.file_unit}),
            );
        }
        gs.insert(name.clone(), json!({"n": c.values[g].len(), "params": ps}));
    }
    let tests: Vec<Value> = c
        .tests
        .iter()
        .map(|((a, b), row)| {
            let mut ps = Map::new();
            for (k, (f, t)) in row.iter().enumerate() {
                let note = notes(f, t);
                ps.insert(
                    c.params[k].name.clone(),
                    json!({"f": num(f.statistic), "f_p": num(f.p), "t": num(t.statistic), "t_df": num(Some(t.df.0)), "t_p": num(t.p), "note": if note.is_empty() { Value::Null } else { Value::from(note) }}),
                );
            }
            json!({"a": c.names[*a], "b": c.names[*b], "params": ps})
        })
        .collect();
    let mut out =
        json!({"groups": gs, "tests": tests, "alpha": alpha, "t_test": if c.welch { "welch" } else { "pooled" }});
    if let Some(an) = &c.anova {
        let mut ps = Map::new();
        for (k, r) in an.iter().enumerate() {
            ps.insert(
                c.params[k].name.clone(),
                json!({"f": num(r.statistic), "df": [r.df.0, r.df.1], "p": num(r.p), "note": r.note}),
            );
        }
        out["anova"] = Value::Object(ps);
    }
    out
}

/// A p-value with `*` when significant at `alpha`, or "—".
pub fn p_text(r: &TestResult, alpha: f64) -> String {
    match r.p {
        Some(p) if r.significant(alpha) => format!("{p:.3} *"),
        Some(p) => format!("{p:.3}"),
        None => "—".into(),
    }
}

fn stat_text(v: Option<f64>) -> String {
    v.map(|v| format!("{v:.4}")).unwrap_or_else(|| "—".into())
}

/// Rows of the two tables: (header, rows) for Table 1, then one (title, header, rows) per pair.
struct Tables {
    t1_header: Vec<String>,
    t1_rows: Vec<Vec<String>>,
    t2: Vec<(String, Vec<String>, Vec<Vec<String>>)>,
}

fn tables(c: &Comparison, alpha: f64) -> Tables {
    let mut t1_header = vec!["param".to_string(), "unit".to_string()];
    for (g, name) in c.names.iter().enumerate() {
        let n = c.values[g].len();
        t1_header.extend([
            format!("{name} mean (n = {n})"),
            format!("{name} sd"),
            format!("{name} repeatability (95 %)"),
        ]);
    }
    let t1_rows = (0..c.params.len())
        .map(|i| {
            let mut row = vec![c.params[i].name.clone(), c.params[i].unit.clone()];
            for (g, s) in c.summaries.iter().enumerate() {
                row.extend(summary_cells(&c.params[i], &s[i], c.values[g].len()));
            }
            row
        })
        .collect();
    let kind = if c.welch { "Welch" } else { "pooled" };
    let t2 = c
        .tests
        .iter()
        .map(|((a, b), row)| {
            let title = format!(
                "{} vs {}: F-test of variances (H1: σ differ), {kind} t-test of means (H1: μ differ); * = significant at α = {alpha}",
                c.names[*a], c.names[*b]
            );
            let header = ["param", "F", "p (F)", "t", "df", "p (t)", "note"].map(String::from).to_vec();
            let rows = row
                .iter()
                .enumerate()
                .map(|(k, (f, t))| vec![c.params[k].name.clone(), stat_text(f.statistic), p_text(f, alpha), stat_text(t.statistic), format!("{:.2}", t.df.0), p_text(t, alpha), notes(f, t)])
                .collect();
            (title, header, rows)
        })
        .collect();
    Tables { t1_header, t1_rows, t2 }
}

/// The readable tables of `plumb compare`.
pub fn text_tables(c: &Comparison, alpha: f64) -> String {
    let t = tables(c, alpha);
    let mut s = String::new();
    let _ =
        writeln!(s, "Table 1 — per group: mean, standard deviation (n − 1), repeatability (95 %) = t(0.975, n − 1)·s");
    let widths: Vec<usize> = (0..t.t1_header.len())
        .map(|i| {
            t.t1_rows.iter().map(|r| r[i].chars().count()).chain([t.t1_header[i].chars().count()]).max().unwrap_or(0)
        })
        .collect();
    let line = |row: &[String]| {
        let cells = row.iter().zip(&widths).enumerate();
        cells
            .map(|(i, (v, w))| if i < 2 { format!("{v:<w$}") } else { format!("{v:>w$}") })
            .collect::<Vec<_>>()
            .join("  ")
    };
    let _ = writeln!(s, "{}", line(&t.t1_header));
    for r in &t.t1_rows {
        let _ = writeln!(s, "{}", line(r));
    }
    for (title, header, rows) in &t.t2 {
        let _ = writeln!(s, "\nTable 2 — {title}");
        let _ = writeln!(
            s,
            "{:<11} {:>10} {:>9} {:>10} {:>7} {:>9}  {}",
            header[0], header[1], header[2], header[3], header[4], header[5], header[6]
        );
        for r in rows {
            let _ = writeln!(s, "{:<11} {:>10} {:>9} {:>10} {:>7} {:>9}  {}", r[0], r[1], r[2], r[3], r[4], r[5], r[6]);
        }
    }
    if let Some(an) = &c.anova {
        let _ = writeln!(s, "\nOne-way ANOVA of the means over all {} groups", c.names.len());
        for (k, r) in an.iter().enumerate() {
            let _ = writeln!(
                s,
                "{:<11} F = {:>10}  df = ({}, {})  p = {}  {}",
                c.params[k].name,
                stat_text(r.statistic),
                r.df.0,
                r.df.1,
                p_text(r, alpha),
                r.note.clone().unwrap_or_default()
            );
        }
    }
    s
}

fn csv_field(v: &str) -> String {
    if v.contains([',', '"', '\n']) { format!("\"{}\"", v.replace('"', "\"\"")) } else { v.to_string() }
}

/// Both tables as CSV (a blank line between tables).
pub fn csv(c: &Comparison, alpha: f64) -> String {
    let t = tables(c, alpha);
    let row = |r: &[String]| r.iter().map(|v| csv_field(v)).collect::<Vec<_>>().join(",");
    let mut s = format!("{}\n", row(&t.t1_header));
    for r in &t.t1_rows {
        s += &format!("{}\n", row(r));
    }
    for (title, header, rows) in &t.t2 {
        s += &format!("\n{}\n{}\n", csv_field(title), row(header));
        for r in rows {
            s += &format!("{}\n", row(r));
        }
    }
    s
}

/// Both tables as Markdown.
pub fn markdown(c: &Comparison, alpha: f64) -> String {
    let t = tables(c, alpha);
    let row =
        |r: &[String]| format!("| {} |\n", r.iter().map(|v| v.replace('|', "\\|")).collect::<Vec<_>>().join(" | "));
    let rule = |n: usize| format!("|{}\n", "---|".repeat(n));
    let mut s = String::from("### Table 1 — mean, standard deviation, repeatability (95 %)\n\n");
    s += &row(&t.t1_header);
    s += &rule(t.t1_header.len());
    for r in &t.t1_rows {
        s += &row(r);
    }
    for (title, header, rows) in &t.t2 {
        s += &format!("\n### Table 2 — {title}\n\n");
        s += &row(header);
        s += &rule(header.len());
        for r in rows {
            s += &row(r);
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Comparison {
        let base = [1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.1, 0.2, 0.3];
        let g = |d: f64| -> Vec<Vec<f64>> {
            (0..3).map(|k| (0..9).map(|i| base[i] + d + 1e-3 * (k as f64 - 1.0) * (1.0 + i as f64)).collect()).collect()
        };
        let params = labels(Units::Mps2, None).into_iter().map(|l| l.0).collect();
        Comparison::new(params, vec![("hand".into(), g(0.0)), ("robot".into(), g(0.01))], false).unwrap()
    }

    #[test]
    fn csv_and_markdown_carry_both_tables() {
        let c = sample();
        let text = csv(&c, 0.05);
        assert!(text.starts_with("param,unit,hand mean (n = 3),hand sd,"));
        assert_eq!(text.lines().filter(|l| l.starts_with("bx,")).count(), 2, "{text}");
        assert!(text.contains("\"hand vs robot: F-test"));
        let md = markdown(&c, 0.05);
        assert!(md.contains("### Table 2 — hand vs robot") && md.contains("| bx | "));
        let v = to_json(&c, 0.05);
        assert_eq!(v["groups"]["robot"]["n"], 3);
        assert!(v["tests"][0]["params"]["sx"]["t_p"].as_f64().unwrap() < 0.05);
        // Numbers as people read them, not 1.009999e0: the mean to the digits its standard
        // error supports (0.001/√3 = 0.00058: five decimals), a scale's spreads in ppm to
        // three significant digits (t(0.975, 2)·1000 ppm = 4303 → 4300).
        assert!(text.lines().nth(1).unwrap().starts_with("sx,(m/s²)/(m/s²),1.00000,1000 ppm,4300 ppm,"), "{text}");
        assert!(text.lines().nth(4).unwrap().starts_with("a_yz,mrad,0.0000,0.00400,0.0172,"), "{text}");
        assert!(!text.contains("e0"), "{text}");
    }

    #[test]
    fn significant_digits_and_ppm() {
        assert_eq!(significant(12_908.0, 3), "12900");
        assert_eq!(significant(0.0171234, 3), "0.0171");
        assert_eq!(significant(4.95346e-6 * 1e6, 3), "4.95");
        let sx =
            ParamLabel { name: "gyro sx".into(), unit: "(°/s)/(rad/s)".into(), scale: 1.0, file_unit: String::new() };
        assert_eq!(ppm_nominal(&sx), Some(180.0 / std::f64::consts::PI));
        let bx = ParamLabel { name: "bx".into(), unit: "mg".into(), scale: 1.0, file_unit: String::new() };
        assert_eq!(ppm_nominal(&bx), None);
    }

    #[test]
    fn readable_numbers() {
        assert_eq!(readable(1.009999), "1.01000");
        assert_eq!(readable(1.0123456), "1.01235");
        assert_eq!(readable(-0.0123456789), "-0.0123457");
        assert_eq!(readable(414.4216), "414.422");
        assert_eq!(readable(33123.83), "33123.8");
        assert_eq!(readable(2.5e-7), "2.50000e-7");
        assert_eq!(readable(0.0), "0");
    }
}
