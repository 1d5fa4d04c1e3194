//! The accelerometer's units: stated by a flag or the file, else guessed from the magnitude.

use super::*;

/// The accelerometer's unit, where it came from, and whether that is a guess.
pub(super) struct AccUnits {
    pub(super) units: Units,
    pub(super) evidence: String,
    pub(super) guessed: bool,
    /// Multiply the values as read by this for `rec.units`.
    pub(super) factor: f64,
    /// The notice of a unit guessed from the magnitude.
    pub(super) guess: Option<String>,
}

/// The accelerometer's unit: a flag, else what the file states (`declared`: the unit and
/// where it is said), else a guess from the magnitude at rest (`at_rest`, ‖acc‖ where the
/// IMU was stillest); converts g and counts with a counts-per-g to m/s². `rec.acc` is as
/// read on entry.
pub(super) fn finish_units(
    rec: &mut Recording,
    options: &ReadOptions,
    declared: Option<(Units, String)>,
    at_rest: Option<f64>,
    name: &str,
) -> Result<AccUnits, ReadError> {
    let declared = declared.filter(|_| options.units.is_none() && options.counts_per_g.is_none());
    if let Some((u, why)) = &declared {
        rec.notices.push(format!("{name}: acceleration in {}, as {why} says", u.label()));
    }
    let mut guess = None;
    let (units, evidence, guessed) = match (options.units, declared) {
        (Some(u), _) => (u, "the unit given (--units)".to_string(), false),
        (None, _) if options.counts_per_g.is_some() => {
            (Units::Raw, "the counts per g given (--counts-per-g)".to_string(), false)
        }
        (None, Some((u, why))) => (u, why, false),
        (None, None) => {
            let typical = at_rest.unwrap_or(0.0);
            let u = Units::guess(typical);
            let said = format!(
                "{name}: no unit stated for the accelerometer: taken as {} (at rest it reads {typical:.4}); give --units to say otherwise",
                u.label()
            );
            rec.notices.push(said.clone());
            guess = Some(said);
            (u, format!("the magnitude at rest ({typical:.4})"), true)
        }
    };
    let factor = match (units, options.counts_per_g) {
        (Units::G, _) => Some(STANDARD_GRAVITY_MPS2),
        (Units::Raw, Some(c)) if c.is_finite() && c > 0.0 => Some(STANDARD_GRAVITY_MPS2 / c),
        (Units::Raw, Some(c)) => {
            return Err(ReadError::File {
                path: name.into(),
                message: format!("--counts-per-g must be positive, got {c}"),
            });
        }
        _ => None,
    };
    rec.read_units = Some(units);
    if let Some(f) = factor {
        rec.acc.iter_mut().for_each(|v| v.iter_mut().for_each(|x| *x *= f));
        rec.units = Some(Units::Mps2);
    } else {
        rec.units = Some(units);
    }
    Ok(AccUnits { units, evidence, guessed, factor: factor.unwrap_or(1.0), guess })
}

/// A unit of acceleration as the reading writes it.
pub(super) fn acc_units_word(u: Units) -> &'static str {
    match u {
        Units::Mps2 => "m/s^2",
        Units::G => "g",
        Units::Raw => "counts",
    }
}

/// The accelerometer unit a header writes (`[m s^-2]`, `m/s^2`, `_mps2`, `(g)`, `counts`).
pub(super) fn acc_unit_of(unit: &str) -> Option<Units> {
    let u: String = unit.to_lowercase().chars().filter(|c| !c.is_whitespace() && *c != '_').collect();
    match u.as_str() {
        "m/s^2" | "m/s2" | "m/s²" | "ms^-2" | "ms-2" | "ms2" | "mps2" | "mss" | "m/s/s" | "ms⁻²" | "m·s^-2"
        | "m·s⁻²" => Some(Units::Mps2),
        "g" | "gee" => Some(Units::G),
        "counts" | "raw" | "lsb" | "adc" => Some(Units::Raw),
        _ => None,
    }
}

/// The gyroscope unit a header writes (`[rad s^-1]`, `[rad/s]`, `(deg/s)`, `dps`, `_rad`).
pub(super) fn gyro_unit_of(unit: &str) -> Option<GyroUnits> {
    let u: String = unit.to_lowercase().chars().filter(|c| !c.is_whitespace() && *c != '_').collect();
    match u.as_str() {
        "rad/s" | "rads^-1" | "rads-1" | "rads⁻¹" | "rad·s^-1" | "rad·s⁻¹" | "rads" | "radps" | "rad" | "rad/sec" => {
            Some(GyroUnits::Rad)
        }
        "deg/s" | "°/s" | "dps" | "degs" | "degps" | "deg" | "degs^-1" | "degs-1" | "deg/sec" | "º/s" => {
            Some(GyroUnits::Deg)
        }
        "counts" | "raw" | "lsb" | "adc" => Some(GyroUnits::Raw),
        _ => None,
    }
}

pub(super) fn mag_unit_of(unit: &str) -> Option<crate::calib::mag::MagUnits> {
    crate::calib::mag::MagUnits::parse(unit)
}

/// The unit a triad's three header names state, with the names as its evidence: `None`
/// when none states one; an error when they disagree or one is not a unit of this quantity.
pub(super) fn triad_unit<U: Copy + PartialEq>(
    names: &[String],
    units: &[Option<String>],
    cols: [usize; 3],
    what: &str,
    parse: impl Fn(&str) -> Option<U>,
) -> Result<Option<(U, String)>, String> {
    let mut found: Option<(U, String)> = None;
    for c in cols {
        let Some(text) = units.get(c).and_then(|u| u.as_deref()) else { continue };
        let name = names.get(c).map(String::as_str).unwrap_or("?");
        let Some(u) = parse(text) else {
            return Err(format!(
                "column {c} '{name}' states the unit '{text}', which is not a unit of {what} Plumb reads: give the unit with a flag (see --help)"
            ));
        };
        match &found {
            Some((v, first)) if *v != u => {
                return Err(format!("the {what} columns state different units ({first} and '{name}')"));
            }
            Some(_) => {}
            None => found = Some((u, format!("'{name}'"))),
        }
    }
    Ok(found)
}
