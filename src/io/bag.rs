//! ROS 2 bags in MCAP: the `sensor_msgs/msg/Imu` messages of one topic as a recording.
//!
//! Each message is CDR (a 4-byte encapsulation header, then little- or big-endian fields
//! aligned to their size from the start of the body): `header` (`stamp.sec` i32,
//! `stamp.nanosec` u32, `frame_id` string), `orientation` (4 f64), its covariance (9),
//! `angular_velocity` (3 f64, rad/s), its covariance (9), `linear_acceleration` (3 f64,
//! m/s²), its covariance (9). Times come from the header stamps (the log time when a stamp
//! is zero), counted from the first message. Units follow ROS (REP 103): m/s² and rad/s.
//!
//! The file is read whole into memory (MCAP's index sits at its end).

use std::collections::BTreeMap;
use std::path::Path;

use super::text::ReadError;
use crate::calib::recording::{GyroUnits, Recording, Units};

/// The IMU message's schema names (ROS 2, and ROS 1 style).
const IMU_SCHEMAS: [&str; 2] = ["sensor_msgs/msg/Imu", "sensor_msgs/Imu"];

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
    let mut b = vec![0x00, 0x01, 0x00, 0x00];
    let pad = |b: &mut Vec<u8>, n: usize| {
        while (b.len() - 4) % n != 0 {
            b.push(0);
        }
    };
    let sec = stamp_s.floor();
    b.extend((sec as i32).to_le_bytes());
    b.extend((((stamp_s - sec) * 1e9).round() as u32).to_le_bytes());
    b.extend((frame_id.len() as u32 + 1).to_le_bytes());
    b.extend(frame_id.as_bytes());
    b.push(0);
    let put = |b: &mut Vec<u8>, vals: &[f64]| {
        for v in vals {
            pad(b, 8);
            b.extend(v.to_le_bytes());
        }
    };
    put(&mut b, &[0.0, 0.0, 0.0, 1.0]);
    put(&mut b, &[0.0; 9]);
    put(&mut b, &gyro);
    put(&mut b, &[0.0; 9]);
    put(&mut b, &acc);
    put(&mut b, &[0.0; 9]);
    b
}

/// Read the IMU topic of an MCAP bag: `topic`, or the only IMU topic there is.
pub fn read_mcap(path: &Path, topic: Option<&str>) -> Result<Recording, ReadError> {
    let name = path.display().to_string();
    let file_err = |message: String| ReadError::File { path: name.clone(), message };
    let bytes = std::fs::read(path).map_err(|cause| ReadError::Io { path: name.clone(), cause })?;
    // First pass: which topics carry IMU messages, and how many.
    let mut topics: BTreeMap<String, (String, usize)> = BTreeMap::new();
    let stream = mcap::MessageStream::new(&bytes).map_err(|e| file_err(format!("not a readable MCAP bag: {e}")))?;
    let mut messages = Vec::new();
    for m in stream {
        let m = m.map_err(|e| file_err(format!("the bag is truncated or damaged: {e}")))?;
        let schema = m.channel.schema.as_ref().map(|s| s.name.clone()).unwrap_or_default();
        let entry = topics.entry(m.channel.topic.clone()).or_insert((schema, 0));
        entry.1 += 1;
        messages.push(m);
    }
    let imu: Vec<&String> =
        topics.iter().filter(|(_, (s, _))| IMU_SCHEMAS.contains(&s.as_str())).map(|(t, _)| t).collect();
    let listing = || topics.iter().map(|(t, (s, n))| format!("{t} ({s}, {n} messages)")).collect::<Vec<_>>().join(", ");
    let chosen = match topic {
        Some(t) if imu.iter().any(|i| i.as_str() == t) => t.to_string(),
        Some(t) => return Err(file_err(format!("no sensor_msgs/Imu topic '{t}' in the bag; it has: {}", listing()))),
        None => match imu.as_slice() {
            [one] => one.to_string(),
            [] => return Err(file_err(format!("no sensor_msgs/Imu topic in the bag; it has: {}", listing()))),
            _ => {
                return Err(file_err(format!(
                    "the bag has several IMU topics: give --topic, one of {}",
                    imu.iter().map(|s| s.as_str()).collect::<Vec<_>>().join(", ")
                )));
            }
        },
    };
    let mut rec = Recording { units: Some(Units::Mps2), read_units: Some(Units::Mps2), ..Default::default() };
    let mut gyro = Vec::new();
    let mut first: Option<f64> = None;
    for (k, m) in messages.iter().filter(|m| m.channel.topic == chosen).enumerate() {
        if m.channel.message_encoding != "cdr" {
            return Err(file_err(format!(
                "{chosen}: messages are in '{}', not CDR: only ROS 2 CDR messages are read",
                m.channel.message_encoding
            )));
        }
        let msg = decode_imu(&m.data).ok_or_else(|| {
            file_err(format!("{chosen}: message {} is not a sensor_msgs/Imu in CDR (too short)", k + 1))
        })?;
        let t = if msg.stamp_s > 0.0 { msg.stamp_s } else { m.log_time as f64 * 1e-9 };
        let t0 = *first.get_or_insert(t);
        rec.times.push(t - t0);
        rec.acc.push(msg.linear_acceleration);
        gyro.push(msg.angular_velocity);
    }
    let n = rec.times.len();
    if n < 2 {
        return Err(file_err(format!("{chosen}: {n} IMU message(s): too few to read as a recording")));
    }
    if let Some(i) = rec.times.windows(2).position(|w| w[1] < w[0]) {
        return Err(file_err(format!("{chosen}: the stamps go backwards after message {}", i + 1)));
    }
    let span = rec.times[n - 1] - rec.times[0];
    rec.rate_hz = if span > 0.0 { (n - 1) as f64 / span } else { 0.0 };
    rec.gyro = Some(gyro);
    rec.gyro_units = Some(GyroUnits::Rad);
    rec.notices.push(format!(
        "{name}: ROS 2 bag, topic {chosen}: {n} sensor_msgs/Imu messages at {:.2} Hz (m/s² and rad/s; t = 0 at the first stamp, {:.3} s)",
        rec.rate_hz,
        first.unwrap_or(0.0)
    ));
    if rec.rate_hz <= 0.0 {
        return Err(file_err(format!("{chosen}: every stamp is equal: the bag has no time line")));
    }
    Ok(rec)
}

#[cfg(test)]
mod tests {
    use super::*;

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
