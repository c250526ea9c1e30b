//! gearbounce: time-marching dynamics of a gear pair whose teeth can lose
//! contact, after J. D. Smith's *Gear Noise and Vibration*, chapter 5,
//! recorded to rerun `.rrd` and MCAP files.
//!
//! The physics is [`gearbounce_core`], re-exported here under the same
//! names ([`config`], [`model`], [`linear`], [`sim`], [`schema`],
//! [`sweep`], [`study`]). This crate adds what touches files, each layer
//! using only those before it (see `ARCHITECTURE.md`): [`output`]
//! (checked, locked, atomically committed files) → [`mod@format`] (every
//! container: the `.rrd` stream, the MCAP writer, the CDR codec, and the
//! readers' framing checks) → [`record`] (per-step writers of one run) →
//! [`products`] (recordings and tables of derived results) → [`archive`]
//! (reading recordings back, inspect and compare).
//!
//! ```
//! use gearbounce::config;
//! use gearbounce::sim::{NoObserver, Simulation};
//!
//! let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/smith-helical.toml");
//! let design = config::load(&path, &[])?;
//! let outcome = Simulation::new(&design).run(&mut NoObserver, None)?;
//! assert!(outcome.summary.loss_of_contact_events > 0, "the book's case bounces");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used))]

pub use gearbounce_core::{config, input, linear, model, schema, sim, study, sweep, VERSION};

pub mod archive;
pub mod format;
pub mod output;
pub mod products;
pub mod record;
