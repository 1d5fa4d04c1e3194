//! The register of issued certificates: `certificates.jsonl` in the data folder, one JSON
//! object a line, appended under an exclusive lock and never rewritten. Each lab's numbers
//! are sequential in it; the catalogue reads it for each calibration's certificate.

use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::io::result_file::ResultFile;

/// One issued certificate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Issued {
    pub number: String,
    /// The lab's name, as its `lab.toml` states it: numbers are sequential per lab.
    pub lab: String,
    pub seq: u32,
    /// The result file certified (absolute path).
    pub result: String,
    /// The result's device serial, fit time and calibration date: which result it is,
    /// wherever its file is copied.
    pub serial: String,
    pub result_created: String,
    pub calibrated: String,
    /// RFC 3339 date of issue.
    pub issued: String,
    /// The PDF written (absolute path).
    pub pdf: String,
    /// The certificate this one replaces (an amendment).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub replaces: Option<String>,
    #[serde(default)]
    pub customer: String,
}

/// Which result a certificate is of.
#[derive(Debug, Clone, PartialEq)]
pub struct Identity {
    pub serial: String,
    pub created: String,
    pub calibrated: String,
}

impl Identity {
    pub fn of(r: &ResultFile) -> Self {
        let m = &r.metadata;
        Self { serial: m.serial.clone(), created: m.created.clone(), calibrated: m.calibrated.clone() }
    }
}

/// The certificate in force for a result: the lab's latest of it that no later one replaces.
pub fn current_of<'a>(entries: &'a [Issued], lab: &str, id: &Identity) -> Option<&'a Issued> {
    entries
        .iter()
        .filter(|e| {
            e.lab == lab && e.serial == id.serial && e.result_created == id.created && e.calibrated == id.calibrated
        })
        .rfind(|e| !entries.iter().any(|n| n.replaces.as_deref() == Some(e.number.as_str())))
}

/// The register file.
#[derive(Debug, Clone)]
pub struct Register {
    pub path: PathBuf,
}

impl Register {
    /// The register of the data folder (`PLUMB_HOME`).
    pub fn home() -> Self {
        Self { path: crate::io::home::data_home().join("certificates.jsonl") }
    }

    pub fn at(path: &Path) -> Self {
        Self { path: path.to_path_buf() }
    }

    /// Every certificate issued, in the order of issue (an absent register is empty).
    pub fn read(&self) -> Result<Vec<Issued>, String> {
        let f = match std::fs::File::open(&self.path) {
            Ok(f) => f,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
            Err(e) => return Err(format!("{}: {e}", self.path.display())),
        };
        parse(std::io::BufReader::new(f), &self.path)
    }

    /// Run `issue` with the register locked against every other Plumb and the certificates
    /// issued so far; the entry it returns is appended (and synced) before the lock goes.
    pub fn with_lock(&self, issue: impl FnOnce(&[Issued]) -> Result<Issued, String>) -> Result<Issued, String> {
        if let Some(dir) = self.path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        }
        let fail = |e: std::io::Error| format!("{}: {e}", self.path.display());
        let mut file =
            std::fs::OpenOptions::new().read(true).append(true).create(true).open(&self.path).map_err(fail)?;
        file.lock().map_err(fail)?;
        let entries = parse(std::io::BufReader::new(&file), &self.path)?;
        let entry = issue(&entries)?;
        let mut line = serde_json::to_string(&entry).map_err(|e| e.to_string())?;
        line.push('\n');
        if let Err(e) = file.write_all(line.as_bytes()).and_then(|_| file.sync_all()) {
            // The PDF is not a certificate without its line: take it back.
            let _ = std::fs::remove_file(&entry.pdf);
            return Err(fail(e));
        }
        Ok(entry)
    }
}

fn parse(reader: impl BufRead, path: &Path) -> Result<Vec<Issued>, String> {
    let mut out = Vec::new();
    for (i, line) in reader.lines().enumerate() {
        let line = line.map_err(|e| format!("{}:{}: {e}", path.display(), i + 1))?;
        if line.trim().is_empty() {
            continue;
        }
        let e: Issued = serde_json::from_str(&line)
            .map_err(|e| format!("{}:{}:{}: not a register line: {e}", path.display(), i + 1, e.column()))?;
        out.push(e);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn issued(number: &str, seq: u32, replaces: Option<&str>) -> Issued {
        Issued {
            number: number.into(),
            lab: "Lab".into(),
            seq,
            result: "/r.json".into(),
            serial: "S1".into(),
            result_created: "2026-01-01T00:00:00Z".into(),
            calibrated: "2026-01-01T00:00:00Z".into(),
            issued: "2026-01-02T00:00:00Z".into(),
            pdf: "/c.pdf".into(),
            replaces: replaces.map(String::from),
            customer: "C".into(),
        }
    }

    #[test]
    fn the_certificate_in_force_is_the_last_not_replaced() {
        let id = Identity {
            serial: "S1".into(),
            created: "2026-01-01T00:00:00Z".into(),
            calibrated: "2026-01-01T00:00:00Z".into(),
        };
        let list = vec![issued("L-00001", 1, None), issued("L-00002", 2, Some("L-00001"))];
        assert_eq!(current_of(&list, "Lab", &id).map(|e| e.number.as_str()), Some("L-00002"));
        assert_eq!(current_of(&list, "Other lab", &id), None);
        let other = Identity { created: "2026-02-01T00:00:00Z".into(), ..id };
        assert_eq!(current_of(&list, "Lab", &other), None);
    }

    #[test]
    fn lines_are_appended_and_a_bad_one_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let r = Register::at(&dir.path().join("certificates.jsonl"));
        assert!(r.read().unwrap().is_empty());
        r.with_lock(|e| {
            assert!(e.is_empty());
            Ok(issued("L-00001", 1, None))
        })
        .unwrap();
        r.with_lock(|e| Ok(issued("L-00002", e.len() as u32 + 1, None))).unwrap();
        assert_eq!(r.read().unwrap().iter().map(|e| e.seq).collect::<Vec<_>>(), [1, 2]);
        // A refused issue appends nothing.
        assert!(r.with_lock(|_| Err("no".into())).is_err());
        assert_eq!(r.read().unwrap().len(), 2);
        std::fs::write(&r.path, "{\"number\": 1}\n").unwrap();
        let e = r.read().unwrap_err();
        assert!(e.contains("certificates.jsonl:1:"), "{e}");
    }
}
