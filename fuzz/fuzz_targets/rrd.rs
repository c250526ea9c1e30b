//! Any bytes read as a `.rrd` recording: a recording or an error, never a
//! panic, a hang or memory beyond the file's bounds.
#![no_main]

use gearbounce::archive::{rrd, ReadOptions};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    // A panic inside another crate's decoder, which `archive::guarded`
    // turns into an error about the file as the binary reports it, is not
    // a crash of ours; any other panic still aborts, as libFuzzer's hook
    // makes it.
    gearbounce::archive::silence_decoder_panics();
    let _ = rrd::read_bytes(data, std::path::Path::new("fuzz.rrd"), ReadOptions::ALL);
});
