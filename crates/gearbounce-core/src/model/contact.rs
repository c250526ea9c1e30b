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
//!
//! With a backlash `b`, the back (coast) flanks meet on lines that are the
//! drive lines mirrored through the pitch point (symmetric teeth, the same
//! relief on both flanks: the relief pattern is the drive one), so the
//! back-flank interference of slice `i` on line `j` is
//! `δ'_ij = −ccp − m_i − b − r_ij`, with the damping term of the closing
//! velocity `−ccpv`; the pair carries `F_drive − F_back`.
//!
//! The evaluation is written once, on four-lane arrays, and compiled twice
//! (portable, and for AVX2 inside a target-feature wrapper the compiler
//! vectorises): see `model/isa.rs`.

use crate::config::Mesh;
#[cfg(target_arch = "x86_64")]
use crate::model::isa::Avx2;
use crate::model::isa::Isa;

/// All ones when `b`, else all zeros: a bit mask for branch-free selects.
#[inline(always)]
fn mask(b: bool) -> u64 {
    (b as u64).wrapping_neg()
}

/// Four consecutive values of `v` from `first` (the caller keeps
/// `first + 4 ≤ v.len()`).
#[inline(always)]
fn quad(v: &[f64], first: usize) -> [f64; 4] {
    let mut out = [0.0; 4];
    out.copy_from_slice(&v[first..first + 4]);
    out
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
/// rounding. With `OFFSETS` each line's pitch interference is
/// `ccp_m + offsets_m[j]` (m), written for each active line into
/// `active_pitch_m`.
#[inline(always)]
fn active_lines<const OFFSETS: bool>(
    ccp_m: f64,
    line_gap_m: &[f64],
    offsets_m: &[f64],
    keep_all: bool,
    active: &mut ActiveLines,
    active_pitch_m: &mut [f64; crate::config::MAX_CONTACT_LINES as usize],
    max_i: &mut f64,
) -> usize {
    let mut n_active = 0;
    let mut take = |j: usize, pitch_m: f64, gap: f64| {
        if !keep_all && pitch_m < gap - LINE_SKIP_MARGIN_M {
            *max_i = larger(*max_i, pitch_m - gap);
        } else if let Some(a) = active.get_mut(n_active) {
            *a = j;
            if let (true, Some(p)) = (OFFSETS, active_pitch_m.get_mut(n_active)) {
                *p = pitch_m;
            }
            n_active += 1;
        }
    };
    if OFFSETS {
        for (j, (&gap, &o)) in line_gap_m.iter().zip(offsets_m).enumerate() {
            take(j, ccp_m + o, gap);
        }
    } else {
        for (j, &gap) in line_gap_m.iter().enumerate() {
            take(j, ccp_m, gap);
        }
    }
    n_active
}

/// Precomputed per-slice and per-line terms of the contact model, built
/// only from a checked design's mesh ([`ContactModel::new`]); its terms are
/// read through its methods and cannot be changed:
///
/// ```compile_fail
/// # fn f(contact: &mut gearbounce_core::model::ContactModel) {
/// contact.tip_relief_m = -1.0;
/// # }
/// ```
#[derive(Debug, Clone)]
pub struct ContactModel {
    /// Number of slices across the face.
    slices: usize,
    /// Number of contact lines.
    lines: usize,
    /// Slice width (m).
    slice_width_m: f64,
    /// Base pitch (m).
    base_pitch_m: f64,
    /// Slice offsets from the face centre in slice widths (–).
    slice_offset: Vec<f64>,
    /// Helix term `x_i·w·tanβb` per slice (m along the path of contact).
    helix_shift_m: Vec<f64>,
    /// Misalignment term `mis·x_i/S` per slice (m of interference).
    misalignment_shift_m: Vec<f64>,
    /// The misalignment term as the back flanks see it, `−mis·x_i/S` (m).
    back_misalignment_shift_m: Vec<f64>,
    /// Line offset `o_j·pb` per line (m along the path of contact).
    line_shift_m: Vec<f64>,
    /// Distance from the pitch point where relief starts (m).
    relief_start_m: f64,
    /// Relief at half a base pitch (m).
    tip_relief_m: f64,
    /// Length over which the relief grows to `tip_relief_m`: `(0.5 − s)·pb` (m).
    relief_span_m: f64,
    /// Contact stiffness per metre of line (N/m²).
    tooth_stiffness_n_per_m2: f64,
    /// Contact damping per metre of line (N·s/m²).
    tooth_damping_n_s_per_m2: f64,
    /// Normal backlash (m), when the design has back flanks.
    backlash_m: Option<f64>,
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
    // The terms, read only.

    /// Number of slices across the face.
    #[inline]
    pub fn slices(&self) -> usize {
        self.slices
    }

    /// Number of contact lines.
    #[inline]
    pub fn lines(&self) -> usize {
        self.lines
    }

    /// Slice width (m).
    #[inline]
    pub fn slice_width_m(&self) -> f64 {
        self.slice_width_m
    }

    /// Base pitch (m).
    #[inline]
    pub fn base_pitch_m(&self) -> f64 {
        self.base_pitch_m
    }

    /// Slice offsets from the face centre in slice widths (–).
    #[inline]
    pub fn slice_offset(&self) -> &[f64] {
        &self.slice_offset
    }

    /// Helix term `x_i·w·tanβb` per slice (m along the path of contact).
    #[inline]
    pub fn helix_shift_m(&self) -> &[f64] {
        &self.helix_shift_m
    }

    /// Misalignment term `mis·x_i/S` per slice (m of interference).
    #[inline]
    pub fn misalignment_shift_m(&self) -> &[f64] {
        &self.misalignment_shift_m
    }

    /// The misalignment term as the back flanks see it, `−mis·x_i/S` (m).
    #[inline]
    pub fn back_misalignment_shift_m(&self) -> &[f64] {
        &self.back_misalignment_shift_m
    }

    /// Line offset `o_j·pb` per line (m along the path of contact).
    #[inline]
    pub fn line_shift_m(&self) -> &[f64] {
        &self.line_shift_m
    }

    /// Distance from the pitch point where relief starts (m).
    #[inline]
    pub fn relief_start_m(&self) -> f64 {
        self.relief_start_m
    }

    /// Relief at half a base pitch (m).
    #[inline]
    pub fn tip_relief_m(&self) -> f64 {
        self.tip_relief_m
    }

    /// Length over which the relief grows to `tip_relief_m`: `(0.5 − s)·pb` (m).
    #[inline]
    pub fn relief_span_m(&self) -> f64 {
        self.relief_span_m
    }

    /// Contact stiffness per metre of line (N/m²).
    #[inline]
    pub fn tooth_stiffness_n_per_m2(&self) -> f64 {
        self.tooth_stiffness_n_per_m2
    }

    /// Contact damping per metre of line (N·s/m²).
    #[inline]
    pub fn tooth_damping_n_s_per_m2(&self) -> f64 {
        self.tooth_damping_n_s_per_m2
    }

    /// Normal backlash (m), when the design has back flanks.
    #[inline]
    pub fn backlash_m(&self) -> Option<f64> {
        self.backlash_m
    }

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
        let misalignment_shift_m: Vec<f64> = slice_offset
            .iter()
            .map(|&x| mesh.misalignment_m() * x / s as f64)
            .collect();
        let back_misalignment_shift_m = misalignment_shift_m.iter().map(|&m| -m).collect();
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
            back_misalignment_shift_m,
            line_shift_m,
            relief_start_m: mesh.relief_start_fraction() * mesh.base_pitch_m(),
            tip_relief_m: mesh.tip_relief_m(),
            relief_span_m: (0.5 - mesh.relief_start_fraction()) * mesh.base_pitch_m(),
            tooth_stiffness_n_per_m2: mesh.tooth_stiffness_n_per_m2(),
            tooth_damping_n_s_per_m2: mesh.tooth_damping_n_s_per_m2(),
            backlash_m: mesh.backlash_m(),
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
        self.relief_pattern_with(Isa::detect(), mesh_shift_m, relief_m, line_gap_m);
    }

    /// [`ContactModel::relief_pattern`] with the instruction set chosen.
    #[inline(always)]
    pub(crate) fn relief_pattern_with(
        &self,
        isa: Isa,
        mesh_shift_m: f64,
        relief_m: &mut [f64],
        line_gap_m: &mut [f64],
    ) {
        match isa {
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2(proof) => self.relief_pattern_avx2(proof, mesh_shift_m, relief_m, line_gap_m),
            Isa::Portable => self.relief_pattern_lanes(mesh_shift_m, relief_m, line_gap_m),
        }
    }

    /// The relief pattern compiled for AVX2 (`proof` shows the CPU has it).
    #[cfg(target_arch = "x86_64")]
    fn relief_pattern_avx2(
        &self,
        proof: Avx2,
        mesh_shift_m: f64,
        relief_m: &mut [f64],
        line_gap_m: &mut [f64],
    ) {
        #[target_feature(enable = "avx2")]
        fn compiled(
            model: &ContactModel,
            mesh_shift_m: f64,
            relief_m: &mut [f64],
            line_gap_m: &mut [f64],
        ) {
            model.relief_pattern_lanes(mesh_shift_m, relief_m, line_gap_m);
        }
        let _ = proof;
        // SAFETY: `proof` is an `Avx2` token, which only `Isa::detect`
        // makes, after checking that the CPU supports AVX2.
        unsafe { compiled(self, mesh_shift_m, relief_m, line_gap_m) }
    }

    /// The relief pattern, written once on four-lane arrays.
    #[inline(always)]
    pub(crate) fn relief_pattern_lanes(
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
            line_gap_m[j] = lowest_gap(row, &self.misalignment_shift_m);
        }
    }

    /// For each line, the smallest `relief + misalignment` over its slices
    /// (m), from a relief pattern: the back flanks of the line cannot touch
    /// while `−ccp − backlash` is below that.
    pub fn back_line_gaps(&self, relief_m: &[f64], back_line_gap_m: &mut [f64]) {
        let s = self.slices;
        for (j, gap) in back_line_gap_m.iter_mut().enumerate().take(self.lines) {
            *gap = lowest_gap(
                &relief_m[j * s..(j + 1) * s],
                &self.back_misalignment_shift_m,
            );
        }
    }

    /// Every slice's clearance `relief − shift` (m, line-major like the
    /// relief pattern) from a relief pattern, for the drive flanks
    /// (`back` false: the shift is the misalignment term) or the back
    /// flanks (`back` true: their misalignment term): the slice touches
    /// when its line's pitch interference exceeds it. Tabulated with the
    /// relief, it spares the evaluation with tooth errors one operation per
    /// slice and line.
    pub fn clearance_pattern(&self, relief_m: &[f64], back: bool, clearance_m: &mut [f64]) {
        let shift_m = if back {
            &self.back_misalignment_shift_m
        } else {
            &self.misalignment_shift_m
        };
        let s = self.slices;
        for (row, out) in relief_m
            .chunks_exact(s)
            .zip(clearance_m.chunks_exact_mut(s))
            .take(self.lines)
        {
            for ((c, &r), &m) in out.iter_mut().zip(row).zip(shift_m) {
                *c = r - m;
            }
        }
    }

    /// The drive-flank contact from the pitch-point interference `ccp_m`
    /// (m), the relative velocity `ccpv_m_per_s` (m/s, positive closing)
    /// and the relief pattern and line gaps of
    /// [`ContactModel::relief_pattern`]. When `interference_m` is given
    /// (length lines × slices, line-major), the signed local interference
    /// of every slice is written to it.
    #[inline]
    pub fn evaluate(
        &self,
        ccp_m: f64,
        ccpv_m_per_s: f64,
        relief_m: &[f64],
        line_gap_m: &[f64],
        interference_m: Option<&mut [f64]>,
    ) -> ContactForce {
        self.evaluate_with(
            Isa::detect(),
            ccp_m,
            self.damping_shift_m(ccpv_m_per_s),
            &self.misalignment_shift_m,
            relief_m,
            line_gap_m,
            interference_m,
        )
    }

    /// [`ContactModel::evaluate`] with a further interference `offsets_m[j]`
    /// (m) on every slice of line `j`: a tooth pair's pitch deviation (see
    /// `model::teeth`). Zero offsets give the bits of `evaluate`.
    /// When `interference_m` is given (lines × slices), every slice's signed
    /// interference is written to it.
    pub fn evaluate_offset(
        &self,
        ccp_m: f64,
        ccpv_m_per_s: f64,
        relief_m: &[f64],
        line_gap_m: &[f64],
        offsets_m: &[f64],
        interference_m: Option<&mut [f64]>,
    ) -> ContactForce {
        if offsets_m.len() < self.lines {
            return self.evaluate(ccp_m, ccpv_m_per_s, relief_m, line_gap_m, interference_m);
        }
        let damping = self.damping_shift_m(ccpv_m_per_s);
        let mis = &self.misalignment_shift_m;
        match interference_m {
            Some(out) if out.len() >= self.lines * self.slices => self
                .evaluate_lanes_with::<true, true, false, false>(
                    ccp_m,
                    damping,
                    mis,
                    relief_m,
                    line_gap_m,
                    offsets_m,
                    &mut [],
                    out,
                ),
            _ => self.evaluate_lanes_with::<false, true, false, false>(
                ccp_m,
                damping,
                mis,
                relief_m,
                line_gap_m,
                offsets_m,
                &mut [],
                &mut [],
            ),
        }
    }

    /// The back-flank contact (see the module documentation) with the line
    /// gaps of [`ContactModel::back_line_gaps`]; nothing when the design
    /// has no backlash. Its force pushes the teeth back together: the pair
    /// carries the drive force minus this.
    #[inline]
    pub fn evaluate_back(
        &self,
        ccp_m: f64,
        ccpv_m_per_s: f64,
        relief_m: &[f64],
        back_line_gap_m: &[f64],
        interference_m: Option<&mut [f64]>,
    ) -> ContactForce {
        let Some(b) = self.backlash_m else {
            return ContactForce::default();
        };
        self.evaluate_with(
            Isa::detect(),
            -ccp_m - b,
            self.damping_shift_m(-ccpv_m_per_s),
            &self.back_misalignment_shift_m,
            relief_m,
            back_line_gap_m,
            interference_m,
        )
    }

    /// One flank's contact with the instruction set chosen: `pitch_m` is
    /// the flank's approach at the pitch point (m), `damping_m` the damping
    /// term folded into each touching slice (m), `misalignment_m` the
    /// flank's misalignment term per slice (m).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn evaluate_with(
        &self,
        isa: Isa,
        pitch_m: f64,
        damping_m: f64,
        misalignment_m: &[f64],
        relief_m: &[f64],
        line_gap_m: &[f64],
        interference_m: Option<&mut [f64]>,
    ) -> ContactForce {
        match isa {
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2(proof) => self.evaluate_avx2(
                proof,
                pitch_m,
                damping_m,
                misalignment_m,
                relief_m,
                line_gap_m,
                interference_m,
            ),
            Isa::Portable => match interference_m {
                None => self.evaluate_lanes::<false>(
                    pitch_m,
                    damping_m,
                    misalignment_m,
                    relief_m,
                    line_gap_m,
                    &mut [],
                ),
                Some(out) => self.evaluate_lanes::<true>(
                    pitch_m,
                    damping_m,
                    misalignment_m,
                    relief_m,
                    line_gap_m,
                    out,
                ),
            },
        }
    }

    /// The evaluation compiled for AVX2 (`proof` shows the CPU has it).
    #[cfg(target_arch = "x86_64")]
    #[allow(clippy::too_many_arguments)]
    fn evaluate_avx2(
        &self,
        proof: Avx2,
        pitch_m: f64,
        damping_m: f64,
        misalignment_m: &[f64],
        relief_m: &[f64],
        line_gap_m: &[f64],
        interference_m: Option<&mut [f64]>,
    ) -> ContactForce {
        #[target_feature(enable = "avx2")]
        fn compiled(
            model: &ContactModel,
            pitch_m: f64,
            damping_m: f64,
            misalignment_m: &[f64],
            relief_m: &[f64],
            line_gap_m: &[f64],
            interference_m: Option<&mut [f64]>,
        ) -> ContactForce {
            match interference_m {
                None => model.evaluate_lanes::<false>(
                    pitch_m,
                    damping_m,
                    misalignment_m,
                    relief_m,
                    line_gap_m,
                    &mut [],
                ),
                Some(out) => model.evaluate_lanes::<true>(
                    pitch_m,
                    damping_m,
                    misalignment_m,
                    relief_m,
                    line_gap_m,
                    out,
                ),
            }
        }
        let _ = proof;
        // SAFETY: `proof` is an `Avx2` token, which only `Isa::detect`
        // makes, after checking that the CPU supports AVX2.
        unsafe {
            compiled(
                self,
                pitch_m,
                damping_m,
                misalignment_m,
                relief_m,
                line_gap_m,
                interference_m,
            )
        }
    }

    /// The contact evaluation, written once: the slices four at a time in
    /// lane arrays (each lane one slice; every active line added into its
    /// column), the columns summed in slice order as the book does, then
    /// the last slices one at a time. The book's operations in the book's
    /// order, with compares and selects only (no fused multiply-adds), so
    /// every build gives the same bits. With `STORE`, every slice's signed
    /// interference goes to `out` (lines × slices) and no line is skipped.
    #[inline(always)]
    pub(crate) fn evaluate_lanes<const STORE: bool>(
        &self,
        pitch_m: f64,
        damping_m: f64,
        misalignment_m: &[f64],
        relief_m: &[f64],
        line_gap_m: &[f64],
        out: &mut [f64],
    ) -> ContactForce {
        self.evaluate_lanes_with::<STORE, false, false, false>(
            pitch_m,
            damping_m,
            misalignment_m,
            relief_m,
            line_gap_m,
            &[],
            &mut [],
            out,
        )
    }

    /// [`ContactModel::evaluate_lanes`] with, when `TEETH`, a further
    /// interference `offsets_m[j]` (m) added to every slice of line `j` (a
    /// tooth pair's pitch deviation): the pitch interference of the line is
    /// `pitch_m + offsets_m[j]`, and then the same operations in the same
    /// order, so that zero offsets give the same bits as none; and, when
    /// `LINES`, the force each line carries written to `line_force_n` (N,
    /// one per line; the total is summed as always, by slice, apart from
    /// these). With `CLEAR` (and `TEETH`), `relief_m` holds the clearance
    /// pattern of [`ContactModel::clearance_pattern`] instead of the relief
    /// (`misalignment_m` is then not read), and each slice's interference
    /// is its line's pitch interference less its clearance,
    /// `(pitch_m + offsets_m[j]) − (r_ij − m_i)`: one operation a slice
    /// fewer, and the same value to rounding (not the same bits as the
    /// other forms, so it is kept for errors that are not all zero).
    #[inline(always)]
    #[allow(clippy::needless_range_loop)] // indexed lane loops vectorise here
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn evaluate_lanes_with<
        const STORE: bool,
        const TEETH: bool,
        const LINES: bool,
        const CLEAR: bool,
    >(
        &self,
        pitch_m: f64,
        damping_m: f64,
        misalignment_m: &[f64],
        relief_m: &[f64],
        line_gap_m: &[f64],
        offsets_m: &[f64],
        line_force_n: &mut [f64],
        out: &mut [f64],
    ) -> ContactForce {
        let s = self.slices;
        let mut max_i = f64::NEG_INFINITY;
        let mut active: ActiveLines = [0; crate::config::MAX_CONTACT_LINES as usize];
        // The lines that may touch, with each one's pitch interference
        // (`pitch_m`, or with `TEETH` its pair's `pitch_m + offset`).
        let mut active_pitch = [0.0f64; crate::config::MAX_CONTACT_LINES as usize];
        let n_active = active_lines::<TEETH>(
            pitch_m,
            line_gap_m,
            offsets_m,
            STORE,
            &mut active,
            &mut active_pitch,
            &mut max_i,
        );
        let active = &active[..n_active];
        let active_pitch = &active_pitch[..n_active];
        let mut lanes_max = [f64::NEG_INFINITY; 4];
        let mut touching = [0u64; 4];
        let mut total = 0.0;
        // Each line's equivalent interference, in lanes, when `LINES`.
        let mut line_lanes = [[0.0f64; 4]; crate::config::MAX_CONTACT_LINES as usize];
        let groups = s / 4;
        for g in 0..groups {
            let first = 4 * g;
            // (The clearances hold the misalignment already.)
            let mis = if CLEAR {
                [0.0; 4]
            } else {
                quad(misalignment_m, first)
            };
            let mut pitch = [0.0; 4];
            if !TEETH {
                for l in 0..4 {
                    pitch[l] = pitch_m + mis[l];
                }
            }
            let mut column = [0.0f64; 4];
            for (&j, &line_pitch) in active.iter().zip(active_pitch) {
                if CLEAR {
                    pitch = [line_pitch; 4];
                } else if TEETH {
                    for l in 0..4 {
                        pitch[l] = line_pitch + mis[l];
                    }
                }
                let relief = quad(relief_m, j * s + first);
                let mut delta = [0.0; 4];
                for l in 0..4 {
                    delta[l] = pitch[l] - relief[l];
                    let hit = mask(delta[l] > 0.0);
                    let e = f64::from_bits(hit & (delta[l] + damping_m).to_bits());
                    column[l] += e;
                    touching[l] += hit & 1;
                    if LINES {
                        line_lanes[j][l] += e;
                    }
                    lanes_max[l] = larger(lanes_max[l], delta[l]);
                }
                if STORE {
                    out[j * s + first..j * s + first + 4].copy_from_slice(&delta);
                }
            }
            for c in column {
                total += c;
            }
        }
        for v in lanes_max {
            max_i = larger(max_i, v);
        }
        let mut count: u64 = touching.iter().sum();
        // The last slices, fewer than four, one at a time.
        for i in 4 * groups..s {
            let mut column = 0.0;
            for (&j, &teeth_pitch) in active.iter().zip(active_pitch) {
                let line_pitch = if TEETH { teeth_pitch } else { pitch_m };
                let delta = if CLEAR {
                    line_pitch - relief_m[j * s + i]
                } else {
                    line_pitch + misalignment_m[i] - relief_m[j * s + i]
                };
                if delta > 0.0 {
                    column += delta + damping_m;
                    count += 1;
                    if LINES {
                        line_lanes[j][0] += delta + damping_m;
                    }
                }
                max_i = larger(max_i, delta);
                if STORE {
                    out[j * s + i] = delta;
                }
            }
            total += column;
        }
        if LINES {
            let per_m = self.tooth_stiffness_n_per_m2 * self.slice_width_m;
            line_force_n.fill(0.0);
            for &j in active {
                let v = &line_lanes[j];
                if let Some(f) = line_force_n.get_mut(j) {
                    *f = (v[0] + v[1] + v[2] + v[3]) * per_m;
                }
            }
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
    pub(crate) fn damping_shift_m(&self, ccpv_m_per_s: f64) -> f64 {
        self.tooth_damping_n_s_per_m2 * ccpv_m_per_s / self.tooth_stiffness_n_per_m2
    }

    /// Mesh stiffness when every modelled slice is in contact (N/m).
    pub fn full_contact_stiffness_n_per_m(&self) -> f64 {
        self.tooth_stiffness_n_per_m2 * self.slice_width_m * (self.slices * self.lines) as f64
    }
}

/// The smallest `relief − shift` over a line's slices (m), in four lanes (a
/// minimum does not depend on the order).
#[inline(always)]
#[allow(clippy::needless_range_loop)] // indexed lane loops vectorise here
fn lowest_gap(relief_row: &[f64], shift_m: &[f64]) -> f64 {
    let mut lanes = [f64::INFINITY; 4];
    let rows = relief_row.chunks_exact(4);
    let shifts = shift_m.chunks_exact(4);
    for (&r, &m) in rows.remainder().iter().zip(shifts.remainder()) {
        lanes[0] = smaller(lanes[0], r - m);
    }
    for (r4, m4) in rows.zip(shifts) {
        for l in 0..4 {
            lanes[l] = smaller(lanes[l], r4[l] - m4[l]);
        }
    }
    smaller(smaller(lanes[0], lanes[1]), smaller(lanes[2], lanes[3]))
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
            include_str!("../../../../configs/smith-helical.toml"),
            "smith-helical.toml",
            &overrides,
        )
        .expect("the book's config")
    }

    /// The portable and AVX2 builds of the same evaluation give the same
    /// bits: slice counts with and without a short last group of four;
    /// pitch interferences from clear of contact to deep in it, with
    /// closing and opening velocities; every position of a 25-step mesh.
    #[test]
    fn every_build_of_the_evaluation_gives_the_same_bits() {
        let isa = Isa::detect();
        if isa == Isa::Portable {
            eprintln!("only the portable build can run here");
        }
        for (slices, lines) in [(21, 4), (8, 2), (3, 1), (33, 3)] {
            let model = ContactModel::new(book_design(slices, lines).mesh());
            let values = slices * lines;
            let (mut relief, mut gap) = (vec![0.0; values], vec![0.0; lines]);
            let (mut relief_p, mut gap_p) = (vec![0.0; values], vec![0.0; lines]);
            let (mut a, mut b) = (vec![0.0; values], vec![0.0; values]);
            for position in 1..=25 {
                let shift = model.mesh_shift_m(position as f64, 25.0);
                model.relief_pattern_with(isa, shift, &mut relief, &mut gap);
                model.relief_pattern_lanes(shift, &mut relief_p, &mut gap_p);
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&relief), bits(&relief_p));
                assert_eq!(bits(&gap), bits(&gap_p));
                for ccp_um in [-40.0, -5.0, 0.0, 1.5, 7.0, 12.0, 30.0] {
                    for ccpv in [-0.02, 0.0, 0.013] {
                        let ccp = ccp_um * 1e-6;
                        let damping = model.damping_shift_m(ccpv);
                        let mis = &model.misalignment_shift_m;
                        let same = |x: ContactForce, y: ContactForce| {
                            x.force_n.to_bits() == y.force_n.to_bits()
                                && x.slices_in_contact == y.slices_in_contact
                                && x.max_interference_m.to_bits() == y.max_interference_m.to_bits()
                        };
                        let fast = model.evaluate_with(isa, ccp, damping, mis, &relief, &gap, None);
                        let plain = model.evaluate_lanes::<false>(
                            ccp,
                            damping,
                            mis,
                            &relief,
                            &gap,
                            &mut [],
                        );
                        assert!(
                            same(fast, plain),
                            "{slices}×{lines} at {ccp_um} µm: {fast:?} against {plain:?}"
                        );
                        let fast = model.evaluate_with(
                            isa,
                            ccp,
                            damping,
                            mis,
                            &relief,
                            &gap,
                            Some(&mut a),
                        );
                        let plain =
                            model.evaluate_lanes::<true>(ccp, damping, mis, &relief, &gap, &mut b);
                        assert!(same(fast, plain), "{slices}×{lines} at {ccp_um} µm, stored");
                        assert_eq!(bits(&a), bits(&b));
                    }
                }
            }
        }
    }

    /// The lane evaluation against the book's formula written out slice by
    /// slice, summed over lines first and then over slices in order.
    #[test]
    fn the_evaluation_is_the_books_sum() {
        let model = ContactModel::new(book_design(21, 4).mesh());
        let (mut relief, mut gap) = (vec![0.0; 84], vec![0.0; 4]);
        for position in [1.0, 7.0, 19.5] {
            model.relief_pattern(model.mesh_shift_m(position, 25.0), &mut relief, &mut gap);
            for ccp in [-3e-6, 2e-6, 9e-6, 2.5e-5] {
                let ccpv = 0.01;
                let mut total = 0.0;
                let mut count = 0;
                for i in 0..21 {
                    let mut column = 0.0;
                    for j in 0..4 {
                        let d = ccp + model.misalignment_shift_m[i] - relief[j * 21 + i];
                        if d > 0.0 {
                            column += d + model.tooth_damping_n_s_per_m2 * ccpv
                                / model.tooth_stiffness_n_per_m2;
                            count += 1;
                        }
                    }
                    total += column;
                }
                let f = model.evaluate(ccp, ccpv, &relief, &gap, None);
                let want = total * model.tooth_stiffness_n_per_m2 * model.slice_width_m;
                assert_eq!(f.force_n.to_bits(), want.to_bits(), "{position} {ccp}");
                assert_eq!(f.slices_in_contact, count);
            }
        }
    }

    /// The evaluation from clearances (the march with tooth errors) is the
    /// book's sum with each line's pitch error added to its slices, to
    /// rounding, for either flank, and stores the same interferences.
    #[test]
    fn the_clearance_form_is_the_sum_with_each_lines_error() {
        let overrides: Vec<crate::config::Override> =
            ["mesh.misalignment_m=12e-6", "mesh.backlash_m=1e-4"]
                .iter()
                .map(|o| o.parse().expect("override"))
                .collect();
        let design = crate::config::parse(
            include_str!("../../../../configs/smith-helical.toml"),
            "smith-helical.toml",
            &overrides,
        )
        .expect("the book's config");
        let model = ContactModel::new(design.mesh());
        let (s, l) = (model.slices, model.lines);
        let (mut relief, mut gap) = (vec![0.0; s * l], vec![0.0; l]);
        let (mut clear, mut stored) = (vec![0.0; s * l], vec![0.0; s * l]);
        let offsets = [3e-6, -2e-6, 0.0, 7e-6];
        let ccpv = 0.01;
        for back in [false, true] {
            let mis = if back {
                &model.back_misalignment_shift_m
            } else {
                &model.misalignment_shift_m
            };
            for position in [1.0, 7.0, 19.0] {
                model.relief_pattern(model.mesh_shift_m(position, 25.0), &mut relief, &mut gap);
                model.clearance_pattern(&relief, back, &mut clear);
                let gaps: Vec<f64> = (0..l)
                    .map(|j| {
                        (0..s)
                            .map(|i| relief[j * s + i] - mis[i])
                            .fold(f64::INFINITY, f64::min)
                    })
                    .collect();
                for ccp in [-3e-6, 2e-6, 9e-6, 2.5e-5] {
                    let (mut total, mut count, mut deepest) = (0.0, 0, f64::NEG_INFINITY);
                    let damping = model.damping_shift_m(ccpv);
                    for i in 0..s {
                        for j in 0..l {
                            let d = ccp + offsets[j] + mis[i] - relief[j * s + i];
                            deepest = deepest.max(d);
                            if d > 0.0 {
                                total += d + damping;
                                count += 1;
                            }
                        }
                    }
                    let want = total * model.tooth_stiffness_n_per_m2 * model.slice_width_m;
                    let f = model.evaluate_lanes_with::<true, true, false, true>(
                        ccp,
                        damping,
                        &[],
                        &clear,
                        &gaps,
                        &offsets,
                        &mut [],
                        &mut stored,
                    );
                    let what = format!("back {back}, position {position}, ccp {ccp}");
                    assert!(
                        (f.force_n - want).abs() <= 1e-9 * want.abs().max(1.0),
                        "{what}: {f:?}, {want}"
                    );
                    assert_eq!(f.slices_in_contact, count, "{what}");
                    assert!((f.max_interference_m - deepest).abs() < 1e-18, "{what}");
                    for j in 0..l {
                        for i in 0..s {
                            let d = ccp + offsets[j] + mis[i] - relief[j * s + i];
                            assert!((stored[j * s + i] - d).abs() < 1e-18, "{what}");
                        }
                    }
                }
            }
        }
    }
}
