//! `plumb compare`: the paper's two tables for groups of result files.

use std::path::PathBuf;

use super::Failure;
use crate::calib::recording::Units;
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
        groups.push((name.clone(), values));
    }
    let units = match first.as_ref() {
        Some(f) if f.1 == "raw" => Units::Raw,
        _ => Units::Mps2,
    };
    let c = Comparison::new(groups, a.welch).map_err(|(name, e)| bad(format!("group '{name}': {e}")))?;
    if a.json {
        super::out(&format!("{}\n", serde_json::to_string_pretty(&to_json(&c, a.alpha)).unwrap_or_default()));
    } else {
        super::out(&text_tables(&c, a.alpha, units));
    }
    Ok(())
}
