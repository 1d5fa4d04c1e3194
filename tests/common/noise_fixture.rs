//! A still simulated IMU with all three random errors of IEEE 952, for the noise tests.

use plumb::calib::recording::Recording;
use plumb::calib::simulate::{Script, SimConfig, random_gyro_truth, random_truth, simulate_imu_session};

/// 10 Hz; accelerometer 60 µg/√Hz, B 60 µg, K 4 µg/√s; gyroscope 0.005 °/s/√Hz, B 10 °/h,
/// K 2·10⁻⁴ °/s/√s: at a few hours all three coefficients show on both triads.
pub fn slow_errors(seed: u64) -> SimConfig {
    SimConfig {
        seed,
        rate_hz: 10.0,
        noise_ug_per_rt_hz: 60.0,
        bias_instability_ug: 60.0,
        bias_walk_ug_per_rt_s: 4.0,
        gyro_noise_dps_per_rt_hz: 0.005,
        gyro_bias_instability_dph: 10.0,
        gyro_bias_walk_dps_per_rt_s: 2e-4,
        ..Default::default()
    }
}

/// `hours` of the IMU lying still.
pub fn still_recording(config: SimConfig, hours: f64) -> Recording {
    let script = Script { poses: 1, pose_s: 0.0, initial_still_s: hours * 3600.0 };
    simulate_imu_session(config, random_truth(config.seed), random_gyro_truth(config.seed), script, None)
}
