//! Links the `plumb` executable as a fixed-address (non-PIE) program: the loader then has
//! no relocations to apply to its 26 MB at every start, which took a third of a short
//! command's start-up (`plumb --version` 2.0 → 1.6 ms, 150 fewer page faults). The
//! library and the tests are unchanged; only address-space randomisation of the
//! executable's own image is given up.
fn main() {
    println!("cargo:rustc-link-arg-bins=-no-pie");
}
