//! Ctrl-C during a long run: the process says so at once, finishes its
//! files with what was computed, marks them interrupted, leaves no
//! `.partial` behind and exits with status 130.
#![cfg(unix)]

mod common;

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use gearbounce::archive::{self, Archived, ReadOptions};

#[test]
fn ctrl_c_finishes_the_files_and_marks_them_interrupted() {
    let dir = tempfile::tempdir().expect("tempdir");
    let rrd = dir.path().join("long.rrd");
    let mcap = dir.path().join("long.mcap");
    let csv = dir.path().join("long.csv");
    // 200,000 meshes: 5 million steps, far longer than the test waits.
    let child = Command::new(env!("CARGO_BIN_EXE_gearbounce"))
        .current_dir(common::root())
        .args([
            "run",
            "configs/smith-helical.toml",
            "--set",
            "run.meshes=200000",
        ])
        .arg("--rrd")
        .arg(&rrd)
        .arg("--mcap")
        .arg(&mcap)
        .arg("--csv")
        .arg(&csv)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("binary starts");
    // Wait until the recordings are being written, then let it run a little.
    let started = Instant::now();
    while !common::partial_files(dir.path())
        .iter()
        .any(|n| n.starts_with("long.rrd."))
    {
        assert!(
            started.elapsed() < Duration::from_secs(30),
            "no recording started"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(400));
    let killed = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .expect("kill runs");
    assert!(killed.success());
    let out = child.wait_with_output().expect("binary ends");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("interrupted after"), "{stderr}");
    assert!(
        stderr.contains("interrupted: finishing the files with what was computed"),
        "the notice is printed as soon as Ctrl-C arrives: {stderr}"
    );
    let left = common::partial_files(dir.path());
    assert!(left.is_empty(), "left behind: {left:?}");
    let mut steps = Vec::new();
    for path in [&rrd, &mcap] {
        let Archived::Run(run) = archive::open_with(path, ReadOptions::ALL).expect("reads back")
        else {
            panic!("{} is not a run", path.display());
        };
        assert_eq!(run.status, "interrupted", "{}", path.display());
        let taken = run.summary.steps as usize;
        assert!(taken > 0 && taken < 5_000_000, "{taken} steps");
        assert_eq!(
            run.rows.len(),
            taken + 1,
            "{}: one row per instant",
            path.display()
        );
        assert_eq!(run.interference_um.len(), run.rows.len());
        steps.push(taken);
    }
    assert_eq!(steps[0], steps[1], "both files stop at the same step");
    let trace = gearbounce::archive::csv::read_trace(&csv).expect("csv");
    assert_eq!(trace.len(), steps[0] + 1);
}
