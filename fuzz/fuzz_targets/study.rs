//! A study file: parsed and checked, and when accepted, its first designs
//! drawn and checked (without running them).
#![no_main]

use gearbounce::study::StudyFile;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    match StudyFile::parse(text, "fuzz.toml", "fuzz") {
        Ok(f) => {
            let _ = f.designs();
        }
        Err(e) => {
            let _ = e.to_string();
        }
    }
});
