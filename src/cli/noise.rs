//! `plumb noise`: the Allan deviation of a still recording, the IEEE 952 coefficients
//! per axis with their units, and Kalibr's `imu.yaml`.

use std::fmt::Write as _;
use std::path::PathBuf;

use clap::Args;

use super::Failure;
use super::args::ReadArgs;
use crate::calib::noise::{self, NoiseError};
use crate::io::noise as out;
use crate::io::result_file::write_atomically;

#[derive(Debug, Args)]
pub struct NoiseArgs {
    #[command(flatten)]
    pub read: ReadArgs,
    /// Evaluate the curve at these cluster times, s (comma-separated), instead of 10 per decade.
    #[arg(long, value_name = "S,S,…", value_delimiter = ',')]
    pub tau: Option<Vec<f64>>,
    /// Print the curves and coefficients as JSON (SI units).
    #[arg(long)]
    pub json: bool,
    /// Write the curves as CSV: sensor,axis,tau_s,adev,lo,hi (SI units).
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Write Kalibr's imu.yaml.
    #[arg(long, value_name = "FILE")]
    pub kalibr: Option<PathBuf>,
    /// The rostopic written into imu.yaml.
    #[arg(long, default_value = "/imu0")]
    pub rostopic: String,
    /// Use only the samples between these times, s (e.g. 0,50 for a still start).
    #[arg(long, value_name = "START,END", value_delimiter = ',')]
    pub between: Option<Vec<f64>>,
    /// A device model's specification (TOML): each axis's white-noise density judged
    /// against its `[noise]` limits with its interval; exit 4 when any fails.
    #[arg(long, value_name = "FILE")]
    pub spec: Option<PathBuf>,
}

/// Keep the samples with t in [t0, t1] (the gyroscope's by its own times).
fn crop(rec: &mut crate::calib::recording::Recording, t0: f64, t1: f64) {
    use crate::calib::recording::Times;
    let keep = |times: &Times| (times.partition_point(|t| t < t0), times.partition_point(|t| t <= t1));
    let (a, b) = keep(&rec.times);
    if let Some(g) = rec.gyro.as_mut() {
        let (ga, gb) = match rec.gyro_times.as_mut() {
            Some(gt) => {
                let r = keep(gt);
                *gt = gt.slice(r.0..r.1);
                r
            }
            None => (a, b),
        };
        *g = g[ga..gb].to_vec();
    }
    if let Some(t) = rec.temp_c.as_mut() {
        *t = t[a..b].to_vec();
    }
    rec.times = rec.times.slice(a..b);
    rec.acc = rec.acc[a..b].to_vec();
}

/// Recordings larger than this are read block by block (a recording in memory costs about
/// 56 bytes a row, a 3-hour 1 kHz one 600 MB; streamed, the peak is the Allan rings).
pub const STREAM_ABOVE_BYTES: u64 = 128 << 20;

pub fn run(a: NoiseArgs) -> Result<(), Failure> {
    let bad = |m: String| Failure::bad_input(anyhow::anyhow!(m));
    let name = a.read.file.display().to_string();
    // A wrong specification is said before hours of samples are analysed, not after.
    let spec = match &a.spec {
        Some(p) => Some(crate::io::spec::Spec::read(p).map_err(bad)?),
        None => None,
    };
    let big = std::fs::metadata(&a.read.file).is_ok_and(|m| m.is_file() && m.len() > STREAM_ABOVE_BYTES);
    // PLUMB_NOISE_STREAM=1 or 0 chooses the path whatever the size (the tests compare them).
    let stream = match std::env::var("PLUMB_NOISE_STREAM").as_deref() {
        Ok("1") => true,
        Ok("0") => false,
        _ => big,
    };
    if stream && a.between.is_none() && a.read.gyro.is_none() {
        match out::analyse_streamed(&a.read.file, &a.read.options(None), a.tau.as_deref()) {
            Ok(report) => return finish(&a, &name, report, spec.as_ref()),
            Err(out::StreamedError::Read(crate::io::text::ReadError::NotStreamed { .. })) => {}
            Err(out::StreamedError::Read(e)) => return Err(Failure::bad_input(e)),
            Err(out::StreamedError::Noise(e)) => return Err(noise_failure(&name, e)),
        }
    }
    let mut rec = a.read.read(None).map_err(Failure::bad_input)?;
    if let Some(span) = &a.between {
        let [t0, t1] = span[..] else {
            return Err(bad(format!("--between needs two times START,END in seconds, got {} values", span.len())));
        };
        if !(t0.is_finite() && t1.is_finite() && t1 > t0) {
            return Err(bad(format!("--between needs START,END in seconds with END > START, got {t0},{t1}")));
        }
        crop(&mut rec, t0, t1);
        if rec.len() < 2 {
            return Err(bad(format!("{}: no samples between {t0} s and {t1} s", a.read.file.display())));
        }
    }
    let report = noise::analyse(&rec, a.tau.as_deref()).map_err(|e| noise_failure(&name, e))?;
    finish(&a, &name, report, spec.as_ref())
}

fn noise_failure(name: &str, e: NoiseError) -> Failure {
    match e {
        NoiseError::BadInput(m) => {
            Failure::bad_input(anyhow::anyhow!("{name}: {}", m.replace("give them", "give --gyro-units")))
        }
        NoiseError::TooShort(m) => Failure::no_calibration(anyhow::anyhow!("{name}: {m}")),
    }
}

/// Write the files asked for and print the report.
fn finish(
    a: &NoiseArgs,
    name: &str,
    report: noise::NoiseReport,
    spec: Option<&crate::io::spec::Spec>,
) -> Result<(), Failure> {
    let bad = |m: String| Failure::bad_input(anyhow::anyhow!(m));
    let mut notices = report.notices.clone();
    let conformity = match (spec, &a.spec) {
        (Some(s), Some(p)) => Some(s.judge_noise(&report, &p.display().to_string())),
        _ => None,
    };
    if let Some(path) = &a.csv {
        write_atomically(path, out::csv(&report).as_bytes())
            .map_err(|e| bad(format!("{}: cannot write: {e}", path.display())))?;
    }
    if let Some(path) = &a.kalibr {
        let text = out::kalibr_yaml(&report, &a.rostopic, &mut notices).map_err(bad)?;
        write_atomically(path, text.as_bytes()).map_err(|e| bad(format!("{}: cannot write: {e}", path.display())))?;
    }
    if a.json {
        let mut v = out::json(&report);
        if let (Some(c), Some(o)) = (&conformity, v.as_object_mut()) {
            o.insert("conformity".into(), serde_json::to_value(c).unwrap_or_default());
        }
        super::out(&format!("{}\n", serde_json::to_string_pretty(&v).unwrap_or_default()));
    } else {
        let mut text = out::text(&report, name);
        for n in &notices {
            let _ = writeln!(text, "notice: {n}");
        }
        if let Some(p) = &a.kalibr {
            let _ = writeln!(text, "\nKalibr imu.yaml written to {}", p.display());
        }
        if let Some(c) = &conformity {
            text += &crate::io::spec::conformity_table(c);
        }
        super::out(&text);
    }
    match &conformity {
        Some(c) => super::calibrate::conformity_exit_of(c),
        None => Ok(()),
    }
}
