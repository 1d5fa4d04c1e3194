//! The block reader: the buffer, the header phase, then every block parsed on the pool.

use super::*;
use reading::{ReadingInputs, build_reading, check_physics};

/// The streamed path's running state.
pub(super) struct StreamState<'s, 'a> {
    pub(super) sink: &'s mut RowSink<'a>,
    /// Every `stride`-th reading, for the units guess.
    pub(super) sample: Vec<[f64; 3]>,
    pub(super) stride: usize,
    pub(super) rows: usize,
    /// The factor the units decided on (to m/s²; 1 when none).
    pub(super) acc_factor: f64,
}

/// Gathers the data of every block.
pub(super) struct DataState {
    pub(super) plan: Plan,
    pub(super) cols: Columns,
    pub(super) bad_count: usize,
    /// Rows left out for a missing value.
    pub(super) missing: usize,
    pub(super) first_bad: Option<Bad>,
    /// Whether the first block has sized the columns.
    pub(super) sized: bool,
}

/// Fill `buf` from `filled` on until it is full or the input ends: the bytes in it and
/// whether the input ended.
pub(super) fn fill(reader: &mut impl Read, buf: &mut [u8], mut filled: usize) -> std::io::Result<(usize, bool)> {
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
pub(super) fn pieces<'a>(region: &'a [u8], engine: &Engine) -> (Vec<&'a [u8]>, Vec<usize>) {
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
pub(super) fn parse_pieces(
    pieces: &[&[u8]],
    lens: &[usize],
    plan: &Plan,
    cols: &mut Columns,
    skip: bool,
) -> Vec<Chunk> {
    cols.room(&plan.layout, lens.iter().sum());
    let shares = cols.shares(lens);
    use rayon::prelude::*;
    match pieces {
        [one] => shares.into_iter().map(|share| parse_chunk(one, plan, skip, share)).collect(),
        _ => pieces.par_iter().zip(shares).map(|(p, share)| parse_chunk(p, plan, skip, share)).collect(),
    }
}

/// The block-reading driver shared by every entry point.
pub(super) fn read_with<R: Read + Send>(
    reader: R,
    name: &str,
    options: &ReadOptions,
    engine: &Engine,
    size_hint: Option<u64>,
) -> Result<Recording, ReadError> {
    read_with_sink(reader, name, options, engine, size_hint, None)
}

/// [`read_with`], or with `stream` the rows of each block handed over and none kept.
pub(super) fn read_with_sink<R: Read + Send>(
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
        declared_mag_units: None,
        declared_acc_units: None,
        xsens: false,
        stf: false,
        mag_only: false,
        declared_time_unit: None,
        comment_header: None,
        comment_headers: 0,
        evidence: Evidence::default(),
        time_guess: None,
        guesses: Vec::new(),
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
                HeaderStep::More => pos = (end + 1).min(region_end),
                HeaderStep::Layout { layout, delim, data: is_data } => {
                    if is_data {
                        line_no -= 1;
                    } else {
                        // A last line with no newline ends at the end of the region.
                        pos = (end + 1).min(region_end);
                    }
                    if stream.is_some() && header.stf {
                        return Err(ReadError::NotStreamed {
                            path: name.into(),
                            message: "an MT Manager export's SampleTimeFine clock is unwrapped whole".into(),
                        });
                    }
                    let mut layout = layout;
                    if let Some((col, factor)) = layout.time.as_mut() {
                        let stated = match (options.time_unit, &header.evidence.time_unit, header.declared_time_unit) {
                            (Some(f), _, _) => Some((f, "the unit given (--time-unit)".to_string())),
                            (None, Some(t), _) => Some(t.clone()),
                            (None, None, Some(f)) => Some((f, "the file's comment line".to_string())),
                            _ => None,
                        };
                        match stated {
                            Some((f, why)) => {
                                *factor = f;
                                header.evidence.time_unit = Some((f, why));
                            }
                            None => {
                                let values = sniff_column(&buf[pos..region_end], delim, *col, SNIFF_ROWS);
                                let choice = decide(&values, *col)
                                    .map_err(|m| ReadError::File { path: name.into(), message: m })?;
                                *factor = choice.factor;
                                header.guess(format!("{name}: {}", choice.notice));
                                header.time_guess = Some(choice.evidence);
                            }
                        }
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
    let mut rec = Recording { notices: std::mem::take(&mut header.notices), ..Default::default() };
    let mut guesses = std::mem::take(&mut header.guesses);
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
    let (Columns { acc, gyro, mut temp, mag, .. }, mut times, mut stats) = d.cols.into_filled();
    rec.acc = acc;
    if layout.mag.is_some() {
        rec.mag = Some(mag);
    }
    // The gyroscope's units (its samples too, which the streamed path has handed over).
    if layout.gyro.is_some() {
        rec.gyro = Some(gyro);
        let stated = header.evidence.gyro_units.as_ref().map(|g| g.0);
        rec.gyro_units = options.gyro_units.or(stated).or(header.declared_gyro_units);
        if let (None, None, Some(u)) = (options.gyro_units, stated, header.declared_gyro_units) {
            rec.notices.push(format!("{name}: gyroscope in {}, as the file's comment line says", u.label()));
        }
    }
    if layout.gyro.is_some() && header.xsens && rec.gyro_units.is_none() {
        rec.gyro_units = Some(GyroUnits::Rad);
        let said = format!(
            "{name}: rate of turn taken in rad/s, the unit MT Manager exports (give --gyro-units deg if it was exported in °/s)"
        );
        guesses.push(said.clone());
        rec.notices.push(said);
    }
    if header.mag_only && stream.is_some() {
        return Err(ReadError::File {
            path: name.into(),
            message: "a file with a magnetometer and no accelerometer cannot be read as a stream: calibrate it with plumb calibrate".into(),
        });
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
        let rows = st.rows;
        st.acc_factor = finish_reading(&mut rec, &header, &layout, d.plan.delim, options, rows, guesses)?;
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
    // A magnetometer alone needs no time: with none and no rate, its samples are numbered.
    let numbered = header.mag_only && layout.time.is_none() && options.rate_hz.is_none() && header.meta_rate.is_none();
    let numbering;
    let options = if numbered {
        rec.notices.push(format!(
            "{name}: no time column: the magnetometer's samples are numbered (1 per second); a magnetometer-only calibration needs no time"
        ));
        numbering = ReadOptions { rate_hz: Some(1.0), ..options.clone() };
        &numbering
    } else {
        options
    };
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
    let rows = rec.acc.len();
    if header.mag_only {
        let (delim, header, layout) = (d.plan.delim, &header, &layout);
        let inputs = ReadingInputs { name, header, layout, delim, options, rows, acc_units: None, numbered, guesses };
        finish_mag_only(&mut rec, inputs);
        return Ok(rec);
    }
    finish_mag_units(&mut rec, &header, options);
    finish_reading(&mut rec, &header, &layout, d.plan.delim, options, rows, guesses)?;
    Ok(rec)
}

/// The accelerometer's unit (converting the samples), physics on the values as read, and
/// the reading; returns the factor the samples were multiplied by. One pass finds where the
/// IMU was stillest, for both the unit's guess and the check.
fn finish_reading(
    rec: &mut Recording,
    header: &HeaderState,
    layout: &Layout,
    delim: Delimiter,
    options: &ReadOptions,
    rows: usize,
    mut guesses: Vec<String>,
) -> Result<f64, ReadError> {
    let name = header.name.as_str();
    let rest = at_rest_norms(&rec.acc, rec.gyro.as_deref());
    let acc_units = finish_units(rec, options, declared_acc(header), rest.map(|r| r.0), name)?;
    guesses.extend(acc_units.guess.clone());
    let inputs = ReadingInputs {
        name,
        header,
        layout,
        delim,
        options,
        rows,
        acc_units: Some(&acc_units),
        numbered: false,
        guesses,
    };
    let reading = Box::new(build_reading(inputs, rec));
    if let Err(message) = check_physics(rest, acc_units.units, !acc_units.guessed, name, options) {
        return Err(ReadError::Refused { path: name.into(), message, reading });
    }
    rec.reading = Some(reading);
    Ok(acc_units.factor)
}

/// The magnetometer's unit: the flag, else the header's (else decided where it is calibrated,
/// from the field's radius).
fn finish_mag_units(rec: &mut Recording, header: &HeaderState, options: &ReadOptions) {
    if rec.mag.is_some() {
        rec.mag_units =
            options.mag_units.or(header.evidence.mag_units.as_ref().map(|u| u.0)).or(header.declared_mag_units);
    }
}

/// A file with a magnetometer and no accelerometer: the triad read into `acc` moves to `mag`,
/// and the reading says so (no accelerometer unit, no physics check of gravity).
fn finish_mag_only(rec: &mut Recording, inputs: ReadingInputs) {
    rec.mag = Some(std::mem::take(&mut rec.acc));
    finish_mag_units(rec, inputs.header, inputs.options);
    rec.notices.push(format!(
        "{}: a magnetometer alone (no accelerometer, no gyroscope): {} samples",
        inputs.name, inputs.rows
    ));
    rec.reading = Some(Box::new(build_reading(inputs, rec)));
}

/// The accelerometer's unit as the file states it: its header, else its comment line.
fn declared_acc(header: &HeaderState) -> Option<(Units, String)> {
    if let Some((u, names)) = &header.evidence.acc_units {
        return Some((*u, format!("the header {names}")));
    }
    header.declared_acc_units.map(|u| (u, "the file's comment line".to_string()))
}

/// Fill NaNs with the nearest earlier value (the first valid one before it); returns how
/// many were missing (all of them when there is no value at all).
pub(super) fn hold_missing(v: &mut [f64]) -> usize {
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
