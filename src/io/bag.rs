//! ROS bags: the `sensor_msgs/Imu` messages of one topic as a recording, from ROS 2 bags
//! in MCAP and from ROS 1 `.bag` files (format 2.0).
//!
//! Each message is CDR (a 4-byte encapsulation header, then little- or big-endian fields
//! aligned to their size from the start of the body): `header` (`stamp.sec` i32,
//! `stamp.nanosec` u32, `frame_id` string), `orientation` (4 f64), its covariance (9),
//! `angular_velocity` (3 f64, rad/s), its covariance (9), `linear_acceleration` (3 f64,
//! m/s²), its covariance (9). Times come from the header stamps (the log time when a stamp
//! is zero), counted from the first message. Units follow ROS (REP 103): m/s² and rad/s.
//!
//! A ROS 1 message is the same fields packed little-endian without alignment, its header
//! starting with a `seq` u32. An MCAP file is read whole into memory (its index sits at its
//! end); a ROS 1 bag is memory-mapped by the `rosbag` crate after its header has been
//! checked against the file's length. Changing a bag while it is being read is not
//! supported: a mapped file cut short under the reader ends the process (SIGBUS) rather
//! than giving wrong numbers.

use std::collections::BTreeMap;
use std::path::Path;

use super::read_error::ReadError;
use crate::calib::recording::{GyroUnits, Recording, Units};

/// The IMU message's schema names (ROS 2, and ROS 1 style).
const IMU_SCHEMAS: [&str; 2] = ["sensor_msgs/msg/Imu", "sensor_msgs/Imu"];

/// The magnetometer message's schema names (ROS 2, and ROS 1 style).
const MAG_SCHEMAS: [&str; 2] = ["sensor_msgs/msg/MagneticField", "sensor_msgs/MagneticField"];

/// Which topics of a bag to read.
#[derive(Debug, Clone, Copy, Default)]
pub struct BagTopics<'a> {
    /// The sensor_msgs/Imu topic (`None`: the only one there is).
    pub imu: Option<&'a str>,
    /// The sensor_msgs/MagneticField topic (`None`: the only one there is, if any).
    pub mag: Option<&'a str>,
    /// Leave the magnetometer out.
    pub no_mag: bool,
}

/// One decoded `sensor_msgs/MagneticField` message.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MagMessage {
    /// Header stamp, s (0 when the publisher left it empty).
    pub stamp_s: f64,
    /// Tesla (REP 103's unit for the message).
    pub magnetic_field: [f64; 3],
}

/// Decode a `sensor_msgs/msg/MagneticField` CDR message: header, then the field and its
/// covariance.
pub fn decode_mag(data: &[u8]) -> Option<MagMessage> {
    let mut c = Cdr::new(data)?;
    let sec = c.u32()? as i32;
    let nsec = c.u32()?;
    c.skip_string()?;
    let magnetic_field = c.f64s::<3>()?;
    let _cov = c.f64s::<9>()?;
    Some(MagMessage { stamp_s: sec as f64 + nsec as f64 * 1e-9, magnetic_field })
}

/// Encode a `sensor_msgs/msg/MagneticField` message in little-endian CDR (tests, tools).
pub fn encode_mag(stamp_s: f64, frame_id: &str, field_t: [f64; 3]) -> Vec<u8> {
    let mut values = field_t.to_vec();
    values.extend([0.0; 9]);
    encode_cdr(stamp_s, frame_id, &values)
}

/// A little-endian CDR message: its `header` (stamp, frame id) and then `values`, each f64
/// aligned to 8 bytes of the body.
fn encode_cdr(stamp_s: f64, frame_id: &str, values: &[f64]) -> Vec<u8> {
    let mut b = vec![0x00, 0x01, 0x00, 0x00];
    let sec = stamp_s.floor();
    b.extend((sec as i32).to_le_bytes());
    b.extend((((stamp_s - sec) * 1e9).round() as u32).to_le_bytes());
    b.extend((frame_id.len() as u32 + 1).to_le_bytes());
    b.extend(frame_id.as_bytes());
    b.push(0);
    for v in values {
        while !(b.len() - 4).is_multiple_of(8) {
            b.push(0);
        }
        b.extend(v.to_le_bytes());
    }
    b
}

/// A ROS 1 message's `header` (`seq` u32, `stamp` u32 s + u32 ns, `frame_id` string), little
/// endian and packed: the stamp (s) and the message's k-th f64 after the header, when the
/// message has `n` of them.
fn ros1_after_header(data: &[u8], n: usize) -> Option<(f64, impl Fn(usize) -> f64 + '_)> {
    let u32_at = |i: usize| Some(u32::from_le_bytes(data.get(i..i + 4)?.try_into().ok()?));
    let (sec, nsec, len) = (u32_at(4)?, u32_at(8)?, u32_at(12)? as usize);
    let start = 16usize.checked_add(len)?;
    data.get(start..start.checked_add(8 * n)?)?;
    let f = move |k: usize| {
        let i = start + 8 * k;
        data.get(i..i + 8).and_then(|b| b.try_into().ok()).map_or(f64::NAN, f64::from_le_bytes)
    };
    Some((sec as f64 + nsec as f64 * 1e-9, f))
}

/// Decode a ROS 1 `sensor_msgs/MagneticField` (little-endian, packed).
pub fn decode_mag_ros1(data: &[u8]) -> Option<MagMessage> {
    // The field 3, its covariance 9.
    let (stamp_s, f) = ros1_after_header(data, 12)?;
    Some(MagMessage { stamp_s, magnetic_field: [f(0), f(1), f(2)] })
}

/// Encode a ROS 1 `sensor_msgs/MagneticField` message (tests, tools).
pub fn encode_mag_ros1(seq: u32, stamp_s: f64, frame_id: &str, field_t: [f64; 3]) -> Vec<u8> {
    let sec = stamp_s.floor();
    let mut b = Vec::with_capacity(16 + frame_id.len() + 12 * 8);
    b.extend(seq.to_le_bytes());
    b.extend((sec as u32).to_le_bytes());
    b.extend((((stamp_s - sec) * 1e9).round() as u32).to_le_bytes());
    b.extend((frame_id.len() as u32).to_le_bytes());
    b.extend(frame_id.as_bytes());
    for v in field_t.iter().chain(&[0.0; 9]) {
        b.extend(v.to_le_bytes());
    }
    b
}

/// One decoded IMU message.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuMessage {
    /// Header stamp, s (0 when the publisher left it empty).
    pub stamp_s: f64,
    pub angular_velocity: [f64; 3],
    pub linear_acceleration: [f64; 3],
}

/// A CDR reader over one message body.
struct Cdr<'a> {
    body: &'a [u8],
    pos: usize,
    little: bool,
}

impl<'a> Cdr<'a> {
    fn new(data: &'a [u8]) -> Option<Self> {
        let header = data.get(..4)?;
        let little = match header[1] {
            0x01 | 0x03 => true,
            0x00 | 0x02 => false,
            _ => return None,
        };
        Some(Self { body: &data[4..], pos: 0, little })
    }

    fn align(&mut self, n: usize) {
        self.pos = self.pos.div_ceil(n) * n;
    }

    fn bytes<const N: usize>(&mut self) -> Option<[u8; N]> {
        self.align(N);
        let b: [u8; N] = self.body.get(self.pos..self.pos + N)?.try_into().ok()?;
        self.pos += N;
        Some(b)
    }

    fn u32(&mut self) -> Option<u32> {
        let b = self.bytes::<4>()?;
        Some(if self.little { u32::from_le_bytes(b) } else { u32::from_be_bytes(b) })
    }

    fn f64(&mut self) -> Option<f64> {
        let b = self.bytes::<8>()?;
        Some(if self.little { f64::from_le_bytes(b) } else { f64::from_be_bytes(b) })
    }

    fn skip_string(&mut self) -> Option<()> {
        let n = self.u32()? as usize;
        self.pos = self.pos.checked_add(n).filter(|p| *p <= self.body.len())?;
        Some(())
    }

    fn f64s<const N: usize>(&mut self) -> Option<[f64; N]> {
        let mut v = [0.0; N];
        for x in v.iter_mut() {
            *x = self.f64()?;
        }
        Some(v)
    }
}

/// Decode a `sensor_msgs/msg/Imu` CDR message; `None` when it is too short or not CDR.
pub fn decode_imu(data: &[u8]) -> Option<ImuMessage> {
    let mut c = Cdr::new(data)?;
    let sec = c.u32()? as i32;
    let nsec = c.u32()?;
    c.skip_string()?;
    let _orientation = c.f64s::<4>()?;
    let _cov = c.f64s::<9>()?;
    let angular_velocity = c.f64s::<3>()?;
    let _cov = c.f64s::<9>()?;
    let linear_acceleration = c.f64s::<3>()?;
    Some(ImuMessage { stamp_s: sec as f64 + nsec as f64 * 1e-9, angular_velocity, linear_acceleration })
}

/// Encode a `sensor_msgs/msg/Imu` message in little-endian CDR (for tests and tools that
/// write bags).
pub fn encode_imu(stamp_s: f64, frame_id: &str, gyro: [f64; 3], acc: [f64; 3]) -> Vec<u8> {
    // orientation, its covariance, angular velocity, covariance, acceleration, covariance.
    let mut values = vec![0.0, 0.0, 0.0, 1.0];
    values.extend([0.0; 9]);
    values.extend(gyro);
    values.extend([0.0; 9]);
    values.extend(acc);
    values.extend([0.0; 9]);
    encode_cdr(stamp_s, frame_id, &values)
}

/// Read the IMU topic of an MCAP bag: `topic`, or the only IMU topic there is.
pub fn read_mcap(path: &Path, topics: BagTopics) -> Result<Recording, ReadError> {
    scan_mcap(path)?.into_recording(&path.display().to_string(), "ROS 2 bag", topics)
}

/// Every message of an MCAP bag counted by topic, the IMU and magnetometer topics decoded.
///
/// The `mcap` crate (0.26) panics on some malformed records (a record length near 2⁶⁴
/// overflows its bounds check; found by `fuzz/fuzz_targets/bags.rs`): a panic inside it is
/// caught and said as a damaged bag, so that a bad file never takes the program down.
fn scan_mcap(path: &Path) -> Result<ImuTopics, ReadError> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|cause| ReadError::Io { path: name.clone(), cause })?;
    std::panic::catch_unwind(|| scan_mcap_bytes(&name, &bytes)).unwrap_or_else(|_| {
        Err(ReadError::File {
            path: name.clone(),
            message: "the bag is damaged: a record's length runs past the file (the MCAP reader gave up on it)".into(),
        })
    })
}

fn scan_mcap_bytes(name: &str, bytes: &[u8]) -> Result<ImuTopics, ReadError> {
    let file_err = |message: String| ReadError::File { path: name.to_string(), message };
    let stream = mcap::MessageStream::new(bytes).map_err(|e| file_err(format!("not a readable MCAP bag: {e}")))?;
    let mut found = ImuTopics::default();
    for m in stream {
        let m = m.map_err(|e| file_err(format!("the bag is truncated or damaged: {e}")))?;
        let schema = m.channel.schema.as_ref().map(|s| s.name.as_str()).unwrap_or_default();
        let cdr = || match m.channel.message_encoding.as_str() {
            "cdr" => Ok(()),
            other => Err(format!("is in '{other}', not CDR: only ROS 2 CDR messages are read")),
        };
        let imu = || {
            cdr()?;
            decode_imu(&m.data).ok_or_else(|| "is not a sensor_msgs/Imu in CDR (too short)".to_string())
        };
        let mag = || {
            cdr()?;
            decode_mag(&m.data).ok_or_else(|| "is not a sensor_msgs/MagneticField in CDR (too short)".to_string())
        };
        found.add(&m.channel.topic, schema, m.log_time as f64 * 1e-9, imu, mag);
    }
    Ok(found)
}

/// The topics of a bag (ROS 2 MCAP or ROS 1): name, message type and count, in name order.
pub fn list_topics(path: &Path) -> Result<Vec<(String, String, usize)>, ReadError> {
    let name = path.display().to_string();
    let io = |cause| ReadError::Io { path: name.clone(), cause };
    let mut magic = [0u8; 8];
    let n = std::io::Read::read(&mut std::fs::File::open(path).map_err(io)?, &mut magic).map_err(io)?;
    let found = if magic[..n].starts_with(b"\x89MCAP") {
        scan_mcap(path)?
    } else if magic[..n].starts_with(b"#ROSBAG") {
        scan_ros1(path)?
    } else {
        return Err(ReadError::File { path: name, message: "not a ROS bag (MCAP or ROS 1)".into() });
    };
    Ok(found.topics.0.into_iter().map(|(t, (s, k))| (t, s, k)).collect())
}

/// The topics of a bag as its messages pass: every topic's type and count, and the decoded
/// IMU messages of each IMU topic (or the first that would not decode).
#[derive(Default)]
struct ImuTopics {
    topics: Topics,
    samples: BTreeMap<String, Vec<(f64, ImuMessage)>>,
    mags: BTreeMap<String, Vec<(f64, MagMessage)>>,
    /// Per IMU or magnetometer topic, its first message that does not decode: number and why.
    bad: BTreeMap<String, (usize, String)>,
}

impl ImuTopics {
    /// One message of `topic` (its type `schema`, logged at `log_time` s); `imu` is called
    /// for IMU topics only, `mag` for magnetometer topics only.
    fn add(
        &mut self,
        topic: &str,
        schema: &str,
        log_time: f64,
        imu: impl FnOnce() -> Result<ImuMessage, String>,
        mag: impl FnOnce() -> Result<MagMessage, String>,
    ) {
        self.topics.count(topic, schema);
        if self.bad.contains_key(topic) {
            return;
        }
        let decoded = if IMU_SCHEMAS.contains(&schema) {
            imu().map(|m| self.samples.entry(topic.to_string()).or_default().push((log_time, m)))
        } else if MAG_SCHEMAS.contains(&schema) {
            mag().map(|m| self.mags.entry(topic.to_string()).or_default().push((log_time, m)))
        } else {
            Ok(())
        };
        if let Err(why) = decoded {
            let k = self.topics.0.get(topic).map_or(0, |(_, n)| *n);
            self.bad.insert(topic.to_string(), (k, why));
        }
    }

    /// The chosen topic's messages as a recording, in the order of their stamps (several
    /// publishers on one topic interleave).
    fn into_recording(mut self, name: &str, kind: &str, topics: BagTopics) -> Result<Recording, ReadError> {
        let file_err = |message: String| ReadError::File { path: name.to_string(), message };
        let chosen = self.topics.choose(topics.imu).map_err(file_err)?;
        if let Some((k, why)) = self.bad.get(&chosen) {
            return Err(file_err(format!("{chosen}: message {k} {why}")));
        }
        let mut samples = self.samples.remove(&chosen).unwrap_or_default();
        samples.sort_by(|a, b| a.1.stamp_s.total_cmp(&b.1.stamp_s));
        let first = samples.first().map(|(log, m)| if m.stamp_s > 0.0 { m.stamp_s } else { *log });
        let mut rec = into_recording(name, kind, &chosen, samples)?;
        // The magnetometer: the topic named, else the only one there is (several: said).
        let mag_topics: Vec<&String> = self.mags.keys().collect();
        let mag_chosen = match (topics.no_mag, topics.mag) {
            (true, _) => None,
            (false, Some(t)) if self.topics.0.get(t).is_some_and(|(s, _)| MAG_SCHEMAS.contains(&s.as_str())) => {
                Some(t.to_string())
            }
            (false, Some(t)) => {
                return Err(file_err(format!(
                    "no sensor_msgs/MagneticField topic '{t}' in the bag; it has: {}",
                    self.topics.listing()
                )));
            }
            (false, None) => match mag_topics.as_slice() {
                [one] => Some(one.to_string()),
                [] => None,
                several => {
                    rec.notices.push(format!(
                        "{name}: several sensor_msgs/MagneticField topics ({}): none read; give --mag-topic",
                        several.iter().map(|s| s.as_str()).collect::<Vec<_>>().join(", ")
                    ));
                    None
                }
            },
        };
        if let Some(t) = mag_chosen {
            if let Some((k, why)) = self.bad.get(&t) {
                return Err(file_err(format!("{t}: message {k} {why}")));
            }
            let mut m = self.mags.remove(&t).unwrap_or_default();
            m.sort_by(|a, b| a.1.stamp_s.total_cmp(&b.1.stamp_s));
            let t0 = first.unwrap_or(0.0);
            let times: Vec<f64> =
                m.iter().map(|(log, msg)| if msg.stamp_s > 0.0 { msg.stamp_s } else { *log } - t0).collect();
            rec.notices.push(format!(
                "{name}: topic {t}: {} sensor_msgs/MagneticField messages (tesla), matched to the IMU by their stamps",
                m.len()
            ));
            rec.mag = Some(m.iter().map(|(_, msg)| msg.magnetic_field).collect());
            rec.mag_times = Some(times.into());
            rec.mag_units = Some(crate::calib::mag::MagUnits::Tesla);
            if let Some(r) = rec.reading.as_mut() {
                r.magnetometer = Some(crate::calib::reading::TriadReading {
                    columns: None,
                    units: "T".into(),
                    evidence: format!("sensor_msgs/MagneticField magnetic_field on {t} (the message defines its unit)"),
                    guessed: false,
                });
            }
        }
        Ok(rec)
    }
}

/// The topics of a bag: message type and count.
#[derive(Default)]
struct Topics(BTreeMap<String, (String, usize)>);

impl Topics {
    fn count(&mut self, topic: &str, schema: &str) {
        self.0.entry(topic.to_string()).or_insert((schema.to_string(), 0)).1 += 1;
    }

    /// Every topic with its type and count, for messages that name what a bag has.
    fn listing(&self) -> String {
        self.0.iter().map(|(t, (s, n))| format!("{t} ({s}, {n} messages)")).collect::<Vec<_>>().join(", ")
    }

    fn is_imu(&self, topic: &str) -> bool {
        self.0.get(topic).is_some_and(|(s, _)| IMU_SCHEMAS.contains(&s.as_str()))
    }

    /// `topic`, or the only IMU topic; else a message listing what the bag has.
    fn choose(&self, topic: Option<&str>) -> Result<String, String> {
        let imu: Vec<&String> = self.0.keys().filter(|t| self.is_imu(t)).collect();
        let listing = || self.listing();
        match topic {
            Some(t) if self.is_imu(t) => Ok(t.to_string()),
            Some(t) => Err(format!("no sensor_msgs/Imu topic '{t}' in the bag; it has: {}", listing())),
            None => match imu.as_slice() {
                [one] => Ok(one.to_string()),
                [] => Err(format!("no sensor_msgs/Imu topic in the bag; it has: {}", listing())),
                _ => Err(format!(
                    "the bag has several IMU topics: give --topic, one of {}",
                    imu.iter().map(|s| s.as_str()).collect::<Vec<_>>().join(", ")
                )),
            },
        }
    }
}

/// One topic's messages (with the time each was logged, s) as a recording: times from the
/// header stamps (the log time where a stamp is zero), counted from the first.
fn into_recording(
    name: &str,
    kind: &str,
    chosen: &str,
    samples: Vec<(f64, ImuMessage)>,
) -> Result<Recording, ReadError> {
    let file_err = |message: String| ReadError::File { path: name.to_string(), message };
    let mut rec = Recording { units: Some(Units::Mps2), read_units: Some(Units::Mps2), ..Default::default() };
    let mut gyro = Vec::with_capacity(samples.len());
    let mut first: Option<f64> = None;
    for (log_time, msg) in samples {
        let t = if msg.stamp_s > 0.0 { msg.stamp_s } else { log_time };
        let t0 = *first.get_or_insert(t);
        rec.times.push(t - t0);
        rec.acc.push(msg.linear_acceleration);
        gyro.push(msg.angular_velocity);
    }
    let n = rec.times.len();
    if n < 2 {
        return Err(file_err(format!("{chosen}: {n} IMU message(s): too few to read as a recording")));
    }
    if let Some(i) = (1..n).position(|i| rec.times.at(i) < rec.times.at(i - 1)) {
        return Err(file_err(format!("{chosen}: the stamps go backwards after message {}", i + 1)));
    }
    let span = rec.times.at(n - 1) - rec.times.at(0);
    rec.rate_hz = if span > 0.0 { (n - 1) as f64 / span } else { 0.0 };
    if rec.rate_hz <= 0.0 {
        return Err(file_err(format!("{chosen}: every stamp is equal: the bag has no time line")));
    }
    rec.gyro = Some(gyro);
    rec.gyro_units = Some(GyroUnits::Rad);
    rec.notices.push(format!(
        "{name}: {kind}, topic {chosen}: {n} sensor_msgs/Imu messages at {:.2} Hz (m/s² and rad/s; t = 0 at the first stamp, {:.3} s)",
        rec.rate_hz,
        first.unwrap_or(0.0)
    ));
    rec.reading = Some(Box::new(bag_reading(name, kind, chosen, &rec)));
    Ok(rec)
}

/// The reading of a bag: sensor_msgs/Imu states its units (REP 103: m/s², rad/s) and its
/// stamps are seconds and nanoseconds, so nothing rests on a guess.
fn bag_reading(name: &str, kind: &str, topic: &str, rec: &Recording) -> crate::calib::reading::Reading {
    use crate::calib::reading::{Reading, TimeReading, TriadReading};
    let triad = |field: &str, units: &str| TriadReading {
        columns: None,
        units: units.into(),
        evidence: format!("sensor_msgs/Imu {field} on {topic} (the message defines its unit)"),
        guessed: false,
    };
    Reading {
        file: name.into(),
        format: kind.into(),
        rows: rec.len(),
        rate_hz: rec.rate_hz,
        rate_evidence: "the header stamps".into(),
        duration_s: rec.duration_s(),
        time: Some(TimeReading {
            column: None,
            unit: "s".into(),
            evidence: "header.stamp (s and ns), the log time where a stamp is zero".into(),
            guessed: false,
        }),
        accelerometer: Some(triad("linear_acceleration", "m/s^2")),
        gyroscope: Some(triad("angular_velocity", "rad/s")),
        ..Default::default()
    }
}

/// Decode a ROS 1 `sensor_msgs/Imu` (little-endian, packed): `header` (`seq` u32,
/// `stamp` u32 s + u32 ns, `frame_id` string), then the same f64 fields as ROS 2.
pub fn decode_imu_ros1(data: &[u8]) -> Option<ImuMessage> {
    // orientation 4, its covariance 9, angular velocity 3, covariance 9, acceleration 3, covariance 9.
    let (stamp_s, f) = ros1_after_header(data, 37)?;
    Some(ImuMessage { stamp_s, angular_velocity: [f(13), f(14), f(15)], linear_acceleration: [f(25), f(26), f(27)] })
}

/// Encode a ROS 1 `sensor_msgs/Imu` message (for tests and tools that write bags).
pub fn encode_imu_ros1(seq: u32, stamp_s: f64, frame_id: &str, gyro: [f64; 3], acc: [f64; 3]) -> Vec<u8> {
    let sec = stamp_s.floor();
    let mut b = Vec::with_capacity(16 + frame_id.len() + 37 * 8);
    b.extend(seq.to_le_bytes());
    b.extend((sec as u32).to_le_bytes());
    b.extend((((stamp_s - sec) * 1e9).round() as u32).to_le_bytes());
    b.extend((frame_id.len() as u32).to_le_bytes());
    b.extend(frame_id.as_bytes());
    let mut put = |vals: &[f64]| vals.iter().for_each(|v| b.extend(v.to_le_bytes()));
    put(&[0.0, 0.0, 0.0, 1.0]);
    put(&[0.0; 9]);
    put(&gyro);
    put(&[0.0; 9]);
    put(&acc);
    put(&[0.0; 9]);
    b
}

/// The ROS 1 bag header (format 2.0): where the index lies, or why the bag cannot be read.
fn ros1_index_pos(bytes: &[u8]) -> Result<u64, String> {
    let rest = bytes.strip_prefix(b"#ROSBAG V2.0\n").ok_or_else(|| {
        let version = bytes.get(..12).map(String::from_utf8_lossy).unwrap_or_default();
        format!("'{}' is not ROS bag format 2.0: migrate it with `rosbag fix` or `rosbag reindex`", version.trim())
    })?;
    let len = rest.get(..4).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize);
    let header = len.and_then(|n| rest.get(4..4 + n)).ok_or("the bag header is cut short")?;
    let mut fields = header;
    while fields.len() >= 4 {
        let n = u32::from_le_bytes([fields[0], fields[1], fields[2], fields[3]]) as usize;
        let Some(field) = fields.get(4..4 + n) else { break };
        if let Some(v) = field.strip_prefix(b"index_pos=")
            && let Ok(v) = <[u8; 8]>::try_from(v)
        {
            return Ok(u64::from_le_bytes(v));
        }
        fields = &fields[4 + n..];
    }
    Err("the bag header has no index position".into())
}

/// Read the IMU topic of a ROS 1 bag (format 2.0, chunks uncompressed, bz2 or lz4):
/// `topic`, or the only IMU topic there is.
///
/// The file is memory-mapped by the `rosbag` crate; a bag that is cut short (its index
/// lies past its end, as when a recording was killed) is refused before anything is read.
pub fn read_ros1(path: &Path, topics: BagTopics) -> Result<Recording, ReadError> {
    scan_ros1(path)?.into_recording(&path.display().to_string(), "ROS 1 bag", topics)
}

/// Every message of a ROS 1 bag counted by topic, the IMU and magnetometer topics decoded.
fn scan_ros1(path: &Path) -> Result<ImuTopics, ReadError> {
    let name = path.display().to_string();
    let file_err = |message: String| ReadError::File { path: name.clone(), message };
    let io = |cause| ReadError::Io { path: name.clone(), cause };
    let mut file = std::fs::File::open(path).map_err(io)?;
    let len = file.metadata().map_err(io)?.len();
    let mut head = Vec::with_capacity(8192);
    std::io::Read::read_to_end(&mut std::io::Read::take(&mut file, 8192), &mut head).map_err(io)?;
    drop(file);
    let index_pos = ros1_index_pos(&head).map_err(|m| file_err(format!("not a readable ROS 1 bag: {m}")))?;
    if index_pos == 0 {
        return Err(file_err("the ROS 1 bag was never closed (it has no index): run `rosbag reindex` on it".into()));
    }
    if index_pos > len {
        return Err(file_err(format!(
            "the ROS 1 bag is truncated: its index lies at byte {index_pos}, but the file has {len} bytes (run `rosbag reindex` on a copy)"
        )));
    }
    let bag = rosbag::RosBag::new(path).map_err(|e| file_err(format!("not a readable ROS 1 bag: {e}")))?;
    let damaged = |e: rosbag::Error| file_err(format!("the ROS 1 bag is damaged: {e}"));
    // Connection id → topic and type.
    let mut conns: BTreeMap<u32, (String, String)> = BTreeMap::new();
    let mut found = ImuTopics::default();
    for record in bag.chunk_records() {
        let rosbag::ChunkRecord::Chunk(chunk) = record.map_err(damaged)? else { continue };
        for m in chunk.messages() {
            match m.map_err(damaged)? {
                rosbag::MessageRecord::Connection(c) => {
                    conns.insert(c.id, (c.topic.to_string(), c.tp.to_string()));
                }
                rosbag::MessageRecord::MessageData(d) => {
                    let Some((t, tp)) = conns.get(&d.conn_id) else {
                        return Err(file_err(format!(
                            "a message of connection {} comes before its connection record",
                            d.conn_id
                        )));
                    };
                    let imu =
                        || decode_imu_ros1(d.data).ok_or_else(|| "is not a sensor_msgs/Imu (too short)".to_string());
                    let mag = || {
                        decode_mag_ros1(d.data)
                            .ok_or_else(|| "is not a sensor_msgs/MagneticField (too short)".to_string())
                    };
                    found.add(t, tp, d.time as f64 * 1e-9, imu, mag);
                }
            }
        }
    }
    Ok(found)
}

/// One topic to write: name, ROS 1 message type, and its messages (log time s, bytes).
pub type BagTopic<'a> = (&'a str, &'a str, Vec<(f64, Vec<u8>)>);

/// Write a ROS 1 bag (format 2.0, one uncompressed chunk, with its index) holding
/// `sensor_msgs/Imu` messages on each topic given, plus any other raw messages: for tests
/// and tools (the `rosbag` crate only reads).
pub fn write_ros1_bag(path: &Path, topics: &[BagTopic]) -> std::io::Result<()> {
    fn field(out: &mut Vec<u8>, name: &str, value: &[u8]) {
        out.extend(((name.len() + 1 + value.len()) as u32).to_le_bytes());
        out.extend(name.as_bytes());
        out.push(b'=');
        out.extend(value);
    }
    fn record(out: &mut Vec<u8>, header: &[u8], data: &[u8]) {
        out.extend((header.len() as u32).to_le_bytes());
        out.extend(header);
        out.extend((data.len() as u32).to_le_bytes());
        out.extend(data);
    }
    let time = |t: f64| {
        let s = t.floor();
        let mut b = (s as u32).to_le_bytes().to_vec();
        b.extend((((t - s) * 1e9).round() as u32).to_le_bytes());
        b
    };
    let connection = |out: &mut Vec<u8>, id: u32, topic: &str, tp: &str| {
        let mut h = Vec::new();
        field(&mut h, "op", &[0x07]);
        field(&mut h, "conn", &id.to_le_bytes());
        field(&mut h, "topic", topic.as_bytes());
        let mut d = Vec::new();
        field(&mut d, "topic", topic.as_bytes());
        field(&mut d, "type", tp.as_bytes());
        let md5 = match tp {
            "sensor_msgs/Imu" => "6a62c6daae103f4ff57a132d6f95cec2",
            "sensor_msgs/MagneticField" => "2f3b0b43eed0c9501de0fa3ff89a45aa",
            _ => "00000000000000000000000000000000",
        };
        field(&mut d, "md5sum", md5.as_bytes());
        field(&mut d, "message_definition", format!("# {tp}").as_bytes());
        record(out, &h, &d);
    };
    // The chunk: connections, then the messages in time order.
    let mut chunk = Vec::new();
    for (id, (topic, tp, _)) in topics.iter().enumerate() {
        connection(&mut chunk, id as u32, topic, tp);
    }
    let mut all: Vec<(f64, u32, &[u8])> = topics
        .iter()
        .enumerate()
        .flat_map(|(id, (_, _, msgs))| msgs.iter().map(move |(t, m)| (*t, id as u32, m.as_slice())))
        .collect();
    all.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut index: Vec<Vec<(f64, u32)>> = vec![Vec::new(); topics.len()];
    for (t, id, m) in &all {
        index[*id as usize].push((*t, chunk.len() as u32));
        let mut h = Vec::new();
        field(&mut h, "op", &[0x02]);
        field(&mut h, "conn", &id.to_le_bytes());
        field(&mut h, "time", &time(*t));
        record(&mut chunk, &h, m);
    }
    let (start, end) = (all.first().map_or(0.0, |m| m.0), all.last().map_or(0.0, |m| m.0));
    let mut out = b"#ROSBAG V2.0\n".to_vec();
    let header_at = out.len();
    let bag_header = |index_pos: u64| {
        let mut h = Vec::new();
        field(&mut h, "op", &[0x03]);
        field(&mut h, "index_pos", &index_pos.to_le_bytes());
        field(&mut h, "conn_count", &(topics.len() as u32).to_le_bytes());
        field(&mut h, "chunk_count", &1u32.to_le_bytes());
        let mut r = Vec::new();
        // rosbag pads the header record to 4096 bytes.
        let pad = 4096 - (4 + h.len() + 4);
        record(&mut r, &h, &vec![b' '; pad]);
        r
    };
    out.extend(bag_header(0));
    let chunk_pos = out.len() as u64;
    let mut h = Vec::new();
    field(&mut h, "op", &[0x05]);
    field(&mut h, "compression", b"none");
    field(&mut h, "size", &(chunk.len() as u32).to_le_bytes());
    record(&mut out, &h, &chunk);
    for (id, entries) in index.iter().enumerate() {
        let mut h = Vec::new();
        field(&mut h, "op", &[0x04]);
        field(&mut h, "ver", &1u32.to_le_bytes());
        field(&mut h, "conn", &(id as u32).to_le_bytes());
        field(&mut h, "count", &(entries.len() as u32).to_le_bytes());
        let mut d = Vec::new();
        for (t, off) in entries {
            d.extend(time(*t));
            d.extend(off.to_le_bytes());
        }
        record(&mut out, &h, &d);
    }
    let index_pos = out.len() as u64;
    for (id, (topic, tp, _)) in topics.iter().enumerate() {
        connection(&mut out, id as u32, topic, tp);
    }
    let mut h = Vec::new();
    field(&mut h, "op", &[0x06]);
    field(&mut h, "ver", &1u32.to_le_bytes());
    field(&mut h, "chunk_pos", &chunk_pos.to_le_bytes());
    field(&mut h, "start_time", &time(start));
    field(&mut h, "end_time", &time(end));
    field(&mut h, "count", &(topics.len() as u32).to_le_bytes());
    let mut d = Vec::new();
    for (id, entries) in index.iter().enumerate() {
        d.extend((id as u32).to_le_bytes());
        d.extend((entries.len() as u32).to_le_bytes());
    }
    record(&mut out, &h, &d);
    let header = bag_header(index_pos);
    out[header_at..header_at + header.len()].copy_from_slice(&header);
    std::fs::write(path, out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The fuzzer's first finding (`fuzz/corpus/bags/` keeps it): MCAP's magic and one record
    /// whose opcode and length are all ones. The mcap crate panicked on it.
    #[test]
    fn a_record_longer_than_anything_is_a_damaged_bag_not_a_panic() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("damaged.mcap");
        let mut bytes = b"\x89MCAP0\r\n".to_vec();
        bytes.extend([0xFF; 10]);
        std::fs::write(&path, &bytes).unwrap();
        let e = crate::io::text::read_recording(&path, &Default::default()).unwrap_err().to_string();
        assert!(e.contains("damaged.mcap") && e.contains("the bag is damaged"), "{e}");
        assert!(list_topics(&path).is_err());
        // The second: a channel record whose topic string declares 4 GB, in a 30-byte file.
        // The mcap crate reserves that much (untouched) and then refuses the record.
        let mut bytes = b"\x89MCAP0\r\n".to_vec();
        bytes.extend([0x04, 0x09, 0, 0, 0, 0, 0, 0, 0, 0, 0x2f, 0x2f, 0x2f, 0x85, 0xff, 0x29, 0xef, 0x3a]);
        bytes.extend([0, 0, 0, 0, 0, 0, 0, 0x09]);
        std::fs::write(&path, &bytes).unwrap();
        let e = crate::io::text::read_recording(&path, &Default::default()).unwrap_err().to_string();
        assert!(e.contains("damaged"), "{e}");
    }

    #[test]
    fn cdr_round_trip_with_padding() {
        for frame in ["", "imu", "imu_link_7"] {
            let b = encode_imu(12.25, frame, [0.1, -0.2, 0.3], [0.0, 9.8, -1.5]);
            let m = decode_imu(&b).unwrap();
            assert_eq!(m.angular_velocity, [0.1, -0.2, 0.3]);
            assert_eq!(m.linear_acceleration, [0.0, 9.8, -1.5]);
            assert!((m.stamp_s - 12.25).abs() < 1e-9);
            assert!(decode_imu(&b[..b.len() - 80]).is_none(), "a short message is refused");
        }
    }
}
