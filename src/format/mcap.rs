//! The MCAP writer every gearbounce `.mcap` uses (a run's and the derived
//! products'): the ROS 2 profile, zstd chunks of about 1 MiB with message
//! indexes, a summary section (schemas and channels repeated, statistics,
//! chunk, attachment and metadata indexes, summary offsets) and every CRC
//! the format has, as the MCAP specification lays them out.
//!
//! A run writes about nine messages a step, a million for 100,000 steps, of
//! a few dozen bytes each. The `mcap` crate's writer, which the readers
//! here and the tests use, passes each message through several layered
//! writes into a streaming compressor, about 0.3 µs a message before any
//! compression (measured: 280 ms for a 100,000-step run with compression
//! off, three times the whole `.rrd`). So this writer encodes each chunk's
//! records straight into one buffer; two threads of its own compress the
//! full chunks, one call each, side by side, and a third writes them out in
//! order while the next chunks fill. Its files read back through the `mcap` crate record for record as
//! that crate's own writer's do (`tests/mcap_writer.rs`).

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::thread::JoinHandle;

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
const MAGIC: &[u8] = b"\x89MCAP0\r\n";
/// Uncompressed chunk size that starts a new chunk (bytes).
const CHUNK_SIZE: usize = 1 << 20;
/// zstd level −3, one of zstd's fast levels: on a 100,000-step run the
/// file is 36.0 MB against 31.7 MB at the default level 3, and the
/// compression, the largest cost of the file, takes about half the time.
const ZSTD_LEVEL: i32 = -3;
/// Chunks queued for compression.
const CHUNKS_IN_FLIGHT: usize = 4;
/// Threads compressing chunks side by side. Compression is most of the
/// file's cost, and with a single thread it is the longest stage of a run
/// that writes both an `.rrd` and an `.mcap`.
const COMPRESSORS: usize = 2;

/// Record opcodes of the MCAP format.
mod op {
    pub const HEADER: u8 = 0x01;
    pub const FOOTER: u8 = 0x02;
    pub const SCHEMA: u8 = 0x03;
    pub const CHANNEL: u8 = 0x04;
    pub const MESSAGE: u8 = 0x05;
    pub const CHUNK: u8 = 0x06;
    pub const MESSAGE_INDEX: u8 = 0x07;
    pub const CHUNK_INDEX: u8 = 0x08;
    pub const ATTACHMENT: u8 = 0x09;
    pub const ATTACHMENT_INDEX: u8 = 0x0A;
    pub const STATISTICS: u8 = 0x0B;
    pub const METADATA: u8 = 0x0C;
    pub const METADATA_INDEX: u8 = 0x0D;
    pub const SUMMARY_OFFSET: u8 = 0x0E;
    pub const DATA_END: u8 = 0x0F;
}

/// Little-endian encoding of MCAP fields into a byte buffer.
trait Put {
    fn u8(&mut self, v: u8);
    fn u16(&mut self, v: u16);
    fn u32(&mut self, v: u32);
    fn u64(&mut self, v: u64);
    fn string(&mut self, s: &str);
    fn map(&mut self, entries: &[(String, String)]);
}

impl Put for Vec<u8> {
    fn u8(&mut self, v: u8) {
        self.push(v);
    }
    fn u16(&mut self, v: u16) {
        self.extend_from_slice(&v.to_le_bytes());
    }
    fn u32(&mut self, v: u32) {
        self.extend_from_slice(&v.to_le_bytes());
    }
    fn u64(&mut self, v: u64) {
        self.extend_from_slice(&v.to_le_bytes());
    }
    fn string(&mut self, s: &str) {
        self.u32(s.len() as u32);
        self.extend_from_slice(s.as_bytes());
    }
    fn map(&mut self, entries: &[(String, String)]) {
        let len: usize = entries.iter().map(|(k, v)| 8 + k.len() + v.len()).sum();
        self.u32(len as u32);
        for (k, v) in entries {
            self.string(k);
            self.string(v);
        }
    }
}

/// One record: opcode, length, content.
fn record(out: &mut Vec<u8>, opcode: u8, content: &[u8]) {
    out.u8(opcode);
    out.u64(content.len() as u64);
    out.extend_from_slice(content);
}

/// A full chunk, handed to the writing thread; its records go to a
/// compressing thread, which sends them back compressed through `records`.
struct FullChunk {
    records: Ticket<std::io::Result<Compressed>>,
    start_ns: u64,
    end_ns: u64,
    /// (channel, [(log time, offset in the records)]) in channel order.
    indexes: Vec<(u16, Vec<(u64, u64)>)>,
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
    let mut buf = Vec::new();
    while let Ok(piece) = pieces.recv() {
        match piece {
            Piece::Records(bytes) => {
                w.top_level_positions.push(w.position);
                emit(&mut w, &bytes)?;
            }
            Piece::Chunk(chunk) => {
                let Compressed {
                    bytes: compressed,
                    uncompressed_len,
                    crc,
                } = chunk
                    .records
                    .recv()
                    .map_err(|_| std::io::Error::other("a chunk compressing thread stopped"))??;
                // The chunk record.
                buf.clear();
                buf.u64(chunk.start_ns);
                buf.u64(chunk.end_ns);
                buf.u64(uncompressed_len);
                buf.u32(crc);
                buf.string("zstd");
                buf.u64(compressed.len() as u64);
                let content_len = buf.len() + compressed.len();
                let chunk_start = w.position;
                let mut head = Vec::with_capacity(9 + buf.len());
                head.u8(op::CHUNK);
                head.u64(content_len as u64);
                head.extend_from_slice(&buf);
                emit(&mut w, &head)?;
                emit(&mut w, &compressed)?;
                let chunk_length = w.position - chunk_start;
                // Its message indexes, one record per channel.
                let index_start = w.position;
                let mut offsets: Vec<(u16, u64)> = Vec::with_capacity(chunk.indexes.len());
                for (channel, entries) in &chunk.indexes {
                    buf.clear();
                    buf.u16(*channel);
                    buf.u32((entries.len() * 16) as u32);
                    for &(t, offset) in entries {
                        buf.u64(t);
                        buf.u64(offset);
                    }
                    offsets.push((*channel, w.position));
                    let mut rec = Vec::with_capacity(9 + buf.len());
                    record(&mut rec, op::MESSAGE_INDEX, &buf);
                    emit(&mut w, &rec)?;
                }
                let index_length = w.position - index_start;
                // The chunk index, for the summary.
                buf.clear();
                buf.u64(chunk.start_ns);
                buf.u64(chunk.end_ns);
                buf.u64(chunk_start);
                buf.u64(chunk_length);
                buf.u32((offsets.len() * 10) as u32);
                for (channel, offset) in offsets {
                    buf.u16(channel);
                    buf.u64(offset);
                }
                buf.u64(index_length);
                buf.string("zstd");
                buf.u64(compressed.len() as u64);
                buf.u64(uncompressed_len);
                let mut rec = Vec::new();
                record(&mut rec, op::CHUNK_INDEX, &buf);
                w.chunk_indexes.push(rec);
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

/// An `.mcap` being written into a file opened by the caller.
pub struct McapFile {
    path: PathBuf,
    sequence: u32,
    /// The chunk being filled: its records, time bounds and indexes.
    chunk: Vec<u8>,
    chunk_bounds: Option<(u64, u64)>,
    /// The chunk's message index, per channel id: (log time, offset).
    chunk_indexes: Vec<Vec<(u64, u64)>>,
    schemas: Vec<Vec<u8>>,
    /// Channels by id (ids are given out from 0 in order).
    channels: Vec<ChannelInfo>,
    /// (top-level piece, length, name, media type, data size).
    attachment_indexes: Vec<(usize, u64, String, String, u64)>,
    /// (top-level piece, length, name).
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
        let mut header = Vec::new();
        header.string("ros2");
        header.string(&format!("gearbounce {}", crate::VERSION));
        let mut start = Vec::new();
        record(&mut start, op::HEADER, &header);
        let (pieces, inbox) = sync_channel(CHUNKS_IN_FLIGHT);
        let (spare_tx, spare) = sync_channel(CHUNKS_IN_FLIGHT + 1);
        let compressors = Pool::start(
            "mcap-zstd",
            COMPRESSORS,
            CHUNKS_IN_FLIGHT,
            || zstd::bulk::Compressor::new(ZSTD_LEVEL),
            move |compressor, records| compress_chunk(compressor, records, &spare_tx),
        )
        .map_err(|e| RecordError::io(path, e))?;
        let out = BufWriter::with_capacity(1 << 20, WriteBehind::new(file));
        let writer = std::thread::Builder::new()
            .name("mcap-chunks".into())
            .spawn(move || write_pieces(out, &start, inbox))
            .map_err(|e| RecordError::io(path, e))?;
        Ok(McapFile {
            path: path.to_path_buf(),
            sequence: 0,
            chunk: Vec::with_capacity(CHUNK_SIZE + (1 << 16)),
            chunk_bounds: None,
            chunk_indexes: Vec::new(),
            schemas: Vec::new(),
            channels: Vec::new(),
            attachment_indexes: Vec::new(),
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
        let id = self.schemas.len() as u16 + 1;
        let mut content = Vec::new();
        content.u16(id);
        content.string(name);
        content.string("ros2msg");
        content.u32(definition.len() as u32);
        content.extend_from_slice(definition.as_bytes());
        let mut rec = Vec::new();
        record(&mut rec, op::SCHEMA, &content);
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
        let id = self.channels.len() as u16;
        let metadata: Vec<(String, String)> = description
            .map(|d| ("description".to_string(), d.to_string()))
            .into_iter()
            .collect();
        let mut content = Vec::new();
        content.u16(id);
        content.u16(schema_id);
        content.string(topic);
        content.string("cdr");
        content.map(&metadata);
        let mut rec = Vec::new();
        record(&mut rec, op::CHANNEL, &content);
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
        let entries: Vec<(String, String)> = design.into_iter().collect();
        let mut content = Vec::new();
        content.string(MCAP_DESIGN_METADATA);
        content.map(&entries);
        let mut rec = Vec::new();
        record(&mut rec, op::METADATA, &content);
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
        let mut content = Vec::new();
        content.u64(0);
        content.u64(0);
        content.string(name);
        content.string(media_type);
        content.u64(data.len() as u64);
        content.extend_from_slice(data);
        let crc = crc32fast::hash(&content);
        content.u32(crc);
        let mut rec = Vec::new();
        record(&mut rec, op::ATTACHMENT, &content);
        let length = rec.len() as u64;
        let offset = self.top_level(rec)?;
        self.attachment_indexes.push((
            offset,
            length,
            name.to_string(),
            media_type.to_string(),
            data.len() as u64,
        ));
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
        // The record's head in one copy: opcode, length, channel,
        // sequence, log time, publish time.
        let mut record = [0u8; 31];
        record[0] = op::MESSAGE;
        let len = 2 + 4 + 8 + 8 + head.len() + tail.len();
        record[1..9].copy_from_slice(&(len as u64).to_le_bytes());
        record[9..11].copy_from_slice(&channel.to_le_bytes());
        record[11..15].copy_from_slice(&self.sequence.to_le_bytes());
        record[15..23].copy_from_slice(&time_ns.to_le_bytes());
        record[23..31].copy_from_slice(&time_ns.to_le_bytes());
        self.chunk.extend_from_slice(&record);
        self.chunk.extend_from_slice(head);
        self.chunk.extend_from_slice(tail);
        index.push((time_ns, offset));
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
        let indexes = self
            .chunk_indexes
            .iter_mut()
            .enumerate()
            .filter(|(_, entries)| !entries.is_empty())
            .map(|(id, entries)| (id as u16, std::mem::take(entries)))
            .collect();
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
            Some(Ok(Err(e))) => return Err(RecordError::io(&self.path, e)),
            _ => {
                return Err(RecordError::io(
                    &self.path,
                    std::io::Error::other("the MCAP writer thread stopped"),
                ))
            }
        };
        let Written {
            mut out,
            mut position,
            data_crc,
            chunk_indexes,
            top_level_positions,
        } = written;
        let at = |piece: usize| top_level_positions.get(piece).copied().unwrap_or(0);
        let io = |e| RecordError::io(&self.path, e);
        let mut tail = Vec::new();
        let mut content = Vec::new();
        content.u32(data_crc.finalize());
        record(&mut tail, op::DATA_END, &content);
        let summary_start = position + tail.len() as u64;
        // The summary section, in groups, each remembered for its offset.
        let mut groups: Vec<(u8, u64, u64)> = Vec::new();
        let mut group = |tail: &mut Vec<u8>, opcode: u8, records: &[Vec<u8>]| {
            if records.is_empty() {
                return;
            }
            let start = position + tail.len() as u64;
            for r in records {
                tail.extend_from_slice(r);
            }
            groups.push((opcode, start, position + tail.len() as u64 - start));
        };
        group(&mut tail, op::SCHEMA, &self.schemas);
        let channel_records: Vec<Vec<u8>> =
            self.channels.iter().map(|c| c.record.clone()).collect();
        group(&mut tail, op::CHANNEL, &channel_records);
        let mut stats = Vec::new();
        let (start_ns, end_ns) = self.message_bounds.unwrap_or((0, 0));
        stats.u64(self.channels.iter().map(|c| c.messages).sum());
        stats.u16(self.schemas.len() as u16);
        stats.u32(self.channels.len() as u32);
        stats.u32(self.attachment_indexes.len() as u32);
        stats.u32(self.metadata_indexes.len() as u32);
        stats.u32(chunk_indexes.len() as u32);
        stats.u64(start_ns);
        stats.u64(end_ns);
        let counted: Vec<(u16, u64)> = self
            .channels
            .iter()
            .enumerate()
            .filter(|(_, c)| c.messages > 0)
            .map(|(id, c)| (id as u16, c.messages))
            .collect();
        stats.u32((counted.len() * 10) as u32);
        for (id, n) in counted {
            stats.u16(id);
            stats.u64(n);
        }
        let mut stats_record = Vec::new();
        record(&mut stats_record, op::STATISTICS, &stats);
        group(&mut tail, op::STATISTICS, &[stats_record]);
        group(&mut tail, op::CHUNK_INDEX, &chunk_indexes);
        let attachment_indexes: Vec<Vec<u8>> = self
            .attachment_indexes
            .iter()
            .map(|(piece, length, name, media_type, size)| {
                let mut c = Vec::new();
                c.u64(at(*piece));
                c.u64(*length);
                c.u64(0);
                c.u64(0);
                c.u64(*size);
                c.string(name);
                c.string(media_type);
                let mut r = Vec::new();
                record(&mut r, op::ATTACHMENT_INDEX, &c);
                r
            })
            .collect();
        group(&mut tail, op::ATTACHMENT_INDEX, &attachment_indexes);
        let metadata_indexes: Vec<Vec<u8>> = self
            .metadata_indexes
            .iter()
            .map(|(piece, length, name)| {
                let mut c = Vec::new();
                c.u64(at(*piece));
                c.u64(*length);
                c.string(name);
                let mut r = Vec::new();
                record(&mut r, op::METADATA_INDEX, &c);
                r
            })
            .collect();
        group(&mut tail, op::METADATA_INDEX, &metadata_indexes);
        let summary_offset_start = position + tail.len() as u64;
        for (opcode, start, length) in groups {
            let mut c = Vec::new();
            c.u8(opcode);
            c.u64(start);
            c.u64(length);
            record(&mut tail, op::SUMMARY_OFFSET, &c);
        }
        // The footer; its CRC covers the summary section, the summary
        // offsets and the footer up to the CRC itself.
        let crc_from = (summary_start - position) as usize;
        tail.u8(op::FOOTER);
        tail.u64(8 + 8 + 4);
        tail.u64(summary_start);
        tail.u64(summary_offset_start);
        let summary_crc = crc32fast::hash(&tail[crc_from..]);
        tail.u32(summary_crc);
        tail.extend_from_slice(MAGIC);
        out.write_all(&tail).map_err(io)?;
        position += tail.len() as u64;
        let _ = position;
        let file = out
            .into_inner()
            .map_err(|e| io(e.into_error()))?
            .into_file();
        // Synced here, on the writer's thread, while other writers may
        // still be working: the commit's own sync then finds nothing left.
        file.sync_all().map_err(io)?;
        Ok(())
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
