//! Run-ups through the files: `runup` writes the trace, the `.rrd` and the
//! `.mcap`; both recordings read back the same order analysis; `orders` of
//! the run-up's own trace CSV gives the maps the recording holds; the
//! Campbell lines in the recording are the natural frequencies `modes`
//! prints; `inspect` and `compare` read run-ups and tables; bad ramps and
//! tables are refused with what was typed; a signal finishes the files as
//! interrupted.
#![cfg(unix)]

mod common;

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use gearbounce::archive::{self, Archived, ArchivedRun, ReadOptions};
use gearbounce::sim::orders::OrderAnalysis;

fn gearbounce(dir: &Path, args: &[&str]) -> (Option<i32>, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_gearbounce"))
        .current_dir(dir)
        .args(args)
        .output()
        .expect("binary runs");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn ok(dir: &Path, args: &[&str]) -> String {
    let (code, out, err) = gearbounce(dir, args);
    assert_eq!(code, Some(0), "{args:?}: {err}");
    out
}

fn refused(dir: &Path, args: &[&str], needles: &[&str]) {
    let (code, _, err) = gearbounce(dir, args);
    assert_eq!(code, Some(1), "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: {n:?} missing from: {err}");
    }
}

fn config(dir: &Path) -> String {
    let p = dir.join("cfg.toml");
    std::fs::copy(common::root().join("configs/smith-helical.toml"), &p).expect("copy");
    "cfg.toml".to_string()
}

fn read_run(path: &Path) -> ArchivedRun {
    match archive::open_with(path, ReadOptions::TRACES).expect("reads back") {
        Archived::Run(r) => *r,
        _ => panic!("{} is not a run", path.display()),
    }
}

fn analysis(run: &ArchivedRun) -> &OrderAnalysis {
    run.summary
        .runup
        .as_ref()
        .expect("a run-up summary")
        .orders
        .as_ref()
        .expect("an order analysis")
}

/// Largest difference between two maps relative to the largest value.
fn relative_difference(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let top = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let worst = a
        .iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    worst / top
}

#[test]
fn a_runup_reads_back_the_same_from_both_recordings_and_from_its_trace() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let cfg = config(d);
    let out = ok(
        d,
        &[
            "runup",
            &cfg,
            "--from",
            "400",
            "--to",
            "1400",
            "--seconds",
            "2",
            "--csv",
            "up.csv",
            "--rrd",
            "up.rrd",
        ],
    );
    assert!(
        out.contains("run-up 400 Hz to 1400 Hz in 2 s: 40000 steps"),
        "{out}"
    );
    assert!(out.contains("teeth apart:"), "{out}");
    let rrd = read_run(&d.join("up.rrd"));
    let mcap = read_run(&d.join("up.mcap"));
    let (a, b) = (analysis(&rrd), analysis(&mcap));
    assert_eq!(a.speeds_hz, b.speeds_hz);
    assert!(a.speeds_hz.len() > 10, "{} windows", a.speeds_hz.len());
    // Speeds rise with the ramp from about 400 Hz to about 1400 Hz.
    assert!(a.speeds_hz.windows(2).all(|w| w[1] > w[0]));
    assert!(
        (a.speeds_hz[0] - 400.0).abs() < 50.0
            && (a.speeds_hz[a.speeds_hz.len() - 1] - 1400.0).abs() < 50.0
    );
    assert_eq!(a.signals.len(), 3);
    for (x, y) in a.signals.iter().zip(&b.signals) {
        assert_eq!(x.name, y.name);
        assert_eq!(x.order_amplitude.len(), a.speeds_hz.len() * a.orders.len());
        assert_eq!(x.order_amplitude, y.order_amplitude, "{}", x.name);
        assert_eq!(x.frequency_amplitude, y.frequency_amplitude, "{}", x.name);
        assert_eq!(x.tracks, y.tracks);
    }
    assert_eq!(
        rrd.summary.runup.as_ref().map(|u| &u.bounce_bands_hz),
        mcap.summary.runup.as_ref().map(|u| &u.bounce_bands_hz)
    );
    // The trace has the mesh frequency of every instant, on the ramp.
    let text = std::fs::read_to_string(d.join("up.csv")).expect("csv");
    let header: Vec<&str> = text.lines().next().expect("header").split(',').collect();
    let col = header
        .iter()
        .position(|h| *h == "mesh_frequency_hz")
        .expect("a mesh_frequency_hz column");
    let last = text.lines().last().expect("rows");
    let f: f64 = last
        .split(',')
        .nth(col)
        .expect("cell")
        .parse()
        .expect("number");
    assert!((f - 1400.0).abs() < 1e-6, "{f}");
    // `orders` of the trace gives the maps the recording holds: the same
    // signals resampled on the same phase (integrated from the CSV's
    // frequency instead of the exact integral).
    let out = ok(
        d,
        &[
            "orders",
            "up.csv",
            "--signal",
            "contact_force_n",
            "--signal",
            "pinion_bearing_force_n",
            "--rrd",
            "table.rrd",
        ],
    );
    assert!(out.contains("phase from mesh_frequency_hz"), "{out}");
    for name in ["table.rrd", "table.mcap"] {
        let Archived::Orders(t) =
            archive::open_with(&d.join(name), ReadOptions::TRACES).expect("reads")
        else {
            panic!("{name} is not an order analysis");
        };
        let t = &t.runup.orders;
        assert_eq!(t.speeds_hz.len(), a.speeds_hz.len(), "{name}");
        assert_eq!(t.orders, a.orders);
        for s in &t.signals {
            let sim = a.signals.iter().find(|x| x.name == s.name).expect("signal");
            let map = relative_difference(&sim.order_amplitude, &s.order_amplitude);
            let fall = relative_difference(&sim.frequency_amplitude, &s.frequency_amplitude);
            assert!(
                map < 1e-6 && fall < 1e-6,
                "{name} {}: {map:e} {fall:e}",
                s.name
            );
        }
        // The bands from the table's contact force are the run-up's.
        let (tb, rb) = (
            t_bands(&d.join(name)),
            rrd.summary
                .runup
                .as_ref()
                .expect("runup")
                .bounce_bands_hz
                .clone(),
        );
        assert_eq!(tb.len(), rb.len(), "{tb:?} vs {rb:?}");
        for (x, y) in tb.iter().zip(&rb) {
            assert!(
                (x[0] - y[0]).abs() < 1.0 && (x[1] - y[1]).abs() < 1.0,
                "{tb:?} vs {rb:?}"
            );
        }
    }
    // inspect and compare read both kinds.
    let out = ok(d, &["inspect", "up.rrd"]);
    assert!(
        out.contains("run-up from 400 Hz to 1400 Hz in 2 s"),
        "{out}"
    );
    assert!(
        out.contains("natural frequencies drawn across the waterfall"),
        "{out}"
    );
    let out = ok(d, &["inspect", "table.mcap"]);
    assert!(out.contains("order analysis of a table"), "{out}");
    let out = ok(
        d,
        &["compare", "up.rrd", "table.rrd", "--rrd", "overlay.rrd"],
    );
    assert!(out.contains("comparing 2 run-up recordings"), "{out}");
    assert!(
        out.contains("(simulated, 400 → 1400 Hz)") && out.contains("(table, "),
        "{out}"
    );
    assert!(d.join("overlay.rrd").is_file());
    // A table against a steady run is refused.
    ok(d, &["run", &cfg, "--rrd", "steady.rrd", "--no-mcap"]);
    refused(
        d,
        &["compare", "table.rrd", "steady.rrd"],
        &[
            "table.rrd is the order analysis of a table",
            "steady.rrd is not a run-up",
        ],
    );
}

fn t_bands(path: &Path) -> Vec<[f64; 2]> {
    match archive::open_with(path, ReadOptions::TRACES).expect("reads") {
        Archived::Orders(t) => t.runup.bounce_bands_hz.expect("a contact force column"),
        _ => panic!("not an order analysis"),
    }
}

/// The natural frequencies `modes` prints for a case: in the table under
/// its header, or on its one line (`mode 1 65.0 Hz, mode 2 …`).
fn printed_modes(text: &str, case: &str) -> Vec<f64> {
    let mut lines = text.lines().skip_while(|l| !l.contains(case));
    let header = lines.next().expect("the case's header");
    if header.contains("mode 1 ") {
        return header
            .split("mode ")
            .skip(1)
            .map(|m| {
                m.split_whitespace()
                    .nth(1)
                    .expect("frequency")
                    .parse()
                    .expect("number")
            })
            .collect();
    }
    lines
        .skip_while(|l| !l.trim_start().starts_with("mode "))
        .skip(1)
        .take_while(|l| {
            l.trim_start()
                .chars()
                .next()
                .is_some_and(|c| c.is_ascii_digit())
        })
        .map(|l| {
            l.split_whitespace()
                .nth(1)
                .expect("frequency")
                .parse()
                .expect("number")
        })
        .collect()
}

#[test]
fn the_campbell_lines_are_the_frequencies_modes_prints() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let cfg = config(d);
    ok(
        d,
        &[
            "runup",
            &cfg,
            "--from",
            "1400",
            "--to",
            "400",
            "--seconds",
            "0.5",
            "--rrd",
            "down.rrd",
        ],
    );
    let modes = ok(d, &["modes", &cfg, "--no-rrd"]);
    for name in ["down.rrd", "down.mcap"] {
        let run = read_run(&d.join(name));
        let lines = &run.summary.runup.as_ref().expect("runup").campbell;
        for case in [
            gearbounce::linear::FULL_CONTACT_CASE,
            gearbounce::linear::SEPARATED_CASE,
        ] {
            let printed = printed_modes(&modes, case);
            let recorded: Vec<f64> = lines
                .iter()
                .filter(|l| l.case == case)
                .map(|l| l.frequency_hz)
                .collect();
            assert!(!printed.is_empty(), "{case}: {modes}");
            // modes prints the rigid-body turning too (0 Hz); the lines
            // leave it out.
            let printed: Vec<f64> = printed.into_iter().filter(|f| *f > 0.05).collect();
            assert_eq!(
                printed.len(),
                recorded.len(),
                "{case}: {printed:?} vs {recorded:?}"
            );
            for (p, r) in printed.iter().zip(&recorded) {
                assert!(
                    (p - r).abs() <= 0.05 + 1e-9,
                    "{case}: {p} printed, {r} recorded"
                );
            }
        }
    }
}

#[test]
fn bad_ramps_and_tables_are_refused_with_what_was_typed() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let cfg = config(d);
    let base = |extra: &[&str]| {
        let mut v = vec!["runup", cfg.as_str()];
        v.extend_from_slice(extra);
        v.into_iter().map(str::to_string).collect::<Vec<_>>()
    };
    let call = |extra: &[&str], needles: &[&str]| {
        let args = base(extra);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        refused(d, &args, needles);
    };
    call(
        &[
            "--from",
            "0",
            "--to",
            "1000",
            "--seconds",
            "1",
            "--no-rrd",
            "--no-mcap",
        ],
        &["--from", "0"],
    );
    call(
        &[
            "--from",
            "400",
            "--to",
            "1000",
            "--seconds",
            "-1",
            "--no-rrd",
            "--no-mcap",
        ],
        &["--seconds", "-1"],
    );
    call(
        &[
            "--from",
            "400",
            "--to",
            "nan",
            "--seconds",
            "1",
            "--no-rrd",
            "--no-mcap",
        ],
        &["--to"],
    );
    call(
        &[
            "--from",
            "400",
            "--to",
            "1000",
            "--seconds",
            "1",
            "--frequency",
            "500",
        ],
        &["--frequency", "--from and --to"],
    );
    call(
        &[
            "--from",
            "400",
            "--to",
            "1000",
            "--seconds",
            "100",
            "--max-steps",
            "1e5",
        ],
        &["the run-up (--seconds 100", "2000000 steps", "--max-steps"],
    );
    call(
        &[
            "--from",
            "400",
            "--to",
            "1000",
            "--seconds",
            "1",
            "--open-tab",
            "shaft-orders",
        ],
        &["--open-tab shaft-orders", "run, orders"],
    );
    assert_eq!(common::partial_files(d), Vec::<String>::new());
    assert!(!d.join("recordings").exists(), "nothing written");
    // Tables.
    std::fs::write(d.join("no-time.csv"), "t,force_n\n0,1\n1,2\n").expect("write");
    refused(
        d,
        &["orders", "no-time.csv"],
        &["no-time.csv", "has no column time_s", "t, force_n"],
    );
    std::fs::write(d.join("no-phase.csv"), "time_s,force_n\n0,1\n1,2\n").expect("write");
    refused(
        d,
        &["orders", "no-phase.csv"],
        &["mesh_frequency_hz (or a once-per-mesh tacho column"],
    );
    std::fs::write(
        d.join("no-unit.csv"),
        "time_s,mesh_frequency_hz,force\n0,100,1\n1,100,2\n",
    )
    .expect("write");
    refused(
        d,
        &["orders", "no-unit.csv", "--signal", "force"],
        &["column force: a signal's name must end in its unit"],
    );
    refused(
        d,
        &["orders", "no-unit.csv", "--tacho", "pulse_v"],
        &["has no column pulse_v"],
    );
    std::fs::write(
        d.join("words.csv"),
        "time_s,mesh_frequency_hz,force_n\n0,100,abc\n",
    )
    .expect("write");
    refused(d, &["orders", "words.csv"], &["words.csv", "line 2"]);
    // The output may not replace the table.
    std::fs::write(
        d.join("t.csv"),
        "time_s,mesh_frequency_hz,force_n\n0,100,1\n",
    )
    .expect("write");
    refused(
        d,
        &["orders", "t.csv", "--rrd", "t.csv"],
        &["--rrd", "t.csv"],
    );
}

#[test]
fn sigint_during_a_runup_finishes_the_files_as_interrupted() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let cfg = config(d);
    let child = Command::new(env!("CARGO_BIN_EXE_gearbounce"))
        .current_dir(d)
        .args([
            "runup",
            &cfg,
            "--from",
            "400",
            "--to",
            "1400",
            "--seconds",
            "200",
            "--rrd",
            "long.rrd",
            "--csv",
            "long.csv",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("starts");
    let started = Instant::now();
    while !common::partial_files(d)
        .iter()
        .any(|n| n.starts_with("long.rrd."))
    {
        assert!(
            started.elapsed() < Duration::from_secs(30),
            "no partial file"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    std::thread::sleep(Duration::from_millis(500));
    let status = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .expect("kill");
    assert!(status.success());
    let out = child.wait_with_output().expect("ends");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{err}");
    for name in ["long.interrupted.rrd", "long.interrupted.mcap"] {
        let run = read_run(&d.join(name));
        assert_eq!(run.status, "interrupted", "{name}");
        assert!(!run.truncated);
        assert!(run.summary.steps > 0 && run.summary.steps < 4_000_000);
    }
    assert!(d.join("long.interrupted.csv").is_file());
    assert!(!d.join("long.rrd").exists() && !d.join("long.mcap").exists());
    assert_eq!(common::partial_files(d), Vec::<String>::new());
}
