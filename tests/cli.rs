//! The command line end to end: every shipped config runs, the book's
//! pattern check prints, and bad input gets a clear error naming the file,
//! key and value, never a panic.

mod common;

fn gearbounce(args: &[&str]) -> (bool, String, String) {
    let out = common::run_cli(args);
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn every_config_runs() {
    let dir = common::root().join("configs");
    let mut n = 0;
    for entry in std::fs::read_dir(dir).expect("configs") {
        let path = entry.expect("entry").path();
        if path.extension().is_some_and(|e| e == "toml") {
            let (ok, out, err) =
                gearbounce(&["run", path.to_str().expect("p"), "--no-rrd", "--no-mcap"]);
            assert!(ok, "{}: {err}", path.display());
            assert!(out.contains("dynamic factor"), "{out}");
            n += 1;
        }
    }
    assert!(n >= 5, "the book's config and at least four variants");
}

#[test]
fn print_pattern_gives_the_books_step_30_check() {
    let (ok, out, _) = gearbounce(&[
        "run",
        "configs/smith-helical.toml",
        "--no-rrd",
        "--no-mcap",
        "--print-pattern",
        "30",
    ]);
    assert!(ok);
    let rows: Vec<&str> = out
        .lines()
        .skip_while(|l| !l.starts_with('#'))
        .skip(1)
        .collect();
    let want = std::fs::read_to_string(common::octave_fixture("book_3000N_800Hz_pattern30.csv"))
        .expect("fixture");
    assert_eq!(rows, want.lines().collect::<Vec<_>>());
}

fn write_config(dir: &std::path::Path, edit: impl Fn(String) -> String) -> String {
    let text =
        std::fs::read_to_string(common::root().join("configs/smith-helical.toml")).expect("config");
    let path = dir.join("variant.toml");
    std::fs::write(&path, edit(text)).expect("write");
    path.to_str().expect("p").to_string()
}

fn expect_error(edit: impl Fn(String) -> String, extra: &[&str], needles: &[&str]) {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = write_config(dir.path(), edit);
    let mut args = vec!["run", path.as_str(), "--no-rrd", "--no-mcap"];
    args.extend_from_slice(extra);
    let (ok, _, err) = gearbounce(&args);
    assert!(!ok, "should fail");
    assert!(!err.contains("panicked"), "{err}");
    for n in needles {
        assert!(err.contains(n), "missing {n:?} in: {err}");
    }
}

#[test]
fn bad_configs_get_clear_errors() {
    expect_error(
        |t| t.replace("lateral_mass_kg = 30.0", "lateral_mass_kg = -30.0"),
        &[],
        &[
            "variant.toml",
            "pinion.lateral_mass_kg",
            "-30",
            "from 1e-4 to 100000 kg",
        ],
    );
    expect_error(
        |t| t.replace("slices = 21", "slices = 0"),
        &[],
        &["mesh.slices", "= 0", "whole number from 1"],
    );
    expect_error(
        |t| t.replace("tip_relief_m = 25e-6", "tip_relief_m = nan"),
        &[],
        &["mesh.tip_relief_m", "NaN"],
    );
    expect_error(
        |t| {
            t.replace(
                "tan_base_helix = 0.18",
                "tan_base_helix = 0.18\nhelix_angle = 3",
            )
        },
        &[],
        &["variant.toml", "mesh", "unknown field `helix_angle`"],
    );
    expect_error(
        |t| t.replace("face_width_m = 0.105\n", ""),
        &[],
        &["variant.toml", "mesh", "missing field `face_width_m`"],
    );
    expect_error(
        |t| t.replace("phase = \"book\"", "phase = \"fast\""),
        &[],
        &["run.phase", "\"book\" or \"exact\""],
    );
    expect_error(
        |t| t,
        &["--frequency", "15000"],
        &[
            "run.mesh_frequency_hz",
            "15000",
            "cannot resolve",
            "at most 10000 Hz",
        ],
    );
    expect_error(
        |t| t,
        &["--set", "mesh.slices=abc"],
        &["--set mesh.slices=abc", "invalid type"],
    );
    expect_error(
        |t| t,
        &["--set", "gear.mass=3"],
        &["--set gear.mass=3", "no section [gear]"],
    );
    expect_error(
        |t| t,
        &["--set", "run.time_step_s=5e-4"],
        &["run.time_step_s", "stability limit"],
    );
    expect_error(
        |t| t.replace("[run]", "[run"),
        &[],
        &["variant.toml", "not valid TOML"],
    );
}

#[test]
fn a_missing_config_file_is_named() {
    let (ok, _, err) = gearbounce(&["run", "configs/nope.toml"]);
    assert!(!ok);
    assert!(err.contains("configs/nope.toml"), "{err}");
}

/// Regression pins: figures of gearbounce's own output (not references),
/// checked so that a change to them is seen and explained. The top natural
/// frequency of the book's pair in full contact and the book's step rule,
/// as `modes` prints them.
const PIN_TOP_MODE_HZ: &str = "1460.0";
/// See [`PIN_TOP_MODE_HZ`].
const PIN_BOOK_RULE: &str = "the book's rule (a tenth of it) 68.5 µs";
/// Regression pin: the book case's peak force at 50 µs and at 25 µs.
const PIN_HALF_STEP: &str = "peak contact force 18006.7 N -> 18008.0 N";

#[test]
fn modes_prints_the_books_numbers() {
    let (ok, out, err) = gearbounce(&["modes", "configs/smith-helical.toml", "--no-rrd"]);
    assert!(ok, "{err}");
    assert!(
        out.contains(PIN_TOP_MODE_HZ),
        "full-contact top mode: {out}"
    );
    assert!(out.contains(PIN_BOOK_RULE), "{out}");
    assert!(out.contains("within the book's rule"), "{out}");
    assert!(out.contains("receptance model"), "{out}");
}

#[test]
fn check_step_reports_the_change_at_half_the_step() {
    let (ok, out, _) = gearbounce(&[
        "run",
        "configs/smith-helical.toml",
        "--no-rrd",
        "--no-mcap",
        "--check-step",
    ]);
    assert!(ok);
    assert!(
        out.contains("check at half the time step (0.000025 s)"),
        "{out}"
    );
    assert!(out.contains(PIN_HALF_STEP), "{out}");
}

/// Output piped into a reader that goes away (`| head`) ends the process
/// quietly instead of panicking on the failed print.
#[cfg(unix)]
#[test]
fn a_closed_pipe_ends_the_output_quietly() {
    use std::process::{Command, Stdio};
    let mut child = Command::new(env!("CARGO_BIN_EXE_gearbounce"))
        .current_dir(common::root())
        .args([
            "sweep",
            "configs/smith-helical.toml",
            "--no-rrd",
            "--no-mcap",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("binary starts");
    drop(child.stdout.take());
    let out = child.wait_with_output().expect("binary ends");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
}

/// `--hunting-periods` replaces `run.meshes`: the settling time may be
/// longer than the config's own run (20 meshes here), and the run is the
/// periods after the settling time, in whole meshes.
#[test]
fn hunting_periods_replace_the_configs_meshes() {
    let (ok, out, err) = gearbounce(&[
        "run",
        "configs/smith-helical.toml",
        "--set",
        "pinion.teeth=37",
        "--set",
        "wheel.teeth=59",
        "--set",
        "run.settle_s=0.05",
        "--hunting-periods",
        "1",
        "--no-rrd",
        "--no-mcap",
    ]);
    assert!(ok, "{err}");
    // 0.05 s at 800 Hz is 40 meshes; one period is 37 × 59 = 2183 meshes;
    // 25 steps a mesh at 5e-5 s.
    assert!(
        out.contains(&format!("{} steps", (40 + 37 * 59) * 25)),
        "{out}"
    );
    let (ok, _, err) = gearbounce(&[
        "run",
        "configs/smith-helical.toml",
        "--hunting-periods",
        "1",
        "--no-rrd",
        "--no-mcap",
    ]);
    assert!(!ok);
    assert!(
        err.contains("--hunting-periods 1") && err.contains("tooth counts"),
        "{err}"
    );
}
