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

/// Colours given to loads (sweep curves) and to variants (compare overlays),
/// in order, as RGB.
pub const PALETTE: [[u8; 3]; 6] = [
    [220, 50, 47],
    [38, 139, 210],
    [133, 153, 0],
    [203, 75, 22],
    [108, 113, 196],
    [42, 161, 152],
];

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

impl RecordError {
    /// A rerun SDK failure while writing `path`.
    pub fn rerun(path: &std::path::Path, e: impl std::fmt::Display) -> RecordError {
        RecordError::Rerun {
            path: path.to_path_buf(),
            message: e.to_string(),
        }
    }

    /// An MCAP writer failure while writing `path`.
    pub fn mcap(path: &std::path::Path, e: impl std::fmt::Display) -> RecordError {
        RecordError::Mcap {
            path: path.to_path_buf(),
            message: e.to_string(),
        }
    }
}

/// Recording passes tens of megabytes through short-lived buffers of a few
/// hundred kilobytes to a few megabytes (Arrow columns, compressed
/// messages). With glibc's defaults each one is a fresh `mmap` whose pages
/// fault in and are zeroed, or heap memory trimmed back to the system and
/// faulted in again; keeping it in the heap makes a 100,000-step recording
/// about a quarter faster. The memory is reused, not leaked, and freed at
/// exit. Call it once at the start of the process, before any thread.
pub fn tune_allocator() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only changes allocator thresholds, and is called
    // before any thread starts.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 256 << 20);
        libc::mallopt(libc::M_TOP_PAD, 16 << 20);
    }
}
