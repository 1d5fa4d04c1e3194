//! Calibration certificates (ISO/IEC 17025 §7.8): `plumb certificate RESULT --lab lab.toml
//! --out cert.pdf` and the Results screen's *Certificate…*.
//!
//! - [`Lab`]: the laboratory's settings (`lab.toml`: `name`, `address`, `accreditation`,
//!   `logo`, and the optional `prefix`, `traceability`, `[signatory]`).
//! - [`crate::io::register`]: the register of issued certificates, `certificates.jsonl` in the data
//!   folder — one JSON line per certificate, never rewritten — from which each lab's next
//!   sequential number comes and which the catalogue indexes.
//! - [`document`]: the PDF itself.
//!
//! An issued certificate is never silently rewritten: a second certificate of the same
//! result is refused with the first one's number unless it is an amendment (`--amend`),
//! which gets a new number and names the one it replaces; an existing output file is never
//! overwritten.

pub mod document;

use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::pdf::Image;
use super::register;
pub use super::register::{Issued, Register};
use super::result_file::ResultFile;

/// The laboratory, as `lab.toml` states it.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LabFile {
    pub name: String,
    #[serde(default)]
    pub address: String,
    #[serde(default)]
    pub accreditation: String,
    /// A PNG image, its path relative to `lab.toml`.
    #[serde(default)]
    pub logo: Option<PathBuf>,
    /// The certificate numbers' prefix (default: the initials of `name`).
    #[serde(default)]
    pub prefix: Option<String>,
    /// The traceability statement (default: Plumb's, naming the gravity used).
    #[serde(default)]
    pub traceability: Option<String>,
    #[serde(default)]
    pub signatory: Option<Signatory>,
}

/// Who signs the lab's certificates.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Signatory {
    pub name: String,
    #[serde(default)]
    pub title: String,
}

/// The lab with its logo read.
#[derive(Debug, Clone)]
pub struct Lab {
    pub file: LabFile,
    pub logo: Option<Image>,
}

impl Lab {
    /// Read and check `lab.toml` (and its logo).
    pub fn read(path: &Path) -> Result<Self, String> {
        let file: LabFile = super::spec::read_toml(path, "the lab's settings")?;
        if file.name.trim().is_empty() {
            return Err(format!("{}: `name` is empty: a certificate names its laboratory", path.display()));
        }
        let logo = match &file.logo {
            None => None,
            Some(p) => {
                let full = path.parent().unwrap_or(Path::new(".")).join(p);
                let bytes =
                    std::fs::read(&full).map_err(|e| format!("{}: logo {}: {e}", path.display(), full.display()))?;
                Some(Image::png(&bytes).map_err(|e| format!("{}: logo {}: {e}", path.display(), full.display()))?)
            }
        };
        if let Some(p) = &file.prefix
            && (p.is_empty() || !p.chars().all(|c| c.is_ascii_alphanumeric() || c == '-'))
        {
            return Err(format!("{}: prefix '{p}': letters, digits and '-' only", path.display()));
        }
        Ok(Self { file, logo })
    }

    /// The prefix of this lab's certificate numbers.
    pub fn prefix(&self) -> String {
        self.file.prefix.clone().unwrap_or_else(|| {
            let p: String = self
                .file
                .name
                .split_whitespace()
                .filter_map(|w| w.chars().next())
                .filter(char::is_ascii_alphanumeric)
                .map(|c| c.to_ascii_uppercase())
                .collect();
            if p.is_empty() { "CAL".into() } else { p }
        })
    }

    /// The number of this lab's `seq`-th certificate, e.g. `PML-00042`.
    pub fn number(&self, seq: u32) -> String {
        format!("{}-{seq:05}", self.prefix())
    }
}

/// The lab's settings in the data folder, used when none is given.
pub fn home_lab_path() -> PathBuf {
    super::home::data_home().join("lab.toml")
}

/// What a certificate is asked for with.
#[derive(Debug, Clone, Default)]
pub struct Request {
    /// The customer's name and address (lines).
    pub customer: String,
    /// `None`: a first certificate. `Some(None)`: amend this result's certificate.
    /// `Some(Some(n))`: amend certificate `n`.
    pub amend: Option<Option<String>>,
    /// Why it is amended, printed on it.
    pub reason: String,
    /// The date of issue (RFC 3339; default now).
    pub issued: Option<String>,
}

/// What is printed: the result, the lab, the number and what it replaces.
pub struct Subject<'a> {
    pub result: &'a ResultFile,
    pub lab: &'a Lab,
    pub number: String,
    pub issued: String,
    pub customer: &'a str,
    pub replaces: Option<String>,
    pub reason: &'a str,
}

/// Issue a certificate of the result at `result_path` to `out`, numbered from the register:
/// the PDF is written first (never over an existing file), then its line is added to the
/// register, all under the register's lock. Returns the register's entry.
pub fn issue(
    result_path: &Path,
    result: &ResultFile,
    lab: &Lab,
    request: &Request,
    out: &Path,
    register: &Register,
) -> Result<Issued, String> {
    if request.customer.trim().is_empty() {
        return Err("a certificate names its customer (ISO/IEC 17025 §7.8.2.1): give --customer".into());
    }
    if out.exists() {
        return Err(format!(
            "{}: exists; an issued certificate is never overwritten: choose another --out",
            out.display()
        ));
    }
    let result_path = std::fs::canonicalize(result_path).map_err(|e| format!("{}: {e}", result_path.display()))?;
    let issued = match &request.issued {
        Some(d) => d.clone(),
        None => humantime::format_rfc3339_seconds(std::time::SystemTime::now()).to_string(),
    };
    register.with_lock(|entries| {
        let lab_name = lab.file.name.trim();
        let identity = register::Identity::of(result);
        let current = register::current_of(entries, lab_name, &identity);
        let replaces = match (&request.amend, current) {
            (None, Some(c)) => {
                return Err(format!(
                    "certificate {} was issued for this result on {} ({}); give --amend to issue an amended certificate that replaces it",
                    c.number,
                    super::catalogue::day(&c.issued),
                    c.pdf
                ));
            }
            (None, None) => None,
            (Some(None), Some(c)) => Some(c.number.clone()),
            (Some(None), None) => {
                return Err(
                    "--amend: no certificate of this result was issued by this lab; leave --amend out to issue the first one, or name the certificate it replaces (--amend NUMBER)".into(),
                );
            }
            (Some(Some(n)), _) => {
                let Some(old) = entries.iter().find(|e| &e.number == n && e.lab == lab_name) else {
                    return Err(format!("--amend {n}: no such certificate of {lab_name} in the register"));
                };
                if let Some(newer) = entries.iter().find(|e| e.replaces.as_deref() == Some(n.as_str())) {
                    return Err(format!(
                        "--amend {n}: it was already replaced by {}; amend that one",
                        newer.number
                    ));
                }
                if old.serial != identity.serial {
                    return Err(format!(
                        "--amend {n}: that certificate is of serial '{}', this result of '{}'",
                        old.serial, identity.serial
                    ));
                }
                Some(n.clone())
            }
        };
        let seq = entries.iter().filter(|e| e.lab == lab_name).map(|e| e.seq).max().unwrap_or(0) + 1;
        let number = lab.number(seq);
        let subject = Subject {
            result,
            lab,
            number: number.clone(),
            issued: issued.clone(),
            customer: &request.customer,
            replaces: replaces.clone(),
            reason: &request.reason,
        };
        let bytes = document::render(&subject)?;
        write_new(out, &bytes)?;
        let out_abs = std::fs::canonicalize(out).unwrap_or_else(|_| out.to_path_buf());
        Ok(Issued {
            number,
            lab: lab_name.to_string(),
            seq,
            result: result_path.to_string_lossy().into_owned(),
            serial: identity.serial,
            result_created: identity.created,
            calibrated: identity.calibrated,
            issued,
            pdf: out_abs.to_string_lossy().into_owned(),
            replaces,
            customer: request.customer.clone(),
        })
    })
}

/// The wizard's certificate of the result it holds: the result is written beside the PDF
/// (`cert.pdf` → `cert.json`, the record the certificate is of, indexed by the catalogue
/// at `catalogue`), then the certificate is issued from the register beside the catalogue.
/// A result file left there by an earlier try of the same result is used again; one of
/// another result is not replaced.
pub fn issue_from_wizard(
    result: &ResultFile,
    lab_path: &Path,
    request: &Request,
    out: &Path,
    catalogue: &Path,
    sessions: &Path,
) -> Result<Issued, String> {
    let lab = Lab::read(lab_path)?;
    let record = out.with_extension("json");
    let wrote = match ResultFile::read(&record) {
        Ok(old) if register::Identity::of(&old) == register::Identity::of(result) => false,
        Ok(_) => {
            return Err(format!("{}: exists and holds another result; choose another name", record.display()));
        }
        Err(_) if record.exists() => return Err(format!("{}: exists; choose another name", record.display())),
        Err(_) => {
            result.write(&record).map_err(|e| format!("{}: {e}", record.display()))?;
            true
        }
    };
    let register = Register::at(&catalogue.parent().unwrap_or(Path::new(".")).join("certificates.jsonl"));
    let issued = issue(&record, result, &lab, request, out, &register);
    match &issued {
        Ok(_) => {
            let mut c = super::catalogue::Catalogue::open(catalogue, sessions)?;
            c.register(&record)?;
            c.refresh()?;
        }
        Err(_) if wrote => {
            let _ = std::fs::remove_file(&record);
        }
        Err(_) => {}
    }
    issued
}

/// Write `bytes` to a file that must not exist yet (through a temporary file, then a
/// hard link, so that a reader never sees half a file and an existing one is never replaced).
fn write_new(path: &Path, bytes: &[u8]) -> Result<(), String> {
    use std::io::Write;
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "certificate".into());
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let fail = |e: std::io::Error| format!("{}: cannot write the certificate: {e}", path.display());
    {
        let mut f = std::fs::File::create(&tmp).map_err(fail)?;
        f.write_all(bytes).map_err(fail)?;
        f.sync_all().map_err(fail)?;
    }
    let linked = std::fs::hard_link(&tmp, path);
    let _ = std::fs::remove_file(&tmp);
    linked.map_err(|e| {
        if e.kind() == std::io::ErrorKind::AlreadyExists {
            format!("{}: exists; an issued certificate is never overwritten: choose another --out", path.display())
        } else {
            fail(e)
        }
    })
}

/// A value and its U as printed: U to two significant digits, the value to the same
/// decimal place (plain decimals, no exponent); without a U, the value to 6 significant
/// digits and "—".
pub fn with_uncertainty(value: f64, expanded: f64) -> (String, String) {
    if !value.is_finite() {
        return ("—".into(), "—".into());
    }
    if !(expanded.is_finite() && expanded > 0.0) {
        let e = if value == 0.0 { 0 } else { value.abs().log10().floor() as i32 };
        let decimals = (5 - e).clamp(0, 12) as usize;
        return (plain(format!("{value:.decimals$}")), "—".into());
    }
    // U is rounded up, to two significant digits (GUM 7.2.6); a hair of slack keeps
    // 0.48 from becoming 0.49 through 0.48·100 = 48.000000000000007.
    let up = |x: f64, d: i32| (x * 10f64.powi(d) * (1.0 - 1e-12)).ceil() / 10f64.powi(d);
    let e = expanded.log10().floor() as i32;
    let mut decimals = (1 - e).max(0);
    // U rounded up may gain a digit (0.0996 → 0.10).
    if up(expanded, decimals) >= 10f64.powi(e + 1) && decimals > 0 {
        decimals -= 1;
    }
    let d = decimals.clamp(0, 12);
    let u = up(expanded, d);
    let d = d as usize;
    (plain(format!("{value:.d$}")), format!("{u:.d$}"))
}

/// "-0.00" is "0.00".
fn plain(s: String) -> String {
    match s.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
        _ => s,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_carry_the_digits_their_uncertainty_supports() {
        assert_eq!(with_uncertainty(1.002_314_7, 0.000_163), ("1.00231".into(), "0.00017".into()));
        assert_eq!(with_uncertainty(-12.345_678, 0.48), ("-12.35".into(), "0.48".into()));
        assert_eq!(with_uncertainty(414.4216, 12.7), ("414".into(), "13".into()));
        assert_eq!(with_uncertainty(0.031_23, 0.0996), ("0.03".into(), "0.10".into()));
        assert_eq!(with_uncertainty(56008.47, f64::NAN), ("56008.5".into(), "—".into()));
        assert_eq!(with_uncertainty(f64::NAN, 1.0), ("—".into(), "—".into()));
        assert_eq!(with_uncertainty(-0.000_01, 0.012), ("0.000".into(), "0.012".into()));
        assert_eq!(with_uncertainty(3.0, 1.2), ("3.0".into(), "1.2".into()));
    }

    #[test]
    fn the_lab_file_is_checked() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("lab.toml");
        std::fs::write(&p, "name = \"Plumb Metrology Lab\"\naddress = \"Joinville\"\n").unwrap();
        let lab = Lab::read(&p).unwrap();
        assert_eq!(lab.number(7), "PML-00007");
        std::fs::write(&p, "name = \"X\"\nadress = \"typo\"\n").unwrap();
        let e = Lab::read(&p).unwrap_err();
        assert!(e.contains("lab.toml:2:1") && e.contains("adress"), "{e}");
        std::fs::write(&p, "name = \"X\"\nlogo = \"missing.png\"\n").unwrap();
        assert!(Lab::read(&p).unwrap_err().contains("missing.png"));
        std::fs::write(dir.path().join("not.png"), b"GIF89a").unwrap();
        std::fs::write(&p, "name = \"X\"\nlogo = \"not.png\"\n").unwrap();
        assert!(Lab::read(&p).unwrap_err().contains("not a PNG image"));
    }
}
