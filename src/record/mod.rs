//! Writers of one run, each an [`crate::sim::Observer`]: an in-memory trace
//! (tests, comparisons), the per-step CSV, the rerun `.rrd` recording and
//! the MCAP recording. They write into files they are handed (the
//! temporary files of [`crate::output`]) and never name, rename or remove
//! files themselves. The names, units and encodings they write are those of
//! [`crate::schema`].

pub mod csv;
pub mod mcap;
pub(crate) mod mcap_file;
pub mod memory;
pub(crate) mod pool;
pub mod rrd;
pub(crate) mod rrd_encoder;
pub(crate) mod rrd_stream;
pub(crate) mod writer;

pub use mcap_file::McapFile;
pub use memory::MemoryRecorder;
pub use rrd_stream::RrdStream;

use std::path::{Path, PathBuf};

/// Boxed error of a dependency that has several error types (the rerun
/// SDK's stream, serialisation and Arrow errors).
pub type DependencyError = Box<dyn std::error::Error + Send + Sync + 'static>;

/// Why a recording could not be written. Each message names the file and
/// gives the cause once.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RecordError {
    /// A write to a named file failed.
    #[error("{path}: {cause}")]
    Io {
        /// The file (its final name).
        path: PathBuf,
        /// The operating system's error ("No space left on device").
        cause: std::io::Error,
    },
    /// The rerun SDK failed.
    #[error("rerun recording {path}: {cause}")]
    Rerun {
        /// The file.
        path: PathBuf,
        /// What failed.
        cause: DependencyError,
    },
    /// The MCAP writer failed (other than by a failed write).
    #[error("MCAP recording {path}: {cause}")]
    Mcap {
        /// The file.
        path: PathBuf,
        /// What failed.
        cause: ::mcap::McapError,
    },
}

impl RecordError {
    /// A rerun SDK failure while writing `path`.
    pub fn rerun(path: &Path, cause: impl Into<DependencyError>) -> RecordError {
        RecordError::Rerun {
            path: path.to_path_buf(),
            cause: cause.into(),
        }
    }

    /// An MCAP writer failure while writing `path`; a failed write keeps
    /// its operating-system error.
    pub fn mcap(path: &Path, cause: ::mcap::McapError) -> RecordError {
        match cause {
            ::mcap::McapError::Io(cause) => RecordError::Io {
                path: path.to_path_buf(),
                cause,
            },
            cause => RecordError::Mcap {
                path: path.to_path_buf(),
                cause,
            },
        }
    }

    /// A failed write to `path`.
    pub fn io(path: &Path, cause: std::io::Error) -> RecordError {
        RecordError::Io {
            path: path.to_path_buf(),
            cause,
        }
    }
}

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
