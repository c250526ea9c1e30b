//! The flank pattern and the tour through the files: `run --pattern-csv`
//! writes the cells with the columns documented, and they are the pattern
//! both recordings carry; `compare` of the aligned and misaligned pairs
//! prints how far the load centre moved and draws the patterns in its
//! overlay; the tour's recording lists its chapters.
#![cfg(unix)]

mod common;

use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

use gearbounce::archive::{self, Archived, ReadOptions};
use gearbounce::sim::flank::FlankPattern;

fn ok(dir: &Path, args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_gearbounce"))
        .current_dir(dir)
        .args(args)
        .output()
        .expect("binary runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{args:?}: {err}");
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn config(dir: &Path, name: &str) -> String {
    std::fs::copy(common::root().join("configs").join(name), dir.join(name)).expect("copy");
    name.to_string()
}

fn pattern_of(path: &Path) -> FlankPattern {
    match archive::open_with(path, ReadOptions::TRACES).expect("reads back") {
        Archived::Run(r) => *r.summary.flank_pattern.expect("a flank pattern"),
        _ => panic!("{} is not a run", path.display()),
    }
}

#[test]
fn the_pattern_csv_holds_the_cells_both_recordings_carry() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let cfg = config(d, "smith-helical.toml");
    ok(
        d,
        &[
            "run",
            &cfg,
            "--pattern-csv",
            "pattern.csv",
            "--rrd",
            "book.rrd",
            "--csv",
            "trace.csv",
        ],
    );
    let text = std::fs::read_to_string(d.join("pattern.csv")).expect("csv");
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("slice,face_position_mm,path_position_mm,mean_load_n,peak_load_n,contact_share")
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().expect("number")).collect())
        .collect();
    let (rrd, mcap) = (
        pattern_of(&d.join("book.rrd")),
        pattern_of(&d.join("book.mcap")),
    );
    assert_eq!(rrd, mcap, "the same pattern in both recordings");
    assert_eq!(rows.len(), rrd.slices() * rrd.bins());
    // Slice by slice, bin by bin within; the numbers are the recording's.
    for (n, r) in rows.iter().enumerate() {
        let (i, b) = (n / rrd.bins(), n % rrd.bins());
        let cell = b * rrd.slices() + i;
        assert_eq!(r[0] as usize, i + 1);
        assert_eq!(r[1], rrd.face_position_mm[i]);
        assert_eq!(r[2], rrd.path_position_mm[b]);
        assert_eq!(r[3], rrd.drive.mean_load_n[cell]);
        assert_eq!(r[4], rrd.drive.peak_load_n[cell]);
        assert_eq!(r[5], rrd.drive.contact_share[cell]);
    }
    // Faces from −50 to +50 mm (21 slices of 5 mm); the sum is the mean force
    // of the trace over the window.
    assert_eq!(rows[0][1], -50.0);
    assert_eq!(rows[rows.len() - 1][1], 50.0);
    let trace = gearbounce::archive::csv::read_trace(&d.join("trace.csv")).expect("trace");
    let window = &trace[99..trace.len() - 1];
    let mean = window.iter().map(|r| r.contact_force_n).sum::<f64>() / window.len() as f64;
    let cells: f64 = rows.iter().map(|r| r[3]).sum();
    assert!(
        ((cells - mean) / mean).abs() < 1e-9,
        "{cells} against {mean}"
    );
    let out = ok(d, &["inspect", "book.mcap"]);
    assert!(out.contains("contact pattern on the drive flank"), "{out}");
    // With backlash the back flank follows, led by a flank column.
    ok(
        d,
        &[
            "run",
            &cfg,
            "--set",
            "mesh.backlash_m=100e-6",
            "--set",
            "run.mean_load_n=500",
            "--set",
            "run.mesh_frequency_hz=1150",
            "--pattern-csv",
            "back.csv",
            "--no-rrd",
            "--no-mcap",
        ],
    );
    let text = std::fs::read_to_string(d.join("back.csv")).expect("csv");
    assert!(
        text.starts_with("flank,slice,face_position_mm,"),
        "{}",
        &text[..80]
    );
    let back: f64 = text
        .lines()
        .filter(|l| l.starts_with("back,"))
        .map(|l| {
            l.split(',')
                .nth(4)
                .expect("mean")
                .parse::<f64>()
                .expect("number")
        })
        .sum();
    assert!(back > 1.0, "the back flanks carried {back} N");
}

#[test]
fn compare_prints_how_far_the_load_centre_moved() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let (a, b) = (config(d, "aligned.toml"), config(d, "smith-helical.toml"));
    let at = ["--load", "20000", "--frequency", "100", "--no-mcap"];
    let run = |cfg: &str, out: &str| {
        let mut args = vec!["run", cfg, "--rrd", out];
        args.extend_from_slice(&at);
        ok(d, &args);
    };
    run(&a, "aligned.rrd");
    run(&b, "misaligned.rrd");
    let out = ok(
        d,
        &[
            "compare",
            "aligned.rrd",
            "misaligned.rrd",
            "--rrd",
            "both.rrd",
        ],
    );
    let line = out
        .lines()
        .find(|l| l.contains("centre moved"))
        .unwrap_or_else(|| panic!("no centre move in: {out}"));
    let moved: f64 = line
        .split("centre moved ")
        .nth(1)
        .and_then(|r| r.split(" mm").next())
        .expect("a figure")
        .parse()
        .expect("number");
    let (pa, pb) = (
        pattern_of(&d.join("aligned.rrd")),
        pattern_of(&d.join("misaligned.rrd")),
    );
    let expected =
        pb.centre(&pb.drive).expect("load").face_mm - pa.centre(&pa.drive).expect("load").face_mm;
    assert!(moved > 5.0, "{line}");
    assert!(
        (moved - expected).abs() < 0.006,
        "{moved} printed, {expected} from the files"
    );
    assert!(line.contains("to +x"), "{line}");
    assert!(d.join("both.rrd").is_file());
}

#[test]
fn the_tour_lists_its_chapters_and_takes_under_ten_seconds() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let configs = common::root().join("configs");
    let started = Instant::now();
    let out = ok(d, &["tour", "--configs", configs.to_str().expect("path")]);
    let took = started.elapsed();
    assert!(took < Duration::from_secs(10), "the tour took {took:?}");
    assert!(out.contains("recording: recordings/tour/tour.rrd"), "{out}");
    let text = ok(d, &["inspect", "recordings/tour/tour.rrd"]);
    let chapters: Vec<&str> = text
        .lines()
        .filter(|l| l.trim_start().starts_with("chapter "))
        .collect();
    assert!(chapters.len() >= 6, "{text}");
    for (n, start) in [
        (1, "chapter 1: the mesh at rest"),
        (2, "chapter 2: what tip relief does"),
        (3, "chapter 3: misalignment and the flank pattern"),
        (4, "chapter 4: loss of contact in the book's case"),
        (5, "chapter 5: the speed sweep"),
        (6, "chapter 6: backlash and the back flank"),
    ] {
        assert!(chapters[n - 1].trim_start().starts_with(start), "{text}");
    }
    let Archived::Tour(titles) =
        archive::open_with(&d.join("recordings/tour/tour.rrd"), ReadOptions::TRACES)
            .expect("reads")
    else {
        panic!("not a tour");
    };
    assert_eq!(titles.len(), chapters.len());
    // A chapter the tour does not have is refused.
    let out = Command::new(env!("CARGO_BIN_EXE_gearbounce"))
        .current_dir(d)
        .args([
            "tour",
            "--configs",
            configs.to_str().expect("path"),
            "--open-chapter",
            "99",
        ])
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr)
        .contains("--open-chapter 99: the tour has chapters 1 to"));
    // A missing configs folder is named.
    let out = Command::new(env!("CARGO_BIN_EXE_gearbounce"))
        .current_dir(d)
        .args(["tour", "--configs", "nowhere", "--out", "t2"])
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("nowhere/") && err.contains("--configs"),
        "{err}"
    );
    assert!(!d.join("t2/tour.rrd").exists());
}
