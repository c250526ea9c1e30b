//! Helpers shared by the integration tests: reading the Octave fixtures and
//! loading designs with overrides.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use gearbounce::config::{self, Design, Override};

/// Root of the repository.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A fixture file under tests/fixtures (archived and damaged recordings).
pub fn fixture(name: &str) -> PathBuf {
    root().join("tests/fixtures").join(name)
}

/// One of the Octave outputs the core's parity tests read.
pub fn octave_fixture(name: &str) -> PathBuf {
    root()
        .join("crates/gearbounce-core/tests/fixtures")
        .join(name)
}

/// The book's config with `--set` style overrides.
pub fn design(overrides: &[&str]) -> Design {
    design_from("configs/smith-helical.toml", overrides)
}

/// A config under the repository root with overrides.
pub fn design_from(config: &str, overrides: &[&str]) -> Design {
    let o: Vec<Override> = overrides
        .iter()
        .map(|s| s.parse().expect("override"))
        .collect();
    config::load(&root().join(config), &o).expect("config loads")
}

/// The Octave trace: per book step n = 1..N, (force N, pinion displacement µm).
pub fn octave_trace(path: &Path) -> Vec<(f64, f64)> {
    let text = std::fs::read_to_string(path).expect("fixture");
    text.lines()
        .skip(1)
        .map(|l| {
            let f: Vec<f64> = l
                .split(',')
                .map(|x| x.trim().parse().expect("number"))
                .collect();
            (f[1], f[2])
        })
        .collect()
}

/// A CSV of integers or numbers, as rows.
pub fn numbers_csv(path: &Path, skip_header: bool) -> Vec<Vec<f64>> {
    let text = std::fs::read_to_string(path).expect("fixture");
    text.lines()
        .skip(usize::from(skip_header))
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            l.split(',')
                .map(|x| x.trim().parse().expect("number"))
                .collect()
        })
        .collect()
}

/// Runs the `gearbounce` binary in the repository root.
pub fn run_cli(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_gearbounce"))
        .current_dir(root())
        .args(args)
        .output()
        .expect("binary runs")
}

/// Runs the binary like [`run_cli`] and fails the test, with its error
/// output, unless it succeeds.
pub fn run_cli_ok(args: &[&str]) -> std::process::Output {
    let out = run_cli(args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Names of the unfinished (`*.partial`) files in a folder.
pub fn partial_files(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .map(|entries| {
            entries
                .filter_map(|e| e.ok())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .filter(|n| n.ends_with(".partial"))
                .collect()
        })
        .unwrap_or_default()
}

/// A little-endian CDR reader written apart from the crate's, for the
/// messages gearbounce's `.mcap` files carry.
pub struct CdrReader<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl<'a> CdrReader<'a> {
    /// Past the 4-byte encapsulation header; `None` unless little-endian CDR.
    pub fn new(buf: &'a [u8]) -> Option<Self> {
        (buf.len() >= 4 && buf[0] == 0 && buf[1] == 1).then_some(CdrReader { buf, pos: 4 })
    }
    fn take(&mut self, n: usize, align: usize) -> Option<&'a [u8]> {
        while (self.pos - 4) % align != 0 {
            self.pos += 1;
        }
        let s = self.buf.get(self.pos..self.pos + n)?;
        self.pos += n;
        Some(s)
    }
    /// A `uint8`.
    pub fn u8(&mut self) -> Option<u8> {
        Some(self.take(1, 1)?[0])
    }
    /// A `uint32`.
    pub fn u32(&mut self) -> Option<u32> {
        Some(u32::from_le_bytes(self.take(4, 4)?.try_into().ok()?))
    }
    /// A `float64`.
    pub fn f64(&mut self) -> Option<f64> {
        Some(f64::from_le_bytes(self.take(8, 8)?.try_into().ok()?))
    }
    /// A `string` (length with its NUL, then the bytes).
    pub fn string(&mut self) -> Option<String> {
        let n = self.u32()? as usize;
        let s = self.take(n, 1)?;
        Some(String::from_utf8_lossy(&s[..n.saturating_sub(1)]).into_owned())
    }
    /// A `MultiArrayLayout`: its (label, size) dimensions.
    pub fn layout(&mut self) -> Option<Vec<(String, u32)>> {
        let n = self.u32()?;
        let mut dims = Vec::new();
        for _ in 0..n {
            let label = self.string()?;
            let size = self.u32()?;
            let _stride = self.u32()?;
            dims.push((label, size));
        }
        let _offset = self.u32()?;
        Some(dims)
    }
    /// A `float64[]`.
    pub fn f64s(&mut self) -> Option<Vec<f64>> {
        let n = self.u32()? as usize;
        (0..n).map(|_| self.f64()).collect()
    }
    /// A `float32[]`.
    pub fn f32s(&mut self) -> Option<Vec<f32>> {
        let n = self.u32()? as usize;
        (0..n)
            .map(|_| Some(f32::from_le_bytes(self.take(4, 4)?.try_into().ok()?)))
            .collect()
    }
}
