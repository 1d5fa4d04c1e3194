//! `plumb apply`: calibrated samples from a recording and a result file.

use std::io::Write;
use std::path::PathBuf;

use clap::Args;

use super::Failure;
use super::args::ReadArgs;
use crate::calib::model::norm3;
use crate::io::text::sibling;

#[derive(Debug, Args)]
pub struct ApplyArgs {
    /// A result file written by `plumb calibrate --out` or the wizard.
    pub result: PathBuf,
    #[command(flatten)]
    pub read: ReadArgs,
    /// Output CSV (t,fx,fy,fz,norm in m/s²); default FILE.calibrated.csv.
    #[arg(long, short, value_name = "FILE")]
    pub out: Option<PathBuf>,
}

pub fn run(a: ApplyArgs) -> Result<(), Failure> {
    let result =
        match crate::io::result_file::read_any(&a.result).map_err(|e| Failure::bad_input(anyhow::anyhow!(e)))? {
            crate::io::result_file::AnyResult::Calibration(r) => *r,
            crate::io::result_file::AnyResult::MagnetometerAlone(m) => return run_mag_alone(&a, &m),
        };
    let units = result.accelerometer.input_units;
    // Read the file the way the calibration's input was read, unless told otherwise.
    let (options, how) = match &result.input {
        Some(input) => (
            a.read.options_over(&input.read_options()),
            format!("as the calibration's input was read ({})", input.describe()),
        ),
        None => (a.read.options(Some(units)), format!("in the calibration's units ({})", units.label())),
    };
    let rec = a.read.read_with(options).map_err(Failure::bad_input)?;
    if rec.units() != units {
        return Err(Failure::bad_input(anyhow::anyhow!(
            "{} is read as {} but the calibration expects {}: give --units {} (and --counts-per-g if it was converted)",
            a.read.file.display(),
            rec.units().label(),
            units.label(),
            units.name()
        )));
    }
    let gyro = match (&result.gyroscope, rec.gyro_channel()) {
        (Some(g), Some((times, values))) => Some((g.params, times, values)),
        (Some(_), None) => {
            eprintln!(
                "plumb: warning: the calibration has a gyroscope but {} has none{}: only the accelerometer is corrected",
                a.read.file.display(),
                result
                    .input
                    .as_ref()
                    .and_then(|i| i.gyro_file.as_ref())
                    .map(|f| format!(" (it came from {f}: give --gyro)"))
                    .unwrap_or_default()
            );
            None
        }
        _ => None,
    };
    let mag = match (&result.magnetometer, rec.mag_channel()) {
        (Some(m), Some((times, values))) => Some((m, times, values)),
        (Some(_), None) => {
            eprintln!(
                "plumb: warning: the calibration has a magnetometer but {} has none{}: it is not corrected",
                a.read.file.display(),
                result
                    .input
                    .as_ref()
                    .and_then(|i| i.mag_file.as_ref())
                    .map(|f| format!(" (it came from {f}: give --mag)"))
                    .unwrap_or_default()
            );
            None
        }
        _ => None,
    };
    let out = a.out.clone().unwrap_or_else(|| sibling(&a.read.file, "calibrated.csv"));
    let p = result.accelerometer.params;
    let mut norms: Vec<f64> = Vec::with_capacity(rec.len());
    let mut write = || -> std::io::Result<()> {
        let mut w = std::io::BufWriter::with_capacity(1 << 16, std::fs::File::create(&out)?);
        writeln!(
            w,
            "# plumb apply {}; calibrated specific force in m/s^2{}{}",
            a.result.display(),
            if gyro.is_some() { "; calibrated angular rate in rad/s" } else { "" },
            mag.map(|(m, _, _)| mag_said(m)).unwrap_or_default()
        )?;
        let mut columns = String::from(if gyro.is_some() { "t,fx,fy,fz,norm,wx,wy,wz" } else { "t,fx,fy,fz,norm" });
        if mag.is_some() {
            columns += ",mx,my,mz,mnorm";
        }
        writeln!(w, "{columns}")?;
        let (mut gi, mut mi) = (0, 0);
        for (t, m) in rec.times.iter().zip(&rec.acc) {
            let f = p.apply(*m);
            let n = norm3(f);
            norms.push(n);
            write!(w, "{t:.6},{:.6},{:.6},{:.6},{:.6}", f[0], f[1], f[2], n)?;
            if let Some((g, times, values)) = &gyro {
                // The gyroscope sample at (or just before) this time.
                while gi + 1 < times.len() && times.at(gi + 1) <= t {
                    gi += 1;
                }
                let v = values.get(gi).map(|v| g.apply(*v)).unwrap_or([f64::NAN; 3]);
                write!(w, ",{:.8},{:.8},{:.8}", v[0], v[1], v[2])?;
            }
            if let Some((m, times, values)) = &mag {
                // The magnetometer sample at (or just before) this time.
                while mi + 1 < times.len() && times.at(mi + 1) <= t {
                    mi += 1;
                }
                let v = values.get(mi).map(|v| m.apply(*v)).unwrap_or([f64::NAN; 3]);
                write!(w, ",{:.6},{:.6},{:.6},{:.6}", v[0], v[1], v[2], norm3(v))?;
            }
            writeln!(w)?;
        }
        w.flush()
    };
    write().map_err(|e| Failure::bad_input(anyhow::anyhow!("{}: cannot write: {e}", out.display())))?;
    super::out(&format!(
        "Read {} {how}\nWrote {} calibrated samples to {}\n",
        a.read.file.display(),
        rec.len(),
        out.display()
    ));
    // A file read unlike the one the result was fitted on gives norms far from gravity.
    norms.sort_by(f64::total_cmp);
    let median = norms.get(norms.len() / 2).copied().unwrap_or(f64::NAN);
    let g = result.gravity.value;
    if !(median.is_finite() && (median / g - 1.0).abs() < 0.1) {
        eprintln!(
            "plumb: warning: the calibrated norms have a median of {median:.4} m/s², not the {g:.4} m/s² of gravity: {} does not look like the recording this calibration was fitted on, or is not read the same way (units, --counts-per-g, columns)",
            a.read.file.display()
        );
    }
    Ok(())
}

/// What the magnetometer's columns hold, for the file's comment line.
fn mag_said(m: &crate::io::result_mag::Magnetometer) -> String {
    format!(
        "; calibrated magnetic field in {} (m = R S (m_raw - b){})",
        m.output_unit,
        if m.soft_iron { "" } else { ", S not claimed: hard iron only" }
    )
}

/// A magnetometer alone (PX4's log, say): its samples calibrated, in the result's output unit.
fn run_mag_alone(a: &ApplyArgs, result: &crate::io::result_file::MagResultFile) -> Result<(), Failure> {
    let m = &result.magnetometer;
    let mut options = match &result.input {
        Some(input) => a.read.options_over(&input.read_options()),
        None => a.read.options(None),
    };
    options.mag_units = options.mag_units.or(Some(m.input_units));
    let rec = a.read.read_with(options).map_err(Failure::bad_input)?;
    let Some((times, values)) = rec.mag_channel() else {
        return Err(Failure::bad_input(anyhow::anyhow!(
            "{} has no magnetometer for the magnetometer calibration {} (its columns: mx, mag_x, Mag_X, hx…, or --mag-cols)",
            a.read.file.display(),
            a.result.display()
        )));
    };
    let out = a.out.clone().unwrap_or_else(|| sibling(&a.read.file, "calibrated.csv"));
    let mut norms = Vec::with_capacity(values.len());
    let mut write = || -> std::io::Result<()> {
        let mut w = std::io::BufWriter::with_capacity(1 << 16, std::fs::File::create(&out)?);
        writeln!(w, "# plumb apply {}{}", a.result.display(), mag_said(m))?;
        writeln!(w, "t,mx,my,mz,mnorm")?;
        for (k, raw) in values.iter().enumerate() {
            let v = m.apply(*raw);
            let n = norm3(v);
            norms.push(n);
            writeln!(w, "{:.6},{:.6},{:.6},{:.6},{:.6}", times.at(k), v[0], v[1], v[2], n)?;
        }
        w.flush()
    };
    write().map_err(|e| Failure::bad_input(anyhow::anyhow!("{}: cannot write: {e}", out.display())))?;
    super::out(&format!(
        "Read {} (a magnetometer alone, in {})\nWrote {} calibrated field samples to {}\n",
        a.read.file.display(),
        m.input_units.label(),
        values.len(),
        out.display()
    ));
    // A file unlike the one fitted gives magnitudes far from the calibrated field's.
    norms.sort_by(f64::total_cmp);
    let median = norms.get(norms.len() / 2).copied().unwrap_or(f64::NAN);
    let want = m.field.expected_ut.or(m.field.radius_ut.filter(|_| m.output_unit == "µT")).unwrap_or(1.0);
    if !(median.is_finite() && (median / want - 1.0).abs() < 0.1) {
        eprintln!(
            "plumb: warning: the calibrated field has a median magnitude of {median:.4} {}, not about {want:.4}: {} does not look like the recording this calibration was fitted on, or is not read the same way",
            m.output_unit,
            a.read.file.display()
        );
    }
    Ok(())
}
