//! Reading recordings from delimited text: CSV, TSV, semicolon-separated or
//! whitespace-separated (the imu_tk `t x y z` format), streamed line by line.
//!
//! One tokenizer serves every variant (and the live line protocol): the delimiter
//! is taken from the first header or data line (`,` then `;` then tab; otherwise runs
//! of spaces). With a single-character delimiter empty fields count, so column
//! numbers stay true; surrounding spaces and quotes are trimmed.
//!
//! Lines before the data may be `#` comments, metadata (`Fs,100`, `rate: 200`) or a
//! header. Header names are matched case-insensitively ignoring `_ - . [ ] ( )` and
//! spaces: time `t`, `time`, `timestamp`, `time_s`, `sec`…; acceleration `ax`, `acc_x`,
//! `accel_x`, `acceleration_x`, `accelerometer_x`, `x`… A header-less file of 3
//! columns is read as `x y z`, of 4 or more as `t x y z …` (with a notice).

use std::fs::File;
use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};

use crate::calib::gravity::STANDARD_GRAVITY_MPS2;
use crate::calib::model::norm3;
use crate::calib::recording::{Recording, Units};

/// Longest accepted line, bytes.
pub const MAX_LINE_BYTES: usize = 64 * 1024;

/// How to read a text recording.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ReadOptions {
    /// 0-based time column (overrides detection).
    pub time_col: Option<usize>,
    /// 0-based x, y, z acceleration columns (override detection).
    pub acc_cols: Option<[usize; 3]>,
    /// Sample rate, Hz: used when there is no time column or the timestamps go backwards.
    pub rate_hz: Option<f64>,
    /// Units of the values; `None` guesses from the magnitude of the readings.
    pub units: Option<Units>,
    /// Converts raw counts to m/s² at read time.
    pub counts_per_g: Option<f64>,
    /// Skip and count bad data lines instead of stopping at the first.
    pub skip_bad_lines: bool,
}

/// A recording that could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    // Not a `source` field: the message carries the cause once, and `{:#}` would repeat it.
    #[error("{path}: cannot read the file: {cause}")]
    Io { path: String, cause: std::io::Error },
    #[error("{path}:{line}:{column}: {message}")]
    At { path: String, line: usize, column: usize, message: String },
    #[error("{path}: {message}")]
    File { path: String, message: String },
}

/// How a line splits into fields.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Delimiter {
    Char(u8),
    Whitespace,
}

impl Delimiter {
    /// The delimiter of a header or data line.
    pub fn detect(line: &[u8]) -> Delimiter {
        for d in [b',', b';', b'\t'] {
            if line.contains(&d) {
                return Delimiter::Char(d);
            }
        }
        Delimiter::Whitespace
    }
}

/// Split a line into fields; calls `f(start, end)` with the byte range of each trimmed
/// field (the 1-based column of a field is `start + 1`).
pub fn split_fields(line: &[u8], delim: Delimiter, mut f: impl FnMut(usize, usize)) {
    let is_space = |b: u8| b == b' ' || b == b'\t' || b == b'\r';
    match delim {
        Delimiter::Whitespace => {
            let mut i = 0;
            while i < line.len() {
                while i < line.len() && is_space(line[i]) {
                    i += 1;
                }
                let start = i;
                while i < line.len() && !is_space(line[i]) {
                    i += 1;
                }
                if i > start {
                    f(start, i);
                }
            }
        }
        Delimiter::Char(d) => {
            let mut start = 0;
            for field in line.split(|b| *b == d) {
                let mut a = 0;
                let mut b = field.len();
                while a < b && (is_space(field[a]) || field[a] == b'"') {
                    a += 1;
                }
                while b > a && (is_space(field[b - 1]) || field[b - 1] == b'"') {
                    b -= 1;
                }
                f(start + a, start + b);
                start += field.len() + 1;
            }
        }
    }
}

/// Parse a field as a finite number.
pub fn parse_number(field: &[u8]) -> Result<f64, &'static str> {
    let s = std::str::from_utf8(field).map_err(|_| "is not text")?;
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err("is not a finite number"),
        Err(_) => Err("is not a number"),
    }
}

/// What a header name means.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Role {
    Time(f64),
    Acc(usize),
    Axis(usize),
    Other,
}

fn normalise(name: &[u8]) -> String {
    name.iter().filter(|b| b.is_ascii_alphanumeric()).map(|b| b.to_ascii_lowercase() as char).collect()
}

fn role_of(name: &[u8]) -> Role {
    let n = normalise(name);
    let time_scale = |rest: &str| match rest {
        "" | "s" | "sec" | "secs" | "seconds" => Some(1.0),
        "ms" | "msec" => Some(1e-3),
        "us" | "usec" => Some(1e-6),
        "ns" | "nsec" => Some(1e-9),
        _ => None,
    };
    for prefix in ["timestamp", "time", "t"] {
        if let Some(rest) = n.strip_prefix(prefix)
            && let Some(scale) = time_scale(rest)
        {
            return Role::Time(scale);
        }
    }
    if matches!(n.as_str(), "sec" | "secs" | "seconds") {
        return Role::Time(1.0);
    }
    let axis_of = |c: char| match c {
        'x' => Some(0),
        'y' => Some(1),
        'z' => Some(2),
        _ => None,
    };
    if n.len() == 1 {
        if let Some(a) = n.chars().next().and_then(axis_of) {
            return Role::Axis(a);
        }
        return Role::Other;
    }
    const PREFIXES: [&str; 8] =
        ["a", "acc", "accl", "accel", "acceleration", "accelerometer", "linearacceleration", "imuacc"];
    if let Some(last) = n.chars().last()
        && let Some(axis) = axis_of(last)
    {
        let stem = &n[..n.len() - 1];
        if PREFIXES.contains(&stem) {
            return Role::Acc(axis);
        }
    }
    if let Some(first) = n.chars().next()
        && let Some(axis) = axis_of(first)
        && ["acc", "accel", "a"].contains(&&n[1..])
    {
        return Role::Acc(axis);
    }
    Role::Other
}

/// Column layout of the data rows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Layout {
    pub(crate) time: Option<(usize, f64)>,
    pub(crate) acc: [usize; 3],
}

pub(crate) fn layout_from_header(fields: &[&[u8]]) -> Option<Layout> {
    let roles: Vec<Role> = fields.iter().map(|f| role_of(f)).collect();
    let mut acc = [None; 3];
    let mut axis = [None; 3];
    let mut time = None;
    for (i, r) in roles.iter().enumerate() {
        match *r {
            Role::Time(s) if time.is_none() => time = Some((i, s)),
            Role::Acc(a) if acc[a].is_none() => acc[a] = Some(i),
            Role::Axis(a) if axis[a].is_none() => axis[a] = Some(i),
            _ => {}
        }
    }
    let pick = |v: [Option<usize>; 3]| -> Option<[usize; 3]> { Some([v[0]?, v[1]?, v[2]?]) };
    let acc = pick(acc).or_else(|| pick(axis))?;
    Some(Layout { time, acc })
}

fn metadata_rate(fields: &[&[u8]]) -> Option<f64> {
    let [key, value] = fields else { return None };
    let k = normalise(key);
    let is_rate = ["fs", "rate", "samplerate", "samplingrate", "samplingfrequency", "frequency", "hz", "odr", "ratehz"]
        .contains(&k.as_str());
    let v = parse_number(value).ok()?;
    (is_rate && v > 0.0).then_some(v)
}

/// A line with its 1-based number; `Err(number)` for a line over [`MAX_LINE_BYTES`].
pub type NumberedLine<'a> = (usize, Result<&'a [u8], usize>);

/// Streams lines of at most [`MAX_LINE_BYTES`], counting them.
pub struct LineReader<R> {
    inner: R,
    buf: Vec<u8>,
    line_no: usize,
}

impl<R: BufRead> LineReader<R> {
    pub fn new(inner: R) -> Self {
        Self { inner, buf: Vec::with_capacity(256), line_no: 0 }
    }

    /// The next line without its newline, `Ok(None)` at the end; `Err(line number)` for a
    /// line over the limit (the rest of it is skipped).
    pub fn next_line(&mut self) -> std::io::Result<Option<NumberedLine<'_>>> {
        self.buf.clear();
        let n = (&mut self.inner).take(MAX_LINE_BYTES as u64 + 1).read_until(b'\n', &mut self.buf)?;
        if n == 0 {
            return Ok(None);
        }
        self.line_no += 1;
        if self.buf.last() != Some(&b'\n') && self.buf.len() > MAX_LINE_BYTES {
            // Skip to the end of this overlong line.
            loop {
                let chunk = self.inner.fill_buf()?;
                if chunk.is_empty() {
                    break;
                }
                if let Some(p) = chunk.iter().position(|b| *b == b'\n') {
                    self.inner.consume(p + 1);
                    break;
                }
                let l = chunk.len();
                self.inner.consume(l);
            }
            return Ok(Some((self.line_no, Err(self.line_no))));
        }
        while matches!(self.buf.last(), Some(b'\n' | b'\r')) {
            self.buf.pop();
        }
        Ok(Some((self.line_no, Ok(&self.buf))))
    }

    /// 1-based number of the last line returned.
    pub fn line_no(&self) -> usize {
        self.line_no
    }
}

/// Read a recording from a file.
pub fn read_recording(path: &Path, options: &ReadOptions) -> Result<Recording, ReadError> {
    let name = path.display().to_string();
    let file = File::open(path).map_err(|cause| ReadError::Io { path: name.clone(), cause })?;
    read_recording_from(BufReader::with_capacity(1 << 18, file), &name, options)
}

struct BadLines {
    count: usize,
    first: Option<String>,
}

/// Read a recording from any buffered reader; `name` is used in messages.
pub fn read_recording_from<R: BufRead>(reader: R, name: &str, options: &ReadOptions) -> Result<Recording, ReadError> {
    let at =
        |line: usize, column: usize, message: String| ReadError::At { path: name.to_string(), line, column, message };
    let mut lines = LineReader::new(reader);
    let mut rec = Recording::default();
    let mut delim: Option<Delimiter> = None;
    let mut layout: Option<Layout> = None;
    let mut header_seen = false;
    let mut meta_rate = None;
    let mut bad = BadLines { count: 0, first: None };
    let mut total_lines_seen = 0usize;
    let mut ranges: Vec<(usize, usize)> = Vec::with_capacity(16);
    let mut values: Vec<f64> = Vec::with_capacity(16);
    let mut times_raw: Vec<f64> = Vec::new();

    loop {
        let next = lines.next_line().map_err(|cause| ReadError::Io { path: name.to_string(), cause })?;
        let Some((line_no, line)) = next else { break };
        total_lines_seen += 1;
        let line = match line {
            Ok(l) => l,
            Err(n) => {
                let msg = format!("line is longer than {} KiB: is this a text recording?", MAX_LINE_BYTES / 1024);
                if options.skip_bad_lines && layout.is_some() {
                    note_bad(&mut bad, n, &msg);
                    continue;
                }
                return Err(at(n, 1, msg));
            }
        };
        let trimmed = line.trim_ascii();
        if trimmed.is_empty() || trimmed[0] == b'#' || trimmed.starts_with(b"//") {
            continue;
        }
        let d = *delim.get_or_insert_with(|| Delimiter::detect(trimmed));
        ranges.clear();
        split_fields(line, d, |a, b| ranges.push((a, b)));
        let fields = ranges.iter().map(|&(a, b)| (a + 1, &line[a..b]));
        if let Some(lay) = layout {
            // A data row: parse the needed columns only.
            let mut row = [0.0; 4];
            let cols = [lay.time.map(|t| t.0), Some(lay.acc[0]), Some(lay.acc[1]), Some(lay.acc[2])];
            let mut err = None;
            for (slot, col) in cols.iter().enumerate() {
                let Some(col) = col else { continue };
                match ranges.get(*col) {
                    Some(&(a, b)) => match parse_number(&line[a..b]) {
                        Ok(v) => row[slot] = v,
                        Err(why) => {
                            err = Some((a + 1, format!("field {} '{}' {why}", col + 1, show(&line[a..b]))));
                            break;
                        }
                    },
                    None => {
                        err = Some((
                            line.len() + 1,
                            format!("row has {} fields, column {} is missing", ranges.len(), col + 1),
                        ));
                        break;
                    }
                }
            }
            match err {
                None => {
                    if let Some((_, scale)) = lay.time {
                        times_raw.push(row[0] * scale);
                    }
                    rec.acc.push([row[1], row[2], row[3]]);
                }
                Some((c, msg)) if options.skip_bad_lines => note_bad(&mut bad, line_no, &format!("column {c}: {msg}")),
                Some((c, msg)) => return Err(at(line_no, c, msg)),
            }
            continue;
        }
        // Before the data: header, metadata or the first data row.
        values.clear();
        let all_numeric = fields.clone().all(|(_, f)| match parse_number(f) {
            Ok(v) => {
                values.push(v);
                true
            }
            Err(_) => false,
        });
        if !all_numeric {
            let names: Vec<&[u8]> = fields.map(|(_, f)| f).collect();
            if !header_seen && let Some(l) = layout_from_header(&names) {
                header_seen = true;
                layout = Some(apply_overrides(l, options, names.len()).map_err(|m| at(line_no, 1, m))?);
                // The delimiter of the header decides; metadata lines may differ.
                delim = Some(Delimiter::detect(trimmed));
                continue;
            }
            if let Some(r) = metadata_rate(&names) {
                meta_rate = Some(r);
            }
            if options.time_col.is_some() || options.acc_cols.is_some() {
                // With explicit columns any non-numeric line before the data is a header or metadata.
                header_seen = header_seen || names.len() >= 3;
            }
            delim = None; // metadata lines may use another delimiter than the data
            continue;
        }
        // First data row without a recognised header.
        let n = values.len();
        let guessed = match (options.time_col, options.acc_cols) {
            (_, Some(_)) => Layout { time: None, acc: [0, 1, 2] },
            _ if n == 3 => Layout { time: None, acc: [0, 1, 2] },
            _ if n >= 4 => {
                rec.notices.push(format!("{name}: no header; reading column 1 as time (s) and columns 2–4 as x, y, z (use --time-col/--acc-cols otherwise)"));
                Layout { time: Some((0, 1.0)), acc: [1, 2, 3] }
            }
            _ => {
                return Err(at(line_no, 1, format!("a data row needs at least 3 numbers (x, y, z), this one has {n}")));
            }
        };
        let lay = apply_overrides(guessed, options, n).map_err(|m| at(line_no, 1, m))?;
        layout = Some(lay);
        if let Some((t, scale)) = lay.time {
            times_raw.push(values.get(t).copied().unwrap_or(0.0) * scale);
        }
        let get = |i: usize| {
            values
                .get(i)
                .copied()
                .ok_or_else(|| at(line_no, line.len() + 1, format!("row has {n} fields, column {} is missing", i + 1)))
        };
        rec.acc.push([get(lay.acc[0])?, get(lay.acc[1])?, get(lay.acc[2])?]);
    }

    if total_lines_seen == 0 {
        return Err(ReadError::File { path: name.into(), message: "the file is empty".into() });
    }
    if rec.acc.is_empty() {
        let message = if header_seen || layout.is_some() {
            "the file has a header but no data rows".to_string()
        } else {
            "no data rows found: expected lines of numbers (t, x, y, z or x, y, z), optionally after a header"
                .to_string()
        };
        return Err(ReadError::File { path: name.into(), message });
    }
    if bad.count > 0 {
        rec.notices.push(format!(
            "{name}: skipped {} bad line(s); first: {}",
            bad.count,
            bad.first.unwrap_or_default()
        ));
    }
    finish_times(&mut rec, times_raw, options, meta_rate, name)?;
    finish_units(&mut rec, options, name)?;
    Ok(rec)
}

fn note_bad(bad: &mut BadLines, line: usize, msg: &str) {
    bad.count += 1;
    if bad.first.is_none() {
        bad.first = Some(format!("line {line}: {msg}"));
    }
}

fn show(field: &[u8]) -> String {
    let s = String::from_utf8_lossy(&field[..field.len().min(40)]);
    s.chars().map(|c| if c.is_control() { '?' } else { c }).collect()
}

fn apply_overrides(mut l: Layout, options: &ReadOptions, n_fields: usize) -> Result<Layout, String> {
    if let Some(acc) = options.acc_cols {
        l.acc = acc;
    }
    if let Some(t) = options.time_col {
        l.time = Some((t, l.time.map(|x| x.1).unwrap_or(1.0)));
    }
    for c in l.acc.iter().chain(l.time.iter().map(|t| &t.0)) {
        if *c >= n_fields {
            return Err(format!("column {c} (0-based) does not exist: the first row has {n_fields} fields"));
        }
    }
    Ok(l)
}

fn finish_times(
    rec: &mut Recording,
    times: Vec<f64>,
    options: &ReadOptions,
    meta_rate: Option<f64>,
    name: &str,
) -> Result<(), ReadError> {
    let n = rec.acc.len();
    let uniform = |rate: f64| (0..n).map(|i| i as f64 / rate).collect::<Vec<f64>>();
    if let Some(r) = options.rate_hz
        && !(r.is_finite() && r > 0.0)
    {
        return Err(ReadError::File {
            path: name.into(),
            message: format!("--rate must be a positive number of Hz, got {r}"),
        });
    }
    if times.len() != n {
        let Some(rate) = options.rate_hz.or(meta_rate) else {
            return Err(ReadError::File {
                path: name.into(),
                message: "there is no time column: give the sample rate with --rate HZ (or the time column with --time-col N)".into(),
            });
        };
        if options.rate_hz.is_none() {
            rec.notices.push(format!("{name}: no time column; sample rate {rate} Hz from the file's metadata"));
        }
        rec.rate_hz = rate;
        rec.times = uniform(rate);
        return Ok(());
    }
    let backwards = times.windows(2).position(|w| w[1] < w[0]);
    if let Some(i) = backwards {
        let Some(rate) = options.rate_hz else {
            return Err(ReadError::File {
                path: name.into(),
                message: format!(
                    "timestamps go backwards after sample {} (t = {} then {}): give --rate HZ to use the sample count instead",
                    i + 1,
                    times[i],
                    times[i + 1]
                ),
            });
        };
        rec.notices.push(format!("{name}: timestamps go backwards; using --rate {rate} Hz"));
        rec.rate_hz = rate;
        rec.times = uniform(rate);
        return Ok(());
    }
    let span = times.last().copied().unwrap_or(0.0) - times.first().copied().unwrap_or(0.0);
    let rate = match options.rate_hz {
        Some(r) => r,
        None if n >= 2 && span > 0.0 => (n - 1) as f64 / span,
        None => {
            return Err(ReadError::File {
                path: name.into(),
                message: "all timestamps are equal: give the sample rate with --rate HZ".into(),
            });
        }
    };
    let repeats = times.windows(2).filter(|w| w[1] == w[0]).count();
    if repeats > 0 {
        rec.notices
            .push(format!("{name}: {repeats} repeated timestamps; the rate {rate:.3} Hz comes from the overall span"));
    }
    rec.rate_hz = rate;
    rec.times = times;
    Ok(())
}

fn finish_units(rec: &mut Recording, options: &ReadOptions, name: &str) -> Result<(), ReadError> {
    let units = match options.units {
        Some(u) => u,
        None => {
            let mut norms: Vec<f64> =
                rec.acc.iter().step_by((rec.acc.len() / 2000).max(1)).map(|v| norm3(*v)).collect();
            norms.sort_by(f64::total_cmp);
            let typical = norms.get(norms.len() / 2).copied().unwrap_or(0.0);
            let u = if options.counts_per_g.is_some() { Units::Raw } else { Units::guess(typical) };
            rec.notices.push(format!(
                "{name}: units taken as {} (typical magnitude {typical:.4}); set --units to override",
                u.label()
            ));
            u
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
    if let Some(f) = factor {
        rec.acc.iter_mut().for_each(|v| v.iter_mut().for_each(|x| *x *= f));
        rec.units = Some(Units::Mps2);
    } else {
        rec.units = Some(units);
    }
    Ok(())
}

/// Write a recording as `t,ax,ay,az` CSV (the form [`read_recording`] reads with no options),
/// after a comment line naming what wrote it and its units.
pub fn write_recording(path: &Path, rec: &Recording, by: &str, units: &str) -> std::io::Result<()> {
    use std::io::Write;
    let mut w = std::io::BufWriter::with_capacity(1 << 16, std::fs::File::create(path)?);
    writeln!(w, "# {by}; acceleration in {units}; time in s")?;
    writeln!(w, "t,ax,ay,az")?;
    for (t, a) in rec.times.iter().zip(&rec.acc) {
        writeln!(w, "{t:.5},{},{},{}", a[0], a[1], a[2])?;
    }
    w.flush()
}

/// Default output path beside an input, e.g. `rec.csv` → `rec.calibrated.csv`.
pub fn sibling(path: &Path, suffix: &str) -> PathBuf {
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
    path.with_file_name(format!("{stem}.{suffix}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read(text: &str, o: &ReadOptions) -> Result<Recording, ReadError> {
        read_recording_from(text.as_bytes(), "mem.csv", o)
    }

    #[test]
    fn header_names_are_recognised() {
        assert_eq!(role_of(b"Acc_X"), Role::Acc(0));
        assert_eq!(role_of(b"accel_y"), Role::Acc(1));
        assert_eq!(role_of(b"az"), Role::Acc(2));
        assert_eq!(role_of(b"timestamp"), Role::Time(1.0));
        assert_eq!(role_of(b"time_ms"), Role::Time(1e-3));
        assert_eq!(role_of(b"t"), Role::Time(1.0));
        assert_eq!(role_of(b"gyr_x"), Role::Other);
        assert_eq!(role_of(b"n_samples"), Role::Other);
    }

    #[test]
    fn csv_with_header_time_and_comments() {
        let r =
            read("# made by hand\ntime,acc_x,acc_y,acc_z\n0.0,1,2,3\n0.5,4,5,6\n1.0,7,8,9\n", &ReadOptions::default())
                .unwrap();
        assert_eq!(r.acc, vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [7.0, 8.0, 9.0]]);
        assert!((r.rate_hz - 2.0).abs() < 1e-12);
    }

    #[test]
    fn whitespace_without_header_is_t_x_y_z() {
        let r = read("  0.01   1.0e+01  2  3\n 0.02  4 5 6\n", &ReadOptions::default()).unwrap();
        assert_eq!(r.acc[0], [10.0, 2.0, 3.0]);
        assert!((r.rate_hz - 100.0).abs() < 1e-9);
    }

    #[test]
    fn metadata_lines_before_header_give_the_rate() {
        let r = read("Fs,100\nLogging Type,0\nax,ay,az,gx,gy,gz\n1,2,3,0,0,0\n4,5,6,0,0,0\n", &ReadOptions::default())
            .unwrap();
        assert_eq!(r.rate_hz, 100.0);
        assert_eq!(r.acc.len(), 2);
    }

    #[test]
    fn bad_number_names_line_and_column() {
        let e = read("t,ax,ay,az\n0,1,2,3\n1,1,x7,3\n", &ReadOptions::default()).unwrap_err().to_string();
        assert!(e.starts_with("mem.csv:3:5:"), "{e}");
        assert!(e.contains("'x7'"), "{e}");
    }

    #[test]
    fn skip_bad_lines_counts_them() {
        let o = ReadOptions { skip_bad_lines: true, ..Default::default() };
        let r = read("t,ax,ay,az\n0,1,2,3\n1,nan,2,3\n2,1,2\n3,1,2,3\n", &o).unwrap();
        assert_eq!(r.acc.len(), 2);
        assert!(r.notices.iter().any(|n| n.contains("skipped 2 bad line")), "{:?}", r.notices);
    }

    #[test]
    fn empty_fields_keep_their_columns() {
        let o = ReadOptions { acc_cols: Some([1, 2, 3]), rate_hz: Some(10.0), ..Default::default() };
        let r = read("7,1,2,3\n,4,5,6\n", &o).unwrap();
        assert_eq!(r.acc[1], [4.0, 5.0, 6.0]);
    }
}
