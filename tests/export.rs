//! `plumb export` in every format, `plumb report`, checked the way the targets use them.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

use plumb::calib::model::{Params, norm3};
use plumb::io::result_file::ResultFile;

mod common;

use common::run_plumb as run;

/// A calibrated simulated session (m/s², or raw counts).
fn result(dir: &Path, raw: bool) -> PathBuf {
    let rec = dir.join(if raw { "raw.csv" } else { "sim.csv" });
    let res = dir.join(if raw { "raw.json" } else { "sim.json" });
    let mut sim = vec!["simulate", "--seed", "4", "--out", rec.to_str().unwrap()];
    if raw {
        sim.extend(["--units", "raw", "--counts-per-g", "16384"]);
    }
    assert_eq!(run(&sim).0, 0);
    let (code, _, err) =
        run(&["calibrate", rec.to_str().unwrap(), "--device", "bench-IMU", "--out", res.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    res
}

fn export(res: &Path, to: &str, extra: &[&str]) -> (String, String) {
    let mut a = vec!["export", res.to_str().unwrap(), "--to", to];
    a.extend(extra);
    let (code, out, err) = run(&a);
    assert_eq!(code, 0, "{err}");
    (out, err)
}

#[test]
fn json_yaml_and_csv_carry_the_parameters() {
    let dir = tempfile::tempdir().unwrap();
    let res = result(dir.path(), false);
    let r = ResultFile::read(&res).unwrap();
    let (json, _) = export(&res, "json", &[]);
    let back: ResultFile = serde_json::from_str(&json).unwrap();
    assert_eq!(back.accelerometer.params, r.accelerometer.params);
    let (yaml, _) = export(&res, "yaml", &[]);
    let back: ResultFile = serde_yaml_ng::from_str(&yaml).unwrap();
    assert_eq!(back.accelerometer.params, r.accelerometer.params);
    let (csv, _) = export(&res, "csv", &[]);
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap().split(',').take(9).collect::<Vec<_>>(),
        ["sx", "sy", "sz", "a_yz", "a_zy", "a_zx", "bx", "by", "bz"]
    );
    // Every σ is a number here: the gyroscope's bias, a mean of the still start, has the
    // standard error of that mean.
    let values: Vec<f64> =
        lines.next().unwrap().split(',').map(|v| if v.is_empty() { f64::NAN } else { v.parse().unwrap() }).collect();
    assert_eq!(values.len(), 18 + 24);
    assert_eq!(values[..9], r.accelerometer.params.to_array());
    assert_eq!(values[9..18], r.accelerometer.sigma.to_array());
    let g = r.gyroscope.as_ref().expect("the simulated session has a gyroscope");
    assert_eq!(values[18..30], g.params.to_array());
    assert!(values[39] == g.sigma.bx && values[39] > 0.0 && values[30] == g.sigma.sx, "{:?}", &values[30..]);
    assert!(csv.lines().next().unwrap().contains(",gyro_sx,") && csv.contains("sigma_gyro_bz"));
}

#[test]
fn imutk_round_trips_to_1e_12() {
    let dir = tempfile::tempdir().unwrap();
    let res = result(dir.path(), true);
    let calib = dir.path().join("x.calib");
    export(&res, "imutk", &["--out", calib.to_str().unwrap()]);
    let (json, _) = export(&calib, "json", &["--from", "imutk"]);
    let back: ResultFile = serde_json::from_str(&json).unwrap();
    let (a, b) =
        (ResultFile::read(&res).unwrap().accelerometer.params.to_array(), back.accelerometer.params.to_array());
    for i in 0..9 {
        assert!((a[i] - b[i]).abs() <= 1e-12 * a[i].abs().max(1e-6), "param {i}: {} vs {}", a[i], b[i]);
    }
    assert_eq!(back.accelerometer.input_units, plumb::calib::recording::Units::Raw);
}

/// NAME,VALUE or tab-separated QGC rows → value by name.
fn param_value(text: &str, name: &str) -> f64 {
    text.lines()
        .filter(|l| !l.starts_with('#'))
        .find_map(|l| {
            let f: Vec<&str> = l.split([',', '\t']).collect();
            let i = f.iter().position(|x| *x == name)?;
            f.get(i + 1)?.parse().ok()
        })
        .unwrap_or_else(|| panic!("{name} missing in\n{text}"))
}

#[test]
fn ardupilot_and_px4_reproduce_the_diagonal_model_and_say_what_is_lost() {
    let dir = tempfile::tempdir().unwrap();
    let res = result(dir.path(), false);
    let r = ResultFile::read(&res).unwrap();
    let mut diag = r.accelerometer.params.to_array();
    diag[3..6].fill(0.0);
    let diag = Params::from_array(diag);
    let (ap, err) = export(&res, "ardupilot", &[]);
    assert!(err.contains("carries no misalignment") && err.contains("mg RMS"), "{err}");
    assert!(ap.lines().any(|l| l.starts_with("# ArduPilot carries no misalignment")));
    let (px4, _) = export(&res, "px4", &["--imu", "2"]);
    for (text, off, scale) in [
        (&ap, ["INS_ACCOFFS_X", "INS_ACCOFFS_Y", "INS_ACCOFFS_Z"], ["INS_ACCSCAL_X", "INS_ACCSCAL_Y", "INS_ACCSCAL_Z"]),
        (
            &px4,
            ["CAL_ACC1_XOFF", "CAL_ACC1_YOFF", "CAL_ACC1_ZOFF"],
            ["CAL_ACC1_XSCALE", "CAL_ACC1_YSCALE", "CAL_ACC1_ZSCALE"],
        ),
    ] {
        for pose in &r.poses {
            let ours = diag.apply(pose.mean);
            for a in 0..3 {
                let theirs = (pose.mean[a] - param_value(text, off[a])) * param_value(text, scale[a]);
                assert!((theirs - ours[a]).abs() < 1e-6, "axis {a}: {theirs} vs {}", ours[a]);
            }
        }
    }
    // INS_ACC2… for the second IMU.
    let (ap2, _) = export(&res, "ardupilot", &["--imu", "2"]);
    assert!(ap2.contains("INS_ACC2OFFS_X,"));
    // Raw counts need a conversion.
    let raw = result(dir.path(), true);
    let (code, _, err) = run(&["export", raw.to_str().unwrap(), "--to", "ardupilot"]);
    assert_eq!(code, 2);
    assert!(err.contains("--counts-per-g"), "{err}");
    let (out, _) = export(&raw, "ardupilot", &["--counts-per-g", "16384"]);
    let scal = param_value(&out, "INS_ACCSCAL_X");
    assert!((scal - 1.0).abs() < 0.05, "a raw device converted to m/s² has a scale near 1: {scal}");
}

#[test]
fn c_header_compiles_and_matches_plumb_apply() {
    let Some(cc) = ["cc", "gcc"].into_iter().find(|c| Command::new(c).arg("--version").output().is_ok()) else {
        panic!("a C compiler is needed for this test");
    };
    let dir = tempfile::tempdir().unwrap();
    let res = result(dir.path(), false);
    let r = ResultFile::read(&res).unwrap();
    let header = dir.path().join("plumb_cal.h");
    export(&res, "c-header", &["--out", header.to_str().unwrap()]);
    // The pose means as a recording for `plumb apply`, and as a C array.
    let means = dir.path().join("means.csv");
    let mut csv = String::from("t,ax,ay,az\n");
    let mut c_rows = String::new();
    for (i, p) in r.poses.iter().enumerate() {
        csv += &format!("{},{:.17e},{:.17e},{:.17e}\n", i, p.mean[0], p.mean[1], p.mean[2]);
        c_rows += &format!("{{{:.17e}, {:.17e}, {:.17e}}},\n", p.mean[0], p.mean[1], p.mean[2]);
    }
    std::fs::write(&means, csv).unwrap();
    let applied = dir.path().join("applied.csv");
    let (code, _, err) = run(&[
        "apply",
        res.to_str().unwrap(),
        means.to_str().unwrap(),
        "--units",
        "mps2",
        "--out",
        applied.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let gyro_raw = [0.31, -0.52, 0.07];
    let src = format!(
        "#include <stdio.h>\n#include <math.h>\n#include \"plumb_cal.h\"\nstatic const double M[][3] = {{\n{c_rows}}};\nint main(void) {{ for (unsigned i = 0; i < sizeof M / sizeof M[0]; ++i) {{ double f[3]; plumb_acc_apply(M[i], f); printf(\"%.9f\\n\", sqrt(f[0]*f[0] + f[1]*f[1] + f[2]*f[2])); }} const double g[3] = {{ {}, {}, {} }}; double w[3]; plumb_gyro_apply(g, w); printf(\"gyro %.15e %.15e %.15e\\n\", w[0], w[1], w[2]); return 0; }}\n",
        gyro_raw[0], gyro_raw[1], gyro_raw[2]
    );
    std::fs::write(dir.path().join("main.c"), src).unwrap();
    let exe = dir.path().join("apply_c");
    let out = Command::new(cc)
        .current_dir(dir.path())
        .args(["-std=c99", "-Wall", "-Werror", "-O2", "main.c", "-lm", "-o"])
        .arg(&exe)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let printed = String::from_utf8(Command::new(&exe).output().unwrap().stdout).unwrap();
    let c_norms: Vec<f64> = printed.lines().filter(|l| !l.starts_with("gyro")).map(|l| l.parse().unwrap()).collect();
    // The gyroscope's function gives the library's calibrated rate.
    let c_gyro: Vec<f64> = printed
        .lines()
        .find_map(|l| l.strip_prefix("gyro "))
        .expect("the gyro line")
        .split(' ')
        .map(|v| v.parse().unwrap())
        .collect();
    let want = r.gyroscope.as_ref().expect("a gyroscope section").params.apply(gyro_raw);
    for (a, b) in c_gyro.iter().zip(want) {
        assert!((a - b).abs() < 1e-12, "C gyro {a} vs library {b}");
    }
    let ours: Vec<f64> = std::fs::read_to_string(&applied)
        .unwrap()
        .lines()
        .skip(2)
        .map(|l| l.split(',').nth(4).unwrap().parse().unwrap())
        .collect();
    assert_eq!(c_norms.len(), r.poses.len());
    for (a, b) in c_norms.iter().zip(&ours) {
        assert!((a - b).abs() < 2e-6, "C {a} vs plumb apply {b}");
    }
    // And both equal the library's own ‖f‖.
    let p = r.accelerometer.params;
    assert!((c_norms[0] - norm3(p.apply(r.poses[0].mean))).abs() < 1e-8);
}

#[test]
fn report_has_the_figures_and_fits_an_a4_page_in_chromium() {
    let dir = tempfile::tempdir().unwrap();
    let res = result(dir.path(), false);
    let html = dir.path().join("report.html");
    let (code, _, err) = run(&["report", res.to_str().unwrap(), "--out", html.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(&html).unwrap();
    assert_eq!(text.matches("<svg").count(), 5, "coverage, two residual charts, two gyroscope turn charts");
    assert!(text.contains("bench-IMU") && text.contains("RMS of ‖f‖ − g") && text.contains("a_zx"));
    assert!(text.contains("<h2>Gyroscope</h2>") && text.contains("a_yx") && text.contains("turns between poses"));
    assert!(
        !text.contains("<script") && !text.contains("<link") && !text.contains("src="),
        "self-contained: no scripts, links or external sources"
    );
    let Some(chromium) =
        ["chromium", "chromium-browser"].into_iter().find(|c| Command::new(c).arg("--version").output().is_ok())
    else {
        assert!(std::env::var_os("CI").is_none(), "CI must have chromium for this check");
        eprintln!("chromium not installed: skipped the browser check");
        return;
    };
    // A copy with a probe that reports, in the title, whether anything is wider than A4 (794 px at 96 dpi).
    let probe = dir.path().join("probe.html");
    let script = "<script>window.onload=function(){var w=document.documentElement.scrollWidth;var bad=[].slice.call(document.querySelectorAll('*')).filter(function(e){return e.getBoundingClientRect().right>794.5;}).length;document.title='W'+w+' BAD'+bad+' SVG'+document.querySelectorAll('svg').length;};</script></body>";
    std::fs::write(&probe, text.replace("</body>", script)).unwrap();
    let out = Command::new(chromium)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--window-size=794,1123",
            "--virtual-time-budget=3000",
            "--dump-dom",
        ])
        .arg(format!("--user-data-dir={}", dir.path().join("chrome").display()))
        .arg(format!("file://{}", probe.display()))
        .output()
        .unwrap();
    let dom = String::from_utf8_lossy(&out.stdout);
    let title = dom.split("<title>").nth(1).and_then(|t| t.split("</title>").next()).unwrap_or("");
    assert!(
        title.contains("BAD0") && title.contains("SVG5"),
        "title {title:?}; stderr {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let w: u32 = title.trim_start_matches('W').split(' ').next().and_then(|v| v.parse().ok()).unwrap_or(9999);
    assert!(w <= 794, "page is {w} px wide");
}

/// The README's `--counts-per-g 4060` export of the Xsens recording: refused without the
/// converter's zero (its offsets would be 80 m/s²), right with `--zero 32768`; the raw
/// gyroscope likewise needs its sensitivity and zero.
#[test]
fn raw_exports_need_the_zero_and_say_why() {
    let dir = tempfile::tempdir().unwrap();
    let data = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/imu_tk_xsens");
    let res = dir.path().join("xsens.json");
    let (acc, gyro) = (data.join("xsens_acc.mat"), data.join("xsens_gyro.mat"));
    let (code, _, err) = run(&[
        "calibrate",
        acc.to_str().unwrap(),
        "--gyro",
        gyro.to_str().unwrap(),
        "--units",
        "raw",
        "--gyro-units",
        "raw",
        "--gravity",
        "9.81744",
        "--out",
        res.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let r = ResultFile::read(&res).unwrap();
    let (code, _, err) = run(&["export", res.to_str().unwrap(), "--to", "ardupilot", "--counts-per-g", "4060"]);
    assert_eq!(code, 2);
    assert!(err.contains("exceed 1 g") && err.contains("--zero 32768"), "{err}");
    let base = ["export", res.to_str().unwrap(), "--to", "ardupilot", "--counts-per-g", "4060", "--zero", "32768"];
    let (code, out, err) = run(&base);
    assert_eq!(code, 0);
    assert!(err.contains("gyroscope offsets not written") && !out.contains("GYROFFS"), "{err}");
    let mut full = base.to_vec();
    full.extend(["--gyro-counts-per-dps", "83.4", "--gyro-zero", "32768"]);
    let (out, err) = export(&res, "ardupilot", &full[4..]);
    let k = 9.80665 / 4060.0;
    for (name, b) in [("INS_ACCOFFS_X", r.accelerometer.params.bx), ("INS_ACCOFFS_Z", r.accelerometer.params.bz)] {
        assert!((param_value(&out, name) - (b - 32768.0) * k).abs() < 1e-8, "{name}: {out}");
    }
    let g = r.gyroscope.as_ref().unwrap();
    let s_nom = 83.4 * 180.0 / std::f64::consts::PI;
    assert!((param_value(&out, "INS_GYROFFS_Y") - (g.params.by - 32768.0) / s_nom).abs() < 1e-8, "{out}");
    assert!(err.contains("gyroscope offsets only") && err.contains("90° turn"), "{err}");
    // The gyroscope's own imu_tk file reads back to the same parameters.
    let (calib, _) = export(&res, "imutk-gyro", &[]);
    let back = plumb::io::export::read_imutk_gyro(&calib, "g.calib").unwrap();
    for (a, b) in back.to_array().iter().zip(g.params.to_array()) {
        assert!((a - b).abs() <= 1e-9 * b.abs().max(1e-6), "{a} vs {b}");
    }
}
