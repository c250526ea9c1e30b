//! A config file and `--set` overrides, as a user could type them: the
//! input's first line holds the overrides (separated by `;`), the rest is
//! the TOML. Whatever the input, loading gives a design or an error, and a
//! design accepted is one whose work is bounded and whose operating point
//! can be changed and checked again.
#![no_main]

use gearbounce::config::{self, Override};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let (first, toml) = text.split_once('\n').unwrap_or(("", text));
    let mut overrides = Vec::new();
    for part in first.split(';').filter(|p| !p.is_empty()) {
        match part.parse::<Override>() {
            Ok(o) => overrides.push(o),
            Err(e) => {
                let _ = e.to_string();
                return;
            }
        }
    }
    match config::parse(toml, "fuzz.toml", &overrides) {
        Ok(design) => {
            let _ = design.work();
            let _ = design.config_toml();
            let _ = design.with(design.run().mean_load_n() * 2.0, design.run().mesh_frequency_hz());
            let _ = gearbounce::linear::check_time_step(&design, false);
        }
        Err(e) => {
            let _ = e.to_string();
        }
    }
});
