//! The unit of a time column whose header states none: never assumed in silence.
//!
//! Absolute (epoch) times tell their unit by their size: a date in 2000–2100 is about
//! 10⁹ in seconds, 10¹² in ms, 10¹⁵ in µs, 10¹⁸ in ns. Otherwise the unit is the one that
//! gives an IMU's sample rate from the median step of the first rows: **plausible** is
//! 1 Hz … 100 kHz. Units are a thousand apart, so a step can give two plausible rates
//! (0.01 is 100 Hz in s or 100 kHz in ms); then the one in the band where IMUs are run
//! (5 Hz … 10 kHz) is taken, and the notice names the other. Where neither or both are
//! in that band, the read is refused and names `--time-unit`.

use super::*;

/// Plausible IMU sample rates, Hz.
pub const PLAUSIBLE_RATE_HZ: (f64, f64) = (1.0, 100_000.0);
/// The band of rates IMUs are run at, Hz: it settles a step that two units make plausible.
pub const USUAL_RATE_HZ: (f64, f64) = (5.0, 10_000.0);

/// How many first rows tell a time column's unit: enough for a robust median step and the
/// spread of the steps, few enough to cost nothing beside the read (the plain tokenizer).
pub(super) const SNIFF_ROWS: usize = 256;

/// The time units, with their factors to seconds.
pub(super) const TIME_UNITS: [(&str, f64); 4] = [("s", 1.0), ("ms", 1e-3), ("us", 1e-6), ("ns", 1e-9)];

/// The name of a factor to seconds ("s", "ms", "us", "ns", "10 kHz ticks").
pub fn time_unit_name(factor: f64) -> String {
    if let Some((n, _)) = TIME_UNITS.iter().find(|(_, f)| (factor / f - 1.0).abs() < 1e-9) {
        return (*n).into();
    }
    if (factor / 1e-4 - 1.0).abs() < 1e-9 {
        return "10 kHz ticks".into();
    }
    format!("{factor} s")
}

/// The unit a time column's first values show, with the evidence, and the notice that
/// says it was not stated; or the reason it cannot be told.
pub(super) struct TimeUnitChoice {
    pub(super) factor: f64,
    pub(super) evidence: String,
    pub(super) notice: String,
}

/// The time column's values in the first rows of `region` (at most `max_rows`).
pub(super) fn sniff_column(region: &[u8], delim: Delimiter, col: usize, max_rows: usize) -> Vec<f64> {
    let mut out = Vec::new();
    let mut ranges = Vec::with_capacity(16);
    for line in region.split(|b| *b == b'\n') {
        if out.len() >= max_rows {
            break;
        }
        let t = line.trim_ascii();
        if t.is_empty() || t[0] == b'#' || t.starts_with(b"//") {
            continue;
        }
        ranges.clear();
        split_fields(line, delim, |a, b| ranges.push((a, b)));
        if let Some(&(a, b)) = ranges.get(col)
            && let Ok(v) = parse_field(&line[a..b], delim.decimal_comma())
            && v.is_finite()
        {
            out.push(v);
        }
    }
    out
}

/// The unit of a time column that states none, from its first values, for the live line
/// protocol (the same rule as files): (seconds per unit, the notice that says how it was
/// told), or the reason no unit can be told.
pub fn time_unit_from_values(values: &[f64], column: usize) -> Result<(f64, String), String> {
    decide(values, column).map(|c| (c.factor, c.notice))
}

/// Decide the unit of a time column from its first values (see the module's rule).
/// `column` is 0-based, for the messages.
pub(super) fn decide(values: &[f64], column: usize) -> Result<TimeUnitChoice, String> {
    let flag = "give --time-unit s|ms|us|ns";
    let mut steps: Vec<f64> = values.windows(2).map(|w| w[1] - w[0]).filter(|d| *d > 0.0).collect();
    steps.sort_by(f64::total_cmp);
    let (Some(&first), Some(&median)) = (values.first(), steps.get(steps.len() / 2)) else {
        // Too few rows, or times that never increase: the time checks that follow say
        // what is wrong with them (no rows, equal times, times going back).
        return Ok(TimeUnitChoice {
            factor: 1.0,
            evidence: "none: too few increasing times to tell (taken as s)".into(),
            notice: format!(
                "time column {column} states no unit and has too few increasing times to tell: taken in s; {flag} otherwise"
            ),
        });
    };
    let rate_in = |f: f64| 1.0 / (median * f);
    let plausible = |r: f64| (PLAUSIBLE_RATE_HZ.0..=PLAUSIBLE_RATE_HZ.1).contains(&r);
    let usual = |r: f64| (USUAL_RATE_HZ.0..=USUAL_RATE_HZ.1).contains(&r);
    let show = |f: f64| format_rate(rate_in(f));
    // Epoch times: a date of 2000–2100 in one of the units.
    const EPOCH_S: (f64, f64) = (946_684_800.0, 4_102_444_800.0);
    for (name, f) in TIME_UNITS {
        let s = first * f;
        if (EPOCH_S.0..EPOCH_S.1).contains(&s) && plausible(rate_in(f)) {
            let year = 1970.0 + s / 31_557_600.0;
            return Ok(TimeUnitChoice {
                factor: f,
                evidence: format!("epoch time in {name} by its size ({first:.3e}, the year {year:.0})"),
                notice: format!(
                    "time column {column} states no unit: read as epoch {name} by its size ({first:.3e} is the year {year:.0} in {name}), giving {}; {flag} otherwise",
                    show(f)
                ),
            });
        }
    }
    let fits: Vec<(&str, f64)> = TIME_UNITS.iter().copied().filter(|(_, f)| plausible(rate_in(*f))).collect();
    let (p5, p95) = (steps[steps.len() / 20], steps[(steps.len() * 19 / 20).min(steps.len() - 1)]);
    let regular = p95 <= 1.5 * p5;
    let steps_said = if regular { "regular steps".to_string() } else { "irregular steps".to_string() };
    let pick = match fits[..] {
        [] => {
            return Err(format!(
                "the time column (column {column}) states no unit, and its median step {median} gives no IMU's rate in any unit (1 Hz … 100 kHz: s {}, ms {}, us {}, ns {}): {flag}, or --no-time with --rate HZ if it is not a time",
                show(1.0),
                show(1e-3),
                show(1e-6),
                show(1e-9)
            ));
        }
        [one] => Ok((one, None)),
        _ => {
            let in_band: Vec<(&str, f64)> = fits.iter().copied().filter(|(_, f)| usual(rate_in(*f))).collect();
            match in_band[..] {
                [one] => Ok((one, fits.iter().copied().find(|u| u.0 != one.0))),
                _ => Err(fits),
            }
        }
    };
    match pick {
        Ok(((name, f), other)) => {
            let why = match other {
                None => "the only unit that gives an IMU's rate".to_string(),
                Some((o, of)) => format!("the usual IMU rate; in {o} it would be {}", show(of)),
            };
            Ok(TimeUnitChoice {
                factor: f,
                evidence: format!("the rate it gives ({}, {why}; {steps_said})", show(f)),
                notice: format!(
                    "time column {column} states no unit: read in {name}, which gives {} ({why}); {flag} otherwise",
                    show(f)
                ),
            })
        }
        Err(fits) => {
            let said: Vec<String> = fits.iter().map(|(n, f)| format!("{n} gives {}", show(*f))).collect();
            Err(format!(
                "the time column (column {column}) states no unit and more than one fits ({}): {flag}",
                said.join(", ")
            ))
        }
    }
}

/// A rate in words: "100 Hz", "54.17 Hz", "50 kHz".
pub(super) fn format_rate(r: f64) -> String {
    if r >= 1000.0 { format!("{} kHz", trim_float(r / 1000.0)) } else { format!("{} Hz", trim_float(r)) }
}

fn trim_float(v: f64) -> String {
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp(step: f64, n: usize, start: f64) -> Vec<f64> {
        (0..n).map(|i| start + i as f64 * step).collect()
    }

    #[test]
    fn seconds_milliseconds_microseconds_and_epochs_are_told_apart() {
        let f = |v: &[f64]| decide(v, 0).map(|c| c.factor);
        assert_eq!(f(&ramp(0.01, 100, 0.0)), Ok(1.0), "100 Hz in s (ms would be 100 kHz: not the usual band)");
        assert_eq!(f(&ramp(0.0185, 100, 3.2)), Ok(1.0), "54 Hz in s");
        assert_eq!(f(&ramp(10.0, 100, 0.0)), Ok(1e-3), "Arduino millis() at 100 Hz");
        assert_eq!(f(&ramp(20.0, 100, 12345.0)), Ok(1e-3), "millis() at 50 Hz (us would be 50 kHz)");
        assert_eq!(f(&ramp(4000.0, 100, 9.0e7)), Ok(1e-6), "PX4 at 250 Hz, µs since boot");
        assert_eq!(f(&ramp(5.0e6, 100, 1.4037e18)), Ok(1e-9), "EuRoC ns epoch");
        assert_eq!(f(&ramp(1.0e7, 100, 1.76e18)), Ok(1e-9), "phone ns epoch");
        assert_eq!(f(&ramp(0.01, 100, 1.7e9)), Ok(1.0), "epoch seconds");
        assert_eq!(f(&ramp(10.0, 100, 1.7e12)), Ok(1e-3), "epoch ms");
    }

    #[test]
    fn an_ambiguous_or_impossible_time_column_is_refused_with_the_flag_named() {
        // 100 µs steps: 10 kHz in µs or 10 Hz in ms, both usual.
        let e = decide(&ramp(100.0, 100, 0.0), 3).err().unwrap_or_default();
        assert!(e.contains("--time-unit") && e.contains("column 3") && e.contains("ms gives"), "{e}");
        // Steps of 1e5 (s: 10 µHz; ns: 10 kHz, ms: 0.01 Hz, us: 10 Hz): µs and ns both usual.
        assert!(decide(&ramp(1e5, 100, 0.0), 0).is_err());
        // No increasing times: left to the time checks (equal times, times going back).
        assert_eq!(decide(&[5.0; 20], 0).map(|c| c.factor), Ok(1.0));
        assert!(decide(&[], 0).is_ok_and(|c| c.notice.contains("too few")));
        // A column of IMU-like values with no IMU rate in any unit.
        let e = decide(&ramp(1e-6, 50, 0.0), 2).err().unwrap_or_default();
        assert!(e.contains("--no-time") && e.contains("column 2"), "{e}");
    }
}
