//! The accelerometer error model (paper eq. 2–7) and its derivatives.
//!
//! A raw reading `f_m` is corrected to a specific force
//!
//! ```text
//! f = h(f_m, X) = (K T)^-1 (f_m − b)
//! K = diag(sx, sy, sz)
//! T = [[1, −a_yz,  a_zy],
//!      [0,   1,   −a_zx],
//!      [0,   0,     1  ]]
//! ```
//!
//! with `X = [sx, sy, sz, a_yz, a_zy, a_zx, bx, by, bz]` in this order everywhere.
//! The bias is subtracted from the raw reading (paper eq. 7), so it is in the
//! *input* units (m/s², g or raw counts), and a scale factor is input units per
//! m/s² of true specific force. Misalignments are small angles in radians;
//! `a_ij` is the misalignment between real axis `i` and nominal axis `j`, with
//! the signs of T above.
//!
//! Because `K T` is upper triangular, `h` is a back substitution:
//! `f_z = u_z/sz`, `f_y = u_y/sy + a_zx f_z`, `f_x = u_x/sx + a_yz f_y − a_zy f_z`
//! with `u = f_m − b`.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// Number of model parameters.
pub const N_PARAMS: usize = 9;

/// Parameter names in the order of X; used as keys in files and tables.
pub const PARAM_NAMES: [&str; N_PARAMS] = ["sx", "sy", "sz", "a_yz", "a_zy", "a_zx", "bx", "by", "bz"];

/// The nine calibration parameters X (also used for their 1σ values, where a value
/// that cannot be computed is NaN, written as `null` in files).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Params {
    #[serde(with = "nan_as_null")]
    pub sx: f64,
    #[serde(with = "nan_as_null")]
    pub sy: f64,
    #[serde(with = "nan_as_null")]
    pub sz: f64,
    #[serde(with = "nan_as_null")]
    pub a_yz: f64,
    #[serde(with = "nan_as_null")]
    pub a_zy: f64,
    #[serde(with = "nan_as_null")]
    pub a_zx: f64,
    #[serde(with = "nan_as_null")]
    pub bx: f64,
    #[serde(with = "nan_as_null")]
    pub by: f64,
    #[serde(with = "nan_as_null")]
    pub bz: f64,
}

/// Serde helper: a non-finite `f64` is written as `null`, and `null` reads back as NaN.
pub mod nan_as_null {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        if v.is_finite() { s.serialize_f64(*v) } else { s.serialize_none() }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
    }
}

impl Default for Params {
    /// The identity calibration: unit scales, no misalignment, no bias.
    fn default() -> Self {
        Self::from_array([1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    }
}

impl Params {
    /// From X in the order `[sx, sy, sz, a_yz, a_zy, a_zx, bx, by, bz]`.
    pub fn from_array(x: [f64; N_PARAMS]) -> Self {
        let [sx, sy, sz, a_yz, a_zy, a_zx, bx, by, bz] = x;
        Self { sx, sy, sz, a_yz, a_zy, a_zx, bx, by, bz }
    }

    /// X in the order `[sx, sy, sz, a_yz, a_zy, a_zx, bx, by, bz]`.
    pub fn to_array(&self) -> [f64; N_PARAMS] {
        [self.sx, self.sy, self.sz, self.a_yz, self.a_zy, self.a_zx, self.bx, self.by, self.bz]
    }

    /// The bias vector b (input units).
    pub fn bias(&self) -> Vector3<f64> {
        Vector3::new(self.bx, self.by, self.bz)
    }

    /// The scale matrix K.
    pub fn k_matrix(&self) -> Matrix3<f64> {
        Matrix3::from_diagonal(&Vector3::new(self.sx, self.sy, self.sz))
    }

    /// The misalignment matrix T (unit upper triangular).
    pub fn t_matrix(&self) -> Matrix3<f64> {
        Matrix3::new(1.0, -self.a_yz, self.a_zy, 0.0, 1.0, -self.a_zx, 0.0, 0.0, 1.0)
    }

    /// The matrix (K T)^-1 applied to `f_m − b`; `None` when a scale is zero.
    pub fn correction_matrix(&self) -> Option<Matrix3<f64>> {
        (self.k_matrix() * self.t_matrix()).try_inverse()
    }

    /// h(f_m, X): the calibrated specific force of one raw reading.
    pub fn apply(&self, raw: [f64; 3]) -> [f64; 3] {
        let u = [raw[0] - self.bx, raw[1] - self.by, raw[2] - self.bz];
        let fz = u[2] / self.sz;
        let fy = u[1] / self.sy + self.a_zx * fz;
        let fx = u[0] / self.sx + self.a_yz * fy - self.a_zy * fz;
        [fx, fy, fz]
    }

    /// The forward model f_m = K T f + b: the raw reading of a true specific force.
    pub fn distort(&self, f: [f64; 3]) -> [f64; 3] {
        let ty = f[1] - self.a_zx * f[2];
        let tx = f[0] - self.a_yz * f[1] + self.a_zy * f[2];
        [self.sx * tx + self.bx, self.sy * ty + self.by, self.sz * f[2] + self.bz]
    }

    /// h and its derivative with respect to each parameter: `(f, df/dX_j for j in 0..9)`.
    pub fn apply_with_jacobian(&self, raw: [f64; 3]) -> ([f64; 3], [[f64; 3]; N_PARAMS]) {
        let f = self.apply(raw);
        let [fx, fy, fz] = f;
        let (sx, sy, sz) = (self.sx, self.sy, self.sz);
        let (a_yz, a_zy, a_zx) = (self.a_yz, self.a_zy, self.a_zx);
        // Derivatives of the back substitution, z first, then y (uses z), then x (uses y, z).
        // Entry [j] = (dfx, dfy, dfz) / dX_j.
        let mut d = [[0.0; 3]; N_PARAMS];
        // z row: fz = (mz − bz)/sz
        let dfz_dsz = -fz / sz;
        let dfz_dbz = -1.0 / sz;
        // y row: fy = (my − by)/sy + a_zx fz
        let uy_s = fy - a_zx * fz; // (my − by)/sy
        let dfy_dsy = -uy_s / sy;
        let dfy_dby = -1.0 / sy;
        // x row: fx = (mx − bx)/sx + a_yz fy − a_zy fz
        let ux_s = fx - a_yz * fy + a_zy * fz;
        let dfx_dsx = -ux_s / sx;
        let dfx_dbx = -1.0 / sx;
        // Helper: given (dfy, dfz) for a parameter acting through y/z, build the full triple.
        let through = |own_x: f64, dfy: f64, dfz: f64| [own_x + a_yz * dfy - a_zy * dfz, dfy, dfz];
        d[0] = [dfx_dsx, 0.0, 0.0];
        d[1] = through(0.0, dfy_dsy, 0.0);
        d[2] = through(0.0, a_zx * dfz_dsz, dfz_dsz);
        d[3] = [fy, 0.0, 0.0];
        d[4] = [-fz, 0.0, 0.0];
        d[5] = through(0.0, fz, 0.0);
        d[6] = [dfx_dbx, 0.0, 0.0];
        d[7] = through(0.0, dfy_dby, 0.0);
        d[8] = through(0.0, a_zx * dfz_dbz, dfz_dbz);
        (f, d)
    }
}

/// Euclidean norm of a 3-vector.
pub fn norm3(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample_params() -> Params {
        Params::from_array([1.02, 0.98, -1.01, 0.004, -0.006, 0.003, 0.12, -0.07, 0.2])
    }

    #[test]
    fn apply_inverts_distort() {
        let p = sample_params();
        let f = [1.5, -9.0, 3.25];
        let back = p.apply(p.distort(f));
        for i in 0..3 {
            assert!((back[i] - f[i]).abs() < 1e-12, "{back:?} vs {f:?}");
        }
    }

    #[test]
    fn apply_matches_matrix_form() {
        let p = sample_params();
        let raw = [3.0, -4.0, 8.5];
        let m = p.correction_matrix().unwrap_or_else(Matrix3::identity);
        let expect = m * (Vector3::from(raw) - p.bias());
        let got = p.apply(raw);
        for i in 0..3 {
            assert!((got[i] - expect[i]).abs() < 1e-12);
        }
    }

    #[test]
    fn derivative_matches_central_differences() {
        let p = sample_params();
        let raw = [3.0, -4.0, 8.5];
        let (_, d) = p.apply_with_jacobian(raw);
        for j in 0..N_PARAMS {
            let h = 1e-6;
            let mut xp = p.to_array();
            let mut xm = p.to_array();
            xp[j] += h;
            xm[j] -= h;
            let fp = Params::from_array(xp).apply(raw);
            let fm = Params::from_array(xm).apply(raw);
            for i in 0..3 {
                let num = (fp[i] - fm[i]) / (2.0 * h);
                assert!((num - d[j][i]).abs() < 1e-7, "param {} comp {i}: {num} vs {}", PARAM_NAMES[j], d[j][i]);
            }
        }
    }
}
