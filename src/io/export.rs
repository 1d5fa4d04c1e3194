//! Exports that firmware and tools load directly, and the imu_tk `.calib` reader.
//!
//! | format | carries | convention of the target |
//! |---|---|---|
//! | `json`, `yaml` | everything | the result file |
//! | `csv` | the 9 parameters and their 1σ | X order, a header row |
//! | `imutk` | everything of the model | imu_tk applies `T_tk · K_tk · (raw − B)`: `T_tk = T⁻¹`, `K_tk = K⁻¹`, `B = b` |
//! | `ardupilot` | offsets and scales only | `INS_ACCOFFS_*`, `INS_ACCSCAL_*`: (raw − offset) · scale, m/s² |
//! | `px4` | offsets and scales only | `CAL_ACC0_[XYZ]OFF`, `CAL_ACC0_[XYZ]SCALE`: (raw − offset) ∘ scale, m/s² |
//! | `c-header` | everything | `f = M (raw − b)` with `M = (K T)⁻¹` |
//!
//! ArduPilot and PX4 carry no misalignment: the export says so and gives the RMS of
//! ‖f‖ − g over the captured poses with and without it. They need m/s²: a raw-count
//! result is refused unless `counts_per_g` converts it.

use std::fmt::Write as _;

use nalgebra::Matrix3;

use super::result_file::{ResultFile, mg};
use crate::calib::fit::{norm_errors, rms};
use crate::calib::gravity::STANDARD_GRAVITY_MPS2;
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
}

impl Format {
    /// All formats with their command-line names.
    pub const ALL: [(Format, &'static str); 7] = [
        (Format::Json, "json"),
        (Format::Yaml, "yaml"),
        (Format::Csv, "csv"),
        (Format::Imutk, "imutk"),
        (Format::Ardupilot, "ardupilot"),
        (Format::Px4, "px4"),
        (Format::CHeader, "c-header"),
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
}

/// Why an export is not possible.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ExportError {
    #[error("{format} needs m/s², but this result is in raw counts: give --counts-per-g N to convert it")]
    NeedsMps2 { format: &'static str },
    #[error("--imu {0} is out of range (1 … 3)")]
    BadImu(u32),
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
/// `counts_per_g` (scales and biases × 9.80665 / counts_per_g).
fn mps2_params(r: &ResultFile, format: &'static str, counts_per_g: Option<f64>) -> Result<Params, ExportError> {
    let p = r.accelerometer.params;
    match (r.accelerometer.input_units, counts_per_g) {
        (Units::Raw, None) => Err(ExportError::NeedsMps2 { format }),
        (Units::Raw, Some(c)) if c > 0.0 && c.is_finite() => {
            let k = STANDARD_GRAVITY_MPS2 / c;
            let mut x = p.to_array();
            for i in [0, 1, 2, 6, 7, 8] {
                x[i] *= k;
            }
            Ok(Params::from_array(x))
        }
        (Units::Raw, Some(c)) => Err(ExportError::Other(format!("--counts-per-g must be positive, got {c}"))),
        _ => Ok(p),
    }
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
            let values: Vec<String> = p.iter().chain(s.iter()).map(|v| fmt(*v)).collect();
            format!("{}\n{}\n", header.join(","), values.join(","))
        }
        Format::Imutk => imutk_text(&r.accelerometer.params),
        Format::Ardupilot => {
            let p = mps2_params(r, "ardupilot", o.counts_per_g)?;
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
            t
        }
        Format::Px4 => {
            let p = mps2_params(r, "px4", o.counts_per_g)?;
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
            t
        }
        Format::CHeader => c_header(r)?,
    };
    Ok(Exported { text, warnings })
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

/// imu_tk's matrices for our parameters: `T_tk = T⁻¹`, `K_tk = K⁻¹`.
pub fn imutk_matrices(p: &Params) -> (Matrix3<f64>, Matrix3<f64>) {
    let t_inv = Matrix3::new(1.0, p.a_yz, p.a_yz * p.a_zx - p.a_zy, 0.0, 1.0, p.a_zx, 0.0, 0.0, 1.0);
    let k_inv = Matrix3::from_diagonal(&nalgebra::Vector3::new(1.0 / p.sx, 1.0 / p.sy, 1.0 / p.sz));
    (t_inv, k_inv)
}

/// Read an imu_tk `.calib` text; `name` is used in messages (name:line).
pub fn read_imutk(text: &str, name: &str) -> Result<Params, String> {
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
    Ok(Params::from_array([
        1.0 / k_tk[(0, 0)],
        1.0 / k_tk[(1, 1)],
        1.0 / k_tk[(2, 2)],
        t01,
        t01 * t12 - t02,
        t12,
        rows[6].1[0],
        rows[7].1[0],
        rows[8].1[0],
    ]))
}

fn c_header(r: &ResultFile) -> Result<String, ExportError> {
    let p = r.accelerometer.params;
    let m = p.correction_matrix().ok_or_else(|| ExportError::Other("a scale factor is zero".into()))?;
    let units = r.accelerometer.input_units;
    let mut s = String::new();
    let _ = writeln!(s, "/* Plumb accelerometer calibration — generated, do not edit.");
    let _ = writeln!(
        s,
        " * Device: {} {}  Created: {}  ({})",
        r.metadata.device, r.metadata.serial, r.metadata.created, r.metadata.software
    );
    let _ = writeln!(s, " * Model: f = M (raw - b), M = (K T)^-1, K = diag(sx, sy, sz),");
    let _ = writeln!(s, " *        T = [[1, -a_yz, a_zy], [0, 1, -a_zx], [0, 0, 1]].");
    let ascii_units = if units == Units::Raw { "counts" } else { "m/s^2" };
    let _ = writeln!(s, " * raw and b in {ascii_units}; f in m/s^2. Gravity used: {:.5} m/s^2.", r.gravity.value);
    let _ = writeln!(s, " * RMS of |f| - g over the calibration poses: {:.3} mg. */", r.fit.rms_after_mg);
    let _ = writeln!(s, "#ifndef PLUMB_ACCEL_CALIBRATION_H\n#define PLUMB_ACCEL_CALIBRATION_H\n");
    let _ = writeln!(s, "/* M = (K T)^-1, row major, (m/s^2) per input unit. */");
    let _ = writeln!(s, "static const double PLUMB_ACC_M[3][3] = {{");
    for r in 0..3 {
        let _ = writeln!(s, "    {{ {:.17e}, {:.17e}, {:.17e} }},", m[(r, 0)], m[(r, 1)], m[(r, 2)]);
    }
    let _ = writeln!(s, "}};\n\n/* Bias b, in {ascii_units} (subtracted from the raw reading). */");
    let _ = writeln!(s, "static const double PLUMB_ACC_BIAS[3] = {{ {:.17e}, {:.17e}, {:.17e} }};\n", p.bx, p.by, p.bz);
    let _ = writeln!(s, "/* Calibrated specific force f (m/s^2) from a raw reading. */");
    let _ = writeln!(s, "static inline void plumb_acc_apply(const double raw[3], double f[3]) {{");
    let _ = writeln!(s, "    double u[3];\n    for (int i = 0; i < 3; ++i) u[i] = raw[i] - PLUMB_ACC_BIAS[i];");
    let _ = writeln!(
        s,
        "    for (int i = 0; i < 3; ++i) f[i] = PLUMB_ACC_M[i][0] * u[0] + PLUMB_ACC_M[i][1] * u[1] + PLUMB_ACC_M[i][2] * u[2];"
    );
    let _ = writeln!(s, "}}\n\n#endif /* PLUMB_ACCEL_CALIBRATION_H */");
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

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
