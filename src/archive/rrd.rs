//! Reads a gearbounce `.rrd` recording back through `rerun::dataframe`:
//! properties, config, summary, the scalar traces, the interference arrays
//! and the event log. Never re-simulates.

use std::collections::BTreeMap;
use std::path::Path;

use rerun::dataframe::{ChunkStoreConfig, EntityPath, StoreKind};
use rerun::dataframe::{QueryEngine, QueryExpression, SparseFillStrategy};
use rerun::external::arrow::array::{
    Array, AsArray, Float32Array, Int64Array, ListArray, StringArray,
};
use rerun::external::arrow::datatypes::Float64Type;
use rerun::external::arrow::record_batch::RecordBatch;

use super::{ArchiveError, Archived, ArchivedRun, ArchivedSweep, LogEntry, ReadOptions};
use crate::record::rrd::{CONFIG_ENTITY, EVENTS_ENTITY, INTERFERENCE_ENTITY};
use crate::record::trace::SCALAR_TRACES;
use crate::record::TraceRow;
use crate::sim::RunSummary;

type Engine = QueryEngine<rerun::dataframe::StorageEngine>;

fn open(path: &Path) -> Result<Engine, ArchiveError> {
    if !path.exists() {
        return Err(ArchiveError::Missing(path.to_path_buf()));
    }
    let engines =
        QueryEngine::from_rrd_filepath(&ChunkStoreConfig::DEFAULT, path).map_err(|e| {
            ArchiveError::Unreadable {
                path: path.to_path_buf(),
                message: format!("{e:#}"),
            }
        })?;
    engines
        .into_iter()
        .find(|(id, _)| id.kind() == StoreKind::Recording)
        .map(|(_, e)| e)
        .ok_or_else(|| ArchiveError::NotGearbounce {
            path: path.to_path_buf(),
            why: "it holds no recording".to_string(),
        })
}

/// All rows of one entity on the `step` timeline (or its static data when
/// `index` is false), as record batches.
fn query(engine: &Engine, entity: &str, index: bool) -> Vec<RecordBatch> {
    let mut contents = BTreeMap::new();
    contents.insert(EntityPath::from(entity), None);
    let q = QueryExpression {
        view_contents: Some(rerun::dataframe::ViewContentsSelector(contents)),
        filtered_index: index.then(|| "step".into()),
        sparse_fill_strategy: SparseFillStrategy::None,
        ..Default::default()
    };
    engine.query(q).into_batch_iter().collect()
}

fn column<'a>(batch: &'a RecordBatch, suffix: &str) -> Option<&'a dyn Array> {
    let schema = batch.schema();
    let i = schema
        .fields()
        .iter()
        .position(|f| f.name().ends_with(suffix))?;
    Some(batch.column(i).as_ref())
}

fn steps_of(batch: &RecordBatch) -> Vec<i64> {
    column(batch, "step")
        .and_then(|c| c.as_any().downcast_ref::<Int64Array>())
        .map(|a| a.values().to_vec())
        .unwrap_or_default()
}

/// First value of each list entry of a list-of-f64 column.
fn first_f64(list: &dyn Array) -> Vec<Option<f64>> {
    let Some(list) = list.as_any().downcast_ref::<ListArray>() else {
        return Vec::new();
    };
    (0..list.len())
        .map(|i| {
            if list.is_null(i) {
                return None;
            }
            let v = list.value(i);
            v.as_primitive_opt::<Float64Type>()
                .filter(|a| !a.is_empty())
                .map(|a| a.value(0))
        })
        .collect()
}

/// Every static text field of an entity, keyed by field name (the part of
/// the column name after the last `:`), read in one query.
fn static_texts(engine: &Engine, entity: &str) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    for b in query(engine, entity, false) {
        let schema = b.schema();
        for (c, f) in schema.fields().iter().enumerate() {
            let Some(list) = b.column(c).as_any().downcast_ref::<ListArray>() else {
                continue;
            };
            let key = f.name().rsplit(':').next().unwrap_or(f.name()).to_string();
            let text = (0..list.len()).filter(|&i| !list.is_null(i)).find_map(|i| {
                let v = list.value(i);
                let s = v.as_any().downcast_ref::<StringArray>()?;
                (!s.is_empty()).then(|| s.value(0).to_string())
            });
            if let Some(text) = text {
                out.entry(key).or_insert(text);
            }
        }
    }
    out
}

fn static_scalars(engine: &Engine, entity: &str) -> Vec<(String, f64)> {
    let mut out = Vec::new();
    for b in query(engine, entity, false) {
        let schema = b.schema();
        for (i, f) in schema.fields().iter().enumerate() {
            let name = f.name();
            let key = name.rsplit(':').next().unwrap_or(name).to_string();
            if let Some(Some(v)) = first_f64(b.column(i).as_ref()).first() {
                out.push((key, *v));
            }
        }
    }
    out
}

/// Reads a run recording (an error for a sweep).
pub fn read_run(path: &Path) -> Result<ArchivedRun, ArchiveError> {
    match read(path)? {
        Archived::Run(r) => Ok(*r),
        Archived::Sweep(_) => Err(ArchiveError::NotGearbounce {
            path: path.to_path_buf(),
            why: "it is a sweep recording, not a run".to_string(),
        }),
    }
}

/// Reads a run or sweep recording.
pub fn read(path: &Path) -> Result<Archived, ArchiveError> {
    read_with(path, ReadOptions::ALL)
}

/// [`read`], reading only what `options` asks for.
pub fn read_with(path: &Path, options: ReadOptions) -> Result<Archived, ArchiveError> {
    let engine = open(path)?;
    let not_ours = |why: &str| ArchiveError::NotGearbounce {
        path: path.to_path_buf(),
        why: why.to_string(),
    };
    let props = "/__properties/gearbounce";
    let mut texts = static_texts(&engine, props);
    let mut take = |field: &str| texts.remove(field);
    let kind = take("kind").ok_or_else(|| not_ours("it has no gearbounce properties"))?;
    let version = take("gearbounce_version").unwrap_or_default();
    super::check_version(path, &version)?;
    if kind == "sweep" {
        let points = take("points_json").ok_or_else(|| not_ours("a sweep without points"))?;
        return Ok(Archived::Sweep(ArchivedSweep {
            variant: take("variant").unwrap_or_default(),
            gearbounce_version: version,
            config_toml: static_texts(&engine, CONFIG_ENTITY)
                .remove("text")
                .unwrap_or_default(),
            points: serde_json::from_str(&points).map_err(|e| ArchiveError::Unreadable {
                path: path.to_path_buf(),
                message: format!("sweep points: {e}"),
            })?,
        }));
    }
    let summary_json = take("summary_json").ok_or_else(|| not_ours("it has no summary"))?;
    let summary: RunSummary =
        serde_json::from_str(&summary_json).map_err(|e| ArchiveError::Unreadable {
            path: path.to_path_buf(),
            message: format!("summary: {e}"),
        })?;
    let config_toml = static_texts(&engine, CONFIG_ENTITY)
        .remove("text")
        .unwrap_or_default();
    // Scalar traces, aligned on the step index.
    let mut rows: BTreeMap<i64, TraceRow> = BTreeMap::new();
    for (k, (entity, ..)) in SCALAR_TRACES.iter().enumerate() {
        for b in query(&engine, entity, true) {
            let steps = steps_of(&b);
            let Some(c) = column(&b, ":Scalars:scalars") else {
                continue;
            };
            for (s, v) in steps.iter().zip(first_f64(c)) {
                let Some(v) = v else { continue };
                let row = rows.entry(*s).or_default();
                row.step = *s as u64;
                row.time_s = *s as f64 * summary.time_step_s;
                row.set_scalar_in_trace_units(k, v);
            }
        }
    }
    // Interference tensors.
    let mut interference_um: BTreeMap<i64, Vec<f32>> = BTreeMap::new();
    let mut shape = (0usize, 0usize);
    let tensors = if options.interference {
        query(&engine, INTERFERENCE_ENTITY, true)
    } else {
        Vec::new()
    };
    for b in tensors {
        let steps = steps_of(&b);
        let Some(c) = column(&b, ":Tensor:data") else {
            continue;
        };
        let Some(list) = c.as_any().downcast_ref::<ListArray>() else {
            continue;
        };
        for (i, s) in steps.iter().enumerate() {
            if list.is_null(i) {
                continue;
            }
            let v = list.value(i);
            let Some(st) = v.as_struct_opt() else {
                continue;
            };
            if st.is_empty() {
                continue;
            }
            let dims = st.column(0).as_list_opt::<i32>().map(|l| l.value(0));
            if let Some(d) = dims
                .as_ref()
                .and_then(|d| d.as_primitive_opt::<rerun::external::arrow::datatypes::UInt64Type>())
            {
                if d.len() == 2 {
                    shape = (d.value(0) as usize, d.value(1) as usize);
                }
            }
            // The buffer is a union; take its F32 child.
            let buffer = st.column(st.num_columns() - 1);
            if let Some(u) = buffer
                .as_any()
                .downcast_ref::<rerun::external::arrow::array::UnionArray>()
            {
                let tid = u.type_id(0);
                let off = u.value_offset(0);
                let child = u.child(tid);
                if let Some(l) = child.as_list_opt::<i32>() {
                    let vals = l.value(off);
                    if let Some(f) = vals.as_any().downcast_ref::<Float32Array>() {
                        interference_um.insert(*s, f.values().to_vec());
                    }
                }
            }
        }
    }
    // Event log.
    let mut log = Vec::new();
    for b in query(&engine, EVENTS_ENTITY, true) {
        let steps = steps_of(&b);
        let texts = column(&b, ":TextLog:text")
            .and_then(|c| c.as_any().downcast_ref::<ListArray>().cloned());
        let levels = column(&b, ":TextLog:level")
            .and_then(|c| c.as_any().downcast_ref::<ListArray>().cloned());
        for (i, s) in steps.iter().enumerate() {
            let text_of = |l: &Option<ListArray>| -> Option<String> {
                let l = l.as_ref()?;
                if l.is_null(i) {
                    return None;
                }
                let v = l.value(i);
                let s = v.as_any().downcast_ref::<StringArray>()?;
                (!s.is_empty()).then(|| s.value(0).to_string())
            };
            if let Some(text) = text_of(&texts) {
                log.push(LogEntry {
                    step: *s as u64,
                    level: text_of(&levels).unwrap_or_default(),
                    text,
                });
            }
        }
    }
    let status = take("status").unwrap_or_default();
    let variant = take("variant").unwrap_or_default();
    let rerun_version = take("rerun_version").unwrap_or_default();
    Ok(Archived::Run(Box::new(ArchivedRun {
        kind,
        status,
        variant,
        gearbounce_version: version,
        rerun_version,
        config_toml,
        design: static_scalars(&engine, "/__properties/design"),
        summary,
        rows: rows.into_values().collect(),
        interference_shape: shape,
        interference_um: interference_um.into_values().collect(),
        log,
    })))
}
