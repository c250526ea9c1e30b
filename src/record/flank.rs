//! The `.rrd` picture of the contact pattern on the flank: the tooth flank
//! seen as a marking test shows it, across the face (left to right) and
//! up the profile along the path of contact (the pinion's tip at the top),
//! each cell coloured by the mean load it carried, the tip relief's starts
//! marked and the load centre dotted. The cells' numbers go in beside it
//! as tensors (`/flank/<flank>/data/<quantity>`); the summary carries them
//! too, which is what the readers take back.

use rerun::{RecordingStream, Tensor, TensorData};

use crate::format::rrd::map::{Colouring, LabelAt, LabelledMap, MapLine};
use crate::format::rrd::TensorBuffer;
use crate::format::RecordError;
use crate::schema::FLANK;
use crate::sim::flank::{FlankCells, FlankPattern};

/// Bins drawn beyond the last ever in contact, either way.
pub(crate) const ACTIVE_MARGIN_BINS: usize = 3;
/// Colour of the relief-start lines over the picture.
const RELIEF_RGB: [u8; 3] = [255, 255, 255];

/// The entity of one flank's picture: `/flank/drive` or `/flank/back`.
pub(crate) fn entity(flank: &str) -> String {
    format!("{FLANK}/{flank}")
}

/// The name of a flank in titles.
fn flank_words(flank: &str) -> &'static str {
    if flank == "back" {
        "back flank"
    } else {
        "drive flank"
    }
}

/// The title of a flank's view.
pub(crate) fn title(flank: &str) -> String {
    format!(
        "Contact pattern on the {} after settling: mean load per cell (N), face × profile",
        flank_words(flank)
    )
}

/// One flank's cells as a picture, values of `values` (bin-major) coloured
/// from 0 to `top` (or the largest value), `name` in the key.
///
/// Only the bins of `shown` are drawn (see [`FlankPattern::active_bins`]).
pub(crate) fn picture(
    p: &FlankPattern,
    values: &[f64],
    top: Option<f64>,
    name: &str,
    centre: Option<(f64, f64)>,
    shown: std::ops::Range<usize>,
) -> LabelledMap {
    let slices = p.slices();
    let (first, bins) = (shown.start, shown.len().max(1));
    // Rows top to bottom: the highest path position (the pinion's tip) first.
    let row_of_bin = |b: usize| bins - 1 - (b - first);
    let mut grid = vec![f64::NAN; slices * bins];
    for b in shown.clone() {
        for i in 0..slices {
            grid[row_of_bin(b) * slices + i] =
                values.get(b * slices + i).copied().unwrap_or(f64::NAN);
        }
    }
    let high = top.unwrap_or_else(|| {
        grid.iter()
            .copied()
            .filter(|v| v.is_finite())
            .fold(0.0, f64::max)
    });
    let low = grid
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .fold(0.0, f64::min);
    // Rows labelled at whole millimetres, a few of them.
    let step_mm = nice_step_mm(p.bin_width_mm * bins as f64 / 5.0);
    let labelled_rows: Vec<usize> = shown
        .clone()
        .filter(|&b| {
            let y = p.path_position_mm[b];
            (y - (y / step_mm).round() * step_mm).abs() < 0.5 * p.bin_width_mm
        })
        .map(row_of_bin)
        .collect();
    let row_labels: Vec<String> = (0..bins)
        .map(|r| {
            let b = first + bins - 1 - r;
            let y = p.path_position_mm[b];
            format!("{:+.0}", (y / step_mm).round() * step_mm)
        })
        .collect();
    let column_labels: Vec<String> = p
        .face_position_mm
        .iter()
        .map(|x| format!("{x:+.0}"))
        .collect();
    // The relief starts, across the whole face, where they fall between rows.
    let row_at = |y_mm: f64| -> f64 {
        let bottom = p.path_position_mm[first] - 0.5 * p.bin_width_mm;
        bins as f64 - (y_mm - bottom) / p.bin_width_mm
    };
    let mut overlays = Vec::new();
    for (y, label) in [
        (p.relief_start_mm, "relief starts"),
        (-p.relief_start_mm, "relief starts"),
    ] {
        let r = row_at(y);
        if p.relief_start_mm > 0.0 && r > 0.0 && r < bins as f64 {
            overlays.push(MapLine {
                points: vec![[0.0, r], [slices as f64, r]],
                label: label.to_string(),
                label_at: LabelAt::End,
                rgb: RELIEF_RGB,
            });
        }
    }
    let marks = centre
        .map(|(face, path)| {
            let column = p
                .face_position_mm
                .iter()
                .enumerate()
                .min_by(|a, b| (a.1 - face).abs().total_cmp(&(b.1 - face).abs()))
                .map_or(0, |(i, _)| i);
            let bin = p
                .path_position_mm
                .iter()
                .enumerate()
                .min_by(|a, b| (a.1 - path).abs().total_cmp(&(b.1 - path).abs()))
                .map_or(first, |(b, _)| b)
                .clamp(first, first + bins - 1);
            vec![(row_of_bin(bin), column)]
        })
        .unwrap_or_default();
    LabelledMap {
        row_labels,
        column_labels,
        column_values: p.face_position_mm.clone(),
        column_title: "face (mm from its centre); dot: load centre".to_string(),
        row_title: "path of contact (mm from the pitch point; pinion tip up)".to_string(),
        values: grid,
        colouring: Colouring::Scale {
            low,
            high: if high > low { high } else { low + 1.0 },
            name: name.to_string(),
        },
        marks,
        labelled_rows: Some(labelled_rows),
        labelled_columns: None,
        overlays,
    }
}

/// A round step (1, 2 or 5 × a power of ten) near `rough_mm`.
fn nice_step_mm(rough_mm: f64) -> f64 {
    if !(rough_mm.is_finite() && rough_mm > 0.0) {
        return 1.0;
    }
    let power = 10f64.powf(rough_mm.log10().floor());
    let m = rough_mm / power;
    power
        * if m < 1.5 {
            1.0
        } else if m < 3.5 {
            2.0
        } else if m < 7.5 {
            5.0
        } else {
            10.0
        }
}

/// The flanks of a pattern: `drive`, and `back` with backlash.
pub(crate) fn flanks(p: &FlankPattern) -> Vec<(&'static str, &FlankCells)> {
    let mut out = vec![("drive", &p.drive)];
    if let Some(b) = &p.back {
        out.push(("back", b));
    }
    out
}

/// Logs the pattern: each flank's picture, and its cells as tensors.
pub(crate) fn log(
    rec: &RecordingStream,
    path: &std::path::Path,
    p: &FlankPattern,
) -> Result<(), RecordError> {
    let e = |x: rerun::RecordingStreamError| RecordError::rerun(path, x);
    for (flank, cells) in flanks(p) {
        let centre = p.centre(cells).map(|c| (c.face_mm, c.path_mm));
        picture(
            p,
            &cells.mean_load_n,
            None,
            "mean load per cell (N)",
            centre,
            p.active_bins(ACTIVE_MARGIN_BINS),
        )
        .log(rec, &entity(flank))
        .map_err(e)?;
        for (quantity, values) in [
            ("mean_load_n", &cells.mean_load_n),
            ("peak_load_n", &cells.peak_load_n),
            ("contact_share", &cells.contact_share),
        ] {
            rec.log_static(
                format!("{FLANK}/data/{flank}/{quantity}"),
                &Tensor::new(
                    TensorData::new(
                        vec![p.bins() as u64, p.slices() as u64],
                        TensorBuffer::F64(values.clone().into()),
                    )
                    .with_dim_names(["bin", "slice"]),
                ),
            )
            .map_err(e)?;
        }
    }
    Ok(())
}

/// The pattern's CSV: one row per cell, slice by slice and bin by bin
/// within, the columns of [`crate::schema::FLANK_CSV_COLUMNS`] (led by
/// `flank` in a design with backlash).
pub fn csv(p: &FlankPattern) -> String {
    use crate::schema::csv::Num;
    use std::fmt::Write as _;
    let back = p.back.is_some();
    let mut out = String::new();
    if back {
        out.push_str("flank,");
    }
    out.push_str(&crate::schema::FLANK_CSV_COLUMNS.join(","));
    out.push('\n');
    for (flank, cells) in flanks(p) {
        for i in 0..p.slices() {
            for b in 0..p.bins() {
                let n = b * p.slices() + i;
                if back {
                    out.push_str(flank);
                    out.push(',');
                }
                let _ = writeln!(
                    out,
                    "{},{},{},{},{},{}",
                    i + 1,
                    Num(p.face_position_mm[i]),
                    Num(p.path_position_mm[b]),
                    Num(cells.mean_load_n[n]),
                    Num(cells.peak_load_n[n]),
                    Num(cells.contact_share[n])
                );
            }
        }
    }
    out
}

/// Writes a run's flank pattern as CSV ([`csv()`]) into a file it is handed,
/// when the run ends (interrupted: the instants computed).
pub struct PatternCsvRecorder {
    path: std::path::PathBuf,
    file: Option<std::fs::File>,
}

impl PatternCsvRecorder {
    /// Writes into `file` (its final name is `path`, for messages).
    pub fn new(file: std::fs::File, path: &std::path::Path) -> PatternCsvRecorder {
        PatternCsvRecorder {
            path: path.to_path_buf(),
            file: Some(file),
        }
    }
}

impl crate::sim::Observer for PatternCsvRecorder {
    fn wants_flank_pattern(&self) -> bool {
        true
    }
    fn finish(
        &mut self,
        _t: crate::sim::Termination,
        summary: &crate::sim::RunSummary,
    ) -> Result<(), crate::sim::ObserverError> {
        use std::io::Write as _;
        if let (Some(mut file), Some(p)) = (self.file.take(), &summary.flank_pattern) {
            file.write_all(csv(p).as_bytes())
                .map_err(|e| RecordError::io(&self.path, e))?;
        }
        Ok(())
    }
}
