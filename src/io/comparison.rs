//! A [`Comparison`] written out: JSON (the `plumb compare --json` shape), the readable
//! tables, CSV and Markdown (the wizard's exports). One table layout for all of them.

use std::fmt::Write as _;

use serde_json::{Map, Value, json};

use crate::calib::model::{N_PARAMS, PARAM_NAMES};
use crate::calib::recording::Units;
use crate::calib::stats::{Comparison, TestResult};

fn num(v: Option<f64>) -> Value {
    v.filter(|x| x.is_finite()).map(Value::from).unwrap_or(Value::Null)
}

fn notes(f: &TestResult, t: &TestResult) -> String {
    [f.note.clone(), t.note.clone()].into_iter().flatten().collect::<Vec<_>>().join("; ")
}

/// `{"groups": {NAME: {"n", "params": {P: {"mean", "sd", "repeatability"}}}}, "tests": [{"a", "b", "params": {P: {"f", "f_p", "t", "t_df", "t_p", "note"}}}], "anova"?, "alpha", "t_test"}`.
pub fn to_json(c: &Comparison, alpha: f64) -> Value {
    let mut gs = Map::new();
    for (g, name) in c.names.iter().enumerate() {
        let mut ps = Map::new();
        for (i, s) in c.summaries[g].iter().enumerate() {
            ps.insert(PARAM_NAMES[i].into(), json!({"mean": s.mean, "sd": s.sd, "repeatability": s.repeatability}));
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
                    PARAM_NAMES[k].into(),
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
                PARAM_NAMES[k].into(),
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

fn tables(c: &Comparison, alpha: f64, units: Units) -> Tables {
    let mut t1_header = vec!["param".to_string(), "unit".to_string()];
    for (g, name) in c.names.iter().enumerate() {
        let n = c.values[g].len();
        t1_header.extend([
            format!("{name} mean (n = {n})"),
            format!("{name} sd"),
            format!("{name} repeatability (95 %)"),
        ]);
    }
    let t1_rows = (0..N_PARAMS)
        .map(|i| {
            let mut row = vec![PARAM_NAMES[i].to_string(), units.param_unit(i).to_string()];
            for s in &c.summaries {
                row.extend([
                    format!("{:.6e}", s[i].mean),
                    format!("{:.3e}", s[i].sd),
                    format!("{:.3e}", s[i].repeatability),
                ]);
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
                .map(|(k, (f, t))| vec![PARAM_NAMES[k].to_string(), stat_text(f.statistic), p_text(f, alpha), stat_text(t.statistic), format!("{:.2}", t.df.0), p_text(t, alpha), notes(f, t)])
                .collect();
            (title, header, rows)
        })
        .collect();
    Tables { t1_header, t1_rows, t2 }
}

/// The readable tables of `plumb compare`.
pub fn text_tables(c: &Comparison, alpha: f64, units: Units) -> String {
    let t = tables(c, alpha, units);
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
            "{:<6} {:>10} {:>9} {:>10} {:>7} {:>9}  {}",
            header[0], header[1], header[2], header[3], header[4], header[5], header[6]
        );
        for r in rows {
            let _ = writeln!(s, "{:<6} {:>10} {:>9} {:>10} {:>7} {:>9}  {}", r[0], r[1], r[2], r[3], r[4], r[5], r[6]);
        }
    }
    if let Some(an) = &c.anova {
        let _ = writeln!(s, "\nOne-way ANOVA of the means over all {} groups", c.names.len());
        for (k, r) in an.iter().enumerate() {
            let _ = writeln!(
                s,
                "{:<6} F = {:>10}  df = ({}, {})  p = {}  {}",
                PARAM_NAMES[k],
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
pub fn csv(c: &Comparison, alpha: f64, units: Units) -> String {
    let t = tables(c, alpha, units);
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
pub fn markdown(c: &Comparison, alpha: f64, units: Units) -> String {
    let t = tables(c, alpha, units);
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
        let g = |d: f64| -> Vec<[f64; N_PARAMS]> {
            (0..3).map(|k| std::array::from_fn(|i| base[i] + d + 1e-3 * (k as f64 - 1.0) * (1.0 + i as f64))).collect()
        };
        Comparison::new(vec![("hand".into(), g(0.0)), ("robot".into(), g(0.01))], false).unwrap()
    }

    #[test]
    fn csv_and_markdown_carry_both_tables() {
        let c = sample();
        let text = csv(&c, 0.05, Units::Mps2);
        assert!(text.starts_with("param,unit,hand mean (n = 3),hand sd,"));
        assert_eq!(text.lines().filter(|l| l.starts_with("bx,")).count(), 2, "{text}");
        assert!(text.contains("\"hand vs robot: F-test"));
        let md = markdown(&c, 0.05, Units::Mps2);
        assert!(md.contains("### Table 2 — hand vs robot") && md.contains("| bx | "));
        let v = to_json(&c, 0.05);
        assert_eq!(v["groups"]["robot"]["n"], 3);
        assert!(v["tests"][0]["params"]["sx"]["t_p"].as_f64().unwrap() < 0.05);
    }
}
