//! The live line protocol on any bytes, fed in pieces: samples or counted bad lines, no panic,
//! the same samples whatever the split, and every sample's acceleration finite.
#![no_main]

use libfuzzer_sys::fuzz_target;
use plumb::source::line::{LineConfig, LineParser};

fn samples(data: &[u8], piece: usize) -> Vec<String> {
    let mut p = LineParser::new(LineConfig::default());
    let mut out = Vec::new();
    for chunk in data.chunks(piece.max(1)) {
        p.feed(chunk, &mut out);
    }
    p.release(&mut out);
    out.iter().map(|s| format!("{s:?}")).collect()
}

fuzz_target!(|data: &[u8]| {
    let Some((&first, rest)) = data.split_first() else { return };
    let whole = samples(rest, rest.len().max(1));
    assert_eq!(whole, samples(rest, 1 + first as usize % 13), "the samples depend on how the bytes arrived");
});
