//! What the user chose in "How the file is read": the time unit, each column's role and the
//! gyroscope's unit, turned into reader options (and checked before the file is read again).

use serde::{Deserialize, Serialize};

use crate::calib::reading::Reading;
use crate::calib::recording::GyroUnits;
use crate::io::text::ReadOptions;

/// The time column's unit as chosen.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum TimeUnitChoice {
    /// As the file states it, else told from the rate it gives.
    #[default]
    Auto,
    S,
    Ms,
    Us,
    Ns,
    /// No time column: samples counted at the rate given.
    NoTime,
}

impl TimeUnitChoice {
    pub const ALL: [TimeUnitChoice; 6] = [
        TimeUnitChoice::Auto,
        TimeUnitChoice::S,
        TimeUnitChoice::Ms,
        TimeUnitChoice::Us,
        TimeUnitChoice::Ns,
        TimeUnitChoice::NoTime,
    ];

    pub fn label(self) -> &'static str {
        match self {
            TimeUnitChoice::Auto => "as stated, or told from the rate",
            TimeUnitChoice::S => "s",
            TimeUnitChoice::Ms => "ms",
            TimeUnitChoice::Us => "µs",
            TimeUnitChoice::Ns => "ns",
            TimeUnitChoice::NoTime => "no time column (count at the rate)",
        }
    }

    /// The factor to seconds, when a unit is chosen.
    pub fn factor(self) -> Option<f64> {
        match self {
            TimeUnitChoice::S => Some(1.0),
            TimeUnitChoice::Ms => Some(1e-3),
            TimeUnitChoice::Us => Some(1e-6),
            TimeUnitChoice::Ns => Some(1e-9),
            TimeUnitChoice::Auto | TimeUnitChoice::NoTime => None,
        }
    }
}

/// How the wizard reads a recording beyond its accelerometer units (kept with the settings;
/// the columns are reset when another file is opened).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ReadingChoice {
    pub time_unit: TimeUnitChoice,
    /// Sample rate for a file read with no time column, Hz.
    pub rate_hz: Option<f64>,
    pub time_col: Option<usize>,
    pub acc_cols: Option<[usize; 3]>,
    pub gyro_cols: Option<[usize; 3]>,
    pub no_gyro: bool,
    pub gyro_units: Option<GyroUnits>,
    /// Read the file as it is where physics contradicts the reading (`--skip-plausibility`).
    pub skip_plausibility: bool,
}

impl ReadingChoice {
    /// These choices on top of `base` (the accelerometer's units).
    pub fn apply(&self, base: ReadOptions) -> ReadOptions {
        let no_time = self.time_unit == TimeUnitChoice::NoTime;
        ReadOptions {
            time_unit: self.time_unit.factor(),
            no_time,
            rate_hz: self.rate_hz.filter(|_| no_time),
            time_col: self.time_col.filter(|_| !no_time),
            acc_cols: self.acc_cols,
            gyro_cols: self.gyro_cols,
            no_gyro: self.no_gyro,
            gyro_units: self.gyro_units,
            skip_plausibility: self.skip_plausibility,
            ..base
        }
    }

    /// The columns kept, for another file (only the units carry over).
    pub fn for_another_file(&self) -> Self {
        Self { time_unit: self.time_unit, rate_hz: self.rate_hz, gyro_units: self.gyro_units, ..Default::default() }
    }
}

/// A role a column can be given from the list.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RoleChoice {
    Ignored,
    Time,
    Acc(usize),
    Gyro(usize),
}

impl RoleChoice {
    pub const ALL: [RoleChoice; 8] = [
        RoleChoice::Ignored,
        RoleChoice::Time,
        RoleChoice::Acc(0),
        RoleChoice::Acc(1),
        RoleChoice::Acc(2),
        RoleChoice::Gyro(0),
        RoleChoice::Gyro(1),
        RoleChoice::Gyro(2),
    ];

    pub fn label(self) -> &'static str {
        match self {
            RoleChoice::Ignored => "ignored",
            RoleChoice::Time => "time",
            RoleChoice::Acc(0) => "acc x",
            RoleChoice::Acc(1) => "acc y",
            RoleChoice::Acc(_) => "acc z",
            RoleChoice::Gyro(0) => "gyro x",
            RoleChoice::Gyro(1) => "gyro y",
            RoleChoice::Gyro(_) => "gyro z",
        }
    }

    /// The role a reading gave a column (a counter, a second time or a magnetometer is ignored here).
    fn of(role: &str) -> Self {
        Self::ALL.into_iter().find(|r| r.label() == role).unwrap_or(RoleChoice::Ignored)
    }
}

/// The columns the edited roles give (0-based).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChosenColumns {
    pub time: Option<usize>,
    pub acc: [usize; 3],
    pub gyro: Option<[usize; 3]>,
}

/// The roles being edited, for the file they were read from.
#[derive(Debug, Clone, PartialEq)]
pub struct ReadingEdit {
    pub path: std::path::PathBuf,
    /// As read, to tell whether anything was changed.
    pub read: Vec<RoleChoice>,
    pub roles: Vec<RoleChoice>,
    /// The gyroscope's unit as it was asked for, and as now chosen (`None`: as stated, or
    /// from the turns).
    pub gyro_units_read: Option<GyroUnits>,
    pub gyro_units: Option<GyroUnits>,
    /// Why the file was refused as read (physics contradicts the reading), if it was.
    pub refused: Option<String>,
    /// Read it as it is all the same.
    pub skip_plausibility: bool,
}

impl ReadingEdit {
    pub fn new(path: std::path::PathBuf, reading: &Reading, gyro_units: Option<GyroUnits>) -> Self {
        let read: Vec<RoleChoice> = reading.columns.iter().map(|c| RoleChoice::of(&c.role)).collect();
        Self {
            path,
            roles: read.clone(),
            read,
            gyro_units_read: gyro_units,
            gyro_units,
            refused: None,
            skip_plausibility: false,
        }
    }

    pub fn changed(&self) -> bool {
        self.roles != self.read || self.gyro_units != self.gyro_units_read || self.skip_plausibility
    }

    /// The columns the roles give, or what is wrong with them: each accelerometer axis once,
    /// the gyroscope's three axes all or none, at most one time column.
    pub fn columns(&self) -> Result<ChosenColumns, String> {
        let find = |want: RoleChoice| -> Result<Option<usize>, String> {
            let at: Vec<usize> = (0..self.roles.len()).filter(|&i| self.roles[i] == want).collect();
            match at[..] {
                [] => Ok(None),
                [one] => Ok(Some(one)),
                _ => Err(format!(
                    "{} is given to columns {}: give each role to one column",
                    want.label(),
                    at.iter().map(|c| c.to_string()).collect::<Vec<_>>().join(" and ")
                )),
            }
        };
        let time = find(RoleChoice::Time)?;
        let acc = [find(RoleChoice::Acc(0))?, find(RoleChoice::Acc(1))?, find(RoleChoice::Acc(2))?];
        let gyro = [find(RoleChoice::Gyro(0))?, find(RoleChoice::Gyro(1))?, find(RoleChoice::Gyro(2))?];
        let [Some(ax), Some(ay), Some(az)] = acc else {
            return Err("the accelerometer needs its x, y and z columns".into());
        };
        let gyro = match gyro {
            [Some(x), Some(y), Some(z)] => Some([x, y, z]),
            [None, None, None] => None,
            _ => return Err("the gyroscope needs all three of x, y and z, or none".into()),
        };
        Ok(ChosenColumns { time, acc: [ax, ay, az], gyro })
    }

    /// `base` with the edited columns in it.
    pub fn choice(&self, base: &ReadingChoice) -> Result<ReadingChoice, String> {
        let ChosenColumns { time: time_col, acc, gyro } = self.columns()?;
        let time_unit = match (time_col, base.time_unit) {
            (None, _) => TimeUnitChoice::NoTime,
            (Some(_), TimeUnitChoice::NoTime) => TimeUnitChoice::Auto,
            (Some(_), u) => u,
        };
        Ok(ReadingChoice {
            time_unit,
            time_col,
            acc_cols: Some(acc),
            gyro_cols: gyro,
            no_gyro: gyro.is_none(),
            gyro_units: self.gyro_units,
            skip_plausibility: self.skip_plausibility,
            ..base.clone()
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::calib::reading::ColumnReading;

    fn reading(roles: &[&str]) -> Reading {
        let columns = roles
            .iter()
            .enumerate()
            .map(|(index, r)| ColumnReading { index, role: (*r).into(), ..Default::default() })
            .collect();
        Reading { columns, ..Default::default() }
    }

    #[test]
    fn roles_become_columns_or_say_what_is_wrong() {
        let r = reading(&["time", "gyro x", "gyro y", "gyro z", "acc x", "acc y", "acc z", "counter"]);
        let mut e = ReadingEdit::new("f.csv".into(), &r, None);
        assert!(!e.changed());
        let cols = |time, acc, gyro| Ok(ChosenColumns { time, acc, gyro });
        assert_eq!(e.columns(), cols(Some(0), [4, 5, 6], Some([1, 2, 3])));
        e.gyro_units = Some(GyroUnits::Deg);
        assert!(e.changed());
        assert_eq!(e.choice(&ReadingChoice::default()).unwrap().gyro_units, Some(GyroUnits::Deg));
        e.gyro_units = None;
        // Swap the triads: the columns follow.
        e.roles.swap(1, 4);
        e.roles.swap(2, 5);
        e.roles.swap(3, 6);
        assert!(e.changed());
        assert_eq!(e.columns(), cols(Some(0), [1, 2, 3], Some([4, 5, 6])));
        // A role twice, an axis missing, a gyroscope with two axes: refused in words.
        e.roles[7] = RoleChoice::Acc(0);
        assert!(e.columns().unwrap_err().contains("acc x is given to columns 1 and 7"));
        e.roles[7] = RoleChoice::Ignored;
        e.roles[1] = RoleChoice::Ignored;
        assert!(e.columns().unwrap_err().contains("accelerometer needs"));
        e.roles[1] = RoleChoice::Acc(0);
        e.roles[4] = RoleChoice::Ignored;
        assert!(e.columns().unwrap_err().contains("all three"));
        // No time column: counted at the rate; no gyroscope: none read.
        let mut e = ReadingEdit::new("f.csv".into(), &reading(&["time", "acc x", "acc y", "acc z"]), None);
        e.roles[0] = RoleChoice::Ignored;
        let c = e.choice(&ReadingChoice { rate_hz: Some(50.0), ..Default::default() }).unwrap();
        assert_eq!(c.time_unit, TimeUnitChoice::NoTime);
        assert!(c.no_gyro && c.gyro_cols.is_none());
        let o = c.apply(ReadOptions::default());
        assert!(o.no_time && o.rate_hz == Some(50.0) && o.time_col.is_none() && o.acc_cols == Some([1, 2, 3]));
    }
}
