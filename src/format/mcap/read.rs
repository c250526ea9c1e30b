//! Reads a gearbounce `.mcap` recording back with the `mcap` crate: the
//! design metadata, the config attachment, the final summary, the scalar
//! traces, the interference arrays and the event log of a run, or the
//! points of a sweep. Never re-simulates.
//!
//! The file is read in one pass, record by record with the chunks
//! unpacked, so that a file cut short is read as far as it goes: it is
//! reported as truncated (the summary message a run writes last is then
//! usually lost with the rest), never as complete.

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use mcap::records::Record;
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

use crate::format::cdr::{level, CdrReader};
use crate::format::read::{
    ArchiveError, Archived, ArchivedOrders, ArchivedRun, ArchivedSweep, LogEntry, ReadOptions,
};
use crate::schema::{
    key, order_array_topic, TraceRow, BACK_INTERFERENCE, EVENTS, INTERFERENCE,
    MCAP_CONFIG_ATTACHMENT, MCAP_DESIGN_METADATA, ORDERS, ORDER_ARRAYS, SCALAR_TRACES,
    SUMMARY_TOPIC,
};
use crate::sim::RunSummary;

/// The last bytes of a finished MCAP file.
const END_MAGIC: &[u8] = b"\x89MCAP0\r\n";

/// Reads a run recording.
pub fn read_run(path: &Path) -> Result<ArchivedRun, ArchiveError> {
    read_run_with(path, ReadOptions::ALL)
}

/// [`read_run`], reading only what `options` asks for.
pub fn read_run_with(path: &Path, options: ReadOptions) -> Result<ArchivedRun, ArchiveError> {
    read_with(path, options)?.into_run(path)
}

/// Reads a run or sweep `.mcap`, reading only what `options` asks for.
pub fn read_with(path: &Path, options: ReadOptions) -> Result<Archived, ArchiveError> {
    let bytes = crate::format::read::read_regular(path, options.max_file_bytes)?;
    read_bytes(&bytes, path, options)
}

/// Reads an `.mcap` held in memory (`path` names it in messages).
pub fn read_bytes(
    bytes: &[u8],
    path: &Path,
    options: ReadOptions,
) -> Result<Archived, ArchiveError> {
    crate::format::read::guarded(path, "the mcap crate's reader", || {
        read_unguarded(bytes, path, options)
    })
}

/// The largest record the reader accepts, in bytes, for a file of `len`
/// bytes: gearbounce writes 1 MiB chunks and a summary message of a few
/// megabytes; a damaged length field is refused before anything is
/// allocated for it (the `mcap` crate reserves a record's claimed length).
fn record_limit(len: usize) -> usize {
    const FLOOR: usize = 64 << 20;
    const CEILING: usize = 1 << 30;
    len.saturating_mul(16).clamp(FLOOR, CEILING)
}

/// The records of an MCAP file in memory, chunks unpacked, end magic not
/// required (a cut file is read up to the cut); every record, compressed
/// chunk and decompressed chunk bounded by [`record_limit`].
struct Records<'a> {
    rest: &'a [u8],
    reader: LinearReader,
}

impl<'a> Records<'a> {
    fn new(bytes: &'a [u8]) -> Records<'a> {
        Records {
            rest: bytes,
            reader: LinearReader::new_with_options(
                LinearReaderOptions::default()
                    .with_skip_end_magic(true)
                    .with_record_length_limit(record_limit(bytes.len())),
            ),
        }
    }
}

impl Iterator for Records<'_> {
    type Item = Result<Record<'static>, mcap::McapError>;

    fn next(&mut self) -> Option<Self::Item> {
        while let Some(event) = self.reader.next_event() {
            match event {
                Ok(LinearReadEvent::ReadRequest(need)) => {
                    let len = need.min(self.rest.len());
                    self.reader.insert(len).copy_from_slice(&self.rest[..len]);
                    self.reader.notify_read(len);
                    self.rest = &self.rest[len..];
                }
                Ok(LinearReadEvent::Record { data, opcode }) => {
                    return Some(mcap::parse_record(opcode, data).map(|r| r.into_owned()));
                }
                Err(e) => return Some(Err(e)),
            }
        }
        None
    }
}

fn read_unguarded(
    bytes: &[u8],
    path: &Path,
    options: ReadOptions,
) -> Result<Archived, ArchiveError> {
    let bad = |message: String| ArchiveError::unreadable(path, message);
    let not_ours = |why: &str| ArchiveError::NotGearbounce {
        path: path.to_path_buf(),
        why: why.to_string(),
    };
    let topics: BTreeMap<&str, usize> = SCALAR_TRACES
        .iter()
        .enumerate()
        .map(|(k, t)| (t.path, k))
        .collect();
    let mut channel_topics: HashMap<u16, String> = HashMap::new();
    let mut design = Vec::new();
    let mut version = String::new();
    let mut variant = String::new();
    let mut config_toml = String::new();
    let mut rows: BTreeMap<u64, TraceRow> = BTreeMap::new();
    let mut interference: BTreeMap<u64, Vec<f32>> = BTreeMap::new();
    let mut back_interference: BTreeMap<u64, Vec<f32>> = BTreeMap::new();
    let mut shape = (0usize, 0usize);
    let mut log_raw = Vec::new();
    let mut summary_json = None;
    // The order analysis's arrays, by topic: dimensions and values.
    let mut order_arrays: HashMap<String, (Vec<u32>, Vec<f64>)> = HashMap::new();
    let mut messages = 0u64;
    let mut last_time_ns = 0u64;
    let mut ended = false;
    let mut cut = None;
    let records = Records::new(bytes);
    for record in records {
        let record = match record {
            Ok(r) => r,
            Err(e) => {
                cut = Some(e.to_string());
                break;
            }
        };
        match record {
            Record::Channel(c) => {
                channel_topics.insert(c.id, c.topic);
            }
            Record::Metadata(m) if m.name == MCAP_DESIGN_METADATA => {
                for (k, v) in &m.metadata {
                    match k.as_str() {
                        key::GEARBOUNCE_VERSION => version = v.clone(),
                        key::VARIANT => variant = v.clone(),
                        _ => {
                            if let Ok(x) = v.parse::<f64>() {
                                design.push((k.clone(), x));
                            }
                        }
                    }
                }
            }
            Record::Attachment { header, data, .. } if header.name == MCAP_CONFIG_ATTACHMENT => {
                config_toml = String::from_utf8_lossy(&data).into_owned();
            }
            Record::Footer(_) => ended = true,
            Record::Message { header, data } => {
                messages += 1;
                last_time_ns = last_time_ns.max(header.log_time);
                let topic = channel_topics
                    .get(&header.channel_id)
                    .map(String::as_str)
                    .unwrap_or_default();
                let mut r =
                    CdrReader::new(&data).ok_or_else(|| bad(format!("{topic}: not CDR")))?;
                let malformed = || bad(format!("{topic}: malformed message"));
                if let Some(&k) = topics.get(topic) {
                    r.layout().ok_or_else(malformed)?;
                    let v = *r
                        .f64s()
                        .ok_or_else(malformed)?
                        .first()
                        .ok_or_else(malformed)?;
                    // Sample k sits at time k·dt; the step number is recovered below.
                    rows.entry(header.log_time)
                        .or_default()
                        .set_scalar_in_trace_units(k, v);
                } else if topic == INTERFERENCE && options.interference {
                    let dims = r.layout().ok_or_else(malformed)?;
                    if let [(_, l), (_, s)] = dims.as_slice() {
                        shape = (*l as usize, *s as usize);
                    }
                    interference.insert(header.log_time, r.f32s().ok_or_else(malformed)?);
                } else if topic == BACK_INTERFERENCE && options.interference {
                    r.layout().ok_or_else(malformed)?;
                    back_interference.insert(header.log_time, r.f32s().ok_or_else(malformed)?);
                } else if topic == EVENTS {
                    let _sec = r.u32().ok_or_else(malformed)?;
                    let _nanosec = r.u32().ok_or_else(malformed)?;
                    let log_level = r.u8().ok_or_else(malformed)?;
                    let _name = r.string().ok_or_else(malformed)?;
                    let text = r.string().ok_or_else(malformed)?;
                    let word = if log_level >= level::WARN {
                        "WARN"
                    } else {
                        "INFO"
                    };
                    log_raw.push((header.log_time, word, text));
                } else if topic == SUMMARY_TOPIC {
                    summary_json = Some(r.string().ok_or_else(malformed)?);
                } else if topic.starts_with(ORDERS) {
                    let dims = r.layout().ok_or_else(malformed)?;
                    let values = r.f64s().ok_or_else(malformed)?;
                    order_arrays.insert(
                        topic.to_string(),
                        (dims.iter().map(|d| d.1).collect(), values),
                    );
                }
            }
            _ => {}
        }
    }
    let truncated = cut.is_some() || !ended || !bytes.ends_with(END_MAGIC);
    let missing = |why: &str| {
        if truncated {
            ArchiveError::Truncated {
                path: path.to_path_buf(),
                why: format!(
                    "the file ends after {messages} messages (log time up to {:.6} s){}, before its summary and footer; {why}",
                    last_time_ns as f64 * 1e-9,
                    cut.as_ref().map_or(String::new(), |c| format!(" in a damaged record ({c})"))
                ),
            }
        } else {
            not_ours(why)
        }
    };
    if variant.is_empty() {
        return Err(missing("it has no gearbounce design metadata"));
    }
    crate::format::read::check_version(path, &version)?;
    let json: serde_json::Value = serde_json::from_str(
        &summary_json.ok_or_else(|| missing("it has no gearbounce summary message"))?,
    )
    .map_err(|e| bad(format!("summary: {e}")))?;
    let text = |field: &str| json[field].as_str().unwrap_or_default().to_string();
    if json[key::KIND].as_str() == Some("study") {
        return Ok(Archived::Study(Box::new(
            serde_json::from_value(json["study"].clone())
                .map_err(|e| bad(format!("study: {e}")))?,
        )));
    }
    if json[key::KIND].as_str() == Some("orders") {
        let mut runup: crate::sim::orders::TableRunup =
            serde_json::from_value(json["orders"].clone())
                .map_err(|e| bad(format!("orders: {e}")))?;
        fill_orders(&mut order_arrays, &mut runup.orders);
        return Ok(Archived::Orders(Box::new(ArchivedOrders {
            variant,
            gearbounce_version: version,
            status: text(key::STATUS),
            runup,
        })));
    }
    if json[key::KIND].as_str() == Some("sweep") {
        return Ok(Archived::Sweep(ArchivedSweep {
            variant,
            gearbounce_version: version,
            config_toml,
            points: serde_json::from_value(json["points"].clone())
                .map_err(|e| bad(format!("sweep points: {e}")))?,
            detail: false,
            status: json[key::STATUS].as_str().unwrap_or("unknown").to_string(),
            truncated,
        }));
    }
    let mut run_summary: RunSummary = serde_json::from_value(json["summary"].clone())
        .map_err(|e| bad(format!("summary: {e}")))?;
    if let Some(a) = run_summary.runup.as_mut().and_then(|r| r.orders.as_mut()) {
        fill_orders(&mut order_arrays, a);
    }
    let dt_ns = run_summary.time_step_s * 1e9;
    if !(dt_ns.is_finite() && dt_ns > 0.0) {
        return Err(bad(format!(
            "summary: time step {} s is not positive",
            run_summary.time_step_s
        )));
    }
    let step_of = |t: u64| (t as f64 / dt_ns).round() as u64;
    let rows: Vec<TraceRow> = rows
        .into_iter()
        .map(|(t, mut row)| {
            row.step = step_of(t);
            row.time_s = row.step as f64 * run_summary.time_step_s;
            row
        })
        .collect();
    Ok(Archived::Run(Box::new(ArchivedRun {
        kind: json[key::KIND].as_str().unwrap_or("run").to_string(),
        status: text(key::STATUS),
        variant,
        gearbounce_version: version,
        rerun_version: String::new(),
        config_toml,
        design,
        summary: run_summary,
        rows,
        interference_shape: shape,
        interference_um: interference.into_values().collect(),
        back_interference_um: back_interference.into_values().collect(),
        log: log_raw
            .into_iter()
            .map(|(t, level, text)| LogEntry {
                step: step_of(t),
                level: level.to_string(),
                text,
            })
            .collect(),
        truncated,
    })))
}

/// The order map and waterfall of each of `a`'s signals, taken from the
/// arrays read (left empty where the file has none of the right shape).
fn fill_orders(
    order_arrays: &mut std::collections::HashMap<String, (Vec<u32>, Vec<f64>)>,
    a: &mut crate::sim::orders::OrderAnalysis,
) {
    let windows = a.speeds_hz.len() as u32;
    let (orders, freqs) = (a.orders.len() as u32, a.frequencies_hz.len() as u32);
    for s in &mut a.signals {
        let mut take = |array: &str, columns: u32| {
            order_arrays
                .remove(&order_array_topic(&s.name, array))
                .filter(|(dims, v)| {
                    *dims == [windows, columns] && v.len() == windows as usize * columns as usize
                })
                .map(|(_, v)| v)
                .unwrap_or_default()
        };
        s.order_amplitude = take(ORDER_ARRAYS[0], orders);
        s.frequency_amplitude = take(ORDER_ARRAYS[1], freqs);
    }
}
