//! One rerun recording in which several archived runs are overlaid: each
//! quantity in its own plot, each variant under its own entity path with its
//! own colour (the same colour in every plot) and its name in the legend.

use rerun::blueprint::{Blueprint, TimeSeriesView, Vertical};
use rerun::{Color, Scalars, SeriesLines, TimeColumn};

use super::Product;
use crate::record::{RecordError, RrdStream};
use crate::schema::{TraceRow, PALETTE, SCALAR_TRACES};
use crate::sim::flank::FlankPattern;

/// The entity leaf of a trace: `/mesh/contact_force_n` → `mesh_contact_force_n`.
fn leaf(entity: &str) -> String {
    entity.trim_start_matches('/').replace('/', "_")
}

/// Several runs' traces, each labelled, to be overlaid.
#[derive(Debug, Clone, Copy)]
pub struct OverlayProduct<'a> {
    /// (label, trace rows) per run, in order.
    pub runs: &'a [(&'a str, &'a [TraceRow])],
    /// (label, flank pattern) of the runs that carry one: drawn side by
    /// side, and each against the first as a difference where their cells
    /// match.
    pub patterns: &'a [(&'a str, &'a FlankPattern)],
}

/// Whether two patterns have the same cells (slices and bins).
fn same_cells(a: &FlankPattern, b: &FlankPattern) -> bool {
    a.face_position_mm == b.face_position_mm && a.path_position_mm == b.path_position_mm
}

/// The entity of one file's pattern picture, or of its difference.
fn pattern_entity(i: usize, what: &str) -> String {
    format!("/compare/flank/{}_{what}", i + 1)
}

impl OverlayProduct<'_> {
    /// The views of the patterns: each run's, then each difference.
    fn pattern_views(&self) -> Vec<rerun::blueprint::ContainerLike> {
        let mut side = Vec::new();
        let mut diff = Vec::new();
        for (i, (label, p)) in self.patterns.iter().enumerate() {
            side.push(
                rerun::blueprint::Spatial2DView::new(format!(
                    "[{}] {label}: drive-flank pattern, mean load (N)",
                    i + 1
                ))
                .with_origin(pattern_entity(i, "pattern"))
                .into(),
            );
            if i > 0 && same_cells(self.patterns[0].1, p) {
                diff.push(
                    rerun::blueprint::Spatial2DView::new(format!(
                        "[{}] less [1]: change of mean load (N)",
                        i + 1
                    ))
                    .with_origin(pattern_entity(i, "difference"))
                    .into(),
                );
            }
        }
        let mut rows = vec![rerun::blueprint::Horizontal::new(side).into()];
        if !diff.is_empty() {
            rows.push(rerun::blueprint::Horizontal::new(diff).into());
        }
        rows
    }

    /// Logs the patterns and their differences.
    fn log_patterns(&self, out: &RrdStream) -> Result<(), RecordError> {
        use crate::record::flank::{picture, ACTIVE_MARGIN_BINS};
        let (rec, path) = (out.rec(), out.path());
        let Some((_, first)) = self.patterns.first() else {
            return Ok(());
        };
        // One colour scale and one stretch of the path for all that match
        // the first, so that the pictures read against each other.
        let matching: Vec<&FlankPattern> = self
            .patterns
            .iter()
            .map(|p| p.1)
            .filter(|p| same_cells(first, p))
            .collect();
        let top = matching
            .iter()
            .flat_map(|p| p.drive.mean_load_n.iter().copied())
            .fold(0.0f64, f64::max);
        let shown = matching
            .iter()
            .map(|p| p.active_bins(ACTIVE_MARGIN_BINS))
            .reduce(|a, b| a.start.min(b.start)..a.end.max(b.end))
            .unwrap_or(0..first.bins());
        let e = |x: rerun::RecordingStreamError| RecordError::rerun(path, x);
        for (i, (_, p)) in self.patterns.iter().enumerate() {
            let centre = p.centre(&p.drive).map(|c| (c.face_mm, c.path_mm));
            let same = same_cells(first, p);
            let range = if same {
                shown.clone()
            } else {
                p.active_bins(ACTIVE_MARGIN_BINS)
            };
            picture(
                p,
                &p.drive.mean_load_n,
                same.then_some(top),
                "mean load per cell (N)",
                centre,
                range,
            )
            .log(rec, &pattern_entity(i, "pattern"))
            .map_err(e)?;
            if i > 0 && same {
                let d: Vec<f64> = p
                    .drive
                    .mean_load_n
                    .iter()
                    .zip(&first.drive.mean_load_n)
                    .map(|(b, a)| b - a)
                    .collect();
                picture(
                    p,
                    &d,
                    None,
                    "change of mean load (N)",
                    centre,
                    shown.clone(),
                )
                .log(rec, &pattern_entity(i, "difference"))
                .map_err(e)?;
            }
        }
        Ok(())
    }
}

impl Product for OverlayProduct<'_> {
    fn title(&self) -> String {
        format!("comparison of {} runs", self.runs.len())
    }

    fn blueprint(&self) -> Blueprint {
        let views: Vec<rerun::blueprint::ContainerLike> = SCALAR_TRACES[..4]
            .iter()
            .map(|t| {
                TimeSeriesView::new(t.label)
                    .with_contents([format!("/compare/{}/**", leaf(t.path))])
                    .into()
            })
            .collect();
        if self.patterns.is_empty() {
            return Blueprint::new(Vertical::new(views));
        }
        Blueprint::new(rerun::blueprint::Tabs::new([
            Vertical::new(views).with_name("Traces").into(),
            Vertical::new(self.pattern_views())
                .with_name("Flank patterns")
                .into(),
        ]))
    }

    fn write_rrd(&self, out: &RrdStream) -> Result<(), RecordError> {
        self.log_patterns(out)?;
        let (rec, path, runs) = (out.rec(), out.path(), self.runs);
        let e = |x: rerun::RecordingStreamError| RecordError::rerun(path, x);
        let se = |x: rerun::SerializationError| RecordError::rerun(path, x);
        for (i, (label, rows)) in runs.iter().enumerate() {
            let rgb = PALETTE[i % PALETTE.len()];
            let safe: String = label
                .chars()
                .map(|c| {
                    if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                        c
                    } else {
                        '_'
                    }
                })
                .collect();
            for (k, trace) in SCALAR_TRACES.iter().enumerate() {
                let entity = format!("/compare/{}/{}_{}", leaf(trace.path), i + 1, safe);
                rec.log_static(
                    entity.as_str(),
                    &SeriesLines::new()
                        .with_names([*label])
                        .with_colors([Color::from_rgb(rgb[0], rgb[1], rgb[2])]),
                )
                .map_err(e)?;
                rec.send_columns(
                    entity.as_str(),
                    [
                        TimeColumn::new_sequence("step", rows.iter().map(|r| r.step as i64)),
                        TimeColumn::new_duration_secs("sim_time", rows.iter().map(|r| r.time_s)),
                    ],
                    Scalars::new(rows.iter().map(|r| r.scalars_in_trace_units()[k]))
                        .columns_of_unit_batches()
                        .map_err(se)?,
                )
                .map_err(e)?;
            }
        }
        Ok(())
    }
}

/// Several run-ups' order tracks, each file in its own colour, against
/// speed: one plot per signal and tracked order, for the signals any file
/// has.
#[derive(Debug, Clone, Copy)]
pub struct TracksOverlayProduct<'a> {
    /// (label, order analysis) per run-up, in order.
    pub runups: &'a [(&'a str, &'a crate::sim::orders::OrderAnalysis)],
}

/// Tracked orders overlaid (the first two: the mesh order and its double).
const OVERLAID_ORDERS: usize = 2;

impl TracksOverlayProduct<'_> {
    /// The signals any file has, in the order first met.
    fn signals(&self) -> Vec<String> {
        let mut out: Vec<String> = Vec::new();
        for (_, a) in self.runups {
            for s in &a.signals {
                if !out.contains(&s.name) {
                    out.push(s.name.clone());
                }
            }
        }
        out
    }

    /// The orders overlaid: the first tracked orders of the first file.
    fn orders(&self) -> Vec<f64> {
        self.runups
            .first()
            .map(|(_, a)| {
                a.tracked_orders
                    .iter()
                    .take(OVERLAID_ORDERS)
                    .copied()
                    .collect()
            })
            .unwrap_or_default()
    }
}

/// The entity of one overlaid plot.
fn tracks_entity(signal: &str, k: usize) -> String {
    format!("/compare/tracks/{signal}/order_{}", k + 1)
}

impl Product for TracksOverlayProduct<'_> {
    fn title(&self) -> String {
        format!("comparison of {} run-ups", self.runups.len())
    }

    fn blueprint(&self) -> Blueprint {
        let orders = self.orders();
        let rows: Vec<rerun::blueprint::ContainerLike> = self
            .signals()
            .iter()
            .map(|s| {
                let views: Vec<rerun::blueprint::ContainerLike> = orders
                    .iter()
                    .enumerate()
                    .map(|(k, o)| {
                        rerun::blueprint::Spatial2DView::new(format!(
                            "Order {o} of the {}",
                            crate::record::signal_title(s)
                        ))
                        .with_origin(tracks_entity(s, k))
                        .into()
                    })
                    .collect();
                rerun::blueprint::Horizontal::new(views)
                    .with_name(crate::record::signal_title(s))
                    .into()
            })
            .collect();
        // A tab of each signal: its orders side by side, each big enough to
        // read (all the signals in one column left each a strip); the
        // plots are static, so the panels start folded away.
        crate::format::rrd::collapsed_panels(Blueprint::new(rerun::blueprint::Tabs::new(rows)))
    }

    fn write_rrd(&self, out: &RrdStream) -> Result<(), RecordError> {
        use crate::format::rrd::plot::{Plot, Series};
        let (rec, path) = (out.rec(), out.path());
        for signal in self.signals() {
            for (k, order) in self.orders().iter().enumerate() {
                let mut series = Vec::new();
                for (i, (label, a)) in self.runups.iter().enumerate() {
                    let Some(s) = a.signals.iter().find(|s| s.name == signal) else {
                        continue;
                    };
                    let Some(t) = a.tracked_orders.iter().position(|o| o == order) else {
                        continue;
                    };
                    let mut points: Vec<(f64, f64)> = a
                        .speeds_hz
                        .iter()
                        .zip(&s.tracks[t])
                        .map(|(x, y)| (*x, *y))
                        .collect();
                    points.sort_by(|p, q| p.0.total_cmp(&q.0));
                    series.push(Series {
                        name: format!("[{}] {label}", i + 1),
                        rgb: PALETTE[i % PALETTE.len()],
                        line: true,
                        points,
                    });
                }
                Plot {
                    x_title: "speed: mesh frequency (Hz)".to_string(),
                    y_title: format!(
                        "order {order} amplitude, {}",
                        crate::record::signal_title(&signal)
                    ),
                    series,
                    picks: Vec::new(),
                    y_max: None,
                }
                .log(rec, &tracks_entity(&signal, k))
                .map_err(|x| RecordError::rerun(path, x))?;
            }
        }
        Ok(())
    }
}
