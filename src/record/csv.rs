//! The per-step trace as CSV: one row per instant `k = 0..N`, every column
//! at `t = k·dt`, numbers in shortest round-trip form (reading them back
//! gives the same bits).

use std::fs::File;
use std::io::{BufRead, BufReader, BufWriter, Write};
use std::path::Path;

use super::trace::CSV_COLUMNS;
use super::{OutputFile, RecordError, TraceRow};
use crate::sim::{Observer, ObserverError, RunInfo, RunSummary, Sample, Termination};

/// Writes the trace CSV, renamed into place when the run ends (a diverged
/// run keeps the rows computed before it failed).
pub struct CsvRecorder {
    file: OutputFile,
    out: Option<BufWriter<File>>,
}

impl CsvRecorder {
    /// Prepares to write `path`.
    pub fn new(path: &Path) -> Result<CsvRecorder, RecordError> {
        let file = OutputFile::new(path)?;
        let f = File::create(file.temp_path()).map_err(|source| RecordError::Io {
            path: file.temp_path().to_path_buf(),
            source,
        })?;
        Ok(CsvRecorder {
            file,
            out: Some(BufWriter::with_capacity(1 << 16, f)),
        })
    }

    /// Where the file went, once finished.
    pub fn written_path(&self) -> Option<&Path> {
        self.file.written_path()
    }
}

/// A number in its shortest form that reads back to the same bits: plain
/// for ordinary magnitudes, scientific for very small or large ones.
pub struct Num(pub f64);

impl std::fmt::Display for Num {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let a = self.0.abs();
        if a == 0.0 || (1e-3..1e9).contains(&a) || !a.is_finite() {
            write!(f, "{}", self.0)
        } else {
            write!(f, "{:e}", self.0)
        }
    }
}

fn write_row(out: &mut impl Write, r: &TraceRow) -> std::io::Result<()> {
    writeln!(
        out,
        "{},{},{},{},{},{},{},{},{},{},{},{}",
        r.step,
        Num(r.time_s),
        Num(r.contact_force_n),
        Num(r.pitch_interference_m),
        Num(r.relative_velocity_m_per_s),
        Num(r.pinion_lateral_m),
        Num(r.wheel_lateral_m),
        Num(r.pinion_torsion_m),
        Num(r.wheel_torsion_m),
        Num(r.pinion_bearing_force_n),
        r.slices_in_contact,
        Num(r.mesh_shift_m)
    )
}

impl Observer for CsvRecorder {
    fn begin(&mut self, _info: &RunInfo) -> Result<(), ObserverError> {
        if let Some(out) = self.out.as_mut() {
            writeln!(out, "{}", CSV_COLUMNS.join(","))?;
        }
        Ok(())
    }
    fn sample(&mut self, s: &Sample<'_>) -> Result<(), ObserverError> {
        if let Some(out) = self.out.as_mut() {
            write_row(out, &TraceRow::from_sample(s))?;
        }
        Ok(())
    }
    fn finish(&mut self, _t: Termination, _summary: &RunSummary) -> Result<(), ObserverError> {
        if let Some(out) = self.out.take() {
            out.into_inner().map_err(|e| e.into_error())?.sync_all()?;
        }
        // The rows of a diverged run are valid data: keep the name.
        self.file.finish(false)?;
        Ok(())
    }
}

/// Reads a trace CSV written by [`CsvRecorder`].
pub fn read_trace(path: &Path) -> Result<Vec<TraceRow>, RecordError> {
    let io = |source| RecordError::Io {
        path: path.to_path_buf(),
        source,
    };
    let bad = |line: usize, what: String| RecordError::Io {
        path: path.to_path_buf(),
        source: std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("line {line}: {what}"),
        ),
    };
    let reader = BufReader::new(File::open(path).map_err(io)?);
    let mut rows = Vec::new();
    for (n, line) in reader.lines().enumerate() {
        let line = line.map_err(io)?;
        if n == 0 {
            if line.trim() != CSV_COLUMNS.join(",") {
                return Err(bad(
                    1,
                    format!("expected the header {}", CSV_COLUMNS.join(",")),
                ));
            }
            continue;
        }
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != CSV_COLUMNS.len() {
            return Err(bad(
                n + 1,
                format!("expected {} fields, found {}", CSV_COLUMNS.len(), f.len()),
            ));
        }
        let num = |i: usize| -> Result<f64, RecordError> {
            f[i].parse::<f64>().map_err(|_| {
                bad(
                    n + 1,
                    format!("column {} is not a number: {:?}", CSV_COLUMNS[i], f[i]),
                )
            })
        };
        rows.push(TraceRow {
            step: num(0)? as u64,
            time_s: num(1)?,
            contact_force_n: num(2)?,
            pitch_interference_m: num(3)?,
            relative_velocity_m_per_s: num(4)?,
            pinion_lateral_m: num(5)?,
            wheel_lateral_m: num(6)?,
            pinion_torsion_m: num(7)?,
            wheel_torsion_m: num(8)?,
            pinion_bearing_force_n: num(9)?,
            slices_in_contact: num(10)? as u32,
            mesh_shift_m: num(11)?,
        });
    }
    Ok(rows)
}
