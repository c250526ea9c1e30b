//! gearbounce: time-marching dynamics of a gear pair whose teeth can lose
//! contact, after J. D. Smith's *Gear Noise and Vibration*, chapter 5.
//!
//! The flow of data is the order of the modules, each using only those
//! before it (see `ARCHITECTURE.md`): [`config`] (TOML files, `--set`,
//! checks) → [`model`] (the pair and the sliced contact) → [`linear`]
//! (modes, receptances, the step policy) → [`sim`] (semi-implicit Euler
//! stepping, summary figures, observers) → [`schema`] (the names, units and
//! encodings of every file) → [`output`] (checked, locked, atomically
//! committed files) → [`record`] (per-step writers of one run) →
//! [`sweep`] (frequency and load sweeps) → [`products`] (recordings and
//! tables of derived results) → [`archive`] (reading recordings back,
//! inspect and compare).

pub mod archive;
pub mod config;
pub mod linear;
pub mod model;
pub mod output;
pub mod products;
pub mod record;
pub mod schema;
pub mod sim;
pub mod sweep;

/// Version of this crate, stored in every recording.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// Internals the criterion benchmarks measure; not part of the API.
#[doc(hidden)]
pub mod __bench {
    pub use crate::sim::spectrum::{bearing_force_pp_n, spectrum_peak};
}
