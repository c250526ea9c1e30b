//! Sweep files: `sweep --detail` writes every point's instants, and the
//! sweep `.rrd`, `.mcap` and CSV hold the same points.

mod common;

/// `gearbounce sweep --detail` writes every point's instants into the sweep
/// `.rrd`; read back, the 800 Hz point's force trace is the one `run` gives
/// for that point alone. The sweep `.mcap` and `.rrd` hold the same points,
/// equal to the CSV.
#[test]
fn sweep_files_hold_the_points_and_the_detail_of_each() {
    use gearbounce::archive::{self, rrd};
    let dir = tempfile::tempdir().expect("tempdir");
    let path = |n: &str| dir.path().join(n).to_str().expect("path").to_string();
    common::run_cli_ok(&[
        "sweep",
        "configs/smith-helical.toml",
        "--set",
        "run.phase=book",
        "--from",
        "700",
        "--to",
        "900",
        "--step",
        "100",
        "--detail",
        "--rrd",
        &path("s.rrd"),
        "--mcap",
        &path("s.mcap"),
        "--csv",
        &path("s.csv"),
    ]);
    common::run_cli_ok(&[
        "run",
        "configs/smith-helical.toml",
        "--set",
        "run.phase=book",
        "--frequency",
        "800",
        "--no-rrd",
        "--no-mcap",
        "--csv",
        &path("p.csv"),
    ]);
    let alone =
        gearbounce::archive::csv::read_trace(std::path::Path::new(&path("p.csv"))).expect("csv");
    let detail = rrd::read_point_trace(
        std::path::Path::new(&path("s.rrd")),
        "/detail/3000N/up/800Hz",
    )
    .expect("detail");
    assert_eq!(detail.len(), alone.len(), "one row per instant");
    for (a, b) in detail.iter().zip(&alone) {
        assert_eq!(a.step, b.step);
        assert_eq!(a.contact_force_n, b.contact_force_n, "step {}", a.step);
        assert_eq!(a.time_s, b.time_s, "step {}", a.step);
        assert_eq!(a.pinion_bearing_force_n, b.pinion_bearing_force_n);
    }
    let missing = rrd::read_point_trace(
        std::path::Path::new(&path("s.rrd")),
        "/detail/3000N/up/750Hz",
    )
    .expect("reads");
    assert!(missing.is_empty());
    let from_rrd = archive::open(std::path::Path::new(&path("s.rrd"))).expect("rrd");
    let from_mcap = archive::open(std::path::Path::new(&path("s.mcap"))).expect("mcap");
    let (Some(a), Some(b)) = (from_rrd.as_sweep(), from_mcap.as_sweep()) else {
        panic!("both are sweeps");
    };
    assert_eq!(a.points, b.points);
    assert!(a.detail, "the .rrd says it holds every point's instants");
    assert!(!b.detail, "the .mcap holds the points only");
    assert_eq!(a.points.len(), 3);
    let csv = std::fs::read_to_string(path("s.csv")).expect("csv");
    let rows: Vec<Vec<&str>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(rows.len(), a.points.len());
    for (p, row) in a.points.iter().zip(&rows) {
        assert_eq!(p.mesh_frequency_hz, row[0].parse::<f64>().expect("number"));
        assert_eq!(
            p.max_contact_force_n,
            row[3].parse::<f64>().expect("number")
        );
    }
}
