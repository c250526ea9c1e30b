//! Reads the per-step trace CSV that `run --csv` (and `runup --csv`)
//! writes back into trace rows.

use std::io::{BufRead, BufReader, Read as _};
use std::path::Path;

use super::ArchiveError;
use crate::schema::trace::{CsvColumns, CSV_BACK_COLUMNS, CSV_COLUMNS};
use crate::schema::TraceRow;

/// Reads a trace CSV written by [`crate::record::csv::CsvRecorder`].
pub fn read_trace(path: &Path) -> Result<Vec<TraceRow>, ArchiveError> {
    read_trace_with_columns(path).map(|(rows, _)| rows)
}

/// [`read_trace`], with which optional column groups the file has.
pub fn read_trace_with_columns(path: &Path) -> Result<(Vec<TraceRow>, CsvColumns), ArchiveError> {
    let input = super::open_regular(path)?;
    let io = |e: std::io::Error| ArchiveError::Unreadable {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let bad = |line: usize, what: String| ArchiveError::Unreadable {
        path: path.to_path_buf(),
        message: format!("line {line}: {what}"),
    };
    if input.len > super::DEFAULT_MAX_FILE_BYTES {
        return Err(ArchiveError::TooLarge {
            path: path.to_path_buf(),
            bytes: input.len,
            limit: super::DEFAULT_MAX_FILE_BYTES,
        });
    }
    // Read no further than the bound, should the file grow meanwhile.
    let reader = BufReader::new(input.file.take(super::DEFAULT_MAX_FILE_BYTES));
    let mut rows = Vec::new();
    let mut groups = CsvColumns::default();
    let mut columns: Vec<&str> = Vec::new();
    for (n, line) in reader.lines().enumerate() {
        let line = line.map_err(io)?;
        if n == 0 {
            groups = CsvColumns::of_header(&line).ok_or_else(|| {
                bad(
                    1,
                    format!(
                        "expected the header {} (with {} after it for a design with backlash, then the tooth and run-up columns)",
                        CSV_COLUMNS.join(","),
                        CSV_BACK_COLUMNS.join(",")
                    ),
                )
            })?;
            columns = groups.names();
            continue;
        }
        let f: Vec<&str> = line.split(',').collect();
        if f.len() != columns.len() {
            return Err(bad(
                n + 1,
                format!("expected {} fields, found {}", columns.len(), f.len()),
            ));
        }
        let num = |i: usize| -> Result<f64, ArchiveError> {
            f[i].parse::<f64>().map_err(|_| {
                bad(
                    n + 1,
                    format!("column {} is not a number: {:?}", columns[i], f[i]),
                )
            })
        };
        let mut next = CSV_COLUMNS.len();
        let mut take = || {
            let i = next;
            next += 1;
            i
        };
        let mut row = TraceRow {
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
            ..TraceRow::default()
        };
        if groups.back {
            row.back_contact_force_n = num(take())?;
            row.back_slices_in_contact = num(take())? as u32;
        }
        if groups.teeth {
            row.pinion_tooth = num(take())? as u32;
            row.wheel_tooth = num(take())? as u32;
        }
        if groups.ramp {
            row.mesh_frequency_hz = num(take())?;
        }
        rows.push(row);
    }
    Ok((rows, groups))
}
