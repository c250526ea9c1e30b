//! Helpers shared by the core's integration tests: reading the Octave
//! fixtures and loading designs with overrides.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use gearbounce_core::config::{self, Design, Override};

/// Root of the repository (the configs are there).
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A fixture file under this crate's tests/fixtures (the Octave outputs).
pub fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

/// The book's config with `--set` style overrides.
pub fn design(overrides: &[&str]) -> Design {
    design_from("configs/smith-helical.toml", overrides)
}

/// A config under the repository root with overrides.
pub fn design_from(config: &str, overrides: &[&str]) -> Design {
    let o: Vec<Override> = overrides
        .iter()
        .map(|s| s.parse().expect("override"))
        .collect();
    config::load(&root().join(config), &o).expect("config loads")
}

/// The Octave trace: per book step n = 1..N, (force N, pinion displacement µm).
pub fn octave_trace(path: &Path) -> Vec<(f64, f64)> {
    let text = std::fs::read_to_string(path).expect("fixture");
    text.lines()
        .skip(1)
        .map(|l| {
            let f: Vec<f64> = l
                .split(',')
                .map(|x| x.trim().parse().expect("number"))
                .collect();
            (f[1], f[2])
        })
        .collect()
}

/// A CSV of integers or numbers, as rows.
pub fn numbers_csv(path: &Path, skip_header: bool) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(path).expect("fixture");
    text.lines()
        .skip(usize::from(skip_header))
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            l.split(',')
                .map(|x| x.trim().parse().expect("number"))
                .collect()
        })
        .collect()
}
