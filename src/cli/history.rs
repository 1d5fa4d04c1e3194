//! Each device's history from the catalogue: `plumb history SERIAL`, `plumb due`, and
//! `plumb catalogue add|refresh|interval`.

use std::fmt::Write as _;
use std::path::PathBuf;

use clap::{Args, Subcommand};

use super::Failure;
use crate::io::catalogue::{
    Catalogue, Entry, day, drift_per_year, normalised_errors, param_order, shown, unexplained_changes,
};

#[derive(Debug, Args)]
pub struct HistoryArgs {
    /// The device's serial number, as the results record it (`--serial`, the wizard's Serial).
    pub serial: String,
    /// The history as JSON: a list in date order, each with `date`, `result`, `certificate`,
    /// `params`, `U` and `en` (keyed by parameter; `en` null for the first).
    #[arg(long)]
    pub json: bool,
}

#[derive(Debug, Args)]
pub struct DueArgs {
    /// Also what falls due within this time from now (`30d`, `2w`, `6months`).
    #[arg(long, value_name = "TIME", value_parser = humantime::parse_duration)]
    pub within: Option<std::time::Duration>,
}

#[derive(Debug, Subcommand)]
pub enum CatalogueCommand {
    /// Index a folder's result and session files too (with its subfolders).
    Add { dir: PathBuf },
    /// Bring the catalogue up to its files, and say what changed.
    Refresh,
    /// Set a device's calibration interval (`365d`, `6months`; the default is 365 days).
    Interval {
        serial: String,
        #[arg(value_parser = humantime::parse_duration)]
        interval: std::time::Duration,
    },
}

#[derive(Debug, Args)]
pub struct CatalogueArgs {
    #[command(subcommand)]
    pub command: CatalogueCommand,
}

fn open() -> Result<Catalogue, Failure> {
    Catalogue::open_home().map_err(|e| Failure::bad_input(anyhow::anyhow!(e)))
}

pub fn catalogue(a: CatalogueArgs) -> Result<(), Failure> {
    let fail = |e: String| Failure::bad_input(anyhow::anyhow!(e));
    let mut c = open()?;
    let r = match a.command {
        CatalogueCommand::Add { dir } => c.add_folder(&dir).map_err(fail)?,
        CatalogueCommand::Refresh => c.refresh().map_err(fail)?,
        CatalogueCommand::Interval { serial, interval } => {
            let days = interval.as_secs_f64() / 86_400.0;
            c.set_interval_days(&serial, days).map_err(fail)?;
            super::out(&format!("{serial}: calibration interval {days:.0} days\n"));
            return Ok(());
        }
    };
    for e in &r.errors {
        eprintln!("plumb: warning: {e} (left out of the catalogue)");
    }
    super::out(&format!(
        "{} calibrations in {}: {} files looked at, {} indexed again, {} gone\n",
        c.len(),
        crate::io::home::catalogue_path().display(),
        r.seen,
        r.indexed,
        r.dropped
    ));
    Ok(())
}

pub fn history(a: HistoryArgs) -> Result<(), Failure> {
    let c = open()?;
    let entries = c.history(&a.serial).map_err(|e| Failure::bad_input(anyhow::anyhow!(e)))?;
    if entries.is_empty() {
        return Err(Failure::bad_input(anyhow::anyhow!(
            "no calibration of serial '{}' in the catalogue ({}): results record the serial with --serial, the wizard with its Serial field; plumb catalogue add DIR indexes more folders",
            a.serial,
            crate::io::home::catalogue_path().display()
        )));
    }
    if a.json {
        let list: Vec<serde_json::Value> = entries
            .iter()
            .enumerate()
            .map(|(i, e)| {
                let en = (i > 0).then(|| normalised_errors(&entries[i - 1], e));
                serde_json::json!({
                    "date": e.date,
                    "result": e.path,
                    "certificate": e.certificate,
                    "model": e.model,
                    "operator": e.operator,
                    "procedure": e.procedure,
                    "params": e.params,
                    "U": e.expanded,
                    "units": e.units,
                    "en": en,
                })
            })
            .collect();
        super::out(&format!("{}\n", serde_json::to_string_pretty(&list).unwrap_or_default()));
        return Ok(());
    }
    super::out(&history_text(&c, &a.serial, &entries));
    Ok(())
}

/// The history in words: the calibrations, each parameter over time with its U and its
/// drift per year, the changes the uncertainties do not explain, and the due date.
pub fn history_text(c: &Catalogue, serial: &str, entries: &[Entry]) -> String {
    let mut s = String::new();
    let last = &entries[entries.len() - 1];
    let interval = c.interval_days(serial);
    let model = if last.model.is_empty() { "(model not recorded)" } else { last.model.as_str() };
    let _ = writeln!(
        s,
        "{model} {serial}: {} calibration(s), {} … {}",
        entries.len(),
        day(&entries[0].date),
        day(&last.date)
    );
    if let Some(d) = crate::io::catalogue::due(last, interval) {
        let left = d.days_left;
        let said = if left < 0.0 { format!("overdue by {:.0} days", -left) } else { format!("in {left:.0} days") };
        let _ = writeln!(s, "next due {} ({said}; interval {interval:.0} days)", day(&d.date));
    }
    let _ = writeln!(s);
    for (i, e) in entries.iter().enumerate() {
        let cert = e.certificate.as_deref().map(|c| format!(", certificate {c}")).unwrap_or_default();
        let or = |v: &str| if v.is_empty() { "—".to_string() } else { v.to_string() };
        let _ =
            writeln!(s, "{:>3}  {}  {} · {}{cert}  {}", i + 1, day(&e.date), or(&e.operator), or(&e.procedure), e.path);
    }
    let drift = drift_per_year(entries);
    let _ = writeln!(s, "\n{:<10} value ± U at each calibration, then the drift per year", "param");
    let mut keys: Vec<(&String, &String)> = last.units.iter().collect();
    keys.sort_by_key(|(k, _)| param_order(k));
    for (k, unit) in keys {
        let mut line = format!("{k:<10}");
        let mut shown_unit = "";
        for e in entries {
            let Some(v) = e.params.get(k) else { continue };
            let (x, u) = shown(k, unit, *v, false);
            shown_unit = u;
            let big = e.expanded.get(k).map(|b| format!(" ± {:.3}", shown(k, unit, *b, true).0)).unwrap_or_default();
            let _ = write!(line, "  {x:.3}{big}");
        }
        if let Some(d) = drift.get(k) {
            let _ = write!(line, "   drift {:+.3} {shown_unit}/year", shown(k, unit, *d, true).0);
        }
        let _ = writeln!(s, "{line}  ({shown_unit})");
    }
    let moved: Vec<String> = unexplained_changes(entries).iter().map(|c| c.describe()).collect();
    if moved.is_empty() && entries.len() > 1 {
        let _ = writeln!(s, "\nEvery change between calibrations lies within their uncertainties (|E_n| ≤ 1).");
    }
    if !moved.is_empty() {
        let _ = writeln!(s, "\nChanges the uncertainties do not explain (|E_n| > 1, E_n = Δ / √(U₁² + U₂²)):");
        for m in moved {
            let _ = writeln!(s, "  ! {m}");
        }
    }
    s
}

pub fn due(a: DueArgs) -> Result<(), Failure> {
    let c = open()?;
    let last = c.last_by_device().map_err(|e| Failure::bad_input(anyhow::anyhow!(e)))?;
    let horizon_days = a.within.map_or(0.0, |d| d.as_secs_f64() / 86_400.0);
    let mut s = String::new();
    let mut n = 0;
    for e in &last {
        let Some(d) = crate::io::catalogue::due(e, c.interval_days(&e.serial)) else { continue };
        let (left, when) = (d.days_left, d.date);
        if left <= horizon_days {
            n += 1;
            let said =
                if left < 0.0 { format!("overdue by {:.0} days", -left) } else { format!("due in {left:.0} days") };
            let _ = writeln!(s, "{:<14} {:<16} last {}  due {}  {said}", e.serial, e.model, day(&e.date), day(&when));
        }
    }
    let within = a.within.map(|d| format!(" or within {}", humantime::format_duration(d))).unwrap_or_default();
    let _ = writeln!(s, "{n} of {} device(s) due now{within}", last.len());
    super::out(&s);
    Ok(())
}
