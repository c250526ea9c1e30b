//! The designs the benches time: the book case from its config with
//! overrides, and the teeth kernels, that is the book case at 4000 meshes in
//! exact phase bare, with tooth counts (37 and 59), with those counts and
//! zero errors, with both gears' pitch scatter and runout a billion times
//! too small to move the pair (the errors' arithmetic on the book's own
//! motion), and with those errors at ISO 1328 grade 6 size.

use gearbounce_core::config::{self, Design, Override};
use gearbounce_core::sim::Simulation;
use std::path::Path;

/// The book design of `configs/smith-helical.toml` with `overrides`
/// (`section.key=value`).
pub fn book_design(overrides: &[&str]) -> Design {
    let o: Vec<Override> = overrides
        .iter()
        .map(|s| s.parse().expect("override"))
        .collect();
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/smith-helical.toml");
    config::load(&path, &o).expect("book config")
}

/// The book case with `overrides`, ready to run.
pub fn book(overrides: &[&str]) -> Simulation {
    Simulation::new(&book_design(overrides))
}

/// Each teeth kernel's name and overrides, in the order they are reported,
/// the book kernel first; `settle` is added to every one (empty for whole
/// runs, `run.settle_s=4.95` to take a run's figures over its last 1,000
/// steps only, so that its time is the march's).
pub fn teeth_kernels(settle: &[&str]) -> Vec<(&'static str, Vec<String>)> {
    let steady: Vec<String> = ["run.meshes=4000", "run.phase=exact"]
        .iter()
        .chain(settle)
        .map(|s| s.to_string())
        .collect();
    let counted = with(
        &steady,
        &["pinion.teeth=37".into(), "wheel.teeth=59".into()],
    );
    // Both gears' pitch scatter and runout, in units of 10^-`power` m.
    let errors_of = |power: u32| -> Vec<String> {
        vec![
            format!("errors.pinion_pitch_std_m=3e-{power}"),
            format!("errors.wheel_pitch_std_m=3e-{power}"),
            format!("errors.pinion_runout_m=10e-{power}"),
            format!("errors.wheel_runout_m=12e-{power}"),
            "errors.wheel_runout_phase_rad=1".to_string(),
            "errors.seed=1".to_string(),
        ]
    };
    vec![
        ("book_kernel", steady.clone()),
        ("tooth_counts", counted.clone()),
        (
            "counts_and_zero_errors",
            with(&counted, &["errors.pinion_runout_m=0".into()]),
        ),
        (
            "counts_and_femtometre_errors",
            with(&counted, &errors_of(15)),
        ),
        ("counts_and_errors", with(&counted, &errors_of(6))),
    ]
}

/// `base` and then `extra`.
fn with(base: &[String], extra: &[String]) -> Vec<String> {
    base.iter().chain(extra).cloned().collect()
}

/// `overrides` as the `&str`s [`book`] takes.
pub fn strs(overrides: &[String]) -> Vec<&str> {
    overrides.iter().map(String::as_str).collect()
}
