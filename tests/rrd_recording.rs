//! The `.rrd` written by `gearbounce run`, read back with rerun::dataframe
//! (no re-simulation) and checked against the CSV trace and the `.mcap` of
//! the same run.

mod common;

use gearbounce::archive::csv::read_trace;
use gearbounce::archive::{mcap, rrd, ReadOptions};

use common::run_cli as run;

fn check_case(extra: &[&str], name: &str) {
    let dir = tempfile::tempdir().expect("tempdir");
    let rrd = dir.path().join(format!("{name}.rrd"));
    let csv = dir.path().join(format!("{name}.csv"));
    let mcap_path = dir.path().join(format!("{name}.mcap"));
    let mut args = vec![
        "run",
        "configs/smith-helical.toml",
        "--mcap",
        mcap_path.to_str().expect("path"),
        "--rrd",
        rrd.to_str().expect("path"),
        "--csv",
        csv.to_str().expect("path"),
    ];
    args.extend_from_slice(extra);
    let out = common::run_cli_ok(&args);
    let trace = read_trace(&csv).expect("csv");
    let archived = rrd::read_with_dataframe(&rrd, ReadOptions::ALL)
        .expect("rrd reads back")
        .as_run()
        .expect("a run")
        .clone();
    assert_eq!(archived.kind, "run");
    assert_eq!(archived.status, "complete");
    assert_eq!(archived.rows.len(), trace.len(), "one row per instant");
    for (a, b) in archived.rows.iter().zip(&trace) {
        assert_eq!(a.step, b.step);
        assert_eq!(
            a.contact_force_n, b.contact_force_n,
            "force at step {}",
            a.step
        );
        assert_eq!(a.pinion_bearing_force_n, b.pinion_bearing_force_n);
        assert!((a.pinion_lateral_m - b.pinion_lateral_m).abs() <= 1e-15);
    }
    let (lines, slices) = archived.interference_shape;
    assert_eq!(
        archived.interference_um.len(),
        trace.len(),
        "an array at every step"
    );
    for arr in &archived.interference_um {
        assert_eq!(arr.len(), lines * slices);
    }
    // The .rrd keeps the interference as half floats, the .mcap as f32:
    // they agree to the half-float rounding (11 significant bits).
    let reference = mcap::read_run(&mcap_path).expect("mcap reads back");
    assert_eq!(reference.interference_shape, (lines, slices));
    assert_eq!(
        reference.interference_um.len(),
        archived.interference_um.len()
    );
    let mut worst = 0.0f32;
    for (a, b) in archived
        .interference_um
        .iter()
        .zip(&reference.interference_um)
    {
        for (x, y) in a.iter().zip(b) {
            let tolerance = y.abs() * 2f32.powi(-11) + 1e-6;
            assert!((x - y).abs() <= tolerance, "{x} vs {y} µm");
            worst = worst.max((x - y).abs());
        }
    }
    assert!(worst > 0.0, "the arrays were compared");
    let losses = archived.log.iter().filter(|e| e.level == "WARN").count();
    assert_eq!(losses, archived.summary.loss_of_contact_events);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains(&format!("loss-of-contact events: {losses}")),
        "{stdout}"
    );
    assert!(archived.config_toml.contains("mean_load_n"));
    assert!(common::partial_files(dir.path()).is_empty());
}

#[test]
fn book_case_recording_matches_its_csv() {
    check_case(&[], "book");
}

#[test]
fn other_variant_in_exact_phase_matches_its_csv() {
    check_case(
        &[
            "--load",
            "1500",
            "--frequency",
            "1150",
            "--set",
            "run.phase=exact",
            "--set",
            "mesh.slices=15",
            "--set",
            "mesh.contact_lines=3",
        ],
        "exact",
    );
}

#[test]
fn heavy_load_recording_has_no_events() {
    let dir = tempfile::tempdir().expect("tempdir");
    let rrd = dir.path().join("heavy.rrd");
    let out = run(&[
        "run",
        "configs/heavy-load.toml",
        "--no-mcap",
        "--rrd",
        rrd.to_str().expect("p"),
    ]);
    assert!(out.status.success());
    let a = rrd::read_run(&rrd).expect("reads");
    assert_eq!(a.summary.loss_of_contact_events, 0);
    assert!(a.log.is_empty());
}

#[test]
fn a_diverged_run_leaves_no_finished_looking_file() {
    let dir = tempfile::tempdir().expect("tempdir");
    let rrd = dir.path().join("bad.rrd");
    let out = run(&[
        "run",
        "configs/heavy-load.toml",
        "--no-mcap",
        "--rrd",
        rrd.to_str().expect("p"),
        "--set",
        "run.time_step_s=4e-4",
        "--set",
        "run.mesh_frequency_hz=100",
        "--set",
        "run.meshes=200",
        "--set",
        "run.settle_s=0",
        "--allow-unstable-step",
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("diverged at step"), "{err}");
    assert!(err.contains("stable"), "{err}");
    assert!(!rrd.exists(), "no file under the final name");
    assert!(
        dir.path().join("bad.failed.rrd").exists(),
        "kept as .failed"
    );
    assert!(common::partial_files(dir.path()).is_empty());
}
