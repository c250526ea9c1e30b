//! Rerun recording of a sweep: the curves against mesh frequency (one per
//! load and direction, on a `mesh_frequency_hz` timeline in whole Hz), and
//! for several loads, maps of loads × frequencies coloured by dynamic factor
//! and by share of time out of contact. With the points' detail, every
//! point's instants too, on the `step` and `sim_time` timelines under
//! `/detail/<load>N/<direction>/<frequency>Hz/` (the run recording's scalar
//! entities and `contact/interference_um`).

use std::path::{Path, PathBuf};

use rerun::blueprint::{Blueprint, Horizontal, TensorView, TimeSeriesView, Vertical};
use rerun::external::re_sdk_types::datatypes::TensorBuffer;
use rerun::{AnyValues, Color, Scalars, SeriesLines, Tensor, TensorData, TextDocument, TimeColumn};

use super::{PartialFile, RecordError, PALETTE};
use crate::sweep::{load_frequency_map, Direction, PointRecord, SweepPoint};

/// Where a point's detail goes: `/detail/3000N/up/800Hz`.
pub fn detail_prefix(p: &SweepPoint) -> String {
    format!(
        "/detail/{}N/{}/{}Hz",
        crate::config::trim_number(p.mean_load_n),
        p.direction.as_str(),
        crate::config::trim_number(p.mesh_frequency_hz)
    )
}

/// Instants per chunk of a point's detail.
const DETAIL_BLOCK: usize = 4096;

/// Writes one point's instants under its prefix.
fn write_detail(
    rec: &rerun::RecordingStream,
    path: &Path,
    p: &SweepPoint,
    r: &PointRecord,
) -> Result<(), RecordError> {
    let prefix = detail_prefix(p);
    let per = r.lines * r.slices;
    for (b, rows) in r.rows.chunks(DETAIL_BLOCK).enumerate() {
        let steps: Vec<i64> = rows.iter().map(|x| x.step as i64).collect();
        let times_s: Vec<f64> = rows.iter().map(|x| x.time_s).collect();
        let mut scalars: [Vec<f64>; 8] = Default::default();
        for row in rows {
            for (column, v) in scalars.iter_mut().zip(row.scalars_in_trace_units()) {
                column.push(v);
            }
        }
        let start = b * DETAIL_BLOCK * per;
        let interference = r
            .interference_um
            .get(start..start + rows.len() * per)
            .map(|v| (r.lines, r.slices, v.to_vec()));
        super::rrd::send_traces(rec, path, &prefix, &steps, &times_s, &scalars, interference)?;
    }
    Ok(())
}

/// The curves: field, entity leaf, plot title, scale.
const CURVES: [(&str, &str); 4] = [
    (
        "max_contact_force_kn",
        "Peak contact force (kN), the book's Fig. 5.5",
    ),
    (
        "pinion_bearing_force_pp_n",
        "Pinion bearing force peak to peak (N), the book's Fig. 5.6",
    ),
    ("dynamic_factor", "Dynamic factor (peak / mean load)"),
    ("loss_of_contact_fraction", "Share of time out of contact"),
];

fn value(p: &SweepPoint, k: usize) -> f64 {
    match k {
        0 => p.max_contact_force_n / 1000.0,
        1 => p.pinion_bearing_force_pp_n,
        2 => p.dynamic_factor,
        _ => p.loss_of_contact_fraction,
    }
}

/// A sweep recording being written: created before the points run, so
/// that each point's detail can be written (from any thread) as soon as
/// the point is done, and finished with the curves and maps once all are.
pub struct SweepRecording {
    /// Declared before `file`: the stream is closed before an unfinished
    /// file is removed.
    rec: rerun::RecordingStream,
    file: PartialFile,
    path: PathBuf,
    variant: String,
    detail: bool,
}

impl SweepRecording {
    /// Starts `path` with its viewer layout (maps for several loads, a
    /// detail view when `detail`) and the config.
    pub fn create(
        path: &Path,
        variant: &str,
        config_toml: &str,
        loads_n: &[f64],
        detail: bool,
    ) -> Result<SweepRecording, RecordError> {
        let file = PartialFile::new(path)?;
        let mut views: Vec<rerun::blueprint::ContainerLike> = CURVES
            .iter()
            .map(|(leaf, title)| {
                TimeSeriesView::new(*title)
                    .with_contents([format!("/sweep/{leaf}/**")])
                    .into()
            })
            .collect();
        let maps = loads_n.len() > 1;
        let mut rows = vec![
            Horizontal::new([views.remove(0), views.remove(0)]).into(),
            Horizontal::new([views.remove(0), views.remove(0)]).into(),
        ];
        if maps {
            // Each map gets the full width: a few loads by many frequencies is a
            // wide, short picture.
            rows.push(
                TensorView::new(
                    "Dynamic factor (1 to 4): loads (rows, lightest on top) × frequencies",
                )
                .with_origin("/map/dynamic_factor")
                .into(),
            );
            rows.push(
                TensorView::new("Share of time out of contact (0 to 1): loads × frequencies")
                    .with_origin("/map/loss_of_contact_fraction")
                    .into(),
            );
        }
        if detail {
            rows.push(
                rerun::blueprint::Tabs::new([TimeSeriesView::new(
                    "Every point's instants (switch the timeline to sim_time)",
                )
                .with_contents(["/detail/**"])
                .into()])
                .into(),
            );
        }
        // Open on the frequency axis of the curves, even when the points'
        // detail (on step and sim_time) has more rows.
        let blueprint = Blueprint::new(Vertical::new(rows))
            .with_time_panel(rerun::blueprint::TimePanel::new().with_timeline("mesh_frequency_hz"));
        let rec = super::rrd::open_stream(
            file.temp_path(),
            path,
            format!("{variant} sweep"),
            blueprint,
        )?;
        rec.log_static("/config", &TextDocument::new(config_toml))
            .map_err(|x| RecordError::rerun(path, x))?;
        Ok(SweepRecording {
            rec,
            file,
            path: path.to_path_buf(),
            variant: variant.to_string(),
            detail,
        })
    }

    /// Writes one point's instants under its `/detail/...` prefix.
    pub fn write_point(&self, p: &SweepPoint, r: &PointRecord) -> Result<(), RecordError> {
        write_detail(&self.rec, &self.path, p, r)
    }

    /// Writes the curves, the maps and the properties, and renames the
    /// file into place; returns where it went.
    pub fn finish(
        self,
        points: &[SweepPoint],
        loads_n: &[f64],
        frequencies_hz: &[f64],
    ) -> Result<PathBuf, RecordError> {
        let SweepRecording {
            rec,
            file,
            path,
            variant,
            detail,
        } = self;
        let path = path.as_path();
        let variant = variant.as_str();
        let e = |x: rerun::RecordingStreamError| RecordError::rerun(path, x);
        let se = |x: rerun::SerializationError| RecordError::rerun(path, x);
        let maps = loads_n.len() > 1;
        for (li, &load) in loads_n.iter().enumerate() {
            for dir in [Direction::Up, Direction::Down] {
                let mut curve: Vec<&SweepPoint> = points
                    .iter()
                    .filter(|p| p.mean_load_n == load && p.direction == dir)
                    .collect();
                if curve.is_empty() {
                    continue;
                }
                curve.sort_by(|a, b| a.mesh_frequency_hz.total_cmp(&b.mesh_frequency_hz));
                let rgb = PALETTE[li % PALETTE.len()];
                let shade = |c: u8| {
                    if dir == Direction::Up {
                        c
                    } else {
                        (c as u16 * 6 / 10) as u8
                    }
                };
                for (k, (leaf, _)) in CURVES.iter().enumerate() {
                    let entity = format!(
                        "/sweep/{leaf}/{}N/{}",
                        crate::config::trim_number(load),
                        dir.as_str()
                    );
                    rec.log_static(
                        entity.as_str(),
                        &SeriesLines::new()
                            .with_names([format!(
                                "{} N {}",
                                crate::config::trim_number(load),
                                dir.as_str()
                            )])
                            .with_colors([Color::from_rgb(
                                shade(rgb[0]),
                                shade(rgb[1]),
                                shade(rgb[2]),
                            )]),
                    )
                    .map_err(e)?;
                    rec.send_columns(
                        entity.as_str(),
                        [TimeColumn::new_sequence(
                            "mesh_frequency_hz",
                            curve.iter().map(|p| p.mesh_frequency_hz.round() as i64),
                        )],
                        Scalars::new(curve.iter().map(|p| value(p, k)))
                            .columns_of_unit_batches()
                            .map_err(se)?,
                    )
                    .map_err(e)?;
                }
            }
        }
        if maps {
            for (name, k) in [("dynamic_factor", 2usize), ("loss_of_contact_fraction", 3)] {
                let grid = load_frequency_map(points, loads_n, frequencies_hz, |p| value(p, k));
                let data = TensorData::new(
                    vec![loads_n.len() as u64, frequencies_hz.len() as u64],
                    TensorBuffer::F32(grid.into()),
                )
                .with_dim_names(["load", "frequency"]);
                // Colour range: a dynamic factor of 4 and more saturates, so the
                // onset of bouncing stands out.
                let range = if k == 2 { (1.0, 4.0) } else { (0.0, 1.0) };
                rec.log_static(
                    format!("/map/{name}"),
                    &Tensor::new(data)
                        .with_value_range(rerun::components::ValueRange::new(range.0, range.1)),
                )
                .map_err(e)?;
            }
        }
        let text = |s: &str| [rerun::components::Text::from(s)];
        rec.send_property(
            "gearbounce",
            &AnyValues::default()
                .with_component::<rerun::components::Text>("kind", text("sweep"))
                .with_component::<rerun::components::Text>("status", text("complete"))
                .with_component::<rerun::components::Text>("variant", text(variant))
                .with_component::<rerun::components::Text>(
                    "gearbounce_version",
                    text(crate::VERSION),
                )
                .with_component::<rerun::components::Text>(
                    "detail",
                    text(if detail { "every point" } else { "none" }),
                )
                .with_component::<rerun::components::Text>(
                    "points_json",
                    text(&serde_json::to_string(points).unwrap_or_default()),
                ),
        )
        .map_err(e)?;
        super::rrd::close_stream(rec, path)?;
        file.commit()
    }
}
