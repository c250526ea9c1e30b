//! Design studies: the metrics equal those of `sweep` on the same design,
//! designs do not depend on shards or threads, merged shards equal the
//! whole study byte for byte, and bad inputs are refused with their reason.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::root;

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_gearbounce"));
    c.current_dir(root());
    c
}

/// Runs the binary with `args` (and `env`), failing the test unless it
/// succeeds; returns its standard output.
fn ok(args: &[&str], env: &[(&str, &str)]) -> String {
    let out = bin()
        .args(args)
        .envs(env.iter().copied())
        .output()
        .expect("runs");
    assert!(
        out.status.success(),
        "gearbounce {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Runs the binary expecting a failure; returns its error output.
fn fails(args: &[&str]) -> String {
    let out = bin().args(args).output().expect("runs");
    assert!(!out.status.success(), "gearbounce {args:?} should fail");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn base() -> String {
    root()
        .join("configs/smith-helical.toml")
        .display()
        .to_string()
}

/// A study file in `dir` named `name.toml` with `body` after its `base`.
fn study_file(dir: &Path, name: &str, body: &str) -> PathBuf {
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, format!("base = {:?}\n{body}", base())).expect("write");
    p
}

const GRID: &str = r#"
[operating]
loads_n = [1000, 3000]
frequencies_hz = { from = 600, to = 1000, step = 100 }
phase = "exact"
[factors]
"mesh.tip_relief_m" = [20e-6, 30e-6]
"mesh.relief_start_fraction" = [0.2]
"#;

const MONTE_CARLO: &str = r#"
[operating]
loads_n = [3000]
frequencies_hz = [700, 800, 900]
[factors]
"mesh.relief_start_fraction" = [0.2, 0.3]
"mesh.misalignment_m" = { distribution = "normal", mean = 40e-6, std = 10e-6, min = 0.0 }
"mesh.tip_relief_m" = { distribution = "triangular", min = 20e-6, mode = 25e-6, max = 35e-6 }
[sampling]
samples = 4
seed = 7
[objective]
minimize = "bounce_fraction"
"#;

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn a_grid_design_has_the_metrics_of_a_sweep_of_it() {
    let dir = tempfile::tempdir().expect("tempdir");
    let file = study_file(dir.path(), "grid", GRID);
    let out = dir.path().join("out");
    ok(&["study", s(&file), "--out", s(&out)], &[]);
    let designs = read(&out.join("designs.csv"));
    let points = read(&out.join("points.csv"));
    let header: Vec<&str> = designs.lines().next().expect("header").split(',').collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .unwrap_or_else(|| panic!("no column {name}"))
    };
    for (design, relief) in [(0, "20e-6"), (1, "30e-6")] {
        let csv = dir.path().join(format!("sweep{design}.csv"));
        ok(
            &[
                "sweep",
                &base(),
                "--set",
                &format!("mesh.tip_relief_m={relief}"),
                "--set",
                "mesh.relief_start_fraction=0.2",
                "--set",
                "run.phase=exact",
                "--loads",
                "1000,3000",
                "--from",
                "600",
                "--to",
                "1000",
                "--step",
                "100",
                "--no-rrd",
                "--no-mcap",
                "--csv",
                s(&csv),
            ],
            &[],
        );
        let sweep = read(&csv);
        // The design's rows of points.csv are the sweep's rows, after its
        // design number and factor values.
        let ours: Vec<String> = points
            .lines()
            .skip(1)
            .filter(|l| l.starts_with(&format!("{design},")))
            .map(|l| l.splitn(4, ',').nth(3).expect("fields").to_string())
            .collect();
        let theirs: Vec<String> = sweep.lines().skip(1).map(str::to_string).collect();
        assert_eq!(ours, theirs, "design {design}");
        // And the metrics are the sweep's figures.
        let rows: Vec<Vec<f64>> = theirs
            .iter()
            .map(|l| {
                l.split(',')
                    .map(|x| x.parse::<f64>().unwrap_or(f64::NAN))
                    .collect()
            })
            .collect();
        let worst = rows.iter().map(|r| r[4]).fold(f64::MIN, f64::max);
        let bearing = rows.iter().map(|r| r[5]).fold(f64::MIN, f64::max);
        let bouncing = rows.iter().filter(|r| r[6] > 0.0).count() as f64 / rows.len() as f64;
        let row: Vec<&str> = designs
            .lines()
            .nth(1 + design)
            .expect("row")
            .split(',')
            .collect();
        assert_eq!(
            row[col("worst_dynamic_factor")].parse::<f64>().ok(),
            Some(worst)
        );
        assert_eq!(
            row[col("max_bearing_force_pp_n")].parse::<f64>().ok(),
            Some(bearing)
        );
        assert_eq!(
            row[col("bounce_fraction")].parse::<f64>().ok(),
            Some(bouncing)
        );
        assert_eq!(row[col("status")], "ok");
        let first_3k = rows
            .iter()
            .filter(|r| r[1] == 3000.0 && r[6] > 0.0)
            .map(|r| r[0])
            .fold(f64::MAX, f64::min);
        let cell = row[col("first_bounce_hz_3000N")];
        if first_3k == f64::MAX {
            assert_eq!(cell, "");
        } else {
            assert_eq!(cell.parse::<f64>().ok(), Some(first_3k));
        }
    }
}

#[test]
fn shards_threads_and_merge_give_the_whole_study_byte_for_byte() {
    let dir = tempfile::tempdir().expect("tempdir");
    let file = study_file(dir.path(), "mc", MONTE_CARLO);
    let whole = dir.path().join("whole");
    ok(
        &["study", s(&file), "--out", s(&whole)],
        &[("RAYON_NUM_THREADS", "2")],
    );
    let one = dir.path().join("one-thread");
    ok(
        &["study", s(&file), "--out", s(&one)],
        &[("RAYON_NUM_THREADS", "1")],
    );
    let tables = ["designs.csv", "points.csv"];
    for t in tables {
        assert_eq!(
            read(&whole.join(t)),
            read(&one.join(t)),
            "{t}: 1 thread against 2"
        );
    }
    // Designs drawn: 2 grid designs × 4 samples, 8 rows, misalignment drawn.
    let designs = read(&whole.join("designs.csv"));
    assert_eq!(designs.lines().count(), 9, "{designs}");
    for count in [2u32, 3] {
        let mut folders = Vec::new();
        for i in 1..=count {
            let f = dir.path().join(format!("shard-{i}-of-{count}"));
            ok(
                &[
                    "study",
                    s(&file),
                    "--shard",
                    &format!("{i}/{count}"),
                    "--out",
                    s(&f),
                ],
                &[],
            );
            folders.push(f);
        }
        let merged = dir.path().join(format!("merged-{count}"));
        let mut args = vec!["merge".to_string()];
        // Given out of order: the merge orders them itself.
        args.extend(folders.iter().rev().map(|f| s(f).to_string()));
        args.extend(["--out".to_string(), s(&merged).to_string()]);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        ok(&args, &[]);
        for t in tables {
            assert_eq!(
                read(&whole.join(t)),
                read(&merged.join(t)),
                "{t}: {count} shards merged"
            );
        }
        assert_eq!(
            read(&whole.join("manifest.json")),
            read(&merged.join("manifest.json"))
        );
        // The recordings hold the same study.
        for rec in ["study.rrd", "study.mcap"] {
            let a = ok(&["inspect", s(&whole.join(rec))], &[]);
            let b = ok(&["inspect", s(&merged.join(rec))], &[]);
            let body = |t: &str| t.lines().skip(1).collect::<Vec<_>>().join("\n");
            assert_eq!(body(&a), body(&b), "{rec}");
        }
    }
    // Shards do not hold each other's designs: shard 2/3 holds 1, 4, 7.
    let shard = read(&dir.path().join("shard-2-of-3/designs.csv"));
    let held: Vec<&str> = shard
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap_or(""))
        .collect();
    assert_eq!(held, ["1", "4", "7"]);
}

#[test]
fn merge_refuses_mixed_missing_duplicate_and_interrupted_shards() {
    let dir = tempfile::tempdir().expect("tempdir");
    let file = study_file(dir.path(), "mc", MONTE_CARLO);
    let other = study_file(
        dir.path(),
        "other",
        &MONTE_CARLO.replace("seed = 7", "seed = 8"),
    );
    let shard = |f: &Path, i: u32, n: u32, name: &str| {
        let out = dir.path().join(name);
        ok(
            &[
                "study",
                s(f),
                "--shard",
                &format!("{i}/{n}"),
                "--out",
                s(&out),
            ],
            &[],
        );
        out
    };
    let a1 = shard(&file, 1, 2, "a1");
    let a2 = shard(&file, 2, 2, "a2");
    let b2 = shard(&other, 2, 2, "b2");
    let a1_of_3 = shard(&file, 1, 3, "a1of3");
    let out = dir.path().join("merged");
    let err = fails(&["merge", s(&a1), s(&b2), "--out", s(&out)]);
    assert!(
        err.contains("hold shards of different studies") && err.contains("b2"),
        "{err}"
    );
    let err = fails(&["merge", s(&a1), "--out", s(&out)]);
    assert!(err.contains("shards 2 of 2 are missing"), "{err}");
    let err = fails(&["merge", s(&a1), s(&a1), s(&a2), "--out", s(&out)]);
    assert!(err.contains("shard 1/2 is given twice"), "{err}");
    let err = fails(&["merge", s(&a1), s(&a1_of_3), "--out", s(&out)]);
    assert!(
        err.contains("is shard 1/2") && err.contains("is shard 1/3"),
        "{err}"
    );
    assert!(!out.exists(), "nothing is written by a refused merge");
    // A shard stopped by the scheduler's SIGTERM is marked interrupted,
    // and merge names it. The signal goes once the shard has begun its
    // files (so it is sent to a study at work, whatever the machine's
    // speed), with seconds of designs still to run.
    let slow = study_file(
        dir.path(),
        "slow",
        &MONTE_CARLO
            .replace("samples = 4", "samples = 20000")
            .replace(
                "[700, 800, 900]",
                "[500, 600, 700, 800, 900, 1000, 1100, 1200]",
            ),
    );
    let cut = dir.path().join("cut");
    let mut child = bin()
        .args(["study", s(&slow), "--shard", "1/2", "--out", s(&cut)])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("starts");
    let since = std::time::Instant::now();
    while common::partial_files(&cut).is_empty() {
        assert!(
            since.elapsed() < std::time::Duration::from_secs(120),
            "the shard began no file in two minutes"
        );
        assert!(
            child.try_wait().expect("polls").is_none(),
            "the shard ended early"
        );
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    // SAFETY: sending a signal to our own child process by its id.
    unsafe {
        libc::kill(child.id() as i32, libc::SIGTERM);
    }
    let status = child.wait().expect("waits");
    assert_eq!(status.code(), Some(143), "SIGTERM gives 143");
    assert!(cut.join("manifest.interrupted.json").exists());
    assert!(!cut.join("manifest.json").exists());
    let leftovers: Vec<String> = std::fs::read_dir(&cut)
        .expect("folder")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".partial") || n.ends_with(".lock"))
        .collect();
    assert!(leftovers.is_empty(), "left behind: {leftovers:?}");
    let other_half = dir.path().join("slow2");
    let _ = ok(
        &[
            "study",
            s(&slow),
            "--shard",
            "2/2",
            "--out",
            s(&other_half),
            "--no-rrd",
        ],
        &[],
    );
    let err = fails(&["merge", s(&cut), s(&other_half), "--out", s(&out)]);
    assert!(
        err.contains("cut") && err.contains("was interrupted"),
        "{err}"
    );
}

#[test]
fn bad_study_files_name_the_key_the_value_and_what_is_allowed() {
    let dir = tempfile::tempdir().expect("tempdir");
    let cases: [(&str, &str, &[&str]); 9] = [
        (
            "unknown",
            "[operating]\nloads_n = [3000]\nfrequencies_hz = [800]\nspeed = 3\n",
            &["operating.speed", "unknown key", "loads_n, frequencies_hz"],
        ),
        (
            "step",
            "[operating]\nloads_n = [3000]\nfrequencies_hz = [800]\n[factors]\n\"mesh.tip_relief_m\" = { from = 0.0, to = 4e-5, step = -1e-5 }\n",
            &["factors.\"mesh.tip_relief_m\".step", "-1e-5", "must be positive"],
        ),
        (
            "distribution",
            "[operating]\nloads_n = [3000]\nfrequencies_hz = [800]\n[factors]\n\"mesh.misalignment_m\" = { distribution = \"lognormal\", mean = 4e-5 }\n[sampling]\nsamples = 2\nseed = 1\n",
            &["distribution", "\"lognormal\"", "uniform", "triangular"],
        ),
        (
            "seed",
            "[operating]\nloads_n = [3000]\nfrequencies_hz = [800]\n[factors]\n\"mesh.misalignment_m\" = { distribution = \"uniform\", min = 0.0, max = 4e-5 }\n[sampling]\nsamples = 2\n",
            &["sampling.seed", "need a seed"],
        ),
        (
            "objective",
            "[operating]\nloads_n = [3000]\nfrequencies_hz = [800]\n[objective]\nminimize = \"noise\"\n",
            &["objective.minimize", "\"noise\"", "worst_dynamic_factor", "static_te_pp_um_3000N"],
        ),
        (
            "key",
            "[operating]\nloads_n = [3000]\nfrequencies_hz = [800]\n[factors]\n\"mesh.tip_relief\" = [1e-5]\n",
            &["factors.\"mesh.tip_relief\"", "does not take it"],
        ),
        (
            "bounds",
            "[operating]\nloads_n = [3000]\nfrequencies_hz = [800]\n[factors]\n\"mesh.misalignment_m\" = { distribution = \"normal\", mean = 4e-5, std = 1e-6, min = 1e-4 }\n[sampling]\nsamples = 2\nseed = 1\n",
            &["mesh.misalignment_m", "less than one draw in 10,000"],
        ),
        (
            "loads",
            "[operating]\nloads_n = []\nfrequencies_hz = [800]\n",
            &["operating.loads_n", "at least one"],
        ),
        (
            "toml",
            "[operating\nloads_n = [3000]\n",
            &["not valid TOML"],
        ),
    ];
    for (name, body, needles) in cases {
        let f = study_file(dir.path(), name, body);
        let err = fails(&[
            "study",
            s(&f),
            "--out",
            s(&dir.path().join(format!("o-{name}"))),
        ]);
        for n in needles {
            assert!(err.contains(n), "{name}: no {n:?} in: {err}");
        }
        assert!(!err.contains("panicked"), "{name}: {err}");
    }
    // A design the config checks refuse is a row with its reason, not an
    // error of the study.
    let f = study_file(
        dir.path(),
        "refused",
        "[operating]\nloads_n = [3000]\nfrequencies_hz = [800]\n[factors]\n\"mesh.tip_relief_m\" = [25e-6, 0.5]\n",
    );
    let out = dir.path().join("refused-out");
    ok(&["study", s(&f), "--out", s(&out)], &[]);
    let designs = read(&out.join("designs.csv"));
    let refused = designs.lines().nth(2).expect("second design");
    assert!(
        refused.contains("rejected: ") && refused.contains("mesh.tip_relief_m"),
        "{refused}"
    );
    assert!(
        designs.lines().nth(1).expect("first").ends_with(",1,ok"),
        "{designs}"
    );
}

/// A tolerance study of pitch scatter and runout (`errors.*` factors, a
/// drawn seed among them) on the pair with real teeth, cut short to run
/// quickly: 1, 2 and 3 shards, merged, give the same `designs.csv` byte for
/// byte, and every design's errors are those its factors say.
#[test]
fn a_pitch_and_runout_study_merges_the_same_from_any_number_of_shards() {
    let dir = tempfile::tempdir().expect("tempdir");
    let p = dir.path().join("tolerance.toml");
    std::fs::write(
        &p,
        format!(
            r#"base = {:?}
[operating]
loads_n = [3000]
frequencies_hz = [700, 800, 900]
phase = "exact"
[factors]
"run.meshes" = [120]
"errors.pinion_pitch_std_m" = [2.5e-6, 5e-6]
"errors.pinion_runout_m" = [11e-6, 22e-6]
"errors.seed" = [1, 2]
[objective]
minimize = "bounce_fraction"
"#,
            root()
                .join("configs/pitch-errors.toml")
                .display()
                .to_string()
        ),
    )
    .expect("study");
    let whole = dir.path().join("whole");
    ok(&["study", s(&p), "--out", s(&whole)], &[]);
    let designs = read(&whole.join("designs.csv"));
    assert_eq!(designs.lines().count(), 9, "8 designs: {designs}");
    assert!(
        designs.lines().skip(1).all(|l| l.ends_with(",ok")),
        "{designs}"
    );
    for count in [2u32, 3] {
        let mut args = vec!["merge".to_string()];
        for i in 1..=count {
            let f = dir.path().join(format!("shard-{i}-of-{count}"));
            ok(
                &[
                    "study",
                    s(&p),
                    "--shard",
                    &format!("{i}/{count}"),
                    "--out",
                    s(&f),
                ],
                &[],
            );
            args.push(s(&f).to_string());
        }
        let merged = dir.path().join(format!("merged-{count}"));
        args.extend(["--out".to_string(), s(&merged).to_string()]);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        ok(&args, &[]);
        assert_eq!(read(&merged.join("designs.csv")), designs, "{count} shards");
        assert_eq!(
            read(&merged.join("points.csv")),
            read(&whole.join("points.csv")),
            "{count} shards"
        );
    }
    // Two seeds draw two different scatters: the designs differ.
    let rows: Vec<Vec<&str>> = designs
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_ne!(
        rows[0][4..],
        rows[1][4..],
        "seeds 1 and 2 give different results"
    );
}
