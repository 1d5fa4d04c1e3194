//! The gyroscope's twelve parameters and its model `ω = (K T)⁻¹ (ω_m − b)`, with the small
//! 3×3 helpers the integrator's inner loop uses. They are hand-written beside nalgebra on
//! purpose: `[[f64; 3]; 3]` arrays, inlined, are what the per-sample loop of every turn runs on
//! (criterion `xsens_gyro_fit`, the gyroscope fit of the README's figures); elsewhere nalgebra is used.

use super::*;

/// Number of gyroscope parameters.
pub const N_GYRO: usize = 12;

/// Parameter names in the order of X_g; keys in files and tables.
pub const GYRO_PARAM_NAMES: [&str; N_GYRO] =
    ["sx", "sy", "sz", "a_yz", "a_zy", "a_zx", "a_xz", "a_xy", "a_yx", "bx", "by", "bz"];

/// The twelve gyroscope parameters (also used for their 1σ, NaN as `null`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GyroParams {
    #[serde(with = "crate::calib::model::nan_as_null")]
    pub sx: f64,
    #[serde(with = "crate::calib::model::nan_as_null")]
    pub sy: f64,
    #[serde(with = "crate::calib::model::nan_as_null")]
    pub sz: f64,
    #[serde(with = "crate::calib::model::nan_as_null")]
    pub a_yz: f64,
    #[serde(with = "crate::calib::model::nan_as_null")]
    pub a_zy: f64,
    #[serde(with = "crate::calib::model::nan_as_null")]
    pub a_zx: f64,
    #[serde(with = "crate::calib::model::nan_as_null")]
    pub a_xz: f64,
    #[serde(with = "crate::calib::model::nan_as_null")]
    pub a_xy: f64,
    #[serde(with = "crate::calib::model::nan_as_null")]
    pub a_yx: f64,
    #[serde(with = "crate::calib::model::nan_as_null")]
    pub bx: f64,
    #[serde(with = "crate::calib::model::nan_as_null")]
    pub by: f64,
    #[serde(with = "crate::calib::model::nan_as_null")]
    pub bz: f64,
}

impl GyroParams {
    /// From X_g in the order of [`GYRO_PARAM_NAMES`].
    pub fn from_array(x: [f64; N_GYRO]) -> Self {
        let [sx, sy, sz, a_yz, a_zy, a_zx, a_xz, a_xy, a_yx, bx, by, bz] = x;
        Self { sx, sy, sz, a_yz, a_zy, a_zx, a_xz, a_xy, a_yx, bx, by, bz }
    }

    /// X_g in the order of [`GYRO_PARAM_NAMES`].
    pub fn to_array(&self) -> [f64; N_GYRO] {
        [
            self.sx, self.sy, self.sz, self.a_yz, self.a_zy, self.a_zx, self.a_xz, self.a_xy, self.a_yx, self.bx,
            self.by, self.bz,
        ]
    }

    /// Equal scales, no misalignment, the given bias.
    pub fn nominal(scale: f64, bias: [f64; 3]) -> Self {
        Self::from_array([scale, scale, scale, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, bias[0], bias[1], bias[2]])
    }

    /// The bias vector (input units).
    pub fn bias(&self) -> [f64; 3] {
        [self.bx, self.by, self.bz]
    }

    /// K_g T_g.
    pub fn kt_matrix(&self) -> Matrix3<f64> {
        let m = kt(&self.to_array());
        Matrix3::from_fn(|r, c| m[r][c])
    }

    /// (K_g T_g)⁻¹, the matrix a firmware applies to `ω_m − b`; `None` when singular.
    pub fn correction_matrix(&self) -> Option<Matrix3<f64>> {
        self.kt_matrix().try_inverse()
    }

    /// The calibrated rate (rad/s) of one raw reading.
    pub fn apply(&self, raw: [f64; 3]) -> [f64; 3] {
        let x = self.to_array();
        let Some(m) = inverse3(&kt(&x)) else { return [f64::NAN; 3] };
        calibrate(&m, &[x[9], x[10], x[11]], raw)
    }

    /// The forward model: the raw reading of a true rate ω (rad/s), `K T ω + b`.
    pub fn distort(&self, w: [f64; 3]) -> [f64; 3] {
        let m = kt(&self.to_array());
        std::array::from_fn(|r| m[r][0] * w[0] + m[r][1] * w[1] + m[r][2] * w[2] + self.bias()[r])
    }
}

pub(crate) type M3 = [[f64; 3]; 3];

/// K T for parameters in the order of X_g.
pub(super) fn kt(x: &[f64; N_GYRO]) -> M3 {
    let t = [[1.0, -x[3], x[4]], [x[6], 1.0, -x[5]], [-x[7], x[8], 1.0]];
    std::array::from_fn(|r| std::array::from_fn(|c| x[r] * t[r][c]))
}

/// ∂(K T)/∂θ_p for the nine scale and misalignment parameters.
pub(super) fn d_kt(x: &[f64; N_GYRO], p: usize) -> M3 {
    let mut d = [[0.0; 3]; 3];
    match p {
        0..=2 => {
            let t = [[1.0, -x[3], x[4]], [x[6], 1.0, -x[5]], [-x[7], x[8], 1.0]];
            d[p] = t[p];
        }
        3 => d[0][1] = -x[0],
        4 => d[0][2] = x[0],
        5 => d[1][2] = -x[1],
        6 => d[1][0] = x[1],
        7 => d[2][0] = -x[2],
        8 => d[2][1] = x[2],
        _ => {}
    }
    d
}

/// The inverse of a 3×3 matrix by cofactors; `None` when it is singular.
pub(super) fn inverse3(a: &M3) -> Option<M3> {
    let c = |r0: usize, r1: usize, c0: usize, c1: usize| a[r0][c0] * a[r1][c1] - a[r0][c1] * a[r1][c0];
    let cof = [
        [c(1, 2, 1, 2), -c(1, 2, 0, 2), c(1, 2, 0, 1)],
        [-c(0, 2, 1, 2), c(0, 2, 0, 2), -c(0, 2, 0, 1)],
        [c(0, 1, 1, 2), -c(0, 1, 0, 2), c(0, 1, 0, 1)],
    ];
    let det = a[0][0] * cof[0][0] + a[0][1] * cof[0][1] + a[0][2] * cof[0][2];
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    Some(std::array::from_fn(|r| std::array::from_fn(|col| cof[col][r] / det)))
}

#[inline]
pub(crate) fn mat_vec(m: &M3, v: [f64; 3]) -> [f64; 3] {
    std::array::from_fn(|r| m[r][0] * v[0] + m[r][1] * v[1] + m[r][2] * v[2])
}

#[inline]
pub(super) fn matmul(a: &M3, b: &M3) -> M3 {
    std::array::from_fn(|r| std::array::from_fn(|c| a[r][0] * b[0][c] + a[r][1] * b[1][c] + a[r][2] * b[2][c]))
}

#[inline]
pub(super) fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

/// [v]×, so that [v]× w = v × w.
pub(super) fn skew(v: [f64; 3]) -> M3 {
    [[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]]
}

#[inline]
pub(super) fn calibrate(m: &M3, b: &[f64; 3], raw: [f64; 3]) -> [f64; 3] {
    mat_vec(m, [raw[0] - b[0], raw[1] - b[1], raw[2] - b[2]])
}

#[inline]
pub(crate) fn transpose(a: &M3) -> M3 {
    std::array::from_fn(|r| std::array::from_fn(|c| a[c][r]))
}
