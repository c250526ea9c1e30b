//! Any bytes read as a `.rrd` recording: a recording or an error, never a
//! panic, a hang or memory beyond the file's bounds.
#![no_main]

use gearbounce::archive::{rrd, ReadOptions};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = rrd::read_bytes(data, std::path::Path::new("fuzz.rrd"), ReadOptions::ALL);
});
