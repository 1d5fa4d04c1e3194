//! `plumb export` and `plumb report`.

use std::path::PathBuf;

use clap::{Args, ValueEnum};

use super::Failure;
use super::args::UnitsArg;
use crate::calib::recording::Units;
use crate::io::export::{ExportOptions, Format, export, read_imutk};
use crate::io::result_file::{ResultFile, write_atomically};

/// A format name from [`Format::ALL`].
fn parse_format(name: &str) -> Result<Format, String> {
    Format::parse(name).ok_or_else(|| {
        let names: Vec<&str> = Format::ALL.iter().map(|(_, n)| *n).collect();
        format!("unknown format '{name}': one of {}", names.join(", "))
    })
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FromArg {
    /// A Plumb result file.
    Plumb,
    /// An imu_tk `.calib` file.
    Imutk,
}

#[derive(Debug, Args)]
pub struct ExportArgs {
    /// The result file (or an imu_tk .calib with --from imutk).
    pub input: PathBuf,
    /// Target format: json, yaml, csv, imutk, ardupilot, px4, c-header.
    #[arg(long, value_parser = parse_format)]
    pub to: Format,
    /// Input format.
    #[arg(long, value_enum, default_value = "plumb")]
    pub from: FromArg,
    /// Units of an imported imu_tk file's raw readings.
    #[arg(long, value_enum, default_value = "raw")]
    pub units: UnitsArg,
    /// Write here instead of stdout.
    #[arg(long, short, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// ArduPilot / PX4 IMU number (1 … 3).
    #[arg(long, value_name = "N")]
    pub imu: Option<u32>,
    /// Convert a raw-count result to m/s² for ardupilot and px4.
    #[arg(long, value_name = "N")]
    pub counts_per_g: Option<f64>,
}

#[derive(Debug, Args)]
pub struct ReportArgs {
    /// The result file.
    pub input: PathBuf,
    /// The HTML report to write.
    #[arg(long, short, value_name = "FILE")]
    pub out: PathBuf,
}

fn load(input: &PathBuf, from: FromArg, units: UnitsArg) -> Result<ResultFile, Failure> {
    let bad = |m: String| Failure::bad_input(anyhow::anyhow!(m));
    match from {
        FromArg::Plumb => ResultFile::read(input).map_err(bad),
        FromArg::Imutk => {
            let name = input.display().to_string();
            let text = std::fs::read_to_string(input).map_err(|e| bad(format!("{name}: cannot read the file: {e}")))?;
            let params = read_imutk(&text, &name).map_err(bad)?;
            let units = match Units::from(units) {
                Units::G => Units::Mps2,
                u => u,
            };
            Ok(ResultFile::imported(params, units, &name, "imported from an imu_tk .calib file (no fit information)"))
        }
    }
}

fn write_out(out: &Option<PathBuf>, text: &str) -> Result<(), Failure> {
    match out {
        Some(p) => write_atomically(p, text.as_bytes())
            .map_err(|e| Failure::bad_input(anyhow::anyhow!("{}: cannot write: {e}", p.display()))),
        None => {
            super::out(text);
            Ok(())
        }
    }
}

pub fn run(a: ExportArgs) -> Result<(), Failure> {
    let r = load(&a.input, a.from, a.units)?;
    let e =
        export(&r, a.to, &ExportOptions { imu: a.imu, counts_per_g: a.counts_per_g }).map_err(Failure::bad_input)?;
    for w in &e.warnings {
        eprintln!("plumb: warning: {w}");
    }
    write_out(&a.out, &e.text)
}

pub fn run_report(a: ReportArgs) -> Result<(), Failure> {
    let r = ResultFile::read(&a.input).map_err(|e| Failure::bad_input(anyhow::anyhow!(e)))?;
    write_out(&Some(a.out.clone()), &crate::io::report::html(&r))?;
    super::out(&format!("Report written to {}\n", a.out.display()));
    Ok(())
}
