//! The sliced tooth-contact model: slices across the face width on several
//! contact lines one base pitch apart, base helix, linear tip relief,
//! misalignment, and contact-only damping folded in as an equivalent
//! interference. Pure arithmetic on the mesh state; the operations and their
//! order are the book's, so book-mode results match its program bit for bit.
//!
//! Geometry, for slice `i = 1..S` and line `j = 1..L`:
//! - slice offset from the face centre `x_i = i − (S+1)/2` (book: `i − 11`),
//!   slice width `w = face/S`;
//! - line offset `o_j = (j − 1 − ⌊L/2⌋)` base pitches (book, L = 4: −2, −1, 0, 1),
//!   so the modelled lines cover the path of contact symmetrically about the
//!   pitch point for even L;
//! - position along the path of contact from the pitch point
//!   `y_ij = x_i·w·tanβb + (p/P)·pb + o_j·pb`, `p/P` the mesh progress;
//! - relief `r_ij = max(0, rlf·(|y_ij| − s·pb)/((0.5 − s)·pb))`;
//! - misalignment `m_i = mis·x_i/S`;
//! - local interference `δ_ij = ccp + m_i − r_ij` (negative: a gap);
//! - equivalent interference `e_ij = δ_ij + c·ccpv/k` where `δ_ij > 0`, else 0;
//! - contact force `F = k·w·Σ_i Σ_j e_ij` (summed over lines first, as the book).

use crate::config::Mesh;

/// All ones when `b`, else all zeros: a bit mask for branch-free selects.
#[inline(always)]
fn mask(b: bool) -> u64 {
    (b as u64).wrapping_neg()
}

/// The larger of two values, as one compare and select (the state is
/// checked for NaN after every step, so NaN handling is not wanted here).
#[inline(always)]
fn larger(a: f64, b: f64) -> f64 {
    if b > a {
        b
    } else {
        a
    }
}

/// The smaller of two values, as one compare and select.
#[inline(always)]
fn smaller(a: f64, b: f64) -> f64 {
    if b < a {
        b
    } else {
        a
    }
}

/// A line is skipped in the contact sum only when clear of contact by more
/// than this (m); rounding differences are twenty orders of magnitude
/// smaller.
const LINE_SKIP_MARGIN_M: f64 = 1e-12;

/// Lines that may touch, per contact evaluation (at most
/// [`crate::config::MAX_CONTACT_LINES`]).
type ActiveLines = [usize; crate::config::MAX_CONTACT_LINES as usize];

/// Writes into `active` the lines that may touch at pitch interference
/// `ccp_m` (m), given each line's gap (smallest `relief − misalignment`,
/// m), and returns their number. Lines that cannot touch add exactly +0 to
/// every column, so they are skipped, unless every value is wanted
/// (`keep_all`); `max_i` takes their largest interference, `ccp − gap` to
/// rounding.
#[inline(always)]
fn active_lines(
    ccp_m: f64,
    line_gap_m: &[f64],
    keep_all: bool,
    active: &mut ActiveLines,
    max_i: &mut f64,
) -> usize {
    let mut n_active = 0;
    for (j, &gap) in line_gap_m.iter().enumerate() {
        if !keep_all && ccp_m < gap - LINE_SKIP_MARGIN_M {
            *max_i = larger(*max_i, ccp_m - gap);
        } else {
            active[n_active] = j;
            n_active += 1;
        }
    }
    n_active
}

/// Precomputed per-slice and per-line terms of the contact model.
#[derive(Debug, Clone)]
pub struct ContactModel {
    /// Number of slices across the face.
    pub slices: usize,
    /// Number of contact lines.
    pub lines: usize,
    /// Slice width (m).
    pub slice_width_m: f64,
    /// Base pitch (m).
    pub base_pitch_m: f64,
    /// Slice offsets from the face centre in slice widths (–).
    pub slice_offset: Vec<f64>,
    /// Helix term `x_i·w·tanβb` per slice (m along the path of contact).
    pub helix_shift_m: Vec<f64>,
    /// Misalignment term `mis·x_i/S` per slice (m of interference).
    pub misalignment_shift_m: Vec<f64>,
    /// Line offset `o_j·pb` per line (m along the path of contact).
    pub line_shift_m: Vec<f64>,
    /// Distance from the pitch point where relief starts (m).
    pub relief_start_m: f64,
    /// Relief at half a base pitch (m).
    pub tip_relief_m: f64,
    /// Length over which the relief grows to `tip_relief_m`: `(0.5 − s)·pb` (m).
    pub relief_span_m: f64,
    /// Contact stiffness per metre of line (N/m²).
    pub tooth_stiffness_n_per_m2: f64,
    /// Contact damping per metre of line (N·s/m²).
    pub tooth_damping_n_s_per_m2: f64,
}

/// What one evaluation of the contact gives.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ContactForce {
    /// Total contact force, stiffness and damping (N).
    pub force_n: f64,
    /// Number of slices with positive local interference.
    pub slices_in_contact: u32,
    /// Largest local interference over all slices (m; negative: every slice
    /// is apart, and its negative is the smallest gap).
    pub max_interference_m: f64,
}

impl ContactModel {
    /// Builds the per-slice terms from checked mesh parameters.
    pub fn new(mesh: &Mesh) -> ContactModel {
        let s = mesh.slices();
        let l = mesh.contact_lines();
        let slice_width_m = mesh.face_width_m() / s as f64;
        let centre = (s as f64 + 1.0) / 2.0;
        let slice_offset: Vec<f64> = (1..=s).map(|i| i as f64 - centre).collect();
        let helix_shift_m = slice_offset
            .iter()
            .map(|&x| x * slice_width_m * mesh.tan_base_helix())
            .collect();
        let misalignment_shift_m = slice_offset
            .iter()
            .map(|&x| mesh.misalignment_m() * x / s as f64)
            .collect();
        let first = (l / 2) as f64;
        let line_shift_m = (0..l)
            .map(|j| (j as f64 - first) * mesh.base_pitch_m())
            .collect();
        ContactModel {
            slices: s,
            lines: l,
            slice_width_m,
            base_pitch_m: mesh.base_pitch_m(),
            slice_offset,
            helix_shift_m,
            misalignment_shift_m,
            line_shift_m,
            relief_start_m: mesh.relief_start_fraction() * mesh.base_pitch_m(),
            tip_relief_m: mesh.tip_relief_m(),
            relief_span_m: (0.5 - mesh.relief_start_fraction()) * mesh.base_pitch_m(),
            tooth_stiffness_n_per_m2: mesh.tooth_stiffness_n_per_m2(),
            tooth_damping_n_s_per_m2: mesh.tooth_damping_n_s_per_m2(),
        }
    }

    /// Shift of every contact line along the path of contact for mesh
    /// progress `position` of `steps_per_mesh` (m): `(p·pb)/P`.
    #[inline]
    pub fn mesh_shift_m(&self, position: f64, steps_per_mesh: f64) -> f64 {
        position * self.base_pitch_m / steps_per_mesh
    }

    /// Position along the path of contact of slice `i` on line `j` (m from the
    /// pitch point).
    #[inline]
    pub fn position_m(&self, line: usize, slice: usize, mesh_shift_m: f64) -> f64 {
        self.helix_shift_m[slice] + mesh_shift_m + self.line_shift_m[line]
    }

    /// Tip relief at a position along the path of contact (m).
    #[inline]
    pub fn relief_m(&self, position_m: f64) -> f64 {
        let r = self.tip_relief_m * (position_m.abs() - self.relief_start_m) / self.relief_span_m;
        larger(0.0, r)
    }

    /// Tip relief of every slice on every line (m, line-major) with the
    /// contact lines at `mesh_shift_m`, and for each line the smallest
    /// `relief − misalignment` over its slices (m): the line cannot touch
    /// while the pitch interference is below that. This part of the contact
    /// does not depend on the state, so runs can tabulate it per mesh
    /// position.
    pub fn relief_pattern(&self, mesh_shift_m: f64, relief_m: &mut [f64], line_gap_m: &mut [f64]) {
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU was just checked to support AVX2.
                return unsafe { self.relief_pattern_avx2(mesh_shift_m, relief_m, line_gap_m) };
            }
        }
        self.relief_pattern_inner(mesh_shift_m, relief_m, line_gap_m);
    }

    /// The same arithmetic compiled for AVX2.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn relief_pattern_avx2(
        &self,
        mesh_shift_m: f64,
        relief_m: &mut [f64],
        line_gap_m: &mut [f64],
    ) {
        self.relief_pattern_inner(mesh_shift_m, relief_m, line_gap_m);
    }

    /// [`ContactModel::relief_pattern`] without vector extensions.
    #[inline(always)]
    fn relief_pattern_inner(
        &self,
        mesh_shift_m: f64,
        relief_m: &mut [f64],
        line_gap_m: &mut [f64],
    ) {
        let s = self.slices;
        for (j, &line_shift) in self.line_shift_m.iter().enumerate() {
            let row = &mut relief_m[j * s..(j + 1) * s];
            // Each slice on its own (the same operations as `relief_m`),
            // so this loop vectorises.
            for (r_out, &h) in row.iter_mut().zip(&self.helix_shift_m) {
                *r_out = self.relief_m(h + mesh_shift_m + line_shift);
            }
            // The smallest `relief − misalignment`, in four lanes (a
            // minimum does not depend on the order).
            let mut lanes = [f64::INFINITY; 4];
            let rows = row.chunks_exact(4);
            let mis = self.misalignment_shift_m.chunks_exact(4);
            for (&r, &m) in rows.remainder().iter().zip(mis.remainder()) {
                lanes[0] = smaller(lanes[0], r - m);
            }
            for (r4, m4) in rows.zip(mis) {
                for l in 0..4 {
                    lanes[l] = smaller(lanes[l], r4[l] - m4[l]);
                }
            }
            line_gap_m[j] = smaller(smaller(lanes[0], lanes[1]), smaller(lanes[2], lanes[3]));
        }
    }

    /// Contact force from the pitch-point interference `ccp_m` (m), the
    /// relative velocity `ccpv_m_per_s` (m/s) and the mesh shift (m).
    /// When `interference_m` is given (length lines × slices, line-major), the
    /// signed local interference of every slice is written to it.
    pub fn evaluate(
        &self,
        ccp_m: f64,
        ccpv_m_per_s: f64,
        mesh_shift_m: f64,
        interference_m: Option<&mut [f64]>,
    ) -> ContactForce {
        let mut relief = vec![0.0; self.slices * self.lines];
        let mut gap = vec![0.0; self.lines];
        self.relief_pattern(mesh_shift_m, &mut relief, &mut gap);
        self.evaluate_relieved(ccp_m, ccpv_m_per_s, &relief, &gap, interference_m)
    }

    /// [`ContactModel::evaluate`] with the relief pattern already computed by
    /// [`ContactModel::relief_pattern`].
    #[inline]
    pub fn evaluate_relieved(
        &self,
        ccp_m: f64,
        ccpv_m_per_s: f64,
        relief_m: &[f64],
        line_gap_m: &[f64],
        interference_m: Option<&mut [f64]>,
    ) -> ContactForce {
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU was just checked to support AVX2.
                return unsafe {
                    self.evaluate_avx2(ccp_m, ccpv_m_per_s, relief_m, line_gap_m, interference_m)
                };
            }
        }
        self.evaluate_dispatch(ccp_m, ccpv_m_per_s, relief_m, line_gap_m, interference_m)
    }

    /// [`ContactModel::evaluate_relieved`] without the CPU check, for a
    /// caller that made it once: the AVX2 code when `AVX2`, else the
    /// portable code. Inlined, so a caller compiled for AVX2 (the time
    /// march) gets the evaluation in its loop.
    ///
    /// # Safety
    /// With `AVX2`, the CPU must support AVX2 and the caller must be
    /// compiled for it.
    #[inline(always)]
    pub(crate) unsafe fn evaluate_in<const AVX2: bool>(
        &self,
        ccp_m: f64,
        ccpv_m_per_s: f64,
        relief_m: &[f64],
        line_gap_m: &[f64],
        interference_m: Option<&mut [f64]>,
    ) -> ContactForce {
        #[cfg(target_arch = "x86_64")]
        {
            if AVX2 {
                return self.evaluate_avx2_body(
                    ccp_m,
                    ccpv_m_per_s,
                    relief_m,
                    line_gap_m,
                    interference_m,
                );
            }
        }
        self.evaluate_dispatch(ccp_m, ccpv_m_per_s, relief_m, line_gap_m, interference_m)
    }

    /// [`ContactModel::relief_pattern`] without the CPU check (as
    /// [`ContactModel::evaluate_in`]).
    ///
    /// # Safety
    /// With `AVX2`, the CPU must support AVX2.
    #[inline(always)]
    pub(crate) unsafe fn relief_pattern_in<const AVX2: bool>(
        &self,
        mesh_shift_m: f64,
        relief_m: &mut [f64],
        line_gap_m: &mut [f64],
    ) {
        #[cfg(target_arch = "x86_64")]
        {
            if AVX2 {
                return self.relief_pattern_avx2(mesh_shift_m, relief_m, line_gap_m);
            }
        }
        self.relief_pattern_inner(mesh_shift_m, relief_m, line_gap_m);
    }

    /// The same operations in AVX2 vectors of four slices: every active
    /// line is added into a slice group's columns in registers, and the
    /// columns are then summed in slice order, as the book does. Adds,
    /// subtractions, compares and masks only (no fused multiply-adds), so
    /// the results are the same bits as the portable code.
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline]
    unsafe fn evaluate_avx2(
        &self,
        ccp_m: f64,
        ccpv_m_per_s: f64,
        relief_m: &[f64],
        line_gap_m: &[f64],
        interference_m: Option<&mut [f64]>,
    ) -> ContactForce {
        self.evaluate_avx2_body(ccp_m, ccpv_m_per_s, relief_m, line_gap_m, interference_m)
    }

    /// The body of [`ContactModel::evaluate_avx2`], always inlined, so that
    /// a caller compiled for AVX2 (the time march) gets it in its loop.
    ///
    /// # Safety
    /// The CPU must support AVX2, and the caller must be compiled for it
    /// (the intrinsics are inlined only there).
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    unsafe fn evaluate_avx2_body(
        &self,
        ccp_m: f64,
        ccpv_m_per_s: f64,
        relief_m: &[f64],
        line_gap_m: &[f64],
        interference_m: Option<&mut [f64]>,
    ) -> ContactForce {
        match interference_m {
            None => self.evaluate_avx2_inner::<false>(
                ccp_m,
                ccpv_m_per_s,
                relief_m,
                line_gap_m,
                &mut [],
            ),
            Some(out) => {
                self.evaluate_avx2_inner::<true>(ccp_m, ccpv_m_per_s, relief_m, line_gap_m, out)
            }
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    unsafe fn evaluate_avx2_inner<const STORE: bool>(
        &self,
        ccp_m: f64,
        ccpv_m_per_s: f64,
        relief_m: &[f64],
        line_gap_m: &[f64],
        out: &mut [f64],
    ) -> ContactForce {
        use std::arch::x86_64::*;
        let s = self.slices;
        let lines = line_gap_m.len();
        // The vector loads below read within these lengths.
        assert!(
            relief_m.len() >= lines * s
                && self.misalignment_shift_m.len() >= s
                && (!STORE || out.len() >= lines * s),
            "contact evaluation: relief, misalignment or output shorter than lines × slices"
        );
        let damping_m = self.damping_shift_m(ccpv_m_per_s);
        let mut max_i = f64::NEG_INFINITY;
        let mut active: ActiveLines = [0; crate::config::MAX_CONTACT_LINES as usize];
        let n_active = active_lines(ccp_m, line_gap_m, STORE, &mut active, &mut max_i);
        let active = &active[..n_active];
        let mis = self.misalignment_shift_m.as_ptr();
        let relief = relief_m.as_ptr();
        let zero = _mm256_setzero_pd();
        let ccp = _mm256_set1_pd(ccp_m);
        let damping = _mm256_set1_pd(damping_m);
        let mut lanes_max = _mm256_set1_pd(f64::NEG_INFINITY);
        let mut touching = _mm256_setzero_si256();
        let mut total = 0.0;
        let groups = s / 4;
        for g in 0..groups {
            let first = 4 * g;
            // SAFETY (all loads and stores here): `first + 4 ≤ s` and
            // `j < lines`, within the lengths asserted above.
            let pitch = _mm256_add_pd(ccp, _mm256_loadu_pd(mis.add(first)));
            let mut column = zero;
            for &j in active {
                let delta = _mm256_sub_pd(pitch, _mm256_loadu_pd(relief.add(j * s + first)));
                let hit = _mm256_cmp_pd::<_CMP_GT_OQ>(delta, zero);
                column = _mm256_add_pd(column, _mm256_and_pd(hit, _mm256_add_pd(delta, damping)));
                touching = _mm256_sub_epi64(touching, _mm256_castpd_si256(hit));
                let above = _mm256_cmp_pd::<_CMP_GT_OQ>(delta, lanes_max);
                lanes_max = _mm256_blendv_pd(lanes_max, delta, above);
                if STORE {
                    _mm256_storeu_pd(out.as_mut_ptr().add(j * s + first), delta);
                }
            }
            let low = _mm256_castpd256_pd128(column);
            let high = _mm256_extractf128_pd::<1>(column);
            total += _mm_cvtsd_f64(low);
            total += _mm_cvtsd_f64(_mm_unpackhi_pd(low, low));
            total += _mm_cvtsd_f64(high);
            total += _mm_cvtsd_f64(_mm_unpackhi_pd(high, high));
        }
        let mut lane = [0.0f64; 4];
        _mm256_storeu_pd(lane.as_mut_ptr(), lanes_max);
        for &v in &lane {
            max_i = larger(max_i, v);
        }
        let mut counts = [0u64; 4];
        _mm256_storeu_si256(counts.as_mut_ptr().cast(), touching);
        let mut count: u64 = counts.iter().sum();
        // The last slices, fewer than four, one at a time.
        for i in 4 * groups..s {
            let mut column = 0.0;
            for &j in active {
                let delta = ccp_m + self.misalignment_shift_m[i] - relief_m[j * s + i];
                if delta > 0.0 {
                    column += delta + damping_m;
                    count += 1;
                }
                max_i = larger(max_i, delta);
                if STORE {
                    out[j * s + i] = delta;
                }
            }
            total += column;
        }
        ContactForce {
            force_n: total * self.tooth_stiffness_n_per_m2 * self.slice_width_m,
            slices_in_contact: count as u32,
            max_interference_m: max_i,
        }
    }

    /// [`ContactModel::evaluate_relieved`] without vector extensions.
    #[inline(always)]
    fn evaluate_dispatch(
        &self,
        ccp_m: f64,
        ccpv_m_per_s: f64,
        relief_m: &[f64],
        line_gap_m: &[f64],
        interference_m: Option<&mut [f64]>,
    ) -> ContactForce {
        match interference_m {
            None => {
                self.evaluate_inner::<false>(ccp_m, ccpv_m_per_s, relief_m, line_gap_m, &mut [])
            }
            Some(out) => {
                self.evaluate_inner::<true>(ccp_m, ccpv_m_per_s, relief_m, line_gap_m, out)
            }
        }
    }

    #[inline(always)]
    #[allow(clippy::needless_range_loop)] // indexed loops vectorise here
    fn evaluate_inner<const STORE: bool>(
        &self,
        ccp_m: f64,
        ccpv_m_per_s: f64,
        relief_m: &[f64],
        line_gap_m: &[f64],
        out: &mut [f64],
    ) -> ContactForce {
        const CHUNK: usize = 32;
        let damping_m = self.damping_shift_m(ccpv_m_per_s);
        let s = self.slices;
        let mut total = 0.0;
        let mut count = 0u64;
        let mut max_i = f64::NEG_INFINITY;
        let mut active: ActiveLines = [0; crate::config::MAX_CONTACT_LINES as usize];
        let n_active = active_lines(ccp_m, line_gap_m, STORE, &mut active, &mut max_i);
        let mut first = 0;
        while first < s {
            let end = (first + CHUNK).min(s);
            let n = end - first;
            let mis = &self.misalignment_shift_m[first..end];
            let mut column_buf = [0.0f64; CHUNK];
            let mut touching_buf = [0u64; CHUNK];
            let mut max_buf = [f64::NEG_INFINITY; CHUNK];
            let column = &mut column_buf[..n];
            let touching = &mut touching_buf[..n];
            let max_c = &mut max_buf[..n];
            for &j in &active[..n_active] {
                let relief = &relief_m[j * s + first..j * s + end];
                let row: &mut [f64] = if STORE {
                    &mut out[j * s + first..j * s + end]
                } else {
                    &mut []
                };
                for i in 0..n {
                    // The book's operations in the book's order, written
                    // without branches so they vectorise.
                    let delta = ccp_m + mis[i] - relief[i];
                    let hit = mask(delta > 0.0);
                    column[i] += f64::from_bits(hit & (delta + damping_m).to_bits());
                    touching[i] += hit & 1;
                    // `f64::max` here: a compare-and-select on a value
                    // kept in memory compiles to a masked store, which is
                    // slower than the NaN handling.
                    max_c[i] = max_c[i].max(delta);
                    if STORE {
                        row[i] = delta;
                    }
                }
            }
            // The force is summed over slices in order, as the book does;
            // counts and maxima do not depend on the order.
            for &c in column.iter() {
                total += c;
            }
            // Whole buffers (fixed length, so these vectorise): the unused
            // tail holds zeros and −∞.
            count += touching_buf.iter().sum::<u64>();
            let mut lanes = [f64::NEG_INFINITY; 4];
            for quad in max_buf.chunks_exact(4) {
                for l in 0..4 {
                    lanes[l] = larger(lanes[l], quad[l]);
                }
            }
            max_i = larger(
                max_i,
                larger(larger(lanes[0], lanes[1]), larger(lanes[2], lanes[3])),
            );
            first = end;
        }
        ContactForce {
            force_n: total * self.tooth_stiffness_n_per_m2 * self.slice_width_m,
            slices_in_contact: count as u32,
            max_interference_m: max_i,
        }
    }

    /// Equivalent interference (m) of one slice given its signed local
    /// interference: `δ + c·ccpv/k` where `δ > 0`, else 0.
    pub fn equivalent_interference_m(&self, delta_m: f64, ccpv_m_per_s: f64) -> f64 {
        if delta_m > 0.0 {
            delta_m + self.damping_shift_m(ccpv_m_per_s)
        } else {
            0.0
        }
    }

    /// The damping term folded into a touching slice's interference,
    /// `c·ccpv/k` (m), for relative velocity `ccpv_m_per_s` (m/s).
    #[inline(always)]
    fn damping_shift_m(&self, ccpv_m_per_s: f64) -> f64 {
        self.tooth_damping_n_s_per_m2 * ccpv_m_per_s / self.tooth_stiffness_n_per_m2
    }

    /// Mesh stiffness when every modelled slice is in contact (N/m).
    pub fn full_contact_stiffness_n_per_m(&self) -> f64 {
        self.tooth_stiffness_n_per_m2 * self.slice_width_m * (self.slices * self.lines) as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The book's design with `slices` × `contact_lines`.
    fn book_design(slices: usize, contact_lines: usize) -> crate::config::Design {
        let overrides: Vec<crate::config::Override> = [
            format!("mesh.slices={slices}"),
            format!("mesh.contact_lines={contact_lines}"),
        ]
        .iter()
        .map(|o| o.parse().expect("override"))
        .collect();
        crate::config::parse(
            include_str!("../../configs/smith-helical.toml"),
            "smith-helical.toml",
            &overrides,
        )
        .expect("the book's config")
    }

    #[test]
    #[cfg(target_arch = "x86_64")]
    fn vector_and_portable_evaluations_agree_bit_for_bit() {
        if !std::is_x86_feature_detected!("avx2") {
            return;
        }
        // Slice counts with and without a short last group of four; pitch
        // interferences from clear of contact to deep in it, with closing
        // and opening velocities; every mesh position of a 25-step mesh.
        for (slices, lines) in [(21, 4), (8, 2), (3, 1), (33, 3)] {
            let model = ContactModel::new(book_design(slices, lines).mesh());
            let values = slices * lines;
            let (mut relief, mut gap) = (vec![0.0; values], vec![0.0; lines]);
            let (mut a, mut b) = (vec![0.0; values], vec![0.0; values]);
            for position in 1..=25 {
                model.relief_pattern(
                    model.mesh_shift_m(position as f64, 25.0),
                    &mut relief,
                    &mut gap,
                );
                for ccp_um in [-40.0, -5.0, 0.0, 1.5, 7.0, 12.0, 30.0] {
                    for ccpv in [-0.02, 0.0, 0.013] {
                        let ccp = ccp_um * 1e-6;
                        // SAFETY: AVX2 was checked above.
                        let fast = unsafe { model.evaluate_avx2(ccp, ccpv, &relief, &gap, None) };
                        let plain = model.evaluate_dispatch(ccp, ccpv, &relief, &gap, None);
                        let same = |x: ContactForce, y: ContactForce| {
                            x.force_n.to_bits() == y.force_n.to_bits()
                                && x.slices_in_contact == y.slices_in_contact
                                && x.max_interference_m.to_bits() == y.max_interference_m.to_bits()
                        };
                        assert!(
                            same(fast, plain),
                            "{slices}×{lines} at {ccp_um} µm: {fast:?} against {plain:?}"
                        );
                        // SAFETY: as above.
                        let fast =
                            unsafe { model.evaluate_avx2(ccp, ccpv, &relief, &gap, Some(&mut a)) };
                        let plain = model.evaluate_dispatch(ccp, ccpv, &relief, &gap, Some(&mut b));
                        assert!(same(fast, plain), "{slices}×{lines} at {ccp_um} µm, stored");
                        assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()));
                    }
                }
            }
        }
    }
}
