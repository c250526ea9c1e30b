//! SIGINT (Ctrl-C) and SIGTERM (what Slurm and Kubernetes send to end a
//! job). The handlers are installed before the command starts
//! ([`install`]), so no signal finds a temporary file unguarded:
//!
//! - until a command asks for the stop flag ([`stop_flag`]), a signal
//!   removes the temporary files and ends the process with 128 + the signal
//!   (130, 143), as the default action would, minus the debris;
//! - once it has (runs, sweeps and studies ask before opening their files),
//!   the first signal sets the flag, so that the files are finished with
//!   what was computed, marked interrupted, and the process exits with the
//!   same status; a second one removes the temporary files at once.
//!
//! The handlers run in the signal itself (no thread to start), so they do
//! only what is safe there: atomic swaps, a `write` to standard error,
//! `unlink` of the registered temporary files, `_exit`.

use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};
use std::sync::{Arc, OnceLock};

/// The first signal received (0 before any).
static RECEIVED: AtomicI32 = AtomicI32::new(0);

/// A command stopped by a signal after finishing its files; the process
/// exits with status 128 + the signal, as an interrupted command does.
#[derive(Debug, thiserror::Error)]
#[error("interrupted by {} {what}; the files hold what was computed and say so (named *.interrupted.*)", signal_name(*.signal))]
pub struct Interrupted {
    /// The signal number.
    pub signal: i32,
    /// What had been done ("after 1234 steps").
    pub what: String,
}

impl Interrupted {
    /// The interruption by the signal that was received, with `what` had
    /// been done.
    pub fn now(what: String) -> Interrupted {
        let signal = match RECEIVED.load(Ordering::SeqCst) {
            0 => libc::SIGINT,
            s => s,
        };
        Interrupted { signal, what }
    }

    /// The exit status: 128 + the signal.
    pub fn exit_code(&self) -> u8 {
        (128 + self.signal).clamp(0, 255) as u8
    }
}

fn signal_name(signal: i32) -> &'static str {
    match signal {
        libc::SIGINT => "SIGINT",
        libc::SIGTERM => "SIGTERM",
        _ => "a signal",
    }
}

/// Set once the running command polls the stop flag.
static POLLED: AtomicBool = AtomicBool::new(false);

/// The stop flag the handlers set.
fn flag() -> &'static Arc<AtomicBool> {
    static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();
    FLAG.get_or_init(|| Arc::new(AtomicBool::new(false)))
}

/// Installs the SIGINT and SIGTERM handlers; called once, before the
/// command runs. If a handler cannot be installed, that signal keeps its
/// default action (the process ends, leaving its temporary files).
pub fn install() {
    let f = flag().clone();
    for (signal, notice) in [
        (
            signal_hook::consts::SIGINT,
            &b"\ninterrupted (SIGINT): finishing the files with what was computed (Ctrl-C again to abort)\n"[..],
        ),
        (
            signal_hook::consts::SIGTERM,
            &b"\nterminated (SIGTERM): finishing the files with what was computed\n"[..],
        ),
    ] {
        let f = f.clone();
        // SAFETY: the action only loads and swaps atomics, writes a static
        // buffer with `write(2)`, unlinks registered paths and calls
        // `_exit`, all async-signal-safe.
        let _ = unsafe {
            signal_hook::low_level::register(signal, move || {
                if !POLLED.load(Ordering::SeqCst) || f.swap(true, Ordering::SeqCst) {
                    gearbounce::output::emergency_cleanup();
                    signal_hook::low_level::exit(128 + signal);
                }
                RECEIVED.store(signal, Ordering::SeqCst);
                libc::write(2, notice.as_ptr().cast(), notice.len());
            })
        };
    }
}

/// The flag set by the first SIGINT or SIGTERM once asked for: from this
/// call on, a signal no longer ends the process at once, and long runs poll
/// the flag and finish their files early. Asked for before the files are
/// opened, so that a signal during their opening finishes them too.
pub fn stop_flag() -> Arc<AtomicBool> {
    POLLED.store(true, Ordering::SeqCst);
    flag().clone()
}
