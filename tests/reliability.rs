//! Hostile but plausible input (issue 13): nothing a user types may hang
//! the program, exhaust its memory or destroy a file. Each test here is one
//! failure class: refusals of unbounded work, outputs that would replace an
//! input or a special file, signals (SIGINT, SIGTERM) during runs and
//! sweeps, two processes on one output, a full disk, truncated recordings,
//! and messages that name what was typed and give each cause once.
#![cfg(unix)]

mod common;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use gearbounce::archive::{self, Archived, ReadOptions};

/// The book's config copied into `dir` (so that a test can watch it).
fn config_in(dir: &Path) -> PathBuf {
    let path = dir.join("cfg.toml");
    std::fs::copy(common::root().join("configs/smith-helical.toml"), &path).expect("copy");
    path
}

fn command(dir: &Path, args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_gearbounce"));
    c.current_dir(dir)
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    c
}

/// Runs the binary in `dir`, failing the test if it takes longer than
/// `limit` (a hang).
fn run_within(dir: &Path, args: &[&str], limit: Duration) -> Output {
    let child = command(dir, args).spawn().expect("binary starts");
    wait_within(child, limit, args)
}

fn wait_within(mut child: Child, limit: Duration, what: &[&str]) -> Output {
    let started = Instant::now();
    loop {
        if child.try_wait().expect("wait").is_some() {
            return child.wait_with_output().expect("output");
        }
        if started.elapsed() > limit {
            let _ = child.kill();
            panic!("{what:?} did not end within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Runs and expects a refusal: exit status 1, no panic, every needle in
/// the error output.
fn refused(dir: &Path, args: &[&str], needles: &[&str]) -> String {
    let out = run_within(dir, args, Duration::from_secs(60));
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: missing {n:?} in: {err}");
    }
    err
}

fn names_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .expect("dir")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

fn signal(child: &Child, name: &str) {
    let ok = Command::new("kill")
        .args([&format!("-{name}"), &child.id().to_string()])
        .status()
        .expect("kill runs");
    assert!(ok.success());
}

/// Waits until `dir` holds a temporary file whose name starts with `prefix`.
fn wait_for_partial(dir: &Path, prefix: &str) {
    let started = Instant::now();
    while !common::partial_files(dir)
        .iter()
        .any(|n| n.starts_with(prefix))
    {
        assert!(
            started.elapsed() < Duration::from_secs(30),
            "no {prefix}*.partial appeared in {:?}",
            names_in(dir)
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[test]
fn work_beyond_the_limits_is_refused_before_it_starts() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    config_in(d);
    // 20 meshes at 1 mHz: 400 million steps, 300 GB of recordings.
    refused(
        d,
        &["run", "cfg.toml", "--frequency", "1e-3"],
        &["would write about", "--max-output-bytes"],
    );
    // Ten million meshes.
    refused(
        d,
        &["run", "cfg.toml", "--set", "run.meshes=10000000"],
        &["run.meshes = 10000000", "more than the limit"],
    );
    // With no files to write, the step count is the bound that bites.
    refused(
        d,
        &[
            "run",
            "cfg.toml",
            "--no-rrd",
            "--no-mcap",
            "--set",
            "run.meshes=10000000",
            "--frequency",
            "10",
        ],
        &["time steps, more than the limit of 2.000e9", "--max-steps"],
    );
    refused(
        d,
        &[
            "run",
            "cfg.toml",
            "--no-rrd",
            "--no-mcap",
            "--max-steps",
            "100",
        ],
        &["would take up to 5.000e2 time steps, more than the limit of 1.000e2"],
    );
    // A sweep counts all its points, up to ten settling blocks each.
    refused(
        d,
        &[
            "sweep",
            "cfg.toml",
            "--set",
            "run.phase=exact",
            "--set",
            "run.meshes=1000000",
            "--no-rrd",
            "--no-mcap",
        ],
        &[
            "the sweep (40 frequencies",
            "time steps, more than the limit",
        ],
    );
    // Frequencies a sweep cannot run: named, never simulated.
    refused(
        d,
        &["sweep", "cfg.toml", "--frequencies", "0"],
        &["--frequencies 0", "positive finite"],
    );
    refused(
        d,
        &["sweep", "cfg.toml", "--frequencies", "800,1e-9"],
        &["1e-9", "run.mesh_frequency_hz", "at most 1e9 are allowed"],
    );
    refused(
        d,
        &[
            "sweep", "cfg.toml", "--from", "10", "--to", "1e12", "--step", "1",
        ],
        &["at most 100000 per sweep"],
    );
    refused(
        d,
        &["modes", "cfg.toml", "--positions", "18446744073709551615"],
        &["--positions 18446744073709551615", "from 2 to 100000"],
    );
}

#[test]
fn designs_out_of_range_are_refused_with_the_key_value_and_range() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    config_in(d);
    for (set, needles) in [
        (
            "mesh.face_width_m=1e9",
            &["mesh.face_width_m", "1e9", "from 1e-4 to 2 m"][..],
        ),
        (
            "mesh.tooth_stiffness_n_per_m2=1e30",
            &["mesh.tooth_stiffness_n_per_m2", "1e30", "1e7 to 1e13"],
        ),
        (
            "pinion.lateral_mass_kg=1e-30",
            &["pinion.lateral_mass_kg", "1e-30", "from 1e-4 to 100000 kg"],
        ),
        (
            "mesh.misalignment_m=1",
            &["mesh.misalignment_m", "of the base pitch"],
        ),
        (
            "mesh.tip_relief_m=0.01",
            &["mesh.tip_relief_m", "of the base pitch"],
        ),
        ("mesh.backlash_m=0", &["mesh.backlash_m", "above 0"]),
        (
            "run.time_step_s=1e-300",
            &[
                "--set run.time_step_s=1e-300",
                "key `run.time_step_s` = 1e-300",
                "from 1e-10 to 0.01 s",
            ],
        ),
        (
            "run.mean_load_n=1e8",
            &["run.mean_load_n", "deflect the teeth"],
        ),
        (
            "wheel.torsional_stiffness_n_per_m=100",
            &["run.mean_load_n", "deflect the shafts and supports"],
        ),
    ] {
        refused(
            d,
            &["run", "cfg.toml", "--no-rrd", "--no-mcap", "--set", set],
            needles,
        );
    }
    // The designs at the edges of the ranges are analysed in bounded time:
    // the eigenvalue solves have an iteration cap.
    let out = run_within(
        d,
        &[
            "modes",
            "cfg.toml",
            "--no-rrd",
            "--load",
            "5",
            "--set",
            "mesh.tooth_stiffness_n_per_m2=1e13",
            "--set",
            "mesh.face_width_m=2",
            "--set",
            "pinion.lateral_mass_kg=1e-4",
            "--set",
            "pinion.lateral_stiffness_n_per_m=1e16",
            "--set",
            "wheel.torsional_stiffness_n_per_m=1e2",
            "--set",
            "wheel.torsional_mass_kg=1e5",
            "--set",
            "mesh.contact_lines=16",
            "--set",
            "mesh.slices=1000",
            "--set",
            "run.time_step_s=1e-10",
        ],
        Duration::from_secs(60),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn no_output_replaces_an_input() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let cfg = config_in(d);
    let original = std::fs::read(&cfg).expect("config");
    for args in [
        &[
            "run",
            "cfg.toml",
            "--no-rrd",
            "--no-mcap",
            "--csv",
            "cfg.toml",
        ][..],
        &[
            "run",
            "cfg.toml",
            "--no-rrd",
            "--no-mcap",
            "--csv",
            "./cfg.toml",
        ],
        &[
            "sweep",
            "cfg.toml",
            "--no-rrd",
            "--no-mcap",
            "--csv",
            "cfg.toml",
        ],
    ] {
        refused(
            d,
            args,
            &["cfg.toml", "an input of this command", "refusing"],
        );
    }
    // Recordings must carry their own extension, which rules out every
    // other file.
    for args in [
        &["run", "cfg.toml", "--no-mcap", "--rrd", "cfg.toml"][..],
        &["run", "cfg.toml", "--no-rrd", "--mcap", "cfg.toml"],
        &["modes", "cfg.toml", "--rrd", "cfg.toml"],
    ] {
        refused(d, args, &["cfg.toml", "must be named NAME."]);
    }
    assert_eq!(std::fs::read(&cfg).expect("config"), original, "untouched");
    // Compared files.
    common::run_cli_ok(&[
        "run",
        cfg.to_str().expect("p"),
        "--rrd",
        d.join("a.rrd").to_str().expect("p"),
        "--no-mcap",
    ]);
    let before = std::fs::read(d.join("a.rrd")).expect("a.rrd");
    for over in ["a.rrd", "./a.rrd"] {
        refused(
            d,
            &["compare", "a.rrd", "a.rrd", "--rrd", over],
            &["an input of this command"],
        );
    }
    assert_eq!(std::fs::read(d.join("a.rrd")).expect("a.rrd"), before);
}

#[test]
fn two_outputs_on_one_path_are_refused() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    config_in(d);
    refused(
        d,
        &["run", "cfg.toml", "--rrd", "x.rrd", "--mcap", "x.rrd"],
        &["--mcap x.rrd", "NAME.mcap"],
    );
    // The .mcap beside an .rrd named .mcap would be the same file.
    refused(
        d,
        &["run", "cfg.toml", "--rrd", "out.mcap"],
        &["--rrd out.mcap", "NAME.rrd"],
    );
    refused(
        d,
        &[
            "run",
            "cfg.toml",
            "--rrd",
            "x.rrd",
            "--no-mcap",
            "--csv",
            "x.rrd",
        ],
        &["--csv x.rrd", "named like a recording"],
    );
    assert_eq!(names_in(d), ["cfg.toml"], "nothing written");
}

#[test]
fn special_files_are_never_replaced_or_opened() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    config_in(d);
    let fifo = d.join("pipe.rrd");
    let c = std::ffi::CString::new(fifo.to_str().expect("p")).expect("c");
    // SAFETY: mkfifo with a valid path.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o644) }, 0);
    std::fs::create_dir(d.join("folder.rrd")).expect("dir");
    std::fs::write(d.join("other.txt"), "not ours").expect("write");
    std::os::unix::fs::symlink("other.txt", d.join("link.csv")).expect("symlink");
    refused(
        d,
        &["run", "cfg.toml", "--no-mcap", "--rrd", "pipe.rrd"],
        &["pipe.rrd", "a FIFO, not a regular file"],
    );
    refused(
        d,
        &["run", "cfg.toml", "--no-mcap", "--rrd", "folder.rrd"],
        &["a directory, not a regular file"],
    );
    refused(
        d,
        &[
            "run",
            "cfg.toml",
            "--no-rrd",
            "--no-mcap",
            "--csv",
            "link.csv",
        ],
        &["a symbolic link"],
    );
    // A character device: made here when the tests run as root (as CI
    // does); /dev/null itself is never offered to the program.
    let device = d.join("device.csv");
    let c = std::ffi::CString::new(device.to_str().expect("p")).expect("c");
    // SAFETY: mknod with a valid path; makes a character device 1:3 (null).
    let made = unsafe { libc::mknod(c.as_ptr(), libc::S_IFCHR | 0o666, libc::makedev(1, 3)) } == 0;
    if made {
        refused(
            d,
            &[
                "run",
                "cfg.toml",
                "--no-rrd",
                "--no-mcap",
                "--csv",
                "device.csv",
            ],
            &["a character device, not a regular file"],
        );
        use std::os::unix::fs::FileTypeExt as _;
        let t = std::fs::symlink_metadata(&device)
            .expect("still there")
            .file_type();
        assert!(t.is_char_device(), "the device node is untouched");
    } else {
        eprintln!("not root: the character-device case is covered by the FIFO and directory ones");
    }
    use std::os::unix::fs::FileTypeExt as _;
    assert!(std::fs::symlink_metadata(&fifo)
        .expect("fifo")
        .file_type()
        .is_fifo());
    assert!(d.join("folder.rrd").is_dir());
    // Readers refuse them at once instead of blocking on the FIFO.
    for args in [
        &["inspect", "pipe.rrd"][..],
        &["compare", "pipe.rrd", "pipe.rrd"],
        &["inspect", "folder.rrd"],
    ] {
        let out = run_within(d, args, Duration::from_secs(10));
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{err}");
        assert!(err.contains("not a regular file"), "{err}");
    }
}

/// A long run (2.5 million steps, far longer than the tests wait) writing
/// all three files into `dir`.
fn long_run(dir: &Path) -> Child {
    command(
        dir,
        &[
            "run",
            "cfg.toml",
            "--set",
            "run.meshes=100000",
            "--rrd",
            "long.rrd",
            "--mcap",
            "long.mcap",
            "--csv",
            "long.csv",
        ],
    )
    .spawn()
    .expect("binary starts")
}

/// After a signal: the files under the interrupted names, none under the
/// names asked for, no temporary or lock file, the same steps in each.
fn check_interrupted_run(d: &Path) {
    assert_eq!(
        names_in(d),
        [
            "cfg.toml",
            "long.interrupted.csv",
            "long.interrupted.mcap",
            "long.interrupted.rrd"
        ]
    );
    let mut steps = Vec::new();
    for name in ["long.interrupted.rrd", "long.interrupted.mcap"] {
        let Archived::Run(run) =
            archive::open_with(&d.join(name), ReadOptions::ALL).expect("reads back")
        else {
            panic!("{name} is not a run");
        };
        assert_eq!(run.status, "interrupted", "{name}");
        assert!(!run.truncated, "{name} is whole");
        let taken = run.summary.steps as usize;
        assert!(taken > 0 && taken < 2_500_000, "{taken} steps");
        assert_eq!(run.rows.len(), taken + 1, "{name}: one row per instant");
        assert_eq!(run.interference_um.len(), run.rows.len());
        steps.push(taken);
    }
    assert_eq!(steps[0], steps[1], "both recordings stop at the same step");
    let trace = gearbounce::archive::csv::read_trace(&d.join("long.interrupted.csv")).expect("csv");
    assert_eq!(trace.len(), steps[0] + 1);
}

#[test]
fn sigint_during_a_run_finishes_the_files_as_interrupted() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    config_in(d);
    let child = long_run(d);
    wait_for_partial(d, "long.rrd.");
    std::thread::sleep(Duration::from_millis(300));
    signal(&child, "INT");
    let out = wait_within(child, Duration::from_secs(60), &["long run"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{err}");
    assert!(
        err.contains("interrupted (SIGINT): finishing the files"),
        "{err}"
    );
    assert!(err.contains("interrupted by SIGINT after"), "{err}");
    check_interrupted_run(d);
}

#[test]
fn sigterm_during_a_run_exits_143_and_leaves_no_partial_file() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    config_in(d);
    let child = long_run(d);
    wait_for_partial(d, "long.mcap.");
    std::thread::sleep(Duration::from_millis(300));
    signal(&child, "TERM");
    let out = wait_within(child, Duration::from_secs(60), &["long run"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(143), "{err}");
    assert!(err.contains("interrupted by SIGTERM"), "{err}");
    check_interrupted_run(d);
}

/// A sweep long enough to be interrupted: 31 exact-phase points of 100,000
/// meshes, each settled over up to ten blocks, run up in frequency from
/// the point before (so the points computed are the first ones).
fn long_sweep(dir: &Path) -> Child {
    command(
        dir,
        &[
            "sweep",
            "cfg.toml",
            "--set",
            "run.phase=exact",
            "--start",
            "previous",
            "--set",
            "run.meshes=100000",
            "--from",
            "500",
            "--to",
            "2000",
            "--step",
            "50",
            "--rrd",
            "s.rrd",
            "--mcap",
            "s.mcap",
            "--csv",
            "s.csv",
        ],
    )
    .spawn()
    .expect("binary starts")
}

/// Waits until the sweep has computed some points (its progress is not
/// visible from outside, so wait a while after the files appear).
fn interrupt_sweep(signal_name: &str, code: i32) {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    config_in(d);
    let child = long_sweep(d);
    wait_for_partial(d, "s.rrd.");
    // A point of this sweep takes up to about 1.5 s on one core: after 3 s
    // some are done and most are not.
    std::thread::sleep(Duration::from_millis(3000));
    signal(&child, signal_name);
    let out = wait_within(child, Duration::from_secs(60), &["long sweep"]);
    let err = String::from_utf8_lossy(&out.stderr);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(code), "{err}");
    assert!(
        err.contains(&format!("interrupted by SIG{signal_name}")),
        "{err}"
    );
    assert_eq!(
        names_in(d),
        [
            "cfg.toml",
            "s.interrupted.csv",
            "s.interrupted.mcap",
            "s.interrupted.rrd"
        ],
        "{stdout}"
    );
    let csv = std::fs::read_to_string(d.join("s.interrupted.csv")).expect("csv");
    let rows = csv.lines().count() - 1;
    assert!(
        rows > 0 && rows < 31,
        "{rows} of 31 points computed: {stdout}"
    );
    assert!(
        stdout.contains(&format!("interrupted: {rows} of 31 computed")),
        "{stdout}"
    );
    for name in ["s.interrupted.rrd", "s.interrupted.mcap"] {
        let Archived::Sweep(s) = archive::open(&d.join(name)).expect("reads back") else {
            panic!("{name} is not a sweep");
        };
        assert_eq!(s.status, "interrupted", "{name}");
        assert_eq!(s.points.len(), rows, "{name} holds the points of the CSV");
        // The points computed before the signal, in order: a prefix of the up sweep.
        for (p, f) in s.points.iter().zip((0..).map(|i| 500.0 + 50.0 * i as f64)) {
            assert_eq!(p.mesh_frequency_hz, f);
        }
    }
}

#[test]
fn sigint_during_a_sweep_keeps_the_points_computed() {
    interrupt_sweep("INT", 130);
}

#[test]
fn sigterm_during_a_sweep_keeps_the_points_computed() {
    interrupt_sweep("TERM", 143);
}

#[test]
fn a_second_process_on_the_same_output_is_refused() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    config_in(d);
    let first = long_run(d);
    wait_for_partial(d, "long.rrd.");
    let err = refused(
        d,
        &["run", "cfg.toml", "--rrd", "long.rrd", "--no-mcap"],
        &["long.rrd is being written by another gearbounce process"],
    );
    assert!(err.contains(&format!("(pid {})", first.id())), "{err}");
    // The second process changed nothing of the first one's files.
    std::thread::sleep(Duration::from_millis(300));
    signal(&first, "TERM");
    let out = wait_within(first, Duration::from_secs(60), &["long run"]);
    assert_eq!(out.status.code(), Some(143));
    check_interrupted_run(d);
}

#[test]
fn a_write_error_is_reported_with_its_reason_and_nothing_hangs() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    config_in(d);
    let bin = env!("CARGO_BIN_EXE_gearbounce");
    for output in ["--rrd", "--mcap", "--csv"] {
        let file = match output {
            "--rrd" => "big.rrd",
            "--mcap" => "big.mcap",
            _ => "big.csv",
        };
        // A file-size limit of 200 KiB stands for a full disk: every write
        // past it fails (EFBIG, where a full disk gives ENOSPC).
        let mut args = vec!["run", "cfg.toml", "--set", "run.meshes=400", output, file];
        for other in ["--no-rrd", "--no-mcap"] {
            if !other.ends_with(&output[2..]) {
                args.push(other);
            }
        }
        let script = format!("ulimit -f 200; exec {bin} {}", args.join(" "));
        let child = Command::new("sh")
            .current_dir(d)
            .args(["-c", &script])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("sh");
        let out = wait_within(child, Duration::from_secs(60), &args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{output}: {err}");
        assert!(err.contains(&format!("{file}: File too large")), "{err}");
        assert_eq!(err.matches("File too large").count(), 1, "once: {err}");
        assert_eq!(names_in(d), ["cfg.toml"], "{output}: nothing left behind");
    }
}

#[test]
fn a_truncated_recording_is_reported_as_truncated() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    for name in [
        "book-run.rrd",
        "book-run.mcap",
        "book-sweep.rrd",
        "book-sweep.mcap",
    ] {
        let bytes = std::fs::read(common::fixture(&format!("archive/{name}"))).expect("fixture");
        // Cut at the footer (the last 64 bytes), and through the data.
        for (cut, len) in [("tail", bytes.len() - 64), ("half", bytes.len() / 2)] {
            let path = d.join(format!("{cut}-{name}"));
            std::fs::write(&path, &bytes[..len]).expect("write");
            let out = run_within(
                d,
                &["inspect", path.to_str().expect("p")],
                Duration::from_secs(30),
            );
            let text = format!(
                "{}{}",
                String::from_utf8_lossy(&out.stdout),
                String::from_utf8_lossy(&out.stderr)
            );
            assert!(!text.contains("panicked"), "{text}");
            assert!(text.contains("truncated"), "{cut} of {name}: {text}");
            match archive::open(&path) {
                Ok(a) => {
                    assert!(a.truncated(), "{cut} of {name} read as whole");
                }
                Err(e) => assert!(e.to_string().contains("truncated"), "{e}"),
            }
        }
        // The whole file is not.
        let whole = archive::open(&common::fixture(&format!("archive/{name}"))).expect("whole");
        assert!(!whole.truncated(), "{name} read as truncated");
    }
}

#[test]
fn messages_name_what_was_typed_and_give_each_cause_once() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    config_in(d);
    let err = refused(
        d,
        &["run", "cfg.toml", "--load", "nan"],
        &["--load nan", "run.mean_load_n"],
    );
    assert!(!err.contains("--set"), "{err}");
    let err = refused(d, &["run", "nope.toml"], &["nope.toml", "No such file"]);
    assert_eq!(err.matches("No such file").count(), 1, "{err}");
    let err = refused(d, &["inspect", "nope.rrd"], &["nope.rrd: no such file"]);
    assert_eq!(err.matches("no such file").count(), 1, "{err}");
    refused(
        d,
        &["run", "cfg.toml", "--frequency", "abc"],
        &["--frequency abc: not a number"],
    );
    refused(
        d,
        &["run", "cfg.toml", "--set", "mesh.slices=0"],
        &["--set mesh.slices=0", "whole number from 1 to 1000"],
    );
    // A run that diverges with a stable step blames the design, not the step.
    let err = refused(
        d,
        &[
            "run",
            "cfg.toml",
            "--no-rrd",
            "--no-mcap",
            "--load",
            "20000",
            "--set",
            "run.time_step_s=4e-4",
            "--set",
            "run.mesh_frequency_hz=100",
            "--set",
            "run.meshes=200",
            "--set",
            "run.settle_s=0",
            "--allow-unstable-step",
        ],
        &["diverged at step", "beyond the stability limit"],
    );
    assert_eq!(err.matches("diverged").count(), 1, "{err}");
}

#[test]
fn library_designs_go_through_the_same_checks() {
    let d = common::design(&[]);
    let e = d.with(f64::NAN, 800.0).expect_err("NaN load");
    assert!(e.to_string().contains("run.mean_load_n"), "{e}");
    let e = d.with(3000.0, 0.0).expect_err("zero frequency");
    assert!(e.to_string().contains("run.mesh_frequency_hz"), "{e}");
    let e = d
        .with_overrides(&["mesh.slices=0".parse().expect("override")])
        .expect_err("no slices");
    assert!(e.to_string().contains("--set mesh.slices=0"), "{e}");
    use gearbounce::sweep::{Direction, PlanError, Start, SweepPlan};
    for (f, want) in [
        (vec![0.0], PlanError::Frequency { value: 0.0 }),
        (
            vec![800.0, 700.0],
            PlanError::Order {
                what: "frequencies",
                earlier: 800.0,
                later: 700.0,
            },
        ),
        (
            vec![800.0, 800.0],
            PlanError::Order {
                what: "frequencies",
                earlier: 800.0,
                later: 800.0,
            },
        ),
        (vec![], PlanError::Empty("frequency")),
    ] {
        assert_eq!(
            SweepPlan::new(f, vec![3000.0], vec![Direction::Up], Start::Static),
            Err(want)
        );
    }
}

/// A recording whose stream footer points outside the file: rerun 0.36's
/// footer reader indexes the file with the span as found (a panic, found by
/// the `rrd` fuzz target); the span is checked first, and the file is
/// reported as cut short.
#[test]
fn a_footer_pointing_outside_the_file_is_an_error_not_a_crash() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let bytes = std::fs::read(common::fixture("archive/book-run.rrd")).expect("fixture");
    let n = bytes.len();
    assert_eq!(&bytes[n - 12..n - 4], b"RRF2FOOT", "a footer ends the file");
    // The footer's one entry: start (u64), length (u64), CRC (u32).
    let entry = n - 12 - 20;
    for (what, at, value) in [
        ("length", entry + 8, u64::MAX / 2),
        ("start", entry, n as u64),
        ("both", entry, u64::MAX - 3),
    ] {
        let mut damaged = bytes.clone();
        damaged[at..at + 8].copy_from_slice(&value.to_le_bytes());
        if what == "both" {
            damaged[entry + 8..entry + 16].copy_from_slice(&8u64.to_le_bytes());
        }
        let path = d.join(format!("{what}.rrd"));
        std::fs::write(&path, &damaged).expect("write");
        match archive::rrd::read_bytes(&damaged, &path, ReadOptions::ALL) {
            Ok(a) => assert!(a.truncated(), "{what}: read as whole"),
            Err(e) => assert!(!e.to_string().is_empty()),
        }
        let err = refused(
            d,
            &["inspect", path.to_str().expect("utf-8"), "--sizes"],
            &[&format!("{what}.rrd")],
        );
        // Refused by the footer check, before rerun's reader could fail
        // (which `archive::guarded` would also turn into an error).
        assert!(!err.contains("failed on it"), "{what}: {err}");
    }
}

/// Files found by the `rrd` and `mcap` fuzz targets whose damaged length
/// fields claim gigabytes or point outside the data (a message of the
/// `.rrd` stream, the body of an Arrow IPC message inside a chunk, a buffer
/// of a record batch, a record inside an MCAP chunk): the decoders
/// (rerun's, arrow's, the `mcap` crate's) reserved the claimed size before
/// reading and the process aborted, or sliced outside and panicked. Now
/// each length is checked against the file first and the file is reported
/// as cut short there.
#[test]
fn lengths_claiming_more_than_the_file_are_refused_before_allocating() {
    let dir = tempfile::tempdir().expect("tempdir");
    for name in [
        "rrd-message-length.rrd",
        "rrd-arrow-ipc-body-length.rrd",
        "rrd-arrow-buffer.rrd",
        "mcap-record-length.mcap",
    ] {
        let path = common::fixture(&format!("damaged/{name}"));
        refused(
            dir.path(),
            &["inspect", path.to_str().expect("utf-8")],
            &["truncated"],
        );
        assert!(
            archive::open(&path).is_err_and(|e| e.to_string().contains("truncated")),
            "{name}"
        );
    }
}

/// A file found by the `mcap` fuzz target on which a third-party decoder
/// panics (the `mcap` crate parsing a record whose fields overrun it; the
/// `.rrd` counterpart, arrow slicing a buffer at a damaged offset, is now
/// refused by the framing checks before): the panic is caught
/// (`archive::guarded`) and reported as an error about the file, and no
/// panic message reaches the user.
#[test]
fn a_decoder_panic_on_a_damaged_file_is_an_error_about_the_file() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (name, decoder) = (
        "mcap-record-body.mcap",
        "the mcap crate's reader failed on it",
    );
    let path = common::fixture(&format!("damaged/{name}"));
    refused(
        dir.path(),
        &["inspect", path.to_str().expect("utf-8")],
        &[decoder, name],
    );
    let e = archive::open(&path).expect_err("an error");
    assert!(e.to_string().contains(decoder), "{e}");
}
