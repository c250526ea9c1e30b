//! Rerun `.rrd` recordings of a run: every instant on the `step` and
//! `sim_time` timelines, written with the columnar API in blocks, plus the
//! config, design parameters and summary as properties, the loss-of-contact
//! events, and a default viewer layout stored in the same file.
//!
//! Entities: `/mesh/contact_force_n`, `/mesh/pitch_interference_um`,
//! `/mesh/relative_velocity_mm_per_s`, `/pinion/lateral_um`,
//! `/wheel/lateral_um`, `/pinion/torsion_um`, `/wheel/torsion_um`,
//! `/pinion/bearing_force_n` (scalars); `/contact/interference_um` (a
//! lines × slices tensor per instant, µm, negative is a gap);
//! `/contact/plane/*` (contact pattern on the plane of action);
//! `/events/loss_of_contact` (text log), `/events/markers/*` (points on the
//! force plot), `/contact/line_state/line_N` (state timeline); `/config`
//! (the TOML that produced the run).

use std::fs::File;
use std::path::Path;
use std::sync::Arc;

use rerun::blueprint::{
    Blueprint, Horizontal, StateTimelineView, Tabs, TensorView, TextDocumentView, TextLogView,
    TimeSeriesView, Vertical,
};
use rerun::external::arrow::array::{Float32Array, ListArray, UInt32Array};
use rerun::external::arrow::buffer::OffsetBuffer;
use rerun::external::arrow::datatypes::DataType;
use rerun::Loggable as _;
use rerun::{
    AnyValues, Color, LineStrips2D, Points2D, Scalars, SeriesLines, SeriesPoints, StateChange,
    Tensor, TextDocument, TextLog,
};

use super::rrd_stream::{list_column, send_traces, time_columns, vec2_array, RrdStream};
use super::{RecordError, RecordingMeta};
use crate::model::ContactModel;
use crate::schema::trace::{interference_um, lines_in_contact};
use crate::schema::{
    key, TraceRow, CONFIG_ENTITY, EVENTS, INTERFERENCE, LINE_STATE, MARKERS_IMPACT, MARKERS_LOSS,
    PLANE, PROPERTY_DESIGN, PROPERTY_GEARBOUNCE, PROPERTY_SUMMARY, RERUN_VERSION, SCALAR_TRACES,
};
use crate::sim::{Observer, ObserverError, RunInfo, RunSummary, Sample, Termination};

/// Instants buffered before a block is sent.
const BLOCK: usize = 4096;
/// Most contact-plane frames written; longer runs write every n-th instant.
const MAX_PLANE_FRAMES: u64 = 20_000;

/// One block of instants, buffered before it is sent as columns. Its
/// vectors are kept between blocks so their memory is reused.
#[derive(Default)]
struct Block {
    steps: Vec<i64>,
    times_s: Vec<f64>,
    scalars: [Vec<f64>; 8],
    interference_um: Vec<f32>,
    plane_steps: Vec<i64>,
    plane_times_s: Vec<f64>,
    /// Slice points on the plane, x and y interleaved (mm).
    plane_xy: Vec<f32>,
    /// Point radii (mm).
    plane_radii: Vec<f32>,
    /// Point colours, packed RGBA.
    plane_colors: Vec<u32>,
    /// Contact-line ends on the plane, x0 y0 x1 y1 per line (mm).
    line_xy: Vec<f32>,
}

impl Block {
    /// Empties the block, keeping its capacity.
    fn clear(&mut self) {
        self.steps.clear();
        self.times_s.clear();
        for s in &mut self.scalars {
            s.clear();
        }
        self.interference_um.clear();
        self.plane_steps.clear();
        self.plane_times_s.clear();
        self.plane_xy.clear();
        self.plane_radii.clear();
        self.plane_colors.clear();
        self.line_xy.clear();
    }
}

/// Writes a run to an `.rrd` file.
pub struct RrdRecorder {
    stream: Option<RrdStream>,
    meta: RecordingMeta,
    contact: ContactModel,
    block: Block,
    plane_every: u64,
    line_state: Vec<Option<bool>>,
    line_changes: Vec<(Vec<i64>, Vec<f64>, Vec<&'static str>)>,
}

/// The default layout: force and displacement plots, the interference
/// heatmap and contact plane, the event log and the line states.
pub fn run_blueprint() -> Blueprint {
    let force = TimeSeriesView::new("Contact force (N)")
        .with_contents([SCALAR_TRACES[0].path, "/events/markers/**"]);
    let displacement = TimeSeriesView::new("Displacements along the line of action (µm)")
        .with_contents([
            "/pinion/lateral_um",
            "/wheel/lateral_um",
            "/pinion/torsion_um",
            "/wheel/torsion_um",
        ]);
    let mesh = TimeSeriesView::new("Pitch-point interference (µm)")
        .with_contents(["/mesh/pitch_interference_um"]);
    let velocity = TimeSeriesView::new("Relative velocity (mm/s)")
        .with_contents(["/mesh/relative_velocity_mm_per_s"]);
    let bearing =
        TimeSeriesView::new("Pinion bearing force (N)").with_contents(["/pinion/bearing_force_n"]);
    let heatmap =
        TensorView::new("Interference per slice (µm): lines × slices").with_origin(INTERFERENCE);
    let plane =
        rerun::blueprint::Spatial2DView::new("Contact plane (mm): face width × path of contact")
            .with_origin(PLANE);
    let events = TextLogView::new("Loss-of-contact events").with_origin("/events");
    let states = StateTimelineView::new("Contact lines").with_origin(LINE_STATE);
    let config = TextDocumentView::new("Config").with_origin(CONFIG_ENTITY);
    Blueprint::new(Vertical::new([
        Horizontal::new([force.into(), displacement.into()]).into(),
        Horizontal::new([heatmap.into(), plane.into()]).into(),
        Horizontal::new([
            Tabs::new([events.into(), config.into()]).into(),
            Tabs::new([states.into(), mesh.into(), velocity.into(), bearing.into()]).into(),
        ])
        .into(),
    ]))
}

impl RrdRecorder {
    /// Starts writing `file` (its final name is `path`, for messages) for
    /// a run of the design described by `meta`.
    pub fn new(
        file: File,
        path: &Path,
        meta: RecordingMeta,
        contact: ContactModel,
    ) -> Result<Self, RecordError> {
        let name = format!(
            "{} at {} N, {} Hz",
            meta.variant,
            crate::config::trim_number(meta.mean_load_n),
            crate::config::trim_number(meta.mesh_frequency_hz)
        );
        let stream = RrdStream::open(file, path, name, run_blueprint())?;
        let lines = contact.lines;
        Ok(RrdRecorder {
            stream: Some(stream),
            meta,
            contact,
            block: Block::default(),
            plane_every: 1,
            line_state: vec![None; lines],
            line_changes: vec![(Vec::new(), Vec::new(), Vec::new()); lines],
        })
    }

    fn log_statics(&self, stream: &RrdStream) -> Result<(), RecordError> {
        let rec = stream.rec();
        let p = stream.path().to_path_buf();
        let e = |x: rerun::RecordingStreamError| RecordError::rerun(&p, x);
        for trace in SCALAR_TRACES {
            let rgb = trace.rgb;
            rec.log_static(
                trace.path,
                &SeriesLines::new()
                    .with_names([trace.label])
                    .with_colors([Color::from_rgb(rgb[0], rgb[1], rgb[2])]),
            )
            .map_err(e)?;
        }
        rec.log_static(
            "/events/markers/loss",
            &SeriesPoints::new()
                .with_names(["contact lost"])
                .with_colors([Color::from_rgb(90, 90, 90)])
                .with_markers([rerun::components::MarkerShape::Cross])
                .with_marker_sizes([6.0]),
        )
        .map_err(e)?;
        rec.log_static(
            "/events/markers/impact",
            &SeriesPoints::new()
                .with_names(["impact: peak force after"])
                .with_colors([Color::from_rgb(255, 140, 0)])
                .with_markers([rerun::components::MarkerShape::Diamond])
                .with_marker_sizes([6.0]),
        )
        .map_err(e)?;
        rec.log_static(
            CONFIG_ENTITY,
            &TextDocument::new(self.meta.config_toml.clone()),
        )
        .map_err(e)?;
        // The plane of action: face width across (mm), path of contact up.
        let half_face =
            (self.contact.slices as f64 * self.contact.slice_width_m / 2.0 * 1e3) as f32;
        let pb = self.contact.base_pitch_m;
        let lines = self.contact.lines as f64;
        let reach = ((lines / 2.0).ceil() * pb * 1e3) as f32;
        let start = (self.contact.relief_start_m * 1e3) as f32;
        rec.log_static(
            "/contact/plane/pitch_point",
            &LineStrips2D::new([[[-half_face, 0.0], [half_face, 0.0]]])
                .with_colors([Color::from_rgb(40, 40, 40)])
                .with_radii([0.15])
                .with_labels(["pitch point"]),
        )
        .map_err(e)?;
        rec.log_static(
            "/contact/plane/relief_start",
            &LineStrips2D::new([
                [[-half_face, start], [half_face, start]],
                [[-half_face, -start], [half_face, -start]],
            ])
            .with_colors([Color::from_rgb(200, 120, 0)])
            .with_radii([0.12])
            .with_labels(["relief starts (tip)", "relief starts (root side)"]),
        )
        .map_err(e)?;
        rec.log_static(
            "/contact/plane/face",
            &LineStrips2D::new([[
                [-half_face, -reach],
                [half_face, -reach],
                [half_face, reach],
                [-half_face, reach],
                [-half_face, -reach],
            ]])
            .with_colors([Color::from_rgb(170, 170, 170)])
            .with_radii([0.1]),
        )
        .map_err(e)?;
        rec.log_static(
            INTERFERENCE,
            &Tensor::update_fields()
                .with_value_range(rerun::components::ValueRange::new(-30.0, 30.0)),
        )
        .map_err(e)?;
        Ok(())
    }

    fn flush_block(&mut self) -> Result<(), RecordError> {
        let Some(stream) = self.stream.as_ref() else {
            return Ok(());
        };
        let rec = stream.rec();
        let p = stream.path().to_path_buf();
        if self.block.steps.is_empty() {
            return Ok(());
        }
        // The interference values are handed over in one piece; a fresh
        // buffer takes their place for the next block.
        let per = self.contact.slices * self.contact.lines;
        let values = std::mem::replace(
            &mut self.block.interference_um,
            Vec::with_capacity(BLOCK * per),
        );
        let b = &self.block;
        let e = |x: rerun::RecordingStreamError| RecordError::rerun(&p, x);
        send_traces(
            stream,
            "",
            &b.steps,
            &b.times_s,
            &b.scalars,
            Some((self.contact.lines, self.contact.slices, values)),
        )?;
        if !b.plane_steps.is_empty() {
            let frames = b.plane_steps.len();
            let plane_times = || time_columns(&b.plane_steps, &b.plane_times_s);
            let lines = self.contact.lines;
            let bad = |x: String| RecordError::rerun(&p, x);
            // Every frame has one point per slice of every line.
            let per_frame = OffsetBuffer::<i32>::from_lengths(std::iter::repeat_n(per, frames));
            rec.send_columns(
                "/contact/plane/slices",
                plane_times(),
                [
                    list_column(
                        vec2_array(b.plane_xy.clone()).map_err(bad)?,
                        &per_frame,
                        Points2D::descriptor_positions(),
                    )
                    .map_err(bad)?,
                    list_column(
                        Arc::new(Float32Array::from(b.plane_radii.clone())),
                        &per_frame,
                        Points2D::descriptor_radii(),
                    )
                    .map_err(bad)?,
                    list_column(
                        Arc::new(UInt32Array::from(b.plane_colors.clone())),
                        &per_frame,
                        Points2D::descriptor_colors(),
                    )
                    .map_err(bad)?,
                ],
            )
            .map_err(e)?;
            let ends = vec2_array(b.line_xy.clone()).map_err(bad)?;
            let DataType::List(item) = rerun::components::LineStrip2D::arrow_datatype() else {
                return Err(RecordError::rerun(&p, "line strips are not lists"));
            };
            let strips = ListArray::try_new(
                item,
                OffsetBuffer::from_lengths(std::iter::repeat_n(2, lines * frames)),
                ends,
                None,
            )
            .map_err(|x| RecordError::rerun(&p, x))?;
            rec.send_columns(
                "/contact/plane/lines",
                plane_times(),
                [list_column(
                    Arc::new(strips),
                    &OffsetBuffer::from_lengths(std::iter::repeat_n(lines, frames)),
                    LineStrips2D::descriptor_strips(),
                )
                .map_err(bad)?],
            )
            .map_err(e)?;
        }
        self.block.clear();
        // A failed write (a full disk) stops the run here.
        stream.check()
    }

    fn finish_inner(&mut self, t: Termination, summary: &RunSummary) -> Result<(), RecordError> {
        self.flush_block()?;
        let Some(stream) = self.stream.take() else {
            return Ok(());
        };
        let rec = stream.rec();
        let p = stream.path().to_path_buf();
        let e = |x: rerun::RecordingStreamError| RecordError::rerun(&p, x);
        let se = |x: rerun::SerializationError| RecordError::rerun(&p, x);
        // Line states, only where they change.
        for (j, (steps, times, states)) in self.line_changes.iter().enumerate() {
            if steps.is_empty() {
                continue;
            }
            rec.send_columns(
                format!("{LINE_STATE}/line_{}", j + 1),
                time_columns(steps, times),
                StateChange::new()
                    .with_state(states.iter().copied())
                    .columns_of_unit_batches()
                    .map_err(se)?,
            )
            .map_err(e)?;
        }
        // Events: an entry when contact is lost, another when it returns.
        let log = crate::schema::events::event_log(summary);
        let (mut loss_steps, mut loss_times) = (Vec::new(), Vec::new());
        let (mut hit_steps, mut hit_times, mut hit_force) = (Vec::new(), Vec::new(), Vec::new());
        for ev in &summary.events {
            loss_steps.push(ev.start_index as i64);
            loss_times.push(ev.start_time_s);
            if let (Some(i), Some(ti)) = (ev.impact_index, ev.impact_time_s) {
                hit_steps.push(i as i64);
                hit_times.push(ti);
                hit_force.push(ev.peak_force_after_impact_n.unwrap_or(0.0));
            }
        }
        if !log.is_empty() {
            let (steps, times): (Vec<i64>, Vec<f64>) =
                log.iter().map(|e| (e.step as i64, e.time_s)).unzip();
            rec.send_columns(
                EVENTS,
                time_columns(&steps, &times),
                TextLog::update_fields()
                    .with_many_text(log.iter().map(|e| e.text.clone()))
                    .with_many_level(
                        log.iter()
                            .map(|e| rerun::components::TextLogLevel::from(e.level)),
                    )
                    .columns_of_unit_batches()
                    .map_err(se)?,
            )
            .map_err(e)?;
            rec.send_columns(
                MARKERS_LOSS,
                time_columns(&loss_steps, &loss_times),
                Scalars::new(std::iter::repeat_n(0.0, loss_steps.len()))
                    .columns_of_unit_batches()
                    .map_err(se)?,
            )
            .map_err(e)?;
            if !hit_steps.is_empty() {
                rec.send_columns(
                    MARKERS_IMPACT,
                    time_columns(&hit_steps, &hit_times),
                    Scalars::new(hit_force.iter().copied())
                        .columns_of_unit_batches()
                        .map_err(se)?,
                )
                .map_err(e)?;
            }
        }
        // Properties: what this file is, the design, the summary.
        let text = |s: &str| [rerun::components::Text::from(s)];
        let status = t.as_str();
        let summary_json = serde_json::to_string(summary).map_err(|x| RecordError::rerun(&p, x))?;
        rec.send_property(
            PROPERTY_GEARBOUNCE,
            &AnyValues::default()
                .with_component::<rerun::components::Text>(key::KIND, text("run"))
                .with_component::<rerun::components::Text>(key::STATUS, text(status))
                .with_component::<rerun::components::Text>(key::VARIANT, text(&self.meta.variant))
                .with_component::<rerun::components::Text>(
                    key::GEARBOUNCE_VERSION,
                    text(crate::VERSION),
                )
                .with_component::<rerun::components::Text>(key::RERUN_VERSION, text(RERUN_VERSION))
                .with_component::<rerun::components::Text>(key::SUMMARY_JSON, text(&summary_json)),
        )
        .map_err(e)?;
        let mut design = AnyValues::default();
        for (k, v) in &self.meta.design_values {
            let field =
                rerun::ComponentIdentifier::try_new(k).map_err(|x| RecordError::rerun(&p, x))?;
            design = design.with_component::<rerun::components::Scalar>(field, [*v]);
        }
        rec.send_property(PROPERTY_DESIGN, &design).map_err(e)?;
        rec.send_property(
            PROPERTY_SUMMARY,
            &AnyValues::default()
                .with_component::<rerun::components::Scalar>("steps", [summary.steps as f64])
                .with_component::<rerun::components::Scalar>(
                    "max_contact_force_n",
                    [summary.max_contact_force_n],
                )
                .with_component::<rerun::components::Scalar>(
                    "dynamic_factor",
                    [summary.dynamic_factor],
                )
                .with_component::<rerun::components::Scalar>(
                    "pinion_bearing_force_pp_n",
                    [summary.pinion_bearing_force_pp_n],
                )
                .with_component::<rerun::components::Scalar>(
                    "loss_of_contact_fraction",
                    [summary.loss_of_contact_fraction],
                )
                .with_component::<rerun::components::Scalar>(
                    "loss_of_contact_events",
                    [summary.loss_of_contact_events as f64],
                ),
        )
        .map_err(e)?;
        stream.close()
    }
}

impl Observer for RrdRecorder {
    fn wants_interference(&self) -> bool {
        true
    }

    fn begin(&mut self, info: &RunInfo) -> Result<(), ObserverError> {
        self.plane_every = (info.total_steps + 1).div_ceil(MAX_PLANE_FRAMES).max(1);
        let per = self.contact.slices * self.contact.lines;
        let b = &mut self.block;
        b.steps.reserve(BLOCK);
        b.times_s.reserve(BLOCK);
        for s in &mut b.scalars {
            s.reserve(BLOCK);
        }
        b.interference_um.reserve(BLOCK * per);
        if let Some(stream) = self.stream.as_ref() {
            self.log_statics(stream)?;
        }
        Ok(())
    }

    fn sample(&mut self, s: &Sample<'_>) -> Result<(), ObserverError> {
        let b = &mut self.block;
        b.steps.push(s.index as i64);
        b.times_s.push(s.time_s);
        for (k, v) in TraceRow::from_sample(s)
            .scalars_in_trace_units()
            .into_iter()
            .enumerate()
        {
            b.scalars[k].push(v);
        }
        if let Some(delta) = s.interference_m {
            b.interference_um.extend(interference_um(delta));
            let slices = self.contact.slices;
            for (j, touching) in lines_in_contact(delta, slices).enumerate() {
                if self.line_state[j] != Some(touching) {
                    self.line_state[j] = Some(touching);
                    let c = &mut self.line_changes[j];
                    c.0.push(s.index as i64);
                    c.1.push(s.time_s);
                    c.2.push(if touching { "in contact" } else { "apart" });
                }
            }
            if s.index % self.plane_every == 0 {
                b.plane_steps.push(s.index as i64);
                b.plane_times_s.push(s.time_s);
                let per_slice_n =
                    self.contact.tooth_stiffness_n_per_m2 * self.contact.slice_width_m;
                for (j, line) in delta.chunks(slices).enumerate() {
                    for (i, &d) in line.iter().enumerate() {
                        let x_mm = self.contact.slice_offset[i] * self.contact.slice_width_m * 1e3;
                        let y_mm = self.contact.position_m(j, i, s.mesh_shift_m) * 1e3;
                        b.plane_xy.extend([x_mm as f32, y_mm as f32]);
                        let load_n = per_slice_n
                            * self
                                .contact
                                .equivalent_interference_m(d, s.relative_velocity_m_per_s);
                        if d > 0.0 {
                            // Radius grows with load: 0.4 mm at no load, 2.4 mm at 1 kN.
                            b.plane_radii
                                .push((0.4 + 2.0 * (load_n / 1000.0).clamp(0.0, 1.5)) as f32);
                            let heat = (load_n / 1000.0).clamp(0.0, 1.0);
                            b.plane_colors.push(
                                Color::from_rgb(
                                    (120.0 + 135.0 * heat) as u8,
                                    (200.0 * (1.0 - heat)) as u8,
                                    (60.0 * (1.0 - heat)) as u8,
                                )
                                .0
                                 .0,
                            );
                        } else {
                            b.plane_radii.push(0.3);
                            b.plane_colors.push(Color::from_rgb(170, 170, 170).0 .0);
                        }
                    }
                }
                let half = (slices as f64 - 1.0) / 2.0;
                for j in 0..self.contact.lines {
                    let y0 = self.contact.position_m(j, 0, s.mesh_shift_m) * 1e3;
                    let y1 = self.contact.position_m(j, slices - 1, s.mesh_shift_m) * 1e3;
                    let x = half * self.contact.slice_width_m * 1e3;
                    b.line_xy
                        .extend([-x as f32, y0 as f32, x as f32, y1 as f32]);
                }
            }
        }
        if self.block.steps.len() >= BLOCK {
            self.flush_block()?;
        }
        Ok(())
    }

    fn finish(&mut self, t: Termination, summary: &RunSummary) -> Result<(), ObserverError> {
        Ok(self.finish_inner(t, summary)?)
    }
}
