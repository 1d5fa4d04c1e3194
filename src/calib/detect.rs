//! Static-interval detection (Tedaldi et al. 2014, as in the imu_tk library).
//!
//! For every sample `i` the variance of each accelerometer axis is taken over a
//! window of `w` samples centred on `i` (`w` = window length × rate, made odd), and
//! the Euclidean norm of the three variances `ς(i)` is compared with a threshold
//! `k · ς_noise`. Sample `i` is *still* when `ς(i) < k · ς_noise`.
//!
//! A **pose** is a maximal run of consecutive still samples whose own duration (first
//! to last still sample) is at least the minimum still time (2 s by default, the
//! paper's capture length). The pose mean averages exactly the samples of that run.
//! Each still sample's window reaches half a window beyond it, so the IMU is in fact
//! still for at least `min_still + window` seconds around a pose: with the defaults
//! (1 s window, 2 s minimum) a hold of 3 s or more is needed.
//!
//! The noise level `ς_noise` is the variance norm over an initial static interval
//! (30 s by default). When the recording does not start still — its initial interval
//! is noisier than 10 × the quietest windows, or shorter than the recording allows —
//! the level is instead the 10th percentile of the variance norms of non-overlapping
//! windows over the whole recording (the quietest windows), and a notice says so.

use serde::{Deserialize, Serialize};

use super::recording::Times;

/// Detector settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DetectOptions {
    /// Variance window length, seconds.
    pub window_s: f64,
    /// Minimum still run for a pose, seconds.
    pub min_still_s: f64,
    /// Length of the initial static interval used for the noise level, seconds.
    pub init_static_s: f64,
}

impl Default for DetectOptions {
    fn default() -> Self {
        Self { window_s: 1.0, min_still_s: 2.0, init_static_s: 30.0 }
    }
}

/// Where the noise level came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum NoiseSource {
    /// The variance over the first `seconds` of the recording.
    InitialInterval { seconds: f64 },
    /// The quietest windows of the whole recording (10th percentile).
    QuietestWindows { reason: String },
}

/// The noise level ς_noise: norm of the per-axis variances (input units²).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NoiseLevel {
    pub value: f64,
    pub source: NoiseSource,
}

/// One static interval.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Interval {
    /// Index of the first sample.
    pub start_index: usize,
    /// Index of the last sample (inclusive).
    pub end_index: usize,
    /// Time of the first sample, s.
    pub t_start: f64,
    /// Time of the last sample, s.
    pub t_end: f64,
    /// Number of samples averaged.
    pub samples: usize,
    /// Mean reading (input units).
    pub mean: [f64; 3],
    /// Standard deviation of each axis (input units).
    pub std: [f64; 3],
}

/// Window length in samples (odd, ≥ 3) for a duration at a rate.
pub fn window_samples(window_s: f64, rate_hz: f64) -> usize {
    let w = (window_s * rate_hz).round().max(3.0) as usize;
    w | 1
}

/// Samples between fresh starts of the running sums of ς (in `variance_segment`).
pub const REANCHOR: usize = 4096;

/// ς for the samples `first..first + out.len()` (`first` a multiple of [`REANCHOR`]).
fn variance_segment(acc: &[[f64; 3]], w: usize, first: usize, out: &mut [f64]) {
    let n = acc.len();
    let h = w / 2;
    let end = first + out.len();
    // The first centre of the segment whose window fits, and the last of the recording.
    let mut i = first.max(h);
    if i + h >= n || i >= end {
        return;
    }
    let add = |s: &mut [f64; 3], s2: &mut [f64; 3], shift: &[f64; 3], v: &[f64; 3], sign: f64| {
        for a in 0..3 {
            let d = v[a] - shift[a];
            s[a] += sign * d;
            s2[a] += sign * d * d;
        }
    };
    // Sums of values shifted by the window's first sample (at the start of the recording)
    // or its centre keep the running sums small and exact enough.
    let shift = if i == h { acc[0] } else { acc[i] };
    let (mut s, mut s2) = ([0.0f64; 3], [0.0f64; 3]);
    for v in &acc[i - h..=i + h] {
        add(&mut s, &mut s2, &shift, v, 1.0);
    }
    let wf = w as f64;
    loop {
        let mut q = 0.0;
        for a in 0..3 {
            let var = ((s2[a] - s[a] * s[a] / wf) / (wf - 1.0)).max(0.0);
            q += var * var;
        }
        out[i - first] = q.sqrt();
        if i + h + 1 >= n || i + 1 >= end {
            break;
        }
        add(&mut s, &mut s2, &shift, &acc[i + h + 1], 1.0);
        add(&mut s, &mut s2, &shift, &acc[i - h], -1.0);
        i += 1;
    }
}

/// Mean and standard deviation (n − 1) of each axis over a slice of samples.
pub fn mean_std(acc: &[[f64; 3]]) -> ([f64; 3], [f64; 3]) {
    let n = acc.len().max(1) as f64;
    let mean = mean(acc);
    let mut var = [0.0; 3];
    for v in acc {
        for a in 0..3 {
            var[a] += (v[a] - mean[a]).powi(2);
        }
    }
    let denom = (n - 1.0).max(1.0);
    (mean, var.map(|v| (v / denom).sqrt()))
}

/// Mean of each axis over a slice of samples (the first pass of [`mean_std`], the same sums).
pub fn mean(acc: &[[f64; 3]]) -> [f64; 3] {
    let n = acc.len().max(1) as f64;
    let mut mean = [0.0; 3];
    for v in acc {
        for a in 0..3 {
            mean[a] += v[a];
        }
    }
    mean.map(|m| m / n)
}

/// The standard deviations of intervals from [`static_intervals_for`], from their samples.
pub fn fill_std(intervals: &mut [Interval], acc: &[[f64; 3]]) {
    for iv in intervals {
        if let Some(samples) = acc.get(iv.start_index..=iv.end_index) {
            iv.std = mean_std(samples).1;
        }
    }
}

/// Norm of the per-axis variances of a slice.
pub fn variance_norm(acc: &[[f64; 3]]) -> f64 {
    let (_, std) = mean_std(acc);
    std.iter().map(|s| s.powi(4)).sum::<f64>().sqrt()
}

/// The noise level, from the initial interval when the recording starts still, else
/// from the quietest windows (see the module docs).
pub fn noise_level(acc: &[[f64; 3]], rate_hz: f64, options: &DetectOptions) -> NoiseLevel {
    let w = window_samples(options.window_s, rate_hz);
    let quiet = quietest_windows(acc, w);
    let init_n = (options.init_static_s * rate_hz).round() as usize;
    let reason = if init_n < w {
        format!("the initial static interval ({:.1} s) is shorter than one window", options.init_static_s)
    } else if init_n * 2 > acc.len() {
        format!(
            "the recording ({:.1} s) is too short for a {:.1} s initial static interval",
            acc.len() as f64 / rate_hz,
            options.init_static_s
        )
    } else {
        let init = variance_norm(&acc[..init_n]);
        if quiet > 0.0 && init > 10.0 * quiet {
            format!(
                "the recording does not start still (its first {:.1} s vary {:.0}× more than its quietest windows)",
                options.init_static_s,
                init / quiet
            )
        } else {
            return NoiseLevel { value: init, source: NoiseSource::InitialInterval { seconds: options.init_static_s } };
        }
    };
    NoiseLevel { value: quiet, source: NoiseSource::QuietestWindows { reason } }
}

/// 10th percentile of the variance norms of non-overlapping windows of `w` samples
/// (each window on its own, so they are computed side by side).
fn quietest_windows(acc: &[[f64; 3]], w: usize) -> f64 {
    use rayon::prelude::*;
    let mut v: Vec<f64> = acc.par_chunks_exact(w.max(3)).map(variance_norm).filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return variance_norm(acc);
    }
    v.sort_by(f64::total_cmp);
    v[(v.len() - 1) / 10]
}

/// The static intervals for each of several thresholds on ς (the norm of the per-axis
/// variances over the centred window of `w` samples, infinite within half a window of
/// either end): the maximal runs of samples with `ς < threshold`, of at least
/// `min_samples` samples, with their means; their standard deviations are left at zero
/// for [`fill_std`] (the sweep needs them only for the threshold it keeps).
///
/// ς itself is never kept: each sample keeps one byte, how many thresholds do not hold it
/// still (`still_levels`), and one pass over those bytes and the samples finds every
/// threshold's runs with their sums taken in the same order as [`mean`] (the tests check
/// it against a pass per threshold over ς, bit for bit). The samples are cut where no
/// threshold holds them still (no run crosses such a sample) into one stretch per thread,
/// and the stretches run side by side.
pub fn static_intervals_for(
    acc: &[[f64; 3]],
    times: &Times,
    w: usize,
    thresholds: &[f64],
    min_samples: usize,
) -> Vec<Vec<Interval>> {
    // A byte counts up to 255 thresholds: more are taken 255 at a time.
    thresholds
        .chunks(255)
        .flat_map(|group| {
            let levels = still_levels(acc, w, group);
            Runs::new(acc, times, &levels, &still_ranks(group), min_samples).all()
        })
        .collect()
}

/// For each sample, how many of `thresholds` (at most 255) do not hold it still: for
/// how many `ς(i) < threshold` fails (ς infinite within half a window of either end).
fn still_levels(acc: &[[f64; 3]], w: usize, thresholds: &[f64]) -> Vec<u8> {
    // `ς < t` fails for every NaN threshold, and for the others exactly when `t ≤ ς`
    // (every one for a NaN ς).
    let nan = thresholds.iter().filter(|t| t.is_nan()).count();
    let numbers: Vec<f64> = thresholds.iter().copied().filter(|t| !t.is_nan()).collect();
    let count = |v: f64| {
        let n = if v.is_nan() {
            thresholds.len()
        } else {
            nan + numbers.iter().map(|&t| usize::from(t <= v)).sum::<usize>()
        };
        n.min(255) as u8
    };
    let n = acc.len();
    let mut out = vec![count(f64::INFINITY); n];
    if w < 3 || n < w {
        return out;
    }
    use rayon::prelude::*;
    out.par_chunks_mut(REANCHOR).enumerate().for_each(|(k, seg)| {
        let mut var = vec![f64::INFINITY; seg.len()];
        variance_segment(acc, w, k * REANCHOR, &mut var);
        for (level, v) in seg.iter_mut().zip(var) {
            *level = count(v);
        }
    });
    out
}

/// For each threshold the highest level a still sample can have: `ς < t_j` exactly when
/// the level (the count of thresholds `t` with `ς < t` false) is at most the number of
/// thresholds below `t_j` plus the NaN ones (`None` for a NaN threshold: never still).
fn still_ranks(thresholds: &[f64]) -> Vec<Option<u8>> {
    let nan = thresholds.iter().filter(|t| t.is_nan()).count();
    thresholds
        .iter()
        .map(|&t| (!t.is_nan()).then(|| (thresholds.iter().filter(|&&u| u < t).count() + nan).min(255) as u8))
        .collect()
}

/// The still runs for each threshold, from the samples' levels and the thresholds'
/// ranks. With the thresholds in order of rank, a sample of level `L` is still for those
/// from the first of rank ≥ `L` on, so the open runs are always such a tail.
struct Runs<'a> {
    acc: &'a [[f64; 3]],
    times: &'a Times,
    levels: &'a [u8],
    min_samples: usize,
    /// Samples looked at: as many as every column has.
    n: usize,
    /// How many thresholds there are (a NaN one has no runs).
    thresholds: usize,
    /// (rank, index) of each threshold that can hold a sample still, in order of rank.
    order: Vec<(u8, usize)>,
    /// For each level, the first position in `order` still at that level (`order.len()`:
    /// still at no threshold).
    first_still: [usize; 256],
}

impl<'a> Runs<'a> {
    fn new(acc: &'a [[f64; 3]], times: &'a Times, levels: &'a [u8], ranks: &[Option<u8>], min_samples: usize) -> Self {
        let mut order: Vec<(u8, usize)> = ranks.iter().enumerate().filter_map(|(j, r)| r.map(|r| (r, j))).collect();
        order.sort_unstable();
        let first_still = std::array::from_fn(|l| order.partition_point(|&(r, _)| usize::from(r) < l));
        let n = acc.len().min(levels.len()).min(times.len());
        Self { acc, times, levels, min_samples, n, thresholds: ranks.len(), order, first_still }
    }

    /// Every threshold's runs: the samples cut at samples still at no threshold into near
    /// equal stretches, one per thread, found side by side and joined in order.
    fn all(&self) -> Vec<Vec<Interval>> {
        let n = self.n;
        let still_nowhere = |level: &u8| self.first_still[usize::from(*level)] == self.order.len();
        let parts = rayon::current_num_threads().max(1);
        let mut cuts = vec![0];
        for k in 1..parts {
            let from = (n * k / parts).max(*cuts.last().unwrap_or(&0));
            match self.levels[from..n].iter().position(still_nowhere) {
                Some(i) if from + i < n => cuts.push(from + i),
                _ => break,
            }
        }
        cuts.push(n);
        cuts.dedup();
        use rayon::prelude::*;
        let found: Vec<Vec<Vec<Interval>>> = cuts.par_windows(2).map(|w| self.within(w[0], w[1])).collect();
        let mut out: Vec<Vec<Interval>> = vec![Vec::new(); self.thresholds];
        for part in found {
            for (all, some) in out.iter_mut().zip(part) {
                all.extend(some);
            }
        }
        out
    }

    /// The runs of samples `a..b` (a run reaching `b` ends there: [`Runs::all`] cuts only
    /// where no threshold holds a sample still). A sample opens or closes the runs between
    /// the last tail's start and its own, and adds itself to its tail's sums (each run's
    /// sum from zero in sample order, as [`mean`] takes it).
    fn within(&self, a: usize, b: usize) -> Vec<Vec<Interval>> {
        let m = self.order.len();
        let mut starts = vec![0usize; m];
        let mut sums = vec![[0.0f64; 3]; m];
        let mut out: Vec<Vec<Interval>> = vec![Vec::new(); self.thresholds];
        let close = |start: usize, sum: [f64; 3], end: usize, out: &mut Vec<Interval>| {
            let samples = end + 1 - start;
            if samples >= self.min_samples.max(2) {
                let nf = samples as f64;
                out.push(Interval {
                    start_index: start,
                    end_index: end,
                    t_start: self.times.at(start),
                    t_end: self.times.at(end),
                    samples,
                    mean: sum.map(|s| s / nf),
                    std: [0.0; 3],
                });
            }
        };
        // The open runs: positions `open..m` of `order`.
        let mut open = m;
        for i in a..b {
            let p = self.first_still[usize::from(self.levels[i])];
            for q in open..p {
                close(starts[q], sums[q], i - 1, &mut out[self.order[q].1]);
            }
            for q in p..open {
                starts[q] = i;
                sums[q] = [0.0; 3];
            }
            open = p;
            let x = self.acc[i];
            for sum in &mut sums[p..] {
                for k in 0..3 {
                    sum[k] += x[k];
                }
            }
        }
        for q in open..m {
            close(starts[q], sums[q], b - 1, &mut out[self.order[q].1]);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // The plain forms the production code is checked against: ς for every sample, and
    // one pass over it per threshold.

    /// ς(i) for every sample: the norm of the per-axis variances over the centred window of
    /// `w` samples; `f64::INFINITY` within half a window of either end.
    ///
    /// The running sums start again from the window itself at every multiple of
    /// [`REANCHOR`] (so rounding cannot accumulate), which makes each such segment
    /// independent: the segments run in parallel and give the serial result bit for bit.
    fn window_variance_norm(acc: &[[f64; 3]], w: usize) -> Vec<f64> {
        let n = acc.len();
        let mut out = vec![f64::INFINITY; n];
        if w < 3 || n < w {
            return out;
        }
        use rayon::prelude::*;
        out.par_chunks_mut(REANCHOR).enumerate().for_each(|(k, seg)| variance_segment(acc, w, k * REANCHOR, seg));
        out
    }

    /// The static intervals for one threshold on ς, the plain way: maximal runs of still
    /// samples of at least `min_samples` samples, with their means ([`static_intervals_for`]
    /// must give the same, bit for bit).
    fn static_intervals(
        acc: &[[f64; 3]],
        times: &[f64],
        var_norm: &[f64],
        threshold: f64,
        min_samples: usize,
    ) -> Vec<Interval> {
        let mut out = Vec::new();
        let n = acc.len().min(var_norm.len()).min(times.len());
        let mut i = 0;
        while i < n {
            // Still means `ς < threshold`; anything else (NaN on either side too) is not.
            if !var_norm[i].lt(&threshold) {
                i += 1;
                continue;
            }
            let start = i;
            while i < n && var_norm[i] < threshold {
                i += 1;
            }
            let end = i - 1;
            if end + 1 - start >= min_samples.max(2) {
                let (mean, std) = (mean(&acc[start..=end]), [0.0; 3]);
                out.push(Interval {
                    start_index: start,
                    end_index: end,
                    t_start: times[start],
                    t_end: times[end],
                    samples: end + 1 - start,
                    mean,
                    std,
                });
            }
        }
        out
    }

    fn steps() -> (Vec<[f64; 3]>, Vec<f64>) {
        // 3 s still, 1 s ramp, 3 s still at 100 Hz with a deterministic tiny dither.
        let mut acc = Vec::new();
        for i in 0..700 {
            let d = if i % 2 == 0 { 1e-3 } else { -1e-3 };
            let x = if i < 300 {
                0.0
            } else if i < 400 {
                (i - 300) as f64 * 0.1
            } else {
                10.0
            };
            acc.push([x + d, d, 9.8 - d]);
        }
        let t = (0..700).map(|i| i as f64 / 100.0).collect();
        (acc, t)
    }

    #[test]
    fn sliding_variance_matches_direct_computation() {
        let (acc, _) = steps();
        let w = 101;
        let v = window_variance_norm(&acc, w);
        for i in [50usize, 200, 333, 420, 649] {
            let direct = variance_norm(&acc[i - 50..=i + 50]);
            assert!((v[i] - direct).abs() < 1e-6 * direct.max(1e-12), "i={i}: {} vs {direct}", v[i]);
        }
        assert!(v[10].is_infinite() && v[690].is_infinite());
    }

    #[test]
    fn finds_the_two_still_spans_and_not_the_ramp() {
        let (acc, t) = steps();
        let iv = static_intervals_for(&acc, &Times::from(t.clone()), 101, &[1e-4], 150).remove(0);
        assert_eq!(iv.len(), 2, "{iv:?}");
        assert!((iv[0].mean[0]).abs() < 1e-3);
        assert!((iv[1].mean[0] - 10.0).abs() < 1e-3);
        assert!(iv[0].end_index < 300 && iv[1].start_index > 400);
        // The spreads come afterwards, and are those of the interval's samples.
        let mut iv = iv;
        assert_eq!(iv[0].std, [0.0; 3]);
        fill_std(&mut iv, &acc);
        for i in &iv {
            let (mean, std) = mean_std(&acc[i.start_index..=i.end_index]);
            assert_eq!((i.mean, i.std), (mean, std));
            assert!(std[1] > 5e-4, "{std:?}");
        }
    }

    /// The one-pass form the segments replace: one running sum over the whole recording,
    /// started again at every multiple of [`REANCHOR`].
    fn serial(acc: &[[f64; 3]], w: usize) -> Vec<f64> {
        let n = acc.len();
        let mut out = vec![f64::INFINITY; n];
        let h = w / 2;
        let sums = |shift: [f64; 3], window: &[[f64; 3]]| {
            let (mut s, mut s2) = ([0.0f64; 3], [0.0f64; 3]);
            for v in window {
                for a in 0..3 {
                    let d = v[a] - shift[a];
                    s[a] += d;
                    s2[a] += d * d;
                }
            }
            (s, s2)
        };
        let (mut shift, mut i) = (acc[0], h);
        let (mut s, mut s2) = sums(shift, &acc[..w]);
        let wf = w as f64;
        loop {
            let q: f64 = (0..3).map(|a| ((s2[a] - s[a] * s[a] / wf) / (wf - 1.0)).max(0.0).powi(2)).sum();
            out[i] = q.sqrt();
            if i + h + 1 >= n {
                break;
            }
            for a in 0..3 {
                let (d_in, d_out) = (acc[i + h + 1][a] - shift[a], acc[i - h][a] - shift[a]);
                s[a] += d_in;
                s2[a] += d_in * d_in;
                s[a] += -d_out;
                s2[a] += -(d_out * d_out);
            }
            i += 1;
            if i % REANCHOR == 0 {
                shift = acc[i];
                (s, s2) = sums(shift, &acc[i - h..=i + h]);
            }
        }
        out
    }

    #[test]
    fn parallel_segments_equal_the_serial_pass_bit_for_bit() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        let mut level = [0.0, 0.0, 9.8];
        let acc: Vec<[f64; 3]> = (0..3 * REANCHOR + 1234)
            .map(|i| {
                if i % 900 == 0 {
                    level = [rng.random_range(-9.8..9.8), rng.random_range(-9.8..9.8), rng.random_range(-9.8..9.8)];
                }
                std::array::from_fn(|a| 1000.0 + level[a] + rng.random_range(-0.01..0.01))
            })
            .collect();
        // Windows short and long, one with its half a multiple of REANCHOR and one longer
        // than a segment; recordings ending inside and at the end of a segment.
        for (w, n) in
            [(3, acc.len()), (101, acc.len()), (2 * REANCHOR + 1, acc.len()), (9001, acc.len()), (101, 2 * REANCHOR)]
        {
            let (got, want) = (window_variance_norm(&acc[..n], w), serial(&acc[..n], w));
            assert_eq!(got.len(), want.len());
            for (i, (g, v)) in got.iter().zip(&want).enumerate() {
                assert!(g.to_bits() == v.to_bits(), "w={w} n={n} i={i}: {g} vs {v}");
            }
        }
    }

    #[test]
    fn one_pass_for_every_threshold_equals_one_pass_each() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        // Holds of random length and level with random-size shakes between them, so that
        // runs start and end at different samples for different thresholds.
        let mut acc = Vec::new();
        while acc.len() < 20_000 {
            let level: [f64; 3] = std::array::from_fn(|_| rng.random_range(-9.8..9.8));
            for _ in 0..rng.random_range(50..900) {
                acc.push(level.map(|l| l + rng.random_range(-0.01..0.01)));
            }
            let shake = rng.random_range(0.0..0.5);
            for _ in 0..rng.random_range(5..200) {
                acc.push(level.map(|l| l + rng.random_range(-shake..shake + 1e-9)));
            }
        }
        let t: Vec<f64> = (0..acc.len()).map(|i| i as f64 * 0.01).collect();
        let v = window_variance_norm(&acc, 21);
        // Thresholds in no order, one repeated, one NaN, one below every ς.
        let mut thresholds: Vec<f64> = (1..=12).map(|k| f64::from(k) * 2e-5).collect();
        thresholds.extend([7e-5, 1.1e-4, f64::NAN, 0.0, 3e-5]);
        thresholds.reverse();
        for min in [2, 40, 300] {
            let all = static_intervals_for(&acc, &Times::from(t.clone()), 21, &thresholds, min);
            let mut total = 0;
            for (got, &thr) in all.iter().zip(&thresholds) {
                let want = static_intervals(&acc, &t, &v, thr, min);
                assert_eq!(got, &want, "threshold {thr}, min {min}");
                total += got.len();
            }
            assert!(total > 100, "{total}");
        }
        // A recording still from end to end: one run, nowhere to cut.
        let still = vec![[0.0, 0.0, 9.8]; 500];
        let ts: Vec<f64> = (0..500).map(f64::from).collect();
        let all = static_intervals_for(&still, &Times::from(ts.clone()), 21, &[1.0, 2.0], 10);
        let v = window_variance_norm(&still, 21);
        assert_eq!(all, vec![static_intervals(&still, &ts, &v, 1.0, 10); 2]);
        assert_eq!(all[0].len(), 1);
        // More thresholds than a byte counts: taken 255 at a time, the same runs.
        let many: Vec<f64> = (0..600).map(|k| f64::from(k) * 1e-6).collect();
        let v = window_variance_norm(&acc, 21);
        let all = static_intervals_for(&acc, &Times::from(t.clone()), 21, &many, 40);
        for &j in &[0, 254, 255, 256, 599] {
            assert_eq!(all[j], static_intervals(&acc, &t, &v, many[j], 40), "threshold {j}");
        }
    }

    #[test]
    fn window_is_odd() {
        assert_eq!(window_samples(1.0, 100.0), 101);
        assert_eq!(window_samples(1.0, 102.4), 103);
        assert_eq!(window_samples(0.0, 100.0), 3);
    }
}
