//! A recording's time line: its sample times, seconds, as the source gave them.
//!
//! Most time columns are printed with a fixed number of decimals (`0.00100`, `2.9840000e-02`),
//! so each time is a whole number of ticks of its last decimal. Such a line is kept as
//! ticks: one `u32` a sample, counted from the first time, instead of an `f64`, which halves
//! its memory (14 MB instead of 29 MB for an hour at 1 kHz). A tick count `m` of `10^-d` s
//! gives back its time as `m / 10^d`, one division of two exactly representable numbers,
//! which IEEE 754 rounds correctly: the same `f64` that the decimal text parses to.
//! Nothing is trusted to that argument alone: every time is checked, bit for bit, when it
//! is stored, and a time that would not come back exactly (more than nine decimals, a span
//! beyond 2³² ticks, a time before the first, −0, NaN) turns the whole line into `f64`
//! seconds, as exact as before. Every reader of a time gets the `f64` it was given.

use std::ops::Range;

/// Powers of ten for the tick sizes, 10⁰ … 10⁹ s⁻¹ (all exact in f64).
const PER_S: [f64; 10] = [1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9];
/// Tick counts are kept below 2⁵⁰ in size: each is an exact f64, and [`nearest`] gives
/// whole numbers there.
const MAX_TICKS: i64 = 1 << 50;
/// Slices are checked and stored in pieces this long, on every core when there are two
/// or more.
const PIECE: usize = 1 << 14;

/// Sample times, seconds, in order of the samples (not necessarily increasing: the
/// readers check that).
#[derive(Clone, Default)]
pub struct Times {
    repr: Repr,
}

#[derive(Clone)]
enum Repr {
    Seconds(Vec<f64>),
    /// Time `i` is `(first + offsets[i]) / 10^exp` seconds.
    Ticks {
        first: i64,
        exp: u8,
        offsets: Room,
    },
}

/// Values with zeroed room after them: the room is allocated zeroed (calloc), so a page of
/// it costs its fault only when a value is stored there, on whichever thread stores it,
/// and nothing fills it beforehand. It reads as the slice of its values.
#[derive(Clone, Default)]
struct Room {
    /// The values, then the room (zeros).
    v: Vec<u32>,
    n: usize,
}

impl Room {
    fn with_room(room: usize) -> Self {
        Self { v: vec![0; room], n: 0 }
    }

    /// Values and room together.
    fn capacity(&self) -> usize {
        self.v.len()
    }

    /// Room for `more` values after these (at least twice the room there was, when it grows).
    fn reserve(&mut self, more: usize) {
        let want = self.n + more;
        if self.v.len() < want {
            self.v = zeroed_room(&self.v[..self.n], want.max(2 * self.v.len()), 0);
        }
    }

    fn push(&mut self, x: u32) {
        self.reserve(1);
        self.v[self.n] = x;
        self.n += 1;
    }

    /// The room for the next `k` values, to be written and then taken with [`Room::take`].
    fn room(&mut self, k: usize) -> &mut [u32] {
        self.reserve(k);
        &mut self.v[self.n..self.n + k]
    }

    /// The first `k` values of the room written: they are values now.
    fn take(&mut self, k: usize) {
        self.n = (self.n + k).min(self.v.len());
    }

    fn shrink_to_fit(&mut self) {
        self.v.truncate(self.n);
        self.v.shrink_to_fit();
    }

    fn into_vec(mut self) -> Vec<u32> {
        self.v.truncate(self.n);
        self.v
    }

    fn from_vec(v: Vec<u32>) -> Self {
        Self { n: v.len(), v }
    }
}

/// `filled` followed by zeros, `len` values in all: the zeros are allocated zeroed (calloc),
/// so no page of the room is touched until a value is stored there; only `filled` is
/// copied.
pub(crate) fn zeroed_room<T: Copy>(filled: &[T], len: usize, zero: T) -> Vec<T> {
    let mut v = vec![zero; len];
    v[..filled.len()].copy_from_slice(filled);
    v
}

impl std::ops::Deref for Room {
    type Target = [u32];
    fn deref(&self) -> &[u32] {
        &self.v[..self.n]
    }
}

impl std::ops::DerefMut for Room {
    fn deref_mut(&mut self) -> &mut [u32] {
        &mut self.v[..self.n]
    }
}

impl std::fmt::Debug for Times {
    /// As the list of seconds (however they are kept).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.iter()).finish()
    }
}

impl Default for Repr {
    fn default() -> Self {
        Repr::Seconds(Vec::new())
    }
}

/// The time of a tick count (the one formula both storing and reading use).
#[inline]
fn seconds(ticks: i64, exp: u8) -> f64 {
    ticks as f64 / PER_S[exp as usize]
}

/// The whole number nearest `x` for |x| < 2⁵¹ (adding and taking away 1.5·2⁵² leaves no
/// fraction; `f64::round` would be a call on baseline x86-64). Beyond that range (or for
/// NaN) it may be anything, but then it is not below 2⁵⁰ in size, which every use checks.
#[inline]
fn nearest(x: f64) -> f64 {
    const SHIFT: f64 = 6_755_399_441_055_744.0;
    (x + SHIFT) - SHIFT
}

/// Whether `m` from [`nearest`] is below 2⁵⁰ in size: then it is a whole number (false
/// for NaN).
#[inline]
fn exact_whole(m: f64) -> bool {
    m.abs() < MAX_TICKS as f64
}

/// `t` as a whole number of `10^-exp` s ticks, when that gives `t` back bit for bit.
#[inline]
fn ticks_of(t: f64, exp: u8) -> Option<i64> {
    let m = nearest(t * PER_S[exp as usize]);
    if !exact_whole(m) {
        return None;
    }
    let m = m as i64;
    (seconds(m, exp).to_bits() == t.to_bits()).then_some(m)
}

/// The coarsest tick that holds `t` exactly.
fn least_exp(t: f64) -> Option<(u8, i64)> {
    (0..PER_S.len() as u8).find_map(|e| ticks_of(t, e).map(|m| (e, m)))
}

/// `t` as an offset from `first` in ticks of `10^-exp` s, when that gives `t` back.
#[inline]
fn offset_of(t: f64, first: i64, exp: u8) -> Option<u32> {
    ticks_of(t, exp).and_then(|m| u32::try_from(m - first).ok())
}

/// Store `ts` as offsets from `first` in `out` (as long): the index of the first that
/// cannot be. One pass without a branch (every time checked, the verdict gathered), as
/// [`offset_of`] would store them: a whole number `m` below 2⁵⁰ whose `m / 10^exp` is `t`
/// bit for bit, `first + offset` being `m` exactly (both whole and below 2⁵⁰, the offset
/// within `u32`).
fn encode(ts: &[f64], first: i64, exp: u8, out: &mut [u32]) -> Result<(), usize> {
    let code = TickCode::new(first, exp);
    let mut exact = true;
    for (&t, o) in ts.iter().zip(out.iter_mut()) {
        let (d, ok) = code.offset(t);
        exact &= ok;
        *o = d;
    }
    match exact {
        true => Ok(()),
        false => Err(ts.iter().position(|&t| offset_of(t, first, exp).is_none()).unwrap_or(ts.len())),
    }
}

/// How a tick line stores a time, for storing times into its room from several places at
/// once ([`Times::tick_room`]): the check [`encode`] makes, without a branch.
#[derive(Debug, Clone, Copy)]
pub(crate) struct TickCode {
    per_s: f64,
    from: f64,
}

impl TickCode {
    fn new(first: i64, exp: u8) -> Self {
        Self { per_s: PER_S[exp as usize], from: first as f64 }
    }

    /// `t`'s offset, and whether it gives `t` back bit for bit (as [`offset_of`] decides:
    /// a whole number `m` below 2⁵⁰ whose `m / 10^exp` is `t`, `first + offset` being `m`
    /// exactly, both whole and below 2⁵⁰, the offset within `u32`).
    #[inline(always)]
    pub(crate) fn offset(self, t: f64) -> (u32, bool) {
        let m = nearest(t * self.per_s);
        let d = m - self.from;
        let ok = exact_whole(m) & ((m / self.per_s).to_bits() == t.to_bits()) & (0.0..=u32::MAX as f64).contains(&d);
        (d as u32, ok)
    }
}

impl Times {
    /// No times.
    pub fn new() -> Self {
        Self::default()
    }

    /// These times kept as `f64` seconds, as they are.
    pub fn from_seconds(v: Vec<f64>) -> Self {
        Self { repr: Repr::Seconds(v) }
    }

    /// These times, as ticks where that is exact.
    pub fn compact(ts: &[f64]) -> Self {
        let mut t = Self::new();
        t.extend_from_slice(ts);
        t
    }

    /// Number of times.
    #[inline]
    pub fn len(&self) -> usize {
        match &self.repr {
            Repr::Seconds(v) => v.len(),
            Repr::Ticks { offsets, .. } => offsets.len(),
        }
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Time `i`, s. Panics when `i` is out of range, as indexing does.
    #[inline]
    pub fn at(&self, i: usize) -> f64 {
        match &self.repr {
            Repr::Seconds(v) => v[i],
            Repr::Ticks { first, exp, offsets } => seconds(first + offsets[i] as i64, *exp),
        }
    }

    /// Time `i`, s, when there is one.
    #[inline]
    pub fn get(&self, i: usize) -> Option<f64> {
        (i < self.len()).then(|| self.at(i))
    }

    /// The first time.
    pub fn first(&self) -> Option<f64> {
        self.get(0)
    }

    /// The last time.
    pub fn last(&self) -> Option<f64> {
        self.len().checked_sub(1).map(|i| self.at(i))
    }

    /// The times in order.
    pub fn iter(&self) -> impl DoubleEndedIterator<Item = f64> + ExactSizeIterator + '_ {
        (0..self.len()).map(|i| self.at(i))
    }

    /// Whether `other` has as many times, each within `tol` s of this one's.
    pub fn close_to(&self, other: &Times, tol: f64) -> bool {
        let close = |a: f64, b: f64| (a - b).abs() <= tol;
        self.len() == other.len()
            && match (&self.repr, &other.repr) {
                (Repr::Seconds(a), Repr::Seconds(b)) => a.iter().zip(b).all(|(&a, &b)| close(a, b)),
                (Repr::Ticks { first: fa, exp: ea, offsets: a }, Repr::Ticks { first: fb, exp: eb, offsets: b }) => a
                    .iter()
                    .zip(b.iter())
                    .all(|(&a, &b)| close(seconds(fa + a as i64, *ea), seconds(fb + b as i64, *eb))),
                _ => (0..self.len()).all(|i| close(self.at(i), other.at(i))),
            }
    }

    /// Times `range` as `f64` seconds.
    pub fn to_vec_range(&self, range: Range<usize>) -> Vec<f64> {
        match &self.repr {
            Repr::Seconds(v) => v[range].to_vec(),
            Repr::Ticks { first, exp, offsets } => {
                offsets[range].iter().map(|&o| seconds(first + o as i64, *exp)).collect()
            }
        }
    }

    /// Every time as `f64` seconds.
    pub fn to_vec(&self) -> Vec<f64> {
        self.to_vec_range(0..self.len())
    }

    /// The times `range`, kept the same way.
    pub fn slice(&self, range: Range<usize>) -> Self {
        match &self.repr {
            Repr::Seconds(v) => Self::from_seconds(v[range].to_vec()),
            Repr::Ticks { first, exp, offsets } => Self {
                repr: Repr::Ticks { first: *first, exp: *exp, offsets: Room::from_vec(offsets[range].to_vec()) },
            },
        }
    }

    /// The index of the first time for which `pred` is false, the times being partitioned
    /// by it (all those for which it holds first), as `slice::partition_point`.
    pub fn partition_point(&self, mut pred: impl FnMut(f64) -> bool) -> usize {
        let (mut lo, mut hi) = (0, self.len());
        while lo < hi {
            let mid = lo + (hi - lo) / 2;
            if pred(self.at(mid)) {
                lo = mid + 1;
            } else {
                hi = mid;
            }
        }
        lo
    }

    /// Whether the times are kept as ticks, and of what (s): `Some(1e-5)` for times
    /// printed with five decimals; `None` for `f64` seconds.
    pub fn tick_s(&self) -> Option<f64> {
        match &self.repr {
            Repr::Seconds(_) => None,
            Repr::Ticks { exp, .. } => Some(1.0 / PER_S[*exp as usize]),
        }
    }

    /// Room for `more` times after these.
    pub fn reserve(&mut self, more: usize) {
        match &mut self.repr {
            Repr::Seconds(v) => v.reserve(more),
            Repr::Ticks { offsets, .. } => offsets.reserve(more),
        }
    }

    /// Give back room beyond the times there are.
    pub fn shrink_to_fit(&mut self) {
        match &mut self.repr {
            Repr::Seconds(v) => v.shrink_to_fit(),
            Repr::Ticks { offsets, .. } => offsets.shrink_to_fit(),
        }
    }

    /// Keep the times for which `keep(index)` holds.
    pub fn retain_index(&mut self, mut keep: impl FnMut(usize) -> bool) {
        fn by_index<T>(v: &mut Vec<T>, keep: &mut impl FnMut(usize) -> bool) {
            let mut i = 0;
            v.retain(|_| {
                i += 1;
                keep(i - 1)
            });
        }
        match &mut self.repr {
            Repr::Seconds(v) => by_index(v, &mut keep),
            Repr::Ticks { offsets, .. } => {
                let mut v = std::mem::take(offsets).into_vec();
                by_index(&mut v, &mut keep);
                *offsets = Room::from_vec(v);
            }
        }
    }

    /// One more time, s.
    pub fn push(&mut self, t: f64) {
        match &mut self.repr {
            Repr::Ticks { first, exp, offsets } => match offset_of(t, *first, *exp) {
                Some(d) => offsets.push(d),
                None => self.push_other(t),
            },
            Repr::Seconds(v) if !v.is_empty() => v.push(t),
            Repr::Seconds(v) => match least_exp(t) {
                Some((exp, first)) => {
                    let mut offsets = Room::with_room(v.capacity().max(1));
                    offsets.push(0);
                    self.repr = Repr::Ticks { first, exp, offsets };
                }
                None => v.push(t),
            },
        }
    }

    /// A time the present ticks cannot hold: finer ticks when the times so far fit them,
    /// else every time as `f64` seconds.
    #[cold]
    fn push_other(&mut self, t: f64) {
        let Repr::Ticks { first, exp, offsets } = &mut self.repr else { unreachable!() };
        let max = offsets.iter().copied().max().unwrap_or(0) as i64;
        for finer in *exp + 1..PER_S.len() as u8 {
            let k = 10i64.pow((finer - *exp) as u32);
            // (max ≤ 2³², k ≤ 10⁹: no overflow in max·k.)
            let fits = (*first)
                .checked_mul(k)
                .is_some_and(|f| f.abs() < MAX_TICKS && max * k <= u32::MAX as i64 && (f + max * k).abs() < MAX_TICKS);
            if !fits {
                break;
            }
            if let Some(d) = ticks_of(t, finer).map(|m| m - *first * k)
                && (0..=u32::MAX as i64).contains(&d)
            {
                // m·10^k / 10^(d+k) is the same real number as m / 10^d, an exact integer
                // over an exact power of ten either way: the same correctly rounded f64.
                for o in offsets.iter_mut() {
                    *o = (*o as i64 * k) as u32;
                }
                *first *= k;
                *exp = finer;
                offsets.push(d as u32);
                return;
            }
        }
        let mut v = Vec::with_capacity(offsets.capacity().max(offsets.len() + 1));
        v.extend(offsets.iter().map(|&o| seconds(*first + o as i64, *exp)));
        v.push(t);
        self.repr = Repr::Seconds(v);
    }

    /// When these times are ticks: how a time is stored, and the room for `more` after the
    /// stored ones (zeros until written). Times written there with the code's offsets, every
    /// one of them exact, are then stored with [`Times::commit`], in any order and from
    /// any thread; with any one of them not exact, store the times themselves instead.
    pub(crate) fn tick_room(&mut self, more: usize) -> Option<(TickCode, &mut [u32])> {
        match &mut self.repr {
            Repr::Seconds(_) => None,
            Repr::Ticks { first, exp, offsets } => Some((TickCode::new(*first, *exp), offsets.room(more))),
        }
    }

    /// The first `k` offsets of [`Times::tick_room`] are written: they are times now.
    pub(crate) fn commit(&mut self, k: usize) {
        if let Repr::Ticks { offsets, .. } = &mut self.repr {
            offsets.take(k);
        }
    }

    /// These times after the present ones (checked and stored a piece at a time, on every
    /// core when there are many).
    pub fn extend_from_slice(&mut self, ts: &[f64]) {
        let mut rest = ts;
        // Each turn stores all it can as the times are kept now; the time that stops it
        // refines the ticks or turns them into seconds (ten turns at most).
        while let Some(&t) = rest.first() {
            match &mut self.repr {
                Repr::Seconds(v) if !v.is_empty() => {
                    v.extend_from_slice(rest);
                    return;
                }
                Repr::Seconds(_) => {
                    // The first time says how they are kept.
                    self.reserve(rest.len());
                    self.push(t);
                    rest = &rest[1..];
                }
                Repr::Ticks { first, exp, offsets } => {
                    use rayon::prelude::*;
                    let (first, exp) = (*first, *exp);
                    let room = offsets.room(rest.len());
                    let bad = if rest.len() < 2 * PIECE {
                        encode(rest, first, exp, room).err()
                    } else {
                        room.par_chunks_mut(PIECE)
                            .zip(rest.par_chunks(PIECE))
                            .enumerate()
                            .filter_map(|(k, (out, piece))| encode(piece, first, exp, out).err().map(|i| k * PIECE + i))
                            .min()
                    };
                    let stored = bad.unwrap_or(rest.len());
                    offsets.take(stored);
                    rest = &rest[stored..];
                    if let Some(&t) = rest.first() {
                        self.push(t);
                        rest = &rest[1..];
                    }
                }
            }
        }
    }
}

impl PartialEq for Times {
    /// The same times, however they are kept.
    fn eq(&self, other: &Self) -> bool {
        self.len() == other.len() && self.iter().zip(other.iter()).all(|(a, b)| a == b)
    }
}

impl From<Vec<f64>> for Times {
    /// Kept as ticks where that is exact.
    fn from(v: Vec<f64>) -> Self {
        Self::compact(&v)
    }
}

impl FromIterator<f64> for Times {
    /// Kept as ticks where that is exact.
    fn from_iter<I: IntoIterator<Item = f64>>(iter: I) -> Self {
        let iter = iter.into_iter();
        let mut t = Self::new();
        t.reserve(iter.size_hint().0);
        for x in iter {
            t.push(x);
        }
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parsed(text: &str) -> f64 {
        text.parse().unwrap()
    }

    #[test]
    fn printed_decimals_are_kept_as_ticks_and_come_back_bit_for_bit() {
        // Five decimals for an hour at 1 kHz: 360 000 000 ticks, inside u32.
        let texts: Vec<String> = (0..3_600_000u64).step_by(997).map(|i| format!("{:.5}", i as f64 / 1000.0)).collect();
        let ts: Vec<f64> = texts.iter().map(|s| parsed(s)).collect();
        let t = Times::compact(&ts);
        assert_eq!(t.tick_s(), Some(1e-3), "the coarsest tick that holds them");
        assert_eq!(t.len(), ts.len());
        for (i, x) in ts.iter().enumerate() {
            assert_eq!(t.at(i).to_bits(), x.to_bits(), "time {i} ({})", texts[i]);
        }
        assert_eq!(t.to_vec(), ts);
    }

    #[test]
    fn a_later_finer_time_refines_the_tick_and_keeps_every_earlier_one() {
        // The Xsens export's times: 2.9840000e-02, 3.9857000e-02, … (µs after the first).
        let texts = ["2.9840000e-02", "3.9857000e-02", "4.9840000e-02", "5.9841000e-02", "1.2345678e+01"];
        let ts: Vec<f64> = texts.iter().map(|s| parsed(s)).collect();
        let mut t = Times::new();
        for &x in &ts {
            t.push(x);
        }
        assert_eq!(t.tick_s(), Some(1e-6), "µs, from the second time on");
        assert_eq!(
            t.to_vec().iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
            ts.iter().map(|x| x.to_bits()).collect::<Vec<_>>()
        );
    }

    #[test]
    fn times_ticks_cannot_hold_turn_the_line_into_seconds_exactly() {
        let cases: [(&str, Vec<f64>); 6] = [
            ("a time before the first", vec![1.0, 2.0, 0.5]),
            ("a span beyond 2^32 ticks", vec![0.0, 0.001, 5_000_000.0]),
            ("more than nine decimals", vec![0.0, 0.1, 1.0 / 3.0]),
            ("NaN", vec![0.0, f64::NAN, 2.0]),
            ("negative zero", vec![-0.0, 1.0]),
            // Where adding 1.5·2⁵² to a tick count would leave a half.
            ("a time near −2⁵²", vec![-4_503_599_627_370_496.0, -4_503_599_627_370_495.5]),
        ];
        for (what, ts) in cases {
            let mut one_by_one = Times::new();
            for &x in &ts {
                one_by_one.push(x);
            }
            let at_once = Times::compact(&ts);
            for t in [one_by_one, at_once] {
                let got: Vec<u64> = t.iter().map(f64::to_bits).collect();
                assert_eq!(got, ts.iter().map(|x| x.to_bits()).collect::<Vec<_>>(), "{what}");
            }
        }
        assert_eq!(Times::compact(&[0.0, 1.0 / 3.0]).tick_s(), None);
    }

    #[test]
    fn long_slices_stored_on_every_core_agree_with_one_by_one() {
        // A bad time deep in a long slice: the parallel store stops there, as pushing does.
        let mut ts: Vec<f64> = (0..300_000).map(|i| i as f64 / 1000.0).collect();
        assert_eq!(Times::compact(&ts[..200_000]).tick_s(), Some(1e-3));
        ts[200_001] = 200.0011;
        ts[250_000] = 1.0 / 7.0;
        let mut pushed = Times::new();
        for &x in &ts {
            pushed.push(x);
        }
        let mut extended = Times::new();
        extended.push(ts[0]);
        extended.extend_from_slice(&ts[1..]);
        for t in [&pushed, &extended] {
            assert_eq!(t.tick_s(), None);
            assert!(t.iter().zip(&ts).all(|(a, b)| a.to_bits() == b.to_bits()));
        }
        let good: Vec<f64> = (12_500..312_500).map(|i| i as f64 / 1000.0).collect();
        let mut t = Times::new();
        t.push(good[0]);
        t.extend_from_slice(&good[1..]);
        assert_eq!(t.tick_s(), Some(1e-3));
        assert!(t.iter().zip(&good).all(|(a, b)| a.to_bits() == b.to_bits()));
    }

    #[test]
    fn partition_point_slice_and_retain_are_those_of_the_seconds() {
        let ts: Vec<f64> = (0..1000).map(|i| i as f64 / 100.0).collect();
        let t = Times::compact(&ts);
        assert!(t.tick_s().is_some());
        for cut in [-1.0, 0.0, 0.005, 3.33, 9.99, 10.0, 20.0] {
            assert_eq!(t.partition_point(|x| x < cut), ts.partition_point(|x| *x < cut), "{cut}");
            assert_eq!(t.partition_point(|x| x <= cut), ts.partition_point(|x| *x <= cut), "{cut}");
        }
        assert_eq!(t.slice(10..20).to_vec(), ts[10..20].to_vec());
        let mut kept = t.clone();
        kept.retain_index(|i| i % 3 == 0);
        assert_eq!(kept.to_vec(), ts.iter().copied().step_by(3).collect::<Vec<_>>());
        assert_eq!(Times::from_seconds(ts.clone()), t, "equal time by time, however kept");
        let later: Vec<f64> = ts.iter().map(|x| x + 0.001).collect();
        for (a, b) in [(&t, &Times::compact(&later)), (&t, &Times::from_seconds(later.clone()))] {
            assert!(a.close_to(b, 0.0011) && b.close_to(a, 0.0011), "within 1.1 ms");
            assert!(!a.close_to(b, 0.0009), "not within 0.9 ms");
            assert!(!a.close_to(&b.slice(0..999), 1.0), "one time fewer");
        }
    }
}
