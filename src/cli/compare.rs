//! `plumb compare`: the paper's two tables for groups of result files.

use std::path::PathBuf;

use super::Failure;
use crate::calib::recording::{GyroUnits, Units};
use crate::calib::stats::Comparison;
use crate::io::comparison::{text_tables, to_json};
use crate::io::result_file::ResultFile;
use clap::{ArgAction, Args};

#[derive(Debug, Args)]
pub struct CompareArgs {
    /// A group: its name, then its result files (give --group at least twice).
    #[arg(id = "group", long = "group", num_args = 2.., value_names = ["NAME", "FILE"], action = ArgAction::Append, required_unless_present = "by")]
    pub group_values: Vec<String>,
    /// Group the FILEs by what their results record instead: `procedure` (hand, robot, …;
    /// the paper's comparison) or `estimator` (each result of a pose list counts twice, its
    /// norm and its vector estimate of the same poses).
    #[arg(long, value_enum, conflicts_with = "group", requires = "files")]
    pub by: Option<GroupBy>,
    /// The result files, with --by.
    #[arg(value_name = "FILE")]
    pub files: Vec<PathBuf>,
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

/// `--by`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum GroupBy {
    Procedure,
    Estimator,
}

/// The groups of `--by`: each file's procedure, or each of its estimates.
fn grouped(by: GroupBy, files: &[PathBuf]) -> Result<Vec<Vec<String>>, String> {
    let mut groups: std::collections::BTreeMap<String, Vec<String>> = Default::default();
    for f in files {
        let r = ResultFile::read(f)?;
        let keys: Vec<String> = match by {
            GroupBy::Procedure => {
                vec![if r.metadata.procedure.trim().is_empty() {
                    "unlabelled".into()
                } else {
                    r.metadata.procedure.clone()
                }]
            }
            GroupBy::Estimator => match &r.estimates {
                Some(e) => [("norm", e.norm.is_some()), ("vector", e.vector.is_some())]
                    .iter()
                    .filter(|(_, has)| *has)
                    .map(|(k, _)| k.to_string())
                    .collect(),
                None => vec![r.estimator.clone().unwrap_or_else(|| "norm".into())],
            },
        };
        for k in keys {
            // The estimate rides on the path: `file#norm`, read back below.
            let tag = if by == GroupBy::Estimator { format!("{}#{k}", f.display()) } else { f.display().to_string() };
            groups.entry(k).or_default().push(tag);
        }
    }
    Ok(groups.into_iter().map(|(name, files)| std::iter::once(name).chain(files).collect()).collect())
}

/// A result file, or one of its estimates (`file#norm`, `file#vector`) in its place.
fn read_result(tag: &str) -> Result<(PathBuf, ResultFile), String> {
    if let Some((path, which)) = tag.rsplit_once('#').filter(|(_, w)| matches!(*w, "norm" | "vector")) {
        let mut r = ResultFile::read(std::path::Path::new(path))?;
        let e = r.estimates.as_ref().and_then(|e| if which == "norm" { e.norm.clone() } else { e.vector.clone() });
        if let Some(e) = e {
            r.accelerometer.params = e.params;
            r.accelerometer.sigma = e.sigma;
            r.accelerometer.uncertainty = None;
            r.estimator = Some(which.into());
        }
        return Ok((PathBuf::from(tag), r));
    }
    let path = PathBuf::from(tag);
    ResultFile::read(&path).map(|r| (path, r))
}

pub fn run(mut a: CompareArgs) -> Result<(), Failure> {
    let bad = |m: String| Failure::bad_input(anyhow::anyhow!(m));
    if let Some(by) = a.by {
        a.groups = grouped(by, &a.files).map_err(bad)?;
        if a.groups.len() < 2 {
            return Err(bad(format!(
                "--by {}: the files make {} group(s) ({}); comparing needs two",
                if by == GroupBy::Procedure { "procedure" } else { "estimator" },
                a.groups.len(),
                a.groups.iter().map(|g| g[0].clone()).collect::<Vec<_>>().join(", ")
            )));
        }
    }
    if a.groups.len() < 2 {
        return Err(bad("give at least two groups: --group NAME FILE… --group NAME FILE…".into()));
    }
    if !(a.alpha > 0.0 && a.alpha < 1.0) {
        return Err(bad(format!("--alpha must be between 0 and 1, got {}", a.alpha)));
    }
    let mut first: Option<(String, String, PathBuf)> = None;
    let mut loaded: Vec<(String, Vec<(PathBuf, ResultFile)>)> = Vec::new();
    for g in &a.groups {
        let (name, files) = g.split_first().ok_or_else(|| bad("--group needs a name and files".into()))?;
        let mut results = Vec::new();
        for f in files {
            let (path, r) = read_result(f).map_err(bad)?;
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
            results.push((path, r));
        }
        loaded.push((name.clone(), results));
    }
    // Say which files went into each group, so that a stray one shows.
    let all: Vec<&ResultFile> = loaded.iter().flat_map(|(_, rs)| rs.iter().map(|(_, r)| r)).collect();
    let mut listing = String::new();
    for (name, rs) in &loaded {
        listing += &format!("Group {name}:\n");
        for (p, r) in rs {
            let m = &r.metadata;
            listing += &format!(
                "  {}  device '{}'  source '{}'  {}\n",
                p.display(),
                if m.device.is_empty() { "(none)" } else { &m.device },
                m.source,
                m.created
            );
        }
        if rs.iter().any(|(_, r)| r.metadata.device.is_empty()) {
            eprintln!(
                "plumb: warning: group '{name}' has results with no device name: check that they belong together"
            );
        }
        let devices: std::collections::BTreeSet<&str> = rs.iter().map(|(_, r)| r.metadata.device.as_str()).collect();
        if devices.len() > 1 {
            eprintln!(
                "plumb: warning: group '{name}' mixes devices ({})",
                devices.into_iter().collect::<Vec<_>>().join(", ")
            );
        }
    }
    let units = match first.as_ref() {
        Some(f) if f.1 == "raw" => Units::Raw,
        _ => Units::Mps2,
    };
    // The gyroscope's parameters join when every result has them, in the same units.
    let gyro_units: Vec<Option<GyroUnits>> = all.iter().map(|r| r.gyroscope.as_ref().map(|g| g.input_units)).collect();
    let gyro = match gyro_units.first() {
        Some(Some(u)) if gyro_units.iter().all(|g| *g == Some(*u)) => Some(*u),
        _ => {
            if gyro_units.iter().any(|g| g.is_some()) {
                eprintln!(
                    "plumb: note: only some results (or results in different units) have a gyroscope: its parameters are left out"
                );
            }
            None
        }
    };
    let labels = crate::io::comparison::labels(units, gyro);
    // The magnetometer's join when every result has one in the same units: S where every
    // result claims soft iron, R where every one estimated it.
    let mags: Vec<Option<&crate::io::result_mag::Magnetometer>> = all.iter().map(|r| r.magnetometer.as_ref()).collect();
    let mag_labels = match mags.first() {
        Some(Some(m0)) if mags.iter().all(|m| m.is_some_and(|m| m.input_units == m0.input_units)) => {
            let soft = mags.iter().all(|m| m.is_some_and(|m| m.soft_iron));
            let aligned = mags.iter().all(|m| m.is_some_and(|m| m.aligned));
            crate::io::comparison::mag_labels(m0.input_units, soft, aligned)
        }
        _ => {
            if mags.iter().any(|m| m.is_some()) {
                eprintln!(
                    "plumb: note: only some results (or results in different units) have a magnetometer: its parameters are left out"
                );
            }
            Vec::new()
        }
    };
    let groups = loaded
        .iter()
        .map(|(name, rs)| {
            let rows = rs.iter().map(|(_, r)| {
                let mut v = crate::io::comparison::values(r, &labels);
                if let Some(m) = r.magnetometer.as_ref().filter(|_| !mag_labels.is_empty()) {
                    v.extend(crate::io::comparison::mag_values(m, &mag_labels));
                }
                v
            });
            (name.clone(), rows.collect())
        })
        .collect();
    let params = labels.into_iter().map(|l| l.0).chain(mag_labels.iter().map(|l| l.0.clone())).collect();
    let c = Comparison::new(params, groups, a.welch).map_err(|(name, e)| bad(format!("group '{name}': {e}")))?;
    if a.json {
        super::out(&format!("{}\n", serde_json::to_string_pretty(&to_json(&c, a.alpha)).unwrap_or_default()));
    } else {
        super::out(&format!("{listing}\n{}", text_tables(&c, a.alpha)));
    }
    Ok(())
}
