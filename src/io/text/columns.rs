//! The columns a read fills: each block's rows parsed straight into their share.

use super::*;

/// Number of channel slots in a row: time, acc x y z, gyro x y z, temperature, mag x y z.
pub(super) const N_SLOTS: usize = 11;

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
pub(super) struct Columns {
    /// Times of rows `time_from..`, s, as parsed.
    pub(super) times: Vec<f64>,
    pub(super) time_from: usize,
    /// Times of rows `..time_from` (when `ticking`).
    pub(super) kept: Times,
    /// Whether the times are stored block by block into `kept`.
    pub(super) ticking: bool,
    /// From this many rows on the times are `ticking`.
    pub(super) ticks_from: usize,
    /// The time checks' figures of every row's time, gathered by the pieces that parse them.
    pub(super) stats: TimeStats,
    /// Whether this block's pieces store their times straight into `kept`'s room as ticks.
    pub(super) ticked: bool,
    /// Rows the whole input is expected to have (0: not known).
    pub(super) whole_rows: usize,
    pub(super) acc: Vec<[f64; 3]>,
    pub(super) gyro: Vec<[f64; 3]>,
    pub(super) temp: Vec<f64>,
    pub(super) mag: Vec<[f64; 3]>,
    pub(super) rows: usize,
}

/// One piece's share of the room after the filled rows (an absent column: empty).
pub(super) struct ColumnsMut<'a> {
    pub(super) times: &'a mut [f64],
    /// With `code`: the same rows' times as ticks, in the time line's room.
    pub(super) ticks: &'a mut [u32],
    pub(super) code: Option<TickCode>,
    /// Whether every tick written is exact.
    pub(super) exact: bool,
    /// The time checks' figures of the rows written.
    pub(super) stats: TimeStats,
    pub(super) acc: &'a mut [[f64; 3]],
    pub(super) gyro: &'a mut [[f64; 3]],
    pub(super) temp: &'a mut [f64],
    pub(super) mag: &'a mut [[f64; 3]],
    /// Rows written.
    pub(super) n: usize,
}

impl ColumnsMut<'_> {
    #[inline]
    pub(super) fn put(&mut self, layout: &Layout, row: &[f64; N_SLOTS]) {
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
        if layout.mag.is_some() {
            self.mag[n] = [row[8], row[9], row[10]];
        }
        self.n += 1;
    }
}

/// `v` as `len` values, its first `rows` kept and the rest zeroed room
/// ([`zeroed_room`]: no page of it touched), when the column is `present`.
pub(super) fn grow<T: Copy>(v: &mut Vec<T>, present: bool, len: usize, rows: usize, zero: T) {
    if present {
        *v = zeroed_room(&v[..rows], len, zero);
    }
}

impl Columns {
    /// Room for at least `more` rows after the filled ones (growing at least twofold).
    pub(super) fn room(&mut self, layout: &Layout, more: usize) {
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
    pub(super) fn expect(&mut self, layout: &Layout, rows: usize) {
        self.whole_rows = rows;
        self.ticking = rows >= self.ticks_from;
        if self.ticking {
            self.room_for_samples(layout, rows.saturating_sub(self.rows));
        } else {
            self.room(layout, rows.saturating_sub(self.rows));
        }
    }

    pub(super) fn room_for_samples(&mut self, layout: &Layout, more: usize) {
        let want = self.rows + more;
        if self.acc.len() >= want {
            return;
        }
        let len = if self.acc.is_empty() { want } else { want.max(2 * self.acc.len()) };
        let rows = self.rows;
        grow(&mut self.acc, true, len, rows, [0.0; 3]);
        grow(&mut self.gyro, layout.gyro.is_some(), len, rows, [0.0; 3]);
        grow(&mut self.temp, layout.temp.is_some(), len, rows, 0.0);
        grow(&mut self.mag, layout.mag.is_some(), len, rows, [0.0; 3]);
    }

    /// The room after the filled rows, cut into consecutive shares of `lens` rows.
    pub(super) fn shares(&mut self, lens: &[usize]) -> Vec<ColumnsMut<'_>> {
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
        let mag = cut(&mut self.mag, from, lens);
        times
            .into_iter()
            .zip(ticks)
            .zip(acc.into_iter().zip(gyro.into_iter().zip(temp.into_iter().zip(mag))))
            .map(|((times, ticks), (acc, (gyro, (temp, mag))))| ColumnsMut {
                times,
                ticks,
                code,
                exact: true,
                stats: TimeStats::default(),
                acc,
                gyro,
                temp,
                mag,
                n: 0,
            })
            .collect()
    }

    /// Move `count` rows from `from` to the filled end (a piece whose share the lines it
    /// left out did not fill) and count them as filled.
    pub(super) fn settle(&mut self, from: usize, count: usize) {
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
            shift(&mut self.mag, from, count, to);
        }
        self.rows += count;
    }

    /// The filled rows of a column (none when it is absent).
    pub(super) fn filled<T>(v: &[T], rows: usize) -> &[T] {
        v.get(..rows).unwrap_or(&[])
    }

    /// The times parsed so far, s (the streamed path, which stores none).
    pub(super) fn parsed_times(&self) -> &[f64] {
        Self::filled(&self.times, self.rows - self.time_from)
    }

    /// A block's rows are in: when `ticking` (or the line has just grown long enough to),
    /// their times are stored into `kept` (its room for the whole input taken with the
    /// first store, once it is known whether they are ticks); a short line stays one
    /// column. When the pieces wrote the block's ticks already (`ticked`) and every one is
    /// `exact`, they are only taken; else the block's times are stored from their `f64`s,
    /// which refines the tick or turns the line into seconds.
    pub(super) fn keep_times(&mut self, exact: bool) {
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
    pub(super) fn into_filled(mut self) -> (Self, Times, TimeStats) {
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
        for v in [&mut self.acc, &mut self.gyro, &mut self.mag] {
            v.truncate(rows);
            v.shrink_to_fit();
        }
        (self, times, stats)
    }
}
