//! A grid of results drawn so that it can be read off the picture: one
//! coloured cell per (row, column), the value of every labelled row and
//! column written beside the grid, axis titles, and a colour key with its
//! values. Used for load × frequency maps and for design × frequency maps.
//!
//! The picture is one image in a 2D view, in pixels: the grid spans
//! `columns × cell_width` by `rows × cell_height` with row 0 at the top,
//! inside white margins that hold the labels (left and below) and the key
//! (right).

use super::text_at;
use rerun::{Color, Image, LineStrips2D, Points2D, RecordingStream};

/// Width of the grid in view units when it has many columns.
const GRID_WIDTH: usize = 1000;
/// Height of the grid in view units when it has many rows.
const GRID_HEIGHT: usize = 420;
/// Most labelled columns, so that the labels never run into each other.
const MAX_COLUMN_LABELS: usize = 8;
/// Most labelled rows.
const MAX_ROW_LABELS: usize = 16;
/// Margins of the picture around the grid and key (pixels).
const MARGIN_LEFT: usize = 120;
const MARGIN_TOP: usize = 60;
const MARGIN_BOTTOM: usize = 80;
const MARGIN_RIGHT: usize = 170;
/// Height of a line of a column label, at the scale a map is usually shown
/// (pixels).
const COLUMN_LABEL_LINE: usize = 22;
/// Gap between the grid and the key, and the key's width (pixels).
const KEY_GAP: usize = 36;
const KEY_WIDTH: usize = 24;
/// Where in its row a row's label point sits (share of the row from its
/// top), so that the text the viewer draws below it is centred.
const LABEL_LIFT: f32 = 0.15;
/// Height of one category's box in the key (pixels).
const CATEGORY_BOX: usize = 64;

/// How cell values become colours.
#[derive(Debug, Clone)]
pub enum Colouring {
    /// A continuous value from `low` to `high` (saturating beyond), on a
    /// perceptually even scale from dark blue to yellow.
    Scale {
        /// Value at the dark end.
        low: f64,
        /// Value at the bright end.
        high: f64,
        /// Name and unit of the value, for the key.
        name: String,
    },
    /// Whole-number categories `0..names.len()`, one colour each.
    Categories {
        /// (name, colour) of each category.
        names: Vec<(String, [u8; 3])>,
    },
}

/// A labelled grid, ready to be logged.
#[derive(Debug, Clone)]
pub struct LabelledMap {
    /// Label of every row, top to bottom.
    pub row_labels: Vec<String>,
    /// Label of every column, left to right.
    pub column_labels: Vec<String>,
    /// Numeric value of every column (for choosing which to label).
    pub column_values: Vec<f64>,
    /// Title of the horizontal axis (below the grid).
    pub column_title: String,
    /// Title of the vertical axis (left of the grid).
    pub row_title: String,
    /// Cell values, row-major (`rows × columns`); NaN for a cell not
    /// computed (drawn grey).
    pub values: Vec<f64>,
    /// How values become colours.
    pub colouring: Colouring,
    /// Cells to mark with a white dot (row, column): the best of each
    /// column, say.
    pub marks: Vec<(usize, usize)>,
    /// The rows to label, when not evenly spread ones (round values, say):
    /// their labels are centred on the rows' ticks.
    pub labelled_rows: Option<Vec<usize>>,
    /// The columns to label, when not those [`LabelledMap`] picks itself.
    pub labelled_columns: Option<Vec<usize>>,
    /// Lines drawn over the grid (natural frequencies, mesh harmonics).
    pub overlays: Vec<MapLine>,
}

/// A line drawn over a map, in cell units: `x` from the left edge of the
/// grid in columns, `y` from its top in rows (the centre of cell (i, j) is
/// (j + 0.5, i + 0.5)); labelled at its last point.
#[derive(Debug, Clone, PartialEq)]
pub struct MapLine {
    /// The points, (columns, rows) from the grid's top left corner.
    pub points: Vec<[f64; 2]>,
    /// The label written at the line (empty for none).
    pub label: String,
    /// Where the label goes.
    pub label_at: LabelAt,
    /// Colour of the line, and of its label as dark as it must be to read
    /// on the viewer's light label box ([`label_ink`]).
    pub rgb: [u8; 3],
}

/// Where a line's label goes on a map.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LabelAt {
    /// Across the line's last point, left of it.
    End,
    /// Just under the middle of the line (a band along the grid's top).
    UnderMiddle,
}

/// Largest luma (Rec. 709 weights, 0–255) of a label's text: lines drawn
/// light to show on the dark map (white, grey, pale orange) get labels of
/// the same hue this dark. The viewer's translucent label box is light grey
/// over the margins and mid grey over the dark grid; text this dark has a
/// contrast of 8.7:1 on the first and 3.5:1 on the second (WCAG ratios of
/// the box's colours as the viewer draws them), where white has 1.7:1 and
/// 4.2:1 and the harmonics' grey 1.4:1 and 1.8:1.
const LABEL_LUMA_MAX: f64 = 40.0;

/// The colour of a label for a line of colour `rgb`: the same, darkened to
/// `LABEL_LUMA_MAX` when it is lighter than that.
pub fn label_ink(rgb: [u8; 3]) -> [u8; 3] {
    let luma = 0.2126 * f64::from(rgb[0]) + 0.7152 * f64::from(rgb[1]) + 0.0722 * f64::from(rgb[2]);
    if luma <= LABEL_LUMA_MAX {
        return rgb;
    }
    let scale = LABEL_LUMA_MAX / luma;
    rgb.map(|c| (f64::from(c) * scale).round() as u8)
}

/// Where the label of a line ending at `x` (pixels) is centred: left of
/// the end, or, when it is too long for the room left of it, starting at
/// the picture's edge (at about 12 pixels a character, the scale a map is
/// usually shown at).
fn line_label_centre_x(x: f32, label: &str) -> f32 {
    let half = 6.0 * label.chars().count() as f32;
    (x - half).max(half + 4.0)
}

/// Colour for a value on the continuous scale, `t` in 0..=1.
fn scale_colour(t: f64) -> [u8; 3] {
    // Key colours of the viridis scale at 0, 1/4, 1/2, 3/4 and 1.
    const KEYS: [[f64; 3]; 5] = [
        [68.0, 1.0, 84.0],
        [59.0, 82.0, 139.0],
        [33.0, 145.0, 140.0],
        [94.0, 201.0, 98.0],
        [253.0, 231.0, 37.0],
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * 4.0;
    let i = (x.floor() as usize).min(3);
    let f = x - i as f64;
    let mut out = [0u8; 3];
    for (c, o) in out.iter_mut().enumerate() {
        *o = (KEYS[i][c] + (KEYS[i + 1][c] - KEYS[i][c]) * f).round() as u8;
    }
    out
}

/// Grey for cells with no value.
const NO_VALUE: [u8; 3] = [200, 200, 200];
/// Colour of the labels and ticks.
const INK: [u8; 3] = [40, 40, 40];

impl LabelledMap {
    fn rows(&self) -> usize {
        self.row_labels.len()
    }
    fn columns(&self) -> usize {
        self.column_labels.len()
    }

    /// Cell size in view units: the grid fills about
    /// [`GRID_WIDTH`] × [`GRID_HEIGHT`], each cell at least 1 × 1.
    fn cell(&self) -> (usize, usize) {
        let w = (GRID_WIDTH / self.columns().max(1)).max(1);
        // Rounded, so that a few hundred rows still fill the height.
        let h = ((GRID_HEIGHT as f64 / self.rows().max(1) as f64).round() as usize).max(1);
        (w, h)
    }

    fn colour(&self, v: f64) -> [u8; 3] {
        if !v.is_finite() {
            return NO_VALUE;
        }
        match &self.colouring {
            Colouring::Scale { low, high, .. } => {
                let span = if high > low { high - low } else { 1.0 };
                scale_colour((v - low) / span)
            }
            Colouring::Categories { names } => {
                let k = v.round();
                if k >= 0.0 && (k as usize) < names.len() {
                    names[k as usize].1
                } else {
                    NO_VALUE
                }
            }
        }
    }

    /// Which columns get a label: those at round values when there are
    /// many (every 100 Hz, say), else every k-th.
    fn labelled_columns(&self) -> Vec<usize> {
        let n = self.columns();
        if n <= MAX_COLUMN_LABELS {
            return (0..n).collect();
        }
        let (lo, hi) = match (self.column_values.first(), self.column_values.last()) {
            (Some(&a), Some(&b)) if b > a => (a, b),
            _ => (0.0, 0.0),
        };
        if hi > lo {
            let raw = (hi - lo) / MAX_COLUMN_LABELS as f64;
            let decade = 10f64.powf(raw.log10().floor());
            for m in [1.0, 2.0, 2.5, 5.0, 10.0] {
                let step = m * decade;
                if step < raw {
                    continue;
                }
                let picked: Vec<usize> = self
                    .column_values
                    .iter()
                    .enumerate()
                    .filter(|(_, &v)| {
                        let r = v / step;
                        (r - r.round()).abs() < 1e-6
                    })
                    .map(|(j, _)| j)
                    .collect();
                if picked.len() >= 3 && picked.len() <= MAX_COLUMN_LABELS + 1 {
                    return picked;
                }
            }
        }
        let every = n.div_ceil(MAX_COLUMN_LABELS);
        (0..n).step_by(every).collect()
    }

    /// Logs the map under `entity` as static data: one picture holding the
    /// grid, the colour key and white margins, with the labels and ticks
    /// on those margins. Being one picture, it is what the viewer frames.
    pub fn log(
        &self,
        rec: &RecordingStream,
        entity: &str,
    ) -> Result<(), rerun::RecordingStreamError> {
        let (rows, cols) = (self.rows(), self.columns());
        if rows == 0 || cols == 0 {
            return Ok(());
        }
        let (cw, ch) = self.cell();
        let (gw, gh) = (cols * cw, rows * ch);
        // Margins: row labels left, column labels and title below, the key
        // and its labels right, titles above.
        // The left margin fits the longest row label.
        let longest = self
            .row_labels
            .iter()
            .map(|l| l.chars().count())
            .max()
            .unwrap_or(0);
        let left = MARGIN_LEFT.max(12 * longest + 40);
        // Column labels of more than one line (a speed and its rpm) push
        // the axis title down by a line each.
        let column_lines = self
            .column_labels
            .iter()
            .map(|l| l.lines().count())
            .max()
            .unwrap_or(1)
            .max(1);
        let title_drop = COLUMN_LABEL_LINE * (column_lines - 1);
        let (top, bottom) = (MARGIN_TOP, MARGIN_BOTTOM + title_drop);
        let key_x = left + gw + KEY_GAP;
        let key_h = match &self.colouring {
            Colouring::Scale { .. } => gh.max(60),
            Colouring::Categories { names } => CATEGORY_BOX * names.len().max(1),
        };
        let width = key_x + KEY_WIDTH + MARGIN_RIGHT;
        let height = top + gh.max(key_h) + bottom;
        let mut pixels = vec![255u8; width * height * 3];
        let mut fill = |x0: usize, y0: usize, w: usize, h: usize, rgb: [u8; 3]| {
            for y in y0..(y0 + h).min(height) {
                for x in x0..(x0 + w).min(width) {
                    let at = (y * width + x) * 3;
                    pixels[at..at + 3].copy_from_slice(&rgb);
                }
            }
        };
        for i in 0..rows {
            for j in 0..cols {
                let v = self.values.get(i * cols + j).copied().unwrap_or(f64::NAN);
                fill(left + j * cw, top + i * ch, cw, ch, self.colour(v));
            }
        }
        let (lf, tf, gwf, ghf) = (left as f32, top as f32, gw as f32, gh as f32);
        let mut ticks: Vec<[[f32; 2]; 2]> = Vec::new();
        let mut positions: Vec<[f32; 2]> = Vec::new();
        let mut labels: Vec<String> = Vec::new();
        // Columns, below the grid.
        let column_picks = match &self.labelled_columns {
            Some(c) => c.iter().copied().filter(|&j| j < cols).collect(),
            None => self.labelled_columns(),
        };
        for j in column_picks {
            let x = lf + (j as f32 + 0.5) * cw as f32;
            ticks.push([[x, tf + ghf], [x, tf + ghf + 8.0]]);
            positions.push([x, tf + ghf + 24.0]);
            labels.push(self.column_labels[j].clone());
        }
        // Rows, left of the grid.
        let every = rows.div_ceil(MAX_ROW_LABELS);
        let row_picks: Vec<usize> = match &self.labelled_rows {
            Some(r) => r.iter().copied().filter(|&i| i < rows).collect(),
            None => (0..rows).step_by(every).collect(),
        };
        for i in row_picks {
            let y = tf + (i as f32 + 0.5) * ch as f32;
            ticks.push([[lf - 8.0, y], [lf, y]]);
            // The viewer draws a label below its point: the point sits
            // near the top of its row so the text lands across the middle.
            // Labels are drawn centred on their point: right-align them on
            // the grid by their length.
            // About 12 picture pixels a character at the scale a map is
            // usually shown.
            let half = 6.0 * self.row_labels[i].chars().count() as f32;
            let y = if self.labelled_rows.is_some() {
                // Thin rows: the text (about 20 pixels) centred on the tick.
                y - 10.0
            } else {
                tf + (i as f32 + LABEL_LIFT) * ch as f32
            };
            positions.push([lf - 16.0 - half, y]);
            labels.push(self.row_labels[i].clone());
        }
        // Axis titles.
        positions.push([lf + gwf / 2.0, tf + ghf + 58.0 + title_drop as f32]);
        labels.push(self.column_title.clone());
        positions.push([lf - 50.0, tf - 44.0]);
        labels.push(self.row_title.clone());
        // The key.
        let kx = key_x as f32;
        match &self.colouring {
            Colouring::Scale { low, high, name } => {
                for y in 0..key_h {
                    // High values on top.
                    let t = 1.0 - y as f64 / (key_h - 1).max(1) as f64;
                    fill(key_x, top + y, KEY_WIDTH, 1, scale_colour(t));
                }
                for k in 0..=4 {
                    let t = k as f64 / 4.0;
                    let v = low + (high - low) * t;
                    let y = tf + (1.0 - t as f32) * (key_h - 1) as f32;
                    ticks.push([[kx + KEY_WIDTH as f32, y], [kx + KEY_WIDTH as f32 + 6.0, y]]);
                    positions.push([kx + KEY_WIDTH as f32 + 40.0, y - 8.0]);
                    labels.push(if k == 4 {
                        format!("≥ {}", short(v))
                    } else {
                        short(v)
                    });
                }
                positions.push([kx + KEY_WIDTH as f32, tf - 44.0]);
                labels.push(name.clone());
            }
            Colouring::Categories { names } => {
                for (k, (name, rgb)) in names.iter().enumerate() {
                    fill(
                        key_x,
                        top + k * CATEGORY_BOX + 3,
                        KEY_WIDTH,
                        CATEGORY_BOX - 6,
                        *rgb,
                    );
                    positions.push([
                        kx + KEY_WIDTH as f32 + 14.0 + 3.5 * name.chars().count() as f32,
                        tf + (k as f32 + LABEL_LIFT) * CATEGORY_BOX as f32,
                    ]);
                    labels.push(name.clone());
                }
            }
        }
        if !self.marks.is_empty() {
            let r = 0.3 * cw.min(ch) as f32;
            let dots: Vec<[f32; 2]> = self
                .marks
                .iter()
                .map(|&(i, j)| {
                    [
                        lf + (j as f32 + 0.5) * cw as f32,
                        tf + (i as f32 + 0.5) * ch as f32,
                    ]
                })
                .collect();
            rec.log_static(
                format!("{entity}/marks"),
                &Points2D::new(dots)
                    .with_radii([r.max(1.5)])
                    .with_colors([Color::from_rgb(255, 255, 255)]),
            )?;
        }
        rec.log_static(
            format!("{entity}/picture"),
            &Image::from_rgb24(pixels, [width as u32, height as u32]),
        )?;
        if !self.overlays.is_empty() {
            // Clipped to the grid, in picture pixels.
            let at = |p: &[f64; 2]| -> [f32; 2] {
                [
                    lf + (p[0].clamp(0.0, cols as f64) * cw as f64) as f32,
                    tf + (p[1].clamp(0.0, rows as f64) * ch as f64) as f32,
                ]
            };
            let strips: Vec<Vec<[f32; 2]>> = self
                .overlays
                .iter()
                .map(|l| l.points.iter().map(at).collect())
                .collect();
            let colour = |rgb: [u8; 3]| Color::from_rgb(rgb[0], rgb[1], rgb[2]);
            rec.log_static(
                format!("{entity}/lines"),
                &LineStrips2D::new(strips)
                    .with_colors(self.overlays.iter().map(|l| colour(l.rgb)))
                    .with_radii([1.2]),
            )?;
            let named: Vec<&MapLine> = self
                .overlays
                .iter()
                .filter(|l| !l.label.is_empty() && !l.points.is_empty())
                .collect();
            rec.log_static(
                format!("{entity}/line_labels"),
                &text_at(
                    named.iter().map(|l| match l.label_at {
                        LabelAt::End => {
                            let [x, y] = at(l.points.last().unwrap_or(&[0.0, 0.0]));
                            [line_label_centre_x(x, &l.label), y - 14.0]
                        }
                        LabelAt::UnderMiddle => {
                            let ([x0, y0], [x1, y1]) = (
                                at(l.points.first().unwrap_or(&[0.0, 0.0])),
                                at(l.points.last().unwrap_or(&[0.0, 0.0])),
                            );
                            [0.5 * (x0 + x1), y0.max(y1) + 6.0]
                        }
                    }),
                    named.iter().map(|l| l.label.clone()),
                    named.iter().map(|l| colour(label_ink(l.rgb))),
                ),
            )?;
        }
        let ink = Color::from_rgb(INK[0], INK[1], INK[2]);
        rec.log_static(
            format!("{entity}/ticks"),
            &LineStrips2D::new(ticks)
                .with_colors([ink])
                .with_radii([0.8]),
        )?;
        rec.log_static(
            format!("{entity}/labels"),
            &text_at(positions, labels, [ink]),
        )?;
        Ok(())
    }
}

/// A value for a key label: three significant figures, no trailing zeros.
fn short(v: f64) -> String {
    let s = format!("{v:.2}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn map(freqs: &[f64]) -> LabelledMap {
        LabelledMap {
            row_labels: vec!["1 kN".into()],
            column_labels: freqs.iter().map(|f| format!("{f}")).collect(),
            column_values: freqs.to_vec(),
            column_title: "f".into(),
            row_title: "load".into(),
            values: vec![1.0; freqs.len()],
            colouring: Colouring::Scale {
                low: 1.0,
                high: 4.0,
                name: "x".into(),
            },
            marks: Vec::new(),
            labelled_rows: None,
            labelled_columns: None,
            overlays: Vec::new(),
        }
    }

    #[test]
    fn a_line_label_too_long_for_the_room_left_of_it_stays_in_the_picture() {
        // A short label ends just left of its line's end.
        let short = "mode 4 in contact: 1460 Hz";
        let x = 1100.0;
        assert_eq!(
            line_label_centre_x(x, short),
            x - 6.0 * short.chars().count() as f32
        );
        // The low modes' long label at the grid's left edge: its left edge
        // (centre less half its width) is inside the picture.
        let long = "low modes (Hz): 66, 110, 144, 65 apart, 71 apart, 130 apart, 147 apart";
        let centre = line_label_centre_x(MARGIN_LEFT as f32, long);
        assert!(centre - 6.0 * long.chars().count() as f32 >= 0.0);
    }

    #[test]
    fn labels_of_light_lines_are_darkened_to_read_and_keep_their_hue() {
        let luma = |c: [u8; 3]| {
            0.2126 * f64::from(c[0]) + 0.7152 * f64::from(c[1]) + 0.0722 * f64::from(c[2])
        };
        // White and the harmonics' grey become the same dark grey.
        assert_eq!(label_ink([255, 255, 255]), [40, 40, 40]);
        assert_eq!(label_ink([170, 170, 170]), [40, 40, 40]);
        // A pale orange keeps its hue, darker.
        let orange = label_ink([255, 150, 60]);
        assert!(luma(orange) <= LABEL_LUMA_MAX + 0.5, "{orange:?}");
        assert!(orange[0] > orange[1] && orange[1] > orange[2], "{orange:?}");
        // Colours dark enough already are left as they are.
        assert_eq!(label_ink([20, 40, 20]), [20, 40, 20]);
    }

    #[test]
    fn round_frequencies_are_the_ones_labelled() {
        let freqs: Vec<f64> = (1..=200).map(|k| 10.0 * k as f64).collect();
        let m = map(&freqs);
        let picked: Vec<f64> = m.labelled_columns().iter().map(|&j| freqs[j]).collect();
        assert!(picked.len() <= MAX_COLUMN_LABELS + 1, "{picked:?}");
        // Evenly spaced at a round step (1, 2, 2.5 or 5 times a power of ten).
        let step = picked[1] - picked[0];
        assert!(picked.windows(2).all(|w| w[1] - w[0] == step), "{picked:?}");
        let mantissa = step / 10f64.powf(step.log10().floor());
        assert!([1.0, 2.0, 2.5, 5.0].contains(&mantissa), "{picked:?}");
        assert!(picked.iter().all(|f| f % step == 0.0), "{picked:?}");
    }

    #[test]
    fn odd_frequencies_get_every_kth_label() {
        let freqs: Vec<f64> = (0..37).map(|k| 203.7 + 50.3 * k as f64).collect();
        let picked = map(&freqs).labelled_columns();
        assert!(
            picked.len() >= 3 && picked.len() <= MAX_COLUMN_LABELS + 1,
            "{picked:?}"
        );
    }

    #[test]
    fn the_scale_runs_dark_to_bright_and_saturates() {
        let sum = |c: [u8; 3]| c.iter().map(|&x| u32::from(x)).sum::<u32>();
        assert!(sum(scale_colour(0.0)) < sum(scale_colour(0.5)));
        assert!(sum(scale_colour(0.5)) < sum(scale_colour(1.0)));
        assert_eq!(scale_colour(7.0), scale_colour(1.0));
        assert_eq!(scale_colour(f64::NAN), scale_colour(0.0));
    }
}
