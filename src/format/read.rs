//! Recordings read back from disk: what a recording holds once read
//! ([`ArchivedRun`], [`ArchivedSweep`]), why one could not be read
//! ([`ArchiveError`]), how much to read ([`ReadOptions`]), and the guard
//! every other crate's decoder runs under (`guarded`). The readers of
//! each container are [`crate::format::rrd::read`] and
//! [`crate::format::mcap::read`]. Only regular files are opened (a FIFO or
//! a device is refused before it could block), every file is bounded in
//! size before it is read, and a file whose end is missing is reported as
//! truncated, never as complete.

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::schema::TraceRow;
use crate::sim::RunSummary;

/// Largest recording read, by default (bytes): 4 GiB.
pub const DEFAULT_MAX_FILE_BYTES: u64 = 4 << 30;

/// Boxed error of a decoder (rerun's, the `mcap` crate's, serde's).
pub type DecodeError = Box<dyn std::error::Error + Send + Sync + 'static>;

/// Why a recording could not be read back. Each message names the file
/// and gives the cause once.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ArchiveError {
    /// No such file.
    #[error("{0}: no such file")]
    Missing(PathBuf),
    /// The path is a directory, a FIFO, a device...
    #[error("{path}: it is {what}, not a regular file")]
    NotRegular {
        /// The path.
        path: PathBuf,
        /// What it is.
        what: &'static str,
    },
    /// Larger than the limit.
    #[error("{path}: {bytes} bytes, more than the {limit} bytes this command reads (raise it with --max-file-bytes)")]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// Its size (bytes).
        bytes: u64,
        /// The limit (bytes).
        limit: u64,
    },
    /// The file could not be read from disk.
    #[error("{path}: {cause}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        cause: std::io::Error,
    },
    /// The file could not be decoded (corrupt, unknown format).
    #[error("{path}: cannot be read as a recording: {message}")]
    Unreadable {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A decoder failed on the file.
    #[error("{path}: cannot be read as a recording: {cause}")]
    Decode {
        /// The file.
        path: PathBuf,
        /// The decoder's error.
        cause: DecodeError,
    },
    /// The file ends before its footer: it was cut short (a run killed
    /// while writing, a copy interrupted, a full disk), and what it holds
    /// is not enough to read it as a recording.
    #[error("{path}: truncated: {why}")]
    Truncated {
        /// The file.
        path: PathBuf,
        /// What is missing.
        why: String,
    },
    /// A valid file, but not written by gearbounce.
    #[error("{path}: not a gearbounce recording: {why}")]
    NotGearbounce {
        /// The file.
        path: PathBuf,
        /// What is missing.
        why: String,
    },
    /// Written by a gearbounce version this one cannot read.
    #[error("{path}: written by gearbounce {found}, which this version ({ours}) cannot read; re-run it with this version")]
    Incompatible {
        /// The file.
        path: PathBuf,
        /// Version in the file.
        found: String,
        /// This version.
        ours: String,
    },
}

impl ArchiveError {
    /// A decoder failure on `path`.
    pub fn decode(path: &Path, cause: impl Into<DecodeError>) -> ArchiveError {
        ArchiveError::Decode {
            path: path.to_path_buf(),
            cause: cause.into(),
        }
    }

    /// Something wrong in the content of `path`.
    pub fn unreadable(path: &Path, message: impl std::fmt::Display) -> ArchiveError {
        ArchiveError::Unreadable {
            path: path.to_path_buf(),
            message: message.to_string(),
        }
    }
}

/// An input error of the core's `input` as an archive error.
fn from_input(e: crate::input::InputError) -> ArchiveError {
    use crate::input::InputError;
    match e {
        e if e.is_missing() => ArchiveError::Missing(e.path().to_path_buf()),
        InputError::NotRegular { path, what, .. } => ArchiveError::NotRegular { path, what },
        InputError::TooLarge {
            path, bytes, limit, ..
        } => ArchiveError::TooLarge { path, bytes, limit },
        InputError::Io { path, cause } => ArchiveError::Io { path, cause },
        other => ArchiveError::unreadable(other.path(), other.to_string()),
    }
}

/// Opens an existing regular file (following symbolic links) for reading,
/// without blocking (a FIFO or a device is refused by what it is, checked
/// on the open file); returns it with its size.
pub fn open_regular(path: &Path) -> Result<crate::input::Input, ArchiveError> {
    crate::input::open_regular(path, "recording").map_err(from_input)
}

/// Refuses anything but an existing regular file; returns its size.
pub fn check_regular(path: &Path) -> Result<u64, ArchiveError> {
    open_regular(path).map(|input| input.len)
}

/// Reads a whole regular file of at most `limit` bytes.
pub fn read_regular(path: &Path, limit: u64) -> Result<Vec<u8>, ArchiveError> {
    crate::input::read_bytes(path, "recording", limit).map_err(from_input)
}

/// Decoders of other crates (rerun's, `mcap`'s) running now, on any
/// thread: while there are, a panic is one of theirs on a damaged file,
/// which [`guarded`] turns into an error, and a panic hook may stay quiet.
static DECODING: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// Whether a third-party decoder is running under `guarded` (for a panic
/// hook: its panic is reported as an error about the file instead).
pub fn decoding() -> bool {
    DECODING.load(std::sync::atomic::Ordering::SeqCst) > 0
}

/// Wraps the panic hook in place so that it stays silent while a decoder
/// runs under `guarded` (whose panic becomes an error about the file) and
/// reports every other panic as before. Wraps it once, however often it is
/// called (the binary calls it at start, a fuzz target on every input).
pub fn silence_decoder_panics() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let report = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !decoding() {
                report(info);
            }
        }));
    });
}

/// Runs `f`, which drives another crate's decoder over the untrusted file
/// `path`: a panic inside it (a decoder's own bug on damaged input) becomes
/// an error naming the file and `what` decoded it, instead of ending the
/// command. The file checks of this crate run first, so that this is only
/// the last line of defence.
pub(crate) fn guarded<T>(
    path: &Path,
    what: &str,
    f: impl FnOnce() -> Result<T, ArchiveError>,
) -> Result<T, ArchiveError> {
    use std::sync::atomic::Ordering;
    DECODING.fetch_add(1, Ordering::SeqCst);
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
    DECODING.fetch_sub(1, Ordering::SeqCst);
    result.unwrap_or_else(|payload| {
        let why = payload
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| payload.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "no message".to_string());
        Err(ArchiveError::unreadable(
            path,
            format!("{what} failed on it: {why}"),
        ))
    })
}

/// One entry of the event log.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LogEntry {
    /// Instant of the entry.
    pub step: u64,
    /// Level (`WARN` for a loss of contact, `INFO` for its return).
    pub level: String,
    /// The text.
    pub text: String,
}

/// A run as read back from a recording.
#[derive(Debug, Clone, PartialEq)]
pub struct ArchivedRun {
    /// `run` (or `sweep`).
    pub kind: String,
    /// `complete`, `interrupted` or `diverged`.
    pub status: String,
    /// Variant name.
    pub variant: String,
    /// gearbounce version that wrote it.
    pub gearbounce_version: String,
    /// rerun SDK version that wrote it.
    pub rerun_version: String,
    /// The config that produced it (TOML).
    pub config_toml: String,
    /// Design parameters, flattened keys, sorted by key.
    pub design: Vec<(String, f64)>,
    /// Summary figures and events.
    pub summary: RunSummary,
    /// Scalar traces per instant.
    pub rows: Vec<TraceRow>,
    /// (lines, slices) of the interference arrays.
    pub interference_shape: (usize, usize),
    /// Interference per instant (µm, line-major).
    pub interference_um: Vec<Vec<f32>>,
    /// Back-flank interference per instant (µm, the same layout), for a
    /// design with backlash; empty otherwise.
    pub back_interference_um: Vec<Vec<f32>>,
    /// Event log entries.
    pub log: Vec<LogEntry>,
    /// The file ends before its footer: what it holds was read, but more
    /// may have been lost.
    pub truncated: bool,
}

/// A sweep as read back from a recording.
#[derive(Debug, Clone, PartialEq)]
pub struct ArchivedSweep {
    /// Variant name.
    pub variant: String,
    /// gearbounce version that wrote it.
    pub gearbounce_version: String,
    /// The config that produced it (TOML).
    pub config_toml: String,
    /// The points, in sweep order.
    pub points: Vec<crate::sweep::SweepPoint>,
    /// Whether every point's instants are stored too (`sweep --detail`),
    /// under `/detail/<load>N/<direction>/<frequency>Hz`.
    pub detail: bool,
    /// `complete`, or `interrupted` (the points computed before a signal).
    pub status: String,
    /// The file ends before its footer (see [`ArchivedRun::truncated`]).
    pub truncated: bool,
}

/// The order analysis of a table (`gearbounce orders`) as read back.
#[derive(Debug, Clone, PartialEq)]
pub struct ArchivedOrders {
    /// The name it goes by (the table's file name).
    pub variant: String,
    /// gearbounce version that wrote it.
    pub gearbounce_version: String,
    /// `complete`.
    pub status: String,
    /// The analysis, its order maps and waterfalls included (left empty
    /// where the file lost them).
    pub runup: crate::sim::orders::TableRunup,
}

/// A recording of any kind.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum Archived {
    /// One run.
    Run(Box<ArchivedRun>),
    /// A sweep.
    Sweep(ArchivedSweep),
    /// A design study's designs, metrics and ranks.
    Study(Box<crate::study::StudySummary>),
    /// The order analysis of a table.
    Orders(Box<ArchivedOrders>),
    /// The narrated tour: its chapters, numbered, in order.
    Tour(Vec<String>),
}

impl Archived {
    /// The run; an error naming `path` for a sweep.
    pub fn into_run(self, path: &Path) -> Result<ArchivedRun, ArchiveError> {
        match self {
            Archived::Run(r) => Ok(*r),
            Archived::Sweep(_) => Err(ArchiveError::NotGearbounce {
                path: path.to_path_buf(),
                why: "it is a sweep recording, not a run".to_string(),
            }),
            Archived::Study(_) => Err(ArchiveError::NotGearbounce {
                path: path.to_path_buf(),
                why: "it is a study recording, not a run".to_string(),
            }),
            Archived::Orders(_) => Err(ArchiveError::NotGearbounce {
                path: path.to_path_buf(),
                why: "it is the order analysis of a table, not a run".to_string(),
            }),
            Archived::Tour(_) => Err(ArchiveError::NotGearbounce {
                path: path.to_path_buf(),
                why: "it is the tour, not a run".to_string(),
            }),
        }
    }

    /// The run, if this is one.
    pub fn as_run(&self) -> Option<&ArchivedRun> {
        match self {
            Archived::Run(r) => Some(r),
            Archived::Sweep(_) | Archived::Study(_) | Archived::Orders(_) | Archived::Tour(_) => {
                None
            }
        }
    }

    /// The sweep, if this is one.
    pub fn as_sweep(&self) -> Option<&ArchivedSweep> {
        match self {
            Archived::Sweep(s) => Some(s),
            Archived::Run(_) | Archived::Study(_) | Archived::Orders(_) | Archived::Tour(_) => None,
        }
    }

    /// Whether the file ended before its footer (see
    /// [`ArchivedRun::truncated`]); a study is read whole or not at all.
    pub fn truncated(&self) -> bool {
        match self {
            Archived::Run(r) => r.truncated,
            Archived::Sweep(s) => s.truncated,
            Archived::Study(_) | Archived::Orders(_) | Archived::Tour(_) => false,
        }
    }

    /// The study, if this is one.
    pub fn as_study(&self) -> Option<&crate::study::StudySummary> {
        match self {
            Archived::Study(s) => Some(s),
            Archived::Run(_) | Archived::Sweep(_) | Archived::Orders(_) | Archived::Tour(_) => None,
        }
    }

    /// The order analysis of a table, if this is one.
    pub fn as_orders(&self) -> Option<&ArchivedOrders> {
        match self {
            Archived::Orders(o) => Some(o),
            Archived::Run(_) | Archived::Sweep(_) | Archived::Study(_) | Archived::Tour(_) => None,
        }
    }
}

/// What to read of a recording besides its properties, summary and traces.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReadOptions {
    /// Also read every step's interference array (the largest part).
    pub interference: bool,
    /// Largest file read (bytes).
    pub max_file_bytes: u64,
}

impl ReadOptions {
    /// Everything.
    pub const ALL: ReadOptions = ReadOptions {
        interference: true,
        max_file_bytes: DEFAULT_MAX_FILE_BYTES,
    };
    /// Everything but the interference arrays (enough to compare).
    pub const TRACES: ReadOptions = ReadOptions {
        interference: false,
        max_file_bytes: DEFAULT_MAX_FILE_BYTES,
    };
}

/// The first bytes of an `.mcap`.
/// Accepts recordings this build can read (see
/// [`crate::schema::is_readable_version`]).
pub fn check_version(path: &Path, found: &str) -> Result<(), ArchiveError> {
    if !crate::schema::is_readable_version(found) {
        return Err(ArchiveError::Incompatible {
            path: path.to_path_buf(),
            found: if found.is_empty() {
                "an unknown version".to_string()
            } else {
                found.to_string()
            },
            ours: crate::VERSION.to_string(),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_decoder_panic_becomes_an_error_naming_the_file_and_the_decoder() {
        let path = Path::new("damaged.rrd");
        let err = guarded::<u8>(path, "a decoder", || {
            let index: usize = "7".parse().unwrap_or(0);
            let v = [1u8, 2];
            Ok(v[index])
        })
        .expect_err("the panic is an error");
        let text = err.to_string();
        assert!(text.contains("damaged.rrd"), "{text}");
        assert!(text.contains("a decoder failed on it"), "{text}");
        assert!(text.contains("index out of bounds"), "{text}");
        assert!(!decoding(), "the count is back to zero");
        // A decoder that returns is passed through.
        assert_eq!(guarded(path, "a decoder", || Ok(5)).ok(), Some(5));
    }
}
