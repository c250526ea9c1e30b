//! Files that appear under their final name only when complete: written as
//! `NAME.partial` beside the target and renamed by [`PartialFile::commit`].
//! A file never committed (a failed run) is removed when dropped.

use std::path::{Path, PathBuf};

use super::RecordError;

/// A file being written under a temporary name.
#[derive(Debug)]
pub struct PartialFile {
    final_path: PathBuf,
    temp_path: PathBuf,
    committed: bool,
}

impl PartialFile {
    /// Reserves `final_path`; creates its folder if needed. Nothing is
    /// written yet; write to [`PartialFile::temp_path`].
    pub fn new(final_path: &Path) -> Result<PartialFile, RecordError> {
        if let Some(dir) = final_path.parent() {
            if !dir.as_os_str().is_empty() {
                std::fs::create_dir_all(dir).map_err(|source| RecordError::Io {
                    path: dir.to_path_buf(),
                    source,
                })?;
            }
        }
        let mut name = final_path
            .file_name()
            .map(|n| n.to_os_string())
            .unwrap_or_else(|| "recording".into());
        // The process id keeps two runs writing the same output apart.
        name.push(format!(".{}.partial", std::process::id()));
        Ok(PartialFile {
            final_path: final_path.to_path_buf(),
            temp_path: final_path.with_file_name(name),
            committed: false,
        })
    }

    /// Where to write while the file is incomplete.
    pub fn temp_path(&self) -> &Path {
        &self.temp_path
    }

    /// The name the file gets when complete.
    pub fn final_path(&self) -> &Path {
        &self.final_path
    }

    /// Renames the finished file into place (see [`move_into_place`]).
    pub fn commit(mut self) -> Result<PathBuf, RecordError> {
        move_into_place(&self.temp_path, &self.final_path)?;
        self.committed = true;
        Ok(self.final_path.clone())
    }
}

/// Renames `from` to `to`. A file already at `to` (an earlier run's) is
/// removed first rather than renamed over: replacing a file by rename makes
/// ext4 start writing the new file's data out within the rename (its
/// `auto_da_alloc` guard against empty files after a power cut), about
/// 0.3 ms for a small file here, a tenth of a short sweep. A process that
/// fails still leaves no file under the final name that looks complete.
fn move_into_place(from: &Path, to: &Path) -> Result<(), RecordError> {
    let io = |source| RecordError::Io {
        path: to.to_path_buf(),
        source,
    };
    match std::fs::remove_file(to) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(io(e)),
        _ => {}
    }
    std::fs::rename(from, to).map_err(io)
}

impl PartialFile {
    /// Renames the file of a failed run to `NAME.failed.EXT`, so that it is
    /// kept for inspection but never mistaken for a finished recording.
    pub fn commit_as_failed(mut self) -> Result<PathBuf, RecordError> {
        let stem = self
            .final_path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let ext = self
            .final_path
            .extension()
            .map(|s| format!(".{}", s.to_string_lossy()))
            .unwrap_or_default();
        let failed = self
            .final_path
            .with_file_name(format!("{stem}.failed{ext}"));
        move_into_place(&self.temp_path, &failed)?;
        self.committed = true;
        Ok(failed)
    }
}

impl Drop for PartialFile {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_file(&self.temp_path);
        }
    }
}

/// The output file of a recorder: a [`PartialFile`] while the run goes on,
/// and where it ended up once the run finished.
#[derive(Debug)]
pub struct OutputFile {
    final_path: PathBuf,
    partial: Option<PartialFile>,
    written: Option<PathBuf>,
}

impl OutputFile {
    /// Reserves `final_path` (see [`PartialFile::new`]).
    pub fn new(final_path: &Path) -> Result<OutputFile, RecordError> {
        Ok(OutputFile {
            final_path: final_path.to_path_buf(),
            partial: Some(PartialFile::new(final_path)?),
            written: None,
        })
    }

    /// Where to write while the run goes on.
    pub fn temp_path(&self) -> &Path {
        self.partial
            .as_ref()
            .map_or(self.final_path.as_path(), |p| p.temp_path())
    }

    /// The name asked for (for messages).
    pub fn path(&self) -> &Path {
        &self.final_path
    }

    /// Where the file went, once finished.
    pub fn written_path(&self) -> Option<&Path> {
        self.written.as_deref()
    }

    /// Renames the finished file into place, or, when the run `failed`, to
    /// `NAME.failed.EXT` (kept, never mistaken for a finished file). Does
    /// nothing the second time.
    pub fn finish(&mut self, failed: bool) -> Result<(), RecordError> {
        if let Some(p) = self.partial.take() {
            self.written = Some(if failed {
                p.commit_as_failed()?
            } else {
                p.commit()?
            });
        }
        Ok(())
    }
}
