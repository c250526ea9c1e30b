//! The temporary files of the running process, kept where a signal handler
//! can remove them: a fixed table of C strings swapped in and out
//! atomically, so that [`emergency_cleanup`] does nothing a signal handler
//! may not (no allocation, no lock, only `unlink`).

use std::ffi::{c_char, CString};
use std::path::Path;
use std::ptr::null_mut;
use std::sync::atomic::{AtomicPtr, Ordering};

/// Temporary files tracked at once; more are still removed on every
/// ordinary exit, only not from a signal handler.
const SLOTS: usize = 256;

static TABLE: [AtomicPtr<c_char>; SLOTS] = [const { AtomicPtr::new(null_mut()) }; SLOTS];

/// A temporary file in the table; leaving the table when dropped.
#[derive(Debug)]
pub(crate) struct Registration {
    slot: usize,
}

/// Puts `path` in the table; `None` when the table is full or the path
/// cannot be a C string.
pub(crate) fn register(path: &Path) -> Option<Registration> {
    use std::os::unix::ffi::OsStrExt as _;
    let c = CString::new(path.as_os_str().as_bytes()).ok()?.into_raw();
    for (slot, entry) in TABLE.iter().enumerate() {
        if entry
            .compare_exchange(null_mut(), c, Ordering::AcqRel, Ordering::Acquire)
            .is_ok()
        {
            return Some(Registration { slot });
        }
    }
    // SAFETY: `c` came from `CString::into_raw` above and was not stored.
    drop(unsafe { CString::from_raw(c) });
    None
}

impl Drop for Registration {
    fn drop(&mut self) {
        let c = TABLE[self.slot].swap(null_mut(), Ordering::AcqRel);
        if !c.is_null() {
            // SAFETY: the table only holds pointers from `CString::into_raw`,
            // and the swap made this the only owner.
            drop(unsafe { CString::from_raw(c) });
        }
    }
}

/// Removes every temporary file in the table. Async-signal-safe: it only
/// swaps atomics and calls `unlink(2)`; the strings are not freed (the
/// process is about to end).
pub fn emergency_cleanup() {
    for entry in &TABLE {
        let c = entry.swap(null_mut(), Ordering::AcqRel);
        if !c.is_null() {
            // SAFETY: a NUL-terminated string from `CString::into_raw`, now
            // owned here.
            unsafe {
                libc::unlink(c);
            }
        }
    }
}
