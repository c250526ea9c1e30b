//! Rerun `.rrd` recordings of a run: every instant on the `step` and
//! `sim_time` timelines, written with the columnar API in blocks, plus the
//! config, design parameters and summary as properties, the event log, and
//! a default viewer layout stored in the same file.
//!
//! Entities: the eight scalar traces of [`crate::schema::SCALAR_TRACES`]
//! (`/mesh/contact_force_n`, …) and, for a design with backlash,
//! `/mesh/back_contact_force_n`; `/contact/interference_um` (a lines ×
//! slices tensor per instant, µm, negative is a gap) and
//! `/contact/back/interference_um` for the back flanks; `/contact/plane/*`
//! (the contact pattern on the plane of action: slices coloured by load,
//! the loaded length of each line, its load, the relief zones);
//! `/contact/load_3d/*` (the same pattern with each slice's load as
//! height); `/events/loss_of_contact` (text log), `/events/markers/*`
//! (points on the force plot), `/contact/line_state/line_N` (state
//! timeline); `/config` (the TOML that produced the run).
//!
//! The columns are built and sent on a thread of the recorder's own: the
//! run copies each instant into a block and carries on.

use std::fs::File;
use std::path::Path;
use std::sync::Arc;

use crate::format::rrd::arrow::array::{
    FixedSizeListArray, Float32Array, ListArray, StringArray, UInt32Array,
};
use crate::format::rrd::arrow::buffer::OffsetBuffer;
use crate::format::rrd::arrow::datatypes::DataType;
use crate::format::rrd::collapsed_panels;
use rerun::blueprint::{
    Blueprint, Grid, Horizontal, Spatial2DView, Spatial3DView, StateTimelineView, Tabs, TensorView,
    TextDocumentView, TextLogView, TimeSeriesView, Vertical,
};
use rerun::Loggable as _;
use rerun::{
    AnyValues, Color, LineStrips2D, LineStrips3D, Points2D, Scalars, SeriesLines, SeriesPoints,
    StateChange, Tensor, TextDocument, TextLog,
};

use super::writer::{self, BlockWriter, WriterThread};
use super::{RecordError, RecordingMeta};
use crate::format::rrd::RERUN_VERSION;
use crate::format::rrd::{list_column, send_traces, time_columns, vec2_array, RrdStream};
use crate::model::ContactModel;
use crate::schema::trace::{interference_um, lines_in_contact};
use crate::schema::{
    key, TraceRow, BACK_FORCE, BACK_INTERFERENCE, CONFIG_ENTITY, EVENTS, INTERFERENCE, LINE_STATE,
    LOAD_3D, MARKERS_BACK_IMPACT, MARKERS_IMPACT, MARKERS_LOSS, PLANE, PROPERTY_DESIGN,
    PROPERTY_GEARBOUNCE, PROPERTY_SUMMARY, SCALAR_TRACES,
};
use crate::sim::orders::RUNUP_SIGNALS;
use crate::sim::{Observer, ObserverError, RunInfo, RunSummary, Sample, Termination};

/// Instants per block handed to the writer thread.
const BLOCK: usize = 4096;
/// Most contact-pattern frames written; longer runs write every n-th
/// instant (the viewer shows the latest frame at or before the time).
const MAX_PLANE_FRAMES: u64 = 10_000;
/// Height of the 3-D load view: mm per N of slice load.
const LOAD_3D_MM_PER_N: f64 = 1.0 / 50.0;

/// One block of instants, copied from the run.
#[derive(Default)]
struct Block {
    steps: Vec<i64>,
    times_s: Vec<f64>,
    scalars: [Vec<f64>; 8],
    back_force_n: Vec<f64>,
    interference_um: Vec<f32>,
    back_interference_um: Vec<f32>,
    /// The instants of the block drawn on the contact plane: (index in the
    /// block, mesh shift m, relative velocity m/s).
    frames: Vec<(usize, f64, f64)>,
}

impl writer::Block for Block {
    fn is_empty(&self) -> bool {
        self.steps.is_empty()
    }

    fn clear(&mut self) {
        self.steps.clear();
        self.times_s.clear();
        for s in &mut self.scalars {
            s.clear();
        }
        self.back_force_n.clear();
        self.interference_um.clear();
        self.back_interference_um.clear();
        self.frames.clear();
    }
}

/// A change of one line's contact state: (line, step, time s, touching).
type LineChange = (usize, i64, f64, bool);

/// What the writer thread is handed at the end of the run.
struct RunEnd {
    /// How the run ended (`Termination::as_str`).
    status: &'static str,
    summary: Box<RunSummary>,
    /// Every change of a line's contact state, in time order.
    line_changes: Vec<LineChange>,
}

/// Writes a run to an `.rrd` file.
pub struct RrdRecorder {
    writer: WriterThread<Worker>,
    block: Block,
    slices: usize,
    plane_every: u64,
    line_state: Vec<Option<bool>>,
    line_changes: Vec<LineChange>,
}

/// What a run's layout holds beyond the run itself.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RunLayout {
    /// The design has backlash: the back flanks' force and interference.
    pub backlash: bool,
    /// The teeth are numbered: the per-tooth figures (and, at a steady
    /// speed, the shaft orders).
    pub teeth: bool,
    /// The run is a run-up or coast-down: its order analysis.
    pub ramp: bool,
}

/// The tab names of a run's layout, in order: `run`; `orders` on a ramp;
/// with numbered teeth `pinion-teeth` and `wheel-teeth`, and at a steady
/// speed `revolutions` and `shaft-orders`.
pub fn run_tabs(layout: RunLayout) -> Vec<&'static str> {
    let mut tabs = vec!["run"];
    if layout.ramp {
        tabs.push("orders");
    }
    if layout.teeth {
        tabs.extend(["pinion-teeth", "wheel-teeth"]);
        if !layout.ramp {
            tabs.extend(["revolutions", "shaft-orders"]);
        }
    }
    tabs
}

/// The default layout: the force with its events, each displacement on its
/// own scale (the vibration, not the static offsets), the interference of
/// both flanks, the contact plane in 2-D and 3-D, the event log and the
/// line states.
/// With numbered teeth or on a ramp the layout is in tabs ([`run_tabs`]),
/// the viewer opening on `first_tab` (or the first).
pub fn run_blueprint(layout: RunLayout, first_tab: Option<&str>) -> Blueprint {
    let RunLayout {
        backlash,
        teeth,
        ramp,
    } = layout;
    let mut force_contents = vec![SCALAR_TRACES[0].path, "/events/markers/**"];
    if backlash {
        force_contents.push(BACK_FORCE.path);
    }
    let force = TimeSeriesView::new(if backlash {
        "Contact force (N): drive flank and back flank"
    } else {
        "Contact force (N)"
    })
    .with_contents(force_contents);
    let displacement = |k: usize| {
        TimeSeriesView::new(SCALAR_TRACES[k].label)
            .with_contents([SCALAR_TRACES[k].path])
            .into()
    };
    let displacements = Grid::new([
        displacement(3),
        displacement(4),
        displacement(5),
        displacement(6),
    ])
    .with_grid_columns(2);
    let mesh =
        TimeSeriesView::new("Pitch-point interference (µm)").with_contents([SCALAR_TRACES[1].path]);
    let velocity =
        TimeSeriesView::new("Relative velocity (mm/s)").with_contents([SCALAR_TRACES[2].path]);
    let bearing =
        TimeSeriesView::new("Pinion bearing force (N)").with_contents([SCALAR_TRACES[7].path]);
    let heatmap = TensorView::new("Drive-flank interference per slice (µm): lines × slices")
        .with_origin(INTERFERENCE);
    let mut heatmaps: Vec<rerun::blueprint::ContainerLike> = vec![heatmap.into()];
    if backlash {
        heatmaps.push(
            TensorView::new("Back-flank interference per slice (µm): lines × slices")
                .with_origin(BACK_INTERFERENCE)
                .into(),
        );
    }
    let plane = Spatial2DView::new("Contact plane (mm): slices by load, each line's load")
        .with_origin(PLANE);
    let load_3d =
        Spatial3DView::new("Slice loads over the plane of action (height: 1 mm per 50 N)")
            .with_origin(LOAD_3D);
    // The pattern built up over the run, beside the instant's plane.
    let mut beside: Vec<rerun::blueprint::ContainerLike> =
        vec![Spatial2DView::new(super::flank::title("drive"))
            .with_origin(super::flank::entity("drive"))
            .into()];
    if backlash {
        beside.push(
            Spatial2DView::new(super::flank::title("back"))
                .with_origin(super::flank::entity("back"))
                .into(),
        );
    }
    beside.push(load_3d.into());
    let events = TextLogView::new("Events").with_origin("/events");
    let states = StateTimelineView::new("Contact lines").with_origin(LINE_STATE);
    let config = TextDocumentView::new("Config").with_origin(CONFIG_ENTITY);
    let run = Vertical::new([
        Horizontal::new([force.into(), displacements.into()]).into(),
        Horizontal::new([
            Vertical::new(heatmaps).into(),
            plane.into(),
            Tabs::new(beside).into(),
        ])
        .with_column_shares([1.0, 1.0, 1.5])
        .into(),
        Horizontal::new([
            Tabs::new([events.into(), config.into()]).into(),
            Tabs::new([states.into(), mesh.into(), velocity.into(), bearing.into()]).into(),
        ])
        .into(),
    ])
    .with_row_shares([1.0, 1.3, 0.8]);
    if !teeth && !ramp {
        return collapsed_panels(Blueprint::new(run));
    }
    // The run and the tabs of the orders and the teeth; the viewer opens
    // on the first, so the one asked for moves to the front (the blueprint
    // API names an active tab only by a container id it keeps to itself).
    let mut tabs: Vec<rerun::blueprint::ContainerLike> = vec![run.with_name("Run").into()];
    tabs.extend(tabs_after_run(layout));
    if let Some(i) = first_tab.and_then(|t| run_tabs(layout).iter().position(|n| *n == t)) {
        let first = tabs.remove(i);
        tabs.insert(0, first);
    }
    collapsed_panels(Blueprint::new(Tabs::new(tabs)))
}

/// The tabs that follow the run's, in the order of [`run_tabs`]: the
/// orders on a ramp, then the teeth's.
fn tabs_after_run(layout: RunLayout) -> Vec<rerun::blueprint::ContainerLike> {
    let mut tabs = Vec::new();
    if layout.ramp {
        let signals: Vec<String> = RUNUP_SIGNALS.iter().map(|s| s.to_string()).collect();
        tabs.push(super::orders::view(&signals));
    }
    if layout.teeth {
        tabs.extend(super::teeth::views(!layout.ramp));
    }
    tabs
}

/// The writer thread's state.
struct Worker {
    stream: RrdStream,
    meta: RecordingMeta,
    contact: ContactModel,
    backlash: bool,
}

/// The colour of a slice carrying `load_n` (N): green through red at 1 kN.
fn load_colour(load_n: f64) -> u32 {
    let heat = (load_n / 1000.0).clamp(0.0, 1.0);
    Color::from_rgb(
        (120.0 + 135.0 * heat) as u8,
        (200.0 * (1.0 - heat)) as u8,
        (60.0 * (1.0 - heat)) as u8,
    )
    .0
     .0
}

impl BlockWriter for Worker {
    type Block = Block;
    type Last = RunEnd;

    /// The records that do not change over the run: each trace's and
    /// marker's style, the outline of the plane of action (the face, the
    /// relief zones, the labels) and the interference tensors' value range.
    fn start(&mut self) -> Result<(), RecordError> {
        let rec = self.stream.rec();
        let p = self.stream.path().to_path_buf();
        let e = |x: rerun::RecordingStreamError| RecordError::rerun(&p, x);
        let mut traces: Vec<&crate::schema::ScalarTrace> = SCALAR_TRACES.iter().collect();
        if self.backlash {
            traces.push(&BACK_FORCE);
        }
        for trace in traces {
            let rgb = trace.rgb;
            rec.log_static(
                trace.path,
                &SeriesLines::new()
                    .with_names([trace.label])
                    .with_colors([Color::from_rgb(rgb[0], rgb[1], rgb[2])]),
            )
            .map_err(e)?;
        }
        for (entity, name, rgb, shape) in [
            (
                MARKERS_LOSS,
                "contact lost",
                [90, 90, 90],
                rerun::components::MarkerShape::Cross,
            ),
            (
                MARKERS_IMPACT,
                "impact: peak force after",
                [255, 140, 0],
                rerun::components::MarkerShape::Diamond,
            ),
            (
                MARKERS_BACK_IMPACT,
                "back-flank impact: peak back force",
                [108, 52, 180],
                rerun::components::MarkerShape::Up,
            ),
        ] {
            rec.log_static(
                entity,
                &SeriesPoints::new()
                    .with_names([name])
                    .with_colors([Color::from_rgb(rgb[0], rgb[1], rgb[2])])
                    .with_markers([shape])
                    .with_marker_sizes([6.0]),
            )
            .map_err(e)?;
        }
        rec.log_static(
            CONFIG_ENTITY,
            &TextDocument::new(self.meta.config_toml.clone()),
        )
        .map_err(e)?;
        // The plane of action: face width across (mm), path of contact up;
        // the labels to the right of the face, each at its own height.
        let c = &self.contact;
        let half_face = (c.slices() as f64 * c.slice_width_m() / 2.0 * 1e3) as f32;
        let pb = c.base_pitch_m();
        let reach = (((c.lines() as f64) / 2.0).ceil() * pb * 1e3) as f32;
        let start = (c.relief_start_m() * 1e3) as f32;
        let grey = Color::from_rgb(170, 170, 170);
        rec.log_static(
            format!("{PLANE}/face"),
            &LineStrips2D::new([[
                [-half_face, -reach],
                [half_face, -reach],
                [half_face, reach],
                [-half_face, reach],
                [-half_face, -reach],
            ]])
            .with_colors([grey])
            .with_radii([0.1]),
        )
        .map_err(e)?;
        if c.tip_relief_m() > 0.0 {
            // The relieved bands, shaded by thin lines across the face.
            let bands = 9;
            let shade: Vec<[[f32; 2]; 2]> = (0..bands)
                .flat_map(|k| {
                    let y = start + (reach - start) * (k as f32 + 0.5) / bands as f32;
                    [
                        [[-half_face, y], [half_face, y]],
                        [[-half_face, -y], [half_face, -y]],
                    ]
                })
                .collect();
            rec.log_static(
                format!("{PLANE}/relief_zones"),
                &LineStrips2D::new(shade)
                    .with_colors([Color::from_unmultiplied_rgba(235, 170, 80, 70)])
                    .with_radii([0.06]),
            )
            .map_err(e)?;
        }
        rec.log_static(
            format!("{PLANE}/pitch_point"),
            &LineStrips2D::new([[[-half_face, 0.0], [half_face, 0.0]]])
                .with_colors([Color::from_rgb(40, 40, 40)])
                .with_radii([0.15]),
        )
        .map_err(e)?;
        // Static labels to the left of the face; the lines' loads go right.
        let label_x = -half_face - 1.5;
        let mut labels = vec![((label_x, 0.0), "pitch point".to_string())];
        if c.tip_relief_m() > 0.0 {
            labels.push(((label_x, (start + reach) / 2.0), "tip relief".to_string()));
            labels.push(((label_x, -(start + reach) / 2.0), "tip relief".to_string()));
        }
        rec.log_static(
            format!("{PLANE}/labels"),
            &Points2D::new(labels.iter().map(|l| l.0))
                .with_labels(labels.iter().map(|l| l.1.clone()))
                .with_radii([0.01])
                .with_colors([Color::from_rgb(60, 60, 60)])
                .with_show_labels(true),
        )
        .map_err(e)?;
        for entity in [INTERFERENCE, BACK_INTERFERENCE] {
            rec.log_static(
                entity,
                &Tensor::update_fields()
                    .with_value_range(rerun::components::ValueRange::new(-30.0, 30.0)),
            )
            .map_err(e)?;
        }
        Ok(())
    }

    fn write_block(&mut self, b: &Block) -> Result<(), RecordError> {
        let c = &self.contact;
        let (lines, slices) = (c.lines(), c.slices());
        let per = lines * slices;
        send_traces(
            &self.stream,
            "",
            &b.steps,
            &b.times_s,
            &b.scalars,
            Some((lines, slices, b.interference_um.clone())),
        )?;
        let rec = self.stream.rec();
        let p = self.stream.path().to_path_buf();
        let e = |x: rerun::RecordingStreamError| RecordError::rerun(&p, x);
        let se = |x: rerun::SerializationError| RecordError::rerun(&p, x);
        let bad = |x: String| RecordError::rerun(&p, x);
        if self.backlash {
            let times = time_columns(&b.steps, &b.times_s);
            rec.send_columns(
                BACK_FORCE.path,
                times.clone(),
                Scalars::new(b.back_force_n.iter().copied())
                    .columns_of_unit_batches()
                    .map_err(se)?,
            )
            .map_err(e)?;
            if b.back_interference_um.len() == b.steps.len() * per {
                let column = crate::format::rrd::tensor_column(
                    lines,
                    slices,
                    b.back_interference_um.clone(),
                    b.steps.len(),
                )
                .map_err(bad)?;
                rec.send_columns(BACK_INTERFERENCE, times, [column])
                    .map_err(e)?;
            }
        }
        if b.frames.is_empty() {
            return self.stream.check();
        }
        // The contact pattern at the block's frames.
        let frames = b.frames.len();
        let per_slice_n = c.tooth_stiffness_n_per_m2() * c.slice_width_m();
        let half_mm = (slices as f64 - 1.0) / 2.0 * c.slice_width_m() * 1e3;
        let mut steps = Vec::with_capacity(frames);
        let mut times = Vec::with_capacity(frames);
        let mut xy = Vec::with_capacity(2 * frames * per);
        let mut radii = Vec::with_capacity(frames * per);
        let mut colours = Vec::with_capacity(frames * per);
        let mut line_xy = Vec::with_capacity(4 * frames * lines);
        // Loaded lengths: for each frame, one strip per line with slices in
        // contact, from its first to its last touching slice.
        let mut loaded_xy = Vec::new();
        let mut loaded_per_frame = Vec::with_capacity(frames);
        let mut label_xy = Vec::with_capacity(2 * frames * lines);
        let mut label_text = Vec::with_capacity(frames * lines);
        let mut xyz = Vec::with_capacity(3 * frames * per);
        for &(i, shift, ccpv) in &b.frames {
            steps.push(b.steps[i]);
            times.push(b.times_s[i]);
            let values = &b.interference_um[i * per..(i + 1) * per];
            let mut strips = 0;
            for j in 0..lines {
                let mut line_load_n = 0.0;
                let mut touching: Option<(usize, usize)> = None;
                for s in 0..slices {
                    let d = f64::from(values[j * slices + s]) * 1e-6;
                    let x_mm = c.slice_offset()[s] * c.slice_width_m() * 1e3;
                    let y_mm = c.position_m(j, s, shift) * 1e3;
                    xy.extend([x_mm as f32, y_mm as f32]);
                    let load_n = per_slice_n * c.equivalent_interference_m(d, ccpv);
                    if d > 0.0 {
                        // Radius grows with load: 0.4 mm at no load, 2.4 mm at 1 kN.
                        radii.push((0.4 + 2.0 * (load_n / 1000.0).clamp(0.0, 1.5)) as f32);
                        colours.push(load_colour(load_n));
                        line_load_n += load_n;
                        touching = Some(touching.map_or((s, s), |(a, _)| (a, s)));
                    } else {
                        radii.push(0.3);
                        colours.push(Color::from_rgb(170, 170, 170).0 .0);
                    }
                    xyz.extend([
                        x_mm as f32,
                        y_mm as f32,
                        (load_n.max(0.0) * LOAD_3D_MM_PER_N) as f32,
                    ]);
                }
                let y0 = c.position_m(j, 0, shift) * 1e3;
                let y1 = c.position_m(j, slices - 1, shift) * 1e3;
                line_xy.extend([-half_mm as f32, y0 as f32, half_mm as f32, y1 as f32]);
                if let Some((a, z)) = touching {
                    let ends = |s: usize| {
                        [
                            (c.slice_offset()[s] * c.slice_width_m() * 1e3) as f32,
                            (c.position_m(j, s, shift) * 1e3) as f32,
                        ]
                    };
                    loaded_xy.extend(ends(a));
                    loaded_xy.extend(ends(z));
                    strips += 1;
                    label_xy.extend([
                        (half_mm + 1.5) as f32,
                        (c.position_m(j, slices - 1, shift) * 1e3) as f32,
                    ]);
                    label_text.push(format!("line {}: {:.2} kN", j + 1, line_load_n / 1000.0));
                }
            }
            loaded_per_frame.push(strips);
        }
        let plane_times = || time_columns(&steps, &times);
        let per_frame = OffsetBuffer::<i32>::from_lengths(std::iter::repeat_n(per, frames));
        rec.send_columns(
            format!("{PLANE}/slices"),
            plane_times(),
            [
                list_column(
                    vec2_array(xy).map_err(bad)?,
                    &per_frame,
                    Points2D::descriptor_positions(),
                )
                .map_err(bad)?,
                list_column(
                    Arc::new(Float32Array::from(radii)),
                    &per_frame,
                    Points2D::descriptor_radii(),
                )
                .map_err(bad)?,
                list_column(
                    Arc::new(UInt32Array::from(colours.clone())),
                    &per_frame,
                    Points2D::descriptor_colors(),
                )
                .map_err(bad)?,
            ],
        )
        .map_err(e)?;
        let strips = |xy: Vec<f32>, per_frame: &[usize]| -> Result<_, RecordError> {
            let total: usize = per_frame.iter().sum();
            let DataType::List(item) = rerun::components::LineStrip2D::arrow_datatype() else {
                return Err(bad("line strips are not lists".into()));
            };
            let list = ListArray::try_new(
                item,
                OffsetBuffer::from_lengths(std::iter::repeat_n(2, total)),
                vec2_array(xy).map_err(bad)?,
                None,
            )
            .map_err(|x| bad(x.to_string()))?;
            list_column(
                Arc::new(list),
                &OffsetBuffer::from_lengths(per_frame.iter().copied()),
                LineStrips2D::descriptor_strips(),
            )
            .map_err(bad)
        };
        rec.send_columns(
            format!("{PLANE}/lines"),
            plane_times(),
            [strips(line_xy, &vec![lines; frames])?],
        )
        .map_err(e)?;
        rec.send_columns(
            format!("{PLANE}/loaded_length"),
            plane_times(),
            [strips(loaded_xy, &loaded_per_frame)?],
        )
        .map_err(e)?;
        let labels_per_frame = OffsetBuffer::<i32>::from_lengths(loaded_per_frame.iter().copied());
        rec.send_columns(
            format!("{PLANE}/line_loads"),
            plane_times(),
            [
                list_column(
                    vec2_array(label_xy).map_err(bad)?,
                    &labels_per_frame,
                    Points2D::descriptor_positions(),
                )
                .map_err(bad)?,
                list_column(
                    Arc::new(StringArray::from(label_text)),
                    &labels_per_frame,
                    Points2D::descriptor_labels(),
                )
                .map_err(bad)?,
            ],
        )
        .map_err(e)?;
        // The same pattern in 3-D: one strip per line through its slices,
        // each at the height of its load.
        let DataType::List(item) = rerun::components::LineStrip3D::arrow_datatype() else {
            return Err(bad("3-D line strips are not lists".into()));
        };
        let DataType::FixedSizeList(point, 3) = rerun::datatypes::Vec3D::arrow_datatype() else {
            return Err(bad("Vec3D is not a triple".into()));
        };
        let points = FixedSizeListArray::try_new(point, 3, Arc::new(Float32Array::from(xyz)), None)
            .map_err(|x| bad(x.to_string()))?;
        let list = ListArray::try_new(
            item,
            OffsetBuffer::from_lengths(std::iter::repeat_n(slices, frames * lines)),
            Arc::new(points),
            None,
        )
        .map_err(|x| bad(x.to_string()))?;
        let line_colours: Vec<u32> = (0..frames * per)
            .step_by(slices)
            .map(|_| Color::from_rgb(200, 60, 40).0 .0)
            .collect();
        rec.send_columns(
            format!("{LOAD_3D}/lines"),
            plane_times(),
            [
                list_column(
                    Arc::new(list),
                    &OffsetBuffer::from_lengths(std::iter::repeat_n(lines, frames)),
                    LineStrips3D::descriptor_strips(),
                )
                .map_err(bad)?,
                list_column(
                    Arc::new(UInt32Array::from(line_colours)),
                    &OffsetBuffer::from_lengths(std::iter::repeat_n(lines, frames)),
                    LineStrips3D::descriptor_colors(),
                )
                .map_err(bad)?,
            ],
        )
        .map_err(e)?;
        // A failed write (a full disk) stops the run here.
        self.stream.check()
    }

    fn finish(
        self,
        RunEnd {
            status,
            summary,
            line_changes,
        }: RunEnd,
    ) -> Result<(), RecordError> {
        let summary = &*summary;
        let rec = self.stream.rec();
        let p = self.stream.path().to_path_buf();
        let e = |x: rerun::RecordingStreamError| RecordError::rerun(&p, x);
        let se = |x: rerun::SerializationError| RecordError::rerun(&p, x);
        // Line states, only where they change.
        for j in 0..self.contact.lines() {
            let (steps, (times, states)): (Vec<i64>, (Vec<f64>, Vec<&str>)) = line_changes
                .iter()
                .filter(|c| c.0 == j)
                .map(|c| (c.1, (c.2, if c.3 { "in contact" } else { "apart" })))
                .unzip();
            if steps.is_empty() {
                continue;
            }
            rec.send_columns(
                format!("{LINE_STATE}/line_{}", j + 1),
                time_columns(&steps, &times),
                StateChange::new()
                    .with_state(states)
                    .columns_of_unit_batches()
                    .map_err(se)?,
            )
            .map_err(e)?;
        }
        // Events, with markers on the force plot.
        let log = crate::schema::events::event_log(summary);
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
                            .map(|e| rerun::components::TextLogLevel::from(e.kind.level())),
                    )
                    .columns_of_unit_batches()
                    .map_err(se)?,
            )
            .map_err(e)?;
        }
        // (entity, steps, times s, values) of each marker series.
        type Markers<'a> = (&'a str, Vec<i64>, Vec<f64>, Vec<f64>);
        let mut markers: Vec<Markers> = Vec::new();
        let losses: Vec<_> = summary.events.iter().collect();
        markers.push((
            MARKERS_LOSS,
            losses.iter().map(|ev| ev.start_index as i64).collect(),
            losses.iter().map(|ev| ev.start_time_s).collect(),
            vec![0.0; losses.len()],
        ));
        let impacts: Vec<_> = summary
            .events
            .iter()
            .filter_map(|ev| {
                Some((
                    ev.impact_index? as i64,
                    ev.impact_time_s?,
                    ev.peak_force_after_impact_n.unwrap_or(0.0),
                ))
            })
            .collect();
        markers.push((
            MARKERS_IMPACT,
            impacts.iter().map(|m| m.0).collect(),
            impacts.iter().map(|m| m.1).collect(),
            impacts.iter().map(|m| m.2).collect(),
        ));
        if let Some(back) = &summary.back_flank {
            markers.push((
                MARKERS_BACK_IMPACT,
                back.events
                    .iter()
                    .map(|ev| ev.impact_index as i64)
                    .collect(),
                back.events.iter().map(|ev| ev.impact_time_s).collect(),
                back.events.iter().map(|ev| ev.peak_force_n).collect(),
            ));
        }
        for (entity, steps, times, values) in markers {
            if steps.is_empty() {
                continue;
            }
            rec.send_columns(
                entity,
                time_columns(&steps, &times),
                Scalars::new(values).columns_of_unit_batches().map_err(se)?,
            )
            .map_err(e)?;
        }
        // Properties: what this file is, the design, the summary.
        let text = |s: &str| [rerun::components::Text::from(s)];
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
        let scalar = |v: f64| [v];
        let mut figures = AnyValues::default()
            .with_component::<rerun::components::Scalar>("steps", scalar(summary.steps as f64))
            .with_component::<rerun::components::Scalar>(
                "max_contact_force_n",
                scalar(summary.max_contact_force_n),
            )
            .with_component::<rerun::components::Scalar>(
                "dynamic_factor",
                scalar(summary.dynamic_factor),
            )
            .with_component::<rerun::components::Scalar>(
                "pinion_bearing_force_pp_n",
                scalar(summary.pinion_bearing_force_pp_n),
            )
            .with_component::<rerun::components::Scalar>(
                "loss_of_contact_fraction",
                scalar(summary.loss_of_contact_fraction),
            )
            .with_component::<rerun::components::Scalar>(
                "loss_of_contact_events",
                scalar(summary.loss_of_contact_events as f64),
            );
        if let Some(back) = &summary.back_flank {
            figures = figures
                .with_component::<rerun::components::Scalar>(
                    "back_flank_impacts",
                    scalar(back.impacts as f64),
                )
                .with_component::<rerun::components::Scalar>(
                    "max_back_contact_force_n",
                    scalar(back.max_force_n),
                );
        }
        rec.send_property(PROPERTY_SUMMARY, &figures).map_err(e)?;
        super::teeth::log(rec, &p, summary)?;
        if let Some(f) = &summary.flank_pattern {
            super::flank::log(rec, &p, f)?;
        }
        if let Some(r) = &summary.runup {
            if let Some(a) = &r.orders {
                super::orders::log(
                    rec,
                    &p,
                    a,
                    &r.campbell,
                    &r.bounce_bands_hz,
                    self.meta.teeth.map(|t| t.pinion()),
                )?;
            }
        }
        self.stream.close()
    }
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
        let backlash = contact.backlash_m().is_some();
        let layout = RunLayout {
            backlash,
            teeth: meta.teeth.is_some(),
            ramp: meta.ramp,
        };
        let blueprint = run_blueprint(layout, meta.first_tab.as_deref());
        let stream = RrdStream::open(file, path, name, blueprint)?;
        let (lines, slices) = (contact.lines(), contact.slices());
        let worker = Worker {
            stream,
            meta,
            contact,
            backlash,
        };
        Ok(RrdRecorder {
            writer: WriterThread::start("rrd-writer", ".rrd", path, worker)?,
            block: Block::default(),
            slices,
            plane_every: 1,
            line_state: vec![None; lines],
            line_changes: Vec::new(),
        })
    }
}

impl Observer for RrdRecorder {
    fn wants_interference(&self) -> bool {
        true
    }
    fn wants_flank_pattern(&self) -> bool {
        true
    }
    fn wants_tooth_analysis(&self) -> bool {
        true
    }
    fn wants_order_analysis(&self) -> bool {
        true
    }

    fn begin(&mut self, info: &RunInfo) -> Result<(), ObserverError> {
        self.plane_every = (info.total_steps + 1).div_ceil(MAX_PLANE_FRAMES).max(1);
        let per = info.slices * info.contact_lines;
        let b = &mut self.block;
        b.steps.reserve(BLOCK);
        b.times_s.reserve(BLOCK);
        for s in &mut b.scalars {
            s.reserve(BLOCK);
        }
        b.interference_um.reserve(BLOCK * per);
        Ok(())
    }

    fn sample(&mut self, s: &Sample<'_>) -> Result<(), ObserverError> {
        let b = &mut self.block;
        let i = b.steps.len();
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
            for (j, touching) in lines_in_contact(delta, self.slices).enumerate() {
                if self.line_state[j] != Some(touching) {
                    self.line_state[j] = Some(touching);
                    self.line_changes
                        .push((j, s.index as i64, s.time_s, touching));
                }
            }
            if s.index % self.plane_every == 0 {
                b.frames
                    .push((i, s.mesh_shift_m, s.relative_velocity_m_per_s));
            }
        }
        if let Some(back) = s.back_interference_m {
            b.back_force_n.push(s.back_contact.force_n);
            b.back_interference_um.extend(interference_um(back));
        }
        if self.block.steps.len() >= BLOCK {
            self.writer.hand_block(&mut self.block)?;
        }
        Ok(())
    }

    fn end(&mut self, t: Termination, summary: &RunSummary) -> Result<(), ObserverError> {
        if self.writer.ended() {
            return Ok(());
        }
        self.writer.hand_block(&mut self.block)?;
        self.writer.end(RunEnd {
            status: t.as_str(),
            summary: Box::new(summary.clone()),
            line_changes: std::mem::take(&mut self.line_changes),
        })?;
        Ok(())
    }

    fn finish(&mut self, t: Termination, summary: &RunSummary) -> Result<(), ObserverError> {
        self.end(t, summary)?;
        Ok(self.writer.join()?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_tab_name_stands_for_the_tab_in_its_place() {
        let named = |ramp, teeth| {
            run_tabs(RunLayout {
                backlash: false,
                teeth,
                ramp,
            })
        };
        assert_eq!(named(false, false), ["run"]);
        assert_eq!(named(true, false), ["run", "orders"]);
        assert_eq!(
            named(false, true),
            [
                "run",
                "pinion-teeth",
                "wheel-teeth",
                "revolutions",
                "shaft-orders"
            ]
        );
        assert_eq!(
            named(true, true),
            ["run", "orders", "pinion-teeth", "wheel-teeth"]
        );
        // --open-tab picks a tab by its name's place: a name for every tab.
        for ramp in [false, true] {
            for teeth in [false, true] {
                let layout = RunLayout {
                    backlash: false,
                    teeth,
                    ramp,
                };
                assert_eq!(
                    1 + tabs_after_run(layout).len(),
                    run_tabs(layout).len(),
                    "{layout:?}"
                );
            }
        }
    }
}
