//! gearbounce: time-marching dynamics of a gear pair whose teeth can lose
//! contact, after J. D. Smith's *Gear Noise and Vibration*, chapter 5.
//!
//! The flow of data is the flow of the modules:
//! [`config`] (TOML files, `--set`) → [`model`] (the pair and the sliced
//! contact) → [`sim`] (semi-implicit Euler stepping, summary figures,
//! observers) → [`record`] (in-memory, CSV, rerun `.rrd`, MCAP) →
//! [`sweep`] (frequency and load sweeps) → [`archive`] (reading recordings
//! back, inspect and compare). [`linear`] holds the linear analysis (modes,
//! receptances, step advice).

pub mod archive;
pub mod config;
pub mod linear;
pub mod model;
pub mod record;
pub mod sim;
pub mod sweep;

/// Version of this crate, stored in every recording.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");
