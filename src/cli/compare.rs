//! `plumb compare`: the paper's two tables for groups of result files.

use std::fmt::Write as _;
use std::path::PathBuf;

use clap::{ArgAction, Args};
use serde_json::{Map, Value, json};

use super::Failure;
use super::calibrate::param_unit;
use crate::calib::model::{N_PARAMS, PARAM_NAMES};
use crate::calib::stats::{Summary, TestResult, anova, f_test, summarise, t_test};
use crate::io::result_file::ResultFile;

#[derive(Debug, Args)]
pub struct CompareArgs {
    /// A group: its name, then its result files (give --group at least twice).
    #[arg(id = "group", long = "group", num_args = 2.., value_names = ["NAME", "FILE"], action = ArgAction::Append, required = true)]
    pub group_values: Vec<String>,
    /// The groups as given, one `[NAME, FILE…]` per `--group` (filled from the matches).
    #[arg(skip)]
    pub groups: Vec<Vec<String>>,
    /// Significance level.
    #[arg(long, default_value_t = 0.05)]
    pub alpha: f64,
    /// Welch's t-test instead of the pooled-variance one.
    #[arg(long)]
    pub welch: bool,
    /// Print JSON instead of the tables.
    #[arg(long)]
    pub json: bool,
    /// Compare files from different devices or units anyway.
    #[arg(long)]
    pub force: bool,
}

struct Group {
    name: String,
    values: Vec<[f64; N_PARAMS]>,
    summaries: Vec<Summary>,
}

pub fn run(a: CompareArgs) -> Result<(), Failure> {
    let bad = |m: String| Failure::bad_input(anyhow::anyhow!(m));
    if a.groups.len() < 2 {
        return Err(bad("give at least two groups: --group NAME FILE… --group NAME FILE…".into()));
    }
    if !(a.alpha > 0.0 && a.alpha < 1.0) {
        return Err(bad(format!("--alpha must be between 0 and 1, got {}", a.alpha)));
    }
    let mut first: Option<(String, String, PathBuf)> = None;
    let mut groups = Vec::new();
    for g in &a.groups {
        let (name, files) = g.split_first().ok_or_else(|| bad("--group needs a name and files".into()))?;
        let mut values = Vec::new();
        for f in files {
            let path = PathBuf::from(f);
            let r = ResultFile::read(&path).map_err(bad)?;
            let key = (r.metadata.device.clone(), r.accelerometer.input_units.name().to_string());
            match &first {
                None => first = Some((key.0, key.1, path.clone())),
                Some((dev, units, p0))
                    if !a.force && (&key.1 != units || (!dev.is_empty() && !key.0.is_empty() && &key.0 != dev)) =>
                {
                    return Err(bad(format!(
                        "{} is from device '{}' in {} but {} is from '{}' in {}: they cannot be compared (use --force to compare anyway)",
                        path.display(),
                        key.0,
                        key.1,
                        p0.display(),
                        dev,
                        units
                    )));
                }
                _ => {}
            }
            values.push(r.accelerometer.params.to_array());
        }
        let summaries = (0..N_PARAMS)
            .map(|i| summarise(&values.iter().map(|v| v[i]).collect::<Vec<_>>()))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| bad(format!("group '{name}': {e}")))?;
        groups.push(Group { name: name.clone(), values, summaries });
    }
    let units = crate::calib::recording::Units::Mps2;
    let units =
        first.as_ref().map(|f| if f.1 == "raw" { crate::calib::recording::Units::Raw } else { units }).unwrap_or(units);
    let pairs: Vec<(usize, usize)> =
        (0..groups.len()).flat_map(|i| ((i + 1)..groups.len()).map(move |j| (i, j))).collect();
    let tests: Vec<Vec<(TestResult, TestResult)>> = pairs
        .iter()
        .map(|&(i, j)| {
            (0..N_PARAMS)
                .map(|p| {
                    (
                        f_test(&groups[i].summaries[p], &groups[j].summaries[p]),
                        t_test(&groups[i].summaries[p], &groups[j].summaries[p], a.welch),
                    )
                })
                .collect()
        })
        .collect();
    let anovas: Option<Vec<TestResult>> = (groups.len() > 2).then(|| {
        (0..N_PARAMS)
            .map(|p| {
                let cols: Vec<Vec<f64>> = groups.iter().map(|g| g.values.iter().map(|v| v[p]).collect()).collect();
                let refs: Vec<&[f64]> = cols.iter().map(|c| c.as_slice()).collect();
                anova(&refs)
            })
            .collect()
    });
    if a.json {
        super::out(&format!(
            "{}\n",
            serde_json::to_string_pretty(&to_json(&groups, &pairs, &tests, anovas.as_deref(), &a)).unwrap_or_default()
        ));
    } else {
        super::out(&tables(&groups, &pairs, &tests, anovas.as_deref(), &a, units));
    }
    Ok(())
}

fn num(v: Option<f64>) -> Value {
    v.filter(|x| x.is_finite()).map(Value::from).unwrap_or(Value::Null)
}

fn to_json(
    groups: &[Group],
    pairs: &[(usize, usize)],
    tests: &[Vec<(TestResult, TestResult)>],
    anovas: Option<&[TestResult]>,
    a: &CompareArgs,
) -> Value {
    let mut gs = Map::new();
    for g in groups {
        let mut ps = Map::new();
        for (i, s) in g.summaries.iter().enumerate() {
            ps.insert(PARAM_NAMES[i].into(), json!({"mean": s.mean, "sd": s.sd, "repeatability": s.repeatability}));
        }
        gs.insert(g.name.clone(), json!({"n": g.values.len(), "params": ps}));
    }
    let ts: Vec<Value> = pairs
        .iter()
        .zip(tests)
        .map(|(&(i, j), row)| {
            let mut ps = Map::new();
            for (k, (f, t)) in row.iter().enumerate() {
                let note: Vec<String> = [f.note.clone(), t.note.clone()].into_iter().flatten().collect();
                ps.insert(
                    PARAM_NAMES[k].into(),
                    json!({"f": num(f.statistic), "f_p": num(f.p), "t": num(t.statistic), "t_df": num(Some(t.df.0)), "t_p": num(t.p), "note": if note.is_empty() { Value::Null } else { Value::from(note.join("; ")) }}),
                );
            }
            json!({"a": groups[i].name, "b": groups[j].name, "params": ps})
        })
        .collect();
    let mut out =
        json!({"groups": gs, "tests": ts, "alpha": a.alpha, "t_test": if a.welch { "welch" } else { "pooled" }});
    if let Some(an) = anovas {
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

fn p_text(r: &TestResult, alpha: f64) -> String {
    match r.p {
        Some(p) if r.significant(alpha) => format!("{p:.3} *"),
        Some(p) => format!("{p:.3}"),
        None => "—".into(),
    }
}

fn tables(
    groups: &[Group],
    pairs: &[(usize, usize)],
    tests: &[Vec<(TestResult, TestResult)>],
    anovas: Option<&[TestResult]>,
    a: &CompareArgs,
    units: crate::calib::recording::Units,
) -> String {
    let mut s = String::new();
    let _ =
        writeln!(s, "Table 1 — per group: mean, standard deviation (n − 1), repeatability (95 %) = t(0.975, n − 1)·s");
    let _ = write!(s, "{:<6} {:<16}", "param", "unit");
    for g in groups {
        let _ = write!(s, " | {:^44}", format!("{} (n = {})", g.name, g.values.len()));
    }
    let _ = writeln!(s);
    let _ = write!(s, "{:<6} {:<16}", "", "");
    for _ in groups {
        let _ = write!(s, " | {:>14} {:>14} {:>14}", "mean", "sd", "repeatability");
    }
    let _ = writeln!(s);
    for i in 0..N_PARAMS {
        let _ = write!(s, "{:<6} {:<16}", PARAM_NAMES[i], param_unit(i, units));
        for g in groups {
            let m = &g.summaries[i];
            let _ = write!(s, " | {:>14.6e} {:>14.3e} {:>14.3e}", m.mean, m.sd, m.repeatability);
        }
        let _ = writeln!(s);
    }
    for (&(i, j), row) in pairs.iter().zip(tests) {
        let _ = writeln!(
            s,
            "\nTable 2 — {} vs {}: F-test of variances (H1: σ differ) and {} t-test of means (H1: μ differ); * = significant at α = {}",
            groups[i].name,
            groups[j].name,
            if a.welch { "Welch" } else { "pooled" },
            a.alpha
        );
        let _ = writeln!(s, "{:<6} {:>10} {:>9} {:>10} {:>7} {:>9}  note", "param", "F", "p (F)", "t", "df", "p (t)");
        for (k, (f, t)) in row.iter().enumerate() {
            let note: Vec<String> = [f.note.clone(), t.note.clone()].into_iter().flatten().collect();
            let _ = writeln!(
                s,
                "{:<6} {:>10} {:>9} {:>10} {:>7.2} {:>9}  {}",
                PARAM_NAMES[k],
                f.statistic.map(|v| format!("{v:.4}")).unwrap_or_else(|| "—".into()),
                p_text(f, a.alpha),
                t.statistic.map(|v| format!("{v:.4}")).unwrap_or_else(|| "—".into()),
                t.df.0,
                p_text(t, a.alpha),
                note.join("; ")
            );
        }
    }
    if let Some(an) = anovas {
        let _ = writeln!(s, "\nOne-way ANOVA of the means over all {} groups", groups.len());
        for (k, r) in an.iter().enumerate() {
            let _ = writeln!(
                s,
                "{:<6} F = {:>10}  df = ({}, {})  p = {}  {}",
                PARAM_NAMES[k],
                r.statistic.map(|v| format!("{v:.4}")).unwrap_or_else(|| "—".into()),
                r.df.0,
                r.df.1,
                p_text(r, a.alpha),
                r.note.clone().unwrap_or_default()
            );
        }
    }
    s
}
