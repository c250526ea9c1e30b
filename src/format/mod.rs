//! The format layer: every container gearbounce writes or reads, and the
//! only code that knows how one is laid out. [`rrd`] owns everything tied
//! to rerun's own encodings (the recording stream and its file sink, the
//! Arrow columns the writers build, the half-float tensors, and the checks
//! of a file's framing before rerun's decoder sees it); [`mcap`] writes
//! MCAP files on the `mcap` crate's record types; [`cdr`] encodes and
//! decodes the ROS 2 CDR messages inside them. The recorders
//! ([`crate::record`]), the derived products and the readers
//! ([`crate::archive`]) build on these and never lay out bytes themselves.

pub mod cdr;
pub mod mcap;
pub(crate) mod pool;
pub mod read;
pub mod rrd;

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
