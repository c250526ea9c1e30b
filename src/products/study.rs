//! A study's tables and recordings.
//!
//! - `designs.csv`: one row per design: `design`, one column per factor
//!   (its config key), the metrics (their names carry their units), `rank`
//!   and `status` (`ok`, `rejected: …`, `failed: …`).
//! - `points.csv`: every operating point of every evaluated design: the
//!   sweep table's columns after `design` and the factor columns.
//! - `manifest.json`: which study (its hash), which shard, how many designs.
//! - `.rrd`: the ranking; the objective against each factor; the Harris map
//!   (static transmission error peak to peak over loads for each design,
//!   the least at each load marked and listed); a design × frequency map of
//!   the dynamic factor at each load, best design on top; the best and
//!   worst designs' curves.
//! - `.mcap`: one JSON message per design on `/study/design`, the objective
//!   on `/study/objective` (log time = design number in seconds, so a plot
//!   against time reads as one against design number), the whole study as
//!   JSON on `/gearbounce/summary`, the study file and base config attached.

use rayon::prelude::*;
use rerun::blueprint::{
    Blueprint, Horizontal, Spatial2DView, Tabs, TextDocumentView, TimeSeriesView, Vertical,
};
use rerun::{AnyValues, Color, Scalars, SeriesLines, TextDocument, TimeColumn};

use super::Product;
use crate::format::cdr::Cdr;
use crate::format::mcap::{McapFile, Schema};
use crate::format::rrd::map::{Colouring, LabelledMap};
use crate::format::rrd::plot::{Plot, Series};
use crate::format::rrd::RrdStream;
use crate::record::RecordError;
use crate::schema::csv::Num;
use crate::schema::{key, CONFIG_ENTITY, PALETTE, PROPERTY_GEARBOUNCE, SUMMARY_TOPIC};
use crate::study::{
    static_te_pp_um, DesignResult, DesignStatus, Manifest, Shard, Study, MANIFEST_KIND,
};
use crate::sweep::{Direction, SweepPoint, CSV_BACK_COLUMNS, CSV_COLUMNS};

/// Loads of the Harris map: this many, evenly up to [`HARRIS_REACH`] times
/// the largest operating load (far enough to see where more relief starts
/// to pay).
const HARRIS_LOADS: usize = 24;
/// How far beyond the largest operating load the Harris map goes.
const HARRIS_REACH: f64 = 3.0;
/// Most designs drawn in the Harris map (the best ranked, beyond this).
const HARRIS_MAX_DESIGNS: usize = 60;
/// Designs listed in the ranking.
const RANKING_ROWS: usize = 10;

/// A study's results, ready to be written.
#[derive(Debug, Clone, Copy)]
pub struct StudyProduct<'a> {
    /// The study.
    pub study: &'a Study,
    /// The designs evaluated, by design number.
    pub results: &'a [DesignResult],
    /// Their ranks (none in a shard: ranks are the whole study's).
    pub ranks: &'a [Option<usize>],
    /// `complete` or `interrupted`.
    pub status: &'a str,
    /// Which shard (1/1 for the whole study).
    pub shard: Shard,
    /// The flank patterns of the best and worst designs (label, pattern),
    /// drawn side by side on one colour scale; none in a shard.
    pub patterns: &'a [(String, crate::sim::flank::FlankPattern)],
}

/// How a factor's values read: a scale into the unit shown, the unit, and
/// a short name (`mesh.tip_relief_m` → ×10⁶, `µm`, `tip relief`).
pub fn factor_display(key: &str) -> (f64, &'static str, String) {
    let leaf = key.rsplit('.').next().unwrap_or(key);
    let (stem, scale, unit) = if let Some(s) = leaf.strip_suffix("_m") {
        (s, 1e6, "µm")
    } else if let Some(s) = leaf.strip_suffix("_n") {
        (s, 1.0, "N")
    } else if let Some(s) = leaf.strip_suffix("_hz") {
        (s, 1.0, "Hz")
    } else if let Some(s) = leaf.strip_suffix("_kg") {
        (s, 1.0, "kg")
    } else if let Some(s) = leaf.strip_suffix("_s") {
        (s, 1e3, "ms")
    } else {
        (leaf, 1.0, "")
    };
    (scale, unit, stem.replace('_', " "))
}

/// A number for labels: up to four significant figures, no trailing zeros.
fn short(v: f64) -> String {
    if !v.is_finite() {
        return "–".to_string();
    }
    let s = format!("{:.4}", v);
    let t = if v.abs() >= 1000.0 {
        format!("{v:.0}")
    } else if v.abs() >= 1.0 {
        format!("{v:.3}")
    } else {
        s
    };
    let t = if t.contains('.') {
        t.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        t
    };
    if t == "-0" {
        "0".to_string()
    } else {
        t
    }
}

/// A metric value for the tables: round-trip digits, empty when it has none.
fn cell(v: Option<f64>) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{}", Num(x)),
        _ => String::new(),
    }
}

/// A CSV writer into memory with `\n` line ends.
fn csv_writer() -> csv::Writer<Vec<u8>> {
    csv::WriterBuilder::new()
        .terminator(csv::Terminator::Any(b'\n'))
        .from_writer(Vec::new())
}

fn csv_text(w: csv::Writer<Vec<u8>>) -> String {
    w.into_inner()
        .map(|b| String::from_utf8_lossy(&b).into_owned())
        .unwrap_or_default()
}

/// The sweep table's fields of a point, with the back-flank fields (empty
/// for a point without) when `back`.
pub fn point_fields(p: &SweepPoint, back: bool) -> Vec<String> {
    let mut f: Vec<String> = p
        .csv_row()
        .split(',')
        .take(CSV_COLUMNS.split(',').count())
        .map(str::to_string)
        .collect();
    if back {
        f.push(
            p.back_flank_impacts
                .map_or(String::new(), |n| n.to_string()),
        );
        f.push(
            p.impact_regime
                .map_or(String::new(), |r| r.as_str().to_string()),
        );
    }
    f
}

impl StudyProduct<'_> {
    fn loads(&self) -> &[f64] {
        self.study.file.plan.loads_n()
    }

    /// Whether any point has back-flank figures (the points table then has
    /// the back-flank columns).
    fn back(&self) -> bool {
        self.results
            .iter()
            .flat_map(|r| &r.points)
            .any(|p| p.impact_regime.is_some())
    }

    /// `designs.csv`.
    pub fn designs_csv(&self) -> String {
        let mut w = csv_writer();
        let names = self.study.metric_names();
        let mut header = vec!["design".to_string()];
        header.extend(self.study.file.factors.iter().map(|f| f.key.clone()));
        header.extend(names.iter().cloned());
        header.extend(["rank".to_string(), "status".to_string()]);
        let _ = w.write_record(&header);
        for (r, rank) in self.results.iter().zip(self.ranks) {
            let mut row = vec![r.design.to_string()];
            row.extend(r.values.iter().cloned());
            for n in &names {
                row.push(cell(
                    r.metrics.as_ref().and_then(|m| m.get(n, self.loads())),
                ));
            }
            row.push(rank.map_or(String::new(), |k| k.to_string()));
            row.push(r.status.as_text());
            let _ = w.write_record(&row);
        }
        csv_text(w)
    }

    /// `points.csv`.
    pub fn points_csv(&self) -> String {
        let back = self.back();
        let mut w = csv_writer();
        let mut header = vec!["design".to_string()];
        header.extend(self.study.file.factors.iter().map(|f| f.key.clone()));
        header.extend(CSV_COLUMNS.split(',').map(str::to_string));
        if back {
            header.extend(CSV_BACK_COLUMNS.split(',').map(str::to_string));
        }
        let _ = w.write_record(&header);
        for r in self.results {
            for p in &r.points {
                let mut row = vec![r.design.to_string()];
                row.extend(r.values.iter().cloned());
                row.extend(point_fields(p, back));
                let _ = w.write_record(&row);
            }
        }
        csv_text(w)
    }

    /// `manifest.json`.
    pub fn manifest_json(&self) -> String {
        let m = Manifest {
            kind: MANIFEST_KIND.to_string(),
            study: self.study.file.name.clone(),
            study_hash: self.study.hash.clone(),
            gearbounce_version: crate::VERSION.to_string(),
            shard: self.shard,
            designs_in_study: self.study.file.designs(),
            designs: self.results.len(),
            status: self.status.to_string(),
        };
        serde_json::to_string_pretty(&m).unwrap_or_default() + "\n"
    }

    /// A design's label: its number and factor values in their units.
    fn label(&self, r: &DesignResult) -> String {
        let values: Vec<String> = self
            .study
            .file
            .factors
            .iter()
            .zip(&r.values)
            .map(|(f, v)| {
                let (scale, unit, name) = factor_display(&f.key);
                match v.parse::<f64>() {
                    Ok(x) => format!(
                        "{name} {}{}{unit}",
                        short(x * scale),
                        if unit.is_empty() { "" } else { " " }
                    ),
                    Err(_) => format!("{name} {v}"),
                }
            })
            .collect();
        if values.is_empty() {
            format!("#{}", r.design)
        } else {
            format!("#{}: {}", r.design, values.join(", "))
        }
    }

    /// A design's short label for the maps: its number and factor values
    /// (`#10: 0.3 · 10 µm`), the factors named once in [`Self::short_title`].
    fn short_label(&self, r: &DesignResult) -> String {
        let values: Vec<String> = self
            .study
            .file
            .factors
            .iter()
            .zip(&r.values)
            .map(|(f, v)| {
                let (scale, unit, _) = factor_display(&f.key);
                match v.parse::<f64>() {
                    Ok(x) if unit.is_empty() => short(x * scale),
                    Ok(x) => format!("{} {unit}", short(x * scale)),
                    Err(_) => v.clone(),
                }
            })
            .collect();
        if values.is_empty() {
            format!("#{}", r.design)
        } else {
            format!("#{}: {}", r.design, values.join(" · "))
        }
    }

    /// What the short labels hold: `design: relief start fraction · tip relief`.
    fn short_title(&self) -> String {
        let names: Vec<String> = self
            .study
            .file
            .factors
            .iter()
            .map(|f| factor_display(&f.key).2)
            .collect();
        if names.is_empty() {
            "design".to_string()
        } else {
            format!("design: {}", names.join(" · "))
        }
    }

    /// The evaluated designs, best ranked first.
    fn by_rank(&self) -> Vec<(&DesignResult, usize)> {
        let mut v: Vec<(&DesignResult, usize)> = self
            .results
            .iter()
            .zip(self.ranks)
            .filter_map(|(r, k)| k.map(|k| (r, k)))
            .collect();
        v.sort_by_key(|x| x.1);
        v
    }

    fn objective_of(&self, r: &DesignResult) -> Option<f64> {
        r.metrics
            .as_ref()
            .and_then(|m| m.get(&self.study.file.objective.metric, self.loads()))
    }

    /// The ranking as Markdown.
    fn ranking_text(&self) -> String {
        let f = &self.study.file;
        let count =
            |s: fn(&DesignStatus) -> bool| self.results.iter().filter(|r| s(&r.status)).count();
        let ok = count(|s| matches!(s, DesignStatus::Ok));
        let rejected = count(|s| matches!(s, DesignStatus::Rejected(_)));
        let failed = count(|s| matches!(s, DesignStatus::Failed(_)));
        let mut t = format!(
            "# Study {}\n\n{}\n\n{} designs of `{}` ({} evaluated, {} rejected, {} failed), each at {} loads × {} mesh frequencies; ranked by **{}** {} (1 is best).\n\n",
            f.name,
            f.description.trim(),
            self.results.len(),
            self.study.base.name(),
            ok,
            rejected,
            failed,
            f.plan.loads_n().len(),
            f.plan.frequencies_hz().len(),
            f.objective.metric,
            if f.objective.minimize { "(smallest first)" } else { "(largest first)" },
        );
        // The objective's column, then the two headline metrics it is not.
        let extra: Vec<&str> = ["worst_dynamic_factor", "bounce_fraction"]
            .into_iter()
            .filter(|m| *m != f.objective.metric)
            .collect();
        t.push_str(&format!("| rank | design | {} |", f.objective.metric));
        for m in &extra {
            t.push_str(&format!(" {m} |"));
        }
        t.push_str(&format!("\n|{}\n", "---|".repeat(3 + extra.len())));
        let ranked = self.by_rank();
        let shown: Vec<&(&DesignResult, usize)> = if ranked.len() > RANKING_ROWS + 3 {
            ranked[..RANKING_ROWS]
                .iter()
                .chain(ranked[ranked.len() - 3..].iter())
                .collect()
        } else {
            ranked.iter().collect()
        };
        for (k, (r, rank)) in shown.iter().enumerate() {
            if k == RANKING_ROWS && ranked.len() > RANKING_ROWS + 3 {
                t.push_str(&format!("| … |{}\n", " |".repeat(2 + extra.len())));
            }
            let m = r.metrics.as_ref();
            t.push_str(&format!(
                "| {rank} | {} | {} |",
                self.label(r),
                short(self.objective_of(r).unwrap_or(f64::NAN)),
            ));
            for name in &extra {
                let v = m
                    .and_then(|m| m.get(name, self.loads()))
                    .unwrap_or(f64::NAN);
                t.push_str(&format!(" {} |", short(v)));
            }
            t.push('\n');
        }
        let refused: Vec<&DesignResult> = self
            .results
            .iter()
            .filter(|r| !matches!(r.status, DesignStatus::Ok))
            .take(5)
            .collect();
        if !refused.is_empty() {
            t.push_str("\nNot evaluated:\n\n");
            for r in refused {
                t.push_str(&format!("- design {}: {}\n", r.design, r.status.as_text()));
            }
        }
        t
    }

    /// The designs of the Harris map, in design order.
    fn harris_designs(&self) -> Vec<&DesignResult> {
        let mut chosen: Vec<&DesignResult> = self
            .by_rank()
            .into_iter()
            .take(HARRIS_MAX_DESIGNS)
            .map(|x| x.0)
            .collect();
        chosen.sort_by_key(|r| r.design);
        chosen
    }

    /// Loads of the Harris map (N).
    fn harris_loads(&self) -> Vec<f64> {
        let top = HARRIS_REACH * self.loads().iter().copied().fold(0.0, f64::max);
        (1..=HARRIS_LOADS)
            .map(|k| (top * k as f64 / HARRIS_LOADS as f64).round())
            .collect()
    }

    fn log_harris(&self, out: &RrdStream) -> Result<(), rerun::RecordingStreamError> {
        let rec = out.rec();
        let designs = self.harris_designs();
        let loads = self.harris_loads();
        if designs.is_empty() {
            return Ok(());
        }
        // Static TE of each design at each load (the designs are rebuilt
        // from the study: the results keep only their metrics).
        let te: Vec<Vec<f64>> = designs
            .par_iter()
            .map(|r| match self.study.design(r.design) {
                Ok((_, Ok(d))) => loads.iter().map(|&l| static_te_pp_um(&d, l)).collect(),
                _ => vec![f64::NAN; loads.len()],
            })
            .collect();
        let top = te
            .iter()
            .flatten()
            .copied()
            .filter(|v| v.is_finite())
            .fold(0.0, f64::max);
        let mut marks = Vec::new();
        let mut best_text = String::from(
            "# Least static transmission error at each load\n\nPeak to peak over one mesh cycle, of the designs drawn in the Harris map (white dots).\n\n| load | least TE (µm) | design |\n|---|---|---|\n",
        );
        for (j, &l) in loads.iter().enumerate() {
            let best = te
                .iter()
                .enumerate()
                .filter(|(_, row)| row[j].is_finite())
                .min_by(|a, b| a.1[j].total_cmp(&b.1[j]).then(a.0.cmp(&b.0)));
            if let Some((i, row)) = best {
                marks.push((i, j));
                best_text.push_str(&format!(
                    "| {} | {} | {} |\n",
                    load_label(l),
                    short(row[j]),
                    self.label(designs[i])
                ));
            }
        }
        LabelledMap {
            row_labels: designs.iter().map(|r| self.short_label(r)).collect(),
            column_labels: loads.iter().map(|&l| short(l / 1000.0)).collect(),
            column_values: loads.iter().map(|&l| l / 1000.0).collect(),
            column_title: "mean load (kN)".into(),
            row_title: self.short_title(),
            values: te.iter().flatten().copied().collect(),
            colouring: Colouring::Scale {
                low: 0.0,
                high: if top > 0.0 { top } else { 1.0 },
                name: "static TE peak to peak (µm)".into(),
            },
            marks,
            labelled_rows: None,
            labelled_columns: None,
            overlays: Vec::new(),
        }
        .log(rec, "/study/harris/map")?;
        rec.log_static(
            "/study/harris/least",
            &TextDocument::from_markdown(best_text),
        )
    }

    fn log_maps_and_curves(&self, out: &RrdStream) -> Result<(), RecordError> {
        let (rec, path) = (out.rec(), out.path());
        let e = |x: rerun::RecordingStreamError| RecordError::rerun(path, x);
        let se = |x: rerun::SerializationError| RecordError::rerun(path, x);
        let ranked = self.by_rank();
        let freqs = self.study.file.plan.frequencies_hz();
        for &load in self.loads() {
            let lk = crate::config::trim_number(load);
            let up = |r: &DesignResult, f: f64| {
                r.points
                    .iter()
                    .find(|p| {
                        p.mean_load_n == load
                            && p.mesh_frequency_hz == f
                            && p.direction == Direction::Up
                    })
                    .or_else(|| {
                        r.points
                            .iter()
                            .find(|p| p.mean_load_n == load && p.mesh_frequency_hz == f)
                    })
                    .map_or(f64::NAN, |p| p.dynamic_factor)
            };
            if !ranked.is_empty() {
                LabelledMap {
                    row_labels: ranked
                        .iter()
                        .map(|(r, k)| format!("{k}. {}", self.short_label(r)))
                        .collect(),
                    column_labels: freqs
                        .iter()
                        .map(|&f| crate::config::trim_number(f))
                        .collect(),
                    column_values: freqs.to_vec(),
                    column_title: "mesh frequency (Hz)".into(),
                    row_title: format!("rank. {}", self.short_title()),
                    values: ranked
                        .iter()
                        .flat_map(|(r, _)| freqs.iter().map(|&f| up(r, f)))
                        .collect(),
                    colouring: Colouring::Scale {
                        low: 1.0,
                        high: 4.0,
                        name: "dynamic factor".into(),
                    },
                    marks: Vec::new(),
                    labelled_rows: None,
                    labelled_columns: None,
                    overlays: Vec::new(),
                }
                .log(rec, &format!("/study/design_frequency/{lk}N"))
                .map_err(e)?;
            }
            let ends: Vec<(&str, &DesignResult, [u8; 3])> = match (ranked.first(), ranked.last()) {
                (Some(b), Some(w)) if ranked.len() > 1 => {
                    vec![("best", b.0, [40, 140, 60]), ("worst", w.0, [200, 50, 50])]
                }
                (Some(b), _) => vec![("best", b.0, [40, 140, 60])],
                _ => vec![],
            };
            for (which, r, rgb) in ends {
                let entity = format!("/study/curves/{lk}N/{which}");
                rec.log_static(
                    entity.as_str(),
                    &SeriesLines::new()
                        .with_names([format!("{which}: {}", self.label(r))])
                        .with_colors([Color::from_rgb(rgb[0], rgb[1], rgb[2])]),
                )
                .map_err(e)?;
                let pts: Vec<(f64, f64)> = freqs
                    .iter()
                    .map(|&f| (f, up(r, f)))
                    .filter(|p| p.1.is_finite())
                    .collect();
                rec.send_columns(
                    entity.as_str(),
                    [TimeColumn::new_sequence(
                        "mesh_frequency_hz",
                        pts.iter().map(|p| p.0.round() as i64),
                    )],
                    Scalars::new(pts.iter().map(|p| p.1))
                        .columns_of_unit_batches()
                        .map_err(se)?,
                )
                .map_err(e)?;
            }
        }
        Ok(())
    }

    fn log_objective_plots(&self, out: &RrdStream) -> Result<(), rerun::RecordingStreamError> {
        let rec = out.rec();
        let ranked = self.by_rank();
        for (k, f) in self.study.file.factors.iter().enumerate() {
            let (scale, unit, name) = factor_display(&f.key);
            let xy = |r: &DesignResult| -> Option<(f64, f64)> {
                let x = r.values.get(k)?.parse::<f64>().ok()? * scale;
                Some((x, self.objective_of(r)?))
            };
            let points: Vec<(f64, f64)> = ranked.iter().filter_map(|(r, _)| xy(r)).collect();
            if points.is_empty() {
                continue;
            }
            let pick = ranked
                .first()
                .and_then(|(r, _)| xy(r).map(|p| (p, format!("best: {}", self.label(r)))));
            Plot {
                x_title: if unit.is_empty() {
                    format!("{name} ({})", f.key)
                } else {
                    format!("{name} ({unit})")
                },
                y_title: self.study.file.objective.metric.clone(),
                series: vec![Series {
                    name: String::new(),
                    rgb: PALETTE[k % PALETTE.len()],
                    line: false,
                    points,
                }],
                picks: pick.into_iter().collect(),
                y_max: None,
            }
            .log(rec, &format!("/study/objective/{}", leaf(&f.key)))?;
        }
        Ok(())
    }
}

/// A config key as an entity path segment.
fn leaf(key: &str) -> String {
    key.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// A load for labels: `3 kN`, `500 N`.
fn load_label(load_n: f64) -> String {
    if load_n >= 1000.0 {
        format!("{} kN", short(load_n / 1000.0))
    } else {
        format!("{} N", short(load_n))
    }
}

impl Product for StudyProduct<'_> {
    fn title(&self) -> String {
        format!("{} study", self.study.file.name)
    }

    fn blueprint(&self) -> Blueprint {
        let factors: Vec<rerun::blueprint::ContainerLike> = self
            .study
            .file
            .factors
            .iter()
            .map(|f| {
                Spatial2DView::new(format!(
                    "{} against {}",
                    self.study.file.objective.metric, f.key
                ))
                .with_origin(format!("/study/objective/{}", leaf(&f.key)))
                .into()
            })
            .collect();
        let mut top: Vec<rerun::blueprint::ContainerLike> = vec![TextDocumentView::new("Ranking")
            .with_origin("/study/ranking")
            .into()];
        if !factors.is_empty() {
            top.push(Tabs::new(factors).into());
        }
        let harris = Horizontal::new([
            Spatial2DView::new(
                "Harris map: static transmission error peak to peak by design and load",
            )
            .with_origin("/study/harris/map")
            .into(),
            TextDocumentView::new("Least static TE at each load")
                .with_origin("/study/harris/least")
                .into(),
        ])
        .with_column_shares([2.0, 1.0]);
        let maps: Vec<rerun::blueprint::ContainerLike> = self
            .loads()
            .iter()
            .map(|&l| {
                let lk = crate::config::trim_number(l);
                Spatial2DView::new(format!(
                    "Dynamic factor at {}: design × mesh frequency",
                    load_label(l)
                ))
                .with_origin(format!("/study/design_frequency/{lk}N"))
                .into()
            })
            .collect();
        let curves: Vec<rerun::blueprint::ContainerLike> = self
            .loads()
            .iter()
            .map(|&l| {
                let lk = crate::config::trim_number(l);
                TimeSeriesView::new(format!(
                    "Dynamic factor at {}: best and worst design",
                    load_label(l)
                ))
                .with_contents([format!("/study/curves/{lk}N/**")])
                .into()
            })
            .collect();
        let mut bottom: Vec<rerun::blueprint::ContainerLike> =
            vec![Tabs::new(maps).into(), Tabs::new(curves).into()];
        if !self.patterns.is_empty() {
            let views: Vec<rerun::blueprint::ContainerLike> = self
                .patterns
                .iter()
                .enumerate()
                .map(|(i, (label, _))| {
                    Spatial2DView::new(format!("Drive-flank pattern of the {label}"))
                        .with_origin(format!("/study/flank/{}", i + 1))
                        .into()
                })
                .collect();
            bottom.push(Tabs::new(views).into());
        }
        let layout = Vertical::new([
            Horizontal::new(top).into(),
            harris.into(),
            Horizontal::new(bottom).into(),
        ])
        .with_row_shares([1.0, 1.4, 1.2]);
        crate::format::rrd::collapsed_panels(Blueprint::new(layout)).with_time_panel(
            rerun::blueprint::TimePanel::new()
                .with_timeline("mesh_frequency_hz")
                .with_state(crate::format::rrd::PanelState::Collapsed),
        )
    }

    fn write_rrd(&self, out: &RrdStream) -> Result<(), RecordError> {
        let (rec, path) = (out.rec(), out.path());
        let e = |x: rerun::RecordingStreamError| RecordError::rerun(path, x);
        rec.log_static(
            CONFIG_ENTITY,
            &TextDocument::new(self.study.study_text.clone()),
        )
        .map_err(e)?;
        rec.log_static(
            "/study/ranking",
            &TextDocument::from_markdown(self.ranking_text()),
        )
        .map_err(e)?;
        self.log_objective_plots(out).map_err(e)?;
        self.log_harris(out).map_err(e)?;
        self.log_maps_and_curves(out)?;
        // The best and worst designs' flank patterns, on one scale.
        let top = self
            .patterns
            .iter()
            .flat_map(|(_, p)| p.drive.mean_load_n.iter().copied())
            .fold(0.0f64, f64::max);
        for (i, (_, p)) in self.patterns.iter().enumerate() {
            let centre = p.centre(&p.drive).map(|c| (c.face_mm, c.path_mm));
            crate::record::flank::picture(
                p,
                &p.drive.mean_load_n,
                Some(top),
                "mean load per cell (N)",
                centre,
                p.active_bins(crate::record::flank::ACTIVE_MARGIN_BINS),
            )
            .log(rec, &format!("/study/flank/{}", i + 1))
            .map_err(e)?;
        }
        let summary = self.study.summary(self.results, self.ranks, self.status);
        let json = serde_json::to_string(&summary).map_err(|x| RecordError::rerun(path, x))?;
        let text = |s: &str| [rerun::components::Text::from(s)];
        rec.send_property(
            PROPERTY_GEARBOUNCE,
            &AnyValues::default()
                .with_component::<rerun::components::Text>(key::KIND, text("study"))
                .with_component::<rerun::components::Text>(key::STATUS, text(self.status))
                .with_component::<rerun::components::Text>(
                    key::VARIANT,
                    text(self.study.base.name()),
                )
                .with_component::<rerun::components::Text>(
                    key::GEARBOUNCE_VERSION,
                    text(crate::VERSION),
                )
                .with_component::<rerun::components::Text>(key::STUDY_JSON, text(&json)),
        )
        .map_err(e)
    }

    fn write_mcap(&self, w: &mut McapFile) -> Result<(), RecordError> {
        let string_schema = w.add_schema(Schema::String)?;
        let f64_schema = w.add_schema(Schema::Float64MultiArray)?;
        let designs = w.add_channel(
            string_schema,
            "/study/design",
            Some("one design: factor values, status, metrics, rank (JSON)"),
        )?;
        let objective = w.add_channel(
            f64_schema,
            "/study/objective",
            Some("the objective of each ranked design; log time = design number (s)"),
        )?;
        let summary_channel = w.add_channel(string_schema, SUMMARY_TOPIC, None)?;
        w.write_design(
            self.study.base.name(),
            &self.study.base.numeric_values(),
            &self.study.base_text,
        )?;
        w.attach(
            "study.toml",
            "application/toml",
            self.study.study_text.as_bytes(),
        )?;
        let summary = self.study.summary(self.results, self.ranks, self.status);
        let mut c = Cdr::new();
        for d in &summary.designs {
            let t = (d.design as u64).saturating_mul(1_000_000_000);
            c.clear();
            c.string(&serde_json::to_string(d).map_err(|x| RecordError::rerun(w.path(), x))?);
            w.write(designs, t, c.bytes())?;
            let value = d
                .metrics
                .as_ref()
                .and_then(|m| m.get(&summary.objective, &summary.loads_n))
                .filter(|_| d.rank.is_some());
            if let Some(v) = value {
                c.clear();
                c.layout(&[]);
                c.f64s(&[v]);
                w.write(objective, t, c.bytes())?;
            }
        }
        let mut json = serde_json::Map::new();
        json.insert(key::KIND.into(), "study".into());
        json.insert(key::STATUS.into(), self.status.into());
        json.insert(key::GEARBOUNCE_VERSION.into(), crate::VERSION.into());
        json.insert(
            "study".into(),
            serde_json::to_value(&summary).map_err(|x| RecordError::rerun(w.path(), x))?,
        );
        c.clear();
        c.string(&serde_json::Value::Object(json).to_string());
        let end = (summary.designs.len() as u64).saturating_mul(1_000_000_000);
        w.write(summary_channel, end, c.bytes())
    }
}
