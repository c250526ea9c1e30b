//! Recordings written by earlier builds (`tests/fixtures/archive/`), read by
//! this one. Each file was written once and is never regenerated: if an
//! upgrade of rerun, of `mcap` or of the schema stops reading one, these
//! tests fail and say which file and why.
//!
//! The figures asserted here are of two kinds: those printed by the build
//! that wrote the files (regression pins from our own earlier output, the
//! book case at 3 kN and 800 Hz), and those of the same design simulated
//! now, which the archive must equal because book mode is bit-stable.

mod common;

use std::path::PathBuf;

use common::{design, run_cli};
use gearbounce::archive::{self, Archived, ArchivedRun};
use gearbounce::record::MemoryRecorder;
use gearbounce::sim::Simulation;

fn fixture(name: &str) -> PathBuf {
    common::fixture("archive").join(name)
}

fn open_run(name: &str) -> ArchivedRun {
    let path = fixture(name);
    match archive::open(&path) {
        Ok(Archived::Run(r)) => *r,
        Ok(_) => panic!("{name}: not read as a run"),
        Err(e) => panic!("{name} is no longer readable: {e}"),
    }
}

fn cli(args: &[&str]) -> String {
    let o = run_cli(args);
    assert!(
        o.status.success(),
        "gearbounce {args:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The book case simulated by today's build, every interference array kept.
fn simulated(overrides: &[&str]) -> MemoryRecorder {
    let d = design(overrides);
    let mut rec = MemoryRecorder::with_interference();
    Simulation::new(&d).run(&mut rec, None).expect("runs");
    rec
}

/// Regression pins: the figures gearbounce 0.1.0 printed for the book case
/// when it wrote the fixtures.
const BOOK_PEAK_N: f64 = 18006.704745329327;
const BOOK_DYNAMIC_FACTOR: f64 = 6.002234915109776;
const BOOK_BEARING_PP_N: f64 = 279.67;
const RELIEF40_PEAK_N: f64 = 16215.37968314725;

#[test]
fn archived_runs_keep_their_figures() {
    for name in ["book-run.rrd", "book-run.mcap"] {
        let r = open_run(name);
        assert_eq!(r.kind, "run", "{name}");
        assert_eq!(r.status, "complete", "{name}");
        assert_eq!(r.gearbounce_version, "0.1.0", "{name}");
        assert!(!r.truncated, "{name}");
        let s = &r.summary;
        assert_eq!(s.steps, 500, "{name}");
        assert_eq!(r.rows.len(), 501, "{name}");
        assert_eq!(s.max_contact_force_n, BOOK_PEAK_N, "{name}");
        assert_eq!(s.dynamic_factor, BOOK_DYNAMIC_FACTOR, "{name}");
        assert!((s.pinion_bearing_force_pp_n - BOOK_BEARING_PP_N).abs() < 0.005);
        assert_eq!(s.loss_of_contact_events, 20, "{name}");
        assert_eq!(s.events.len(), 20, "{name}");
        assert_eq!(r.interference_shape, (4, 21), "{name}");
        assert_eq!(r.interference_um.len(), 501, "{name}");
    }
    let r = open_run("relief40-run.rrd");
    assert_eq!(r.summary.max_contact_force_n, RELIEF40_PEAK_N);
    let relief = r
        .design
        .iter()
        .find(|(k, _)| k == "mesh_tip_relief_m")
        .map(|(_, v)| *v);
    assert_eq!(relief, Some(40e-6), "design keys: {:?}", r.design);
}

#[test]
fn archived_runs_equal_the_same_design_simulated_today() {
    let now = simulated(&[]);
    let summary = now.summary.as_ref().expect("summary");
    for name in ["book-run.rrd", "book-run.mcap"] {
        let r = open_run(name);
        assert_eq!(r.summary.max_contact_force_n, summary.max_contact_force_n);
        assert_eq!(r.summary.events, summary.events, "{name}: events");
        assert_eq!(r.rows.len(), now.rows.len());
        // The traces are stored in the units their names carry (N, µm,
        // mm/s) as f64: equal to the last bits of that conversion.
        for (a, b) in r.rows.iter().zip(&now.rows) {
            assert_eq!(a.step, b.step);
            for (k, (x, y)) in a.scalars_si().iter().zip(b.scalars_si()).enumerate() {
                assert!(
                    (x - y).abs() <= 1e-12 * y.abs().max(1e-9),
                    "{name} step {} trace {k}: {x} archived, {y} now",
                    a.step
                );
            }
        }
        // Interference is stored in µm as half floats (11 significant
        // bits): equal to that precision.
        for (step, (a, b)) in r
            .interference_um
            .iter()
            .zip(&now.interference_m)
            .enumerate()
        {
            let touching = a.iter().filter(|&&x| x > 0.0).count() as u32;
            assert_eq!(
                touching, now.rows[step].slices_in_contact,
                "{name} step {step}"
            );
            for (x, y) in a.iter().zip(b) {
                let y_um = (y * 1e6) as f32;
                assert!(
                    (x - y_um).abs() <= y_um.abs() / 2048.0 + 1e-6,
                    "{name} step {step}: {x} µm archived, {y_um} µm now"
                );
            }
        }
    }
    let relief = simulated(&["mesh.tip_relief_m=40e-6"]);
    let r = open_run("relief40-run.rrd");
    assert_eq!(
        r.summary.max_contact_force_n,
        relief
            .summary
            .as_ref()
            .expect("summary")
            .max_contact_force_n
    );
}

#[test]
fn archived_sweeps_keep_their_points() {
    for name in ["book-sweep.rrd", "book-sweep.mcap"] {
        let path = fixture(name);
        let s = match archive::open(&path) {
            Ok(Archived::Sweep(s)) => s,
            Ok(_) => panic!("{name}: not read as a sweep"),
            Err(e) => panic!("{name} is no longer readable: {e}"),
        };
        assert_eq!(s.status, "complete");
        assert_eq!(s.points.len(), 10, "{name}");
        let at = |load: f64, hz: f64| {
            s.points
                .iter()
                .find(|p| p.mean_load_n == load && p.mesh_frequency_hz == hz)
                .unwrap_or_else(|| panic!("{name}: no point at {load} N, {hz} Hz"))
        };
        assert_eq!(at(3000.0, 800.0).max_contact_force_n, BOOK_PEAK_N);
        assert_eq!(at(3000.0, 800.0).loss_of_contact_events, 20);
        assert_eq!(at(6000.0, 800.0).loss_of_contact_events, 0);
        assert_eq!(at(6000.0, 1000.0).loss_of_contact_events, 1);
    }
}

#[test]
fn inspect_reads_every_archive() {
    for name in ["book-run.rrd", "book-run.mcap"] {
        let p = fixture(name);
        let text = cli(&["inspect", p.to_str().expect("path")]);
        for needle in [
            "gearbounce run recording, complete",
            "written by gearbounce 0.1.0",
            "peak contact force after settling: 18006.7 N",
            "dynamic factor: 6.002",
            "pinion bearing force, peak to peak: 279.67 N",
            "loss-of-contact events: 20",
        ] {
            assert!(text.contains(needle), "{name}: no {needle:?} in\n{text}");
        }
    }
    let p = fixture("relief40-run.rrd");
    let text = cli(&["inspect", p.to_str().expect("path")]);
    assert!(text.contains("16215.4 N"), "{text}");

    for name in ["book-sweep.rrd", "book-sweep.mcap"] {
        let p = fixture(name);
        let text = cli(&["inspect", p.to_str().expect("path")]);
        assert!(text.contains("10 points"), "{name}: {text}");
        let row = text
            .lines()
            .find(|l| l.contains("800.00") && l.contains("3000"))
            .unwrap_or_else(|| panic!("{name}: no 3000 N, 800 Hz row in\n{text}"));
        assert!(row.contains("18006.7") && row.contains("55.5 %"), "{row}");
    }
}

#[test]
fn compare_reads_archives_of_both_formats() {
    let book = fixture("book-run.rrd");
    let relief = fixture("relief40-run.rrd");
    let mcap = fixture("book-run.mcap");
    let text = cli(&[
        "compare",
        book.to_str().expect("path"),
        relief.to_str().expect("path"),
        mcap.to_str().expect("path"),
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&text).expect("json");
    let diffs = v["design_differences"].as_array().expect("differences");
    assert_eq!(diffs.len(), 1, "{text}");
    assert_eq!(diffs[0]["key"], "mesh.tip_relief_m");
    let peak = v["figures"]
        .as_array()
        .expect("figures")
        .iter()
        .find(|f| f["name"] == "peak contact force after settling (N)")
        .expect("peak row");
    let values: Vec<f64> = peak["values"]
        .as_array()
        .expect("values")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect();
    assert_eq!(values, [BOOK_PEAK_N, RELIEF40_PEAK_N, BOOK_PEAK_N]);

    let a = fixture("book-sweep.rrd");
    let b = fixture("book-sweep.mcap");
    let text = cli(&[
        "compare",
        a.to_str().expect("path"),
        b.to_str().expect("path"),
    ]);
    assert!(text.contains("comparing 2 sweep recordings"), "{text}");
    assert!(
        text.contains("800.00 Hz  6.002; 55.5 %  |  6.002; 55.5 %"),
        "{text}"
    );
}

/// Recordings written by gearbounce 0.2.0, the first with back flanks and
/// studies (`tests/fixtures/archive/0.2/`).
fn fixture_02(name: &str) -> PathBuf {
    fixture("0.2").join(name)
}

#[test]
fn archives_of_0_2_equal_the_same_designs_simulated_today() {
    let now = simulated(&[]);
    let summary = now.summary.as_ref().expect("summary");
    for name in ["book-run.rrd", "book-run.mcap"] {
        let r = match archive::open(&fixture_02(name)) {
            Ok(Archived::Run(r)) => *r,
            Ok(_) => panic!("{name}: not read as a run"),
            Err(e) => panic!("0.2/{name} is no longer readable: {e}"),
        };
        assert_eq!(r.gearbounce_version, "0.2.0", "{name}");
        assert_eq!(&r.summary, summary, "{name}: every figure and event");
        assert_eq!(r.rows.len(), now.rows.len(), "{name}");
        assert_eq!(r.interference_um.len(), now.rows.len(), "{name}");
        assert!(r.back_interference_um.is_empty(), "{name}: no back flanks");
    }
    for name in ["book-sweep.rrd", "book-sweep.mcap"] {
        let s = match archive::open(&fixture_02(name)) {
            Ok(Archived::Sweep(s)) => s,
            Ok(_) => panic!("{name}: not read as a sweep"),
            Err(e) => panic!("0.2/{name} is no longer readable: {e}"),
        };
        let p = s
            .points
            .iter()
            .find(|p| p.mean_load_n == 3000.0 && p.mesh_frequency_hz == 800.0)
            .expect("3000 N, 800 Hz");
        assert_eq!(p.max_contact_force_n, BOOK_PEAK_N, "{name}");
    }
    // Back flanks: the impacts and the back-flank arrays.
    let back = simulated(&[
        "run.mean_load_n=500",
        "run.mesh_frequency_hz=1150",
        "mesh.backlash_m=100e-6",
    ]);
    let r = match archive::open(&fixture_02("back-flank-run.mcap")) {
        Ok(Archived::Run(r)) => *r,
        Ok(_) => panic!("not read as a run"),
        Err(e) => panic!("0.2/back-flank-run.mcap is no longer readable: {e}"),
    };
    assert_eq!(Some(&r.summary), back.summary.as_ref());
    let impacts = r.summary.back_flank.as_ref().expect("back flanks").impacts;
    assert_eq!(impacts, 8);
    assert_eq!(r.back_interference_um.len(), back.rows.len());
    let text = cli(&[
        "inspect",
        fixture_02("back-flank-run.mcap").to_str().expect("path"),
        "--event",
        "B1",
    ]);
    assert!(
        text.contains("back flanks (backlash 100.0 µm): 8 impacts"),
        "{text}"
    );
}

#[test]
fn a_study_of_0_2_equals_the_same_study_run_today() {
    use gearbounce::products::study::StudyProduct;
    use gearbounce::study::{rank, Shard};
    // The study folder as `study` wrote it: its manifest, the copies of its
    // study file and base config, its designs table and its recording.
    let folder = fixture_02("relief-study");
    let archived = match archive::open(&folder.join("study.mcap")) {
        Ok(Archived::Study(s)) => s,
        Ok(_) => panic!("not read as a study"),
        Err(e) => panic!("0.2/relief-study/study.mcap is no longer readable: {e}"),
    };
    let study = gearbounce::archive::study::study_of(&folder).expect("the folder's study");
    assert_eq!(archived.hash, study.hash);
    let outcome = study.run(Shard::WHOLE, None, &|_| {});
    let ranks = rank(
        &outcome.designs,
        &study.file.objective,
        study.file.plan.loads_n(),
    );
    let today = study.summary(&outcome.designs, &ranks, "complete");
    assert_eq!(
        archived.designs, today.designs,
        "every design's metrics and rank"
    );
    let product = StudyProduct {
        study: &study,
        results: &outcome.designs,
        ranks: &ranks,
        status: "complete",
        shard: Shard::WHOLE,
        patterns: &[],
    };
    let table = std::fs::read_to_string(folder.join("designs.csv")).expect("designs.csv");
    assert_eq!(product.designs_csv(), table, "designs.csv byte for byte");
    let text = cli(&["inspect", folder.to_str().expect("path")]);
    assert!(
        text.contains("gearbounce study relief-harris of smith-helical, complete"),
        "{text}"
    );
    assert!(text.contains("15 designs: 15 evaluated"), "{text}");
}
