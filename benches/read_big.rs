//! Reading a 240 MB recording from disk (page cache): `t,ax,ay,az` CSV and imu_tk's
//! whitespace `t x y z`, on one core and on every core. `cargo bench --bench read_big`.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::io::Write;
use std::time::Instant;

use plumb::calib::recording::Units;
use plumb::io::text::{Engine, ReadOptions, read_recording_engine};

/// Write about `bytes` of samples in the given line format.
fn write_file(path: &std::path::Path, bytes: usize, csv: bool) {
    let mut w = std::io::BufWriter::with_capacity(1 << 20, std::fs::File::create(path).unwrap());
    let mut written = 0usize;
    if csv {
        written += w.write(b"t,ax,ay,az\n").unwrap();
    }
    let mut i = 0u64;
    let mut line = String::with_capacity(96);
    while written < bytes {
        use std::fmt::Write as _;
        line.clear();
        let t = i as f64 * 0.001;
        let (x, y, z) =
            (0.1234 + (i % 977) as f64 * 1e-5, -0.5678 - (i % 613) as f64 * 1e-5, 9.80665 + (i % 31) as f64 * 1e-4);
        if csv {
            let _ = writeln!(line, "{t:.3},{x:.6},{y:.6},{z:.6}");
        } else {
            let _ = writeln!(
                line,
                "   {t:.7e}   {:.7e}   {:.7e}   {:.7e}",
                x * 3000.0 + 32768.0,
                y * 3000.0 + 32768.0,
                z * 3000.0
            );
        }
        written += w.write(line.as_bytes()).unwrap();
        i += 1;
    }
    w.flush().unwrap();
}

fn main() {
    let dir = tempfile::tempdir().unwrap();
    let size = 240_000_000;
    for (name, csv) in [("csv t,ax,ay,az", true), ("whitespace t x y z", false)] {
        let path = dir.path().join(if csv { "big.csv" } else { "big.txt" });
        write_file(&path, size, csv);
        let bytes = std::fs::metadata(&path).unwrap().len() as f64;
        // The CSV holds m/s², the whitespace file imu_tk's raw counts (around 32768).
        let o = ReadOptions { units: Some(if csv { Units::Mps2 } else { Units::Raw }), ..Default::default() };
        for (label, engine) in
            [("one core", Engine { threads: 1, ..Engine::default() }), ("all cores", Engine::default())]
        {
            // Warm the page cache, then the median of 5.
            read_recording_engine(&path, &o, &engine).unwrap();
            let mut times: Vec<f64> = (0..5)
                .map(|_| {
                    let t = Instant::now();
                    let rec = read_recording_engine(&path, &o, &engine).unwrap();
                    std::hint::black_box(rec.len());
                    t.elapsed().as_secs_f64()
                })
                .collect();
            times.sort_by(f64::total_cmp);
            let med = times[2];
            println!(
                "read_big {name:<20} {label:<9} {:>7.1} MB in {:>6.1} ms: {:>6.0} MB/s",
                bytes / 1e6,
                med * 1e3,
                bytes / med / 1e6
            );
        }
    }
}
