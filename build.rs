//! Build script: links the `gearbounce` executable at a fixed address on
//! x86-64 Linux.
//!
//! The binary carries rerun, Arrow and gRPC: as a position-independent
//! executable it has about 27,000 load-time relocations, and applying them
//! (and copying the 350 kB of pages they touch) costs about 0.3 ms at every
//! start, which is a tenth of a whole book sweep. A position-dependent
//! executable has them resolved at link time. Only the executable is linked
//! this way; the library and the test harnesses are unchanged.

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    let target = |key: &str| std::env::var(key).unwrap_or_default();
    if target("CARGO_CFG_TARGET_OS") == "linux" && target("CARGO_CFG_TARGET_ARCH") == "x86_64" {
        println!("cargo:rustc-link-arg-bins=-no-pie");
    }
}
