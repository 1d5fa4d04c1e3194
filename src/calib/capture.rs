//! Live capture: a bounded buffer of recent samples with a stillness detector, the
//! captured poses, the 30 targets and the choice of the next one.
//!
//! Stillness follows the recording detector: the norm of the per-axis variances
//! over the last `window_s` seconds is compared with `still_k` × the noise floor
//! measured in the still check. A pose is the mean of the last `capture_s` seconds
//! once the IMU has been still that long.
//!
//! The next target is, by default, the pending one that adds the most information
//! about the parameters (D-optimal: the largest `ln(1 + jᵀ A⁻¹ j / σ_r²)` where `A`
//! is the information of the poses so far plus a weak prior and `j` the Jacobian row
//! a pose at that target would give), divided by `1 + turn/45°` so that the hand is
//! not sent across the sphere for a small gain. [`TargetOrder::Nearest`] picks the
//! closest pending target instead.

use std::collections::VecDeque;

use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};

use super::detect::{mean_std, variance_norm};
use super::fit::{Residual, residual_and_gradient};
use super::model::{N_PARAMS, PARAM_NAMES, Params};
use super::plan::{angle_deg, normalize};

/// How the next target is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum TargetOrder {
    /// The most informative pending target, weighed against the turn.
    #[default]
    Informative,
    /// The nearest pending target.
    Nearest,
}

/// How poses are captured.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CaptureMode {
    /// Towards Plumb's targets, one after the other (a hand).
    #[default]
    Guided,
    /// Every still interval of at least the capture time, at least the minimum separation
    /// from every captured pose, with no targets (a robot, a fixture, a replayed recording).
    Free,
}

impl CaptureMode {
    /// The procedure label a session in this mode gets by default.
    pub fn default_procedure(self) -> &'static str {
        match self {
            CaptureMode::Guided => "hand",
            CaptureMode::Free => "robot",
        }
    }

    pub fn word(self) -> &'static str {
        match self {
            CaptureMode::Guided => "guided",
            CaptureMode::Free => "free",
        }
    }
}

/// Capture settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct CaptureSettings {
    /// Guided towards targets, or free.
    pub mode: CaptureMode,
    /// Auto-capture when the reading is within this angle of the next target, degrees.
    pub tolerance_deg: f64,
    /// Still time averaged into a pose, s.
    pub capture_s: f64,
    /// A new pose must be at least this far from every captured one, degrees.
    pub min_separation_deg: f64,
    /// Stillness window, s.
    pub window_s: f64,
    /// Stillness threshold as a multiple of the noise floor's variance norm.
    pub still_k: f64,
    /// Capture by itself when on target and still.
    pub auto_capture: bool,
    /// Target order.
    pub order: TargetOrder,
}

impl Default for CaptureSettings {
    fn default() -> Self {
        Self {
            mode: CaptureMode::Guided,
            tolerance_deg: 12.0,
            capture_s: 2.0,
            min_separation_deg: 8.0,
            window_s: 1.0,
            still_k: 5.0,
            auto_capture: true,
            order: TargetOrder::Informative,
        }
    }
}

/// The noise floor from the still check.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct NoiseFloor {
    /// Per-axis standard deviation, input units.
    pub std: [f64; 3],
    /// Norm of the per-axis variances, input units².
    pub variance_norm: f64,
    /// Mean reading during the check (input units).
    pub mean: [f64; 3],
    /// Samples used.
    pub samples: usize,
}

impl NoiseFloor {
    /// Measure from samples of a still IMU; `None` for fewer than 10 samples.
    pub fn measure(samples: &[[f64; 3]]) -> Option<Self> {
        if samples.len() < 10 {
            return None;
        }
        let (mean, std) = mean_std(samples);
        Some(Self { std, variance_norm: variance_norm(samples), mean, samples: samples.len() })
    }

    /// RMS of the three axes' standard deviations.
    pub fn rms(&self) -> f64 {
        ((self.std[0].powi(2) + self.std[1].powi(2) + self.std[2].powi(2)) / 3.0).sqrt()
    }
}

/// The last seconds of samples, bounded, with running window sums for stillness.
#[derive(Debug, Clone)]
pub struct LiveBuffer {
    samples: VecDeque<(f64, [f64; 3])>,
    capacity: usize,
    rate_hz: f64,
    keep_s: f64,
    window_s: f64,
    window: usize,
    shift: [f64; 3],
    sum: [f64; 3],
    sum2: [f64; 3],
    in_window: usize,
    pushes: u64,
    still_since: Option<f64>,
    threshold: f64,
    /// Time of the last sample the device flagged as clipped: no still window holds it.
    last_clip: Option<f64>,
    /// Free capture: still runs of at least this long (s), from this time on, are noted.
    note_runs: Option<(f64, f64)>,
    /// The current still run has been noted.
    run_noted: bool,
    /// Still runs noted since the last take: (start, end) s.
    runs: Vec<(f64, f64)>,
}

impl LiveBuffer {
    /// A buffer keeping `keep_s` seconds at `rate_hz` (at most 200 000 samples) with a
    /// stillness window of `window_s`.
    pub fn new(rate_hz: f64, keep_s: f64, window_s: f64) -> Self {
        let capacity = ((keep_s * rate_hz).ceil() as usize).clamp(16, 200_000);
        let window = ((window_s * rate_hz).round() as usize).clamp(3, capacity);
        Self {
            samples: VecDeque::with_capacity(capacity),
            capacity,
            rate_hz,
            keep_s,
            window_s,
            window,
            shift: [0.0; 3],
            sum: [0.0; 3],
            sum2: [0.0; 3],
            in_window: 0,
            pushes: 0,
            still_since: None,
            threshold: f64::INFINITY,
            last_clip: None,
            note_runs: None,
            run_noted: false,
            runs: Vec::new(),
        }
    }

    /// Note every still run that lasts `seconds` (counted from `from` at the earliest), as
    /// the samples arrive, whatever the frame rate (free capture); `None` stops.
    pub fn note_still_runs(&mut self, runs: Option<(f64, f64)>) {
        if self.note_runs != runs {
            self.note_runs = runs;
            self.run_noted = false;
            self.runs.clear();
        }
    }

    /// The still runs noted since the last call: (start, end) s, each `seconds` long or more.
    pub fn take_still_runs(&mut self) -> Vec<(f64, f64)> {
        std::mem::take(&mut self.runs)
    }

    /// Add a sample the device flagged as clipped: the stillness starts again after it, so
    /// it is never averaged into a pose.
    pub fn push_clipped(&mut self, t: f64, v: [f64; 3]) {
        self.last_clip = Some(t);
        self.push(t, v);
    }

    /// Set the stillness threshold on the window variance norm.
    pub fn set_threshold(&mut self, threshold: f64) {
        self.threshold = threshold;
        self.still_since = None;
    }

    /// The threshold in use.
    pub fn threshold(&self) -> f64 {
        self.threshold
    }

    /// Add a sample.
    pub fn push(&mut self, t: f64, v: [f64; 3]) {
        if self.samples.is_empty() {
            self.shift = v;
        }
        self.samples.push_back((t, v));
        self.add(v, 1.0);
        self.in_window += 1;
        if self.in_window > self.window {
            let old = self.samples[self.samples.len() - 1 - self.window].1;
            self.add(old, -1.0);
            self.in_window -= 1;
        }
        while self.samples.len() > self.capacity {
            self.samples.pop_front();
        }
        self.pushes += 1;
        if self.pushes.is_multiple_of(4096) {
            self.reanchor();
        }
        let still = self.in_window >= self.window
            && self.variance_norm() < self.threshold
            && self.last_clip.is_none_or(|c| self.window_start_time() > c);
        self.still_since = match (still, self.still_since) {
            (true, Some(s)) => Some(s),
            (true, None) => Some(self.window_start_time()),
            (false, _) => None,
        };
        match (self.still_since, self.note_runs) {
            (None, _) => self.run_noted = false,
            (Some(since), Some((seconds, from))) if !self.run_noted => {
                let start = since.max(from);
                if t - start >= seconds {
                    self.runs.push((start, t));
                    self.run_noted = true;
                }
            }
            _ => {}
        }
    }

    fn add(&mut self, v: [f64; 3], sign: f64) {
        for a in 0..3 {
            let d = v[a] - self.shift[a];
            self.sum[a] += sign * d;
            self.sum2[a] += sign * d * d;
        }
    }

    fn reanchor(&mut self) {
        let n = self.samples.len();
        let Some(last) = self.samples.back() else { return };
        self.shift = last.1;
        self.sum = [0.0; 3];
        self.sum2 = [0.0; 3];
        let start = n - self.in_window;
        for i in start..n {
            let v = self.samples[i].1;
            self.add(v, 1.0);
        }
    }

    fn window_start_time(&self) -> f64 {
        let n = self.samples.len();
        self.samples.get(n - self.in_window).map(|s| s.0).unwrap_or(0.0)
    }

    /// Norm of the per-axis variances over the last window (∞ until the window is full).
    pub fn variance_norm(&self) -> f64 {
        if self.in_window < self.window || self.in_window < 2 {
            return f64::INFINITY;
        }
        let n = self.in_window as f64;
        let mut q = 0.0;
        for a in 0..3 {
            let var = ((self.sum2[a] - self.sum[a] * self.sum[a] / n) / (n - 1.0)).max(0.0);
            q += var * var;
        }
        q.sqrt()
    }

    /// How long the IMU has been still, s (0 when moving).
    pub fn still_for_s(&self) -> f64 {
        match (self.still_since, self.samples.back()) {
            (Some(s), Some(last)) => (last.0 - s).max(0.0),
            _ => 0.0,
        }
    }

    /// Mean of the last `window` samples (the smoothed latest reading).
    pub fn smoothed(&self, samples: usize) -> Option<[f64; 3]> {
        let n = self.samples.len();
        if n == 0 {
            return None;
        }
        let k = samples.clamp(1, n);
        let mut m = [0.0; 3];
        for (_, v) in self.samples.range(n - k..) {
            for a in 0..3 {
                m[a] += v[a] / k as f64;
            }
        }
        Some(m)
    }

    /// Samples with time ≥ `since`.
    pub fn since(&self, since: f64) -> impl Iterator<Item = &(f64, [f64; 3])> {
        let start = self.samples.partition_point(|s| s.0 < since);
        self.samples.range(start..)
    }

    /// The sample rate the buffer is sized for, Hz.
    pub fn rate_hz(&self) -> f64 {
        self.rate_hz
    }

    /// The same buffer sized for another sample rate (a live device's measured one), with
    /// the samples it holds and its threshold.
    pub fn resized(&self, rate_hz: f64) -> LiveBuffer {
        let mut b = LiveBuffer::new(rate_hz, self.keep_s, self.window_s);
        b.threshold = self.threshold;
        b.last_clip = self.last_clip;
        for (t, v) in &self.samples {
            b.push(*t, *v);
        }
        (b.note_runs, b.run_noted) = (self.note_runs, self.run_noted);
        b
    }

    /// An empty buffer with the same size and threshold.
    pub fn emptied(&self) -> LiveBuffer {
        let mut b = LiveBuffer::new(self.rate_hz, self.keep_s, self.window_s);
        b.threshold = self.threshold;
        b
    }

    /// Time of the newest sample.
    pub fn last_time(&self) -> Option<f64> {
        self.samples.back().map(|s| s.0)
    }

    /// Number of samples held (bounded by the capacity).
    pub fn len(&self) -> usize {
        self.samples.len()
    }

    /// Whether empty.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }

    /// The capacity in samples.
    pub fn capacity(&self) -> usize {
        self.capacity
    }
}

/// A captured static pose.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    pub t_start: f64,
    pub t_end: f64,
    /// Mean reading, input units.
    pub mean: [f64; 3],
    /// Per-axis standard deviation, input units.
    pub std: [f64; 3],
    /// The target this pose was taken for, if any.
    pub target: Option<usize>,
    /// The raw samples averaged into the pose.
    pub raw: Vec<[f64; 3]>,
    /// Left out of the fit by the user.
    #[serde(default)]
    pub excluded: bool,
    /// Mean sensor temperature over the pose, °C, when the device reports one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub temp_c: Option<f64>,
    /// Mean magnetic field over the pose, as the device sent it, when it has a magnetometer.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mag: Option<[f64; 3]>,
}

impl Pose {
    /// Build from raw samples with their time span.
    pub fn from_samples(t_start: f64, t_end: f64, raw: Vec<[f64; 3]>, target: Option<usize>) -> Self {
        let (mean, std) = mean_std(&raw);
        Self { t_start, t_end, mean, std, target, raw, excluded: false, temp_c: None, mag: None }
    }

    /// Unit direction of the mean reading ("up" in the sensor frame).
    pub fn direction(&self) -> [f64; 3] {
        normalize(self.mean)
    }
}

/// Why a capture was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Refusal {
    #[error("hold still: still for {still_s:.1} s of the {needed_s:.1} s needed")]
    NotStill { still_s: f64, needed_s: f64 },
    #[error("too close to pose #{pose} ({angle_deg:.1}° < {min_deg:.0}°): turn to a new orientation")]
    TooClose { pose: usize, angle_deg: f64, min_deg: f64 },
    #[error("no samples yet")]
    NoData,
}

/// The next target and why.
#[derive(Debug, Clone, PartialEq)]
pub struct NextTarget {
    pub index: usize,
    /// Angle from the current reading, degrees.
    pub angle_deg: f64,
    /// Plain words: why this target.
    pub reason: String,
}

/// Pending, captured or skipped, per target.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TargetState {
    Pending,
    Captured,
    Skipped,
}

/// Target states: captured when a kept pose lies within `tolerance_deg`.
pub fn target_states(targets: &[[f64; 3]], poses: &[Pose], skipped: &[bool], tolerance_deg: f64) -> Vec<TargetState> {
    let dirs: Vec<[f64; 3]> = poses.iter().map(Pose::direction).collect();
    let cov = super::plan::coverage(targets, &dirs, tolerance_deg);
    (0..targets.len())
        .map(|i| {
            if cov[i].is_some() || poses.iter().any(|p| p.target == Some(i)) {
                TargetState::Captured
            } else if skipped.get(i).copied().unwrap_or(false) {
                TargetState::Skipped
            } else {
                TargetState::Pending
            }
        })
        .collect()
}

/// Check a new pose against the captured ones.
pub fn check_separation(poses: &[Pose], dir: [f64; 3], min_deg: f64) -> Result<(), Refusal> {
    for (i, p) in poses.iter().enumerate() {
        let a = angle_deg(p.direction(), dir);
        if a < min_deg {
            return Err(Refusal::TooClose { pose: i + 1, angle_deg: a, min_deg });
        }
    }
    Ok(())
}

/// Prior 1σ of each parameter, for the information of a pose set: scales 5 %,
/// misalignments 0.02 rad, biases 5 % of g.
fn prior_sigma(p: &Params, g: f64) -> [f64; N_PARAMS] {
    let x = p.to_array();
    std::array::from_fn(|i| match i {
        0..=2 => 0.05 * x[i].abs().max(1e-9),
        3..=5 => 0.02,
        _ => 0.05 * g * x[i - 6].abs().max(1e-9),
    })
}

/// The rotation a turn between two up-directions shows the gyroscope, per sensor axis:
/// (θ·aᵢ)² with θ the angle (rad) and a the unit axis of the shortest turn.
fn turn_load(from: [f64; 3], to: [f64; 3]) -> [f64; 3] {
    let (u, v) = (normalize(from), normalize(to));
    let c = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]];
    let s = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
    if s < 1e-12 {
        return [0.0; 3];
    }
    let theta = s.atan2(u[0] * v[0] + u[1] * v[1] + u[2] * v[2]);
    c.map(|ci| (theta * ci / s).powi(2))
}

/// Choose the next target among `pending` (indices into `targets`); with `gyro`, also
/// weigh what the gyroscope still lacks: the turns
/// between the poses so far (in the order they were taken) load each sensor axis with
/// (θ·aᵢ)²; a target whose turn loads the least-loaded axes scores up to 1.5× more.
#[allow(clippy::too_many_arguments)]
pub fn next_target(
    targets: &[[f64; 3]],
    pending: &[usize],
    poses: &[[f64; 3]],
    current_up: [f64; 3],
    params: &Params,
    g: f64,
    pose_sigma: f64,
    order: TargetOrder,
    gyro: bool,
) -> Option<NextTarget> {
    let angle = |i: usize| angle_deg(targets[i], current_up);
    if order == TargetOrder::Nearest {
        let i = *pending.iter().min_by(|a, b| angle(**a).total_cmp(&angle(**b)))?;
        return Some(NextTarget { index: i, angle_deg: angle(i), reason: "nearest pending target".into() });
    }
    let prior = prior_sigma(params, g);
    let sr2 = (2.0 * g * pose_sigma.max(1e-5)).powi(2);
    let row = |mean: [f64; 3]| -> SVector<f64, N_PARAMS> {
        let (_, r) = residual_and_gradient(params, mean, g, Residual::Squared);
        SVector::from_fn(|i, _| r[i] * prior[i])
    };
    let mut a = SMatrix::<f64, N_PARAMS, N_PARAMS>::identity();
    for m in poses {
        let j = row(*m);
        a += j * j.transpose() / sr2;
    }
    let a_inv = a.try_inverse()?;
    // The gyroscope's load per axis so far, with a prior of one 30° turn about each.
    let seen = poses.windows(2).fold([(30f64.to_radians()).powi(2); 3], |acc, w| {
        let l = turn_load(w[0], w[1]);
        [acc[0] + l[0], acc[1] + l[1], acc[2] + l[2]]
    });
    // (factor up to 1.5, the axis this turn adds most to relative to what was seen)
    let gyro_factor = |d: [f64; 3]| -> (f64, usize) {
        let l = turn_load(current_up, d);
        let novelty: f64 = (0..3).map(|i| l[i] / seen[i]).sum();
        let axis = (0..3).max_by(|a, b| (l[*a] / seen[*a]).total_cmp(&(l[*b] / seen[*b]))).unwrap_or(0);
        (if gyro { 1.0 + 0.5 * novelty / (1.0 + novelty) } else { 1.0 }, axis)
    };
    let mut best: Option<(usize, f64, usize, usize)> = None;
    let mut best_without: Option<(usize, f64)> = None;
    for &i in pending {
        let d = targets[i];
        let mean = params.distort([g * d[0], g * d[1], g * d[2]]);
        let j = row(mean);
        let aj = a_inv * j;
        let q = j.dot(&aj);
        let gain = (1.0 + q / sr2).ln();
        let (gf, axis) = gyro_factor(d);
        let base = gain / (1.0 + angle(i) / 45.0);
        let score = base * gf;
        if best_without.is_none_or(|b| base > b.1) {
            best_without = Some((i, base));
        }
        // The parameter whose variance this pose reduces most, relatively.
        let reduction = |k: usize| aj[k] * aj[k] / (sr2 + q) / a_inv[(k, k)];
        let k = (0..N_PARAMS).max_by(|x, y| reduction(*x).total_cmp(&reduction(*y))).unwrap_or(0);
        if best.is_none_or(|b| score > b.1) {
            best = Some((i, score, k, axis));
        }
    }
    let (i, _, k, axis) = best?;
    // The gyroscope decided when the accelerometer alone would have chosen another target.
    let for_gyro = best_without.is_some_and(|b| b.0 != i);
    let sigma_now = a_inv[(k, k)].sqrt() * prior[k];
    let what = match k {
        3..=5 => format!("σ now {:.2} mrad", 1000.0 * sigma_now),
        0..=2 => format!("σ now {:.2} %", 100.0 * sigma_now / params.to_array()[k].abs().max(1e-12)),
        _ => format!("σ now {:.2} mg", 1000.0 * sigma_now / (g * params.to_array()[k - 6].abs().max(1e-12))),
    };
    let mut reason = format!("best pins down {} ({what})", PARAM_NAMES[k]);
    if for_gyro {
        reason += &format!(", turning about {}, which the gyroscope has seen least", ["x", "y", "z"][axis]);
    }
    Some(NextTarget { index: i, angle_deg: angle(i), reason })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::plan::icosidodecahedron;

    #[test]
    fn buffer_is_bounded_and_detects_stillness() {
        let mut b = LiveBuffer::new(100.0, 10.0, 1.0);
        b.set_threshold(1e-3);
        for i in 0..5000 {
            let t = i as f64 / 100.0;
            let moving = (20.0..25.0).contains(&t);
            let v =
                if moving { [t.sin(), t.cos(), 9.8] } else { [0.0, 0.0, 9.8 + if i % 2 == 0 { 1e-3 } else { -1e-3 }] };
            b.push(t, v);
            if (t - 24.0).abs() < 1e-9 {
                assert_eq!(b.still_for_s(), 0.0);
            }
        }
        assert!(b.len() <= b.capacity() && b.capacity() == 1000);
        // still since about t = 25 (the window start after the motion ended)
        assert!((b.still_for_s() - (49.99 - 25.0)).abs() < 0.05, "{}", b.still_for_s());
    }

    #[test]
    fn informative_order_prefers_unseen_directions() {
        let targets = icosidodecahedron();
        let p = Params::default();
        let g = 9.81;
        // Poses along +z only: an x or y direction should come next, not a neighbour of +z.
        let poses = vec![[0.0, 0.0, g], [0.0, 0.3, 9.8]];
        let pending: Vec<usize> = (0..targets.len()).collect();
        let n = next_target(&targets, &pending, &poses, [0.0, 0.0, 1.0], &p, g, 1e-3, TargetOrder::Informative, false)
            .unwrap();
        assert!(targets[n.index][2] < 0.9, "picked {:?}", targets[n.index]);
        assert!(n.reason.starts_with("best pins down"));
        let near =
            next_target(&targets, &pending, &poses, [0.0, 0.0, 1.0], &p, g, 1e-3, TargetOrder::Nearest, false).unwrap();
        // With a gyroscope: after turns only about x, a target reached by turning about y or z wins.
        let about_x = [[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]];
        let load = about_x.windows(2).fold([0.0; 3], |a, w| {
            let l = turn_load(w[0], w[1]);
            [a[0] + l[0], a[1] + l[1], a[2] + l[2]]
        });
        assert!(load[0] > 5.0 && load[1] < 1e-9 && load[2] < 1e-9, "{load:?}");
        let cand = [0usize, 1];
        let dirs = [[0.0, 1.0 / 2f64.sqrt(), 1.0 / 2f64.sqrt()], [1.0 / 2f64.sqrt(), 0.0, 1.0 / 2f64.sqrt()]];
        let pick =
            next_target(&dirs, &cand, &about_x, [0.0, 1.0, 0.0], &p, g, 1e-3, TargetOrder::Informative, true).unwrap();
        // From +y, the first candidate needs a turn about x (seen plenty), the second about y and z.
        let fx = turn_load([0.0, 1.0, 0.0], dirs[0]);
        assert!(fx[0] > 0.5, "{fx:?}");
        assert_eq!(pick.index, 1, "{pick:?}");
        let without =
            next_target(&dirs, &cand, &about_x, [0.0, 1.0, 0.0], &p, g, 1e-3, TargetOrder::Informative, false).unwrap();
        assert_eq!(without.index, 0, "without the gyroscope the accelerometer's choice stands: {without:?}");
        assert!(pick.reason.contains("the gyroscope has seen least"), "{}", pick.reason);
        assert_eq!(near.index, 4, "+z is target 4");
    }

    #[test]
    fn separation_refuses_close_poses() {
        let p = Pose::from_samples(0.0, 2.0, vec![[0.0, 0.0, 9.8]; 10], None);
        assert!(check_separation(std::slice::from_ref(&p), [0.0, 0.5, 9.8], 8.0).is_err());
        assert!(check_separation(&[p], [0.0, 3.0, 9.8], 8.0).is_ok());
    }
}
