//! A sweep's recordings and table.
//!
//! - `.rrd`: the curves against mesh frequency (one per load and direction,
//!   on a `mesh_frequency_hz` timeline in whole Hz), and for several loads,
//!   maps of loads × frequencies coloured by dynamic factor and by share of
//!   time out of contact, each drawn with its loads and frequencies written
//!   beside it and a colour key ([`crate::format::rrd::map`]). With the points' detail, every point's instants
//!   too, on the `step` and `sim_time` timelines under
//!   `/detail/<load>N/<direction>/<frequency>Hz/` (the run recording's
//!   scalar entities and `contact/interference_um`), written while the
//!   sweep runs ([`SweepDetail`]).
//! - `.mcap`, for Foxglove: one topic per load and direction
//!   (`/sweep/3000N/up`) carrying a `gearbounce_msgs/msg/SweepPoint` per
//!   point, logged at a time in seconds equal to its mesh frequency in Hz so
//!   that a plot against time reads as a plot against frequency; for several
//!   loads the maps as `Float32MultiArray`s; the design as metadata, the
//!   config as an attachment, and every point as JSON on
//!   `/gearbounce/summary` (which `inspect` and `compare` read back).
//! - CSV: one row per point ([`crate::sweep::CSV_COLUMNS`]).

use std::fs::File;
use std::path::Path;

use rerun::blueprint::{Blueprint, Horizontal, Spatial2DView, TimeSeriesView, Vertical};
use rerun::{AnyValues, Color, Scalars, SeriesLines, TextDocument, TimeColumn};

use super::Product;
use crate::format::cdr::Cdr;
use crate::format::mcap::{McapFile, Schema};
use crate::format::rrd::map::{Colouring, LabelledMap};
use crate::format::rrd::{send_traces, RrdStream};
use crate::record::RecordError;
use crate::schema::{
    detail_prefix, key, sweep_curve_entity, sweep_topic, CONFIG_ENTITY, PALETTE,
    PROPERTY_GEARBOUNCE, SUMMARY_TOPIC,
};
use crate::sim::ImpactRegime;
use crate::sweep::{load_frequency_map, Direction, PointRecord, SweepPoint};

/// Instants per chunk of a point's detail.
const DETAIL_BLOCK: usize = 4096;

/// The curves: entity leaf and plot title.
const CURVES: [(&str, &str); 4] = [
    (
        "max_contact_force_kn",
        "Peak contact force (kN), the book's Fig. 5.5",
    ),
    (
        "pinion_bearing_force_pp_n",
        "Pinion bearing force peak to peak (N), the book's Fig. 5.6",
    ),
    ("dynamic_factor", "Dynamic factor (peak / mean load)"),
    ("loss_of_contact_fraction", "Share of time out of contact"),
];

/// Colours of the impact regimes, in [`ImpactRegime::ALL`] order.
const REGIME_COLOURS: [[u8; 3]; 3] = [[90, 170, 90], [240, 180, 40], [200, 50, 50]];

/// An impact regime as the maps' key says it.
fn regime_label(r: ImpactRegime) -> &'static str {
    match r {
        ImpactRegime::None => "no impact",
        ImpactRegime::SingleSided => "single-sided impacts",
        ImpactRegime::DoubleSided => "double-sided impacts",
    }
}

/// A load as a label: `3 kN`, `500 N`.
fn load_label(load_n: f64) -> String {
    if load_n >= 1000.0 {
        format!("{} kN", crate::config::trim_number(load_n / 1000.0))
    } else {
        format!("{} N", crate::config::trim_number(load_n))
    }
}

/// Curve `k` of [`CURVES`] at one point.
fn value(p: &SweepPoint, k: usize) -> f64 {
    match k {
        0 => p.max_contact_force_n / 1000.0,
        1 => p.pinion_bearing_force_pp_n,
        2 => p.dynamic_factor,
        _ => p.loss_of_contact_fraction,
    }
}

/// A sweep's results, ready to be written.
#[derive(Debug, Clone, Copy)]
pub struct SweepProduct<'a> {
    /// Variant name.
    pub variant: &'a str,
    /// The config that produced it (TOML).
    pub config_toml: &'a str,
    /// Numeric design parameters (flattened keys).
    pub design_values: &'a [(String, f64)],
    /// The loads swept (N).
    pub loads_n: &'a [f64],
    /// The frequencies swept, rising (Hz).
    pub frequencies_hz: &'a [f64],
    /// The points computed, in sweep order.
    pub points: &'a [SweepPoint],
    /// Whether every point's instants are stored too.
    pub detail: bool,
    /// `complete`, or `interrupted` when a signal stopped the sweep (the
    /// points are those computed).
    pub status: &'a str,
    /// Whether the design has back flanks (`mesh.backlash_m`): the points
    /// then carry back-flank impacts and the impact regime.
    pub backlash: bool,
}

impl SweepProduct<'_> {
    /// The points as CSV: a header and one row per point.
    pub fn csv(&self) -> String {
        let mut out = String::from(crate::sweep::CSV_COLUMNS);
        if self.back_flank() {
            out.push(',');
            out.push_str(crate::sweep::CSV_BACK_COLUMNS);
        }
        out.push('\n');
        for p in self.points {
            out.push_str(&p.csv_row());
            out.push('\n');
        }
        out
    }

    fn maps(&self) -> bool {
        self.loads_n.len() > 1
    }

    /// Whether the design has back flanks (its points carry the regime).
    fn back_flank(&self) -> bool {
        self.backlash
    }

    /// A load × frequency grid (lightest load on top) drawn with its axes.
    fn load_map(&self, grid: Vec<f32>, colouring: Colouring) -> LabelledMap {
        LabelledMap {
            row_labels: self.loads_n.iter().map(|&l| load_label(l)).collect(),
            column_labels: self
                .frequencies_hz
                .iter()
                .map(|&f| crate::config::trim_number(f))
                .collect(),
            column_values: self.frequencies_hz.to_vec(),
            column_title: "mesh frequency (Hz)".into(),
            row_title: "mean load".into(),
            values: grid.into_iter().map(f64::from).collect(),
            colouring,
            marks: Vec::new(),
            labelled_rows: None,
            labelled_columns: None,
            overlays: Vec::new(),
        }
    }
}

impl Product for SweepProduct<'_> {
    fn title(&self) -> String {
        format!("{} sweep", self.variant)
    }

    fn blueprint(&self) -> Blueprint {
        let mut views: Vec<rerun::blueprint::ContainerLike> = CURVES
            .iter()
            .map(|(leaf, title)| {
                TimeSeriesView::new(*title)
                    .with_contents([format!("/sweep/{leaf}/**")])
                    .into()
            })
            .collect();
        let mut rows = vec![
            Horizontal::new([views.remove(0), views.remove(0)]).into(),
            Horizontal::new([views.remove(0), views.remove(0)]).into(),
        ];
        if self.maps() {
            // The maps side by side under the curves.
            let mut maps: Vec<rerun::blueprint::ContainerLike> = vec![
                Spatial2DView::new("Dynamic factor by load and mesh frequency")
                    .with_origin("/map/dynamic_factor")
                    .into(),
                Spatial2DView::new("Share of time out of contact by load and mesh frequency")
                    .with_origin("/map/loss_of_contact_fraction")
                    .into(),
            ];
            if self.back_flank() {
                maps.insert(
                    0,
                    Spatial2DView::new("Impact regime by load and mesh frequency")
                        .with_origin("/map/impact_regime")
                        .into(),
                );
            }
            let shares: Vec<f32> = (0..maps.len())
                .map(|i| {
                    if i == 0 && self.back_flank() {
                        1.4
                    } else {
                        1.0
                    }
                })
                .collect();
            rows.push(Horizontal::new(maps).with_column_shares(shares).into());
        }
        if self.detail {
            rows.push(
                rerun::blueprint::Tabs::new([TimeSeriesView::new(
                    "Every point's instants (switch the timeline to sim_time)",
                )
                .with_contents(["/detail/**"])
                .into()])
                .into(),
            );
        }
        // Open on the frequency axis of the curves, even when the points'
        // detail (on step and sim_time) has more rows.
        // The maps get twice a row of curves: their labels are as large on
        // screen as the curves' but sit on a picture that scales.
        let shares: Vec<f32> = (0..rows.len())
            .map(|i| if i == 2 && self.maps() { 2.0 } else { 1.0 })
            .collect();
        let layout = Vertical::new(rows).with_row_shares(shares);
        crate::format::rrd::collapsed_panels(Blueprint::new(layout)).with_time_panel(
            rerun::blueprint::TimePanel::new()
                .with_timeline("mesh_frequency_hz")
                .with_state(crate::format::rrd::PanelState::Collapsed),
        )
    }

    fn write_rrd(&self, out: &RrdStream) -> Result<(), RecordError> {
        let (rec, path) = (out.rec(), out.path());
        let e = |x: rerun::RecordingStreamError| RecordError::rerun(path, x);
        let se = |x: rerun::SerializationError| RecordError::rerun(path, x);
        rec.log_static(CONFIG_ENTITY, &TextDocument::new(self.config_toml))
            .map_err(e)?;
        for (li, &load) in self.loads_n.iter().enumerate() {
            for dir in [Direction::Up, Direction::Down] {
                let mut curve: Vec<&SweepPoint> = self
                    .points
                    .iter()
                    .filter(|p| p.mean_load_n == load && p.direction == dir)
                    .collect();
                if curve.is_empty() {
                    continue;
                }
                curve.sort_by(|a, b| a.mesh_frequency_hz.total_cmp(&b.mesh_frequency_hz));
                let rgb = PALETTE[li % PALETTE.len()];
                let shade = |c: u8| {
                    if dir == Direction::Up {
                        c
                    } else {
                        (c as u16 * 6 / 10) as u8
                    }
                };
                for (k, (leaf, _)) in CURVES.iter().enumerate() {
                    let entity = sweep_curve_entity(leaf, load, dir.as_str());
                    rec.log_static(
                        entity.as_str(),
                        &SeriesLines::new()
                            .with_names([format!(
                                "{} N {}",
                                crate::config::trim_number(load),
                                dir.as_str()
                            )])
                            .with_colors([Color::from_rgb(
                                shade(rgb[0]),
                                shade(rgb[1]),
                                shade(rgb[2]),
                            )]),
                    )
                    .map_err(e)?;
                    rec.send_columns(
                        entity.as_str(),
                        [TimeColumn::new_sequence(
                            "mesh_frequency_hz",
                            curve.iter().map(|p| p.mesh_frequency_hz.round() as i64),
                        )],
                        Scalars::new(curve.iter().map(|p| value(p, k)))
                            .columns_of_unit_batches()
                            .map_err(se)?,
                    )
                    .map_err(e)?;
                }
            }
        }
        if self.maps() {
            for (name, k) in [("dynamic_factor", 2usize), ("loss_of_contact_fraction", 3)] {
                let grid =
                    load_frequency_map(self.points, self.loads_n, self.frequencies_hz, |p| {
                        value(p, k)
                    });
                // A dynamic factor of 4 and more saturates, so that the onset
                // of bouncing stands out.
                let colouring = if k == 2 {
                    Colouring::Scale {
                        low: 1.0,
                        high: 4.0,
                        name: "dynamic factor".into(),
                    }
                } else {
                    Colouring::Scale {
                        low: 0.0,
                        high: 1.0,
                        name: "share of time out of contact".into(),
                    }
                };
                self.load_map(grid, colouring)
                    .log(rec, &format!("/map/{name}"))
                    .map_err(e)?;
            }
        }
        if self.back_flank() {
            // The regimes of a clearance system over load and frequency.
            let grid = load_frequency_map(self.points, self.loads_n, self.frequencies_hz, |p| {
                p.impact_regime.map_or(f64::NAN, |r| r.index() as f64)
            });
            let names = ImpactRegime::ALL
                .iter()
                .zip(REGIME_COLOURS)
                .map(|(r, rgb)| (regime_label(*r).to_string(), rgb))
                .collect();
            self.load_map(grid, Colouring::Categories { names })
                .log(rec, "/map/impact_regime")
                .map_err(e)?;
        }
        let text = |s: &str| [rerun::components::Text::from(s)];
        let points_json =
            serde_json::to_string(self.points).map_err(|x| RecordError::rerun(path, x))?;
        rec.send_property(
            PROPERTY_GEARBOUNCE,
            &AnyValues::default()
                .with_component::<rerun::components::Text>(key::KIND, text("sweep"))
                .with_component::<rerun::components::Text>(key::STATUS, text(self.status))
                .with_component::<rerun::components::Text>(key::VARIANT, text(self.variant))
                .with_component::<rerun::components::Text>(
                    key::GEARBOUNCE_VERSION,
                    text(crate::VERSION),
                )
                .with_component::<rerun::components::Text>(
                    key::DETAIL,
                    text(if self.detail { "every point" } else { "none" }),
                )
                .with_component::<rerun::components::Text>(key::POINTS_JSON, text(&points_json)),
        )
        .map_err(e)
    }

    fn write_mcap(&self, w: &mut McapFile) -> Result<(), RecordError> {
        let point_schema = w.add_schema(Schema::SweepPoint)?;
        let string_schema = w.add_schema(Schema::String)?;
        let mut c = Cdr::new();
        for &load in self.loads_n {
            for dir in [Direction::Up, Direction::Down] {
                let curve: Vec<&SweepPoint> = self
                    .points
                    .iter()
                    .filter(|p| p.mean_load_n == load && p.direction == dir)
                    .collect();
                if curve.is_empty() {
                    continue;
                }
                let channel =
                    w.add_channel(point_schema, &sweep_topic(load, dir.as_str()), None)?;
                for p in curve {
                    let time_ns = (p.mesh_frequency_hz * 1e9).round() as u64;
                    c.clear();
                    c.f64(p.mesh_frequency_hz);
                    c.f64(p.mean_load_n);
                    c.string(p.direction.as_str());
                    c.f64(p.max_contact_force_n);
                    c.f64(p.dynamic_factor);
                    c.f64(p.pinion_bearing_force_pp_n);
                    c.f64(p.loss_of_contact_fraction);
                    c.u32(p.loss_of_contact_events as u32);
                    c.u8(u8::from(p.settled));
                    c.u32(p.meshes_run as u32);
                    w.write(channel, time_ns, c.bytes())?;
                }
            }
        }
        if self.maps() {
            let f32_schema = w.add_schema(Schema::Float32MultiArray)?;
            for (name, k) in [("dynamic_factor", 2usize), ("loss_of_contact_fraction", 3)] {
                let grid =
                    load_frequency_map(self.points, self.loads_n, self.frequencies_hz, |p| {
                        value(p, k)
                    });
                let channel = w.add_channel(f32_schema, &format!("/map/{name}"), None)?;
                c.clear();
                c.layout(&[
                    ("load", self.loads_n.len() as u32),
                    ("frequency", self.frequencies_hz.len() as u32),
                ]);
                c.f32s(&grid);
                w.write(channel, 0, c.bytes())?;
            }
        }
        w.write_design(self.variant, self.design_values, self.config_toml)?;
        let mut json = serde_json::Map::new();
        json.insert(key::KIND.into(), "sweep".into());
        json.insert(key::STATUS.into(), self.status.into());
        json.insert(key::VARIANT.into(), self.variant.into());
        json.insert(key::GEARBOUNCE_VERSION.into(), crate::VERSION.into());
        json.insert(
            "points".into(),
            serde_json::to_value(self.points).map_err(|x| RecordError::io(w.path(), x.into()))?,
        );
        let summary = w.add_channel(string_schema, SUMMARY_TOPIC, None)?;
        c.clear();
        c.string(&serde_json::Value::Object(json).to_string());
        w.write(summary, 0, c.bytes())
    }
}

/// A sweep `.rrd` opened before the points run, so that each point's
/// instants are written (from any of the sweep's threads) as soon as the
/// point is done, not held in memory for the whole sweep.
pub struct SweepDetail {
    out: RrdStream,
}

impl SweepDetail {
    /// Opens `file` (final name `path`) with the layout of `header` (its
    /// points are not used yet).
    pub fn open(header: &SweepProduct<'_>, file: File, path: &Path) -> Result<Self, RecordError> {
        Ok(SweepDetail {
            out: super::open_rrd(header, file, path)?,
        })
    }

    /// Writes one point's instants under its `/detail/...` prefix.
    pub fn write_point(&self, p: &SweepPoint, r: &PointRecord) -> Result<(), RecordError> {
        write_detail(&self.out, p, r)
    }

    /// Writes the sweep's curves, maps and properties and closes the file.
    pub fn finish(self, product: &SweepProduct<'_>) -> Result<(), RecordError> {
        super::finish_rrd(product, self.out)
    }
}

/// Writes one point's instants under its prefix.
fn write_detail(out: &RrdStream, p: &SweepPoint, r: &PointRecord) -> Result<(), RecordError> {
    let prefix = detail_prefix(p.mean_load_n, p.direction.as_str(), p.mesh_frequency_hz);
    let per = r.lines * r.slices;
    for (b, rows) in r.rows.chunks(DETAIL_BLOCK).enumerate() {
        let steps: Vec<i64> = rows.iter().map(|x| x.step as i64).collect();
        let times_s: Vec<f64> = rows.iter().map(|x| x.time_s).collect();
        let mut scalars: [Vec<f64>; 8] = Default::default();
        for row in rows {
            for (column, v) in scalars.iter_mut().zip(row.scalars_in_trace_units()) {
                column.push(v);
            }
        }
        let start = b * DETAIL_BLOCK * per;
        let interference = r
            .interference_um
            .get(start..start + rows.len() * per)
            .map(|v| (r.lines, r.slices, v.to_vec()));
        send_traces(out, &prefix, &steps, &times_s, &scalars, interference)?;
    }
    out.check()
}
