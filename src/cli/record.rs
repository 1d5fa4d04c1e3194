//! `plumb record SOURCE --duration S --out FILE`: a live source recorded headless into a
//! file that `plumb calibrate` reads. Exit codes: 0 success, 2 bad source description, option
//! or output file, 4 source could not be opened.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use clap::Args;

use super::Failure;
use crate::source::line::{LineConfig, LiveUnits, TimeUnit, UnitsKind, parse_remap};
use crate::source::run::{SourceOptions, open};
use crate::source::spec::SourceSpec;
use crate::source::xsens::{XsensOptions, XsensOutput};

/// Exit code for a source that could not be opened.
pub const EXIT_SOURCE: i32 = 4;

#[derive(Debug, Args)]
pub struct RecordArgs {
    /// serial:PORT@BAUD, udp:ADDR:PORT, tcp:HOST:PORT, sim, replay:FILE[@SPEED] or xsens:PORT[@BAUD]
    pub source: String,
    /// How long to record, s (a replay or the simulator may end sooner).
    #[arg(long, value_name = "S")]
    pub duration: f64,
    /// The recording to write (CSV t,ax,ay,az in m/s²).
    #[arg(long, short, value_name = "FILE")]
    pub out: PathBuf,
    /// Units the device sends.
    #[arg(long, value_enum, default_value = "mps2")]
    pub units: UnitsKind,
    /// Counts per g for --units counts.
    #[arg(long, value_name = "N", default_value_t = 16384.0)]
    pub counts_per_g: f64,
    /// The count at 0 g for --units counts (32768 for unsigned 16-bit converters).
    #[arg(long, value_name = "N", default_value_t = 0.0)]
    pub zero: f64,
    /// Columns of x, y, z (0-based), when the header or column count does not tell.
    #[arg(long, value_name = "X,Y,Z", alias = "acc-cols")]
    pub acc_columns: Option<String>,
    /// Column of the device time (0-based).
    #[arg(long, value_name = "N", alias = "time-col")]
    pub time_column: Option<usize>,
    /// Unit of the device time (auto: from the header's name, else told from the first 32
    /// samples' steps as for a recording, with a notice; the host's clock when no unit fits).
    #[arg(long, value_enum, default_value = "auto")]
    pub time_unit: TimeUnit,
    /// Sensor x, y, z from the device's axes, e.g. `y,-x,z` for a board turned 90° about z.
    #[arg(long, value_name = "AXES", allow_hyphen_values = true)]
    pub remap: Option<String>,
    /// Units of gyroscope columns (`gx,gy,gz` in the header, or numbers 5–7 of 7 or more):
    /// written into the recording's header; otherwise `plumb calibrate` finds them from the
    /// turns between poses, with a notice.
    #[arg(long, value_enum, value_name = "UNITS")]
    pub gyro_units: Option<super::args::GyroUnitsArg>,
    /// Counts per °/s of a raw-count gyroscope (`--gyro-units raw`; the datasheet's
    /// sensitivity, e.g. 131 for an MPU-6050 at ±250 °/s): recorded in °/s.
    #[arg(long, value_name = "N", requires = "gyro_units")]
    pub gyro_counts_per_dps: Option<f64>,
    /// What an Xsens MTi is set to send: its calibrated output, its raw counts, or what it sends already.
    #[arg(long, value_enum, default_value = "calibrated")]
    pub xsens_output: XsensOutput,
    /// Output rate asked of an Xsens MTi, Hz (it answers with the rate it really set); the
    /// rate of a line stream is its own, told from its time column.
    #[arg(long, value_name = "HZ", default_value_t = 100)]
    pub xsens_rate: u16,
}

/// How an Xsens MTi is set up from these options.
pub fn xsens_options(a: &RecordArgs) -> XsensOptions {
    XsensOptions {
        output: a.xsens_output,
        rate_hz: a.xsens_rate,
        raw_counts_per_g: a.counts_per_g,
        ..Default::default()
    }
}

/// The line configuration these options give.
pub fn line_config(a: &RecordArgs) -> anyhow::Result<LineConfig> {
    let units = LiveUnits::of(a.units, a.counts_per_g, a.zero).map_err(|e| anyhow::anyhow!("--counts-per-g: {e}"))?;
    let acc_cols = match &a.acc_columns {
        None => None,
        Some(t) => {
            let v: Vec<usize> = t
                .split(',')
                .map(|c| c.trim().parse::<usize>())
                .collect::<Result<_, _>>()
                .map_err(|_| anyhow::anyhow!("--acc-columns '{t}': expected three column numbers like 4,5,6"))?;
            let [x, y, z] = v[..] else {
                anyhow::bail!("--acc-columns '{t}': expected three column numbers like 4,5,6")
            };
            Some([x, y, z])
        }
    };
    let remap = match &a.remap {
        None => LineConfig::default().remap,
        Some(t) => parse_remap(t).map_err(|why| anyhow::anyhow!("--remap '{t}': {why}"))?,
    };
    Ok(LineConfig {
        time_col: a.time_column,
        time_scale: a.time_unit.scale(),
        acc_cols,
        units,
        remap,
        gyro_units: a.gyro_units.map(Into::into),
        gyro_counts_per_dps: match a.gyro_counts_per_dps {
            Some(c) if !(c.is_finite() && c > 0.0) => anyhow::bail!("--gyro-counts-per-dps must be positive, got {c}"),
            Some(_) if a.gyro_units.map(Into::into) != Some(crate::calib::recording::GyroUnits::Raw) => {
                anyhow::bail!("--gyro-counts-per-dps goes with --gyro-units raw")
            }
            c => c,
        },
    })
}

pub fn run(a: RecordArgs) -> Result<(), Failure> {
    let spec: SourceSpec = a.source.parse().map_err(Failure::bad_input)?;
    if !(a.duration.is_finite() && a.duration > 0.0) {
        return Err(Failure::bad_input(anyhow::anyhow!(
            "--duration must be a positive number of seconds, got {}",
            a.duration
        )));
    }
    let line = line_config(&a).map_err(Failure::bad_input)?;
    // The source thread writes the file as samples arrive, so an interrupted run keeps them.
    let src =
        open(&spec, SourceOptions { line, record_to: Some(a.out.clone()), xsens: xsens_options(&a) }).map_err(|e| {
            Failure { code: if e.recording { super::EXIT_BAD_INPUT } else { EXIT_SOURCE }, error: e.into() }
        })?;
    let end = Instant::now() + Duration::from_secs_f64(a.duration);
    let (mut n, mut first, mut last) = (0u64, None, 0.0);
    while Instant::now() < end {
        match src.samples.recv_timeout(Duration::from_millis(50)) {
            Ok(batch) => {
                for s in &batch {
                    first.get_or_insert(s.t_s);
                    last = s.t_s;
                }
                n += batch.len() as u64;
            }
            Err(crossbeam_channel::RecvTimeoutError::Timeout) => {}
            Err(crossbeam_channel::RecvTimeoutError::Disconnected) => break, // a replay ended
        }
    }
    // Stopping the source joins its thread, which flushes the file and leaves its final counts.
    let status_cell = src.status.clone();
    drop(src);
    let status = status_cell.lock().map(|s| s.clone()).unwrap_or_default();
    let span = last - first.unwrap_or(last);
    let rate = if span > 0.0 && n > 1 { (n - 1) as f64 / span } else { 0.0 };
    for n in &status.line.notices {
        eprintln!("plumb: notice: {n}");
    }
    let last_error = status.last_error.clone().map(|e| format!("; last error: {e}")).unwrap_or_default();
    let counts = if status.xsens.is_some() {
        // An MTi's own counts follow on the next lines; lines of text do not apply.
        String::new()
    } else {
        format!("; {} bad lines, {} over-long lines", status.line.bad, status.line.too_long)
    };
    // One count of dropped samples: an MTi's packet counter where there is one.
    let dropped = status.xsens.as_ref().map_or(status.dropped_samples, |x| x.dropped_samples);
    super::out(&format!(
        "Recorded {} samples at {rate:.1} Hz to {}{counts}, {dropped} dropped samples, {} reconnects{last_error}\n",
        status.recorded,
        a.out.display(),
        status.reconnects,
    ));
    if let Some(x) = &status.xsens {
        if x.product_code.is_none() && x.device_id.is_none() && x.frames == 0 {
            return Err(Failure {
                code: EXIT_SOURCE,
                error: anyhow::anyhow!(
                    "{}: the Xsens device never answered in {:.1} s (no device id, no frame){last_error}: is it an MTi, at this baud rate, and powered?",
                    a.source,
                    a.duration
                ),
            });
        }
        super::out(&xsens_summary(x));
    }
    if status.recorded == 0 && n == 0 {
        return Err(Failure {
            code: EXIT_SOURCE,
            error: anyhow::anyhow!(
                "{}: no sample arrived in {:.1} s{last_error}: check that the device is connected and sending, and the address, port or baud rate",
                a.source,
                a.duration
            ),
        });
    }
    Ok(())
}

/// What an MTi recording went through, in a few lines.
pub fn xsens_summary(x: &crate::source::xsens::XsensInfo) -> String {
    let or = |v: &Option<String>| v.clone().unwrap_or_else(|| "?".into());
    let mut s = format!(
        "Xsens {} (device id {}, firmware {}); output: {}\n",
        or(&x.product_code),
        or(&x.device_id),
        or(&x.firmware),
        or(&x.output)
    );
    s += &format!(
        "{} frames, {} bad frames, {} bytes skipped, {} samples dropped (packet counter), {} clipped (never averaged into a pose)\n",
        x.frames, x.bad_frames, x.skipped_bytes, x.dropped_samples, x.clipped_samples
    );
    if let (Some(a), Some(b)) = (x.temp_start_c, x.temp_c) {
        s += &format!("temperature {a:.2} °C at the start, {b:.2} °C at the end ({:+.2} °C)\n", b - a);
    }
    for w in &x.warnings {
        s += &format!("warning: {w}\n");
    }
    if let Some(r) = &x.restored {
        s += &format!("{r}\n");
    }
    s
}

#[derive(Debug, Args)]
pub struct VirtualMtiArgs {
    /// The device's end of the line (the other end is what `xsens:` opens).
    pub port: PathBuf,
    /// Device time runs this many times faster than the wall clock.
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    /// Still time on the table before the 30 poses, s.
    #[arg(long, value_name = "S", default_value_t = 30.0)]
    pub initial_still: f64,
    /// Simulator seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

/// Run the virtual MTi until its session has been streamed (or the line closes).
pub fn run_virtual_mti(a: VirtualMtiArgs) -> Result<(), Failure> {
    use crate::calib::simulate::{Script, SimConfig, random_truth, simulate_session};
    use crate::source::virtual_mti::{VirtualMti, VirtualMtiOptions};
    let config = SimConfig { seed: a.seed, ..Default::default() };
    let script = Script { initial_still_s: a.initial_still, ..Default::default() };
    let rec = simulate_session(config, random_truth(a.seed), script, None);
    let span = rec.times.last().unwrap_or(0.0);
    let mut o = VirtualMtiOptions::new(rec);
    o.speed = a.speed;
    let mti = VirtualMti::spawn(&a.port, o).map_err(|e| Failure { code: EXIT_SOURCE, error: anyhow::anyhow!(e) })?;
    super::out(&format!(
        "virtual MTi-300 on {}: {span:.0} s of simulated session at {}× speed\n",
        a.port.display(),
        a.speed
    ));
    while !mti.state().finished && !mti.is_stopped() {
        std::thread::sleep(Duration::from_millis(100));
    }
    let s = mti.state();
    super::out(&format!("sent {} frames\n", s.sent));
    Ok(())
}
