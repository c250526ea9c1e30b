//! The `gearbounce` binary: parses the command line, runs the command, and
//! turns the result into an exit code (0; 1 for an error; 128 + the signal
//! for a command stopped by SIGINT or SIGTERM).

mod cli;

use std::process::ExitCode;

use clap::Parser;

/// Recording passes tens of megabytes through short-lived buffers of a few
/// hundred kilobytes to a few megabytes (Arrow columns, compressed
/// messages). With glibc's defaults each one is a fresh `mmap` whose pages
/// fault in and are zeroed, or heap memory trimmed back to the system and
/// faulted in again; keeping it in the heap makes a 100,000-step recording
/// about a quarter faster. The memory is reused, not leaked.
fn tune_allocator() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: mallopt only changes allocator thresholds, and is called
    // before any thread starts.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, 32 << 20);
        libc::mallopt(libc::M_TRIM_THRESHOLD, 256 << 20);
        libc::mallopt(libc::M_TOP_PAD, 16 << 20);
    }
}

fn main() -> ExitCode {
    // Output piped into `head` and the like: end quietly when the reader
    // goes away, as command-line tools do, instead of failing to print.
    #[cfg(unix)]
    // SAFETY: restoring the default action of a signal before any thread
    // starts has no other effect.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    // A file over the process's size limit (`ulimit -f`) is then a write
    // error with its reason, like a full disk, not a kill.
    #[cfg(unix)]
    // SAFETY: as above.
    unsafe {
        libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
    }
    tune_allocator();
    // A panic inside another crate's decoder of a damaged file is turned
    // into an error about that file (`archive::guarded`): it is not printed
    // as a crash.
    gearbounce::archive::silence_decoder_panics();
    let args = cli::Cli::parse();
    cli::install_signal_handlers();
    match cli::dispatch(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => match e.downcast_ref::<cli::Interrupted>() {
            Some(i) => {
                eprintln!("{i}");
                ExitCode::from(i.exit_code())
            }
            None => {
                eprintln!("error: {e:#}");
                ExitCode::FAILURE
            }
        },
    }
}
