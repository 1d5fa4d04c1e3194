//! `plumb simulate`: a recording of a virtual IMU and its truth.

use std::path::PathBuf;

use clap::Args;

use super::Failure;
use super::args::{UnitsArg, parse_gyro_params, parse_params};
use crate::calib::gravity::STANDARD_GRAVITY_MPS2;
use crate::calib::model::Params;
use crate::calib::simulate::{
    Script, SimConfig, gyro_truth_in_counts, random_gyro_truth, random_truth, simulate_imu_session, truth_in_counts,
};
use crate::io::result_file::write_atomically;

#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Where to write the recording (CSV: t,ax,ay,az,gx,gy,gz; gyroscope in rad/s, or counts with --units raw).
    #[arg(long, short, value_name = "FILE")]
    pub out: PathBuf,
    /// Where to write the true parameters (JSON, same keys as the result file).
    #[arg(long, value_name = "FILE")]
    pub truth: Option<PathBuf>,
    /// RNG seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Number of orientations.
    #[arg(long, default_value_t = 30)]
    pub poses: usize,
    /// Sample rate, Hz.
    #[arg(long, default_value_t = 100.0)]
    pub rate: f64,
    /// Usable still time per pose, s.
    #[arg(long, default_value_t = 2.0)]
    pub pose_seconds: f64,
    /// Still time on the table at the start, s.
    #[arg(long, default_value_t = 30.0)]
    pub initial_still: f64,
    /// White-noise density, µg/√Hz.
    #[arg(long, default_value_t = 150.0)]
    pub noise: f64,
    /// Gravity magnitude, m/s².
    #[arg(long, default_value_t = STANDARD_GRAVITY_MPS2)]
    pub gravity: f64,
    /// Accelerometer output units: m/s² (default), g, or raw counts (then the gyroscope is raw too).
    #[arg(long, value_enum, default_value = "mps2")]
    pub units: UnitsArg,
    /// Counts per g for --units raw.
    #[arg(long, value_name = "N", default_value_t = 16384.0)]
    pub counts_per_g: f64,
    /// Nine true parameters in m/s² form sx,…,bz (default: random from the seed).
    #[arg(long, value_name = "X", value_parser = parse_params, allow_hyphen_values = true)]
    pub params: Option<Params>,
    /// Twelve true gyroscope parameters in rad/s form sx,…,a_yx,bx,by,bz (default: random from the seed).
    #[arg(long, value_name = "X_G", value_parser = parse_gyro_params, allow_hyphen_values = true)]
    pub gyro_params: Option<crate::calib::gyro::GyroParams>,
    /// Gyroscope white-noise density, (°/s)/√Hz.
    #[arg(long, value_name = "D", default_value_t = 0.01)]
    pub gyro_noise: f64,
    /// Gyroscope bias random walk, (°/s)/√s.
    #[arg(long, value_name = "K", default_value_t = 2e-4)]
    pub gyro_bias_walk: f64,
    /// Accelerometer bias random walk (IEEE 952's K), µg/√s.
    #[arg(long, value_name = "K", default_value_t = 0.0)]
    pub bias_walk: f64,
    /// Accelerometer bias instability (IEEE 952's B: flicker floor of the Allan deviation / 0.664), µg.
    #[arg(long, value_name = "B", default_value_t = 0.0)]
    pub bias_instability: f64,
    /// Gyroscope bias instability (B), °/h.
    #[arg(long, value_name = "B", default_value_t = 0.0)]
    pub gyro_bias_instability: f64,
    /// Counts per °/s of the gyroscope for --units raw.
    #[arg(long, value_name = "N", default_value_t = 16.4)]
    pub gyro_counts_per_dps: f64,
    /// Largest turn about the vertical in a move between poses, degrees (default 45; 180 with
    /// --mag, so that the turns sweep the field around the sensor as a hand does).
    #[arg(long, value_name = "DEG")]
    pub yaw: Option<f64>,
    /// A robot or fixture session: the poses of this list (a built-in set — 6, 12, 18, 24,
    /// robot30 — or a CSV of `ux,uy,uz` or `roll,pitch` rows), in its order, after a still
    /// start flat on the table (+z up in the fixture's frame), each held exactly (no hand
    /// tremor); `--poses` is then not used.
    #[arg(long, value_name = "LIST")]
    pub orientations: Option<String>,
    /// The fixture's rotation into the sensor frame, roll,pitch,yaw in mrad
    /// (Q = R_z(yaw) R_y(pitch) R_x(roll)); written to the truth file as `mount`.
    #[arg(long, value_name = "R,P,Y", value_parser = parse_mount, allow_hyphen_values = true, requires = "orientations")]
    pub mount: Option<[f64; 3]>,
    /// Add a magnetometer (µT, columns mx,my,mz) with hard and soft iron and an alignment drawn
    /// from the seed; its truth goes to the truth file's `magnetometer` section.
    #[arg(long)]
    pub mag: bool,
    /// The Earth's field the magnetometer sees: total intensity, µT.
    #[arg(long, value_name = "UT", default_value_t = 48.0, requires = "mag")]
    pub mag_field: f64,
    /// Its inclination, degrees (down positive).
    #[arg(long, value_name = "DEG", default_value_t = 64.0, requires = "mag", allow_hyphen_values = true)]
    pub mag_inclination: f64,
    /// The magnetometer's white noise, µT per sample.
    #[arg(long, value_name = "UT", default_value_t = 0.1, requires = "mag")]
    pub mag_noise: f64,
}

fn parse_mount(s: &str) -> Result<[f64; 3], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>().map_err(|_| format!("'{p}' is not a number")))
        .collect::<Result<_, _>>()?;
    match v[..] {
        [r, p, y] if v.iter().all(|x| x.is_finite()) => Ok([r, p, y]),
        _ => Err(format!("--mount takes roll,pitch,yaw in mrad (three numbers), got '{s}'")),
    }
}

pub fn run(a: SimulateArgs) -> Result<(), Failure> {
    let bad = |m: String| Failure::bad_input(anyhow::anyhow!(m));
    if !(a.rate.is_finite() && a.rate > 0.0 && a.rate <= 100_000.0) {
        return Err(bad(format!("--rate must be in (0, 100000] Hz, got {}", a.rate)));
    }
    if a.poses == 0 || a.poses > 10_000 {
        return Err(bad(format!("--poses must be 1 … 10000, got {}", a.poses)));
    }
    for (n, v) in [
        ("--pose-seconds", a.pose_seconds),
        ("--initial-still", a.initial_still),
        ("--noise", a.noise),
        ("--gravity", a.gravity),
        ("--gyro-noise", a.gyro_noise),
        ("--gyro-bias-walk", a.gyro_bias_walk),
        ("--bias-walk", a.bias_walk),
        ("--bias-instability", a.bias_instability),
        ("--gyro-bias-instability", a.gyro_bias_instability),
        ("--yaw", a.yaw.unwrap_or(0.0)),
    ] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(bad(format!("{n} must be a non-negative number, got {v}")));
        }
    }
    let raw = matches!(a.units, UnitsArg::Raw);
    if !(a.gyro_counts_per_dps.is_finite() && a.gyro_counts_per_dps > 0.0) {
        return Err(bad(format!("--gyro-counts-per-dps must be positive, got {}", a.gyro_counts_per_dps)));
    }
    let truth = a.params.unwrap_or_else(|| random_truth(a.seed));
    let config = SimConfig {
        seed: a.seed,
        rate_hz: a.rate,
        noise_ug_per_rt_hz: a.noise,
        gravity_mps2: a.gravity,
        gyro_noise_dps_per_rt_hz: a.gyro_noise,
        gyro_bias_walk_dps_per_rt_s: a.gyro_bias_walk,
        gyro_counts_per_dps: a.gyro_counts_per_dps,
        bias_walk_ug_per_rt_s: a.bias_walk,
        bias_instability_ug: a.bias_instability,
        gyro_bias_instability_dph: a.gyro_bias_instability,
        yaw_deg: a.yaw.unwrap_or(if a.mag { 180.0 } else { 45.0 }),
        mag: a.mag.then(|| crate::calib::simulate::MagSim {
            truth: crate::calib::simulate::random_mag_truth(a.seed),
            field_world_ut: crate::calib::simulate::MagSim::field(a.mag_field, a.mag_inclination),
            noise_ut: a.mag_noise,
        }),
        ..Default::default()
    };
    if a.mag && !(a.mag_field.is_finite() && a.mag_field > 0.0 && a.mag_noise.is_finite() && a.mag_noise >= 0.0) {
        return Err(bad(format!(
            "--mag-field must be positive and --mag-noise non-negative, got {} and {}",
            a.mag_field, a.mag_noise
        )));
    }
    let script = Script { poses: a.poses, pose_s: a.pose_seconds, initial_still_s: a.initial_still };
    let gyro_truth = a.gyro_params.unwrap_or_else(|| random_gyro_truth(a.seed));
    let mount = a.mount.unwrap_or([0.0; 3]);
    let (mut rec, poses) = match &a.orientations {
        Some(list) => {
            let list = crate::calib::orientations::PoseList::read(list).map_err(bad)?;
            let q = crate::calib::vector::rotation(mount[0] * 1e-3, mount[1] * 1e-3, mount[2] * 1e-3);
            let turn = |u: [f64; 3]| -> [f64; 3] { (q * nalgebra::Vector3::from(u)).into() };
            let dirs: Vec<[f64; 3]> = list.ups.iter().map(|u| turn(*u)).collect();
            // A robot or a fixture holds its poses still: no hand tremor.
            let rec = crate::calib::simulate::simulate_imu_session_at(
                SimConfig { tremor_deg: 0.0, ..config },
                truth,
                gyro_truth,
                &dirs,
                turn([0.0, 0.0, 1.0]),
                script,
                raw.then_some(a.counts_per_g),
            );
            (rec, list.len())
        }
        None => (simulate_imu_session(config, truth, gyro_truth, script, raw.then_some(a.counts_per_g)), a.poses),
    };
    if matches!(a.units, UnitsArg::G) {
        rec.acc.iter_mut().for_each(|v| v.iter_mut().for_each(|x| *x /= STANDARD_GRAVITY_MPS2));
    }
    let label = match a.units {
        UnitsArg::Raw => "raw counts",
        UnitsArg::G => "g",
        UnitsArg::Mps2 => "m/s^2",
    };
    crate::io::text::write_recording(&a.out, &rec, "plumb simulate", label)
        .map_err(|e| bad(format!("{}: cannot write: {e}", a.out.display())))?;
    let truth_out = if raw { truth_in_counts(&truth, a.counts_per_g) } else { truth };
    let gyro_out = if raw { gyro_truth_in_counts(&gyro_truth, a.gyro_counts_per_dps) } else { gyro_truth };
    if let Some(p) = &a.truth {
        let json = serde_json::json!({
            "format": "plumb.truth/1",
            "accelerometer": { "params": truth_out, "input_units": if raw { "raw" } else { "mps2" } },
            "gyroscope": {
                "params": gyro_out,
                "input_units": if raw { "raw" } else { "rad" },
                "noise_dps_per_rt_hz": a.gyro_noise,
                "bias_walk_dps_per_rt_s": a.gyro_bias_walk,
                "bias_instability_dph": a.gyro_bias_instability,
            },
            "gravity": a.gravity,
            "seed": a.seed,
            "noise_ug_per_rt_hz": a.noise,
            "bias_walk_ug_per_rt_s": a.bias_walk,
            "bias_instability_ug": a.bias_instability,
            "rate_hz": a.rate,
        });
        let mut json = json;
        if let Some(m) = &config.mag {
            json["magnetometer"] = serde_json::json!({
                "params": m.truth,
                "input_units": "uT",
                "field_world_ut": m.field_world_ut,
                "field_ut": a.mag_field,
                "inclination_deg": a.mag_inclination,
                "noise_ut": m.noise_ut,
                "convention": "raw = (R S)^-1 m + b; S relative to the field's intensity; world x north, y east, z up",
            });
        }
        if a.orientations.is_some() {
            json["mount"] = serde_json::json!({ "roll": mount[0], "pitch": mount[1], "yaw": mount[2], "unit": "mrad" });
            json["orientations"] = serde_json::json!(a.orientations);
        }
        let text = serde_json::to_string_pretty(&json).unwrap_or_default();
        write_atomically(p, text.as_bytes()).map_err(|e| bad(format!("{}: cannot write: {e}", p.display())))?;
    }
    super::out(&format!(
        "Wrote {} samples ({:.1} s, {} poses) to {}\n",
        rec.len(),
        rec.duration_s(),
        poses,
        a.out.display()
    ));
    Ok(())
}
