//! `plumb noise`: the Allan deviation of a still recording, the IEEE 952 coefficients
//! per axis with their units, and Kalibr's `imu.yaml`.

use std::fmt::Write as _;
use std::path::PathBuf;

use clap::Args;
use serde_json::{Value, json};

use super::Failure;
use super::args::ReadArgs;
use crate::calib::allan::{self, AxisNoise};
use crate::calib::gravity::STANDARD_GRAVITY_MPS2;
use crate::calib::recording::{GyroUnits, Units};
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
}

/// One sensor's three axes, in SI units.
struct Sensor {
    name: &'static str,
    units: &'static str,
    axes: Vec<AxisNoise>,
}

/// Per-axis values of a sensor: N, K, B in its units, and in the units people quote
/// (µg/√Hz, µg; °/√h, °/h) when those are SI.
fn describe(s: &Sensor, out: &mut String) {
    let gyro = s.name == "gyroscope";
    let si = s.units != "counts";
    let u = s.units;
    let (n_head, k_head, b_head) = match (gyro, si) {
        (true, true) => {
            ("N rad/s/√Hz (°/√h)".to_string(), "K rad/s²/√Hz".to_string(), "B rad/s (°/h) at τ".to_string())
        }
        (false, true) => ("N m/s²/√Hz (µg/√Hz)".to_string(), "K m/s³/√Hz".to_string(), "B m/s² (µg) at τ".to_string()),
        _ => (format!("N {u}/√Hz"), format!("K {u}/s/√Hz"), format!("B {u} at τ")),
    };
    let _ = writeln!(out, "\n{} ({u})", s.name);
    let _ = writeln!(out, "{:<4} {:>26} {:>28} {:>26}", "axis", n_head, k_head, b_head);
    let quoted_n = |v: f64| match (si, gyro) {
        (false, _) => String::new(),
        (true, true) => format!(" ({:.4})", v.to_degrees() * 60.0),
        (true, false) => format!(" ({:.1})", v / STANDARD_GRAVITY_MPS2 * 1e6),
    };
    let quoted_b = |v: f64| match (si, gyro) {
        (false, _) => String::new(),
        (true, true) => format!(" ({:.2})", v.to_degrees() * 3600.0),
        (true, false) => format!(" ({:.1})", v / STANDARD_GRAVITY_MPS2 * 1e6),
    };
    for (a, n) in ["x", "y", "z"].iter().zip(&s.axes) {
        let nd = match n.n {
            Some(v) => format!("{v:.3e}{}", quoted_n(v)),
            None => "not seen".into(),
        };
        let k = match n.k {
            Some(v) => format!("{v:.3e}"),
            None => format!("not seen (τ up to {:.0} s)", n.tau_max),
        };
        let b = match (n.b, n.tau_b) {
            (Some(v), Some(t)) => format!("{v:.3e}{} at {t:.1} s", quoted_b(v)),
            _ => format!("not seen (τ up to {:.0} s)", n.tau_max),
        };
        let _ = writeln!(out, "{a:<4} {nd:>26} {k:>28} {b:>26}");
    }
}

/// Keep the samples with t in [t0, t1] (the gyroscope's by its own times).
fn crop(rec: &mut crate::calib::recording::Recording, t0: f64, t1: f64) {
    let keep = |times: &[f64]| (times.partition_point(|&t| t < t0), times.partition_point(|&t| t <= t1));
    let (a, b) = keep(&rec.times);
    if let Some(g) = rec.gyro.as_mut() {
        let (ga, gb) = match rec.gyro_times.as_mut() {
            Some(gt) => {
                let r = keep(gt);
                *gt = gt[r.0..r.1].to_vec();
                r
            }
            None => (a, b),
        };
        *g = g[ga..gb].to_vec();
    }
    if let Some(t) = rec.temp_c.as_mut() {
        *t = t[a..b].to_vec();
    }
    rec.times = rec.times[a..b].to_vec();
    rec.acc = rec.acc[a..b].to_vec();
}

fn axis_json(n: &AxisNoise) -> Value {
    json!({
        "tau": n.curve.tau, "adev": n.curve.adev, "lo": n.curve.lo, "hi": n.curve.hi,
        "N": n.n, "N_interval": n.n_interval, "K": n.k, "K_interval": n.k_interval, "B": n.b, "tau_B": n.tau_b,
    })
}

pub fn run(a: NoiseArgs) -> Result<(), Failure> {
    let bad = |m: String| Failure::bad_input(anyhow::anyhow!(m));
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
    let rate = rec.rate_hz;
    let ms: Vec<usize> = match &a.tau {
        Some(taus) => {
            if let Some(t) = taus.iter().find(|t| !(t.is_finite() && **t > 0.0)) {
                return Err(bad(format!("--tau takes positive cluster times in seconds, got {t}")));
            }
            taus.iter().map(|t| (t * rate).round().max(1.0) as usize).collect()
        }
        None => allan::log_sizes(rec.len(), 10),
    };
    let mut notices: Vec<String> = rec.notices.clone();
    // The accelerometer in m/s² (raw counts stay counts, and say so).
    let acc_units = rec.units();
    let mut sensors = Vec::new();
    let column = |v: &[[f64; 3]], i: usize, k: f64| v.iter().map(|s| s[i] * k).collect::<Vec<f64>>();
    // The axes are independent: one per core.
    use rayon::prelude::*;
    let acc_axes: Vec<AxisNoise> =
        (0..3).into_par_iter().map(|i| allan::axis(&column(&rec.acc, i, 1.0), rate, &ms)).collect();
    sensors.push(Sensor {
        name: "accelerometer",
        units: if acc_units == Units::Raw { "counts" } else { "m/s²" },
        axes: acc_axes,
    });
    if let Some((times, gyro)) = rec.gyro_channel() {
        let grate = if times.len() >= 2 {
            (times.len() - 1) as f64 / (times[times.len() - 1] - times[0]).max(f64::MIN_POSITIVE)
        } else {
            rate
        };
        let (k, units) = match rec.gyro_units {
            Some(GyroUnits::Rad) => (1.0, "rad/s"),
            Some(GyroUnits::Deg) => (std::f64::consts::PI / 180.0, "rad/s"),
            Some(GyroUnits::Raw) => (1.0, "counts"),
            None => {
                return Err(bad(
                    "the gyroscope's units cannot be told from a still recording: give --gyro-units rad, deg or raw"
                        .into(),
                ));
            }
        };
        let gms: Vec<usize> = match &a.tau {
            Some(taus) => taus.iter().map(|t| (t * grate).round().max(1.0) as usize).collect(),
            None => allan::log_sizes(gyro.len(), 10),
        };
        let axes = (0..3).into_par_iter().map(|i| allan::axis(&column(gyro, i, k), grate, &gms)).collect();
        sensors.push(Sensor { name: "gyroscope", units, axes });
    }
    // An Allan deviation describes a still sensor.
    let norms: Vec<f64> = rec.acc.iter().map(|v| crate::calib::model::norm3(*v)).collect();
    let mean = norms.iter().sum::<f64>() / norms.len().max(1) as f64;
    let sd = (norms.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / norms.len().max(1) as f64).sqrt();
    if acc_units != Units::Raw && sd > 0.05 * STANDARD_GRAVITY_MPS2 {
        notices.push(format!(
            "warning: the accelerometer's magnitude varies by {sd:.3} m/s² RMS: this recording is not still, and its Allan deviation describes the motion, not the sensor"
        ));
    }
    if sensors.iter().all(|s| s.axes.iter().all(|n| n.n.is_none())) {
        let f = Failure::no_calibration(anyhow::anyhow!(
            "{}: {:.1} s is too short to show any noise coefficient: record at least 60 s still (white noise), and hours for the bias instability and random walk",
            a.read.file.display(),
            rec.duration_s()
        ));
        return Err(f);
    }
    if let Some(path) = &a.csv {
        let mut t = String::from("sensor,axis,tau_s,adev,lo,hi\n");
        for s in &sensors {
            for (ax, n) in ["x", "y", "z"].iter().zip(&s.axes) {
                for i in 0..n.curve.tau.len() {
                    let c = &n.curve;
                    let _ = writeln!(t, "{},{ax},{},{:e},{:e},{:e}", s.name, c.tau[i], c.adev[i], c.lo[i], c.hi[i]);
                }
            }
        }
        write_atomically(path, t.as_bytes()).map_err(|e| bad(format!("{}: cannot write: {e}", path.display())))?;
    }
    if let Some(path) = &a.kalibr {
        let text = kalibr_yaml(&sensors, rate, &a.rostopic, &mut notices).map_err(bad)?;
        write_atomically(path, text.as_bytes()).map_err(|e| bad(format!("{}: cannot write: {e}", path.display())))?;
    }
    if a.json {
        let mut v = json!({"rate_hz": rate, "duration_s": rec.duration_s()});
        for s in &sensors {
            v[s.name] = json!({
                "units": s.units,
                "axes": {"x": axis_json(&s.axes[0]), "y": axis_json(&s.axes[1]), "z": axis_json(&s.axes[2])},
            });
        }
        super::out(&format!("{}\n", serde_json::to_string_pretty(&v).unwrap_or_default()));
    } else {
        let mut out = format!(
            "Recording   {} — {} samples at {rate:.2} Hz ({:.1} s)\nCoefficients IEEE Std 952, continuous time (Kalibr's convention; per sample σ_d = N·√f_s, σ_bd = K/√f_s)\n",
            a.read.file.display(),
            rec.len(),
            rec.duration_s()
        );
        for s in &sensors {
            describe(s, &mut out);
        }
        for n in &notices {
            let _ = writeln!(out, "notice: {n}");
        }
        if let Some(p) = &a.kalibr {
            let _ = writeln!(out, "\nKalibr imu.yaml written to {}", p.display());
        }
        super::out(&out);
    }
    Ok(())
}

/// Kalibr's `imu.yaml`: the worst axis of each coefficient, a comment saying how each was
/// read; a random walk the recording did not show is its upper bound from the longest τ
/// (Kalibr refuses 0), with a comment and a notice.
fn kalibr_yaml(sensors: &[Sensor], rate: f64, topic: &str, notices: &mut Vec<String>) -> Result<String, String> {
    let (Some(acc), Some(gyro)) =
        (sensors.iter().find(|s| s.name == "accelerometer"), sensors.iter().find(|s| s.name == "gyroscope"))
    else {
        return Err(
            "Kalibr's imu.yaml needs both the accelerometer and the gyroscope: this recording has no gyroscope".into(),
        );
    };
    if acc.units != "m/s²" || gyro.units != "rad/s" {
        return Err(format!(
            "Kalibr's imu.yaml is in m/s² and rad/s, but this recording is in {} and {}: give --counts-per-g (and --zero) or --units, and --gyro-units",
            acc.units, gyro.units
        ));
    }
    let mut t = String::from(
        "# Kalibr IMU noise model, written by plumb noise (IEEE Std 952 on the Allan deviation, continuous time).\n",
    );
    let mut value = |s: &Sensor, what: &str, key: &str, t: &mut String| -> Result<(), String> {
        let (worst, axis) = s
            .axes
            .iter()
            .zip(["x", "y", "z"])
            .filter_map(|(n, a)| if what == "N" { n.n } else { n.k }.map(|v| (v, a)))
            .fold(
                (None, ""),
                |best: (Option<f64>, &str), (v, a)| if best.0.is_none_or(|b| v > b) { (Some(v), a) } else { best },
            );
        match (worst, what) {
            (Some(v), "N") => {
                let _ = writeln!(t, "# {key}: the −½ line at τ = 1 s, worst axis ({axis})");
                let _ = writeln!(t, "{key}: {v:.6e}");
            }
            (Some(v), _) => {
                let _ = writeln!(t, "# {key}: the +½ line at τ = 3 s, worst axis ({axis})");
                let _ = writeln!(t, "{key}: {v:.6e}");
            }
            (None, "N") => return Err(format!("the {} shows no white noise: the recording is too short", s.name)),
            (None, _) => {
                let (bound, tmax) = s
                    .axes
                    .iter()
                    .filter_map(|n| n.random_walk_upper_bound().map(|b| (b, n.tau_max)))
                    .fold((0.0f64, 0.0f64), |m, (b, tm)| (m.0.max(b), m.1.max(tm)));
                let _ = writeln!(
                    t,
                    "# {key}: NOT SEEN: the recording (τ up to {tmax:.0} s) is too short to show the random walk; this is its upper bound from the longest τ"
                );
                let _ = writeln!(t, "{key}: {bound:.6e}");
                notices.push(format!(
                    "warning: {key} is an upper bound ({bound:.3e}), not a measurement: record longer (hours) to see the {} random walk",
                    s.name
                ));
            }
        }
        Ok(())
    };
    value(acc, "N", "accelerometer_noise_density", &mut t)?;
    value(acc, "K", "accelerometer_random_walk", &mut t)?;
    value(gyro, "N", "gyroscope_noise_density", &mut t)?;
    value(gyro, "K", "gyroscope_random_walk", &mut t)?;
    let _ = writeln!(t, "rostopic: {topic}\nupdate_rate: {rate:.3}");
    Ok(t)
}
