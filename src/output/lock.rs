//! One writer per output: an exclusive `flock` on `.NAME.lock` beside the
//! target, held from before the first byte is written until the files are
//! committed. The kernel releases it however the process ends, so a crash
//! never leaves a target locked; the lock file itself is removed on
//! release.

use std::fs::File;
use std::io::{Read as _, Seek as _, Write as _};
use std::os::unix::fs::{MetadataExt as _, OpenOptionsExt as _};
use std::os::unix::io::AsRawFd as _;
use std::path::{Path, PathBuf};

use super::OutputError;

/// A held lock on one target.
#[derive(Debug)]
pub(crate) struct TargetLock {
    file: File,
    lock_path: PathBuf,
}

/// `.NAME.lock` in the target's folder.
fn lock_path(target: &Path) -> PathBuf {
    let name = target.file_name().unwrap_or_default().to_string_lossy();
    target.with_file_name(format!(".{name}.lock"))
}

impl TargetLock {
    /// Locks `target`, or says which process holds it. Temporary files of
    /// earlier writers of the target that ended without cleaning up
    /// (`NAME.<pid>.partial`) are removed once the lock is held: no other
    /// writer can be using them.
    pub(crate) fn acquire(target: &Path) -> Result<TargetLock, OutputError> {
        let lock_path = lock_path(target);
        // The lock file can be removed by the holder between this process
        // opening it and locking it; then lock the new one instead.
        for _ in 0..16 {
            let mut file = std::fs::OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .custom_flags(libc::O_NOFOLLOW | libc::O_CLOEXEC)
                .mode(0o644)
                .open(&lock_path)
                .map_err(|e| OutputError::io(&lock_path, e))?;
            // SAFETY: flock on a descriptor this function owns.
            let r = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
            if r != 0 {
                let err = std::io::Error::last_os_error();
                if err.raw_os_error() == Some(libc::EWOULDBLOCK) {
                    let mut holder = String::new();
                    let _ = file.read_to_string(&mut holder);
                    let holder = holder.trim();
                    return Err(OutputError::Locked {
                        path: target.to_path_buf(),
                        holder: if holder.is_empty() {
                            String::new()
                        } else {
                            format!(" (pid {holder})")
                        },
                    });
                }
                return Err(OutputError::io(&lock_path, err));
            }
            let held = file
                .metadata()
                .map_err(|e| OutputError::io(&lock_path, e))?;
            let same = std::fs::symlink_metadata(&lock_path)
                .is_ok_and(|now| now.dev() == held.dev() && now.ino() == held.ino());
            if !same {
                continue;
            }
            let pid = format!("{}\n", std::process::id());
            file.set_len(0)
                .and_then(|_| file.rewind())
                .and_then(|_| file.write_all(pid.as_bytes()))
                .map_err(|e| OutputError::io(&lock_path, e))?;
            remove_stale_partials(target);
            return Ok(TargetLock { file, lock_path });
        }
        Err(OutputError::io(
            &lock_path,
            std::io::Error::other("the lock file kept being replaced while locking it"),
        ))
    }
}

/// Removes `NAME.<digits>.partial` regular files beside `target`.
fn remove_stale_partials(target: &Path) {
    let (Some(dir), Some(name)) = (target.parent(), target.file_name()) else {
        return;
    };
    let dir = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    let prefix = format!("{}.", name.to_string_lossy());
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let file_name = entry.file_name();
        let file_name = file_name.to_string_lossy();
        let Some(middle) = file_name
            .strip_prefix(&prefix)
            .and_then(|rest| rest.strip_suffix(".partial"))
        else {
            continue;
        };
        let is_regular = entry.file_type().is_ok_and(|t| t.is_file());
        if is_regular && !middle.is_empty() && middle.bytes().all(|b| b.is_ascii_digit()) {
            let _ = std::fs::remove_file(entry.path());
        }
    }
}

impl Drop for TargetLock {
    fn drop(&mut self) {
        // Removed while still held, so that a process waiting on this file
        // sees it replaced and locks the new one.
        let _ = std::fs::remove_file(&self.lock_path);
        let _ = &self.file;
    }
}
