//! Reads the per-step trace CSV that `run --csv` (and `runup --csv`)
//! writes back into trace rows.

use std::io::{BufRead, BufReader, Read as _};
use std::path::Path;

use super::ArchiveError;
use crate::schema::trace::{CsvColumns, CSV_BACK_COLUMNS, CSV_COLUMNS};
use crate::schema::TraceRow;
use crate::sim::orders::Table;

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

/// Most bytes of a table read for its order analysis (1 GiB): the
/// numbers take at most four times that in memory.
pub const MAX_TABLE_BYTES: u64 = 1 << 30;

/// Reads a table of numbers with a header line (a measured run-up, or any
/// trace CSV): every field a number, every line as long as the header, at
/// most `max_rows` rows and `max_bytes` bytes (both checked as it reads, so
/// that a file growing meanwhile cannot take more).
pub fn read_table(path: &Path, max_bytes: u64, max_rows: usize) -> Result<Table, ArchiveError> {
    let input = super::open_regular(path)?;
    let bad = |message: String| ArchiveError::Unreadable {
        path: path.to_path_buf(),
        message,
    };
    if input.len > max_bytes {
        return Err(ArchiveError::TooLarge {
            path: path.to_path_buf(),
            bytes: input.len,
            limit: max_bytes,
        });
    }
    let reader = BufReader::new(input.file.take(max_bytes));
    let mut table = Table::default();
    for (n, line) in reader.lines().enumerate() {
        let line = line.map_err(|e| bad(e.to_string()))?;
        let line = line.trim_end_matches('\r');
        if n == 0 {
            table.names = line.split(',').map(|s| s.trim().to_string()).collect();
            if table.names.iter().any(String::is_empty) {
                return Err(bad(format!(
                    "line 1: an empty column name in the header {line:?}"
                )));
            }
            table.columns = vec![Vec::new(); table.names.len()];
            continue;
        }
        if line.trim().is_empty() {
            continue;
        }
        if n > max_rows {
            return Err(bad(format!(
                "more than {max_rows} rows: the order analysis takes at most that many instants (resample the record)"
            )));
        }
        let mut fields = 0;
        for (k, f) in line.split(',').enumerate() {
            fields += 1;
            let Some(column) = table.columns.get_mut(k) else {
                continue;
            };
            let v: f64 = f.trim().parse().map_err(|_| {
                bad(format!(
                    "line {}: column {} is not a number: {:?}",
                    n + 1,
                    table.names[k],
                    f
                ))
            })?;
            column.push(v);
        }
        if fields != table.names.len() {
            return Err(bad(format!(
                "line {}: expected {} fields as in the header, found {fields}",
                n + 1,
                table.names.len()
            )));
        }
    }
    if table.names.is_empty() {
        return Err(bad("it is empty: no header line".to_string()));
    }
    Ok(table)
}
