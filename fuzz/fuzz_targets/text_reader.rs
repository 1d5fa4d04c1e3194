//! The text reader on any bytes, read twice: by the fast path (fast-float fields, small
//! blocks) and by the plain tokenizer. The oracle: the same rows (bit for bit) or the same
//! error, and no panic either way.
#![no_main]

use libfuzzer_sys::fuzz_target;
use plumb::io::text::{Engine, MAX_LINE_BYTES, ReadOptions, read_recording_engine};

#[path = "common.rs"]
mod common;

fn bits(v: &[[f64; 3]]) -> Vec<[u64; 3]> {
    v.iter().map(|r| r.map(f64::to_bits)).collect()
}

fuzz_target!(|data: &[u8]| {
    let path = common::file_of(data, "csv");
    // Small blocks so that block edges fall inside short inputs too.
    let small = |fast| Engine { fast_fields: fast, threads: 1, block_bytes: 2 * MAX_LINE_BYTES, ..Default::default() };
    for options in [ReadOptions::default(), ReadOptions { skip_bad_lines: true, ..Default::default() }] {
        let fast = read_recording_engine(&path, &options, &small(true));
        let plain = read_recording_engine(&path, &options, &small(false));
        match (&fast, &plain) {
            (Ok(a), Ok(b)) => {
                assert_eq!(a.times.to_vec().iter().map(|t| t.to_bits()).collect::<Vec<_>>(),
                           b.times.to_vec().iter().map(|t| t.to_bits()).collect::<Vec<_>>(), "times");
                assert_eq!(bits(&a.acc), bits(&b.acc), "acc");
                assert_eq!(a.gyro.as_deref().map(bits), b.gyro.as_deref().map(bits), "gyro");
                assert_eq!(a.mag.as_deref().map(bits), b.mag.as_deref().map(bits), "mag");
            }
            (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string(), "errors"),
            _ => panic!("the fast and the plain path disagree: {:?} against {:?}", fast.as_ref().map(|r| r.len()), plain.as_ref().map(|r| r.len())),
        }
    }
});
