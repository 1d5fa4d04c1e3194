//! How a recording was read: the *reading* of a file, produced before any number is
//! computed from it and kept with the samples.
//!
//! Every channel says where its role and its unit came from (its **evidence**): a header
//! name, a unit written in the header, a flag, the file's own comment line, the size of the
//! values, or only the column's position. What rests on a guess (position, magnitude, the
//! rate a time unit gives) is also a notice, which every command prints on standard error
//! and the result file records. `plumb inspect FILE` prints a reading and stops.
//!
//! Columns are 0-based, as in the file.

use serde::{Deserialize, Serialize};

/// How one file was read.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Reading {
    /// The file, as named on the command line.
    pub file: String,
    /// What kind of file: "CSV", "whitespace-separated text", "Xsens MT Manager export",
    /// "ROS 2 bag (MCAP)", … ("gzip-compressed" is said where it was).
    pub format: String,
    /// The field delimiter of a text file ("," ";" "tab" "spaces").
    pub delimiter: Option<String>,
    /// Every column with its role and the evidence for it.
    pub columns: Vec<ColumnReading>,
    /// Data rows read.
    pub rows: usize,
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// Where the rate came from.
    pub rate_evidence: String,
    /// The rate of the median step between times, Hz (what a data sheet calls the output
    /// rate); below `rate_hz` where the time line has gaps. `None` without a time column.
    pub rate_median_hz: Option<f64>,
    /// First to last sample, s.
    pub duration_s: f64,
    /// The time line: `None` when the samples are timed by a rate alone.
    pub time: Option<TimeReading>,
    pub accelerometer: Option<TriadReading>,
    pub gyroscope: Option<TriadReading>,
    pub temperature: Option<ChannelReading>,
    /// The magnetometer, when the file has one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub magnetometer: Option<TriadReading>,
    /// The assumptions that rest on a guess, one sentence each.
    pub notices: Vec<String>,
}

/// The time column and its unit.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct TimeReading {
    /// 0-based column; `None` when times are counted from a rate.
    pub column: Option<usize>,
    /// "s", "ms", "us", "ns", or "10 kHz ticks" (Xsens SampleTimeFine).
    pub unit: String,
    /// Where the unit came from.
    pub evidence: String,
    /// Whether the unit rests on a guess (the rate it gives), not on a statement.
    pub guessed: bool,
}

/// The three columns of a triad and their unit.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct TriadReading {
    /// 0-based x, y, z columns (`None` for a bag, whose messages name their fields).
    pub columns: Option<[usize; 3]>,
    /// The unit the values were read in: "m/s^2", "g", "counts", "rad/s", "deg/s", or
    /// "unstated" (a gyroscope whose unit is decided where it is used).
    pub units: String,
    /// Where the roles and the unit came from, e.g. "header names a_RS_S_x…; unit [m s^-2] in the header".
    pub evidence: String,
    /// Whether the roles or the unit rest on a guess (position, magnitude).
    pub guessed: bool,
}

/// A single channel (the temperature).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct ChannelReading {
    pub column: usize,
    pub evidence: String,
}

/// One column of the file.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct ColumnReading {
    pub index: usize,
    /// Its header name, when the file has a header.
    pub name: Option<String>,
    /// "time", "acc x", "gyro y", "temperature", "counter", "magnetometer z", "ignored", …
    pub role: String,
    /// Why: "header name", "position", "flag --acc-cols", …
    pub evidence: String,
}

impl Reading {
    /// The reading in words, one line each, for `plumb inspect` and the Recording view.
    pub fn describe(&self) -> Vec<String> {
        let mut out = vec![format!("{}: {}", self.file, self.format)];
        if let Some(d) = &self.delimiter {
            out.push(format!("delimiter: {d}"));
        }
        match &self.time {
            Some(t) => out.push(format!(
                "time: {} in {} ({}{})",
                t.column.map(|c| format!("column {c}")).unwrap_or_else(|| "counted from the rate".into()),
                t.unit,
                t.evidence,
                if t.guessed { "; a guess" } else { "" }
            )),
            None => out.push("time: none (samples counted from the rate)".into()),
        }
        out.push(format!(
            "rate: {:.3} Hz ({}); {} rows, {:.3} s",
            self.rate_hz, self.rate_evidence, self.rows, self.duration_s
        ));
        if let Some(m) = self.rate_median_hz.filter(|m| (m / self.rate_hz - 1.0).abs() > 0.01) {
            out.push(format!(
                "  the median step gives {m:.3} Hz: the time line has gaps (samples missing) or uneven steps"
            ));
        }
        for (what, t) in [
            ("accelerometer", &self.accelerometer),
            ("gyroscope", &self.gyroscope),
            ("magnetometer", &self.magnetometer),
        ] {
            match t {
                Some(t) => out.push(format!(
                    "{what}: {} {} ({}{})",
                    t.columns
                        .map(|c| format!("columns {}, {}, {}", c[0], c[1], c[2]))
                        .unwrap_or_else(|| "fields".into()),
                    if t.units == "unstated" { "with no unit stated".to_string() } else { format!("in {}", t.units) },
                    t.evidence,
                    if t.guessed { "; a guess" } else { "" }
                )),
                None if what == "magnetometer" => {}
                None => out.push(format!("{what}: none")),
            }
        }
        if let Some(t) = &self.temperature {
            out.push(format!("temperature: column {} ({})", t.column, t.evidence));
        }
        out
    }
}
