//! The MCAP writer every gearbounce `.mcap` uses (a run's and the derived
//! products'): the ROS 2 profile, zstd chunks of about 1 MiB with message
//! indexes, a summary section (schemas and channels repeated, statistics,
//! chunk, attachment and metadata indexes, summary offsets) and every CRC
//! the format has. Every record is one of the `mcap` crate's record types
//! (`mcap::records`), under that crate's opcodes, serialised by the
//! encoding the crate itself reads them with; what this file adds is the
//! order of the work.
//!
//! A run writes about nine messages a step, a million for 100,000 steps, of
//! a few dozen bytes each. The `mcap` crate's writer passes each message
//! through several layered writes into a streaming compressor on the
//! caller's thread; this writer puts each chunk's records straight into one
//! buffer, and threads of its own compress the full chunks, one call each,
//! side by side, while a third writes them out in order and the next chunks
//! fill. `benches/mcap_writer.rs` measures the two on the same messages,
//! the same zstd level and the same compressing threads. Its files read
//! back through the `mcap` crate record for record as that crate's own
//! writer's do (the unit test below).

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Cursor, Write};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::thread::JoinHandle;

pub mod read;

use binrw::BinWrite;
use mcap::records::{self, op};

use crate::format::cdr::{self, multi_array_schema};
use crate::format::pool::{Pool, Ticket};
use crate::format::RecordError;
use crate::output::WriteBehind;
use crate::schema::{key, MCAP_CONFIG_ATTACHMENT, MCAP_DESIGN_METADATA};

/// The ROS 2 message types gearbounce's `.mcap` files use.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Schema {
    /// `std_msgs/msg/Float64MultiArray`.
    Float64MultiArray,
    /// `std_msgs/msg/Float32MultiArray`.
    Float32MultiArray,
    /// `std_msgs/msg/String`.
    String,
    /// `rcl_interfaces/msg/Log`.
    Log,
    /// `gearbounce_msgs/msg/SweepPoint`.
    SweepPoint,
}

/// The magic bytes at both ends of an MCAP file.
const MAGIC: &[u8] = mcap::MAGIC;
/// Uncompressed chunk size that starts a new chunk (bytes).
const CHUNK_SIZE: usize = 1 << 20;
/// zstd level −3, one of zstd's fast levels: on a 100,000-step run the
/// file is 36.0 MB against 31.7 MB at the default level 3, and the
/// compression, the largest cost of the file, takes about half the time.
pub const ZSTD_LEVEL: i32 = -3;
/// Chunks queued for compression.
const CHUNKS_IN_FLIGHT: usize = 4;
/// Threads compressing chunks side by side. Compression is most of the
/// file's cost, and with a single thread it is the longest stage of a run
/// that writes both an `.rrd` and an `.mcap`.
pub const COMPRESSORS: usize = 2;
/// The compression the chunks name.
const ZSTD: &str = "zstd";
/// Length of a record's opcode and length fields (bytes).
const RECORD_HEAD: usize = 1 + 8;
/// Length of a message record's header fields: channel, sequence, log and
/// publish time (bytes).
const MESSAGE_HEADER_LEN: usize = 2 + 4 + 8 + 8;

/// A record field that does not fit its width (a length over 4 GiB, a
/// 65,536th channel): refused with what it was, never cast short.
fn too_large(what: &str, value: usize, max: u64) -> std::io::Error {
    std::io::Error::new(
        std::io::ErrorKind::InvalidInput,
        format!("MCAP {what} of {value} does not fit its field (at most {max})"),
    )
}

/// A length as the `u32` the format stores it in.
fn len_u32(what: &str, len: usize) -> std::io::Result<u32> {
    u32::try_from(len).map_err(|_| too_large(what, len, u32::MAX.into()))
}

/// A record body through the `mcap` crate's own encoding of its type.
fn body<T>(value: &T) -> std::io::Result<Vec<u8>>
where
    T: for<'a> BinWrite<Args<'a> = ()>,
{
    let mut out = Cursor::new(Vec::new());
    value
        .write_le(&mut out)
        .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidData, e.to_string()))?;
    Ok(out.into_inner())
}

/// One record: opcode, length, then the body's parts in order.
fn record(out: &mut Vec<u8>, opcode: u8, parts: &[&[u8]]) {
    let len: usize = parts.iter().map(|p| p.len()).sum();
    out.reserve(RECORD_HEAD + len);
    out.push(opcode);
    out.extend_from_slice(&(len as u64).to_le_bytes());
    for p in parts {
        out.extend_from_slice(p);
    }
}

/// A record whose body is one of the `mcap` crate's record types.
fn typed_record<T>(opcode: u8, value: &T) -> std::io::Result<Vec<u8>>
where
    T: for<'a> BinWrite<Args<'a> = ()>,
{
    let b = body(value)?;
    let mut out = Vec::new();
    record(&mut out, opcode, &[&b]);
    Ok(out)
}

/// A full chunk, handed to the writing thread; its records go to a
/// compressing thread, which sends them back compressed through `records`.
struct FullChunk {
    records: Ticket<std::io::Result<Compressed>>,
    start_ns: u64,
    end_ns: u64,
    /// The message index of each channel with messages in the chunk, in
    /// channel order.
    indexes: Vec<records::MessageIndex>,
}

/// A chunk's records, compressed.
struct Compressed {
    /// zstd frame of the records.
    bytes: Vec<u8>,
    /// Length of the records before compression (bytes).
    uncompressed_len: u64,
    /// CRC-32 of the records before compression.
    crc: u32,
}

/// The compressing threads: a chunk's records in, compressed out.
type Compressors = Pool<Vec<u8>, std::io::Result<Compressed>>;

/// Compresses one chunk's records with `compressor`, then returns the
/// emptied buffer through `spare` for a later chunk.
fn compress_chunk(
    compressor: &mut std::io::Result<zstd::bulk::Compressor<'static>>,
    mut records: Vec<u8>,
    spare: &SyncSender<Vec<u8>>,
) -> std::io::Result<Compressed> {
    let result = match compressor.as_mut() {
        Ok(c) => {
            let mut bytes = Vec::with_capacity(zstd::zstd_safe::compress_bound(records.len()));
            c.compress_to_buffer(&records, &mut bytes)
                .map(|_| Compressed {
                    bytes,
                    uncompressed_len: records.len() as u64,
                    crc: crc32fast::hash(&records),
                })
        }
        Err(e) => Err(std::io::Error::new(e.kind(), e.to_string())),
    };
    records.clear();
    let _ = spare.try_send(records);
    result
}

/// What the writing thread is told, in file order.
enum Piece {
    /// Records written as they are, outside any chunk.
    Records(Vec<u8>),
    /// A chunk to write once compressed, with its message indexes.
    Chunk(FullChunk),
}

/// What the writing thread knows when it is done.
struct Written {
    out: BufWriter<WriteBehind>,
    position: u64,
    data_crc: crc32fast::Hasher,
    chunk_indexes: Vec<Vec<u8>>,
    /// The file position of each top-level piece, in the order handed.
    top_level_positions: Vec<u64>,
}

/// Writes one compressed chunk and its message indexes at `w`'s position;
/// returns its chunk index record for the summary.
fn write_chunk(
    w: &mut Written,
    chunk: FullChunk,
    emit: impl Fn(&mut Written, &[u8]) -> std::io::Result<()>,
) -> std::io::Result<Vec<u8>> {
    let Compressed {
        bytes: compressed,
        uncompressed_len,
        crc,
    } = chunk
        .records
        .recv()
        .map_err(|_| std::io::Error::other("a chunk compressing thread stopped"))??;
    let header = body(&records::ChunkHeader {
        message_start_time: chunk.start_ns,
        message_end_time: chunk.end_ns,
        uncompressed_size: uncompressed_len,
        uncompressed_crc: crc,
        compression: ZSTD.to_string(),
        compressed_size: compressed.len() as u64,
    })?;
    let chunk_start = w.position;
    let mut head = Vec::with_capacity(RECORD_HEAD + header.len());
    head.push(op::CHUNK);
    head.extend_from_slice(&((header.len() + compressed.len()) as u64).to_le_bytes());
    head.extend_from_slice(&header);
    emit(w, &head)?;
    emit(w, &compressed)?;
    let chunk_length = w.position - chunk_start;
    // Its message indexes, one record per channel.
    let index_start = w.position;
    let mut offsets = BTreeMap::new();
    for index in &chunk.indexes {
        len_u32("message index", index.records.len() * 16)?;
        offsets.insert(index.channel_id, w.position);
        let rec = typed_record(op::MESSAGE_INDEX, index)?;
        emit(w, &rec)?;
    }
    typed_record(
        op::CHUNK_INDEX,
        &records::ChunkIndex {
            message_start_time: chunk.start_ns,
            message_end_time: chunk.end_ns,
            chunk_start_offset: chunk_start,
            chunk_length,
            message_index_offsets: offsets,
            message_index_length: w.position - index_start,
            compression: ZSTD.to_string(),
            compressed_size: compressed.len() as u64,
            uncompressed_size: uncompressed_len,
        },
    )
}

/// The writing thread: writes pieces in order (each chunk once its
/// compressing thread is done with it), keeping the data section's CRC and
/// the chunk indexes.
fn write_pieces(
    out: BufWriter<WriteBehind>,
    start: &[u8],
    pieces: Receiver<Piece>,
) -> std::io::Result<Written> {
    let mut w = Written {
        out,
        position: 0,
        data_crc: crc32fast::Hasher::new(),
        chunk_indexes: Vec::new(),
        top_level_positions: Vec::new(),
    };
    let emit = |w: &mut Written, bytes: &[u8]| -> std::io::Result<()> {
        w.out.write_all(bytes)?;
        w.data_crc.update(bytes);
        w.position += bytes.len() as u64;
        Ok(())
    };
    // The data section's CRC covers the leading magic too, as readers
    // compute it.
    emit(&mut w, MAGIC)?;
    emit(&mut w, start)?;
    while let Ok(piece) = pieces.recv() {
        match piece {
            Piece::Records(bytes) => {
                w.top_level_positions.push(w.position);
                emit(&mut w, &bytes)?;
            }
            Piece::Chunk(chunk) => {
                let index = write_chunk(&mut w, chunk, emit)?;
                w.chunk_indexes.push(index);
            }
        }
    }
    Ok(w)
}

/// A channel as the summary repeats it.
struct ChannelInfo {
    record: Vec<u8>,
    messages: u64,
}

/// An attachment as its index will name it.
struct AttachmentAt {
    /// Its top-level piece.
    piece: usize,
    /// Its record's length (bytes).
    length: u64,
    name: String,
    media_type: String,
    /// Its data's length (bytes).
    data_size: u64,
}

/// An `.mcap` being written into a file opened by the caller.
pub struct McapFile {
    path: PathBuf,
    sequence: u32,
    /// The chunk being filled: its records, time bounds and indexes.
    chunk: Vec<u8>,
    chunk_bounds: Option<(u64, u64)>,
    /// The chunk's message index, per channel id.
    chunk_indexes: Vec<Vec<records::MessageIndexEntry>>,
    schemas: Vec<Vec<u8>>,
    /// Channels by id (ids are given out from 0 in order).
    channels: Vec<ChannelInfo>,
    attachments: Vec<AttachmentAt>,
    /// (top-level piece, record length, name).
    metadata_indexes: Vec<(usize, u64, String)>,
    /// Top-level pieces handed so far: the writing thread reports where
    /// each went, since compressed chunks come between them.
    pieces_handed: usize,
    message_bounds: Option<(u64, u64)>,
    pieces: Option<SyncSender<Piece>>,
    /// The compressing threads, until the file is closed.
    compressors: Option<Compressors>,
    spare: Receiver<Vec<u8>>,
    writer: Option<JoinHandle<std::io::Result<Written>>>,
}

impl McapFile {
    /// Starts writing `file` (whose final path is `path`, for messages).
    pub(crate) fn open(file: File, path: &Path) -> Result<McapFile, RecordError> {
        McapFile::with_options(file, path, COMPRESSORS, ZSTD_LEVEL)
    }

    /// [`McapFile::open`] with `compressors` threads compressing chunks at
    /// zstd level `level`.
    pub(crate) fn with_options(
        file: File,
        path: &Path,
        compressors: usize,
        level: i32,
    ) -> Result<McapFile, RecordError> {
        let io = |e| RecordError::io(path, e);
        let start = typed_record(
            op::HEADER,
            &records::Header {
                profile: "ros2".to_string(),
                library: format!("gearbounce {}", crate::VERSION),
            },
        )
        .map_err(io)?;
        let (pieces, inbox) = sync_channel(CHUNKS_IN_FLIGHT);
        let (spare_tx, spare) = sync_channel(CHUNKS_IN_FLIGHT + 1);
        let compressors = Pool::start(
            "mcap-zstd",
            compressors.max(1),
            CHUNKS_IN_FLIGHT,
            move || zstd::bulk::Compressor::new(level),
            move |compressor, records| compress_chunk(compressor, records, &spare_tx),
        )
        .map_err(io)?;
        let out = BufWriter::with_capacity(1 << 20, WriteBehind::new(file));
        let writer = std::thread::Builder::new()
            .name("mcap-chunks".into())
            .spawn(move || write_pieces(out, &start, inbox))
            .map_err(io)?;
        Ok(McapFile {
            path: path.to_path_buf(),
            sequence: 0,
            chunk: Vec::with_capacity(CHUNK_SIZE + (1 << 16)),
            chunk_bounds: None,
            chunk_indexes: Vec::new(),
            schemas: Vec::new(),
            channels: Vec::new(),
            attachments: Vec::new(),
            metadata_indexes: Vec::new(),
            pieces_handed: 0,
            message_bounds: None,
            pieces: Some(pieces),
            compressors: Some(compressors),
            spare,
            writer: Some(writer),
        })
    }

    /// The path errors name.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// An error of this file.
    fn io(&self, e: std::io::Error) -> RecordError {
        RecordError::io(&self.path, e)
    }

    /// The writing thread's error once it has stopped (a full disk).
    fn writer_error(&mut self) -> RecordError {
        self.pieces = None;
        match self.writer.take().map(JoinHandle::join) {
            Some(Ok(Err(e))) => RecordError::io(&self.path, e),
            _ => RecordError::io(
                &self.path,
                std::io::Error::other("the MCAP writer thread stopped"),
            ),
        }
    }

    fn hand(&mut self, piece: Piece) -> Result<(), RecordError> {
        let sent = self.pieces.as_ref().is_some_and(|p| p.send(piece).is_ok());
        if sent {
            Ok(())
        } else {
            Err(self.writer_error())
        }
    }

    /// Writes top-level records (outside chunks) in file order; returns
    /// their piece number, which the writing thread's positions map to a
    /// file offset.
    fn top_level(&mut self, bytes: Vec<u8>) -> Result<usize, RecordError> {
        let piece = self.pieces_handed;
        self.pieces_handed += 1;
        self.hand(Piece::Records(bytes))?;
        Ok(piece)
    }

    /// Registers one of the message types; returns its schema id.
    pub(crate) fn add_schema(&mut self, schema: Schema) -> Result<u16, RecordError> {
        let (name, definition) = match schema {
            Schema::Float64MultiArray => (cdr::FLOAT64_MULTI_ARRAY, multi_array_schema("float64")),
            Schema::Float32MultiArray => (cdr::FLOAT32_MULTI_ARRAY, multi_array_schema("float32")),
            Schema::String => (cdr::STRING, "string data\n".to_string()),
            Schema::Log => (cdr::LOG, cdr::LOG_SCHEMA.to_string()),
            Schema::SweepPoint => (cdr::SWEEP_POINT, cdr::SWEEP_POINT_SCHEMA.to_string()),
        };
        // Schema ids start at 1 (0 means none).
        let id = u16::try_from(self.schemas.len() + 1).map_err(|_| {
            self.io(too_large(
                "schema id",
                self.schemas.len() + 1,
                u16::MAX.into(),
            ))
        })?;
        let header = body(&records::SchemaHeader {
            id,
            name: name.to_string(),
            encoding: "ros2msg".to_string(),
        })
        .map_err(|e| self.io(e))?;
        let data_len = len_u32("schema definition", definition.len())
            .map_err(|e| self.io(e))?
            .to_le_bytes();
        let mut rec = Vec::new();
        record(
            &mut rec,
            op::SCHEMA,
            &[&header, &data_len, definition.as_bytes()],
        );
        self.schemas.push(rec.clone());
        self.top_level(rec)?;
        Ok(id)
    }

    /// Adds a CDR channel on `topic` with `schema_id`, with a description
    /// in its metadata when given; returns its channel id.
    pub(crate) fn add_channel(
        &mut self,
        schema_id: u16,
        topic: &str,
        description: Option<&str>,
    ) -> Result<u16, RecordError> {
        let id = u16::try_from(self.channels.len()).map_err(|_| {
            self.io(too_large(
                "channel id",
                self.channels.len(),
                u16::MAX.into(),
            ))
        })?;
        let metadata: BTreeMap<String, String> = description
            .map(|d| ("description".to_string(), d.to_string()))
            .into_iter()
            .collect();
        let rec = typed_record(
            op::CHANNEL,
            &records::Channel {
                id,
                schema_id,
                topic: topic.to_string(),
                message_encoding: "cdr".to_string(),
                metadata,
            },
        )
        .map_err(|e| self.io(e))?;
        self.channels.push(ChannelInfo {
            record: rec.clone(),
            messages: 0,
        });
        self.chunk_indexes.push(Vec::new());
        self.top_level(rec)?;
        Ok(id)
    }

    /// Stores the design parameters (a `design` metadata record, with the
    /// variant and version) and the config (the `config.toml` attachment).
    pub(crate) fn write_design(
        &mut self,
        variant: &str,
        design_values: &[(String, f64)],
        config_toml: &str,
    ) -> Result<(), RecordError> {
        let mut design = BTreeMap::new();
        design.insert(key::VARIANT.to_string(), variant.to_string());
        design.insert(
            key::GEARBOUNCE_VERSION.to_string(),
            crate::VERSION.to_string(),
        );
        for (k, v) in design_values {
            design.insert(k.clone(), format!("{v:?}"));
        }
        let rec = typed_record(
            op::METADATA,
            &records::Metadata {
                name: MCAP_DESIGN_METADATA.to_string(),
                metadata: design,
            },
        )
        .map_err(|e| self.io(e))?;
        let length = rec.len() as u64;
        let offset = self.top_level(rec)?;
        self.metadata_indexes
            .push((offset, length, MCAP_DESIGN_METADATA.to_string()));
        self.attach(
            MCAP_CONFIG_ATTACHMENT,
            "application/toml",
            config_toml.as_bytes(),
        )
    }

    /// Attaches a file (log and create times 0).
    pub(crate) fn attach(
        &mut self,
        name: &str,
        media_type: &str,
        data: &[u8],
    ) -> Result<(), RecordError> {
        let header = body(&records::AttachmentHeader {
            log_time: 0,
            create_time: 0,
            name: name.to_string(),
            media_type: media_type.to_string(),
        })
        .map_err(|e| self.io(e))?;
        let data_len = (data.len() as u64).to_le_bytes();
        let mut crc = crc32fast::Hasher::new();
        crc.update(&header);
        crc.update(&data_len);
        crc.update(data);
        let mut rec = Vec::new();
        record(
            &mut rec,
            op::ATTACHMENT,
            &[&header, &data_len, data, &crc.finalize().to_le_bytes()],
        );
        let length = rec.len() as u64;
        let piece = self.top_level(rec)?;
        self.attachments.push(AttachmentAt {
            piece,
            length,
            name: name.to_string(),
            media_type: media_type.to_string(),
            data_size: data.len() as u64,
        });
        Ok(())
    }

    /// Writes one message at `time_ns` (its log and publish time), numbered
    /// in the order messages are written.
    pub(crate) fn write(
        &mut self,
        channel: u16,
        time_ns: u64,
        data: &[u8],
    ) -> Result<(), RecordError> {
        self.write_parts(channel, time_ns, data, &[])
    }

    /// Writes one message whose data are `head` then `tail`, each copied
    /// once, straight into the chunk.
    pub(crate) fn write_parts(
        &mut self,
        channel: u16,
        time_ns: u64,
        head: &[u8],
        tail: &[u8],
    ) -> Result<(), RecordError> {
        let (Some(info), Some(index)) = (
            self.channels.get_mut(usize::from(channel)),
            self.chunk_indexes.get_mut(usize::from(channel)),
        ) else {
            return Err(RecordError::io(
                &self.path,
                std::io::Error::other(format!("channel {channel} was never added")),
            ));
        };
        info.messages += 1;
        self.sequence = self.sequence.wrapping_add(1);
        let offset = self.chunk.len() as u64;
        // The record's head: opcode, length, then the mcap crate's message
        // header, in one copy.
        let header = records::MessageHeader {
            channel_id: channel,
            sequence: self.sequence,
            log_time: time_ns,
            publish_time: time_ns,
        };
        let mut rec = [0u8; RECORD_HEAD + MESSAGE_HEADER_LEN];
        rec[0] = op::MESSAGE;
        let len = MESSAGE_HEADER_LEN + head.len() + tail.len();
        rec[1..RECORD_HEAD].copy_from_slice(&(len as u64).to_le_bytes());
        header
            .write_le(&mut Cursor::new(&mut rec[RECORD_HEAD..]))
            .map_err(|e| {
                RecordError::io(
                    &self.path,
                    std::io::Error::new(std::io::ErrorKind::InvalidData, e.to_string()),
                )
            })?;
        self.chunk.extend_from_slice(&rec);
        self.chunk.extend_from_slice(head);
        self.chunk.extend_from_slice(tail);
        index.push(records::MessageIndexEntry {
            log_time: time_ns,
            offset,
        });
        let widen = |b: Option<(u64, u64)>| match b {
            None => (time_ns, time_ns),
            Some((lo, hi)) => (lo.min(time_ns), hi.max(time_ns)),
        };
        self.chunk_bounds = Some(widen(self.chunk_bounds));
        self.message_bounds = Some(widen(self.message_bounds));
        if self.chunk.len() >= CHUNK_SIZE {
            self.finish_chunk()?;
        }
        Ok(())
    }

    /// Hands the chunk being filled to the writing thread.
    fn finish_chunk(&mut self) -> Result<(), RecordError> {
        let Some((start_ns, end_ns)) = self.chunk_bounds.take() else {
            return Ok(());
        };
        let mut next = self.spare.try_recv().unwrap_or_default();
        next.reserve(CHUNK_SIZE + (1 << 16));
        let records = std::mem::replace(&mut self.chunk, next);
        let mut indexes = Vec::new();
        for (id, entries) in self.chunk_indexes.iter_mut().enumerate() {
            if !entries.is_empty() {
                indexes.push(records::MessageIndex {
                    // Channel ids were checked to fit when they were added.
                    channel_id: id as u16,
                    records: std::mem::take(entries),
                });
            }
        }
        let Some(compressed) = self.compressors.as_ref().and_then(|c| c.submit(records)) else {
            return Err(RecordError::io(
                &self.path,
                std::io::Error::other("the MCAP compressing threads stopped"),
            ));
        };
        self.hand(Piece::Chunk(FullChunk {
            records: compressed,
            start_ns,
            end_ns,
            indexes,
        }))
    }

    /// Writes the last chunk, the data end, the summary section and the
    /// footer, and flushes and syncs the file (the caller renames it).
    pub(crate) fn close(mut self) -> Result<(), RecordError> {
        self.finish_chunk()?;
        self.pieces = None;
        self.compressors = None;
        let written = match self.writer.take().map(JoinHandle::join) {
            Some(Ok(Ok(w))) => w,
            Some(Ok(Err(e))) => return Err(self.io(e)),
            _ => return Err(self.io(std::io::Error::other("the MCAP writer thread stopped"))),
        };
        let tail = self.summary(&written).map_err(|e| self.io(e))?;
        let Written { mut out, .. } = written;
        out.write_all(&tail).map_err(|e| self.io(e))?;
        let file = out
            .into_inner()
            .map_err(|e| self.io(e.into_error()))?
            .into_file();
        // Synced here, on the writer's thread, while other writers may
        // still be working: the commit's own sync then finds nothing left.
        file.sync_all().map_err(|e| self.io(e))?;
        Ok(())
    }

    /// What follows the data: the data end, the summary section in groups,
    /// their offsets, the footer and the closing magic.
    fn summary(&self, written: &Written) -> std::io::Result<Vec<u8>> {
        let position = written.position;
        // Where a top-level piece went: every piece handed was written.
        let at = |piece: usize| -> std::io::Result<u64> {
            written
                .top_level_positions
                .get(piece)
                .copied()
                .ok_or_else(|| std::io::Error::other("a record's position was not kept"))
        };
        let mut tail = typed_record(
            op::DATA_END,
            &records::DataEnd {
                data_section_crc: written.data_crc.clone().finalize(),
            },
        )?;
        let summary_start = position + tail.len() as u64;
        // The summary section, in groups, each remembered for its offset.
        let mut groups: Vec<records::SummaryOffset> = Vec::new();
        let mut group = |tail: &mut Vec<u8>, opcode: u8, records: &[Vec<u8>]| {
            if records.is_empty() {
                return;
            }
            let start = position + tail.len() as u64;
            for r in records {
                tail.extend_from_slice(r);
            }
            groups.push(records::SummaryOffset {
                group_opcode: opcode,
                group_start: start,
                group_length: position + tail.len() as u64 - start,
            });
        };
        group(&mut tail, op::SCHEMA, &self.schemas);
        let channel_records: Vec<Vec<u8>> =
            self.channels.iter().map(|c| c.record.clone()).collect();
        group(&mut tail, op::CHANNEL, &channel_records);
        let (start_ns, end_ns) = self.message_bounds.unwrap_or((0, 0));
        let count = |what: &str, n: usize| len_u32(what, n);
        let statistics = records::Statistics {
            message_count: self.channels.iter().map(|c| c.messages).sum(),
            schema_count: u16::try_from(self.schemas.len())
                .map_err(|_| too_large("schema count", self.schemas.len(), u16::MAX.into()))?,
            channel_count: count("channel count", self.channels.len())?,
            attachment_count: count("attachment count", self.attachments.len())?,
            metadata_count: count("metadata count", self.metadata_indexes.len())?,
            chunk_count: count("chunk count", written.chunk_indexes.len())?,
            message_start_time: start_ns,
            message_end_time: end_ns,
            channel_message_counts: self
                .channels
                .iter()
                .enumerate()
                .filter(|(_, c)| c.messages > 0)
                // Channel ids were checked to fit when they were added.
                .map(|(id, c)| (id as u16, c.messages))
                .collect(),
        };
        let stats = typed_record(op::STATISTICS, &statistics)?;
        group(&mut tail, op::STATISTICS, &[stats]);
        group(&mut tail, op::CHUNK_INDEX, &written.chunk_indexes);
        let mut attachment_indexes = Vec::new();
        for a in &self.attachments {
            attachment_indexes.push(typed_record(
                op::ATTACHMENT_INDEX,
                &records::AttachmentIndex {
                    offset: at(a.piece)?,
                    length: a.length,
                    log_time: 0,
                    create_time: 0,
                    data_size: a.data_size,
                    name: a.name.clone(),
                    media_type: a.media_type.clone(),
                },
            )?);
        }
        group(&mut tail, op::ATTACHMENT_INDEX, &attachment_indexes);
        let mut metadata_indexes = Vec::new();
        for (piece, length, name) in &self.metadata_indexes {
            metadata_indexes.push(typed_record(
                op::METADATA_INDEX,
                &records::MetadataIndex {
                    offset: at(*piece)?,
                    length: *length,
                    name: name.clone(),
                },
            )?);
        }
        group(&mut tail, op::METADATA_INDEX, &metadata_indexes);
        let summary_offset_start = position + tail.len() as u64;
        for g in &groups {
            tail.extend_from_slice(&typed_record(op::SUMMARY_OFFSET, g)?);
        }
        // The footer; its CRC covers the summary section, the summary
        // offsets and the footer up to the CRC itself.
        let crc_from = (summary_start - position) as usize;
        let footer = records::Footer {
            summary_start,
            summary_offset_start,
            summary_crc: 0,
        };
        let mut footer_record = typed_record(op::FOOTER, &footer)?;
        // The CRC field is the footer's last four bytes.
        footer_record.truncate(footer_record.len() - 4);
        tail.extend_from_slice(&footer_record);
        let summary_crc = crc32fast::hash(&tail[crc_from..]);
        tail.extend_from_slice(&summary_crc.to_le_bytes());
        tail.extend_from_slice(MAGIC);
        Ok(tail)
    }
}

impl Drop for McapFile {
    /// A file dropped before it was closed (the run failed) stops its
    /// writing thread first.
    fn drop(&mut self) {
        self.pieces = None;
        self.compressors = None;
        if let Some(w) = self.writer.take() {
            let _ = w.join();
        }
    }
}

/// The two MCAP writers side by side on the same messages, for
/// `benches/mcap_writer.rs`; not part of the API.
#[doc(hidden)]
pub mod bench {
    use super::*;

    /// The messages of `steps` instants of a book run, as the run recorder
    /// writes them: per instant, eight one-value `Float64MultiArray`s and a
    /// 4 × 21 `Float32MultiArray` (channel, log time ns, CDR data).
    pub fn run_messages(steps: u64) -> Vec<(u16, u64, Vec<u8>)> {
        let mut out = Vec::with_capacity(9 * steps as usize);
        let mut c = cdr::Cdr::new();
        for step in 0..steps {
            let t = step * 50_000;
            for k in 0..8u16 {
                c.clear();
                c.layout(&[]);
                c.f64s(&[(step as f64 * 0.37 + f64::from(k)).sin() * 1e3]);
                out.push((k, t, c.bytes().to_vec()));
            }
            let values: Vec<f32> = (0..84)
                .map(|i| ((step * 84 + i) as f32 * 0.013).sin() * 20.0)
                .collect();
            c.clear();
            c.layout(&[("line", 4), ("slice", 21)]);
            c.f32s(&values);
            out.push((8, t, c.bytes().to_vec()));
        }
        out
    }

    /// Writes `messages` with this crate's writer, `compressors` threads
    /// compressing at zstd `level`; returns the file's size (bytes).
    pub fn write_own(
        path: &Path,
        messages: &[(u16, u64, Vec<u8>)],
        compressors: usize,
        level: i32,
    ) -> Result<u64, RecordError> {
        let file = File::create(path).map_err(|e| RecordError::io(path, e))?;
        let mut w = McapFile::with_options(file, path, compressors, level)?;
        let f64s = w.add_schema(Schema::Float64MultiArray)?;
        let f32s = w.add_schema(Schema::Float32MultiArray)?;
        for k in 0..9 {
            w.add_channel(if k < 8 { f64s } else { f32s }, &format!("/t{k}"), None)?;
        }
        for (channel, t, data) in messages {
            w.write(*channel, *t, data)?;
        }
        w.close()?;
        std::fs::metadata(path)
            .map(|m| m.len())
            .map_err(|e| RecordError::io(path, e))
    }

    /// Writes `messages` with the `mcap` crate's `Writer`: zstd at `level`
    /// with `threads` zstd workers (0: on the calling thread), 1 MiB
    /// chunks; returns the file's size (bytes).
    pub fn write_crate(
        path: &Path,
        messages: &[(u16, u64, Vec<u8>)],
        threads: u32,
        level: i32,
    ) -> Result<u64, RecordError> {
        let e = |e: mcap::McapError| RecordError::mcap(path, e);
        let file = File::create(path).map_err(|e| RecordError::io(path, e))?;
        let mut w = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            // The crate takes the level as a u32 and hands it to zstd as
            // an i32: a negative level goes through as its two's complement.
            .compression_level(level as u32)
            .compression_threads(threads)
            .chunk_size(Some(CHUNK_SIZE as u64))
            .profile("ros2")
            .create(BufWriter::with_capacity(1 << 20, file))
            .map_err(e)?;
        let f64s = w
            .add_schema(
                cdr::FLOAT64_MULTI_ARRAY,
                "ros2msg",
                multi_array_schema("float64").as_bytes(),
            )
            .map_err(e)?;
        let f32s = w
            .add_schema(
                cdr::FLOAT32_MULTI_ARRAY,
                "ros2msg",
                multi_array_schema("float32").as_bytes(),
            )
            .map_err(e)?;
        let mut ids = Vec::new();
        for k in 0..9 {
            let schema = if k < 8 { f64s } else { f32s };
            ids.push(
                w.add_channel(schema, &format!("/t{k}"), "cdr", &BTreeMap::new())
                    .map_err(e)?,
            );
        }
        for (sequence, (channel, t, data)) in messages.iter().enumerate() {
            w.write_to_known_channel(
                &records::MessageHeader {
                    channel_id: ids[usize::from(*channel)],
                    sequence: sequence as u32 + 1,
                    log_time: *t,
                    publish_time: *t,
                },
                data,
            )
            .map_err(e)?;
        }
        w.finish().map_err(e)?;
        drop(w);
        std::fs::metadata(path)
            .map(|m| m.len())
            .map_err(|e| RecordError::io(path, e))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Read as _;

    /// What a file holds, as the `mcap` crate reads it back.
    #[derive(Debug, PartialEq)]
    struct Content {
        /// (topic, schema name, sequence, log time, data) in file order.
        messages: Vec<(String, String, u32, u64, Vec<u8>)>,
        message_count: u64,
        channel_counts: BTreeMap<String, u64>,
        metadata: Vec<(String, BTreeMap<String, String>)>,
        attachments: Vec<(String, String, Vec<u8>)>,
        profile: String,
    }

    fn content(bytes: &[u8]) -> Content {
        // Every message, every chunk's CRC checked (the mcap crate always
        // checks them).
        let mut messages = Vec::new();
        for m in mcap::MessageStream::new(bytes).expect("stream") {
            let m = m.expect("message");
            let schema = m
                .channel
                .schema
                .as_ref()
                .map(|s| s.name.clone())
                .unwrap_or_default();
            messages.push((
                m.channel.topic.clone(),
                schema,
                m.sequence,
                m.log_time,
                m.data.to_vec(),
            ));
        }
        // The data-section and summary CRCs.
        let mut reader = mcap::sans_io::LinearReader::new_with_options(
            mcap::sans_io::LinearReaderOptions::default()
                .with_validate_data_section_crc(true)
                .with_validate_summary_section_crc(true),
        );
        let mut cursor = std::io::Cursor::new(bytes);
        let mut profile = String::new();
        while let Some(event) = reader.next_event() {
            match event.expect("valid records and CRCs") {
                mcap::sans_io::LinearReadEvent::ReadRequest(n) => {
                    let got = cursor.read(reader.insert(n)).expect("read");
                    reader.notify_read(got);
                }
                mcap::sans_io::LinearReadEvent::Record { data, opcode } => {
                    if let mcap::records::Record::Header(h) =
                        mcap::parse_record(opcode, data).expect("record")
                    {
                        profile = h.profile;
                    }
                }
            }
        }
        // The summary, and every message again through the indexes.
        let summary = mcap::Summary::read(bytes)
            .expect("summary")
            .expect("has one");
        let stats = summary.stats.clone().expect("statistics");
        let mut indexed = 0;
        for index in &summary.chunk_indexes {
            let streamed: Vec<_> = summary
                .stream_chunk(bytes, index)
                .expect("chunk")
                .map(|m| m.expect("message"))
                .collect();
            let entries = summary.read_message_indexes(bytes, index).expect("indexes");
            let n: usize = entries.values().map(Vec::len).sum();
            assert_eq!(n, streamed.len(), "every message of the chunk indexed");
            for (channel, list) in &entries {
                // A few through the index (each seek decompresses the chunk).
                for e in list.iter().step_by(list.len().div_ceil(3).max(1)) {
                    let m = summary.seek_message(bytes, index, e).expect("seek");
                    assert_eq!(m.channel.topic, channel.topic);
                    assert_eq!(m.log_time, e.log_time);
                }
            }
            indexed += streamed.len();
        }
        assert_eq!(indexed as u64, stats.message_count);
        let mut channel_counts = BTreeMap::new();
        for (id, n) in &stats.channel_message_counts {
            channel_counts.insert(summary.channels[id].topic.clone(), *n);
        }
        let metadata = summary
            .metadata_indexes
            .iter()
            .map(|i| {
                let m = mcap::read::metadata(bytes, i).expect("metadata");
                (m.name, m.metadata)
            })
            .collect();
        let attachments = summary
            .attachment_indexes
            .iter()
            .map(|i| {
                let a = mcap::read::attachment(bytes, i).expect("attachment");
                (a.name, a.media_type, a.data.to_vec())
            })
            .collect();
        Content {
            messages,
            message_count: stats.message_count,
            channel_counts,
            metadata,
            attachments,
            profile,
        }
    }

    /// The same records through this writer and through the `mcap` crate's:
    /// several chunks, metadata and an attachment among them, channels
    /// added after messages of others.
    #[test]
    fn files_read_back_as_the_mcap_crates_own() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("own.mcap");
        let mut own = McapFile::open(File::create(&path).expect("create"), &path).expect("open");
        let mut theirs = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .profile("ros2")
            .create(std::io::Cursor::new(Vec::new()))
            .expect("writer");
        let f64_schema = own.add_schema(Schema::Float64MultiArray).expect("schema");
        let theirs_schema = theirs
            .add_schema(
                cdr::FLOAT64_MULTI_ARRAY,
                "ros2msg",
                multi_array_schema("float64").as_bytes(),
            )
            .expect("schema");
        let mut ids = Vec::new();
        for (k, topic) in ["/a", "/b", "/c"].iter().enumerate() {
            let d = format!("trace {k}");
            ids.push((
                own.add_channel(f64_schema, topic, Some(&d))
                    .expect("channel"),
                theirs
                    .add_channel(
                        theirs_schema,
                        topic,
                        "cdr",
                        &BTreeMap::from([("description".to_string(), d.clone())]),
                    )
                    .expect("channel"),
            ));
            if k == 1 {
                own.write_design("v", &[("x_m".to_string(), 1.5)], "a = 1\n")
                    .expect("design");
            }
        }
        let mut sequence = 0;
        for step in 0..40_000u64 {
            for (k, (o, t)) in ids.iter().enumerate() {
                if k == 2 && step < 20_000 {
                    continue; // a channel that starts late
                }
                let data: Vec<u8> = (0..(20 + (step % 7) as usize))
                    .map(|i| (step as usize * 31 + i * 7 + k) as u8)
                    .collect();
                own.write(*o, step * 50_000, &data).expect("write");
                sequence += 1;
                theirs
                    .write_to_known_channel(
                        &mcap::records::MessageHeader {
                            channel_id: *t,
                            sequence,
                            log_time: step * 50_000,
                            publish_time: step * 50_000,
                        },
                        &data,
                    )
                    .expect("write");
            }
        }
        own.close().expect("close");
        let mut design = BTreeMap::new();
        design.insert(key::VARIANT.to_string(), "v".to_string());
        design.insert(
            key::GEARBOUNCE_VERSION.to_string(),
            crate::VERSION.to_string(),
        );
        design.insert("x_m".to_string(), "1.5".to_string());
        theirs
            .write_metadata(&mcap::records::Metadata {
                name: MCAP_DESIGN_METADATA.to_string(),
                metadata: design,
            })
            .expect("metadata");
        theirs
            .attach(&mcap::Attachment {
                log_time: 0,
                create_time: 0,
                name: MCAP_CONFIG_ATTACHMENT.to_string(),
                media_type: "application/toml".to_string(),
                data: std::borrow::Cow::Borrowed(b"a = 1\n"),
            })
            .expect("attach");
        theirs.finish().expect("finish");
        let theirs = theirs.into_inner().into_inner();
        let mine = std::fs::read(&path).expect("read");
        let (a, b) = (content(&mine), content(&theirs));
        assert_eq!(a, b);
        let summary = mcap::Summary::read(&mine).expect("summary").expect("one");
        assert!(summary.chunk_indexes.len() > 3, "several chunks");
    }
}
