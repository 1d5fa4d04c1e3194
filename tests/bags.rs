//! ROS 2 bags (MCAP, sensor_msgs/msg/Imu in CDR) read as recordings: written here with the
//! mcap crate's writer from the simulator, then calibrated and characterised by the CLI.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use plumb::calib::simulate::{SimConfig, random_gyro_truth, random_truth, simulate_imu_session};
use plumb::io::bag::encode_imu;

fn plumb() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_plumb"));
    c.env("PLUMB_HOME", concat!(env!("CARGO_TARGET_TMPDIR"), "/plumb-home"));
    c
}

/// Write `rec` as a bag: its samples on each of `imu_topics`, plus an unrelated topic.
fn write_bag(path: &Path, rec: &plumb::calib::recording::Recording, imu_topics: &[&str]) {
    let mut w = mcap::Writer::new(std::io::BufWriter::new(std::fs::File::create(path).unwrap())).unwrap();
    let schema = w.add_schema("sensor_msgs/msg/Imu", "ros2msg", b"# sensor_msgs/msg/Imu").unwrap();
    let other = w.add_schema("nav_msgs/msg/Odometry", "ros2msg", b"").unwrap();
    let odom = w.add_channel(other, "/odom", "cdr", &BTreeMap::new()).unwrap();
    let channels: Vec<u16> =
        imu_topics.iter().map(|t| w.add_channel(schema, t, "cdr", &BTreeMap::new()).unwrap()).collect();
    let gyro = rec.gyro.as_ref().unwrap();
    let t0 = 1_700_000_000.0;
    for (i, (t, a)) in rec.times.iter().zip(&rec.acc).enumerate() {
        let stamp = t0 + t;
        let ns = (stamp * 1e9) as u64;
        for &ch in &channels {
            let header =
                mcap::records::MessageHeader { channel_id: ch, sequence: i as u32, log_time: ns, publish_time: ns };
            w.write_to_known_channel(&header, &encode_imu(stamp, "imu_link", gyro[i], *a)).unwrap();
        }
        if i % 10 == 0 {
            let header =
                mcap::records::MessageHeader { channel_id: odom, sequence: i as u32, log_time: ns, publish_time: ns };
            w.write_to_known_channel(&header, &[0, 1, 0, 0, 1, 2, 3]).unwrap();
        }
    }
    w.finish().unwrap();
}

fn session() -> plumb::calib::recording::Recording {
    simulate_imu_session(
        SimConfig { seed: 8, ..Default::default() },
        random_truth(8),
        random_gyro_truth(8),
        Default::default(),
        None,
    )
}

fn calibrate(file: &Path, extra: &[&str]) -> serde_json::Value {
    let out = plumb().arg("calibrate").arg(file).args(extra).arg("--json").output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

/// The bag calibrates both triads like the same samples written as text (to 10⁻⁶); its notices.
fn calibrates_like_text(bag: &Path, rec: &plumb::calib::recording::Recording, dir: &Path) -> String {
    let csv = dir.join("imu.csv");
    plumb::io::text::write_recording(&csv, rec, "test", "m/s^2").unwrap();
    let from_bag = calibrate(bag, &[]);
    let from_csv = calibrate(&csv, &[]);
    for section in ["accelerometer", "gyroscope"] {
        for (k, v) in from_bag[section]["params"].as_object().unwrap() {
            let (a, b) = (v.as_f64().unwrap(), from_csv[section]["params"][k].as_f64().unwrap());
            assert!((a - b).abs() <= 1e-6 * b.abs().max(1e-3), "{section} {k}: bag {a} vs text {b}");
        }
    }
    from_bag["notices"].to_string()
}

#[test]
fn a_bag_calibrates_both_triads_like_the_same_samples_as_text() {
    let dir = tempfile::tempdir().unwrap();
    let rec = session();
    let bag: PathBuf = dir.path().join("imu.mcap");
    write_bag(&bag, &rec, &["/imu"]);
    let notices = calibrates_like_text(&bag, &rec, dir.path());
    assert!(notices.contains("topic /imu") && notices.contains("sensor_msgs/Imu"), "{notices}");
}

#[test]
fn several_imu_topics_need_a_choice_and_a_damaged_bag_is_said() {
    let dir = tempfile::tempdir().unwrap();
    let rec = session();
    let bag = dir.path().join("two.mcap");
    write_bag(&bag, &rec, &["/imu/front", "/imu/rear"]);
    let out = plumb().arg("calibrate").arg(&bag).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("several IMU topics") && err.contains("/imu/rear"), "{err}");
    let v = calibrate(&bag, &["--topic", "/imu/rear"]);
    assert!(v["gyroscope"]["params"]["sx"].as_f64().is_some());
    let out = plumb().arg("calibrate").arg(&bag).args(["--topic", "/nope"]).output().unwrap();
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("/odom (nav_msgs/msg/Odometry"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Cut in the middle.
    let bytes = std::fs::read(&bag).unwrap();
    let cut = dir.path().join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let out = plumb().arg("calibrate").arg(&cut).args(["--topic", "/imu/front"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("cut.mcap") && (err.contains("truncated") || err.contains("not a readable")), "{err}");
}

#[test]
fn noise_of_a_still_bag() {
    let dir = tempfile::tempdir().unwrap();
    let config = SimConfig { seed: 2, rate_hz: 200.0, ..Default::default() };
    let script = plumb::calib::simulate::Script { poses: 1, pose_s: 0.0, initial_still_s: 300.0 };
    let rec = simulate_imu_session(config, random_truth(2), random_gyro_truth(2), script, None);
    let bag = dir.path().join("still.mcap");
    write_bag(&bag, &rec, &["/imu"]);
    let out = plumb().arg("noise").arg(&bag).arg("--json").output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let n = v["gyroscope"]["axes"]["x"]["N"].as_f64().unwrap();
    assert!((n / 0.01f64.to_radians() - 1.0).abs() < 0.06, "gyro N {n}");
}

/// Write `rec` as a ROS 1 bag: its samples on each of `imu_topics`, plus an unrelated topic.
fn write_ros1(path: &Path, rec: &plumb::calib::recording::Recording, imu_topics: &[&str]) {
    use plumb::io::bag::{encode_imu_ros1, write_ros1_bag};
    let gyro = rec.gyro.as_ref().unwrap();
    let t0 = 1_700_000_000.0;
    let msgs: Vec<(f64, Vec<u8>)> = rec
        .times
        .iter()
        .zip(&rec.acc)
        .enumerate()
        .map(|(i, (t, a))| (t0 + t, encode_imu_ros1(i as u32, t0 + t, "imu_link", gyro[i], *a)))
        .collect();
    let odom: Vec<(f64, Vec<u8>)> = rec.times.iter().step_by(10).map(|t| (t0 + t, vec![1, 2, 3])).collect();
    let mut topics: Vec<plumb::io::bag::BagTopic> = vec![("/odom", "nav_msgs/Odometry", odom)];
    for t in imu_topics {
        topics.push((t, "sensor_msgs/Imu", msgs.clone()));
    }
    write_ros1_bag(path, &topics).unwrap();
}

#[test]
fn a_ros1_bag_calibrates_both_triads_like_the_same_samples_as_text() {
    let dir = tempfile::tempdir().unwrap();
    let rec = session();
    let bag = dir.path().join("imu.bag");
    write_ros1(&bag, &rec, &["/imu/data"]);
    let notices = calibrates_like_text(&bag, &rec, dir.path());
    assert!(notices.contains("ROS 1 bag, topic /imu/data") && notices.contains("sensor_msgs/Imu"), "{notices}");
}

#[test]
fn a_ros1_bag_with_several_imu_topics_or_cut_short_is_said() {
    let dir = tempfile::tempdir().unwrap();
    let rec = session();
    let bag = dir.path().join("two.bag");
    write_ros1(&bag, &rec, &["/imu/front", "/imu/rear"]);
    let out = plumb().arg("calibrate").arg(&bag).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("several IMU topics") && err.contains("/imu/front") && err.contains("/imu/rear"), "{err}");
    let v = calibrate(&bag, &["--topic", "/imu/rear"]);
    assert!(v["gyroscope"]["params"]["sx"].as_f64().is_some());
    let out = plumb().arg("calibrate").arg(&bag).args(["--topic", "/odom"]).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no sensor_msgs/Imu topic '/odom'") && err.contains("/odom (nav_msgs/Odometry"), "{err}");
    let bytes = std::fs::read(&bag).unwrap();
    let cut = dir.path().join("cut.bag");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let out = plumb().arg("calibrate").arg(&cut).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("cut.bag") && err.contains("truncated") && err.contains("reindex"), "{err}");
    // A damaged record inside the chunk: a clear error, no panic.
    let mut bad = bytes.clone();
    let at = 4096 + 13 + 60;
    bad[at..at + 8].copy_from_slice(&[0xff; 8]);
    let damaged = dir.path().join("damaged.bag");
    std::fs::write(&damaged, &bad).unwrap();
    let out = plumb().arg("calibrate").arg(&damaged).args(["--topic", "/imu/front"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("damaged.bag") && err.contains("damaged"), "{err}");
}

#[test]
fn noise_of_a_still_ros1_bag() {
    let dir = tempfile::tempdir().unwrap();
    let config = SimConfig { seed: 3, rate_hz: 200.0, ..Default::default() };
    let script = plumb::calib::simulate::Script { poses: 1, pose_s: 0.0, initial_still_s: 300.0 };
    let rec = simulate_imu_session(config, random_truth(3), random_gyro_truth(3), script, None);
    let bag = dir.path().join("still.bag");
    write_ros1(&bag, &rec, &["/imu"]);
    let out = plumb().arg("noise").arg(&bag).arg("--json").output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let n = v["gyroscope"]["axes"]["x"]["N"].as_f64().unwrap();
    assert!((n / 0.01f64.to_radians() - 1.0).abs() < 0.06, "gyro N {n}");
}

#[test]
fn a_broken_imu_message_is_named_on_its_own_topic() {
    use plumb::io::bag::{encode_imu_ros1, write_ros1_bag};
    let dir = tempfile::tempdir().unwrap();
    let rec = session();
    let gyro = rec.gyro.as_ref().unwrap();
    let t0 = 1_700_000_000.0;
    // Each topic has one message cut short: the 6th on the front one, the 11th on the rear.
    let msgs = |broken: usize| -> Vec<(f64, Vec<u8>)> {
        (0..rec.len())
            .map(|i| {
                let mut m = encode_imu_ros1(i as u32, t0 + rec.times.at(i), "imu", gyro[i], rec.acc[i]);
                if i == broken {
                    m.truncate(40);
                }
                (t0 + rec.times.at(i), m)
            })
            .collect()
    };
    let bag = dir.path().join("broken.bag");
    write_ros1_bag(&bag, &[("/imu/front", "sensor_msgs/Imu", msgs(5)), ("/imu/rear", "sensor_msgs/Imu", msgs(10))])
        .unwrap();
    for (topic, k) in [("/imu/front", 6), ("/imu/rear", 11)] {
        let out = plumb().arg("calibrate").arg(&bag).args(["--topic", topic]).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{topic}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(&format!("{topic}: message {k} is not a sensor_msgs/Imu")), "{err}");
    }
}

/// A 9-axis session from `plumb simulate --mag` (µT), and its recording as read.
fn nine_axis(dir: &Path) -> (PathBuf, plumb::calib::recording::Recording) {
    let csv = dir.join("nine.csv");
    let out = plumb().args(["simulate", "--mag", "--seed", "5", "--out"]).arg(&csv).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let rec = plumb::io::text::read_recording(&csv, &Default::default()).unwrap();
    assert!(rec.mag.is_some());
    (csv, rec)
}

/// The magnetometer from the bag (tesla) is the text file's (µT) to 10⁻⁶: S the same, b × 10⁻⁶.
fn mag_like_text(bag: &Path, csv: &Path) {
    let (b, t) = (calibrate(bag, &["--field", "48uT"]), calibrate(csv, &["--field", "48uT"]));
    let (mb, mt) = (&b["magnetometer"], &t["magnetometer"]);
    assert_eq!(mb["input_units"], "tesla", "{mb}");
    for (k, v) in mb["params"].as_object().unwrap() {
        let scale = if k.starts_with('b') { 1e-6 } else { 1.0 };
        let (a, want) = (v.as_f64().unwrap(), mt["params"][k].as_f64().unwrap() * scale);
        assert!((a - want).abs() <= 1e-6 * want.abs().max(1e-3 * scale), "{k}: bag {a} vs text {want}");
    }
    assert!(b["notices"].to_string().contains("sensor_msgs/MagneticField"), "{}", b["notices"]);
}

#[test]
fn a_bags_magnetic_field_topic_calibrates_the_magnetometer_in_tesla() {
    let dir = tempfile::tempdir().unwrap();
    let (csv, rec) = nine_axis(dir.path());
    let (gyro, mag) = (rec.gyro.as_ref().unwrap(), rec.mag.as_ref().unwrap());
    let t0 = 1_700_000_000.0;
    // ROS 2: an Imu topic and a MagneticField topic, both stamped.
    let bag = dir.path().join("nine.mcap");
    {
        let mut w = mcap::Writer::new(std::io::BufWriter::new(std::fs::File::create(&bag).unwrap())).unwrap();
        let imu_s = w.add_schema("sensor_msgs/msg/Imu", "ros2msg", b"").unwrap();
        let mag_s = w.add_schema("sensor_msgs/msg/MagneticField", "ros2msg", b"").unwrap();
        let imu = w.add_channel(imu_s, "/imu/data", "cdr", &BTreeMap::new()).unwrap();
        let magc = w.add_channel(mag_s, "/imu/mag", "cdr", &BTreeMap::new()).unwrap();
        for (i, (t, a)) in rec.times.iter().zip(&rec.acc).enumerate() {
            let stamp = t0 + t;
            let ns = (stamp * 1e9) as u64;
            let h =
                |c| mcap::records::MessageHeader { channel_id: c, sequence: i as u32, log_time: ns, publish_time: ns };
            w.write_to_known_channel(&h(imu), &plumb::io::bag::encode_imu(stamp, "imu", gyro[i], *a)).unwrap();
            let tesla = mag[i].map(|v| v * 1e-6);
            w.write_to_known_channel(&h(magc), &plumb::io::bag::encode_mag(stamp, "imu", tesla)).unwrap();
        }
        w.finish().unwrap();
    }
    mag_like_text(&bag, &csv);
    // ROS 1, the same.
    let bag1 = dir.path().join("nine.bag");
    let imu_msgs: Vec<(f64, Vec<u8>)> = (0..rec.len())
        .map(|i| {
            (
                t0 + rec.times.at(i),
                plumb::io::bag::encode_imu_ros1(i as u32, t0 + rec.times.at(i), "imu", gyro[i], rec.acc[i]),
            )
        })
        .collect();
    let mag_msgs: Vec<(f64, Vec<u8>)> = (0..rec.len())
        .map(|i| {
            let t = t0 + rec.times.at(i);
            (t, plumb::io::bag::encode_mag_ros1(i as u32, t, "imu", mag[i].map(|v| v * 1e-6)))
        })
        .collect();
    plumb::io::bag::write_ros1_bag(
        &bag1,
        &[("/imu", "sensor_msgs/Imu", imu_msgs), ("/mag", "sensor_msgs/MagneticField", mag_msgs)],
    )
    .unwrap();
    mag_like_text(&bag1, &csv);
    // The topics listed with the flag each takes; --no-mag leaves the field out; a topic
    // that is not there is named with what the bag has.
    let out = plumb().args(["inspect", "--list-topics"]).arg(&bag).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success());
    assert!(text.contains("/imu/mag  sensor_msgs/msg/MagneticField") && text.contains("(--mag-topic)"), "{text}");
    assert!(text.contains("/imu/data  sensor_msgs/msg/Imu") && text.contains("(--topic)"), "{text}");
    assert!(calibrate(&bag, &["--no-mag"]).get("magnetometer").is_none_or(|m| m.is_null()));
    let out = plumb().args(["calibrate", "--mag-topic", "/compass"]).arg(&bag1).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("no sensor_msgs/MagneticField topic '/compass'")
            && err.contains("/mag (sensor_msgs/MagneticField"),
        "{err}"
    );
}
