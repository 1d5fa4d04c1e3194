//! ROS bags (MCAP and ROS 1) on any bytes: a recording or a clear error, no panic. Half the
//! inputs get the format's magic, so that the parsers behind it are reached.
#![no_main]

use libfuzzer_sys::fuzz_target;
use plumb::io::text::{ReadOptions, read_recording};

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    // The reader catches a panic inside the mcap crate and says the bag is damaged; the
    // fuzzer's own hook would abort at the panic itself, so it is quieted here. A panic that
    // is not caught still unwinds out of this closure and fails the run.
    static QUIET: std::sync::Once = std::sync::Once::new();
    QUIET.call_once(|| std::panic::set_hook(Box::new(|_| {})));
    let Some((&first, rest)) = data.split_first() else { return };
    let mut bytes = match first % 3 {
        0 => b"\x89MCAP0\r\n".to_vec(),
        1 => b"#ROSBAG V2.0\n".to_vec(),
        _ => Vec::new(),
    };
    bytes.extend_from_slice(rest);
    let path = common::file_of(&bytes, "bag");
    let _ = read_recording(&path, &ReadOptions::default());
    let _ = plumb::io::bag::list_topics(&path);
});
