//! `plumb certificate RESULT --lab lab.toml --customer … --out cert.pdf`: a calibration
//! certificate (PDF) of a result, numbered from the register of the data folder.

use std::path::PathBuf;

use clap::Args;

use super::Failure;
use crate::io::certificate::{self, Lab, Register, Request};
use crate::io::result_file::{ResultFile, parse_date};

#[derive(Debug, Args)]
pub struct CertificateArgs {
    /// The result file (`plumb calibrate --out`, `plumb refit --out`, the wizard's Export… as json).
    pub result: PathBuf,
    /// The lab's settings: `name`, `address`, `accreditation`, `logo` (a PNG beside it), and
    /// optionally `prefix`, `traceability`, `[signatory]` `name`, `title` (default: lab.toml
    /// in the data folder, PLUMB_HOME).
    #[arg(long, value_name = "FILE")]
    pub lab: Option<PathBuf>,
    /// The customer's name and address (lines separated by ';').
    #[arg(long, value_name = "TEXT")]
    pub customer: String,
    /// The PDF to write (never over an existing file).
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Issue an amended certificate: it gets a new number and names the one it replaces
    /// (this result's certificate, or the NUMBER given).
    #[arg(long, value_name = "NUMBER", num_args = 0..=1, default_missing_value = "")]
    pub amend: Option<String>,
    /// Why the certificate is amended (printed on it).
    #[arg(long, value_name = "TEXT", requires = "amend")]
    pub reason: Option<String>,
    /// Judge the result against this specification (TOML, as `calibrate --spec`) and state
    /// its conformity; without it, a judgement already in the result file is stated.
    #[arg(long, value_name = "FILE")]
    pub spec: Option<PathBuf>,
    /// The date of issue (default: now).
    #[arg(long, value_name = "DATE", value_parser = parse_date)]
    pub issued: Option<String>,
}

pub fn run(a: CertificateArgs) -> Result<(), Failure> {
    let fail = |e: String| Failure::bad_input(anyhow::anyhow!(e));
    let lab_path = a.lab.clone().unwrap_or_else(certificate::home_lab_path);
    if a.lab.is_none() && !lab_path.exists() {
        return Err(fail(format!(
            "no lab settings: give --lab lab.toml, or put one at {} (name, address, accreditation, logo)",
            lab_path.display()
        )));
    }
    let lab = Lab::read(&lab_path).map_err(fail)?;
    let mut result = ResultFile::read(&a.result).map_err(fail)?;
    if let Some(spec) = &a.spec {
        let s = crate::io::spec::Spec::read(spec).map_err(fail)?;
        crate::io::spec::judge_into(&mut result, &s, spec);
    }
    let request = Request {
        customer: a.customer.clone(),
        amend: a.amend.as_ref().map(|n| Some(n.trim().to_string()).filter(|n| !n.is_empty())),
        reason: a.reason.clone().unwrap_or_default(),
        issued: a.issued.clone(),
    };
    let started = std::time::Instant::now();
    let issued = certificate::issue(&a.result, &result, &lab, &request, &a.out, &Register::home()).map_err(fail)?;
    let took = started.elapsed();
    // The catalogue learns the number at once (it would at its next refresh anyway).
    match crate::io::catalogue::Catalogue::open(&crate::io::home::catalogue_path(), &crate::io::home::sessions_dir())
        .and_then(|mut c| c.register(&a.result).and_then(|_| c.refresh().map(|_| ())))
    {
        Ok(()) => {}
        Err(e) => eprintln!("plumb: warning: the catalogue was not updated: {e}"),
    }
    let replaces = issued.replaces.as_ref().map(|n| format!(", replacing {n}")).unwrap_or_default();
    super::out(&format!(
        "Certificate {} of serial '{}'{replaces} written to {} in {:.0} ms\n",
        issued.number,
        issued.serial,
        a.out.display(),
        took.as_secs_f64() * 1e3
    ));
    Ok(())
}
