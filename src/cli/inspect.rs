//! `plumb inspect FILE`: how Plumb reads a file — its reading, the first rows as read, the
//! rate and the still intervals the detector sees — and nothing else.

use std::fmt::Write as _;

use clap::Args;

use super::Failure;
use super::args::ReadArgs;
use crate::calib::pipeline::{CalibrateOptions, calibrate_recording};
use crate::calib::recording::Recording;

#[derive(Debug, Args)]
pub struct InspectArgs {
    #[command(flatten)]
    pub read: ReadArgs,
    /// Print the reading as JSON (columns 0-based).
    #[arg(long)]
    pub json: bool,
    /// How many of the first rows to show.
    #[arg(long, value_name = "N", default_value_t = 5)]
    pub rows: usize,
    /// List a ROS bag's topics (type and message count) instead, for --topic and --mag-topic.
    #[arg(long)]
    pub list_topics: bool,
}

pub fn run(a: InspectArgs) -> Result<(), Failure> {
    if a.list_topics {
        let topics = crate::io::bag::list_topics(&a.read.file).map_err(Failure::bad_input)?;
        let mut s = String::new();
        for (t, ty, n) in &topics {
            let role = match ty.as_str() {
                "sensor_msgs/msg/Imu" | "sensor_msgs/Imu" => "  (--topic)",
                "sensor_msgs/msg/MagneticField" | "sensor_msgs/MagneticField" => "  (--mag-topic)",
                _ => "",
            };
            let _ = writeln!(s, "{t}  {ty}  {n} messages{role}");
        }
        if a.json {
            let v: Vec<_> =
                topics.iter().map(|(t, ty, n)| serde_json::json!({"topic": t, "type": ty, "messages": n})).collect();
            s = format!("{}\n", serde_json::to_string_pretty(&v).map_err(Failure::bad_input)?);
        }
        super::out(&s);
        return Ok(());
    }
    let rec = match a.read.read(None) {
        Ok(rec) => rec,
        // Refused by physics: the reading it was refused for is shown all the same (which
        // columns were taken as what), then the refusal, exit 2.
        Err(e) => {
            if let Some(reading) = e.reading() {
                if a.json {
                    let mut v = serde_json::to_value(reading).map_err(Failure::bad_input)?;
                    if let Some(o) = v.as_object_mut() {
                        o.insert("refused".into(), serde_json::json!(e.to_string()));
                    }
                    let text = serde_json::to_string_pretty(&v).map_err(Failure::bad_input)?;
                    super::out(&format!("{text}\n"));
                } else {
                    super::out(&format!("{}\nrefused as read:\n", reading_text(reading)));
                }
            }
            return Err(Failure::bad_input(e));
        }
    };
    let still = still_intervals(&rec);
    let Some(reading) = rec.reading.as_deref() else {
        return Err(Failure::bad_input(anyhow::anyhow!("{}: no reading to show", a.read.file.display())));
    };
    if a.json {
        let mut v = serde_json::to_value(reading).map_err(Failure::bad_input)?;
        if let Some(o) = v.as_object_mut() {
            o.insert("still_intervals".into(), serde_json::json!(still.as_ref().ok()));
            o.insert("detector".into(), serde_json::json!(still.as_ref().err()));
        }
        let text = serde_json::to_string_pretty(&v).map_err(Failure::bad_input)?;
        super::out(&format!("{text}\n"));
        return Ok(());
    }
    let mut s = reading_text(reading);
    let mag_unit = rec.mag_units.map(|u| u.label()).unwrap_or("its unit, not yet decided");
    // The magnetometer's samples beside the others' when they share the time line.
    let mag = rec.mag.as_ref().filter(|_| rec.mag_times.is_none());
    if rec.acc.is_empty() {
        let _ = writeln!(s, "\nfirst rows as read (magnetometer in {mag_unit}):");
        for (i, m) in mag.into_iter().flatten().take(a.rows).enumerate() {
            let _ = writeln!(s, "  {:>6}  {:>12.6} {:>12.6} {:>12.6}", i + 1, m[0], m[1], m[2]);
        }
    } else {
        let _ = writeln!(s, "\nfirst rows as read (time in s; accelerometer in {}):", rec.units().label());
    }
    for i in 0..a.rows.min(rec.len()) {
        let acc = rec.acc[i];
        let _ = write!(s, "  {:>14.6}  {:>12.6} {:>12.6} {:>12.6}", rec.times.at(i), acc[0], acc[1], acc[2]);
        if let Some(g) = rec.gyro.as_ref().filter(|_| rec.gyro_times.is_none()).and_then(|g| g.get(i)) {
            let _ = write!(s, "   gyro {:>11.6} {:>11.6} {:>11.6}", g[0], g[1], g[2]);
        }
        if let Some(m) = mag.and_then(|m| m.get(i)) {
            let _ = write!(s, "   mag ({mag_unit}) {:>10.4} {:>10.4} {:>10.4}", m[0], m[1], m[2]);
        }
        let _ = writeln!(s);
    }
    match &still {
        Ok(n) => {
            let _ = writeln!(s, "\nstill intervals the detector sees (as plumb calibrate): {n}");
        }
        Err(_) if rec.acc.is_empty() => {
            let _ = writeln!(
                s,
                "\nno accelerometer: no still intervals (a magnetometer alone calibrates from all its samples)"
            );
        }
        Err(e) => {
            let _ = writeln!(s, "\nthe detector: {e}");
        }
    }
    for n in &reading.notices {
        let _ = writeln!(s, "guess: {n}");
    }
    super::out(&s);
    Ok(())
}

/// The reading in lines, and a table of the columns with their roles and evidence.
fn reading_text(reading: &crate::calib::reading::Reading) -> String {
    let mut s = String::new();
    for line in reading.describe() {
        let _ = writeln!(s, "{line}");
    }
    let _ = writeln!(s, "\ncolumns:");
    for c in &reading.columns {
        let _ = writeln!(
            s,
            "  {:>2}  {:<28} {:<32} {}",
            c.index,
            c.name.as_deref().map(|n| format!("'{n}'")).unwrap_or_else(|| "—".into()),
            c.role,
            c.evidence
        );
    }
    s
}

/// The static poses `plumb calibrate` would fit, or why there are none.
fn still_intervals(rec: &Recording) -> Result<usize, String> {
    calibrate_recording(rec, crate::calib::gravity::STANDARD_GRAVITY_MPS2, &CalibrateOptions::default(), &|_| {})
        .map(|c| c.intervals.len())
        .map_err(|e| e.to_string())
}
