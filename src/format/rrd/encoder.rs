//! The `.rrd` encoding of every gearbounce recording, with the costly part
//! of each message spread over threads.
//!
//! The layout is rerun 0.36's own, built from its public encoding types: the
//! stream header, one framed message per log message, then an `End` message
//! carrying the footer (one chunk manifest per store: where each chunk lies,
//! its size before compression, its entity, time ranges and components) and
//! the stream footer that points at it. What rerun's `Encoder` does one
//! message after another on the recording stream's thread, turning each
//! chunk into Arrow IPC and compressing it with LZ4, is done here by a pool
//! of threads; one writer thread puts the results in the file in the order
//! the messages came and builds the manifests. In a run recording that
//! work was the longest stage: the stream's thread was busy from start to
//! end while the other core waited. The messages are byte for byte those
//! rerun's encoder writes, and the footer holds the same manifests (rerun
//! itself lists a manifest schema's fields in hash-map order, so two
//! encoders' footers differ in that order only); the unit tests below check
//! both, and every rerun reader and `rerun rrd verify` read the files as
//! before.

use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

use prost::Message as _;
use rerun::external::re_build_info::CrateVersion;
use rerun::external::re_log_encoding::{
    Compression, Encodable as _, EncodeError, EncodingOptions, MessageHeader, MessageKind,
    RrdManifestBuilder, StreamFooter, StreamHeader, ToTransport as _, RRD_FOURCC,
};
use rerun::external::re_log_types::{LogMsg, StoreId};

use crate::format::pool::{Pool, Ticket};

/// Messages queued for encoding, and encoded messages waiting for the
/// writer: enough to keep the pool busy while the writer waits on the
/// oldest, few enough to bound the memory (a message is one chunk, at most
/// a few MB).
const IN_FLIGHT: usize = 8;

/// One message, encoded by a pool thread.
struct Encoded {
    /// The framed message (header and payload), as it goes in the file.
    bytes: Vec<u8>,
    /// Its payload's size before compression (bytes), for the manifest.
    uncompressed_len: u64,
    /// A data chunk's store and batch, for that store's manifest.
    chunk: Option<(StoreId, re_sorbet::ChunkBatch)>,
}

/// The encoding threads.
type Encoders = Pool<LogMsg, Result<Encoded, EncodeError>>;

/// What the writer thread is handed, in file order.
enum Piece {
    /// A message being encoded; its bytes come through the ticket.
    Message(Ticket<Result<Encoded, EncodeError>>),
    /// Flush everything before this and answer.
    Flush(SyncSender<()>),
    /// Write the footer, flush, and hand the output back.
    Finish,
}

/// The first error, shared by the writer and whoever checks.
#[derive(Default)]
struct Failure {
    /// Set at the first error and never cleared: from then on nothing more
    /// is written.
    failed: AtomicBool,
    /// The first error, until someone takes it to report it.
    error: Mutex<Option<EncodeError>>,
}

impl Failure {
    /// The slot of the first error, whatever a panicking thread left in it.
    fn error(&self) -> std::sync::MutexGuard<'_, Option<EncodeError>> {
        self.error
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner)
    }

    fn set(&self, e: EncodeError) {
        if !self.failed.swap(true, Ordering::SeqCst) {
            *self.error() = Some(e);
        }
    }
}

/// The sending side of an encoder: cheap to clone, so that a recording
/// stream's sink and the stream's owner can each hold one.
#[derive(Clone)]
pub(crate) struct EncoderInput {
    encoders: Arc<Encoders>,
    pieces: SyncSender<Piece>,
    failure: Arc<Failure>,
}

impl EncoderInput {
    /// Queues `msg` (blocking while the encoder is [`IN_FLIGHT`] behind).
    /// After an error the message is dropped: the error is reported by
    /// [`Self::take_error`] and by [`RrdEncoder::finish`].
    pub(crate) fn append(&self, msg: LogMsg) {
        if self.failure.failed.load(Ordering::SeqCst) {
            return;
        }
        let queued = self
            .encoders
            .submit(msg)
            .is_some_and(|ticket| self.pieces.send(Piece::Message(ticket)).is_ok());
        if !queued {
            self.failure.set(stopped());
        }
    }

    /// Waits until everything queued so far is written and flushed.
    pub(crate) fn flush(&self) {
        let (ack, acked) = sync_channel(1);
        if self.pieces.send(Piece::Flush(ack)).is_err() || acked.recv().is_err() {
            self.failure.set(stopped());
        }
    }

    /// Whether an error has stopped the encoder.
    pub(crate) fn failed(&self) -> bool {
        self.failure.failed.load(Ordering::SeqCst)
    }

    /// The first error, if it has not been taken yet.
    pub(crate) fn take_error(&self) -> Option<EncodeError> {
        self.failure.error().take()
    }
}

/// The error of an encoder whose threads are gone.
fn stopped() -> EncodeError {
    EncodeError::Write(std::io::Error::other("the .rrd encoder threads stopped"))
}

/// An `.rrd` stream being encoded into `W`.
pub(crate) struct RrdEncoder<W: Write + Send + 'static> {
    input: EncoderInput,
    writer: JoinHandle<Result<W, EncodeError>>,
}

impl<W: Write + Send + 'static> RrdEncoder<W> {
    /// Writes the stream header into `out` and starts `threads` encoding
    /// threads (at least one) and the writer thread.
    pub(crate) fn new(
        version: CrateVersion,
        options: EncodingOptions,
        mut out: W,
        threads: usize,
    ) -> Result<RrdEncoder<W>, EncodeError> {
        let mut header = Vec::new();
        StreamHeader {
            fourcc: RRD_FOURCC,
            version: version.to_bytes(),
            options,
        }
        .to_rrd_bytes(&mut header)?;
        out.write_all(&header)?;
        let failure = Arc::new(Failure::default());
        let compression = options.compression;
        let encoders = Pool::start(
            "rrd-encode",
            threads,
            IN_FLIGHT,
            || (),
            move |(), msg: LogMsg| encode(&msg, compression),
        )?;
        let (pieces, piece_queue) = sync_channel(IN_FLIGHT);
        let writer_failure = failure.clone();
        let start = header.len() as u64;
        let writer = std::thread::Builder::new()
            .name("rrd-write".into())
            .spawn(move || write_pieces(out, start, &piece_queue, &writer_failure))?;
        Ok(RrdEncoder {
            input: EncoderInput {
                encoders: Arc::new(encoders),
                pieces,
                failure,
            },
            writer,
        })
    }

    /// A handle to queue messages with.
    pub(crate) fn input(&self) -> &EncoderInput {
        &self.input
    }

    /// Writes what is queued, the footer and the stream footer, flushes,
    /// and returns the output; or the first error.
    pub(crate) fn finish(self) -> Result<W, EncodeError> {
        let RrdEncoder { input, writer } = self;
        let sent = input.pieces.send(Piece::Finish).is_ok();
        let written = writer.join().unwrap_or_else(|_| {
            Err(EncodeError::Write(std::io::Error::other(
                "the .rrd writer thread panicked",
            )))
        });
        if let Some(e) = input.take_error() {
            return Err(e);
        }
        if !sent {
            return Err(stopped());
        }
        written
    }
}

/// One message as rerun's encoder frames it, with what its manifest needs.
fn encode(msg: &LogMsg, compression: Compression) -> Result<Encoded, EncodeError> {
    let transport = msg.to_transport(compression)?;
    let mut bytes = Vec::new();
    transport.to_rrd_bytes(&mut bytes)?;
    let chunk = match msg {
        LogMsg::ArrowMsg(store_id, arrow) => Some((
            store_id.clone(),
            re_sorbet::ChunkBatch::try_from(&arrow.batch)?,
        )),
        LogMsg::SetStoreInfo(_) | LogMsg::BlueprintActivationCommand(_) => None,
    };
    Ok(Encoded {
        bytes,
        uncompressed_len: transport.byte_size_uncompressed(),
        chunk,
    })
}

/// The writer thread's file and manifests.
struct Writer<W> {
    out: W,
    /// Bytes written so far.
    position: u64,
    /// Each store's manifest, in the order the stores first sent a chunk.
    manifests: Vec<(StoreId, RrdManifestBuilder)>,
}

impl<W: Write> Writer<W> {
    fn put(&mut self, e: Encoded) -> Result<(), EncodeError> {
        let header = MessageHeader::ENCODED_SIZE_BYTES as u64;
        let span = re_span::Span::from_start_len(
            self.position + header,
            (e.bytes.len() as u64).saturating_sub(header),
        );
        self.out.write_all(&e.bytes)?;
        self.position += e.bytes.len() as u64;
        if let Some((store_id, batch)) = e.chunk {
            let at = match self.manifests.iter().position(|(id, _)| *id == store_id) {
                Some(at) => at,
                None => {
                    self.manifests
                        .push((store_id, RrdManifestBuilder::default()));
                    self.manifests.len() - 1
                }
            };
            self.manifests[at]
                .1
                .append(&batch, span, e.uncompressed_len)?;
        }
        Ok(())
    }

    /// The `End` message with the footer, then the stream footer.
    fn finish(mut self) -> Result<W, EncodeError> {
        let mut manifests = Vec::with_capacity(self.manifests.len());
        for (store_id, builder) in self.manifests.drain(..) {
            manifests.push(builder.build(store_id)?.to_transport(())?);
        }
        let footer = re_protos::log_msg::v1alpha1::RrdFooter { manifests };
        let mut bytes = Vec::new();
        MessageHeader {
            kind: MessageKind::End,
            len: footer.encoded_len() as u64,
        }
        .to_rrd_bytes(&mut bytes)?;
        let footer_from = bytes.len();
        footer.to_rrd_bytes(&mut bytes)?;
        let footer_at = self.position + footer_from as u64;
        StreamFooter::from_rrd_footer_bytes(footer_at, &bytes[footer_from..])
            .to_rrd_bytes(&mut bytes)?;
        self.out.write_all(&bytes)?;
        self.out.flush()?;
        Ok(self.out)
    }
}

/// The writer thread: writes the encoded messages in order until told to
/// finish. After an error it only drains what comes, so that no sender
/// blocks.
fn write_pieces<W: Write>(
    out: W,
    start: u64,
    pieces: &Receiver<Piece>,
    failure: &Failure,
) -> Result<W, EncodeError> {
    let mut w = Writer {
        out,
        position: start,
        manifests: Vec::new(),
    };
    while let Ok(piece) = pieces.recv() {
        let failed = failure.failed.load(Ordering::SeqCst);
        match piece {
            Piece::Message(encoded) => {
                let written = match encoded.recv() {
                    Ok(Ok(e)) if !failed => w.put(e),
                    Ok(Ok(_)) => Ok(()),
                    Ok(Err(e)) => Err(e),
                    Err(_) => Err(stopped()),
                };
                if let Err(e) = written {
                    failure.set(e);
                }
            }
            Piece::Flush(ack) => {
                if !failed {
                    if let Err(e) = w.out.flush() {
                        failure.set(e.into());
                    }
                }
                let _ = ack.send(());
            }
            Piece::Finish => {
                if failed {
                    return Err(stopped());
                }
                return w.finish();
            }
        }
    }
    Err(stopped())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rerun::external::re_log_encoding::{Encoder, RawRrdManifest};

    /// The messages of a small recording with two stores: data chunks on
    /// two timelines, and the blueprint rerun sends with them.
    fn messages() -> Vec<LogMsg> {
        let (rec, storage) = rerun::RecordingStreamBuilder::new("encoder-test")
            .with_default_blueprint(rerun::blueprint::Blueprint::auto())
            .memory()
            .expect("memory recording");
        for k in 0..300_i64 {
            rec.set_time_sequence("step", k);
            rec.set_duration_secs("sim_time", k as f64 * 1e-5);
            rec.log("/a", &rerun::Scalars::single(k as f64 * 0.5))
                .expect("log");
            rec.log("/b", &rerun::Scalars::new([1.0, -2.0, k as f64]))
                .expect("log");
        }
        rec.log_static("/c", &rerun::TextDocument::new("static text"))
            .expect("log");
        rec.flush_blocking().expect("flush");
        storage.take()
    }

    /// rerun's encoder's bytes for `msgs`, with or without its footer.
    fn rerun_bytes(msgs: &[&LogMsg], footer: bool) -> Vec<u8> {
        let options = EncodingOptions::PROTOBUF_COMPRESSED;
        let mut e =
            Encoder::new_eager(CrateVersion::LOCAL, options, Vec::new()).expect("rerun encoder");
        if !footer {
            e.do_not_emit_footer();
        }
        for m in msgs {
            e.append(m).expect("append");
        }
        e.finish().expect("finish");
        e.into_inner().expect("bytes")
    }

    /// A manifest's schema as a set: rerun builds it from hash maps, so two
    /// encoders of the same messages list its fields, and each field's
    /// metadata, in either order.
    fn field_set(m: &RawRrdManifest) -> Vec<String> {
        let mut fields: Vec<String> = m
            .sorbet_schema
            .fields()
            .iter()
            .map(|f| {
                let metadata: std::collections::BTreeMap<_, _> = f.metadata().iter().collect();
                format!(
                    "{} {:?} {} {metadata:?}",
                    f.name(),
                    f.data_type(),
                    f.is_nullable()
                )
            })
            .collect();
        fields.sort();
        fields
    }

    #[test]
    fn writes_the_bytes_rerun_writes() {
        let msgs = messages();
        let all: Vec<&LogMsg> = msgs.iter().collect();
        let stores: Vec<&StoreId> = {
            let mut ids: Vec<&StoreId> = Vec::new();
            for m in &msgs {
                if !ids.contains(&m.store_id()) {
                    ids.push(m.store_id());
                }
            }
            ids
        };
        assert_eq!(stores.len(), 2, "a recording and its blueprint");
        let theirs = rerun_bytes(&all, true);
        let their_messages = rerun_bytes(&all, false);
        let ours = RrdEncoder::new(
            CrateVersion::LOCAL,
            EncodingOptions::PROTOBUF_COMPRESSED,
            Vec::new(),
            3,
        )
        .expect("encoder");
        for m in &msgs {
            ours.input().append(m.clone());
        }
        ours.input().flush();
        let ours = ours.finish().expect("finish");
        // The stream header and every message, byte for byte.
        assert!(their_messages.len() > 10_000);
        assert_eq!(ours.len(), theirs.len());
        assert!(
            ours[..their_messages.len()] == their_messages[..],
            "the messages differ from rerun's"
        );
        // The footer: the same manifests, store for store.
        let mine = RawRrdManifest::from_rrd_bytes(&ours).expect("our footer");
        let rerun = RawRrdManifest::from_rrd_bytes(&theirs).expect("rerun's footer");
        assert_eq!(mine.len(), 2);
        assert_eq!(mine.len(), rerun.len());
        for m in &mine {
            let r = rerun
                .iter()
                .find(|r| r.store_id == m.store_id)
                .expect("the same stores");
            assert_eq!(m.data, r.data, "chunk table of {:?}", m.store_id);
            assert_eq!(field_set(m), field_set(r));
            assert!(m.data.num_rows() > 0);
        }
    }

    /// A writer that fails after `left` bytes.
    struct Full {
        left: usize,
    }

    impl Write for Full {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            if buf.len() > self.left {
                return Err(std::io::Error::from_raw_os_error(libc::ENOSPC));
            }
            self.left -= buf.len();
            Ok(buf.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn the_first_write_error_is_kept_and_returned() {
        let msgs = messages();
        let enc = RrdEncoder::new(
            CrateVersion::LOCAL,
            EncodingOptions::PROTOBUF_COMPRESSED,
            Full { left: 2000 },
            2,
        )
        .expect("encoder");
        for m in msgs {
            enc.input().append(m);
        }
        enc.input().flush();
        assert!(enc.input().failed());
        match enc.finish() {
            Err(EncodeError::Write(e)) => assert_eq!(e.raw_os_error(), Some(libc::ENOSPC)),
            Err(other) => panic!("another error: {other}"),
            Ok(_) => panic!("a full disk went unnoticed"),
        }
    }
}
