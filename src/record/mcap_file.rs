//! The MCAP file writer every gearbounce `.mcap` uses (a run's and the
//! derived products'): ROS 2 profile, zstd chunks with message indexes and
//! a summary section; the shared message types; the design metadata and
//! config attachment.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use mcap::records::{MessageHeader, Metadata};
use mcap::{Attachment, Compression, WriteOptions, Writer};

use super::RecordError;
use crate::schema::cdr::{self, multi_array_schema};
use crate::schema::{MCAP_CONFIG_ATTACHMENT, MCAP_DESIGN_METADATA};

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

/// An `.mcap` being written into a file opened by the caller.
pub struct McapFile {
    writer: Writer<BufWriter<File>>,
    path: PathBuf,
    sequence: u32,
}

impl McapFile {
    /// Starts writing `file` (whose final path is `path`, for messages).
    pub(crate) fn open(file: File, path: &Path) -> Result<McapFile, RecordError> {
        let writer = WriteOptions::new()
            .compression(Some(Compression::Zstd))
            // Messages reach the compressor a few hundred bytes at a time;
            // zstd's worker threads cost more per write than they save
            // (100,000-step run: 1.06 s with two workers, 0.81 s with none,
            // the same file size).
            .compression_threads(0)
            .profile("ros2")
            .library(format!("gearbounce {}", crate::VERSION))
            .create(BufWriter::with_capacity(1 << 20, file))
            .map_err(|x| RecordError::mcap(path, x))?;
        Ok(McapFile {
            writer,
            path: path.to_path_buf(),
            sequence: 0,
        })
    }

    /// The path errors name.
    pub fn path(&self) -> &Path {
        &self.path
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
        self.writer
            .add_schema(name, "ros2msg", definition.as_bytes())
            .map_err(|x| RecordError::mcap(&self.path, x))
    }

    /// Adds a CDR channel on `topic` with `schema_id`, with a description
    /// in its metadata when given; returns its channel id.
    pub(crate) fn add_channel(
        &mut self,
        schema_id: u16,
        topic: &str,
        description: Option<&str>,
    ) -> Result<u16, RecordError> {
        let mut metadata = BTreeMap::new();
        if let Some(d) = description {
            metadata.insert("description".to_string(), d.to_string());
        }
        self.writer
            .add_channel(schema_id, topic, "cdr", &metadata)
            .map_err(|x| RecordError::mcap(&self.path, x))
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
        design.insert("variant".to_string(), variant.to_string());
        design.insert("gearbounce_version".to_string(), crate::VERSION.to_string());
        for (k, v) in design_values {
            design.insert(k.clone(), format!("{v:?}"));
        }
        self.writer
            .write_metadata(&Metadata {
                name: MCAP_DESIGN_METADATA.to_string(),
                metadata: design,
            })
            .map_err(|x| RecordError::mcap(&self.path, x))?;
        self.attach(
            MCAP_CONFIG_ATTACHMENT,
            "application/toml",
            config_toml.as_bytes(),
        )
    }

    /// Attaches a file.
    pub(crate) fn attach(
        &mut self,
        name: &str,
        media_type: &str,
        data: &[u8],
    ) -> Result<(), RecordError> {
        self.writer
            .attach(&Attachment {
                log_time: 0,
                create_time: 0,
                name: name.to_string(),
                media_type: media_type.to_string(),
                data: std::borrow::Cow::Borrowed(data),
            })
            .map_err(|x| RecordError::mcap(&self.path, x))
    }

    /// Writes one message at `time_ns` (its log and publish time), numbered
    /// in the order messages are written.
    pub(crate) fn write(
        &mut self,
        channel: u16,
        time_ns: u64,
        data: &[u8],
    ) -> Result<(), RecordError> {
        self.sequence = self.sequence.wrapping_add(1);
        self.writer
            .write_to_known_channel(
                &MessageHeader {
                    channel_id: channel,
                    sequence: self.sequence,
                    log_time: time_ns,
                    publish_time: time_ns,
                },
                data,
            )
            .map_err(|x| RecordError::mcap(&self.path, x))
    }

    /// Writes the summary section and flushes the file (the caller syncs
    /// and renames it).
    pub(crate) fn close(mut self) -> Result<(), RecordError> {
        self.writer
            .finish()
            .map_err(|x| RecordError::mcap(&self.path, x))?;
        self.writer
            .into_inner()
            .into_inner()
            .map_err(|x| RecordError::io(&self.path, x.into_error()))?;
        Ok(())
    }
}
