//! An x–y plot drawn so that it reads without the tool: axes with round
//! ticks and their values, axis titles, the points (and optionally lines
//! through groups of them), and one point picked out with its label.
//!
//! Like [`super::map`], the plot is one white picture with its margins in a
//! 2D view, in pixels, so that the viewer frames exactly it.

use rerun::{Color, Image, LineStrips2D, Points2D, RecordingStream};

/// Size of the plotting area (pixels).
const WIDTH: f32 = 640.0;
const HEIGHT: f32 = 380.0;
/// Margins (pixels).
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
    if !(lo.is_finite() && hi.is_finite()) {
        return Vec::new();
    }
    if hi <= lo {
        return vec![lo];
    }
    let raw = (hi - lo) / (MAX_TICKS - 1) as f64;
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

    /// Logs the plot under `entity` as static data.
    pub fn log(
        &self,
        rec: &RecordingStream,
        entity: &str,
    ) -> Result<(), rerun::RecordingStreamError> {
        let (x0, x1) = self.range(|p| p.0, None);
        let (y0, y1) = self.range(|p| p.1, self.y_max);
        let to_px = |x: f64, y: f64| -> [f32; 2] {
            let y = y.min(y1);
            [
                LEFT + ((x - x0) / (x1 - x0)) as f32 * WIDTH,
                TOP + (1.0 - ((y - y0) / (y1 - y0)) as f32) * HEIGHT,
            ]
        };
        let (w, h) = (
            (LEFT + WIDTH + RIGHT) as u32,
            (TOP + HEIGHT + BOTTOM) as u32,
        );
        rec.log_static(
            format!("{entity}/picture"),
            &Image::from_rgb24(vec![255u8; (w * h * 3) as usize], [w, h]),
        )?;
        let ink = Color::from_rgb(INK[0], INK[1], INK[2]);
        let mut lines: Vec<Vec<[f32; 2]>> = vec![vec![
            [LEFT, TOP],
            [LEFT, TOP + HEIGHT],
            [LEFT + WIDTH, TOP + HEIGHT],
        ]];
        let mut positions = Vec::new();
        let mut labels = Vec::new();
        let xt = nice_ticks(x0, x1);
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
        positions.push([LEFT + WIDTH / 2.0, TOP + HEIGHT + 46.0]);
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
            &Points2D::new(positions)
                .with_labels(labels)
                .with_radii([0.1])
                .with_colors([ink])
                .with_show_labels(true),
        )?;
        for (k, s) in self.series.iter().enumerate() {
            let pts: Vec<[f32; 2]> = s
                .points
                .iter()
                .filter(|p| p.0.is_finite() && p.1.is_finite())
                .map(|p| to_px(p.0, p.1))
                .collect();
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
            let mut points = Points2D::new(if dotted { pts.clone() } else { Vec::new() })
                .with_colors([colour])
                .with_radii([if pts.len() > 40 { 2.5 } else { 5.0 }]);
            if !s.name.is_empty() {
                if let Some(&last) = pts.last() {
                    rec.log_static(
                        format!("{entity}/series/{k}/name"),
                        &Points2D::new([[
                            last[0] + 6.0 + 3.6 * s.name.chars().count() as f32,
                            last[1] - 8.0,
                        ]])
                        .with_labels([s.name.clone()])
                        .with_radii([0.1])
                        .with_colors([colour])
                        .with_show_labels(true),
                    )?;
                }
            } else {
                points = points.with_show_labels(false);
            }
            rec.log_static(format!("{entity}/series/{k}/points"), &points)?;
        }
        if !self.picks.is_empty() {
            let inside = |&&((x, y), _): &&((f64, f64), String)| x >= x0 && x <= x1 && y >= y0;
            let picks: Vec<&((f64, f64), String)> = self.picks.iter().filter(inside).collect();
            rec.log_static(
                format!("{entity}/pick"),
                &Points2D::new(picks.iter().map(|((x, y), _)| to_px(*x, *y)))
                    .with_radii([5.0])
                    .with_colors([Color::from_rgb(220, 40, 40)])
                    .with_labels(picks.iter().map(|(_, l)| l.clone()))
                    .with_show_labels(true),
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
    }
}
