//! Calibration certificates: `plumb certificate`, read back by text extraction. Every value
//! and U printed is checked against the result file, the numbers are sequential per lab in
//! the register, a second certificate of a result is refused with the first one's number,
//! an amendment names the one it replaces, and the catalogue's history carries the number.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use plumb::io::result_file::{ResultFile, acc_shown, gyro_shown};

/// Plumb with its own data folder (register, catalogue).
fn plumb(home: &Path) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_plumb"));
    c.env("PLUMB_HOME", home);
    c
}

fn ok(o: &Output) -> String {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// A simulated six-axis session with the IMU's temperature (22.0 → 23.4 °C) in a column.
fn session(dir: &Path, home: &Path) -> PathBuf {
    let sim = dir.join("sim.csv");
    ok(&plumb(home).args(["simulate", "--seed", "11", "--out"]).arg(&sim).output().unwrap());
    let text = std::fs::read_to_string(&sim).unwrap();
    let mut out = String::new();
    let n = text.lines().count() as f64;
    for (i, line) in text.lines().enumerate() {
        if line.starts_with('#') {
            out.push_str(line);
        } else if line.starts_with('t') {
            out.push_str(&format!("{line},temperature"));
        } else {
            out.push_str(&format!("{line},{:.2}", 22.0 + 1.4 * i as f64 / n));
        }
        out.push('\n');
    }
    let rec = dir.join("warm.csv");
    std::fs::write(&rec, out).unwrap();
    let result = dir.join("r.json");
    let spec = dir.join("spec.toml");
    std::fs::write(&spec, "model = \"SIM-1\"\n[accelerometer]\nbias_mg = 40\nmisalignment_mrad = 7.7\n").unwrap();
    // A failing parameter exits 4, with the result written.
    let o = plumb(home)
        .arg("calibrate")
        .arg(&rec)
        .args(["--device", "SIM-1", "--serial", "SN-42", "--operator", "R. Tech", "--procedure", "hand"])
        .args(["--gravity", "9.78541±0.00002", "--date", "2026-03-02"])
        .arg("--spec")
        .arg(&spec)
        .arg("--out")
        .arg(&result)
        .output()
        .unwrap();
    assert!(matches!(o.status.code(), Some(0 | 4)), "{}", String::from_utf8_lossy(&o.stderr));
    result
}

/// A lab with a 2×2 PNG logo.
fn lab(dir: &Path) -> PathBuf {
    let logo = dir.join("logo.png");
    {
        let f = std::fs::File::create(&logo).unwrap();
        let mut e = png::Encoder::new(f, 2, 2);
        e.set_color(png::ColorType::Rgba);
        e.set_depth(png::BitDepth::Eight);
        let mut w = e.write_header().unwrap();
        w.write_image_data(&[30, 90, 160, 255, 30, 90, 160, 255, 255, 255, 255, 0, 30, 90, 160, 255]).unwrap();
    }
    let lab = dir.join("lab.toml");
    std::fs::write(
        &lab,
        "name = \"Joinville Inertial Metrology Laboratory\"\naddress = \"Rua Dona Francisca 8300, Joinville\"\naccreditation = \"ISO/IEC 17025, CAL 0999\"\nlogo = \"logo.png\"\n[signatory]\nname = \"Ana Souza\"\ntitle = \"Technical manager\"\n",
    )
    .unwrap();
    lab
}

fn certify(home: &Path, result: &Path, lab: &Path, out: &Path, extra: &[&str]) -> Output {
    plumb(home)
        .arg("certificate")
        .arg(result)
        .arg("--lab")
        .arg(lab)
        .args(["--customer", "ACME Robotics; 1 Main St, Springfield"])
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .unwrap()
}

/// Each page's text, a line per text run.
fn pages(pdf: &Path) -> Vec<Vec<String>> {
    let d = lopdf::Document::load(pdf).unwrap();
    d.get_pages()
        .keys()
        .map(|&p| d.extract_text(&[p]).unwrap().lines().map(|l| l.trim().to_string()).collect())
        .collect()
}

/// The rows of a triad's results table: name → (value, U, unit), read after its title.
fn table(lines: &[String], title: &str, names: &[&str]) -> Vec<(String, String, String, String)> {
    let start = lines.iter().position(|l| l == title).unwrap_or_else(|| panic!("no '{title}' in {lines:?}"));
    let mut out = Vec::new();
    let mut i = start;
    for name in names {
        while lines[i] != *name {
            i += 1;
        }
        out.push((lines[i].clone(), lines[i + 1].clone(), lines[i + 2].clone(), lines[i + 3].clone()));
        i += 4;
    }
    out
}

/// The number of decimals a printed number has.
fn decimals(s: &str) -> i32 {
    s.split_once('.').map_or(0, |(_, d)| d.len() as i32)
}

/// `printed` is `value` to the digits of `printed_u`, and `printed_u` is `big_u` rounded up to
/// two significant digits.
fn check(name: &str, printed: &str, printed_u: &str, value: f64, big_u: f64) {
    let d = decimals(printed_u);
    assert_eq!(decimals(printed), d, "{name}: {printed} ± {printed_u} carry different digits");
    let step = 10f64.powi(-d);
    let v: f64 = printed.parse().unwrap_or_else(|_| panic!("{name}: '{printed}' is not a number"));
    let u: f64 = printed_u.parse().unwrap();
    assert!((v - value).abs() <= 0.5 * step + 1e-12 * value.abs(), "{name}: printed {printed}, the file has {value}");
    assert!(u >= big_u * (1.0 - 1e-9) && u < big_u + step, "{name}: printed U {printed_u}, the file has {big_u}");
    let significant = printed_u.trim_start_matches(['0', '.']).len();
    assert!((1..=2).contains(&significant), "{name}: U {printed_u} is not to two significant digits");
}

#[test]
fn every_number_on_the_certificate_is_the_result_files() {
    let dir = tempfile::tempdir().unwrap();
    let home = dir.path().join("home");
    let result = session(dir.path(), &home);
    let lab = lab(dir.path());
    let out = dir.path().join("cert.pdf");
    let said = ok(&certify(&home, &result, &lab, &out, &[]));
    assert!(said.contains("Certificate JIML-00001 of serial 'SN-42'"), "{said}");

    let r = ResultFile::read(&result).unwrap();
    let text = pages(&out);
    let n = text.len();
    assert!(n >= 2, "{n} pages");
    for (k, page) in text.iter().enumerate() {
        assert!(page.contains(&format!("page {} of {n}", k + 1)), "page {}: {page:?}", k + 1);
        assert!(page.iter().any(|l| l.contains("JIML-00001")), "page {} lacks the number", k + 1);
    }
    let all: Vec<String> = text.concat();
    for want in [
        "Joinville Inertial Metrology Laboratory",
        "ISO/IEC 17025, CAL 0999",
        "ACME Robotics",
        "1 Main St, Springfield",
        "SIM-1",
        "SN-42",
        "hand",
        "R. Tech",
        "2026-03-02 00:00:00 UTC",
        "Ana Souza",
        "Technical manager",
    ] {
        assert!(all.iter().any(|l| l == want), "'{want}' missing");
    }
    // Paragraphs wrap: the lines joined by spaces read as their sentences.
    let joined = all.join(" ");
    // The conditions: the IMU's temperature over the poses, the gravity and its source.
    let [lo, hi] = r.conditions.as_ref().expect("the temperature range is in the result").imu_temperature_c;
    assert!(joined.contains(&format!("{lo:.1} to {hi:.1} °C")), "{joined}");
    assert!(joined.contains("9.78541 ± 0.00002 m/s² (given, standard uncertainty)"), "{joined}");
    assert!(joined.contains(&format!("held still in {} orientations", r.poses.len())));
    assert!(joined.contains("coverage factor k = 2"));
    // The conformity statement with the decision rule, and the verdicts in the table.
    assert!(joined.contains("Statement of conformity") && joined.contains("guarded acceptance"), "{joined}");

    let g = r.gravity.value;
    let acc = &r.accelerometer;
    let acc_u = acc.uncertainty.as_ref().unwrap();
    let names = plumb::calib::model::PARAM_NAMES;
    let rows = table(&all, "Accelerometer", &names);
    for (i, (name, value, u, unit)) in rows.iter().enumerate() {
        let (k, shown_unit) = acc_shown(i, acc.input_units, g);
        assert_eq!(unit, shown_unit, "{name}");
        check(name, value, u, acc.params.to_array()[i] * k, acc_u[name].expanded * k);
    }
    let gy = r.gyroscope.as_ref().expect("the simulator has a gyroscope");
    let gy_u = gy.uncertainty.as_ref().unwrap();
    let gnames = plumb::calib::gyro::GYRO_PARAM_NAMES;
    let rows = table(&all, "Gyroscope", &gnames);
    for (i, (name, value, u, unit)) in rows.iter().enumerate() {
        let (k, shown_unit) = gyro_shown(i, gy.input_units);
        assert_eq!(unit, shown_unit, "{name}");
        check(name, value, u, gy.params.to_array()[i] * k, gy_u[name].expanded * k);
    }
    // A verdict follows each judged parameter's unit.
    let c = r.conformity.as_ref().unwrap();
    let a_zy = c.judgements.iter().find(|j| j.triad == "accelerometer" && j.param == "a_zy").unwrap();
    let at = all.iter().position(|l| l == "a_zy").unwrap();
    assert_eq!(all[at + 4], a_zy.verdict.word());
    // The budget names the gravity term, and the temperature it could not size.
    assert!(joined.contains("local gravity: the given value's stated uncertainty"), "{joined}");
    assert!(joined.contains("temperature: the IMU's varied by"), "{joined}");
    // What the reading assumed is stated, the recording by its file name.
    assert!(joined.contains("How the recording was read") && joined.contains("warm.csv:"), "{joined}");
    // No folder of this machine is printed.
    assert!(!joined.contains(&dir.path().display().to_string()), "a path is printed");
}

#[test]
fn a_certificate_is_issued_once_and_amended_with_a_new_number() {
    let dir = tempfile::tempdir().unwrap();
    let home = dir.path().join("home");
    let result = session(dir.path(), &home);
    let lab = lab(dir.path());
    let first = dir.path().join("c1.pdf");
    ok(&certify(&home, &result, &lab, &first, &[]));
    let bytes = std::fs::read(&first).unwrap();

    // The same result again: refused with the first one's number; the first is untouched.
    let again = certify(&home, &result, &lab, &dir.path().join("c2.pdf"), &[]);
    assert_eq!(again.status.code(), Some(2));
    let e = String::from_utf8_lossy(&again.stderr);
    assert!(e.contains("certificate JIML-00001 was issued for this result") && e.contains("--amend"), "{e}");
    assert!(!dir.path().join("c2.pdf").exists());
    // A copy of the result file is the same result.
    let copy = dir.path().join("copy.json");
    std::fs::copy(&result, &copy).unwrap();
    assert_eq!(certify(&home, &copy, &lab, &dir.path().join("c3.pdf"), &[]).status.code(), Some(2));
    // An existing file is never overwritten.
    let over = certify(&home, &result, &lab, &first, &["--amend"]);
    assert_eq!(over.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&over.stderr).contains("never overwritten"));
    assert_eq!(std::fs::read(&first).unwrap(), bytes);

    // The amendment: the next number, naming the one it replaces, and why.
    let amended = dir.path().join("c1a.pdf");
    let said =
        ok(&certify(&home, &result, &lab, &amended, &["--amend", "--reason", "the customer's address was wrong"]));
    assert!(said.contains("JIML-00002") && said.contains("replacing JIML-00001"), "{said}");
    let text = pages(&amended).concat().join(" ");
    assert!(text.contains("replaces certificate JIML-00001, which is withdrawn"), "{text}");
    assert!(text.contains("the customer's address was wrong"));
    // The withdrawn one cannot be amended twice; the amendment can.
    let twice = certify(&home, &result, &lab, &dir.path().join("x.pdf"), &["--amend", "JIML-00001"]);
    assert!(String::from_utf8_lossy(&twice.stderr).contains("already replaced by JIML-00002"));
    let nothing = certify(&home, &result, &lab, &dir.path().join("y.pdf"), &["--amend", "JIML-00077"]);
    assert!(String::from_utf8_lossy(&nothing.stderr).contains("no such certificate"));

    // The register holds both, in order; the catalogue's history carries the one in force.
    let register = std::fs::read_to_string(home.join("certificates.jsonl")).unwrap();
    let numbers: Vec<String> = register
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap()["number"].as_str().unwrap().to_string())
        .collect();
    assert_eq!(numbers, ["JIML-00001", "JIML-00002"]);
    let h = ok(&plumb(&home).args(["history", "SN-42", "--json"]).output().unwrap());
    let v: serde_json::Value = serde_json::from_str(&h).unwrap();
    assert_eq!(v[0]["certificate"], "JIML-00002", "{h}");
    // Rebuilt from its files, the catalogue finds the number again.
    std::fs::remove_file(home.join("catalogue.sqlite")).unwrap();
    let h = ok(&plumb(&home).args(["history", "SN-42", "--json"]).output().unwrap());
    assert_eq!(serde_json::from_str::<serde_json::Value>(&h).unwrap()[0]["certificate"], "JIML-00002");

    // Another lab numbers from 1.
    let other = dir.path().join("other.toml");
    std::fs::write(&other, "name = \"Other Lab\"\nprefix = \"OL\"\n").unwrap();
    let said = ok(&certify(&home, &result, &other, &dir.path().join("o.pdf"), &[]));
    assert!(said.contains("OL-00001"), "{said}");
}

#[test]
fn what_a_certificate_cannot_be_made_of_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let home = dir.path().join("home");
    let lab = lab(dir.path());
    let out = dir.path().join("c.pdf");
    let not_result = dir.path().join("nope.json");
    std::fs::write(&not_result, "{\"format\": 3}").unwrap();
    let o = certify(&home, &not_result, &lab, &out, &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("nope.json:1:"), "{}", String::from_utf8_lossy(&o.stderr));
    let bad_lab = dir.path().join("bad.toml");
    std::fs::write(&bad_lab, "name = \"L\"\nlogo = \"lab.toml\"\n").unwrap();
    let result = session(dir.path(), &home);
    let o = certify(&home, &result, &bad_lab, &out, &[]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("not a PNG image"));
    let o =
        plumb(&home).arg("certificate").arg(&result).arg("--out").arg(&out).args(["--customer", "C"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no lab settings"));
    assert!(!out.exists());
    // With the lab's settings in the data folder, --lab is not needed.
    std::fs::copy(&lab, home.join("lab.toml")).unwrap();
    std::fs::copy(dir.path().join("logo.png"), home.join("logo.png")).unwrap();
    ok(&plumb(&home)
        .arg("certificate")
        .arg(&result)
        .arg("--out")
        .arg(&out)
        .args(["--customer", "C"])
        .output()
        .unwrap());
    assert!(out.exists());
}
