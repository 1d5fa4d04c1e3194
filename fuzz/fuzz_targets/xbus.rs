//! The XBus frame decoder on any bytes, fed in pieces of the size the first byte chooses
//! (resynchronisation across every split), and every MTData2 frame it finds parsed: no panic,
//! and the same frames whatever the split.
#![no_main]

use libfuzzer_sys::fuzz_target;
use plumb::source::xbus::{Decoder, Mtdata2};

fn frames(data: &[u8], piece: usize) -> Vec<(u8, Vec<u8>)> {
    let mut d = Decoder::new();
    let mut out = Vec::new();
    for chunk in data.chunks(piece.max(1)) {
        d.feed(chunk, |f| {
            let _ = Mtdata2::parse(f.data);
            out.push((f.mid, f.data.to_vec()));
        });
    }
    out
}

fuzz_target!(|data: &[u8]| {
    let Some((&first, rest)) = data.split_first() else { return };
    let whole = frames(rest, rest.len().max(1));
    let split = frames(rest, 1 + first as usize % 17);
    assert_eq!(whole, split, "the frames depend on how the bytes arrived");
});
