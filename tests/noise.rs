//! `plumb noise` end to end: a simulated still IMU of known noise densities, Kalibr's
//! imu.yaml, the real Xsens start, and the bad cases.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::path::PathBuf;
use std::process::Command;

fn plumb() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_plumb"));
    c.env("PLUMB_HOME", concat!(env!("CARGO_TARGET_TMPDIR"), "/plumb-home"));
    c
}

fn data(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data").join(rel)
}

/// A still IMU on the table for 10 min at 200 Hz with the given densities.
fn still(dir: &std::path::Path, seed: u64, acc_ug: f64, gyro_dps: f64) -> PathBuf {
    let f = dir.join(format!("still{seed}.csv"));
    let s = |v: f64| v.to_string();
    let out = plumb()
        .args(["simulate", "--poses", "1", "--initial-still", "600", "--pose-seconds", "0", "--rate", "200"])
        .args([
            "--seed",
            &seed.to_string(),
            "--noise",
            &s(acc_ug),
            "--gyro-noise",
            &s(gyro_dps),
            "--gyro-bias-walk",
            "0",
        ])
        .arg("--out")
        .arg(&f)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    f
}

#[test]
fn simulated_densities_are_recovered_in_si_units() {
    let dir = tempfile::tempdir().unwrap();
    for (seed, acc_ug, gyro_dps) in [(1, 80.0, 0.007), (2, 150.0, 0.02), (3, 40.0, 0.004)] {
        let f = still(dir.path(), seed, acc_ug, gyro_dps);
        let out = plumb().arg("noise").arg(&f).arg("--json").output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(v["rate_hz"].as_f64().unwrap(), 200.0);
        for axis in ["x", "y", "z"] {
            let n_acc = v["accelerometer"]["axes"][axis]["N"].as_f64().expect("acc N seen");
            let want = acc_ug * 1e-6 * 9.80665;
            assert!((n_acc / want - 1.0).abs() < 0.05, "seed {seed} acc {axis}: N {n_acc} vs {want} m/s²/√Hz");
            // The per-sample σ beside it: the simulator's own σ = D·√f_s.
            let d = v["accelerometer"]["axes"][axis]["N_discrete"].as_f64().unwrap();
            assert!((d - n_acc * 200f64.sqrt()).abs() < 1e-12 && (d / (want * 200f64.sqrt()) - 1.0).abs() < 0.05);
            let n_gyro = v["gyroscope"]["axes"][axis]["N"].as_f64().expect("gyro N seen");
            let want = gyro_dps.to_radians();
            assert!((n_gyro / want - 1.0).abs() < 0.05, "seed {seed} gyro {axis}: N {n_gyro} vs {want} rad/s/√Hz");
            // Ten minutes of white noise show no random walk and no minimum: null, not made up.
            assert!(v["gyroscope"]["axes"][axis]["K"].is_null() && v["accelerometer"]["axes"][axis]["B"].is_null());
            let tau = v["gyroscope"]["axes"][axis]["tau"].as_array().unwrap();
            assert!(tau.len() > 30 && (tau.last().unwrap().as_f64().unwrap() - 60.0).abs() < 5.0);
        }
    }
}

#[test]
fn kalibr_yaml_never_writes_zero_and_says_what_is_a_bound() {
    let dir = tempfile::tempdir().unwrap();
    let f = still(dir.path(), 4, 100.0, 0.01);
    let yaml = dir.path().join("imu.yaml");
    let csv = dir.path().join("curve.csv");
    let out = plumb()
        .arg("noise")
        .arg(&f)
        .arg("--kalibr")
        .arg(&yaml)
        .arg("--csv")
        .arg(&csv)
        .args(["--rostopic", "/mti/imu"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("upper bound"), "{stdout}");
    let text = std::fs::read_to_string(&yaml).unwrap();
    let value = |key: &str| -> f64 {
        text.lines()
            .find_map(|l| l.strip_prefix(&format!("{key}: ")))
            .and_then(|v| v.parse().ok())
            .unwrap_or_else(|| panic!("{key} in {text}"))
    };
    assert!((value("accelerometer_noise_density") / 9.80665e-4 - 1.0).abs() < 0.06, "{text}");
    assert!((value("gyroscope_noise_density") / 0.01f64.to_radians() - 1.0).abs() < 0.06, "{text}");
    for key in ["accelerometer_random_walk", "gyroscope_random_walk"] {
        assert!(value(key) > 0.0, "{key} must not be 0: {text}");
        assert!(text.contains(&format!("# {key}: NOT SEEN")), "{text}");
    }
    assert!(text.contains("rostopic: /mti/imu") && text.contains("update_rate: 200.000"), "{text}");
    let curve = std::fs::read_to_string(&csv).unwrap();
    assert!(curve.starts_with("sensor,axis,tau_s,adev,lo,hi\n") && curve.contains("gyroscope,z,"), "{}", &curve[..200]);
}

/// The Xsens recording's still start is 50 s: under the 60 s white noise needs, so N is not
/// given, nothing else is seen, and the command refuses (exit 3) instead of printing a
/// density read off too few clusters.
#[test]
fn xsens_still_start_is_too_short_for_white_noise() {
    let out = plumb()
        .arg("noise")
        .arg(data("imu_tk_xsens/xsens_acc.mat"))
        .arg("--gyro")
        .arg(data("imu_tk_xsens/xsens_gyro.mat"))
        .args(["--counts-per-g", "4060", "--gyro-units", "raw", "--between", "0,50", "--json"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{err}");
    assert!(err.contains("too short") && err.contains("60 s"), "{err}");
    assert!(out.stdout.is_empty());
}

#[test]
fn too_short_unknown_units_and_a_missing_gyro_are_clear() {
    let dir = tempfile::tempdir().unwrap();
    let short = dir.path().join("short.csv");
    std::fs::write(&short, "t,ax,ay,az\n0,0,0,9.8\n0.01,0,0,9.81\n0.02,0,0,9.79\n").unwrap();
    let out = plumb().arg("noise").arg(&short).output().unwrap();
    assert_eq!(out.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&out.stderr).contains("too short"), "{}", String::from_utf8_lossy(&out.stderr));
    // Kalibr needs a gyroscope.
    let f = still(dir.path(), 5, 100.0, 0.01);
    let acc_only = dir.path().join("acc.csv");
    let text = std::fs::read_to_string(&f).unwrap();
    let cut: String = text.lines().skip(1).map(|l| l.split(',').take(4).collect::<Vec<_>>().join(",") + "\n").collect();
    std::fs::write(&acc_only, cut).unwrap();
    let out = plumb().arg("noise").arg(&acc_only).arg("--kalibr").arg(dir.path().join("k.yaml")).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("needs both"), "{}", String::from_utf8_lossy(&out.stderr));
    // A gyroscope whose file does not state its units.
    let unstated = dir.path().join("unstated.csv");
    std::fs::write(&unstated, text.lines().skip(1).collect::<Vec<_>>().join("\n")).unwrap();
    let out = plumb().arg("noise").arg(&unstated).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--gyro-units"), "{}", String::from_utf8_lossy(&out.stderr));
}

/// A still simulated IMU of `hours` with the given slow errors, as columns per sensor and
/// axis (m/s², rad/s).
fn still_columns(config: plumb::calib::simulate::SimConfig, hours: f64) -> [[Vec<f64>; 3]; 2] {
    let rec = common::noise_fixture::still_recording(config, hours);
    let gyro = rec.gyro.as_ref().unwrap();
    [
        std::array::from_fn(|i| rec.acc.iter().map(|v| v[i]).collect()),
        std::array::from_fn(|i| gyro.iter().map(|v| v[i]).collect()),
    ]
}

#[test]
fn over_seeded_runs_the_true_n_and_k_lie_within_their_intervals() {
    use plumb::calib::allan;
    use plumb::calib::simulate::SimConfig;
    let ug = 1e-6 * 9.80665;
    let (mut inside, mut total) = (0, 0);
    for seed in 1..=4 {
        let config = SimConfig {
            seed,
            rate_hz: 10.0,
            noise_ug_per_rt_hz: 100.0,
            bias_walk_ug_per_rt_s: 4.0,
            gyro_noise_dps_per_rt_hz: 0.01,
            gyro_bias_walk_dps_per_rt_s: 2e-4,
            ..Default::default()
        };
        let truth = [(100.0 * ug, 4.0 * ug), (0.01f64.to_radians(), 2e-4f64.to_radians())];
        for (sensor, axes) in still_columns(config, 4.0).iter().enumerate() {
            for (axis, y) in axes.iter().enumerate() {
                let a = allan::axis(y, 10.0, &allan::log_sizes(y.len(), 10));
                let (n, k) = truth[sensor];
                let [nlo, nhi] = a.n_interval.expect("white noise seen");
                let [klo, khi] =
                    a.k_interval.unwrap_or_else(|| panic!("seed {seed} sensor {sensor} axis {axis}: no K in {a:?}"));
                assert!(nlo < a.n.unwrap() && a.n.unwrap() < nhi && klo < a.k.unwrap() && a.k.unwrap() < khi);
                inside += usize::from((nlo..=nhi).contains(&n)) + usize::from((klo..=khi).contains(&k));
                total += 2;
                // The estimates themselves are close.
                assert!(
                    (a.n.unwrap() / n - 1.0).abs() < 0.05,
                    "seed {seed} {sensor}/{axis}: N {} vs {n}",
                    a.n.unwrap()
                );
                assert!((a.k.unwrap() / k - 1.0).abs() < 0.6, "seed {seed} {sensor}/{axis}: K {} vs {k}", a.k.unwrap());
            }
        }
    }
    // About 95 % intervals: at most a few misses in 48.
    assert!(inside as f64 >= 0.9 * total as f64, "{inside} of {total} within their intervals");
}

#[test]
fn simulated_bias_instability_shows_as_the_flicker_floor() {
    use plumb::calib::allan;
    let ug = 1e-6 * 9.80665;
    let config = common::noise_fixture::slow_errors(5);
    let truth = [60.0 * ug, 10f64.to_radians() / 3600.0];
    let mut seen = 0;
    for (sensor, axes) in still_columns(config, 6.0).iter().enumerate() {
        for y in axes {
            let a = allan::axis(y, 10.0, &allan::log_sizes(y.len(), 10));
            // One recording's long-τ points scatter (a few clusters): an axis may not turn up.
            let Some(b) = a.b else { continue };
            seen += 1;
            // The minimum of white + flicker + walk lies a little above the flicker floor alone.
            assert!((0.85..1.45).contains(&(b / truth[sensor])), "sensor {sensor}: B {b} vs {}", truth[sensor]);
        }
    }
    assert!(seen >= 5, "B seen on {seen} of 6 axes");
}

#[test]
fn a_recording_read_block_by_block_gives_the_numbers_of_one_read_whole() {
    let dir = tempfile::tempdir().unwrap();
    let f = still(dir.path(), 6, 120.0, 0.008);
    let run = |stream: bool, extra: &[&str]| {
        let out = plumb()
            .env("PLUMB_NOISE_STREAM", if stream { "1" } else { "0" })
            .arg("noise")
            .arg(&f)
            .args(extra)
            .arg("--json")
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()
    };
    for extra in [&[][..], &["--tau", "0.005,0.1,1,10,30"][..]] {
        let (a, b) = (run(true, extra), run(false, extra));
        assert_eq!(a["rate_hz"], b["rate_hz"]);
        for sensor in ["accelerometer", "gyroscope"] {
            for axis in ["x", "y", "z"] {
                let (sa, sb) = (&a[sensor]["axes"][axis], &b[sensor]["axes"][axis]);
                let (na, nb) = (sa["N"].as_f64().unwrap(), sb["N"].as_f64().unwrap());
                assert!((na / nb - 1.0).abs() < 1e-9, "{sensor} {axis} {extra:?}: N {na} vs {nb}");
                let (ta, tb) = (sa["tau"].as_array().unwrap(), sb["tau"].as_array().unwrap());
                // The longest τ comes from the line count when streamed (two more lines: the header).
                let common = ta.len().min(tb.len());
                assert!(common + 1 >= tb.len() && common > 3, "{ta:?} vs {tb:?}");
                for i in 0..common {
                    assert_eq!(ta[i], tb[i], "{sensor} {axis} τ #{i}");
                    let (x, y) = (sa["adev"][i].as_f64().unwrap(), sb["adev"][i].as_f64().unwrap());
                    assert!((x / y - 1.0).abs() < 1e-9, "{sensor} {axis} adev #{i}: {x} vs {y}");
                }
            }
        }
    }
    // The same errors, with the same line and column.
    let text = std::fs::read_to_string(&f).unwrap();
    let mut lines: Vec<&str> = text.lines().collect();
    lines[5000] = "1.0,2.0,x3,4.0,0,0,0";
    let broken = dir.path().join("broken.csv");
    std::fs::write(&broken, lines.join("\n")).unwrap();
    let errs: Vec<String> = ["1", "0"]
        .iter()
        .map(|s| {
            let out = plumb().env("PLUMB_NOISE_STREAM", s).arg("noise").arg(&broken).output().unwrap();
            assert_eq!(out.status.code(), Some(2));
            String::from_utf8_lossy(&out.stderr).into_owned()
        })
        .collect();
    assert_eq!(errs[0], errs[1]);
    assert!(errs[0].contains("broken.csv:5001:"), "{}", errs[0]);
}

#[test]
fn a_recording_in_g_is_converted_alike_on_both_paths() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("g.csv");
    let out = plumb()
        .args(["simulate", "--poses", "1", "--initial-still", "300", "--pose-seconds", "0", "--units", "g", "--out"])
        .arg(&f)
        .output()
        .unwrap();
    assert!(out.status.success());
    let n = |stream: &str| {
        let out = plumb().env("PLUMB_NOISE_STREAM", stream).arg("noise").arg(&f).arg("--json").output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        (
            v["accelerometer"]["units"].as_str().unwrap().to_string(),
            v["accelerometer"]["axes"]["z"]["N"].as_f64().unwrap(),
        )
    };
    let ((ua, a), (ub, b)) = (n("1"), n("0"));
    assert_eq!((ua.as_str(), ub.as_str()), ("m/s²", "m/s²"));
    assert!((a / b - 1.0).abs() < 1e-9, "{a} vs {b}");
    // The simulator's 150 µg/√Hz, in m/s²/√Hz: the g values were converted.
    assert!((a / (150e-6 * 9.80665) - 1.0).abs() < 0.1, "{a}");
}
