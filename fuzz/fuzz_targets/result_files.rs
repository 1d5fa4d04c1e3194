//! Result files (either kind) and session files on any bytes: parsed or refused in words, no
//! panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "common.rs"]
mod common;

fuzz_target!(|data: &[u8]| {
    let path = common::file_of(data, "json");
    let _ = plumb::io::result_file::read_any(&path);
    let _ = plumb::io::session::SessionFile::load(&path);
});
