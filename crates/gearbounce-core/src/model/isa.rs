//! Which vector instructions the hot loops run with, decided once per
//! process: AVX2 where the CPU has it, else the portable build of the same
//! code. `GEARBOUNCE_PORTABLE=1` forces the portable build (CI runs the
//! parity tests once that way).
//!
//! The hot loops are written once, as plain Rust on four-lane arrays, and
//! compiled twice: as is, and inside a `#[target_feature(enable = "avx2")]`
//! wrapper where the compiler vectorises them for AVX2. Calling a wrapper
//! is safe only on a CPU with AVX2; the [`Avx2`] token proves that, and
//! only [`Isa::detect`] makes one.

use std::sync::OnceLock;

/// Proof that the running CPU supports AVX2. It has a private field, so
/// only [`Isa::detect`] can make one.
#[cfg(target_arch = "x86_64")]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Avx2 {
    _detected: (),
}

/// The instruction set the hot loops use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Isa {
    /// The portable build.
    Portable,
    /// The AVX2 build, with the proof that the CPU supports it.
    #[cfg(target_arch = "x86_64")]
    Avx2(Avx2),
}

impl Isa {
    /// The best instruction set of this CPU (once per process), or the
    /// portable one when `GEARBOUNCE_PORTABLE` is set to anything but `0`.
    pub(crate) fn detect() -> Isa {
        static ISA: OnceLock<Isa> = OnceLock::new();
        *ISA.get_or_init(|| {
            let forced = std::env::var_os("GEARBOUNCE_PORTABLE").is_some_and(|v| v != "0");
            if forced {
                return Isa::Portable;
            }
            #[cfg(target_arch = "x86_64")]
            {
                if std::is_x86_feature_detected!("avx2") {
                    return Isa::Avx2(Avx2 { _detected: () });
                }
            }
            Isa::Portable
        })
    }

    /// Its name, for messages and benchmarks.
    #[allow(dead_code)] // used by tests and benchmarks
    pub(crate) fn name(self) -> &'static str {
        match self {
            Isa::Portable => "portable",
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2(_) => "AVX2",
        }
    }
}
