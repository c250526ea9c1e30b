//! The `.rrd` views of a run-up's order analysis, simulated or measured:
//! the order map (speed × mesh order, with the natural frequencies in
//! contact crossing it), the waterfall (speed × frequency, with the
//! Campbell lines of the natural frequencies in contact and apart and of
//! the mesh harmonics), and the order tracks of every signal against
//! speed, with where the teeth were apart. The speed axis is the mesh
//! frequency (Hz), and the pinion's rpm with the teeth numbered; it rises
//! left to right for a coast-down too. The numbers behind the pictures go
//! in as tensors (`/orders/data/…`), which the readers take back.

use rerun::blueprint::{ContainerLike, Grid, Horizontal, Spatial2DView, Tabs, Vertical};
use rerun::{RecordingStream, Tensor, TensorData};

use crate::format::rrd::map::{Colouring, LabelAt, LabelledMap, MapLine};
use crate::format::rrd::plot::{nice_ticks, Plot, Series};
use crate::format::rrd::TensorBuffer;
use crate::format::RecordError;
use crate::linear::{CampbellLine, SEPARATED_CASE};
use crate::schema::{order_array_entity, ORDERS, ORDER_ARRAYS};
use crate::sim::orders::{describe_signal, OrderAnalysis, SignalOrders, MAX_ORDER};

/// Colours of the tracked orders 1, 2 and 3.
const TRACK_RGB: [[u8; 3]; 3] = [[220, 50, 47], [38, 139, 210], [133, 153, 0]];
/// Colour of the stretches where the teeth are apart.
const APART_RGB: [u8; 3] = [203, 75, 22];
/// Colour of the natural frequencies in contact, apart, and of the mesh
/// harmonics, over the maps.
const IN_CONTACT_RGB: [u8; 3] = [255, 255, 255];
const APART_LINE_RGB: [u8; 3] = [255, 150, 60];
const HARMONIC_RGB: [u8; 3] = [170, 170, 170];
/// Share of a map's cells below the top of its colour scale.
const SCALE_QUANTILE: f64 = 0.995;
/// Most points of a line drawn over a map.
const MAX_LINE_POINTS: usize = 200;

/// The signal's name in words with its unit (`contact force (N)`).
pub(crate) fn signal_title(name: &str) -> String {
    match describe_signal(name) {
        Some((words, unit)) => format!("{words} ({unit})"),
        None => name.to_string(),
    }
}

/// The entity of one signal's plot of tracks.
fn tracks_entity(signal: &str) -> String {
    format!("{ORDERS}/tracks/{signal}")
}

/// The Orders tab: the order map and the waterfall of the first signal
/// above, the order tracks of every signal below.
pub(crate) fn view(signals: &[String]) -> ContainerLike {
    let [map, waterfall] = map_views(signals, false);
    Vertical::new([
        Horizontal::new([map, waterfall]).into(),
        Horizontal::new(track_views(signals)).into(),
    ])
    .with_row_shares([3.0, 2.0])
    .with_name("Orders")
    .into()
}

/// The same views for a narrower place (a tour's chapter beside its text):
/// a tab for the order map, one for the waterfall and one for the order
/// tracks, two across, so that each draws large enough to read.
pub(crate) fn tabbed_view(signals: &[String]) -> ContainerLike {
    let [map, waterfall] = map_views(signals, true);
    Tabs::new([
        map,
        waterfall,
        Grid::new(track_views(signals))
            .with_grid_columns(2)
            .with_name("Order tracks")
            .into(),
    ])
    .into()
}

/// The order map and the waterfall of the first of `signals`; `short`:
/// titles short enough for a row of tabs.
fn map_views(signals: &[String], short: bool) -> [ContainerLike; 2] {
    let (map, waterfall) = if short {
        (
            "Order map: speed × mesh order".to_string(),
            "Waterfall with the Campbell lines".to_string(),
        )
    } else {
        let first = signals
            .first()
            .map_or("the signal".to_string(), |s| signal_title(s));
        (
            format!("Order map of the {first}: speed × mesh order"),
            format!("Waterfall of the {first} with the Campbell lines: speed × frequency"),
        )
    };
    [
        Spatial2DView::new(map)
            .with_origin(format!("{ORDERS}/map"))
            .into(),
        Spatial2DView::new(waterfall)
            .with_origin(format!("{ORDERS}/waterfall"))
            .into(),
    ]
}

/// The order tracks of each of `signals`.
fn track_views(signals: &[String]) -> Vec<ContainerLike> {
    signals
        .iter()
        .map(|s| {
            Spatial2DView::new(format!("Order tracks of the {}", signal_title(s)))
                .with_origin(tracks_entity(s))
                .into()
        })
        .collect()
}

/// Window indices in order of rising speed.
fn by_speed(a: &OrderAnalysis) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..a.speeds_hz.len()).collect();
    idx.sort_by(|&i, &j| a.speeds_hz[i].total_cmp(&a.speeds_hz[j]));
    idx
}

/// The column position (in columns from the left edge) of speed `hz` on
/// the rising speeds `sorted`: fractional between window centres.
fn column_of(sorted: &[f64], hz: f64) -> f64 {
    let n = sorted.len();
    if n == 0 {
        return 0.0;
    }
    let k = sorted.partition_point(|&s| s < hz);
    if k == 0 {
        return 0.5;
    }
    if k >= n {
        return n as f64 - 0.5;
    }
    let (a, b) = (sorted[k - 1], sorted[k]);
    let u = if b > a { (hz - a) / (b - a) } else { 0.0 };
    k as f64 - 0.5 + u
}

/// The top of a colour scale: the [`SCALE_QUANTILE`] of `values`.
fn scale_top(mut values: Vec<f64>) -> f64 {
    values.retain(|v| v.is_finite());
    if values.is_empty() {
        return 1.0;
    }
    values.sort_by(f64::total_cmp);
    let at = ((values.len() - 1) as f64 * SCALE_QUANTILE).round() as usize;
    let top = values[at.min(values.len() - 1)];
    if top > 0.0 {
        top
    } else {
        1.0
    }
}

/// The speed axis of a map over the rising speeds `sorted`: a label for
/// each column, the columns nearest round speeds to show them at, and the
/// axis title (Hz, and the pinion's rpm below with its teeth known).
fn speed_axis(sorted: &[f64], teeth: Option<u32>) -> (Vec<String>, Vec<usize>, String) {
    let mut labels = vec![String::new(); sorted.len()];
    let mut picks = Vec::new();
    let (lo, hi) = match (sorted.first(), sorted.last()) {
        (Some(&a), Some(&b)) => (a, b),
        _ => (0.0, 0.0),
    };
    for f in nice_ticks(lo, hi) {
        if f < lo || f > hi {
            continue;
        }
        let j = sorted.partition_point(|&s| s < f).min(sorted.len() - 1);
        let j = if j > 0 && (sorted[j - 1] - f).abs() < (sorted[j] - f).abs() {
            j - 1
        } else {
            j
        };
        if picks.contains(&j) {
            continue;
        }
        picks.push(j);
        labels[j] = match teeth {
            Some(z) => format!("{f:.0}\n{:.0} rpm", 60.0 * f / f64::from(z)),
            None => format!("{f:.0}"),
        };
    }
    let title = match teeth {
        Some(z) => format!("speed: mesh frequency (Hz), and the pinion's rpm (60 f / {z})"),
        None => "speed: mesh frequency (Hz)".to_string(),
    };
    (labels, picks, title)
}

/// A signal's map (window-major `amplitude`, `bins` a window) laid out for
/// a picture: the windows by rising speed across, the bins up the side
/// (the first at the bottom).
struct SpeedGrid {
    /// The speeds of the columns, rising (Hz).
    sorted: Vec<f64>,
    /// The cells, row-major, the top row first.
    values: Vec<f64>,
    /// The top of the colour scale, from the rows above the lowest bin
    /// (the mean, order or frequency 0, is left out).
    top: f64,
}

fn speed_grid(a: &OrderAnalysis, amplitude: &[f64], bins: usize) -> SpeedGrid {
    let idx = by_speed(a);
    let sorted: Vec<f64> = idx.iter().map(|&w| a.speeds_hz[w]).collect();
    let cols = idx.len();
    let mut values = vec![f64::NAN; bins * cols];
    for (j, &w) in idx.iter().enumerate() {
        for k in 0..bins {
            values[(bins - 1 - k) * cols + j] =
                amplitude.get(w * bins + k).copied().unwrap_or(f64::NAN);
        }
    }
    let top = scale_top(
        values
            .chunks(cols.max(1))
            .take(bins.saturating_sub(1))
            .flatten()
            .copied()
            .collect(),
    );
    SpeedGrid {
        sorted,
        values,
        top,
    }
}

/// The order map of `signal`: orders up the side (highest on top), speed
/// across; with the natural frequencies in contact drawn as the orders
/// they excite at each speed (`f_n / speed`), and the bands apart along
/// the top.
fn order_map(
    a: &OrderAnalysis,
    signal: &SignalOrders,
    campbell: &[CampbellLine],
    bands: &[[f64; 2]],
    teeth: Option<u32>,
) -> LabelledMap {
    let bins = a.orders.len();
    let rows = bins;
    let SpeedGrid {
        sorted,
        values,
        top,
    } = speed_grid(a, &signal.order_amplitude, bins);
    let cols = sorted.len();
    let per_order = a.window_meshes as f64;
    let row_of_order = |o: f64| (bins as f64 - 1.0 - o * per_order) + 0.5;
    let mut labelled_rows = Vec::new();
    let mut row_labels = vec![String::new(); rows];
    for (k, &o) in a.orders.iter().enumerate() {
        let halves = o * 2.0;
        if (halves - halves.round()).abs() < 1e-9 {
            let i = bins - 1 - k;
            labelled_rows.push(i);
            row_labels[i] = match teeth {
                Some(z) if (o - o.round()).abs() < 1e-9 && o > 0.0 => {
                    format!("{o} = {} p", (o * f64::from(z)).round())
                }
                _ => format!("{o}"),
            };
        }
    }
    let mut overlays = Vec::new();
    // Each natural frequency in contact falls through the orders as the
    // speed rises, labelled at its fastest end; those ending in the lowest
    // tenth of the orders, where their labels would cover each other,
    // share one label.
    let low_order = 0.1 * MAX_ORDER;
    let fastest_hz = sorted.last().copied().unwrap_or(f64::INFINITY);
    let mut low = Vec::new();
    for l in campbell.iter().filter(|l| l.case != SEPARATED_CASE) {
        let points: Vec<[f64; 2]> = sorted
            .iter()
            .enumerate()
            .step_by(cols.div_ceil(MAX_LINE_POINTS).max(1))
            .map(|(j, &s)| (j, l.frequency_hz / s))
            .filter(|(_, o)| *o <= MAX_ORDER)
            .map(|(j, o)| [j as f64 + 0.5, row_of_order(o)])
            .collect();
        if points.len() >= 2 {
            let label = if l.frequency_hz / fastest_hz < low_order {
                low.push(format!("{:.0}", l.frequency_hz));
                String::new()
            } else {
                format!("mode {} in contact, {:.0} Hz", l.mode, l.frequency_hz)
            };
            overlays.push(MapLine {
                points,
                label,
                label_at: LabelAt::End,
                rgb: IN_CONTACT_RGB,
            });
        }
    }
    if !low.is_empty() {
        overlays.push(MapLine {
            points: vec![[cols as f64, row_of_order(low_order)]],
            label: format!("low modes in contact (Hz): {}", low.join(", ")),
            label_at: LabelAt::End,
            rgb: IN_CONTACT_RGB,
        });
    }
    // The stretches apart along the top edge, the widest named under its
    // middle (inside the grid, clear of the titles above it).
    let spans: Vec<[f64; 2]> = bands
        .iter()
        .map(|b| {
            [
                column_of(&sorted, b[0].min(b[1])),
                column_of(&sorted, b[0].max(b[1])),
            ]
        })
        .collect();
    let widest = (0..spans.len())
        .max_by(|&a, &b| (spans[a][1] - spans[a][0]).total_cmp(&(spans[b][1] - spans[b][0])));
    for (k, [lo, hi]) in spans.into_iter().enumerate() {
        overlays.push(MapLine {
            points: vec![[lo, 0.3], [hi, 0.3]],
            label: if Some(k) == widest {
                "teeth apart".to_string()
            } else {
                String::new()
            },
            label_at: LabelAt::UnderMiddle,
            rgb: APART_RGB,
        });
    }
    let (column_labels, column_picks, column_title) = speed_axis(&sorted, teeth);
    LabelledMap {
        row_labels,
        column_labels,
        column_values: sorted,
        column_title,
        row_title: match teeth {
            Some(_) => "mesh order (= pinion orders p)".to_string(),
            None => "mesh order".to_string(),
        },
        values,
        colouring: Colouring::Scale {
            low: 0.0,
            high: top,
            name: format!("amplitude, {}", signal_title(&signal.name)),
        },
        marks: Vec::new(),
        labelled_rows: Some(labelled_rows),
        labelled_columns: Some(column_picks),
        overlays,
    }
}

/// The waterfall of `signal`: frequency up the side, speed across, with
/// the natural frequencies (level lines) and the mesh harmonics (rising
/// lines) over it.
fn waterfall(
    a: &OrderAnalysis,
    signal: &SignalOrders,
    campbell: &[CampbellLine],
    teeth: Option<u32>,
) -> LabelledMap {
    let bins = a.frequencies_hz.len();
    let SpeedGrid {
        sorted,
        values,
        top,
    } = speed_grid(a, &signal.frequency_amplitude, bins);
    let cols = sorted.len();
    let df = a
        .frequencies_hz
        .get(1)
        .map_or(1.0, |f1| f1 - a.frequencies_hz[0]);
    let top_hz = a.frequencies_hz.last().copied().unwrap_or(0.0);
    let row_of = |f: f64| (bins as f64 - 1.0 - f / df) + 0.5;
    let mut row_labels = vec![String::new(); bins];
    let mut labelled_rows = Vec::new();
    for f in nice_ticks(0.0, top_hz) {
        let k = (f / df).round() as usize;
        if k < bins {
            let i = bins - 1 - k;
            labelled_rows.push(i);
            row_labels[i] = format!("{f:.0}");
        }
    }
    let mut overlays = Vec::new();
    // Level lines, labelled at their left end (their points run right to
    // left); those in the lowest tenth of the range share one label.
    let ends = [cols as f64, 0.0];
    let low_hz = 0.1 * top_hz;
    let drawn: Vec<&CampbellLine> = campbell
        .iter()
        .filter(|l| l.frequency_hz <= top_hz)
        .collect();
    let mut low = Vec::new();
    for l in &drawn {
        let apart = l.case == SEPARATED_CASE;
        let label = if l.frequency_hz < low_hz {
            low.push(format!(
                "{:.0}{}",
                l.frequency_hz,
                if apart { " apart" } else { "" }
            ));
            String::new()
        } else if apart {
            format!("mode {} apart: {:.0} Hz", l.mode, l.frequency_hz)
        } else {
            format!("mode {} in contact: {:.0} Hz", l.mode, l.frequency_hz)
        };
        overlays.push(MapLine {
            points: ends.iter().map(|&x| [x, row_of(l.frequency_hz)]).collect(),
            label,
            label_at: LabelAt::End,
            rgb: if apart {
                APART_LINE_RGB
            } else {
                IN_CONTACT_RGB
            },
        });
    }
    if !low.is_empty() {
        overlays.push(MapLine {
            points: vec![[0.0, row_of(low_hz)]],
            label: format!("low modes (Hz): {}", low.join(", ")),
            label_at: LabelAt::End,
            rgb: IN_CONTACT_RGB,
        });
    }
    for h in 1..=(MAX_ORDER as usize) {
        let points: Vec<[f64; 2]> = sorted
            .iter()
            .enumerate()
            .step_by(cols.div_ceil(MAX_LINE_POINTS).max(1))
            .chain(sorted.iter().enumerate().next_back())
            .filter(|(_, &s)| h as f64 * s <= top_hz)
            .map(|(j, &s)| [j as f64 + 0.5, row_of(h as f64 * s)])
            .collect();
        if points.len() >= 2 {
            overlays.push(MapLine {
                points,
                label: format!("{h}× mesh"),
                label_at: LabelAt::End,
                rgb: HARMONIC_RGB,
            });
        }
    }
    let (column_labels, column_picks, column_title) = speed_axis(&sorted, teeth);
    LabelledMap {
        row_labels,
        column_labels,
        column_values: sorted,
        column_title,
        row_title: "frequency (Hz)".to_string(),
        values,
        colouring: Colouring::Scale {
            low: 0.0,
            high: top,
            name: format!("amplitude, {}", signal_title(&signal.name)),
        },
        marks: Vec::new(),
        labelled_rows: Some(labelled_rows),
        labelled_columns: Some(column_picks),
        overlays,
    }
}

/// The tracks of `signal`'s tracked orders against speed, with the bands
/// apart along the bottom.
fn tracks(a: &OrderAnalysis, signal: &SignalOrders, bands: &[[f64; 2]]) -> Plot {
    let idx = by_speed(a);
    let mut series: Vec<Series> = a
        .tracked_orders
        .iter()
        .zip(&signal.tracks)
        .enumerate()
        .map(|(k, (o, track))| Series {
            name: format!("order {o}"),
            rgb: TRACK_RGB[k % TRACK_RGB.len()],
            line: true,
            points: idx
                .iter()
                .map(|&w| (a.speeds_hz[w], track.get(w).copied().unwrap_or(f64::NAN)))
                .collect(),
        })
        .collect();
    let mut picks = Vec::new();
    // The bands wide enough to hold their label are named; all are drawn.
    let range = match (idx.first(), idx.last()) {
        (Some(&first), Some(&last)) => (a.speeds_hz[last] - a.speeds_hz[first]).abs(),
        _ => 0.0,
    };
    for b in bands {
        let (lo, hi) = (b[0].min(b[1]), b[0].max(b[1]));
        series.push(Series {
            name: String::new(),
            rgb: APART_RGB,
            line: true,
            points: vec![(lo, 0.0), (hi, 0.0)],
        });
        if hi - lo >= 0.15 * range {
            picks.push(((0.5 * (lo + hi), 0.0), format!("apart {lo:.0}–{hi:.0} Hz")));
        }
    }
    Plot {
        x_title: "speed: mesh frequency (Hz)".to_string(),
        y_title: format!("order amplitude, {}", signal_title(&signal.name)),
        series,
        picks,
        y_max: None,
    }
}

/// Logs the order analysis `a`: the map and the waterfall of its first
/// signal, the tracks of each, and every signal's numbers as tensors.
pub(crate) fn log(
    rec: &RecordingStream,
    path: &std::path::Path,
    a: &OrderAnalysis,
    campbell: &[CampbellLine],
    bands: &[[f64; 2]],
    teeth: Option<u32>,
) -> Result<(), RecordError> {
    let e = |x: rerun::RecordingStreamError| RecordError::rerun(path, x);
    if let Some(first) = a.signals.first() {
        order_map(a, first, campbell, bands, teeth)
            .log(rec, &format!("{ORDERS}/map"))
            .map_err(e)?;
        waterfall(a, first, campbell, teeth)
            .log(rec, &format!("{ORDERS}/waterfall"))
            .map_err(e)?;
    }
    let windows = a.speeds_hz.len() as u64;
    for s in &a.signals {
        tracks(a, s, bands)
            .log(rec, &tracks_entity(&s.name))
            .map_err(e)?;
        for (array, values, columns) in [
            (ORDER_ARRAYS[0], &s.order_amplitude, a.orders.len()),
            (
                ORDER_ARRAYS[1],
                &s.frequency_amplitude,
                a.frequencies_hz.len(),
            ),
        ] {
            rec.log_static(
                order_array_entity(&s.name, array),
                &Tensor::new(
                    TensorData::new(
                        vec![windows, columns as u64],
                        TensorBuffer::F64(values.clone().into()),
                    )
                    .with_dim_names([
                        "window",
                        if array == ORDER_ARRAYS[0] {
                            "order"
                        } else {
                            "frequency"
                        },
                    ]),
                ),
            )
            .map_err(e)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A run-up's analysis of 11 windows from 400 to 1400 Hz, 37 meshes
    /// each, with every amplitude zero.
    fn analysis() -> OrderAnalysis {
        let windows = 11;
        let window_meshes = 37;
        let bins = 4 * window_meshes + 1;
        let speeds_hz: Vec<f64> = (0..windows).map(|w| 400.0 + 100.0 * w as f64).collect();
        OrderAnalysis {
            window_start_s: (0..windows).map(|w| w as f64 * 0.1).collect(),
            window_meshes,
            orders: (0..bins).map(|k| k as f64 / window_meshes as f64).collect(),
            frequencies_hz: (0..bins).map(|k| 40.0 * k as f64).collect(),
            tracked_orders: vec![1.0, 2.0],
            signals: vec![SignalOrders {
                name: "contact_force_n".to_string(),
                order_amplitude: vec![0.0; windows * bins],
                frequency_amplitude: vec![0.0; windows * bins],
                tracks: vec![vec![0.0; windows]; 2],
            }],
            speeds_hz,
        }
    }

    fn line(case: &str, mode: usize, frequency_hz: f64) -> CampbellLine {
        CampbellLine {
            case: case.to_string(),
            mode,
            frequency_hz,
        }
    }

    #[test]
    fn the_order_map_labels_each_mode_once_and_names_the_widest_stretch_apart() {
        // The book pair's modes in contact at 66, 110 and 144 Hz end below
        // order 0.4 at 1400 Hz, where their labels would sit on each
        // other: one label names them. Mode 4 (1460 Hz) has its own; the
        // modes apart are not drawn on the order map.
        let a = analysis();
        let contact = crate::linear::FULL_CONTACT_CASE;
        let campbell = [
            line(contact, 1, 66.0),
            line(contact, 2, 110.0),
            line(contact, 3, 144.0),
            line(contact, 4, 1460.0),
            line(SEPARATED_CASE, 1, 65.0),
        ];
        let bands = [[560.0, 580.0], [1400.0, 872.0]];
        let map = order_map(&a, &a.signals[0], &campbell, &bands, Some(37));
        let labels: Vec<&str> = map
            .overlays
            .iter()
            .map(|l| l.label.as_str())
            .filter(|l| !l.is_empty())
            .collect();
        assert_eq!(
            labels,
            [
                "mode 4 in contact, 1460 Hz",
                "low modes in contact (Hz): 66, 110, 144",
                "teeth apart"
            ]
        );
        // Four mode lines drawn, and the low modes' label is no line.
        let drawn = map.overlays.iter().filter(|l| l.points.len() >= 2);
        assert_eq!(drawn.filter(|l| l.rgb == IN_CONTACT_RGB).count(), 4);
        // The label of the stretches apart goes under the wider one,
        // 872 to 1400 Hz (columns 5.22 to 10.5 of 11).
        let apart = map
            .overlays
            .iter()
            .find(|l| l.label == "teeth apart")
            .expect("labelled");
        assert_eq!(apart.label_at, LabelAt::UnderMiddle);
        assert!(
            (apart.points[0][0] - 5.22).abs() < 0.01 && (apart.points[1][0] - 10.5).abs() < 0.01,
            "{:?}",
            apart.points
        );
    }
}
