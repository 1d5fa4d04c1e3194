//! The live line protocol: one sample per line, numbers separated by commas, spaces,
//! tabs or semicolons, an optional header line, an optional timestamp column. The same
//! tokenizer and header rules as recordings (`io::text`). Garbage is counted, never
//! fatal, and memory stays bounded whatever arrives: a line longer than
//! [`MAX_LIVE_LINE`] is dropped up to its newline, and only the last few lines are kept
//! for the preview.

use std::collections::VecDeque;

use serde::{Deserialize, Serialize};

use crate::calib::gravity::STANDARD_GRAVITY_MPS2;
use crate::io::text::{
    Delimiter, Layout, header_states_time_unit, layout_from_header, parse_number, split_fields, time_unit_from_values,
};

/// Longest accepted live line, bytes.
pub const MAX_LIVE_LINE: usize = 4096;
/// Lines kept for the preview.
pub const PREVIEW_LINES: usize = 8;
/// Samples held back while the steps of a time column that states no unit tell its unit
/// (by the recordings' rule, [`time_unit_from_values`]).
pub const TIME_UNIT_SAMPLES: usize = 32;

/// Units of a live stream.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum LiveUnits {
    Mps2,
    G,
    /// Raw counts converted with this many counts per g, after subtracting `zero` (the
    /// count at 0 g: 0 for signed converters, 32768 for unsigned 16-bit ones).
    Counts {
        per_g: f64,
        #[serde(default)]
        zero: f64,
    },
}

/// Which units a stream is sent in, before the numbers of raw counts are known (the wizard's
/// choice and `plumb record --units`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
pub enum UnitsKind {
    Mps2,
    G,
    #[value(alias = "raw")]
    Counts,
}

/// Unit of a stream's time column.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
pub enum TimeUnit {
    /// From the header's name (`t_ms`, `time_us`, …), else told from the first samples'
    /// steps as for a recording, with a notice.
    Auto,
    S,
    Ms,
    Us,
    Ns,
}

impl TimeUnit {
    pub const ALL: [TimeUnit; 5] = [TimeUnit::Auto, TimeUnit::S, TimeUnit::Ms, TimeUnit::Us, TimeUnit::Ns];

    pub fn label(self) -> &'static str {
        match self {
            TimeUnit::Auto => "auto",
            TimeUnit::S => "s",
            TimeUnit::Ms => "ms",
            TimeUnit::Us => "µs",
            TimeUnit::Ns => "ns",
        }
    }

    /// Seconds per unit ([`LineConfig::time_scale`]); `None` for auto.
    pub fn scale(self) -> Option<f64> {
        match self {
            TimeUnit::Auto => None,
            TimeUnit::S => Some(1.0),
            TimeUnit::Ms => Some(1e-3),
            TimeUnit::Us => Some(1e-6),
            TimeUnit::Ns => Some(1e-9),
        }
    }
}

impl LiveUnits {
    /// The units of this kind; raw counts need a positive number of counts per g.
    pub fn of(kind: UnitsKind, counts_per_g: f64, zero: f64) -> Result<LiveUnits, String> {
        Ok(match kind {
            UnitsKind::Mps2 => LiveUnits::Mps2,
            UnitsKind::G => LiveUnits::G,
            UnitsKind::Counts if !(counts_per_g.is_finite() && counts_per_g > 0.0) => {
                return Err(format!("counts per g must be a positive number, got {counts_per_g}"));
            }
            UnitsKind::Counts => LiveUnits::Counts { per_g: counts_per_g, zero },
        })
    }

    /// A value in these units in m/s².
    pub fn to_mps2(self, v: f64) -> f64 {
        let (zero, k) = self.conversion();
        (v - zero) * k
    }

    /// An m/s² value back in these units (`to_mps2`'s inverse): a count whole again when it
    /// was whole (the round trip costs a few ulps).
    pub fn from_mps2(self, a: f64) -> f64 {
        let (zero, k) = self.conversion();
        let c = a / k + zero;
        let r = c.round();
        if matches!(self, LiveUnits::Counts { .. }) && (c - r).abs() <= 1e-6 * c.abs().max(1.0) { r } else { c }
    }

    /// (zero, factor): m/s² = (value − zero) · factor.
    fn conversion(self) -> (f64, f64) {
        match self {
            LiveUnits::Mps2 => (0.0, 1.0),
            LiveUnits::G => (0.0, STANDARD_GRAVITY_MPS2),
            LiveUnits::Counts { per_g, zero } => (zero, STANDARD_GRAVITY_MPS2 / per_g),
        }
    }
}

impl std::fmt::Display for LiveUnits {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LiveUnits::Mps2 => write!(f, "m/s^2"),
            LiveUnits::G => write!(f, "g (1 g = {STANDARD_GRAVITY_MPS2} m/s^2)"),
            LiveUnits::Counts { per_g, zero } => write!(f, "raw counts, {per_g} counts per g, zero at {zero}"),
        }
    }
}

/// How to read the stream.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LineConfig {
    pub time_col: Option<usize>,
    /// Seconds per unit of the time column (0.001 for a board printing milliseconds);
    /// `None`: from the header's name (`t_ms`, `time_us`, …), else told from the first
    /// [`TIME_UNIT_SAMPLES`] samples' steps, with a notice.
    #[serde(default)]
    pub time_scale: Option<f64>,
    pub acc_cols: Option<[usize; 3]>,
    pub units: LiveUnits,
    /// Sensor axis i is `sign · column value remap[i].0` (for boards mounted differently).
    pub remap: [(usize, f64); 3],
    /// The units of gyroscope columns, when known; otherwise the gyroscope's fit guesses
    /// them from the turns and says so.
    #[serde(default)]
    pub gyro_units: Option<crate::calib::recording::GyroUnits>,
    /// Counts per °/s of a raw-count gyroscope (a datasheet's sensitivity, e.g. 131 for an
    /// MPU-6050 at ±250 °/s): its counts are then converted to °/s as they arrive.
    #[serde(default)]
    pub gyro_counts_per_dps: Option<f64>,
}

impl LineConfig {
    /// The units the gyroscope's samples come out in: °/s for counts with a sensitivity.
    pub fn stated_gyro_units(&self) -> Option<crate::calib::recording::GyroUnits> {
        use crate::calib::recording::GyroUnits;
        match (self.gyro_units, self.gyro_counts_per_dps) {
            (Some(GyroUnits::Raw), Some(c)) if c > 0.0 => Some(GyroUnits::Deg),
            (u, _) => u,
        }
    }
}

impl Default for LineConfig {
    fn default() -> Self {
        Self {
            time_col: None,
            time_scale: None,
            acc_cols: None,
            units: LiveUnits::Mps2,
            remap: [(0, 1.0), (1, 1.0), (2, 1.0)],
            gyro_units: None,
            gyro_counts_per_dps: None,
        }
    }
}

/// Parse an axis remap like `y,-x,z`: sensor x, y, z in turn, each a device axis with an
/// optional sign. Every device axis must be used once.
pub fn parse_remap(text: &str) -> Result<[(usize, f64); 3], String> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let [a, b, c] = parts[..] else { return Err("expected three axes like y,-x,z".into()) };
    let one = |p: &str| -> Result<(usize, f64), String> {
        let (sign, axis) = match p.strip_prefix('-') {
            Some(r) => (-1.0, r),
            None => (1.0, p.strip_prefix('+').unwrap_or(p)),
        };
        match axis {
            "x" | "X" => Ok((0, sign)),
            "y" | "Y" => Ok((1, sign)),
            "z" | "Z" => Ok((2, sign)),
            _ => Err(format!("'{p}' is not an axis: use x, y or z with an optional -")),
        }
    };
    let r = [one(a)?, one(b)?, one(c)?];
    if r[0].0 == r[1].0 || r[0].0 == r[2].0 || r[1].0 == r[2].0 {
        return Err("each of x, y and z must appear once".into());
    }
    Ok(r)
}

/// The remap as text, the form [`parse_remap`] reads.
pub fn remap_text(r: &[(usize, f64); 3]) -> String {
    r.iter()
        .map(|(i, s)| format!("{}{}", if *s < 0.0 { "-" } else { "" }, ["x", "y", "z"].get(*i).unwrap_or(&"?")))
        .collect::<Vec<_>>()
        .join(",")
}

/// One sample: the device's time if it sends one (s), the acceleration in m/s², and the
/// angular rate as sent (in [`LineConfig::gyro_units`]) when the stream has gyroscope columns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LiveSample {
    pub device_time_s: Option<f64>,
    pub acc_mps2: [f64; 3],
    pub gyro: Option<[f64; 3]>,
    /// The magnetic field as sent (units guessed from its magnitude where it is calibrated).
    pub mag: Option<[f64; 3]>,
}

/// What arrived.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LineStats {
    pub lines: u64,
    pub samples: u64,
    pub bad: u64,
    pub too_long: u64,
    pub last_error: Option<String>,
    /// What the reading of the stream rests on a guess for (the time unit told from the
    /// steps), one line each, as a recording's notices.
    pub notices: Vec<String>,
}

/// Turns bytes into samples.
#[derive(Debug, Clone)]
pub struct LineParser {
    config: LineConfig,
    buf: Vec<u8>,
    discarding: bool,
    layout: Option<Layout>,
    /// The time column states its unit (the header or [`LineConfig::time_scale`]).
    time_stated: bool,
    /// The unit told from the steps: `Some(Some(f))` seconds per unit, `Some(None)` none
    /// fits (the host's clock times the samples), `None` not told yet.
    time_told: Option<Option<f64>>,
    /// Samples waiting for the time unit, their times as sent.
    held: Vec<LiveSample>,
    /// Held samples were handed over untimed once (and said).
    released_untold: bool,
    pub stats: LineStats,
    /// The last lines, raw (reused buffers; turned into text only when asked).
    preview: VecDeque<Vec<u8>>,
    ranges: Vec<(usize, usize)>,
    numbers: Vec<Option<f64>>,
}

impl LineParser {
    pub fn new(config: LineConfig) -> Self {
        Self {
            config,
            buf: Vec::with_capacity(256),
            discarding: false,
            layout: None,
            time_stated: false,
            time_told: None,
            held: Vec::new(),
            released_untold: false,
            stats: LineStats::default(),
            preview: VecDeque::with_capacity(PREVIEW_LINES),
            ranges: Vec::with_capacity(16),
            numbers: Vec::with_capacity(16),
        }
    }

    /// The last lines received (lossy text, control characters shown as ·), oldest first.
    pub fn preview(&self) -> Vec<String> {
        self.preview.iter().map(|l| show(l)).collect()
    }

    /// Feed a chunk of bytes; complete lines become samples in `out`.
    pub fn feed(&mut self, bytes: &[u8], out: &mut Vec<LiveSample>) {
        for chunk in bytes.split_inclusive(|b| *b == b'\n') {
            let complete = chunk.last() == Some(&b'\n');
            let body = if complete { &chunk[..chunk.len() - 1] } else { chunk };
            if self.discarding {
                if complete {
                    self.discarding = false;
                }
                continue;
            }
            if self.buf.len() + body.len() > MAX_LIVE_LINE {
                self.buf.clear();
                self.stats.too_long += 1;
                self.stats.lines += 1;
                self.stats.last_error = Some(format!("a line longer than {MAX_LIVE_LINE} bytes was dropped"));
                self.discarding = !complete;
                continue;
            }
            self.buf.extend_from_slice(body);
            if complete {
                let line = std::mem::take(&mut self.buf);
                self.line(&line, out);
                self.buf = line;
                self.buf.clear();
            }
        }
    }

    /// Samples are waiting for their time unit.
    pub fn holding(&self) -> bool {
        !self.held.is_empty()
    }

    /// Hand over the samples waiting for their time unit, timed by the host's clock (a
    /// stream gone quiet before enough steps arrived; the end of a replay): the unit stays
    /// untold until enough samples arrive.
    pub fn release(&mut self, out: &mut Vec<LiveSample>) {
        if self.held.len() >= TIME_UNIT_SAMPLES {
            return self.tell_time_unit(out);
        }
        if !self.held.is_empty() && !self.released_untold {
            // Said once: these samples' own times are not used.
            self.released_untold = true;
            self.stats.notices.push(format!(
                "{} sample(s) came before their time column's unit could be told (it takes {TIME_UNIT_SAMPLES}): timed by the host's clock; set the time unit (--time-unit) to use the device's",
                self.held.len()
            ));
        }
        out.extend(self.held.drain(..).map(|s| LiveSample { device_time_s: None, ..s }));
    }

    /// Tell the time unit from the held samples' steps and hand them over in seconds.
    fn tell_time_unit(&mut self, out: &mut Vec<LiveSample>) {
        let values: Vec<f64> = self.held.iter().filter_map(|s| s.device_time_s).collect();
        let column = self.layout.and_then(|l| l.time).map_or(0, |(c, _)| c);
        let (factor, notice) = match time_unit_from_values(&values, column) {
            Ok((f, notice)) => (Some(f), notice.replace("give --time-unit", "set the time unit (--time-unit)")),
            Err(e) => (
                None,
                format!(
                    "{}; until it is set the samples are timed by the host's clock",
                    e.replace("give --time-unit", "set the time unit (--time-unit)")
                ),
            ),
        };
        self.time_told = Some(factor);
        self.stats.notices.push(notice);
        out.extend(self.held.drain(..).map(|s| LiveSample {
            device_time_s: s.device_time_s.and_then(|t| factor.map(|f| in_seconds(t, f))),
            ..s
        }));
    }

    fn bad(&mut self, why: String) {
        self.stats.bad += 1;
        self.stats.last_error = Some(why);
    }

    fn line(&mut self, raw: &[u8], out: &mut Vec<LiveSample>) {
        let line = raw.trim_ascii();
        if line.is_empty() {
            return;
        }
        self.stats.lines += 1;
        let mut slot =
            if self.preview.len() == PREVIEW_LINES { self.preview.pop_front().unwrap_or_default() } else { Vec::new() };
        slot.clear();
        slot.extend_from_slice(&line[..line.len().min(120)]);
        self.preview.push_back(slot);
        if line[0] == b'#' {
            return;
        }
        // Per line: a garbage line must not decide how the good ones split.
        let delim = Delimiter::detect(line);
        let mut ranges = std::mem::take(&mut self.ranges);
        let mut numbers = std::mem::take(&mut self.numbers);
        ranges.clear();
        numbers.clear();
        split_fields(line, delim, |a, b| ranges.push((a, b)));
        numbers.extend(ranges.iter().map(|&(a, b)| parse_number(&line[a..b]).ok()));
        self.sample(line, &ranges, &numbers, out);
        self.ranges = ranges;
        self.numbers = numbers;
    }

    fn sample(&mut self, line: &[u8], ranges: &[(usize, usize)], numbers: &[Option<f64>], out: &mut Vec<LiveSample>) {
        let field = |i: usize| ranges.get(i).map(|&(a, b)| &line[a..b]);
        if numbers.iter().any(|n| n.is_none()) {
            // A header (before or between data), or garbage.
            let names: Vec<&[u8]> = (0..ranges.len()).filter_map(field).collect();
            if let Some(l) = layout_from_header(&names) {
                self.layout = Some(self.apply(l));
                self.time_stated = header_states_time_unit(&names) || self.config.time_scale.is_some();
                return;
            }
            return self.bad(format!("not a row of numbers: '{}'", show(&line[..line.len().min(60)])));
        }
        let n = numbers.len();
        let layout = match self.layout {
            Some(l) => l,
            None => {
                // As recordings: 3 numbers x y z; 4–6 t x y z; 7, 8 or more than 10: t,
                // acceleration, gyroscope; 9: acceleration, gyroscope, magnetometer (a 9-axis
                // board without time); 10: t and those three.
                let guess = match n {
                    3 => Layout::acc_only(None, [0, 1, 2]),
                    4..=6 => Layout::acc_only(Some((0, 1.0)), [1, 2, 3]),
                    9 => Layout { gyro: Some([3, 4, 5]), mag: Some([6, 7, 8]), ..Layout::acc_only(None, [0, 1, 2]) },
                    10 => Layout {
                        gyro: Some([4, 5, 6]),
                        mag: Some([7, 8, 9]),
                        ..Layout::acc_only(Some((0, 1.0)), [1, 2, 3])
                    },
                    n if n >= 7 => Layout { gyro: Some([4, 5, 6]), ..Layout::acc_only(Some((0, 1.0)), [1, 2, 3]) },
                    _ => return self.bad(format!("{n} numbers: a sample needs at least x, y, z")),
                };
                self.time_stated = self.config.time_scale.is_some();
                *self.layout.insert(self.apply(guess))
            }
        };
        let get = |i: usize| numbers.get(i).copied().flatten();
        let (Some(x), Some(y), Some(z)) = (get(layout.acc[0]), get(layout.acc[1]), get(layout.acc[2])) else {
            return self.bad(format!("{n} numbers, but the acceleration columns are {:?}", layout.acc));
        };
        let v = [x, y, z];
        let (zero, k) = self.config.units.conversion();
        let acc = self.config.remap.map(|(i, s)| s * (v.get(i).copied().unwrap_or(f64::NAN) - zero) * k);
        if acc.iter().any(|a| !a.is_finite()) {
            return self.bad("the axis remap names a column that does not exist".into());
        }
        let device_time_s = layout.time.and_then(|(i, scale)| get(i).map(|t| in_seconds(t, scale)));
        // The gyroscope on the same board: the same remap of its axes, its units kept.
        let per = match (self.config.gyro_units, self.config.gyro_counts_per_dps) {
            (Some(crate::calib::recording::GyroUnits::Raw), Some(c)) if c > 0.0 => c,
            _ => 1.0,
        };
        let gyro = layout.gyro.and_then(|g| {
            let w = [get(g[0])?, get(g[1])?, get(g[2])?];
            Some(self.config.remap.map(|(i, s)| s * w.get(i).copied().unwrap_or(f64::NAN) / per))
        });
        // The magnetometer on the same board: the same remap of its axes, as sent.
        let mag = layout.mag.and_then(|m| {
            let v = [get(m[0])?, get(m[1])?, get(m[2])?];
            Some(self.config.remap.map(|(i, s)| s * v.get(i).copied().unwrap_or(f64::NAN)))
        });
        self.stats.samples += 1;
        let sample = LiveSample { device_time_s, acc_mps2: acc, gyro, mag };
        if device_time_s.is_none() || self.time_stated {
            return out.push(sample);
        }
        match self.time_told {
            Some(f) => out
                .push(LiveSample { device_time_s: device_time_s.and_then(|t| f.map(|f| in_seconds(t, f))), ..sample }),
            None => {
                self.held.push(sample);
                if self.held.len() >= TIME_UNIT_SAMPLES {
                    self.tell_time_unit(out);
                }
            }
        }
    }

    fn apply(&self, mut l: Layout) -> Layout {
        if let Some(a) = self.config.acc_cols {
            l.acc = a;
        }
        if let Some(t) = self.config.time_col {
            l.time = Some((t, 1.0));
        }
        if let (Some(scale), Some((t, _))) = (self.config.time_scale, l.time) {
            l.time = Some((t, scale));
        }
        l
    }
}

/// A time in units of `factor` seconds, in seconds: divided by the whole number of units
/// in a second where there is one (1500 ms is 1.5 s, 100 µs is 10⁻⁴ s, correctly rounded,
/// as the text reader gives them), else multiplied.
fn in_seconds(t: f64, factor: f64) -> f64 {
    let per = (1.0 / factor).round();
    if per > 1.0 && (per * factor - 1.0).abs() < 1e-12 { t / per } else { t * factor }
}

fn show(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).chars().map(|c| if c.is_control() { '·' } else { c }).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(cfg: LineConfig, chunks: &[&[u8]]) -> (Vec<LiveSample>, LineStats) {
        let mut p = LineParser::new(cfg);
        let mut out = Vec::new();
        for c in chunks {
            p.feed(c, &mut out);
        }
        // As at the end of a replay.
        p.release(&mut out);
        (out, p.stats)
    }

    #[test]
    fn clean_lines_split_across_chunks() {
        let (s, st) = parse(LineConfig::default(), &[b"t_s,ax,ay,az\n0.01,1,2,", b"3\n0.02,4,5,6\n"]);
        assert_eq!(s.len(), 2);
        assert_eq!(s[0].acc_mps2, [1.0, 2.0, 3.0]);
        assert_eq!(s[1].device_time_s, Some(0.02));
        assert_eq!(st.bad, 0);
    }

    #[test]
    fn nine_or_ten_numbers_bring_the_magnetometer_with_the_remap() {
        // Nine numbers: acceleration, gyroscope, magnetometer (a 9-axis board with no time).
        let (s, st) = parse(LineConfig::default(), &[b"1 2 3 0.1 0.2 0.3 20 -5 40\n"]);
        assert_eq!((s.len(), st.bad), (1, 0));
        assert_eq!((s[0].device_time_s, s[0].acc_mps2), (None, [1.0, 2.0, 3.0]));
        assert_eq!((s[0].gyro, s[0].mag), (Some([0.1, 0.2, 0.3]), Some([20.0, -5.0, 40.0])));
        // Ten: the time first (in s, as stated). The axis remap turns the magnetometer as the
        // other triads.
        let remap = LineConfig { remap: [(1, 1.0), (0, -1.0), (2, 1.0)], time_scale: Some(1.0), ..Default::default() };
        let (s, _) = parse(remap, &[b"0.5,1,2,3,0.1,0.2,0.3,20,-5,40\n"]);
        assert_eq!(s[0].device_time_s, Some(0.5));
        assert_eq!(s[0].acc_mps2, [2.0, -1.0, 3.0]);
        assert_eq!(s[0].mag, Some([-5.0, -20.0, 40.0]));
        // Seven and eight stay without one.
        let (s, _) = parse(LineConfig::default(), &[b"0.01 1 2 3 0.1 0.2 0.3 25\n"]);
        assert_eq!(s[0].mag, None);
    }

    #[test]
    fn gyroscope_columns_come_with_the_acceleration_and_its_remap() {
        // Seven numbers without a header: t, acceleration, gyroscope.
        let (s, _) = parse(LineConfig::default(), &[b"0.01 1 2 3 0.1 0.2 0.3\n"]);
        assert_eq!(s[0].gyro, Some([0.1, 0.2, 0.3]));
        // Named columns, and a board turned 90° about z: both triads remapped alike.
        let remap = parse_remap("y,-x,z").unwrap();
        let (s, _) =
            parse(LineConfig { remap, ..Default::default() }, &[b"t,ax,ay,az,gx,gy,gz\n0,1,2,3,0.1,0.2,0.3\n"]);
        assert_eq!(s[0].acc_mps2, [2.0, -1.0, 3.0]);
        assert_eq!(s[0].gyro, Some([0.2, -0.1, 0.3]));
        // Four numbers stay t, x, y, z without a gyroscope.
        let (s, _) = parse(LineConfig::default(), &[b"0 1 2 3\n"]);
        assert_eq!(s[0].gyro, None);
    }

    #[test]
    fn garbage_is_counted_not_fatal() {
        let (s, st) = parse(LineConfig::default(), &[b"hello\n1 2 3\n1;2\nnan nan nan\n\xff\xfe\x00\n4,5,6\n"]);
        assert_eq!(s.len(), 2);
        assert_eq!(st.bad, 4, "{st:?}");
    }

    #[test]
    fn endless_line_keeps_memory_bounded() {
        let mut p = LineParser::new(LineConfig::default());
        let mut out = Vec::new();
        let junk = vec![b'7'; 1000];
        for _ in 0..10_000 {
            p.feed(&junk, &mut out);
            assert!(p.buf.capacity() <= 2 * MAX_LIVE_LINE + 256);
        }
        p.feed(b"\n1,2,3\n", &mut out);
        assert_eq!(out.len(), 1);
        assert_eq!(p.stats.too_long, 1);
    }

    #[test]
    fn time_in_milliseconds() {
        // A board printing millis(): no header, four numbers.
        let ms = LineConfig { time_scale: Some(1e-3), ..Default::default() };
        let (s, _) = parse(ms, &[b"1500,0,0,9.8\n1501,0,0,9.8\n"]);
        assert_eq!(s.iter().map(|x| x.device_time_s).collect::<Vec<_>>(), [Some(1.5), Some(1.501)]);
        // The header's name says so by itself.
        let (s, _) = parse(LineConfig::default(), &[b"t_ms,ax,ay,az\n250,0,0,9.8\n"]);
        assert_eq!(s[0].device_time_s, Some(0.25));
    }

    /// `lines` lines of `t,0,0,9.8` with t = start + i·step, as one chunk.
    fn ramp(header: &str, start: f64, step: f64, lines: usize) -> Vec<u8> {
        let mut text = header.to_string();
        for i in 0..lines {
            text += &format!("{},0,0,9.8\n", start + i as f64 * step);
        }
        text.into_bytes()
    }

    #[test]
    fn a_time_column_that_states_no_unit_is_told_from_its_steps_never_taken_as_seconds() {
        // millis() at 1 kHz, no header: held until 32 samples tell the unit, then in seconds.
        let mut p = LineParser::new(LineConfig::default());
        let mut out = Vec::new();
        p.feed(&ramp("", 1500.0, 1.0, TIME_UNIT_SAMPLES - 1), &mut out);
        assert!(out.is_empty() && p.holding());
        p.feed(&ramp("", 1531.0, 1.0, 5), &mut out);
        assert_eq!(out.len(), TIME_UNIT_SAMPLES + 4);
        assert_eq!(out[0].device_time_s, Some(1.5));
        assert_eq!(out[35].device_time_s, Some(1.535));
        assert!(p.stats.notices.len() == 1 && p.stats.notices[0].contains("read in ms"), "{:?}", p.stats.notices);
        // A header `t` states no unit either; microsecond steps of 2500 (400 Hz).
        let (s, st) = parse(LineConfig::default(), &[&ramp("t,ax,ay,az\n", 0.0, 2500.0, 40)]);
        assert_eq!(s[4].device_time_s, Some(0.01));
        assert!(st.notices[0].contains("read in us"), "{:?}", st.notices);
        // Seconds are told as such (100 Hz).
        let (s, st) = parse(LineConfig::default(), &[&ramp("", 0.0, 0.01, 40)]);
        assert_eq!(s[1].device_time_s, Some(0.01));
        assert!(st.notices[0].contains("read in s,"), "{:?}", st.notices);
        // A step no unit settles (10 Hz in ms or 10 kHz in µs): timed by the host's clock, and said.
        let (s, st) = parse(LineConfig::default(), &[&ramp("", 0.0, 100.0, 40)]);
        assert!(s.len() == 40 && s.iter().all(|x| x.device_time_s.is_none()));
        assert!(st.notices[0].contains("host's clock") && st.notices[0].contains("--time-unit"), "{:?}", st.notices);
        // A unit that is set is used at once, with nothing said.
        let us = LineConfig { time_scale: Some(1e-6), ..Default::default() };
        let (s, st) = parse(us, &[&ramp("", 0.0, 100.0, 3)]);
        assert_eq!(s[1].device_time_s, Some(1e-4));
        assert!(st.notices.is_empty());
    }

    #[test]
    fn held_samples_are_released_on_the_host_clock_and_the_unit_stays_untold() {
        let mut p = LineParser::new(LineConfig::default());
        let mut out = Vec::new();
        p.feed(b"250,0,0,9.8\n", &mut out);
        assert!(out.is_empty());
        p.release(&mut out);
        assert_eq!(out.len(), 1);
        assert_eq!(out[0].device_time_s, None);
        assert!(!p.holding());
        assert!(
            p.stats.notices.len() == 1 && p.stats.notices[0].contains("timed by the host's clock"),
            "{:?}",
            p.stats.notices
        );
        // Later samples are held again until they tell it.
        p.feed(&ramp("", 251.0, 1.0, TIME_UNIT_SAMPLES), &mut out);
        assert_eq!(out.len(), 1 + TIME_UNIT_SAMPLES);
        assert_eq!(out[1].device_time_s, Some(0.251));
    }

    #[test]
    fn units_and_remap() {
        let cfg = LineConfig {
            units: LiveUnits::Counts { per_g: 16384.0, zero: 0.0 },
            remap: [(1, 1.0), (0, -1.0), (2, 1.0)],
            ..Default::default()
        };
        let (s, _) = parse(cfg, &[b"16384 0 -16384\n"]);
        let g = STANDARD_GRAVITY_MPS2;
        let zeroed = LineConfig { units: LiveUnits::Counts { per_g: 4000.0, zero: 32768.0 }, ..Default::default() };
        let (z, _) = parse(zeroed, &[b"32768 36768 28768\n"]);
        assert_eq!(z[0].acc_mps2, [0.0, g, -g]);
        assert_eq!(parse_remap("y,-x,z").unwrap(), [(1, 1.0), (0, -1.0), (2, 1.0)]);
        assert_eq!(remap_text(&parse_remap("-Z,+x,y").unwrap()), "-z,x,y");
        assert!(parse_remap("x,x,z").unwrap_err().contains("once"));
        assert!(parse_remap("x,y").unwrap_err().contains("three"));
        assert!(parse_remap("x,y,w").unwrap_err().contains("'w'"));
        assert!(
            (s[0].acc_mps2[0] - 0.0).abs() < 1e-12
                && (s[0].acc_mps2[1] + g).abs() < 1e-12
                && (s[0].acc_mps2[2] + g).abs() < 1e-12
        );
    }

    #[test]
    fn a_raw_gyroscope_with_its_sensitivity_arrives_in_degrees_per_second() {
        use crate::calib::recording::GyroUnits;
        let config = LineConfig {
            gyro_units: Some(GyroUnits::Raw),
            gyro_counts_per_dps: Some(131.0),
            remap: parse_remap("y,-x,z").unwrap(),
            ..Default::default()
        };
        assert_eq!(config.stated_gyro_units(), Some(GyroUnits::Deg));
        let feed = |config: LineConfig| {
            let mut out = Vec::new();
            let mut p = LineParser::new(config);
            p.feed(b"0.01,0,0,9.8,131,262,-65.5\n", &mut out);
            p.release(&mut out);
            out[0].gyro
        };
        assert_eq!(feed(config), Some([2.0, -1.0, -0.5]));
        // Without a sensitivity the counts stay counts, and say so.
        let raw = LineConfig { gyro_units: Some(GyroUnits::Raw), ..Default::default() };
        assert_eq!(raw.stated_gyro_units(), Some(GyroUnits::Raw));
        assert_eq!(feed(raw), Some([131.0, 262.0, -65.5]));
    }
}
