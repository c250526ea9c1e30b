//! Rerun recording of the linear analysis, for teaching: the static
//! transmission error, mesh stiffness and slice loads over one mesh cycle
//! (timeline `mesh_position`), and the receptance model's dynamic mesh force
//! per µm of transmission error against frequency (timeline `frequency_hz`).

use rerun::blueprint::{Blueprint, Horizontal, TensorView, TimeSeriesView, Vertical};
use rerun::{Scalars, SeriesLines, Tensor, TensorData, TimeColumn};

use super::Product;
use crate::format::rrd::TensorBuffer;
use crate::linear::receptance::StaticPoint;
use crate::record::{RecordError, RrdStream};

/// The linear analysis of one design, ready to be written.
#[derive(Debug, Clone, Copy)]
pub struct LinearProduct<'a> {
    /// Variant name.
    pub variant: &'a str,
    /// The static transmission error over one mesh cycle (line-major slice
    /// loads of `lines` × `slices`).
    pub points: &'a [StaticPoint],
    /// Contact lines.
    pub lines: usize,
    /// Slices per line.
    pub slices: usize,
    /// `(frequency Hz, dynamic mesh force per µm of TE in N/µm)` pairs.
    pub receptance: &'a [(f64, f64)],
}

impl Product for LinearProduct<'_> {
    fn title(&self) -> String {
        format!("{} linear analysis", self.variant)
    }

    fn blueprint(&self) -> Blueprint {
        Blueprint::new(Vertical::new([
            Horizontal::new([
                TimeSeriesView::new("Static transmission error (µm) over one mesh cycle")
                    .with_contents(["/static/transmission_error_um"])
                    .into(),
                TimeSeriesView::new("Mesh stiffness (N/µm) over one mesh cycle")
                    .with_contents(["/static/mesh_stiffness_n_per_um"])
                    .into(),
            ])
            .into(),
            Horizontal::new([
                TensorView::new("Slice loads (N): lines × slices")
                    .with_origin("/static/slice_load_n")
                    .into(),
                TimeSeriesView::new("Dynamic mesh force per µm of TE (N/µm), against frequency")
                    .with_contents(["/receptance/force_per_te_n_per_um"])
                    .into(),
            ])
            .into(),
        ]))
    }

    fn write_rrd(&self, out: &RrdStream) -> Result<(), RecordError> {
        let (rec, path) = (out.rec(), out.path());
        let (points, lines, slices, receptance) =
            (self.points, self.lines, self.slices, self.receptance);
        let e = |x: rerun::RecordingStreamError| RecordError::rerun(path, x);
        let se = |x: rerun::SerializationError| RecordError::rerun(path, x);
        let positions = || {
            [TimeColumn::new_sequence(
                "mesh_position",
                1..=points.len() as i64,
            )]
        };
        for (entity, name, values) in [
            (
                "/static/transmission_error_um",
                "static TE (µm)",
                points
                    .iter()
                    .map(|p| p.transmission_error_m * 1e6)
                    .collect::<Vec<_>>(),
            ),
            (
                "/static/mesh_stiffness_n_per_um",
                "mesh stiffness (N/µm)",
                points
                    .iter()
                    .map(|p| p.mesh_stiffness_n_per_m * 1e-6)
                    .collect(),
            ),
        ] {
            rec.log_static(entity, &SeriesLines::new().with_names([name]))
                .map_err(e)?;
            rec.send_columns(
                entity,
                positions(),
                Scalars::new(values).columns_of_unit_batches().map_err(se)?,
            )
            .map_err(e)?;
        }
        let tensors: Vec<TensorData> = points
            .iter()
            .map(|p| {
                let loads: Vec<f32> = p.slice_load_n.iter().map(|&x| x as f32).collect();
                TensorData::new(
                    vec![lines as u64, slices as u64],
                    TensorBuffer::F32(loads.into()),
                )
                .with_dim_names(["line", "slice"])
            })
            .collect();
        rec.send_columns(
            "/static/slice_load_n",
            positions(),
            Tensor::update_fields()
                .with_many_data(tensors)
                .columns_of_unit_batches()
                .map_err(se)?,
        )
        .map_err(e)?;
        let entity = "/receptance/force_per_te_n_per_um";
        rec.log_static(entity, &SeriesLines::new().with_names(["|F/TE| (N/µm)"]))
            .map_err(e)?;
        rec.send_columns(
            entity,
            [TimeColumn::new_sequence(
                "frequency_hz",
                receptance.iter().map(|r| r.0.round() as i64),
            )],
            Scalars::new(receptance.iter().map(|r| r.1))
                .columns_of_unit_batches()
                .map_err(se)?,
        )
        .map_err(e)?;
        Ok(())
    }
}
