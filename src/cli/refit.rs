//! `plumb refit SESSION`: the fit of a saved wizard session again, headless, from its
//! poses (those the user excluded stay out): the same library call as the wizard, so the
//! same numbers to the last digit.

use std::path::PathBuf;

use clap::Args;

use super::Failure;
use crate::calib::fit::{FitOptions, fit};
use crate::io::result_file::ResultFile;
use crate::io::session::SessionFile;

#[derive(Debug, Args)]
pub struct RefitArgs {
    /// A session file the wizard saved (`*.plumb-session.json`).
    pub session: PathBuf,
    /// Write the result file here.
    #[arg(long, short, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Print the result file to stdout instead of the table.
    #[arg(long)]
    pub json: bool,
}

pub fn run(a: RefitArgs) -> Result<(), Failure> {
    let s = SessionFile::load(&a.session).map_err(|e| Failure::bad_input(anyhow::anyhow!(e)))?;
    let poses: Vec<_> = s.poses.iter().filter(|p| !p.excluded).collect();
    let means: Vec<[f64; 3]> = poses.iter().map(|p| p.mean).collect();
    let out = fit(&means, s.gravity.value, &FitOptions::default())
        .map_err(|e| Failure::no_calibration(anyhow::anyhow!("{}: {e}", a.session.display())))?;
    let source = match &s.stream {
        Some(st) => st.source.clone(),
        None => format!("session {}", s.id),
    };
    // The poses were measured when the session was last saved, not now.
    let calibrated = if s.metadata.calibrated.is_empty() { s.updated.clone() } else { s.metadata.calibrated.clone() };
    let metadata = crate::io::result_file::Metadata { source, calibrated, ..s.metadata.clone() }.stamped();
    let mut file = ResultFile::from_poses(&poses, &out, s.gravity, s.units, metadata);
    // The gyroscope from the samples the session kept, as the wizard fitted it.
    if let Some(g) = &s.gyro {
        match crate::worker::GyroJob::from_session(g, &poses).run(&out.params) {
            Ok(c) => file.gyroscope = Some(crate::io::result_file::Gyroscope::from_calibration(&c)),
            Err(e) => file.warnings.push(e),
        }
    }
    // The magnetometer from the samples the session kept, aligned by its poses, as the wizard fitted it.
    if let Some(m) = &s.magnetometer {
        match crate::worker::MagJob::from_session(m, &poses).run(Some(&out.params)) {
            Ok(c) => file.magnetometer = Some(crate::io::result_mag::Magnetometer::from_calibration(&c)),
            Err(e) => file.warnings.push(e),
        }
    }
    // A pose-list session: the vector estimate beside the norm fit, as the wizard has it.
    if let Some(name) = &s.pose_list {
        let list = crate::calib::orientations::PoseList::read(name).map_err(|e| {
            Failure::bad_input(anyhow::anyhow!("{}: the session's pose list: {e}", a.session.display()))
        })?;
        let free = s.capture_mode == crate::calib::capture::CaptureMode::Free;
        let targets: Vec<Option<usize>> = poses.iter().map(|p| p.target).collect();
        let matched = crate::calib::known::wizard_matches(&targets, free, list.len());
        match crate::calib::known::listed_outcome(&out, &means, matched, &list, s.gravity.value) {
            Ok(k) => file.attach_known(&k, &crate::calib::known::KnownOptions::wizard(list)),
            Err(e) => file.warnings.push(e),
        }
    }
    file.assess_uncertainty(crate::calib::uncertainty::temperature_range(poses.iter().filter_map(|p| p.temp_c)));
    let samples = poses.iter().map(|p| p.raw.len()).sum();
    let span = poses.iter().map(|p| p.t_end - p.t_start).sum();
    super::calibrate::emit(&file, a.out.as_deref(), a.json, samples, span)
}
