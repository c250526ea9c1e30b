//! Everything tied to rerun's own encodings, the one module to revisit
//! when rerun is upgraded.
//!
//! Writing: a rerun `.rrd` file being written, shared by the run recorder
//! and the derived products. Its recording stream hands each message to a
//! sink of ours that owns rerun's own `Encoder` (its framing, its
//! manifests, its footer) writing into a file this crate owns, so that a
//! write error (a full disk, a lost network share) is caught at once with
//! the operating system's reason, stops the writer, and is returned rather
//! than logged; and the Arrow columns and layouts the writers build.
//!
//! Reading (`guard`): the half-float tensors read back, the chunk
//! manifest of a finished file's footer, and the checks of a file's framing
//! that keep a damaged file from rerun's decoder, which allocates what the
//! file claims before reading it.

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};
use std::time::Duration;

use arrow::array::{
    Array as _, ArrayRef, FixedSizeListArray, Float32Array, Float64Array, ListArray,
};
use arrow::buffer::OffsetBuffer;
use arrow::datatypes::{DataType, Field};
use rerun::blueprint::Blueprint;
use rerun::external::re_build_info::CrateVersion;
use rerun::external::re_log_encoding::{EncodeError, Encoder, EncodingOptions};
use rerun::log::LogMsg;
use rerun::sink::{LogSink, SinkFlushError};
use rerun::Loggable as _;
use rerun::{RecordingStream, Scalars, SerializedComponentColumn, TimeColumn};

mod guard;
pub mod map;
pub mod plot;
pub mod read;

/// rerun's own Arrow, which the writers build their columns with.
pub(crate) use rerun::external::arrow;
/// The folded or open state of a viewer panel.
pub(crate) use rerun::external::re_sdk_types::blueprint::components::PanelState;
/// The value buffer of a tensor.
pub(crate) use rerun::external::re_sdk_types::datatypes::TensorBuffer;

pub(crate) use guard::{recording_manifest, scan_frames, tensor_at, tensor_column, tensor_f64_at};

use crate::format::RecordError;
use crate::output::WriteBehind;
use crate::schema::{INTERFERENCE, SCALAR_TRACES};

/// The rerun SDK version this build writes with.
pub const RERUN_VERSION: &str = "0.36.3";

/// The rerun viewer versions whose `rerun rrd verify` this build's
/// recordings are checked with (CI, `scripts/check-mcap.sh`).
pub const VIEWER_VERSIONS_CHECKED: [&str; 2] = ["0.36.3", "0.46.1"];

/// What the sink writes with: rerun's encoder into the file, and the first
/// error, after which nothing more is written.
struct SinkState {
    encoder: Option<Encoder<BufWriter<WriteBehind>>>,
    /// Set at the first error and never cleared.
    failed: bool,
    /// The first error, until it is reported.
    error: Option<EncodeError>,
}

impl SinkState {
    /// Keeps the first error and stops the writing.
    fn fail(&mut self, e: EncodeError) {
        if !self.failed {
            self.failed = true;
            self.error = Some(e);
        }
    }
}

/// The sink's state, shared between the sink (which the recording stream
/// owns) and the [`RrdStream`] that closes the file.
#[derive(Clone)]
struct Shared(Arc<Mutex<SinkState>>);

impl Shared {
    /// The state, whatever a panicking thread left in it.
    fn lock(&self) -> MutexGuard<'_, SinkState> {
        self.0.lock().unwrap_or_else(PoisonError::into_inner)
    }
}

/// The stream's sink: encodes each message into the file with rerun's own
/// encoder, on the stream's thread. After the first error it drops what it
/// is sent.
struct FileSink {
    state: Shared,
}

impl LogSink for FileSink {
    fn send(&self, msg: LogMsg) {
        let mut state = self.state.lock();
        if state.failed {
            return;
        }
        if let Some(e) = state
            .encoder
            .as_mut()
            .and_then(|enc| enc.append(&msg).err())
        {
            state.fail(e);
        }
    }

    fn flush_blocking(&self, _timeout: Duration) -> Result<(), SinkFlushError> {
        let mut state = self.state.lock();
        if !state.failed {
            if let Some(e) = state
                .encoder
                .as_mut()
                .and_then(|enc| enc.flush_blocking().err())
            {
                state.fail(e);
            }
        }
        if state.failed {
            Err(SinkFlushError::failed("an earlier write failed"))
        } else {
            Ok(())
        }
    }
}

/// A rerun error while writing `path`; a failed write keeps its OS error.
fn encode_error(path: &Path, e: EncodeError) -> RecordError {
    match e {
        EncodeError::Write(cause) => RecordError::Io {
            path: path.to_path_buf(),
            cause,
        },
        other => RecordError::rerun(path, other),
    }
}

/// An `.rrd` being written into a file opened by the caller.
pub struct RrdStream {
    rec: RecordingStream,
    state: Shared,
    path: PathBuf,
}

impl RrdStream {
    /// Starts writing `file` (errors name `path`), with its recording name
    /// and default layout; wall-clock log time is off, so the same inputs
    /// give the same data.
    pub(crate) fn open(
        file: File,
        path: &Path,
        name: String,
        blueprint: Blueprint,
    ) -> Result<RrdStream, RecordError> {
        let encoder = Encoder::new_eager(
            CrateVersion::LOCAL,
            EncodingOptions::PROTOBUF_COMPRESSED,
            BufWriter::with_capacity(1 << 20, WriteBehind::new(file)),
        )
        .map_err(|e| encode_error(path, e))?;
        let state = Shared(Arc::new(Mutex::new(SinkState {
            encoder: Some(encoder),
            failed: false,
            error: None,
        })));
        let rec = rerun::RecordingStreamBuilder::new("gearbounce")
            .recording_name(name)
            .enabled(true)
            .with_default_blueprint(blueprint)
            .buffered()
            .map_err(|e| RecordError::rerun(path, e))?;
        rec.set_sink(Box::new(FileSink {
            state: state.clone(),
        }));
        rec.set_log_time_enabled(false);
        Ok(RrdStream {
            rec,
            state,
            path: path.to_path_buf(),
        })
    }

    /// The stream to log to.
    pub(crate) fn rec(&self) -> &RecordingStream {
        &self.rec
    }

    /// The path errors name.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The first write error so far, if any; a writer checks this after
    /// each block so that a full disk stops the run at once.
    pub(crate) fn check(&self) -> Result<(), RecordError> {
        // Taken out to be reported once; `failed` keeps the sink stopped.
        let first = self.state.lock().error.take();
        first.map_or(Ok(()), |e| Err(encode_error(&self.path, e)))
    }

    /// Sends everything logged, writes the footer with the chunk manifest
    /// and flushes and syncs the file. Only then is the file whole (the
    /// caller renames it).
    pub(crate) fn close(self) -> Result<(), RecordError> {
        let RrdStream { rec, state, path } = self;
        let flushed = rec.flush_blocking();
        // The last handle: dropping it sends what is left to the sink and
        // joins the stream's threads.
        drop(rec);
        let (encoder, failed, error) = {
            let mut s = state.lock();
            (s.encoder.take(), s.failed, s.error.take())
        };
        if failed {
            return Err(match error {
                Some(e) => encode_error(&path, e),
                None => RecordError::rerun(&path, "an earlier write failed"),
            });
        }
        flushed.map_err(|e| RecordError::rerun(&path, e))?;
        let Some(mut encoder) = encoder else {
            return Err(RecordError::rerun(&path, "the file was closed twice"));
        };
        encoder.finish().map_err(|e| encode_error(&path, e))?;
        let writer = encoder.into_inner().map_err(|e| encode_error(&path, e))?;
        let file = writer
            .into_inner()
            .map_err(|e| RecordError::Io {
                path: path.clone(),
                cause: e.into_error(),
            })?
            .into_file();
        // Synced here, on the writer's thread, while other writers may
        // still be working: the commit's own sync then finds nothing left.
        file.sync_all()
            .map_err(|cause| RecordError::Io { path, cause })?;
        Ok(())
    }
}

/// A layout with the viewer's side panels folded away, so that the views
/// have the window (the panels open again with one click).
pub(crate) fn collapsed_panels(blueprint: Blueprint) -> Blueprint {
    use rerun::blueprint::{BlueprintPanel, SelectionPanel, TimePanel};
    blueprint
        .with_blueprint_panel(BlueprintPanel::new().with_state(PanelState::Collapsed))
        .with_selection_panel(SelectionPanel::new().with_state(PanelState::Collapsed))
        .with_time_panel(TimePanel::new().with_state(PanelState::Collapsed))
}

/// Text at `positions` in a 2D picture (pixels) and nothing else: points
/// too small to see, carrying `labels` in `colours` (one for all, or one
/// each), which the viewer writes below each point.
pub(crate) fn text_at(
    positions: impl IntoIterator<Item = [f32; 2]>,
    labels: impl IntoIterator<Item = String>,
    colours: impl IntoIterator<Item = rerun::Color>,
) -> rerun::Points2D {
    rerun::Points2D::new(positions)
        .with_labels(labels)
        .with_radii([0.1])
        .with_colors(colours)
        .with_show_labels(true)
}

/// A component column: `values` cut into one batch per instant by
/// `offsets` (shared between columns of the same shape).
pub(crate) fn list_column(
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
pub(crate) fn vec2_array(xy: Vec<f32>) -> Result<ArrayRef, String> {
    let DataType::FixedSizeList(item, 2) = rerun::datatypes::Vec2D::arrow_datatype() else {
        return Err("Vec2D is not a pair".into());
    };
    let a = FixedSizeListArray::try_new(item, 2, Arc::new(Float32Array::from(xy)), None)
        .map_err(|e| e.to_string())?;
    Ok(Arc::new(a))
}

/// The `step` and `sim_time` time columns of a block of instants.
pub(crate) fn time_columns(steps: &[i64], times_s: &[f64]) -> [TimeColumn; 2] {
    [
        TimeColumn::new_sequence("step", steps.iter().copied()),
        TimeColumn::new_duration_secs("sim_time", times_s.iter().copied()),
    ]
}

/// Sends one block of instants: the eight scalar traces (trace units, in
/// [`SCALAR_TRACES`] order) and, when given with its (lines, slices) shape,
/// the interference of every instant (µm, line-major), under `prefix` (empty
/// for a run, `/detail/...` for a sweep point) on the `step` and `sim_time`
/// timelines. The time columns and the offsets are built once and shared
/// by every entity's chunk.
pub(crate) fn send_traces(
    stream: &RrdStream,
    prefix: &str,
    steps: &[i64],
    times_s: &[f64],
    scalars: &[Vec<f64>; 8],
    interference_um: Option<(usize, usize, Vec<f32>)>,
) -> Result<(), RecordError> {
    let (rec, path) = (stream.rec(), stream.path());
    let n = steps.len();
    let times = time_columns(steps, times_s);
    let unit_offsets = OffsetBuffer::<i32>::from_lengths(std::iter::repeat_n(1, n));
    for (k, trace) in SCALAR_TRACES.iter().enumerate() {
        let values = Arc::new(Float64Array::from(scalars[k].clone()));
        let column = list_column(values, &unit_offsets, Scalars::descriptor_scalars())
            .map_err(|x| RecordError::rerun(path, x))?;
        rec.send_columns(format!("{prefix}{}", trace.path), times.clone(), [column])
            .map_err(|x| RecordError::rerun(path, x))?;
    }
    if let Some((lines, slices, values)) = interference_um {
        if lines * slices > 0 && values.len() == n * lines * slices {
            let column =
                tensor_column(lines, slices, values, n).map_err(|x| RecordError::rerun(path, x))?;
            rec.send_columns(format!("{prefix}{INTERFERENCE}"), times, [column])
                .map_err(|x| RecordError::rerun(path, x))?;
        }
    }
    Ok(())
}
