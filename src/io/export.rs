//! Exports that firmware and tools load directly, and the imu_tk `.calib` reader.
//!
//! | format | carries | convention of the target |
//! |---|---|---|
//! | `json`, `yaml` | everything | the result file |
//! | `csv` | the 9 parameters and their 1σ | X order, a header row |
//! | `imutk` | everything of the model | imu_tk applies `T_tk · K_tk · (raw − B)`: `T_tk = T⁻¹`, `K_tk = K⁻¹`, `B = b` |
//! | `ardupilot` | offsets and scales only | `INS_ACCOFFS_*`, `INS_ACCSCAL_*`: (raw − offset) · scale, m/s² |
//! | `px4` | offsets and scales only | `CAL_ACC0_[XYZ]OFF`, `CAL_ACC0_[XYZ]SCALE`: (raw − offset) ∘ scale, m/s² |
//! | `c-header` | everything, both triads | `f = M (raw − b)` with `M = (K T)⁻¹`; `ω = M_g (raw − b_g)` |
//! | `imutk-gyro` | the gyroscope's whole model | imu_tk applies `T_tk · K_tk · (raw − B)` in rad/s: `T_tk K_tk = M_g` with unit-diagonal `T_tk` |
//!
//! The gyroscope goes with `csv`, `c-header`, `ardupilot` (`INS_GYROFFS_*`, rad/s) and
//! `px4` (`CAL_GYRO0_*OFF`, rad/s) too. ArduPilot and PX4 carry no misalignment (and no
//! gyroscope scale): the export says so and gives what leaving it out costs. They need
//! m/s² and rad/s: a raw-count result is refused unless `counts_per_g` (and `zero`, for
//! unsigned converters) convert it; offsets beyond 1 g, or scales outside 0.8 … 1.2,
//! which no firmware calibration accepts, are refused with the likely reason.

use std::fmt::Write as _;

use nalgebra::Matrix3;

use super::result_file::{ResultFile, mg};
use crate::calib::fit::{norm_errors, rms};
use crate::calib::gravity::STANDARD_GRAVITY_MPS2;
use crate::calib::gyro::{GYRO_PARAM_NAMES, GyroParams};
use crate::calib::model::{PARAM_NAMES, Params};
use crate::calib::recording::Units;

/// Export formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    Json,
    Yaml,
    Csv,
    Imutk,
    Ardupilot,
    Px4,
    CHeader,
    ImutkGyro,
}

impl Format {
    /// All formats with their command-line names.
    pub const ALL: [(Format, &'static str); 8] = [
        (Format::Json, "json"),
        (Format::Yaml, "yaml"),
        (Format::Csv, "csv"),
        (Format::Imutk, "imutk"),
        (Format::Ardupilot, "ardupilot"),
        (Format::Px4, "px4"),
        (Format::CHeader, "c-header"),
        (Format::ImutkGyro, "imutk-gyro"),
    ];

    /// The usual file extension.
    pub fn extension(self) -> &'static str {
        match self {
            Format::Json => "json",
            Format::Yaml => "yaml",
            Format::Csv => "csv",
            Format::Imutk => "calib",
            Format::Ardupilot => "parm",
            Format::Px4 => "params",
            Format::CHeader => "h",
            Format::ImutkGyro => "gyro.calib",
        }
    }

    /// Parse a command-line name.
    pub fn parse(name: &str) -> Option<Format> {
        Self::ALL.iter().find(|(_, n)| *n == name).map(|(f, _)| *f)
    }
}

/// Export settings.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ExportOptions {
    /// ArduPilot IMU number (1 → `INS_ACC…`, 2 → `INS_ACC2…`, 3 → `INS_ACC3…`), PX4 index + 1.
    pub imu: Option<u32>,
    /// Converts a raw-count result to m/s² for the formats that need it.
    pub counts_per_g: Option<f64>,
    /// The raw reading of zero acceleration (32768 for unsigned 16-bit converters).
    pub zero: Option<f64>,
    /// Counts per °/s of a raw-count gyroscope, for the formats that need rad/s.
    pub gyro_counts_per_dps: Option<f64>,
    /// The raw reading of zero rate of a raw-count gyroscope (32768 for unsigned converters).
    pub gyro_zero: Option<f64>,
}

/// Why an export is not possible.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExportError {
    #[error("{format} needs m/s², but this result is in raw counts: give --counts-per-g N to convert it")]
    NeedsMps2 { format: &'static str },
    #[error("--imu {0} is out of range (1 … 3)")]
    BadImu(u32),
    #[error("{0}")]
    Refused(String),
    #[error("{0}")]
    Other(String),
}

/// The text of an export and the warnings that go with it.
#[derive(Debug, Clone, PartialEq)]
pub struct Exported {
    pub text: String,
    pub warnings: Vec<String>,
}

/// Parameters in m/s² form: unchanged for m/s² results, converted for raw counts with
/// `counts_per_g` and `zero` (the converter reads `zero + counts_per_g · f/9.80665`, so
/// scales × k and biases (b − zero) × k with k = 9.80665 / counts_per_g). Refused when
/// the offsets or scales come out where no firmware calibration accepts them.
fn mps2_params(r: &ResultFile, format: &'static str, o: &ExportOptions) -> Result<Params, ExportError> {
    let p = r.accelerometer.params;
    let zero = o.zero.unwrap_or(0.0);
    let out = match (r.accelerometer.input_units, o.counts_per_g) {
        (Units::Raw, None) => return Err(ExportError::NeedsMps2 { format }),
        (Units::Raw, Some(c)) if c > 0.0 && c.is_finite() && zero.is_finite() => {
            let k = STANDARD_GRAVITY_MPS2 / c;
            let mut x = p.to_array();
            for i in [0, 1, 2] {
                x[i] *= k;
            }
            for i in [6, 7, 8] {
                x[i] = (x[i] - zero) * k;
            }
            Params::from_array(x)
        }
        (Units::Raw, Some(c)) => {
            return Err(ExportError::Other(format!("--counts-per-g must be positive, got {c} (and --zero finite)")));
        }
        _ => p,
    };
    let worst = [out.bx, out.by, out.bz].iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if worst > STANDARD_GRAVITY_MPS2 {
        let raw = r.accelerometer.input_units == Units::Raw;
        let hint = if raw && o.zero.is_none() && [p.bx, p.by, p.bz].iter().all(|b| (b - 32768.0).abs() < 4096.0) {
            " The raw biases sit near 32768: an unsigned 16-bit converter; give --zero 32768."
        } else if raw {
            " Check --counts-per-g and --zero."
        } else {
            ""
        };
        return Err(ExportError::Refused(format!(
            "{format}: offsets of up to {worst:.2} m/s² exceed 1 g, which no firmware calibration accepts.{hint}"
        )));
    }
    if let Some((axis, s)) = ["x", "y", "z"].iter().zip([out.sx, out.sy, out.sz]).find(|(_, s)| *s < 0.0) {
        return Err(ExportError::Refused(format!(
            "{format}: the scale of {axis} is negative ({s:.4}): the fit found the mirrored solution of the same cost (an axis flipped, as a negative --initial-guess gives); no firmware takes a mirrored axis: calibrate again with a positive or no --initial-guess"
        )));
    }
    if [out.sx, out.sy, out.sz].iter().any(|s| !(0.8..=1.25).contains(s)) {
        return Err(ExportError::Refused(format!(
            "{format}: scales {:.4}, {:.4}, {:.4} lie outside 0.8 … 1.25 (the firmware's correction 1/s is refused outside 0.8 … 1.2): check --counts-per-g",
            out.sx, out.sy, out.sz
        )));
    }
    Ok(out)
}

/// The gyroscope's offsets in rad/s for firmware that subtracts them from its own
/// nominally scaled rate, and what leaving out its scale and misalignment costs: the
/// largest direction error on a 90° turn, degrees (‖s_nom·M_g − I‖₂ · 90°).
fn gyro_offsets(
    r: &ResultFile,
    format: &str,
    o: &ExportOptions,
    warnings: &mut Vec<String>,
) -> Result<Option<([f64; 3], String)>, ExportError> {
    let Some(g) = &r.gyroscope else { return Ok(None) };
    let nominal = match (g.input_units.per_rad_s(), o.gyro_counts_per_dps) {
        (Some(s), _) => s,
        (None, Some(c)) if c > 0.0 && c.is_finite() => c * 180.0 / std::f64::consts::PI,
        (None, Some(c)) => return Err(ExportError::Other(format!("--gyro-counts-per-dps must be positive, got {c}"))),
        (None, None) => {
            warnings.push(format!(
                "{format}: gyroscope offsets not written: the gyroscope is in raw counts; give --gyro-counts-per-dps N (its datasheet sensitivity, and --gyro-zero for an unsigned converter) to write them in rad/s"
            ));
            return Ok(None);
        }
    };
    let zero = if g.input_units == crate::calib::recording::GyroUnits::Raw { o.gyro_zero.unwrap_or(0.0) } else { 0.0 };
    let b = g.params.bias();
    let off = b.map(|v| (v - zero) / nominal);
    let worst_off = off.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if worst_off > 0.35 {
        let hint = if o.gyro_zero.is_none() && b.iter().all(|v| (v - 32768.0).abs() < 4096.0) {
            " The raw biases sit near 32768: an unsigned 16-bit converter; give --gyro-zero 32768."
        } else {
            ""
        };
        return Err(ExportError::Refused(format!(
            "{format}: gyroscope offsets of up to {worst_off:.3} rad/s ({:.1} °/s) are beyond what a gyroscope's offset can be.{hint}",
            worst_off.to_degrees()
        )));
    }
    let m = Matrix3::from_fn(|r, c| g.matrix[r][c] * nominal - if r == c { 1.0 } else { 0.0 });
    let worst = m.singular_values().max() * 90.0;
    Ok(Some((
        off,
        format!(
            "{format} takes gyroscope offsets only: its scale and misalignment, left out, turn a 90° turn by up to {worst:.2}°"
        ),
    )))
}

/// How much worse the captured poses fit without misalignment (same K and b), in mg.
pub fn diagonal_penalty(r: &ResultFile) -> Option<(f64, f64)> {
    let means: Vec<[f64; 3]> = r.poses.iter().map(|p| p.mean).collect();
    if means.is_empty() {
        return None;
    }
    let g = r.gravity.value;
    let full = r.accelerometer.params;
    let mut d = full.to_array();
    d[3..6].fill(0.0);
    let with = rms(&norm_errors(&full, &means, g));
    let without = rms(&norm_errors(&Params::from_array(d), &means, g));
    Some((mg(with, g), mg(without, g)))
}

fn misalignment_warning(r: &ResultFile, format: &str) -> String {
    match diagonal_penalty(r) {
        Some((with, without)) => format!(
            "{format} carries no misalignment: the captured poses fit to {without:.3} mg RMS without it instead of {with:.3} mg with it"
        ),
        None => format!("{format} carries no misalignment (no poses in the result to say what that costs)"),
    }
}

/// Export a result.
pub fn export(r: &ResultFile, format: Format, o: &ExportOptions) -> Result<Exported, ExportError> {
    let mut warnings = Vec::new();
    let text = match format {
        Format::Json => r.to_json() + "\n",
        Format::Yaml => serde_yaml_ng::to_string(r).map_err(|e| ExportError::Other(e.to_string()))?,
        Format::Csv => {
            let p = r.accelerometer.params.to_array();
            let s = r.accelerometer.sigma.to_array();
            let mut header: Vec<String> = PARAM_NAMES.iter().map(|n| n.to_string()).collect();
            header.extend(PARAM_NAMES.iter().map(|n| format!("sigma_{n}")));
            let fmt = |v: f64| if v.is_finite() { format!("{v:e}") } else { String::new() };
            let mut values: Vec<String> = p.iter().chain(s.iter()).map(|v| fmt(*v)).collect();
            if let Some(g) = &r.gyroscope {
                header.extend(GYRO_PARAM_NAMES.iter().map(|n| format!("gyro_{n}")));
                header.extend(GYRO_PARAM_NAMES.iter().map(|n| format!("sigma_gyro_{n}")));
                values.extend(g.params.to_array().iter().chain(g.sigma.to_array().iter()).map(|v| fmt(*v)));
            }
            format!("{}\n{}\n", header.join(","), values.join(","))
        }
        Format::Imutk => imutk_text(&r.accelerometer.params),
        Format::Ardupilot => {
            let p = mps2_params(r, "ardupilot", o)?;
            let gyro = gyro_offsets(r, "ArduPilot", o, &mut warnings)?;
            let prefix = match o.imu.unwrap_or(1) {
                1 => "INS_ACC".to_string(),
                n @ 2..=3 => format!("INS_ACC{n}"),
                n => return Err(ExportError::BadImu(n)),
            };
            let w = misalignment_warning(r, "ArduPilot");
            let mut t = format!("# Plumb accelerometer calibration for ArduPilot: (raw - OFFS) * SCAL, m/s^2\n# {w}\n");
            for (axis, off, s) in [("X", p.bx, p.sx), ("Y", p.by, p.sy), ("Z", p.bz, p.sz)] {
                let _ = writeln!(t, "{prefix}OFFS_{axis},{off:.9}");
                let _ = writeln!(t, "{prefix}SCAL_{axis},{:.9}", 1.0 / s);
            }
            warnings.push(w);
            if let Some((off, gw)) = gyro {
                let gyr = prefix.replace("ACC", "GYR");
                let _ = writeln!(t, "# {gw}");
                for (axis, v) in ["X", "Y", "Z"].iter().zip(off) {
                    let _ = writeln!(t, "{gyr}OFFS_{axis},{v:.9}");
                }
                warnings.push(gw);
            }
            if let Some(m) = &r.magnetometer {
                mag_block(crate::io::export_mag::ardupilot(m, o.imu.unwrap_or(1)), &mut t, &mut warnings);
            }
            t
        }
        Format::Px4 => {
            let p = mps2_params(r, "px4", o)?;
            let gyro = gyro_offsets(r, "PX4", o, &mut warnings)?;
            let idx = match o.imu.unwrap_or(1) {
                n @ 1..=3 => n - 1,
                n => return Err(ExportError::BadImu(n)),
            };
            let w = misalignment_warning(r, "PX4");
            let mut t = format!(
                "# Onboard parameters for Vehicle 1\n# Plumb accelerometer calibration for PX4: (raw - OFF) * SCALE, m/s^2\n# {w}\n#\n# Vehicle-Id Component-Id Name Value Type\n"
            );
            for (axis, off, s) in [("X", p.bx, p.sx), ("Y", p.by, p.sy), ("Z", p.bz, p.sz)] {
                let _ = writeln!(t, "1\t1\tCAL_ACC{idx}_{axis}OFF\t{off:.9}\t9");
                let _ = writeln!(t, "1\t1\tCAL_ACC{idx}_{axis}SCALE\t{:.9}\t9", 1.0 / s);
            }
            warnings.push(w);
            if let Some((off, gw)) = gyro {
                for (axis, v) in ["X", "Y", "Z"].iter().zip(off) {
                    let _ = writeln!(t, "1\t1\tCAL_GYRO{idx}_{axis}OFF\t{v:.9}\t9");
                }
                warnings.push(gw);
            }
            if let Some(m) = &r.magnetometer {
                mag_block(crate::io::export_mag::px4(m, idx), &mut t, &mut warnings);
            }
            t
        }
        Format::CHeader => c_header(r)?,
        Format::ImutkGyro => {
            let g = r
                .gyroscope
                .as_ref()
                .ok_or_else(|| ExportError::Refused("imutk-gyro: this result has no gyroscope calibration".into()))?;
            imutk_gyro_text(&g.params).ok_or_else(|| ExportError::Other("the gyroscope matrix is singular".into()))?
        }
    };
    Ok(Exported { text, warnings })
}

/// The magnetometer's lines after the other triads', or, where it cannot be written (raw
/// counts), a warning that it is left out: the accelerometer's parameters stand on their own.
fn mag_block(block: Result<(String, Vec<String>), String>, text: &mut String, warnings: &mut Vec<String>) {
    match block {
        Ok((t, w)) => {
            *text += &t;
            warnings.extend(w);
        }
        Err(why) => warnings.push(format!("the magnetometer is left out: {why}")),
    }
}

/// The imu_tk `.calib` text: misalignment rows, blank, scale rows, blank, biases.
pub fn imutk_text(p: &Params) -> String {
    let (t_tk, k_tk) = imutk_matrices(p);
    let mut s = String::new();
    for m in [t_tk, k_tk] {
        for r in 0..3 {
            let _ = writeln!(s, "{:.17e} {:.17e} {:.17e}", m[(r, 0)], m[(r, 1)], m[(r, 2)]);
        }
        s.push('\n');
    }
    for b in [p.bx, p.by, p.bz] {
        let _ = writeln!(s, "{b:.17e}");
    }
    s
}

/// A number for a C file or a `.calib`: 17 significant digits, and never `-0`.
fn c_number(v: f64) -> String {
    format!("{:.17e}", if v == 0.0 { 0.0 } else { v })
}

/// The imu_tk gyroscope `.calib` text. imu_tk applies `ω = T_tk K_tk (raw − B)` with a
/// unit-diagonal `T_tk` and diagonal `K_tk`; ours is `ω = M_g (raw − b)`, so
/// `K_tk = diag(M_g)` and `T_tk = M_g K_tk⁻¹` (columns divided by the diagonal).
pub fn imutk_gyro_text(p: &GyroParams) -> Option<String> {
    let m = p.correction_matrix()?;
    let k: [f64; 3] = std::array::from_fn(|i| m[(i, i)]);
    if k.contains(&0.0) {
        return None;
    }
    let mut s = String::new();
    for r in 0..3 {
        let row: Vec<String> = (0..3).map(|c| c_number(m[(r, c)] / k[c])).collect();
        let _ = writeln!(s, "{}", row.join(" "));
    }
    s.push('\n');
    for r in 0..3 {
        let row: Vec<String> = (0..3).map(|c| c_number(if r == c { k[r] } else { 0.0 })).collect();
        let _ = writeln!(s, "{}", row.join(" "));
    }
    s.push('\n');
    for b in p.bias() {
        let _ = writeln!(s, "{}", c_number(b));
    }
    Some(s)
}

/// Read an imu_tk gyroscope `.calib` (general misalignment): `M_g = T_tk K_tk`, then
/// `K T = M_g⁻¹`, `K = diag(M_g⁻¹)`, `T = K⁻¹ M_g⁻¹` in our signs.
pub fn read_imutk_gyro(text: &str, name: &str) -> Result<GyroParams, String> {
    let rows = calib_rows(text, name)?;
    let m = |k: usize| Matrix3::from_fn(|r, c| rows[k + r].1[c]);
    let (t_tk, k_tk) = (m(0), m(3));
    let kt = (t_tk * k_tk)
        .try_inverse()
        .ok_or_else(|| format!("{name}: the misalignment and scale matrices are singular"))?;
    let k = [kt[(0, 0)], kt[(1, 1)], kt[(2, 2)]];
    if k.iter().any(|v| !(v.is_finite() && *v != 0.0)) {
        return Err(format!(
            "{name}: (T K)⁻¹ has a zero on its diagonal ({:?}): these matrices give no gyroscope scale",
            k
        ));
    }
    let t = Matrix3::from_fn(|r, c| kt[(r, c)] / k[r]);
    // T = [[1, −a_yz, a_zy], [a_xz, 1, −a_zx], [−a_xy, a_yx, 1]].
    let p = GyroParams::from_array([
        k[0],
        k[1],
        k[2],
        -t[(0, 1)],
        t[(0, 2)],
        -t[(1, 2)],
        t[(1, 0)],
        -t[(2, 0)],
        t[(2, 1)],
        rows[6].1[0],
        rows[7].1[0],
        rows[8].1[0],
    ]);
    finite(name, &p.to_array())?;
    Ok(p)
}

/// Parameters read from a file are refused when one is not finite (a matrix too near singular).
fn finite(name: &str, values: &[f64]) -> Result<(), String> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(i) => Err(format!(
            "{name}: the matrices give a parameter that is not finite (number {} of {}): they are too near singular",
            i + 1,
            values.len()
        )),
        None => Ok(()),
    }
}

/// The nine rows of a `.calib` file (3 + 3 + 3 × 1 numbers), with their line numbers.
fn calib_rows(text: &str, name: &str) -> Result<Vec<(usize, Vec<f64>)>, String> {
    let mut rows: Vec<(usize, Vec<f64>)> = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let l = line.trim();
        if l.is_empty() {
            continue;
        }
        let v: Result<Vec<f64>, _> = l.split_whitespace().map(|t| t.parse::<f64>()).collect();
        match v {
            Ok(v) if v.iter().all(|x| x.is_finite()) => rows.push((i + 1, v)),
            _ => return Err(format!("{name}:{}: not a row of numbers: '{l}'", i + 1)),
        }
    }
    let shape: Vec<usize> = rows.iter().map(|r| r.1.len()).collect();
    if shape != [3, 3, 3, 3, 3, 3, 1, 1, 1] {
        return Err(format!(
            "{name}: an imu_tk .calib file has 3 rows of the misalignment matrix, 3 of the scale matrix and 3 biases; found rows of {shape:?} numbers"
        ));
    }
    Ok(rows)
}

/// imu_tk's matrices for our parameters: `T_tk = T⁻¹`, `K_tk = K⁻¹`.
pub fn imutk_matrices(p: &Params) -> (Matrix3<f64>, Matrix3<f64>) {
    let t_inv = Matrix3::new(1.0, p.a_yz, p.a_yz * p.a_zx - p.a_zy, 0.0, 1.0, p.a_zx, 0.0, 0.0, 1.0);
    let k_inv = Matrix3::from_diagonal(&nalgebra::Vector3::new(1.0 / p.sx, 1.0 / p.sy, 1.0 / p.sz));
    (t_inv, k_inv)
}

/// Read an imu_tk `.calib` text; `name` is used in messages (name:line).
pub fn read_imutk(text: &str, name: &str) -> Result<Params, String> {
    let rows = calib_rows(text, name)?;
    let m = |k: usize| Matrix3::from_fn(|r, c| rows[k + r].1[c]);
    let (t_tk, k_tk) = (m(0), m(3));
    let tol = 1e-9;
    for (r, c, want) in [(0, 0, 1.0), (1, 1, 1.0), (2, 2, 1.0), (1, 0, 0.0), (2, 0, 0.0), (2, 1, 0.0)] {
        if (t_tk[(r, c)] - want).abs() > tol {
            return Err(format!(
                "{name}:{}: the misalignment matrix must be unit upper triangular (entry {},{} is {})",
                rows[r].0,
                r + 1,
                c + 1,
                t_tk[(r, c)]
            ));
        }
    }
    for r in 0..3 {
        for c in 0..3 {
            if r != c && k_tk[(r, c)].abs() > tol {
                return Err(format!("{name}:{}: the scale matrix must be diagonal", rows[3 + r].0));
            }
        }
        if k_tk[(r, r)] == 0.0 {
            return Err(format!("{name}:{}: a scale of zero", rows[3 + r].0));
        }
    }
    // T_tk = T⁻¹ = [[1, a_yz, a_yz·a_zx − a_zy], [0, 1, a_zx], [0, 0, 1]].
    let (t01, t02, t12) = (t_tk[(0, 1)], t_tk[(0, 2)], t_tk[(1, 2)]);
    let p = Params::from_array([
        1.0 / k_tk[(0, 0)],
        1.0 / k_tk[(1, 1)],
        1.0 / k_tk[(2, 2)],
        t01,
        t01 * t12 - t02,
        t12,
        rows[6].1[0],
        rows[7].1[0],
        rows[8].1[0],
    ]);
    finite(name, &p.to_array())?;
    Ok(p)
}

fn c_header(r: &ResultFile) -> Result<String, ExportError> {
    let p = r.accelerometer.params;
    let m = p.correction_matrix().ok_or_else(|| ExportError::Other("a scale factor is zero".into()))?;
    let units = r.accelerometer.input_units;
    let n = c_number;
    let mut s = String::new();
    let _ = writeln!(s, "/* Plumb IMU calibration — generated, do not edit.");
    let named = |v: &str| if v.trim().is_empty() { "(not named)".to_string() } else { v.trim().to_string() };
    let _ = writeln!(
        s,
        " * Device: {}, serial {}; created {} ({}).",
        named(&r.metadata.device),
        named(&r.metadata.serial),
        named(&r.metadata.created),
        r.metadata.software
    );
    let _ = writeln!(s, " * Accelerometer: f = M (raw - b), M = (K T)^-1, K = diag(sx, sy, sz),");
    let _ = writeln!(s, " *        T = [[1, -a_yz, a_zy], [0, 1, -a_zx], [0, 0, 1]].");
    let ascii_units = if units == Units::Raw { "counts" } else { "m/s^2" };
    let _ = writeln!(s, " * raw and b in {ascii_units}; f in m/s^2. Gravity used: {:.5} m/s^2.", r.gravity.value);
    let _ = writeln!(s, " * RMS of |f| - g over the calibration poses: {:.3} mg.", r.fit.rms_after_mg);
    if let Some(g) = &r.gyroscope {
        let gu = match g.input_units {
            crate::calib::recording::GyroUnits::Raw => "counts",
            crate::calib::recording::GyroUnits::Deg => "deg/s",
            crate::calib::recording::GyroUnits::Rad => "rad/s",
        };
        let _ = writeln!(
            s,
            " * Gyroscope: w = M_g (raw - b_g), M_g = (K T)^-1 with T = [[1, -a_yz, a_zy], [a_xz, 1, -a_zx], [-a_xy, a_yx, 1]];"
        );
        let _ = writeln!(
            s,
            " * raw and b_g in {gu}; w in rad/s. Direction error after a turn: {:.3} deg RMS.",
            g.fit.rms_after_deg
        );
    }
    let _ = writeln!(s, " */\n#ifndef PLUMB_IMU_CALIBRATION_H\n#define PLUMB_IMU_CALIBRATION_H\n");
    let _ = writeln!(s, "/* M = (K T)^-1, row major, (m/s^2) per input unit. */");
    let _ = writeln!(s, "static const double PLUMB_ACC_M[3][3] = {{");
    for r in 0..3 {
        let _ = writeln!(s, "    {{ {}, {}, {} }},", n(m[(r, 0)]), n(m[(r, 1)]), n(m[(r, 2)]));
    }
    let _ = writeln!(s, "}};\n\n/* Bias b, in {ascii_units} (subtracted from the raw reading). */");
    let _ = writeln!(s, "static const double PLUMB_ACC_BIAS[3] = {{ {}, {}, {} }};\n", n(p.bx), n(p.by), n(p.bz));
    let _ = writeln!(s, "/* Calibrated specific force f (m/s^2) from a raw reading. */");
    let _ = writeln!(s, "static inline void plumb_acc_apply(const double raw[3], double f[3]) {{");
    let _ = writeln!(s, "    double u[3];\n    for (int i = 0; i < 3; ++i) u[i] = raw[i] - PLUMB_ACC_BIAS[i];");
    let _ = writeln!(
        s,
        "    for (int i = 0; i < 3; ++i) f[i] = PLUMB_ACC_M[i][0] * u[0] + PLUMB_ACC_M[i][1] * u[1] + PLUMB_ACC_M[i][2] * u[2];"
    );
    let _ = writeln!(s, "}}");
    if let Some(g) = &r.gyroscope {
        let _ = writeln!(s, "\n/* M_g = (K T)^-1 of the gyroscope, row major, (rad/s) per input unit. */");
        let _ = writeln!(s, "static const double PLUMB_GYRO_M[3][3] = {{");
        for row in &g.matrix {
            let _ = writeln!(s, "    {{ {}, {}, {} }},", n(row[0]), n(row[1]), n(row[2]));
        }
        let b = g.params.bias();
        let _ = writeln!(s, "}};\n\n/* Gyroscope bias b_g, in input units. */");
        let _ = writeln!(s, "static const double PLUMB_GYRO_BIAS[3] = {{ {}, {}, {} }};\n", n(b[0]), n(b[1]), n(b[2]));
        let _ = writeln!(s, "/* Calibrated angular rate w (rad/s) from a raw reading. */");
        let _ = writeln!(s, "static inline void plumb_gyro_apply(const double raw[3], double w[3]) {{");
        let _ = writeln!(s, "    double u[3];\n    for (int i = 0; i < 3; ++i) u[i] = raw[i] - PLUMB_GYRO_BIAS[i];");
        let _ = writeln!(
            s,
            "    for (int i = 0; i < 3; ++i) w[i] = PLUMB_GYRO_M[i][0] * u[0] + PLUMB_GYRO_M[i][1] * u[1] + PLUMB_GYRO_M[i][2] * u[2];"
        );
        let _ = writeln!(s, "}}");
    }
    if let Some(m) = &r.magnetometer {
        s += "\n";
        s += &crate::io::export_mag::c_header_part(m);
    }
    let _ = writeln!(s, "\n#endif /* PLUMB_IMU_CALIBRATION_H */");
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The fuzzer's finding (`fuzz/findings/`): a gyroscope `.calib` whose matrices give a
    /// zero scale was read as infinite misalignments. It is refused, with the file's name.
    #[test]
    fn a_calib_file_too_near_singular_is_refused_not_read_as_infinity() {
        let found = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/fuzz/findings/imutk-gyro-singular-scale-gives-infinity"
        ))
        .expect("the finding");
        let e = read_imutk_gyro(&found, "found.calib").unwrap_err();
        assert!(e.starts_with("found.calib: ") && e.contains("zero on its diagonal"), "{e}");
        // An accelerometer's scale so small that its inverse overflows.
        let tiny = "1 0 0\n0 1 0\n0 0 1\n\n1e-320 0 0\n0 1 0\n0 0 1\n\n0\n0\n0\n";
        let e = read_imutk(tiny, "tiny.calib").unwrap_err();
        assert!(e.contains("not finite"), "{e}");
    }

    #[test]
    fn imutk_round_trip_is_exact_to_1e_12() {
        let p = Params::from_array([
            414.4187, 412.0319, 414.6207, -0.0033926, 0.0093689, -0.0213672, 33123.84, 33275.16, 32364.49,
        ]);
        let back = read_imutk(&imutk_text(&p), "x.calib").unwrap();
        for (a, b) in p.to_array().iter().zip(back.to_array()) {
            assert!((a - b).abs() <= 1e-12 * a.abs().max(1e-3), "{a} vs {b}");
        }
    }

    #[test]
    fn imutk_gyro_round_trip_and_the_reference_conversion() {
        let text = std::fs::read_to_string(
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/imu_tk_xsens/reference_gyro.json"),
        )
        .unwrap();
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        let tk = &v["imu_tk"];
        let row = |m: &serde_json::Value, r: usize| -> Vec<String> {
            (0..3).map(|c| m[r][c].as_f64().unwrap().to_string()).collect()
        };
        let k = &tk["scale_K"];
        let mut calib = String::new();
        for r in 0..3 {
            calib += &(row(&tk["misalignment_T"], r).join(" ") + "\n");
        }
        calib += "\n";
        for r in 0..3 {
            let d: Vec<String> =
                (0..3).map(|c| if r == c { k[r].as_f64().unwrap().to_string() } else { "0".into() }).collect();
            calib += &(d.join(" ") + "\n");
        }
        calib += "\n";
        for b in tk["bias_B"].as_array().unwrap() {
            calib += &format!("{}\n", b.as_f64().unwrap());
        }
        let p = read_imutk_gyro(&calib, "ref.calib").unwrap();
        let want: GyroParams = serde_json::from_value(v["params"].clone()).unwrap();
        for (a, b) in p.to_array().iter().zip(want.to_array()) {
            assert!((a - b).abs() <= 1e-9 * b.abs().max(1e-6), "{a} vs reference {b}");
        }
        let back = read_imutk_gyro(&imutk_gyro_text(&p).unwrap(), "x.calib").unwrap();
        for (a, b) in p.to_array().iter().zip(back.to_array()) {
            assert!((a - b).abs() <= 1e-12 * a.abs().max(1e-3), "{a} vs {b}");
        }
    }

    #[test]
    fn imutk_reference_conversion() {
        // imu_tk's own output for the Xsens recording (reference_fit.json, "imu_tk_raw_output").
        let text = "1 -0.0033926238753399286 -0.009296407466807143\n0 1 -0.021367227249409967\n0 0 1\n\n0.0024130183004302808 0 0\n0 0.002426996369465132 0\n0 0 0.002411843034089391\n\n33123.838282468576\n33275.16301104173\n32364.49457607927\n";
        let p = read_imutk(text, "ref.calib").unwrap();
        let want = [
            414.4187384827059,
            412.03193073600795,
            414.62068047788915,
            -0.0033926238753399286,
            0.009368898432123305,
            -0.021367227249409967,
        ];
        for (a, b) in p.to_array().iter().zip(want) {
            assert!((a - b).abs() < 1e-9 * b.abs(), "{a} vs {b}");
        }
    }

    #[test]
    fn imutk_reader_names_the_bad_line() {
        let e = read_imutk("1 0 0\n0 1 x\n", "bad.calib").unwrap_err();
        assert!(e.starts_with("bad.calib:2:"), "{e}");
        let e = read_imutk("1 0 0\n0.5 1 0\n0 0 1\n\n1 0 0\n0 1 0\n0 0 1\n\n0\n0\n0\n", "t.calib").unwrap_err();
        assert!(e.contains("unit upper triangular"), "{e}");
    }
}
