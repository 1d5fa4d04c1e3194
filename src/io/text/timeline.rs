//! The time line: the running figures of a time column (first, last, steps back,
//! repeats) and the checks that turn a column, or a rate, into the recording's times.

use super::*;

/// What the time checks need of a time column, gathered in one pass.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct TimeStats {
    pub(super) n: usize,
    pub(super) first: f64,
    pub(super) last: f64,
    /// The first step back: (index of the sample before it, its time, the next time).
    pub(super) backwards: Option<(usize, f64, f64)>,
    pub(super) repeats: usize,
}

/// The highest sample rate `--rate` takes, Hz: ten times the highest an IMU is run at.
pub(super) const MAX_RATE_HZ: f64 = 1e6;
impl TimeStats {
    pub(super) fn add(&mut self, times: impl IntoIterator<Item = f64>) {
        for t in times {
            self.add_one(t);
        }
    }

    #[inline(always)]
    pub(super) fn add_one(&mut self, t: f64) {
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
    pub(super) fn then(self, next: TimeStats) -> TimeStats {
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
pub(super) enum TimeLine {
    /// Evenly spaced at this rate (no time column, or one that goes backwards with --rate).
    Uniform(f64),
    /// The time column, at this overall rate.
    Column(f64),
}

/// SampleTimeFine counts 10 kHz ticks modulo 2³²: undo each wrap (a step back of more than
/// half the range).
pub(super) fn unwrap_sample_time_fine(times: &mut [f64]) {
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
pub(super) fn gaps_notice(rec: &mut Recording, name: &str) {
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

/// The time line of `rec` from its time column `times` (with their figures `stats`), or
/// evenly spaced at the rate given or stated when there is none or it goes backwards.
pub(super) fn finish_times(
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
pub(super) fn time_line(
    notices: &mut Vec<String>,
    stats: TimeStats,
    n: usize,
    options: &ReadOptions,
    meta_rate: Option<f64>,
    name: &str,
) -> Result<TimeLine, ReadError> {
    if let Some(r) = options.rate_hz
        && !(r.is_finite() && r > 0.0 && r <= MAX_RATE_HZ)
    {
        return Err(ReadError::File {
            path: name.into(),
            message: format!("--rate must be a positive number of Hz up to {MAX_RATE_HZ} (1 MHz), got {r}"),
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
