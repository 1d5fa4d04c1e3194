//! A virtual IMU with known truth, carried by a virtual hand.
//!
//! The hand holds the IMU so that the accelerometer's "up" direction (the direction
//! of the specific force a resting accelerometer measures, opposite to gravity) is a
//! unit vector `d` in the sensor frame; the true specific force is `g·d` plus the
//! linear acceleration of the hand while it moves. The sensor reports
//! `f_m = K T f + b + n` (the forward form of the model, see [`Params::distort`]) with
//! white noise `n` of density `D` µg/√Hz, i.e. a per-sample 1σ of `D·√(f_s/2)`.
//!
//! Moves between orientations take `move_s` seconds along the great circle with a
//! smooth-step profile and a sine-shaped linear-acceleration bump; while holding, a
//! slow hand tremor (an Ornstein–Uhlenbeck wobble of `tremor_deg`) tilts the IMU a
//! little, which changes the direction of a reading but not its magnitude.
//!
//! Everything is driven by a seeded RNG and a sample counter: the same seed gives the
//! same samples, with no clock involved.

use rand::{Rng, SeedableRng, rngs::StdRng};
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use super::gravity::STANDARD_GRAVITY_MPS2;
use super::model::Params;
use super::plan::{normalize, targets};
use super::recording::{Recording, Units};

/// Settings of the virtual IMU and hand.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SimConfig {
    /// RNG seed.
    pub seed: u64,
    /// Sample rate, Hz.
    pub rate_hz: f64,
    /// White-noise density, µg/√Hz.
    pub noise_ug_per_rt_hz: f64,
    /// Gravity magnitude, m/s².
    pub gravity_mps2: f64,
    /// Duration of a move between orientations, s.
    pub move_s: f64,
    /// Peak linear acceleration of the hand during a move, m/s².
    pub move_accel_mps2: f64,
    /// RMS tremor tilt while holding, degrees.
    pub tremor_deg: f64,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            seed: 1,
            rate_hz: 100.0,
            noise_ug_per_rt_hz: 150.0,
            gravity_mps2: STANDARD_GRAVITY_MPS2,
            move_s: 1.5,
            move_accel_mps2: 1.5,
            tremor_deg: 0.05,
        }
    }
}

impl SimConfig {
    /// Per-sample noise 1σ, m/s².
    pub fn noise_sigma_mps2(&self) -> f64 {
        self.noise_ug_per_rt_hz * 1e-6 * STANDARD_GRAVITY_MPS2 * (self.rate_hz / 2.0).sqrt()
    }
}

/// Random truth in realistic MEMS ranges: scales 1 ± 2 %, misalignments ± 0.6°
/// (± 0.01 rad), biases ± 0.3 m/s² (≈ ± 30 mg). Units: m/s² in, m/s² out.
pub fn random_truth(seed: u64) -> Params {
    let mut rng = StdRng::seed_from_u64(seed ^ 0x0074_7275_7468);
    let mut u = |a: f64| rng.random_range(-a..=a);
    Params::from_array([1.0 + u(0.02), 1.0 + u(0.02), 1.0 + u(0.02), u(0.01), u(0.01), u(0.01), u(0.3), u(0.3), u(0.3)])
}

/// The truth of a m/s² simulation expressed for a raw-count device with `counts_per_g`.
pub fn truth_in_counts(truth: &Params, counts_per_g: f64) -> Params {
    let c = counts_per_g / STANDARD_GRAVITY_MPS2;
    let mut x = truth.to_array();
    for i in [0, 1, 2, 6, 7, 8] {
        x[i] *= c;
    }
    Params::from_array(x)
}

#[derive(Debug, Clone, Copy)]
enum Hand {
    Holding,
    Moving { from: [f64; 3], to: [f64; 3], start: u64, samples: u64 },
}

/// The virtual IMU, one sample at a time.
pub struct Simulator {
    config: SimConfig,
    truth: Params,
    rng: StdRng,
    noise_sigma: f64,
    index: u64,
    dir: [f64; 3],
    hand: Hand,
    wobble: [f64; 2],
    move_axis: [f64; 3],
}

impl Simulator {
    /// A simulator resting with `+z` up.
    pub fn new(config: SimConfig, truth: Params) -> Self {
        Self {
            config,
            truth,
            rng: StdRng::seed_from_u64(config.seed),
            noise_sigma: config.noise_sigma_mps2().max(0.0),
            index: 0,
            dir: [0.0, 0.0, 1.0],
            hand: Hand::Holding,
            wobble: [0.0; 2],
            move_axis: [1.0, 0.0, 0.0],
        }
    }

    /// The true parameters.
    pub fn truth(&self) -> &Params {
        &self.truth
    }

    /// The configuration.
    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    /// Time of the next sample, s.
    pub fn time_s(&self) -> f64 {
        self.index as f64 / self.config.rate_hz
    }

    /// The hand's current up-direction in the sensor frame (without tremor).
    pub fn direction(&self) -> [f64; 3] {
        self.dir
    }

    /// Whether the hand is holding still.
    pub fn is_holding(&self) -> bool {
        matches!(self.hand, Hand::Holding)
    }

    /// Start a move to a new up-direction (the hand then holds there).
    pub fn move_to(&mut self, to: [f64; 3]) {
        let to = normalize(to);
        let samples = (self.config.move_s * self.config.rate_hz).round().max(1.0) as u64;
        self.hand = Hand::Moving { from: self.dir, to, start: self.index, samples };
        self.move_axis = normalize(cross(self.dir, to));
    }

    /// Turn the IMU instantly to an up-direction (used when the user drags the simulated IMU).
    pub fn set_direction(&mut self, dir: [f64; 3]) {
        self.dir = normalize(dir);
        self.hand = Hand::Holding;
    }

    /// The next sample: (time s, reading in m/s² with the truth's distortion and noise).
    pub fn next_sample(&mut self) -> (f64, [f64; 3]) {
        let t = self.time_s();
        let g = self.config.gravity_mps2;
        let mut lin = [0.0; 3];
        if let Hand::Moving { from, to, start, samples } = self.hand {
            let s = ((self.index - start) as f64 / samples as f64).min(1.0);
            let eased = s * s * (3.0 - 2.0 * s);
            self.dir = slerp(from, to, eased);
            let bump = self.config.move_accel_mps2 * (2.0 * std::f64::consts::PI * s).sin();
            // Push roughly along the direction of travel, perpendicular to the move axis.
            let along = normalize(cross(self.move_axis, self.dir));
            lin = [bump * along[0], bump * along[1], bump * along[2]];
            if s >= 1.0 {
                self.hand = Hand::Holding;
            }
        }
        // Tremor: an OU process on two tilt angles (radians), time constant 0.5 s.
        let dt = 1.0 / self.config.rate_hz;
        let tau = 0.5;
        let amp = self.config.tremor_deg.to_radians();
        for w in self.wobble.iter_mut() {
            let z: f64 = StandardNormal.sample(&mut self.rng);
            *w += -*w * dt / tau + amp * (2.0 * dt / tau).sqrt() * z;
        }
        let (e1, e2) = perpendiculars(self.dir);
        let d = normalize([
            self.dir[0] + self.wobble[0] * e1[0] + self.wobble[1] * e2[0],
            self.dir[1] + self.wobble[0] * e1[1] + self.wobble[1] * e2[1],
            self.dir[2] + self.wobble[0] * e1[2] + self.wobble[1] * e2[2],
        ]);
        let f = [g * d[0] + lin[0], g * d[1] + lin[1], g * d[2] + lin[2]];
        let mut m = self.truth.distort(f);
        for v in m.iter_mut() {
            let z: f64 = StandardNormal.sample(&mut self.rng);
            *v += self.noise_sigma * z;
        }
        self.index += 1;
        (t, m)
    }
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn perpendiculars(d: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    let helper = if d[0].abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
    let e1 = normalize(cross(d, helper));
    (e1, cross(d, e1))
}

/// Spherical interpolation between unit vectors (antipodes go through a perpendicular).
pub fn slerp(a: [f64; 3], b: [f64; 3], s: f64) -> [f64; 3] {
    let dot = (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]).clamp(-1.0, 1.0);
    let theta = dot.acos();
    if theta < 1e-9 {
        return b;
    }
    let sin = theta.sin();
    if sin < 1e-6 {
        // Antipodal: rotate through any perpendicular.
        let (e1, _) = perpendiculars(a);
        let ang = std::f64::consts::PI * s;
        return normalize([
            a[0] * ang.cos() + e1[0] * ang.sin(),
            a[1] * ang.cos() + e1[1] * ang.sin(),
            a[2] * ang.cos() + e1[2] * ang.sin(),
        ]);
    }
    let wa = ((1.0 - s) * theta).sin() / sin;
    let wb = (s * theta).sin() / sin;
    normalize([wa * a[0] + wb * b[0], wa * a[1] + wb * b[1], wa * a[2] + wb * b[2]])
}

/// A scripted session for `plumb simulate`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Script {
    /// Number of orientations.
    pub poses: usize,
    /// Still time per orientation that a pose can use, s (the hold adds one detector window and a margin).
    pub pose_s: f64,
    /// Still time at the start (on the table, +z up), s.
    pub initial_still_s: f64,
}

impl Default for Script {
    fn default() -> Self {
        Self { poses: 30, pose_s: 2.0, initial_still_s: 30.0 }
    }
}

/// Visit the targets in nearest-neighbour order starting from +z.
pub fn visiting_order(dirs: &[[f64; 3]]) -> Vec<[f64; 3]> {
    let mut left: Vec<[f64; 3]> = dirs.to_vec();
    let mut out = Vec::with_capacity(left.len());
    let mut cur = [0.0, 0.0, 1.0];
    while !left.is_empty() {
        let (i, _) = left
            .iter()
            .enumerate()
            .map(|(i, d)| (i, -(d[0] * cur[0] + d[1] * cur[1] + d[2] * cur[2])))
            .fold((0, f64::INFINITY), |best, x| if x.1 < best.1 { x } else { best });
        cur = left.swap_remove(i);
        out.push(cur);
    }
    out
}

/// Run a scripted session: an initial still on the table, then every target held for
/// `pose_s + 1.5` s with moves between. Values in m/s², or rounded raw counts when
/// `counts_per_g` is given.
pub fn simulate_session(config: SimConfig, truth: Params, script: Script, counts_per_g: Option<f64>) -> Recording {
    let mut sim = Simulator::new(config, truth);
    let hold = ((script.pose_s + 1.5) * config.rate_hz).round() as usize;
    let mv = (config.move_s * config.rate_hz).round() as usize;
    let initial = (script.initial_still_s * config.rate_hz).round() as usize;
    let order = visiting_order(&targets(script.poses));
    let total = initial + order.len() * (hold + mv);
    let mut rec = Recording {
        rate_hz: config.rate_hz,
        units: Some(if counts_per_g.is_some() { Units::Raw } else { Units::Mps2 }),
        ..Default::default()
    };
    rec.times.reserve(total);
    rec.acc.reserve(total);
    let c = counts_per_g.map(|c| c / STANDARD_GRAVITY_MPS2);
    let push = |sim: &mut Simulator, rec: &mut Recording| {
        let (t, m) = sim.next_sample();
        rec.times.push(t);
        rec.acc.push(match c {
            Some(c) => m.map(|v| (v * c).round()),
            None => m,
        });
    };
    for _ in 0..initial {
        push(&mut sim, &mut rec);
    }
    for (i, d) in order.iter().enumerate() {
        if i > 0 || initial == 0 {
            sim.move_to(*d);
        }
        if i == 0 && initial > 0 {
            sim.set_direction(*d);
        }
        for _ in 0..(if i > 0 || initial == 0 { mv } else { 0 }) {
            push(&mut sim, &mut rec);
        }
        for _ in 0..hold {
            push(&mut sim, &mut rec);
        }
    }
    rec
}

/// Pose means for a Monte-Carlo study without simulating each sample: the true reading
/// at each direction plus the noise of an average of `samples` samples.
pub fn pose_means(
    truth: &Params,
    dirs: &[[f64; 3]],
    g: f64,
    sigma_per_sample: f64,
    samples: usize,
    rng: &mut impl Rng,
) -> Vec<[f64; 3]> {
    let s = sigma_per_sample / (samples.max(1) as f64).sqrt();
    dirs.iter()
        .map(|d| {
            let m = truth.distort([g * d[0], g * d[1], g * d[2]]);
            m.map(|v| {
                let z: f64 = StandardNormal.sample(rng);
                v + s * z
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::model::norm3;

    #[test]
    fn same_seed_same_samples() {
        let a =
            simulate_session(SimConfig::default(), random_truth(3), Script { poses: 6, ..Default::default() }, None);
        let b =
            simulate_session(SimConfig::default(), random_truth(3), Script { poses: 6, ..Default::default() }, None);
        assert_eq!(a.acc, b.acc);
        let c = simulate_session(
            SimConfig { seed: 9, ..Default::default() },
            random_truth(3),
            Script { poses: 6, ..Default::default() },
            None,
        );
        assert_ne!(a.acc, c.acc);
    }

    #[test]
    fn resting_reading_matches_truth() {
        let truth = random_truth(5);
        let mut sim =
            Simulator::new(SimConfig { noise_ug_per_rt_hz: 0.0, tremor_deg: 0.0, ..Default::default() }, truth);
        let (_, m) = sim.next_sample();
        let f = truth.apply(m);
        assert!((norm3(f) - STANDARD_GRAVITY_MPS2).abs() < 1e-9);
        assert!((f[2] - STANDARD_GRAVITY_MPS2).abs() < 1e-9);
    }

    #[test]
    fn slerp_reaches_both_ends() {
        let a = [1.0, 0.0, 0.0];
        let b = [0.0, 0.0, -1.0];
        assert!(crate::calib::plan::angle_deg(slerp(a, b, 0.0), a) < 1e-6);
        assert!(crate::calib::plan::angle_deg(slerp(a, b, 1.0), b) < 1e-6);
        assert!((crate::calib::plan::angle_deg(slerp(a, b, 0.5), a) - 45.0).abs() < 1e-6);
        assert!(crate::calib::plan::angle_deg(slerp(a, [-1.0, 0.0, 0.0], 1.0), [-1.0, 0.0, 0.0]) < 1e-6);
    }
}
