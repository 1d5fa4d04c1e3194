//! The catalogue of every calibration: an SQLite database (any SQLite tool opens it) that
//! indexes the result and session files by device model and serial, operator, procedure,
//! date and certificate number. The files stay the record: the catalogue is rebuilt from
//! them whenever it is missing or older than they are ([`Catalogue::refresh`]).
//!
//! It covers the wizard's sessions folder, every result `plumb calibrate --out` writes
//! ([`Catalogue::register`]) and the folders added with `plumb catalogue add DIR`.
//!
//! Tables: `calibrations` (`path`, `kind` result|session, `model`, `serial`, `operator`,
//! `procedure`, `date` RFC 3339, `certificate`, `params`, `expanded`, `units` as JSON
//! objects keyed by parameter — the accelerometer's names, the gyroscope's prefixed
//! `gyro_` — in the result file's own units), `files` (every file looked at, with its
//! modification time), `folders`, `devices` (`serial`, `interval_days`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use rayon::prelude::*;
use rusqlite::{Connection, OptionalExtension, params};
use serde::{Deserialize, Serialize};

use super::result_file::ResultFile;
use super::session::SessionFile;

/// The calibration interval of a device with none set, days.
pub const DEFAULT_INTERVAL_DAYS: f64 = 365.0;

/// One calibration as the catalogue holds it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Entry {
    pub path: String,
    pub kind: String,
    pub model: String,
    pub serial: String,
    pub operator: String,
    pub procedure: String,
    /// RFC 3339 time of the calibration.
    pub date: String,
    pub certificate: Option<String>,
    pub params: BTreeMap<String, f64>,
    /// Expanded uncertainty U (k = 2) per parameter (absent where it has none).
    pub expanded: BTreeMap<String, f64>,
    /// Each parameter's unit, as its result file states it.
    pub units: BTreeMap<String, String>,
}

/// What a refresh did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Refresh {
    /// Files looked at, (re)indexed, and dropped because they are gone.
    pub seen: usize,
    pub indexed: usize,
    pub dropped: usize,
    /// Files that could not be read, with why (they are skipped, not fatal).
    pub errors: Vec<String>,
}

pub struct Catalogue {
    conn: Connection,
    sessions_dir: PathBuf,
    /// The folder of the lists of added folders and registered results (plain text, one
    /// path a line: `folders.txt`, `results.txt`), so that a catalogue deleted or lost is
    /// rebuilt whole from the files.
    home: PathBuf,
}

const SCHEMA: &str = "
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS folders (path TEXT PRIMARY KEY);
CREATE TABLE IF NOT EXISTS files (path TEXT PRIMARY KEY, mtime_ns INTEGER NOT NULL);
CREATE TABLE IF NOT EXISTS calibrations (
    path TEXT PRIMARY KEY REFERENCES files(path) ON DELETE CASCADE,
    kind TEXT NOT NULL,
    model TEXT NOT NULL,
    serial TEXT NOT NULL,
    operator TEXT NOT NULL,
    procedure TEXT NOT NULL,
    date TEXT NOT NULL,
    certificate TEXT,
    params TEXT NOT NULL,
    expanded TEXT NOT NULL,
    units TEXT NOT NULL
);
CREATE INDEX IF NOT EXISTS calibrations_serial ON calibrations (serial, date);
CREATE INDEX IF NOT EXISTS calibrations_model ON calibrations (model, date);
CREATE INDEX IF NOT EXISTS calibrations_operator ON calibrations (operator);
CREATE INDEX IF NOT EXISTS calibrations_procedure ON calibrations (procedure);
CREATE INDEX IF NOT EXISTS calibrations_date ON calibrations (date);
CREATE INDEX IF NOT EXISTS calibrations_certificate ON calibrations (certificate);
CREATE TABLE IF NOT EXISTS devices (serial TEXT PRIMARY KEY, interval_days REAL NOT NULL);
INSERT OR IGNORE INTO meta (key, value) VALUES ('schema', '1');
";

fn db_err(path: &Path) -> impl Fn(rusqlite::Error) -> String + '_ {
    move |e| format!("{}: {e}", path.display())
}

impl Catalogue {
    /// Open (or create) the catalogue at `db`, indexing `sessions_dir` among its folders.
    pub fn open(db: &Path, sessions_dir: &Path) -> Result<Self, String> {
        if let Some(dir) = db.parent() {
            std::fs::create_dir_all(dir).map_err(|e| format!("{}: cannot create the folder: {e}", dir.display()))?;
        }
        let conn = Connection::open(db).map_err(db_err(db))?;
        conn.busy_timeout(std::time::Duration::from_secs(10)).map_err(db_err(db))?;
        conn.execute_batch("PRAGMA foreign_keys = ON; PRAGMA journal_mode = WAL;").map_err(db_err(db))?;
        conn.execute_batch(SCHEMA).map_err(db_err(db))?;
        let home = db.parent().map(Path::to_path_buf).unwrap_or_default();
        Ok(Self { conn, sessions_dir: sessions_dir.to_path_buf(), home })
    }

    /// The catalogue of the data folder (`PLUMB_HOME`), refreshed from its files.
    pub fn open_home() -> Result<Self, String> {
        let mut c = Self::open(&super::home::catalogue_path(), &super::home::sessions_dir())?;
        c.refresh()?;
        Ok(c)
    }

    /// Add a folder whose result and session files the catalogue indexes (with its subfolders).
    pub fn add_folder(&mut self, dir: &Path) -> Result<Refresh, String> {
        let dir = std::fs::canonicalize(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        if !dir.is_dir() {
            return Err(format!("{}: not a folder", dir.display()));
        }
        self.remember("folders.txt", &dir)?;
        self.conn
            .execute("INSERT OR IGNORE INTO folders (path) VALUES (?1)", params![dir.to_string_lossy()])
            .map_err(|e| e.to_string())?;
        self.refresh()
    }

    /// Index one result file now (what `plumb calibrate --out` writes).
    pub fn register(&mut self, file: &Path) -> Result<(), String> {
        let path = std::fs::canonicalize(file).map_err(|e| format!("{}: {e}", file.display()))?;
        self.remember("results.txt", &path)?;
        let parsed = parse(&path);
        let tx = self.conn.transaction().map_err(|e| e.to_string())?;
        store(&tx, &path, mtime_ns(&path), parsed.as_ref().ok().and_then(|e| e.as_ref()))?;
        tx.commit().map_err(|e| e.to_string())?;
        parsed.map(|_| ())
    }

    /// Append a path to one of the lists (once).
    fn remember(&self, list: &str, path: &Path) -> Result<(), String> {
        let file = self.home.join(list);
        let line = path.to_string_lossy();
        if read_list(&file).iter().any(|p| p.as_os_str() == path.as_os_str()) {
            return Ok(());
        }
        use std::io::Write as _;
        std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&file)
            .and_then(|mut f| writeln!(f, "{line}"))
            .map_err(|e| format!("{}: {e}", file.display()))
    }

    /// Bring the catalogue up to the files: every file of the folders (the sessions folder,
    /// the added ones) and every registered result newer than its entry is read again, new
    /// ones are added, and the entries of files that are gone are dropped.
    pub fn refresh(&mut self) -> Result<Refresh, String> {
        let mut folders: Vec<PathBuf> = vec![self.sessions_dir.clone()];
        folders.extend(read_list(&self.home.join("folders.txt")));
        {
            let mut q = self.conn.prepare("SELECT path FROM folders").map_err(|e| e.to_string())?;
            let rows = q.query_map([], |r| r.get::<_, String>(0)).map_err(|e| e.to_string())?;
            folders.extend(rows.filter_map(Result::ok).map(PathBuf::from));
        }
        let known: BTreeMap<String, i64> = {
            let mut q = self.conn.prepare("SELECT path, mtime_ns FROM files").map_err(|e| e.to_string())?;
            let rows =
                q.query_map([], |r| Ok((r.get::<_, String>(0)?, r.get::<_, i64>(1)?))).map_err(|e| e.to_string())?;
            rows.filter_map(Result::ok).collect()
        };
        let mut candidates: Vec<PathBuf> = Vec::new();
        for f in &folders {
            collect(f, 0, &mut candidates);
        }
        candidates.extend(known.keys().map(PathBuf::from));
        candidates.extend(read_list(&self.home.join("results.txt")));
        candidates.sort();
        candidates.dedup();
        let mut report = Refresh::default();
        let mut gone = Vec::new();
        let mut changed = Vec::new();
        for p in candidates {
            report.seen += 1;
            let key = p.to_string_lossy().into_owned();
            match (p.exists(), known.get(&key)) {
                (false, Some(_)) => gone.push(key),
                (false, None) => {}
                (true, Some(&m)) if m == mtime_ns(&p) => {}
                (true, _) => changed.push(p),
            }
        }
        // Reading and parsing the files is the work: on every core; storing them, one transaction.
        let parsed: Vec<(PathBuf, i64, Result<Option<Entry>, String>)> =
            changed.into_par_iter().map(|p| (p.clone(), mtime_ns(&p), parse(&p))).collect();
        let tx = self.conn.transaction().map_err(|e| e.to_string())?;
        for key in &gone {
            tx.execute("DELETE FROM files WHERE path = ?1", params![key]).map_err(|e| e.to_string())?;
            report.dropped += 1;
        }
        for (p, m, e) in &parsed {
            match e {
                Ok(entry) => {
                    store(&tx, p, *m, entry.as_ref())?;
                    report.indexed += usize::from(entry.is_some());
                }
                Err(why) => {
                    store(&tx, p, *m, None)?;
                    report.errors.push(why.clone());
                }
            }
        }
        // The certificates: from the register (the record), into each calibration's row.
        let register = crate::io::register::Register::at(&self.home.join("certificates.jsonl"));
        let stamp =
            format!("{}:{}", mtime_ns(&register.path), std::fs::metadata(&register.path).map_or(0, |m| m.len()));
        let applied: Option<String> = tx
            .query_row("SELECT value FROM meta WHERE key = 'register'", [], |r| r.get(0))
            .optional()
            .map_err(|e| e.to_string())?;
        if !parsed.is_empty() || applied.as_deref() != Some(stamp.as_str()) {
            match register.read() {
                Ok(issued) => {
                    let mut q = tx
                        .prepare("UPDATE calibrations SET certificate = ?1 WHERE path = ?2")
                        .map_err(|e| e.to_string())?;
                    for c in &issued {
                        q.execute(params![c.number, c.result]).map_err(|e| e.to_string())?;
                    }
                }
                Err(e) => report.errors.push(e),
            }
            tx.execute("INSERT OR REPLACE INTO meta (key, value) VALUES ('register', ?1)", params![stamp])
                .map_err(|e| e.to_string())?;
        }
        tx.execute(
            "INSERT OR REPLACE INTO meta (key, value) VALUES ('refreshed', ?1)",
            params![humantime::format_rfc3339_seconds(std::time::SystemTime::now()).to_string()],
        )
        .map_err(|e| e.to_string())?;
        tx.commit().map_err(|e| e.to_string())?;
        Ok(report)
    }

    /// Every calibration of a device (by serial), oldest first.
    pub fn history(&self, serial: &str) -> Result<Vec<Entry>, String> {
        self.query("WHERE serial = ?1 ORDER BY date, path", params![serial])
    }

    /// Every device's last calibration, by serial.
    pub fn last_by_device(&self) -> Result<Vec<Entry>, String> {
        self.query(
            "WHERE serial != '' AND date = (SELECT MAX(c2.date) FROM calibrations c2 WHERE c2.serial = calibrations.serial) ORDER BY serial",
            params![],
        )
    }

    /// Every device (serial) with its model and its number of calibrations.
    pub fn devices(&self) -> Result<Vec<(String, String, usize)>, String> {
        let mut q = self
            .conn
            .prepare("SELECT serial, MAX(model), COUNT(*) FROM calibrations WHERE serial != '' GROUP BY serial ORDER BY serial")
            .map_err(|e| e.to_string())?;
        let rows = q
            .query_map([], |r| Ok((r.get::<_, String>(0)?, r.get::<_, String>(1)?, r.get::<_, i64>(2)? as usize)))
            .map_err(|e| e.to_string())?;
        rows.collect::<Result<_, _>>().map_err(|e| e.to_string())
    }

    /// The calibration interval of a device, days.
    pub fn interval_days(&self, serial: &str) -> f64 {
        self.conn
            .query_row("SELECT interval_days FROM devices WHERE serial = ?1", params![serial], |r| r.get(0))
            .optional()
            .ok()
            .flatten()
            .unwrap_or(DEFAULT_INTERVAL_DAYS)
    }

    /// Set a device's calibration interval, days.
    pub fn set_interval_days(&mut self, serial: &str, days: f64) -> Result<(), String> {
        self.conn
            .execute("INSERT OR REPLACE INTO devices (serial, interval_days) VALUES (?1, ?2)", params![serial, days])
            .map(|_| ())
            .map_err(|e| e.to_string())
    }

    /// How many calibrations the catalogue holds.
    pub fn len(&self) -> usize {
        self.conn.query_row("SELECT COUNT(*) FROM calibrations", [], |r| r.get::<_, i64>(0)).unwrap_or(0) as usize
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn query(&self, tail: &str, args: &[&dyn rusqlite::ToSql]) -> Result<Vec<Entry>, String> {
        let sql = format!(
            "SELECT path, kind, model, serial, operator, procedure, date, certificate, params, expanded, units FROM calibrations {tail}"
        );
        let mut q = self.conn.prepare_cached(&sql).map_err(|e| e.to_string())?;
        let rows = q
            .query_map(args, |r| {
                let json = |i: usize| -> rusqlite::Result<String> { r.get(i) };
                Ok((
                    Entry {
                        path: r.get(0)?,
                        kind: r.get(1)?,
                        model: r.get(2)?,
                        serial: r.get(3)?,
                        operator: r.get(4)?,
                        procedure: r.get(5)?,
                        date: r.get(6)?,
                        certificate: r.get(7)?,
                        params: BTreeMap::new(),
                        expanded: BTreeMap::new(),
                        units: BTreeMap::new(),
                    },
                    json(8)?,
                    json(9)?,
                    json(10)?,
                ))
            })
            .map_err(|e| e.to_string())?;
        let mut out = Vec::new();
        for row in rows {
            let (mut e, p, u, units) = row.map_err(|e| e.to_string())?;
            e.params = serde_json::from_str(&p).map_err(|x| x.to_string())?;
            e.expanded = serde_json::from_str(&u).map_err(|x| x.to_string())?;
            e.units = serde_json::from_str(&units).map_err(|x| x.to_string())?;
            out.push(e);
        }
        Ok(out)
    }
}

/// The paths of a list file, one a line (none when it does not exist).
fn read_list(file: &Path) -> Vec<PathBuf> {
    std::fs::read_to_string(file)
        .map(|t| t.lines().map(str::trim).filter(|l| !l.is_empty()).map(PathBuf::from).collect())
        .unwrap_or_default()
}

/// Result and session files under `dir` (subfolders to a depth of 8).
fn collect(dir: &Path, depth: usize, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else { return };
    for e in rd.flatten() {
        let p = e.path();
        if p.is_dir() && depth < 8 {
            collect(&p, depth + 1, out);
        } else if p.extension().is_some_and(|x| x == "json") {
            out.push(std::fs::canonicalize(&p).unwrap_or(p));
        }
    }
}

fn mtime_ns(p: &Path) -> i64 {
    std::fs::metadata(p)
        .and_then(|m| m.modified())
        .ok()
        .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
        .map_or(0, |d| d.as_nanos() as i64)
}

/// A file's calibration: `None` for a JSON file that is not Plumb's (or a session not yet fitted).
fn parse(path: &Path) -> Result<Option<Entry>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let head = &text[..text.len().min(400)];
    let result = if head.contains("\"plumb.calibration/") {
        serde_json::from_str::<ResultFile>(&text).map_err(|e| format!("{}: {e}", path.display()))?
    } else if head.contains("\"plumb.session/") {
        let s: SessionFile = serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
        match s.result {
            Some(r) => r,
            None => return Ok(None),
        }
    } else {
        return Ok(None);
    };
    let kind = if head.contains("\"plumb.session/") { "session" } else { "result" };
    Ok(Some(entry_of(&result, &path.to_string_lossy(), kind)))
}

/// A result file's entry: its metadata, and its parameters with their U and units.
pub fn entry_of(r: &ResultFile, path: &str, kind: &str) -> Entry {
    let (mut params, mut expanded, mut units) = (BTreeMap::new(), BTreeMap::new(), BTreeMap::new());
    let acc = &r.accelerometer;
    for (i, (name, v)) in crate::calib::model::PARAM_NAMES.iter().zip(acc.params.to_array()).enumerate() {
        params.insert(name.to_string(), v);
        units.insert(name.to_string(), acc.input_units.param_unit(i).to_string());
        if let Some(u) = acc.uncertainty.as_ref().and_then(|u| u.get(*name)).filter(|u| u.expanded.is_finite()) {
            expanded.insert(name.to_string(), u.expanded);
        }
    }
    if let Some(g) = &r.gyroscope {
        for (i, (name, v)) in crate::calib::gyro::GYRO_PARAM_NAMES.iter().zip(g.params.to_array()).enumerate() {
            let key = format!("gyro_{name}");
            params.insert(key.clone(), v);
            units.insert(key.clone(), g.param_unit(i).to_string());
            if let Some(u) = g.uncertainty.as_ref().and_then(|u| u.get(*name)).filter(|u| u.expanded.is_finite()) {
                expanded.insert(key, u.expanded);
            }
        }
    }
    let m = &r.metadata;
    let date = if m.calibrated.is_empty() { m.created.clone() } else { m.calibrated.clone() };
    Entry {
        path: path.into(),
        kind: kind.into(),
        model: m.device.clone(),
        serial: m.serial.clone(),
        operator: m.operator.clone(),
        procedure: m.procedure.clone(),
        date,
        certificate: None,
        params,
        expanded,
        units,
    }
}

fn store(tx: &rusqlite::Transaction, path: &Path, mtime: i64, entry: Option<&Entry>) -> Result<(), String> {
    let key = path.to_string_lossy();
    tx.execute(
        "INSERT INTO files (path, mtime_ns) VALUES (?1, ?2) ON CONFLICT(path) DO UPDATE SET mtime_ns = excluded.mtime_ns",
        params![key, mtime],
    )
    .map_err(|e| e.to_string())?;
    tx.execute("DELETE FROM calibrations WHERE path = ?1", params![key]).map_err(|e| e.to_string())?;
    let Some(e) = entry else { return Ok(()) };
    tx.execute(
        "INSERT INTO calibrations (path, kind, model, serial, operator, procedure, date, certificate, params, expanded, units)
         VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11)",
        params![
            key,
            e.kind,
            e.model,
            e.serial,
            e.operator,
            e.procedure,
            e.date,
            e.certificate,
            json(&e.params),
            json(&e.expanded),
            json(&e.units)
        ],
    )
    .map_err(|e| e.to_string())?;
    Ok(())
}

/// A map as a JSON object.
fn json<V: Serialize>(m: &BTreeMap<String, V>) -> String {
    serde_json::to_string(m).unwrap_or_else(|_| "{}".into())
}

/// A device's history as the wizard's History screen shows it (loaded on its worker).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct HistoryData {
    /// (serial, model, calibrations), by serial.
    pub devices: Vec<(String, String, usize)>,
    pub serial: String,
    /// That device's calibrations, oldest first.
    pub entries: Vec<Entry>,
    pub interval_days: f64,
    /// Figured once when loaded, not at every frame: the due date, each parameter's drift
    /// per year (its own unit) and the changes the uncertainties do not explain.
    pub due: Option<Due>,
    pub drift: BTreeMap<String, f64>,
    pub changes: Vec<Change>,
    /// The catalogue's file.
    pub db: PathBuf,
}

impl HistoryData {
    pub fn load(db: &Path, sessions: &Path, serial: Option<String>) -> Result<Self, String> {
        let mut c = Catalogue::open(db, sessions)?;
        c.refresh()?;
        let devices = c.devices()?;
        let serial = serial.or_else(|| devices.first().map(|d| d.0.clone())).unwrap_or_default();
        let entries = if serial.is_empty() { Vec::new() } else { c.history(&serial)? };
        let interval_days = c.interval_days(&serial);
        Ok(Self {
            devices,
            due: entries.last().and_then(|e| due(e, interval_days)),
            drift: drift_per_year(&entries),
            changes: unexplained_changes(&entries),
            interval_days,
            serial,
            entries,
            db: db.to_path_buf(),
        })
    }
}

/// A parameter's value or difference in the unit people read it in: scales as ppm of their
/// nominal value (1, or 180/π for a gyroscope in °/s), misalignments in mrad, m/s² biases in
/// mg, rad/s biases in °/s; counts stay counts. (value, unit).
pub fn shown(name: &str, unit: &str, v: f64, difference: bool) -> (f64, &'static str) {
    let scale = matches!(name.trim_start_matches("gyro_"), "sx" | "sy" | "sz");
    let nominal = if unit.starts_with("(°/s)") { 180.0 / std::f64::consts::PI } else { 1.0 };
    match unit {
        _ if scale && (unit.starts_with("(m/s²)") || unit.starts_with("(rad/s)") || unit.starts_with("(°/s)")) => {
            ((if difference { v } else { v - nominal }) / nominal * 1e6, "ppm")
        }
        "rad" => (v * 1e3, "mrad"),
        "m/s²" => (v * 1e3 / crate::calib::gravity::STANDARD_GRAVITY_MPS2, "mg"),
        "rad/s" => (v.to_degrees(), "°/s"),
        "°/s" => (v, "°/s"),
        "counts per m/s²" => (v, "counts per m/s²"),
        "counts per rad/s" => (v, "counts per rad/s"),
        _ => (v, "counts"),
    }
}

/// The normalised error of each parameter between two calibrations of a device:
/// E_n = (x₂ − x₁) / √(U₁² + U₂²), where both have a U (|E_n| > 1: a change the
/// uncertainties do not explain).
pub fn normalised_errors(before: &Entry, after: &Entry) -> BTreeMap<String, f64> {
    after
        .params
        .iter()
        .filter_map(|(k, x2)| {
            let (x1, u1, u2) = (before.params.get(k)?, before.expanded.get(k)?, after.expanded.get(k)?);
            let d = (u1 * u1 + u2 * u2).sqrt();
            (d > 0.0).then(|| (k.clone(), (x2 - x1) / d))
        })
        .collect()
}

/// Seconds since the Unix epoch of an RFC 3339 date.
pub fn epoch_s(date: &str) -> Option<f64> {
    humantime::parse_rfc3339_weak(date).ok()?.duration_since(std::time::UNIX_EPOCH).ok().map(|d| d.as_secs_f64())
}

/// The date part of an RFC 3339 time.
pub fn day(date: &str) -> &str {
    date.get(..10).unwrap_or(date)
}

/// Seconds since the Unix epoch, now.
pub fn now_s() -> f64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0.0, |d| d.as_secs_f64())
}

/// A parameter key's place in the tables: the order of X, then X_g (`gyro_` keys).
pub fn param_order(k: &str) -> usize {
    let acc = crate::calib::model::PARAM_NAMES.iter().position(|n| *n == k);
    let gyro = k.strip_prefix("gyro_").and_then(|g| crate::calib::gyro::GYRO_PARAM_NAMES.iter().position(|n| *n == g));
    acc.or(gyro.map(|g| 100 + g)).unwrap_or(usize::MAX)
}

/// When a device falls due: its last calibration plus its interval.
#[derive(Debug, Clone, PartialEq)]
pub struct Due {
    /// The due date, RFC 3339.
    pub date: String,
    /// Days from now (negative: overdue).
    pub days_left: f64,
}

pub fn due(last: &Entry, interval_days: f64) -> Option<Due> {
    let t = epoch_s(&last.date)? + interval_days * 86_400.0;
    let when = std::time::UNIX_EPOCH + std::time::Duration::from_secs_f64(t.max(0.0));
    Some(Due { date: humantime::format_rfc3339_seconds(when).to_string(), days_left: (t - now_s()) / 86_400.0 })
}

/// A change between two consecutive calibrations that their uncertainties do not explain
/// (|E_n| > 1), the difference in the unit people read it in.
#[derive(Debug, Clone, PartialEq)]
pub struct Change {
    pub param: String,
    pub from: String,
    pub to: String,
    pub delta: f64,
    pub unit: &'static str,
    pub en: f64,
}

impl Change {
    /// "bz moved by +2.003 mg from 2025-04-10 to 2025-07-10, E_n 25.5".
    pub fn describe(&self) -> String {
        format!(
            "{} moved by {:+.3} {} from {} to {}, E_n {:.1}",
            self.param,
            self.delta,
            self.unit,
            day(&self.from),
            day(&self.to),
            self.en
        )
    }
}

/// Every change between consecutive calibrations with |E_n| > 1, in date order.
pub fn unexplained_changes(entries: &[Entry]) -> Vec<Change> {
    let mut out = Vec::new();
    for w in entries.windows(2) {
        let mut en: Vec<(String, f64)> =
            normalised_errors(&w[0], &w[1]).into_iter().filter(|(_, e)| e.abs() > 1.0).collect();
        en.sort_by_key(|(k, _)| param_order(k));
        for (k, en) in en {
            let unit = w[1].units.get(&k).map(String::as_str).unwrap_or("");
            let (delta, unit) = shown(&k, unit, w[1].params[&k] - w[0].params[&k], true);
            out.push(Change { param: k, from: w[0].date.clone(), to: w[1].date.clone(), delta, unit, en });
        }
    }
    out
}

/// Seconds in a year (365.25 days).
pub const YEAR_S: f64 = 365.25 * 86_400.0;

/// Each parameter's drift: the least-squares slope of its values over time, per year, in
/// its own unit, where two calibrations or more at different times have it.
pub fn drift_per_year(entries: &[Entry]) -> BTreeMap<String, f64> {
    let mut by: BTreeMap<&str, Vec<(f64, f64)>> = BTreeMap::new();
    for e in entries {
        let Some(t) = epoch_s(&e.date) else { continue };
        for (k, v) in &e.params {
            by.entry(k).or_default().push((t / YEAR_S, *v));
        }
    }
    by.into_iter()
        .filter_map(|(k, pts)| {
            let n = pts.len() as f64;
            let (mt, mv) = (pts.iter().map(|p| p.0).sum::<f64>() / n, pts.iter().map(|p| p.1).sum::<f64>() / n);
            let sxx: f64 = pts.iter().map(|p| (p.0 - mt).powi(2)).sum();
            let sxy: f64 = pts.iter().map(|p| (p.0 - mt) * (p.1 - mv)).sum();
            (pts.len() >= 2 && sxx > 0.0).then(|| (k.to_string(), sxy / sxx))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entry(date: &str, bz: f64, u: f64) -> Entry {
        Entry {
            path: String::new(),
            kind: "result".into(),
            model: String::new(),
            serial: "S1".into(),
            operator: String::new(),
            procedure: String::new(),
            date: date.into(),
            certificate: None,
            params: [("bz".to_string(), bz)].into(),
            expanded: [("bz".to_string(), u)].into(),
            units: [("bz".to_string(), "m/s²".to_string())].into(),
        }
    }

    #[test]
    fn normalised_error_and_drift() {
        let a = entry("2026-01-01T00:00:00Z", 0.10, 0.003);
        let b = entry("2027-01-01T00:00:00Z", 0.11, 0.004);
        let en = normalised_errors(&a, &b);
        assert!((en["bz"] - 0.01 / 0.005).abs() < 1e-12, "{en:?}");
        let d = drift_per_year(&[a, b]);
        assert!((d["bz"] - 0.01 * YEAR_S / (365.0 * 86_400.0)).abs() < 1e-9, "{d:?}");
        let (mg, unit) = shown("bz", "m/s²", 0.0980665, true);
        assert!((mg - 10.0).abs() < 1e-12 && unit == "mg", "{mg} {unit}");
        let (ppm, u) = shown("sx", "(m/s²)/(m/s²)", 1.0001, false);
        assert!((ppm - 100.0).abs() < 1e-6 && u == "ppm");
        let (ppm, _) = shown("gyro_sx", "(°/s)/(rad/s)", 57.29577951308232 * 1.001, false);
        assert!((ppm - 1000.0).abs() < 1e-6, "{ppm}");
    }
}
