//! The contact pattern on the flank, built up over a run after settling:
//! the load every part of a tooth flank carries, in the flank's own
//! coordinates (across the face and along the path of contact), as a
//! marking-compound test shows it.
//!
//! Every contact line carries a tooth, and every tooth of an ideal pair has
//! the same flank, so each slice of each line at each instant is a point of
//! "the" flank: slice `i` across the face, at path position
//! `y_ij = x_i·w·tanβb + u·pb + o_j·pb` from the pitch point (positive
//! towards the pinion's tip, the way the lines move as the mesh goes on).
//! The path is cut into bins of [`BINS_PER_PITCH`] to a base pitch, from
//! the lowest position a modelled slice reaches to the highest; a cell is
//! one slice in one bin. Per cell, over the instants after settling (the
//! window of the peak figures):
//!
//! - `mean_load_n`: the load it carries, `k_t·w·(δ + c_t·ccpv/k_t)` where
//!   `δ > 0`, summed and divided by the instants of the window, so that the
//!   cells add up to the mean contact force;
//! - `peak_load_n`: the largest of those loads (0 for a cell never in
//!   contact);
//! - `contact_share`: of the instants a contact line crosses the cell, the
//!   share it is in contact (1 for a cell that touches whenever it is in
//!   mesh, 0 for one that never does or is never in mesh).
//!
//! The back flanks, in a design with backlash, get a pattern of their own
//! on the same cells, with their own closing velocity `−ccpv`.

use serde::{Deserialize, Serialize};

use crate::model::ContactModel;

/// Bins along the path of contact in one base pitch (0.885 mm on the
/// book's 17.7 mm pitch, about a sixth of its 5 mm slices).
pub const BINS_PER_PITCH: usize = 20;

/// One flank's cells, bin-major: cell `b·slices + i` is slice `i` in bin
/// `b`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FlankCells {
    /// Mean load of each cell over the window (N): they add up to the mean
    /// contact force of the flank.
    pub mean_load_n: Vec<f64>,
    /// Largest load of each cell (N).
    pub peak_load_n: Vec<f64>,
    /// Share of the instants a line crosses the cell that it is in contact
    /// (0 to 1).
    pub contact_share: Vec<f64>,
}

/// The flank pattern of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FlankPattern {
    /// Position of each slice's centre across the face (mm from the face
    /// centre, with the sign of the slice positions `x_i`).
    pub face_position_mm: Vec<f64>,
    /// Position of each bin's centre along the path of contact (mm from the
    /// pitch point, positive towards the pinion's tip).
    pub path_position_mm: Vec<f64>,
    /// Width of a bin along the path (mm).
    pub bin_width_mm: f64,
    /// Instants in the window.
    pub window_instants: u64,
    /// Mean drive-flank contact force over the window (N).
    pub mean_contact_force_n: f64,
    /// Start of the tip relief from the pitch point (mm), to mark on the
    /// picture.
    pub relief_start_mm: f64,
    /// The drive flanks.
    pub drive: FlankCells,
    /// The back flanks, in a design with backlash.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub back: Option<FlankCells>,
}

/// Where a flank's load is centred, and how large its largest cell load is.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LoadCentre {
    /// Across the face (mm from the face centre).
    pub face_mm: f64,
    /// Along the path of contact (mm from the pitch point).
    pub path_mm: f64,
    /// Sum of the cells' mean loads (N).
    pub total_n: f64,
    /// Largest peak load of a cell (N).
    pub peak_load_n: f64,
}

impl FlankPattern {
    /// Slices across the face.
    pub fn slices(&self) -> usize {
        self.face_position_mm.len()
    }

    /// Bins along the path.
    pub fn bins(&self) -> usize {
        self.path_position_mm.len()
    }

    /// The load-weighted centre of `cells` and its largest peak load; `None`
    /// when the flank carried no load.
    pub fn centre(&self, cells: &FlankCells) -> Option<LoadCentre> {
        let s = self.slices();
        let (mut total, mut face, mut path) = (0.0, 0.0, 0.0);
        for (n, &load) in cells.mean_load_n.iter().enumerate() {
            total += load;
            face += load * self.face_position_mm[n % s];
            path += load * self.path_position_mm[n / s];
        }
        let peak = cells.peak_load_n.iter().fold(0.0f64, |m, v| m.max(*v));
        (total > 0.0).then(|| LoadCentre {
            face_mm: face / total,
            path_mm: path / total,
            total_n: total,
            peak_load_n: peak,
        })
    }

    /// The bins where a slice of either flank was ever in contact, with
    /// those of the relief starts and `margin` bins either side: the part
    /// of the flank worth drawing (all of it without relief).
    pub fn active_bins(&self, margin: usize) -> std::ops::Range<usize> {
        let s = self.slices().max(1);
        let mut touched = (0..self.bins()).filter(|&b| {
            std::iter::once(&self.drive)
                .chain(self.back.as_ref())
                .any(|c| c.contact_share[b * s..(b + 1) * s].iter().any(|v| *v > 0.0))
                || self.relief_start_mm > 0.0
                    && (self.path_position_mm[b].abs() - self.relief_start_mm).abs()
                        <= 0.5 * self.bin_width_mm
        });
        let Some(first) = touched.next() else {
            return 0..self.bins();
        };
        let last = touched.next_back().unwrap_or(first);
        first.saturating_sub(margin)..(last + 1 + margin).min(self.bins())
    }

    /// Share of the flank's load carried at path positions beyond
    /// `beyond_mm` from the pitch point, either way (0 to 1).
    pub fn share_beyond(&self, cells: &FlankCells, beyond_mm: f64) -> f64 {
        let s = self.slices();
        let (mut total, mut out) = (0.0, 0.0);
        for (n, &load) in cells.mean_load_n.iter().enumerate() {
            total += load;
            if self.path_position_mm[n / s].abs() > beyond_mm {
                out += load;
            }
        }
        if total > 0.0 {
            out / total
        } else {
            0.0
        }
    }
}

/// One flank's sums while the run goes on.
#[derive(Debug, Clone)]
struct Sums {
    load_n: Vec<f64>,
    peak_n: Vec<f64>,
    touching: Vec<u64>,
}

impl Sums {
    fn new(cells: usize) -> Sums {
        Sums {
            load_n: vec![0.0; cells],
            peak_n: vec![0.0; cells],
            touching: vec![0; cells],
        }
    }

    /// The cells, over `instants`, with `crossed` instants a line crossed
    /// each.
    fn cells(&self, instants: u64, crossed: &[u64]) -> FlankCells {
        let per = if instants > 0 {
            1.0 / instants as f64
        } else {
            0.0
        };
        FlankCells {
            mean_load_n: self.load_n.iter().map(|l| l * per).collect(),
            peak_load_n: self.peak_n.clone(),
            contact_share: crossed
                .iter()
                .zip(&self.touching)
                .map(|(&c, &t)| if c > 0 { t as f64 / c as f64 } else { 0.0 })
                .collect(),
        }
    }
}

/// Builds a run's flank pattern from the interference of every slice at
/// every instant.
///
/// A slice's bin is `⌊b_n + s⌋` for its position `b_n` with no shift and
/// the lines' shift `s` (both in bins): with `s = k + f` (`k` whole) that
/// is `⌊b_n⌋ + k + [f ≥ 1 − frac(b_n)]`. So an instant is placed by `k`
/// and by how many of the few distinct thresholds `1 − frac(b_n)` its `f`
/// reaches, and the instants every cell is crossed by a line follow at the
/// end from a histogram of those two numbers: per instant the builder
/// touches only the slices in contact, not every cell a line crosses.
#[derive(Debug, Clone)]
pub struct FlankBuilder {
    slices: usize,
    bins: usize,
    /// `⌊b_n⌋` of each slice of each line (line-major).
    floor_bins: Vec<usize>,
    /// Index in `thresholds` of each slice's `1 − frac(b_n)`.
    threshold_of: Vec<usize>,
    /// The distinct thresholds, rising.
    thresholds: Vec<f64>,
    /// Instants by whole shift `k` (row) and thresholds reached (column).
    shifts: Vec<u64>,
    bins_per_m: f64,
    lowest_m: f64,
    /// `k_t·w` (N/m) and `c_t/k_t` (s).
    stiffness_n_per_m: f64,
    damping_s: f64,
    instants: u64,
    force_sum_n: f64,
    drive: Sums,
    back: Option<Sums>,
    face_position_mm: Vec<f64>,
    relief_start_mm: f64,
}

/// Whole-bin shifts the histogram keeps: the lines move at most a base
/// pitch within a cycle.
const SHIFT_ROWS: usize = BINS_PER_PITCH + 2;

impl FlankBuilder {
    /// A builder for the contact of `c`.
    pub fn new(c: &ContactModel) -> FlankBuilder {
        let (slices, lines) = (c.slices(), c.lines());
        let pb = c.base_pitch_m();
        let fold = |v: &[f64], f: fn(f64, f64) -> f64, start: f64| v.iter().copied().fold(start, f);
        let helix = c.helix_shift_m();
        let line = c.line_shift_m();
        let lowest_m = fold(helix, f64::min, f64::INFINITY) + fold(line, f64::min, f64::INFINITY);
        let highest_m =
            fold(helix, f64::max, f64::NEG_INFINITY) + fold(line, f64::max, f64::NEG_INFINITY) + pb;
        let bins_per_m = BINS_PER_PITCH as f64 / pb;
        let bins = (((highest_m - lowest_m) * bins_per_m).ceil() as usize).max(1);
        let mut floor_bins = Vec::with_capacity(slices * lines);
        let mut raw_thresholds = Vec::with_capacity(slices * lines);
        for l in line.iter().take(lines) {
            for h in helix.iter().take(slices) {
                let b = ((h + l - lowest_m) * bins_per_m).max(0.0);
                floor_bins.push(b.floor() as usize);
                raw_thresholds.push(1.0 - (b - b.floor()));
            }
        }
        let mut thresholds = raw_thresholds.clone();
        thresholds.sort_by(f64::total_cmp);
        thresholds.dedup();
        let threshold_of = raw_thresholds
            .iter()
            .map(|t| thresholds.partition_point(|x| x < t))
            .collect();
        let cells = slices * bins;
        let columns = thresholds.len() + 1;
        FlankBuilder {
            slices,
            bins,
            floor_bins,
            threshold_of,
            thresholds,
            shifts: vec![0; SHIFT_ROWS * columns],
            bins_per_m,
            lowest_m,
            stiffness_n_per_m: c.tooth_stiffness_n_per_m2() * c.slice_width_m(),
            damping_s: c.tooth_damping_n_s_per_m2() / c.tooth_stiffness_n_per_m2(),
            instants: 0,
            force_sum_n: 0.0,
            drive: Sums::new(cells),
            back: c.backlash_m().map(|_| Sums::new(cells)),
            face_position_mm: c
                .slice_offset()
                .iter()
                .map(|x| x * c.slice_width_m() * 1e3)
                .collect(),
            relief_start_mm: c.relief_start_m() * 1e3,
        }
    }

    /// The bin of slice `n` at whole shift `k` with `reached` thresholds.
    #[inline]
    fn bin(&self, n: usize, k: usize, reached: usize) -> usize {
        let up = usize::from(self.threshold_of[n] < reached);
        (self.floor_bins[n] + k + up).min(self.bins - 1)
    }

    /// Adds one instant: the lines at `mesh_shift_m`, the signed
    /// interference of every slice of the drive flanks (and of the back
    /// flanks with backlash), the relative velocity `ccpv_m_per_s` and the
    /// drive-flank contact force `force_n`. Kept out of line: the march's
    /// loop stays as small as it is without a pattern.
    #[inline(never)]
    pub fn add(
        &mut self,
        mesh_shift_m: f64,
        interference_m: &[f64],
        back_interference_m: Option<&[f64]>,
        ccpv_m_per_s: f64,
        force_n: f64,
    ) {
        let shift = (mesh_shift_m * self.bins_per_m).max(0.0);
        let k = (shift.floor() as usize).min(SHIFT_ROWS - 1);
        let f = shift - shift.floor();
        let reached = self.thresholds.partition_point(|t| *t <= f);
        self.shifts[k * (self.thresholds.len() + 1) + reached] += 1;
        self.instants += 1;
        self.force_sum_n += force_n;
        let (stiffness, s) = (self.stiffness_n_per_m, self.slices);
        for back in [false, true] {
            let (delta, closing) = if back {
                match back_interference_m {
                    Some(d) if self.back.is_some() => (d, -ccpv_m_per_s),
                    _ => continue,
                }
            } else {
                (interference_m, ccpv_m_per_s)
            };
            let damping = self.damping_s * closing;
            for (n, &d) in delta.iter().enumerate().take(self.floor_bins.len()) {
                if d > 0.0 {
                    let cell = self.bin(n, k, reached) * s + n % s;
                    let load = stiffness * (d + damping);
                    let sums = if back {
                        self.back.as_mut()
                    } else {
                        Some(&mut self.drive)
                    };
                    if let Some(sums) = sums {
                        sums.touching[cell] += 1;
                        sums.load_n[cell] += load;
                        if load > sums.peak_n[cell] {
                            sums.peak_n[cell] = load;
                        }
                    }
                }
            }
        }
    }

    /// The instants a contact line crossed each cell, from the histogram
    /// of the shifts.
    fn crossed(&self) -> Vec<u64> {
        let s = self.slices;
        let columns = self.thresholds.len() + 1;
        let mut out = vec![0u64; s * self.bins];
        for k in 0..SHIFT_ROWS {
            for reached in 0..columns {
                let count = self.shifts[k * columns + reached];
                if count == 0 {
                    continue;
                }
                for n in 0..self.floor_bins.len() {
                    out[self.bin(n, k, reached) * s + n % s] += count;
                }
            }
        }
        out
    }

    /// The pattern of the instants added.
    pub fn finish(&self) -> FlankPattern {
        let width_m = 1.0 / self.bins_per_m;
        let crossed = self.crossed();
        FlankPattern {
            face_position_mm: self.face_position_mm.clone(),
            // To the nanometre, so that the positions print as they are.
            path_position_mm: (0..self.bins)
                .map(|b| ((self.lowest_m + (b as f64 + 0.5) * width_m) * 1e9).round() * 1e-6)
                .collect(),
            bin_width_mm: width_m * 1e3,
            window_instants: self.instants,
            mean_contact_force_n: if self.instants > 0 {
                self.force_sum_n / self.instants as f64
            } else {
                0.0
            },
            relief_start_mm: self.relief_start_mm,
            drive: self.drive.cells(self.instants, &crossed),
            back: self.back.as_ref().map(|b| b.cells(self.instants, &crossed)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bins of every slice, the direct way: `⌊b_n + s⌋`; none when a
    /// slice lies within a millionth of a bin of an edge (where the two
    /// ways may round apart).
    fn direct_bins(b: &FlankBuilder, c: &ContactModel, shift_m: f64) -> Option<Vec<usize>> {
        let mut out = Vec::new();
        for j in 0..c.lines() {
            for i in 0..c.slices() {
                let y = c.position_m(j, i, shift_m);
                let raw = ((y - b.lowest_m) * b.bins_per_m).max(0.0);
                let frac = raw - raw.floor();
                if !(1e-6..=1.0 - 1e-6).contains(&frac) {
                    return None;
                }
                out.push((raw.floor() as usize).min(b.bins - 1));
            }
        }
        Some(out)
    }

    #[test]
    fn the_histogram_places_every_slice_where_its_position_falls() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../configs/smith-helical.toml");
        let design = crate::config::load(&path, &[]).expect("book config");
        let c = ContactModel::new(design.mesh());
        let mut b = FlankBuilder::new(&c);
        let values = c.slices() * c.lines();
        let mut crossed = vec![0u64; c.slices() * b.bins];
        // Shifts over a cycle, off and on the bin edges.
        let pb = c.base_pitch_m();
        let mut added = 0u64;
        for step in 1..=997u32 {
            let shift = pb * f64::from(step) / 997.0;
            let Some(direct) = direct_bins(&b, &c, shift) else {
                continue;
            };
            b.add(shift, &vec![0.0; values], None, 0.0, 0.0);
            added += 1;
            for (n, bin) in direct.iter().enumerate() {
                crossed[bin * c.slices() + n % c.slices()] += 1;
            }
        }
        assert!(added > 900, "{added} shifts off the edges");
        let built = b.crossed();
        let differ = built.iter().zip(&crossed).filter(|(x, y)| x != y).count();
        assert_eq!(
            differ, 0,
            "cells whose crossings differ from the direct count"
        );
        assert_eq!(built.iter().sum::<u64>(), added * values as u64);
    }
}

/// Wants the flank pattern and nothing else (beside other observers in a
/// [`crate::sim::Fanout`], it asks for the pattern on their behalf).
#[derive(Debug, Default, Clone, Copy)]
pub struct PatternOnly;

impl crate::sim::Observer for PatternOnly {
    fn wants_flank_pattern(&self) -> bool {
        true
    }
}

/// The flank pattern of one steady run of `design` from the static start.
pub fn pattern_of(design: &crate::config::Design) -> Result<FlankPattern, crate::sim::SimError> {
    let sim = crate::sim::Simulation::new(design);
    let out = sim.run(&mut PatternOnly, None)?;
    // The march builds it whenever an observer wants it.
    Ok(out
        .summary
        .flank_pattern
        .map_or_else(|| FlankBuilder::new(sim.contact()).finish(), |p| *p))
}
