//! The expected field at a place and date, from the World Magnetic Model (the
//! `world_magnetic_model` crate: WMM2025 from 2025 on, WMM2020 before; each valid five years).

use serde::{Deserialize, Serialize};
use world_magnetic_model::GeomagneticField;
use world_magnetic_model::time::{Date, Month};
use world_magnetic_model::uom::si::angle::degree;
use world_magnetic_model::uom::si::f32::{Angle, Length};
use world_magnetic_model::uom::si::length::meter;
use world_magnetic_model::uom::si::magnetic_flux_density::nanotesla;

/// The Earth's field at a place and date, with the model's 1σ (global RMS of its error model).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EarthField {
    /// Total intensity, µT.
    pub f_ut: f64,
    /// Horizontal intensity, µT.
    pub h_ut: f64,
    /// Vertical intensity, µT (positive down).
    pub z_ut: f64,
    /// Inclination, degrees (positive: below the horizon).
    pub inclination_deg: f64,
    /// Declination, degrees (positive: east of true north).
    pub declination_deg: f64,
    pub f_sigma_ut: f64,
    pub h_sigma_ut: f64,
    pub z_sigma_ut: f64,
    pub inclination_sigma_deg: f64,
    pub declination_sigma_deg: f64,
    /// The model used: `WMM2025` or `WMM2020`, the epoch of the date.
    pub model: String,
    pub latitude_deg: f64,
    pub longitude_deg: f64,
    pub height_m: f64,
    /// `YYYY-MM-DD`.
    pub date: String,
}

/// Today's date, YYYY-MM-DD (UTC).
pub fn today() -> String {
    humantime::format_rfc3339_seconds(std::time::SystemTime::now()).to_string()[..10].to_string()
}

/// A date `YYYY-MM-DD` (or the start of an RFC 3339 time stamp) as (year, month, day).
pub fn parse_date(s: &str) -> Result<(i32, u8, u8), String> {
    let d = s.get(..10).unwrap_or(s);
    let mut it = d.split('-');
    let bad = || format!("'{s}' is not a date YYYY-MM-DD");
    let y: i32 = it.next().and_then(|v| v.parse().ok()).ok_or_else(bad)?;
    let m: u8 = it.next().and_then(|v| v.parse().ok()).ok_or_else(bad)?;
    let dd: u8 = it.next().and_then(|v| v.parse().ok()).ok_or_else(bad)?;
    Ok((y, m, dd))
}

impl EarthField {
    /// The field at `latitude_deg`, `longitude_deg` (WGS 84), `height_m` above the ellipsoid
    /// and `date` (`YYYY-MM-DD`).
    pub fn at(latitude_deg: f64, longitude_deg: f64, height_m: f64, date: &str) -> Result<EarthField, String> {
        let (y, m, d) = parse_date(date)?;
        let month = Month::try_from(m).map_err(|_| format!("'{date}': no month {m}"))?;
        let day = Date::from_calendar_date(y, month, d).map_err(|e| format!("'{date}': {e}"))?;
        if !(-90.0..=90.0).contains(&latitude_deg) {
            return Err(format!("latitude {latitude_deg}° is not within −90° … 90°"));
        }
        if !(-180.0..=180.0).contains(&longitude_deg) {
            return Err(format!("longitude {longitude_deg}° is not within −180° … 180° (west is negative)"));
        }
        let g = GeomagneticField::new(
            Length::new::<meter>(height_m as f32),
            Angle::new::<degree>(latitude_deg as f32),
            Angle::new::<degree>(longitude_deg as f32),
            day,
        )
        .map_err(|e| format!("the World Magnetic Model cannot give the field there and then: {e}"))?;
        let ut = |v: world_magnetic_model::uom::si::f32::MagneticFluxDensity| v.get::<nanotesla>() as f64 / 1000.0;
        let deg = |a: Angle| a.get::<degree>() as f64;
        Ok(EarthField {
            f_ut: ut(g.f()),
            h_ut: ut(g.h()),
            z_ut: ut(g.z()),
            inclination_deg: deg(g.inclination()),
            declination_deg: deg(g.declination()),
            f_sigma_ut: ut(g.f_uncertainty()),
            h_sigma_ut: ut(g.h_uncertainty()),
            z_sigma_ut: ut(g.z_uncertainty()),
            inclination_sigma_deg: deg(g.inclination_uncertainty()),
            declination_sigma_deg: deg(g.declination_uncertainty()),
            // The crate picks the model of the date's five-year epoch.
            model: format!("WMM{}", y / 5 * 5),
            latitude_deg,
            longitude_deg,
            height_m,
            date: format!("{y:04}-{m:02}-{d:02}"),
        })
    }

    /// In words, for a result's `source`.
    pub fn describe(&self) -> String {
        let ns = if self.latitude_deg >= 0.0 { "N" } else { "S" };
        let ew = if self.longitude_deg >= 0.0 { "E" } else { "W" };
        format!(
            "{} at {:.4}° {ns}, {:.4}° {ew}, {:.0} m, {}",
            self.model,
            self.latitude_deg.abs(),
            self.longitude_deg.abs(),
            self.height_m,
            self.date
        )
    }

    /// As the magnetometer's expectation.
    pub fn expected(&self) -> super::Expected {
        super::Expected { f_ut: self.f_ut, inclination_deg: Some(self.inclination_deg), source: self.describe() }
    }
}

/// A field given as a value with its unit: `48.2uT`, `48.2 µT`, `0.482G`, `482mG`, `48200nT`
/// (a bare number is µT).
pub fn parse_field(s: &str) -> Result<f64, String> {
    let t = s.trim();
    let split =
        t.find(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-' || c == '+' || c == 'e')).unwrap_or(t.len());
    let (num, unit) = t.split_at(split);
    let v: f64 = num.trim().parse().map_err(|_| format!("'{s}' is not a field such as 48.2uT"))?;
    let unit = unit.trim();
    let k = if unit.is_empty() {
        1.0
    } else {
        super::MagUnits::parse(unit)
            .and_then(|u| u.to_ut())
            .ok_or_else(|| format!("'{s}': unknown unit '{unit}' (uT, nT, G, mG, T)"))?
    };
    let f = v * k;
    if !(f.is_finite() && f > 0.0) {
        return Err(format!("'{s}': the field must be a positive number"));
    }
    Ok(f)
}
