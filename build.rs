//! Two link choices that shorten every command's start (measured with `hyperfine -N
//! 'plumb --version'`: 2.0 → 1.4 ms; these virtual machines make both costs dear):
//!
//! - The executable is linked without PIE, at a fixed address: the loader then has no
//!   relocations to apply to its 26 MB image (150 page faults). Only address-space
//!   randomisation of the executable's own image is given up; libraries keep theirs.
//! - The unwinder (for panics) is linked in from gcc's static `libgcc_eh.a` instead of
//!   loading `libgcc_s.so`, whose start-up probes the CPU with some twenty `cpuid`
//!   instructions at ~10 µs each under a hypervisor. Panics unwind as before
//!   (`tests/unwinding.rs`); a C++ library loaded later (a GL driver) brings its own
//!   `libgcc_s`, which finds frames the same way. Without gcc's archive the build links
//!   `libgcc_s` as usual.
fn main() {
    println!("cargo:rustc-link-arg-bins=-no-pie");
    println!("cargo:rerun-if-changed=build.rs");
    let archive = std::process::Command::new("gcc")
        .arg("-print-file-name=libgcc_eh.a")
        .output()
        .ok()
        .map(|o| std::path::PathBuf::from(String::from_utf8_lossy(&o.stdout).trim()));
    if let Some(dir) = archive.filter(|p| p.is_absolute() && p.exists()).as_deref().and_then(|p| p.parent()) {
        println!("cargo:rustc-link-search=native={}", dir.display());
        println!("cargo:rustc-link-lib=static=gcc_eh");
    }
}
