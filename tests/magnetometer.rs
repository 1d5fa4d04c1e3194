//! The magnetometer end to end: PX4's own test recording, a real 9-axis file, the simulator's
//! truth, the firmware formulas of the exports, `plumb field`, and bad input.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};

use plumb::io::export_mag::{ardupilot_apply, parse_params, px4_apply};

mod common;

use common::run_plumb as run;

fn data(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data").join(rel)
}

use common::px4_mag_points as px4_points;

fn arr(v: &serde_json::Value) -> [f64; 3] {
    [v[0].as_f64().unwrap(), v[1].as_f64().unwrap(), v[2].as_f64().unwrap()]
}

#[test]
fn px4s_test_recording_reads_alone_and_gives_px4s_values() {
    let (code, out, err) = run(&["calibrate", data("px4_mag/mag.csv").to_str().unwrap(), "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["format"], "plumb.calibration/3");
    let m = &v["magnetometer"];
    assert_eq!(m["input_units"], "gauss");
    assert_eq!(m["samples"], 231);
    let off = arr(&m["sphere_offset"]);
    for (a, want) in [-0.18, 0.05, -0.58].iter().enumerate() {
        assert!((off[a] - want).abs() < 0.01, "sphere offset {off:?}");
    }
    assert!((m["field"]["radius"].as_f64().unwrap() - 0.4).abs() < 0.1, "the sphere's radius");
    let p = &m["params"];
    for (k, want) in [("s_xx", 1.0), ("s_yy", 1.06), ("s_zz", 0.94), ("bx", -0.18), ("by", 0.05), ("bz", -0.58)] {
        assert!((p[k].as_f64().unwrap() - want).abs() < 0.01, "{k} = {}", p[k]);
    }
    // The units were guessed from the radius, and said so; the coverage (~29 %) was warned of.
    assert!(m["notices"].to_string().contains("guessed as G"), "{}", m["notices"]);
    let gaps = m["coverage"]["gaps"].as_f64().unwrap();
    assert!((gaps - 29.0).abs() < 2.0, "gaps {gaps}");
    assert!(m["warnings"].to_string().contains("coverage"));
    assert_eq!(m["soft_iron"], true);
    assert!(m["sigma"]["r_x"].is_null(), "no accelerometer: no alignment");
}

#[test]
fn the_exports_reproduce_s_times_raw_minus_b_through_each_firmwares_formula() {
    let dir = tempfile::tempdir().unwrap();
    let res = dir.path().join("px4mag.json");
    let (code, _, err) = run(&["calibrate", data("px4_mag/mag.csv").to_str().unwrap(), "--out", res.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let (m, _) = plumb::io::result_file::read_magnetometer(&res).unwrap();
    let radius_g = m.field.radius; // input in Gauss
    let (code, px4, err) = run(&["export", res.to_str().unwrap(), "--to", "px4"]);
    assert_eq!(code, 0, "{err}");
    let (code, ap, err) = run(&["export", res.to_str().unwrap(), "--to", "ardupilot"]);
    assert_eq!(code, 0, "{err}");
    let (px4, ap) = (parse_params(&px4), parse_params(&ap));
    assert_eq!(px4.len(), 9, "{px4:?}");
    assert_eq!(ap.len(), 9, "{ap:?}");
    // ArduPilot adds its offsets: the sign flips, and the unit is mG.
    let ofs_x = ap.iter().find(|(n, _)| n == "COMPASS_OFS_X").unwrap().1;
    assert!((ofs_x + m.params.bx * 1000.0).abs() < 1e-5, "{ofs_x}");
    for raw in px4_points() {
        let want = m.params.soft(raw);
        let got = px4_apply(&px4, 0, raw);
        let got_ap = ardupilot_apply(&ap, 1, raw.map(|v| v * 1000.0));
        for a in 0..3 {
            assert!((got[a] - want[a]).abs() < 1e-6 * radius_g, "PX4 {got:?} vs {want:?}");
            assert!((got_ap[a] / 1000.0 - want[a]).abs() < 1e-6 * radius_g, "ArduPilot {got_ap:?} vs {want:?}");
        }
    }
    // The C header carries all three matrices.
    let (code, h, _) = run(&["export", res.to_str().unwrap(), "--to", "c-header"]);
    assert_eq!(code, 0);
    for name in ["PLUMB_MAG_S", "PLUMB_MAG_R", "PLUMB_MAG_M", "PLUMB_MAG_BIAS"] {
        assert!(h.contains(name), "{h}");
    }
}

fn simulate(dir: &Path, seed: u64) -> (PathBuf, serde_json::Value) {
    let rec = dir.join(format!("sim{seed}.csv"));
    let truth = dir.join(format!("sim{seed}.truth.json"));
    let (code, _, err) = run(&[
        "simulate",
        "--mag",
        "--seed",
        &seed.to_string(),
        "--out",
        rec.to_str().unwrap(),
        "--truth",
        truth.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    (rec, serde_json::from_str(&std::fs::read_to_string(truth).unwrap()).unwrap())
}

#[test]
fn a_simulated_nine_axis_session_gives_back_its_truth_and_exports_beside_the_other_triads() {
    let dir = tempfile::tempdir().unwrap();
    let (rec, truth) = simulate(dir.path(), 5);
    let out = dir.path().join("r.json");
    let (code, table, err) =
        run(&["calibrate", rec.to_str().unwrap(), "--field", "48uT", "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(table.contains("Magnetometer") && table.contains("Coverage"), "{table}");
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert!(v["accelerometer"].is_object() && v["gyroscope"].is_object());
    let m = &v["magnetometer"];
    assert_eq!(m["aligned"], true);
    assert_eq!(m["field"]["expected_ut"], 48.0);
    let t = &truth["magnetometer"]["params"];
    let radius = m["field"]["radius"].as_f64().unwrap();
    let scale = radius / 48.0;
    for k in ["s_xx", "s_yy", "s_zz", "s_xy", "s_xz", "s_yz", "r_x", "r_y", "r_z", "bx", "by", "bz"] {
        let want = t[k].as_f64().unwrap() * if k.starts_with('s') { scale } else { 1.0 };
        let got = m["params"][k].as_f64().unwrap();
        let sigma = m["sigma"][k].as_f64().unwrap();
        assert!((got - want).abs() < 5.0 * sigma + 1e-4, "{k}: {got} vs {want} (σ {sigma})");
    }
    let inc = m["field"]["inclination_deg"].as_f64().unwrap();
    assert!((inc - 64.0).abs() < 0.3, "inclination {inc}");
    // The calibrated field is in µT scaled to the 48 µT given.
    let res = plumb::io::result_file::ResultFile::read(&out).unwrap();
    let mag = res.magnetometer.unwrap();
    let raw = [mag.params.bx + 30.0, mag.params.by, mag.params.bz + 30.0];
    let n: f64 = mag.apply(raw).iter().map(|x| x * x).sum::<f64>().sqrt();
    assert!(n > 20.0 && n < 80.0, "{n}");
    // PX4's export carries the accelerometer's and the magnetometer's parameters, and says
    // that it drops R.
    let (code, px4, err) = run(&["export", out.to_str().unwrap(), "--to", "px4"]);
    assert_eq!(code, 0, "{err}");
    assert!(px4.contains("CAL_ACC0_XOFF") && px4.contains("CAL_MAG0_XODIAG"), "{px4}");
    assert!(err.contains("R (") && err.contains("dropped"), "{err}");
    // --only mag: the magnetometer alone, aligned by the accelerometer's still moments.
    let (code, out, err) = run(&["calibrate", rec.to_str().unwrap(), "--only", "mag", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(v.get("accelerometer").is_none());
    assert_eq!(v["magnetometer"]["aligned"], true);
}

#[test]
fn a_real_nine_axis_file_reads_its_magnetometer_in_the_headers_unit() {
    let f = data("formats/other_vendor/sensor_data.csv");
    let (code, out, err) = run(&["inspect", f.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("magnetometer: columns 7, 8, 9 in uT"), "{out}");
    let (code, out, err) = run(&["calibrate", f.to_str().unwrap(), "--only", "mag", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let m = &v["magnetometer"];
    assert_eq!(m["input_units"], "ut");
    // Turned over a fifth of the sphere: hard iron only, said so, S not claimed.
    assert_eq!(m["soft_iron"], false);
    assert!(m["sigma"]["s_xx"].is_null());
    assert!(m["warnings"].to_string().contains("hard iron only"), "{}", m["warnings"]);
    let r = m["field"]["radius"].as_f64().unwrap();
    assert!((20.0..70.0).contains(&r), "{r}");
}

#[test]
fn plumb_field_gives_the_models_test_values() {
    // WMM2025_TestValues.txt: 2025.0, 28 km, 89° N, 121° W: F 56214.42 nT, I 88.47°, D −99.77°.
    let (code, out, err) =
        run(&["field", "--latitude", "89", "--longitude=-121", "--height", "28000", "--date", "2025-01-01", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!((v["f_ut"].as_f64().unwrap() - 56.214_42).abs() < 0.002, "{v}");
    assert!((v["inclination_deg"].as_f64().unwrap() - 88.47).abs() < 0.01);
    assert!((v["declination_deg"].as_f64().unwrap() + 99.77).abs() < 0.01);
    let (code, _, err) = run(&["field", "--latitude", "95", "--longitude", "0"]);
    assert_ne!(code, 0);
    assert!(err.contains("latitude"), "{err}");
}

#[test]
fn bad_magnetometer_input_is_refused_with_a_message() {
    let dir = tempfile::tempdir().unwrap();
    // Ten samples.
    let few = dir.path().join("few.csv");
    let text: String = std::iter::once("mx,my,mz\n".to_string())
        .chain(px4_points()[..10].iter().map(|p| format!("{},{},{}\n", p[0], p[1], p[2])))
        .collect();
    std::fs::write(&few, text).unwrap();
    let (code, _, err) = run(&["calibrate", few.to_str().unwrap()]);
    assert_ne!(code, 0);
    assert!(err.contains("10 magnetometer samples") && err.contains("at least 30"), "{err}");
    // A NaN.
    let nan = dir.path().join("nan.csv");
    let mut lines: Vec<String> = px4_points().iter().map(|p| format!("{},{},{}", p[0], p[1], p[2])).collect();
    lines[40] = "0.1,NaN,0.2".into();
    std::fs::write(&nan, format!("mx,my,mz\n{}\n", lines.join("\n"))).unwrap();
    let (code, _, err) = run(&["calibrate", nan.to_str().unwrap()]);
    assert_ne!(code, 0);
    assert!(err.contains("nan.csv") && (err.contains("NaN") || err.contains("not a finite")), "{err}");
    // A zero field given.
    let (code, _, err) = run(&["calibrate", data("px4_mag/mag.csv").to_str().unwrap(), "--field", "0uT"]);
    assert_ne!(code, 0);
    assert!(err.contains("--field") && err.contains("positive"), "{err}");
    // A "magnetometer" z column that is really a temperature.
    let temp = dir.path().join("temp.csv");
    let rows: Vec<String> =
        px4_points().iter().enumerate().map(|(i, p)| format!("{},{},{}", p[0], p[1], 24.0 + i as f64 * 1e-5)).collect();
    std::fs::write(&temp, format!("mx,my,mz\n{}\n", rows.join("\n"))).unwrap();
    let (code, _, err) = run(&["calibrate", temp.to_str().unwrap()]);
    assert_ne!(code, 0);
    assert!(err.contains("z column hardly changes"), "{err}");
    // An unknown unit.
    let (code, _, err) = run(&["calibrate", data("px4_mag/mag.csv").to_str().unwrap(), "--mag-units", "furlong"]);
    assert_ne!(code, 0);
    assert!(err.contains("furlong"), "{err}");
}

#[test]
fn a_magnetometer_alone_is_read_as_it_is_and_said_so() {
    let px4 = data("px4_mag/mag.csv");
    let (code, out, err) = run(&["inspect", px4.to_str().unwrap(), "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(v["accelerometer"].is_null(), "{v}");
    assert!(v["rate_evidence"].as_str().unwrap().contains("numbered"), "{}", v["rate_evidence"]);
    assert_eq!(v["magnetometer"]["units"], "unstated");
    assert_eq!(v["columns"][0]["role"], "magnetometer x");
    // Its columns named by the flag are the same columns, not a second role for them.
    let (code, out, err) = run(&["inspect", px4.to_str().unwrap(), "--mag-cols", "0,1,2", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["columns"][2]["evidence"], "flag");
    // Its report is the magnetometer's; commands that need an accelerometer say what the file is.
    let dir = tempfile::tempdir().unwrap();
    let res = dir.path().join("m.json");
    assert_eq!(run(&["calibrate", px4.to_str().unwrap(), "--out", res.to_str().unwrap()]).0, 0);
    let html = dir.path().join("r.html");
    let (code, _, err) = run(&["report", res.to_str().unwrap(), "--out", html.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let page = std::fs::read_to_string(&html).unwrap();
    assert!(page.contains("<h2>Magnetometer</h2>") && page.contains("s_xx") && page.contains("gaps"), "{page}");
    assert!(page.contains("not used (a magnetometer alone)"));
    let (code, _, err) = run(&["export", res.to_str().unwrap(), "--to", "imutk"]);
    assert_ne!(code, 0);
    assert!(err.contains("a magnetometer alone exports to px4"), "{err}");
}

#[test]
fn report_and_compare_cover_the_magnetometer() {
    let dir = tempfile::tempdir().unwrap();
    let mut results = Vec::new();
    for seed in [11, 12, 13, 14] {
        let (rec, _) = simulate(dir.path(), seed);
        let res = dir.path().join(format!("r{seed}.json"));
        let (code, _, err) =
            run(&["calibrate", rec.to_str().unwrap(), "--field", "48uT", "--out", res.to_str().unwrap()]);
        assert_eq!(code, 0, "{err}");
        results.push(res.to_str().unwrap().to_string());
    }
    let html = dir.path().join("r.html");
    assert_eq!(run(&["report", &results[0], "--out", html.to_str().unwrap()]).0, 0);
    let page = std::fs::read_to_string(&html).unwrap();
    assert!(page.contains("<h2>Gyroscope</h2>") && page.contains("<h2>Magnetometer</h2>"), "{page}");
    assert!(page.contains("48.000 µT (given (--field 48uT))") && page.contains("Dip (inclination)"), "{page}");
    let (code, out, err) =
        run(&["compare", "--group", "a", &results[0], &results[1], "--group", "b", &results[2], &results[3]]);
    assert_eq!(code, 0, "{err}");
    for row in ["mag s_xx", "mag r_x", "mag bx"] {
        assert!(out.contains(row), "{row}: {out}");
    }
    assert!(out.contains("mrad") && out.contains("µT"), "{out}");
    // A group with a magnetometer-less result leaves the magnetometer's rows out, and says so.
    let plain = dir.path().join("plain.json");
    let (rec, _) = simulate(dir.path(), 15);
    assert_eq!(run(&["calibrate", rec.to_str().unwrap(), "--no-mag", "--out", plain.to_str().unwrap()]).0, 0);
    let (code, out, err) = run(&[
        "compare",
        "--group",
        "a",
        &results[0],
        &results[1],
        "--group",
        "b",
        &results[2],
        plain.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(!out.contains("mag bx") && err.contains("only some results"), "{out}\n{err}");
}

#[test]
fn a_pose_far_from_the_expected_field_is_named_and_the_only_flag_is_checked() {
    let dir = tempfile::tempdir().unwrap();
    let (rec, _) = simulate(dir.path(), 3);
    let r = rec.to_str().unwrap();
    // The simulator's field is 48 µT: against 60 µT every pose is 20 % low, as measured
    // (the output scaled to F would agree with 60 by construction) — said once, for the
    // session (the sensor's scale, or steel near it all), not for each pose.
    let (code, out, err) = run(&["calibrate", r, "--field", "60uT", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let w = v["magnetometer"]["warnings"].to_string();
    assert_eq!(w.matches("% lower than the expected 60.0 µT").count(), 1, "{w}");
    assert!(!w.contains("pose 1:"), "{w}");
    let (code, out, _) = run(&["calibrate", r, "--field", "48uT", "--json"]);
    assert_eq!(code, 0);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(!v["magnetometer"]["warnings"].to_string().contains("than expected"));
    // --only: the gyroscope needs the accelerometer; acc alone leaves the others out.
    let (code, _, err) = run(&["calibrate", r, "--only", "gyro"]);
    assert_ne!(code, 0);
    assert!(err.contains("--only acc,gyro"), "{err}");
    let (code, out, err) = run(&["calibrate", r, "--only", "acc", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(v.get("gyroscope").is_none() && v.get("magnetometer").is_none());
    // A 9-axis file whose accelerometer gives no calibration points to its magnetometer.
    let (code, _, err) = run(&["calibrate", data("formats/other_vendor/sensor_data.csv").to_str().unwrap()]);
    assert_ne!(code, 0);
    assert!(err.contains("--only mag"), "{err}");
}

#[test]
fn a_magnetometer_file_of_its_own_is_matched_by_time_or_refused() {
    let dir = tempfile::tempdir().unwrap();
    let (rec, _) = simulate(dir.path(), 4);
    let text = std::fs::read_to_string(&rec).unwrap();
    let rows: Vec<Vec<&str>> =
        text.lines().filter(|l| !l.starts_with('#')).skip(1).map(|l| l.split(',').collect()).collect();
    let acc = dir.path().join("acc.csv");
    let mag = dir.path().join("mag.txt");
    let short = dir.path().join("short.csv");
    std::fs::write(&acc, rows.iter().map(|r| format!("{},{},{},{}\n", r[0], r[1], r[2], r[3])).collect::<String>())
        .unwrap();
    std::fs::write(&mag, rows.iter().map(|r| format!("{} {} {} {}\n", r[0], r[7], r[8], r[9])).collect::<String>())
        .unwrap();
    let short_rows: String = rows[..500].iter().map(|r| format!("{},{},{}\n", r[7], r[8], r[9])).collect();
    std::fs::write(&short, format!("mx,my,mz\n{short_rows}")).unwrap();
    let (code, out, err) =
        run(&["inspect", acc.to_str().unwrap(), "--mag", mag.to_str().unwrap(), "--units", "mps2", "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    // Its unit is the magnetometer's (unstated here), not the counts its columns were read as.
    assert_eq!(v["magnetometer"]["units"], "unstated", "{}", v["magnetometer"]);
    assert!(v["magnetometer"]["evidence"].as_str().unwrap().contains("--mag"));
    // The guess of its columns is said of the magnetometer, not of an accelerometer.
    let (_, table, _) = run(&["inspect", acc.to_str().unwrap(), "--mag", mag.to_str().unwrap(), "--units", "mps2"]);
    assert!(
        table
            .contains("mag.txt: no header; reading column 0 as time and columns 1, 2, 3 as the magnetometer's x, y, z"),
        "{table}"
    );
    assert!(
        !table.contains("1, 2, 3 as the magnetometer's x, y, z (counted from 0, as --time-col/--acc-cols"),
        "{table}"
    );
    let (code, _, err) =
        run(&["calibrate", acc.to_str().unwrap(), "--mag", short.to_str().unwrap(), "--units", "mps2"]);
    assert_ne!(code, 0);
    assert!(err.contains("no time column and 500 samples"), "{err}");
}

#[test]
fn apply_corrects_the_magnetometer_alone_and_beside_the_other_triads() {
    let dir = tempfile::tempdir().unwrap();
    // PX4's log alone: each calibrated sample has the fitted radius's magnitude (µT, no F).
    let px4 = data("px4_mag/mag.csv");
    let res = dir.path().join("px4.json");
    assert_eq!(run(&["calibrate", px4.to_str().unwrap(), "--out", res.to_str().unwrap()]).0, 0);
    let out = dir.path().join("px4.cal.csv");
    let (code, said, err) =
        run(&["apply", res.to_str().unwrap(), px4.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(said.contains("Wrote 231 calibrated field samples"), "{said}");
    assert!(err.is_empty(), "{err}");
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&res).unwrap()).unwrap();
    let radius_ut = v["magnetometer"]["field"]["radius_ut"].as_f64().unwrap();
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.starts_with("# plumb apply") && text.contains("calibrated magnetic field in µT"), "{text}");
    let norms: Vec<f64> = text.lines().skip(2).map(|l| l.split(',').nth(4).unwrap().parse().unwrap()).collect();
    assert_eq!(norms.len(), 231);
    let rms = (norms.iter().map(|n| (n / radius_ut - 1.0).powi(2)).sum::<f64>() / 231.0).sqrt();
    let fit = v["magnetometer"]["rms_percent"].as_f64().unwrap() / 100.0;
    assert!((rms - fit).abs() < 0.2 * fit, "applied RMS {rms} against the fit's {fit}");
    // A 9-axis session: the field columns beside the others, scaled to the expected 48 µT.
    let (rec, _) = simulate(dir.path(), 4);
    let res = dir.path().join("nine.json");
    let r = rec.to_str().unwrap();
    assert_eq!(run(&["calibrate", r, "--field", "48uT", "--out", res.to_str().unwrap()]).0, 0);
    let out = dir.path().join("nine.cal.csv");
    let (code, _, err) = run(&["apply", res.to_str().unwrap(), r, "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(&out).unwrap();
    assert_eq!(text.lines().nth(1), Some("t,fx,fy,fz,norm,wx,wy,wz,mx,my,mz,mnorm"));
    let m: Vec<f64> = text.lines().skip(2).map(|l| l.split(',').nth(11).unwrap().parse().unwrap()).collect();
    let mean = m.iter().sum::<f64>() / m.len() as f64;
    assert!((mean / 48.0 - 1.0).abs() < 0.005, "mean |m| {mean} µT");
    // Read with --no-mag, the file has no field: said, and the rest is corrected.
    let (code, _, err) = run(&["apply", res.to_str().unwrap(), r, "--no-mag", "--out", out.to_str().unwrap()]);
    assert_eq!(code, 0);
    assert!(err.contains("the calibration has a magnetometer but") && err.contains("has none"), "{err}");
}
