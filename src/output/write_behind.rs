//! A file being written start to end whose data are sent to the disk as
//! they come. The page cache would otherwise hold a whole recording (tens of
//! MB) until the sync at commit, and that sync would then wait for all of it
//! to reach the disk after the last byte. Every [`STEP`] bytes the range
//! just written is handed to the kernel's writeback (`sync_file_range`,
//! which starts the writes and does not wait), so by the commit most of the
//! file is on the disk and its sync has little left to do. The sync at
//! commit stays what makes the file durable; this only starts the work
//! earlier, so a failure here is no error.

use std::fs::File;
use std::io::Write;

/// Bytes written between two writeback requests.
pub const STEP: u64 = 4 << 20;

/// A file written sequentially from its start, with writeback started as
/// it grows.
#[derive(Debug)]
pub struct WriteBehind {
    file: File,
    /// Bytes written so far (the file's length).
    written: u64,
    /// Where the range not yet handed to writeback starts.
    pending_from: u64,
}

impl WriteBehind {
    /// Wraps `file`, new and empty, to be written from its start.
    pub fn new(file: File) -> WriteBehind {
        WriteBehind {
            file,
            written: 0,
            pending_from: 0,
        }
    }

    /// The file, for its sync.
    pub fn into_file(self) -> File {
        self.file
    }

    /// Starts writeback of the range written since the last request.
    fn start_writeback(&mut self) {
        let (from, len) = (self.pending_from, self.written - self.pending_from);
        self.pending_from = self.written;
        #[cfg(target_os = "linux")]
        {
            use std::os::fd::AsRawFd as _;
            let (Ok(from), Ok(len)) = (i64::try_from(from), i64::try_from(len)) else {
                return;
            };
            // SAFETY: sync_file_range only reads its integer arguments; the
            // descriptor belongs to `self.file`, open for the whole call.
            // Its result is ignored: it only starts writes early, and the
            // sync at commit reports any failure of the file.
            let _ = unsafe {
                libc::sync_file_range(
                    self.file.as_raw_fd(),
                    from,
                    len,
                    libc::SYNC_FILE_RANGE_WRITE,
                )
            };
        }
        #[cfg(not(target_os = "linux"))]
        let _ = (from, len);
    }
}

impl Write for WriteBehind {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.file.write(buf)?;
        self.written += n as u64;
        if self.written - self.pending_from >= STEP {
            self.start_writeback();
        }
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.file.flush()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Read as _;

    #[test]
    fn writes_what_it_is_given_and_hands_back_the_file() {
        let dir = tempfile::tempdir().expect("temporary folder");
        let path = dir.path().join("f");
        let mut w = WriteBehind::new(File::create(&path).expect("create"));
        let block: Vec<u8> = (0..=255u8).cycle().take(1 << 20).collect();
        for _ in 0..9 {
            w.write_all(&block).expect("write");
        }
        assert_eq!(w.written, 9 << 20);
        // Writeback was asked for twice (at 4 and 8 MiB); the last MiB waits.
        assert_eq!(w.pending_from, 8 << 20);
        w.into_file().sync_all().expect("sync");
        let mut back = Vec::new();
        File::open(&path)
            .expect("open")
            .read_to_end(&mut back)
            .expect("read");
        assert_eq!(back.len(), 9 << 20);
        assert!(back.chunks(1 << 20).all(|c| c == &block[..]));
    }
}
