//! Reads a gearbounce `.rrd` recording back: properties, config, summary,
//! the scalar traces, the interference arrays and the event log. Never
//! re-simulates.
//!
//! A finished recording ends in a footer whose manifest lists every chunk
//! with its entity path and byte range; only the chunks of the entities that
//! are asked for are decoded (the traces of a 100,000-step run in about
//! 0.13 s, against 1.4 to 2 s through the query engine). Every gearbounce
//! recording has that footer once finished, so a file without one was cut
//! short: it is decoded message by message as far as it goes and reported
//! as truncated. `rerun::dataframe` reads the same columns for tests
//! ([`read_with_dataframe`]). All paths yield, per entity, its static
//! component lists and its `step`-indexed component lists.

use std::collections::{BTreeMap, HashMap};
use std::path::Path;
use std::sync::Arc;

use bytes::Bytes;
use rayon::prelude::*;
use rerun::external::re_log_encoding::{read_chunks, DecoderApp};
use rerun::log::{Chunk, ChunkId, LogMsg};
use rerun::{StoreKind, TimelineName};

use rerun::dataframe::{ChunkStoreConfig, EntityPath};
use rerun::dataframe::{QueryEngine, QueryExpression, SparseFillStrategy};
use rerun::external::arrow::array::{Array, AsArray, Int64Array, ListArray, StringArray};
use rerun::external::arrow::datatypes::Float64Type;
use rerun::external::arrow::record_batch::RecordBatch;

use crate::format::read::{
    ArchiveError, Archived, ArchivedOrders, ArchivedRun, ArchivedSweep, LogEntry, ReadOptions,
};
use crate::format::rrd::{recording_manifest, scan_frames, tensor_at, tensor_f64_at};
use crate::schema::{
    key, order_array_entity, property_entity, TraceRow, BACK_INTERFERENCE, CONFIG_ENTITY, EVENTS,
    INTERFERENCE, ORDERS, ORDER_ARRAYS, PROPERTY_DESIGN, PROPERTY_GEARBOUNCE, SCALAR_TRACES,
};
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
    ArchiveError::unreadable(path, message)
}

/// The entities a reader needs; everything else (the contact plane, the
/// markers, the line states) is never decoded on the manifest path.
fn wanted_entities(options: ReadOptions) -> Vec<String> {
    let mut e: Vec<String> = SCALAR_TRACES.iter().map(|t| t.path.to_string()).collect();
    e.extend([
        property_entity(PROPERTY_GEARBOUNCE),
        property_entity(PROPERTY_DESIGN),
        CONFIG_ENTITY.to_string(),
        EVENTS.to_string(),
    ]);
    if options.interference {
        e.push(INTERFERENCE.to_string());
        e.push(BACK_INTERFERENCE.to_string());
    }
    // Every signal's order-analysis arrays (a prefix: the names vary).
    e.push(format!("{ORDERS}/data/"));
    e
}

/// Whether `entity` is one of `wanted`: equal to an entry, or under one
/// that ends in `/`.
fn is_wanted(wanted: &[String], entity: &str) -> bool {
    wanted
        .iter()
        .any(|w| w == entity || (w.ends_with('/') && entity.starts_with(w.as_str())))
}

impl Source {
    /// Decodes only the chunks of the `wanted` entities, through the chunk
    /// manifest when the file has its footer (the second value is false);
    /// otherwise message by message as far as the file goes (true: the
    /// file is truncated).
    fn from_bytes(
        bytes: Bytes,
        path: &Path,
        wanted: &[String],
    ) -> Result<(Source, bool), ArchiveError> {
        // Only frames that fit the file reach rerun's decoder: it allocates
        // what a frame claims before reading it.
        let frames = scan_frames(&bytes);
        let sound = &bytes[..frames.sound_len];
        let whole = frames.sound_len == bytes.len();
        let manifest = whole.then(|| recording_manifest(&bytes)).flatten();
        let Some(manifest) = manifest else {
            return Ok((Source::Chunks(decode_stream(sound, path, wanted)?), true));
        };
        let spans = manifest
            .col_chunk_byte_offset()
            .iter()
            .zip(manifest.col_chunk_byte_size());
        let ids: Vec<ChunkId> = manifest
            .col_chunk_entity_path_raw()
            .iter()
            .zip(manifest.col_chunk_ids())
            .zip(spans)
            .filter(|((e, _), _)| e.is_some_and(|e| is_wanted(wanted, e)))
            .map(|((_, id), span)| (*id, span))
            .map(|(id, (&start, &len))| {
                // A manifest that points anywhere but at a whole Arrow
                // message of this file is damaged.
                frames
                    .arrow_payloads
                    .contains(&(start, len))
                    .then_some(id)
                    .ok_or_else(|| {
                        ArchiveError::unreadable(
                            path,
                            format!("its footer's chunk manifest points at bytes {start}..{} that hold no chunk", start.saturating_add(len)),
                        )
                    })
            })
            .collect::<Result<_, _>>()?;
        // Chunks decode independently: split the list over the cores.
        let per_thread = ids
            .len()
            .div_ceil(rayon::current_num_threads().max(1))
            .max(1);
        let groups: Vec<_> = ids
            .par_chunks(per_thread)
            .map(|group| futures_executor::block_on(read_chunks(&bytes, &manifest, group)))
            .collect();
        let mut by_entity: HashMap<String, Vec<Arc<Chunk>>> = HashMap::new();
        for group in groups {
            for chunk in group.map_err(|e| ArchiveError::decode(path, e))? {
                by_entity
                    .entry(chunk.entity_path().to_string())
                    .or_default()
                    .push(chunk);
            }
        }
        Ok((Source::Chunks(by_entity), false))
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
        for (k, trace) in SCALAR_TRACES.iter().enumerate() {
            let entity = format!("{prefix}{}", trace.path);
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

/// The chunks of the `wanted` entities of the recording (not the
/// blueprint), decoded message by message from the start of a file that
/// has no footer, up to where it was cut; an error only when not even the
/// stream header can be decoded.
fn decode_stream(
    bytes: &[u8],
    path: &Path,
    wanted: &[String],
) -> Result<HashMap<String, Vec<Arc<Chunk>>>, ArchiveError> {
    let mut by_entity: HashMap<String, Vec<Arc<Chunk>>> = HashMap::new();
    for (n, msg) in DecoderApp::decode_lazy(bytes).enumerate() {
        let msg = match msg {
            Ok(m) => m,
            // The first message failing: not an rrd at all.
            Err(e) if n == 0 => return Err(ArchiveError::decode(path, e)),
            // Anything later: where the file was cut.
            Err(_) => break,
        };
        let LogMsg::ArrowMsg(store, arrow) = msg else {
            continue;
        };
        if store.kind() != StoreKind::Recording {
            continue;
        }
        let Ok(chunk) = Chunk::from_arrow_msg(&arrow) else {
            break;
        };
        let entity = chunk.entity_path().to_string();
        if is_wanted(wanted, &entity) {
            by_entity.entry(entity).or_default().push(Arc::new(chunk));
        }
    }
    Ok(by_entity)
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
pub fn entity_sizes(path: &Path, max_file_bytes: u64) -> Result<Vec<EntitySize>, ArchiveError> {
    let bytes = crate::format::read::read_regular(path, max_file_bytes)?;
    crate::format::read::guarded(path, "rerun's decoder", || sizes_of(&bytes, path))
}

fn sizes_of(bytes: &[u8], path: &Path) -> Result<Vec<EntitySize>, ArchiveError> {
    let manifest = recording_manifest(bytes).ok_or_else(|| ArchiveError::Truncated {
        path: path.to_path_buf(),
        why: "no chunk manifest in the footer: the file was cut short".to_string(),
    })?;
    let mut by_entity: BTreeMap<String, EntitySize> = BTreeMap::new();
    let is_static = manifest.col_chunk_is_static_raw();
    let rows = manifest.col_chunk_num_rows();
    let on_disk = manifest.col_chunk_byte_size();
    let uncompressed = manifest.col_chunk_byte_size_uncompressed();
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
        if i < is_static.len() && !is_static.value(i) {
            e.rows += rows.get(i).copied().unwrap_or(0);
        }
        e.bytes_on_disk += on_disk.get(i).copied().unwrap_or(0);
        e.bytes_uncompressed += uncompressed.get(i).copied().unwrap_or(0);
    }
    let mut out: Vec<EntitySize> = by_entity.into_values().collect();
    out.sort_by_key(|e| std::cmp::Reverse(e.bytes_on_disk));
    Ok(out)
}

fn open_engine(path: &Path) -> Result<Engine, ArchiveError> {
    let engines = QueryEngine::from_rrd_filepath(&ChunkStoreConfig::DEFAULT, path)
        .map_err(|e| ArchiveError::decode(path, e))?;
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
        .map(|t| format!("{prefix}{}", t.path))
        .collect();
    wanted.push(CONFIG_ENTITY.to_string());
    let bytes =
        crate::format::read::read_regular(path, crate::format::read::DEFAULT_MAX_FILE_BYTES)?;
    let (source, _) = Source::from_bytes(Bytes::from(bytes), path, &wanted)?;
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
    let bytes = crate::format::read::read_regular(path, options.max_file_bytes)?;
    read_owned(Bytes::from(bytes), path, options)
}

/// Reads an `.rrd` held in memory (`path` names it in messages).
pub fn read_bytes(
    bytes: &[u8],
    path: &Path,
    options: ReadOptions,
) -> Result<Archived, ArchiveError> {
    read_owned(Bytes::copy_from_slice(bytes), path, options)
}

fn read_owned(bytes: Bytes, path: &Path, options: ReadOptions) -> Result<Archived, ArchiveError> {
    crate::format::read::guarded(path, "rerun's decoder", || {
        let (source, truncated) = Source::from_bytes(bytes, path, &wanted_entities(options))?;
        read_from(path, source, options, truncated)
    })
}

/// [`read_with`] through `rerun::dataframe` whatever the file holds: the
/// reference the manifest path is tested against.
pub fn read_with_dataframe(path: &Path, options: ReadOptions) -> Result<Archived, ArchiveError> {
    crate::format::read::check_regular(path)?;
    read_from(
        path,
        Source::Engine(Box::new(open_engine(path)?)),
        options,
        false,
    )
}

/// The order map and waterfall of each of `a`'s signals, from their
/// tensors (left empty where the file has none).
fn fill_orders(source: &Source, a: &mut crate::sim::orders::OrderAnalysis) {
    let windows = a.speeds_hz.len();
    for s in &mut a.signals {
        for (array, columns) in [
            (ORDER_ARRAYS[0], a.orders.len()),
            (ORDER_ARRAYS[1], a.frequencies_hz.len()),
        ] {
            let entity = order_array_entity(&s.name, array);
            let values = source
                .statics(&entity)
                .iter()
                .filter(|(k, _)| k == "data")
                .find_map(|(_, list)| tensor_f64_at(list, 0))
                .filter(|(dims, _)| *dims == (windows, columns))
                .map(|(_, v)| v)
                .unwrap_or_default();
            if array == ORDER_ARRAYS[0] {
                s.order_amplitude = values;
            } else {
                s.frequency_amplitude = values;
            }
        }
    }
}

fn read_from(
    path: &Path,
    source: Source,
    options: ReadOptions,
    truncated: bool,
) -> Result<Archived, ArchiveError> {
    // What a file without its footer misses is reported as truncation.
    let missing = |why: &str| {
        if truncated {
            ArchiveError::Truncated {
                path: path.to_path_buf(),
                why: format!(
                    "the footer with the chunk index is missing, and so is what a finished file holds last ({why})"
                ),
            }
        } else {
            ArchiveError::NotGearbounce {
                path: path.to_path_buf(),
                why: why.to_string(),
            }
        }
    };
    let mut texts = source.static_texts(&property_entity(PROPERTY_GEARBOUNCE));
    let mut take = |field: &str| texts.remove(field);
    let kind = take(key::KIND).ok_or_else(|| missing("it has no gearbounce properties"))?;
    let version = take(key::GEARBOUNCE_VERSION).unwrap_or_default();
    crate::format::read::check_version(path, &version)?;
    let config_toml = source.config_toml();
    let status = take(key::STATUS).unwrap_or_else(|| "unknown".to_string());
    if kind == "study" {
        let json = take(key::STUDY_JSON).ok_or_else(|| missing("a study without its designs"))?;
        return Ok(Archived::Study(Box::new(
            serde_json::from_str(&json).map_err(|e| unreadable(path, format!("study: {e}")))?,
        )));
    }
    if kind == "tour" {
        let json =
            take(key::CHAPTERS_JSON).ok_or_else(|| missing("a tour without its chapters"))?;
        return Ok(Archived::Tour(
            serde_json::from_str(&json).map_err(|e| unreadable(path, format!("chapters: {e}")))?,
        ));
    }
    if kind == "orders" {
        let json =
            take(key::ORDERS_JSON).ok_or_else(|| missing("an order analysis without its axes"))?;
        let mut runup: crate::sim::orders::TableRunup =
            serde_json::from_str(&json).map_err(|e| unreadable(path, format!("orders: {e}")))?;
        fill_orders(&source, &mut runup.orders);
        return Ok(Archived::Orders(Box::new(ArchivedOrders {
            variant: take(key::VARIANT).unwrap_or_default(),
            gearbounce_version: version,
            status,
            runup,
        })));
    }
    if kind == "sweep" {
        let points = take(key::POINTS_JSON).ok_or_else(|| missing("a sweep without points"))?;
        return Ok(Archived::Sweep(ArchivedSweep {
            variant: take(key::VARIANT).unwrap_or_default(),
            gearbounce_version: version,
            config_toml,
            points: serde_json::from_str(&points)
                .map_err(|e| unreadable(path, format!("sweep points: {e}")))?,
            detail: take(key::DETAIL).is_some_and(|d| d == "every point"),
            status,
            truncated,
        }));
    }
    let summary_json = take(key::SUMMARY_JSON).ok_or_else(|| missing("it has no summary"))?;
    let mut summary: RunSummary = serde_json::from_str(&summary_json)
        .map_err(|e| unreadable(path, format!("summary: {e}")))?;
    if let Some(a) = summary.runup.as_mut().and_then(|r| r.orders.as_mut()) {
        fill_orders(&source, a);
    }
    let rows = source.scalar_rows("", summary.time_step_s);
    // Interference tensors, of the drive flanks and (with backlash) the
    // back flanks.
    let mut shape = (0usize, 0usize);
    let mut tensors_of = |entity: &str| {
        let mut by_step: BTreeMap<i64, Vec<f32>> = BTreeMap::new();
        if options.interference {
            for (steps, list) in source.temporal(entity, ":Tensor:data") {
                for (i, s) in steps.iter().enumerate() {
                    if let Some((dims, values)) = tensor_at(&list, i) {
                        shape = dims;
                        by_step.insert(*s, values);
                    }
                }
            }
        }
        by_step
    };
    let back_interference_um = tensors_of(BACK_INTERFERENCE);
    let interference_um = tensors_of(INTERFERENCE);
    // Event log.
    let mut log = Vec::new();
    let texts_of = source.temporal(EVENTS, ":TextLog:text");
    let levels_of = source.temporal(EVENTS, ":TextLog:level");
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
    let variant = take(key::VARIANT).unwrap_or_default();
    let rerun_version = take(key::RERUN_VERSION).unwrap_or_default();
    Ok(Archived::Run(Box::new(ArchivedRun {
        kind,
        status,
        variant,
        gearbounce_version: version,
        rerun_version,
        config_toml,
        design: source.static_scalars(&property_entity(PROPERTY_DESIGN)),
        summary,
        rows,
        interference_shape: shape,
        interference_um: interference_um.into_values().collect(),
        back_interference_um: back_interference_um.into_values().collect(),
        log,
        truncated,
    })))
}
