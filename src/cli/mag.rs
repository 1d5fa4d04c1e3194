//! The magnetometer on the command line: the expected field (`--field`, or the place and
//! date through the World Magnetic Model), `plumb field`, and the magnetometer's table.

use std::fmt::Write as _;

use clap::Args;

use super::Failure;
use crate::calib::mag::field::{EarthField, parse_field};
use crate::calib::mag::{Expected, MAG_PARAM_NAMES};
use crate::io::result_mag::Magnetometer;

/// `plumb field`: the Earth's field at a place and date.
#[derive(Debug, Args)]
pub struct FieldArgs {
    /// Latitude, degrees (WGS 84; south negative).
    #[arg(long, value_name = "DEG", allow_hyphen_values = true)]
    pub latitude: f64,
    /// Longitude, degrees (WGS 84; west negative).
    #[arg(long, value_name = "DEG", allow_hyphen_values = true)]
    pub longitude: f64,
    /// Height above the WGS 84 ellipsoid, m.
    #[arg(long, value_name = "M", default_value_t = 0.0, allow_hyphen_values = true)]
    pub height: f64,
    /// Date, YYYY-MM-DD (default: today).
    #[arg(long, value_name = "DATE")]
    pub date: Option<String>,
    /// Print JSON (`f_ut`, `h_ut`, `z_ut`, `inclination_deg`, `declination_deg`, and their σ).
    #[arg(long)]
    pub json: bool,
}

/// Today, `YYYY-MM-DD` (UTC).
pub use crate::calib::mag::field::today;

pub fn run_field(a: FieldArgs) -> Result<(), Failure> {
    let date = a.date.clone().unwrap_or_else(today);
    let f =
        EarthField::at(a.latitude, a.longitude, a.height, &date).map_err(|e| Failure::bad_input(anyhow::anyhow!(e)))?;
    if a.json {
        let v = serde_json::to_string_pretty(&f).map_err(Failure::bad_input)?;
        super::out(&format!("{v}\n"));
        return Ok(());
    }
    super::out(&field_text(&f));
    Ok(())
}

/// The field in words, with the model's 1σ.
pub fn field_text(f: &EarthField) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "{}", f.describe());
    let _ = writeln!(s, "F  total intensity   {:>9.3} µT  ± {:.3} µT (1σ)", f.f_ut, f.f_sigma_ut);
    let _ = writeln!(s, "H  horizontal        {:>9.3} µT  ± {:.3} µT", f.h_ut, f.h_sigma_ut);
    let _ = writeln!(s, "Z  vertical (down +) {:>9.3} µT  ± {:.3} µT", f.z_ut, f.z_sigma_ut);
    let _ =
        writeln!(s, "I  inclination       {:>9.3}°    ± {:.3}° (down +)", f.inclination_deg, f.inclination_sigma_deg);
    let _ =
        writeln!(s, "D  declination       {:>9.3}°    ± {:.3}° (east +)", f.declination_deg, f.declination_sigma_deg);
    s
}

/// `--field`, `--longitude` beside the gravity's `--latitude`/`--height`, and `--only`.
#[derive(Debug, Clone, Args)]
pub struct MagArgs {
    /// The expected magnetic field, with its unit: `48.2uT`, `0.482G`, `482mG`, `48200nT`
    /// (default: the World Magnetic Model at --latitude, --longitude, --height and the
    /// calibration date, else unknown).
    #[arg(long, value_name = "FIELD", conflicts_with = "longitude")]
    pub field: Option<String>,
    /// Longitude, degrees (west negative): with --latitude, the expected field from the World
    /// Magnetic Model.
    #[arg(long, value_name = "DEG", allow_hyphen_values = true)]
    pub longitude: Option<f64>,
    /// Calibrate only these triads: acc, gyro, mag (comma-separated). With `mag` alone the
    /// accelerometer's still moments still serve the magnetometer's alignment.
    #[arg(long, value_name = "TRIADS", value_delimiter = ',')]
    pub only: Vec<String>,
}

impl MagArgs {
    /// Whether triad `t` (acc, gyro, mag) is to be calibrated.
    pub fn wants(&self, t: &str) -> bool {
        self.only.is_empty() || self.only.iter().any(|o| o == t)
    }

    /// Whether the magnetometer alone is asked for (`--only mag`).
    pub fn mag_alone(&self) -> bool {
        !self.only.is_empty() && self.only.iter().all(|o| o == "mag")
    }

    /// The triads named, checked.
    pub fn check(&self) -> Result<(), Failure> {
        for o in &self.only {
            if !["acc", "gyro", "mag"].contains(&o.as_str()) {
                return Err(Failure::bad_input(anyhow::anyhow!("--only {o}: the triads are acc, gyro and mag")));
            }
        }
        if self.wants("gyro") && !self.wants("acc") {
            return Err(Failure::bad_input(anyhow::anyhow!(
                "--only {}: the gyroscope is calibrated from the turns between the accelerometer's poses; name acc too (--only acc,gyro)",
                self.only.join(",")
            )));
        }
        Ok(())
    }

    /// Why there is no expected field, in words, when there is none.
    pub fn no_expected(&self, latitude: Option<f64>) -> String {
        match latitude {
            Some(_) => "unknown (--latitude without --longitude: no World Magnetic Model field)".into(),
            None => "unknown (no --field, no --latitude/--longitude)".into(),
        }
    }

    /// The expected field: given, from the place, or unknown.
    pub fn expected(
        &self,
        latitude: Option<f64>,
        height: Option<f64>,
        date: Option<&str>,
    ) -> Result<Option<Expected>, Failure> {
        if let Some(f) = &self.field {
            let v = parse_field(f).map_err(|e| Failure::bad_input(anyhow::anyhow!("--field {e}")))?;
            return Ok(Some(Expected { f_ut: v, inclination_deg: None, source: format!("given (--field {f})") }));
        }
        match (latitude, self.longitude) {
            (Some(lat), Some(lon)) => {
                let day = date.map(|d| d[..10.min(d.len())].to_string()).unwrap_or_else(today);
                let e = EarthField::at(lat, lon, height.unwrap_or(0.0), &day)
                    .map_err(|e| Failure::bad_input(anyhow::anyhow!(e)))?;
                Ok(Some(e.expected()))
            }
            (None, Some(_)) => Err(Failure::bad_input(anyhow::anyhow!(
                "--longitude needs --latitude (and --height) for the World Magnetic Model"
            ))),
            _ => Ok(None),
        }
    }
}

/// The magnetometer's table: the parameters ± 1σ with units, the field expected and measured,
/// the coverage with its gates, the checks, the disturbed poses and the warnings.
pub fn mag_table(s: &mut String, m: &Magnetometer) {
    let _ = writeln!(s, "\nMagnetometer  m = R S (m_raw − b), in {}", m.output_unit);
    let _ = writeln!(
        s,
        "  {} samples, {} fitted; input in {}{}",
        m.samples,
        m.samples_fitted,
        m.input_units.label(),
        if m.soft_iron { "" } else { "; HARD IRON ONLY (coverage too thin for S)" }
    );
    let _ = writeln!(s, "{:<6} {:>14} {:>12}  unit", "param", "value", "1σ");
    let p = m.params.to_array();
    for i in 0..MAG_PARAM_NAMES.len() {
        let sigma = m.sigma_text(i, |s| format!("{s:.6}"));
        let _ = writeln!(s, "{:<6} {:>14.6} {:>12}  {}", MAG_PARAM_NAMES[i], p[i], sigma, m.input_units.param_unit(i));
    }
    let r_deg = m.params.alignment_deg();
    let _ = writeln!(s, "alignment R: {r_deg:.3}° in all{}", if m.aligned { "" } else { " (not estimated)" });
    let f = &m.field;
    let _ = writeln!(
        s,
        "Field       expected {}; measured radius {:.6} {}{}",
        f.expected_ut.map(|v| format!("{v:.3} µT ({})", f.source)).unwrap_or_else(|| f.source.clone()),
        f.radius,
        m.input_units.label(),
        f.radius_ut
            .filter(|_| m.input_units != crate::calib::mag::MagUnits::Ut)
            .map(|r| format!(" = {r:.3} µT"))
            .unwrap_or_default()
    );
    let _ = writeln!(
        s,
        "Inclination expected {}, measured {}",
        f.expected_inclination_deg.map(|v| format!("{v:.2}°")).unwrap_or_else(|| "unknown".into()),
        f.inclination_deg
            .map(|v| format!("{v:.2}° (median of the still poses{})", if m.aligned { "" } else { ", R not estimated" }))
            .unwrap_or_else(|| "not measured (no still moments with an accelerometer)".into())
    );
    let _ = writeln!(
        s,
        "RMS of ‖S (m − b)‖ − radius  {:.4} {} ({:.2} % of the radius; {:.2} % before, about the sphere)",
        m.rms, m.output_unit, m.rms_percent, m.rms_before_percent
    );
    let c = &m.coverage;
    let _ = writeln!(
        s,
        "Coverage    gaps {:.1} %, variance {:.2} %, wobble {:.2} %, fit error {:.2} % (MotionCal's metrics)",
        c.gaps, c.variance, c.wobble, c.fit_error
    );
    for ch in &m.checks {
        let _ = writeln!(s, "  {} {:<22} {}", if ch.passed { "pass" } else { "FAIL" }, ch.name, ch.detail);
    }
    let disturbed: Vec<&String> = m.poses.iter().filter_map(|p| p.disturbed.as_ref()).collect();
    if !m.poses.is_empty() {
        let _ = writeln!(s, "Poses       {} still poses, {} disturbed", m.poses.len(), disturbed.len());
    }
    for n in &m.notices {
        let _ = writeln!(s, "notice: {n}");
    }
}
