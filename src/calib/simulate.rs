//! A virtual IMU with known truth, carried by a virtual hand.
//!
//! The hand holds the IMU so that the accelerometer's "up" direction (the direction
//! of the specific force a resting accelerometer measures, opposite to gravity) is a
//! unit vector `d` in the sensor frame; the true specific force is `g·d` plus the
//! linear acceleration of the hand while it moves. The sensor reports
//! `f_m = K T f + b + n` (the forward form of the model, see [`Params::distort`]) with
//! white noise `n` of density `D` µg/√Hz, i.e. a per-sample 1σ of `D·√f_s` (Kalibr's and the
//! Allan deviation's convention: the curve then reads N = D at τ = 1 s).
//!
//! Moves between orientations take `move_s` seconds along the great circle with a
//! smooth-step profile, a turn about the vertical of up to `yaw_deg` (as hands do) and a
//! sine-shaped linear-acceleration bump; once the hand has picked the IMU up off the
//! table, a slow hand tremor (a smooth tilt of `tremor_deg` RMS, three sines per axis
//! between 0.2 and 1.5 Hz, fading in over a second) tilts it a little, which changes the
//! direction of a reading but not its magnitude.
//!
//! # The gyroscope
//! The hand's orientation is a smooth path, and the simulated gyroscope reads its exact
//! body-frame rate: during a move from up-direction `a` to `b` (rotation about the
//! body-fixed axis `n = a × b/|a × b|` by θ(t), and a turn ψ(t) about the vertical)
//! `ω_hand = −n θ̇ + ψ̇ u(t)` with `u` the up-direction; with the tremor tilt τ(t) on top,
//! `ω = Exp(−τ) ω_hand + J_r(τ) τ̇` and the up-direction is `Exp(−τ) u`. The reading is
//! `ω_m = K T ω + b + drift + n` ([`GyroParams::distort`]) with white noise of density
//! `D` (°/s)/√Hz (per-sample 1σ `D·√f_s`, Kalibr's convention) and a bias random walk.
//!
//! # Random errors beyond white noise (IEEE Std 952's terms, both sensors, off by default)
//! - **Rate random walk** K: the bias integrates white noise, `b_{k+1} = b_k + K √Δt w_k`,
//!   so the Allan deviation rises as `K √(τ/3)`.
//! - **Bias instability** B: flicker (1/f) noise, made as the sum of first-order
//!   Gauss–Markov processes with correlation times `T_j = 10^{j/2}` s from 0.1 s to 10⁴ s,
//!   each stationary with variance `s² = B² ln(√10)/π`. A Gauss–Markov process has the
//!   two-sided PSD `2 s² T/(1 + (2π f T)²)`; summed over log-spaced `T` (ratio r) it is
//!   `s²/(2 f ln r)` between those times, which is IEEE 952's (two-sided) `B²/(2π f)`, whose
//!   Allan variance `4 ∫ S(f) sin⁴(πfτ)/(πfτ)² df` is `(2 ln 2/π) B²`: the deviation is then
//!   flat at `0.664 B` from about 1 s to 10³ s. These draw from an RNG of
//!   their own, so turning them on leaves every other sample of a seed as it was.
//!
//! Everything is driven by seeded RNGs and a sample counter: the same seed gives the
//! same samples, with no clock involved.

use rand::{Rng, SeedableRng, rngs::StdRng};
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use super::gravity::STANDARD_GRAVITY_MPS2;
use super::gyro::{GyroParams, M3, exp_quat, mat_vec, right_jacobian, rotation_matrix, transpose};
use super::model::Params;
use super::plan::{normalize, targets};
use super::recording::{GyroUnits, Recording, Units};

/// Settings of the virtual IMU and hand.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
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
    /// RMS tremor tilt, degrees.
    pub tremor_deg: f64,
    /// Largest turn about the vertical during a move, degrees (each move draws ± this).
    pub yaw_deg: f64,
    /// Gyroscope white-noise density, (°/s)/√Hz.
    pub gyro_noise_dps_per_rt_hz: f64,
    /// Gyroscope bias random walk, (°/s)/√s.
    pub gyro_bias_walk_dps_per_rt_s: f64,
    /// Counts per °/s of a raw-count gyroscope (with raw accelerometer output).
    pub gyro_counts_per_dps: f64,
    /// Accelerometer bias random walk (IEEE 952's K), µg/√s (0: none).
    pub bias_walk_ug_per_rt_s: f64,
    /// Accelerometer bias instability (IEEE 952's B, the flicker floor / 0.664), µg (0: none).
    pub bias_instability_ug: f64,
    /// Gyroscope bias instability (B), °/h (0: none).
    pub gyro_bias_instability_dph: f64,
    /// A magnetometer, when simulated.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mag: Option<MagSim>,
}

/// A simulated magnetometer: its truth (S relative to the field's intensity, R, b in µT), the
/// Earth's field in the world frame (x north, y east, z up; µT) and its white noise, µT.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MagSim {
    pub truth: crate::calib::mag::MagParams,
    pub field_world_ut: [f64; 3],
    pub noise_ut: f64,
}

impl MagSim {
    /// A field of intensity `f_ut` and inclination `inclination_deg` (down positive), pointing north.
    pub fn field(f_ut: f64, inclination_deg: f64) -> [f64; 3] {
        let i = inclination_deg.to_radians();
        [f_ut * i.cos(), 0.0, -f_ut * i.sin()]
    }
}

/// A magnetometer truth drawn from `seed`: S within 10 % of the identity (off-diagonals within
/// ±0.05), R within ±3°, b within ±20 µT.
pub fn random_mag_truth(seed: u64) -> crate::calib::mag::MagParams {
    let mut rng = StdRng::seed_from_u64(seed ^ 0x6d61_6700_0001);
    let mut u = |a: f64| rng.random_range(-a..a);
    crate::calib::mag::MagParams::from_array([
        1.0 + u(0.1),
        1.0 + u(0.1),
        1.0 + u(0.1),
        u(0.05),
        u(0.05),
        u(0.05),
        u(0.05),
        u(0.05),
        u(0.05),
        u(20.0),
        u(20.0),
        u(20.0),
    ])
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
            yaw_deg: 45.0,
            gyro_noise_dps_per_rt_hz: 0.01,
            gyro_bias_walk_dps_per_rt_s: 2e-4,
            gyro_counts_per_dps: 16.4,
            bias_walk_ug_per_rt_s: 0.0,
            bias_instability_ug: 0.0,
            gyro_bias_instability_dph: 0.0,
            mag: None,
        }
    }
}

impl SimConfig {
    /// Per-sample noise 1σ, m/s².
    pub fn noise_sigma_mps2(&self) -> f64 {
        self.noise_ug_per_rt_hz * 1e-6 * STANDARD_GRAVITY_MPS2 * self.rate_hz.sqrt()
    }
}

/// Random truth in realistic MEMS ranges: scales 1 ± 2 %, misalignments ± 0.6°
/// (± 0.01 rad), biases ± 0.3 m/s² (≈ ± 30 mg). Units: m/s² in, m/s² out.
pub fn random_truth(seed: u64) -> Params {
    let mut rng = StdRng::seed_from_u64(seed ^ 0x0074_7275_7468);
    let mut u = |a: f64| rng.random_range(-a..=a);
    Params::from_array([1.0 + u(0.02), 1.0 + u(0.02), 1.0 + u(0.02), u(0.01), u(0.01), u(0.01), u(0.3), u(0.3), u(0.3)])
}

/// Random gyroscope truth: scales 1 ± 2 % (rad/s per rad/s), misalignments ± 10 mrad,
/// biases ± 0.5 °/s (in rad/s).
pub fn random_gyro_truth(seed: u64) -> GyroParams {
    let mut rng = StdRng::seed_from_u64(seed ^ 0x6779_726f);
    let mut u = |a: f64| rng.random_range(-a..=a);
    let b = 0.5f64.to_radians();
    GyroParams::from_array([
        1.0 + u(0.02),
        1.0 + u(0.02),
        1.0 + u(0.02),
        u(0.01),
        u(0.01),
        u(0.01),
        u(0.01),
        u(0.01),
        u(0.01),
        u(b),
        u(b),
        u(b),
    ])
}

/// A rad/s gyroscope truth expressed for a raw-count device with `counts_per_dps`.
pub fn gyro_truth_in_counts(truth: &GyroParams, counts_per_dps: f64) -> GyroParams {
    let c = counts_per_dps * 180.0 / std::f64::consts::PI;
    let mut x = truth.to_array();
    for i in [0, 1, 2, 9, 10, 11] {
        x[i] *= c;
    }
    GyroParams::from_array(x)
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
    /// A move: rotation about the body axis `axis` by `angle` (rad) and a turn `yaw` (rad)
    /// about the vertical, over `samples` samples from `start`.
    Moving {
        from: [f64; 3],
        to: [f64; 3],
        axis: [f64; 3],
        angle: f64,
        yaw: f64,
        start: u64,
        samples: u64,
    },
}

/// The tremor: per axis three sines (amplitude, angular frequency, phase).
#[derive(Debug, Clone, Copy)]
struct Tremor {
    sines: [[(f64, f64, f64); 3]; 3],
}

impl Tremor {
    fn new(rms_deg: f64, rng: &mut StdRng) -> Self {
        // Per axis RMS tremor/√3 from three sines: amplitude tremor·√2/3 each.
        let a = rms_deg.to_radians() * 2f64.sqrt() / 3.0;
        Self {
            sines: std::array::from_fn(|_| {
                std::array::from_fn(|_| {
                    let f = rng.random_range(0.2..1.5) * 2.0 * std::f64::consts::PI;
                    (a, f, rng.random_range(0.0..2.0 * std::f64::consts::PI))
                })
            }),
        }
    }

    /// The tilt rotation vector τ(t) (rad) and its derivative (rad/s).
    fn at(&self, t: f64) -> ([f64; 3], [f64; 3]) {
        let mut tau = [0.0; 3];
        let mut rate = [0.0; 3];
        for (axis, sines) in self.sines.iter().enumerate() {
            for &(a, w, p) in sines {
                let (s, c) = (w * t + p).sin_cos();
                tau[axis] += a * s;
                rate[axis] += a * w * c;
            }
        }
        (tau, rate)
    }
}

/// The virtual IMU, one sample at a time.
pub struct Simulator {
    config: SimConfig,
    truth: Params,
    gyro_truth: GyroParams,
    rng: StdRng,
    gyro_rng: StdRng,
    noise_sigma: f64,
    index: u64,
    dir: [f64; 3],
    hand: Hand,
    tremor: Tremor,
    gyro_drift: [f64; 3],
    /// The slower random errors (rate random walk, bias instability) of both sensors.
    slow: SlowErrors,
    /// A rotation (body rotation vector, rad) the user dragged since the last sample.
    dragged: Option<[f64; 3]>,
    /// When the hand first picked the IMU up off the table (sample index): no tremor before.
    picked_up: Option<u64>,
    /// The sensor's attitude (body → world), integrated from the true rate and held to the
    /// accelerometer's up direction: the magnetometer's field comes from it.
    attitude: nalgebra::UnitQuaternion<f64>,
    mag_rng: StdRng,
    /// The magnetometer's last reading, µT.
    last_mag: Option<[f64; 3]>,
}

impl Simulator {
    /// A simulator resting with `+z` up, with the gyroscope truth of [`random_gyro_truth`].
    pub fn new(config: SimConfig, truth: Params) -> Self {
        Self::with_gyro(config, truth, random_gyro_truth(config.seed))
    }

    /// A simulator with a given gyroscope truth (rad/s form).
    pub fn with_gyro(config: SimConfig, truth: Params, gyro_truth: GyroParams) -> Self {
        let mut gyro_rng = StdRng::seed_from_u64(config.seed ^ 0x6779_726f_0001);
        let tremor = Tremor::new(config.tremor_deg, &mut gyro_rng);
        Self {
            config,
            truth,
            gyro_truth,
            rng: StdRng::seed_from_u64(config.seed),
            gyro_rng,
            noise_sigma: config.noise_sigma_mps2().max(0.0),
            index: 0,
            dir: [0.0, 0.0, 1.0],
            hand: Hand::Holding,
            tremor,
            gyro_drift: [0.0; 3],
            slow: SlowErrors::new(&config),
            dragged: None,
            picked_up: None,
            attitude: nalgebra::UnitQuaternion::identity(),
            mag_rng: StdRng::seed_from_u64(config.seed ^ 0x6d61_6700_0002),
            last_mag: None,
        }
    }

    /// Turns about the vertical from now on are drawn from ± `deg` (a hand turning freely: 180).
    pub fn set_yaw_deg(&mut self, deg: f64) {
        self.config.yaw_deg = deg;
    }

    /// The magnetometer's reading of the last sample (µT), when one is simulated.
    pub fn last_mag(&self) -> Option<[f64; 3]> {
        self.last_mag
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

    /// Start a move to a new up-direction (the hand then holds there), with a turn about
    /// the vertical drawn from ± `yaw_deg`.
    pub fn move_to(&mut self, to: [f64; 3]) {
        let to = normalize(to);
        let samples = (self.config.move_s * self.config.rate_hz).round().max(1.0) as u64;
        let (axis, angle) = great_circle(self.dir, to);
        self.picked_up.get_or_insert(self.index);
        let y = self.config.yaw_deg.to_radians().abs();
        let yaw = if y > 0.0 { self.gyro_rng.random_range(-y..=y) } else { 0.0 };
        self.hand = Hand::Moving { from: self.dir, to, axis, angle, yaw, start: self.index, samples };
    }

    /// The magnetometer's reading at the attitude whose up direction (body frame) is `up`,
    /// then the attitude carried on by the rate `w` over `dt`.
    fn mag_reading(&mut self, ms: &MagSim, up: [f64; 3], w: [f64; 3], dt: f64) -> [f64; 3] {
        use nalgebra::{UnitQuaternion, Vector3};
        // Hold the integrated attitude to the accelerometer's up: the tilt is exact, only the
        // heading may drift (which keeps the dip angle).
        let u_int = self.attitude.inverse() * Vector3::z();
        let d = Vector3::from(up).normalize();
        if let Some(fix) = UnitQuaternion::rotation_between(&d, &u_int) {
            self.attitude *= fix;
        }
        let body = self.attitude.inverse() * Vector3::from(ms.field_world_ut);
        let t = &ms.truth;
        let raw = t.s_matrix().try_inverse().unwrap_or_else(nalgebra::Matrix3::identity)
            * (t.r_matrix().transpose() * body)
            + t.offset();
        self.attitude *= UnitQuaternion::from_scaled_axis(Vector3::from(w) * dt);
        let n = ms.noise_ut.max(0.0);
        std::array::from_fn(|i| {
            let z: f64 = StandardNormal.sample(&mut self.mag_rng);
            raw[i] + n * z
        })
    }

    /// Put the IMU down in an up-direction before any sample (no turn is seen).
    pub fn place(&mut self, dir: [f64; 3]) {
        self.dir = normalize(dir);
        self.attitude =
            nalgebra::UnitQuaternion::rotation_between(&nalgebra::Vector3::from(self.dir), &nalgebra::Vector3::z())
                .unwrap_or_else(|| {
                    nalgebra::UnitQuaternion::from_axis_angle(&nalgebra::Vector3::x_axis(), std::f64::consts::PI)
                });
        self.hand = Hand::Holding;
        self.dragged = None;
    }

    /// Turn the IMU at once to an up-direction (the user dragging the simulated IMU); the
    /// gyroscope sees the turn within the next sample.
    pub fn set_direction(&mut self, dir: [f64; 3]) {
        let dir = normalize(dir);
        let (axis, angle) = great_circle(self.dir, dir);
        self.picked_up.get_or_insert(self.index);
        let before = self.dragged.unwrap_or([0.0; 3]);
        self.dragged = Some(std::array::from_fn(|i| before[i] - axis[i] * angle));
        self.dir = dir;
        self.hand = Hand::Holding;
    }

    /// The next sample: (time s, accelerometer reading in m/s² with the truth's distortion
    /// and noise).
    pub fn next_sample(&mut self) -> (f64, [f64; 3]) {
        let (t, acc, _) = self.next_imu_sample();
        (t, acc)
    }

    /// The next sample of both triads: (time s, accelerometer m/s², gyroscope in rad/s
    /// form with the gyroscope truth's distortion, drift and noise).
    pub fn next_imu_sample(&mut self) -> (f64, [f64; 3], [f64; 3]) {
        let t = self.time_s();
        let dt = 1.0 / self.config.rate_hz;
        let g = self.config.gravity_mps2;
        let mut lin = [0.0; 3];
        let mut w_hand = [0.0; 3];
        if let Hand::Moving { from, to, axis, angle, yaw, start, samples } = self.hand {
            let s = ((self.index - start) as f64 / samples as f64).min(1.0);
            let eased = s * s * (3.0 - 2.0 * s);
            self.dir = slerp(from, to, eased);
            // d(eased)/dt = 6 s (1 − s) / move duration.
            let rate = 6.0 * s * (1.0 - s) / (samples as f64 * dt);
            w_hand = std::array::from_fn(|i| -axis[i] * angle * rate + yaw * rate * self.dir[i]);
            let bump = self.config.move_accel_mps2 * (2.0 * std::f64::consts::PI * s).sin();
            // Push along the direction of travel, perpendicular to the move axis.
            let along = normalize(cross(axis, self.dir));
            lin = [bump * along[0], bump * along[1], bump * along[2]];
            if s >= 1.0 {
                self.hand = Hand::Holding;
                self.dir = to;
            }
        }
        if let Some(r) = self.dragged.take() {
            w_hand = std::array::from_fn(|i| w_hand[i] + r[i] / dt);
        }
        // The tremor tilt τ on top of the hand: sensor = hand · Exp(τ). On the table there
        // is none; it fades in over the first second in the hand (a smooth step r(t)).
        let (mut tau, mut tau_rate) = self.tremor.at(t);
        let held_s = self.picked_up.map(|i| (self.index.saturating_sub(i)) as f64 * dt).unwrap_or(-1.0);
        if held_s < 1.0 {
            let s = held_s.clamp(0.0, 1.0);
            let (r, dr) = (s * s * (3.0 - 2.0 * s), if held_s > 0.0 { 6.0 * s * (1.0 - s) } else { 0.0 });
            tau_rate = std::array::from_fn(|i| r * tau_rate[i] + dr * tau[i]);
            tau = tau.map(|v| r * v);
        }
        let r_tau: M3 = rotation_matrix(exp_quat(tau));
        let back = transpose(&r_tau);
        let d = mat_vec(&back, self.dir);
        let lin_s = mat_vec(&back, lin);
        let f = [g * d[0] + lin_s[0], g * d[1] + lin_s[1], g * d[2] + lin_s[2]];
        let mut m = self.truth.distort(f);
        for v in m.iter_mut() {
            let z: f64 = StandardNormal.sample(&mut self.rng);
            *v += self.noise_sigma * z;
        }
        let w_body = mat_vec(&back, w_hand);
        let w_tremor = mat_vec(&right_jacobian(tau), tau_rate);
        let w: [f64; 3] = std::array::from_fn(|i| w_body[i] + w_tremor[i]);
        if let Some(ms) = self.config.mag {
            self.last_mag = Some(self.mag_reading(&ms, d, w, dt));
        }
        let noise = self.config.gyro_noise_dps_per_rt_hz.to_radians() * self.config.rate_hz.sqrt();
        let walk = self.config.gyro_bias_walk_dps_per_rt_s.to_radians() * dt.sqrt();
        let mut gm = self.gyro_truth.distort(w);
        for i in 0..3 {
            let z: f64 = StandardNormal.sample(&mut self.gyro_rng);
            let zw: f64 = StandardNormal.sample(&mut self.gyro_rng);
            self.gyro_drift[i] += walk * zw;
            gm[i] += self.gyro_drift[i] + noise * z;
        }
        if self.slow.active {
            let (da, dg) = self.slow.step();
            (0..3).for_each(|i| {
                m[i] += da[i];
                gm[i] += dg[i];
            });
        }
        self.index += 1;
        (t, m, gm)
    }
}

/// Correlation times of the Gauss–Markov terms that make flicker noise, s.
const FLICKER_TIMES: [f64; 11] = [0.1, 0.316, 1.0, 3.16, 10.0, 31.6, 100.0, 316.0, 1e3, 3.16e3, 1e4];

/// Flicker noise of bias instability `b` (input units) on three axes, sampled every `dt`.
#[derive(Debug, Clone)]
struct Flicker {
    phi: [f64; 11],
    q: [f64; 11],
    state: [[f64; 11]; 3],
}

impl Flicker {
    fn new(b: f64, dt: f64, rng: &mut StdRng) -> Self {
        let s = b * (10f64.sqrt().ln() / std::f64::consts::PI).sqrt();
        let phi = FLICKER_TIMES.map(|t| (-dt / t).exp());
        let q = phi.map(|p| s * (1.0 - p * p).sqrt());
        // Stationary from the first sample.
        let state = std::array::from_fn(|_| {
            std::array::from_fn(|_| s * <StandardNormal as Distribution<f64>>::sample(&StandardNormal, rng))
        });
        Self { phi, q, state }
    }

    fn step(&mut self, rng: &mut StdRng) -> [f64; 3] {
        std::array::from_fn(|i| {
            let mut sum = 0.0;
            for j in 0..FLICKER_TIMES.len() {
                let w: f64 = StandardNormal.sample(rng);
                self.state[i][j] = self.phi[j] * self.state[i][j] + self.q[j] * w;
                sum += self.state[i][j];
            }
            sum
        })
    }
}

/// Rate random walk and bias instability of both sensors (m/s² and rad/s).
#[derive(Debug, Clone)]
struct SlowErrors {
    active: bool,
    rng: StdRng,
    /// Random-walk step 1σ per sample.
    acc_walk: f64,
    acc_drift: [f64; 3],
    acc_flicker: Option<Flicker>,
    gyro_flicker: Option<Flicker>,
}

impl SlowErrors {
    fn new(c: &SimConfig) -> Self {
        let dt = 1.0 / c.rate_hz;
        let ug = 1e-6 * STANDARD_GRAVITY_MPS2;
        let mut rng = StdRng::seed_from_u64(c.seed ^ 0x736c_6f77);
        let acc_flicker = (c.bias_instability_ug > 0.0).then(|| Flicker::new(c.bias_instability_ug * ug, dt, &mut rng));
        let gyro_flicker = (c.gyro_bias_instability_dph > 0.0)
            .then(|| Flicker::new(c.gyro_bias_instability_dph.to_radians() / 3600.0, dt, &mut rng));
        Self {
            active: c.bias_walk_ug_per_rt_s > 0.0 || acc_flicker.is_some() || gyro_flicker.is_some(),
            rng,
            acc_walk: c.bias_walk_ug_per_rt_s.max(0.0) * ug * dt.sqrt(),
            acc_drift: [0.0; 3],
            acc_flicker,
            gyro_flicker,
        }
    }

    /// This sample's slow errors: accelerometer (m/s²), gyroscope (rad/s).
    fn step(&mut self) -> ([f64; 3], [f64; 3]) {
        if self.acc_walk > 0.0 {
            for d in self.acc_drift.iter_mut() {
                let w: f64 = StandardNormal.sample(&mut self.rng);
                *d += self.acc_walk * w;
            }
        }
        let fa = self.acc_flicker.as_mut().map(|f| f.step(&mut self.rng)).unwrap_or_default();
        let fg = self.gyro_flicker.as_mut().map(|f| f.step(&mut self.rng)).unwrap_or_default();
        (std::array::from_fn(|i| self.acc_drift[i] + fa[i]), fg)
    }
}

/// The body-fixed axis and angle (rad) of the great-circle rotation that takes the
/// up-direction `a` to `b` (as [`slerp`] goes: through a perpendicular for antipodes).
fn great_circle(a: [f64; 3], b: [f64; 3]) -> ([f64; 3], f64) {
    let dot = (a[0] * b[0] + a[1] * b[1] + a[2] * b[2]).clamp(-1.0, 1.0);
    let angle = dot.acos();
    let c = cross(a, b);
    if super::model::norm3(c) > 1e-6 {
        (normalize(c), angle)
    } else if dot > 0.0 {
        ([1.0, 0.0, 0.0], 0.0)
    } else {
        let (e1, _) = perpendiculars(a);
        (normalize(cross(a, e1)), angle)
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
    simulate_imu_session(config, truth, random_gyro_truth(config.seed), script, counts_per_g)
}

/// [`simulate_session`] with a given gyroscope truth (rad/s form); gyroscope values in
/// rad/s, or raw counts at `gyro_counts_per_dps` when `counts_per_g` is given.
pub fn simulate_imu_session(
    config: SimConfig,
    truth: Params,
    gyro_truth: GyroParams,
    script: Script,
    counts_per_g: Option<f64>,
) -> Recording {
    let order = visiting_order(&targets(script.poses));
    let home = order.first().copied().unwrap_or([0.0, 0.0, 1.0]);
    simulate_imu_session_at(config, truth, gyro_truth, &order, home, script, counts_per_g)
}

/// [`simulate_imu_session`] through given directions in the sensor frame, in their order
/// (a robot's program, or a fixture's list turned by its mount), after an initial still at
/// `home` (a pose of its own unless it is the first direction); `script.poses` is not used.
pub fn simulate_imu_session_at(
    config: SimConfig,
    truth: Params,
    gyro_truth: GyroParams,
    order: &[[f64; 3]],
    home: [f64; 3],
    script: Script,
    counts_per_g: Option<f64>,
) -> Recording {
    let mut sim = Simulator::with_gyro(config, truth, gyro_truth);
    let hold = ((script.pose_s + 1.5) * config.rate_hz).round() as usize;
    let mv = (config.move_s * config.rate_hz).round() as usize;
    let initial = (script.initial_still_s * config.rate_hz).round() as usize;
    let total = initial + order.len() * (hold + mv);
    let mut rec = Recording {
        rate_hz: config.rate_hz,
        units: Some(if counts_per_g.is_some() { Units::Raw } else { Units::Mps2 }),
        gyro: Some(Vec::with_capacity(total)),
        gyro_units: Some(if counts_per_g.is_some() { GyroUnits::Raw } else { GyroUnits::Rad }),
        mag: config.mag.map(|_| Vec::with_capacity(total)),
        mag_units: config.mag.map(|_| crate::calib::mag::MagUnits::Ut),
        ..Default::default()
    };
    rec.times.reserve(total);
    rec.acc.reserve(total);
    let c = counts_per_g.map(|c| c / STANDARD_GRAVITY_MPS2);
    let cg = counts_per_g.map(|_| config.gyro_counts_per_dps * 180.0 / std::f64::consts::PI);
    let push = |sim: &mut Simulator, rec: &mut Recording| {
        let (t, m, w) = sim.next_imu_sample();
        rec.times.push(t);
        rec.acc.push(match c {
            Some(c) => m.map(|v| (v * c).round()),
            None => m,
        });
        if let Some(g) = rec.gyro.as_mut() {
            g.push(match cg {
                Some(c) => w.map(|v| (v * c).round()),
                None => w,
            });
        }
        if let (Some(m), Some(v)) = (rec.mag.as_mut(), sim.last_mag()) {
            m.push(v);
        }
    };
    // The IMU lies still at home first; when home is the first direction, that still is
    // the first pose's beginning (for the default targets, +z up).
    if initial > 0 {
        sim.place(home);
    }
    for _ in 0..initial {
        push(&mut sim, &mut rec);
    }
    for (i, d) in order.iter().enumerate() {
        let stays = i == 0 && initial > 0 && super::plan::angle_deg(home, *d) < 0.5;
        if !stays {
            sim.move_to(*d);
            for _ in 0..mv {
                push(&mut sim, &mut rec);
            }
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
