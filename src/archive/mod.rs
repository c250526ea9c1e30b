//! Recordings read back from disk, for inspecting and comparing archived
//! runs without re-simulating: any recording opened by its first bytes
//! (`.rrd` through [`rrd`], `.mcap` through [`mcap`], both readers of the
//! format layer), the trace CSV ([`csv`]), study folders ([`study`]), and
//! the comparison of design variants ([`compare`]).

pub mod compare;
pub mod csv;
pub mod study;

use std::path::Path;

pub use crate::format::mcap::read as mcap;
pub use crate::format::read::*;
pub use crate::format::rrd::read as rrd;

/// The first bytes of an `.rrd` (rerun's stream header).
const RRD_MAGIC: &[u8] = b"RRF2";
/// The first bytes of an MCAP file.
const MCAP_MAGIC: &[u8] = ::mcap::MAGIC;

/// Reads any gearbounce recording, `.rrd` or `.mcap` (told apart by their
/// first bytes, whatever the name).
pub fn open(path: &Path) -> Result<Archived, ArchiveError> {
    open_with(path, ReadOptions::ALL)
}

/// [`open`], reading only what `options` asks for.
pub fn open_with(path: &Path, options: ReadOptions) -> Result<Archived, ArchiveError> {
    let bytes = read_regular(path, options.max_file_bytes)?;
    read_bytes(&bytes, path, options)
}

/// Reads a recording held in memory; `path` names it in messages.
pub fn read_bytes(
    bytes: &[u8],
    path: &Path,
    options: ReadOptions,
) -> Result<Archived, ArchiveError> {
    if bytes.starts_with(MCAP_MAGIC) {
        mcap::read_bytes(bytes, path, options)
    } else if bytes.starts_with(RRD_MAGIC) {
        rrd::read_bytes(bytes, path, options)
    } else if bytes.is_empty() {
        Err(ArchiveError::Truncated {
            path: path.to_path_buf(),
            why: "the file is empty".to_string(),
        })
    } else {
        Err(ArchiveError::unreadable(
            path,
            "neither a rerun recording (which starts with RRF2) nor an MCAP file",
        ))
    }
}
