//! Any bytes read as an `.mcap` recording: a recording or an error, never a
//! panic, a hang or memory beyond the file's bounds.
#![no_main]

use gearbounce::archive::{mcap, ReadOptions};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = mcap::read_bytes(data, std::path::Path::new("fuzz.mcap"), ReadOptions::ALL);
});
