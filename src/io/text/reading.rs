//! The reading of a text file (see [`crate::calib::reading`]): built from what the lines
//! before the data said and what the first rows showed, then checked against physics.

use super::*;
use crate::calib::reading::{ChannelReading, ColumnReading, Reading, TimeReading, TriadReading};

/// Everything the reading is built from.
pub(super) struct ReadingInputs<'a> {
    pub(super) name: &'a str,
    pub(super) header: &'a HeaderState<'a>,
    pub(super) layout: &'a Layout,
    pub(super) delim: Delimiter,
    pub(super) options: &'a ReadOptions,
    pub(super) rows: usize,
    /// The accelerometer's unit and where it came from (`None`: a magnetometer alone, whose
    /// triad filled the accelerometer's slots).
    pub(super) acc_units: Option<&'a AccUnits>,
    /// No time column and no rate: the samples were numbered (a magnetometer alone).
    pub(super) numbered: bool,
    /// What rests on a guess, in the words of its notice.
    pub(super) guesses: Vec<String>,
}

pub(super) fn build_reading(i: ReadingInputs, rec: &Recording) -> Reading {
    let ReadingInputs { name, header, layout, delim, options: o, rows, acc_units, numbered, guesses } = i;
    let ev = &header.evidence;
    let format = if header.xsens {
        "Xsens MT Manager export".to_string()
    } else {
        match delim {
            Delimiter::Char(b',') => "CSV",
            Delimiter::Char(b';') => "semicolon-separated text",
            Delimiter::Char(b'\t') => "tab-separated text",
            _ => "whitespace-separated text",
        }
        .to_string()
    };
    let format = if ev.comment_header { format!("{format}, header in a '#' comment line") } else { format };
    let delimiter = Some(match delim {
        Delimiter::Char(b'\t') => "tab".to_string(),
        Delimiter::Char(c) => (c as char).to_string(),
        Delimiter::Whitespace => "spaces".to_string(),
    });
    let by_name = |flag: bool| -> &'static str {
        if flag {
            "flag"
        } else if ev.positional || ev.names.is_none() {
            "position"
        } else {
            "header name"
        }
    };
    const XYZ: [&str; 3] = ["x", "y", "z"];
    let names = ev.names.as_deref().unwrap_or(&[]);
    let n = ev.n_fields.max(names.len());
    let mut columns: Vec<ColumnReading> = (0..n)
        .map(|c| {
            let role = ev.roles.get(c).copied().unwrap_or(Role::Other);
            let (role, evidence) = match role {
                Role::Other => ("ignored".to_string(), "not used".to_string()),
                Role::Time(_) => ("ignored (a second time column)".to_string(), "header name".to_string()),
                Role::Acc(_) | Role::Gyro(_) | Role::Axis(_) => ("ignored".into(), "not used".into()),
                r => (r.describe(), "header name".into()),
            };
            ColumnReading { index: c, name: names.get(c).cloned(), role, evidence }
        })
        .collect();
    let mut set = |c: usize, role: String, evidence: &str| {
        if let Some(col) = columns.get_mut(c) {
            col.role = role;
            col.evidence = evidence.to_string();
        }
    };
    if let Some((t, _)) = layout.time {
        set(t, "time".into(), by_name(o.time_col.is_some()));
    }
    // A magnetometer alone fills the triad's slots (`layout.acc`).
    let mag_cols = if header.mag_only { Some(layout.acc) } else { layout.mag };
    if !header.mag_only {
        for (k, &c) in layout.acc.iter().enumerate() {
            set(c, format!("acc {}", XYZ[k]), by_name(o.acc_cols.is_some()));
        }
    }
    if let Some(m) = mag_cols {
        for (k, &c) in m.iter().enumerate() {
            set(c, format!("magnetometer {}", XYZ[k]), by_name(o.mag_cols.is_some()));
        }
    }
    if let Some(g) = layout.gyro {
        for (k, &c) in g.iter().enumerate() {
            set(c, format!("gyro {}", XYZ[k]), by_name(o.gyro_cols.is_some()));
        }
    }
    if let Some(t) = layout.temp {
        set(t, "temperature".into(), "header name");
    }
    let time = layout.time.map(|(c, f)| {
        let (evidence, guessed) = match (&ev.time_unit, &header.time_guess) {
            (Some((_, why)), _) => (why.clone(), false),
            (None, Some(g)) => (g.clone(), true),
            (None, None) => ("none stated".into(), true),
        };
        TimeReading { column: Some(c), unit: time_unit_name(f), evidence, guessed }
    });
    let triad = |cols: [usize; 3], flag: bool, units: String, unit_why: &str, unit_guess: bool| {
        let roles = match by_name(flag) {
            "flag" => "columns given (--acc-cols, --gyro-cols, --mag-cols)".to_string(),
            "position" => "columns by position (no header names them)".to_string(),
            _ => format!(
                "header names {}",
                cols.iter()
                    .map(|c| format!("'{}'", names.get(*c).map(String::as_str).unwrap_or("?")))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        };
        TriadReading {
            columns: Some(cols),
            units,
            evidence: format!("{roles}; unit from {unit_why}"),
            guessed: by_name(flag) == "position" || unit_guess,
        }
    };
    let accelerometer = acc_units
        .map(|u| triad(layout.acc, o.acc_cols.is_some(), acc_units_word(u.units).into(), &u.evidence, u.guessed));
    let magnetometer = mag_cols.map(|m| {
        let unit_why = if o.mag_units.is_some() {
            "the unit given (--mag-units)".to_string()
        } else if let Some((_, names)) = &ev.mag_units {
            format!("the header {names}")
        } else if header.declared_mag_units.is_some() {
            "the file's comment line (\"magnetic field in …\")".to_string()
        } else {
            "nothing yet: guessed from the field's radius where it is calibrated, with a notice".to_string()
        };
        let units = rec.mag_units.map(|u| u.name()).unwrap_or("unstated");
        triad(m, o.mag_cols.is_some(), units.into(), &unit_why, rec.mag_units.is_none())
    });
    let gyroscope = layout.gyro.map(|g| {
        let (units, why, guess) = gyro_unit_evidence(rec, header, o);
        triad(g, o.gyro_cols.is_some(), units, &why, guess)
    });
    let temperature = layout.temp.map(|c| ChannelReading { column: c, evidence: "header name".into() });
    let rate_evidence = if numbered {
        "none: no time column, so the samples are numbered 1 per second (a magnetometer alone needs no time)"
            .to_string()
    } else if o.rate_hz.is_some() {
        "the rate given (--rate)".to_string()
    } else if layout.time.is_none() || rec.times.len() != rec.acc.len() && header.meta_rate.is_some() {
        "the file's metadata".to_string()
    } else if header.stf {
        "SampleTimeFine's median step".to_string()
    } else {
        "the time column: (rows − 1) / (last − first)".to_string()
    };
    let rate_median_hz = layout
        .time
        .and_then(|_| crate::calib::recording::median_step(&rec.times, (rec.times.len() / 20_000).max(1)))
        .filter(|m| *m > 0.0)
        .map(|m| 1.0 / m);
    Reading {
        file: name.to_string(),
        format,
        delimiter,
        columns,
        rows,
        rate_hz: rec.rate_hz,
        rate_evidence,
        rate_median_hz,
        duration_s: rec.duration_s(),
        time,
        accelerometer,
        gyroscope,
        temperature,
        magnetometer,
        notices: guesses,
    }
}

fn gyro_unit_evidence(rec: &Recording, header: &HeaderState, o: &ReadOptions) -> (String, String, bool) {
    let Some(u) = rec.gyro_units else {
        return ("unstated".into(), "nothing: decided where it is used, with a notice".into(), true);
    };
    let why = if o.gyro_units.is_some() {
        "the unit given (--gyro-units)".to_string()
    } else if let Some((_, names)) = &header.evidence.gyro_units {
        format!("the header {names}")
    } else if header.declared_gyro_units.is_some() {
        "the file's comment line".to_string()
    } else if header.xsens {
        return (gyro_units_word(u).into(), "MT Manager's default (rad/s)".into(), true);
    } else {
        "—".to_string()
    };
    (gyro_units_word(u).into(), why, false)
}

pub(super) fn gyro_units_word(u: GyroUnits) -> &'static str {
    match u {
        GyroUnits::Rad => "rad/s",
        GyroUnits::Deg => "deg/s",
        GyroUnits::Raw => "counts",
    }
}

/// How still the IMU was at its stillest: the median ‖acc‖ and ‖gyro‖ over the fifth of
/// windows where the accelerometer moved least (the same units as the samples).
pub fn at_rest_norms(acc: &[[f64; 3]], gyro: Option<&[[f64; 3]]>) -> Option<(f64, Option<f64>)> {
    if acc.is_empty() {
        return None;
    }
    let w = (acc.len() / 200).clamp(5, 200).min(acc.len());
    let mut windows: Vec<(f64, f64, Option<f64>)> = acc
        .chunks(w)
        .enumerate()
        .filter(|(_, c)| c.len() == w || acc.len() < 2 * w)
        .map(|(k, c)| {
            let mean = mean3(c);
            let spread = c.iter().map(|v| norm3(sub3(*v, mean))).sum::<f64>() / c.len() as f64;
            let g = gyro.and_then(|g| g.get(k * w..((k + 1) * w).min(g.len()))).filter(|s| !s.is_empty());
            (spread, norm3(mean), g.map(|s| norm3(mean3(s))))
        })
        .filter(|x| x.0.is_finite() && x.1.is_finite())
        .collect();
    if windows.is_empty() {
        return None;
    }
    windows.sort_by(|a, b| a.0.total_cmp(&b.0));
    let quiet = &windows[..(windows.len() / 5).max(1)];
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let a = median(quiet.iter().map(|x| x.1).collect());
    let g: Vec<f64> = quiet.iter().filter_map(|x| x.2).collect();
    Some((a, (!g.is_empty()).then(|| median(g))))
}

fn mean3(v: &[[f64; 3]]) -> [f64; 3] {
    let n = v.len().max(1) as f64;
    let s = v.iter().fold([0.0; 3], |s, x| [s[0] + x[0], s[1] + x[1], s[2] + x[2]]);
    [s[0] / n, s[1] / n, s[2] / n]
}

fn sub3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// Physics before results: at rest the accelerometer must read gravity in its units, and
/// the columns read as the gyroscope must not be the ones that do. `at_rest` is
/// [`at_rest_norms`] of the values as read (before any conversion); `name` is the file's
/// (its words can say gyroscope). The message names the flag that overrides the check.
pub(super) fn check_physics(
    at_rest: Option<(f64, Option<f64>)>,
    units: Units,
    units_stated: bool,
    name: &str,
    options: &ReadOptions,
) -> Result<(), String> {
    if options.skip_plausibility {
        return Ok(());
    }
    let Some((a, g)) = at_rest else { return Ok(()) };
    let refuse = |m: String| Err(format!("{m} (--skip-plausibility reads it as it is)"));
    let gravity_like = |v: f64| (0.5..=1.5).contains(&v) || (4.9..=14.7).contains(&v);
    let lower = name.to_ascii_lowercase();
    if let Some(gv) = g
        && gravity_like(gv)
        && a < 0.3 * gv
    {
        return refuse(format!(
            "at rest the columns read as the accelerometer give {a:.3} while those read as the gyroscope give {gv:.3}, which looks like gravity: the roles look swapped; give --acc-cols and --gyro-cols"
        ));
    }
    let (lo, hi, unit) = match units {
        Units::Mps2 => (0.5 * STANDARD_GRAVITY_MPS2, 1.5 * STANDARD_GRAVITY_MPS2, "m/s²"),
        Units::G => (0.5, 1.5, "g"),
        Units::Raw if units_stated || options.counts_per_g.is_some() => return Ok(()),
        Units::Raw => (50.0, f64::INFINITY, "counts"),
    };
    if (lo..=hi).contains(&a) {
        return Ok(());
    }
    let hint = if lower.contains("gyro") {
        " — the file's name says gyroscope: give it with --gyro beside the accelerometer's file"
    } else if a < 0.5 {
        " — is gravity removed (a phone's linear or user acceleration), or are these columns a gyroscope? A calibration needs the accelerometer's raw specific force"
    } else {
        ""
    };
    let said = if units_stated { "as stated" } else { "in any unit" };
    refuse(format!(
        "at rest the accelerometer reads {a:.4} {}, not gravity ({} {said}){hint}",
        if units_stated { unit } else { "(no unit stated)" },
        if units_stated {
            format!("{lo:.1}–{hi:.1} {unit}")
        } else {
            "4.9–14.7 m/s², 0.5–1.5 g or at least 50 counts".into()
        }
    ))
}
