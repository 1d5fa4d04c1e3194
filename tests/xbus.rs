//! The XBus decoder against the golden packets recorded from an MTi-300
//! (`shared/data/xsens_packets/golden_packets.md`): every MTData2 item decodes to the
//! value the file lists, every checksum the file marks as verified is accepted and the
//! three it marks as wrong upstream are refused; the configuration messages Plumb sends
//! are byte for byte the recorded ones.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use plumb::source::xbus::{self, Decoder, Frame, Mtdata2, did, mid};

fn golden() -> String {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data/xsens_packets/golden_packets.md");
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn hex(text: &str) -> Vec<u8> {
    text.split_whitespace().map(|h| u8::from_str_radix(h, 16).unwrap_or_else(|_| panic!("not hex: {h}"))).collect()
}

/// (data id, size, numbers as printed with the decimals printed of each)
type Row = (u16, usize, Vec<(f64, usize)>);

/// The ```hex blocks after each `### Pn`/`### Sn` heading, with the item tables that follow.
struct Packet {
    name: String,
    /// The payload (P1–P6) or the whole frame (S1–S6).
    bytes: Vec<u8>,
    whole_frame: bool,
    rows: Vec<Row>,
}

fn numbers(cell: &str) -> Vec<(f64, usize)> {
    if let Some(i) = cell.find("(= 0x") {
        let h = &cell[i + 5..];
        let h: String = h.chars().take_while(|c| c.is_ascii_hexdigit()).collect();
        return vec![(u32::from_str_radix(&h, 16).unwrap() as f64, 0)];
    }
    cell.split(|c: char| c.is_whitespace() || "(),|:/".contains(c))
        .filter(|t| t.chars().next().is_some_and(|c| c.is_ascii_digit() || c == '-'))
        .filter_map(|t| t.parse::<f64>().ok().map(|v| (v, t.split_once('.').map_or(0, |(_, d)| d.len()))))
        .collect()
}

fn packets(text: &str) -> Vec<Packet> {
    let mut out: Vec<Packet> = Vec::new();
    let mut lines = text.lines().peekable();
    while let Some(line) = lines.next() {
        if let Some(h) = line.strip_prefix("### ")
            && (h.starts_with('P') || h.starts_with('S'))
            && h.as_bytes().get(1).is_some_and(u8::is_ascii_digit)
        {
            out.push(Packet {
                name: h.split_whitespace().next().unwrap_or("").to_string(),
                bytes: Vec::new(),
                whole_frame: h.starts_with('S'),
                rows: Vec::new(),
            });
            continue;
        }
        let Some(p) = out.last_mut() else { continue };
        if line.trim() == "```hex" && p.bytes.is_empty() {
            let mut body = String::new();
            for l in lines.by_ref() {
                if l.trim() == "```" {
                    break;
                }
                body.push_str(l);
                body.push(' ');
            }
            p.bytes = hex(&body);
            continue;
        }
        // Names and values like "Quaternion\|Float\|ENU" hold escaped pipes.
        let line = line.replace("\\|", "/");
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        // | # | Data ID | name | size | values | item bytes | re-decoded |
        if cells.len() >= 8
            && cells[1].parse::<usize>().is_ok()
            && let Some(id) = cells[2].trim_matches('`').strip_prefix("0x")
        {
            let size: usize = cells[4].parse().unwrap_or_else(|_| panic!("{}: size '{}'", p.name, cells[4]));
            // "PacketCounter / 2 bytes: 15325": the numbers are after the size.
            let value_cell = cells[5].rsplit_once("bytes:").map_or(cells[5], |(_, v)| v);
            p.rows.push((u16::from_str_radix(id, 16).unwrap(), size, numbers(value_cell)));
        }
    }
    out
}

fn decode_one(bytes: &[u8]) -> Vec<(u8, Vec<u8>)> {
    let mut d = Decoder::new();
    let mut got = Vec::new();
    d.feed(bytes, |f: Frame<'_>| got.push((f.mid, f.data.to_vec())));
    got
}

#[test]
fn every_golden_mtdata2_item_decodes_to_its_listed_value() {
    let text = golden();
    let packets = packets(&text);
    let names: Vec<&str> = packets.iter().map(|p| p.name.as_str()).collect();
    assert_eq!(names, ["P1", "P2", "P3", "P4", "P5", "P6", "S1", "S2", "S3", "S4", "S5", "S6"]);
    let mut checked = 0;
    for p in &packets {
        // A payload is framed here; the supplementary frames are decoded as they were recorded.
        let framed = if p.whole_frame { p.bytes.clone() } else { xbus::frame(mid::MTDATA2, &p.bytes) };
        let got = decode_one(&framed);
        assert_eq!(got.len(), 1, "{}: one frame", p.name);
        assert_eq!(got[0].0, mid::MTDATA2, "{}", p.name);
        let payload = &got[0].1;
        let items: Vec<_> = xbus::items(payload).collect::<Result<_, _>>().unwrap();
        assert_eq!(items.len(), p.rows.len(), "{}: items", p.name);
        for (item, (id, size, want)) in items.iter().zip(&p.rows) {
            assert_eq!((item.id, item.data.len()), (*id, *size), "{}", p.name);
            let values: Vec<f64> = match item.id & 0xFFF0 {
                did::PACKET_COUNTER | did::SAMPLE_TIME_FINE | did::STATUS_WORD | did::BARO_PRESSURE => {
                    vec![item.unsigned().unwrap() as f64]
                }
                _ => item.floats(),
            };
            assert_eq!(values.len(), want.len(), "{} 0x{id:04X}: {values:?} vs {want:?}", p.name);
            for (v, (w, decimals)) in values.iter().zip(want) {
                // Within one unit of the last printed digit (and single precision's 1e-8 for S5/S6).
                let tol = 10f64.powi(-(*decimals as i32)).max(2e-8) * 1.0001;
                assert!((v - w).abs() <= tol, "{} 0x{id:04X}: decoded {v}, listed {w}", p.name);
                checked += 1;
            }
        }
    }
    // 57 items in P1–P6 and the 12 of S1–S6; most carry several numbers.
    assert!(checked > 150, "{checked} numbers checked");
}

#[test]
fn the_fields_plumb_uses_come_out_typed_with_clipping_from_the_status_word() {
    let packets = packets(&golden());
    let by = |n: &str| packets.iter().find(|p| p.name == n).unwrap();
    let p4 = Mtdata2::parse(&by("P4").bytes).unwrap();
    assert_eq!(p4.packet_counter, Some(37261));
    assert_eq!(p4.sample_time_fine, Some(20332454));
    let acc = p4.acc.unwrap();
    assert!((acc[1] - 9.81465530).abs() < 1e-6, "{acc:?}");
    assert!((p4.gyro.unwrap()[0] - 0.02131760).abs() < 1e-7);
    assert_eq!(p4.temp_c, Some(37.625));
    assert!(!p4.clipped());
    let p5 = Mtdata2::parse(&by("P5").bytes).unwrap();
    assert_eq!(p5.status, Some(0x00481401));
    assert!(p5.clipped(), "the shake sets clipping flags");
    assert!(!Mtdata2::parse(&by("P1").bytes).unwrap().clipped());
    // S2's BaroPressure says Float64 but carries four bytes: the size wins, the rest still parses.
    let s2 = decode_one(&by("S2").bytes);
    let items: Vec<_> = xbus::items(&s2[0].1).collect::<Result<_, _>>().unwrap();
    assert_eq!(items[3].floats(), vec![24.375]);
    assert_eq!(items[4].unsigned(), Some(101669));
}

#[test]
fn checksums_the_file_marks_wrong_are_refused_and_the_right_ones_taken() {
    // GotoMeasurementAck as printed (8C) and as it must be (F0).
    assert!(decode_one(&hex("FA FF 11 00 8C")).is_empty());
    assert_eq!(decode_one(&hex("FA FF 11 00 F0")), vec![(mid::GO_TO_MEASUREMENT_ACK, vec![])]);
    let mut d = Decoder::new();
    d.feed(&hex("FA FF 11 00 8C FA FF 11 00 F0"), |_| {});
    assert_eq!((d.stats.frames, d.stats.bad_checksum), (1, 1));
    // Example A's full frame, as printed.
    let a = hex(
        "FA FF 36 26 10 20 02 46 82 10 60 04 01 C4 FC 3E 20 10 10 3F 71 CE 6C BE A5 6B CF 3C 61 3B D8 BD 69 1D 25 E0 20 04 00 40 00 03 12",
    );
    assert_eq!(decode_one(&a).len(), 1);
}

#[test]
fn configuration_messages_are_the_recorded_bytes() {
    // Example B: SetOutputConfiguration as MT Manager sent it.
    let config = [
        (0x1020, 0xFFFF),
        (0x1060, 0xFFFF),
        (0x2010, 400),
        (0x4020, 400),
        (0x4010, 400),
        (0x4030, 400),
        (0x8020, 400),
        (0x8030, 400),
        (0xC020, 100),
        (0x0810, 10),
        (0x3010, 50),
        (0xE020, 0xFFFF),
    ];
    let f = xbus::frame(mid::SET_OUTPUT_CONFIGURATION, &xbus::encode_output_config(&config));
    assert_eq!(
        f,
        hex(
            "FA FF C0 30 10 20 FF FF 10 60 FF FF 20 10 01 90 40 20 01 90 40 10 01 90 40 30 01 90 80 20 01 90 80 30 01 90 C0 20 00 64 08 10 00 0A 30 10 00 32 E0 20 FF FF 99"
        )
    );
    assert_eq!(xbus::decode_output_config(&f[4..f.len() - 1]).unwrap(), config);
    // The device's replies decode to what the document says.
    let fw = hex("01 08 02 00 00 00 25 00 01 15 34");
    assert_eq!(xbus::describe_firmware(&fw).unwrap(), "1.8.2 build 37 rev 70964");
    assert_eq!(xbus::describe_device_id(&hex("03 70 03 F8")).unwrap(), "037003F8");
    let ack = decode_one(&hex("FA FF C1 08 10 20 FF FF 10 60 FF FF 9C"));
    assert_eq!(xbus::decode_output_config(&ack[0].1).unwrap(), vec![(0x1020, 0xFFFF), (0x1060, 0xFFFF)]);
    assert_eq!(
        xbus::describe_output_config(&[(0x4020, 100), (0x1020, 0xFFFF)]),
        "Acceleration 100 Hz, PacketCounter every sample"
    );
    for (m, bytes) in [
        (mid::GO_TO_CONFIG, "FA FF 30 00 D1"),
        (mid::INIT_MT, "FA FF 02 00 FF"),
        (mid::REQ_CONFIGURATION, "FA FF 0C 00 F5"),
        (mid::REQ_FW_REV, "FA FF 12 00 EF"),
        (0x62, "FA FF 62 00 9F"),
    ] {
        assert_eq!(xbus::frame(m, &[]), hex(bytes));
    }
}

#[test]
fn the_1320_byte_extended_frame_decodes_with_its_computed_checksum() {
    let text = golden();
    let start = text.find("Row 8 payload").unwrap();
    let block = &text[start..];
    let body = &block[block.find("```hex").unwrap() + 6..];
    let body = &body[..body.find("```").unwrap()];
    let data = hex(body);
    assert_eq!(data.len(), 1320);
    let f = xbus::frame(0x91, &data);
    // The file computes AE over these bytes (its printed F0 does not verify).
    assert_eq!(*f.last().unwrap(), 0xAE);
    assert_eq!(decode_one(&f), vec![(0x91, data)]);
}

/// Golden frames with garbage, flipped bits and a truncated copy between them: each damage
/// costs its own frame only.
#[test]
fn damage_costs_only_the_damaged_frame() {
    let packets = packets(&golden());
    let frames: Vec<Vec<u8>> = packets
        .iter()
        .map(|p| if p.whole_frame { p.bytes.clone() } else { xbus::frame(mid::MTDATA2, &p.bytes) })
        .collect();
    let mut stream = Vec::new();
    let mut expected = 0;
    for (k, f) in frames.iter().cycle().take(120).enumerate() {
        match k % 6 {
            0 => stream.extend([0x00, 0xFA, 0x13, 0xFA, 0xFF]), // garbage with false starts
            1 => {
                let mut bad = f.clone();
                let at = 4 + (k * 7) % (bad.len() - 5);
                bad[at] ^= 0x10;
                stream.extend(bad);
                continue;
            }
            2 => {
                stream.extend(&f[..f.len() / 2]); // cut short
                continue;
            }
            _ => {}
        }
        stream.extend(f);
        expected += 1;
    }
    // Fed in awkward pieces.
    let mut d = Decoder::new();
    let mut got = 0;
    for piece in stream.chunks(37) {
        d.feed(piece, |f| {
            assert_eq!(f.mid, mid::MTDATA2);
            got += 1;
        });
        assert!(d.pending() <= xbus::MAX_FRAME);
    }
    assert_eq!(got, expected);
    assert!(d.stats.bad_frames() >= 20, "{:?}", d.stats);
}
