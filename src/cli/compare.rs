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

pub fn run(a: CompareArgs) -> Result<(), Failure> {
    let bad = |m: String| Failure::bad_input(anyhow::anyhow!(m));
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
    let groups = loaded
        .iter()
        .map(|(name, rs)| (name.clone(), rs.iter().map(|(_, r)| crate::io::comparison::values(r, &labels)).collect()))
        .collect();
    let params = labels.into_iter().map(|l| l.0).collect();
    let c = Comparison::new(params, groups, a.welch).map_err(|(name, e)| bad(format!("group '{name}': {e}")))?;
    if a.json {
        super::out(&format!("{}\n", serde_json::to_string_pretty(&to_json(&c, a.alpha)).unwrap_or_default()));
    } else {
        super::out(&format!("{listing}\n{}", text_tables(&c, a.alpha)));
    }
    Ok(())
}
