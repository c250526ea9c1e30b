//! MCAP recordings of a run, decodable by Foxglove and by rerun: ROS 2
//! message definitions (`ros2msg`) with CDR-encoded messages, zstd chunks,
//! message indexes and a summary section; log time is simulation time in
//! nanoseconds. The design parameters go into a metadata record, the config
//! text into an attachment. Channels:
//!
//! | topic | schema | content |
//! |---|---|---|
//! | the eight scalar entities of the `.rrd` (`/mesh/contact_force_n`, …) | `std_msgs/msg/Float64MultiArray` | one value per step, unit in the topic name |
//! | `/contact/interference_um` | `std_msgs/msg/Float32MultiArray` | lines × slices per step (µm, negative is a gap), dims `line`, `slice` |
//! | `/contact/line_state` | `std_msgs/msg/Float64MultiArray` | 1 in contact / 0 apart per line, at each change |
//! | `/events/loss_of_contact` | `rcl_interfaces/msg/Log` | WARN when contact is lost, INFO when it returns |
//! | `/gearbounce/summary` | `std_msgs/msg/String` | the summary figures and events as JSON, at the end |
//! | `/teeth/pinion`, `/teeth/wheel` | `std_msgs/msg/Float64MultiArray` | with numbered teeth, at the end: tooth × figure (`impacts`, `peak_force_n`, `time_apart_s`, `peak_load_n`, `back_impacts`, `back_peak_force_n`, `release_peak_force_n`) |
//! | `/shaft/spectrum` | `std_msgs/msg/Float64MultiArray` | with numbered teeth, at the end: `frequency_hz`, `contact_force_n`, `bearing_force_n` × bin |
//! | `/shaft/revolution/pinion`, `/shaft/revolution/wheel` | `std_msgs/msg/Float64MultiArray` | with numbered teeth, at the end: `angle_deg`, `contact_force_n`, `bearing_force_n` × bin, averaged over the revolutions |
//! | `/orders/<signal>/order_map`, `/orders/<signal>/waterfall` | `std_msgs/msg/Float64MultiArray` | on a run-up, at the end: window × order and window × frequency amplitudes of the contact force, pinion bearing force and pitch-point interference (the axes and the order tracks are in the summary) |
//!
//! The messages are encoded, indexed and compressed on a thread of the
//! recorder's own: the run hands it blocks of instants and carries on, so a
//! run writing both an `.rrd` and an `.mcap` uses both cores.

use std::fs::File;
use std::path::{Path, PathBuf};

use super::writer::{self, BlockWriter, WriterThread};
use super::{RecordError, RecordingMeta};
use crate::format::cdr::Cdr;
use crate::format::mcap::{McapFile, Schema};
use crate::model::ContactModel;
use crate::schema::trace::{interference_um, lines_in_contact};
use crate::schema::{
    key, order_array_topic, TraceRow, BACK_FORCE, BACK_INTERFERENCE, EVENTS, FLANK,
    FLANK_QUANTITIES, INTERFERENCE, LINE_STATE, ORDER_ARRAYS, SCALAR_TRACES, SHAFT, SUMMARY_TOPIC,
    TEETH, TOOTH_FIGURES,
};
use crate::sim::orders::RUNUP_SIGNALS;
use crate::sim::{Observer, ObserverError, RunInfo, RunSummary, Sample, Termination};

/// An array written at the end of a run: its channel, its dimensions
/// (label, size) and its values.
type Array = (u16, Vec<(&'static str, u32)>, Vec<f64>);

/// Instants per block handed to the writer thread.
const BLOCK: usize = 4096;

/// The channel ids of a run's topics.
struct Channels {
    scalars: [u16; 8],
    interference: u16,
    line_state: u16,
    events: u16,
    summary: u16,
    /// The back-flank force and interference, for a design with backlash.
    back: Option<(u16, u16)>,
    /// The per-tooth tables, the spectrum and the revolution averages, for
    /// a design that numbers its teeth: pinion, wheel, spectrum, pinion
    /// revolution, wheel revolution.
    teeth: Option<[u16; 5]>,
}

/// Instants waiting to be written.
#[derive(Default)]
struct Block {
    /// Log time of each instant (ns).
    times_ns: Vec<u64>,
    /// The scalar traces of each instant, in trace units.
    scalars: Vec<[f64; 8]>,
    /// Interference of every instant (µm, lines × slices each), as the
    /// little-endian `float32` bytes the messages carry.
    interference_um: Vec<u8>,
    /// Instants (index in this block) where a line's contact state
    /// changed, with every line's state there.
    line_states: Vec<(usize, Vec<bool>)>,
    /// Back-flank force of each instant (N), with backlash.
    back_force_n: Vec<f64>,
    /// Back-flank interference of every instant (µm, little-endian
    /// `float32` bytes), with backlash.
    back_interference_um: Vec<u8>,
}

impl writer::Block for Block {
    fn is_empty(&self) -> bool {
        self.times_ns.is_empty()
    }

    fn clear(&mut self) {
        self.times_ns.clear();
        self.scalars.clear();
        self.interference_um.clear();
        self.line_states.clear();
        self.back_force_n.clear();
        self.back_interference_um.clear();
    }
}

/// What the writer thread is handed at the end of the run: the event log
/// and the summary, after which it closes the file.
struct RunEnd {
    /// Events: (time s, level, text).
    events: Vec<(f64, u8, String)>,
    /// Arrays written at the end: (channel, dims (label, size), values
    /// row-major).
    arrays: Vec<Array>,
    /// The summary message (JSON) and its log time (ns).
    summary_json: String,
    end_ns: u64,
}

/// The writer thread's state.
struct Worker {
    file: McapFile,
    channels: Channels,
    lines: usize,
    slices: usize,
    /// One message, reused.
    cdr: Cdr,
    /// A scalar trace's message up to its value, encoded once: the value's
    /// 8 bytes follow.
    scalar_head: Vec<u8>,
    /// An interference message up to its data (the layout and the array
    /// length), encoded once: the `float32` bytes follow.
    interference_head: Vec<u8>,
}

impl Worker {
    fn put(&mut self, channel: u16, time_ns: u64) -> Result<(), RecordError> {
        self.file.write(channel, time_ns, self.cdr.bytes())
    }
}

impl BlockWriter for Worker {
    type Block = Block;
    type Last = RunEnd;

    /// Writes a block's messages in instant order: the scalars, the
    /// interference array, then the line states where they changed. Each
    /// message goes straight into the chunk: its encoded head, then the
    /// value or the array bytes of the block.
    fn write_block(&mut self, b: &Block) -> Result<(), RecordError> {
        let bytes_per = 4 * self.lines * self.slices;
        let mut changes = b.line_states.iter().peekable();
        for (i, (&ns, values)) in b.times_ns.iter().zip(&b.scalars).enumerate() {
            for (&channel, &v) in self.channels.scalars.iter().zip(values) {
                self.file
                    .write_parts(channel, ns, &self.scalar_head, &v.to_le_bytes())?;
            }
            let at = i * bytes_per..(i + 1) * bytes_per;
            if let Some(um) = b.interference_um.get(at.clone()) {
                self.file.write_parts(
                    self.channels.interference,
                    ns,
                    &self.interference_head,
                    um,
                )?;
            }
            if let Some((force_channel, pattern_channel)) = self.channels.back {
                if let (Some(&f), Some(um)) =
                    (b.back_force_n.get(i), b.back_interference_um.get(at))
                {
                    self.file.write_parts(
                        force_channel,
                        ns,
                        &self.scalar_head,
                        &f.to_le_bytes(),
                    )?;
                    self.file
                        .write_parts(pattern_channel, ns, &self.interference_head, um)?;
                }
            }
            if let Some((_, states)) = changes.next_if(|(at, _)| *at == i) {
                let ones: Vec<f64> = states.iter().map(|&s| f64::from(u8::from(s))).collect();
                self.cdr.clear();
                self.cdr.layout(&[("line", self.lines as u32)]);
                self.cdr.f64s(&ones);
                self.put(self.channels.line_state, ns)?;
            }
        }
        Ok(())
    }

    fn finish(
        mut self,
        RunEnd {
            events,
            arrays,
            summary_json,
            end_ns,
        }: RunEnd,
    ) -> Result<(), RecordError> {
        for (time_s, log_level, text) in events {
            let ns = (time_s * 1e9).round() as u64;
            self.cdr.log(ns, log_level, "gearbounce", &text);
            self.put(self.channels.events, ns)?;
        }
        for (channel, dims, values) in arrays {
            self.cdr.clear();
            self.cdr.layout(&dims);
            self.cdr.f64s(&values);
            self.put(channel, end_ns)?;
        }
        self.cdr.clear();
        self.cdr.string(&summary_json);
        self.put(self.channels.summary, end_ns)?;
        self.file.close()
    }
}

/// Writes a run to an MCAP file.
pub struct McapRecorder {
    /// The recording's final path, for messages.
    path: PathBuf,
    writer: WriterThread<Worker>,
    block: Block,
    slices: usize,
    line_state: Vec<Option<bool>>,
    /// The channels of the teeth's arrays, with numbered teeth.
    teeth_channels: Option<[u16; 5]>,
    /// The channels of the order analysis's arrays on a ramp, by topic:
    /// [`RUNUP_SIGNALS`] × [`ORDER_ARRAYS`].
    order_channels: Vec<(String, u16)>,
    /// The channels of the flank pattern's cells (see [`flank_arrays`]).
    flank_channels: Vec<u16>,
}

/// The flank pattern's cells for `channels` (flank-major,
/// [`FLANK_QUANTITIES`] within), each bins × slices.
fn flank_arrays(channels: &[u16], summary: &RunSummary) -> Vec<Array> {
    let Some(p) = &summary.flank_pattern else {
        return Vec::new();
    };
    let dims = vec![("bin", p.bins() as u32), ("slice", p.slices() as u32)];
    let mut cells = vec![&p.drive];
    cells.extend(p.back.as_ref());
    cells
        .into_iter()
        .flat_map(|c| [&c.mean_load_n, &c.peak_load_n, &c.contact_share])
        .zip(channels)
        .map(|(values, &channel)| (channel, dims.clone(), values.clone()))
        .collect()
}

/// An array by topic: its topic, its dimensions (label, size) and values.
pub(crate) type NamedArray<'a> = (String, Vec<(&'static str, u32)>, &'a [f64]);

/// An order analysis's arrays as the `.mcap` carries them, signal-major
/// ([`ORDER_ARRAYS`] within): topic, dimensions, values. The run recorder
/// and a table's product both write these.
pub(crate) fn order_array_layout(a: &crate::sim::orders::OrderAnalysis) -> Vec<NamedArray<'_>> {
    let windows = a.speeds_hz.len() as u32;
    a.signals
        .iter()
        .flat_map(|s| {
            [
                (ORDER_ARRAYS[0], "order", a.orders.len(), &s.order_amplitude),
                (
                    ORDER_ARRAYS[1],
                    "frequency",
                    a.frequencies_hz.len(),
                    &s.frequency_amplitude,
                ),
            ]
            .map(|(array, dim, n, values)| {
                (
                    order_array_topic(&s.name, array),
                    vec![("window", windows), (dim, n as u32)],
                    values.as_slice(),
                )
            })
        })
        .collect()
}

/// The arrays of a run-up's order analysis, each on the channel of its
/// topic in `channels` (an array whose topic has no channel is left out).
fn order_arrays(channels: &[(String, u16)], summary: &RunSummary) -> Vec<Array> {
    let Some(a) = summary.runup.as_ref().and_then(|r| r.orders.as_ref()) else {
        return Vec::new();
    };
    order_array_layout(a)
        .into_iter()
        .filter_map(|(topic, dims, values)| {
            let (_, channel) = channels.iter().find(|(t, _)| *t == topic)?;
            Some((*channel, dims, values.to_vec()))
        })
        .collect()
}

/// The per-tooth tables, the spectrum and the revolution averages of a
/// summary, as arrays for `channels` (see [`Channels::teeth`]).
fn teeth_arrays(channels: [u16; 5], summary: &RunSummary) -> Vec<Array> {
    let mut out = Vec::new();
    if let Some(t) = &summary.teeth {
        for (channel, rows) in [
            (channels[0], &t.per_tooth.pinion),
            (channels[1], &t.per_tooth.wheel),
        ] {
            let values = rows
                .iter()
                .flat_map(|s| {
                    [
                        f64::from(s.impacts),
                        s.peak_force_n,
                        s.time_apart_s,
                        s.peak_load_n,
                        f64::from(s.back_impacts),
                        s.back_peak_force_n,
                        s.release_peak_force_n,
                    ]
                })
                .collect();
            out.push((
                channel,
                vec![
                    ("tooth", rows.len() as u32),
                    ("figure", TOOTH_FIGURES.len() as u32),
                ],
                values,
            ));
        }
    }
    if let Some(s) = &summary.shaft {
        let n = s.frequencies_hz.len() as u32;
        let mut spectrum = s.frequencies_hz.clone();
        spectrum.extend(&s.force_amplitude_n);
        spectrum.extend(&s.bearing_amplitude_n);
        out.push((channels[2], vec![("quantity", 3), ("bin", n)], spectrum));
        for (channel, r) in [
            (channels[3], &s.pinion_revolution),
            (channels[4], &s.wheel_revolution),
        ] {
            let mut v = r.angle_deg.clone();
            v.extend(&r.force_n);
            v.extend(&r.bearing_n);
            out.push((
                channel,
                vec![("quantity", 3), ("bin", r.angle_deg.len() as u32)],
                v,
            ));
        }
    }
    out
}

impl McapRecorder {
    /// Starts writing `file` (its final name is `path`, for messages): the
    /// schemas, channels, the design in a metadata record and the config as
    /// an attachment; then starts the writer thread.
    pub fn new(
        file: File,
        path: &Path,
        meta: &RecordingMeta,
        contact: &ContactModel,
    ) -> Result<Self, RecordError> {
        let (lines, slices) = (contact.lines(), contact.slices());
        let mut w = McapFile::open(file, path)?;
        let f64_schema = w.add_schema(Schema::Float64MultiArray)?;
        let f32_schema = w.add_schema(Schema::Float32MultiArray)?;
        let log_schema = w.add_schema(Schema::Log)?;
        let string_schema = w.add_schema(Schema::String)?;
        let mut scalars = [0u16; 8];
        for (k, trace) in SCALAR_TRACES.iter().enumerate() {
            scalars[k] = w.add_channel(f64_schema, trace.path, Some(trace.label))?;
        }
        let channels = Channels {
            scalars,
            interference: w.add_channel(f32_schema, INTERFERENCE, None)?,
            line_state: w.add_channel(f64_schema, LINE_STATE, None)?,
            events: w.add_channel(log_schema, EVENTS, None)?,
            summary: w.add_channel(string_schema, SUMMARY_TOPIC, None)?,
            back: match contact.backlash_m() {
                Some(_) => Some((
                    w.add_channel(f64_schema, BACK_FORCE.path, Some(BACK_FORCE.label))?,
                    w.add_channel(f32_schema, BACK_INTERFERENCE, None)?,
                )),
                None => None,
            },
            teeth: match meta.teeth {
                Some(_) => Some([
                    w.add_channel(f64_schema, &format!("{TEETH}/pinion"), None)?,
                    w.add_channel(f64_schema, &format!("{TEETH}/wheel"), None)?,
                    w.add_channel(f64_schema, &format!("{SHAFT}/spectrum"), None)?,
                    w.add_channel(f64_schema, &format!("{SHAFT}/revolution/pinion"), None)?,
                    w.add_channel(f64_schema, &format!("{SHAFT}/revolution/wheel"), None)?,
                ]),
                None => None,
            },
        };
        let mut order_channels = Vec::new();
        if meta.ramp {
            for signal in RUNUP_SIGNALS {
                for array in ORDER_ARRAYS {
                    let topic = order_array_topic(signal, array);
                    let channel = w.add_channel(f64_schema, &topic, None)?;
                    order_channels.push((topic, channel));
                }
            }
        }
        // The flank pattern's cells: drive flank, then back flank with
        // backlash, [`FLANK_QUANTITIES`] within.
        let mut flank_channels = Vec::new();
        let flanks: &[&str] = if contact.backlash_m().is_some() {
            &["drive", "back"]
        } else {
            &["drive"]
        };
        for flank in flanks {
            for q in FLANK_QUANTITIES {
                flank_channels.push(w.add_channel(
                    f64_schema,
                    &format!("{FLANK}/{flank}/{q}"),
                    None,
                )?);
            }
        }
        w.write_design(&meta.variant, &meta.design_values, &meta.config_toml)?;
        let mut one = Cdr::new();
        one.layout(&[]);
        one.f64s(&[0.0]);
        let scalar_head = one.bytes()[..one.len() - 8].to_vec();
        let mut interference = Cdr::new();
        interference.layout(&[("line", lines as u32), ("slice", slices as u32)]);
        // A `float32[]` is its length, then its values.
        interference.u32((lines * slices) as u32);
        let interference_head = interference.bytes().to_vec();
        let teeth_channels = channels.teeth;
        let worker = Worker {
            file: w,
            channels,
            lines,
            slices,
            cdr: Cdr::new(),
            scalar_head,
            interference_head,
        };
        Ok(McapRecorder {
            path: path.to_path_buf(),
            writer: WriterThread::start("mcap-writer", "MCAP", path, worker)?,
            block: Block::default(),
            slices,
            line_state: vec![None; lines],
            teeth_channels,
            order_channels,
            flank_channels,
        })
    }
}

impl Observer for McapRecorder {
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
        !self.order_channels.is_empty()
    }

    fn begin(&mut self, info: &RunInfo) -> Result<(), ObserverError> {
        let per = info.slices * info.contact_lines;
        self.block.times_ns.reserve(BLOCK);
        self.block.scalars.reserve(BLOCK);
        self.block.interference_um.reserve(4 * BLOCK * per);
        Ok(())
    }

    fn sample(&mut self, s: &Sample<'_>) -> Result<(), ObserverError> {
        let b = &mut self.block;
        let i = b.times_ns.len();
        b.times_ns.push((s.time_s * 1e9).round() as u64);
        b.scalars
            .push(TraceRow::from_sample(s).scalars_in_trace_units());
        if let Some(delta) = s.interference_m {
            b.interference_um
                .extend(interference_um(delta).flat_map(f32::to_le_bytes));
            let mut changed = false;
            for (state, touching) in self
                .line_state
                .iter_mut()
                .zip(lines_in_contact(delta, self.slices))
            {
                if *state != Some(touching) {
                    *state = Some(touching);
                    changed = true;
                }
            }
            if changed {
                let states = self.line_state.iter().map(|s| *s == Some(true)).collect();
                b.line_states.push((i, states));
            }
        }
        if let Some(back) = s.back_interference_m {
            b.back_force_n.push(s.back_contact.force_n);
            b.back_interference_um
                .extend(interference_um(back).flat_map(f32::to_le_bytes));
        }
        if self.block.times_ns.len() >= BLOCK {
            self.writer.hand_block(&mut self.block)?;
        }
        Ok(())
    }

    fn end(&mut self, t: Termination, summary: &RunSummary) -> Result<(), ObserverError> {
        if self.writer.ended() {
            return Ok(());
        }
        self.writer.hand_block(&mut self.block)?;
        // Events in time order: loss (WARN), return (INFO).
        let events = crate::schema::events::event_log(summary)
            .into_iter()
            .map(|entry| {
                (
                    entry.time_s,
                    crate::format::cdr::ros_level(entry.kind),
                    entry.text,
                )
            })
            .collect();
        let mut json = serde_json::Map::new();
        json.insert(key::KIND.into(), "run".into());
        json.insert(key::STATUS.into(), t.as_str().into());
        json.insert(key::GEARBOUNCE_VERSION.into(), crate::VERSION.into());
        json.insert(
            "summary".into(),
            serde_json::to_value(summary).map_err(|x| RecordError::io(&self.path, x.into()))?,
        );
        let summary_json = serde_json::Value::Object(json).to_string();
        let end_ns = (summary.steps as f64 * summary.time_step_s * 1e9).round() as u64;
        let mut arrays = match self.teeth_channels {
            Some(channels) => teeth_arrays(channels, summary),
            None => Vec::new(),
        };
        arrays.extend(order_arrays(&self.order_channels, summary));
        arrays.extend(flank_arrays(&self.flank_channels, summary));
        self.writer.end(RunEnd {
            events,
            arrays,
            summary_json,
            end_ns,
        })?;
        Ok(())
    }

    fn finish(&mut self, t: Termination, summary: &RunSummary) -> Result<(), ObserverError> {
        self.end(t, summary)?;
        Ok(self.writer.join()?)
    }
}
