//! The per-step trace as CSV: one row per instant `k = 0..N`, every column
//! at `t = k·dt`, numbers in shortest round-trip form (reading them back
//! gives the same bits; [`crate::archive::csv::read_trace`] reads it).

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use super::RecordError;
use crate::schema::csv::Num;
use crate::schema::trace::CsvColumns;
use crate::schema::TraceRow;
use crate::sim::{Observer, ObserverError, RunInfo, RunSummary, Sample, Termination};

/// Writes the trace CSV into a file it is handed.
pub struct CsvRecorder {
    path: PathBuf,
    out: Option<BufWriter<File>>,
    /// The optional column groups of this run.
    columns: CsvColumns,
    /// The tooth counts, for the shaft speeds of a ramp (rpm per Hz of
    /// mesh frequency: 60/Z of each gear).
    rpm_per_hz: Option<(f64, f64)>,
}

impl CsvRecorder {
    /// Starts writing `file` (its final name is `path`, for messages).
    pub fn new(file: File, path: &Path) -> CsvRecorder {
        CsvRecorder {
            path: path.to_path_buf(),
            out: Some(BufWriter::with_capacity(1 << 16, file)),
            columns: CsvColumns::default(),
            rpm_per_hz: None,
        }
    }
}

fn write_row(
    out: &mut impl Write,
    r: &TraceRow,
    columns: CsvColumns,
    rpm_per_hz: Option<(f64, f64)>,
) -> std::io::Result<()> {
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
    if columns.back {
        write!(
            out,
            ",{},{}",
            Num(r.back_contact_force_n),
            r.back_slices_in_contact
        )?;
    }
    if columns.teeth {
        write!(out, ",{},{}", r.pinion_tooth, r.wheel_tooth)?;
    }
    if columns.ramp {
        write!(out, ",{}", Num(r.mesh_frequency_hz))?;
        if let Some((p, w)) = rpm_per_hz {
            write!(
                out,
                ",{},{}",
                Num(r.mesh_frequency_hz * p),
                Num(r.mesh_frequency_hz * w)
            )?;
        }
    }
    writeln!(out)
}

impl Observer for CsvRecorder {
    fn begin(&mut self, info: &RunInfo) -> Result<(), ObserverError> {
        self.columns = CsvColumns {
            back: info.backlash_m.is_some(),
            teeth: info.teeth.is_some(),
            ramp: info.ramp,
        };
        self.rpm_per_hz = info
            .teeth
            .filter(|_| info.ramp)
            .map(|t| (60.0 / f64::from(t.pinion()), 60.0 / f64::from(t.wheel())));
        if let Some(out) = self.out.as_mut() {
            writeln!(out, "{}", self.columns.header())
                .map_err(|e| RecordError::io(&self.path, e))?;
        }
        Ok(())
    }
    fn sample(&mut self, s: &Sample<'_>) -> Result<(), ObserverError> {
        if let Some(out) = self.out.as_mut() {
            write_row(
                out,
                &TraceRow::from_sample(s),
                self.columns,
                self.rpm_per_hz,
            )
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
