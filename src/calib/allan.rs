//! Random errors: the Allan deviation of a still sensor and the IEEE Std 952 noise
//! coefficients read from it.
//!
//! # Allan deviation (NIST SP 1065)
//! For rate samples `y_i` (i = 0 … M−1) at interval τ₀ and the phase `x_k = τ₀ Σ_{i<k} y_i`,
//! the **overlapping** Allan variance at cluster time τ = m τ₀ is
//! `σ²(τ) = Σ_{k=0}^{M−2m} (x_{k+2m} − 2x_{k+m} + x_k)² / (2 τ² (M − 2m + 1))`,
//! one pass over the cumulative sum for each τ (O(M)). The non-overlapping one averages
//! `⌊M/m⌋` clusters and takes `σ² = Σ (ȳ_{j+1} − ȳ_j)² / (2(n − 1))`. The samples are
//! centred on their mean first (an offset does not change σ, and the sums stay small).
//! Each point carries the interval `σ · (1 ± 1/√(2(n − 1)))` with n = ⌊M/m⌋ independent
//! clusters (IEEE 952's percent error of an Allan deviation estimate).
//!
//! # Coefficients (IEEE Std 952, continuous time as Kalibr uses them)
//! - **N**, white noise (angle or velocity random walk): σ(τ) = N/√τ; N is the −½ line
//!   read at τ = 1 s, from the points where the curve falls with slope −½ (±¼).
//!   Units: input units /√Hz (m/s²/√Hz, rad/s/√Hz).
//! - **K**, rate random walk: σ(τ) = K √(τ/3); K is the +½ line read at τ = 3 s, from the
//!   points where the curve rises with slope +½ (±¼). Units: input units·/√s … i.e.
//!   m/s³/√Hz, rad/s²/√Hz.
//! - **B**, bias instability: the flat minimum divided by √(2 ln 2/π) = 0.664, with the τ
//!   where it lies. Units: input units (m/s², rad/s).
//!
//! N and K are the median of the line's values over the points of its stretch, with the
//! interval of the point they were read at widened to 2σ (`1 ± 2/√(2(n − 1))`, n its
//! independent clusters): about 95 % of recordings of the same sensor give a value within
//! it.
//!
//! A coefficient the recording is too short to show (the curve never turns up beyond the
//! intervals of its points, so no +½ part and no minimum) is **not seen**: `None`, with the longest τ reached — never a
//! made-up value. For a caller that must have a number (Kalibr refuses 0),
//! [`AxisNoise::random_walk_upper_bound`] gives the bound the longest τ allows.
//!
//! Discrete per-sample values at rate f_s (Kalibr's convention): `σ_d = N √f_s` and
//! `σ_bd = K / √f_s`.

use serde::{Deserialize, Serialize};

/// The largest |log–log slope| beside the minimum for the curve to count as flat there.
pub const FLAT_SLOPE: f64 = 0.25;

/// √(2 ln 2 / π), the flicker-floor factor of IEEE 952.
pub const FLICKER_FACTOR: f64 = 0.664;

/// One Allan deviation curve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Curve {
    /// Cluster times, s.
    pub tau: Vec<f64>,
    /// Allan deviation, input units.
    pub adev: Vec<f64>,
    /// Interval below and above each point.
    pub lo: Vec<f64>,
    pub hi: Vec<f64>,
    /// Independent clusters behind each point.
    pub clusters: Vec<usize>,
}

/// Centred cumulative sum: x_0 = 0, x_{k+1} = x_k + (y_k − ȳ) (in units of τ₀).
fn phase(y: &[f64]) -> Vec<f64> {
    let mean = y.iter().sum::<f64>() / y.len().max(1) as f64;
    let mut x = Vec::with_capacity(y.len() + 1);
    let mut s = 0.0;
    x.push(0.0);
    for v in y {
        s += v - mean;
        x.push(s);
    }
    x
}

/// The overlapping Allan deviation of `y` at cluster sizes `ms` (samples), for a sample
/// interval `tau0` (s). Sizes with fewer than 2 clusters are left out.
pub fn overlapping(y: &[f64], tau0: f64, ms: &[usize]) -> Curve {
    let x = phase(y);
    let m_total = y.len();
    let mut c = Curve { tau: Vec::new(), adev: Vec::new(), lo: Vec::new(), hi: Vec::new(), clusters: Vec::new() };
    for &m in ms {
        if m == 0 || 2 * m > m_total {
            continue;
        }
        let terms = m_total - 2 * m + 1;
        let mut sum = 0.0;
        for k in 0..terms {
            let d = x[k + 2 * m] - 2.0 * x[k + m] + x[k];
            sum += d * d;
        }
        // x is in units of τ₀·y; τ = m τ₀: σ² = Σ d² τ₀² / (2 m² τ₀² terms).
        let var = sum / (2.0 * (m as f64).powi(2) * terms as f64);
        push(&mut c, m as f64 * tau0, var.sqrt(), m_total / m);
    }
    c
}

/// The non-overlapping Allan deviation (clusters side by side), as [`overlapping`].
pub fn non_overlapping(y: &[f64], tau0: f64, ms: &[usize]) -> Curve {
    let x = phase(y);
    let mut c = Curve { tau: Vec::new(), adev: Vec::new(), lo: Vec::new(), hi: Vec::new(), clusters: Vec::new() };
    for &m in ms {
        let n = y.len().checked_div(m).unwrap_or(0);
        if n < 2 {
            continue;
        }
        let mean = |j: usize| (x[(j + 1) * m] - x[j * m]) / m as f64;
        let sum: f64 = (0..n - 1).map(|j| (mean(j + 1) - mean(j)).powi(2)).sum();
        push(&mut c, m as f64 * tau0, (sum / (2.0 * (n - 1) as f64)).sqrt(), n);
    }
    c
}

fn push(c: &mut Curve, tau: f64, adev: f64, clusters: usize) {
    let e = 1.0 / (2.0 * (clusters.max(2) - 1) as f64).sqrt();
    c.tau.push(tau);
    c.adev.push(adev);
    c.lo.push(adev * (1.0 - e).max(0.0));
    c.hi.push(adev * (1.0 + e));
    c.clusters.push(clusters);
}

/// Samples a [`Streaming`] takes in at a time (its ring holds this many beyond the longest
/// cluster pair).
const STREAM_BLOCK: usize = 1 << 16;

/// The overlapping Allan deviation computed as the samples arrive, for recordings too long
/// to hold: the same sums as [`overlapping`] over a ring of the last `2·m_max + 1` phase
/// points (8 bytes each: 17 MB an axis for 3 h at 1 kHz), block by block so that each
/// cluster size runs over contiguous memory. The phase is taken from the first sample
/// instead of the mean (an offset changes no difference); the results agree with
/// [`overlapping`] to rounding.
#[derive(Debug, Clone)]
pub struct Streaming {
    ms: Vec<usize>,
    ring: Vec<f64>,
    /// Phase points written so far (x_0 = 0 is the first).
    k: usize,
    x: f64,
    offset: Option<f64>,
    sums: Vec<f64>,
}

impl Streaming {
    /// For cluster sizes `ms` (samples).
    pub fn new(ms: &[usize]) -> Self {
        let ms: Vec<usize> = ms.iter().copied().filter(|&m| m > 0).collect();
        let top = ms.iter().copied().max().unwrap_or(1);
        let sums = vec![0.0; ms.len()];
        Self { ms, ring: vec![0.0; 2 * top + STREAM_BLOCK + 1], k: 0, x: 0.0, offset: None, sums }
    }

    /// Take in the next samples.
    pub fn push(&mut self, ys: &[f64]) {
        for block in ys.chunks(STREAM_BLOCK) {
            self.push_block(block);
        }
    }

    fn push_block(&mut self, ys: &[f64]) {
        let Some(&first) = ys.first() else { return };
        let cap = self.ring.len();
        let offset = *self.offset.get_or_insert(first);
        let from = self.k.max(1);
        if self.k == 0 {
            self.ring[0] = 0.0;
            self.k = 1;
        }
        for y in ys {
            self.x += y - offset;
            self.ring[self.k % cap] = self.x;
            self.k += 1;
        }
        let ring = &self.ring;
        for (j, &m) in self.ms.iter().enumerate() {
            // The new phase points that end a pair of clusters: e ≥ 2m.
            let (mut e, hi) = (from.max(2 * m), self.k);
            let mut sum = 0.0;
            while e < hi {
                let (a, b, c) = (e % cap, (e - m) % cap, (e - 2 * m) % cap);
                let run = (hi - e).min(cap - a).min(cap - b).min(cap - c);
                for ((xa, xb), xc) in ring[a..a + run].iter().zip(&ring[b..b + run]).zip(&ring[c..c + run]) {
                    let d = xa - 2.0 * xb + xc;
                    sum += d * d;
                }
                e += run;
            }
            self.sums[j] += sum;
        }
    }

    /// Samples taken in.
    pub fn len(&self) -> usize {
        self.k.saturating_sub(1)
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The curve for a sample interval `tau0` (s), every value multiplied by `scale` (a
    /// units conversion).
    pub fn curve(&self, tau0: f64, scale: f64) -> Curve {
        let n = self.len();
        let mut c = Curve { tau: Vec::new(), adev: Vec::new(), lo: Vec::new(), hi: Vec::new(), clusters: Vec::new() };
        for (&m, &sum) in self.ms.iter().zip(&self.sums) {
            if 2 * m > n {
                continue;
            }
            let terms = n - 2 * m + 1;
            let var = sum / (2.0 * (m as f64).powi(2) * terms as f64);
            push(&mut c, m as f64 * tau0, var.sqrt() * scale.abs(), n / m);
        }
        c
    }
}

/// Cluster sizes about `per_decade` per decade from 1 sample to a tenth of `n` samples.
pub fn log_sizes(n: usize, per_decade: usize) -> Vec<usize> {
    let top = (n / 10).max(1) as f64;
    let steps = (top.log10() * per_decade as f64).ceil() as usize;
    let mut ms: Vec<usize> =
        (0..=steps).map(|i| 10f64.powf(i as f64 / per_decade as f64).round() as usize).filter(|&m| m >= 1).collect();
    ms.retain(|&m| m as f64 <= top);
    // The curve reaches a tenth of the recording itself.
    ms.push(top as usize);
    ms.dedup();
    ms
}

/// The IEEE 952 coefficients of one axis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AxisNoise {
    pub curve: Curve,
    /// White noise density, input units/√Hz (`None`: not seen).
    pub n: Option<f64>,
    /// About 95 % of N's estimates fall in this interval (2σ of the point it was read at).
    pub n_interval: Option<[f64; 2]>,
    /// Rate random walk, input units·/s/√Hz (`None`: not seen).
    pub k: Option<f64>,
    /// K's interval, as N's.
    pub k_interval: Option<[f64; 2]>,
    /// Bias instability, input units, and the τ (s) of the minimum: only where the curve
    /// is flat there (see [`coefficients`]).
    pub b: Option<f64>,
    pub tau_b: Option<f64>,
    /// Where the curve turns up but has no flat part at its minimum: B is at most this
    /// (the minimum / 0.664), said as "no flat region: B ≤ …".
    #[serde(default)]
    pub b_upper: Option<f64>,
    /// The longest cluster time reached, s.
    pub tau_max: f64,
}

impl AxisNoise {
    /// An upper bound on K from the longest τ: the +½ line cannot lie above the last point.
    pub fn random_walk_upper_bound(&self) -> Option<f64> {
        let (t, a) = (self.curve.tau.last()?, self.curve.adev.last()?);
        Some(a * (3.0 / t).sqrt())
    }
}

/// Read N, K and B off a curve.
pub fn coefficients(curve: Curve) -> AxisNoise {
    let n_pts = curve.tau.len();
    let tau_max = curve.tau.last().copied().unwrap_or(0.0);
    // Local log–log slopes between neighbours.
    let slope = |i: usize| {
        let (t0, t1, a0, a1) = (curve.tau[i], curve.tau[i + 1], curve.adev[i], curve.adev[i + 1]);
        (a1 / a0).ln() / (t1 / t0).ln()
    };
    let slopes: Vec<f64> = (0..n_pts.saturating_sub(1)).map(slope).collect();
    // The median of a line's values over its points, with that point's interval (2σ of its
    // estimate: 1 ± 2/√(2(n − 1)) for n independent clusters).
    let read = |points: Vec<usize>, at: &dyn Fn(usize) -> f64| -> (Option<f64>, Option<[f64; 2]>) {
        let mut points = points;
        points.sort_unstable();
        points.dedup();
        let mut v: Vec<(f64, usize)> = points.iter().map(|&i| (curve.adev[i] * at(i), i)).collect();
        if v.is_empty() {
            return (None, None);
        }
        v.sort_by(|a, b| a.0.total_cmp(&b.0));
        let (value, i) = v[v.len() / 2];
        let e = 2.0 / (2.0 * (curve.clusters[i].max(2) - 1) as f64).sqrt();
        (Some(value), Some([value * (1.0 - e).max(0.0), value * (1.0 + e)]))
    };
    // N: the −½ stretch from the start (white noise dominates short τ).
    let white: Vec<usize> = slopes
        .iter()
        .enumerate()
        .take_while(|(_, s)| (-0.75..=-0.25).contains(*s))
        .flat_map(|(i, _)| [i, i + 1])
        .collect();
    let (n, n_interval) = read(white, &|i| curve.tau[i].sqrt());
    // The minimum: B when it lies inside the curve (the curve turns up after it).
    let (imin, amin) =
        curve.adev.iter().enumerate().fold((0, f64::INFINITY), |best, (i, a)| if *a < best.1 { (i, *a) } else { best });
    // A minimum counts only where the curve turns up beyond the scatter of its estimates:
    // the last point's interval lies wholly above the minimum's.
    let interior = n_pts >= 3 && imin > 0 && imin + 1 < n_pts && curve.lo[n_pts - 1] > curve.hi[imin];
    // Flat: the slopes on both sides of the minimum lie within ±¼ (a floor, not a V where
    // the white noise's −½ meets the walk's +½ with no flicker floor between them).
    let flat = interior && [imin - 1, imin].iter().all(|&i| slopes.get(i).is_some_and(|s| s.abs() <= FLAT_SLOPE));
    let (b, tau_b) = if flat { (Some(amin / FLICKER_FACTOR), Some(curve.tau[imin])) } else { (None, None) };
    let b_upper = (interior && !flat).then_some(amin / FLICKER_FACTOR);
    // K: a +½ stretch after the minimum.
    let walk: Vec<usize> = if interior {
        slopes
            .iter()
            .enumerate()
            .skip(imin)
            .filter(|(_, s)| (0.25..=0.75).contains(*s))
            .flat_map(|(i, _)| [i, i + 1])
            .collect()
    } else {
        Vec::new()
    };
    let (k, k_interval) = read(walk, &|i| (3.0 / curve.tau[i]).sqrt());
    AxisNoise { curve, n, n_interval, k, k_interval, b, tau_b, b_upper, tau_max }
}

/// The curve and coefficients of one axis at `ms` cluster sizes.
pub fn axis(y: &[f64], rate_hz: f64, ms: &[usize]) -> AxisNoise {
    coefficients(overlapping(y, 1.0 / rate_hz, ms))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};

    fn close(a: f64, b: f64, digits: i32) -> bool {
        (a - b).abs() <= 0.5 * 10f64.powi(-digits + 1) * b.abs().max(1e-300)
    }

    #[test]
    fn nist_sp1065_nine_point_set() {
        let y = [892.0, 809.0, 823.0, 798.0, 671.0, 644.0, 883.0, 903.0, 677.0];
        let a = non_overlapping(&y, 1.0, &[1, 2]);
        assert!(close(a.adev[0], 91.22945, 7) && close(a.adev[1], 115.8082, 7), "{:?}", a.adev);
        let o = overlapping(&y, 1.0, &[1, 2]);
        assert!(close(o.adev[0], 91.22945, 7) && close(o.adev[1], 85.95287, 7), "{:?}", o.adev);
    }

    #[test]
    fn nist_sp1065_thousand_point_set() {
        // The set starts with n₀ itself.
        let mut n: u64 = 1_234_567_890;
        let y: Vec<f64> = (0..1000)
            .map(|_| {
                let v = n as f64 / 2_147_483_647.0;
                n = (16807 * n) % 2_147_483_647;
                v
            })
            .collect();
        let a = non_overlapping(&y, 1.0, &[1, 10, 100]);
        for (got, want) in a.adev.iter().zip([0.2922319, 0.09965736, 0.03897804]) {
            assert!(close(*got, want, 7), "ADEV {got} vs {want}");
        }
        let o = overlapping(&y, 1.0, &[1, 10, 100]);
        for (got, want) in o.adev.iter().zip([0.2922319, 0.09159953, 0.03241343]) {
            assert!(close(*got, want, 7), "OADEV {got} vs {want}");
        }
    }

    #[test]
    fn white_noise_and_random_walk_are_recovered() {
        // N = 0.01 /√Hz white noise plus K = 2e-4 rate random walk at 100 Hz for 4 h.
        let (fs, secs): (f64, f64) = (100.0, 4.0 * 3600.0);
        let (n_true, k_true) = (0.01, 2e-4);
        let mut rng = rand::rngs::StdRng::seed_from_u64(9);
        let mut walk = 0.0;
        let y: Vec<f64> = (0..(fs * secs) as usize)
            .map(|_| {
                let z: f64 = StandardNormal.sample(&mut rng);
                let w: f64 = StandardNormal.sample(&mut rng);
                walk += k_true / fs.sqrt() * w;
                n_true * fs.sqrt() * z + walk
            })
            .collect();
        let a = axis(&y, fs, &log_sizes(y.len(), 10));
        let n = a.n.expect("white noise seen");
        let k = a.k.expect("rate random walk seen");
        assert!((n / n_true - 1.0).abs() < 0.05, "N {n} vs {n_true}");
        assert!((k / k_true - 1.0).abs() < 0.3, "K {k} vs {k_true}");
    }

    #[test]
    fn streamed_deviation_equals_the_whole_one() {
        // White noise on an offset with a random walk, in uneven blocks, past the ring's wrap.
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        let mut walk = 0.0;
        let y: Vec<f64> = (0..300_000)
            .map(|_| {
                walk += 1e-3 * <StandardNormal as Distribution<f64>>::sample(&StandardNormal, &mut rng);
                9.81 + 0.02 * <StandardNormal as Distribution<f64>>::sample(&StandardNormal, &mut rng) + walk
            })
            .collect();
        let ms = log_sizes(y.len(), 10);
        let whole = overlapping(&y, 0.01, &ms);
        let mut s = Streaming::new(&ms);
        let mut rest = &y[..];
        for size in [1usize, 7, 70_000, 150_001].iter().cycle() {
            if rest.is_empty() {
                break;
            }
            let (a, b) = rest.split_at((*size).min(rest.len()));
            s.push(a);
            rest = b;
        }
        assert_eq!(s.len(), y.len());
        let streamed = s.curve(0.01, 2.0);
        assert_eq!(streamed.tau, whole.tau);
        assert_eq!(streamed.clusters, whole.clusters);
        for (a, b) in streamed.adev.iter().zip(&whole.adev) {
            assert!((a / (2.0 * b) - 1.0).abs() < 1e-9, "{a} vs 2 × {b}");
        }
    }

    #[test]
    fn a_short_white_recording_shows_no_random_walk_nor_minimum() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        let y: Vec<f64> = (0..20_000).map(|_| StandardNormal.sample(&mut rng)).collect();
        let a = axis(&y, 100.0, &log_sizes(y.len(), 10));
        assert!(a.n.is_some());
        assert_eq!((a.k, a.b), (None, None), "{a:?}");
        assert!((a.tau_max - 20.0).abs() < 1.0, "{}", a.tau_max);
        assert!(a.random_walk_upper_bound().is_some_and(|k| k > 0.0));
    }
}
