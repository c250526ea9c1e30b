//! An x–y plot drawn so that it reads without the tool: axes with round
//! ticks and their values, axis titles, the points (and optionally lines
//! through groups of them), and points picked out with their labels, laid
//! out so that labels near one another do not cover each other.
//!
//! Like [`super::map`], the plot is one white picture with its margins in a
//! 2D view, in pixels, so that the viewer frames exactly it.

use super::text_at;
use rerun::{Color, Image, LineStrips2D, Points2D, RecordingStream};

/// Size of the plotting area (pixels).
const WIDTH: f32 = 640.0;
const HEIGHT: f32 = 380.0;
/// Width of a wide plot's plotting area (pixels), for a view that spans
/// the window: it keeps [`HEIGHT`], so its labels and ticks read at the
/// same size as a plot's beside it.
const WIDE_WIDTH: f32 = 1400.0;
/// Margins (pixels; the right one grows to hold the series' names).
const LEFT: f32 = 110.0;
const RIGHT: f32 = 40.0;
const TOP: f32 = 50.0;
const BOTTOM: f32 = 80.0;
/// Most ticks on an axis.
const MAX_TICKS: usize = 7;
/// Most points of a joined series drawn as dots too.
const MAX_DOTTED_POINTS: usize = 100;
/// Colour of axes, ticks and labels.
const INK: [u8; 3] = [40, 40, 40];
/// Colour of the picked points, their labels and leader lines.
const PICK_RGB: [u8; 3] = [220, 40, 40];
/// Radius of a picked point's marker (pixels).
const PICK_RADIUS_PX: f32 = 5.0;
/// A pick label's size against the plot where the default layouts draw it
/// (two plots across a 1600-pixel window): pixels per character, padding
/// and height. The viewer draws labels at a fixed size on the screen, so in
/// a larger view they only take less of the plot.
const LABEL_CHAR_PX: f32 = 12.0;
const LABEL_PAD_PX: f32 = 12.0;
const LABEL_HEIGHT_PX: f32 = 42.0;

/// One group of points, drawn in one colour (joined by a line when asked).
#[derive(Debug, Clone)]
pub struct Series {
    /// Name shown beside its last point (empty: none).
    pub name: String,
    /// Colour.
    pub rgb: [u8; 3],
    /// Whether to join the points in order.
    pub line: bool,
    /// The points (x, y); non-finite ones are left out.
    pub points: Vec<(f64, f64)>,
}

/// A plot, ready to be logged.
#[derive(Debug, Clone)]
pub struct Plot {
    /// Title of the horizontal axis, with its unit.
    pub x_title: String,
    /// Title of the vertical axis, with its unit.
    pub y_title: String,
    /// The groups of points.
    pub series: Vec<Series>,
    /// Points to pick out, each with its label.
    pub picks: Vec<((f64, f64), String)>,
    /// The largest value the vertical axis shows, when the data's would
    /// hide the rest (a spectrum's mesh line over its sidebands): values
    /// above it are drawn at the top.
    pub y_max: Option<f64>,
}

/// Round tick values covering `lo..=hi`: steps of 1, 2, 2.5 or 5 times a
/// power of ten, at most seven of them.
pub fn nice_ticks(lo: f64, hi: f64) -> Vec<f64> {
    ticks_at_most(lo, hi, MAX_TICKS)
}

/// Round tick values covering `lo..=hi`, at most `most` of them (at least
/// two).
fn ticks_at_most(lo: f64, hi: f64, most: usize) -> Vec<f64> {
    if !(lo.is_finite() && hi.is_finite()) {
        return Vec::new();
    }
    if hi <= lo {
        return vec![lo];
    }
    let raw = (hi - lo) / (most.max(2) - 1) as f64;
    let decade = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * decade)
        .find(|&s| s >= raw)
        .unwrap_or(10.0 * decade);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

/// A tick value as a label: as few digits as the step needs.
fn tick_label(v: f64, step: f64) -> String {
    let power = step.log10().floor();
    let quarter = (step / 10f64.powf(power) - 2.5).abs() < 1e-9;
    let digits = (-power + f64::from(u8::from(quarter))).max(0.0) as usize;
    let s = format!("{v:.digits$}");
    if s == "-0" {
        "0".to_string()
    } else {
        s
    }
}

/// `lo..hi` widened by a twentieth each side (a single value gets ±1 or
/// ±10 %).
fn padded(lo: f64, hi: f64) -> (f64, f64) {
    if hi > lo {
        let pad = (hi - lo) / 20.0;
        (lo - pad, hi + pad)
    } else {
        let pad = if lo == 0.0 { 1.0 } else { lo.abs() / 10.0 };
        (lo - pad, lo + pad)
    }
}

/// Where a label goes.
#[derive(Debug, Clone, Copy, PartialEq)]
enum LabelPlace {
    /// Where it wished to be.
    Own,
    /// Moved to the place whose top centre is this (pixels), up or down
    /// from where it wished to be; a leader line joins it to its point.
    Moved([f32; 2]),
}

/// A label to lay out.
#[derive(Debug, Clone, Copy)]
struct LabelWish<'a> {
    /// Where it would hang from: the centre of its top edge (pixels).
    at: [f32; 2],
    /// Its text.
    text: &'a str,
    /// How much of the height above `at` belongs to what it labels (a
    /// marker's diameter; 0 for a series name): a label moved up clears it.
    under_px: f32,
    /// Whether it would rather move up than down.
    prefer_up: bool,
}

impl<'a> LabelWish<'a> {
    /// The label of a picked point's marker at `m`: below it, moving up
    /// rather than down; centred on it, or shifted along as far as keeps
    /// it inside the plotting area (off the vertical axis's tick values),
    /// which still leaves the marker over it (`width_px`: the plotting
    /// area's width).
    fn of_marker(m: [f32; 2], text: &'a str, width_px: f32) -> LabelWish<'a> {
        let half = label_half_width(text);
        let x = if 2.0 * half < width_px {
            m[0].clamp(LEFT + half, LEFT + width_px - half)
        } else {
            LEFT + 0.5 * width_px
        };
        LabelWish {
            at: [x, m[1] + PICK_RADIUS_PX],
            text,
            under_px: 2.0 * PICK_RADIUS_PX,
            prefer_up: true,
        }
    }

    /// A series' name beside its line's last point `last`: to its right,
    /// clear of it, level with it.
    fn of_line_end(last: [f32; 2], name: &'a str) -> LabelWish<'a> {
        LabelWish {
            at: [
                last[0] + LABEL_GAP_PX + label_half_width(name),
                last[1] - 8.0,
            ],
            text: name,
            under_px: 0.0,
            prefer_up: false,
        }
    }
}

/// Half the width of a label of `text` (pixels, at the size the layout
/// assumes).
fn label_half_width(text: &str) -> f32 {
    0.5 * (LABEL_CHAR_PX * text.chars().count() as f32 + LABEL_PAD_PX)
}

/// A label's box `[left, top, right, bottom]` in pixels, hanging from
/// `top` and centred on `x`.
fn label_box(x: f32, top: f32, text: &str) -> [f32; 4] {
    let half = label_half_width(text);
    [x - half, top, x + half, top + LABEL_HEIGHT_PX]
}

/// Whether two boxes `[left, top, right, bottom]` overlap.
fn overlaps(a: &[f32; 4], b: &[f32; 4]) -> bool {
    a[0] < b[2] && b[0] < a[2] && a[1] < b[3] && b[1] < a[3]
}

/// The box a picked point's marker covers.
fn marker_box(m: [f32; 2]) -> [f32; 4] {
    [
        m[0] - PICK_RADIUS_PX,
        m[1] - PICK_RADIUS_PX,
        m[0] + PICK_RADIUS_PX,
        m[1] + PICK_RADIUS_PX,
    ]
}

/// Gap kept between a moved label and what it clears (pixels).
const LABEL_GAP_PX: f32 = 4.0;

/// Lays out the labels of the picked points, `picks`, and then the series'
/// names at their lines' ends, `names` (pixels, in the top `height` pixels
/// of the picture), and gives each one's place, picks first. The picks are
/// placed in turn ([`place_in_turn`]); the names are stacked in the order
/// of their lines' ends ([`stack_names`]), clear of the picks' labels and
/// the `obstacles`, or, where that stack would cover them, placed in turn
/// after the picks, top first.
fn layout_labels(
    picks: &[LabelWish],
    names: &[LabelWish],
    obstacles: &[[f32; 4]],
    height: f32,
) -> Vec<LabelPlace> {
    let mut placed = Vec::new();
    let mut places = place_in_turn(picks, &mut placed, obstacles, height);
    let mut order: Vec<usize> = (0..names.len()).collect();
    order.sort_by(|&a, &b| names[a].at[1].total_cmp(&names[b].at[1]));
    let sorted: Vec<LabelWish> = order.iter().map(|&k| names[k]).collect();
    let stacked = stack_names(&sorted, height);
    let clear = sorted.iter().zip(&stacked).all(|(w, place)| {
        let b = placed_box(w, place);
        !placed.iter().any(|p| overlaps(p, &b))
            && (*place == LabelPlace::Own || !obstacles.iter().any(|o| overlaps(o, &b)))
    });
    let sorted_places = if clear {
        stacked
    } else {
        place_in_turn(&sorted, &mut placed, obstacles, height)
    };
    let mut name_places = vec![LabelPlace::Own; names.len()];
    for (&k, place) in order.iter().zip(sorted_places) {
        name_places[k] = place;
    }
    places.extend(name_places);
    places
}

/// The box a label of `w` takes at `place`.
fn placed_box(w: &LabelWish, place: &LabelPlace) -> [f32; 4] {
    match place {
        LabelPlace::Own => label_box(w.at[0], w.at[1], w.text),
        LabelPlace::Moved(a) => label_box(a[0], a[1], w.text),
    }
}

/// Whether the labels of `a` and `b`, side by side, share a column.
fn share_column(a: &LabelWish, b: &LabelWish) -> bool {
    let (p, q) = (
        label_box(a.at[0], 0.0, a.text),
        label_box(b.at[0], 0.0, b.text),
    );
    p[0] < q[2] && q[0] < p[2]
}

/// Places the series' names `sorted` (in the order of their lines' ends,
/// top first) so that none covers another and their order down the picture
/// stays that of the lines: each name keeps its place unless a name above
/// it in its column covers it, and then goes just below that one; where
/// the names so pushed down would run past `height`, the stack rises from
/// the bottom as far as it must.
fn stack_names(sorted: &[LabelWish], height: f32) -> Vec<LabelPlace> {
    let step = LABEL_HEIGHT_PX + LABEL_GAP_PX;
    let mut tops: Vec<f32> = sorted.iter().map(|w| w.at[1]).collect();
    for k in 0..sorted.len() {
        for j in 0..k {
            if share_column(&sorted[j], &sorted[k]) && tops[j] + step > tops[k] {
                tops[k] = tops[j] + step;
            }
        }
    }
    for k in (0..sorted.len()).rev() {
        let pushed = tops[k] != sorted[k].at[1];
        if pushed && tops[k] + LABEL_HEIGHT_PX > height {
            tops[k] = (height - LABEL_HEIGHT_PX).max(0.0);
        }
        for j in k + 1..sorted.len() {
            if share_column(&sorted[j], &sorted[k]) && tops[k] + step > tops[j] {
                tops[k] = (tops[j] - step).max(0.0);
            }
        }
    }
    sorted
        .iter()
        .zip(tops)
        .map(|(w, top)| {
            if top == w.at[1] {
                LabelPlace::Own
            } else {
                LabelPlace::Moved([w.at[0], top])
            }
        })
        .collect()
}

/// Lays out `wishes` (pixels, in the top `height` pixels of the picture) in
/// the order given, after the labels already `placed` (to which each one's
/// box is added), so that the first ones keep their places: a label stays
/// where it wished to be when no label placed before covers that place.
/// Otherwise it moves up or down to the nearest place, just clear of a
/// label placed before or of one of the `obstacles` (or just over its own
/// point), where it covers neither, inside the picture; a label that
/// prefers up (a peak's: over a peak the plot is empty) takes a place above
/// its point when there is one. One with no free place stays where it
/// wished to be.
fn place_in_turn(
    wishes: &[LabelWish],
    placed: &mut Vec<[f32; 4]>,
    obstacles: &[[f32; 4]],
    height: f32,
) -> Vec<LabelPlace> {
    let mut places = Vec::new();
    for w in wishes {
        let own = label_box(w.at[0], w.at[1], w.text);
        if !placed.iter().any(|b| overlaps(b, &own)) {
            placed.push(own);
            places.push(LabelPlace::Own);
            continue;
        }
        let over_point = w.at[1] - w.under_px - LABEL_GAP_PX - LABEL_HEIGHT_PX;
        let mut tops: Vec<f32> = placed
            .iter()
            .chain(obstacles)
            .filter(|b| b[0] < own[2] && own[0] < b[2])
            .flat_map(|b| [b[1] - LABEL_GAP_PX - LABEL_HEIGHT_PX, b[3] + LABEL_GAP_PX])
            .chain([over_point])
            .filter(|&top| top >= 0.0 && top + LABEL_HEIGHT_PX <= height)
            .filter(|&top| {
                let b = label_box(w.at[0], top, w.text);
                !placed.iter().chain(obstacles).any(|p| overlaps(p, &b))
            })
            .collect();
        let below = |top: f32| w.prefer_up && top > over_point;
        tops.sort_by(|a, b| {
            below(*a)
                .cmp(&below(*b))
                .then((a - w.at[1]).abs().total_cmp(&(b - w.at[1]).abs()))
        });
        match tops.first() {
            Some(&top) => {
                placed.push(label_box(w.at[0], top, w.text));
                places.push(LabelPlace::Moved([w.at[0], top]));
            }
            None => {
                placed.push(own);
                places.push(LabelPlace::Own);
            }
        }
    }
    places
}

/// The right margin (pixels) that holds the labels of `names` where they
/// wish to be, right of a plotting area `width_px` wide: [`RIGHT`], or
/// more where a name reaches past it.
fn right_margin(names: &[LabelWish], width_px: f32) -> f32 {
    names
        .iter()
        .map(|w| label_box(w.at[0], w.at[1], w.text)[2] + 4.0 - (LEFT + width_px))
        .fold(RIGHT, f32::max)
}

/// The leader line from a point at `from` to its label moved to hang from
/// `anchor`: to the label's top edge when it is below, its bottom when above.
fn leader(from: [f32; 2], clear_px: f32, anchor: [f32; 2]) -> Vec<[f32; 2]> {
    if anchor[1] < from[1] {
        vec![
            [from[0], from[1] - clear_px],
            [anchor[0], anchor[1] + LABEL_HEIGHT_PX],
        ]
    } else {
        vec![[from[0], from[1] + clear_px], anchor]
    }
}

impl Plot {
    /// The axis range of the values `pick` takes from the points, padded;
    /// values above `cap` count as `cap`.
    fn range(&self, pick: impl Fn(&(f64, f64)) -> f64, cap: Option<f64>) -> (f64, f64) {
        let (lo, hi) = self
            .series
            .iter()
            .flat_map(|s| s.points.iter())
            .map(pick)
            .filter(|v| v.is_finite())
            .map(|v| cap.map_or(v, |c| v.min(c)))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            });
        if lo.is_finite() {
            padded(lo, hi)
        } else {
            (0.0, 1.0)
        }
    }

    /// Logs the plot under `entity` as static data, sized for a view of a
    /// grid or beside another.
    pub fn log(
        &self,
        rec: &RecordingStream,
        entity: &str,
    ) -> Result<(), rerun::RecordingStreamError> {
        self.log_sized(rec, entity, WIDTH)
    }

    /// Logs the plot under `entity` as static data, wide, for a view that
    /// spans the window (a trace over a revolution).
    pub fn log_wide(
        &self,
        rec: &RecordingStream,
        entity: &str,
    ) -> Result<(), rerun::RecordingStreamError> {
        self.log_sized(rec, entity, WIDE_WIDTH)
    }

    /// Logs the plot with a plotting area `width_px` wide.
    fn log_sized(
        &self,
        rec: &RecordingStream,
        entity: &str,
        width_px: f32,
    ) -> Result<(), rerun::RecordingStreamError> {
        let (x0, x1) = self.range(|p| p.0, None);
        let (y0, y1) = self.range(|p| p.1, self.y_max);
        let to_px = |x: f64, y: f64| -> [f32; 2] {
            let y = y.min(y1);
            [
                LEFT + ((x - x0) / (x1 - x0)) as f32 * width_px,
                TOP + (1.0 - ((y - y0) / (y1 - y0)) as f32) * HEIGHT,
            ]
        };
        let ink = Color::from_rgb(INK[0], INK[1], INK[2]);
        let mut lines: Vec<Vec<[f32; 2]>> = vec![vec![
            [LEFT, TOP],
            [LEFT, TOP + HEIGHT],
            [LEFT + width_px, TOP + HEIGHT],
        ]];
        let mut positions = Vec::new();
        let mut labels = Vec::new();
        // A wide plot has room for more ticks along its axis.
        let xt = ticks_at_most(x0, x1, (MAX_TICKS as f32 * width_px / WIDTH) as usize);
        let x_step = if xt.len() > 1 { xt[1] - xt[0] } else { 1.0 };
        for &x in &xt {
            let [px, _] = to_px(x, y0);
            lines.push(vec![[px, TOP + HEIGHT], [px, TOP + HEIGHT + 7.0]]);
            positions.push([px, TOP + HEIGHT + 14.0]);
            labels.push(tick_label(x, x_step));
        }
        let yt = nice_ticks(y0, y1);
        let y_step = if yt.len() > 1 { yt[1] - yt[0] } else { 1.0 };
        for &y in &yt {
            let [_, py] = to_px(x0, y);
            lines.push(vec![[LEFT - 7.0, py], [LEFT, py]]);
            let text = tick_label(y, y_step);
            positions.push([LEFT - 14.0 - 3.6 * text.chars().count() as f32, py - 8.0]);
            labels.push(text);
        }
        positions.push([LEFT + width_px / 2.0, TOP + HEIGHT + 46.0]);
        labels.push(self.x_title.clone());
        positions.push([
            LEFT + 3.6 * self.y_title.chars().count() as f32 - 60.0,
            TOP - 40.0,
        ]);
        labels.push(self.y_title.clone());
        rec.log_static(
            format!("{entity}/axes"),
            &LineStrips2D::new(lines)
                .with_colors([ink])
                .with_radii([0.8]),
        )?;
        rec.log_static(
            format!("{entity}/axis_labels"),
            &text_at(positions, labels, [ink]),
        )?;
        // The picks inside the plot, and each named series' last point.
        let picks: Vec<([f32; 2], &str)> = self
            .picks
            .iter()
            .filter(|((x, y), _)| *x >= x0 && *x <= x1 && *y >= y0)
            .map(|((x, y), l)| (to_px(*x, *y), l.as_str()))
            .collect();
        let series_px: Vec<Vec<[f32; 2]>> = self
            .series
            .iter()
            .map(|s| {
                s.points
                    .iter()
                    .filter(|p| p.0.is_finite() && p.1.is_finite())
                    .map(|p| to_px(p.0, p.1))
                    .collect()
            })
            .collect();
        let names: Vec<(usize, [f32; 2])> = self
            .series
            .iter()
            .zip(&series_px)
            .enumerate()
            .filter(|(_, (s, _))| !s.name.is_empty())
            .filter_map(|(k, (_, pts))| pts.last().map(|&last| (k, last)))
            .collect();
        // The picks' labels first (they carry values), then the names, to
        // the right of their lines' ends.
        let pick_wishes: Vec<LabelWish> = picks
            .iter()
            .map(|&(m, text)| LabelWish::of_marker(m, text, width_px))
            .collect();
        let name_wishes: Vec<LabelWish> = names
            .iter()
            .map(|&(k, last)| LabelWish::of_line_end(last, &self.series[k].name))
            .collect();
        let markers: Vec<[f32; 4]> = picks.iter().map(|(m, _)| marker_box(*m)).collect();
        // The picture, wide enough on the right for the names at the lines'
        // ends.
        let right = right_margin(&name_wishes, width_px);
        let (w, h) = (
            (LEFT + width_px + right).ceil() as u32,
            (TOP + HEIGHT + BOTTOM) as u32,
        );
        rec.log_static(
            format!("{entity}/picture"),
            &Image::from_rgb24(vec![255u8; (w * h * 3) as usize], [w, h]),
        )?;
        // Moved labels stay above the horizontal axis and its ticks.
        let places = layout_labels(&pick_wishes, &name_wishes, &markers, TOP + HEIGHT);
        let (pick_places, name_places) = places.split_at(picks.len());
        for (k, (s, pts)) in self.series.iter().zip(&series_px).enumerate() {
            let colour = Color::from_rgb(s.rgb[0], s.rgb[1], s.rgb[2]);
            if s.line && pts.len() > 1 {
                rec.log_static(
                    format!("{entity}/series/{k}/line"),
                    &LineStrips2D::new([pts.clone()])
                        .with_colors([colour])
                        .with_radii([1.2]),
                )?;
            }
            // A long line is drawn as a line alone: its points would hide it.
            let dotted = !(s.line && pts.len() > MAX_DOTTED_POINTS);
            let points = Points2D::new(if dotted { pts.clone() } else { Vec::new() })
                .with_colors([colour])
                .with_radii([if pts.len() > 40 { 2.5 } else { 5.0 }])
                .with_show_labels(false);
            rec.log_static(format!("{entity}/series/{k}/points"), &points)?;
        }
        for ((&(k, last), wish), place) in names.iter().zip(&name_wishes).zip(name_places) {
            let s = &self.series[k];
            let colour = Color::from_rgb(s.rgb[0], s.rgb[1], s.rgb[2]);
            let anchor = match place {
                LabelPlace::Own => wish.at,
                LabelPlace::Moved(anchor) => {
                    rec.log_static(
                        format!("{entity}/series/{k}/name_leader"),
                        &LineStrips2D::new([leader(last, 0.0, *anchor)])
                            .with_colors([colour])
                            .with_radii([0.6]),
                    )?;
                    *anchor
                }
            };
            rec.log_static(
                format!("{entity}/series/{k}/name"),
                &text_at([anchor], [s.name.clone()], [colour]),
            )?;
        }
        if !picks.is_empty() {
            log_picks(rec, entity, &picks, &pick_wishes, pick_places)?;
        }
        Ok(())
    }
}

/// Logs the picked points at `picks` (pixels) with their labels placed at
/// `places` from `wishes`: those in their own place, centred under their
/// markers, as the points' labels; those shifted along to stay in the
/// plot, under their markers, and the moved ones, joined to their markers
/// by leader lines, as labels of their own.
fn log_picks(
    rec: &RecordingStream,
    entity: &str,
    picks: &[([f32; 2], &str)],
    wishes: &[LabelWish],
    places: &[LabelPlace],
) -> Result<(), rerun::RecordingStreamError> {
    let colour = Color::from_rgb(PICK_RGB[0], PICK_RGB[1], PICK_RGB[2]);
    let (mut own, mut own_labels) = (Vec::new(), Vec::new());
    let (mut moved, mut anchors, mut moved_labels, mut leaders) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (((m, text), wish), place) in picks.iter().zip(wishes).zip(places) {
        match place {
            LabelPlace::Own if wish.at[0] == m[0] => {
                own.push(*m);
                own_labels.push(text.to_string());
            }
            LabelPlace::Own => {
                moved.push(*m);
                anchors.push(wish.at);
                moved_labels.push(text.to_string());
            }
            LabelPlace::Moved(anchor) => {
                moved.push(*m);
                anchors.push(*anchor);
                moved_labels.push(text.to_string());
                leaders.push(leader(*m, PICK_RADIUS_PX, *anchor));
            }
        }
    }
    rec.log_static(
        format!("{entity}/pick"),
        &Points2D::new(own)
            .with_radii([PICK_RADIUS_PX])
            .with_colors([colour])
            .with_labels(own_labels)
            .with_show_labels(true),
    )?;
    if !moved.is_empty() {
        rec.log_static(
            format!("{entity}/pick_moved/points"),
            &Points2D::new(moved)
                .with_radii([PICK_RADIUS_PX])
                .with_colors([colour])
                .with_show_labels(false),
        )?;
        rec.log_static(
            format!("{entity}/pick_moved/labels"),
            &text_at(anchors, moved_labels, [colour]),
        )?;
    }
    if !leaders.is_empty() {
        rec.log_static(
            format!("{entity}/pick_moved/leaders"),
            &LineStrips2D::new(leaders)
                .with_colors([colour])
                .with_radii([0.6]),
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The wishes of picks' labels at `markers`, below them.
    fn pick_wishes<'a>(markers: &[[f32; 2]], text: &'a str) -> Vec<LabelWish<'a>> {
        markers
            .iter()
            .map(|&m| LabelWish::of_marker(m, text, WIDTH))
            .collect()
    }

    /// The boxes the labels of `wishes` take where `places` puts them.
    fn boxes(wishes: &[LabelWish], places: &[LabelPlace]) -> Vec<[f32; 4]> {
        wishes
            .iter()
            .zip(places)
            .map(|(w, p)| {
                if let LabelPlace::Moved(a) = p {
                    assert_eq!(a[0], w.at[0], "a label moves only up or down");
                }
                placed_box(w, p)
            })
            .collect()
    }

    #[test]
    fn labels_apart_keep_their_places_and_close_ones_are_moved_apart() {
        let text = "+3 f_p: 140 N";
        let width = LABEL_CHAR_PX * 13.0 + LABEL_PAD_PX;
        // Far apart: each label stays below its own marker.
        let apart = [[LEFT + 200.0, 200.0], [LEFT + 200.0 + 1.1 * width, 200.0]];
        let markers: Vec<[f32; 4]> = apart.iter().map(|m| marker_box(*m)).collect();
        assert_eq!(
            layout_labels(&pick_wishes(&apart, text), &[], &markers, 500.0),
            [LabelPlace::Own, LabelPlace::Own]
        );
        // Close (a shaft order apart in the sideband view): the first keeps
        // its place, none covers another or a marker, and the second goes
        // up, over its marker.
        let close = [[300.0, 200.0], [385.0, 205.0], [470.0, 225.0]];
        let markers: Vec<[f32; 4]> = close.iter().map(|m| marker_box(*m)).collect();
        let wishes = pick_wishes(&close, text);
        let places = layout_labels(&wishes, &[], &markers, 500.0);
        assert_eq!(places[0], LabelPlace::Own);
        assert!(matches!(places[1], LabelPlace::Moved(a) if a[1] + LABEL_HEIGHT_PX < close[1][1]));
        let taken = boxes(&wishes, &places);
        for (i, b) in taken.iter().enumerate() {
            for (j, other) in taken.iter().enumerate().take(i) {
                assert!(!overlaps(b, other), "labels {i} and {j}: {taken:?}");
            }
            for (j, m) in markers.iter().enumerate() {
                if places[i] != LabelPlace::Own {
                    assert!(!overlaps(b, m), "label {i} on marker {j}: {taken:?}");
                }
            }
        }
        // No room anywhere (a picture one label tall): the label stays.
        let cramped = [[300.0, 5.0], [310.0, 5.0]];
        assert_eq!(
            layout_labels(&pick_wishes(&cramped, text), &[], &[], 50.0),
            [LabelPlace::Own, LabelPlace::Own]
        );
    }

    #[test]
    fn series_names_at_line_ends_side_by_side_move_apart() {
        // Two lines ending a few pixels apart (order tracks that meet at
        // the end of a run-up): the second name moves the least
        // that clears the first.
        let wishes = [
            LabelWish {
                at: [700.0, 400.0],
                text: "order 2",
                under_px: 0.0,
                prefer_up: false,
            },
            LabelWish {
                at: [700.0, 406.0],
                text: "order 3",
                under_px: 0.0,
                prefer_up: false,
            },
        ];
        let places = layout_labels(&[], &wishes, &[], 600.0);
        assert_eq!(places[0], LabelPlace::Own);
        // Just below the first is nearer than just above it.
        assert_eq!(
            places[1],
            LabelPlace::Moved([700.0, 400.0 + LABEL_HEIGHT_PX + 4.0])
        );
        let taken = boxes(&wishes, &places);
        assert!(!overlaps(&taken[0], &taken[1]));
    }

    #[test]
    fn stacked_names_keep_the_order_of_their_lines_ends() {
        // The run-up's order tracks near the bottom of the plot: order 3's
        // line ends below order 2's, too close for both names, and there is
        // no room under order 2's name for order 3's. In whatever order the
        // series come, the names read top to bottom as the lines do, inside
        // the picture, covering neither each other nor the pick's label to
        // their left, each moved no further than the stack needs.
        let height = 430.0;
        let name = |y: f32, text| LabelWish {
            at: [751.0, y],
            text,
            under_px: 0.0,
            prefer_up: false,
        };
        let (one, two, three) = (
            name(141.0, "order 1"),
            name(346.0, "order 2"),
            name(382.0, "order 3"),
        );
        let picks = [LabelWish::of_marker(
            [566.0, 412.0],
            "apart 872–1400 Hz",
            WIDTH,
        )];
        let marker = [marker_box([566.0, 412.0])];
        let step = LABEL_HEIGHT_PX + LABEL_GAP_PX;
        for names in [[one, two, three], [three, one, two]] {
            let places = layout_labels(&picks, &names, &marker, height);
            assert_eq!(places[0], LabelPlace::Own, "the pick keeps its place");
            let taken = boxes(&[&picks[..], &names[..]].concat(), &places);
            let of = |n: &LabelWish| {
                let k = 1 + names.iter().position(|m| m.text == n.text).expect("name");
                (places[k], taken[k])
            };
            assert_eq!(of(&one).0, LabelPlace::Own, "order 1 has room");
            let ((p2, b2), (p3, b3)) = (of(&two), of(&three));
            assert!(b2[3] <= b3[1], "order 2 above order 3: {taken:?}");
            assert!(b3[3] <= height, "inside the picture: {taken:?}");
            for (i, b) in taken.iter().enumerate() {
                for other in &taken[..i] {
                    assert!(!overlaps(b, other), "{taken:?}");
                }
            }
            for (p, wish) in [(p2, two.at[1]), (p3, three.at[1])] {
                if let LabelPlace::Moved(a) = p {
                    assert!((a[1] - wish).abs() <= step, "{places:?}");
                }
            }
        }
    }

    #[test]
    fn a_name_starts_just_right_of_its_lines_end() {
        for name in ["spur", "order 1", "[2] table.rrd"] {
            let w = LabelWish::of_line_end([500.0, 200.0], name);
            let b = label_box(w.at[0], w.at[1], w.text);
            assert_eq!(b[0], 500.0 + LABEL_GAP_PX, "{name}: {b:?}");
            assert!(b[1] < 200.0 && b[3] > 200.0, "level with the end: {b:?}");
        }
    }

    #[test]
    fn a_picks_label_near_an_edge_stays_inside_the_plot_over_its_marker() {
        let text = "pinion tooth 7 on the pitch line";
        let half = 0.5 * (LABEL_CHAR_PX * 32.0 + LABEL_PAD_PX);
        // Near the vertical axis: shifted right to start at it.
        let near = LabelWish::of_marker([LEFT + 30.0, 100.0], text, WIDTH);
        let b = label_box(near.at[0], near.at[1], text);
        assert_eq!(b[0], LEFT);
        assert!(b[0] <= LEFT + 30.0 && LEFT + 30.0 <= b[2]);
        // Near the right end: shifted left to end at it.
        let far = LabelWish::of_marker([LEFT + WIDTH - 5.0, 100.0], text, WIDTH);
        assert_eq!(label_box(far.at[0], far.at[1], text)[2], LEFT + WIDTH);
        // In the middle: centred on its marker.
        let mid = LabelWish::of_marker([LEFT + 300.0, 100.0], text, WIDTH);
        assert_eq!(mid.at, [LEFT + 300.0, 100.0 + PICK_RADIUS_PX]);
        let b = label_box(mid.at[0], mid.at[1], text);
        assert_eq!([b[0], b[2]], [LEFT + 300.0 - half, LEFT + 300.0 + half]);
        // In a wide plot the right end is further on: a label there ends at
        // the wide area's edge, and one where the narrow plot ends is
        // centred on its marker.
        let wide_far = LabelWish::of_marker([LEFT + WIDE_WIDTH - 5.0, 100.0], text, WIDE_WIDTH);
        assert_eq!(
            label_box(wide_far.at[0], wide_far.at[1], text)[2],
            LEFT + WIDE_WIDTH
        );
        let wide_mid = LabelWish::of_marker([LEFT + WIDTH - 5.0, 100.0], text, WIDE_WIDTH);
        assert_eq!(wide_mid.at[0], LEFT + WIDTH - 5.0);
    }

    #[test]
    fn the_picture_widens_for_a_long_name_at_a_line_end() {
        let name = |x: f32, text| LabelWish {
            at: [x, 100.0],
            text,
            under_px: 0.0,
            prefer_up: false,
        };
        assert_eq!(right_margin(&[], WIDTH), RIGHT);
        // A short name well inside the plot needs no more than the margin.
        assert_eq!(right_margin(&[name(LEFT + 100.0, "A")], WIDTH), RIGHT);
        // A file's name at the right end of the plot: the margin holds it.
        let long = name(LEFT + WIDTH, "[2] table.rrd");
        let margin = right_margin(&[long], WIDTH);
        assert!(margin > RIGHT);
        assert!(label_box(long.at[0], long.at[1], long.text)[2] < LEFT + WIDTH + margin);
    }

    #[test]
    fn ticks_are_round_and_cover_the_range() {
        let t = nice_ticks(0.0, 40e-6);
        assert!(t.len() >= 3 && t.len() <= MAX_TICKS, "{t:?}");
        assert_eq!(t.first().copied(), Some(0.0));
        assert!((t[1] - t[0] - 1e-5).abs() < 1e-18, "{t:?}");
        let t = nice_ticks(1.3, 5.9);
        assert_eq!(t, [2.0, 3.0, 4.0, 5.0]);
        assert_eq!(tick_label(2.5, 2.5), "2.5");
        assert_eq!(tick_label(20.0, 5.0), "20");
        assert_eq!(tick_label(0.25, 0.25), "0.25");
        // A wide plot's angle axis (a revolution, padded): 50° steps where
        // seven ticks give 100°.
        assert_eq!(nice_ticks(-18.0, 378.0), [0.0, 100.0, 200.0, 300.0]);
        let wide = ticks_at_most(
            -18.0,
            378.0,
            (MAX_TICKS as f32 * WIDE_WIDTH / WIDTH) as usize,
        );
        assert_eq!(wide, [0.0, 50.0, 100.0, 150.0, 200.0, 250.0, 300.0, 350.0]);
    }
}
