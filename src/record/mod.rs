//! Outputs that watch a run through [`crate::sim::Observer`]: an in-memory
//! trace (tests, comparisons), the per-step CSV, rerun `.rrd` recordings and
//! MCAP files. Files are written under a temporary name and renamed when
//! complete.

pub mod atomic;
pub mod csv;
pub mod events;
pub mod linear_rrd;
pub mod mcap;
pub mod memory;
pub mod overlay_rrd;
pub mod rrd;
pub mod sweep_mcap;
pub mod sweep_rrd;
pub mod trace;

pub use atomic::{OutputFile, PartialFile};
pub use memory::MemoryRecorder;
pub use trace::TraceRow;

/// Why a recording could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// File system error on a named file.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// Underlying error.
        source: std::io::Error,
    },
    /// Error from the rerun SDK.
    #[error("rerun recording {path}: {message}")]
    Rerun {
        /// The file.
        path: std::path::PathBuf,
        /// What failed.
        message: String,
    },
    /// Error from the MCAP writer.
    #[error("MCAP recording {path}: {message}")]
    Mcap {
        /// The file.
        path: std::path::PathBuf,
        /// What failed.
        message: String,
    },
}
