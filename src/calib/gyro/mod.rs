//! The gyroscope triad, calibrated from the turns between static poses (Tedaldi,
//! Pretto & Menegatti 2014; the method of imu_tk).
//!
//! # Model
//! ```text
//! ω = (K_g T_g)⁻¹ (ω_m − b_g)
//! K_g = diag(sx, sy, sz)                          input units per rad/s
//! T_g = [[ 1,    −a_yz,  a_zy],
//!        [ a_xz,  1,    −a_zx],
//!        [−a_xy,  a_yx,  1   ]]                   six small angles, rad
//! X_g = [sx, sy, sz, a_yz, a_zy, a_zx, a_xz, a_xy, a_yx, bx, by, bz]
//! ```
//! `T_g` is general (unit diagonal) because the gyroscope triad is aligned to the
//! accelerometer's frame, which is the body frame. `ω` is in rad/s; the biases are in
//! input units.
//!
//! # Residual
//! For consecutive static poses k, k+1 with unit "up" directions `u_k`, `u_{k+1}` from
//! the **calibrated** accelerometer means, the calibrated rate is integrated from the
//! last sample of pose k to the first of pose k+1 on the unit quaternion
//! (`q̇ = ½ q ⊗ (0, ω)`, Hamilton; ω linear between samples, `dt` from the time stamps)
//! into the rotation `R_k` of body k+1 in body k; the residual is `R_kᵀ u_k − u_{k+1}`
//! (three components, dimensionless; two of them independent).
//!
//! # Integrator
//! Each step is `q ← q ⊗ exp(½ φ)` with the fourth-order Magnus rotation vector
//! `φ = dt (ω_i + ω_{i+1})/2 + dt²/12 · ω_i × ω_{i+1}` ([`magnus_step`]): exact for a
//! constant rate, a unit quaternion by construction, and of the order of imu_tk's RK4
//! (the tests hold it against that RK4 and against closed-form motions).
//!
//! # Jacobian
//! Closed form (`residual_derivatives`): a change δφ_n of step n moves the end by
//! `R(B_n)ᵀ J_r(φ_n) δφ_n` (B_n the rest of the turn, J_r the right Jacobian of SO(3)),
//! and δφ_n is linear in the step's two rates, which are linear in `(K T)⁻¹` and `b`.
//! It is exact for this integrator and checked against numerical differentiation.

use levenberg_marquardt::LevenbergMarquardt;
use nalgebra::{DMatrix, DVector, Matrix3};
use serde::{Deserialize, Serialize};

use super::detect::Interval;
use super::fit::{SolveReport, uncertainty};
use super::lm::describe_termination;
use super::model::Params;
use super::recording::{GyroUnits, Times};

mod integrator;
mod observe;
mod params;
mod solve;
#[cfg(test)]
mod tests;
mod turns;

pub use integrator::*;
pub use observe::*;
pub use params::*;
pub use solve::*;
pub use turns::*;
