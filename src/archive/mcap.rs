//! Reads a gearbounce `.mcap` recording back with the `mcap` crate: the
//! design metadata, the config attachment, the final summary, the scalar
//! traces, the interference arrays and the event log of a run, or the
//! points of a sweep. Never re-simulates.

use std::collections::BTreeMap;
use std::path::Path;

use super::{ArchiveError, Archived, ArchivedRun, ArchivedSweep, LogEntry, ReadOptions};
use crate::record::mcap::{CdrReader, EVENTS_TOPIC, INTERFERENCE_TOPIC, SUMMARY_TOPIC};
use crate::record::trace::SCALAR_TRACES;
use crate::record::TraceRow;
use crate::sim::RunSummary;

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
    if !path.exists() {
        return Err(ArchiveError::Missing(path.to_path_buf()));
    }
    let bad = |message: String| ArchiveError::Unreadable {
        path: path.to_path_buf(),
        message,
    };
    let not_ours = |why: &str| ArchiveError::NotGearbounce {
        path: path.to_path_buf(),
        why: why.to_string(),
    };
    let bytes = std::fs::read(path).map_err(|e| bad(e.to_string()))?;
    let summary = mcap::Summary::read(&bytes)
        .map_err(|e| bad(e.to_string()))?
        .ok_or_else(|| bad("no summary section (the file was not finished)".into()))?;
    // Design metadata and the config attachment, through the summary's indexes.
    let mut design = Vec::new();
    let mut version = String::new();
    let mut variant = String::new();
    for index in &summary.metadata_indexes {
        let m = mcap::read::metadata(&bytes, index).map_err(|e| bad(e.to_string()))?;
        if m.name == "design" {
            for (k, v) in &m.metadata {
                match k.as_str() {
                    "gearbounce_version" => version = v.clone(),
                    "variant" => variant = v.clone(),
                    _ => {
                        if let Ok(x) = v.parse::<f64>() {
                            design.push((k.clone(), x));
                        }
                    }
                }
            }
        }
    }
    if variant.is_empty() {
        return Err(not_ours("it has no gearbounce design metadata"));
    }
    super::check_version(path, &version)?;
    let mut config_toml = String::new();
    for index in &summary.attachment_indexes {
        if index.name == "config.toml" {
            let a = mcap::read::attachment(&bytes, index).map_err(|e| bad(e.to_string()))?;
            config_toml = String::from_utf8_lossy(&a.data).into_owned();
        }
    }
    let topics: BTreeMap<&str, usize> = SCALAR_TRACES
        .iter()
        .enumerate()
        .map(|(k, t)| (t.0, k))
        .collect();
    let mut rows: BTreeMap<u64, TraceRow> = BTreeMap::new();
    let mut interference: BTreeMap<u64, Vec<f32>> = BTreeMap::new();
    let mut shape = (0usize, 0usize);
    let mut log_raw = Vec::new();
    let mut summary_json = None;
    let stream = mcap::MessageStream::new(&bytes).map_err(|e| bad(e.to_string()))?;
    for m in stream {
        let m = m.map_err(|e| bad(e.to_string()))?;
        let topic = m.channel.topic.as_str();
        let mut r = CdrReader::new(&m.data).ok_or_else(|| bad(format!("{topic}: not CDR")))?;
        let malformed = || bad(format!("{topic}: malformed message"));
        if let Some(&k) = topics.get(topic) {
            r.layout().ok_or_else(malformed)?;
            let v = *r
                .f64s()
                .ok_or_else(malformed)?
                .first()
                .ok_or_else(malformed)?;
            // Sample k sits at time k·dt; the step number is recovered below.
            rows.entry(m.log_time)
                .or_default()
                .set_scalar_in_trace_units(k, v);
        } else if topic == INTERFERENCE_TOPIC && options.interference {
            let dims = r.layout().ok_or_else(malformed)?;
            if let [(_, l), (_, s)] = dims.as_slice() {
                shape = (*l as usize, *s as usize);
            }
            interference.insert(m.log_time, r.f32s().ok_or_else(malformed)?);
        } else if topic == EVENTS_TOPIC {
            let _sec = r.u32().ok_or_else(malformed)?;
            let _nanosec = r.u32().ok_or_else(malformed)?;
            let level = r.u8().ok_or_else(malformed)?;
            let _name = r.string().ok_or_else(malformed)?;
            let text = r.string().ok_or_else(malformed)?;
            log_raw.push((m.log_time, if level >= 30 { "WARN" } else { "INFO" }, text));
        } else if topic == SUMMARY_TOPIC {
            summary_json = Some(r.string().ok_or_else(malformed)?);
        }
    }
    let json: serde_json::Value = serde_json::from_str(
        &summary_json.ok_or_else(|| not_ours("it has no gearbounce summary message"))?,
    )
    .map_err(|e| bad(format!("summary: {e}")))?;
    if json["kind"].as_str() == Some("sweep") {
        return Ok(Archived::Sweep(ArchivedSweep {
            variant,
            gearbounce_version: version,
            config_toml,
            points: serde_json::from_value(json["points"].clone())
                .map_err(|e| bad(format!("sweep points: {e}")))?,
            detail: false,
        }));
    }
    let run_summary: RunSummary = serde_json::from_value(json["summary"].clone())
        .map_err(|e| bad(format!("summary: {e}")))?;
    let dt_ns = run_summary.time_step_s * 1e9;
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
        kind: json["kind"].as_str().unwrap_or("run").to_string(),
        status: json["status"].as_str().unwrap_or_default().to_string(),
        variant,
        gearbounce_version: version,
        rerun_version: String::new(),
        config_toml,
        design,
        summary: run_summary,
        rows,
        interference_shape: shape,
        interference_um: interference.into_values().collect(),
        log: log_raw
            .into_iter()
            .map(|(t, level, text)| LogEntry {
                step: step_of(t),
                level: level.to_string(),
                text,
            })
            .collect(),
    })))
}
