//! Comparison of archived recordings, from the files alone: design
//! parameters that differ, summary figures against the first file, trace
//! differences on a common time base, matched events, and for sweeps the
//! curves at common frequencies and where the bounce ranges lie; for
//! run-ups (simulated, or a table's order analysis) the bands where the
//! teeth part and the peak of every tracked order.

use std::collections::BTreeMap;
use std::path::PathBuf;

use serde::Serialize;

use super::{ArchiveError, Archived, ArchivedRun, ArchivedSweep};
use crate::study::{DesignSummary, StudySummary};
use crate::sweep::Direction;

/// A labelled recording.
#[derive(Debug, Clone)]
pub struct Labelled {
    /// Label (file name without folder).
    pub label: String,
    /// The file.
    pub path: PathBuf,
    /// Its contents.
    pub archived: Archived,
}

/// One design key that differs between files.
#[derive(Debug, Clone, Serialize)]
pub struct DesignDifference {
    /// Dotted key.
    pub key: String,
    /// Value in each file, in order (`—` where absent).
    pub values: Vec<String>,
}

/// One summary figure across files.
#[derive(Debug, Clone, Serialize)]
pub struct FigureRow {
    /// Figure name (with unit).
    pub name: String,
    /// Value per file.
    pub values: Vec<f64>,
    /// Change against the first file per file.
    pub change: Vec<f64>,
    /// Change in percent against the first file per file.
    pub change_percent: Vec<f64>,
}

/// Difference of one trace against the first file.
#[derive(Debug, Clone, Serialize)]
pub struct TraceDifference {
    /// File compared with the first.
    pub label: String,
    /// Quantity.
    pub quantity: String,
    /// RMS difference (unit of the quantity).
    pub rms: f64,
    /// Largest absolute difference.
    pub max_abs: f64,
    /// When the largest difference happens (s).
    pub at_time_s: f64,
}

/// Events of one file matched to the first by order.
#[derive(Debug, Clone, Serialize)]
pub struct EventMatch {
    /// File compared with the first.
    pub label: String,
    /// Event number (1-based).
    pub event: usize,
    /// Start in the first file (s), if it has this event.
    pub first_start_s: Option<f64>,
    /// Start in this file (s), if it has this event.
    pub start_s: Option<f64>,
    /// Peak force after impact in the first file (N).
    pub first_peak_force_n: Option<f64>,
    /// Peak force after impact in this file (N).
    pub peak_force_n: Option<f64>,
}

/// The impacts one pair of teeth struck, in the first file and in another:
/// events matched by the pair that made them.
#[derive(Debug, Clone, Serialize)]
pub struct PairMatch {
    /// File compared with the first.
    pub label: String,
    /// The pair of teeth.
    pub pair: crate::model::ToothPair,
    /// Impacts it struck in the first file (after settling).
    pub first_impacts: u32,
    /// Impacts it struck in this file.
    pub impacts: u32,
    /// Largest force after them in the first file (N).
    pub first_peak_force_n: Option<f64>,
    /// Largest force after them in this file (N).
    pub peak_force_n: Option<f64>,
}

/// A sweep quantity at one common frequency.
#[derive(Debug, Clone, Serialize)]
pub struct SweepRow {
    /// Load (N).
    pub mean_load_n: f64,
    /// Direction.
    pub direction: Direction,
    /// Frequency (Hz).
    pub mesh_frequency_hz: f64,
    /// Dynamic factor per file.
    pub dynamic_factor: Vec<f64>,
    /// Share of time out of contact per file.
    pub loss_of_contact_fraction: Vec<f64>,
}

/// A frequency range in which the pair bounces.
#[derive(Debug, Clone, Serialize)]
pub struct BounceRange {
    /// File.
    pub label: String,
    /// Load (N).
    pub mean_load_n: f64,
    /// Direction.
    pub direction: Direction,
    /// First bouncing frequency (Hz).
    pub from_hz: f64,
    /// Last bouncing frequency (Hz).
    pub to_hz: f64,
}

/// The whole comparison (each kind fills its own parts; the rest stay
/// empty).
#[derive(Debug, Clone, Default, Serialize)]
pub struct Comparison {
    /// `run` or `sweep`.
    pub kind: String,
    /// File labels, in order.
    pub files: Vec<String>,
    /// Design keys that differ.
    pub design_differences: Vec<DesignDifference>,
    /// Summary figures (runs).
    pub figures: Vec<FigureRow>,
    /// Trace differences (runs on the same time base).
    pub traces: Vec<TraceDifference>,
    /// Files not on the first file's time base.
    pub different_time_base: Vec<String>,
    /// Events matched by order (runs).
    pub events: Vec<EventMatch>,
    /// Back-flank impacts matched by order (runs of designs with
    /// backlash): their impact time and peak back-flank force.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub back_events: Vec<EventMatch>,
    /// Impacts matched by the pair of teeth that struck them (runs whose
    /// teeth are numbered), every pair that struck in either file, in pair
    /// order.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub pair_events: Vec<PairMatch>,
    /// Curves at common frequencies (sweeps).
    pub sweep_rows: Vec<SweepRow>,
    /// Bounce ranges (sweeps).
    pub bounce_ranges: Vec<BounceRange>,
    /// Designs matched across studies: the best ten of each, by the
    /// first study's rank (studies).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub study_rows: Vec<StudyRow>,
    /// Each run-up's bands and order peaks (run-ups and order analyses of
    /// tables), in file order.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub runups: Vec<RunupRow>,
    /// Each run's flank pattern against the first's (runs that carry one),
    /// drive flank then back flank.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub patterns: Vec<PatternRow>,
}

/// How one run's contact pattern on a flank differs from the first run's.
#[derive(Debug, Clone, Serialize)]
pub struct PatternRow {
    /// File.
    pub label: String,
    /// `drive` or `back`.
    pub flank: String,
    /// The first run's load centre, when its flank carried load.
    pub first: Option<crate::sim::flank::LoadCentre>,
    /// This run's.
    pub centre: Option<crate::sim::flank::LoadCentre>,
    /// How far the centre moved across the face (mm, this run less the
    /// first).
    pub face_move_mm: Option<f64>,
    /// How far it moved along the path of contact (mm, positive towards
    /// the pinion's tip).
    pub path_move_mm: Option<f64>,
    /// Change of the largest cell's peak load (%).
    pub peak_change_percent: Option<f64>,
}

/// The flank patterns of `r` against `first`'s, flank by flank.
fn pattern_rows(label: &str, first: &ArchivedRun, r: &ArchivedRun) -> Vec<PatternRow> {
    let (Some(a), Some(b)) = (&first.summary.flank_pattern, &r.summary.flank_pattern) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for (flank, ca, cb) in [
        ("drive", Some(&a.drive), Some(&b.drive)),
        ("back", a.back.as_ref(), b.back.as_ref()),
    ] {
        if ca.is_none() && cb.is_none() {
            continue;
        }
        let first = ca.and_then(|c| a.centre(c));
        let centre = cb.and_then(|c| b.centre(c));
        let both = first.zip(centre);
        out.push(PatternRow {
            label: label.to_string(),
            flank: flank.to_string(),
            first,
            centre,
            face_move_mm: both.map(|(x, y)| y.face_mm - x.face_mm),
            path_move_mm: both.map(|(x, y)| y.path_mm - x.path_mm),
            peak_change_percent: both
                .filter(|(x, _)| x.peak_load_n > 0.0)
                .map(|(x, y)| 100.0 * (y.peak_load_n - x.peak_load_n) / x.peak_load_n),
        });
    }
    out
}

/// One run-up of a comparison: where its teeth part and where each
/// tracked order peaks.
#[derive(Debug, Clone, Serialize)]
pub struct RunupRow {
    /// File.
    pub label: String,
    /// `simulated` (a `runup` recording) or `table` (`orders`).
    pub source: String,
    /// Mesh frequency at the start (Hz).
    pub from_hz: f64,
    /// Mesh frequency at the end (Hz).
    pub to_hz: f64,
    /// Bands where the teeth were apart (Hz, in the order met); `None` for
    /// a table without a contact force.
    pub bounce_bands_hz: Option<Vec<[f64; 2]>>,
    /// The peak of each signal's tracked orders.
    pub peaks: Vec<OrderPeak>,
}

/// The largest amplitude of one tracked order of one signal over a run-up.
#[derive(Debug, Clone, Serialize)]
pub struct OrderPeak {
    /// The signal, with its unit.
    pub signal: String,
    /// The mesh order.
    pub order: f64,
    /// Its largest amplitude (the signal's unit).
    pub amplitude: f64,
    /// The speed of the window where it is largest (mesh frequency, Hz).
    pub speed_hz: f64,
}

/// The peaks of every tracked order of every signal of `a`.
pub fn order_peaks(a: &crate::sim::orders::OrderAnalysis) -> Vec<OrderPeak> {
    let mut out = Vec::new();
    for s in &a.signals {
        for (o, track) in a.tracked_orders.iter().zip(&s.tracks) {
            let best = track
                .iter()
                .enumerate()
                .filter(|(_, v)| v.is_finite())
                .max_by(|x, y| x.1.total_cmp(y.1));
            if let Some((w, v)) = best {
                out.push(OrderPeak {
                    signal: s.name.clone(),
                    order: *o,
                    amplitude: *v,
                    speed_hz: a.speeds_hz.get(w).copied().unwrap_or(f64::NAN),
                });
            }
        }
    }
    out
}

/// The run-up row of a recording: a run-up run or a table's analysis.
fn runup_row(label: &str, a: &Archived) -> Option<RunupRow> {
    match a {
        Archived::Run(r) => {
            let u = r.summary.runup.as_ref()?;
            Some(RunupRow {
                label: label.to_string(),
                source: "simulated".into(),
                from_hz: u.from_hz,
                to_hz: u.to_hz,
                bounce_bands_hz: Some(u.bounce_bands_hz.clone()),
                peaks: u.orders.as_ref().map(order_peaks).unwrap_or_default(),
            })
        }
        Archived::Orders(o) => Some(RunupRow {
            label: label.to_string(),
            source: "table".into(),
            from_hz: o.runup.from_hz,
            to_hz: o.runup.to_hz,
            bounce_bands_hz: o.runup.bounce_bands_hz.clone(),
            peaks: order_peaks(&o.runup.orders),
        }),
        _ => None,
    }
}

/// Why files cannot be compared.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CompareError {
    /// A file could not be read.
    #[error(transparent)]
    Archive(#[from] ArchiveError),
    /// Fewer than two files.
    #[error("compare needs at least two recordings")]
    TooFew,
    /// A run against a sweep.
    #[error(
        "{run} is a run and {sweep} is a sweep: compare runs with runs and sweeps with sweeps"
    )]
    Mixed {
        /// A run file.
        run: PathBuf,
        /// A sweep file.
        sweep: PathBuf,
    },
    /// A table's order analysis against a recording that is not a run-up.
    #[error("{orders} is the order analysis of a table and {other} is not a run-up: compare it with run-ups and other tables' analyses")]
    MixedOrders {
        /// The order analysis file.
        orders: PathBuf,
        /// The other file.
        other: PathBuf,
    },
    /// The tour is not compared.
    #[error("{0} is the tour: compare runs, sweeps, studies or run-ups")]
    Tour(PathBuf),
    /// A study against a run or a sweep.
    #[error("{study} is a study and {other} is not: compare studies with studies")]
    MixedStudy {
        /// A study file.
        study: PathBuf,
        /// A run or sweep file.
        other: PathBuf,
    },
}

/// One design across the studies compared, matched by its factor values
/// (by design number when the studies' factors differ).
#[derive(Debug, Clone, Serialize)]
pub struct StudyRow {
    /// Design number in the first study.
    pub design: usize,
    /// Its factor values (`key=value`).
    pub values: Vec<String>,
    /// Its rank in each study (none where not ranked or absent).
    pub ranks: Vec<Option<usize>>,
    /// Its objective value in each study.
    pub objective: Vec<Option<f64>>,
}

/// Reads the files (never re-simulating), in parallel; the first error in
/// argument order is the one reported.
pub fn load(paths: &[PathBuf], max_file_bytes: u64) -> Result<Vec<Labelled>, CompareError> {
    use rayon::prelude::*;
    if paths.len() < 2 {
        return Err(CompareError::TooFew);
    }
    // Read side by side; the error reported is the first file's in the
    // order given, whichever thread met it first.
    let read: Vec<Result<Labelled, CompareError>> = paths
        .par_iter()
        .map(|p| {
            Ok(Labelled {
                label: p.file_name().map_or_else(
                    || p.display().to_string(),
                    |n| n.to_string_lossy().into_owned(),
                ),
                path: p.clone(),
                archived: super::open_with(
                    p,
                    super::ReadOptions {
                        max_file_bytes,
                        ..super::ReadOptions::TRACES
                    },
                )?,
            })
        })
        .collect();
    read.into_iter().collect()
}

fn flatten_config(text: &str) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    if let Ok(t) = text.parse::<toml::Table>() {
        for (k, v) in &t {
            match v {
                toml::Value::Table(inner) => {
                    for (k2, v2) in inner {
                        out.insert(format!("{k}.{k2}"), v2.to_string());
                    }
                }
                other => {
                    out.insert(k.clone(), other.to_string());
                }
            }
        }
    }
    out.remove("description");
    out
}

fn design_differences(configs: &[&str]) -> Vec<DesignDifference> {
    let maps: Vec<BTreeMap<String, String>> = configs.iter().map(|c| flatten_config(c)).collect();
    let mut keys: Vec<&String> = maps.iter().flat_map(|m| m.keys()).collect();
    keys.sort();
    keys.dedup();
    keys.into_iter()
        .filter_map(|k| {
            let values: Vec<String> = maps
                .iter()
                .map(|m| m.get(k).cloned().unwrap_or_else(|| "—".into()))
                .collect();
            values
                .iter()
                .any(|v| v != &values[0])
                .then(|| DesignDifference {
                    key: k.clone(),
                    values,
                })
        })
        .collect()
}

fn figure(name: &str, values: Vec<f64>) -> FigureRow {
    let base = values[0];
    FigureRow {
        name: name.to_string(),
        change: values.iter().map(|v| v - base).collect(),
        change_percent: values
            .iter()
            .map(|v| {
                if base != 0.0 {
                    100.0 * (v - base) / base.abs()
                } else if *v == base {
                    0.0
                } else {
                    f64::NAN
                }
            })
            .collect(),
        values,
    }
}

fn compare_runs(files: &[(&str, &ArchivedRun)]) -> Comparison {
    let runs: Vec<&ArchivedRun> = files.iter().map(|f| f.1).collect();
    let s = |f: fn(&ArchivedRun) -> f64| runs.iter().map(|r| f(r)).collect::<Vec<_>>();
    let figures = vec![
        figure(
            "peak contact force after settling (N)",
            s(|r| r.summary.max_contact_force_n),
        ),
        figure("dynamic factor (–)", s(|r| r.summary.dynamic_factor)),
        figure(
            "time out of contact (%)",
            s(|r| 100.0 * r.summary.loss_of_contact_fraction),
        ),
        figure(
            "loss-of-contact events",
            s(|r| r.summary.loss_of_contact_events as f64),
        ),
        figure(
            "pinion bearing force peak to peak (N)",
            s(|r| r.summary.pinion_bearing_force_pp_n),
        ),
        figure("steps", s(|r| r.summary.steps as f64)),
    ];
    let mut figures = figures;
    if runs.iter().any(|r| r.summary.back_flank.is_some()) {
        let back = |f: fn(&crate::sim::BackFlankSummary) -> f64| {
            runs.iter()
                .map(|r| r.summary.back_flank.as_ref().map_or(0.0, f))
                .collect::<Vec<_>>()
        };
        figures.push(figure("back-flank impacts", back(|b| b.impacts as f64)));
        figures.push(figure("peak back-flank force (N)", back(|b| b.max_force_n)));
    }
    let mut back_events = Vec::new();
    let mut pair_events = Vec::new();
    let mut patterns = Vec::new();
    let first = runs[0];
    let mut traces = Vec::new();
    let mut different = Vec::new();
    let mut events = Vec::new();
    for &(label, r) in &files[1..] {
        let same_base =
            r.summary.time_step_s == first.summary.time_step_s && r.rows.len() == first.rows.len();
        if !same_base {
            different.push(label.to_string());
        } else {
            for (quantity, get) in [
                (
                    "contact force (N)",
                    (|t: &crate::schema::TraceRow| t.contact_force_n)
                        as fn(&crate::schema::TraceRow) -> f64,
                ),
                ("pinion lateral displacement (µm)", |t| {
                    t.pinion_lateral_m * 1e6
                }),
            ] {
                let mut sum = 0.0;
                let (mut max_abs, mut at) = (0.0f64, 0.0);
                for (a, b) in first.rows.iter().zip(&r.rows) {
                    let d = get(b) - get(a);
                    sum += d * d;
                    if d.abs() > max_abs {
                        max_abs = d.abs();
                        at = a.time_s;
                    }
                }
                traces.push(TraceDifference {
                    label: label.to_string(),
                    quantity: quantity.to_string(),
                    rms: (sum / first.rows.len().max(1) as f64).sqrt(),
                    max_abs,
                    at_time_s: at,
                });
            }
        }
        let n = first.summary.events.len().max(r.summary.events.len());
        for i in 0..n {
            let (a, b) = (first.summary.events.get(i), r.summary.events.get(i));
            events.push(EventMatch {
                label: label.to_string(),
                event: i + 1,
                first_start_s: a.map(|e| e.start_time_s),
                start_s: b.map(|e| e.start_time_s),
                first_peak_force_n: a.and_then(|e| e.peak_force_after_impact_n),
                peak_force_n: b.and_then(|e| e.peak_force_after_impact_n),
            });
        }
        let none = Vec::new();
        let of = |r: &ArchivedRun| {
            r.summary
                .back_flank
                .as_ref()
                .map_or(&none, |b| &b.events)
                .clone()
        };
        if first.summary.teeth.is_some() && r.summary.teeth.is_some() {
            pair_events.extend(match_pairs(label, &first.summary, &r.summary));
        }
        patterns.extend(pattern_rows(label, first, r));
        let (ours, theirs) = (of(first), of(r));
        for i in 0..ours.len().max(theirs.len()) {
            let (a, b) = (ours.get(i), theirs.get(i));
            back_events.push(EventMatch {
                label: label.to_string(),
                event: i + 1,
                first_start_s: a.map(|e| e.impact_time_s),
                start_s: b.map(|e| e.impact_time_s),
                first_peak_force_n: a.map(|e| e.peak_force_n),
                peak_force_n: b.map(|e| e.peak_force_n),
            });
        }
    }
    Comparison {
        kind: "run".into(),
        files: files.iter().map(|f| f.0.to_string()).collect(),
        design_differences: design_differences(
            &runs
                .iter()
                .map(|r| r.config_toml.as_str())
                .collect::<Vec<_>>(),
        ),
        figures,
        traces,
        different_time_base: different,
        events,
        back_events,
        pair_events,
        patterns,
        ..Comparison::default()
    }
}

fn compare_sweeps(files: &[(&str, &ArchivedSweep)]) -> Comparison {
    let first = files[0].1;
    let mut rows = Vec::new();
    for p in &first.points {
        let matches: Vec<_> = files
            .iter()
            .map(|(_, s)| {
                s.points.iter().find(|q| {
                    q.mean_load_n == p.mean_load_n
                        && q.direction == p.direction
                        && q.mesh_frequency_hz == p.mesh_frequency_hz
                })
            })
            .collect();
        if matches.iter().all(|m| m.is_some()) {
            let m: Vec<_> = matches.into_iter().flatten().collect();
            rows.push(SweepRow {
                mean_load_n: p.mean_load_n,
                direction: p.direction,
                mesh_frequency_hz: p.mesh_frequency_hz,
                dynamic_factor: m.iter().map(|q| q.dynamic_factor).collect(),
                loss_of_contact_fraction: m.iter().map(|q| q.loss_of_contact_fraction).collect(),
            });
        }
    }
    let mut ranges = Vec::new();
    for (label, s) in files {
        let mut curves: BTreeMap<(i64, Direction), Vec<&crate::sweep::SweepPoint>> =
            BTreeMap::new();
        for p in &s.points {
            curves
                .entry((p.mean_load_n.to_bits() as i64, p.direction))
                .or_default()
                .push(p);
        }
        for (_, mut curve) in curves {
            curve.sort_by(|a, b| a.mesh_frequency_hz.total_cmp(&b.mesh_frequency_hz));
            let mut open: Option<(f64, f64)> = None;
            for p in &curve {
                let bouncing = p.loss_of_contact_fraction > 0.0;
                open = match (open, bouncing) {
                    (None, true) => Some((p.mesh_frequency_hz, p.mesh_frequency_hz)),
                    (Some((a, _)), true) => Some((a, p.mesh_frequency_hz)),
                    (Some((a, b)), false) => {
                        ranges.push(BounceRange {
                            label: label.to_string(),
                            mean_load_n: p.mean_load_n,
                            direction: p.direction,
                            from_hz: a,
                            to_hz: b,
                        });
                        None
                    }
                    (None, false) => None,
                };
            }
            if let (Some((a, b)), Some(p)) = (open, curve.last()) {
                ranges.push(BounceRange {
                    label: label.to_string(),
                    mean_load_n: p.mean_load_n,
                    direction: p.direction,
                    from_hz: a,
                    to_hz: b,
                });
            }
        }
    }
    Comparison {
        kind: "sweep".into(),
        files: files.iter().map(|f| f.0.to_string()).collect(),
        design_differences: design_differences(
            &files
                .iter()
                .map(|f| f.1.config_toml.as_str())
                .collect::<Vec<_>>(),
        ),
        sweep_rows: rows,
        bounce_ranges: ranges,
        ..Comparison::default()
    }
}

fn compare_studies(files: &[(&str, &StudySummary)]) -> Comparison {
    let first = files[0].1;
    let same_factors = files.iter().all(|(_, s)| s.factors == first.factors);
    let key_of = |s: &StudySummary, d: &DesignSummary| -> Vec<String> {
        s.factors
            .iter()
            .zip(&d.values)
            .map(|(k, v)| format!("{k}={v}"))
            .collect()
    };
    let find = |s: &StudySummary, d: &DesignSummary| -> Option<DesignSummary> {
        if same_factors {
            let want = key_of(first, d);
            s.designs.iter().find(|e| key_of(s, e) == want).cloned()
        } else {
            s.designs.iter().find(|e| e.design == d.design).cloned()
        }
    };
    let objective = |s: &StudySummary, d: &DesignSummary| {
        d.metrics
            .as_ref()
            .and_then(|m| m.get(&s.objective, &s.loads_n))
    };
    // The best ten of each study, as designs of the first.
    let mut chosen: Vec<DesignSummary> = Vec::new();
    for (_, s) in files {
        let mut ranked: Vec<&DesignSummary> =
            s.designs.iter().filter(|d| d.rank.is_some()).collect();
        ranked.sort_by_key(|d| d.rank);
        for d in ranked.into_iter().take(10) {
            let in_first = if std::ptr::eq(*s, first) {
                Some(d.clone())
            } else {
                let want: Vec<String> = key_of(s, d);
                first
                    .designs
                    .iter()
                    .find(|e| {
                        if same_factors {
                            key_of(first, e) == want
                        } else {
                            e.design == d.design
                        }
                    })
                    .cloned()
            };
            if let Some(e) = in_first {
                if !chosen.iter().any(|c| c.design == e.design) {
                    chosen.push(e);
                }
            }
        }
    }
    chosen.sort_by_key(|d| (d.rank.unwrap_or(usize::MAX), d.design));
    let study_rows = chosen
        .iter()
        .map(|d| {
            let matched: Vec<Option<DesignSummary>> =
                files.iter().map(|(_, s)| find(s, d)).collect();
            StudyRow {
                design: d.design,
                values: key_of(first, d),
                ranks: matched
                    .iter()
                    .map(|m| m.as_ref().and_then(|m| m.rank))
                    .collect(),
                objective: files
                    .iter()
                    .zip(&matched)
                    .map(|((_, s), m)| m.as_ref().and_then(|m| objective(s, m)))
                    .collect(),
            }
        })
        .collect();
    let per = |f: fn(&StudySummary) -> f64| files.iter().map(|(_, s)| f(s)).collect::<Vec<_>>();
    let best = |s: &StudySummary| {
        s.designs
            .iter()
            .filter(|d| d.rank == Some(1))
            .find_map(|d| {
                d.metrics
                    .as_ref()
                    .and_then(|m| m.get(&s.objective, &s.loads_n))
            })
            .unwrap_or(f64::NAN)
    };
    let figures = vec![
        figure("designs", per(|s| s.designs.len() as f64)),
        figure(
            "designs evaluated",
            per(|s| s.designs.iter().filter(|d| d.metrics.is_some()).count() as f64),
        ),
        figure("best objective", per(best)),
        figure(
            "designs that bounce somewhere",
            per(|s| {
                s.designs
                    .iter()
                    .filter(|d| d.metrics.as_ref().is_some_and(|m| m.bounce_fraction > 0.0))
                    .count() as f64
            }),
        ),
    ];
    Comparison {
        kind: "study".into(),
        files: files.iter().map(|f| f.0.to_string()).collect(),
        figures,
        study_rows,
        ..Comparison::default()
    }
}

/// Compares loaded recordings: all runs, all sweeps or all studies.
pub fn compare(files: &[Labelled]) -> Result<Comparison, CompareError> {
    let studies: Vec<(&str, &StudySummary)> = files
        .iter()
        .filter_map(|f| Some((f.label.as_str(), f.archived.as_study()?)))
        .collect();
    if !studies.is_empty() {
        if studies.len() == files.len() {
            return Ok(compare_studies(&studies));
        }
        let find = |study: bool| {
            files
                .iter()
                .find(|f| f.archived.as_study().is_some() == study)
                .map(|f| f.path.clone())
                .unwrap_or_default()
        };
        return Err(CompareError::MixedStudy {
            study: find(true),
            other: find(false),
        });
    }
    if let Some(t) = files
        .iter()
        .find(|f| matches!(f.archived, Archived::Tour(_)))
    {
        return Err(CompareError::Tour(t.path.clone()));
    }
    let runups: Vec<RunupRow> = files
        .iter()
        .filter_map(|f| runup_row(&f.label, &f.archived))
        .collect();
    if let Some(table) = files.iter().find(|f| f.archived.as_orders().is_some()) {
        if let Some(other) = files
            .iter()
            .find(|f| runup_row(&f.label, &f.archived).is_none())
        {
            return Err(CompareError::MixedOrders {
                orders: table.path.clone(),
                other: other.path.clone(),
            });
        }
        return Ok(Comparison {
            kind: "run-up".into(),
            files: files.iter().map(|f| f.label.clone()).collect(),
            runups,
            ..Comparison::default()
        });
    }
    let runs: Vec<(&str, &ArchivedRun)> = files
        .iter()
        .filter_map(|f| Some((f.label.as_str(), f.archived.as_run()?)))
        .collect();
    let sweeps: Vec<(&str, &ArchivedSweep)> = files
        .iter()
        .filter_map(|f| Some((f.label.as_str(), f.archived.as_sweep()?)))
        .collect();
    let path_of = |pred: fn(&Archived) -> bool| {
        files
            .iter()
            .find(|f| pred(&f.archived))
            .map(|f| f.path.clone())
            .unwrap_or_default()
    };
    match (runs.len(), sweeps.len()) {
        (_, 0) => {
            let mut c = compare_runs(&runs);
            if runups.len() == runs.len() {
                c.kind = "run-up".into();
                c.runups = runups;
            }
            Ok(c)
        }
        (0, _) => Ok(compare_sweeps(&sweeps)),
        _ => Err(CompareError::Mixed {
            run: path_of(|a| a.as_run().is_some()),
            sweep: path_of(|a| a.as_sweep().is_some()),
        }),
    }
}

/// The impacts of two runs matched by the pair of teeth that struck them,
/// after settling: each pair that struck in either run, with its count and
/// largest force after impact in both.
fn match_pairs(
    label: &str,
    first: &crate::sim::RunSummary,
    other: &crate::sim::RunSummary,
) -> Vec<PairMatch> {
    use std::collections::BTreeMap;
    type Tally = BTreeMap<crate::model::ToothPair, (u32, f64)>;
    let tally = |s: &crate::sim::RunSummary| -> Tally {
        let mut t = Tally::new();
        for e in s.events.iter().filter(|e| e.start_index >= s.settle_steps) {
            if let Some(p) = e.impact_pair {
                let entry = t.entry(p).or_insert((0, f64::NEG_INFINITY));
                entry.0 += 1;
                entry.1 = entry.1.max(e.peak_force_after_impact_n.unwrap_or(0.0));
            }
        }
        t
    };
    let (a, b) = (tally(first), tally(other));
    let mut pairs: Vec<crate::model::ToothPair> = a.keys().chain(b.keys()).copied().collect();
    pairs.sort();
    pairs.dedup();
    pairs
        .into_iter()
        .map(|pair| {
            let (x, y) = (a.get(&pair), b.get(&pair));
            PairMatch {
                label: label.to_string(),
                pair,
                first_impacts: x.map_or(0, |v| v.0),
                impacts: y.map_or(0, |v| v.0),
                first_peak_force_n: x.map(|v| v.1),
                peak_force_n: y.map(|v| v.1),
            }
        })
        .collect()
}
