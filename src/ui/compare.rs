//! The Compare screen's state: saved sessions with a result, their groups, sorting,
//! and the [`Comparison`] of the groups (computed from the rows, never stored twice).

use std::path::PathBuf;

use crate::calib::model::N_PARAMS;
use crate::calib::recording::Units;
use crate::calib::stats::{Comparison, StatsError};
use crate::io::session::SessionFile;

/// One saved session with a result.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    pub path: PathBuf,
    pub id: String,
    pub date: String,
    pub device: String,
    pub operator: String,
    pub procedure: String,
    pub rms_after_mg: f64,
    pub units: Units,
    pub params: [f64; N_PARAMS],
    /// The gyroscope's units and parameters, when the session calibrated one.
    pub gyro: Option<(crate::calib::recording::GyroUnits, [f64; 12])>,
    /// The group this session is in, if any.
    pub group: Option<String>,
}

impl Row {
    /// A row from a session with a result (`None` without one).
    pub fn from_session(path: PathBuf, s: &SessionFile) -> Option<Self> {
        let r = s.result.as_ref()?;
        Some(Self {
            path,
            id: s.id.clone(),
            date: s.updated.get(..16).unwrap_or(&s.updated).replace('T', " "),
            device: [r.metadata.device.as_str(), r.metadata.serial.as_str()].join(" ").trim().to_string(),
            operator: r.metadata.operator.clone(),
            procedure: r.metadata.procedure.clone(),
            rms_after_mg: r.fit.rms_after_mg,
            units: r.accelerometer.input_units,
            params: r.accelerometer.params.to_array(),
            gyro: r.gyroscope.as_ref().map(|g| (g.input_units, g.params.to_array())),
            group: None,
        })
    }
}

/// Sort keys of the session list.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SortKey {
    Date,
    Device,
    Operator,
    Procedure,
    Rms,
}

/// The Compare screen.
#[derive(Debug, Clone, PartialEq)]
pub struct CompareScreen {
    pub rows: Vec<Row>,
    pub loading: Option<u64>,
    pub errors: Vec<String>,
    pub sort: SortKey,
    pub descending: bool,
    pub welch: bool,
    pub alpha: f64,
    /// Compare sessions of different devices or units anyway.
    pub force: bool,
}

impl Default for CompareScreen {
    fn default() -> Self {
        Self {
            rows: Vec::new(),
            loading: None,
            errors: Vec::new(),
            sort: SortKey::Date,
            descending: true,
            welch: false,
            alpha: 0.05,
            force: false,
        }
    }
}

/// Why the groups cannot be compared yet.
#[derive(Debug, Clone, PartialEq)]
pub enum NotReady {
    FewerThanTwoGroups,
    Mixed(String),
    Group(String, StatsError),
}

impl std::fmt::Display for NotReady {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            NotReady::FewerThanTwoGroups => {
                write!(f, "put sessions into at least two groups (e.g. group by procedure label)")
            }
            NotReady::Mixed(m) => write!(f, "{m}; tick “compare anyway” to compare them regardless"),
            NotReady::Group(g, e) => write!(f, "group “{g}”: {e}"),
        }
    }
}

impl CompareScreen {
    /// Put every session into the group named by its procedure label (unlabelled ones stay out).
    pub fn group_by_procedure(&mut self) {
        for r in &mut self.rows {
            r.group = (!r.procedure.trim().is_empty()).then(|| r.procedure.trim().to_string());
        }
    }

    /// Sort the rows by a key (the same key again flips the order).
    pub fn sort_by(&mut self, key: SortKey) {
        if self.sort == key {
            self.descending = !self.descending;
        } else {
            self.sort = key;
            self.descending = key == SortKey::Date;
        }
        let desc = self.descending;
        self.rows.sort_by(|a, b| {
            let o = match key {
                SortKey::Date => a.date.cmp(&b.date),
                SortKey::Device => a.device.cmp(&b.device),
                SortKey::Operator => a.operator.cmp(&b.operator),
                SortKey::Procedure => a.procedure.cmp(&b.procedure),
                SortKey::Rms => a.rms_after_mg.total_cmp(&b.rms_after_mg),
            };
            if desc { o.reverse() } else { o }
        });
    }

    /// Group names in order of first appearance.
    pub fn group_names(&self) -> Vec<String> {
        let mut names: Vec<String> = Vec::new();
        for g in self.rows.iter().filter_map(|r| r.group.clone()) {
            if !names.contains(&g) {
                names.push(g);
            }
        }
        names
    }

    /// The comparison of the current groups, or why there is none.
    pub fn comparison(&self) -> Result<Comparison, NotReady> {
        let names = self.group_names();
        if names.len() < 2 {
            return Err(NotReady::FewerThanTwoGroups);
        }
        let grouped: Vec<&Row> = self.rows.iter().filter(|r| r.group.is_some()).collect();
        let units = grouped.first().map(|r| r.units).unwrap_or(Units::Mps2);
        if !self.force {
            let devices: std::collections::BTreeSet<&str> =
                grouped.iter().map(|r| r.device.as_str()).filter(|d| !d.is_empty()).collect();
            if grouped.iter().any(|r| r.units != units) {
                return Err(NotReady::Mixed("the grouped sessions use different units".into()));
            }
            if devices.len() > 1 {
                return Err(NotReady::Mixed(format!(
                    "the grouped sessions come from different devices ({})",
                    devices.into_iter().collect::<Vec<_>>().join(", ")
                )));
            }
        }
        // The gyroscope's parameters join when every grouped session has them, in one unit.
        let gyro = match grouped.first().and_then(|r| r.gyro.map(|g| g.0)) {
            Some(u) if grouped.iter().all(|r| r.gyro.map(|g| g.0) == Some(u)) => Some(u),
            _ => None,
        };
        let labels = crate::io::comparison::labels(units, gyro);
        let groups = names
            .iter()
            .map(|n| {
                let rows = grouped.iter().filter(|r| r.group.as_deref() == Some(n));
                (
                    n.clone(),
                    rows.map(|r| crate::io::comparison::scaled(&r.params, r.gyro.as_ref().map(|g| &g.1), &labels))
                        .collect(),
                )
            })
            .collect();
        let params = labels.into_iter().map(|l| l.0).collect();
        Comparison::new(params, groups, self.welch).map_err(|(g, e)| NotReady::Group(g, e))
    }
}
