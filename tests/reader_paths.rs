//! The fast reader (fast-float fields, chunks on every core, large blocks) against the
//! plain one (the tokenizer field by field, one thread, small blocks): the same values,
//! the same errors with the same line and column, on every recording and on mutated ones.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use plumb::io::text::{Engine, MAX_LINE_BYTES, ReadOptions, read_recording_engine, read_recording_from_engine};
use rand::{Rng, SeedableRng, rngs::StdRng};

fn data(rel: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/data").join(rel)
}

/// Engines that split differently: all cores with 2 parts even for small inputs, and
/// the smallest blocks (block boundaries inside the data), read one after the other or
/// each read ahead while the last one parses (as big files are), and blocks that shrink
/// to a quarter for a file's last four (the Xsens recordings: 512 KiB, then 128 KiB); the
/// times kept as ticks from the first row and from the 3000th on (the plain reader keeps
/// these short time lines as f64).
fn fast_engines() -> [Engine; 5] {
    let small = 2 * MAX_LINE_BYTES + 2;
    [
        Engine {
            threads: 2,
            parallel_min_bytes: 1,
            block_bytes: 8 * MAX_LINE_BYTES,
            read_ahead_min_block: 0,
            ticks_from_rows: 1,
            ..Engine::default()
        },
        Engine::default(),
        Engine { threads: 3, parallel_min_bytes: 1, ..Engine::default() },
        Engine { threads: 2, parallel_min_bytes: 1, block_bytes: small, ..Engine::default() },
        Engine {
            threads: 2,
            parallel_min_bytes: 1,
            block_bytes: small,
            read_ahead_min_block: 0,
            ticks_from_rows: 3000,
            ..Engine::default()
        },
    ]
}

fn outcome(r: Result<plumb::calib::recording::Recording, plumb::io::text::ReadError>) -> String {
    match r {
        Ok(rec) => format!("{rec:?}"),
        Err(e) => format!("error: {e}"),
    }
}

#[test]
fn every_recording_reads_the_same_on_both_paths() {
    let files = [
        ("imu_tk_xsens/xsens_acc.mat", ReadOptions::default()),
        ("imu_tk_xsens/xsens_gyro.mat", ReadOptions::default()),
        ("imucal/example_ferraris_session.csv", ReadOptions { rate_hz: Some(102.4), ..Default::default() }),
        ("imucal/annotated_session.csv", ReadOptions { rate_hz: Some(204.8), ..Default::default() }),
        ("imucal/ferraris_example.csv", ReadOptions { rate_hz: Some(102.4), ..Default::default() }),
        ("tomisuarez2_mpu6050/example_data_calibration.csv", ReadOptions::default()),
        ("tomisuarez2_mpu6050/example_data_tinit_calc.csv", ReadOptions::default()),
        ("tomisuarez2_mpu6050/imu_90_x_rot.csv", ReadOptions::default()),
        ("tomisuarez2_mpu6050/imu_static_test.csv", ReadOptions::default()),
    ];
    for (f, o) in files {
        let want = outcome(read_recording_engine(&data(f), &o, &Engine::reference()));
        assert!(!want.starts_with("error"), "{f}: {want}");
        for e in fast_engines() {
            let got = outcome(read_recording_engine(&data(f), &o, &e));
            assert!(got == want, "{f} with {e:?} differs from the plain reader");
        }
    }
}

#[test]
fn mutated_inputs_read_the_same_on_both_paths() {
    let xsens = std::fs::read(data("imu_tk_xsens/xsens_acc.mat")).unwrap();
    let mut csv = b"# a board\nt,ax,ay,az,gx,gy,gz,temp\n".to_vec();
    for i in 0..4000 {
        csv.extend(
            format!("{:.3},{:.6},-{:.5},9.8{i},0.0{i},1e-3,-2.5E+1,25.{i}\n", i as f64 * 0.01, i as f64 * 1e-4, 0.5)
                .bytes(),
        );
    }
    let mut semicolons = b"t;ax;ay;az\n".to_vec();
    for i in 0..3000 {
        semicolons.extend(format!("{},{:02};0,{i};-9,81;0,5\n", i / 100, i % 100).bytes());
    }
    // Tab-separated, as MT Manager writes, with short fields a mutation empties.
    let mut tabs = b"t\tax\tay\taz\tother\n".to_vec();
    for i in 0..3000 {
        tabs.extend(format!("{i}\t{}\t-{}\t9\t{}\n", i % 7, i % 3, i % 10).bytes());
    }
    let alphabet = b"0123456789.-+eE, ;\t\r\n\"x#/\0";
    let mut rng = StdRng::seed_from_u64(42);
    let mut compared = 0;
    for (name, base) in
        [("xsens", &xsens[..200_000]), ("csv", &csv[..]), ("semicolons", &semicolons[..]), ("tabs", &tabs[..])]
    {
        for round in 0..60 {
            let mut m = base.to_vec();
            for _ in 0..rng.random_range(1..12) {
                let at = rng.random_range(0..m.len());
                match rng.random_range(0..4) {
                    0 => m[at] = alphabet[rng.random_range(0..alphabet.len())],
                    1 => {
                        m.remove(at);
                    }
                    2 => m.insert(at, alphabet[rng.random_range(0..alphabet.len())]),
                    _ => m.truncate(at.max(1)),
                }
            }
            for skip in [false, true] {
                let o = ReadOptions { skip_bad_lines: skip, rate_hz: Some(100.0), ..Default::default() };
                let want = outcome(read_recording_from_engine(&m[..], name, &o, &Engine::reference()));
                for e in fast_engines() {
                    let got = outcome(read_recording_from_engine(&m[..], name, &o, &e));
                    assert!(
                        got == want,
                        "{name} round {round} (skip {skip}) with {e:?}:\n fast: {}\n plain: {}",
                        &got[..got.len().min(300)],
                        &want[..want.len().min(300)]
                    );
                    compared += 1;
                }
            }
        }
    }
    assert_eq!(compared, 4 * 60 * 2 * fast_engines().len());
}

#[test]
fn an_overlong_line_is_found_at_the_same_place() {
    let mut text = b"t,ax,ay,az\n0,1,2,3\n".to_vec();
    text.extend(std::iter::repeat_n(b'7', 3 * MAX_LINE_BYTES));
    text.extend(b"\n1,1,2,3\n2,1,2,3\n");
    for skip in [false, true] {
        let o = ReadOptions { skip_bad_lines: skip, ..Default::default() };
        let want = outcome(read_recording_from_engine(&text[..], "long", &o, &Engine::reference()));
        for e in fast_engines() {
            assert_eq!(outcome(read_recording_from_engine(&text[..], "long", &o, &e)), want);
        }
        if !skip {
            assert!(want.contains("long:3:1: line is longer than 64 KiB"), "{want}");
        }
    }
}
