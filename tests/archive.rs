//! Inspecting and comparing archived recordings written by earlier commands,
//! from the files alone; and clear errors for files that cannot be compared.

mod common;

use common::run_cli;

fn out(args: &[&str]) -> (bool, String, String) {
    let o = run_cli(args);
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

struct Files {
    dir: tempfile::TempDir,
}

impl Files {
    fn path(&self, name: &str) -> String {
        self.dir
            .path()
            .join(name)
            .to_str()
            .expect("path")
            .to_string()
    }
}

/// The book case as .rrd and .mcap, and a 40 µm relief variant as .rrd.
fn recordings() -> Files {
    let f = Files {
        dir: tempfile::tempdir().expect("tempdir"),
    };
    let (ok, _, err) = out(&[
        "run",
        "configs/smith-helical.toml",
        "--rrd",
        &f.path("book.rrd"),
        "--mcap",
        &f.path("book.mcap"),
    ]);
    assert!(ok, "{err}");
    let (ok, _, err) = out(&[
        "run",
        "configs/smith-helical.toml",
        "--set",
        "mesh.tip_relief_m=40e-6",
        "--rrd",
        &f.path("relief40.rrd"),
        "--no-mcap",
    ]);
    assert!(ok, "{err}");
    f
}

/// A five-point sweep of the book's pair written to `name`.
fn small_sweep(f: &Files, name: &str) {
    let (ok, _, err) = out(&[
        "sweep",
        "configs/smith-helical.toml",
        "--no-mcap",
        "--from",
        "500",
        "--to",
        "700",
        "--rrd",
        &f.path(name),
    ]);
    assert!(ok, "{err}");
}

#[test]
fn rrd_and_mcap_of_the_same_run_compare_equal() {
    let f = recordings();
    let (ok, json, err) = out(&[
        "compare",
        &f.path("book.rrd"),
        &f.path("book.mcap"),
        "--json",
    ]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&json).expect("json");
    assert_eq!(v["kind"], "run");
    assert!(v["design_differences"]
        .as_array()
        .expect("array")
        .is_empty());
    for t in v["traces"].as_array().expect("traces") {
        assert_eq!(t["max_abs"].as_f64(), Some(0.0), "{t}");
        assert_eq!(t["rms"].as_f64(), Some(0.0), "{t}");
    }
    for fig in v["figures"].as_array().expect("figures") {
        assert_eq!(fig["change"][1].as_f64(), Some(0.0), "{fig}");
    }
    let events = v["events"].as_array().expect("events");
    assert_eq!(events.len(), 20);
    assert!(events.iter().all(|e| e["first_start_s"] == e["start_s"]));
}

#[test]
fn compare_names_the_differing_design_and_the_changes() {
    let f = recordings();
    let (ok, table, err) = out(&[
        "compare",
        &f.path("book.rrd"),
        &f.path("relief40.rrd"),
        "--rrd",
        &f.path("overlay.rrd"),
    ]);
    assert!(ok, "{err}");
    assert!(table.contains("mesh.tip_relief_m"), "{table}");
    assert!(table.contains("0.000025  |  0.00004"), "{table}");
    // Regression pin: the 40 µm relief variant's peak force is
    // gearbounce's own figure (the book's 18006.705 N is Octave's too).
    const PIN_RELIEF40_ROW: &str =
        "peak contact force after settling (N)    18006.705  |  16215.380 (-1791.325, -9.95 %)";
    assert!(table.contains(PIN_RELIEF40_ROW), "{table}");
    assert!(table.contains("relief40.rrd"), "{table}");
    let overlay = gearbounce::archive::rrd::read(std::path::Path::new(&f.path("overlay.rrd")));
    // The overlay is a plain rerun recording, not a gearbounce run.
    assert!(
        matches!(
            overlay,
            Err(gearbounce::archive::ArchiveError::NotGearbounce { .. })
        ),
        "{overlay:?}"
    );
    assert!(std::path::Path::new(&f.path("overlay.rrd")).exists());
}

#[test]
fn inspect_lists_the_events_and_the_impact_pattern() {
    let f = recordings();
    for file in ["book.rrd", "book.mcap"] {
        let (ok, text, err) = out(&["inspect", &f.path(file), "--event", "3"]);
        assert!(ok, "{err}");
        assert!(
            text.contains("gearbounce run recording, complete"),
            "{text}"
        );
        assert!(
            text.contains("variant smith-helical at 3000 N, 800 Hz"),
            "{text}"
        );
        assert!(text.contains("loss-of-contact events: 20"), "{text}");
        // Regression pin: the third loss of contact (start, duration).
        const PIN_EVENT_3: &str = "     3       3.100          0.900";
        assert!(text.contains(PIN_EVENT_3), "{text}");
        let pattern: Vec<&str> = text
            .lines()
            .skip_while(|l| !l.starts_with("signed interference"))
            .skip(1)
            .collect();
        assert_eq!(pattern.len(), 4, "{text}");
        assert!(pattern.iter().all(|l| l.split(',').count() == 21));
    }
}

#[test]
fn files_that_cannot_be_compared_get_clear_errors() {
    let f = recordings();
    // Missing.
    let (ok, _, err) = out(&["compare", &f.path("book.rrd"), &f.path("nope.rrd")]);
    assert!(!ok && err.contains("nope.rrd: no such file"), "{err}");
    // Truncated.
    for name in ["book.rrd", "book.mcap"] {
        let bytes = std::fs::read(f.path(name)).expect("read");
        let cut = f.path(&format!("cut-{name}"));
        std::fs::write(&cut, &bytes[..bytes.len() / 2]).expect("write");
        let (ok, _, err) = out(&["compare", &f.path("book.rrd"), &cut]);
        assert!(!ok, "{name}");
        assert!(!err.contains("panicked"), "{err}");
        assert!(err.contains(&format!("cut-{name}")), "{err}");
    }
    // Foreign: a text file, and an .rrd that is not gearbounce's.
    let foreign = f.path("notes.rrd");
    std::fs::write(&foreign, "hello").expect("write");
    let (ok, _, err) = out(&["inspect", &foreign]);
    assert!(
        !ok && err.contains("notes.rrd") && !err.contains("panicked"),
        "{err}"
    );
    let (ok, _, err) = out(&[
        "compare",
        &f.path("book.rrd"),
        &f.path("book.rrd"),
        "--rrd",
        &f.path("ov.rrd"),
    ]);
    assert!(ok, "{err}");
    let (ok, _, err) = out(&["inspect", &f.path("ov.rrd")]);
    assert!(!ok && err.contains("not a gearbounce recording"), "{err}");
    // A run with a sweep.
    small_sweep(&f, "sweep.rrd");
    let (ok, _, err) = out(&["compare", &f.path("book.rrd"), &f.path("sweep.rrd")]);
    assert!(
        !ok && err.contains("is a run and") && err.contains("is a sweep"),
        "{err}"
    );
}

#[test]
fn a_recording_from_an_incompatible_version_is_refused() {
    let f = recordings();
    // Rewrite the book MCAP's design metadata with another major version.
    let path = f.path("old.mcap");
    {
        let mut w = mcap::WriteOptions::new()
            .create(std::io::BufWriter::new(
                std::fs::File::create(&path).expect("create"),
            ))
            .expect("writer");
        let mut md = std::collections::BTreeMap::new();
        md.insert("variant".to_string(), "smith-helical".to_string());
        md.insert("gearbounce_version".to_string(), "7.3.0".to_string());
        w.write_metadata(&mcap::records::Metadata {
            name: "design".into(),
            metadata: md,
        })
        .expect("metadata");
        w.finish().expect("finish");
    }
    let (ok, _, err) = out(&["compare", &f.path("book.mcap"), &path]);
    assert!(!ok);
    assert!(err.contains("written by gearbounce 7.3.0"), "{err}");
}

#[test]
fn sweeps_compare_by_frequency_with_bounce_ranges() {
    let f = recordings();
    for (name, load) in [("a.rrd", "3000"), ("b.rrd", "6000")] {
        let (ok, _, err) = out(&[
            "sweep",
            "configs/smith-helical.toml",
            "--no-mcap",
            "--set",
            &format!("run.mean_load_n={load}"),
            "--rrd",
            &f.path(name),
        ]);
        assert!(ok, "{err}");
    }
    let (ok, json, err) = out(&["compare", &f.path("a.rrd"), &f.path("b.rrd"), "--json"]);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&json).expect("json");
    assert_eq!(v["kind"], "sweep");
    assert!(v["design_differences"]
        .as_array()
        .expect("d")
        .iter()
        .any(|d| d["key"] == "run.mean_load_n"));
    // Different loads: no common (load, frequency) points, but each has its bounce ranges.
    let ranges = v["bounce_ranges"].as_array().expect("ranges");
    assert!(ranges.iter().any(|r| r["label"] == "a.rrd"));
}

#[test]
fn the_manifest_reader_equals_the_dataframe_reader() {
    use gearbounce::archive::{rrd, ReadOptions};
    let f = recordings();
    small_sweep(&f, "sweep.rrd");
    for name in ["book.rrd", "relief40.rrd", "sweep.rrd"] {
        let path = std::path::PathBuf::from(f.path(name));
        for options in [ReadOptions::ALL, ReadOptions::TRACES] {
            let fast = rrd::read_with(&path, options).expect("manifest read");
            let reference = rrd::read_with_dataframe(&path, options).expect("dataframe read");
            assert!(fast == reference, "{name}: the two readers differ");
            if let Some(run) = fast.as_run() {
                assert_eq!(run.rows.len(), 501, "{name}");
                assert!(!run.log.is_empty(), "{name}");
                assert!(!run.design.is_empty() && !run.config_toml.is_empty());
                let tensors = if options.interference { 501 } else { 0 };
                assert_eq!(run.interference_um.len(), tensors, "{name}");
            }
        }
    }
}
