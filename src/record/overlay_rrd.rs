//! One rerun recording in which several archived runs are overlaid: each
//! quantity in its own plot, each variant under its own entity path with its
//! own colour (the same colour in every plot) and its name in the legend.

use std::path::{Path, PathBuf};

use rerun::blueprint::{Blueprint, TimeSeriesView, Vertical};
use rerun::{Color, Scalars, SeriesLines, TimeColumn};

use super::trace::SCALAR_TRACES;
use super::{PartialFile, RecordError, PALETTE};
use crate::archive::ArchivedRun;

/// Writes the overlay of `runs` (label, run) to `path`.
pub fn write_overlay(path: &Path, runs: &[(&str, &ArchivedRun)]) -> Result<PathBuf, RecordError> {
    let file = PartialFile::new(path)?;
    let leaf = |entity: &str| entity.trim_start_matches('/').replace('/', "_");
    let views: Vec<rerun::blueprint::ContainerLike> = SCALAR_TRACES[..4]
        .iter()
        .map(|t| {
            TimeSeriesView::new(t.1)
                .with_contents([format!("/compare/{}/**", leaf(t.0))])
                .into()
        })
        .collect();
    let rec = super::rrd::open_stream(
        file.temp_path(),
        path,
        format!("comparison of {} runs", runs.len()),
        Blueprint::new(Vertical::new(views)),
    )?;
    let e = |x: rerun::RecordingStreamError| RecordError::rerun(path, x);
    let se = |x: rerun::SerializationError| RecordError::rerun(path, x);
    for (i, (label, run)) in runs.iter().enumerate() {
        let rgb = PALETTE[i % PALETTE.len()];
        let safe: String = label
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        for (k, trace) in SCALAR_TRACES.iter().enumerate() {
            let entity = format!("/compare/{}/{}_{}", leaf(trace.0), i + 1, safe);
            rec.log_static(
                entity.as_str(),
                &SeriesLines::new()
                    .with_names([*label])
                    .with_colors([Color::from_rgb(rgb[0], rgb[1], rgb[2])]),
            )
            .map_err(e)?;
            rec.send_columns(
                entity.as_str(),
                [
                    TimeColumn::new_sequence("step", run.rows.iter().map(|r| r.step as i64)),
                    TimeColumn::new_duration_secs("sim_time", run.rows.iter().map(|r| r.time_s)),
                ],
                Scalars::new(run.rows.iter().map(|r| r.scalars_in_trace_units()[k]))
                    .columns_of_unit_batches()
                    .map_err(se)?,
            )
            .map_err(e)?;
        }
    }
    super::rrd::close_stream(rec, path)?;
    file.commit()
}
