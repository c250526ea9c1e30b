//! gearbounce-core: the physics of a gear pair whose teeth can lose
//! contact, after J. D. Smith's *Gear Noise and Vibration*, chapter 5, with
//! no file format under it.
//!
//! The flow of data is the order of the modules, each using only those
//! before it: [`config`] (TOML text, `--set`, checks) → [`model`] (the
//! pair and the sliced contact) → [`linear`] (modes, receptances, the step
//! policy) → [`sim`] (semi-implicit Euler stepping, summary figures,
//! observers) → [`schema`] (the names, units and CSV rows every file
//! shares) → [`sweep`] (frequency and load sweeps) → [`study`] (design
//! studies). The recordings (`.rrd`, `.mcap`) are written by the
//! `gearbounce` crate above this one.
//!
//! From a config file to the figures of a run, in a few lines:
//!
//! ```
//! use gearbounce_core::config;
//! use gearbounce_core::sim::{NoObserver, Simulation};
//!
//! let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/smith-helical.toml");
//! // The book's pair at 3 kN and 800 Hz, 40 meshes instead of 20.
//! let design = config::load(&path, &["run.meshes=40".parse()?])?;
//! let outcome = Simulation::new(&design).run(&mut NoObserver, None)?;
//! let s = &outcome.summary;
//! println!(
//!     "peak {:.0} N, dynamic factor {:.2}, {:.0} % of the time out of contact",
//!     s.max_contact_force_n,
//!     s.dynamic_factor,
//!     100.0 * s.loss_of_contact_fraction
//! );
//! assert!(s.loss_of_contact_events > 0, "the book's case bounces");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! A design is only ever made by the checks of [`config`], and changed only
//! into another checked design:
//!
//! ```
//! # let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/smith-helical.toml");
//! # let design = gearbounce_core::config::load(&path, &[])?;
//! let faster = design.with(3000.0, 1200.0)?; // 3 kN, 1200 Hz: checked again
//! assert!(design.with(3000.0, f64::NAN).is_err()); // refused, with the key and the range
//! # let _ = faster;
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used))]

pub mod config;
pub mod input;
pub mod linear;
pub mod model;
pub mod schema;
pub mod sim;
pub mod study;
pub mod sweep;

/// Version of gearbounce, stored in every recording.
pub const VERSION: &str = env!("CARGO_PKG_VERSION");

/// Internals the criterion benchmarks measure; not part of the API.
#[doc(hidden)]
pub mod __bench {
    pub use crate::sim::spectrum::{bearing_force_pp_n, spectrum_peak};
}
