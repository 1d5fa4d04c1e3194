//! Plumb: multi-position calibration of a MEMS IMU — the accelerometer triad from static
//! poses, the gyroscope triad from the turns between them, the magnetometer from every
//! sample — and its noise.
//!
//! # Model (Tedaldi et al. 2014; paper eq. 2–8)
//! A raw reading `f_m` is corrected to specific force `f = (K T)^-1 (f_m − b)` with
//! `K = diag(sx, sy, sz)`, `T = [[1, −a_yz, a_zy], [0, 1, −a_zx], [0, 0, 1]]` and the
//! bias `b` subtracted from the raw reading (paper eq. 7; its eq. 1 writes the bias
//! inside, `f + b`, which differs by `K T`). Parameters always come in the order
//! `X = [sx, sy, sz, a_yz, a_zy, a_zx, bx, by, bz]`.
//!
//! # Gyroscope (Tedaldi et al. 2014, the method of imu_tk)
//! `ω = (K_g T_g)^-1 (ω_m − b_g)` with `K_g = diag(sx, sy, sz)` (input units per rad/s),
//! `T_g = [[1, −a_yz, a_zy], [a_xz, 1, −a_zx], [−a_xy, a_yx, 1]]` (six small angles, rad:
//! the gyroscope is aligned to the accelerometer's frame, the body frame) and `b_g` in input
//! units; parameters in the order `[sx, sy, sz, a_yz, a_zy, a_zx, a_xz, a_xy, a_yx, bx, by, bz]`.
//! For consecutive poses the calibrated rate is integrated between them (4th-order Magnus
//! steps on the unit quaternion) into `R_k`, and the residual is `R_kᵀ u_k − u_{k+1}` with
//! `u` the calibrated accelerometer's unit up-directions ([`calib::gyro`]).
//!
//! # Magnetometer (hard and soft iron, aligned to the accelerometer)
//! `m = M (m_raw − b)`, `M = R·S`: `b` the hard-iron offset in input units (µT, nT, G, mG, T or
//! raw counts), subtracted; `S` symmetric positive definite (soft iron: scale and
//! non-orthogonality), dimensionless and relative to the fitted radius
//! (`‖S (m_raw − b)‖ ≈ radius` in input units, as PX4's and ArduPilot's soft-iron matrices);
//! `R = exp([r]×)` turns the magnetometer into the accelerometer's (body) frame, `r` three small
//! angles in rad. Parameters in the order `[s_xx, s_yy, s_zz, s_xy, s_xz, s_yz, r_x, r_y, r_z,
//! bx, by, bz]`. The result's `matrix` is `k·R·S`, `k` the factor to µT (`F / radius` with the
//! expected field F, else the unit's own), so it maps `(m_raw − b)` to the calibrated field; raw
//! input with no F is in units of the fitted radius, and says so. S and b come from a sphere
//! then an ellipsoid by Levenberg–Marquardt (`r = ‖S (m_raw − b)‖ − radius`), R from the
//! dip-angle invariance over the still poses (the angle between up and the field is the same
//! in every attitude) ([`calib::mag`]).
//!
//! # Units and frames
//! - Calibrated output is m/s². Scales are input units per m/s² (1 for a perfect
//!   m/s² sensor, counts per m/s² for a raw one); biases are in input units.
//! - Misalignments are small angles in radians, signs as in `T` above.
//! - A resting accelerometer measures specific force, which points **up** in the
//!   sensor frame (opposite to gravity): +1 g on an axis that points up.
//!
//! # Layers
//! - [`calib`]: pure numerics (model, fit, detector, gravity, plan, simulator, pipeline,
//!   gyroscope, Allan deviation);
//! - [`io`]: files (recordings, result files);
//! - [`cli`]: the command line, thin over the library;
//! - `ui`: the egui wizard (the only module that uses egui).

pub mod calib;
pub mod cli;
pub mod io;
pub mod source;
pub mod ui;
pub mod worker;
