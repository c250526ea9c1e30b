//! Numbered teeth and their errors: which pair of teeth each contact line
//! carries at every instant, the pitch deviation each line's pair adds to
//! its interference, and the runout both shafts add to every line.
//!
//! Numbering, for lines `j = 1..L` offset `o_j = j − 1 − ⌊L/2⌋` base pitches
//! (the contact model's lines) and mesh cycle `m = 0, 1, 2, …` (the cycle
//! a step's mesh position falls in, `m = ⌈s/P⌉ − 1` for step `s` of `P` per
//! mesh):
//! - the lines move towards `+y` (from the pinion's root to its tip) as the
//!   mesh progresses, and at the end of a cycle the pair of line `j` is on
//!   line `j + 1`: a new pair enters the mesh each cycle at the line of the
//!   most negative offset, and the last line's pair leaves it;
//! - the pair on line `j` in cycle `m` is pair number `q = m − o_j`; its
//!   pinion tooth is `(q mod Z1) + 1` and its wheel tooth `(q mod Z2) + 1`
//!   (remainders taken non-negative), so the pair nearest the pitch point
//!   at the start of the run (line `o = 0`, cycle 0) is pinion tooth 1 with
//!   wheel tooth 1, and the teeth are numbered in the order they come into
//!   mesh;
//! - the pair *on the pitch line* at mesh fraction `u = p/P` is the one of
//!   line `o = 0` while `u ≤ ½` and of line `o = −1` after (the line whose
//!   face centre is nearest the pitch point).
//!
//! Errors (all along the line of action, positive adding interference):
//! - a line carrying pinion tooth `a` and wheel tooth `b` adds
//!   `e_j = Fp1(a) + Fp2(b)`, the two teeth's cumulative pitch deviations,
//!   to the interference of every slice of the line: `δ_ij = ccp + r + m_i
//!   − r_ij + e_j`;
//! - each shaft's runout adds `r = e1·sin(2π·(m mod Z1 + u)/Z1 + φ1) +
//!   e2·sin(2π·(m mod Z2 + u)/Z2 + φ2)` to the pitch-point interference of
//!   every line (the angle of each gear from the start of the run, a turn
//!   every `Z` meshes);
//! - the back flanks see both with the other sign (a tooth ahead of its
//!   place is that much further from the next tooth's back flank; a shaft
//!   displaced along the line of action closes one side and opens the
//!   other), as they see the pitch-point interference: `δ'_ij = −(ccp + r)
//!   − m_i − b − r_ij − e_j`;
//! - the contact damping stays on the bodies' approach velocity, as in the
//!   book: an error's rate of change enters through the stiffness only.
//!
//! The march evaluates `δ_ij` as `(ccp + r + e_j) − (r_ij − m_i)`, the
//! line's pitch interference less the slice's clearance tabulated with the
//! relief (the same value to rounding, one operation a slice fewer); errors
//! that are all zero march as none, to the bit.

use serde::{Deserialize, Serialize};

use crate::config::{Design, Teeth};
use crate::model::ContactModel;

/// A pinion tooth and the wheel tooth it meshes with, numbered from 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct ToothPair {
    /// Pinion tooth (1 to `Z1`).
    pub pinion: u32,
    /// Wheel tooth (1 to `Z2`).
    pub wheel: u32,
}

impl std::fmt::Display for ToothPair {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "pinion tooth {}, wheel tooth {}",
            self.pinion, self.wheel
        )
    }
}

/// The numbered teeth of a design and their errors, ready for the march.
#[derive(Debug, Clone, PartialEq)]
pub struct ToothMesh {
    teeth: Teeth,
    /// Offset of each contact line in whole base pitches, `o_j`.
    line_offsets: Vec<i64>,
    /// Index of the line with offset 0 and with offset −1 (the pitch
    /// line's two halves of a cycle), when modelled.
    pitch_lines: [Option<usize>; 2],
    /// The errors, when the design has an `[errors]` section.
    errors: Option<Errors>,
}

/// The errors as the march uses them.
#[derive(Debug, Clone, PartialEq)]
struct Errors {
    /// Cumulative pitch deviation of each pinion tooth (m).
    pinion_pitch_m: Vec<f64>,
    /// Cumulative pitch deviation of each wheel tooth (m).
    wheel_pitch_m: Vec<f64>,
    /// Pinion runout amplitude (m) and phase (rad).
    pinion_runout: (f64, f64),
    /// Wheel runout amplitude (m) and phase (rad).
    wheel_runout: (f64, f64),
}

impl ToothMesh {
    /// The numbered teeth of a checked design whose teeth are counted, with
    /// the lines of its contact model; `None` when the design does not
    /// number its teeth.
    pub fn new(design: &Design, contact: &ContactModel) -> Option<ToothMesh> {
        let teeth = design.teeth()?;
        let lines = contact.lines();
        let first = (lines / 2) as i64;
        let line_offsets: Vec<i64> = (0..lines as i64).map(|j| j - first).collect();
        let at = |o: i64| line_offsets.iter().position(|&x| x == o);
        Some(ToothMesh {
            teeth,
            pitch_lines: [at(0), at(-1)],
            line_offsets,
            errors: design.errors().map(|e| Errors {
                pinion_pitch_m: e.pinion_pitch_m().to_vec(),
                wheel_pitch_m: e.wheel_pitch_m().to_vec(),
                pinion_runout: e.pinion_runout(),
                wheel_runout: e.wheel_runout(),
            }),
        })
    }

    /// The tooth counts.
    pub fn teeth(&self) -> Teeth {
        self.teeth
    }

    /// Whether the design has tooth errors (an `[errors]` section, even
    /// with every value zero).
    pub fn has_errors(&self) -> bool {
        self.errors.is_some()
    }

    /// The pair carried by pair number `q`.
    fn pair_number(&self, q: i64) -> ToothPair {
        let z1 = i64::from(self.teeth.pinion());
        let z2 = i64::from(self.teeth.wheel());
        ToothPair {
            pinion: q.rem_euclid(z1) as u32 + 1,
            wheel: q.rem_euclid(z2) as u32 + 1,
        }
    }

    /// The pair on line `line` (0-based) in mesh cycle `cycle` (from 0).
    pub fn pair_on_line(&self, cycle: u64, line: usize) -> ToothPair {
        let o = self.line_offsets.get(line).copied().unwrap_or(0);
        self.pair_number(cycle as i64 - o)
    }

    /// The pair nearest the pitch point in cycle `cycle` at mesh fraction
    /// `fraction` (0 to 1): the line of offset 0 up to half the cycle, the
    /// line of offset −1 after; with one line modelled, that line's pair.
    pub fn pitch_pair(&self, cycle: u64, fraction: f64) -> ToothPair {
        let line = if fraction > 0.5 {
            self.pitch_lines[1].or(self.pitch_lines[0])
        } else {
            self.pitch_lines[0].or(self.pitch_lines[1])
        };
        self.pair_on_line(cycle, line.unwrap_or(0))
    }

    /// The pair that follows `pair` into the mesh: the next tooth of each
    /// gear.
    #[inline]
    pub fn next_pair(&self, pair: ToothPair) -> ToothPair {
        let next = |t: u32, z: u32| if t >= z { 1 } else { t + 1 };
        ToothPair {
            pinion: next(pair.pinion, self.teeth.pinion()),
            wheel: next(pair.wheel, self.teeth.wheel()),
        }
    }

    /// The lines of offset 0 and of offset −1 (the pitch line in the first
    /// and second half of a cycle; either stands in for the other when
    /// only one is modelled).
    pub fn pitch_lines(&self) -> [usize; 2] {
        let [a, b] = self.pitch_lines;
        [a.or(b).unwrap_or(0), b.or(a).unwrap_or(0)]
    }

    /// The pitch deviation each line's pair adds to its interference in
    /// cycle `cycle` (m), into `out` (one per line); zeros without errors.
    pub fn line_errors_m(&self, cycle: u64, out: &mut [f64]) {
        for (j, o) in out.iter_mut().enumerate() {
            *o = match &self.errors {
                None => 0.0,
                Some(e) => {
                    let pair = self.pair_on_line(cycle, j);
                    e.pinion_pitch_m[pair.pinion as usize - 1]
                        + e.wheel_pitch_m[pair.wheel as usize - 1]
                }
            };
        }
    }

    /// The runout both shafts add to the pitch-point interference in cycle
    /// `cycle` at mesh fraction `fraction` (m); 0 without errors.
    pub fn runout_m(&self, cycle: u64, fraction: f64) -> f64 {
        self.pinion_runout_m(cycle, fraction) + self.wheel_runout_m(cycle, fraction)
    }

    /// The pinion's part of [`ToothMesh::runout_m`] (m).
    pub fn pinion_runout_m(&self, cycle: u64, fraction: f64) -> f64 {
        self.errors.as_ref().map_or(0.0, |e| {
            one_runout(self.teeth.pinion(), e.pinion_runout, cycle, fraction)
        })
    }

    /// The wheel's part of [`ToothMesh::runout_m`] (m).
    pub fn wheel_runout_m(&self, cycle: u64, fraction: f64) -> f64 {
        self.errors.as_ref().map_or(0.0, |e| {
            one_runout(self.teeth.wheel(), e.wheel_runout, cycle, fraction)
        })
    }

    /// Whether every error is zero (or the design has none): the march is
    /// then the errorless one, to the bit.
    pub fn errors_are_zero(&self) -> bool {
        self.errors.as_ref().is_none_or(|e| {
            e.pinion_runout.0 == 0.0
                && e.wheel_runout.0 == 0.0
                && e.pinion_pitch_m.iter().all(|&v| v == 0.0)
                && e.wheel_pitch_m.iter().all(|&v| v == 0.0)
        })
    }

    /// Whether the runout is zero at every instant.
    pub fn runout_is_zero(&self) -> bool {
        self.errors
            .as_ref()
            .is_none_or(|e| e.pinion_runout.0 == 0.0 && e.wheel_runout.0 == 0.0)
    }

    /// The pitch deviation a pair adds to the interference of its line:
    /// its pinion tooth's and its wheel tooth's cumulative deviations (m),
    /// 0 without errors.
    #[inline]
    pub fn pitch_deviation_m(&self, pair: ToothPair) -> f64 {
        self.errors.as_ref().map_or(0.0, |e| {
            e.pinion_pitch_m[pair.pinion as usize - 1] + e.wheel_pitch_m[pair.wheel as usize - 1]
        })
    }
}

/// One gear's runout (m): `e·sin(2π·(m mod Z + u)/Z + φ)` for a gear of
/// `z` teeth with amplitude and phase `(e, φ)`, in cycle `m` at fraction `u`.
fn one_runout(z: u32, (amplitude, phase): (f64, f64), cycle: u64, fraction: f64) -> f64 {
    let turns = ((cycle % u64::from(z)) as f64 + fraction) / f64::from(z);
    amplitude * (std::f64::consts::TAU * turns + phase).sin()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mesh(z1: i64, z2: i64, lines: usize) -> ToothMesh {
        let overrides: Vec<crate::config::Override> = [
            format!("pinion.teeth={z1}"),
            format!("wheel.teeth={z2}"),
            format!("mesh.contact_lines={lines}"),
        ]
        .iter()
        .map(|o| o.parse().expect("override"))
        .collect();
        let d = crate::config::parse(
            include_str!("../../../../configs/smith-helical.toml"),
            "smith-helical.toml",
            &overrides,
        )
        .expect("design");
        ToothMesh::new(&d, &ContactModel::new(d.mesh())).expect("teeth")
    }

    #[test]
    fn a_pair_moves_one_line_on_each_cycle_and_a_new_one_enters() {
        let t = mesh(7, 11, 4);
        // Offsets −2, −1, 0, 1: the pair of line 1 (index 0) in cycle 0 is
        // on line 2 in cycle 1, and so on until it leaves.
        let first = t.pair_on_line(0, 0);
        assert_eq!(t.pair_on_line(1, 1), first);
        assert_eq!(t.pair_on_line(2, 2), first);
        assert_eq!(t.pair_on_line(3, 3), first);
        // At the start the pair on the pitch line (offset 0) is 1 with 1.
        assert_eq!(
            t.pair_on_line(0, 2),
            ToothPair {
                pinion: 1,
                wheel: 1
            }
        );
        assert_eq!(
            t.pitch_pair(0, 0.3),
            ToothPair {
                pinion: 1,
                wheel: 1
            }
        );
        // The next pair to come through the pitch point is 2 with 2.
        assert_eq!(
            t.pitch_pair(0, 0.7),
            ToothPair {
                pinion: 2,
                wheel: 2
            }
        );
        assert_eq!(
            t.pitch_pair(1, 0.3),
            ToothPair {
                pinion: 2,
                wheel: 2
            }
        );
        // Every pinion tooth meets every wheel tooth once in lcm(7, 11) = 77
        // cycles.
        let mut met = std::collections::BTreeSet::new();
        for cycle in 0..77 {
            met.insert(t.pair_on_line(cycle, 2));
        }
        assert_eq!(met.len(), 77);
        assert_eq!(t.pair_on_line(77, 2), t.pair_on_line(0, 2));
        assert_eq!(t.teeth().hunting_meshes(), 77);
    }

    #[test]
    fn one_line_carries_every_pair_in_turn() {
        let t = mesh(5, 6, 1);
        for cycle in 0..12u64 {
            let p = t.pitch_pair(cycle, 0.9);
            assert_eq!(u64::from(p.pinion), cycle % 5 + 1);
            assert_eq!(u64::from(p.wheel), cycle % 6 + 1);
        }
    }
}
