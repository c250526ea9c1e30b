//! Reads a gearbounce `.rrd` recording back: properties, config, summary,
//! the scalar traces, the interference arrays and the event log. Never
//! re-simulates.
//!
//! A finished recording ends in a footer whose manifest lists every chunk
//! with its entity path and byte range; only the chunks of the entities that
//! are asked for are decoded (the traces of a 100,000-step run in about
//! 0.13 s, against 1.4 to 2 s through the query engine). A file without a
//! manifest (written by another tool, or streamed) is read through
//! `rerun::dataframe` instead. Both paths yield the same columns: per
//! entity, its static component lists and its `step`-indexed component
//! lists.

use std::collections::{BTreeMap, HashMap};
use std::path::Path;
use std::sync::Arc;

use bytes::Bytes;
use half::slice::HalfFloatSliceExt as _;
use rayon::prelude::*;
use rerun::external::re_log_encoding::{read_chunks, RawRrdManifest, RrdManifest};
use rerun::log::{Chunk, ChunkId};
use rerun::TimelineName;

use rerun::dataframe::{ChunkStoreConfig, EntityPath, StoreKind};
use rerun::dataframe::{QueryEngine, QueryExpression, SparseFillStrategy};
use rerun::external::arrow::array::{
    Array, AsArray, Float16Array, Float32Array, Int64Array, ListArray, StringArray, UnionArray,
};
use rerun::external::arrow::datatypes::{Float64Type, UInt64Type};
use rerun::external::arrow::record_batch::RecordBatch;

use super::{ArchiveError, Archived, ArchivedRun, ArchivedSweep, LogEntry, ReadOptions};
use crate::record::rrd::{CONFIG_ENTITY, EVENTS_ENTITY, INTERFERENCE_ENTITY};
use crate::record::trace::SCALAR_TRACES;
use crate::record::TraceRow;
use crate::sim::RunSummary;

type Engine = QueryEngine<rerun::dataframe::StorageEngine>;

/// Where the component columns come from.
enum Source {
    /// Chunks decoded straight from the file, by entity path.
    Chunks(HashMap<String, Vec<Arc<Chunk>>>),
    /// A `rerun::dataframe` query engine over the whole file.
    Engine(Box<Engine>),
}

fn unreadable(path: &Path, message: impl std::fmt::Display) -> ArchiveError {
    ArchiveError::Unreadable {
        path: path.to_path_buf(),
        message: message.to_string(),
    }
}

/// The entities a reader needs; everything else (the contact plane, the
/// markers, the line states) is never decoded on the manifest path.
fn wanted_entities(options: ReadOptions) -> Vec<String> {
    let mut e: Vec<&str> = SCALAR_TRACES.iter().map(|t| t.0).collect();
    e.extend([
        PROPERTIES_ENTITY,
        DESIGN_ENTITY,
        CONFIG_ENTITY,
        EVENTS_ENTITY,
    ]);
    if options.interference {
        e.push(INTERFERENCE_ENTITY);
    }
    e.into_iter().map(str::to_string).collect()
}

const PROPERTIES_ENTITY: &str = "/__properties/gearbounce";
const DESIGN_ENTITY: &str = "/__properties/design";

impl Source {
    fn open(path: &Path, options: ReadOptions) -> Result<Source, ArchiveError> {
        Source::open_entities(path, &wanted_entities(options))
    }

    /// Decodes only the chunks of the `wanted` entities when the file has a
    /// chunk manifest; otherwise opens a query engine over the whole file.
    fn open_entities(path: &Path, wanted: &[String]) -> Result<Source, ArchiveError> {
        if !path.exists() {
            return Err(ArchiveError::Missing(path.to_path_buf()));
        }
        let bytes = std::fs::read(path).map_err(|e| unreadable(path, e))?;
        // A file with no footer, or one that does not parse as one, goes to the
        // dataframe reader, which gives the decoder's own message.
        let Some(manifest) = recording_manifest(&bytes) else {
            return Ok(Source::Engine(Box::new(open_engine(path)?)));
        };
        let ids: Vec<ChunkId> = manifest
            .col_chunk_entity_path_raw()
            .iter()
            .zip(manifest.col_chunk_ids())
            .filter(|(e, _)| e.is_some_and(|e| wanted.iter().any(|w| w == e)))
            .map(|(_, id)| *id)
            .collect();
        let bytes = Bytes::from(bytes);
        // Chunks decode independently: split the list over the cores.
        let per_thread = ids
            .len()
            .div_ceil(rayon::current_num_threads().max(1))
            .max(1);
        let groups: Vec<Result<Vec<Arc<Chunk>>, String>> = ids
            .par_chunks(per_thread)
            .map(|group| {
                futures_executor::block_on(read_chunks(&bytes, &manifest, group))
                    .map_err(|e| e.to_string())
            })
            .collect();
        let mut by_entity: HashMap<String, Vec<Arc<Chunk>>> = HashMap::new();
        for group in groups {
            for chunk in group.map_err(|e| unreadable(path, e))? {
                by_entity
                    .entry(chunk.entity_path().to_string())
                    .or_default()
                    .push(chunk);
            }
        }
        Ok(Source::Chunks(by_entity))
    }

    /// The static component lists of an entity, keyed by field name (the
    /// part of the component name after the last `:`).
    fn statics(&self, entity: &str) -> Vec<(String, ListArray)> {
        let key = |name: &str| name.rsplit(':').next().unwrap_or(name).to_string();
        match self {
            Source::Chunks(map) => map
                .get(entity)
                .into_iter()
                .flatten()
                .filter(|c| c.is_static())
                .flat_map(|c| {
                    c.components()
                        .0
                        .values()
                        .map(|col| {
                            (
                                key(col.descriptor.component.as_str()),
                                col.list_array.clone(),
                            )
                        })
                        .collect::<Vec<_>>()
                })
                .collect(),
            Source::Engine(engine) => query(engine, entity, false)
                .iter()
                .flat_map(|b| {
                    let schema = b.schema();
                    schema
                        .fields()
                        .iter()
                        .enumerate()
                        .filter_map(|(i, f)| {
                            let list = b.column(i).as_any().downcast_ref::<ListArray>()?;
                            Some((key(f.name()), list.clone()))
                        })
                        .collect::<Vec<_>>()
                })
                .collect(),
        }
    }

    /// The `step` index and the component list of every temporal block of
    /// an entity's component (`suffix` is its `Archetype:field` name).
    fn temporal(&self, entity: &str, suffix: &str) -> Vec<(Vec<i64>, ListArray)> {
        match self {
            Source::Chunks(map) => {
                let step = TimelineName::from("step");
                let name = suffix.trim_start_matches(':');
                map.get(entity)
                    .into_iter()
                    .flatten()
                    .filter(|c| !c.is_static())
                    .filter_map(|c| {
                        let steps = c.timelines().get(&step)?.times_raw().to_vec();
                        let col = c
                            .components()
                            .0
                            .values()
                            .find(|col| col.descriptor.component.as_str() == name)?;
                        Some((steps, col.list_array.clone()))
                    })
                    .collect()
            }
            Source::Engine(engine) => query(engine, entity, true)
                .iter()
                .filter_map(|b| {
                    let list = column(b, suffix)?.as_any().downcast_ref::<ListArray>()?;
                    Some((steps_of(b), list.clone()))
                })
                .collect(),
        }
    }

    /// The eight scalar traces under `prefix` (empty for a run), aligned on
    /// the step index, one row per instant at `step · time_step_s`.
    fn scalar_rows(&self, prefix: &str, time_step_s: f64) -> Vec<TraceRow> {
        let mut rows: BTreeMap<i64, TraceRow> = BTreeMap::new();
        for (k, (entity, ..)) in SCALAR_TRACES.iter().enumerate() {
            let entity = format!("{prefix}{entity}");
            for (steps, list) in self.temporal(&entity, ":Scalars:scalars") {
                for (s, v) in steps.iter().zip(first_f64(&list)) {
                    let Some(v) = v else { continue };
                    let row = rows.entry(*s).or_default();
                    row.step = *s as u64;
                    row.time_s = *s as f64 * time_step_s;
                    row.set_scalar_in_trace_units(k, v);
                }
            }
        }
        rows.into_values().collect()
    }

    /// Every static text field of an entity, keyed by field name.
    fn static_texts(&self, entity: &str) -> BTreeMap<String, String> {
        let mut out = BTreeMap::new();
        for (key, list) in self.statics(entity) {
            if let Some(text) = (0..list.len()).find_map(|i| text_at(&list, i)) {
                out.entry(key).or_insert(text);
            }
        }
        out
    }

    /// The stored config (TOML), empty when there is none.
    fn config_toml(&self) -> String {
        self.static_texts(CONFIG_ENTITY)
            .remove("text")
            .unwrap_or_default()
    }

    /// Every static number of an entity, keyed by field name.
    fn static_scalars(&self, entity: &str) -> Vec<(String, f64)> {
        let mut out: Vec<(String, f64)> = self
            .statics(entity)
            .into_iter()
            .filter_map(|(key, list)| {
                first_f64(&list)
                    .first()
                    .copied()
                    .flatten()
                    .map(|v| (key, v))
            })
            .collect();
        out.sort_by(|a, b| a.0.cmp(&b.0));
        out
    }
}

/// The chunk manifest of the recording (not the blueprint) in a finished
/// file's footer.
fn recording_manifest(bytes: &[u8]) -> Option<RrdManifest> {
    RawRrdManifest::from_rrd_bytes(bytes)
        .ok()?
        .into_iter()
        .find(|m| m.store_id.kind() == StoreKind::Recording)
        .and_then(|raw| RrdManifest::try_new(&raw).ok())
}

/// What one entity of a recording costs on disk.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct EntitySize {
    /// Entity path.
    pub entity: String,
    /// Number of chunks.
    pub chunks: u64,
    /// Number of temporal rows over all its chunks (instants it was logged
    /// at; static data is not counted).
    pub rows: u64,
    /// Bytes on disk (compressed chunk payloads), bytes.
    pub bytes_on_disk: u64,
    /// Bytes once decompressed (Arrow IPC), bytes.
    pub bytes_uncompressed: u64,
}

/// The disk cost of each entity of a finished `.rrd`, from its footer
/// manifest, largest first.
pub fn entity_sizes(path: &Path) -> Result<Vec<EntitySize>, ArchiveError> {
    if !path.exists() {
        return Err(ArchiveError::Missing(path.to_path_buf()));
    }
    let bytes = std::fs::read(path).map_err(|e| unreadable(path, e))?;
    let manifest = recording_manifest(&bytes).ok_or_else(|| {
        unreadable(
            path,
            "no chunk manifest in the footer (an unfinished file?)",
        )
    })?;
    let mut by_entity: BTreeMap<String, EntitySize> = BTreeMap::new();
    for (i, entity) in manifest.col_chunk_entity_path_raw().iter().enumerate() {
        let entity = entity.unwrap_or_default().to_string();
        let e = by_entity.entry(entity.clone()).or_insert(EntitySize {
            entity,
            chunks: 0,
            rows: 0,
            bytes_on_disk: 0,
            bytes_uncompressed: 0,
        });
        e.chunks += 1;
        if !manifest.col_chunk_is_static_raw().value(i) {
            e.rows += manifest.col_chunk_num_rows().get(i).copied().unwrap_or(0);
        }
        e.bytes_on_disk += manifest.col_chunk_byte_size().get(i).copied().unwrap_or(0);
        e.bytes_uncompressed += manifest
            .col_chunk_byte_size_uncompressed()
            .get(i)
            .copied()
            .unwrap_or(0);
    }
    let mut out: Vec<EntitySize> = by_entity.into_values().collect();
    out.sort_by_key(|e| std::cmp::Reverse(e.bytes_on_disk));
    Ok(out)
}

fn open_engine(path: &Path) -> Result<Engine, ArchiveError> {
    let engines = QueryEngine::from_rrd_filepath(&ChunkStoreConfig::DEFAULT, path)
        .map_err(|e| unreadable(path, format!("{e:#}")))?;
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
fn first_f64(list: &ListArray) -> Vec<Option<f64>> {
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

/// The first string of list entry `i`, if any.
fn text_at(list: &ListArray, i: usize) -> Option<String> {
    if list.is_null(i) {
        return None;
    }
    let v = list.value(i);
    let s = v.as_any().downcast_ref::<StringArray>()?;
    (!s.is_empty()).then(|| s.value(0).to_string())
}

/// Reads a run recording (an error for a sweep).
pub fn read_run(path: &Path) -> Result<ArchivedRun, ArchiveError> {
    read(path)?.into_run(path)
}

/// Reads a run or sweep recording.
pub fn read(path: &Path) -> Result<Archived, ArchiveError> {
    read_with(path, ReadOptions::ALL)
}

/// The scalar traces of one point of a sweep written with `--detail`, whose
/// entities sit under `prefix` (`/detail/3000N/up/800Hz`), one row per
/// instant, timed with the stored config's step; an empty list when the
/// sweep holds no such point.
pub fn read_point_trace(path: &Path, prefix: &str) -> Result<Vec<TraceRow>, ArchiveError> {
    let mut wanted: Vec<String> = SCALAR_TRACES
        .iter()
        .map(|t| format!("{prefix}{}", t.0))
        .collect();
    wanted.push(CONFIG_ENTITY.to_string());
    let source = Source::open_entities(path, &wanted)?;
    // The time step of every point is the sweep config's.
    let time_step_s = source
        .config_toml()
        .parse::<toml::Table>()
        .ok()
        .and_then(|t| t.get("run")?.get("time_step_s")?.as_float())
        .ok_or_else(|| ArchiveError::NotGearbounce {
            path: path.to_path_buf(),
            why: "its stored config has no run.time_step_s".to_string(),
        })?;
    Ok(source.scalar_rows(prefix, time_step_s))
}

/// [`read`], reading only what `options` asks for.
pub fn read_with(path: &Path, options: ReadOptions) -> Result<Archived, ArchiveError> {
    read_from(path, Source::open(path, options)?, options)
}

/// [`read_with`] through `rerun::dataframe` whatever the file holds: the
/// reference the manifest path is tested against.
pub fn read_with_dataframe(path: &Path, options: ReadOptions) -> Result<Archived, ArchiveError> {
    if !path.exists() {
        return Err(ArchiveError::Missing(path.to_path_buf()));
    }
    read_from(path, Source::Engine(Box::new(open_engine(path)?)), options)
}

fn read_from(path: &Path, source: Source, options: ReadOptions) -> Result<Archived, ArchiveError> {
    let not_ours = |why: &str| ArchiveError::NotGearbounce {
        path: path.to_path_buf(),
        why: why.to_string(),
    };
    let mut texts = source.static_texts(PROPERTIES_ENTITY);
    let mut take = |field: &str| texts.remove(field);
    let kind = take("kind").ok_or_else(|| not_ours("it has no gearbounce properties"))?;
    let version = take("gearbounce_version").unwrap_or_default();
    super::check_version(path, &version)?;
    let config_toml = source.config_toml();
    if kind == "sweep" {
        let points = take("points_json").ok_or_else(|| not_ours("a sweep without points"))?;
        return Ok(Archived::Sweep(ArchivedSweep {
            variant: take("variant").unwrap_or_default(),
            gearbounce_version: version,
            config_toml,
            points: serde_json::from_str(&points)
                .map_err(|e| unreadable(path, format!("sweep points: {e}")))?,
            detail: take("detail").is_some_and(|d| d == "every point"),
        }));
    }
    let summary_json = take("summary_json").ok_or_else(|| not_ours("it has no summary"))?;
    let summary: RunSummary = serde_json::from_str(&summary_json)
        .map_err(|e| unreadable(path, format!("summary: {e}")))?;
    let rows = source.scalar_rows("", summary.time_step_s);
    // Interference tensors.
    let mut interference_um: BTreeMap<i64, Vec<f32>> = BTreeMap::new();
    let mut shape = (0usize, 0usize);
    let tensors = if options.interference {
        source.temporal(INTERFERENCE_ENTITY, ":Tensor:data")
    } else {
        Vec::new()
    };
    for (steps, list) in tensors {
        for (i, s) in steps.iter().enumerate() {
            if let Some((dims, values)) = tensor_at(&list, i) {
                shape = dims;
                interference_um.insert(*s, values);
            }
        }
    }
    // Event log.
    let mut log = Vec::new();
    let texts_of = source.temporal(EVENTS_ENTITY, ":TextLog:text");
    let levels_of = source.temporal(EVENTS_ENTITY, ":TextLog:level");
    for (block, (steps, texts)) in texts_of.iter().enumerate() {
        let levels = levels_of.get(block).map(|(_, l)| l);
        for (i, s) in steps.iter().enumerate() {
            if let Some(text) = text_at(texts, i) {
                log.push(LogEntry {
                    step: *s as u64,
                    level: levels.and_then(|l| text_at(l, i)).unwrap_or_default(),
                    text,
                });
            }
        }
    }
    log.sort_by_key(|e| e.step);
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
        design: source.static_scalars(DESIGN_ENTITY),
        summary,
        rows,
        interference_shape: shape,
        interference_um: interference_um.into_values().collect(),
        log,
    })))
}

/// Row `i` of a `Tensor:data` list: its (lines, slices) shape and values.
fn tensor_at(list: &ListArray, i: usize) -> Option<((usize, usize), Vec<f32>)> {
    if list.is_null(i) {
        return None;
    }
    let v = list.value(i);
    let st = v.as_struct_opt()?;
    if st.is_empty() {
        return None;
    }
    let dims = st.column(0).as_list_opt::<i32>()?.value(0);
    let d = dims.as_primitive_opt::<UInt64Type>()?;
    if d.len() != 2 {
        return None;
    }
    // The buffer is a union; take its F16 (or F32) child.
    let u = st
        .column(st.num_columns() - 1)
        .as_any()
        .downcast_ref::<UnionArray>()?;
    let values = u
        .child(u.type_id(0))
        .as_list_opt::<i32>()?
        .value(u.value_offset(0));
    let out = if let Some(h) = values.as_any().downcast_ref::<Float16Array>() {
        let mut f = vec![0.0f32; h.len()];
        h.values().convert_to_f32_slice(&mut f);
        f
    } else {
        values
            .as_any()
            .downcast_ref::<Float32Array>()?
            .values()
            .to_vec()
    };
    Some(((d.value(0) as usize, d.value(1) as usize), out))
}
