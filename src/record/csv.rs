//! The per-step trace as CSV: one row per instant `k = 0..N`, every column
//! at `t = k·dt`, numbers in shortest round-trip form (reading them back
//! gives the same bits; [`crate::archive::csv::read_trace`] reads it).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use super::RecordError;
use crate::schema::csv::Num;
use crate::schema::trace::{CSV_BACK_COLUMNS, CSV_COLUMNS};
use crate::schema::TraceRow;
use crate::sim::{Observer, ObserverError, RunInfo, RunSummary, Sample, Termination};

/// Writes the trace CSV into a file it is handed.
pub struct CsvRecorder {
    path: PathBuf,
    out: Option<BufWriter<File>>,
    /// Whether the design has back flanks (two more columns).
    back: bool,
}

impl CsvRecorder {
    /// Starts writing `file` (its final name is `path`, for messages).
    pub fn new(file: File, path: &Path) -> CsvRecorder {
        CsvRecorder {
            path: path.to_path_buf(),
            out: Some(BufWriter::with_capacity(1 << 16, file)),
            back: false,
        }
    }
}

fn write_row(out: &mut impl Write, r: &TraceRow, back: bool) -> std::io::Result<()> {
    write!(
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
    )?;
    if back {
        write!(
            out,
            ",{},{}",
            Num(r.back_contact_force_n),
            r.back_slices_in_contact
        )?;
    }
    writeln!(out)
}

impl Observer for CsvRecorder {
    fn begin(&mut self, info: &RunInfo) -> Result<(), ObserverError> {
        self.back = info.backlash_m.is_some();
        if let Some(out) = self.out.as_mut() {
            let mut header = CSV_COLUMNS.join(",");
            if self.back {
                header.push(',');
                header.push_str(&CSV_BACK_COLUMNS.join(","));
            }
            writeln!(out, "{header}").map_err(|e| RecordError::io(&self.path, e))?;
        }
        Ok(())
    }
    fn sample(&mut self, s: &Sample<'_>) -> Result<(), ObserverError> {
        if let Some(out) = self.out.as_mut() {
            write_row(out, &TraceRow::from_sample(s), self.back)
                .map_err(|e| RecordError::io(&self.path, e))?;
        }
        Ok(())
    }
    fn finish(&mut self, _t: Termination, _summary: &RunSummary) -> Result<(), ObserverError> {
        if let Some(out) = self.out.take() {
            out.into_inner()
                .map_err(|e| RecordError::io(&self.path, e.into_error()))?;
        }
        Ok(())
    }
}
