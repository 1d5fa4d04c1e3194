//! `plumb apply`: calibrated samples from a recording and a result file.

use std::io::Write;
use std::path::PathBuf;

use clap::Args;

use super::Failure;
use super::args::ReadArgs;
use crate::calib::model::norm3;
use crate::io::result_file::ResultFile;
use crate::io::text::{read_recording, sibling};

#[derive(Debug, Args)]
pub struct ApplyArgs {
    /// A result file written by `plumb calibrate --out` or the wizard.
    pub result: PathBuf,
    #[command(flatten)]
    pub read: ReadArgs,
    /// Output CSV (t,fx,fy,fz,norm in m/s²); default FILE.calibrated.csv.
    #[arg(long, short, value_name = "FILE")]
    pub out: Option<PathBuf>,
}

pub fn run(a: ApplyArgs) -> Result<(), Failure> {
    let result = ResultFile::read(&a.result).map_err(|e| Failure::bad_input(anyhow::anyhow!(e)))?;
    let units = result.accelerometer.input_units;
    let rec = read_recording(&a.read.file, &a.read.options(Some(units))).map_err(Failure::bad_input)?;
    if rec.units() != units {
        return Err(Failure::bad_input(anyhow::anyhow!(
            "{} is read as {} but the calibration expects {}: give --units {}",
            a.read.file.display(),
            rec.units().label(),
            units.label(),
            units.name()
        )));
    }
    let out = a.out.unwrap_or_else(|| sibling(&a.read.file, "calibrated.csv"));
    let p = result.accelerometer.params;
    let write = || -> std::io::Result<()> {
        let mut w = std::io::BufWriter::with_capacity(1 << 16, std::fs::File::create(&out)?);
        writeln!(w, "# plumb apply {}; calibrated specific force in m/s^2", a.result.display())?;
        writeln!(w, "t,fx,fy,fz,norm")?;
        for (t, m) in rec.times.iter().zip(&rec.acc) {
            let f = p.apply(*m);
            writeln!(w, "{t:.6},{:.6},{:.6},{:.6},{:.6}", f[0], f[1], f[2], norm3(f))?;
        }
        w.flush()
    };
    write().map_err(|e| Failure::bad_input(anyhow::anyhow!("{}: cannot write: {e}", out.display())))?;
    super::out(&format!("Wrote {} calibrated samples to {}\n", rec.len(), out.display()));
    Ok(())
}
