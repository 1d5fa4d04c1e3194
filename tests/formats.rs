//! Real public recordings in the layouts people have (`../shared/data/formats/`, truth in
//! its `truth.json`): each is read right — time unit, rate, which columns are which, their
//! units — or refused with a message that names the trouble; none is read wrong. Then the
//! same recordings and the calibration ones rewritten: the time column in ms, µs and ns,
//! with and without a unit in the header, and the columns shuffled under a header. The
//! reading stays the same or the read is refused.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};

use plumb::calib::reading::Reading;
use plumb::calib::recording::{Recording, Units};
use plumb::io::text::{ReadOptions, read_recording};

fn data(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data").join(rel)
}

fn truth() -> Vec<serde_json::Value> {
    let text = std::fs::read_to_string(data("formats/truth.json")).expect("truth.json");
    serde_json::from_str(&text).expect("truth.json parses")
}

fn cols(v: &serde_json::Value) -> Option<[usize; 3]> {
    let a = v.as_array()?;
    Some([a[0].as_u64()? as usize, a[1].as_u64()? as usize, a[2].as_u64()? as usize])
}

fn unit_word(u: &str) -> &str {
    match u {
        "m/s2" => "m/s^2",
        "deg/s" => "deg/s",
        "rad/s" => "rad/s",
        other => other,
    }
}

/// Files that must be refused, and a word the refusal must contain.
const REFUSED: [(&str, &str); 2] = [
    // Gravity removed by the phone: no accelerometer a calibration can use.
    ("formats/phone_apps/Accelerometer.csv", "gravity removed"),
    // A gyroscope alone in its file: it goes with --gyro beside an accelerometer's file.
    ("formats/phone_apps/Gyroscope.csv", "--gyro"),
];

#[test]
fn every_format_is_read_right_or_refused_with_its_reason() {
    let entries = truth();
    assert!(entries.len() >= 6, "the truth lists every layout");
    for e in &entries {
        let file = e["file"].as_str().unwrap();
        let got = read_recording(&data(file), &ReadOptions::default());
        if let Some((_, word)) = REFUSED.iter().find(|(f, _)| *f == file) {
            let err = got.expect_err(file).to_string();
            assert!(err.contains(word), "{file}: {err}");
            // Refused for physics, not for the layout: with the check off it reads right.
            let rec = read_recording(&data(file), &ReadOptions { skip_plausibility: true, ..Default::default() })
                .expect(file);
            check_against_truth(file, e, &rec, true);
            continue;
        }
        let rec = got.unwrap_or_else(|err| panic!("{file}: {err}"));
        check_against_truth(file, e, &rec, false);
    }
}

fn check_against_truth(file: &str, e: &serde_json::Value, rec: &Recording, acc_is_any_triad: bool) {
    let r: &Reading = rec.reading.as_deref().expect("a reading");
    let t = r.time.as_ref().expect("a time column");
    assert_eq!(t.column, Some(e["time_col"].as_u64().unwrap() as usize), "{file}: time column");
    assert_eq!(t.unit, e["time_unit"].as_str().unwrap(), "{file}: time unit ({})", t.evidence);
    let rate = e["rate_hz"].as_f64().unwrap();
    // The truth is the median step's rate, to the digits it states.
    let median = r.rate_median_hz.expect("a median rate");
    assert!((median / rate - 1.0).abs() < 1e-4, "{file}: rate {median} against {rate}");
    // The span's rate, which the detector uses, is within 3 % (the PX4 log lost samples).
    assert!((r.rate_hz / rate - 1.0).abs() < 0.03, "{file}: rate {} against {rate}", r.rate_hz);
    let acc = r.accelerometer.as_ref().unwrap();
    let (want_acc, want_acc_units) = match (cols(&e["acc_cols"]), acc_is_any_triad) {
        (Some(c), _) => (c, e["acc_units"].as_str().unwrap()),
        // A gyroscope-only file read with the check off: its triad is where the gyroscope is.
        (None, true) => (cols(&e["gyro_cols"]).unwrap(), "unstated"),
        (None, false) => panic!("{file}: truth has no accelerometer"),
    };
    assert_eq!(acc.columns, Some(want_acc), "{file}: accelerometer columns ({})", acc.evidence);
    // A refused file's units are whatever its magnitude gives: only its columns are checked.
    if want_acc_units != "unstated" && !acc_is_any_triad {
        assert_eq!(acc.units, unit_word(want_acc_units), "{file}: accelerometer units ({})", acc.evidence);
    }
    match (cols(&e["gyro_cols"]), &r.gyroscope) {
        (Some(c), Some(g)) if cols(&e["acc_cols"]).is_some() => {
            assert_eq!(g.columns, Some(c), "{file}: gyroscope columns");
            // A unit no header states and the values cannot tell is left to the gyroscope
            // fit (it says so); otherwise it must be the truth.
            if g.units != "unstated" {
                assert_eq!(
                    g.units,
                    unit_word(e["gyro_units"].as_str().unwrap()),
                    "{file}: gyroscope units ({})",
                    g.evidence
                );
            }
        }
        (_, None) => {}
        (None, Some(g)) => panic!("{file}: a gyroscope where there is none: {g:?}"),
        (Some(_), Some(_)) => {}
    }
    // Nothing that came from a header is called a guess.
    assert!(!t.guessed || r.notices.iter().any(|n| n.contains("states no unit")), "{file}: {:?}", r.notices);
}

/// `plumb inspect --json` prints the reading with the fields the documentation names.
#[test]
fn inspect_json_names_every_channel_with_its_evidence() {
    let exe = env!("CARGO_BIN_EXE_plumb");
    let out = std::process::Command::new(exe)
        .args(["inspect", "--json"])
        .arg(data("formats/euroc_mav0_imu0/data.csv"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["time"]["column"], 0);
    assert_eq!(v["time"]["unit"], "ns");
    assert!(v["time"]["evidence"].as_str().unwrap().contains("[ns]"));
    assert_eq!(v["accelerometer"]["columns"], serde_json::json!([4, 5, 6]));
    assert_eq!(v["accelerometer"]["units"], "m/s^2");
    assert!(v["accelerometer"]["evidence"].as_str().unwrap().contains("a_RS_S_x"));
    assert_eq!(v["gyroscope"]["columns"], serde_json::json!([1, 2, 3]));
    assert_eq!(v["gyroscope"]["units"], "rad/s");
    assert!(v["temperature"].is_null());
    assert!((v["rate_hz"].as_f64().unwrap() - 200.0).abs() < 0.1);
    assert!((v["duration_s"].as_f64().unwrap() - 71.32).abs() < 0.01);
    assert!(v["notices"].as_array().unwrap().is_empty(), "nothing in EuRoC's layout is a guess");
    assert!(v["format"].as_str().unwrap().contains("CSV"));
}

/// A recording as a table: names and columns, written back as CSV.
struct Table {
    names: Vec<String>,
    cols: Vec<Vec<f64>>,
}

impl Table {
    fn write(&self, path: &Path, order: &[usize]) {
        use std::fmt::Write as _;
        let mut s = String::new();
        let names: Vec<&str> = order.iter().map(|&i| self.names[i].as_str()).collect();
        let _ = writeln!(s, "{}", names.join(","));
        for r in 0..self.cols[0].len() {
            let row: Vec<String> = order.iter().map(|&i| format!("{}", self.cols[i][r])).collect();
            let _ = writeln!(s, "{}", row.join(","));
        }
        std::fs::write(path, s).unwrap();
    }
}

/// The recording as read, its time in `unit` (`factor` to seconds): time, acc, gyro.
fn table(rec: &Recording, time_name: &str, factor: f64) -> Table {
    let r = rec.reading.as_deref().unwrap();
    // Back to the unit the file was read in (g files were converted to m/s²).
    let back = match rec.read_units {
        Some(Units::G) => 1.0 / 9.80665,
        _ => 1.0,
    };
    let unit = |w: &str| {
        if w == "m/s^2" || w == "g" || w == "rad/s" || w == "deg/s" { format!(" [{w}]") } else { String::new() }
    };
    let acc_u = unit(&r.accelerometer.as_ref().unwrap().units);
    let mut names = vec![time_name.to_string()];
    let mut cols = vec![rec.times.iter().map(|t| t / factor).collect::<Vec<f64>>()];
    for (k, a) in ["acc_x", "acc_y", "acc_z"].iter().enumerate() {
        names.push(format!("{a}{acc_u}"));
        cols.push(rec.acc.iter().map(|v| v[k] * back).collect());
    }
    if let (Some(g), Some(gr)) = (&rec.gyro, &r.gyroscope)
        && rec.gyro_times.is_none()
    {
        let gu = unit(&gr.units);
        for (k, a) in ["gyro_x", "gyro_y", "gyro_z"].iter().enumerate() {
            names.push(format!("{a}{gu}"));
            cols.push(g.iter().map(|v| v[k]).collect());
        }
    }
    Table { names, cols }
}

#[test]
fn time_units_and_shuffled_columns_read_the_same_or_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let sources = [
        ("formats/euroc_mav0_imu0/data.csv", ReadOptions::default()),
        ("formats/px4_ulog_csv/log_376_2018-11-1-10-18-58_sensor_combined_0.csv", ReadOptions::default()),
        ("formats/microcontroller_serial/imu_data.csv", ReadOptions::default()),
        ("formats/other_vendor/sensor_data.csv", ReadOptions::default()),
        ("imu_tk_xsens/xsens_acc.mat", ReadOptions::default()),
        ("imucal/example_ferraris_session.csv", ReadOptions { rate_hz: Some(102.4), ..Default::default() }),
    ];
    let mut read_same = 0;
    let mut refused = 0;
    for (file, options) in sources {
        let base = read_recording(&data(file), &options).unwrap_or_else(|e| panic!("{file}: {e}"));
        if base.reading.as_ref().unwrap().time.is_none() {
            continue; // no time column to rewrite (imucal's sample counter)
        }
        for (unit, factor) in [("s", 1.0), ("ms", 1e-3), ("us", 1e-6), ("ns", 1e-9)] {
            for stated in [true, false] {
                let time_name = if stated { format!("time [{unit}]") } else { "time".to_string() };
                let t = table(&base, &time_name, factor);
                let n = t.names.len();
                // The columns as they are, reversed, and rotated by two.
                let orders: [Vec<usize>; 3] =
                    [(0..n).collect(), (0..n).rev().collect(), (0..n).map(|i| (i + 2) % n).collect()];
                for order in orders {
                    let path = dir.path().join("mutated.csv");
                    t.write(&path, &order);
                    let at = |i: usize| order.iter().position(|&o| o == i).unwrap();
                    match read_recording(&path, &ReadOptions::default()) {
                        Err(e) => {
                            // A refusal names the flag that settles it.
                            let m = e.to_string();
                            assert!(!stated, "{file} in {unit} with the unit stated: {m}");
                            assert!(m.contains("--time-unit"), "{file} in {unit}: {m}");
                            refused += 1;
                        }
                        Ok(rec) => {
                            let r = rec.reading.as_deref().unwrap();
                            let b = base.reading.as_deref().unwrap();
                            let what = format!("{file}, time in {unit} (stated: {stated}), order {order:?}");
                            assert_eq!(r.time.as_ref().unwrap().column, Some(at(0)), "{what}");
                            assert_eq!(r.time.as_ref().unwrap().unit, unit, "{what}");
                            assert!(
                                (r.rate_hz / b.rate_hz - 1.0).abs() < 1e-6,
                                "{what}: {} against {}",
                                r.rate_hz,
                                b.rate_hz
                            );
                            let acc = r.accelerometer.as_ref().unwrap();
                            assert_eq!(acc.columns, Some([at(1), at(2), at(3)]), "{what}");
                            assert_eq!(acc.units, b.accelerometer.as_ref().unwrap().units, "{what}");
                            if n == 7 {
                                let g = r.gyroscope.as_ref().unwrap();
                                assert_eq!(g.columns, Some([at(4), at(5), at(6)]), "{what}");
                                assert_eq!(g.units, b.gyroscope.as_ref().unwrap().units, "{what}");
                            }
                            assert_eq!(rec.len(), base.len(), "{what}");
                            read_same += 1;
                        }
                    }
                }
            }
        }
    }
    // Most are read; a unit that two rates fit is refused, never guessed wrong.
    assert!(read_same > 3 * refused, "read the same {read_same}, refused {refused}");
}

/// The README's pair (accelerometer and gyroscope in two files, no header): the reading
/// names where the gyroscope came from, and the guesses of both files are said.
#[test]
fn a_gyroscope_in_its_own_file_is_in_the_reading_with_that_files_guesses() {
    let exe = env!("CARGO_BIN_EXE_plumb");
    let out = std::process::Command::new(exe)
        .args(["inspect", "--json", "--units", "raw"])
        .arg(data("imu_tk_xsens/xsens_acc.mat"))
        .arg("--gyro")
        .arg(data("imu_tk_xsens/xsens_gyro.mat"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["gyroscope"]["columns"], serde_json::json!([1, 2, 3]));
    assert!(v["gyroscope"]["evidence"].as_str().unwrap().contains("xsens_gyro.mat (--gyro)"), "{}", v["gyroscope"]);
    assert_eq!(v["gyroscope"]["guessed"], true);
    let notices: Vec<&str> = v["notices"].as_array().unwrap().iter().map(|n| n.as_str().unwrap()).collect();
    for file in ["xsens_acc.mat", "xsens_gyro.mat"] {
        assert!(notices.iter().any(|n| n.contains(file) && n.contains("no header")), "{notices:?}");
        assert!(notices.iter().any(|n| n.contains(file) && n.contains("states no unit")), "{notices:?}");
    }
    // The same guesses are printed on stderr, one line each.
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.lines().filter(|l| l.starts_with("plumb: notice: ")).count(), notices.len(), "{err}");
}

/// Only what rests on a guess is a guess: PX4's log states its units but not its time's,
/// a header-less file of three columns is read by position.
#[test]
fn the_guesses_of_a_reading_are_the_ones_it_made() {
    let px4 = read_recording(
        &data("formats/px4_ulog_csv/log_376_2018-11-1-10-18-58_sensor_combined_0.csv"),
        &ReadOptions::default(),
    )
    .unwrap();
    let notices = &px4.reading.as_deref().unwrap().notices;
    assert_eq!(notices.len(), 1, "{notices:?}");
    assert!(notices[0].contains("read in us"), "{notices:?}");
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("xyz.txt");
    let rows: String = (0..50).map(|i| format!("0.{:02} 0.1 9.8\n", i % 7)).collect();
    std::fs::write(&p, rows).unwrap();
    let r = read_recording(&p, &ReadOptions { rate_hz: Some(100.0), ..Default::default() }).unwrap();
    let notices = &r.reading.as_deref().unwrap().notices;
    assert!(notices.iter().any(|n| n.contains("reading columns 0, 1, 2 as x, y, z")), "{notices:?}");
    assert!(notices.iter().any(|n| n.contains("taken as m/s²")), "{notices:?}");
}
