//! Everything tied to rerun's own encodings. Writing: a rerun `.rrd` file
//! being written, shared by the run recorder and the derived products: a
//! recording stream whose sink hands each message to the encoder
//! ([`encoder`], its work on threads of its
//! own), writing into a file this crate owns, so that a write error (a full
//! disk, a lost network share) is caught at once with the operating
//! system's reason, stops the writer, and is returned rather than waited
//! on; and the column helpers the writers build their data with.

use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

use rerun::blueprint::Blueprint;
use rerun::external::arrow::array::{
    Array as _, ArrayRef, FixedSizeListArray, Float32Array, Float64Array, ListArray,
};
use rerun::external::arrow::buffer::OffsetBuffer;
use rerun::external::arrow::datatypes::{DataType, Field};
use rerun::external::re_build_info::CrateVersion;
use rerun::external::re_log_encoding::{EncodeError, EncodingOptions};
use rerun::log::LogMsg;
use rerun::sink::{LogSink, SinkFlushError};
use rerun::Loggable as _;
use rerun::{RecordingStream, Scalars, SerializedComponentColumn, TimeColumn};

mod encoder;
mod guard;

use encoder::{EncoderInput, RrdEncoder};
pub(crate) use guard::{recording_manifest, scan_frames, tensor_at, tensor_column};

/// The rerun SDK version this build writes with.
pub const RERUN_VERSION: &str = "0.36.3";

/// The rerun viewer versions whose `rerun rrd verify` this build's
/// recordings are checked with (CI, `scripts/check-mcap.sh`).
pub const VIEWER_VERSIONS_CHECKED: [&str; 2] = ["0.36.3", "0.46.1"];
use crate::format::RecordError;
use crate::output::WriteBehind;
use crate::schema::{INTERFERENCE, SCALAR_TRACES};

/// The stream's sink: hands each message to the encoder, from the stream's
/// own thread. After the first error the encoder drops what it is sent.
struct FileSink {
    input: EncoderInput,
}

impl LogSink for FileSink {
    fn send(&self, msg: LogMsg) {
        self.input.append(msg);
    }

    fn flush_blocking(&self, _timeout: Duration) -> Result<(), SinkFlushError> {
        self.input.flush();
        if self.input.failed() {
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

/// The encoder's first error, if any, taken out of it.
fn first_error(input: &EncoderInput, path: &Path) -> Result<(), RecordError> {
    match input.take_error() {
        Some(e) => Err(encode_error(path, e)),
        None if input.failed() => Err(RecordError::rerun(path, "an earlier write failed")),
        None => Ok(()),
    }
}

/// An `.rrd` being written into a file opened by the caller.
pub struct RrdStream {
    rec: RecordingStream,
    encoder: RrdEncoder<BufWriter<WriteBehind>>,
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
        let threads = std::thread::available_parallelism().map_or(2, |n| n.get().clamp(2, 4));
        let encoder = RrdEncoder::new(
            CrateVersion::LOCAL,
            EncodingOptions::PROTOBUF_COMPRESSED,
            BufWriter::with_capacity(1 << 20, WriteBehind::new(file)),
            threads,
        )
        .map_err(|e| encode_error(path, e))?;
        let rec = rerun::RecordingStreamBuilder::new("gearbounce")
            .recording_name(name)
            .enabled(true)
            .with_default_blueprint(blueprint)
            .buffered()
            .map_err(|e| RecordError::rerun(path, e))?;
        rec.set_sink(Box::new(FileSink {
            input: encoder.input().clone(),
        }));
        rec.set_log_time_enabled(false);
        Ok(RrdStream {
            rec,
            encoder,
            path: path.to_path_buf(),
        })
    }

    /// The stream to log to.
    pub fn rec(&self) -> &RecordingStream {
        &self.rec
    }

    /// The path errors name.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The first write error so far, if any; a writer checks this after
    /// each block so that a full disk stops the run at once.
    pub(crate) fn check(&self) -> Result<(), RecordError> {
        first_error(self.encoder.input(), &self.path)
    }

    /// Sends everything logged, writes the footer with the chunk manifest
    /// and flushes and syncs the file. Only then is the file whole (the
    /// caller renames it).
    pub(crate) fn close(self) -> Result<(), RecordError> {
        let RrdStream { rec, encoder, path } = self;
        let flushed = rec.flush_blocking();
        // The last handle: dropping it sends what is left to the sink and
        // joins the stream's threads.
        drop(rec);
        first_error(encoder.input(), &path)?;
        flushed.map_err(|e| RecordError::rerun(&path, e))?;
        let writer = encoder.finish().map_err(|e| encode_error(&path, e))?;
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
