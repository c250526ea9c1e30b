//! Recordings read back from disk, for inspecting and comparing archived
//! runs without re-simulating: `.rrd` through its chunk manifest (or
//! `rerun::dataframe`), `.mcap` through the `mcap` crate.

pub mod compare;
pub mod mcap;
pub mod rrd;

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::record::TraceRow;
use crate::sim::RunSummary;

/// Why a recording could not be read back.
#[derive(Debug, thiserror::Error)]
pub enum ArchiveError {
    /// No such file.
    #[error("{0}: no such file")]
    Missing(PathBuf),
    /// The file could not be decoded (truncated, corrupt, unknown format).
    #[error("{path}: cannot be read as a recording (truncated or corrupt?): {message}")]
    Unreadable {
        /// The file.
        path: PathBuf,
        /// Decoder message.
        message: String,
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
    /// Event log entries.
    pub log: Vec<LogEntry>,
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
}

/// A recording of either kind.
#[derive(Debug, Clone, PartialEq)]
pub enum Archived {
    /// One run.
    Run(Box<ArchivedRun>),
    /// A sweep.
    Sweep(ArchivedSweep),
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
        }
    }

    /// The run, if this is one.
    pub fn as_run(&self) -> Option<&ArchivedRun> {
        match self {
            Archived::Run(r) => Some(r),
            Archived::Sweep(_) => None,
        }
    }

    /// The sweep, if this is one.
    pub fn as_sweep(&self) -> Option<&ArchivedSweep> {
        match self {
            Archived::Sweep(s) => Some(s),
            Archived::Run(_) => None,
        }
    }
}

/// What to read of a recording besides its properties, summary and traces.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReadOptions {
    /// Also read every step's interference array (the largest part).
    pub interference: bool,
}

impl ReadOptions {
    /// Everything.
    pub const ALL: ReadOptions = ReadOptions { interference: true };
    /// Everything but the interference arrays (enough to compare).
    pub const TRACES: ReadOptions = ReadOptions {
        interference: false,
    };
}

/// Reads any gearbounce recording: `.mcap` through the `mcap` crate,
/// anything else as `.rrd` (its chunk manifest, or `rerun::dataframe`).
pub fn open(path: &Path) -> Result<Archived, ArchiveError> {
    open_with(path, ReadOptions::ALL)
}

/// [`open`], reading only what `options` asks for.
pub fn open_with(path: &Path, options: ReadOptions) -> Result<Archived, ArchiveError> {
    if path.extension().is_some_and(|e| e == "mcap") {
        mcap::read_with(path, options)
    } else {
        rrd::read_with(path, options)
    }
}

/// Accepts recordings of the same major.minor version as this build.
pub fn check_version(path: &Path, found: &str) -> Result<(), ArchiveError> {
    let minor = |v: &str| v.split('.').take(2).collect::<Vec<_>>().join(".");
    if found.is_empty() || minor(found) != minor(crate::VERSION) {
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
