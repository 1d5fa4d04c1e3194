//! Xsens' binary protocol (XBus) as an MTi speaks it over a serial port: frames
//! `FA FF MID LEN [EXT-LEN] DATA CS`, the MTData2 measurement message and the few
//! configuration messages Plumb sends. Everything multi-byte is big-endian.
//!
//! The decoder resynchronises by itself: bytes before a preamble are skipped and counted,
//! a frame whose checksum fails or whose length is absurd costs that frame only (the scan
//! goes on from the byte after its preamble, so a real frame hidden behind a stray 0xFA is
//! still found), and it never holds more than one longest frame of bytes.
//!
//! Written here rather than taken from the `xsens-mti` crate: that crate decodes no
//! Temperature or RawAccGyrMagTemp items, and its decoder drops the bytes of a false start
//! instead of scanning them again. The test vectors are the golden packets recorded from
//! an MTi-300 (`tests/xbus.rs`).

/// Preamble of every frame.
pub const PREAMBLE: u8 = 0xFA;
/// Bus id of host ↔ MTi messages ("master device").
pub const BUS_ID: u8 = 0xFF;
/// Longest payload accepted; longer lengths are taken as garbage (public decoders cap it here).
pub const MAX_PAYLOAD: usize = 2048;
/// Longest frame: preamble, bus id, MID, 0xFF, two length bytes, payload, checksum.
pub const MAX_FRAME: usize = MAX_PAYLOAD + 7;

/// Message ids used by Plumb (a reply is the request's id plus one).
pub mod mid {
    pub const REQ_DID: u8 = 0x00;
    pub const DEVICE_ID: u8 = 0x01;
    pub const INIT_MT: u8 = 0x02;
    pub const REQ_CONFIGURATION: u8 = 0x0C;
    pub const GO_TO_MEASUREMENT: u8 = 0x10;
    pub const GO_TO_MEASUREMENT_ACK: u8 = 0x11;
    pub const REQ_FW_REV: u8 = 0x12;
    pub const FIRMWARE_REV: u8 = 0x13;
    pub const REQ_PRODUCT_CODE: u8 = 0x1C;
    pub const PRODUCT_CODE: u8 = 0x1D;
    pub const GO_TO_CONFIG: u8 = 0x30;
    pub const GO_TO_CONFIG_ACK: u8 = 0x31;
    pub const MTDATA2: u8 = 0x36;
    pub const WAKE_UP: u8 = 0x3E;
    pub const WAKE_UP_ACK: u8 = 0x3F;
    pub const ERROR: u8 = 0x42;
    /// SetOutputConfiguration with items; with an empty payload it asks for the one in force.
    pub const SET_OUTPUT_CONFIGURATION: u8 = 0xC0;
    pub const OUTPUT_CONFIGURATION: u8 = 0xC1;
}

/// MTData2 data ids (group and type; the low nibble carries precision and coordinates).
pub mod did {
    pub const TEMPERATURE: u16 = 0x0810;
    pub const PACKET_COUNTER: u16 = 0x1020;
    pub const SAMPLE_TIME_FINE: u16 = 0x1060;
    pub const QUATERNION: u16 = 0x2010;
    pub const BARO_PRESSURE: u16 = 0x3010;
    pub const DELTA_V: u16 = 0x4010;
    pub const ACCELERATION: u16 = 0x4020;
    pub const FREE_ACCELERATION: u16 = 0x4030;
    pub const RATE_OF_TURN: u16 = 0x8020;
    pub const DELTA_Q: u16 = 0x8030;
    pub const RAW_ACC_GYR_MAG_TEMP: u16 = 0xA010;
    pub const MAGNETIC_FIELD: u16 = 0xC020;
    pub const STATUS_WORD: u16 = 0xE020;
}

/// The readable name of a data id, for the device panel.
pub fn did_name(id: u16) -> String {
    let name = match id & 0xFFF0 {
        did::TEMPERATURE => "Temperature",
        did::PACKET_COUNTER => "PacketCounter",
        did::SAMPLE_TIME_FINE => "SampleTimeFine",
        0x1070 => "SampleTimeCoarse",
        0x1010 => "UtcTime",
        did::QUATERNION => "Quaternion",
        0x2020 => "RotationMatrix",
        0x2030 => "EulerAngles",
        did::BARO_PRESSURE => "BaroPressure",
        did::DELTA_V => "DeltaV",
        did::ACCELERATION => "Acceleration",
        did::FREE_ACCELERATION => "FreeAcceleration",
        did::RATE_OF_TURN => "RateOfTurn",
        did::DELTA_Q => "DeltaQ",
        did::RAW_ACC_GYR_MAG_TEMP => "RawAccGyrMagTemp",
        did::MAGNETIC_FIELD => "MagneticField",
        did::STATUS_WORD => "StatusWord",
        _ => return format!("0x{id:04X}"),
    };
    name.to_string()
}

/// The checksum that makes `BID + MID + LEN… + DATA + CS ≡ 0 (mod 256)`.
fn checksum(header_and_data: &[u8]) -> u8 {
    header_and_data.iter().fold(0u8, |s, b| s.wrapping_add(*b)).wrapping_neg()
}

/// A whole frame for `mid` with `data` (extended length above 254 bytes).
pub fn frame(mid: u8, data: &[u8]) -> Vec<u8> {
    let mut f = Vec::with_capacity(data.len() + 7);
    f.extend([PREAMBLE, BUS_ID, mid]);
    if data.len() < 0xFF {
        f.push(data.len() as u8);
    } else {
        f.push(0xFF);
        f.extend((data.len() as u16).to_be_bytes());
    }
    f.extend_from_slice(data);
    let cs = checksum(&f[1..]);
    f.push(cs);
    f
}

/// One decoded frame, borrowed from the decoder.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame<'a> {
    pub mid: u8,
    pub data: &'a [u8],
}

/// What the decoder has seen, for the device panel.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct DecodeStats {
    /// Frames whose checksum verified.
    pub frames: u64,
    /// Frames that failed their checksum.
    pub bad_checksum: u64,
    /// Lengths above [`MAX_PAYLOAD`] (garbage read as a header).
    pub bad_length: u64,
    /// Bytes skipped looking for a preamble.
    pub skipped_bytes: u64,
}

impl DecodeStats {
    /// Frames lost: failed checksums and absurd lengths.
    pub fn bad_frames(&self) -> u64 {
        self.bad_checksum + self.bad_length
    }
}

/// A resynchronising frame decoder over a byte stream.
#[derive(Debug, Default)]
pub struct Decoder {
    buf: Vec<u8>,
    start: usize,
    pub stats: DecodeStats,
}

impl Decoder {
    pub fn new() -> Self {
        Self { buf: Vec::with_capacity(2 * MAX_FRAME), start: 0, stats: DecodeStats::default() }
    }

    /// Bytes held waiting for the rest of a frame (never more than [`MAX_FRAME`] after a call).
    pub fn pending(&self) -> usize {
        self.buf.len() - self.start
    }

    /// Feed bytes; every complete frame is handed to `on_frame` in order.
    pub fn feed(&mut self, bytes: &[u8], mut on_frame: impl FnMut(Frame<'_>)) {
        // Frames that lie whole in `bytes` with nothing held are decoded in place.
        let mut rest = bytes;
        if self.pending() == 0 {
            let used = scan(rest, &mut self.stats, &mut on_frame);
            rest = &rest[used..];
            if rest.is_empty() {
                return;
            }
        }
        if self.start > 0 && self.start == self.buf.len() {
            self.buf.clear();
            self.start = 0;
        }
        self.buf.extend_from_slice(rest);
        let used = scan(&self.buf[self.start..], &mut self.stats, &mut on_frame);
        self.start += used;
        if self.start == self.buf.len() {
            self.buf.clear();
            self.start = 0;
        } else if self.start > MAX_FRAME {
            self.buf.drain(..self.start);
            self.start = 0;
        }
    }
}

/// Decode every complete frame at the front of `b`; returns the bytes consumed (what is
/// left is the start of a frame still arriving, at most [`MAX_FRAME`] bytes).
fn scan(b: &[u8], stats: &mut DecodeStats, on_frame: &mut impl FnMut(Frame<'_>)) -> usize {
    let mut i = 0;
    loop {
        // Find FA FF.
        let Some(p) = memchr::memchr(PREAMBLE, &b[i..]) else {
            stats.skipped_bytes += (b.len() - i) as u64;
            return b.len();
        };
        stats.skipped_bytes += p as u64;
        i += p;
        if b.len() - i < 2 {
            return i;
        }
        if b[i + 1] != BUS_ID {
            stats.skipped_bytes += 1;
            i += 1;
            continue;
        }
        if b.len() - i < 4 {
            return i;
        }
        let (len, head) = if b[i + 3] == 0xFF {
            if b.len() - i < 6 {
                return i;
            }
            (u16::from_be_bytes([b[i + 4], b[i + 5]]) as usize, 6)
        } else {
            (b[i + 3] as usize, 4)
        };
        if len > MAX_PAYLOAD {
            stats.bad_length += 1;
            i += 1;
            continue;
        }
        let total = head + len + 1;
        if b.len() - i < total {
            return i;
        }
        let f = &b[i..i + total];
        if f[1..].iter().fold(0u8, |s, x| s.wrapping_add(*x)) != 0 {
            stats.bad_checksum += 1;
            i += 1;
            continue;
        }
        stats.frames += 1;
        on_frame(Frame { mid: f[2], data: &f[head..total - 1] });
        i += total;
    }
}

/// The numeric format of an MTData2 value (the data id's two low bits).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Precision {
    Float32,
    Fp1220,
    Fp1632,
    Float64,
}

impl Precision {
    pub fn of(id: u16) -> Self {
        match id & 0x3 {
            0 => Precision::Float32,
            1 => Precision::Fp1220,
            2 => Precision::Fp1632,
            _ => Precision::Float64,
        }
    }

    fn bytes(self) -> usize {
        match self {
            Precision::Float32 | Precision::Fp1220 => 4,
            Precision::Fp1632 => 6,
            Precision::Float64 => 8,
        }
    }
}

/// One MTData2 item: its data id and its bytes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Item<'a> {
    pub id: u16,
    pub data: &'a [u8],
}

/// An MTData2 payload that does not split into whole items.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("MTData2 item 0x{id:04X} at byte {at} says {size} bytes but only {left} are left")]
pub struct ItemError {
    pub id: u16,
    pub at: usize,
    pub size: usize,
    pub left: usize,
}

/// The items of an MTData2 payload, in order.
pub fn items(payload: &[u8]) -> impl Iterator<Item = Result<Item<'_>, ItemError>> {
    let mut at = 0;
    std::iter::from_fn(move || {
        if at >= payload.len() {
            return None;
        }
        if payload.len() - at < 3 {
            let e = ItemError { id: 0, at, size: 3, left: payload.len() - at };
            at = payload.len();
            return Some(Err(e));
        }
        let id = u16::from_be_bytes([payload[at], payload[at + 1]]);
        let size = payload[at + 2] as usize;
        let left = payload.len() - at - 3;
        if size > left {
            at = payload.len();
            return Some(Err(ItemError { id, at, size, left }));
        }
        let item = Item { id, data: &payload[at + 3..at + 3 + size] };
        at += 3 + size;
        Some(Ok(item))
    })
}

fn be_u32(b: &[u8]) -> u32 {
    u32::from_be_bytes([b[0], b[1], b[2], b[3]])
}

impl Item<'_> {
    /// The item's numbers. The format comes from the data id when its size fits it,
    /// else from the size alone (SIZE is trusted over the id): 4 bytes a Float32, 6 an
    /// Fp16.32, 8 a Float64 per component.
    pub fn floats(&self) -> Vec<f64> {
        let mut p = Precision::of(self.id);
        let n = self.data.len();
        if !n.is_multiple_of(p.bytes()) {
            p = if n.is_multiple_of(8) && !n.is_multiple_of(6) && !n.is_multiple_of(4) {
                Precision::Float64
            } else if n.is_multiple_of(4) {
                Precision::Float32
            } else if n.is_multiple_of(6) {
                Precision::Fp1632
            } else {
                return Vec::new();
            };
        }
        self.data
            .chunks_exact(p.bytes())
            .map(|c| match p {
                Precision::Float32 => f32::from_bits(be_u32(c)) as f64,
                Precision::Fp1220 => be_u32(c) as i32 as f64 / (1u64 << 20) as f64,
                Precision::Fp1632 => {
                    let frac = be_u32(c) as f64 / 4_294_967_296.0;
                    i16::from_be_bytes([c[4], c[5]]) as f64 + frac
                }
                Precision::Float64 => {
                    f64::from_bits(u64::from_be_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]))
                }
            })
            .collect()
    }

    /// The item as an unsigned integer of its own size (1, 2 or 4 bytes).
    pub fn unsigned(&self) -> Option<u32> {
        match self.data {
            [a] => Some(*a as u32),
            [a, b] => Some(u16::from_be_bytes([*a, *b]) as u32),
            [a, b, c, d] => Some(u32::from_be_bytes([*a, *b, *c, *d])),
            _ => None,
        }
    }

    fn vector(&self) -> Option<[f64; 3]> {
        match self.floats()[..] {
            [x, y, z] => Some([x, y, z]),
            _ => None,
        }
    }
}

/// The raw (uncalibrated) output: unsigned 16-bit counts and the temperature.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RawImu {
    pub acc: [u16; 3],
    pub gyro: [u16; 3],
    pub mag: [u16; 3],
    /// Signed 1/256 °C, as the device sends it.
    pub temp_raw: i16,
}

impl RawImu {
    /// Temperature, °C (the count is in 1/256 °C).
    pub fn temp_c(&self) -> f64 {
        self.temp_raw as f64 / 256.0
    }
}

/// StatusWord bits that say a sample was clipped: accelerometer x, y, z (8–10),
/// gyroscope x, y, z (11–13) and the clip flag (19).
pub const CLIPPING_BITS: u32 = 0b11_1111 << 8 | 1 << 19;

/// What Plumb takes from one MTData2 message.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Mtdata2 {
    pub packet_counter: Option<u16>,
    /// 10 kHz ticks, wrapping at 2³².
    pub sample_time_fine: Option<u32>,
    /// Calibrated acceleration, m/s², sensor frame.
    pub acc: Option<[f64; 3]>,
    /// Calibrated rate of turn, rad/s, sensor frame.
    pub gyro: Option<[f64; 3]>,
    /// °C.
    pub temp_c: Option<f64>,
    /// The magnetic field in the device's arbitrary units (normalised to the field where it
    /// was calibrated at the factory: about 1), sensor frame.
    pub mag: Option<[f64; 3]>,
    pub status: Option<u32>,
    pub raw: Option<RawImu>,
}

impl Mtdata2 {
    /// Parse an MTData2 payload.
    pub fn parse(payload: &[u8]) -> Result<Self, ItemError> {
        let mut m = Mtdata2::default();
        for item in items(payload) {
            let item = item?;
            match item.id & 0xFFF0 {
                did::PACKET_COUNTER => m.packet_counter = item.unsigned().map(|v| v as u16),
                did::SAMPLE_TIME_FINE => m.sample_time_fine = item.unsigned(),
                did::ACCELERATION => m.acc = item.vector(),
                did::RATE_OF_TURN => m.gyro = item.vector(),
                did::TEMPERATURE => m.temp_c = item.floats().first().copied(),
                did::MAGNETIC_FIELD => m.mag = item.vector(),
                did::STATUS_WORD => m.status = item.unsigned(),
                did::RAW_ACC_GYR_MAG_TEMP if item.data.len() == 20 => {
                    let u = |k: usize| u16::from_be_bytes([item.data[2 * k], item.data[2 * k + 1]]);
                    m.raw = Some(RawImu {
                        acc: [u(0), u(1), u(2)],
                        gyro: [u(3), u(4), u(5)],
                        mag: [u(6), u(7), u(8)],
                        temp_raw: u(9) as i16,
                    });
                }
                _ => {} // orientation, free acceleration, …: not used
            }
        }
        Ok(m)
    }

    /// The StatusWord says a sensor clipped in this sample.
    pub fn clipped(&self) -> bool {
        self.status.is_some_and(|s| s & CLIPPING_BITS != 0)
    }
}

impl Mtdata2 {
    /// The MTData2 payload of these items (for the virtual MTi and tests), values as Float32.
    pub fn payload(&self) -> Vec<u8> {
        let mut p = Vec::with_capacity(64);
        let mut item = |id: u16, bytes: &[u8]| {
            p.extend(id.to_be_bytes());
            p.push(bytes.len() as u8);
            p.extend_from_slice(bytes);
        };
        let f32s = |v: &[f64]| v.iter().flat_map(|x| (*x as f32).to_be_bytes()).collect::<Vec<u8>>();
        if let Some(c) = self.packet_counter {
            item(did::PACKET_COUNTER, &c.to_be_bytes());
        }
        if let Some(t) = self.sample_time_fine {
            item(did::SAMPLE_TIME_FINE, &t.to_be_bytes());
        }
        if let Some(a) = self.acc {
            item(did::ACCELERATION, &f32s(&a));
        }
        if let Some(g) = self.gyro {
            item(did::RATE_OF_TURN, &f32s(&g));
        }
        if let Some(t) = self.temp_c {
            item(did::TEMPERATURE, &f32s(&[t]));
        }
        if let Some(v) = self.mag {
            item(did::MAGNETIC_FIELD, &f32s(&v));
        }
        if let Some(r) = self.raw {
            let mut b = Vec::with_capacity(20);
            for v in r.acc.iter().chain(&r.gyro).chain(&r.mag) {
                b.extend(v.to_be_bytes());
            }
            b.extend(r.temp_raw.to_be_bytes());
            item(did::RAW_ACC_GYR_MAG_TEMP, &b);
        }
        if let Some(s) = self.status {
            item(did::STATUS_WORD, &s.to_be_bytes());
        }
        p
    }
}

/// An output configuration: (data id, rate in Hz; 0xFFFF = with every sample).
pub type OutputConfig = Vec<(u16, u16)>;

/// Encode an output configuration as SetOutputConfiguration's payload.
pub fn encode_output_config(config: &[(u16, u16)]) -> Vec<u8> {
    config.iter().flat_map(|(id, hz)| id.to_be_bytes().into_iter().chain(hz.to_be_bytes())).collect()
}

/// Decode an OutputConfiguration payload; `None` if it is not whole pairs.
pub fn decode_output_config(data: &[u8]) -> Option<OutputConfig> {
    data.len().is_multiple_of(4).then(|| {
        data.chunks_exact(4).map(|c| (u16::from_be_bytes([c[0], c[1]]), u16::from_be_bytes([c[2], c[3]]))).collect()
    })
}

/// An output configuration in words: `Acceleration 100 Hz, PacketCounter every sample, …`.
pub fn describe_output_config(config: &[(u16, u16)]) -> String {
    if config.is_empty() {
        return "nothing".into();
    }
    config
        .iter()
        .map(|(id, hz)| match *hz {
            0xFFFF => format!("{} every sample", did_name(*id)),
            hz => format!("{} {hz} Hz", did_name(*id)),
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// An output configuration as one line per rate: `100 Hz: Acceleration, RateOfTurn`,
/// `every sample: PacketCounter, StatusWord` (short lines for the device panel).
pub fn output_config_by_rate(config: &[(u16, u16)]) -> Vec<String> {
    let mut rates: Vec<u16> = config.iter().map(|(_, hz)| *hz).collect();
    rates.sort_unstable_by(|a, b| b.cmp(a));
    rates.dedup();
    rates
        .into_iter()
        .map(|r| {
            let names: Vec<String> = config.iter().filter(|(_, hz)| *hz == r).map(|(id, _)| did_name(*id)).collect();
            let when = if r == 0xFFFF { "every sample".to_string() } else { format!("{r} Hz") };
            format!("{when}: {}", names.join(", "))
        })
        .collect()
}

/// The firmware revision as `1.8.2 build 37 rev 70964`.
pub fn describe_firmware(data: &[u8]) -> Option<String> {
    match data {
        [major, minor, rev, rest @ ..] if rest.len() >= 8 => {
            Some(format!("{major}.{minor}.{rev} build {} rev {}", be_u32(&rest[..4]), be_u32(&rest[4..8])))
        }
        [major, minor, rev, ..] => Some(format!("{major}.{minor}.{rev}")),
        _ => None,
    }
}

/// The product code: ASCII, padded with spaces or zeros.
pub fn describe_product_code(data: &[u8]) -> String {
    String::from_utf8_lossy(data).trim_matches(|c: char| c == '\0' || c.is_whitespace()).to_string()
}

/// The device id as Xsens writes it (8 hex digits).
pub fn describe_device_id(data: &[u8]) -> Option<String> {
    match data {
        [a, b, c, d] => Some(format!("{:08X}", u32::from_be_bytes([*a, *b, *c, *d]))),
        [..] if data.len() == 8 => Some(data.iter().map(|b| format!("{b:02X}")).collect()),
        _ => None,
    }
}

/// An Error message's code in words (MT Low-Level Communication Protocol).
pub fn error_in_words(data: &[u8]) -> String {
    let Some(&code) = data.first() else { return "error without a code".into() };
    let what = match code {
        0x03 => "the period sent is out of range",
        0x04 => "the message sent is invalid",
        0x1E => "timer overflow: the configured rate is too high for this baud rate",
        0x20 => "the requested baud rate is not valid",
        0x21 => "a parameter sent is invalid or out of range",
        0x28 => "device error (try updating the firmware)",
        0x29 => "data overflow: the device produces more than the port carries",
        0x2A => "buffer overflow",
        _ => "an error the protocol does not name",
    };
    format!("error 0x{code:02X}: {what}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_payload_frames_have_the_documented_checksums() {
        assert_eq!(frame(mid::GO_TO_CONFIG, &[]), [0xFA, 0xFF, 0x30, 0x00, 0xD1]);
        assert_eq!(frame(mid::GO_TO_MEASUREMENT, &[]), [0xFA, 0xFF, 0x10, 0x00, 0xF1]);
        assert_eq!(frame(mid::WAKE_UP_ACK, &[]), [0xFA, 0xFF, 0x3F, 0x00, 0xC2]);
        assert_eq!(frame(mid::REQ_DID, &[]), [0xFA, 0xFF, 0x00, 0x00, 0x01]);
    }

    #[test]
    fn extended_length_round_trips() {
        let data: Vec<u8> = (0..1320u32).map(|i| (i * 7) as u8).collect();
        let f = frame(0x91, &data);
        assert_eq!(&f[3..6], &[0xFF, 0x05, 0x28]);
        let mut d = Decoder::new();
        let mut got = Vec::new();
        d.feed(&f, |fr| got.push((fr.mid, fr.data.to_vec())));
        assert_eq!(got, vec![(0x91, data)]);
    }

    #[test]
    fn a_frame_split_anywhere_decodes_once() {
        let f = frame(mid::MTDATA2, &[0x10, 0x20, 0x02, 0x12, 0x34]);
        for cut in 0..f.len() {
            let mut d = Decoder::new();
            let mut n = 0;
            d.feed(&f[..cut], |_| n += 1);
            d.feed(&f[cut..], |_| n += 1);
            assert_eq!(n, 1, "cut at {cut}");
            assert_eq!(d.stats.bad_frames(), 0);
        }
    }

    #[test]
    fn an_absurd_length_costs_one_frame_and_memory_stays_bounded() {
        let good = frame(mid::MTDATA2, &[0x10, 0x20, 0x02, 0, 1]);
        let mut stream = vec![0xFA, 0xFF, 0x36, 0xFF, 0x7F, 0xFF]; // 32767 bytes announced
        stream.extend(&good);
        let mut d = Decoder::new();
        let mut n = 0;
        d.feed(&stream, |_| n += 1);
        assert_eq!((n, d.stats.bad_length), (1, 1));
        // Garbage without a single preamble is dropped as it comes.
        d.feed(&vec![0x55; 100_000], |_| n += 1);
        assert_eq!(d.pending(), 0);
        assert_eq!(d.stats.skipped_bytes, 6 - 1 + 100_000);
    }

    #[test]
    fn magnetic_field_round_trips_and_reaches_the_sample() {
        // MagneticField (0xC020, Float32, the device's arbitrary units) beside the acceleration.
        let m = Mtdata2 { acc: Some([0.1, 0.2, 9.8]), mag: Some([0.5, -0.25, 0.75]), ..Default::default() };
        let p = m.payload();
        assert!(p.windows(3).any(|w| w == [0xC0, 0x20, 12]), "{p:02X?}");
        let back = Mtdata2::parse(&p).unwrap();
        assert_eq!(back.mag, Some([0.5, -0.25, 0.75]));
        let mut session = crate::source::xsens::XsensSession::new(Default::default());
        let sample = session.sample(&back).expect("a sample");
        assert_eq!(sample.mag, Some([0.5, -0.25, 0.75]));
        // The output Plumb sets asks for it, at the rate of the rest.
        let wanted = crate::source::xsens::XsensOptions::default().wanted().unwrap();
        assert!(wanted.contains(&(did::MAGNETIC_FIELD, 100)), "{wanted:?}");
    }

    #[test]
    fn fp1632_follows_the_documented_layout() {
        let it = Item { id: 0x0812, data: &[0x60, 0, 0, 0, 0, 0x18] };
        assert_eq!(it.floats(), vec![24.375]);
        let it = Item { id: 0x8032, data: &[0xFF, 0xE3, 0xE0, 0xC4, 0xFF, 0xFF] };
        assert!((it.floats()[0] + 0.000429107808).abs() < 1e-11);
    }

    #[test]
    fn error_codes_are_said_in_words() {
        assert!(error_in_words(&[0x21]).contains("parameter"));
        assert!(error_in_words(&[0x77]).contains("0x77"));
    }
}
