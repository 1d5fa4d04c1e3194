//! The certificate's figure: a certificate of a session with every triad Plumb has
//! (accelerometer and gyroscope: a simulated six-axis session fitted by `plumb calibrate`
//! with a specification), rendered in-process, and issued whole by `plumb certificate`
//! (the register locked and appended, the PDF written, the catalogue told) as a new process.
//! `cargo bench --bench certificate` (target: ≤ 200 ms).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::process::Command;
use std::time::Instant;

use plumb::io::certificate::{Lab, Subject, document};
use plumb::io::result_file::ResultFile;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let dir = tempfile::tempdir().unwrap();
    let bin = env!("CARGO_BIN_EXE_plumb");
    let home = dir.path().join("home");
    let run = |args: &[&str]| {
        let o = Command::new(bin).env("PLUMB_HOME", &home).args(args).output().unwrap();
        assert!(matches!(o.status.code(), Some(0 | 4)), "{}", String::from_utf8_lossy(&o.stderr));
    };
    let p = |name: &str| dir.path().join(name).display().to_string();
    std::fs::write(p("spec.toml"), "model = \"sim\"\n[accelerometer]\nbias_mg = 40\n[gyroscope]\nbias_dps = 0.5\n")
        .unwrap();
    run(&["simulate", "--seed", "7", "--out", &p("sim.csv")]);
    run(&["calibrate", &p("sim.csv"), "--serial", "S-1", "--spec", &p("spec.toml"), "--out", &p("r.json")]);
    let result = ResultFile::read(&dir.path().join("r.json")).unwrap();
    assert!(result.gyroscope.is_some());
    let lab = Lab::read(std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/assets/lab.example.toml"))).unwrap();

    let mut render = Vec::new();
    let mut size = 0;
    for _ in 0..50 {
        let t = Instant::now();
        let s = Subject {
            result: &result,
            lab: &lab,
            number: "PML-00001".into(),
            issued: "2026-12-02T00:00:00Z".into(),
            customer: "ACME Robotics; Springfield",
            replaces: None,
            reason: "",
        };
        let bytes = document::render(&s).unwrap();
        render.push(t.elapsed().as_secs_f64() * 1e3);
        size = bytes.len();
    }
    let lab_file = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/lab.example.toml");
    let mut whole = Vec::new();
    for k in 0..20 {
        let mut args: Vec<String> = ["certificate", &p("r.json"), "--lab", lab_file, "--customer", "ACME", "--out"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        args.push(p(&format!("c{k}.pdf")));
        if k > 0 {
            args.push("--amend".into()); // the same result again: an amendment, as a lab would
        }
        let t = Instant::now();
        let o = Command::new(bin).env("PLUMB_HOME", &home).args(&args).output().unwrap();
        whole.push(t.elapsed().as_secs_f64() * 1e3);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    println!(
        "certificate of two triads ({} KB, 3 pages): rendered in-process median {:.2} ms (max {:.2}); `plumb certificate` whole process median {:.1} ms (max {:.1})",
        size / 1000,
        median(render.clone()),
        render.iter().fold(0.0f64, |a, b| a.max(*b)),
        median(whole.clone()),
        whole.iter().fold(0.0f64, |a, b| a.max(*b)),
    );
}
