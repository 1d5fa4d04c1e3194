//! `plumb record SOURCE --duration S --out FILE`: a live source recorded headless into a
//! file that `plumb calibrate` reads. Exit codes: 0 success, 2 bad source description,
//! 4 source could not be opened.

use std::io::Write;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use clap::{Args, ValueEnum};

use super::Failure;
use crate::source::line::{LineConfig, LiveUnits};
use crate::source::run::{TimedSample, open};
use crate::source::spec::SourceSpec;

/// Exit code for a source that could not be opened.
pub const EXIT_SOURCE: i32 = 4;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum LiveUnitsArg {
    Mps2,
    G,
    Counts,
}

#[derive(Debug, Args)]
pub struct RecordArgs {
    /// serial:PORT@BAUD, udp:ADDR:PORT, tcp:HOST:PORT
    pub source: String,
    /// How long to record, s.
    #[arg(long, value_name = "S")]
    pub duration: f64,
    /// The recording to write (CSV t,ax,ay,az in m/s²).
    #[arg(long, short, value_name = "FILE")]
    pub out: PathBuf,
    /// Units the device sends.
    #[arg(long, value_enum, default_value = "mps2")]
    pub units: LiveUnitsArg,
    /// Counts per g for --units counts.
    #[arg(long, value_name = "N", default_value_t = 16384.0)]
    pub counts_per_g: f64,
}

pub fn run(a: RecordArgs) -> Result<(), Failure> {
    let spec: SourceSpec = a.source.parse().map_err(Failure::bad_input)?;
    if matches!(spec, SourceSpec::Sim | SourceSpec::Replay { .. }) {
        return Err(Failure::bad_input(anyhow::anyhow!(
            "record takes a device source (serial, udp, tcp); use plumb simulate for the simulator"
        )));
    }
    if !(a.duration.is_finite() && a.duration > 0.0) {
        return Err(Failure::bad_input(anyhow::anyhow!(
            "--duration must be a positive number of seconds, got {}",
            a.duration
        )));
    }
    let units = match a.units {
        LiveUnitsArg::Mps2 => LiveUnits::Mps2,
        LiveUnitsArg::G => LiveUnits::G,
        LiveUnitsArg::Counts => LiveUnits::Counts { per_g: a.counts_per_g },
    };
    let src = open(&spec, LineConfig { units, ..Default::default() })
        .map_err(|e| Failure { code: EXIT_SOURCE, error: e.into() })?;
    let file = std::fs::File::create(&a.out)
        .map_err(|e| Failure::bad_input(anyhow::anyhow!("{}: cannot write: {e}", a.out.display())))?;
    let mut w = std::io::BufWriter::new(file);
    let io = |e: std::io::Error| Failure::bad_input(anyhow::anyhow!("{}: cannot write: {e}", a.out.display()));
    writeln!(w, "# plumb record; source: {spec}; acceleration in m/s^2 (device units: {:?}); time in s", a.units)
        .map_err(io)?;
    writeln!(w, "t,ax,ay,az").map_err(io)?;
    let end = Instant::now() + Duration::from_secs_f64(a.duration);
    let mut n = 0u64;
    let (mut first, mut last) = (None, 0.0);
    let mut write = |batch: Vec<TimedSample>, w: &mut std::io::BufWriter<std::fs::File>| -> Result<(), Failure> {
        for s in batch {
            first.get_or_insert(s.t_s);
            last = s.t_s;
            n += 1;
            writeln!(w, "{:.6},{},{},{}", s.t_s, s.acc_mps2[0], s.acc_mps2[1], s.acc_mps2[2]).map_err(io)?;
        }
        Ok(())
    };
    while Instant::now() < end {
        if let Ok(batch) = src.samples.recv_timeout(Duration::from_millis(50)) {
            write(batch, &mut w)?;
        }
    }
    // Stopping the source joins its thread, which leaves its final counts in the status.
    let status_cell = src.status.clone();
    drop(src);
    let status = status_cell.lock().map(|s| s.clone()).unwrap_or_default();
    w.flush().map_err(io)?;
    let span = last - first.unwrap_or(last);
    let rate = if span > 0.0 && n > 1 { (n - 1) as f64 / span } else { 0.0 };
    super::out(&format!(
        "Recorded {n} samples at {rate:.1} Hz to {}; {} bad lines, {} over-long lines, {} dropped samples, {} reconnects{}\n",
        a.out.display(),
        status.line.bad,
        status.line.too_long,
        status.dropped_samples,
        status.reconnects,
        status.last_error.map(|e| format!("; last error: {e}")).unwrap_or_default()
    ));
    Ok(())
}
