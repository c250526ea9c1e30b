//! Writers of one run, each an [`crate::sim::Observer`]: an in-memory trace
//! (tests, comparisons), the per-step CSV, the rerun `.rrd` recording and
//! the MCAP recording. They write into files they are handed (the
//! temporary files of [`crate::output`]) and never name, rename or remove
//! files themselves. The names, units and encodings they write are those of
//! [`crate::schema`].

pub mod csv;
pub mod mcap;
pub mod rrd;
pub(crate) mod writer;

pub use crate::format::mcap::McapFile;
pub use crate::format::rrd::RrdStream;
pub use crate::format::{DependencyError, RecordError};
pub use crate::schema::MemoryRecorder;

/// What a run recording says about itself.
#[derive(Debug, Clone)]
pub struct RecordingMeta {
    /// Variant name.
    pub variant: String,
    /// Mean load (N).
    pub mean_load_n: f64,
    /// Mesh frequency asked for (Hz).
    pub mesh_frequency_hz: f64,
    /// Config after overrides, as TOML.
    pub config_toml: String,
    /// Numeric design parameters, flattened keys (`pinion_lateral_mass_kg`).
    pub design_values: Vec<(String, f64)>,
}
