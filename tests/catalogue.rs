//! The catalogue of calibrations and each device's history: results registered as they are
//! written, folders added, the database rebuilt from the files when it is lost, E_n between
//! calibrations, the drift per year and what falls due.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;
use std::process::Command;

fn plumb(home: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_plumb"));
    c.env("PLUMB_HOME", home);
    c
}

fn ok(c: &mut Command) -> String {
    let out = c.output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// One simulated IMU calibrated three times, its z bias 2 mg higher the third time (a true
/// change far beyond U), each written with `--out`.
fn three_calibrations(dir: &Path, home: &Path) {
    let p = |bz: f64| format!("1.01,0.99,1.005,0.002,-0.001,0.003,0.1,-0.05,{bz}");
    for (i, (date, bz)) in
        [("2025-01-10", 0.2), ("2025-07-10", 0.2), ("2026-01-10", 0.2 + 0.0196133)].iter().enumerate()
    {
        let rec = dir.join(format!("s{i}.csv"));
        ok(plumb(home).args(["simulate", "--seed", &(i + 1).to_string(), "--params", &p(*bz), "--out"]).arg(&rec));
        ok(plumb(home)
            .arg("calibrate")
            .arg(&rec)
            .args(["--no-gyro", "--device", "MTi-G-700", "--serial", "0370A1", "--operator", "J. E.", "--date", date])
            .args(["--gravity", "9.80665±0.00001", "--out"])
            .arg(dir.join(format!("r{i}.json"))));
    }
}

#[test]
fn a_devices_history_has_its_values_their_u_the_normalised_errors_and_the_due_date() {
    let dir = tempfile::tempdir().unwrap();
    let home = dir.path().join("home");
    three_calibrations(dir.path(), &home);
    assert!(home.join("catalogue.sqlite").exists() && home.join("results.txt").exists());
    let v: serde_json::Value = serde_json::from_str(&ok(plumb(&home).args(["history", "0370A1", "--json"]))).unwrap();
    let list = v.as_array().unwrap();
    assert_eq!(list.len(), 3);
    let dates: Vec<&str> = list.iter().map(|e| e["date"].as_str().unwrap()).collect();
    assert_eq!(dates, ["2025-01-10T00:00:00Z", "2025-07-10T00:00:00Z", "2026-01-10T00:00:00Z"]);
    assert!(list[0]["en"].is_null());
    assert!(list[2]["result"].as_str().unwrap().ends_with("r2.json"));
    // E_n = Δ / √(U₁² + U₂²) from the result files' own numbers.
    let r = |i: usize| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(dir.path().join(format!("r{i}.json"))).unwrap()).unwrap()
    };
    let (a, b) = (r(1), r(2));
    let (x1, x2) =
        (a["accelerometer"]["params"]["bz"].as_f64().unwrap(), b["accelerometer"]["params"]["bz"].as_f64().unwrap());
    let (u1, u2) = (
        a["accelerometer"]["uncertainty"]["bz"]["U"].as_f64().unwrap(),
        b["accelerometer"]["uncertainty"]["bz"]["U"].as_f64().unwrap(),
    );
    let en = list[2]["en"]["bz"].as_f64().unwrap();
    assert!((en - (x2 - x1) / (u1 * u1 + u2 * u2).sqrt()).abs() < 1e-9, "{en}");
    assert!(en > 10.0, "2 mg is far beyond U: E_n {en}");
    assert!(list[1]["en"]["bz"].as_f64().unwrap().abs() < 3.0);
    assert_eq!(list[2]["U"]["bz"].as_f64(), Some(u2));
    // In words: the change named, the drift, the due date a year after the last.
    let text = ok(plumb(&home).args(["history", "0370A1"]));
    assert!(text.contains("MTi-G-700 0370A1: 3 calibration(s), 2025-01-10 … 2026-01-10"), "{text}");
    assert!(text.contains("! bz moved by +2.0") && text.contains("mg from 2025-07-10 to 2026-01-10, E_n"), "{text}");
    assert!(text.contains("next due 2027-01-10") && text.contains("drift"), "{text}");
    // Due: overdue for a 6-month interval, nothing for a 3-year one.
    ok(plumb(&home).args(["catalogue", "interval", "0370A1", "182days"]));
    let due = ok(plumb(&home).arg("due"));
    assert!(due.contains("0370A1") && due.contains("overdue by") && due.contains("1 of 1 device(s) due now"), "{due}");
    ok(plumb(&home).args(["catalogue", "interval", "0370A1", "3years"]));
    assert!(ok(plumb(&home).arg("due")).contains("0 of 1"));
    let within = ok(plumb(&home).args(["due", "--within", "3years"]));
    assert!(within.contains("1 of 1 device(s) due now or within 3years"), "{within}");
    // An unknown serial is said in words, exit 2.
    let out = plumb(&home).args(["history", "nope"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no calibration of serial 'nope'"));
}

#[test]
fn the_catalogue_is_rebuilt_from_the_files_and_follows_them() {
    let dir = tempfile::tempdir().unwrap();
    let home = dir.path().join("home");
    three_calibrations(dir.path(), &home);
    // Lost: rebuilt whole from the files it lists and its folders.
    std::fs::remove_file(home.join("catalogue.sqlite")).unwrap();
    let _ = std::fs::remove_file(home.join("catalogue.sqlite-wal"));
    let v: serde_json::Value = serde_json::from_str(&ok(plumb(&home).args(["history", "0370A1", "--json"]))).unwrap();
    assert_eq!(v.as_array().unwrap().len(), 3);
    // A result file removed leaves the history; one rewritten is read again.
    std::fs::remove_file(dir.path().join("r0.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&ok(plumb(&home).args(["history", "0370A1", "--json"]))).unwrap();
    assert_eq!(v.as_array().unwrap().len(), 2);
    // A folder added: its results (and the wizard's sessions, which it holds) are indexed,
    // other JSON files left alone; any SQLite tool reads the database.
    let other = dir.path().join("lab-share");
    std::fs::create_dir_all(other.join("2024")).unwrap();
    let rec = dir.path().join("s0.csv");
    ok(plumb(&home)
        .arg("calibrate")
        .arg(&rec)
        .args(["--no-gyro", "--serial", "X9", "--json"])
        .stdout(std::fs::File::create(other.join("2024/x9.json")).unwrap()));
    std::fs::write(other.join("notes.json"), "{\"not\": \"a result\"}").unwrap();
    let said = ok(plumb(&home).arg("catalogue").arg("add").arg(&other));
    assert!(said.contains("3 calibrations"), "{said}");
    assert!(ok(plumb(&home).args(["history", "X9"])).contains("X9: 1 calibration(s)"));
    let conn = rusqlite::Connection::open(home.join("catalogue.sqlite")).unwrap();
    let n: i64 = conn.query_row("SELECT COUNT(*) FROM calibrations WHERE serial = '0370A1'", [], |r| r.get(0)).unwrap();
    assert_eq!(n, 2);
}
