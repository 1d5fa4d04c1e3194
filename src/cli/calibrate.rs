//! `plumb calibrate`: recording → static poses → fit → table or result file.

use std::fmt::Write as _;
use std::path::PathBuf;

use clap::{Args, ValueEnum};

use super::Failure;
use super::args::{GravityArgs, ReadArgs, parse_params};
use crate::calib::detect::{DetectOptions, NoiseSource};
use crate::calib::fit::Residual;
use crate::calib::gravity::GravitySource;
use crate::calib::gyro::{GYRO_PARAM_NAMES, GyroBiasMode};
use crate::calib::model::{PARAM_NAMES, Params};
use crate::calib::pipeline::{CalibrateOptions, calibrate_recording, calibrate_recording_gyro};
use crate::io::result_file::{Gyroscope, InputRecord, Metadata, RecordingContext, ResultFile};

/// Where the gyroscope bias comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum GyroBiasArg {
    /// the initial still interval (--init-static) when the start is still, else the static poses
    Auto,
    /// the initial interval, still or not
    Initial,
    /// the mean over the static poses
    Poses,
    /// estimated in the fit (12 parameters)
    Fit,
}

impl From<GyroBiasArg> for GyroBiasMode {
    fn from(a: GyroBiasArg) -> Self {
        match a {
            GyroBiasArg::Auto => GyroBiasMode::Auto,
            GyroBiasArg::Initial => GyroBiasMode::Initial,
            GyroBiasArg::Poses => GyroBiasMode::Poses,
            GyroBiasArg::Fit => GyroBiasMode::Fit,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ResidualArg {
    /// ‖h‖² − g² (the paper's eq. 8)
    Squared,
    /// ‖h‖ − g (imu_tk)
    Norm,
}

#[derive(Debug, Args)]
pub struct CalibrateArgs {
    #[command(flatten)]
    pub read: ReadArgs,
    #[command(flatten)]
    pub gravity: GravityArgs,
    #[command(flatten)]
    pub mag: super::mag::MagArgs,
    /// Residual of the cost.
    #[arg(long, value_enum, default_value = "squared")]
    pub residual: ResidualArg,
    /// Nine comma-separated starting values sx,sy,sz,a_yz,a_zy,a_zx,bx,by,bz (default: from the data).
    #[arg(long, value_name = "X", value_parser = parse_params, allow_hyphen_values = true)]
    pub initial_guess: Option<Params>,
    /// Length of the initial static interval for the noise level, s.
    #[arg(long, value_name = "S", default_value_t = 30.0)]
    pub init_static: f64,
    /// Variance window, s.
    #[arg(long, value_name = "S", default_value_t = 1.0)]
    pub window: f64,
    /// Minimum still run for a pose, s.
    #[arg(long, value_name = "S", default_value_t = 2.0)]
    pub min_still: f64,
    /// Gyroscope bias: from the still start, the static poses, or fitted.
    #[arg(long, value_enum, default_value = "auto")]
    pub gyro_bias: GyroBiasArg,
    /// Write the result file here.
    #[arg(long, short, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Print the result file to stdout instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Device name, for the result file.
    #[arg(long, default_value = "")]
    pub device: String,
    /// Device serial number.
    #[arg(long, default_value = "")]
    pub serial: String,
    /// Operator.
    #[arg(long, default_value = "")]
    pub operator: String,
    /// Procedure label, e.g. hand or robot.
    #[arg(long, default_value = "")]
    pub procedure: String,
    /// Free notes.
    #[arg(long, default_value = "")]
    pub notes: String,
    /// A device model's specification (TOML, see docs/cli.md): each parameter judged pass,
    /// conditional or fail with its U; exit 4 when any fails.
    #[arg(long, value_name = "FILE")]
    pub spec: Option<std::path::PathBuf>,
    /// Poses of known orientation (a robot's program, a fixture's faces): a built-in set (6,
    /// 12, 18, 24, robot30) or a CSV of one row per pose, `ux,uy,uz` (the up direction in the
    /// fixture's frame) or `roll,pitch` in degrees. Adds the vector estimator and the mount
    /// rotation Q.
    #[arg(long, value_name = "LIST")]
    pub orientations: Option<String>,
    /// How the poses are matched to the list: in capture order (a robot), or by nearest
    /// direction after a first fit (a cube turned by hand).
    #[arg(long = "match", value_enum, default_value = "order", requires = "orientations")]
    pub match_by: MatchArg,
    /// The estimate the result keeps: norm (‖f‖ = g), vector (f = g Q u, with the mount), or
    /// both computed side by side and the vector kept.
    #[arg(long, value_enum, default_value = "both", requires = "orientations")]
    pub estimator: EstimatorArg,
    /// When the calibration was made, for a recording fitted later: `2026-03-02` or
    /// `2026-03-02T10:15:00Z` (default: now).
    #[arg(long, value_name = "DATE", value_parser = crate::io::result_file::parse_date)]
    pub date: Option<String>,
}

/// `--match`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MatchArg {
    Order,
    Nearest,
}

/// `--estimator`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum EstimatorArg {
    Norm,
    Vector,
    Both,
}

pub fn run(a: CalibrateArgs) -> Result<(), Failure> {
    let gravity = a.gravity.gravity().map_err(|e| Failure::bad_input(anyhow::anyhow!(e)))?;
    check_durations(a.init_static, a.window, a.min_still)?;
    let spec = match &a.spec {
        Some(p) => {
            Some((crate::io::spec::Spec::read(p).map_err(|e| Failure::bad_input(anyhow::anyhow!(e)))?, p.clone()))
        }
        None => None,
    };
    a.mag.check()?;
    let rec = a.read.read(None).map_err(Failure::bad_input)?;
    let expected = a.mag.expected(a.gravity.latitude, a.gravity.height, a.date.as_deref())?;
    let mag_options = crate::calib::mag::MagOptions {
        units: rec.mag_units,
        expected,
        no_expected: a.mag.no_expected(a.gravity.latitude),
        ..Default::default()
    };
    if rec.mag.is_some() && (rec.acc.is_empty() || a.mag.mag_alone()) {
        return run_mag_only(&a, &rec, &mag_options);
    }
    if a.mag.mag_alone() {
        return Err(Failure::bad_input(anyhow::anyhow!(
            "{}: --only mag, but the recording has no magnetometer (its columns: mx, mag_x, Mag_X, hx…, or --mag-cols, or --mag FILE)",
            a.read.file.display()
        )));
    }
    let mut notices = rec.notices.clone();
    if gravity.source == GravitySource::Standard {
        notices.push("no local gravity given: using standard gravity 9.80665 m/s² (give --gravity or --latitude for a better absolute scale)".into());
    }
    let detect = DetectOptions { window_s: a.window, min_still_s: a.min_still, init_static_s: a.init_static };
    let residual = match a.residual {
        ResidualArg::Squared => Residual::Squared,
        ResidualArg::Norm => Residual::Norm,
    };
    let options = CalibrateOptions { detect, residual, initial_guess: a.initial_guess, ..Default::default() };
    let known = match &a.orientations {
        Some(list) => Some(crate::calib::known::KnownOptions {
            list: crate::calib::orientations::PoseList::read(list)
                .map_err(|e| Failure::bad_input(anyhow::anyhow!(e)))?,
            how: match a.match_by {
                MatchArg::Order => crate::calib::orientations::Match::Order,
                MatchArg::Nearest => crate::calib::orientations::Match::Nearest,
            },
            estimator: match a.estimator {
                EstimatorArg::Norm => crate::calib::known::Estimator::Norm,
                EstimatorArg::Vector => crate::calib::known::Estimator::Vector,
                EstimatorArg::Both => crate::calib::known::Estimator::Both,
            },
            residual,
        }),
        None => None,
    };
    // A recording whose accelerometer gives no calibration may still have a magnetometer.
    let no_calibration = |e: crate::calib::pipeline::CalibrateError| match rec.mag {
        Some(_) => {
            Failure::no_calibration(anyhow::anyhow!("{e} (the recording's magnetometer calibrates alone: --only mag)"))
        }
        None => Failure::no_calibration(e),
    };
    let (cal, known_outcome) = match &known {
        Some(k) => {
            let (cal, o) = crate::calib::pipeline::calibrate_recording_known(&rec, gravity.value, &options, k, &|_| {})
                .map_err(no_calibration)?;
            (cal, Some(o))
        }
        None => (calibrate_recording(&rec, gravity.value, &options, &|_| {}).map_err(no_calibration)?, None),
    };
    let input = input_record(&a, &rec);
    let metadata = Metadata {
        device: a.device,
        serial: a.serial,
        operator: a.operator,
        procedure: a.procedure,
        notes: a.notes,
        source: a.read.file.display().to_string(),
        calibrated: a.date.unwrap_or_default(),
        ..Default::default()
    }
    .stamped();
    let context =
        RecordingContext { rate_hz: rec.rate_hz, detect, gravity, units: rec.units(), residual, metadata, notices };
    let mut file = ResultFile::from_recording(&cal, context);
    file.input = Some(input);
    file.reading = rec.reading.as_deref().cloned();
    if let (Some(k), Some(o)) = (&known, &known_outcome) {
        file.attach_known(o, k);
    }
    let gyro =
        a.mag.wants("gyro").then(|| calibrate_recording_gyro(&rec, &cal, a.gyro_bias.into(), a.init_static, None));
    match gyro.flatten() {
        None => {}
        Some(Ok(g)) => file.gyroscope = Some(Gyroscope::from_calibration(&g)),
        // A gyroscope asked for by name must calibrate; one that came with the file is reported.
        Some(Err(e)) if a.read.gyro.is_some() => return Err(Failure::no_calibration(e)),
        Some(Err(e)) => file.warnings.push(format!("gyroscope not calibrated: {e} (--no-gyro leaves it out)")),
    }
    if a.mag.wants("mag") {
        match crate::calib::pipeline::calibrate_recording_mag(&rec, Some(&cal), &detect, &mag_options) {
            None => {}
            Some(Ok(m)) => file.magnetometer = Some(crate::io::result_mag::Magnetometer::from_calibration(&m)),
            Some(Err(e)) if a.read.mag.is_some() || a.mag.only.iter().any(|o| o == "mag") => {
                return Err(Failure::no_calibration(e));
            }
            Some(Err(e)) => file.warnings.push(format!("magnetometer not calibrated: {e} (--no-mag leaves it out)")),
        }
    }
    file.assess_uncertainty(crate::calib::uncertainty::interval_temperatures(&rec, &cal.intervals));
    if let Some((spec, path)) = &spec {
        crate::io::spec::judge_into(&mut file, spec, path);
    }
    emit(&file, a.out.as_deref(), a.json, rec.len(), rec.duration_s())?;
    conformity_exit(&file)
}

/// How the recording was read, for `plumb apply` to read a file the same way.
fn input_record(a: &CalibrateArgs, rec: &crate::calib::recording::Recording) -> InputRecord {
    InputRecord {
        units: rec.read_units,
        counts_per_g: a.read.counts_per_g,
        time_col: a.read.time_col,
        acc_cols: a.read.acc_cols.map(|c| c.0),
        gyro_cols: a.read.gyro_cols.map(|c| c.0),
        rate_hz: a.read.rate,
        time_unit: a.read.time_unit.map(super::args::TimeUnitArg::factor),
        no_time: a.read.no_time,
        gyro_file: a.read.gyro.as_ref().map(|g| g.display().to_string()),
        gyro_units: rec.gyro_units,
        topic: a.read.topic.clone(),
        mag_cols: a.read.mag_cols.map(|c| c.0),
        mag_file: a.read.mag.as_ref().map(|g| g.display().to_string()),
        mag_topic: a.read.mag_topic.clone(),
        mag_units: rec.mag_units,
    }
}

/// A magnetometer alone (a file with no accelerometer, or `--only mag`): its table, or its
/// result (`plumb.calibration/3` with a `magnetometer` section and no accelerometer).
fn run_mag_only(
    a: &CalibrateArgs,
    rec: &crate::calib::recording::Recording,
    options: &crate::calib::mag::MagOptions,
) -> Result<(), Failure> {
    let detect = DetectOptions { window_s: a.window, min_still_s: a.min_still, init_static_s: a.init_static };
    let cal = crate::calib::pipeline::calibrate_recording_mag(rec, None, &detect, options)
        .ok_or_else(|| Failure::bad_input(anyhow::anyhow!("{}: no magnetometer", a.read.file.display())))?
        .map_err(|e| Failure::no_calibration(anyhow::anyhow!("{}: {e}", a.read.file.display())))?;
    let metadata = crate::io::result_file::Metadata {
        device: a.device.clone(),
        serial: a.serial.clone(),
        operator: a.operator.clone(),
        procedure: a.procedure.clone(),
        notes: a.notes.clone(),
        source: a.read.file.display().to_string(),
        calibrated: a.date.clone().unwrap_or_default(),
        ..Default::default()
    }
    .stamped();
    let file = crate::io::result_file::MagResultFile {
        format: crate::io::result_file::FORMAT.into(),
        magnetometer: crate::io::result_mag::Magnetometer::from_calibration(&cal),
        metadata,
        reading: rec.reading.as_deref().cloned(),
        notices: rec.notices.clone(),
        input: Some(input_record(a, rec)),
    };
    if let Some(out) = &a.out {
        file.write(out)
            .map_err(|e| Failure::bad_input(anyhow::anyhow!("{}: cannot write the result file: {e}", out.display())))?;
    }
    if a.json {
        super::out(&format!("{}\n", file.to_json()));
        return Ok(());
    }
    let m = rec.mag.as_ref().map(|m| m.len()).unwrap_or(0);
    let mut s = format!("Recording   {} — {m} magnetometer samples\n", file.metadata.source);
    super::mag::mag_table(&mut s, &file.magnetometer);
    for n in &rec.notices {
        let _ = writeln!(s, "notice: {n}");
    }
    if file.magnetometer.warnings.is_empty() {
        let _ = writeln!(s, "\nNo warnings.");
    } else {
        let _ = writeln!(s, "\nWarnings:");
        for w in &file.magnetometer.warnings {
            let _ = writeln!(s, "  - {w}");
        }
    }
    if let Some(out) = &a.out {
        let _ = writeln!(s, "\nResult written to {}", out.display());
    }
    super::out(&s);
    Ok(())
}

/// Exit 4 when a parameter fails its specification; a conditional verdict alone is said, and exits 0.
pub fn conformity_exit(file: &ResultFile) -> Result<(), Failure> {
    match &file.conformity {
        Some(c) => conformity_exit_of(c),
        None => Ok(()),
    }
}

/// Exit 4 when a judgement fails; a conditional one alone is said, and exits 0.
pub fn conformity_exit_of(c: &crate::calib::conformity::Conformity) -> Result<(), Failure> {
    use crate::calib::conformity::Verdict;
    let fails: Vec<String> = c
        .judgements
        .iter()
        .filter(|j| j.verdict == Verdict::Fail)
        .map(|j| format!("{} {}", j.triad, j.param))
        .collect();
    if !fails.is_empty() {
        return Err(Failure {
            code: super::EXIT_NONCONFORMING,
            error: anyhow::anyhow!("does not conform to {}: {} fail ({})", c.spec_file, fails.len(), fails.join(", ")),
        });
    }
    let conditional = c.count(Verdict::Conditional);
    if conditional > 0 {
        eprintln!(
            "plumb: {conditional} parameter(s) conditional: their interval ± U straddles the limit, so conformity cannot be stated for them (no parameter fails: exit 0)"
        );
    }
    Ok(())
}

/// A 1σ cell: the value, or the word for a σ that is not a number.
fn sigma_cell(s: f64, residual_variance: f64) -> String {
    if s.is_finite() { format!("{s:.3e}") } else { crate::calib::fit::missing_sigma_word(residual_variance).into() }
}

/// A parameter's expanded uncertainty U, or the word for its missing σ.
fn expanded_cell(u: Option<&crate::io::result_file::Uncertainty>, name: &str, residual_variance: f64) -> String {
    match u.and_then(|u| u.get(name)) {
        Some(p) if p.expanded.is_finite() => format!("{:.3e}", p.expanded),
        Some(_) => crate::calib::fit::missing_sigma_word(residual_variance).into(),
        None => "—".into(),
    }
}

/// The uncertainty budget: each term's standard uncertainty per parameter (the parameter's
/// unit), the combined u, then what each term is.
fn budget_table(s: &mut String, u: &crate::io::result_file::Uncertainty, names: &[&str], residual_variance: f64) {
    // The terms in the order they first appear; a column each, headed by the name's first part.
    let mut terms: Vec<&str> = Vec::new();
    for n in names {
        for t in u.get(*n).map(|p| p.budget.as_slice()).unwrap_or_default() {
            if !terms.contains(&t.name.as_str()) {
                terms.push(&t.name);
            }
        }
    }
    let head = |t: &str| t.split(':').next().unwrap_or(t).replace("resolution of the input", "resolution").to_string();
    let _ = writeln!(
        s,
        "\nUncertainty budget (standard uncertainties in each parameter's unit; U = k·u, k = 2, about 95 %)"
    );
    let mut line = format!("{:<6}", "param");
    for t in &terms {
        let _ = write!(line, " {:>14}", head(t));
    }
    let _ = writeln!(s, "{line} {:>14}", "u");
    for n in names {
        let Some(p) = u.get(*n) else { continue };
        let mut line = format!("{n:<6}");
        for t in &terms {
            let cell = match p.budget.iter().find(|b| b.name == *t) {
                Some(b) if b.u.is_finite() => format!("{:.3e}", b.u),
                Some(_) if t == &terms[0] => crate::calib::fit::missing_sigma_word(residual_variance).into(),
                Some(_) => "not known".into(),
                None => "—".into(),
            };
            let _ = write!(line, " {cell:>14}");
        }
        let total = if p.u.is_finite() {
            format!("{:.3e}", p.u)
        } else {
            crate::calib::fit::missing_sigma_word(residual_variance).into()
        };
        let _ = writeln!(s, "{line} {total:>14}");
    }
    for t in &terms {
        let _ = writeln!(s, "  {t}");
    }
}

/// The detector's durations in range: a window and a still run are positive (a window of
/// 0 s has no variance), the initial interval may be 0 (none).
pub fn check_durations(init_static: f64, window: f64, min_still: f64) -> Result<(), Failure> {
    for (name, v, lo_open, hi) in [
        ("--init-static", init_static, false, 3600.0),
        ("--window", window, true, 60.0),
        ("--min-still", min_still, true, 600.0),
    ] {
        let low_ok = if lo_open { v > 0.0 } else { v >= 0.0 };
        if !(v.is_finite() && low_ok && v <= hi) {
            let lo = if lo_open { "> 0" } else { "≥ 0" };
            return Err(Failure::bad_input(anyhow::anyhow!(
                "{name} must be a number of seconds {lo} and ≤ {hi}, got {v}"
            )));
        }
    }
    Ok(())
}

/// Write the result file where asked, then print it (`json`) or the table.
pub fn emit(
    file: &ResultFile,
    out: Option<&std::path::Path>,
    json: bool,
    samples: usize,
    duration_s: f64,
) -> Result<(), Failure> {
    if let Some(out) = out {
        file.write(out)
            .map_err(|e| Failure::bad_input(anyhow::anyhow!("{}: cannot write the result file: {e}", out.display())))?;
        // Every result written goes into the catalogue of calibrations; a catalogue that
        // cannot be opened costs a warning, never the result.
        if let Err(e) =
            crate::io::catalogue::Catalogue::open(&crate::io::home::catalogue_path(), &crate::io::home::sessions_dir())
                .and_then(|mut c| c.register(out))
        {
            eprintln!("plumb: warning: the result is not in the catalogue: {e}");
        }
    }
    if json {
        super::out(&format!("{}\n", file.to_json()));
    } else {
        super::out(&table(file, samples, duration_s));
        if let Some(out) = out {
            super::out(&format!("\nResult written to {}\n", out.display()));
        }
    }
    Ok(())
}

/// The readable report.
pub fn table(f: &ResultFile, samples: usize, duration_s: f64) -> String {
    let mut s = String::new();
    let units = f.accelerometer.input_units;
    // A refitted session has poses, not a recording with one rate.
    let rate = match f.detector.as_ref() {
        Some(d) => format!(" at {:.2} Hz", d.rate_hz),
        None => String::new(),
    };
    let what = if f.detector.is_some() { " s" } else { " s of poses" };
    let _ = writeln!(
        s,
        "Recording   {} — {samples} samples{rate} ({duration_s:.1}{what}), units {}",
        f.metadata.source,
        units.label()
    );
    let _ = writeln!(s, "Gravity     {}", f.gravity.describe());
    if let Some(d) = &f.detector {
        let src = match &d.noise_level.source {
            NoiseSource::InitialInterval { seconds } => format!("first {seconds:.1} s"),
            NoiseSource::QuietestWindows { .. } => "quietest windows".to_string(),
        };
        let _ = writeln!(
            s,
            "Noise       {:.4e} ({})² (norm of the per-axis variances, {src})",
            d.noise_level.value,
            units.label()
        );
        let sweep: Vec<String> = d.sweep.iter().map(|e| format!("k={}:{}", e.k, e.poses)).collect();
        let _ = writeln!(
            s,
            "Poses       {} static intervals at k = {} (poses per k: {})",
            f.poses.len(),
            d.k,
            sweep.join(" ")
        );
    }
    let _ = writeln!(
        s,
        "Model       f = (K T)^-1 (f_m − b), cost Σ({})²",
        if f.fit.residual == Residual::Squared { "‖h‖² − g²" } else { "‖h‖ − g" }
    );
    let _ = writeln!(s);
    let _ = writeln!(s, "{:<6} {:>18} {:>14} {:>14}  unit", "param", "value", "1σ", "U (k=2)");
    let p = f.accelerometer.params.to_array();
    let sg = f.accelerometer.sigma.to_array();
    let rv = f.fit.solve.residual_variance;
    for i in 0..PARAM_NAMES.len() {
        let (sigma, big_u) =
            (sigma_cell(sg[i], rv), expanded_cell(f.accelerometer.uncertainty.as_ref(), PARAM_NAMES[i], rv));
        let _ =
            writeln!(s, "{:<6} {:>18.9} {:>14} {:>14}  {}", PARAM_NAMES[i], p[i], sigma, big_u, units.param_unit(i));
    }
    if let Some(u) = &f.accelerometer.uncertainty {
        budget_table(&mut s, u, &PARAM_NAMES, rv);
    }
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "RMS of ‖f‖ − g  before {:.5} m/s² ({:.2} mg)   after {:.6} m/s² ({:.3} mg)",
        f.fit.rms_before, f.fit.rms_before_mg, f.fit.rms_after, f.fit.rms_after_mg
    );
    let _ = writeln!(
        s,
        "Fit         {} iterations, {}; cost {:.6e}, residual variance {:.4e}",
        f.fit.solve.iterations, f.fit.solve.termination, f.fit.solve.cost, f.fit.solve.residual_variance
    );
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "{:>4} {:>10} {:>10} {:>7} {:>36} {:>30} {:>11}",
        "pose", "t_start s", "t_end s", "samples", "mean (x, y, z)", "std (x, y, z)", "‖f‖−g mg"
    );
    for (i, pose) in f.poses.iter().enumerate() {
        let _ = writeln!(
            s,
            "{:>4} {:>10.3} {:>10.3} {:>7} {:>12.5} {:>11.5} {:>11.5} {:>9.3e} {:>9.3e} {:>9.3e} {:>11.4}",
            i + 1,
            pose.t_start,
            pose.t_end,
            pose.samples,
            pose.mean[0],
            pose.mean[1],
            pose.mean[2],
            pose.std[0],
            pose.std[1],
            pose.std[2],
            crate::io::result_file::mg(pose.residual, f.gravity.value)
        );
    }
    known_table(&mut s, f);
    if let Some(g) = &f.gyroscope {
        gyro_table(&mut s, g);
    }
    if let Some(m) = &f.magnetometer {
        super::mag::mag_table(&mut s, m);
    }
    if let Some(c) = &f.conformity {
        s += &crate::io::spec::conformity_table(c);
    }
    for n in f.notices.iter().chain(f.gyroscope.iter().flat_map(|g| &g.notices)) {
        let _ = writeln!(s, "notice: {n}");
    }
    let warnings: Vec<&String> = f
        .warnings
        .iter()
        .chain(f.gyroscope.iter().flat_map(|g| &g.warnings))
        .chain(f.magnetometer.iter().flat_map(|m| &m.warnings))
        .collect();
    if warnings.is_empty() {
        let _ = writeln!(s, "\nNo observability warnings.");
    } else {
        let _ = writeln!(s, "\nWarnings:");
        for w in warnings {
            let _ = writeln!(s, "  - {w}");
        }
    }
    s
}

/// A known-orientation calibration: the mount Q, both estimates of the same poses side by
/// side (± 1σ), the closed form, and the vector residual per pose.
fn known_table(s: &mut String, f: &ResultFile) {
    let (Some(e), Some(o)) = (&f.estimates, &f.orientations) else { return };
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "Orientations {} ({} poses, matched {}); the accelerometer above is the {} estimate",
        o.list,
        o.poses.iter().filter(|p| p.listed.is_some()).count(),
        match o.matched_by {
            crate::calib::orientations::Match::Order => "in order",
            crate::calib::orientations::Match::Nearest => "by nearest direction",
        },
        f.estimator.as_deref().unwrap_or("norm")
    );
    if let Some(m) = &f.mount {
        let _ = writeln!(
            s,
            "Mount Q (fixture → sensor, Q = R_z(yaw) R_y(pitch) R_x(roll))  roll {:+.3} ± {:.3} mrad   pitch {:+.3} ± {:.3} mrad   yaw {:+.3} ± {:.3} mrad",
            m.roll, m.sigma.roll, m.pitch, m.sigma.pitch, m.yaw, m.sigma.yaw
        );
    }
    let _ = writeln!(s, "{:<6} {:>18} {:>12} {:>18} {:>12}  unit", "param", "norm", "1σ", "vector", "1σ");
    let units = f.accelerometer.input_units;
    let cell = |x: Option<&crate::io::result_file::Estimate>, i: usize| match x {
        Some(e) => (format!("{:.9}", e.params.to_array()[i]), format!("{:.3e}", e.sigma.to_array()[i])),
        None => ("—".into(), "—".into()),
    };
    for (i, name) in PARAM_NAMES.iter().enumerate() {
        let (n, ns) = cell(e.norm.as_ref(), i);
        let (v, vs) = cell(e.vector.as_ref(), i);
        let _ = writeln!(s, "{name:<6} {n:>18} {ns:>12} {v:>18} {vs:>12}  {}", units.param_unit(i));
    }
    if let Some(why) = &e.norm_note {
        let _ = writeln!(s, "norm: none — {why}");
    }
    if let Some(c) = &e.closed_form {
        let _ = writeln!(
            s,
            "Six-position closed form  scale {:.9} {:.9} {:.9}   bias {:.6} {:.6} {:.6}",
            c.scale.x, c.scale.y, c.scale.z, c.bias.x, c.bias.y, c.bias.z
        );
    }
    let _ = writeln!(s, "{:>4} {:>6}  {:<28} {:>10} {:>10}", "pose", "listed", "", "‖r‖ mg", "angle mrad");
    for p in &o.poses {
        let listed = p.listed.map(|l| l.to_string()).unwrap_or_else(|| "—".into());
        let num = |v: f64| if v.is_finite() { format!("{v:.4}") } else { "—".into() };
        let _ = writeln!(
            s,
            "{:>4} {listed:>6}  {:<28} {:>10} {:>10}",
            p.pose,
            p.label,
            num(p.residual_mg),
            num(p.residual_mrad)
        );
    }
}

/// The gyroscope's parameters and its turns.
fn gyro_table(s: &mut String, g: &Gyroscope) {
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "Gyroscope   w = (K T)^-1 (w_m − b), w in rad/s, units {}; bias {}",
        g.input_units.label(),
        g.bias_source.describe()
    );
    let _ = writeln!(s, "{:<6} {:>18} {:>14} {:>14}  unit", "param", "value", "1σ", "U (k=2)");
    let p = g.params.to_array();
    let sg = g.sigma.to_array();
    let rv = g.fit.solve.residual_variance;
    for i in 0..GYRO_PARAM_NAMES.len() {
        let (sigma, big_u) = (sigma_cell(sg[i], rv), expanded_cell(g.uncertainty.as_ref(), GYRO_PARAM_NAMES[i], rv));
        let _ =
            writeln!(s, "{:<6} {:>18.9} {:>14} {:>14}  {}", GYRO_PARAM_NAMES[i], p[i], sigma, big_u, g.param_unit(i));
    }
    if let Some(u) = &g.uncertainty {
        budget_table(s, u, &GYRO_PARAM_NAMES, rv);
    }
    let _ = writeln!(
        s,
        "Direction after each turn, RMS  before {:.3}°   after {:.4}°  ({} turns; fit: {} iterations, {})",
        g.fit.rms_before_deg,
        g.fit.rms_after_deg,
        g.transitions.len(),
        g.fit.solve.iterations,
        g.fit.solve.termination
    );
    let _ = writeln!(s, "{:>10} {:>8} {:>10} {:>11} {:>11}", "turn", "samples", "angle °", "before °", "after °");
    for t in &g.transitions {
        let _ = writeln!(
            s,
            "{:>10} {:>8} {:>10.1} {:>11.3} {:>11.4}",
            format!("{} → {}", t.from, t.to),
            t.samples,
            t.angle_deg,
            t.residual_before_deg,
            t.residual_deg
        );
    }
}
