//! MCAP recordings of a run, decodable by Foxglove and by rerun 0.36: ROS 2
//! message definitions (`ros2msg`) with CDR-encoded messages. zstd chunks,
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

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use mcap::records::{MessageHeader, Metadata};
use mcap::{Attachment, Compression, WriteOptions, Writer};

use super::rrd::RecordingMeta;
use super::trace::{lines_in_contact, TraceRow, SCALAR_TRACES};
use super::{OutputFile, RecordError};
use crate::sim::{Observer, ObserverError, RunInfo, RunSummary, Sample, Termination};

/// Topic of the interference arrays.
pub const INTERFERENCE_TOPIC: &str = "/contact/interference_um";
/// Topic of the line states.
pub const LINE_STATE_TOPIC: &str = "/contact/line_state";
/// Topic of the event log.
pub const EVENTS_TOPIC: &str = "/events/loss_of_contact";
/// Topic of the final summary.
pub const SUMMARY_TOPIC: &str = "/gearbounce/summary";

const SEPARATOR: &str =
    "================================================================================\n";

const LAYOUT: &str = "MultiArrayDimension[] dim\nuint32 data_offset\n";
const DIMENSION: &str = "string label\nuint32 size\nuint32 stride\n";

fn multi_array_schema(element: &str) -> String {
    format!(
        "std_msgs/MultiArrayLayout layout\n{element}[] data\n{SEPARATOR}MSG: std_msgs/MultiArrayLayout\n{LAYOUT}{SEPARATOR}MSG: std_msgs/MultiArrayDimension\n{DIMENSION}"
    )
}

const LOG_SCHEMA: &str = "byte DEBUG=10\nbyte INFO=20\nbyte WARN=30\nbyte ERROR=40\nbyte FATAL=50\nbuiltin_interfaces/Time stamp\nuint8 level\nstring name\nstring msg\nstring file\nstring function\nuint32 line\n================================================================================\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n";

/// A little-endian CDR writer (alignment counted from after the 4-byte
/// encapsulation header).
#[derive(Default)]
pub struct Cdr {
    buf: Vec<u8>,
}

impl Cdr {
    /// Starts a message with the CDR little-endian header.
    pub fn new() -> Cdr {
        Cdr {
            buf: vec![0, 1, 0, 0],
        }
    }
    fn align(&mut self, n: usize) {
        while (self.buf.len() - 4) % n != 0 {
            self.buf.push(0);
        }
    }
    /// A `uint8`.
    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }
    /// A `uint32`.
    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    /// An `int32`.
    pub fn i32(&mut self, v: i32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    /// A `float64`.
    pub fn f64(&mut self, v: f64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    /// A `string`: length with the terminating NUL, bytes, NUL.
    pub fn string(&mut self, s: &str) {
        self.u32(s.len() as u32 + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
    }
    /// A `float64[]`.
    pub fn f64s(&mut self, v: &[f64]) {
        self.u32(v.len() as u32);
        if !v.is_empty() {
            self.align(8);
        }
        for x in v {
            self.buf.extend_from_slice(&x.to_le_bytes());
        }
    }
    /// A `float32[]`.
    pub fn f32s(&mut self, v: &[f32]) {
        self.u32(v.len() as u32);
        for x in v {
            self.buf.extend_from_slice(&x.to_le_bytes());
        }
    }
    /// A `std_msgs/MultiArrayLayout` with the given (label, size) dims.
    pub fn layout(&mut self, dims: &[(&str, u32)]) {
        self.u32(dims.len() as u32);
        let mut stride: u32 = dims.iter().map(|d| d.1).product();
        for (label, size) in dims {
            self.string(label);
            self.u32(*size);
            self.u32(stride);
            stride /= (*size).max(1);
        }
        self.u32(0);
    }
    /// The encoded bytes.
    pub fn bytes(&self) -> &[u8] {
        &self.buf
    }
}

/// A little-endian CDR reader for the messages this module writes.
pub struct CdrReader<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl<'a> CdrReader<'a> {
    /// Reads past the 4-byte header; `None` if it is not little-endian CDR.
    pub fn new(buf: &'a [u8]) -> Option<CdrReader<'a>> {
        (buf.len() >= 4 && buf[1] == 1).then_some(CdrReader { buf, pos: 4 })
    }
    fn align(&mut self, n: usize) {
        while (self.pos - 4) % n != 0 {
            self.pos += 1;
        }
    }
    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        let s = self.buf.get(self.pos..self.pos + n)?;
        self.pos += n;
        Some(s)
    }
    /// A `uint8`.
    pub fn u8(&mut self) -> Option<u8> {
        Some(self.take(1)?[0])
    }
    /// A `uint32`.
    pub fn u32(&mut self) -> Option<u32> {
        self.align(4);
        Some(u32::from_le_bytes(self.take(4)?.try_into().ok()?))
    }
    /// A `string`.
    pub fn string(&mut self) -> Option<String> {
        let n = self.u32()? as usize;
        let s = self.take(n)?;
        Some(String::from_utf8_lossy(&s[..n.saturating_sub(1)]).into_owned())
    }
    /// A `MultiArrayLayout`: the (label, size) dims.
    pub fn layout(&mut self) -> Option<Vec<(String, u32)>> {
        let n = self.u32()?;
        let mut dims = Vec::new();
        for _ in 0..n {
            let label = self.string()?;
            let size = self.u32()?;
            let _stride = self.u32()?;
            dims.push((label, size));
        }
        let _offset = self.u32()?;
        Some(dims)
    }
    /// A `float64[]`.
    pub fn f64s(&mut self) -> Option<Vec<f64>> {
        let n = self.u32()? as usize;
        if n > 0 {
            self.align(8);
        }
        let bytes = self.take(n * 8)?;
        Some(
            bytes
                .chunks_exact(8)
                .map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8])))
                .collect(),
        )
    }
    /// A `float32[]`.
    pub fn f32s(&mut self) -> Option<Vec<f32>> {
        let n = self.u32()? as usize;
        let bytes = self.take(n * 4)?;
        Some(
            bytes
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes(c.try_into().unwrap_or([0; 4])))
                .collect(),
        )
    }
}

struct Channels {
    scalars: [u16; 8],
    interference: u16,
    line_state: u16,
    events: u16,
    summary: u16,
}

/// Writes a run to an MCAP file, renamed into place when finished.
pub struct McapRecorder {
    file: OutputFile,
    writer: Option<Writer<BufWriter<File>>>,
    channels: Channels,
    sequence: u32,
    lines: usize,
    slices: usize,
    line_state: Vec<Option<bool>>,
}

/// The file writer every gearbounce `.mcap` uses: ROS 2 profile, zstd
/// chunks, written to `temp_path` (the final path is `path`, for messages).
pub(crate) fn open_writer(
    temp_path: &Path,
    path: &Path,
) -> Result<Writer<BufWriter<File>>, RecordError> {
    let f = File::create(temp_path).map_err(|source| RecordError::Io {
        path: temp_path.to_path_buf(),
        source,
    })?;
    WriteOptions::new()
        .compression(Some(Compression::Zstd))
        // Messages reach the compressor one at a time, a few hundred bytes
        // each; zstd's worker threads cost more per write than they save
        // (100,000-step run: 1.06 s with two workers, 0.81 s with none,
        // the same file size).
        .compression_threads(0)
        .profile("ros2")
        .library(format!("gearbounce {}", crate::VERSION))
        .create(BufWriter::with_capacity(1 << 20, f))
        .map_err(|x| RecordError::mcap(path, x))
}

/// The ROS 2 message types both the run and the sweep `.mcap` use.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Schema {
    /// `std_msgs/msg/Float64MultiArray`.
    Float64MultiArray,
    /// `std_msgs/msg/Float32MultiArray`.
    Float32MultiArray,
    /// `std_msgs/msg/String`.
    String,
}

/// Registers one of the shared message types; returns its schema id.
pub(crate) fn add_schema(
    w: &mut Writer<BufWriter<File>>,
    path: &Path,
    schema: Schema,
) -> Result<u16, RecordError> {
    let (name, definition) = match schema {
        Schema::Float64MultiArray => (
            "std_msgs/msg/Float64MultiArray",
            multi_array_schema("float64"),
        ),
        Schema::Float32MultiArray => (
            "std_msgs/msg/Float32MultiArray",
            multi_array_schema("float32"),
        ),
        Schema::String => ("std_msgs/msg/String", "string data\n".to_string()),
    };
    w.add_schema(name, "ros2msg", definition.as_bytes())
        .map_err(|x| RecordError::mcap(path, x))
}

/// Stores the design parameters (a `design` metadata record, with the
/// variant and version) and the config (the `config.toml` attachment).
pub(crate) fn write_design(
    w: &mut Writer<BufWriter<File>>,
    path: &Path,
    variant: &str,
    design_values: &[(String, f64)],
    config_toml: &str,
) -> Result<(), RecordError> {
    let mut design = BTreeMap::new();
    design.insert("variant".to_string(), variant.to_string());
    design.insert("gearbounce_version".to_string(), crate::VERSION.to_string());
    for (k, v) in design_values {
        design.insert(k.clone(), format!("{v:?}"));
    }
    w.write_metadata(&Metadata {
        name: "design".to_string(),
        metadata: design,
    })
    .map_err(|x| RecordError::mcap(path, x))?;
    w.attach(&Attachment {
        log_time: 0,
        create_time: 0,
        name: "config.toml".to_string(),
        media_type: "application/toml".to_string(),
        data: std::borrow::Cow::Borrowed(config_toml.as_bytes()),
    })
    .map_err(|x| RecordError::mcap(path, x))
}

/// Writes one message at `time_ns` (its log and publish time), numbered
/// by `sequence`, which it advances.
pub(crate) fn write_message(
    w: &mut Writer<BufWriter<File>>,
    path: &Path,
    sequence: &mut u32,
    channel: u16,
    time_ns: u64,
    data: &[u8],
) -> Result<(), RecordError> {
    *sequence = sequence.wrapping_add(1);
    w.write_to_known_channel(
        &MessageHeader {
            channel_id: channel,
            sequence: *sequence,
            log_time: time_ns,
            publish_time: time_ns,
        },
        data,
    )
    .map_err(|x| RecordError::mcap(path, x))
}

/// Writes the summary section and syncs the file to disk.
pub(crate) fn close_writer(mut w: Writer<BufWriter<File>>, path: &Path) -> Result<(), RecordError> {
    w.finish().map_err(|x| RecordError::mcap(path, x))?;
    let f = w
        .into_inner()
        .into_inner()
        .map_err(|x| RecordError::mcap(path, x.error()))?;
    f.sync_all().map_err(|source| RecordError::Io {
        path: path.to_path_buf(),
        source,
    })
}

impl McapRecorder {
    /// Prepares to write `path`; stores the design in a metadata record and
    /// the config as an attachment.
    pub fn new(
        path: &Path,
        meta: &RecordingMeta,
        lines: usize,
        slices: usize,
    ) -> Result<Self, RecordError> {
        let file = OutputFile::new(path)?;
        let e = |x: mcap::McapError| RecordError::mcap(path, x);
        let mut w = open_writer(file.temp_path(), path)?;
        let f64_schema = add_schema(&mut w, path, Schema::Float64MultiArray)?;
        let f32_schema = add_schema(&mut w, path, Schema::Float32MultiArray)?;
        let log_schema = w
            .add_schema("rcl_interfaces/msg/Log", "ros2msg", LOG_SCHEMA.as_bytes())
            .map_err(e)?;
        let string_schema = add_schema(&mut w, path, Schema::String)?;
        let mut scalars = [0u16; 8];
        for (k, (topic, name, ..)) in SCALAR_TRACES.iter().enumerate() {
            let mut md = BTreeMap::new();
            md.insert("description".to_string(), name.to_string());
            scalars[k] = w.add_channel(f64_schema, topic, "cdr", &md).map_err(e)?;
        }
        let none = BTreeMap::new();
        let channels = Channels {
            scalars,
            interference: w
                .add_channel(f32_schema, INTERFERENCE_TOPIC, "cdr", &none)
                .map_err(e)?,
            line_state: w
                .add_channel(f64_schema, LINE_STATE_TOPIC, "cdr", &none)
                .map_err(e)?,
            events: w
                .add_channel(log_schema, EVENTS_TOPIC, "cdr", &none)
                .map_err(e)?,
            summary: w
                .add_channel(string_schema, SUMMARY_TOPIC, "cdr", &none)
                .map_err(e)?,
        };
        write_design(
            &mut w,
            path,
            &meta.variant,
            &meta.design_values,
            &meta.config_toml,
        )?;
        Ok(McapRecorder {
            file,
            writer: Some(w),
            channels,
            sequence: 0,
            lines,
            slices,
            line_state: vec![None; lines],
        })
    }

    /// Where the file went, once finished.
    pub fn written_path(&self) -> Option<&Path> {
        self.file.written_path()
    }

    fn put(&mut self, channel: u16, time_ns: u64, data: &[u8]) -> Result<(), RecordError> {
        match self.writer.as_mut() {
            Some(w) => write_message(
                w,
                self.file.path(),
                &mut self.sequence,
                channel,
                time_ns,
                data,
            ),
            None => Ok(()),
        }
    }

    fn log(&mut self, time_s: f64, level: u8, text: &str) -> Result<(), RecordError> {
        let ns = (time_s * 1e9).round() as u64;
        let mut c = Cdr::new();
        c.i32((ns / 1_000_000_000) as i32);
        c.u32((ns % 1_000_000_000) as u32);
        c.u8(level);
        c.string("gearbounce");
        c.string(text);
        c.string("");
        c.string("");
        c.u32(0);
        self.put(self.channels.events, ns, c.bytes())
    }
}

impl Observer for McapRecorder {
    fn wants_interference(&self) -> bool {
        true
    }

    fn begin(&mut self, _info: &RunInfo) -> Result<(), ObserverError> {
        Ok(())
    }

    fn sample(&mut self, s: &Sample<'_>) -> Result<(), ObserverError> {
        let ns = (s.time_s * 1e9).round() as u64;
        let values = TraceRow::from_sample(s).scalars_in_trace_units();
        for (k, v) in values.into_iter().enumerate() {
            let mut c = Cdr::new();
            c.layout(&[]);
            c.f64s(&[v]);
            self.put(self.channels.scalars[k], ns, c.bytes())?;
        }
        if let Some(delta) = s.interference_m {
            let um: Vec<f32> = super::trace::interference_um(delta).collect();
            let mut c = Cdr::new();
            c.layout(&[("line", self.lines as u32), ("slice", self.slices as u32)]);
            c.f32s(&um);
            self.put(self.channels.interference, ns, c.bytes())?;
            let states: Vec<bool> = lines_in_contact(delta, self.slices).collect();
            if states
                .iter()
                .zip(&self.line_state)
                .any(|(a, b)| Some(*a) != *b)
            {
                self.line_state = states.iter().map(|&b| Some(b)).collect();
                let mut c = Cdr::new();
                c.layout(&[("line", self.lines as u32)]);
                c.f64s(
                    &states
                        .iter()
                        .map(|&b| if b { 1.0 } else { 0.0 })
                        .collect::<Vec<_>>(),
                );
                self.put(self.channels.line_state, ns, c.bytes())?;
            }
        }
        Ok(())
    }

    fn finish(&mut self, t: Termination, summary: &RunSummary) -> Result<(), ObserverError> {
        let p = self.file.path().to_path_buf();
        // Events in time order: loss (WARN), return (INFO).
        for entry in super::events::event_log(summary) {
            self.log(
                entry.time_s,
                if entry.is_loss { 30 } else { 20 },
                &entry.text,
            )?;
        }
        let json = serde_json::json!({
            "kind": "run",
            "status": t.as_str(),
            "gearbounce_version": crate::VERSION,
            "summary": summary,
        });
        let mut c = Cdr::new();
        c.string(&json.to_string());
        let end_ns = (summary.steps as f64 * summary.time_step_s * 1e9).round() as u64;
        self.put(self.channels.summary, end_ns, c.bytes())?;
        if let Some(w) = self.writer.take() {
            close_writer(w, &p)?;
        }
        // A failed run keeps what it computed, under a name that says so.
        self.file
            .finish(matches!(t, Termination::Diverged { .. }))?;
        Ok(())
    }
}
