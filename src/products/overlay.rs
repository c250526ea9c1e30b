//! One rerun recording in which several archived runs are overlaid: each
//! quantity in its own plot, each variant under its own entity path with its
//! own colour (the same colour in every plot) and its name in the legend.

use rerun::blueprint::{Blueprint, TimeSeriesView, Vertical};
use rerun::{Color, Scalars, SeriesLines, TimeColumn};

use super::Product;
use crate::record::{RecordError, RrdStream};
use crate::schema::{TraceRow, PALETTE, SCALAR_TRACES};

/// The entity leaf of a trace: `/mesh/contact_force_n` → `mesh_contact_force_n`.
fn leaf(entity: &str) -> String {
    entity.trim_start_matches('/').replace('/', "_")
}

/// Several runs' traces, each labelled, to be overlaid.
#[derive(Debug, Clone, Copy)]
pub struct OverlayProduct<'a> {
    /// (label, trace rows) per run, in order.
    pub runs: &'a [(&'a str, &'a [TraceRow])],
}

impl Product for OverlayProduct<'_> {
    fn title(&self) -> String {
        format!("comparison of {} runs", self.runs.len())
    }

    fn blueprint(&self) -> Blueprint {
        let views: Vec<rerun::blueprint::ContainerLike> = SCALAR_TRACES[..4]
            .iter()
            .map(|t| {
                TimeSeriesView::new(t.label)
                    .with_contents([format!("/compare/{}/**", leaf(t.path))])
                    .into()
            })
            .collect();
        Blueprint::new(Vertical::new(views))
    }

    fn write_rrd(&self, out: &RrdStream) -> Result<(), RecordError> {
        let (rec, path, runs) = (out.rec(), out.path(), self.runs);
        let e = |x: rerun::RecordingStreamError| RecordError::rerun(path, x);
        let se = |x: rerun::SerializationError| RecordError::rerun(path, x);
        for (i, (label, rows)) in runs.iter().enumerate() {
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
                let entity = format!("/compare/{}/{}_{}", leaf(trace.path), i + 1, safe);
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
                        TimeColumn::new_sequence("step", rows.iter().map(|r| r.step as i64)),
                        TimeColumn::new_duration_secs("sim_time", rows.iter().map(|r| r.time_s)),
                    ],
                    Scalars::new(rows.iter().map(|r| r.scalars_in_trace_units()[k]))
                        .columns_of_unit_batches()
                        .map_err(se)?,
                )
                .map_err(e)?;
            }
        }
        Ok(())
    }
}
