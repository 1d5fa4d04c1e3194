//! The fast row parser: a block split at line boundaries into pieces, each parsed into its
//! share of the columns; a row the fast path does not take goes through the plain tokenizer.

use super::*;

/// Lines in `bytes` (a last line without its newline counts).
pub(super) fn count_lines(bytes: &[u8]) -> usize {
    memchr::memchr_iter(b'\n', bytes).count() + usize::from(bytes.last().is_some_and(|&b| b != b'\n'))
}

/// A bad data line: its 1-based number, 1-based column and message.
pub(super) struct Bad {
    pub(super) line: usize,
    pub(super) column: usize,
    pub(super) message: String,
}

/// The data rows' plan: layout, delimiter and the (column, slot) pairs.
pub(super) struct Plan {
    pub(super) layout: Layout,
    pub(super) delim: Delimiter,
    pub(super) wanted: Vec<(usize, usize)>,
    pub(super) fast: bool,
    pub(super) time_scale: f64,
    /// An empty or NaN field is a missing value (MT Manager exports), not a bad line.
    pub(super) missing_ok: bool,
    /// The wanted fields are the row's first ones (and `fast`): a row can find its own
    /// end ([`fast_line`]).
    pub(super) dense: bool,
}

/// Powers of ten exactly representable as f64.
pub(super) const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20,
    1e21, 1e22,
];

/// Powers of ten up to 10⁷, for [`hinted_digits`].
pub(super) const TENS: [u64; 8] = [1, 10, 100, 1_000, 10_000, 100_000, 1_000_000, 10_000_000];

/// The value of the `k` (1 to 7) decimal digits at `i` when exactly `k` digits stand there
/// (the next byte is not one), read as one 8-byte word: what the digit loop would give.
/// `k` is the count the same field had on the last row, so where the rows keep it (most
/// sensors print a fixed number of decimals) the word is checked, not the digits counted.
#[inline(always)]
pub(super) fn hinted_digits(b: &[u8], i: usize, k: u8) -> Option<u64> {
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
pub(super) fn parse_prefix(b: &[u8], hint: &mut u8) -> Option<(f64, usize)> {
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
pub(super) fn parse_prefix_out_of_line(b: &[u8], hint: &mut u8) -> Option<(f64, usize)> {
    parse_prefix(b, hint)
}

/// What [`parse_prefix`] leaves to `fast-float2` (kept out of line, so that the exact
/// path stays small enough to inline into the row loops).
#[cold]
#[inline(never)]
pub(super) fn parse_other(b: &[u8]) -> Option<(f64, usize)> {
    parse_finite(b)
}

/// A finite number at the start of `b` by `fast-float2` (an infinite or NaN one is left
/// to the plain tokenizer, which names it).
pub(super) fn parse_finite(b: &[u8]) -> Option<(f64, usize)> {
    fast_float2::parse_partial::<f64, _>(b).ok().filter(|(v, _)| v.is_finite())
}

/// The fast path of one data row: every wanted field a plain finite number where it
/// stands; `false` sends the row to [`slow_row`].
#[inline]
pub(super) fn fast_row(line: &[u8], plan: &Plan, row: &mut [f64; N_SLOTS], hints: &mut [u8; N_SLOTS]) -> bool {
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
pub(super) fn fast_line(
    rest: &[u8],
    plan: &Plan,
    row: &mut [f64; N_SLOTS],
    hints: &mut [u8; N_SLOTS],
) -> Option<usize> {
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
pub(super) const LONG_FIELD: usize = 17;

/// [`fast_row`] for rows with long fields: `long` has a bit per wanted field, set when
/// that field of the last row was long (at least [`LONG_FIELD`] bytes), and such a field
/// goes to `fast-float2` at once instead of being scanned for the exact path first. Both
/// give the correctly rounded value and take the same bytes, so the bits only save time.
/// With `LINE`, the row finds its own end, as [`fast_line`] does.
#[inline(never)]
pub(super) fn fast_row_long<const LINE: bool>(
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
pub(super) fn fast_row_in<const WS: bool, const LINE: bool>(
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
pub(super) fn slow_row(
    line: &[u8],
    plan: &Plan,
    ranges: &mut Vec<(usize, usize)>,
) -> Result<[f64; N_SLOTS], (usize, String)> {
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
pub(super) struct Chunk {
    /// Rows written to its share.
    pub(super) rows: usize,
    /// Lines in the chunk (all of them, also after a stop).
    pub(super) lines: usize,
    pub(super) bad_count: usize,
    /// First bad line, its number relative to the chunk (1-based).
    pub(super) first_bad: Option<Bad>,
    /// Rows left out for a missing value.
    pub(super) missing: usize,
    /// The time checks' figures of its rows.
    pub(super) stats: TimeStats,
    /// Whether all its ticks (when it wrote ticks) are exact.
    pub(super) exact: bool,
}

pub(super) fn too_long_message() -> String {
    format!("line is longer than {} KiB: is this a text recording?", MAX_LINE_BYTES / 1024)
}

/// Parse complete data lines into `cols` (room for one row per line); stops at the first
/// bad one unless `skip_bad`.
pub(super) fn parse_chunk(bytes: &[u8], plan: &Plan, skip_bad: bool, mut cols: ColumnsMut) -> Chunk {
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
pub(super) fn missing_required(layout: &Layout, row: &Result<[f64; N_SLOTS], (usize, String)>) -> bool {
    let Ok(row) = row else { return false };
    (layout.time.is_some() && row[0].is_nan())
        || row[1..4].iter().any(|v| v.is_nan())
        || (layout.gyro.is_some() && row[4..7].iter().any(|v| v.is_nan()))
}

/// Split `bytes` (complete lines) into at most `parts` pieces at line boundaries.
pub(super) fn split_at_lines(bytes: &[u8], parts: usize) -> Vec<&[u8]> {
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
