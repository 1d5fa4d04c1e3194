//! A file for the readers that take a path: each input written to one file of this process's
//! own in the memory-backed temporary folder.

use std::path::PathBuf;

pub fn file_of(data: &[u8], ext: &str) -> PathBuf {
    let dir = if std::path::Path::new("/dev/shm").is_dir() { PathBuf::from("/dev/shm") } else { std::env::temp_dir() };
    let p = dir.join(format!("plumb-fuzz-{}.{ext}", std::process::id()));
    std::fs::write(&p, data).expect("the fuzz input's file");
    p
}
