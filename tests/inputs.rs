//! Inputs that could hang a command or grow it without bound, given to
//! every command that reads a file: a stream that never ends (an endless
//! pipe on standard input, `/dev/zero`), a FIFO with no writer, a
//! directory, and a file larger than its kind may be. Each is refused
//! within a second, naming the path and what it is, and the command's
//! memory stays small; nothing is written.
//!
//! One test, so that the children's peak memory (`RUSAGE_CHILDREN`) is
//! theirs alone.

mod common;

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Most memory a refusing command may reach (KiB of resident set).
const MAX_RSS_KIB: i64 = 128 * 1024;

/// Runs the binary in `dir` with `args`, standard input from `stdin_from`
/// (a shell command piped in) when given; returns (exit code, stderr,
/// wall time).
fn run(dir: &Path, args: &[&str], stdin_from: Option<&str>) -> (Option<i32>, String, Duration) {
    let bin = env!("CARGO_BIN_EXE_gearbounce");
    let started = Instant::now();
    let mut child = match stdin_from {
        None => Command::new(bin)
            .current_dir(dir)
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("binary starts"),
        Some(feed) => {
            let quoted: Vec<String> = args.iter().map(|a| format!("'{a}'")).collect();
            Command::new("sh")
                .current_dir(dir)
                .args(["-c", &format!("{feed} | exec {bin} {}", quoted.join(" "))])
                .stdout(Stdio::null())
                .stderr(Stdio::piped())
                .spawn()
                .expect("sh starts")
        }
    };
    loop {
        if child.try_wait().expect("wait").is_some() {
            break;
        }
        if started.elapsed() > Duration::from_secs(20) {
            let _ = child.kill();
            panic!("{args:?} still running after 20 s");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let elapsed = started.elapsed();
    let out = child.wait_with_output().expect("output");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
        elapsed,
    )
}

/// The largest resident set of any child waited for so far (KiB).
fn children_peak_rss_kib() -> i64 {
    // SAFETY: getrusage fills the struct it is given.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: as above, with a valid pointer to a struct this function owns.
    let status = unsafe { libc::getrusage(libc::RUSAGE_CHILDREN, &mut usage) };
    assert_eq!(status, 0);
    usage.ru_maxrss
}

fn mkfifo(path: &Path) {
    let c = std::ffi::CString::new(path.to_str().expect("utf-8")).expect("path");
    // SAFETY: mkfifo with a valid NUL-terminated path.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o644) }, 0);
}

/// Names of the entries of `dir`, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut n: Vec<String> = std::fs::read_dir(dir)
        .expect("dir")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    n.sort();
    n
}

#[test]
fn every_input_that_could_hang_or_grow_a_command_is_refused_at_once() {
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    std::fs::copy(
        common::root().join("configs/smith-helical.toml"),
        d.join("cfg.toml"),
    )
    .expect("config");
    mkfifo(&d.join("fifo.toml"));
    mkfifo(&d.join("fifo.rrd"));
    std::fs::create_dir(d.join("folder.toml")).expect("dir");
    // A config of 5 MiB (sparse: nothing of it is ever read).
    let big = std::fs::File::create(d.join("big.toml")).expect("big");
    big.set_len(5 << 20).expect("size");
    // A recording of 5 GiB, likewise.
    let huge = std::fs::File::create(d.join("huge.rrd")).expect("huge");
    huge.set_len(5 << 30).expect("size");
    // Study files whose base is each of those.
    for base in ["fifo.toml", "folder.toml", "big.toml"] {
        std::fs::write(
            d.join(format!("study-on-{base}")),
            format!(
                "base = \"{base}\"\n[operating]\nloads_n = [3000]\nfrequencies_hz = [800]\n[factors]\n\"mesh.tip_relief_m\" = [25e-6]\n"
            ),
        )
        .expect("study");
    }
    // A shard folder whose manifest is a FIFO.
    std::fs::create_dir(d.join("shard-1-of-1")).expect("shard");
    mkfifo(&d.join("shard-1-of-1/manifest.json"));
    // A symbolic link that points at itself.
    std::os::unix::fs::symlink("loop.rrd", d.join("loop.rrd")).expect("symlink");
    let before = names(d);

    // (args, piped input, what the message must say)
    let endless = Some("yes '# an endless stream'");
    let cases: Vec<(Vec<&str>, Option<&str>, &str)> = vec![
        (
            vec!["run", "/dev/stdin"],
            endless,
            "a FIFO, not a regular file",
        ),
        (vec!["run", "/dev/zero"], None, "a character device"),
        (vec!["run", "fifo.toml"], None, "a FIFO, not a regular file"),
        (
            vec!["run", "folder.toml"],
            None,
            "a directory, not a regular file",
        ),
        (
            vec!["run", "big.toml"],
            None,
            "5242880 bytes is more than a config file may have",
        ),
        (vec!["sweep", "/dev/stdin"], endless, "a FIFO"),
        (vec!["sweep", "fifo.toml"], None, "a FIFO"),
        (vec!["modes", "/dev/zero"], None, "a character device"),
        (vec!["modes", "fifo.toml"], None, "a FIFO"),
        (vec!["study", "/dev/stdin"], endless, "a FIFO"),
        (vec!["study", "fifo.toml"], None, "a FIFO"),
        (vec!["study", "folder.toml"], None, "a directory"),
        (
            vec!["study", "big.toml"],
            None,
            "more than a study file may have",
        ),
        (
            vec!["study", "study-on-fifo.toml"],
            None,
            "fifo.toml: it is a FIFO",
        ),
        (
            vec!["study", "study-on-folder.toml"],
            None,
            "folder.toml: it is a directory",
        ),
        (
            vec!["study", "study-on-big.toml"],
            None,
            "more than a base config file may have",
        ),
        (vec!["inspect", "/dev/stdin"], endless, "a FIFO"),
        (vec!["inspect", "fifo.rrd"], None, "a FIFO"),
        (vec!["inspect", "/dev/zero"], None, "a character device"),
        (vec!["inspect", "huge.rrd"], None, "huge.rrd"),
        (vec!["compare", "fifo.rrd", "/dev/zero"], None, "fifo.rrd"),
        (vec!["compare", "huge.rrd", "huge.rrd"], None, "huge.rrd"),
        (
            vec!["merge", "shard-1-of-1", "--out", "merged"],
            None,
            "a FIFO",
        ),
        (
            vec!["merge", "fifo.rrd", "--out", "merged"],
            None,
            "it is a FIFO, not a folder",
        ),
        (
            vec!["inspect", "loop.rrd"],
            None,
            "Too many levels of symbolic links",
        ),
        (
            vec!["run", "loop.rrd"],
            None,
            "Too many levels of symbolic links",
        ),
    ];
    for (args, feed, needle) in &cases {
        let (code, err, took) = run(d, args, *feed);
        assert_eq!(code, Some(1), "{args:?}: {err}");
        assert!(
            err.contains(needle),
            "{args:?}: missing {needle:?} in {err}"
        );
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(
            took < Duration::from_secs(1),
            "{args:?} took {took:?} to refuse"
        );
    }
    let peak = children_peak_rss_kib();
    assert!(
        peak < MAX_RSS_KIB,
        "a refusing command reached {peak} KiB of memory"
    );
    assert_eq!(names(d), before, "nothing written");
}
