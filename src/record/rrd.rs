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

use std::path::Path;

use rerun::blueprint::{
    Blueprint, Horizontal, StateTimelineView, Tabs, TensorView, TextDocumentView, TextLogView,
    TimeSeriesView, Vertical,
};
use std::sync::Arc;

use half::slice::HalfFloatSliceExt as _;
use rerun::external::arrow::array::{
    Array as _, ArrayRef, FixedSizeListArray, Float32Array, Float64Array, ListArray, UInt32Array,
};
use rerun::external::arrow::buffer::OffsetBuffer;
use rerun::external::arrow::datatypes::{DataType, Field};
use rerun::external::re_sdk_types::datatypes::TensorBuffer;
use rerun::Loggable as _;
use rerun::{
    AnyValues, Color, LineStrips2D, Points2D, RecordingStream, Scalars, SerializedComponentColumn,
    SeriesLines, SeriesPoints, StateChange, Tensor, TensorData, TextDocument, TextLog, TimeColumn,
};

use super::trace::{lines_in_contact, TraceRow, SCALAR_TRACES};
use super::{OutputFile, RecordError};
use crate::model::ContactModel;
use crate::sim::{Observer, ObserverError, RunInfo, RunSummary, Sample, Termination};

/// Instants buffered before a block is sent.
const BLOCK: usize = 4096;
/// Most contact-plane frames written; longer runs write every n-th instant.
const MAX_PLANE_FRAMES: u64 = 20_000;

/// Entity of the interference tensor.
pub const INTERFERENCE_ENTITY: &str = "/contact/interference_um";
/// Entity of the event log.
pub const EVENTS_ENTITY: &str = "/events/loss_of_contact";
/// Entity of the stored config text.
pub const CONFIG_ENTITY: &str = "/config";

/// What a recording says about itself (stored as properties).
#[derive(Debug, Clone)]
pub struct RecordingMeta {
    /// Variant name.
    pub variant: String,
    /// Mean load (N).
    pub mean_load_n: f64,
    /// Mesh frequency asked for (Hz).
    pub mesh_frequency_hz: f64,
    /// Config after overrides, as TOML.
    pub config_toml: String,
    /// Numeric design parameters, flattened keys (`pinion_lateral_mass_kg`).
    pub design_values: Vec<(String, f64)>,
}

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

/// Writes a run to an `.rrd` file, renamed into place when finished.
pub struct RrdRecorder {
    file: OutputFile,
    rec: Option<RecordingStream>,
    meta: RecordingMeta,
    contact: ContactModel,
    block: Block,
    plane_every: u64,
    line_state: Vec<Option<bool>>,
    line_changes: Vec<(Vec<i64>, Vec<f64>, Vec<&'static str>)>,
}

/// A component column: `values` cut into one batch per instant by
/// `offsets` (shared between columns of the same shape).
fn list_column(
    values: ArrayRef,
    offsets: &OffsetBuffer<i32>,
    descriptor: rerun::ComponentDescriptor,
) -> Result<SerializedComponentColumn, String> {
    let item = Field::new_list_field(values.data_type().clone(), true);
    let list = ListArray::try_new(Arc::new(item), offsets.clone(), values, None)
        .map_err(|e| e.to_string())?;
    Ok(SerializedComponentColumn::new(list, descriptor))
}

/// 2-D points (x, y interleaved) as rerun's `Vec2D` array.
fn vec2_array(xy: Vec<f32>) -> Result<ArrayRef, String> {
    let DataType::FixedSizeList(item, 2) = rerun::datatypes::Vec2D::arrow_datatype() else {
        return Err("Vec2D is not a pair".into());
    };
    let a = FixedSizeListArray::try_new(item, 2, Arc::new(Float32Array::from(xy)), None)
        .map_err(|e| e.to_string())?;
    Ok(Arc::new(a))
}

/// Sends one block of instants: the eight scalar traces (trace units, in
/// [`SCALAR_TRACES`] order) and, when given with its (lines, slices) shape,
/// the interference of every instant (µm, line-major), under `prefix` (empty
/// for a run, `/detail/...` for a sweep point) on the `step` and `sim_time`
/// timelines. The time columns and the offsets are built once and shared
/// by every entity's chunk.
pub(crate) fn send_traces(
    rec: &RecordingStream,
    path: &Path,
    prefix: &str,
    steps: &[i64],
    times_s: &[f64],
    scalars: &[Vec<f64>; 8],
    interference_um: Option<(usize, usize, Vec<f32>)>,
) -> Result<(), RecordError> {
    let n = steps.len();
    let time_columns = [
        TimeColumn::new_sequence("step", steps.iter().copied()),
        TimeColumn::new_duration_secs("sim_time", times_s.iter().copied()),
    ];
    let unit_offsets = OffsetBuffer::<i32>::from_lengths(std::iter::repeat_n(1, n));
    for (k, (entity, ..)) in SCALAR_TRACES.iter().enumerate() {
        let values = Arc::new(Float64Array::from(scalars[k].clone()));
        let column = list_column(values, &unit_offsets, Scalars::descriptor_scalars())
            .map_err(|x| RecordError::rerun(path, x))?;
        rec.send_columns(format!("{prefix}{entity}"), time_columns.clone(), [column])
            .map_err(|x| RecordError::rerun(path, x))?;
    }
    if let Some((lines, slices, values)) = interference_um {
        if lines * slices > 0 && values.len() == n * lines * slices {
            let column =
                tensor_column(lines, slices, values, n).map_err(|x| RecordError::rerun(path, x))?;
            rec.send_columns(
                format!("{prefix}{INTERFERENCE_ENTITY}"),
                time_columns,
                [column],
            )
            .map_err(|x| RecordError::rerun(path, x))?;
        }
    }
    Ok(())
}

/// The `Tensor:data` column of `n` instants of a lines × slices array,
/// built as arrow arrays in one go: the shape and dimension names repeated
/// from a one-row template, the values (line-major, `n · lines · slices` of
/// them, µm) stored as half floats: 11 significant bits, 0.008 µm steps at
/// 10 µm and 0.03 µm at 50 µm, which halves the largest part of the file.
fn tensor_column(
    lines: usize,
    slices: usize,
    values: Vec<f32>,
    n: usize,
) -> Result<SerializedComponentColumn, String> {
    use rerun::external::arrow::array::{
        new_empty_array, AsArray as _, Float16Array, StructArray, UnionArray,
    };
    let per = lines * slices;
    let mut halves = vec![half::f16::ZERO; values.len()];
    halves.convert_from_f32_slice(&values);
    let halves: ArrayRef = Arc::new(Float16Array::from(halves));
    let template = TensorData::new(
        vec![lines as u64, slices as u64],
        TensorBuffer::F16(vec![half::f16::ZERO; per].into()),
    )
    .with_dim_names(["line", "slice"]);
    let mut one = Tensor::update_fields()
        .with_many_data([template])
        .columns_of_unit_batches()
        .map_err(|e| e.to_string())?;
    let one = one.next().ok_or("no tensor column")?;
    let row = one
        .list_array
        .values()
        .as_struct_opt()
        .ok_or("tensor data is not a struct")?
        .clone();
    let (fields, columns, _) = row.into_parts();
    let zeros = UInt32Array::from(vec![0u32; n]);
    let take = |a: &ArrayRef| {
        rerun::external::arrow::compute::take(a.as_ref(), &zeros, None).map_err(|e| e.to_string())
    };
    let mut repeated: Vec<ArrayRef> = Vec::with_capacity(columns.len());
    for (i, c) in columns.iter().enumerate() {
        if i + 1 < columns.len() {
            repeated.push(take(c)?);
            continue;
        }
        // The value buffer: a dense union whose F16 child holds every instant.
        let u = c
            .as_any()
            .downcast_ref::<UnionArray>()
            .ok_or("tensor buffer is not a union")?;
        let f16_id = u.type_id(0);
        let DataType::Union(union_fields, _) = u.data_type() else {
            return Err("tensor buffer is not a union".into());
        };
        let mut children: Vec<ArrayRef> = Vec::new();
        for (id, field) in union_fields.iter() {
            if id == f16_id {
                let DataType::List(item) = field.data_type() else {
                    return Err("tensor F16 buffer is not a list".into());
                };
                let list = ListArray::try_new(
                    item.clone(),
                    OffsetBuffer::from_lengths(std::iter::repeat_n(per, n)),
                    halves.clone(),
                    None,
                )
                .map_err(|e| e.to_string())?;
                children.push(Arc::new(list));
            } else {
                children.push(new_empty_array(field.data_type()));
            }
        }
        let union = UnionArray::try_new(
            union_fields.clone(),
            vec![f16_id; n].into(),
            Some((0..n as i32).collect()),
            children,
        )
        .map_err(|e| e.to_string())?;
        repeated.push(Arc::new(union));
    }
    let data = StructArray::try_new(fields, repeated, None).map_err(|e| e.to_string())?;
    let DataType::List(item) = one.list_array.data_type() else {
        return Err("tensor column is not a list".into());
    };
    let list = ListArray::try_new(
        item.clone(),
        OffsetBuffer::from_lengths(std::iter::repeat_n(1, n)),
        Arc::new(data),
        None,
    )
    .map_err(|e| e.to_string())?;
    Ok(SerializedComponentColumn::new(list, one.descriptor))
}

/// Opens a rerun stream writing `temp_path` (errors name `path`), with its
/// recording name and default layout; wall-clock log time is off, so the
/// same inputs give the same data.
pub(crate) fn open_stream(
    temp_path: &Path,
    path: &Path,
    name: String,
    blueprint: Blueprint,
) -> Result<RecordingStream, RecordError> {
    let rec = rerun::RecordingStreamBuilder::new("gearbounce")
        .recording_name(name)
        .enabled(true)
        .with_default_blueprint(blueprint)
        .save(temp_path)
        .map_err(|e| RecordError::rerun(path, e))?;
    rec.set_log_time_enabled(false);
    Ok(rec)
}

/// Flushes and closes a stream. Closing writes the footer with the chunk
/// manifest: only then is the file whole and ready to be renamed.
pub(crate) fn close_stream(rec: RecordingStream, path: &Path) -> Result<(), RecordError> {
    rec.flush_blocking()
        .map_err(|x| RecordError::rerun(path, x))?;
    drop(rec);
    Ok(())
}

/// The default layout: force and displacement plots, the interference
/// heatmap and contact plane, the event log and the line states.
pub fn run_blueprint() -> Blueprint {
    let force = TimeSeriesView::new("Contact force (N)")
        .with_contents(["/mesh/contact_force_n", "/events/markers/**"]);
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
    let heatmap = TensorView::new("Interference per slice (µm): lines × slices")
        .with_origin(INTERFERENCE_ENTITY);
    let plane =
        rerun::blueprint::Spatial2DView::new("Contact plane (mm): face width × path of contact")
            .with_origin("/contact/plane");
    let events = TextLogView::new("Loss-of-contact events").with_origin("/events");
    let states = StateTimelineView::new("Contact lines").with_origin("/contact/line_state");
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
    /// Prepares to write `path` for a run of the design described by `meta`.
    pub fn new(
        path: &Path,
        meta: RecordingMeta,
        contact: ContactModel,
    ) -> Result<Self, RecordError> {
        let file = OutputFile::new(path)?;
        let name = format!(
            "{} at {} N, {} Hz",
            meta.variant,
            crate::config::trim_number(meta.mean_load_n),
            crate::config::trim_number(meta.mesh_frequency_hz)
        );
        let rec = open_stream(file.temp_path(), path, name, run_blueprint())?;
        let lines = contact.lines;
        Ok(RrdRecorder {
            file,
            rec: Some(rec),
            meta,
            contact,
            block: Block::default(),
            plane_every: 1,
            line_state: vec![None; lines],
            line_changes: vec![(Vec::new(), Vec::new(), Vec::new()); lines],
        })
    }

    /// Where the file went, once finished.
    pub fn written_path(&self) -> Option<&Path> {
        self.file.written_path()
    }

    fn log_statics(&self, rec: &RecordingStream) -> Result<(), RecordError> {
        let p = self.file.path().to_path_buf();
        let e = |x: rerun::RecordingStreamError| RecordError::rerun(&p, x);
        for (entity, name, rgb, _) in SCALAR_TRACES {
            rec.log_static(
                entity,
                &SeriesLines::new()
                    .with_names([name])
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
            INTERFERENCE_ENTITY,
            &Tensor::update_fields()
                .with_value_range(rerun::components::ValueRange::new(-30.0, 30.0)),
        )
        .map_err(e)?;
        Ok(())
    }

    fn flush_block(&mut self) -> Result<(), RecordError> {
        let p = self.file.path().to_path_buf();
        let Some(rec) = self.rec.as_ref() else {
            return Ok(());
        };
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
            rec,
            &p,
            "",
            &b.steps,
            &b.times_s,
            &b.scalars,
            Some((self.contact.lines, self.contact.slices, values)),
        )?;
        if !b.plane_steps.is_empty() {
            let frames = b.plane_steps.len();
            let plane_times = || {
                [
                    TimeColumn::new_sequence("step", b.plane_steps.iter().copied()),
                    TimeColumn::new_duration_secs("sim_time", b.plane_times_s.iter().copied()),
                ]
            };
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
        Ok(())
    }

    fn finish_inner(&mut self, t: Termination, summary: &RunSummary) -> Result<(), RecordError> {
        self.flush_block()?;
        let p = self.file.path().to_path_buf();
        let Some(rec) = self.rec.take() else {
            return Ok(());
        };
        let e = |x: rerun::RecordingStreamError| RecordError::rerun(&p, x);
        let se = |x: rerun::SerializationError| RecordError::rerun(&p, x);
        // Line states, only where they change.
        for (j, (steps, times, states)) in self.line_changes.iter().enumerate() {
            if steps.is_empty() {
                continue;
            }
            rec.send_columns(
                format!("/contact/line_state/line_{}", j + 1),
                [
                    TimeColumn::new_sequence("step", steps.iter().copied()),
                    TimeColumn::new_duration_secs("sim_time", times.iter().copied()),
                ],
                StateChange::new()
                    .with_state(states.iter().copied())
                    .columns_of_unit_batches()
                    .map_err(se)?,
            )
            .map_err(e)?;
        }
        // Events: an entry when contact is lost, another when it returns.
        let log = super::events::event_log(summary);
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
            rec.send_columns(
                EVENTS_ENTITY,
                [
                    TimeColumn::new_sequence("step", log.iter().map(|e| e.step as i64)),
                    TimeColumn::new_duration_secs("sim_time", log.iter().map(|e| e.time_s)),
                ],
                TextLog::update_fields()
                    .with_many_text(log.iter().map(|e| e.text.clone()))
                    .with_many_level(log.iter().map(|e| {
                        rerun::components::TextLogLevel::from(if e.is_loss {
                            "WARN"
                        } else {
                            "INFO"
                        })
                    }))
                    .columns_of_unit_batches()
                    .map_err(se)?,
            )
            .map_err(e)?;
            rec.send_columns(
                "/events/markers/loss",
                [
                    TimeColumn::new_sequence("step", loss_steps.iter().copied()),
                    TimeColumn::new_duration_secs("sim_time", loss_times.iter().copied()),
                ],
                Scalars::new(std::iter::repeat_n(0.0, loss_steps.len()))
                    .columns_of_unit_batches()
                    .map_err(se)?,
            )
            .map_err(e)?;
            if !hit_steps.is_empty() {
                rec.send_columns(
                    "/events/markers/impact",
                    [
                        TimeColumn::new_sequence("step", hit_steps.iter().copied()),
                        TimeColumn::new_duration_secs("sim_time", hit_times.iter().copied()),
                    ],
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
        rec.send_property(
            "gearbounce",
            &AnyValues::default()
                .with_component::<rerun::components::Text>("kind", text("run"))
                .with_component::<rerun::components::Text>("status", text(status))
                .with_component::<rerun::components::Text>("variant", text(&self.meta.variant))
                .with_component::<rerun::components::Text>(
                    "gearbounce_version",
                    text(crate::VERSION),
                )
                .with_component::<rerun::components::Text>("rerun_version", text(RERUN_VERSION))
                .with_component::<rerun::components::Text>(
                    "summary_json",
                    text(&serde_json::to_string(summary).unwrap_or_default()),
                ),
        )
        .map_err(e)?;
        let mut design = AnyValues::default();
        for (k, v) in &self.meta.design_values {
            let field =
                rerun::ComponentIdentifier::try_new(k).map_err(|x| RecordError::rerun(&p, x))?;
            design = design.with_component::<rerun::components::Scalar>(field, [*v]);
        }
        rec.send_property("design", &design).map_err(e)?;
        rec.send_property(
            "summary",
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
        close_stream(rec, &p)?;
        // A failed run keeps what it computed, under a name that says so.
        self.file
            .finish(matches!(t, Termination::Diverged { .. }))?;
        Ok(())
    }
}

/// The rerun SDK version this build writes.
pub const RERUN_VERSION: &str = "0.36.3";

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
        if let Some(rec) = self.rec.as_ref() {
            self.log_statics(rec)?;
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
            b.interference_um
                .extend(super::trace::interference_um(delta));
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
