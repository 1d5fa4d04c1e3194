//! Local gravity: a given magnitude, or WGS84 normal gravity at a latitude and height.
//!
//! Normal gravity on the ellipsoid follows Somigliana's closed formula
//! `γ(φ) = γ_e (1 + k sin²φ) / sqrt(1 − e² sin²φ)` (WGS84 constants, NIMA TR8350.2 eq. 4-1),
//! and the height above the ellipsoid enters through the second-order free-air
//! correction `γ_h = γ [1 − 2/a (1 + f + m − 2 f sin²φ) h + 3 h²/a²]` (eq. 4-3).

use serde::{Deserialize, Serialize};

/// Standard gravity, 9.80665 m/s² (CGPM 1901): the default when no local value is given.
pub const STANDARD_GRAVITY_MPS2: f64 = 9.80665;

const GAMMA_E: f64 = 9.780_325_335_9; // normal gravity at the equator, m/s²
const SOMIGLIANA_K: f64 = 0.001_931_852_652_41;
const E2: f64 = 0.006_694_379_990_14; // first eccentricity squared
const A: f64 = 6_378_137.0; // semi-major axis, m
const FLATTENING: f64 = 1.0 / 298.257_223_563;
const M_RATIO: f64 = 0.003_449_786_506_84; // ω²a²b/GM

/// Where the gravity magnitude used by a fit came from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum GravitySource {
    /// Standard gravity 9.80665 m/s², used when nothing else was given.
    Standard,
    /// A magnitude given by the user (m/s²).
    Given,
    /// WGS84 normal gravity at a latitude (degrees) and height above the ellipsoid (m).
    Wgs84 { latitude_deg: f64, height_m: f64 },
}

/// A gravity magnitude in m/s² together with its source.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Gravity {
    pub value: f64,
    pub source: GravitySource,
    /// The stated standard uncertainty of a given (measured) value, m/s² (`None`: not
    /// stated; see [`crate::calib::uncertainty::gravity_u`] for what is taken then).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub u_mps2: Option<f64>,
}

impl Default for Gravity {
    fn default() -> Self {
        Self::standard()
    }
}

impl Gravity {
    /// Standard gravity.
    pub fn standard() -> Self {
        Self { value: STANDARD_GRAVITY_MPS2, source: GravitySource::Standard, u_mps2: None }
    }

    /// A given magnitude in m/s².
    pub fn given(value_mps2: f64) -> Self {
        Self { value: value_mps2, source: GravitySource::Given, u_mps2: None }
    }

    /// WGS84 normal gravity at `latitude_deg` (−90…90) and `height_m` above the ellipsoid.
    pub fn wgs84(latitude_deg: f64, height_m: f64) -> Self {
        Self {
            value: normal_gravity_mps2(latitude_deg, height_m),
            source: GravitySource::Wgs84 { latitude_deg, height_m },
            u_mps2: None,
        }
    }

    /// A one-line description, e.g. "9.80665 m/s² (standard gravity)".
    pub fn describe(&self) -> String {
        match self.source {
            GravitySource::Standard => format!("{:.5} m/s² (standard gravity)", self.value),
            GravitySource::Given => match self.u_mps2 {
                Some(u) => format!("{} ± {u} m/s² (given, standard uncertainty)", self.value),
                None => format!("{:.5} m/s² (given)", self.value),
            },
            GravitySource::Wgs84 { latitude_deg, height_m } => {
                format!("{:.5} m/s² (WGS84 normal gravity at {latitude_deg:.4}°, {height_m:.0} m)", self.value)
            }
        }
    }
}

/// WGS84 normal gravity (m/s²) at a geodetic latitude in degrees and a height in metres.
pub fn normal_gravity_mps2(latitude_deg: f64, height_m: f64) -> f64 {
    let s2 = latitude_deg.to_radians().sin().powi(2);
    let gamma = GAMMA_E * (1.0 + SOMIGLIANA_K * s2) / (1.0 - E2 * s2).sqrt();
    gamma
        * (1.0 - 2.0 / A * (1.0 + FLATTENING + M_RATIO - 2.0 * FLATTENING * s2) * height_m
            + 3.0 * height_m * height_m / (A * A))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equator_and_poles_match_wgs84_tables() {
        // NIMA TR8350.2 table 3.4: γ_e = 9.7803253359, γ_p = 9.8321849378 m/s².
        assert!((normal_gravity_mps2(0.0, 0.0) - 9.780_325_335_9).abs() < 1e-9);
        assert!((normal_gravity_mps2(90.0, 0.0) - 9.832_184_937_8).abs() < 1e-8);
        assert!((normal_gravity_mps2(-90.0, 0.0) - 9.832_184_937_8).abs() < 1e-8);
    }

    #[test]
    fn free_air_gradient_is_about_3_1_micro_g_per_metre() {
        let g0 = normal_gravity_mps2(45.0, 0.0);
        let g1 = normal_gravity_mps2(45.0, 1000.0);
        let per_m = (g0 - g1) / 1000.0;
        assert!((per_m - 3.086e-6).abs() < 0.01e-6, "{per_m}");
    }
}
