//! Arguments shared by several subcommands.

use std::path::PathBuf;

use clap::{Args, ValueEnum};

use crate::calib::gravity::Gravity;
use crate::calib::model::{N_PARAMS, Params};
use crate::calib::recording::Recording;
use crate::calib::recording::{GyroUnits, Units};
use crate::io::text::{ReadError, ReadOptions, read_pair, read_recording};

/// Units on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum UnitsArg {
    /// m/s²
    Mps2,
    /// multiples of 9.80665 m/s²
    G,
    /// raw sensor counts
    #[value(alias = "counts")]
    Raw,
}

/// Gyroscope units on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum GyroUnitsArg {
    /// rad/s
    Rad,
    /// °/s
    Deg,
    /// raw sensor counts
    #[value(alias = "counts")]
    Raw,
}

impl From<GyroUnitsArg> for GyroUnits {
    fn from(u: GyroUnitsArg) -> Self {
        match u {
            GyroUnitsArg::Rad => GyroUnits::Rad,
            GyroUnitsArg::Deg => GyroUnits::Deg,
            GyroUnitsArg::Raw => GyroUnits::Raw,
        }
    }
}

impl From<UnitsArg> for Units {
    fn from(u: UnitsArg) -> Self {
        match u {
            UnitsArg::Mps2 => Units::Mps2,
            UnitsArg::G => Units::G,
            UnitsArg::Raw => Units::Raw,
        }
    }
}

/// How to read a recording.
#[derive(Debug, Clone, Args)]
pub struct ReadArgs {
    /// The recording: CSV, TSV, semicolon- or whitespace-separated text (gzip too), or a ROS bag
    /// (ROS 2 MCAP, or ROS 1 `.bag`).
    pub file: PathBuf,
    /// Units of the accelerometer values (default: from the header or the file's comment line,
    /// else guessed from their magnitude at rest, with a notice).
    #[arg(long, value_enum)]
    pub units: Option<UnitsArg>,
    /// Convert raw counts to m/s² with this many counts per g.
    #[arg(long, value_name = "N")]
    pub counts_per_g: Option<f64>,
    /// 0-based time column (default: detected from the header).
    #[arg(long, value_name = "N", alias = "time-column")]
    pub time_col: Option<usize>,
    /// 0-based x,y,z acceleration columns (default: detected from the header).
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_cols, alias = "acc-columns")]
    pub acc_cols: Option<Cols>,
    /// The gyroscope in a file of its own (`t x y z`, imu_tk's layout), matched by time.
    #[arg(long, value_name = "FILE")]
    pub gyro: Option<PathBuf>,
    /// Units of the gyroscope values (default: from the header or the file's comment line; else
    /// `calibrate` finds them from the turns between poses, with a notice, and `noise` needs them).
    #[arg(long, value_enum)]
    pub gyro_units: Option<GyroUnitsArg>,
    /// 0-based x,y,z gyroscope columns (default: detected from the header).
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_cols, alias = "gyro-columns")]
    pub gyro_cols: Option<Cols>,
    /// Leave out a gyroscope the file has: only the accelerometer is read (calibrated, applied,
    /// or analysed for noise).
    #[arg(long, conflicts_with = "gyro")]
    pub no_gyro: bool,
    /// Sample rate in Hz, when there is no time column or the timestamps go backwards.
    #[arg(long, value_name = "HZ")]
    pub rate: Option<f64>,
    /// Unit of the time column, when its header states none (default: epoch times by their
    /// size, else the unit that gives an IMU's rate, with a notice; refused when two units
    /// do and the usual band 5 Hz–10 kHz does not settle it).
    #[arg(long, value_enum, value_name = "UNIT")]
    pub time_unit: Option<TimeUnitArg>,
    /// The file has no time column, whatever its first column looks like: count samples at --rate.
    #[arg(long, requires = "rate", conflicts_with = "time_col")]
    pub no_time: bool,
    /// Read the file as it is even where physics contradicts the reading (the accelerometer
    /// does not read gravity at rest, or the roles look swapped).
    #[arg(long)]
    pub skip_plausibility: bool,
    /// Skip and count bad lines instead of stopping at the first.
    #[arg(long)]
    pub skip_bad_lines: bool,
    /// The sensor_msgs/Imu topic of a ROS bag (ROS 2 MCAP or ROS 1), when it has more than one.
    #[arg(long, value_name = "TOPIC")]
    pub topic: Option<String>,
    /// The sensor_msgs/MagneticField topic of a ROS bag (tesla), when it has more than one
    /// (one alone is read by itself; `--no-mag` leaves it out).
    #[arg(long, value_name = "TOPIC")]
    pub mag_topic: Option<String>,
    /// The magnetometer in a file of its own (`t mx my mz`, or `mx,my,mz` with no time), matched
    /// by time.
    #[arg(long, value_name = "FILE")]
    pub mag: Option<PathBuf>,
    /// Units of the magnetometer values: uT, nT, G, mG, T or raw (default: from the header, else
    /// guessed from the field's radius, with a notice).
    #[arg(long, value_name = "UNIT", value_parser = parse_mag_units)]
    pub mag_units: Option<crate::calib::mag::MagUnits>,
    /// 0-based x,y,z magnetometer columns (default: detected from the header: mx, mag_x, Mag_X, hx…).
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_cols)]
    pub mag_cols: Option<Cols>,
    /// Leave out a magnetometer the file has.
    #[arg(long, conflicts_with = "mag")]
    pub no_mag: bool,
}

/// `--mag-units`.
pub fn parse_mag_units(s: &str) -> Result<crate::calib::mag::MagUnits, String> {
    crate::calib::mag::MagUnits::parse(s)
        .ok_or_else(|| format!("'{s}' is not a unit of magnetic field: uT, nT, G, mG, T or raw"))
}

/// A time unit on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum TimeUnitArg {
    /// seconds
    S,
    /// milliseconds
    Ms,
    /// microseconds
    Us,
    /// nanoseconds
    Ns,
}

impl TimeUnitArg {
    /// The factor to seconds.
    pub fn factor(self) -> f64 {
        match self {
            TimeUnitArg::S => 1.0,
            TimeUnitArg::Ms => 1e-3,
            TimeUnitArg::Us => 1e-6,
            TimeUnitArg::Ns => 1e-9,
        }
    }
}

/// Three column indices.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cols(pub [usize; 3]);

fn parse_cols(s: &str) -> Result<Cols, String> {
    let v: Result<Vec<usize>, _> = s.split(',').map(|p| p.trim().parse::<usize>()).collect();
    match v.as_deref() {
        Ok([x, y, z]) if x == y || y == z || x == z => {
            Err(format!("'{s}' names a column twice: give three different 0-based columns like 1,2,3"))
        }
        Ok([x, y, z]) => Ok(Cols([*x, *y, *z])),
        _ => Err(format!("expected three 0-based column numbers like 1,2,3, got '{s}'")),
    }
}

impl ReadArgs {
    /// Reader options.
    pub fn options(&self, default_units: Option<Units>) -> ReadOptions {
        ReadOptions {
            time_col: self.time_col,
            acc_cols: self.acc_cols.map(|c| c.0),
            rate_hz: self.rate,
            time_unit: self.time_unit.map(TimeUnitArg::factor),
            no_time: self.no_time,
            skip_plausibility: self.skip_plausibility,
            units: self.units.map(Units::from).or(default_units),
            counts_per_g: self.counts_per_g,
            skip_bad_lines: self.skip_bad_lines,
            gyro_cols: self.gyro_cols.map(|c| c.0),
            no_gyro: self.no_gyro,
            gyro_units: self.gyro_units.map(GyroUnits::from),
            topic: self.topic.clone(),
            mag_topic: self.mag_topic.clone(),
            mag_cols: self.mag_cols.map(|c| c.0),
            no_mag: self.no_mag,
            mag_units: self.mag_units,
        }
    }

    /// Reader options as `base` (how a result's input was read) with every option given
    /// on this command line on top.
    pub fn options_over(&self, base: &ReadOptions) -> ReadOptions {
        ReadOptions {
            time_col: self.time_col.or(base.time_col),
            acc_cols: self.acc_cols.map(|c| c.0).or(base.acc_cols),
            rate_hz: self.rate.or(base.rate_hz),
            time_unit: self.time_unit.map(TimeUnitArg::factor).or(base.time_unit),
            no_time: self.no_time || base.no_time,
            skip_plausibility: self.skip_plausibility || base.skip_plausibility,
            units: self.units.map(Units::from).or(base.units),
            counts_per_g: self.counts_per_g.or(base.counts_per_g),
            skip_bad_lines: self.skip_bad_lines,
            gyro_cols: self.gyro_cols.map(|c| c.0).or(base.gyro_cols),
            no_gyro: self.no_gyro,
            gyro_units: self.gyro_units.map(GyroUnits::from).or(base.gyro_units),
            topic: self.topic.clone().or_else(|| base.topic.clone()),
            mag_topic: self.mag_topic.clone().or_else(|| base.mag_topic.clone()),
            mag_cols: self.mag_cols.map(|c| c.0).or(base.mag_cols),
            no_mag: self.no_mag || base.no_mag,
            mag_units: self.mag_units.or(base.mag_units),
        }
    }

    /// Read the recording, and the gyroscope file when one is given.
    pub fn read(&self, default_units: Option<Units>) -> Result<Recording, ReadError> {
        self.read_with(self.options(default_units))
    }

    /// [`ReadArgs::read`] with the given options for the main file.
    pub fn read_with(&self, options: ReadOptions) -> Result<Recording, ReadError> {
        let rec = self.read_both(options)?;
        // What rests on a guess, said before anything is computed from it.
        for n in rec.reading.iter().flat_map(|r| &r.notices) {
            eprintln!("plumb: notice: {n}");
        }
        Ok(rec)
    }

    fn read_both(&self, options: ReadOptions) -> Result<Recording, ReadError> {
        let mut rec = match &self.gyro {
            Some(g) => read_pair(&self.file, g, &options)?,
            None => read_recording(&self.file, &options)?,
        };
        if let Some(m) = &self.mag {
            let mag = crate::io::text::read_mag_file(m, &options)?;
            crate::io::text::attach_mag(&mut rec, mag, &m.display().to_string(), options.mag_units)?;
        }
        Ok(rec)
    }
}

/// Local gravity.
#[derive(Debug, Clone, Args)]
pub struct GravityArgs {
    /// Local gravity magnitude, m/s², with its standard uncertainty if known:
    /// `9.78541±0.00002` or `9.78541+-0.00002` (default: standard gravity 9.80665, whose
    /// spread over the Earth enters the scales' uncertainty).
    #[arg(long, value_name = "M/S2[±U]", conflicts_with = "latitude", value_parser = parse_gravity, allow_hyphen_values = true)]
    pub gravity: Option<(f64, Option<f64>)>,
    /// Latitude in degrees, for WGS84 normal gravity.
    #[arg(long, value_name = "DEG", allow_hyphen_values = true)]
    pub latitude: Option<f64>,
    /// Height above the ellipsoid in metres (with --latitude).
    #[arg(long, value_name = "M", requires = "latitude", allow_hyphen_values = true)]
    pub height: Option<f64>,
}

impl GravityArgs {
    /// The gravity to use, or a message about a bad value.
    pub fn gravity(&self) -> Result<Gravity, String> {
        match (self.gravity, self.latitude) {
            (Some((g, u)), _) if g.is_finite() && (9.7..=9.9).contains(&g) => {
                Ok(Gravity { u_mps2: u, ..Gravity::given(g) })
            }
            (Some((g, _)), _) => Err(format!("--gravity {g} m/s² is not a plausible local gravity (9.7 … 9.9)")),
            (None, Some(lat)) if (-90.0..=90.0).contains(&lat) => {
                let h = self.height.unwrap_or(0.0);
                if !(-500.0..=10_000.0).contains(&h) {
                    return Err(format!("--height {h} m is outside −500 … 10000 m"));
                }
                Ok(Gravity::wgs84(lat, h))
            }
            (None, Some(lat)) => Err(format!("--latitude {lat} is outside −90 … 90 degrees")),
            (None, None) => Ok(Gravity::standard()),
        }
    }
}

/// A gravity value with an optional standard uncertainty after `±` or `+-`, m/s².
pub fn parse_gravity(s: &str) -> Result<(f64, Option<f64>), String> {
    let (v, u) = match s.split_once('±').or_else(|| s.split_once("+-")) {
        Some((v, u)) => (v, Some(u)),
        None => (s, None),
    };
    let value: f64 = v.trim().parse().map_err(|_| format!("'{}' is not a number of m/s²", v.trim()))?;
    let u = match u {
        None => None,
        Some(u) => match u.trim().parse::<f64>() {
            Ok(u) if u.is_finite() && u > 0.0 && u < 0.1 => Some(u),
            _ => {
                return Err(format!(
                    "'{}' is not a standard uncertainty in m/s² (a positive number below 0.1)",
                    u.trim()
                ));
            }
        },
    };
    Ok((value, u))
}

/// Parse nine comma-separated values in the order of X.
pub fn parse_params(s: &str) -> Result<Params, String> {
    let v: Result<Vec<f64>, _> = s.split(',').map(|p| p.trim().parse::<f64>()).collect();
    match v {
        Ok(v) if v.len() == N_PARAMS && v.iter().all(|x| x.is_finite()) => {
            let mut a = [0.0; N_PARAMS];
            a.copy_from_slice(&v);
            if a[0] == 0.0 || a[1] == 0.0 || a[2] == 0.0 {
                return Err("scale factors (the first three values) must not be zero".into());
            }
            Ok(Params::from_array(a))
        }
        _ => Err(format!("expected 9 comma-separated numbers sx,sy,sz,a_yz,a_zy,a_zx,bx,by,bz, got '{s}'")),
    }
}

/// Parse twelve comma-separated gyroscope values in the order of X_g (rad/s form).
pub fn parse_gyro_params(s: &str) -> Result<crate::calib::gyro::GyroParams, String> {
    use crate::calib::gyro::{GyroParams, N_GYRO};
    let v: Result<Vec<f64>, _> = s.split(',').map(|p| p.trim().parse::<f64>()).collect();
    match v {
        Ok(v) if v.len() == N_GYRO && v.iter().all(|x| x.is_finite()) && v[..3].iter().all(|x| *x != 0.0) => {
            let mut a = [0.0; N_GYRO];
            a.copy_from_slice(&v);
            Ok(GyroParams::from_array(a))
        }
        _ => Err(format!(
            "expected 12 comma-separated numbers sx,sy,sz,a_yz,a_zy,a_zx,a_xz,a_xy,a_yx,bx,by,bz (scales not zero, biases in rad/s), got '{s}'"
        )),
    }
}
