//! Back-flank contact through the files: the trace CSV's columns, the
//! `.rrd` and `.mcap` entities and channels, `inspect --event BN`, `compare`
//! of back-flank impacts, and the sweep's impact regimes.

mod common;

use common::design;
use gearbounce::config::Design;
use gearbounce::record::MemoryRecorder;
use gearbounce::sim::Simulation;

/// Per instant of a run of `d`: the drive and back-flank forces (N).
fn forces(d: &Design) -> Vec<(f64, f64)> {
    let mut rec = MemoryRecorder::default();
    Simulation::new(d).run(&mut rec, None).expect("runs");
    rec.rows
        .iter()
        .map(|r| (r.contact_force_n, r.back_contact_force_n))
        .collect()
}

/// Runs the binary, failing the test with its error output unless it
/// succeeds; returns what it printed.
fn cli(args: &[&str]) -> String {
    let out = common::run_cli_ok(args);
    String::from_utf8_lossy(&out.stdout).into_owned()
}

const IMPACTING: [&str; 6] = [
    "--set",
    "run.mean_load_n=500",
    "--set",
    "run.mesh_frequency_hz=1150",
    "--set",
    "mesh.backlash_m=100e-6",
];

#[test]
fn recordings_and_the_trace_carry_the_back_flank() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = |n: &str| dir.path().join(n).to_str().expect("path").to_string();
    let (rrd, mcap, csv) = (path("b.rrd"), path("b.mcap"), path("b.csv"));
    let mut args = vec!["run", "configs/smith-helical.toml"];
    args.extend(IMPACTING);
    args.extend(["--rrd", &rrd, "--mcap", &mcap, "--csv", &csv]);
    cli(&args);
    // The trace: two more columns, equal to the simulation's.
    let rows = gearbounce::archive::csv::read_trace(std::path::Path::new(&csv)).expect("reads");
    let d = design(&[
        "run.mean_load_n=500",
        "run.mesh_frequency_hz=1150",
        "mesh.backlash_m=100e-6",
    ]);
    let now = forces(&d);
    assert_eq!(rows.len(), now.len());
    for (r, f) in rows.iter().zip(&now) {
        assert_eq!(r.back_contact_force_n, f.1);
        assert_eq!(r.contact_force_n, f.0);
    }
    assert!(rows.iter().any(|r| r.back_slices_in_contact > 0));
    // Both recordings: the same back-flank impacts, and the interference
    // at one of them.
    let a = cli(&["inspect", &rrd, "--event", "B3"]);
    let b = cli(&["inspect", &mcap, "--event", "b3"]);
    // The listing is the same; the arrays agree to the `.rrd`'s half
    // precision.
    let table = |t: &str| {
        let from = t.find("back flanks (backlash").expect("back-flank lines");
        let to = t[from..].find("\n\n").expect("the array follows") + from;
        t[from..to].to_string()
    };
    assert_eq!(table(&a), table(&b));
    let values = |t: &str| -> Vec<f64> {
        t.lines()
            .rev()
            .take(4)
            .flat_map(|l| l.split(',').map(|v| v.parse::<f64>().expect("number")))
            .collect()
    };
    for (x, y) in values(&a).iter().zip(values(&b)) {
        assert!(
            (x - y).abs() <= 0.11 + y.abs() / 1000.0,
            "{x} µm in the .rrd, {y} µm in the .mcap"
        );
    }
    assert!(
        a.contains("back flanks (backlash 100.0 µm): 8 impacts"),
        "{a}"
    );
    assert!(a.contains("at back-flank impact B3"), "{a}");
    let pattern: Vec<&str> = a.lines().rev().take(4).collect();
    assert!(
        pattern.iter().all(|l| l.split(',').count() == 21),
        "{pattern:?}"
    );
    assert!(
        pattern.iter().any(|l| l
            .split(',')
            .any(|v| v.parse::<f64>().is_ok_and(|x| x > 0.0))),
        "a back-flank slice touches at the impact: {pattern:?}"
    );
    // Errors that name the choice.
    let out = common::run_cli(&["inspect", &rrd, "--event", "B99"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--event B99: the run has back-flank impacts B1 to B8"),
        "{err}"
    );
    let out = common::run_cli(&["inspect", &rrd, "--event", "x2"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("BN (B1, B2, …) for back-flank impact N"),
        "{err}"
    );
    // compare matches the back-flank impacts of the two files.
    let text = cli(&["compare", &rrd, &mcap, "--json"]);
    let v: serde_json::Value = serde_json::from_str(&text).expect("json");
    let back = v["back_events"].as_array().expect("back events");
    assert_eq!(back.len(), 8);
    assert!(back.iter().all(|e| e["first_start_s"] == e["start_s"]));
}

#[test]
fn a_trace_without_backlash_keeps_its_twelve_columns() {
    let dir = tempfile::tempdir().expect("tempdir");
    let csv = dir.path().join("t.csv");
    let csv = csv.to_str().expect("path");
    cli(&[
        "run",
        "configs/smith-helical.toml",
        "--no-rrd",
        "--no-mcap",
        "--csv",
        csv,
    ]);
    let text = std::fs::read_to_string(csv).expect("csv");
    let header = text.lines().next().expect("header");
    assert_eq!(header, gearbounce::schema::trace::CSV_COLUMNS.join(","));
}

#[test]
fn sweep_points_carry_the_impact_regime() {
    let dir = tempfile::tempdir().expect("tempdir");
    let csv = dir.path().join("s.csv");
    let csv = csv.to_str().expect("path");
    cli(&[
        "sweep",
        "configs/smith-helical.toml",
        "--set",
        "mesh.backlash_m=100e-6",
        "--loads",
        "500,3000",
        "--from",
        "300",
        "--to",
        "1150",
        "--step",
        "850",
        "--no-rrd",
        "--no-mcap",
        "--csv",
        csv,
    ]);
    let text = std::fs::read_to_string(csv).expect("csv");
    let mut lines = text.lines();
    let header = lines.next().expect("header");
    assert!(
        header.ends_with(",back_flank_impacts,impact_regime"),
        "{header}"
    );
    let regime = |load: &str, hz: &str| {
        text.lines()
            .find(|l| l.starts_with(&format!("{hz},{load},")))
            .and_then(|l| l.rsplit(',').next())
            .unwrap_or_else(|| panic!("no row for {load} N, {hz} Hz in\n{text}"))
            .to_string()
    };
    // The regimes the single runs show: 500 N at 1150 Hz strikes the back
    // flanks, 3 kN at 300 Hz never parts.
    assert_eq!(regime("500", "1150"), "double_sided");
    assert_eq!(regime("3000", "300"), "none");
    let d = design(&[
        "run.mean_load_n=500",
        "run.mesh_frequency_hz=1150",
        "mesh.backlash_m=100e-6",
    ]);
    let mut rec = MemoryRecorder::default();
    Simulation::new(&d).run(&mut rec, None).expect("runs");
    let s = rec.summary.expect("summary");
    assert_eq!(
        s.impact_regime(),
        gearbounce::sim::ImpactRegime::DoubleSided
    );
    let n = s.back_flank_impacts_after_settling().expect("counted");
    let row = text
        .lines()
        .find(|l| l.starts_with("1150,500,"))
        .expect("row");
    assert!(
        row.ends_with(&format!(",{n},double_sided")),
        "{row} vs {n} impacts"
    );
}
