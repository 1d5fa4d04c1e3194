//! Poses of known orientation (a robot's program, a fixture's faces): the vector estimator
//! recovers the mount rotation within its σ, pins the biases down at least as well as the
//! norm estimator on the same poses, agrees with the six-position closed form; a wrong list
//! is refused or its poses named, never fitted silently; the command line writes it all.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use plumb::calib::known::{Estimator, KnownOptions, fit_known};
use plumb::calib::orientations::{Match, PoseList};
use plumb::calib::pipeline::{CalibrateOptions, calibrate_recording_known};
use plumb::calib::simulate::{Script, SimConfig, random_gyro_truth, random_truth, simulate_imu_session_at};
use plumb::calib::vector::rotation;

const G: f64 = 9.80665;

fn session(list: &PoseList, seed: u64, mount_mrad: [f64; 3], config: SimConfig) -> plumb::calib::recording::Recording {
    let q = rotation(mount_mrad[0] * 1e-3, mount_mrad[1] * 1e-3, mount_mrad[2] * 1e-3);
    let turn = |u: [f64; 3]| -> [f64; 3] { (q * nalgebra::Vector3::from(u)).into() };
    let dirs: Vec<[f64; 3]> = list.ups.iter().map(|u| turn(*u)).collect();
    simulate_imu_session_at(
        // A robot or a fixture holds its poses still: no hand tremor.
        SimConfig { seed, tremor_deg: 0.0, ..config },
        random_truth(seed),
        random_gyro_truth(seed),
        &dirs,
        turn([0.0, 0.0, 1.0]),
        Script::default(),
        None,
    )
}

fn options(list: PoseList) -> KnownOptions {
    KnownOptions { list, how: Match::Order, estimator: Estimator::Both, residual: Default::default() }
}

/// 30 robot poses with the fixture mounted at a known rotation, 24 seeds: the vector
/// estimator's roll, pitch and yaw within 3σ of the truth for ≥ 90 % of seeds, and its σ of
/// each bias no larger than the norm estimator's on the same poses.
#[test]
fn the_vector_estimator_recovers_the_mount_and_pins_the_biases() {
    let list = PoseList::built_in("robot30").unwrap();
    let mount = [12.3, -8.1, 30.5];
    let (mut within, mut n) = (0, 0);
    for seed in 0..24 {
        let rec = session(&list, seed, mount, SimConfig::default());
        let (cal, k) =
            calibrate_recording_known(&rec, G, &CalibrateOptions::default(), &options(list.clone()), &|_| {})
                .unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        assert_eq!(cal.intervals.len(), 31, "seed {seed}: the still start and 30 poses");
        let v = k.vector.as_ref().unwrap();
        n += 1;
        if (0..3).all(|i| (v.mount[i] * 1e3 - mount[i]).abs() <= 3.0 * v.sigma[9 + i] * 1e3) {
            within += 1;
        }
        let norm = k.norm.as_ref().unwrap();
        for i in 6..9 {
            assert!(
                v.sigma[i] <= norm.sigma[i],
                "seed {seed}: σ of param {i}: vector {} norm {}",
                v.sigma[i],
                norm.sigma[i]
            );
        }
        // The result holds the vector estimate.
        assert_eq!(cal.fit.params, v.params);
    }
    assert!(within * 10 >= n * 9, "{within} of {n} seeds within 3σ");
}

/// A six-position session, nearly noise-free, the fixture square on the sensor: the
/// closed form per axis agrees with the vector fit, and the norm estimate is none (6 < 9).
#[test]
fn the_six_position_closed_form_agrees_with_the_fit() {
    let list = PoseList::built_in("6").unwrap();
    let config = SimConfig { noise_ug_per_rt_hz: 2.0, tremor_deg: 0.0, ..Default::default() };
    let rec = session(&list, 3, [0.0; 3], config);
    let (_, k) = calibrate_recording_known(&rec, G, &CalibrateOptions::default(), &options(list), &|_| {}).unwrap();
    let v = k.vector.as_ref().unwrap().params.to_array();
    let (scale, bias) = k.closed_form.unwrap();
    for i in 0..3 {
        assert!((scale[i] - v[i]).abs() < 2e-6, "scale {i}: {} vs {}", scale[i], v[i]);
        assert!((bias[i] - v[6 + i]).abs() < 2e-5, "bias {i}: {} vs {}", bias[i], v[6 + i]);
    }
    assert!(k.norm.as_ref().unwrap_err().contains("need at least 9"), "{:?}", k.norm);
}

/// A list with two poses swapped names them; a list of another fixture is refused; a
/// list of another length is refused in order.
#[test]
fn a_wrong_list_is_refused_or_named() {
    let list = PoseList::built_in("robot30").unwrap();
    let rec = session(&list, 2, [3.0, 1.0, -2.0], SimConfig::default());
    let detect = CalibrateOptions::default();
    let mut swapped = list.clone();
    swapped.ups.swap(6, 7);
    swapped.labels.swap(6, 7);
    let (cal, k) = calibrate_recording_known(&rec, G, &detect, &options(swapped), &|_| {}).unwrap();
    let said = k.warnings.join("\n");
    assert!(said.contains("pose 8 looks like the list's pose 8"), "{said}");
    assert!(said.contains("pose 9 looks like the list's pose 7"), "{said}");
    assert!(cal.fit.warnings.iter().any(|w| w.contains("looks like")), "the result's warnings say it too");
    // Another fixture's list: more than a third of the poses off, refused.
    let mut shuffled = list.clone();
    shuffled.ups.rotate_left(5);
    let e = calibrate_recording_known(&rec, G, &detect, &options(shuffled), &|_| {}).unwrap_err().to_string();
    assert!(e.contains("does not fit these poses"), "{e}");
    let e = calibrate_recording_known(&rec, G, &detect, &options(PoseList::built_in("24").unwrap()), &|_| {})
        .unwrap_err()
        .to_string();
    assert!(e.contains("31 poses were found, the list 24 has 24"), "{e}");
    // By nearest direction, a cube's list on robot poses is ambiguous or off: refused.
    let nearest = KnownOptions { how: Match::Nearest, ..options(PoseList::built_in("18").unwrap()) };
    assert!(fit_known(&cal.intervals.iter().map(|i| i.mean).collect::<Vec<_>>(), G, &nearest).is_err());
}

/// The command line: simulate a fixture session with its mount in the truth, calibrate it
/// against the list, and the result file's sections.
#[test]
fn the_command_line_writes_the_mount_and_both_estimates() {
    let dir = tempfile::tempdir().unwrap();
    let plumb = || {
        let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_plumb"));
        c.env("PLUMB_HOME", dir.path().join("home"));
        c
    };
    let rec = dir.path().join("cube.csv");
    let truth = dir.path().join("truth.json");
    let o = plumb()
        .args(["simulate", "--orientations", "18", "--mount=4,-2,7", "--seed", "9", "--out"])
        .arg(&rec)
        .arg("--truth")
        .arg(&truth)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let t: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&truth).unwrap()).unwrap();
    assert_eq!(t["mount"]["yaw"], 7.0);
    let out = dir.path().join("r.json");
    let o = plumb()
        .arg("calibrate")
        .arg(&rec)
        .args(["--orientations", "18", "--match", "nearest", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(text.contains("Mount Q (fixture → sensor") && text.contains("matched by nearest direction"), "{text}");
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(r["estimator"], "vector");
    for (axis, truth) in [("roll", 4.0), ("pitch", -2.0), ("yaw", 7.0)] {
        let (v, s) = (r["mount"][axis].as_f64().unwrap(), r["mount"]["sigma"][axis].as_f64().unwrap());
        assert!((v - truth).abs() < 5.0 * s, "{axis}: {v} ± {s} against {truth}");
    }
    assert_eq!(r["mount"]["matrix"].as_array().unwrap().len(), 3);
    assert_eq!(r["accelerometer"]["params"], r["estimates"]["vector"]["params"]);
    assert!(r["estimates"]["norm"]["params"]["sx"].is_f64());
    assert_eq!(r["orientations"]["list"], "18");
    assert_eq!(r["orientations"]["match"], "nearest");
    let poses = r["orientations"]["poses"].as_array().unwrap();
    assert_eq!(poses.len(), 19, "the still start and 18 poses");
    assert!(poses[0]["listed"].is_null() && poses[1]["residual_mg"].is_f64());
    // Exports carry the estimate the result keeps (the vector one).
    let csv = plumb().arg("export").arg(&out).args(["--to", "csv"]).output().unwrap();
    let text = String::from_utf8_lossy(&csv.stdout);
    let first: f64 = text.lines().nth(1).unwrap().split(',').next().unwrap().parse().unwrap();
    assert_eq!(first, r["estimates"]["vector"]["params"]["sx"].as_f64().unwrap());
    assert_ne!(first, r["estimates"]["norm"]["params"]["sx"].as_f64().unwrap());
    // The report and the certificate say how the result was reached, with the mount.
    let html = dir.path().join("r.html");
    assert!(plumb().arg("report").arg(&out).arg("--out").arg(&html).status().unwrap().success());
    let page = std::fs::read_to_string(&html).unwrap();
    assert!(page.contains("Known orientations") && page.contains("Mount Q"), "the report has the list's section");
    let lab = dir.path().join("lab.toml");
    std::fs::write(&lab, "name = \"Test Lab\"\n").unwrap();
    let pdf = dir.path().join("c.pdf");
    let o = plumb()
        .arg("certificate")
        .arg(&out)
        .arg("--lab")
        .arg(&lab)
        .args(["--customer", "C", "--out"])
        .arg(&pdf)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let d = lopdf::Document::load(&pdf).unwrap();
    let text = d
        .extract_text(&d.get_pages().keys().copied().collect::<Vec<_>>())
        .unwrap()
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ");
    let (roll, sigma) = (r["mount"]["roll"].as_f64().unwrap(), r["mount"]["sigma"]["roll"].as_f64().unwrap());
    let (v, u) = plumb::io::certificate::with_uncertainty(roll, 2.0 * sigma);
    assert!(
        text.contains("vector (f = g·Q u at every pose") && text.contains(&format!("roll {v} ± {u} mrad")),
        "{text}"
    );
    // A list that is not one: a clear message, exit 2.
    let o = plumb().arg("calibrate").arg(&rec).args(["--orientations", "nine"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("neither a built-in set (6, 12, 18, 24, robot30) nor a file"));
}

/// The paper's comparison of procedures becomes one of estimators too: `plumb compare --by
/// estimator` puts each result's norm and vector estimates of the same poses in two groups;
/// `--by procedure` groups by the recorded procedure.
#[test]
fn compare_groups_by_estimator_and_by_procedure() {
    let dir = tempfile::tempdir().unwrap();
    let plumb = || {
        let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_plumb"));
        c.env("PLUMB_HOME", dir.path().join("home"));
        c
    };
    let mut results = Vec::new();
    for seed in 1..=4 {
        let rec = dir.path().join(format!("r{seed}.csv"));
        let out = dir.path().join(format!("r{seed}.json"));
        assert!(
            plumb()
                .args(["simulate", "--orientations", "robot30", "--mount=2,1,3", "--seed", &seed.to_string()])
                .args(["--params", "1.01,0.99,1.003,0.002,-0.003,0.001,0.05,-0.02,0.1", "--out"])
                .arg(&rec)
                .status()
                .unwrap()
                .success()
        );
        let procedure = if seed % 2 == 0 { "robot" } else { "fixture" };
        let o = plumb()
            .arg("calibrate")
            .arg(&rec)
            .args(["--orientations", "robot30", "--device", "sim", "--procedure", procedure, "--out"])
            .arg(&out)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        results.push(out);
    }
    let o = plumb().args(["compare", "--by", "estimator", "--json"]).args(&results).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["groups"]["norm"]["n"], 4);
    assert_eq!(v["groups"]["vector"]["n"], 4);
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&results[0]).unwrap()).unwrap();
    let (n, vec) = (
        v["groups"]["norm"]["params"]["bx"]["mean"].as_f64().unwrap(),
        v["groups"]["vector"]["params"]["bx"]["mean"].as_f64().unwrap(),
    );
    assert!(n != vec, "the two groups hold different estimates");
    assert!(r["estimates"]["norm"]["params"]["bx"].is_f64());
    let o = plumb().args(["compare", "--by", "procedure", "--json"]).args(&results).output().unwrap();
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!((v["groups"]["robot"]["n"].as_u64(), v["groups"]["fixture"]["n"].as_u64()), (Some(2), Some(2)));
    // One group only: said, exit 2.
    let o = plumb().args(["compare", "--by", "procedure"]).arg(&results[0]).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("comparing needs two"));
}

/// A wizard session's poses matched by their targets or their order (`listed_outcome`): a
/// robot that skipped a pose shifts the rest and the vector estimate is refused; two poses
/// swapped are named.
#[test]
fn a_wizard_list_out_of_step_is_named_or_refused() {
    use plumb::calib::known::listed_outcome;
    let list = PoseList::built_in("robot30").unwrap();
    let truth = random_truth(5);
    let mut rng = <rand::rngs::StdRng as rand::SeedableRng>::seed_from_u64(5);
    let means = plumb::calib::simulate::pose_means(&truth, &list.ups, G, 0.01, 300, &mut rng);
    let norm = plumb::calib::fit::fit(&means, G, &Default::default()).unwrap();
    let in_order: Vec<Option<usize>> = (0..30).map(Some).collect();
    let k = listed_outcome(&norm, &means, in_order.clone(), &list, G).unwrap();
    assert!(k.warnings.is_empty(), "{:?}", k.warnings);
    let mut swapped = in_order.clone();
    swapped.swap(6, 7);
    let k = listed_outcome(&norm, &means, swapped, &list, G).unwrap();
    let said = k.warnings.join("\n");
    assert!(
        said.contains("pose 7 looks like the list's pose 7") && said.contains("pose 8 looks like the list's pose 8"),
        "{said}"
    );
    // Pose 10 skipped: every later pose is matched one too early.
    let shifted: Vec<Option<usize>> = (0..30).map(|k| Some(if k < 10 { k } else { (k + 1) % 30 })).collect();
    let e = listed_outcome(&norm, &means, shifted, &list, G).unwrap_err();
    assert!(e.contains("does not fit these poses"), "{e}");
}
