//! Reading recordings from delimited text: CSV, TSV, semicolon-separated or
//! whitespace-separated (the imu_tk `t x y z` format), into typed channels (time,
//! accelerometer, gyroscope, temperature).
//!
//! One tokenizer serves every variant (and the live line protocol): the delimiter
//! is taken from the first header or data line (`;` when a line has both `;` and `,`,
//! then `,`, then tab; otherwise runs of spaces). With a single-character delimiter
//! empty fields count, so column numbers stay true; surrounding spaces and quotes are
//! trimmed. With `;` as the delimiter a decimal comma (`9,81`) is read as a decimal point.
//!
//! Lines before the data may be `#` or `//` comments, metadata (`Fs,100`, `rate: 200`)
//! or a header. Header names are matched case-insensitively ignoring `_ - . [ ] ( )` and
//! spaces: time `t`, `time`, `timestamp`, `time_s`, `sec`…; acceleration `ax`, `acc_x`,
//! `accel_x`, `acceleration_x`, `accelerometer_x`, `x`…; gyroscope `gx`, `gyr_x`,
//! `gyro_x`, `Gyr_X`, `wx`, `omega_x`, `rot_x`, `angular_velocity_x`…; temperature
//! `temp`, `temperature`. A header-less file of 3 columns is read as `x y z`, of 4 to 6
//! as `t x y z …`, of 7 or more as `t ax ay az gx gy gz …` (with a notice). When a header
//! is there but its axis names are not recognised, the axes are taken by position from
//! the columns that are not time, temperature or a counter, and a notice names them.
//!
//! # How it reads fast
//! The file is read in blocks of [`Engine::block_bytes`] into one reused buffer (never
//! whole, so memory does not grow with the file; a pipe or a gzip stream reads the same
//! way); a big file's next block goes into a second buffer while the last one parses, and
//! its last four blocks are read a quarter the size (the columns are nearly full by then:
//! two full buffers beside them would be the read's peak).
//! Line boundaries come from `memchr`; the complete lines of a block are split at line
//! boundaries into one piece per core, each parsed on the rayon pool straight into its
//! own share of the columns (one row per line at most: lines that give no row leave a gap,
//! closed up afterwards), each field by Clinger's exact fast path or `fast-float2`. A row the fast path does not take as it stands (quotes, a decimal
//! comma, a missing field, anything not a plain finite number) is parsed again by the
//! plain tokenizer, which gives exactly the message and column it always gave, so the
//! two paths agree on every value and every error (tests compare them on every
//! recording and on mutated inputs). A long time line (a million rows or more) is then
//! stored block by block into the recording's [`Times`]: as whole ticks of its last
//! printed decimal while every time gives back its parsed value bit for bit (4 bytes a
//! time instead of 8), else as f64; a shorter one is parsed straight into an f64 column.
//! No memory map is used: a file that changes while it is read is read as the bytes
//! `read(2)` returned, which is never undefined behaviour.

use std::fs::File;
use std::io::Read;
use std::path::{Path, PathBuf};

use crate::calib::gravity::STANDARD_GRAVITY_MPS2;
use crate::calib::model::norm3;
use crate::calib::recording::{GyroUnits, Recording, Times, Units};
use crate::calib::times::{TickCode, zeroed_room};

/// Longest accepted line, bytes.
pub const MAX_LINE_BYTES: usize = 64 * 1024;

/// How to read a text recording.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ReadOptions {
    /// 0-based time column (overrides detection).
    pub time_col: Option<usize>,
    /// 0-based x, y, z acceleration columns (override detection).
    pub acc_cols: Option<[usize; 3]>,
    /// 0-based x, y, z gyroscope columns (override detection).
    pub gyro_cols: Option<[usize; 3]>,
    /// Do not read a gyroscope even when the file has one.
    pub no_gyro: bool,
    /// Units of the gyroscope values, when known.
    pub gyro_units: Option<GyroUnits>,
    /// Sample rate, Hz: used when there is no time column or the timestamps go backwards.
    pub rate_hz: Option<f64>,
    /// Units of the values; `None` guesses from the magnitude of the readings.
    pub units: Option<Units>,
    /// Converts raw counts to m/s² at read time.
    pub counts_per_g: Option<f64>,
    /// Skip and count bad data lines instead of stopping at the first.
    pub skip_bad_lines: bool,
    /// The IMU topic of a ROS bag (`None`: the only one there is).
    pub topic: Option<String>,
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
    /// The file is fine, but cannot be read block by block (the streamed path): read it whole.
    #[error("{path}: {message}")]
    NotStreamed { path: String, message: String },
}

/// Rows handed over block by block (the streamed path): times (s; empty without a time
/// column), accelerometer and gyroscope (empty without one) as read, before any conversion.
pub type RowSink<'a> = dyn FnMut(&[f64], &[[f64; 3]], &[[f64; 3]]) + 'a;

/// What a streamed read found: everything a read gives except the samples — the notices,
/// the units (and the factor to m/s² the samples still need), the rate and the row count.
#[derive(Debug, Clone)]
pub struct Streamed {
    /// The recording without its samples (its `acc` is a strided sample of the readings, converted).
    pub meta: Recording,
    pub rows: usize,
    /// Multiply the rows' accelerometer values by this for the units `meta.units()` says.
    pub acc_factor: f64,
    /// Whether the rows have a gyroscope.
    pub gyro: bool,
}

/// Read a plain text recording block by block, handing its rows to `sink` and keeping none:
/// the same header, metadata, error and units handling as [`read_recording`], for files too
/// long to hold. MT Manager exports timed by SampleTimeFine (their clock must be unwrapped
/// whole), gzip files and bags give [`ReadError::NotStreamed`]: read those whole.
pub fn stream_recording(path: &Path, options: &ReadOptions, sink: &mut RowSink) -> Result<Streamed, ReadError> {
    let (name, file, magic) = open_sniffed(path)?;
    let magic = &magic[..];
    if magic.starts_with(b"\x89MCAP") || magic.starts_with(b"#ROSBAG") || magic.starts_with(&[0x1f, 0x8b]) {
        return Err(ReadError::NotStreamed { path: name, message: "a bag or a gzip file is read whole".into() });
    }
    if let Some(what) = binary_kind(magic) {
        return Err(ReadError::File { path: name, message: what });
    }
    let size = file.metadata().ok().map(|m| m.len());
    let head = std::io::Cursor::new(magic.to_vec());
    let mut state = StreamState { sink, sample: Vec::new(), stride: 0, rows: 0, acc_factor: 1.0 };
    let meta = read_with_sink(head.chain(file), &name, options, &Engine::default(), size, Some(&mut state))?;
    Ok(Streamed { gyro: meta.gyro.is_some(), meta, rows: state.rows, acc_factor: state.acc_factor })
}

/// The streamed path's running state.
struct StreamState<'s, 'a> {
    sink: &'s mut RowSink<'a>,
    /// Every `stride`-th reading, for the units guess.
    sample: Vec<[f64; 3]>,
    stride: usize,
    rows: usize,
    /// The factor the units decided on (to m/s²; 1 when none).
    acc_factor: f64,
}

/// What the time checks need of a time column, gathered in one pass.
#[derive(Debug, Clone, Copy, Default)]
struct TimeStats {
    n: usize,
    first: f64,
    last: f64,
    /// The first step back: (index of the sample before it, its time, the next time).
    backwards: Option<(usize, f64, f64)>,
    repeats: usize,
}

impl TimeStats {
    fn add(&mut self, times: impl IntoIterator<Item = f64>) {
        for t in times {
            self.add_one(t);
        }
    }

    #[inline(always)]
    fn add_one(&mut self, t: f64) {
        if self.n == 0 {
            self.first = t;
        } else {
            if t < self.last && self.backwards.is_none() {
                self.backwards = Some((self.n - 1, self.last, t));
            }
            if t == self.last {
                self.repeats += 1;
            }
        }
        self.last = t;
        self.n += 1;
    }

    /// These figures followed by those of the times after them: what [`TimeStats::add`]
    /// gives for both runs of times one after the other.
    fn then(self, next: TimeStats) -> TimeStats {
        if self.n == 0 {
            return next;
        }
        if next.n == 0 {
            return self;
        }
        let backwards = self.backwards.or(if next.first < self.last {
            Some((self.n - 1, self.last, next.first))
        } else {
            next.backwards.map(|(i, a, b)| (self.n + i, a, b))
        });
        TimeStats {
            n: self.n + next.n,
            first: self.first,
            last: next.last,
            backwards,
            repeats: self.repeats + next.repeats + usize::from(next.first == self.last),
        }
    }
}

/// How the time line comes out of the time checks.
enum TimeLine {
    /// Evenly spaced at this rate (no time column, or one that goes backwards with --rate).
    Uniform(f64),
    /// The time column, at this overall rate.
    Column(f64),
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
        // `9,81;0,12;…` is semicolon-separated with decimal commas.
        if line.contains(&b';') {
            return Delimiter::Char(b';');
        }
        for d in [b',', b'\t'] {
            if line.contains(&d) {
                return Delimiter::Char(d);
            }
        }
        Delimiter::Whitespace
    }

    /// Whether a comma inside a field is a decimal comma.
    fn decimal_comma(self) -> bool {
        self == Delimiter::Char(b';')
    }
}

fn is_space(b: u8) -> bool {
    b == b' ' || b == b'\t' || b == b'\r'
}

/// Split a line into fields; calls `f(start, end)` with the byte range of each trimmed
/// field (the 1-based column of a field is `start + 1`).
pub fn split_fields(line: &[u8], delim: Delimiter, mut f: impl FnMut(usize, usize)) {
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

/// [`parse_number`], reading one decimal comma as a decimal point when `decimal_comma`.
fn parse_field(field: &[u8], decimal_comma: bool) -> Result<f64, &'static str> {
    if decimal_comma && field.contains(&b',') {
        let swapped: Vec<u8> = field.iter().map(|&b| if b == b',' { b'.' } else { b }).collect();
        return parse_number(&swapped);
    }
    parse_number(field)
}

/// What a header name means.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Role {
    Time(f64),
    Acc(usize),
    Gyro(usize),
    Axis(usize),
    Temp,
    Counter,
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
    if matches!(n.as_str(), "sec" | "secs" | "seconds" | "sampletimecoarse") {
        return Role::Time(1.0);
    }
    if n == "sampletimefine" {
        // Xsens: 10 kHz ticks, wrapping at 2³².
        return Role::Time(1e-4);
    }
    if matches!(n.as_str(), "temp" | "temperature" | "tempc" | "temperaturec" | "degc" | "imutemp" | "tc") {
        return Role::Temp;
    }
    if matches!(
        n.as_str(),
        "n" | "i" | "idx" | "index" | "nsamples" | "sample" | "samples" | "count" | "counter" | "packetcounter" | "seq"
    ) {
        return Role::Counter;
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
    const ACC: [&str; 8] =
        ["a", "acc", "accl", "accel", "acceleration", "accelerometer", "linearacceleration", "imuacc"];
    const GYRO: [&str; 12] = [
        "g",
        "gyr",
        "gyro",
        "gyroscope",
        "w",
        "omega",
        "rot",
        "rate",
        "angularvelocity",
        "angvel",
        "rateofturn",
        "imugyro",
    ];
    if let Some(last) = n.chars().last()
        && let Some(axis) = axis_of(last)
    {
        let stem = &n[..n.len() - 1];
        if ACC.contains(&stem) {
            return Role::Acc(axis);
        }
        if GYRO.contains(&stem) {
            return Role::Gyro(axis);
        }
    }
    if let Some(first) = n.chars().next()
        && let Some(axis) = axis_of(first)
    {
        if ["acc", "accel", "a"].contains(&&n[1..]) {
            return Role::Acc(axis);
        }
        if ["gyro", "gyr", "g"].contains(&&n[1..]) {
            return Role::Gyro(axis);
        }
    }
    Role::Other
}

/// Column layout of the data rows (0-based columns).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Layout {
    /// Time column and the factor to seconds.
    pub time: Option<(usize, f64)>,
    pub acc: [usize; 3],
    pub gyro: Option<[usize; 3]>,
    pub temp: Option<usize>,
}

impl Layout {
    /// Acceleration columns only, with an optional time column.
    pub fn acc_only(time: Option<(usize, f64)>, acc: [usize; 3]) -> Self {
        Self { time, acc, gyro: None, temp: None }
    }

    /// (column, slot) of every channel, sorted by column; slots are
    /// 0 time, 1–3 acc, 4–6 gyro, 7 temperature.
    fn wanted(&self) -> Vec<(usize, usize)> {
        let mut w: Vec<(usize, usize)> = Vec::with_capacity(N_SLOTS);
        if let Some((t, _)) = self.time {
            w.push((t, 0));
        }
        w.extend(self.acc.iter().enumerate().map(|(i, &c)| (c, 1 + i)));
        if let Some(g) = self.gyro {
            w.extend(g.iter().enumerate().map(|(i, &c)| (c, 4 + i)));
        }
        if let Some(t) = self.temp {
            w.push((t, 7));
        }
        w.sort_unstable();
        w
    }
}

/// A header's roles, as far as they go.
struct HeaderRoles {
    roles: Vec<Role>,
    /// The time column is Xsens' SampleTimeFine (it wraps at 2³² ticks).
    stf: bool,
    /// Names that only an Xsens MT Manager export has.
    xsens: bool,
    time: Option<(usize, f64)>,
    acc: Option<[usize; 3]>,
    gyro: Option<[usize; 3]>,
    temp: Option<usize>,
}

fn header_roles(fields: &[&[u8]]) -> HeaderRoles {
    let roles: Vec<Role> = fields.iter().map(|f| role_of(f)).collect();
    let mut acc = [None; 3];
    let mut gyro = [None; 3];
    let mut axis = [None; 3];
    let mut time = None;
    let mut temp = None;
    for (i, r) in roles.iter().enumerate() {
        match *r {
            Role::Time(s) if time.is_none() => time = Some((i, s)),
            Role::Acc(a) if acc[a].is_none() => acc[a] = Some(i),
            Role::Gyro(a) if gyro[a].is_none() => gyro[a] = Some(i),
            Role::Axis(a) if axis[a].is_none() => axis[a] = Some(i),
            Role::Temp if temp.is_none() => temp = Some(i),
            _ => {}
        }
    }
    let pick = |v: [Option<usize>; 3]| -> Option<[usize; 3]> { Some([v[0]?, v[1]?, v[2]?]) };
    let stf = time.is_some_and(|(i, _)| normalise(fields[i]) == "sampletimefine");
    let xsens = fields.iter().any(|f| matches!(normalise(f).as_str(), "sampletimefine" | "packetcounter"));
    HeaderRoles { acc: pick(acc).or_else(|| pick(axis)), gyro: pick(gyro), time, temp, roles, stf, xsens }
}

/// The layout a header names, when it names the three acceleration columns.
pub fn layout_from_header(fields: &[&[u8]]) -> Option<Layout> {
    let h = header_roles(fields);
    Some(Layout { time: h.time, acc: h.acc?, gyro: h.gyro, temp: h.temp })
}

fn metadata_rate(fields: &[&[u8]]) -> Option<f64> {
    let [key, value] = fields else { return None };
    let k = normalise(key);
    let is_rate = ["fs", "rate", "samplerate", "samplingrate", "samplingfrequency", "frequency", "hz", "odr", "ratehz"]
        .contains(&k.as_str());
    let v = parse_number(value).ok()?;
    (is_rate && v > 0.0).then_some(v)
}

/// How the reader runs: the defaults are the fast path; [`Engine::reference`] is the
/// plain one-line-at-a-time tokenizer on one thread, kept to check the fast path against.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Engine {
    /// Parse fields with `fast-float2` first (the plain tokenizer still decides every row it does not take).
    pub fast_fields: bool,
    /// Threads that parse the chunks of a block.
    pub threads: usize,
    /// Bytes read per block (at least twice [`MAX_LINE_BYTES`]).
    pub block_bytes: usize,
    /// A block at least this long is split over the threads.
    pub parallel_min_bytes: usize,
    /// With blocks at least this long (big files) the next block is read into a second
    /// buffer while the last one parses.
    pub read_ahead_min_block: usize,
    /// A time column of at least this many rows is kept as ticks ([`Times`]), stored block
    /// by block; a shorter one as f64 seconds, parsed straight into its column (there is
    /// little memory to save, and ticks cost a check of every time).
    pub ticks_from_rows: usize,
}

impl Default for Engine {
    fn default() -> Self {
        let threads = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1).min(8);
        Self {
            fast_fields: true,
            threads,
            block_bytes: 8 << 20,
            parallel_min_bytes: 256 << 10,
            read_ahead_min_block: 4 << 20,
            ticks_from_rows: 1 << 20,
        }
    }
}

impl Engine {
    /// The plain path: every field through [`parse_number`], one thread, small blocks.
    pub fn reference() -> Self {
        Self {
            fast_fields: false,
            threads: 1,
            block_bytes: 4 * MAX_LINE_BYTES,
            parallel_min_bytes: usize::MAX,
            read_ahead_min_block: usize::MAX,
            ticks_from_rows: 1 << 20,
        }
    }
}

/// Read a recording from a file (gzip-compressed files are read through).
pub fn read_recording(path: &Path, options: &ReadOptions) -> Result<Recording, ReadError> {
    read_recording_engine(path, options, &Engine::default())
}

/// [`read_recording`] with a chosen [`Engine`].
pub fn read_recording_engine(path: &Path, options: &ReadOptions, engine: &Engine) -> Result<Recording, ReadError> {
    let (name, file, magic) = open_sniffed(path)?;
    let magic = &magic[..];
    if magic.starts_with(b"\x89MCAP") {
        return super::bag::read_mcap(path, options.topic.as_deref());
    }
    if magic.starts_with(b"#ROSBAG") {
        return super::bag::read_ros1(path, options.topic.as_deref());
    }
    if let Some(what) = binary_kind(magic) {
        return Err(ReadError::File { path: name, message: what });
    }
    let size = file.metadata().ok().map(|m| m.len());
    let head = std::io::Cursor::new(magic.to_vec());
    if magic.starts_with(&[0x1f, 0x8b]) {
        let plain = flate2::read::MultiGzDecoder::new(head.chain(file));
        let mut rec = read_with(plain, &name, options, engine, None)?;
        rec.notices.insert(0, format!("{name}: gzip-compressed; read through"));
        return Ok(rec);
    }
    read_with(head.chain(file), &name, options, engine, size)
}

/// Open a file and read its first 16 bytes (what kind of file it is): its name for
/// messages, the file after them, and the bytes.
fn open_sniffed(path: &Path) -> Result<(String, File, Vec<u8>), ReadError> {
    let name = path.display().to_string();
    let io = |cause| ReadError::Io { path: name.clone(), cause };
    let mut file = File::open(path).map_err(io)?;
    let mut magic = [0u8; 16];
    let n = read_full(&mut file, &mut magic).map_err(io)?;
    Ok((name, file, magic[..n].to_vec()))
}

/// What a binary file is, from its first bytes, when it is one we can name.
fn binary_kind(magic: &[u8]) -> Option<String> {
    let known: [(&[u8], &str); 3] = [
        (b"PK\x03\x04", "this is a zip archive: unpack it and give the recording inside"),
        (b"\x89HDF", "this is an HDF5 file (MATLAB v7.3?): export it as text"),
        (b"MATLAB 5.0", "this is a binary MATLAB file: save it with -ascii or export CSV"),
    ];
    known.iter().find(|(m, _)| magic.starts_with(m)).map(|(_, what)| what.to_string())
}

fn read_full(r: &mut impl Read, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match r.read(&mut buf[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(n)
}

/// Read a recording from any reader; `name` is used in messages.
pub fn read_recording_from<R: Read + Send>(
    reader: R,
    name: &str,
    options: &ReadOptions,
) -> Result<Recording, ReadError> {
    read_with(reader, name, options, &Engine::default(), None)
}

/// [`read_recording_from`] with a chosen [`Engine`].
pub fn read_recording_from_engine<R: Read + Send>(
    reader: R,
    name: &str,
    options: &ReadOptions,
    engine: &Engine,
) -> Result<Recording, ReadError> {
    read_with(reader, name, options, engine, None)
}

/// Number of channel slots in a row: time, acc x y z, gyro x y z, temperature.
const N_SLOTS: usize = 8;

/// The channels being filled: each present column as long as the rows it has room for,
/// the first `rows` of them filled. The room is zeroed memory that the system hands out
/// lazily, so a page costs its fault only when a row is written to it, on whichever
/// thread parses that row. A long time line (`ticking`) is parsed into room for one block
/// (the rows from `time_from` on) and stored block by block into `kept` ([`Times`]: ticks
/// where exact), so that it is never held whole as `f64` beside its ticks; a short one is
/// parsed straight into `times`, a column like the others (`time_from` 0). Once the tick
/// is known, each piece also writes its rows' ticks into `kept`'s room as it parses them,
/// and gathers its rows' time figures, so that no pass over the times is left between
/// blocks.
#[derive(Default)]
struct Columns {
    /// Times of rows `time_from..`, s, as parsed.
    times: Vec<f64>,
    time_from: usize,
    /// Times of rows `..time_from` (when `ticking`).
    kept: Times,
    /// Whether the times are stored block by block into `kept`.
    ticking: bool,
    /// From this many rows on the times are `ticking`.
    ticks_from: usize,
    /// The time checks' figures of every row's time, gathered by the pieces that parse them.
    stats: TimeStats,
    /// Whether this block's pieces store their times straight into `kept`'s room as ticks.
    ticked: bool,
    /// Rows the whole input is expected to have (0: not known).
    whole_rows: usize,
    acc: Vec<[f64; 3]>,
    gyro: Vec<[f64; 3]>,
    temp: Vec<f64>,
    rows: usize,
}

/// One piece's share of the room after the filled rows (an absent column: empty).
struct ColumnsMut<'a> {
    times: &'a mut [f64],
    /// With `code`: the same rows' times as ticks, in the time line's room.
    ticks: &'a mut [u32],
    code: Option<TickCode>,
    /// Whether every tick written is exact.
    exact: bool,
    /// The time checks' figures of the rows written.
    stats: TimeStats,
    acc: &'a mut [[f64; 3]],
    gyro: &'a mut [[f64; 3]],
    temp: &'a mut [f64],
    /// Rows written.
    n: usize,
}

impl ColumnsMut<'_> {
    #[inline]
    fn put(&mut self, layout: &Layout, row: &[f64; N_SLOTS]) {
        let n = self.n;
        if layout.time.is_some() {
            let t = row[0];
            self.times[n] = t;
            self.stats.add_one(t);
            if let Some(code) = self.code {
                let (d, ok) = code.offset(t);
                self.ticks[n] = d;
                self.exact &= ok;
            }
        }
        self.acc[n] = [row[1], row[2], row[3]];
        if layout.gyro.is_some() {
            self.gyro[n] = [row[4], row[5], row[6]];
        }
        if layout.temp.is_some() {
            self.temp[n] = row[7];
        }
        self.n += 1;
    }
}

/// `v` as `len` values, its first `rows` kept and the rest zeroed room
/// ([`zeroed_room`]: no page of it touched), when the column is `present`.
fn grow<T: Copy>(v: &mut Vec<T>, present: bool, len: usize, rows: usize, zero: T) {
    if present {
        *v = zeroed_room(&v[..rows], len, zero);
    }
}

impl Columns {
    /// Room for at least `more` rows after the filled ones (growing at least twofold).
    fn room(&mut self, layout: &Layout, more: usize) {
        let parsed = self.rows - self.time_from;
        if layout.time.is_some() && self.times.len() < parsed + more {
            let len = (parsed + more).max(2 * self.times.len());
            grow(&mut self.times, true, len, parsed, 0.0);
        }
        self.room_for_samples(layout, more);
    }

    /// Room for the `rows` the whole input is expected to have: the samples' columns, and
    /// the times' when they are not to be ticks (ticks get theirs once the first block
    /// says whether they can be).
    fn expect(&mut self, layout: &Layout, rows: usize) {
        self.whole_rows = rows;
        self.ticking = rows >= self.ticks_from;
        if self.ticking {
            self.room_for_samples(layout, rows.saturating_sub(self.rows));
        } else {
            self.room(layout, rows.saturating_sub(self.rows));
        }
    }

    fn room_for_samples(&mut self, layout: &Layout, more: usize) {
        let want = self.rows + more;
        if self.acc.len() >= want {
            return;
        }
        let len = if self.acc.is_empty() { want } else { want.max(2 * self.acc.len()) };
        let rows = self.rows;
        grow(&mut self.acc, true, len, rows, [0.0; 3]);
        grow(&mut self.gyro, layout.gyro.is_some(), len, rows, [0.0; 3]);
        grow(&mut self.temp, layout.temp.is_some(), len, rows, 0.0);
    }

    /// The room after the filled rows, cut into consecutive shares of `lens` rows.
    fn shares(&mut self, lens: &[usize]) -> Vec<ColumnsMut<'_>> {
        fn cut<'a, T>(v: &'a mut [T], from: usize, lens: &[usize]) -> Vec<&'a mut [T]> {
            let mut rest = v.get_mut(from..).unwrap_or_default();
            lens.iter()
                .map(|&l| {
                    let at = l.min(rest.len());
                    let (head, tail) = std::mem::take(&mut rest).split_at_mut(at);
                    rest = tail;
                    head
                })
                .collect()
        }
        let from = self.rows;
        let times = cut(&mut self.times, from - self.time_from, lens);
        // A tick line already under way takes the times as ticks where they are parsed.
        let total = lens.iter().sum();
        let room = if self.ticking && !self.kept.is_empty() { self.kept.tick_room(total) } else { None };
        self.ticked = room.is_some();
        let (code, ticks) = match room {
            Some((code, room)) => (Some(code), cut(room, 0, lens)),
            None => (None, lens.iter().map(|_| Default::default()).collect()),
        };
        let acc = cut(&mut self.acc, from, lens);
        let gyro = cut(&mut self.gyro, from, lens);
        let temp = cut(&mut self.temp, from, lens);
        times
            .into_iter()
            .zip(ticks)
            .zip(acc.into_iter().zip(gyro.into_iter().zip(temp)))
            .map(|((times, ticks), (acc, (gyro, temp)))| ColumnsMut {
                times,
                ticks,
                code,
                exact: true,
                stats: TimeStats::default(),
                acc,
                gyro,
                temp,
                n: 0,
            })
            .collect()
    }

    /// Move `count` rows from `from` to the filled end (a piece whose share the lines it
    /// left out did not fill) and count them as filled.
    fn settle(&mut self, from: usize, count: usize) {
        let to = self.rows;
        if from != to {
            fn shift<T: Copy>(v: &mut [T], from: usize, count: usize, to: usize) {
                if !v.is_empty() {
                    v.copy_within(from..from + count, to);
                }
            }
            shift(&mut self.times, from - self.time_from, count, to - self.time_from);
            if self.ticked
                && let Some((_, room)) = self.kept.tick_room(from + count - self.time_from)
            {
                shift(room, from - self.time_from, count, to - self.time_from);
            }
            shift(&mut self.acc, from, count, to);
            shift(&mut self.gyro, from, count, to);
            shift(&mut self.temp, from, count, to);
        }
        self.rows += count;
    }

    /// The filled rows of a column (none when it is absent).
    fn filled<T>(v: &[T], rows: usize) -> &[T] {
        v.get(..rows).unwrap_or(&[])
    }

    /// The times parsed so far, s (the streamed path, which stores none).
    fn parsed_times(&self) -> &[f64] {
        Self::filled(&self.times, self.rows - self.time_from)
    }

    /// A block's rows are in: when `ticking` (or the line has just grown long enough to),
    /// their times are stored into `kept` (its room for the whole input taken with the
    /// first store, once it is known whether they are ticks); a short line stays one
    /// column. When the pieces wrote the block's ticks already (`ticked`) and every one is
    /// `exact`, they are only taken; else the block's times are stored from their `f64`s,
    /// which refines the tick or turns the line into seconds.
    fn keep_times(&mut self, exact: bool) {
        let parsed = self.rows - self.time_from;
        // (No time column: nothing parsed into `times`.)
        if parsed == 0 || self.times.is_empty() || (!self.ticking && self.rows < self.ticks_from) {
            return;
        }
        let switching = !self.ticking;
        self.ticking = true;
        let first = self.kept.is_empty();
        if self.ticked && exact {
            self.kept.commit(parsed);
        } else {
            self.kept.extend_from_slice(&self.times[..parsed]);
        }
        if first {
            self.kept.reserve(self.whole_rows.saturating_sub(self.rows));
        }
        self.time_from = self.rows;
        if switching {
            // The column so far is stored: room for a block from now on.
            self.times = Vec::new();
        }
    }

    /// The filled columns alone, the room after them given back, and the times with
    /// their figures (every block already through [`Columns::keep_times`]).
    fn into_filled(mut self) -> (Self, Times, TimeStats) {
        let mut times = if self.ticking {
            std::mem::take(&mut self.kept)
        } else {
            let mut column = std::mem::take(&mut self.times);
            column.truncate(self.rows);
            Times::from_seconds(column)
        };
        let stats = self.stats;
        times.shrink_to_fit();
        self.times = Vec::new();
        let rows = self.rows;
        self.temp.truncate(rows);
        self.temp.shrink_to_fit();
        for v in [&mut self.acc, &mut self.gyro] {
            v.truncate(rows);
            v.shrink_to_fit();
        }
        (self, times, stats)
    }
}

/// Lines in `bytes` (a last line without its newline counts).
fn count_lines(bytes: &[u8]) -> usize {
    memchr::memchr_iter(b'\n', bytes).count() + usize::from(bytes.last().is_some_and(|&b| b != b'\n'))
}

/// A bad data line: its 1-based number, 1-based column and message.
struct Bad {
    line: usize,
    column: usize,
    message: String,
}

/// The data rows' plan: layout, delimiter and the (column, slot) pairs.
struct Plan {
    layout: Layout,
    delim: Delimiter,
    wanted: Vec<(usize, usize)>,
    fast: bool,
    time_scale: f64,
    /// An empty or NaN field is a missing value (MT Manager exports), not a bad line.
    missing_ok: bool,
    /// The wanted fields are the row's first ones (and `fast`): a row can find its own
    /// end ([`fast_line`]).
    dense: bool,
}

/// Powers of ten exactly representable as f64.
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20,
    1e21, 1e22,
];

/// Powers of ten up to 10⁷, for [`hinted_digits`].
const TENS: [u64; 8] = [1, 10, 100, 1_000, 10_000, 100_000, 1_000_000, 10_000_000];

/// The value of the `k` (1 to 7) decimal digits at `i` when exactly `k` digits stand there
/// (the next byte is not one), read as one 8-byte word: what the digit loop would give.
/// `k` is the count the same field had on the last row, so where the rows keep it (most
/// sensors print a fixed number of decimals) the word is checked, not the digits counted.
#[inline(always)]
fn hinted_digits(b: &[u8], i: usize, k: u8) -> Option<u64> {
    if !(1..=7).contains(&k) {
        return None;
    }
    let word: [u8; 8] = b.get(i..i + 8)?.try_into().ok()?;
    let w = u64::from_le_bytes(word);
    let d = w.wrapping_sub(0x3030_3030_3030_3030);
    // A byte's top bit is set when it is not a digit; a borrow or carry reaches only the
    // bytes after the first that is not, so bytes 0..=k are exact.
    let not_digit = (d | w.wrapping_add(0x4646_4646_4646_4646)) & 0x8080_8080_8080_8080;
    let k = k as u32;
    if not_digit & (u64::MAX >> (56 - 8 * k)) != 0x80 << (8 * k) {
        return None;
    }
    // The k digits to the top bytes, zeros (leading zeros) below them, combined pairwise.
    let mut v = d << (8 * (8 - k));
    v = (v.wrapping_mul(10) + (v >> 8)) & 0x00FF_00FF_00FF_00FF;
    v = (v.wrapping_mul(100) + (v >> 16)) & 0x0000_FFFF_0000_FFFF;
    Some((v.wrapping_mul(10_000) + (v >> 32)) & 0xFFFF_FFFF)
}

/// A number at the start of `b`, and the bytes it took. Plain decimals of at most 15
/// digits with a small exponent (what sensors print) take Clinger's exact path: the
/// digits as an integer below 2⁵³ and one multiplication or division by an exact power
/// of ten, which IEEE rounds correctly, so the value is the one `str::parse` gives.
/// Anything else goes to `fast-float2`.
#[inline(always)]
fn parse_prefix(b: &[u8], hint: &mut u8) -> Option<(f64, usize)> {
    let n = b.len();
    let mut i = 0;
    let neg = match b.first() {
        Some(b'-') => {
            i = 1;
            true
        }
        Some(b'+') => {
            i = 1;
            false
        }
        _ => false,
    };
    let mut mantissa: u64 = 0;
    let mut exp: i32 = 0;
    let start_digits = i;
    while i < n && b[i].is_ascii_digit() {
        mantissa = mantissa.wrapping_mul(10).wrapping_add((b[i] - b'0') as u64);
        i += 1;
    }
    let int_digits = i - start_digits;
    let mut frac_digits = 0;
    if i < n && b[i] == b'.' {
        i += 1;
        let start_frac = i;
        if let Some(v) = hinted_digits(b, i, *hint) {
            mantissa = mantissa.wrapping_mul(TENS[*hint as usize]).wrapping_add(v);
            i += *hint as usize;
        } else {
            while i < n && b[i].is_ascii_digit() {
                mantissa = mantissa.wrapping_mul(10).wrapping_add((b[i] - b'0') as u64);
                i += 1;
            }
            *hint = u8::try_from(i - start_frac).ok().filter(|k| (1..=7).contains(k)).unwrap_or(0);
        }
        // Counted once the loop is done: the loop itself keeps only `i`.
        frac_digits = i - start_frac;
        exp -= frac_digits as i32;
    }
    let digits = int_digits + frac_digits;
    if digits == 0 {
        return parse_other(b);
    }
    if i < n && (b[i] == b'e' || b[i] == b'E') {
        let mut j = i + 1;
        let eneg = match b.get(j) {
            Some(b'-') => {
                j += 1;
                true
            }
            Some(b'+') => {
                j += 1;
                false
            }
            _ => false,
        };
        let e_start = j;
        let mut e: i32 = 0;
        while j < n && b[j].is_ascii_digit() && j - e_start < 4 {
            e = e * 10 + (b[j] - b'0') as i32;
            j += 1;
        }
        if j == e_start || (j < n && b[j].is_ascii_digit()) {
            return parse_other(b);
        }
        exp += if eneg { -e } else { e };
        i = j;
    }
    // Leading zeros count as digits above, which only makes this test stricter.
    if digits > 15 || mantissa >= (1u64 << 53) || !(-22..=22).contains(&exp) {
        return parse_other(b);
    }
    let m = mantissa as f64;
    let v = if exp >= 0 { m * POW10[exp as usize] } else { m / POW10[(-exp) as usize] };
    Some((if neg { -v } else { v }, i))
}

/// [`parse_prefix`] as a call, for the long-field rows: inlined there, it made their loop
/// 5 % more instructions (callgrind, 17-digit fields).
#[inline(never)]
fn parse_prefix_out_of_line(b: &[u8], hint: &mut u8) -> Option<(f64, usize)> {
    parse_prefix(b, hint)
}

/// What [`parse_prefix`] leaves to `fast-float2` (kept out of line, so that the exact
/// path stays small enough to inline into the row loops).
#[cold]
#[inline(never)]
fn parse_other(b: &[u8]) -> Option<(f64, usize)> {
    parse_finite(b)
}

/// A finite number at the start of `b` by `fast-float2` (an infinite or NaN one is left
/// to the plain tokenizer, which names it).
fn parse_finite(b: &[u8]) -> Option<(f64, usize)> {
    fast_float2::parse_partial::<f64, _>(b).ok().filter(|(v, _)| v.is_finite())
}

/// The fast path of one data row: every wanted field a plain finite number where it
/// stands; `false` sends the row to [`slow_row`].
#[inline]
fn fast_row(line: &[u8], plan: &Plan, row: &mut [f64; N_SLOTS], hints: &mut [u8; N_SLOTS]) -> bool {
    // One loop per kind of delimiter, so that no byte asks which kind it is.
    match plan.delim {
        Delimiter::Whitespace => {
            fast_row_in::<true, false>(line, plan, b' ', row, |w, f| parse_prefix(f, &mut hints[w % N_SLOTS])).is_some()
        }
        Delimiter::Char(d) => {
            fast_row_in::<false, false>(line, plan, d, row, |w, f| parse_prefix(f, &mut hints[w % N_SLOTS])).is_some()
        }
    }
}

/// [`fast_row`] on the bytes from a line's start to the chunk's end, before the line's
/// end is looked for: where the row's wanted fields are its first ones (`plan.dense`) and
/// the last of them is followed by the newline, the row finds its own end, and the line
/// is never scanned a second time. Gives the end (the newline's index, or the bytes'
/// length), or `None`: then the line goes the general way, which decides it as before.
#[inline]
fn fast_line(rest: &[u8], plan: &Plan, row: &mut [f64; N_SLOTS], hints: &mut [u8; N_SLOTS]) -> Option<usize> {
    match plan.delim {
        Delimiter::Whitespace => {
            fast_row_in::<true, true>(rest, plan, b' ', row, |w, f| parse_prefix(f, &mut hints[w % N_SLOTS]))
        }
        Delimiter::Char(d) => {
            fast_row_in::<false, true>(rest, plan, d, row, |w, f| parse_prefix(f, &mut hints[w % N_SLOTS]))
        }
    }
}

/// A number field this long (17 significant digits and a point: what a full-precision
/// f64 prints) is past the exact path's 15 digits.
const LONG_FIELD: usize = 17;

/// [`fast_row`] for rows with long fields: `long` has a bit per wanted field, set when
/// that field of the last row was long (at least [`LONG_FIELD`] bytes), and such a field
/// goes to `fast-float2` at once instead of being scanned for the exact path first. Both
/// give the correctly rounded value and take the same bytes, so the bits only save time.
/// With `LINE`, the row finds its own end, as [`fast_line`] does.
#[inline(never)]
fn fast_row_long<const LINE: bool>(
    line: &[u8],
    plan: &Plan,
    row: &mut [f64; N_SLOTS],
    long: &mut u32,
) -> Option<usize> {
    let mut field = |w: usize, f: &[u8]| {
        let bit = 1u32 << (w % 32);
        let parsed = if *long & bit == 0 { parse_prefix_out_of_line(f, &mut 0) } else { parse_finite(f) };
        if parsed.is_some_and(|(_, used)| used >= LONG_FIELD) {
            *long |= bit;
        } else {
            *long &= !bit;
        }
        parsed
    };
    match plan.delim {
        Delimiter::Whitespace => fast_row_in::<true, LINE>(line, plan, b' ', row, &mut field),
        Delimiter::Char(d) => fast_row_in::<false, LINE>(line, plan, d, row, &mut field),
    }
}

/// [`fast_row`] for runs of spaces (`WS`) or the single-character delimiter `d`, each
/// number read by `number(index among the wanted fields, the bytes from the field on)`.
/// `line` is the line (`LINE` false; gives its length), or with `LINE` the bytes from the
/// line's start on, where a newline ends the line ([`fast_line`]; gives its index).
fn fast_row_in<const WS: bool, const LINE: bool>(
    line: &[u8],
    plan: &Plan,
    d: u8,
    row: &mut [f64; N_SLOTS],
    mut number: impl FnMut(usize, &[u8]) -> Option<(f64, usize)>,
) -> Option<usize> {
    let n = line.len();
    let mut pos = 0;
    let mut field = 0;
    let last = plan.wanted.len().wrapping_sub(1);
    for (w, &(col, slot)) in plan.wanted.iter().enumerate() {
        // Move to the start of field `col` (one past the end: no such field).
        while field < col {
            if LINE {
                // (Only rows whose wanted fields come first find their own end.)
                return None;
            }
            if WS {
                while pos < n && is_space(line[pos]) {
                    pos += 1;
                }
                if pos >= n {
                    return None;
                }
                while pos < n && !is_space(line[pos]) {
                    pos += 1;
                }
            } else {
                pos += line.get(pos..).and_then(|rest| memchr::memchr(d, rest))? + 1;
            }
            field += 1;
        }
        // The field itself: a plain finite number, then only spaces up to its end. A tab
        // that delimits is never padding: skipping it would read the next field's number
        // for an empty one.
        let lead = |b: u8| if WS { is_space(b) } else { b == b' ' || (b == b'\t' && d != b'\t') };
        while pos < n && lead(line[pos]) {
            pos += 1;
        }
        if LINE && line.get(pos) == Some(&b'\n') {
            return None;
        }
        let (v, used) = line.get(pos..).filter(|r| !r.is_empty()).and_then(|r| number(w, r))?;
        pos += used;
        if WS {
            // (A newline ends the field: the row then has no more.)
            if !(pos >= n || is_space(line[pos]) || (LINE && line[pos] == b'\n')) {
                return None;
            }
        } else {
            while pos < n && is_space(line[pos]) && line[pos] != d {
                pos += 1;
            }
            if LINE && pos < n && line[pos] == b'\n' {
                // The line ends here: a row only when this was its last wanted field.
                if w != last {
                    return None;
                }
                row[slot % N_SLOTS] = v;
                return Some(pos);
            }
            if !(pos >= n || line[pos] == d) {
                return None;
            }
            pos += 1; // past the delimiter (or past the end: no more fields)
        }
        // (Finite: the exact path's values are, and `parse_finite` takes no other.)
        row[slot % N_SLOTS] = v;
        field += 1;
    }
    if !LINE {
        return Some(n);
    }
    // Past the last wanted field: the line ends at the next newline.
    if WS {
        while pos < n && is_space(line[pos]) {
            pos += 1;
        }
    }
    match line.get(pos..) {
        Some([b'\n', ..]) => Some(pos),
        Some(rest) if !rest.is_empty() => Some(memchr::memchr(b'\n', rest).map_or(n, |i| pos + i)),
        _ => Some(n),
    }
}

/// One data row through the plain tokenizer: the values, or (1-based column, message).
fn slow_row(line: &[u8], plan: &Plan, ranges: &mut Vec<(usize, usize)>) -> Result<[f64; N_SLOTS], (usize, String)> {
    ranges.clear();
    split_fields(line, plan.delim, |a, b| ranges.push((a, b)));
    let mut row = [0.0; N_SLOTS];
    let mut by_slot = plan.wanted.clone();
    by_slot.sort_unstable_by_key(|&(_, s)| s);
    for (col, slot) in by_slot {
        match ranges.get(col) {
            Some(&(a, b)) if plan.missing_ok && (a == b || line[a..b].eq_ignore_ascii_case(b"nan")) => {
                row[slot] = f64::NAN;
            }
            None if plan.missing_ok => row[slot] = f64::NAN,
            Some(&(a, b)) => match parse_field(&line[a..b], plan.delim.decimal_comma()) {
                Ok(v) => row[slot] = v,
                Err(why) => return Err((a + 1, format!("field {} '{}' {why}", col + 1, show(&line[a..b])))),
            },
            None => {
                return Err((
                    line.len() + 1,
                    format!("row has {} fields, column {} is missing", ranges.len(), col + 1),
                ));
            }
        }
    }
    Ok(row)
}

/// The result of parsing one chunk of complete lines.
struct Chunk {
    /// Rows written to its share.
    rows: usize,
    /// Lines in the chunk (all of them, also after a stop).
    lines: usize,
    bad_count: usize,
    /// First bad line, its number relative to the chunk (1-based).
    first_bad: Option<Bad>,
    /// Rows left out for a missing value.
    missing: usize,
    /// The time checks' figures of its rows.
    stats: TimeStats,
    /// Whether all its ticks (when it wrote ticks) are exact.
    exact: bool,
}

fn too_long_message() -> String {
    format!("line is longer than {} KiB: is this a text recording?", MAX_LINE_BYTES / 1024)
}

/// Parse complete data lines into `cols` (room for one row per line); stops at the first
/// bad one unless `skip_bad`.
fn parse_chunk(bytes: &[u8], plan: &Plan, skip_bad: bool, mut cols: ColumnsMut) -> Chunk {
    let mut ranges = Vec::with_capacity(16);
    let mut lines = 0;
    let mut bad_count = 0;
    let mut first_bad: Option<Bad> = None;
    let mut start = 0;
    let mut stopped = false;
    let mut missing = 0;
    let (mut long, mut track) = (0u32, true);
    // Each wanted field's count of decimals on the last row ([`hinted_digits`]).
    let mut hints = [0u8; N_SLOTS];
    while start < bytes.len() {
        if plan.dense && !stopped {
            let mut row = [0.0; N_SLOTS];
            let rest = &bytes[start..];
            let got = if track {
                let got = fast_row_long::<true>(rest, plan, &mut row, &mut long);
                track = long != 0;
                got
            } else {
                fast_line(rest, plan, &mut row, &mut hints)
            };
            if let Some(len) = got
                && len <= MAX_LINE_BYTES
            {
                start += len + 1;
                lines += 1;
                row[0] *= plan.time_scale;
                cols.put(&plan.layout, &row);
                continue;
            }
        }
        let end = memchr::memchr(b'\n', &bytes[start..]).map(|i| start + i).unwrap_or(bytes.len());
        let mut line = &bytes[start..end];
        start = end + 1;
        lines += 1;
        if stopped {
            continue;
        }
        while let [rest @ .., b'\r'] = line {
            line = rest;
        }
        let verdict = if line.len() > MAX_LINE_BYTES {
            Err((1, too_long_message()))
        } else {
            let trimmed = line.trim_ascii();
            if trimmed.is_empty() || trimmed[0] == b'#' || trimmed.starts_with(b"//") {
                continue;
            }
            let mut row = [0.0; N_SLOTS];
            // The chunk's first row says whether its fields are long (full precision): only
            // then are they tracked.
            let fast = plan.fast
                && if track {
                    let ok = fast_row_long::<false>(line, plan, &mut row, &mut long).is_some();
                    track = long != 0;
                    ok
                } else {
                    fast_row(line, plan, &mut row, &mut hints)
                };
            if fast { Ok(row) } else { slow_row(line, plan, &mut ranges) }
        };
        match verdict {
            Ok(_) if plan.missing_ok && missing_required(&plan.layout, &verdict) => missing += 1,
            Ok(mut row) => {
                row[0] *= plan.time_scale;
                cols.put(&plan.layout, &row);
            }
            Err((column, message)) => {
                bad_count += 1;
                if first_bad.is_none() {
                    first_bad = Some(Bad { line: lines, column, message });
                }
                stopped = !skip_bad;
            }
        }
    }
    Chunk { rows: cols.n, lines, bad_count, first_bad, missing, stats: cols.stats, exact: cols.exact }
}

/// A row without one of the values a sample needs: time (when there is a time column),
/// acceleration, rate of turn (when there is a gyroscope). A missing temperature is held.
fn missing_required(layout: &Layout, row: &Result<[f64; N_SLOTS], (usize, String)>) -> bool {
    let Ok(row) = row else { return false };
    (layout.time.is_some() && row[0].is_nan())
        || row[1..4].iter().any(|v| v.is_nan())
        || (layout.gyro.is_some() && row[4..7].iter().any(|v| v.is_nan()))
}

/// Split `bytes` (complete lines) into at most `parts` pieces at line boundaries.
fn split_at_lines(bytes: &[u8], parts: usize) -> Vec<&[u8]> {
    let mut out = Vec::with_capacity(parts);
    let mut start = 0;
    for k in 1..parts {
        let target = (bytes.len() * k / parts).max(start);
        if target >= bytes.len() {
            break;
        }
        let cut = match memchr::memchr(b'\n', &bytes[target..]) {
            Some(i) => target + i + 1,
            None => break,
        };
        out.push(&bytes[start..cut]);
        start = cut;
    }
    out.push(&bytes[start..]);
    out
}

/// Where the header phase is.
struct HeaderState<'o> {
    options: &'o ReadOptions,
    name: String,
    delim: Option<Delimiter>,
    header: Option<Vec<String>>,
    header_seen: bool,
    meta_rate: Option<f64>,
    notices: Vec<String>,
    values: Vec<f64>,
    ranges: Vec<(usize, usize)>,
    /// Gyroscope units a comment line of the file states.
    declared_gyro_units: Option<GyroUnits>,
    /// The accelerometer's units, as Plumb's own files say them in their comment line.
    declared_acc_units: Option<Units>,
    /// An Xsens MT Manager export (its `//` header or its column names say so).
    xsens: bool,
    /// The time column is SampleTimeFine.
    stf: bool,
}

/// What a line before the data decided.
enum HeaderStep {
    /// Not yet: a comment, metadata or a header.
    More,
    /// The layout is known; `data` says the line itself is the first data row.
    Layout { layout: Layout, delim: Delimiter, data: bool },
}

impl HeaderState<'_> {
    fn at(&self, line: usize, column: usize, message: String) -> ReadError {
        ReadError::At { path: self.name.clone(), line, column, message }
    }

    fn line(&mut self, line_no: usize, line: &[u8]) -> Result<HeaderStep, ReadError> {
        if line.len() > MAX_LINE_BYTES {
            return Err(self.at(line_no, 1, too_long_message()));
        }
        let trimmed = line.trim_ascii();
        if trimmed.first() == Some(&b'#') {
            // Plumb's own files say their gyroscope's units in the comment line.
            let text = String::from_utf8_lossy(trimmed);
            for (said, units) in [
                ("angular rate in rad/s", GyroUnits::Rad),
                ("angular rate in °/s", GyroUnits::Deg),
                ("angular rate in deg/s", GyroUnits::Deg),
                ("angular rate in counts", GyroUnits::Raw),
            ] {
                if text.contains(said) {
                    self.declared_gyro_units = Some(units);
                }
            }
            // The first statement of the acceleration's units wins ("acceleration in m/s^2
            // (device units: raw counts …)" is m/s²).
            if let Some(at) = text.find("acceleration in ") {
                let rest = &text[at + "acceleration in ".len()..];
                let units = [
                    ("m/s^2", Units::Mps2),
                    ("m/s²", Units::Mps2),
                    ("raw counts", Units::Raw),
                    ("counts", Units::Raw),
                    ("g", Units::G),
                ]
                .into_iter()
                .find(|(w, _)| rest.starts_with(w) && !rest[w.len()..].starts_with(|c: char| c.is_alphanumeric()));
                if let Some((_, u)) = units {
                    self.declared_acc_units.get_or_insert(u);
                }
            }
        }
        if let Some(comment) = trimmed.strip_prefix(b"//") {
            self.mt_manager_comment(&String::from_utf8_lossy(comment));
        }
        if trimmed.is_empty() || trimmed[0] == b'#' || trimmed.starts_with(b"//") {
            return Ok(HeaderStep::More);
        }
        let d = *self.delim.get_or_insert_with(|| Delimiter::detect(trimmed));
        let mut ranges = std::mem::take(&mut self.ranges);
        ranges.clear();
        split_fields(line, d, |a, b| ranges.push((a, b)));
        let result = self.fields(line_no, line, trimmed, d, &ranges);
        self.ranges = ranges;
        result
    }

    /// A `//` line of an MT Manager export: `// Update Rate: 100.0Hz` (older exports) or the
    /// `// Device information:` block of newer ones, whose rate lines are read the same way.
    fn mt_manager_comment(&mut self, text: &str) {
        let t = text.trim();
        let lower = t.to_ascii_lowercase();
        if ["mt manager", "update rate", "device information", "deviceid", "filter profile", "xda version"]
            .iter()
            .any(|m| lower.contains(m))
        {
            self.xsens = true;
        }
        if let Some((key, value)) = t.split_once(':') {
            let key = key.to_ascii_lowercase();
            let number: String =
                value.trim().chars().take_while(|c| c.is_ascii_digit() || *c == '.').collect::<String>();
            if (key.contains("update rate") || key.contains("output rate") || key.contains("sample rate"))
                && value.to_ascii_lowercase().contains("hz")
                && let Ok(hz) = number.parse::<f64>()
                && hz > 0.0
            {
                self.meta_rate = Some(hz);
            }
        }
    }

    fn fields(
        &mut self,
        line_no: usize,
        line: &[u8],
        trimmed: &[u8],
        d: Delimiter,
        ranges: &[(usize, usize)],
    ) -> Result<HeaderStep, ReadError> {
        let o = self.options;
        self.values.clear();
        let mut all_numeric = true;
        for &(a, b) in ranges {
            match parse_field(&line[a..b], d.decimal_comma()) {
                Ok(v) => self.values.push(v),
                Err(_) => {
                    all_numeric = false;
                    break;
                }
            }
        }
        if !all_numeric {
            let names: Vec<&[u8]> = ranges.iter().map(|&(a, b)| &line[a..b]).collect();
            let header_delim = Delimiter::detect(trimmed);
            if !self.header_seen {
                let h = header_roles(&names);
                // Explicit columns make any line wide enough a header; otherwise it must name x, y, z.
                let acc = match o.acc_cols {
                    Some(a) => (names.len() > a.iter().copied().max().unwrap_or(0)).then_some(a),
                    None => h.acc,
                };
                if let Some(acc) = acc {
                    self.header_seen = true;
                    self.xsens |= h.xsens;
                    self.stf = h.stf;
                    let gyro = if o.no_gyro { None } else { o.gyro_cols.or(h.gyro) };
                    let layout = Layout { time: h.time, acc, gyro, temp: h.temp };
                    let layout = apply_overrides(layout, o, names.len()).map_err(|m| self.at(line_no, 1, m))?;
                    return Ok(HeaderStep::Layout { layout, delim: header_delim, data: false });
                }
                if names.len() >= 3 && h.roles.iter().any(|r| !matches!(r, Role::Other)) {
                    // A header whose axis names we do not know: remember it to choose by position.
                    self.header_seen = true;
                    self.header = Some(names.iter().map(|n| String::from_utf8_lossy(n).into_owned()).collect());
                    self.delim = Some(header_delim);
                    return Ok(HeaderStep::More);
                }
            }
            if let Some(r) = metadata_rate(&names) {
                self.meta_rate = Some(r);
            }
            if o.time_col.is_some() || o.acc_cols.is_some() {
                // With explicit columns any non-numeric line before the data is a header or metadata.
                self.header_seen = self.header_seen || names.len() >= 3;
            }
            if self.header.is_none() {
                self.delim = None; // metadata lines may use another delimiter than the data
            }
            return Ok(HeaderStep::More);
        }
        // First data row without a recognised header.
        let n = self.values.len();
        let layout = self.positional(line_no, n)?;
        let layout = apply_overrides(layout, o, n).map_err(|m| self.at(line_no, 1, m))?;
        Ok(HeaderStep::Layout { layout, delim: d, data: true })
    }

    /// Columns by position, for a first data row of `n` numbers with no recognised header.
    fn positional(&mut self, line_no: usize, n: usize) -> Result<Layout, ReadError> {
        let o = self.options;
        let name = &self.name;
        if let Some(acc) = o.acc_cols {
            let time = o.time_col.map(|t| (t, 1.0));
            let gyro = if o.no_gyro { None } else { o.gyro_cols };
            return Ok(Layout { time, acc, gyro, temp: None });
        }
        if let Some(header) = self.header.clone() {
            // Skip the columns the header names as time, temperature or a counter.
            let names: Vec<&[u8]> = header.iter().map(|s| s.as_bytes()).collect();
            let h = header_roles(&names);
            let free: Vec<usize> = (0..n.min(h.roles.len()))
                .filter(|&i| !matches!(h.roles[i], Role::Time(_) | Role::Temp | Role::Counter))
                .collect();
            let [x, y, z, ..] = free[..] else {
                return Err(self.at(
                    line_no,
                    1,
                    format!(
                        "the header names no x, y, z acceleration columns and leaves fewer than 3 others ({}): give --acc-cols X,Y,Z",
                        header.join(", ")
                    ),
                ));
            };
            let mut layout = Layout { time: h.time, acc: [x, y, z], gyro: None, temp: h.temp };
            if !o.no_gyro
                && let [_, _, _, gx, gy, gz, ..] = free[..]
            {
                layout.gyro = o.gyro_cols.or(Some([gx, gy, gz]));
            }
            let col = |i: usize| format!("'{}' (column {})", header.get(i).map(String::as_str).unwrap_or("?"), i + 1);
            let mut said = format!(
                "{name}: the header's axis names are not recognised; columns chosen by position: x = {}, y = {}, z = {}",
                col(x),
                col(y),
                col(z)
            );
            if let Some(g) = layout.gyro {
                said += &format!(", gyroscope x, y, z = {}, {}, {}", col(g[0]), col(g[1]), col(g[2]));
            }
            if let Some((t, _)) = layout.time {
                said += &format!(", time = {}", col(t));
            }
            said += " (use --acc-cols/--gyro-cols/--time-col otherwise)";
            self.notices.push(said);
            return Ok(layout);
        }
        match n {
            3 => Ok(Layout::acc_only(None, [0, 1, 2])),
            4..=6 => {
                self.notices.push(format!("{name}: no header; reading column 1 as time (s) and columns 2–4 as x, y, z (use --time-col/--acc-cols otherwise)"));
                Ok(Layout::acc_only(Some((0, 1.0)), [1, 2, 3]))
            }
            n if n >= 7 => {
                let gyro = if o.no_gyro { None } else { Some(o.gyro_cols.unwrap_or([4, 5, 6])) };
                self.notices.push(format!(
                    "{name}: no header; reading column 1 as time (s), columns 2–4 as acceleration x, y, z{} (use --time-col/--acc-cols/--gyro-cols otherwise)",
                    if gyro.is_some() { " and columns 5–7 as gyroscope x, y, z" } else { "" }
                ));
                Ok(Layout { time: Some((0, 1.0)), acc: [1, 2, 3], gyro, temp: None })
            }
            _ => Err(self.at(line_no, 1, format!("a data row needs at least 3 numbers (x, y, z), this one has {n}"))),
        }
    }
}

/// Gathers the data of every block.
struct DataState {
    plan: Plan,
    cols: Columns,
    bad_count: usize,
    /// Rows left out for a missing value.
    missing: usize,
    first_bad: Option<Bad>,
    /// Whether the first block has sized the columns.
    sized: bool,
}

/// Fill `buf` from `filled` on until it is full or the input ends: the bytes in it and
/// whether the input ended.
fn fill(reader: &mut impl Read, buf: &mut [u8], mut filled: usize) -> std::io::Result<(usize, bool)> {
    while filled < buf.len() {
        match reader.read(&mut buf[filled..]) {
            Ok(0) => return Ok((filled, true)),
            Ok(k) => filled += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok((filled, false))
}

/// A region of complete data lines cut into one piece per thread when it is long enough
/// (else one), with each piece's line count. A block that is parsed while the next one is
/// read ahead is cut into eight pieces per thread: the thread that reads takes its pieces
/// when it is done, and the other does not wait for it with nothing left to do.
fn pieces<'a>(region: &'a [u8], engine: &Engine) -> (Vec<&'a [u8]>, Vec<usize>) {
    let threads = engine.threads.max(1);
    let parts = if region.len() < engine.parallel_min_bytes || threads == 1 {
        1
    } else if region.len() >= engine.read_ahead_min_block {
        8 * threads
    } else {
        threads
    };
    let pieces = split_at_lines(region, parts);
    use rayon::prelude::*;
    let lens = match pieces.as_slice() {
        [one] => vec![count_lines(one)],
        _ => pieces.par_iter().map(|p| count_lines(p)).collect(),
    };
    (pieces, lens)
}

/// Parse the pieces onto the filled end of `cols`, each into its own share of the columns
/// (room for its `lens` rows), on the pool's threads (named, started once) rather than a
/// thread per block. Comments, blank and bad lines leave a share short: the caller closes
/// it up with [`Columns::settle`].
fn parse_pieces(pieces: &[&[u8]], lens: &[usize], plan: &Plan, cols: &mut Columns, skip: bool) -> Vec<Chunk> {
    cols.room(&plan.layout, lens.iter().sum());
    let shares = cols.shares(lens);
    use rayon::prelude::*;
    match pieces {
        [one] => shares.into_iter().map(|share| parse_chunk(one, plan, skip, share)).collect(),
        _ => pieces.par_iter().zip(shares).map(|(p, share)| parse_chunk(p, plan, skip, share)).collect(),
    }
}

/// The block-reading driver shared by every entry point.
fn read_with<R: Read + Send>(
    reader: R,
    name: &str,
    options: &ReadOptions,
    engine: &Engine,
    size_hint: Option<u64>,
) -> Result<Recording, ReadError> {
    read_with_sink(reader, name, options, engine, size_hint, None)
}

/// [`read_with`], or with `stream` the rows of each block handed over and none kept.
fn read_with_sink<R: Read + Send>(
    mut reader: R,
    name: &str,
    options: &ReadOptions,
    engine: &Engine,
    size_hint: Option<u64>,
    mut stream: Option<&mut StreamState>,
) -> Result<Recording, ReadError> {
    let io = |cause| ReadError::Io { path: name.to_string(), cause };
    // A file smaller than a block gets a buffer of its own size (fresh pages cost time).
    // A file of a few blocks is read a sixth at a time into one buffer (each fresh page
    // costs a fault, dear in a virtual machine): at least 512 KiB, at most a block.
    let wanted = match size_hint {
        Some(n) => ((n as usize).saturating_add(1) / 6)
            .max(512 << 10)
            .min((n as usize).saturating_add(1))
            .min(engine.block_bytes),
        None => engine.block_bytes,
    };
    let block = wanted.max(2 * MAX_LINE_BYTES + 2);
    let mut buf = vec![0u8; block];
    let mut filled = 0usize;
    let mut eof = false;
    let mut line_no = 0usize;
    let mut any_line = false;
    // Skipping the rest of an overlong line that did not fit the buffer.
    let mut skipping = false;
    let mut header = HeaderState {
        options,
        name: name.to_string(),
        delim: None,
        header: None,
        header_seen: false,
        meta_rate: None,
        notices: Vec::new(),
        values: Vec::with_capacity(16),
        ranges: Vec::with_capacity(16),
        declared_gyro_units: None,
        declared_acc_units: None,
        xsens: false,
        stf: false,
    };
    let mut data: Option<DataState> = None;
    // A big file's next block is read into a second buffer while this one parses (the
    // read is a copy on one core that would otherwise leave the other idle).
    let overlap = block >= engine.read_ahead_min_block;
    let mut next: Vec<u8> = Vec::new();
    let mut prefilled = false;
    // The last blocks of a big file are read a quarter the size: the columns are then
    // nearly full, and two full buffers beside them would be the read's peak.
    let tail_block = (block / 4).max(2 * MAX_LINE_BYTES + 2);
    let tail_from = size_hint.filter(|_| overlap).map(|size| size.saturating_sub(4 * block as u64));
    let mut read_total = 0u64;
    loop {
        if !prefilled {
            let before = filled;
            (filled, eof) = fill(&mut reader, &mut buf, filled).map_err(io)?;
            read_total += (filled - before) as u64;
        }
        prefilled = false;
        if filled > 0 {
            any_line = true;
        }
        let mut pos = 0;
        if skipping {
            match memchr::memchr(b'\n', &buf[..filled]) {
                Some(i) => {
                    pos = i + 1;
                    skipping = false;
                }
                None => {
                    filled = 0;
                    if eof {
                        break;
                    }
                    continue;
                }
            }
        }
        let region_end = if eof {
            filled
        } else {
            match memchr::memrchr(b'\n', &buf[pos..filled]) {
                Some(i) => pos + i + 1,
                None => {
                    // A full block without a newline: one overlong line.
                    line_no += 1;
                    match data.as_mut() {
                        Some(d) if options.skip_bad_lines => {
                            d.bad_count += 1;
                            if d.first_bad.is_none() {
                                d.first_bad = Some(Bad { line: line_no, column: 1, message: too_long_message() });
                            }
                            skipping = true;
                            filled = 0;
                            continue;
                        }
                        _ => return Err(header.at(line_no, 1, too_long_message())),
                    }
                }
            }
        };
        // Lines before the data.
        while data.is_none() && pos < region_end {
            let end = memchr::memchr(b'\n', &buf[pos..region_end]).map(|i| pos + i).unwrap_or(region_end);
            let mut line = &buf[pos..end];
            while let [rest @ .., b'\r'] = line {
                line = rest;
            }
            line_no += 1;
            match header.line(line_no, line)? {
                HeaderStep::More => pos = end + 1,
                HeaderStep::Layout { layout, delim, data: is_data } => {
                    if is_data {
                        line_no -= 1;
                    } else {
                        pos = end + 1;
                    }
                    if stream.is_some() && header.stf {
                        return Err(ReadError::NotStreamed {
                            path: name.into(),
                            message: "an MT Manager export's SampleTimeFine clock is unwrapped whole".into(),
                        });
                    }
                    let time_scale = layout.time.map(|t| t.1).unwrap_or(1.0);
                    let wanted = layout.wanted();
                    let plan = Plan {
                        dense: engine.fast_fields && wanted.iter().enumerate().all(|(i, &(c, _))| c == i),
                        wanted,
                        layout,
                        delim,
                        fast: engine.fast_fields,
                        time_scale,
                        missing_ok: header.xsens,
                    };
                    data = Some(DataState {
                        plan,
                        cols: Columns { ticks_from: engine.ticks_from_rows, ..Columns::default() },
                        bad_count: 0,
                        missing: 0,
                        first_bad: None,
                        sized: false,
                    });
                }
            }
        }
        let pos = pos.min(region_end);
        if let Some(d) = data.as_mut()
            && pos < region_end
        {
            let region = &buf[pos..region_end];
            let (pieces, lens) = pieces(region, engine);
            if !d.sized {
                // The first block's density of lines sizes the columns for the whole file
                // when its size is known (else they grow block by block).
                d.sized = true;
                let lines = lens.iter().sum::<usize>().max(1);
                let bytes_per_line = (region.len() as f64 / lines as f64).max(1.0);
                let whole = size_hint.map(|size| (size as f64 / bytes_per_line * 1.02) as usize + 16);
                match (whole, stream.as_mut()) {
                    (Some(rows), None) => d.cols.expect(&d.plan.layout, rows.min(1 << 28)),
                    // About 2000 readings of the whole file for the units guess.
                    (rows, Some(st)) => st.stride = (rows.unwrap_or(2000) / 2000).max(1),
                    _ => {}
                }
            }
            let mut read_next = None;
            let chunks = if overlap && !eof {
                let carry = filled - region_end;
                let in_tail = tail_from.is_some_and(|from| read_total >= from) && carry + MAX_LINE_BYTES < tail_block;
                let want = if in_tail { tail_block } else { block };
                if next.len() > want {
                    // Shrinking gives the pages back; nothing is copied.
                    next.truncate(want);
                    next.shrink_to_fit();
                } else if next.len() < want {
                    // Zeroed at allocation (calloc): its pages are touched by the read alone.
                    next = vec![0u8; want];
                }
                next[..carry].copy_from_slice(&buf[region_end..filled]);
                let (chunks, got) = rayon::join(
                    || parse_pieces(&pieces, &lens, &d.plan, &mut d.cols, options.skip_bad_lines),
                    || fill(&mut reader, &mut next, carry),
                );
                read_next = Some((got, carry));
                chunks
            } else {
                parse_pieces(&pieces, &lens, &d.plan, &mut d.cols, options.skip_bad_lines)
            };
            let mut share_start = d.cols.rows;
            let mut exact = true;
            for c in chunks {
                d.cols.stats = d.cols.stats.then(c.stats);
                exact &= c.exact;
                d.bad_count += c.bad_count;
                d.missing += c.missing;
                if let Some(b) = c.first_bad
                    && d.first_bad.is_none()
                {
                    let line = line_no + b.line;
                    if !options.skip_bad_lines {
                        return Err(header.at(line, b.column, b.message));
                    }
                    d.first_bad = Some(Bad { line, ..b });
                }
                d.cols.settle(share_start, c.rows);
                share_start += c.lines;
                line_no += c.lines;
            }
            if stream.is_none() {
                d.cols.keep_times(exact);
            }
            if let Some(st) = stream.as_mut() {
                // Hand the block's rows over and keep none of them (the room is reused).
                let rows = d.cols.rows;
                let (times, acc) = (d.cols.parsed_times(), Columns::filled(&d.cols.acc, rows));
                let skip = (st.stride - st.rows % st.stride) % st.stride;
                st.sample.extend(acc.iter().skip(skip).step_by(st.stride));
                st.rows += rows;
                (st.sink)(times, acc, Columns::filled(&d.cols.gyro, rows));
                d.cols.rows = 0;
            }
            if let Some((got, carry)) = read_next {
                // The rest of this block's last line went ahead of the next block.
                (filled, eof) = got.map_err(io)?;
                read_total += (filled - carry) as u64;
                std::mem::swap(&mut buf, &mut next);
                if eof {
                    // Nothing more to read ahead: the spare buffer goes before the last
                    // block fills the columns (the read's peak is then one buffer lower).
                    next = Vec::new();
                }
                prefilled = true;
                continue;
            }
        }
        buf.copy_within(region_end..filled, 0);
        filled -= region_end;
        if eof && filled == 0 {
            break;
        }
    }
    if !any_line {
        return Err(ReadError::File { path: name.into(), message: "the file is empty".into() });
    }
    let header_seen = header.header_seen;
    let streamed = stream.as_ref().map_or(0, |st| st.rows);
    let Some(d) = data.filter(|d| d.cols.rows > 0 || streamed > 0) else {
        let message = if header_seen {
            "the file has a header but no data rows".to_string()
        } else {
            "no data rows found: expected lines of numbers (t, x, y, z or x, y, z), optionally after a header"
                .to_string()
        };
        return Err(ReadError::File { path: name.into(), message });
    };
    let mut rec = Recording { notices: header.notices, ..Default::default() };
    if d.bad_count > 0
        && let Some(b) = &d.first_bad
    {
        rec.notices.push(format!(
            "{name}: skipped {} bad line(s); first: line {}: column {}: {}",
            d.bad_count, b.line, b.column, b.message
        ));
    }
    let layout = d.plan.layout;
    if header.xsens {
        rec.notices.insert(0, format!("{name}: an Xsens MT Manager export"));
    }
    if d.missing > 0 {
        rec.notices.push(format!(
            "{name}: {} row(s) with an empty or NaN time, acceleration or rate-of-turn value left out (missing values)",
            d.missing
        ));
    }
    let (Columns { acc, gyro, mut temp, .. }, mut times, mut stats) = d.cols.into_filled();
    rec.acc = acc;
    // The gyroscope's units (its samples too, which the streamed path has handed over).
    if layout.gyro.is_some() {
        rec.gyro = Some(gyro);
        rec.gyro_units = options.gyro_units.or(header.declared_gyro_units);
        if let (None, Some(u)) = (options.gyro_units, header.declared_gyro_units) {
            rec.notices.push(format!("{name}: gyroscope in {}, as the file's comment line says", u.label()));
        }
    }
    if layout.gyro.is_some() && header.xsens && rec.gyro_units.is_none() {
        rec.gyro_units = Some(GyroUnits::Rad);
        rec.notices.push(format!(
            "{name}: rate of turn taken in rad/s, the unit MT Manager exports (give --gyro-units deg if it was exported in °/s)"
        ));
    }
    if let Some(st) = stream {
        // The streamed path: the time checks from the running figures, the units from the
        // sample of readings; no samples kept.
        rec.acc = std::mem::take(&mut st.sample);
        let has_times = layout.time.is_some();
        let stats = if has_times { stats } else { TimeStats::default() };
        rec.rate_hz = match time_line(&mut rec.notices, stats, st.rows, options, header.meta_rate, name)? {
            TimeLine::Uniform(r) | TimeLine::Column(r) => r,
        };
        st.acc_factor = finish_units(&mut rec, options, header.declared_acc_units, name)?;
        return Ok(rec);
    }
    if layout.temp.is_some() {
        let held = hold_missing(&mut temp);
        if held == temp.len() {
            rec.notices.push(format!("{name}: the temperature column is empty: no temperature"));
        } else {
            if held > 0 {
                rec.notices
                    .push(format!("{name}: temperature missing in {held} row(s): the nearest earlier value held"));
            }
            rec.temp_c = Some(temp);
        }
    }
    if header.stf {
        let mut device = times.to_vec();
        unwrap_sample_time_fine(&mut device);
        stats = TimeStats::default();
        stats.add(device.iter().copied());
        times = Times::from(device);
    }
    if header.xsens && times.len() != rec.acc.len() && options.rate_hz.is_none() && header.meta_rate.is_none() {
        return Err(ReadError::File {
            path: name.into(),
            message: "this MT Manager export has no SampleTimeFine column and its header states no update rate: give the sample rate with --rate HZ".into(),
        });
    }
    finish_times(&mut rec, times, stats, options, header.meta_rate, name)?;
    if header.stf && options.rate_hz.is_none() {
        // A device clock: its step is the rate, whatever samples the export lacks.
        if let Some(median) = crate::calib::recording::median_step(&rec.times, 1).filter(|m| *m > 0.0) {
            rec.rate_hz = 1.0 / median;
        }
    }
    if header.stf {
        gaps_notice(&mut rec, name);
    }
    finish_units(&mut rec, options, header.declared_acc_units, name)?;
    Ok(rec)
}

/// Fill NaNs with the nearest earlier value (the first valid one before it); returns how
/// many were missing (all of them when there is no value at all).
fn hold_missing(v: &mut [f64]) -> usize {
    let missing = v.iter().filter(|x| x.is_nan()).count();
    let Some(first) = v.iter().copied().find(|x| !x.is_nan()) else { return v.len() };
    let mut last = first;
    for x in v.iter_mut() {
        if x.is_nan() {
            *x = last;
        } else {
            last = *x;
        }
    }
    missing
}

/// SampleTimeFine counts 10 kHz ticks modulo 2³²: undo each wrap (a step back of more than
/// half the range).
fn unwrap_sample_time_fine(times: &mut [f64]) {
    const WRAP_S: f64 = 4_294_967_296.0 * 1e-4;
    let mut offset = 0.0;
    let mut last = f64::NEG_INFINITY;
    for t in times.iter_mut() {
        let raw = *t;
        if raw < last - WRAP_S / 2.0 {
            offset += WRAP_S;
        }
        last = raw;
        *t = raw + offset;
    }
}

/// Gaps in a device's own time line (samples the export does not have), said once.
fn gaps_notice(rec: &mut Recording, name: &str) {
    let dt = 1.0 / rec.rate_hz;
    let (mut gaps, mut lost) = (0usize, 0.0);
    for i in 1..rec.times.len() {
        let step = rec.times.at(i) - rec.times.at(i - 1);
        if step > 1.5 * dt {
            gaps += 1;
            lost += (step / dt).round() - 1.0;
        }
    }
    if gaps > 0 {
        rec.notices.push(format!(
            "{name}: {gaps} gap(s) in SampleTimeFine, about {lost:.0} sample(s) missing; the times are kept as the device gave them"
        ));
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
    if let Some(g) = options.gyro_cols
        && !options.no_gyro
    {
        l.gyro = Some(g);
    }
    if options.no_gyro {
        l.gyro = None;
    }
    if let Some(t) = options.time_col {
        l.time = Some((t, l.time.map(|x| x.1).unwrap_or(1.0)));
    }
    let all = l.acc.iter().chain(l.gyro.iter().flatten()).chain(l.time.iter().map(|t| &t.0)).chain(l.temp.iter());
    for c in all {
        if *c >= n_fields {
            return Err(format!("column {c} (0-based) does not exist: the first row has {n_fields} fields"));
        }
    }
    Ok(l)
}

/// The time line of `rec` from its time column `times` (with their figures `stats`), or
/// evenly spaced at the rate given or stated when there is none or it goes backwards.
fn finish_times(
    rec: &mut Recording,
    times: Times,
    stats: TimeStats,
    options: &ReadOptions,
    meta_rate: Option<f64>,
    name: &str,
) -> Result<(), ReadError> {
    let n = rec.acc.len();
    let stats = if times.len() == n { stats } else { TimeStats::default() };
    match time_line(&mut rec.notices, stats, n, options, meta_rate, name)? {
        TimeLine::Uniform(rate) => {
            rec.rate_hz = rate;
            rec.times = (0..n).map(|i| i as f64 / rate).collect();
        }
        TimeLine::Column(rate) => {
            rec.rate_hz = rate;
            rec.times = times;
        }
    }
    Ok(())
}

/// The time checks on a time column's figures (`stats.n == 0`: no time column) for `n` rows.
fn time_line(
    notices: &mut Vec<String>,
    stats: TimeStats,
    n: usize,
    options: &ReadOptions,
    meta_rate: Option<f64>,
    name: &str,
) -> Result<TimeLine, ReadError> {
    if let Some(r) = options.rate_hz
        && !(r.is_finite() && r > 0.0)
    {
        return Err(ReadError::File {
            path: name.into(),
            message: format!("--rate must be a positive number of Hz, got {r}"),
        });
    }
    if stats.n != n || n == 0 {
        let Some(rate) = options.rate_hz.or(meta_rate) else {
            return Err(ReadError::File {
                path: name.into(),
                message: "there is no time column: give the sample rate with --rate HZ (or the time column with --time-col N)".into(),
            });
        };
        if options.rate_hz.is_none() {
            notices.push(format!("{name}: no time column; sample rate {rate} Hz from the file's metadata"));
        }
        return Ok(TimeLine::Uniform(rate));
    }
    if let Some((i, a, b)) = stats.backwards {
        let Some(rate) = options.rate_hz else {
            return Err(ReadError::File {
                path: name.into(),
                message: format!(
                    "timestamps go backwards after sample {} (t = {a} then {b}): give --rate HZ to use the sample count instead",
                    i + 1
                ),
            });
        };
        notices.push(format!("{name}: timestamps go backwards; using --rate {rate} Hz"));
        return Ok(TimeLine::Uniform(rate));
    }
    let span = stats.last - stats.first;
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
    if stats.repeats > 0 {
        notices.push(format!(
            "{name}: {} repeated timestamps; the rate {rate:.3} Hz comes from the overall span",
            stats.repeats
        ));
    }
    Ok(TimeLine::Column(rate))
}

fn finish_units(
    rec: &mut Recording,
    options: &ReadOptions,
    declared: Option<Units>,
    name: &str,
) -> Result<f64, ReadError> {
    let declared = declared.filter(|_| options.units.is_none() && options.counts_per_g.is_none());
    if let Some(u) = declared {
        rec.notices.push(format!("{name}: acceleration in {}, as the file's comment line says", u.label()));
    }
    let units = match options.units.or(declared) {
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
    rec.read_units = Some(units);
    if let Some(f) = factor {
        rec.acc.iter_mut().for_each(|v| v.iter_mut().for_each(|x| *x *= f));
        rec.units = Some(Units::Mps2);
    } else {
        rec.units = Some(units);
    }
    Ok(factor.unwrap_or(1.0))
}

/// Attach a gyroscope read from a file of its own (its three value columns read as the
/// `acc` of `gyro`, unconverted) to `rec`, matched by time. The same time line is shared
/// when the times agree sample for sample; otherwise the gyroscope keeps its own times.
/// Files that do not overlap in time are an error; one that covers only part of the other
/// is said in a notice (transitions outside it are left out by the gyroscope fit).
pub fn attach_gyro(
    rec: &mut Recording,
    gyro: Recording,
    name: &str,
    units: Option<GyroUnits>,
) -> Result<(), ReadError> {
    let span = |t: &Times| (t.first().unwrap_or(0.0), t.last().unwrap_or(0.0));
    let (a0, a1) = span(&rec.times);
    let (g0, g1) = span(&gyro.times);
    if g1 < a0 || g0 > a1 {
        return Err(ReadError::File {
            path: name.into(),
            message: format!(
                "the gyroscope file ({g0:.3}–{g1:.3} s) and the accelerometer's ({a0:.3}–{a1:.3} s) do not overlap in time: are they of the same recording?"
            ),
        });
    }
    let tol = 0.25 / rec.rate_hz.max(gyro.rate_hz).max(1e-9);
    if g0 > a0 + tol || g1 < a1 - tol {
        rec.notices.push(format!(
            "{name}: the gyroscope covers {g0:.3}–{g1:.3} s of the accelerometer's {a0:.3}–{a1:.3} s; turns outside it cannot calibrate the gyroscope"
        ));
    }
    let shared = gyro.times.close_to(&rec.times, tol);
    rec.notices.push(format!(
        "{name}: gyroscope, {} samples at {:.2} Hz{}",
        gyro.len(),
        gyro.rate_hz,
        if shared { " on the accelerometer's time line" } else { ", on its own time line" }
    ));
    rec.gyro_times = if shared { None } else { Some(gyro.times) };
    rec.gyro = Some(gyro.acc);
    rec.gyro_units = units;
    Ok(())
}

/// Write a recording as `t,ax,ay,az` CSV, with `gx,gy,gz` when it has a gyroscope on its
/// time line (the form [`read_recording`] reads with no options), after a comment line
/// naming what wrote it and its units.
pub fn write_recording(path: &Path, rec: &Recording, by: &str, units: &str) -> std::io::Result<()> {
    use std::io::Write;
    let mut w = std::io::BufWriter::with_capacity(1 << 16, std::fs::File::create(path)?);
    let gyro = rec.gyro.as_ref().filter(|g| g.len() == rec.acc.len() && rec.gyro_times.is_none());
    match (gyro, rec.gyro_units) {
        (Some(_), u) => {
            let gu = u.map(|u| u.label()).unwrap_or("unstated units");
            writeln!(w, "# {by}; acceleration in {units}; angular rate in {gu}; time in s")?;
            writeln!(w, "t,ax,ay,az,gx,gy,gz")?;
        }
        (None, _) => {
            writeln!(w, "# {by}; acceleration in {units}; time in s")?;
            writeln!(w, "t,ax,ay,az")?;
        }
    }
    let mut line = String::with_capacity(128);
    for (i, (t, a)) in rec.times.iter().zip(&rec.acc).enumerate() {
        use std::fmt::Write as _;
        line.clear();
        let _ = write!(line, "{t:.5},{},{},{}", a[0], a[1], a[2]);
        if let Some(g) = gyro.and_then(|g| g.get(i)) {
            let _ = write!(line, ",{},{},{}", g[0], g[1], g[2]);
        }
        writeln!(w, "{line}")?;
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

    /// The fast reader gives what the plain one gives: the same recording or the same error.
    fn same_on_both_paths(text: &str, o: &ReadOptions, what: &str) {
        let fast = read_recording_from_engine(text.as_bytes(), "m", o, &Engine::default());
        let slow = read_recording_from_engine(text.as_bytes(), "m", o, &Engine::reference());
        assert_eq!(format!("{fast:?}"), format!("{slow:?}"), "{what}");
    }

    #[test]
    fn printed_times_are_kept_as_ticks_and_others_as_seconds_bit_for_bit() {
        let parsed = |text: &str| -> Vec<u64> {
            text.lines().map(|l| l.split(',').next().unwrap().parse::<f64>().unwrap().to_bits()).collect()
        };
        // Five decimals, unevenly spaced (as a device's clock is): ticks of 10 µs.
        let printed: String = (0..5000).map(|i| format!("{:.5},0.1,0.2,9.8\n", i as f64 * 0.00997)).collect();
        // Full precision: no decimal tick holds a third.
        let full: String = (0..500).map(|i| format!("{},0.1,0.2,9.8\n", i as f64 / 3.0)).collect();
        // Ticks from the first row on, from the 1000th (the column so far stored then), or
        // never (a short line stays f64).
        let small_blocks = Engine { block_bytes: 2 * MAX_LINE_BYTES + 2, ..Engine::default() };
        let engines = [
            (Engine { ticks_from_rows: 1, ..Engine::default() }, true),
            (Engine { ticks_from_rows: 1, ..Engine::reference() }, true),
            (Engine { ticks_from_rows: 1000, ..small_blocks }, true),
            (Engine::default(), false),
        ];
        for (rows, tick) in [(printed, Some(1e-5)), (full, None)] {
            for (engine, ticking) in &engines {
                let r = read_recording_from_engine(
                    format!("t,ax,ay,az\n{rows}").as_bytes(),
                    "t.csv",
                    &Default::default(),
                    engine,
                )
                .unwrap();
                assert_eq!(r.times.tick_s(), tick.filter(|_| *ticking), "{engine:?}");
                assert_eq!(r.times.iter().map(f64::to_bits).collect::<Vec<_>>(), parsed(&rows), "{engine:?}");
            }
        }
    }

    #[test]
    fn time_figures_of_two_runs_join_as_one() {
        let ts = [0.0, 0.1, 0.1, 0.2, 0.15, 0.3, 0.3, 0.3, 0.25, 0.4];
        let whole = {
            let mut w = TimeStats::default();
            w.add(ts);
            w
        };
        assert_eq!(whole.backwards, Some((3, 0.2, 0.15)));
        for a in 0..=ts.len() {
            for b in a..=ts.len() {
                let part = |r: &[f64]| {
                    let mut p = TimeStats::default();
                    p.add(r.iter().copied());
                    p
                };
                let joined = part(&ts[..a]).then(part(&ts[a..b])).then(part(&ts[b..]));
                assert_eq!(format!("{joined:?}"), format!("{whole:?}"), "cut at {a} and {b}");
            }
        }
    }

    #[test]
    fn a_time_line_that_changes_on_the_way_reads_as_on_the_plain_path() {
        // Blocks of about 3000 rows, the later ones parsed straight into ticks: a time
        // line that turns finer, turns into seconds, steps back or repeats in a later block.
        let rows = |f: &dyn Fn(usize) -> String| -> String {
            (0..20_000).map(|i| format!("{},0.1,0.2,9.8\n", f(i))).collect()
        };
        let texts = [
            rows(&|i| if i < 9000 { format!("{:.3}", i as f64 * 0.01) } else { format!("{:.5}", i as f64 * 0.01001) }),
            rows(&|i| if i < 12_000 { format!("{:.2}", i as f64 * 0.01) } else { format!("{}", i as f64 / 3.0) }),
            rows(&|i| format!("{:.2}", if i == 15_000 { 1.0 } else { i as f64 * 0.01 })),
            rows(&|i| format!("{:.2}", if i == 14_000 { 139.99 } else { i as f64 * 0.01 })),
        ];
        let engines = [
            Engine { ticks_from_rows: 1, block_bytes: 2 * MAX_LINE_BYTES + 2, ..Engine::default() },
            Engine {
                ticks_from_rows: 1,
                threads: 2,
                parallel_min_bytes: 1,
                block_bytes: 2 * MAX_LINE_BYTES + 2,
                ..Engine::default()
            },
        ];
        for text in texts {
            let text = format!("t,ax,ay,az\n{text}");
            let want = read_recording_from_engine(text.as_bytes(), "t.csv", &Default::default(), &Engine::reference());
            for engine in &engines {
                let got = read_recording_from_engine(text.as_bytes(), "t.csv", &Default::default(), engine);
                assert_eq!(format!("{got:?}"), format!("{want:?}"), "{engine:?}");
            }
        }
    }

    #[test]
    fn header_names_are_recognised() {
        assert_eq!(role_of(b"Acc_X"), Role::Acc(0));
        assert_eq!(role_of(b"accel_y"), Role::Acc(1));
        assert_eq!(role_of(b"az"), Role::Acc(2));
        assert_eq!(role_of(b"timestamp"), Role::Time(1.0));
        assert_eq!(role_of(b"time_ms"), Role::Time(1e-3));
        assert_eq!(role_of(b"t"), Role::Time(1.0));
        assert_eq!(role_of(b"gyr_x"), Role::Gyro(0));
        assert_eq!(role_of(b"Gyr_Y"), Role::Gyro(1));
        assert_eq!(role_of(b"gz"), Role::Gyro(2));
        assert_eq!(role_of(b"omega_x"), Role::Gyro(0));
        assert_eq!(role_of(b"wy"), Role::Gyro(1));
        assert_eq!(role_of(b"rot_z"), Role::Gyro(2));
        assert_eq!(role_of(b"temp"), Role::Temp);
        assert_eq!(role_of(b"n_samples"), Role::Counter);
        assert_eq!(role_of(b"a1"), Role::Other);
    }

    #[test]
    fn csv_with_header_time_and_comments() {
        let r =
            read("# made by hand\ntime,acc_x,acc_y,acc_z\n0.0,1,2,3\n0.5,4,5,6\n1.0,7,8,9\n", &ReadOptions::default())
                .unwrap();
        assert_eq!(r.acc, vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [7.0, 8.0, 9.0]]);
        assert!((r.rate_hz - 2.0).abs() < 1e-12);
        assert!(r.gyro.is_none());
    }

    #[test]
    fn six_axis_header_gives_gyro_and_temperature() {
        let r =
            read("t,ax,ay,az,gx,gy,gz,temp\n0,1,2,3,0.1,0.2,0.3,25.5\n1,4,5,6,0.4,0.5,0.6,25.6\n", &Default::default())
                .unwrap();
        assert_eq!(r.gyro, Some(vec![[0.1, 0.2, 0.3], [0.4, 0.5, 0.6]]));
        assert_eq!(r.temp_c, Some(vec![25.5, 25.6]));
        let o = ReadOptions { no_gyro: true, ..Default::default() };
        assert!(read("t,ax,ay,az,gx,gy,gz\n0,1,2,3,4,5,6\n1,1,2,3,4,5,6\n", &o).unwrap().gyro.is_none());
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
        assert_eq!(r.gyro.as_ref().map(Vec::len), Some(2));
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
    fn an_empty_tab_separated_field_is_never_read_as_the_next_one() {
        let o = ReadOptions { rate_hz: Some(10.0), skip_bad_lines: true, ..Default::default() };
        // z is empty on the second row; the next column's 4 must not become z.
        let r = read("t\tax\tay\taz\tother\n0\t1\t2\t3\t9\n1\t1\t2\t\t4\n2\t1\t2\t3\t9\n", &o).unwrap();
        assert_eq!(r.acc, vec![[1.0, 2.0, 3.0], [1.0, 2.0, 3.0]]);
        let r = read("t\tax\tay\taz\n0\t1\t2\t3\n1\t1\t\t3\n", &o).unwrap();
        assert_eq!(r.acc.len(), 1);
        // Spaces around tab-separated numbers are still padding.
        let r = read("t\tax\tay\taz\n0\t 1 \t2\t3\n", &o).unwrap();
        assert_eq!(r.acc, vec![[1.0, 2.0, 3.0]]);
    }

    #[test]
    fn empty_fields_keep_their_columns() {
        let o = ReadOptions { acc_cols: Some([1, 2, 3]), rate_hz: Some(10.0), ..Default::default() };
        let r = read("7,1,2,3\n,4,5,6\n", &o).unwrap();
        assert_eq!(r.acc[1], [4.0, 5.0, 6.0]);
    }

    #[test]
    fn semicolons_with_decimal_commas() {
        let r = read("t;ax;ay;az\n0,00;9,81;0,5;-0,25\n0,01;9,80;0,4;-0,3\n", &Default::default()).unwrap();
        assert_eq!(r.acc[0], [9.81, 0.5, -0.25]);
        assert!((r.rate_hz - 100.0).abs() < 1e-9);
        // Without a header too.
        let r = read("0,00;9,81;0,5;-0,25\n0,01;9,80;0,4;-0,3\n", &Default::default()).unwrap();
        assert_eq!(r.acc[1], [9.80, 0.4, -0.3]);
    }

    #[test]
    fn unknown_axis_names_are_chosen_by_position_and_said() {
        let r = read("time,temp,a1,a2,a3\n0,25,1,2,9\n1,25,1,2,9.1\n", &Default::default()).unwrap();
        assert_eq!(r.acc[0], [1.0, 2.0, 9.0]);
        assert_eq!(r.temp_c, Some(vec![25.0, 25.0]));
        let said = r.notices.first().cloned().unwrap_or_default();
        assert!(said.contains("x = 'a1' (column 3)") && said.contains("time = 'time'"), "{said}");
    }

    #[test]
    fn explicit_acc_columns_keep_the_time_column() {
        let o = ReadOptions { acc_cols: Some([2, 3, 4]), ..Default::default() };
        let r = read("time,temp,a1,a2,a3\n0,25,1,2,9\n0.5,25,1,2,9.1\n", &o).unwrap();
        assert_eq!(r.acc[1], [1.0, 2.0, 9.1]);
        assert!((r.rate_hz - 2.0).abs() < 1e-12, "{}", r.rate_hz);
    }

    #[test]
    fn the_fast_path_agrees_with_the_plain_one_on_odd_rows() {
        let text = "t,ax,ay,az\n0,1,2,3\n0.1,\"4\",5 , 6\r\n0.2, +7,8e0,.9\n0.3,1.,2,3\n# note\n\n0.4,1,2,3,extra\n";
        let fast = read_recording_from_engine(text.as_bytes(), "m", &Default::default(), &Engine::default()).unwrap();
        let slow = read_recording_from_engine(text.as_bytes(), "m", &Default::default(), &Engine::reference()).unwrap();
        assert_eq!(fast, slow);
        assert_eq!(fast.acc[1], [4.0, 5.0, 6.0]);
        assert_eq!(fast.acc[2], [7.0, 8.0, 0.9]);
    }

    #[test]
    fn rows_that_find_their_own_end_read_as_on_the_plain_path() {
        // Each text starts with rows the line-free path takes, then a row that tests where
        // it must stop: at the newline, never in the next line.
        let good = "0,1,2,3\n0.01,1.5,-2.5,3.25\n";
        let tails = [
            "0.02,1,2,3\r\n0.03,1,2,3\r\r\n",
            "0.02,1,2,3 \t\n0.03,1,2, 3\n",
            "0.02,1,2,3,4,5\n0.03,1,2,3,\n",
            "0.02,1,2\n3,4,5,6\n",
            "0.02,1,2,\n3,4,5,6\n",
            "0.02,1,2,3",
            "0.02,1,2,3,",
            "0.02,1,2,3\n\n# c\n0.03,4,5,6\n",
            "0.02,1,2,3x\n0.03,1,2,3\n",
            "0.02,1,2,inf\n0.03,1,2,1e999\n",
            "0.02,1,2,3\r0.03\n",
        ];
        let ws_good = "0 1 2 3\n 0.01  1.5e0 -2.5 3.25\n";
        let ws_tails = [
            "0.02 1 2\n3 4 5 6\n",
            "0.02 1 2 3 4\n",
            "0.02 1 2 3  \r\n0.03\t1 2 3\n",
            "0.02 1 2 3",
            "0.02 1 2\r\n3 4 5 6\n",
        ];
        // Full-precision rows first: the fields are then tracked as long.
        let long = "0,0.06581494042221533,-0.18694549706722904,9.8524134944936\n0.01,1.5,-2.5,3.25\n";
        let texts = tails
            .iter()
            .flat_map(|t| [format!("t,ax,ay,az\n{good}{t}"), format!("t,ax,ay,az\n{long}{t}")])
            .chain(ws_tails.iter().map(|t| format!("{ws_good}{t}")));
        for text in texts {
            for skip in [false, true] {
                let o = ReadOptions { skip_bad_lines: skip, ..Default::default() };
                same_on_both_paths(&text, &o, &format!("{text:?} (skip {skip})"));
            }
        }
    }

    #[test]
    fn decimals_that_change_from_row_to_row_read_as_on_the_plain_path() {
        // A field's decimals are read as a word of the last row's count: rows with more,
        // fewer, none, eight or more, an exponent right after them, a point after them.
        let fields = [
            "0.125",
            "0.25",
            "0.1255",
            "0.12551",
            "3.1250000",
            "3.12500001",
            "2.5e1",
            "2.55e-1",
            "7",
            "7.",
            "1.5.5",
            "0.1234567",
            "-0.1234567",
            "+0.12345678",
            "0.1234567e2",
            "0.12x",
            "0.123 ",
        ];
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        use rand::{Rng, SeedableRng};
        for delim in [",", " "] {
            let mut text = String::from(if delim == "," { "t,ax,ay,az\n" } else { "" });
            for i in 0..3000 {
                let f: Vec<&str> = (0..3).map(|_| fields[rng.random_range(0..fields.len())]).collect();
                text.push_str(&format!("{}.{:03}{delim}{}\n", i / 1000, i % 1000, f.join(delim)));
            }
            for text in [text.clone(), text.trim_end().to_string()] {
                let o = ReadOptions { skip_bad_lines: true, ..Default::default() };
                same_on_both_paths(&text, &o, &format!("delimiter {delim:?}"));
            }
        }
    }

    #[test]
    fn long_and_short_fields_in_turn_read_as_on_the_plain_path() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        // A chunk whose first row has full-precision fields reads a field after a long one
        // straight with fast-float2: every kind of field must still read as the plain path
        // reads it.
        let odd = ["+7", "1.", ".5", "+.5", "-0", "1e5", "1.e5", "2.5e-3", " 3.25 ", "1e", "inf", "0x1", "1.5.2", ""];
        for delim in [",", " ", "\t", ";"] {
            let mut text = format!(
                "t{delim}ax{delim}ay{delim}az\n0{delim}0.06581494042221533{delim}-0.18694549706722904{delim}9.8524134944936\n"
            );
            for i in 1..400 {
                let fields: Vec<String> = (0..3)
                    .map(|_| match rng.random_range(0..3) {
                        0 => format!("{}", rng.random_range(-20.0..20.0f64)),
                        1 => format!("{:.4}", rng.random_range(-20.0..20.0f64)),
                        _ => odd[rng.random_range(0..odd.len())].to_string(),
                    })
                    .map(|f| if delim == ";" { f.replace('.', ",") } else { f })
                    .filter(|f| !(f.trim().is_empty() && delim == " "))
                    .collect();
                text.push_str(&format!("{i}{delim}{}\n", fields.join(delim)));
            }
            let o = ReadOptions { skip_bad_lines: true, ..Default::default() };
            let fast = read_recording_from_engine(text.as_bytes(), "m", &o, &Engine::default()).unwrap();
            let slow = read_recording_from_engine(text.as_bytes(), "m", &o, &Engine::reference()).unwrap();
            assert_eq!(fast, slow, "delimiter {delim:?}");
            assert!(fast.len() > 50, "{}", fast.len());
        }
    }

    #[test]
    fn binary_files_are_named() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("x.bag");
        std::fs::write(&p, b"#ROSBAG V2.0\n\0\0\0").unwrap();
        let e = read_recording(&p, &Default::default()).unwrap_err().to_string();
        assert!(e.contains("ROS 1 bag") && e.contains("cut short"), "{e}");
        std::fs::write(&p, b"#ROSBAG V1.2\n").unwrap();
        let e = read_recording(&p, &Default::default()).unwrap_err().to_string();
        assert!(e.contains("not ROS bag format 2.0"), "{e}");
        std::fs::write(&p, b"PK\x03\x04zip").unwrap();
        let e = read_recording(&p, &Default::default()).unwrap_err().to_string();
        assert!(e.contains("zip archive"), "{e}");
    }

    #[test]
    fn gzip_is_read_through() {
        use std::io::Write;
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("r.csv.gz");
        let mut z = flate2::write::GzEncoder::new(std::fs::File::create(&p).unwrap(), flate2::Compression::fast());
        z.write_all(b"t,ax,ay,az\n0,1,2,3\n1,4,5,6\n").unwrap();
        z.finish().unwrap();
        let r = read_recording(&p, &Default::default()).unwrap();
        assert_eq!(r.acc, vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]);
        assert!(r.notices[0].contains("gzip"), "{:?}", r.notices);
    }
}
