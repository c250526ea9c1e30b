//! Writers of one run, each an [`crate::sim::Observer`]: an in-memory trace
//! (tests, comparisons), the per-step CSV, the rerun `.rrd` recording and
//! the MCAP recording. They write into files they are handed (the
//! temporary files of [`crate::output`]) and never name, rename or remove
//! files themselves. The names, units and encodings they write are those of
//! [`crate::schema`].

pub mod csv;
pub mod flank;
pub mod mcap;
mod orders;
pub mod rrd;
mod teeth;
pub(crate) mod writer;

pub use crate::format::mcap::McapFile;
pub use crate::format::rrd::RrdStream;
pub use crate::format::{DependencyError, RecordError};
pub use crate::schema::MemoryRecorder;
pub(crate) use orders::{
    log as log_orders, signal_title, tabbed_view as tabbed_orders_view, view as orders_view,
};
pub(crate) use teeth::{log as log_teeth, views as teeth_views};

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
    /// The tooth counts, when the design numbers its teeth (the recordings
    /// then carry the per-tooth table and the shaft orders).
    pub teeth: Option<crate::config::Teeth>,
    /// The tab of the `.rrd`'s layout the viewer opens on (one of
    /// [`rrd::run_tabs`]; the first when `None`).
    pub first_tab: Option<String>,
    /// Whether the run is a run-up or coast-down (the recordings then carry
    /// its order analysis).
    pub ramp: bool,
}

impl RecordingMeta {
    /// What a recording of a run of `design` says about itself.
    pub fn of(design: &crate::config::Design) -> RecordingMeta {
        RecordingMeta {
            variant: design.name().to_string(),
            mean_load_n: design.run().mean_load_n(),
            mesh_frequency_hz: design.run().mesh_frequency_hz(),
            config_toml: design.config_toml(),
            design_values: design.numeric_values(),
            teeth: design.teeth(),
            first_tab: None,
            ramp: false,
        }
    }
}
