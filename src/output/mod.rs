//! Output files, from the paths a command is given to the files left on
//! disk. Nothing here knows what the files contain.
//!
//! - **Checked before any work** ([`OutputPlan::open`]): no two outputs on
//!   one path, no output on an input (a config, a compared recording), no
//!   existing target that is not a regular file (a directory, a device, a
//!   FIFO, a symbolic link), and each recording's extension matches its
//!   format.
//! - **One writer per target**: each target is locked (`flock` on a
//!   `.NAME.lock` beside it) for the whole command; a second process asking
//!   for the same output is refused, naming the holder.
//! - **Written under a temporary name**, `NAME.<pid>.partial`, created
//!   exclusively (never opening something already there).
//! - **Committed as a group**, by one durability policy: every file synced,
//!   renamed over its target (atomic: readers see the old file or the new,
//!   never a mix), then each directory synced. A run that did not complete
//!   renames its files to `NAME.interrupted.EXT` or `NAME.failed.EXT`, so
//!   a file under the name asked for is always complete.
//! - **Sent to the disk as written** ([`WriteBehind`]): the recordings
//!   start the writeback of their data as they go, so the sync at commit
//!   has little left to wait for.
//! - **Nothing left behind**: temporary files of a command that fails are
//!   removed, and [`emergency_cleanup`] removes them from a signal handler
//!   when the process must end at once.

mod cleanup;
mod lock;
mod write_behind;

pub use cleanup::emergency_cleanup;
pub use write_behind::WriteBehind;

use std::fs::File;
use std::path::{Path, PathBuf};

use cleanup::Registration;
use lock::TargetLock;

/// Why outputs could not be prepared or committed. Every message names the
/// path and, for a failed system call, the operating system's reason.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum OutputError {
    /// A file-system call failed.
    #[error("{path}: {cause}")]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The operating system's error ("No space left on device").
        cause: std::io::Error,
    },
    /// Two outputs of one command name the same file.
    #[error("{first} and {second} both name {path}; give them different paths")]
    SamePath {
        /// The first option, as typed (`--rrd`).
        first: String,
        /// The second option.
        second: String,
        /// The path they share.
        path: PathBuf,
    },
    /// An output would replace a file the command reads.
    #[error(
        "{option} {path}: that is an input of this command ({input}); refusing to write over it"
    )]
    OverInput {
        /// The option, as typed.
        option: String,
        /// The output path.
        path: PathBuf,
        /// The input it would replace.
        input: PathBuf,
    },
    /// The target exists and is not a regular file.
    #[error(
        "{option} {path}: it exists and is {what}, not a regular file; refusing to replace it"
    )]
    NotRegular {
        /// The option, as typed.
        option: String,
        /// The path.
        path: PathBuf,
        /// What it is ("a directory", "a FIFO", ...).
        what: &'static str,
    },
    /// The path's extension does not fit its format.
    #[error("{option} {path}: {rule}")]
    Extension {
        /// The option, as typed.
        option: String,
        /// The path.
        path: PathBuf,
        /// The naming rule it breaks.
        rule: &'static str,
    },
    /// The path names a folder or nothing (`--rrd dir/`, `--csv ""`).
    #[error("{option} {path:?}: not a file name")]
    NoFileName {
        /// The option, as typed.
        option: String,
        /// The path.
        path: PathBuf,
    },
    /// Another process holds the target's lock.
    #[error("{path} is being written by another gearbounce process{holder}; wait for it to finish or choose another path")]
    Locked {
        /// The target.
        path: PathBuf,
        /// ` (pid N)` when known.
        holder: String,
    },
}

impl OutputError {
    /// A failed system call on `path`.
    pub fn io(path: &Path, cause: std::io::Error) -> OutputError {
        OutputError::Io {
            path: path.to_path_buf(),
            cause,
        }
    }
}

/// The format of an output, which fixes its extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Format {
    /// A rerun recording (`.rrd`).
    Rrd,
    /// An MCAP recording (`.mcap`).
    Mcap,
    /// A CSV table (any name but `.rrd` and `.mcap`).
    Csv,
    /// Any other file (copied inputs, manifests); any name.
    Other,
}

impl Format {
    /// The naming rule of the format, if `path` breaks it.
    fn broken_rule(self, path: &Path) -> Option<&'static str> {
        let ext = path.extension().and_then(|e| e.to_str());
        match (self, ext) {
            (Format::Rrd, Some("rrd")) | (Format::Mcap, Some("mcap")) => None,
            (Format::Rrd, _) => Some("a rerun recording must be named NAME.rrd"),
            (Format::Mcap, _) => Some("an MCAP recording must be named NAME.mcap"),
            (Format::Csv, Some("rrd" | "mcap")) => Some(
                "a table must not be named like a recording (.rrd, .mcap): it would be taken for one",
            ),
            (Format::Csv | Format::Other, _) => None,
        }
    }
}

/// How a command ended, which decides the names its files get.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Completion {
    /// Everything was computed: the files take the names asked for.
    Complete,
    /// Stopped by a signal: `NAME.interrupted.EXT`.
    Interrupted,
    /// The computation failed (a run diverged): `NAME.failed.EXT`.
    Failed,
}

impl Completion {
    /// The word put before the extension, if any.
    fn marker(self) -> Option<&'static str> {
        match self {
            Completion::Complete => None,
            Completion::Interrupted => Some("interrupted"),
            Completion::Failed => Some("failed"),
        }
    }
}

/// The name a file of `completion` gets for target `path`:
/// `NAME.interrupted.EXT` or `NAME.failed.EXT` unless complete.
pub fn marked_path(path: &Path, completion: Completion) -> PathBuf {
    let Some(marker) = completion.marker() else {
        return path.to_path_buf();
    };
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let name = match path.extension() {
        Some(ext) => format!("{stem}.{marker}.{}", ext.to_string_lossy()),
        None => format!("{stem}.{marker}"),
    };
    path.with_file_name(name)
}

/// One output asked for.
#[derive(Debug, Clone)]
struct Wanted {
    option: String,
    path: PathBuf,
    format: Format,
}

/// Identifies an output of an [`OutputPlan`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OutputId(usize);

/// The inputs and outputs of one command, checked together before any
/// work.
#[derive(Debug, Default)]
pub struct OutputPlan {
    inputs: Vec<PathBuf>,
    outputs: Vec<Wanted>,
}

pub use crate::input::file_kind;

/// What is at a path, without following a final symbolic link and without
/// opening it (so a FIFO never blocks).
fn kind_at(path: &Path) -> Result<Option<&'static str>, OutputError> {
    match std::fs::symlink_metadata(path) {
        Ok(m) => Ok(Some(file_kind(m.file_type()))),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(OutputError::io(path, e)),
    }
}

/// The absolute, normalised form of `path` for comparisons: the parent
/// folder resolved (symbolic links followed) where it exists, the file name
/// kept as given.
fn identity(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_os_string());
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let parent = std::fs::canonicalize(&parent).unwrap_or_else(|_| {
        std::env::current_dir()
            .map(|d| d.join(&parent))
            .unwrap_or(parent)
    });
    match name {
        Some(n) => parent.join(n),
        None => parent,
    }
}

/// Whether two paths name the same file: the same device and inode when
/// both exist, else the same normalised path.
fn same_file(a: &Path, b: &Path) -> bool {
    use std::os::unix::fs::MetadataExt as _;
    if let (Ok(x), Ok(y)) = (std::fs::metadata(a), std::fs::metadata(b)) {
        if x.dev() == y.dev() && x.ino() == y.ino() {
            return true;
        }
    }
    identity(a) == identity(b)
}

impl OutputPlan {
    /// An empty plan.
    pub fn new() -> OutputPlan {
        OutputPlan::default()
    }

    /// Declares a file the command reads: no output may replace it.
    pub fn input(&mut self, path: &Path) {
        self.inputs.push(path.to_path_buf());
    }

    /// Declares an output given with `option` (as the user typed it, for
    /// messages).
    pub fn output(&mut self, option: &str, path: &Path, format: Format) -> OutputId {
        self.outputs.push(Wanted {
            option: option.to_string(),
            path: path.to_path_buf(),
            format,
        });
        OutputId(self.outputs.len() - 1)
    }

    /// Whether the plan writes anything.
    pub fn is_empty(&self) -> bool {
        self.outputs.is_empty()
    }

    /// Checks every output (see the module documentation).
    pub fn check(&self) -> Result<(), OutputError> {
        for (i, w) in self.outputs.iter().enumerate() {
            if w.path.file_name().is_none() || w.path.as_os_str().is_empty() {
                return Err(OutputError::NoFileName {
                    option: w.option.clone(),
                    path: w.path.clone(),
                });
            }
            if let Some(rule) = w.format.broken_rule(&w.path) {
                return Err(OutputError::Extension {
                    option: w.option.clone(),
                    path: w.path.clone(),
                    rule,
                });
            }
            for input in &self.inputs {
                // Nor under the name it would get if interrupted or failed.
                let over = [
                    Completion::Complete,
                    Completion::Interrupted,
                    Completion::Failed,
                ]
                .iter()
                .any(|&c| same_file(&marked_path(&w.path, c), input));
                if over {
                    return Err(OutputError::OverInput {
                        option: w.option.clone(),
                        path: w.path.clone(),
                        input: input.clone(),
                    });
                }
            }
            for earlier in &self.outputs[..i] {
                let clash = [
                    Completion::Complete,
                    Completion::Interrupted,
                    Completion::Failed,
                ]
                .iter()
                .any(|&c| same_file(&marked_path(&w.path, c), &marked_path(&earlier.path, c)));
                if clash {
                    return Err(OutputError::SamePath {
                        first: earlier.option.clone(),
                        second: w.option.clone(),
                        path: w.path.clone(),
                    });
                }
            }
            for completion in [
                Completion::Complete,
                Completion::Interrupted,
                Completion::Failed,
            ] {
                let p = marked_path(&w.path, completion);
                if let Some(what) = kind_at(&p)? {
                    if what != "a regular file" {
                        return Err(OutputError::NotRegular {
                            option: w.option.clone(),
                            path: p,
                            what,
                        });
                    }
                }
            }
        }
        Ok(())
    }

    /// Checks the plan, creates the folders, locks every target and
    /// creates its temporary file. Nothing is written under a target's own
    /// name until [`Outputs::commit`].
    pub fn open(self) -> Result<Outputs, OutputError> {
        self.check()?;
        // Lock in a fixed order, so two commands with overlapping outputs
        // cannot each hold one lock and wait for the other.
        let mut order: Vec<usize> = (0..self.outputs.len()).collect();
        order.sort_by_key(|&i| identity(&self.outputs[i].path));
        let mut locks: Vec<Option<TargetLock>> = (0..self.outputs.len()).map(|_| None).collect();
        for i in order {
            let path = &self.outputs[i].path;
            if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir).map_err(|e| OutputError::io(dir, e))?;
            }
            locks[i] = Some(TargetLock::acquire(path)?);
        }
        // Checked again under the locks: another process may have changed
        // what is there while this one waited.
        OutputPlan {
            inputs: self.inputs.clone(),
            outputs: self.outputs.clone(),
        }
        .check()?;
        let mut files = Vec::with_capacity(self.outputs.len());
        for (w, lock) in self.outputs.into_iter().zip(locks) {
            let lock = lock.ok_or_else(|| {
                OutputError::io(&w.path, std::io::Error::other("target was not locked"))
            })?;
            files.push(PendingFile::create(w, lock)?);
        }
        Ok(Outputs { files })
    }
}

/// One output being written.
#[derive(Debug)]
struct PendingFile {
    wanted: Wanted,
    temp: PathBuf,
    file: Option<File>,
    /// True while the temporary file exists under `temp`.
    live: bool,
    /// Its entry in the table [`emergency_cleanup`] empties.
    _registration: Option<Registration>,
    _lock: TargetLock,
}

impl PendingFile {
    fn create(wanted: Wanted, lock: TargetLock) -> Result<PendingFile, OutputError> {
        let mut name = wanted.path.file_name().unwrap_or_default().to_os_string();
        name.push(format!(".{}.partial", std::process::id()));
        let temp = wanted.path.with_file_name(name);
        // Registered first, so that a signal arriving between the two
        // calls still finds it.
        let registration = cleanup::register(&temp);
        let file = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&temp)
            .map_err(|e| OutputError::io(&temp, e))?;
        Ok(PendingFile {
            wanted,
            temp,
            file: Some(file),
            live: true,
            _registration: registration,
            _lock: lock,
        })
    }

    fn remove(&mut self) {
        self.file = None;
        if self.live {
            let _ = std::fs::remove_file(&self.temp);
            self.live = false;
        }
    }
}

impl Drop for PendingFile {
    fn drop(&mut self) {
        self.remove();
    }
}

/// The locked outputs of a command and their temporary files, from
/// [`OutputPlan::open`]. Dropped without [`Outputs::commit`], every
/// temporary file is removed and nothing under the targets' names changes.
#[derive(Debug)]
pub struct Outputs {
    files: Vec<PendingFile>,
}

impl Outputs {
    /// The opened temporary file of an output, for its writer. Each file can
    /// be taken once.
    pub fn take_file(&mut self, id: OutputId) -> Result<File, OutputError> {
        let f = &mut self.files[id.0];
        f.file.take().ok_or_else(|| {
            OutputError::io(
                &f.wanted.path,
                std::io::Error::other("the output file was already taken"),
            )
        })
    }

    /// Where an output will end up when complete (for messages).
    pub fn path(&self, id: OutputId) -> &Path {
        &self.files[id.0].wanted.path
    }

    /// Where the temporary file of an output is.
    pub fn temp_path(&self, id: OutputId) -> &Path {
        &self.files[id.0].temp
    }

    /// Makes every file durable and renames it into place: the target's
    /// own name when `completion` is complete, else the marked name
    /// ([`marked_path`]). Every file is synced before any is renamed, and
    /// each folder after, so that after a crash or power cut the targets
    /// hold either the earlier files or these. Returns where each went, in
    /// the order the outputs were declared. Outputs listed in `skip` (their
    /// writer never produced a file) are removed instead.
    pub fn commit(
        mut self,
        completion: Completion,
        skip: &[OutputId],
    ) -> Result<Vec<PathBuf>, OutputError> {
        for (i, f) in self.files.iter_mut().enumerate() {
            if skip.contains(&OutputId(i)) {
                f.remove();
            }
            f.file = None;
        }
        // The files are synced at once (the disk writes them out together).
        let synced: Vec<Result<(), OutputError>> = std::thread::scope(|scope| {
            let syncs: Vec<_> = self
                .files
                .iter()
                .filter(|f| f.live)
                .map(|f| {
                    scope.spawn(move || {
                        File::open(&f.temp)
                            .and_then(|file| file.sync_all())
                            .map_err(|e| OutputError::io(&f.temp, e))
                    })
                })
                .collect();
            syncs
                .into_iter()
                .map(|s| {
                    s.join().unwrap_or_else(|_| {
                        Err(OutputError::io(
                            Path::new("."),
                            std::io::Error::other("a sync thread panicked"),
                        ))
                    })
                })
                .collect()
        });
        for r in synced {
            r?;
        }
        // Renamed at once too: a rename over an earlier file also frees
        // that file, which takes as long as the sync on a large one.
        let renamed: Vec<(usize, PathBuf, std::io::Result<()>)> = std::thread::scope(|scope| {
            let renames: Vec<_> = self
                .files
                .iter()
                .enumerate()
                .filter(|(_, f)| f.live)
                .map(|(i, f)| {
                    let target = marked_path(&f.wanted.path, completion);
                    let temp = f.temp.clone();
                    (
                        i,
                        target.clone(),
                        scope.spawn(move || std::fs::rename(temp, target)),
                    )
                })
                .collect();
            renames
                .into_iter()
                .map(|(i, target, r)| {
                    let result = r
                        .join()
                        .unwrap_or_else(|_| Err(std::io::Error::other("a rename thread panicked")));
                    (i, target, result)
                })
                .collect()
        });
        let mut written = Vec::new();
        let mut dirs: Vec<PathBuf> = Vec::new();
        let mut first_error = None;
        for (i, target, result) in renamed {
            if let Err(e) = result {
                first_error.get_or_insert(OutputError::io(&target, e));
                continue;
            }
            self.files[i].live = false;
            let dir = match target.parent() {
                Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
                _ => PathBuf::from("."),
            };
            if !dirs.contains(&dir) {
                dirs.push(dir);
            }
            written.push(target);
        }
        if let Some(e) = first_error {
            return Err(e);
        }
        if completion == Completion::Complete {
            // A complete file supersedes what an interrupted or failed run
            // of the same target left (never an input: the plan refused
            // outputs whose marked names are inputs). Only regular files go.
            for target in &written {
                for stale in [Completion::Interrupted, Completion::Failed] {
                    let old = marked_path(target, stale);
                    let regular = std::fs::symlink_metadata(&old).is_ok_and(|m| m.is_file());
                    if regular {
                        std::fs::remove_file(&old).map_err(|e| OutputError::io(&old, e))?;
                    }
                }
            }
        }
        for dir in dirs {
            File::open(&dir)
                .and_then(|d| d.sync_all())
                .map_err(|e| OutputError::io(&dir, e))?;
        }
        Ok(written)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn marked_names_keep_the_extension_last() {
        let p = Path::new("out/run.rrd");
        assert_eq!(marked_path(p, Completion::Complete), p);
        assert_eq!(
            marked_path(p, Completion::Interrupted),
            Path::new("out/run.interrupted.rrd")
        );
        assert_eq!(
            marked_path(Path::new("points"), Completion::Failed),
            Path::new("points.failed")
        );
    }
}
