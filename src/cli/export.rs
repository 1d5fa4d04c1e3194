//! `plumb export` and `plumb report`.

use std::path::PathBuf;

use clap::{Args, ValueEnum};

use super::Failure;
use super::args::{GyroUnitsArg, UnitsArg};
use crate::calib::recording::{GyroUnits, Units};
use crate::io::export::{ExportOptions, Format, export, read_imutk, read_imutk_gyro};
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
    /// Target format: json, yaml, csv, imutk, imutk-gyro, ardupilot, px4, c-header.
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
    /// The raw reading of zero acceleration, with --counts-per-g (32768 for unsigned 16-bit converters).
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    pub zero: Option<f64>,
    /// Counts per °/s of a raw-count gyroscope, for ardupilot and px4 (rad/s offsets).
    #[arg(long, value_name = "N")]
    pub gyro_counts_per_dps: Option<f64>,
    /// The raw reading of zero rate of a raw-count gyroscope (32768 for unsigned converters).
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    pub gyro_zero: Option<f64>,
    /// With --from imutk: the gyroscope's imu_tk .calib too.
    #[arg(long, value_name = "FILE")]
    pub imutk_gyro: Option<PathBuf>,
    /// Units of the imported gyroscope's raw readings.
    #[arg(long, value_enum, default_value = "raw")]
    pub gyro_units: GyroUnitsArg,
}

#[derive(Debug, Args)]
pub struct ReportArgs {
    /// The result file.
    pub input: PathBuf,
    /// The HTML report to write.
    #[arg(long, short, value_name = "FILE")]
    pub out: PathBuf,
}

fn load(a: &ExportArgs) -> Result<ResultFile, Failure> {
    let bad = |m: String| Failure::bad_input(anyhow::anyhow!(m));
    let read = |p: &PathBuf| {
        let name = p.display().to_string();
        std::fs::read_to_string(p)
            .map(|t| (t, name.clone()))
            .map_err(|e| bad(format!("{name}: cannot read the file: {e}")))
    };
    match a.from {
        FromArg::Plumb => ResultFile::read(&a.input).map_err(bad),
        FromArg::Imutk => {
            let (text, name) = read(&a.input)?;
            let params = read_imutk(&text, &name).map_err(bad)?;
            let units = match Units::from(a.units) {
                Units::G => Units::Mps2,
                u => u,
            };
            eprintln!(
                "plumb: note: {name}: an imu_tk .calib does not say its units; its raw readings are taken as {} (--units to change)",
                units.label()
            );
            let mut r =
                ResultFile::imported(params, units, &name, "imported from an imu_tk .calib file (no fit information)");
            if let Some(g) = &a.imutk_gyro {
                let (text, gname) = read(g)?;
                let gp = read_imutk_gyro(&text, &gname).map_err(bad)?;
                let gu = GyroUnits::from(a.gyro_units);
                eprintln!(
                    "plumb: note: {gname}: the gyroscope's raw readings are taken as {} (--gyro-units to change)",
                    gu.label()
                );
                r.gyroscope = Some(crate::io::result_file::Gyroscope::imported(gp, gu, &gname));
            }
            Ok(r)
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

/// A result of a magnetometer alone: the formats that carry a magnetometer.
fn run_mag_only(a: &ExportArgs, f: &crate::io::result_file::MagResultFile) -> Result<(), Failure> {
    let bad = |m: String| Failure::bad_input(anyhow::anyhow!(m));
    let m = &f.magnetometer;
    let (out, warnings) = match a.to {
        Format::Px4 => {
            let idx = match a.imu.unwrap_or(1) {
                n @ 1..=4 => n - 1,
                n => return Err(bad(format!("--imu {n}: PX4 has magnetometers 1 … 4"))),
            };
            let (t, w) = crate::io::export_mag::px4(m, idx).map_err(bad)?;
            (format!("# Onboard parameters for Vehicle 1\n#\n# Vehicle-Id Component-Id Name Value Type\n{t}"), w)
        }
        Format::Ardupilot => crate::io::export_mag::ardupilot(m, a.imu.unwrap_or(1)).map_err(bad)?,
        Format::Json => (f.to_json() + "\n", Vec::new()),
        Format::Yaml => (serde_yaml_ng::to_string(f).map_err(|e| bad(e.to_string()))?, Vec::new()),
        Format::CHeader => (
            format!(
                "/* Plumb magnetometer calibration — generated, do not edit. */\n#ifndef PLUMB_MAG_CALIBRATION_H\n#define PLUMB_MAG_CALIBRATION_H\n\n{}#endif /* PLUMB_MAG_CALIBRATION_H */\n",
                crate::io::export_mag::c_header_part(m)
            ),
            Vec::new(),
        ),
        other => {
            return Err(bad(format!(
                "{}: a magnetometer alone exports to px4, ardupilot, json, yaml or c-header, not {}",
                a.input.display(),
                Format::ALL.iter().find(|(f, _)| *f == other).map(|x| x.1).unwrap_or("?")
            )));
        }
    };
    for w in &warnings {
        eprintln!("plumb: warning: {w}");
    }
    write_out(&a.out, &out)
}

pub fn run(a: ExportArgs) -> Result<(), Failure> {
    let r = match a.from {
        FromArg::Plumb => {
            match crate::io::result_file::read_any(&a.input).map_err(|e| Failure::bad_input(anyhow::anyhow!(e)))? {
                crate::io::result_file::AnyResult::MagnetometerAlone(f) => return run_mag_only(&a, &f),
                crate::io::result_file::AnyResult::Calibration(r) => *r,
            }
        }
        FromArg::Imutk => load(&a)?,
    };
    let options = ExportOptions {
        imu: a.imu,
        counts_per_g: a.counts_per_g,
        zero: a.zero,
        gyro_counts_per_dps: a.gyro_counts_per_dps,
        gyro_zero: a.gyro_zero,
    };
    let e = export(&r, a.to, &options).map_err(Failure::bad_input)?;
    for w in &e.warnings {
        eprintln!("plumb: warning: {w}");
    }
    write_out(&a.out, &e.text)
}

pub fn run_report(a: ReportArgs) -> Result<(), Failure> {
    let html = match crate::io::result_file::read_any(&a.input).map_err(|e| Failure::bad_input(anyhow::anyhow!(e)))? {
        crate::io::result_file::AnyResult::Calibration(r) => crate::io::report::html(&r),
        crate::io::result_file::AnyResult::MagnetometerAlone(m) => crate::io::report::html_mag(&m),
    };
    write_out(&Some(a.out.clone()), &html)?;
    super::out(&format!("Report written to {}\n", a.out.display()));
    Ok(())
}
