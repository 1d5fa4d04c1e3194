//! The magnetometer's exports, each in its firmware's convention (read in their sources):
//!
//! - **PX4** (`src/lib/sensor_calibration/Magnetometer.cpp`): corrected = Rot · S · (raw − offset),
//!   raw in Gauss. `CAL_MAGn_XOFF/YOFF/ZOFF` = b in Gauss, **subtracted**; `CAL_MAGn_XSCALE…` the
//!   diagonal of S; `CAL_MAGn_XODIAG` = S_xy, `YODIAG` = S_xz, `ZODIAG` = S_yz (S symmetric,
//!   relative to the fitted radius).
//! - **ArduPilot** (`AP_Compass_Backend::correct_field`): corrected = M · (raw + offsets), raw in
//!   milligauss after the board orientation. `COMPASS_OFS_X/Y/Z` = −b in mG (**added**);
//!   `COMPASS_DIA_X/Y/Z` the diagonal of S, `COMPASS_ODI_X` = S_xy, `ODI_Y` = S_xz, `ODI_Z` = S_yz.
//!
//! Both carry S and b, and say what they drop: the alignment R (its size in degrees), which
//! neither parameter set holds (PX4's `CAL_MAGn_ROT` and ArduPilot's `COMPASS_ORIENT` are
//! whole-rotation enums). A result with hard iron only exports the offsets alone.

use std::fmt::Write as _;

use crate::io::result_mag::Magnetometer;

/// Gauss per input unit (`None` for raw counts).
fn gauss_per_unit(m: &Magnetometer) -> Option<f64> {
    m.input_units.to_ut().map(|k| k / 100.0)
}

fn need_physical(m: &Magnetometer, who: &str) -> Result<f64, String> {
    gauss_per_unit(m).ok_or_else(|| {
        format!(
            "{who} needs the magnetometer in physical units (it reads Gauss), but this result is in raw counts: calibrate again with --mag-units"
        )
    })
}

/// What the export leaves out, in words.
fn dropped(m: &Magnetometer, who: &str) -> Vec<String> {
    let mut w = Vec::new();
    if m.aligned {
        w.push(format!(
            "{who}'s magnetometer parameters hold no alignment: R ({:.2}° to the accelerometer) is dropped",
            m.params.alignment_deg()
        ));
    }
    if !m.soft_iron {
        w.push(format!(
            "hard iron only (coverage too thin for soft iron): the offsets alone are written; the vehicle keeps its own soft-iron {who} parameters"
        ));
    }
    w
}

/// PX4's magnetometer parameters (`CAL_MAG{idx}_…`, Gauss), lines of a QGroundControl
/// `.params` file; and the warnings.
pub fn px4(m: &Magnetometer, idx: u32) -> Result<(String, Vec<String>), String> {
    let g = need_physical(m, "PX4")?;
    let p = &m.params;
    let warnings = dropped(m, "PX4");
    let mut t = String::new();
    let _ = writeln!(
        t,
        "# Plumb magnetometer calibration for PX4: corrected = S (raw - OFF), raw in Gauss; S relative to the fitted radius ({:.6} G)",
        m.field.radius * g
    );
    for w in &warnings {
        let _ = writeln!(t, "# {w}");
    }
    for (axis, off) in [("X", p.bx), ("Y", p.by), ("Z", p.bz)] {
        let _ = writeln!(t, "1\t1\tCAL_MAG{idx}_{axis}OFF\t{:.9}\t9", off * g);
    }
    if m.soft_iron {
        for (axis, d) in [("X", p.s_xx), ("Y", p.s_yy), ("Z", p.s_zz)] {
            let _ = writeln!(t, "1\t1\tCAL_MAG{idx}_{axis}SCALE\t{d:.9}\t9");
        }
        for (axis, o) in [("X", p.s_xy), ("Y", p.s_xz), ("Z", p.s_yz)] {
            let _ = writeln!(t, "1\t1\tCAL_MAG{idx}_{axis}ODIAG\t{o:.9}\t9");
        }
    }
    Ok((t, warnings))
}

/// ArduPilot's compass parameters (`COMPASS_OFS…`, `DIA…`, `ODI…`, milligauss), lines of a
/// `.parm` file; and the warnings.
pub fn ardupilot(m: &Magnetometer, n: u32) -> Result<(String, Vec<String>), String> {
    let mg = need_physical(m, "ArduPilot")? * 1000.0;
    let p = &m.params;
    let suffix = if n == 1 { String::new() } else { n.to_string() };
    let warnings = dropped(m, "ArduPilot");
    let mut t = String::new();
    let _ = writeln!(
        t,
        "# Plumb magnetometer calibration for ArduPilot: corrected = M (raw + OFS), raw in mGauss; OFS = -b (ArduPilot adds its offsets)"
    );
    for w in &warnings {
        let _ = writeln!(t, "# {w}");
    }
    for (axis, off) in [("X", p.bx), ("Y", p.by), ("Z", p.bz)] {
        let _ = writeln!(t, "COMPASS_OFS{suffix}_{axis},{:.6}", -off * mg);
    }
    if m.soft_iron {
        for (axis, d) in [("X", p.s_xx), ("Y", p.s_yy), ("Z", p.s_zz)] {
            let _ = writeln!(t, "COMPASS_DIA{suffix}_{axis},{d:.9}");
        }
        for (axis, o) in [("X", p.s_xy), ("Y", p.s_xz), ("Z", p.s_yz)] {
            let _ = writeln!(t, "COMPASS_ODI{suffix}_{axis},{o:.9}");
        }
    }
    Ok((t, warnings))
}

/// PX4's application of its parameters to a raw sample in Gauss (the firmware's formula).
pub fn px4_apply(params: &[(String, f64)], idx: u32, raw_gauss: [f64; 3]) -> [f64; 3] {
    let get =
        |k: &str, d: f64| params.iter().find(|(n, _)| n == &format!("CAL_MAG{idx}_{k}")).map(|x| x.1).unwrap_or(d);
    let off = [get("XOFF", 0.0), get("YOFF", 0.0), get("ZOFF", 0.0)];
    let (sx, sy, sz) = (get("XSCALE", 1.0), get("YSCALE", 1.0), get("ZSCALE", 1.0));
    let (xy, xz, yz) = (get("XODIAG", 0.0), get("YODIAG", 0.0), get("ZODIAG", 0.0));
    let s = [[sx, xy, xz], [xy, sy, yz], [xz, yz, sz]];
    let v: [f64; 3] = std::array::from_fn(|a| raw_gauss[a] - off[a]);
    std::array::from_fn(|r| (0..3).map(|c| s[r][c] * v[c]).sum())
}

/// ArduPilot's application of its parameters to a raw sample in mG (`correct_field`, no
/// motor compensation, `COMPASS_SCALE` not set).
pub fn ardupilot_apply(params: &[(String, f64)], n: u32, raw_mg: [f64; 3]) -> [f64; 3] {
    let suffix = if n == 1 { String::new() } else { n.to_string() };
    let get = |k: &str, a: &str, d: f64| {
        params.iter().find(|(name, _)| name == &format!("COMPASS_{k}{suffix}_{a}")).map(|x| x.1).unwrap_or(d)
    };
    let ofs = [get("OFS", "X", 0.0), get("OFS", "Y", 0.0), get("OFS", "Z", 0.0)];
    let dia = [get("DIA", "X", 1.0), get("DIA", "Y", 1.0), get("DIA", "Z", 1.0)];
    let odi = [get("ODI", "X", 0.0), get("ODI", "Y", 0.0), get("ODI", "Z", 0.0)];
    let m = [[dia[0], odi[0], odi[1]], [odi[0], dia[1], odi[2]], [odi[1], odi[2], dia[2]]];
    let v: [f64; 3] = std::array::from_fn(|a| raw_mg[a] + ofs[a]);
    std::array::from_fn(|r| (0..3).map(|c| m[r][c] * v[c]).sum())
}

/// Parameter lines (`.params` or `.parm`) as (name, value).
pub fn parse_params(text: &str) -> Vec<(String, f64)> {
    text.lines()
        .filter(|l| !l.trim_start().starts_with('#'))
        .filter_map(|l| {
            let f: Vec<&str> = if l.contains('\t') { l.split('\t').collect() } else { l.split(',').collect() };
            match f.as_slice() {
                [_, _, name, value, ..] => Some((name.to_string(), value.trim().parse().ok()?)),
                [name, value] => Some((name.to_string(), value.trim().parse().ok()?)),
                _ => None,
            }
        })
        .collect()
}

/// The magnetometer's part of the C header.
pub fn c_header_part(m: &Magnetometer) -> String {
    let n = |v: f64| format!("{v:.17e}");
    let mut s = String::new();
    let u = m.input_units.name();
    let _ = writeln!(
        s,
        "/* Magnetometer: m = M (raw - b), M = k R S; raw and b in {u}; m in {}.",
        m.output_unit.replace('µ', "u")
    );
    let _ = writeln!(
        s,
        " * S soft iron (symmetric, relative to the radius {:.6} {u}){}; R alignment to the accelerometer ({:.3} deg){}. */",
        m.field.radius,
        if m.soft_iron { "" } else { ", NOT CLAIMED (hard iron only): M leaves it out" },
        m.params.alignment_deg(),
        if m.aligned { "" } else { ", not estimated" }
    );
    let p = &m.params;
    let sm = p.s_matrix();
    let rm = p.r_matrix();
    for (name, mat) in [("PLUMB_MAG_S", sm), ("PLUMB_MAG_R", rm)] {
        let _ = writeln!(s, "static const double {name}[3][3] = {{");
        for r in 0..3 {
            let _ = writeln!(s, "    {{ {}, {}, {} }},", n(mat[(r, 0)]), n(mat[(r, 1)]), n(mat[(r, 2)]));
        }
        let _ = writeln!(s, "}};");
    }
    let _ = writeln!(s, "static const double PLUMB_MAG_M[3][3] = {{");
    for r in 0..3 {
        let _ = writeln!(s, "    {{ {}, {}, {} }},", n(m.matrix[r][0]), n(m.matrix[r][1]), n(m.matrix[r][2]));
    }
    let _ = writeln!(s, "}};");
    let _ = writeln!(s, "static const double PLUMB_MAG_BIAS[3] = {{ {}, {}, {} }};", n(p.bx), n(p.by), n(p.bz));
    let _ = writeln!(s, "static inline void plumb_mag_apply(const double raw[3], double m[3]) {{");
    let _ = writeln!(s, "    double u[3];\n    for (int i = 0; i < 3; ++i) u[i] = raw[i] - PLUMB_MAG_BIAS[i];");
    let _ = writeln!(
        s,
        "    for (int i = 0; i < 3; ++i) m[i] = PLUMB_MAG_M[i][0] * u[0] + PLUMB_MAG_M[i][1] * u[1] + PLUMB_MAG_M[i][2] * u[2];\n}}\n"
    );
    s
}
