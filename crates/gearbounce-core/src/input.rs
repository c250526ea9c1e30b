//! Opening the files a command reads (configs, study files, traces,
//! recordings) so that no input can hang it or grow it without bound:
//!
//! - the path is opened with `O_NONBLOCK`, so a FIFO with no writer or a
//!   terminal answers at once instead of blocking the open;
//! - what was opened is checked with `fstat` on the open descriptor (not
//!   the path, which could be swapped between a check and the open), and
//!   anything but a regular file is refused, naming what it is;
//! - its size is checked against a bound before anything is read, and the
//!   read itself stops one byte past the bound, so a file that grows while
//!   it is read is refused as well.
//!
//! Nothing here knows what the files contain.

use std::fs::File;
use std::io::Read as _;
use std::path::{Path, PathBuf};

/// Largest config or study file read (bytes): 4 MiB, a thousand times a
/// real one.
pub const MAX_TEXT_BYTES: u64 = 4 << 20;

/// Why an input could not be read. Every message names the path.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum InputError {
    /// The system refused to open or read it.
    #[error("{path}: {cause}")]
    Io {
        /// The path given.
        path: PathBuf,
        /// The operating system's error.
        cause: std::io::Error,
    },
    /// It is not a regular file (a directory, a FIFO, a device, a socket).
    #[error("{path}: it is {what}, not a regular file; give the path of a {role}")]
    NotRegular {
        /// The path given.
        path: PathBuf,
        /// What it is ("a FIFO").
        what: &'static str,
        /// What the command wanted ("config file").
        role: &'static str,
    },
    /// It is larger than a file of its role may be.
    #[error("{path}: {bytes} bytes is more than a {role} may have ({limit} bytes, {limit_mib} MiB)", limit_mib = *limit as f64 / 1048576.0)]
    TooLarge {
        /// The path given.
        path: PathBuf,
        /// Its size (bytes), or the bound plus one when it grew while read.
        bytes: u64,
        /// The bound (bytes).
        limit: u64,
        /// What the command wanted ("config file").
        role: &'static str,
    },
    /// It is not UTF-8 text.
    #[error("{path}: not UTF-8 text (a {role} is TOML text)")]
    NotText {
        /// The path given.
        path: PathBuf,
        /// What the command wanted.
        role: &'static str,
    },
}

impl InputError {
    /// Whether there is nothing at the path.
    pub fn is_missing(&self) -> bool {
        matches!(self, InputError::Io { cause, .. } if cause.kind() == std::io::ErrorKind::NotFound)
    }

    /// The path the error is about.
    pub fn path(&self) -> &Path {
        match self {
            InputError::Io { path, .. }
            | InputError::NotRegular { path, .. }
            | InputError::TooLarge { path, .. }
            | InputError::NotText { path, .. } => path,
        }
    }
}

/// What a file type is, in words: "a regular file", "a directory", "a
/// FIFO", …
pub fn file_kind(t: std::fs::FileType) -> &'static str {
    use std::os::unix::fs::FileTypeExt as _;
    if t.is_file() {
        "a regular file"
    } else if t.is_dir() {
        "a directory"
    } else if t.is_symlink() {
        "a symbolic link"
    } else if t.is_fifo() {
        "a FIFO"
    } else if t.is_char_device() {
        "a character device"
    } else if t.is_block_device() {
        "a block device"
    } else if t.is_socket() {
        "a socket"
    } else {
        "a special file"
    }
}

/// A regular file opened for reading, with its size when opened.
#[derive(Debug)]
pub struct Input {
    /// The open file.
    pub file: File,
    /// Its size when opened (bytes).
    pub len: u64,
}

/// Opens `path` for reading without blocking and refuses anything but a
/// regular file; `role` says what it was meant to be, for the message.
pub fn open_regular(path: &Path, role: &'static str) -> Result<Input, InputError> {
    use std::os::unix::fs::OpenOptionsExt as _;
    let file = std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(libc::O_NONBLOCK | libc::O_NOCTTY)
        .open(path)
        .map_err(|cause| InputError::Io {
            path: path.to_path_buf(),
            cause,
        })?;
    let meta = file.metadata().map_err(|cause| InputError::Io {
        path: path.to_path_buf(),
        cause,
    })?;
    if !meta.is_file() {
        return Err(InputError::NotRegular {
            path: path.to_path_buf(),
            what: file_kind(meta.file_type()),
            role,
        });
    }
    Ok(Input {
        file,
        len: meta.len(),
    })
}

/// Reads a whole regular file of at most `limit` bytes.
pub fn read_bytes(path: &Path, role: &'static str, limit: u64) -> Result<Vec<u8>, InputError> {
    let input = open_regular(path, role)?;
    let too_large = |bytes| InputError::TooLarge {
        path: path.to_path_buf(),
        bytes,
        limit,
        role,
    };
    if input.len > limit {
        return Err(too_large(input.len));
    }
    let mut out = Vec::with_capacity(input.len as usize);
    input
        .file
        .take(limit.saturating_add(1))
        .read_to_end(&mut out)
        .map_err(|cause| InputError::Io {
            path: path.to_path_buf(),
            cause,
        })?;
    if out.len() as u64 > limit {
        return Err(too_large(out.len() as u64));
    }
    Ok(out)
}

/// Reads a whole regular UTF-8 text file of at most [`MAX_TEXT_BYTES`].
pub fn read_text(path: &Path, role: &'static str) -> Result<String, InputError> {
    let bytes = read_bytes(path, role, MAX_TEXT_BYTES)?;
    String::from_utf8(bytes).map_err(|_| InputError::NotText {
        path: path.to_path_buf(),
        role,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_directory_a_device_and_an_oversized_file_are_refused_by_name() {
        let dir = tempfile::tempdir().expect("temp dir");
        let e = read_text(dir.path(), "config file").expect_err("a directory");
        assert!(
            e.to_string()
                .contains("it is a directory, not a regular file"),
            "{e}"
        );
        let e = read_text(Path::new("/dev/zero"), "config file").expect_err("a device");
        assert!(e.to_string().contains("a character device"), "{e}");
        let big = dir.path().join("big.toml");
        std::fs::write(&big, vec![b'#'; 100]).expect("write");
        let e = read_bytes(&big, "config file", 99).expect_err("too large");
        assert!(
            e.to_string()
                .contains("100 bytes is more than a config file may have (99 bytes"),
            "{e}"
        );
        assert_eq!(
            read_bytes(&big, "config file", 100).expect("fits").len(),
            100
        );
        let e = read_text(&dir.path().join("none.toml"), "config file").expect_err("missing");
        assert!(e.is_missing(), "{e}");
    }

    #[test]
    fn a_fifo_with_no_writer_is_refused_at_once() {
        let dir = tempfile::tempdir().expect("temp dir");
        let fifo = dir.path().join("fifo.toml");
        let c = std::ffi::CString::new(fifo.as_os_str().as_encoded_bytes()).expect("path");
        // SAFETY: `c` is a valid NUL-terminated path for the duration of the call.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        let t = std::time::Instant::now();
        let e = read_text(&fifo, "config file").expect_err("a FIFO");
        assert!(e.to_string().contains("it is a FIFO"), "{e}");
        assert!(t.elapsed() < std::time::Duration::from_secs(1));
    }
}
