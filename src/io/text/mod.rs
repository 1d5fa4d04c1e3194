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
mod columns;
mod header;
mod read;
mod reading;
mod roles;
mod rows;
#[cfg(test)]
mod tests;
mod timeline;
mod timeunit;
mod tokenize;
mod units;

pub use super::read_error::ReadError;
use columns::*;
use header::*;
use read::*;
pub use reading::at_rest_norms;
use roles::*;
pub use roles::{Layout, header_states_time_unit, layout_from_header};
use rows::*;
use timeline::*;
use timeunit::*;
pub use timeunit::{PLAUSIBLE_RATE_HZ, USUAL_RATE_HZ, time_unit_from_values, time_unit_name};
use tokenize::*;
pub use tokenize::{Delimiter, parse_number, split_fields};
use units::*;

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
    /// 0-based x, y, z magnetometer columns (override detection).
    pub mag_cols: Option<[usize; 3]>,
    /// Do not read a magnetometer even when the file has one.
    pub no_mag: bool,
    /// Units of the magnetometer values, when known (else stated by the header or guessed
    /// from the field's radius where it is calibrated).
    pub mag_units: Option<crate::calib::mag::MagUnits>,
    /// Units of the gyroscope values, when known.
    pub gyro_units: Option<GyroUnits>,
    /// Sample rate, Hz: used when there is no time column or the timestamps go backwards.
    pub rate_hz: Option<f64>,
    /// The time column's factor to seconds (1e-3 for ms, …), overriding the header and the
    /// rate it gives.
    pub time_unit: Option<f64>,
    /// The file has no time column, whatever its first column looks like: use `rate_hz`.
    pub no_time: bool,
    /// Units of the values; `None` guesses from the magnitude of the readings.
    pub units: Option<Units>,
    /// Converts raw counts to m/s² at read time.
    pub counts_per_g: Option<f64>,
    /// Skip and count bad data lines instead of stopping at the first.
    pub skip_bad_lines: bool,
    /// Read the file as it is even where physics contradicts the reading (the accelerometer
    /// does not read gravity at rest, the roles look swapped).
    pub skip_plausibility: bool,
    /// The IMU topic of a ROS bag (`None`: the only one there is).
    pub topic: Option<String>,
    /// The sensor_msgs/MagneticField topic of a ROS bag (`None`: the only one there is, if any).
    pub mag_topic: Option<String>,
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
    let topics = super::bag::BagTopics {
        imu: options.topic.as_deref(),
        mag: options.mag_topic.as_deref(),
        no_mag: options.no_mag,
    };
    if magic.starts_with(b"\x89MCAP") {
        return super::bag::read_mcap(path, topics);
    }
    if magic.starts_with(b"#ROSBAG") {
        return super::bag::read_ros1(path, topics);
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

/// What a binary file is, from its first bytes, when it is not text: named, with what to
/// do (gzip and bags are read, so they are not here).
fn binary_kind(magic: &[u8]) -> Option<String> {
    let known: [(&[u8], &str); 14] = [
        (
            b"PK\x03\x04",
            "a zip archive (or an .xlsx workbook): unpack it and give the recording inside, or save the sheet as CSV",
        ),
        (b"\x89HDF\r\n\x1a\n", "an HDF5 file: export the samples as text (h5py or MATLAB can write CSV)"),
        (
            b"MATLAB 7.3",
            "a MATLAB v7.3 MAT-file (HDF5 inside): export it as text, e.g. writematrix(data, 'rec.csv') in MATLAB, or read it with h5py and write CSV",
        ),
        (b"MATLAB ", "a binary MATLAB MAT-file: export it as text, e.g. writematrix(data, 'rec.csv'), or save -ascii"),
        (b"\x7fELF", "an executable program (ELF), not a recording"),
        (b"MZ", "a Windows program or library, not a recording"),
        (b"\x89PNG\r\n\x1a\n", "a PNG image, not a recording"),
        (b"\xff\xd8\xff", "a JPEG image, not a recording"),
        (b"%PDF", "a PDF document, not a recording"),
        (b"BZh", "a bzip2 file: unpack it (bunzip2) first"),
        (b"\xfd7zXZ\x00", "an xz file: unpack it (unxz) first"),
        (b"\x28\xb5\x2f\xfd", "a zstd file: unpack it (unzstd) first"),
        (b"SQLite format 3\x00", "an SQLite database: export the table as CSV"),
        (b"\xd0\xcf\x11\xe0", "an old Office file (.xls): save the sheet as CSV"),
    ];
    if let Some((_, what)) = known.iter().find(|(m, _)| magic.starts_with(m)) {
        return Some(format!("this is {what}"));
    }
    if magic.starts_with(b"\xff\xfe") || magic.starts_with(b"\xfe\xff") {
        return Some("this is UTF-16 text: save it as UTF-8 (or plain ASCII) text".into());
    }
    // gzip (read through) has NULs in its header.
    (magic.contains(&0) && !magic.starts_with(&[0x1f, 0x8b]))
        .then(|| "this is a binary file, not text: export the samples as CSV".to_string())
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

/// imu_tk's layout: the accelerometer in `acc`, read with `options`, and the gyroscope in a
/// file of its own (`t x y z`, its values as they are, in `options.gyro_units`), matched by
/// time. The two files are read at once on the pool's threads (each parse splits its blocks
/// too: whichever finishes first lends its core to the other's pieces).
pub fn read_pair(acc: &Path, gyro: &Path, options: &ReadOptions) -> Result<Recording, ReadError> {
    let gyro_options = ReadOptions {
        units: Some(crate::calib::recording::Units::Raw),
        rate_hz: options.rate_hz,
        time_unit: options.time_unit,
        skip_bad_lines: options.skip_bad_lines,
        ..Default::default()
    };
    let (rec, g) = rayon::join(|| read_recording(acc, options), || read_recording(gyro, &gyro_options));
    let mut rec = rec?;
    attach_gyro(&mut rec, g?, &gyro.display().to_string(), options.gyro_units)?;
    Ok(rec)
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
    let shared = match_time_lines(
        rec,
        &gyro,
        name,
        Matched {
            what: "gyroscope",
            against: "the accelerometer's",
            outside: "turns outside it cannot calibrate the gyroscope",
            untimed: false,
            samples: gyro.len(),
        },
    )?;
    // The reading says where the gyroscope came from, with the other file's own guesses.
    if let (Some(r), Some(g)) = (rec.reading.as_deref_mut(), gyro.reading.as_deref()) {
        let columns = g.accelerometer.as_ref().and_then(|t| t.columns);
        let roles = g.accelerometer.as_ref().map(|t| t.evidence.split(';').next().unwrap_or("").to_string());
        r.gyroscope = Some(crate::calib::reading::TriadReading {
            columns,
            units: units.map(reading::gyro_units_word).unwrap_or("unstated").into(),
            evidence: format!(
                "the file {name} (--gyro), {}; unit from {}",
                roles.unwrap_or_default(),
                if units.is_some() {
                    "the unit given (--gyro-units)"
                } else {
                    "nothing: decided where it is used, with a notice"
                }
            ),
            guessed: units.is_none() || g.accelerometer.as_ref().is_some_and(|t| t.guessed),
        });
        r.notices.extend(g.notices.iter().cloned());
    }
    rec.gyro_times = if shared { None } else { Some(gyro.times) };
    rec.gyro = Some(gyro.acc);
    rec.gyro_units = units;
    Ok(())
}

/// A magnetometer's file read alone: its field columns (named `mx`, `mag_x`… or, with none
/// named, the file's three value columns), unconverted, as a recording whose `mag` holds them.
pub fn read_mag_file(path: &Path, options: &ReadOptions) -> Result<Recording, ReadError> {
    let o = ReadOptions {
        units: Some(Units::Raw),
        skip_plausibility: true,
        no_gyro: true,
        rate_hz: options.rate_hz,
        time_unit: options.time_unit,
        skip_bad_lines: options.skip_bad_lines,
        mag_units: options.mag_units,
        ..Default::default()
    };
    let mut m = read_recording(path, &o)?;
    // What the reader guessed of this file's columns is said of the magnetometer's (its
    // columns are not the accelerometer's, and no --acc-cols chooses them).
    let say = |n: &str| {
        n.replace("as x, y, z", "as the magnetometer's x, y, z")
            .replace(
                ", as --time-col/--acc-cols count; use them otherwise",
                "; give the file a header mx, my, mz otherwise",
            )
            .replace(", as --acc-cols counts; use it otherwise", "; give the file a header mx, my, mz otherwise")
    };
    m.notices = m.notices.iter().map(|n| say(n)).collect();
    if let Some(r) = m.reading.as_mut() {
        r.notices = r.notices.iter().map(|n| say(n)).collect();
    }
    if m.mag.is_none() {
        // `t x y z`: the value columns were read as the triad.
        m.mag = Some(std::mem::take(&mut m.acc));
        m.mag_units = options.mag_units;
    } else if !m.acc.is_empty() {
        m.acc.clear();
    }
    Ok(m)
}

/// Attach a magnetometer read from a file of its own to `rec`, matched by time (the same
/// time line when the times agree, else its own); a file without times must have as many
/// samples as `rec`.
pub fn attach_mag(
    rec: &mut Recording,
    mut mag: Recording,
    name: &str,
    units: Option<crate::calib::mag::MagUnits>,
) -> Result<(), ReadError> {
    let samples = mag.mag.take().unwrap_or_default();
    // Without a time column of its own, a file matches only sample for sample.
    let untimed = mag.reading.as_deref().is_some_and(|r| r.time.is_none());
    if untimed && samples.len() != rec.acc.len() {
        return Err(ReadError::File {
            path: name.into(),
            message: format!(
                "the magnetometer file has no time column and {} samples against the recording's {}: it can be matched only sample for sample (give it a time column)",
                samples.len(),
                rec.acc.len()
            ),
        });
    }
    let matched = Matched {
        what: "magnetometer",
        against: "the recording's",
        outside: "the still poses outside it cannot align the magnetometer",
        untimed,
        samples: samples.len(),
    };
    let shared = match_time_lines(rec, &mag, name, matched)?;
    let units = units.or(mag.mag_units);
    if let (Some(r), Some(g)) = (rec.reading.as_deref_mut(), mag.reading.as_deref()) {
        // A `t x y z` file's triad was read in the accelerometer's slots, unconverted: its unit
        // is the magnetometer's, not the counts those slots were read as.
        let mut t = g.magnetometer.clone().or_else(|| g.accelerometer.clone()).unwrap_or_default();
        t.units = units.map(|u| u.name()).unwrap_or("unstated").into();
        if g.magnetometer.is_none() {
            let roles = t.evidence.split("; unit from").next().unwrap_or("").to_string();
            let why = if units.is_some() {
                "the unit given (--mag-units)"
            } else {
                "nothing yet: guessed from the field's radius where it is calibrated, with a notice"
            };
            t.evidence = format!("{roles}; unit from {why}");
            t.guessed |= units.is_none();
        }
        t.evidence = format!("the file {name} (--mag), {}", t.evidence);
        r.magnetometer = Some(t);
        r.notices.extend(g.notices.iter().cloned());
    }
    rec.mag_times = if shared { None } else { Some(mag.times) };
    rec.mag_units = units;
    rec.mag = Some(samples);
    Ok(())
}

/// What a second file's time line is matched as.
struct Matched {
    /// The triad it holds, and the time line it is matched against, in words.
    what: &'static str,
    against: &'static str,
    /// What is lost outside the part of the recording it covers.
    outside: &'static str,
    /// It has no time column: it matches sample for sample (its length already checked).
    untimed: bool,
    /// Its samples.
    samples: usize,
}

/// Match the time line of `other` (a triad's own file, `name`) to `rec`'s: an error when they
/// do not overlap, a notice when it covers only part, and whether the two share a time line
/// (their times agree sample for sample), said in a notice.
fn match_time_lines(rec: &mut Recording, other: &Recording, name: &str, m: Matched) -> Result<bool, ReadError> {
    let shared = if m.untimed {
        true
    } else {
        let span = |t: &Times| (t.first().unwrap_or(0.0), t.last().unwrap_or(0.0));
        let (a0, a1) = span(&rec.times);
        let (g0, g1) = span(&other.times);
        let (what, against) = (m.what, m.against);
        if g1 < a0 || g0 > a1 {
            return Err(ReadError::File {
                path: name.into(),
                message: format!(
                    "the {what} file ({g0:.3}–{g1:.3} s) and {against} ({a0:.3}–{a1:.3} s) do not overlap in time: are they of the same recording?"
                ),
            });
        }
        let tol = 0.25 / rec.rate_hz.max(other.rate_hz).max(1e-9);
        if g0 > a0 + tol || g1 < a1 - tol {
            rec.notices.push(format!(
                "{name}: the {what} covers {g0:.3}–{g1:.3} s of {against} {a0:.3}–{a1:.3} s; {}",
                m.outside
            ));
        }
        other.times.close_to(&rec.times, tol)
    };
    rec.notices.push(format!(
        "{name}: {}, {} samples at {:.2} Hz{}",
        m.what,
        m.samples,
        other.rate_hz,
        if shared { format!(" on {} time line", m.against) } else { ", on its own time line".to_string() }
    ));
    Ok(shared)
}

/// Write a recording as `t,ax,ay,az` CSV, with `gx,gy,gz` when it has a gyroscope on its
/// time line (the form [`read_recording`] reads with no options), after a comment line
/// naming what wrote it and its units.
pub fn write_recording(path: &Path, rec: &Recording, by: &str, units: &str) -> std::io::Result<()> {
    use std::io::Write;
    let mut w = std::io::BufWriter::with_capacity(1 << 16, std::fs::File::create(path)?);
    let gyro = rec.gyro.as_ref().filter(|g| g.len() == rec.acc.len() && rec.gyro_times.is_none());
    let mag = rec.mag.as_ref().filter(|m| m.len() == rec.acc.len() && rec.mag_times.is_none());
    // The magnetometer's unit is in its header names (`mx[uT]`), which the reader takes.
    let mag_unit = rec.mag_units.map(|u| u.name()).unwrap_or("raw");
    let mag_head = if mag.is_some() { format!(",mx[{mag_unit}],my[{mag_unit}],mz[{mag_unit}]") } else { String::new() };
    let mag_said = if mag.is_some() { format!("; magnetic field in {mag_unit}") } else { String::new() };
    match (gyro, rec.gyro_units) {
        (Some(_), u) => {
            let gu = u.map(|u| u.label()).unwrap_or("unstated units");
            writeln!(w, "# {by}; acceleration in {units}; angular rate in {gu}{mag_said}; time in s")?;
            writeln!(w, "t,ax,ay,az,gx,gy,gz{mag_head}")?;
        }
        (None, _) => {
            writeln!(w, "# {by}; acceleration in {units}{mag_said}; time in s")?;
            writeln!(w, "t,ax,ay,az{mag_head}")?;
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
        if let Some(m) = mag.and_then(|m| m.get(i)) {
            let _ = write!(line, ",{},{},{}", m[0], m[1], m[2]);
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
