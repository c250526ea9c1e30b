//! Time stepping: the book's semi-implicit Euler march of the gear pair
//! through the sliced contact model, with the mesh position advanced in
//! book or exact phase. Outputs watch through [`Observer`]; the stepping
//! code itself writes nothing anywhere.

pub mod flank;
pub mod observer;
pub mod orders;
pub mod runup;
pub mod shaft;
pub(crate) mod spectrum;
pub(crate) mod summary;

pub use observer::{Fanout, NoObserver, Observer, ObserverError, RunInfo, Sample, Termination};
pub use summary::{
    bounce_bands, BackFlankEvent, BackFlankSummary, ContactEvent, ImpactRegime, PerTooth,
    RunSummary, RunupSummary, TeethSummary, ToothStats, BAND_GAP_MESHES, MAX_ORDER_SAMPLES,
    MAX_SPECTRUM_SAMPLES,
};
pub(crate) use summary::{Context, Summarizer};

use std::sync::atomic::{AtomicBool, Ordering};

use crate::config::Design;
#[cfg(target_arch = "x86_64")]
use crate::model::isa::Avx2;
use crate::model::isa::Isa;
use crate::model::{ContactForce, ContactModel, Pair, State, ToothMesh, ToothPair};

/// Largest displacement (m) before a state counts as diverged.
pub const DIVERGED_DISPLACEMENT_M: f64 = 1.0;
/// Largest velocity (m/s) before a state counts as diverged.
pub const DIVERGED_VELOCITY_M_PER_S: f64 = 1.0e3;

/// Why a run could not finish.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// The state became non-finite or absurd.
    #[error(
        "the run diverged at step {step} (t = {time_s:.6} s): the state became non-finite or absurd (displacement over {limit_m:.3e} m or velocity over {limit_m_per_s:.3e} m/s)"
    )]
    Diverged {
        /// Step at which the state became unusable.
        step: u64,
        /// Time of that step (s).
        time_s: f64,
        /// Time step used (s).
        time_step_s: f64,
        /// Largest displacement accepted (m).
        limit_m: f64,
        /// Largest velocity accepted (m/s).
        limit_m_per_s: f64,
        /// Figures gathered up to the failure.
        summary: Box<RunSummary>,
    },
    /// An observer failed (a file could not be written, for example).
    #[error("recording failed at step {step}: {cause}")]
    Observer {
        /// Step being recorded.
        step: u64,
        /// The observer's error.
        cause: ObserverError,
    },
}

/// What a run gives back.
#[derive(Debug, Clone)]
pub struct RunOutcome {
    /// How it ended.
    pub termination: Termination,
    /// State after the last step.
    pub final_state: State,
    /// Summary figures.
    pub summary: RunSummary,
}

/// A checked design made ready to step; its state is its own.
#[derive(Debug, Clone)]
pub struct Simulation {
    /// The design.
    design: Design,
    /// Dynamics of the pair.
    pair: Pair,
    /// Contact model.
    contact: ContactModel,
    /// Steps per mesh cycle.
    steps_per_mesh: f64,
    /// Steps in a full run.
    total_steps: u64,
    /// Time step (s).
    time_step_s: f64,
    /// Relief pattern per mesh position, when the steps per mesh are whole
    /// and the table is small (the relief does not depend on the state).
    relief_table: Option<ReliefTable>,
    /// How the mesh position advances: at a steady frequency, or ramped.
    clock: MeshClock,
    /// The numbered teeth and their errors, when the design counts teeth.
    teeth: Option<ToothMesh>,
    /// Both gears' runout tabulated per whole-step position, when the
    /// steps per mesh are whole.
    runout_table: Option<RunoutTable>,
    /// The mesh frequency simulated at the start (Hz).
    start_frequency_hz: f64,
}

/// How the mesh position advances with the steps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MeshClock {
    /// At a steady frequency: step `s` is at `s` steps of `P` per mesh.
    Steady,
    /// A linear ramp of the mesh frequency from `f0` (whose steps per mesh
    /// are `P`) by `alpha·f0` per step: step `s` is at `σ = s + α·s²/2`
    /// steps of `P` per mesh, the integral of the frequency; `α = 0` gives
    /// `σ = s` exactly, the steady clock.
    Ramp {
        /// Relative change of the frequency per step, `(f1 − f0)/(f0·N)`.
        alpha: f64,
    },
}

/// The line of the largest `pitch + offset − gap` (m; the first of
/// equals): the line whose deepest slice comes nearest to touching.
#[inline]
fn deepest(pitch_m: f64, offsets_m: &[f64], line_gap_m: &[f64]) -> usize {
    let mut best = (f64::NEG_INFINITY, 0);
    for (j, (&o, &g)) in offsets_m.iter().zip(line_gap_m).enumerate() {
        let m = pitch_m + o - g;
        if m > best.0 {
            best = (m, j);
        }
    }
    best.1
}

/// The pair on the line [`deepest`] finds, out of the march's loop: it is
/// wanted only where contact changes.
#[cold]
#[inline(never)]
fn deepest_pair(
    pitch_m: f64,
    offsets_m: &[f64],
    line_gap_m: &[f64],
    pairs: &[ToothPair],
) -> ToothPair {
    pairs[deepest(pitch_m, offsets_m, line_gap_m)]
}

/// Lines per mesh, at most.
const LINES: usize = crate::config::MAX_CONTACT_LINES as usize;

/// The numbered teeth through a march, moved on once per mesh cycle (out
/// of the loop of every step).
struct CycleTeeth {
    /// The mesh cycle the rest is for (`u64::MAX` before the first).
    cycle: u64,
    /// The pair on each contact line.
    line_pairs: [ToothPair; LINES],
    /// Each line's pair's pitch deviation (m), added to the drive flanks'
    /// interference.
    line_err_m: [f64; LINES],
    /// The same deviations taken from the back flanks' interference (m).
    back_line_err_m: [f64; LINES],
    /// The pairs on the pitch line in the first and second half of the
    /// cycle.
    pitch_pairs: [ToothPair; 2],
    /// The lines those pairs are on (from the first cycle entered).
    pitch_lines: [usize; 2],
    /// Both gears' runout at each whole-step position of the cycle (m),
    /// summed from each gear's table (empty without them).
    runout_row_m: Vec<f64>,
    /// Where the cycle's row starts in a hunting-period runout table.
    runout_at: usize,
}

impl CycleTeeth {
    /// Nothing yet, with room for `runout_positions` positions of runout.
    fn new(runout_positions: usize) -> CycleTeeth {
        let none = ToothPair {
            pinion: 0,
            wheel: 0,
        };
        CycleTeeth {
            cycle: u64::MAX,
            line_pairs: [none; LINES],
            line_err_m: [0.0; LINES],
            back_line_err_m: [0.0; LINES],
            pitch_pairs: [none; 2],
            pitch_lines: [0; 2],
            runout_row_m: vec![0.0; runout_positions],
            runout_at: 0,
        }
    }

    /// Moves on to mesh cycle `cycle` of the first `lines` lines of `t`,
    /// with the cycle's runout from `runout_table` when it is given: its
    /// place in a hunting period's table, or its row summed from each
    /// gear's.
    #[inline(never)]
    fn enter(
        &mut self,
        t: &ToothMesh,
        cycle: u64,
        lines: usize,
        runout_table: Option<&RunoutTable>,
    ) {
        let lines = lines.clamp(1, LINES);
        let next = self.cycle != u64::MAX && cycle == self.cycle + 1;
        if next {
            // The next cycle: every pair moves on a line and the next pair
            // enters on the first (a few values, moved one by one).
            for j in (1..lines).rev() {
                self.line_pairs[j] = self.line_pairs[j - 1];
                self.line_err_m[j] = self.line_err_m[j - 1];
            }
            self.line_pairs[0] = t.next_pair(self.line_pairs[0]);
            self.line_err_m[0] = t.pitch_deviation_m(self.line_pairs[0]);
        } else {
            t.line_errors_m(cycle, &mut self.line_err_m[..lines]);
            for (j, p) in self.line_pairs.iter_mut().enumerate().take(lines) {
                *p = t.pair_on_line(cycle, j);
            }
            self.pitch_lines = t.pitch_lines().map(|j| j.min(lines - 1));
        }
        for (b, e) in self
            .back_line_err_m
            .iter_mut()
            .zip(&self.line_err_m)
            .take(lines)
        {
            *b = -e;
        }
        let [first, second] = self.pitch_lines;
        self.pitch_pairs = [self.line_pairs[first], self.line_pairs[second]];
        if let Some(RunoutTable::Hunting { both_m, positions }) = runout_table {
            let per = *positions;
            let at = self.runout_at + per;
            self.runout_at = match (next, at < both_m.len()) {
                (true, true) => at,
                (true, false) => 0,
                (false, _) => (cycle % t.teeth().hunting_meshes().max(1)) as usize * per,
            };
        }
        if let Some(RunoutTable::PerGear { pinion, wheel }) = runout_table {
            let per = self.runout_row_m.len();
            let a = (cycle % u64::from(t.teeth().pinion())) as usize * per;
            let b = (cycle % u64::from(t.teeth().wheel())) as usize * per;
            if let (Some(p), Some(w)) = (pinion.get(a..a + per), wheel.get(b..b + per)) {
                for (r, (p, w)) in self.runout_row_m.iter_mut().zip(p.iter().zip(w)) {
                    *r = p + w;
                }
            }
        }
        self.cycle = cycle;
    }

    /// Both gears' runout at each whole-step position of the cycle entered
    /// last with `runout_table` (m): its row in place in a hunting
    /// period's table, or the row summed from each gear's; empty without a
    /// table.
    fn runout_row_m<'a>(&'a self, runout_table: Option<&'a RunoutTable>) -> &'a [f64] {
        match runout_table {
            None => &[],
            Some(RunoutTable::PerGear { .. }) => &self.runout_row_m,
            Some(RunoutTable::Hunting { both_m, positions }) => {
                let at = self.runout_at;
                both_m.get(at..at + positions).unwrap_or(&[])
            }
        }
    }
}

/// Largest runout table built per gear (entries).
const MAX_RUNOUT_TABLE: usize = 1 << 20;

/// Largest runout table built over a hunting period (entries), 4 MB; it is
/// built only for a run of at least that many steps, or fewer than
/// [`SMALL_HUNTING_TABLE`].
const MAX_HUNTING_TABLE: usize = 1 << 19;

/// A hunting-period table this small is built for any run.
const SMALL_HUNTING_TABLE: usize = 1 << 14;

/// Both gears' runout at every whole-step position (m), exactly as
/// [`ToothMesh::pinion_runout_m`] plus [`ToothMesh::wheel_runout_m`] give
/// it (the pinion's term first).
#[derive(Debug, Clone)]
enum RunoutTable {
    /// Both summed over a hunting period of lcm(Z1, Z2) meshes (`positions`
    /// per mesh): a cycle's row is read in place.
    Hunting {
        /// The sum per position, cycle by cycle (m).
        both_m: Vec<f64>,
        /// Whole-step positions per mesh.
        positions: usize,
    },
    /// Each gear over its own revolution (`Z·P` entries, the cycle taken
    /// modulo `Z`): a cycle's row is summed from the two as it enters.
    PerGear {
        /// The pinion's runout (m).
        pinion: Vec<f64>,
        /// The wheel's runout (m).
        wheel: Vec<f64>,
    },
}

/// Relief and line gaps tabulated for each whole-step mesh position.
#[derive(Debug, Clone)]
struct ReliefTable {
    /// Relief per position, lines × slices each (m).
    relief_m: Vec<f64>,
    /// Smallest relief − misalignment per position and line (m).
    line_gap_m: Vec<f64>,
    /// Smallest relief + misalignment per position and line (m): the back
    /// flanks' gaps (empty without backlash).
    back_line_gap_m: Vec<f64>,
    /// Each slice's clearance `relief − misalignment` per position, laid
    /// out as `relief_m` (m), for the march with tooth errors (empty
    /// without them).
    clearance_m: Vec<f64>,
    /// The back flanks' clearances, `relief + misalignment` (m; empty
    /// without backlash or without tooth errors).
    back_clearance_m: Vec<f64>,
    /// Values per position in `relief_m`.
    per_position: usize,
    /// Lines per position in `line_gap_m`.
    lines: usize,
}

/// Largest relief table built (entries), about 4 MB.
const MAX_RELIEF_TABLE: usize = 1 << 19;

/// The relief pattern and line gaps used by one step.
struct Pattern<'a> {
    relief_m: &'a [f64],
    line_gap_m: &'a [f64],
    back_line_gap_m: &'a [f64],
    /// The drive and back flanks' clearances (empty where not wanted).
    clearance_m: &'a [f64],
    back_clearance_m: &'a [f64],
}

impl ReliefTable {
    /// The table for each whole-step position, with the clearances too
    /// when `clearances` (a march with tooth errors).
    fn new(contact: &ContactModel, steps_per_mesh: f64, clearances: bool) -> Option<ReliefTable> {
        let per_position = contact.slices() * contact.lines();
        if steps_per_mesh.fract() != 0.0
            || steps_per_mesh * per_position as f64 > MAX_RELIEF_TABLE as f64
        {
            return None;
        }
        let positions = steps_per_mesh as usize;
        let lines = contact.lines();
        let mut relief_m = vec![0.0; positions * per_position];
        let mut line_gap_m = vec![0.0; positions * lines];
        let back = contact.backlash_m().is_some();
        let mut back_line_gap_m = vec![0.0; if back { positions * lines } else { 0 }];
        for p in 0..positions {
            let shift = contact.mesh_shift_m((p + 1) as f64, steps_per_mesh);
            let relief = &mut relief_m[p * per_position..(p + 1) * per_position];
            contact.relief_pattern(shift, relief, &mut line_gap_m[p * lines..(p + 1) * lines]);
            if back {
                contact.back_line_gaps(relief, &mut back_line_gap_m[p * lines..(p + 1) * lines]);
            }
        }
        let clearance = |back_flank: bool| {
            let mut c = vec![0.0; relief_m.len()];
            for (r, out) in relief_m
                .chunks_exact(per_position)
                .zip(c.chunks_exact_mut(per_position))
            {
                contact.clearance_pattern(r, back_flank, out);
            }
            c
        };
        let clearance_m = if clearances {
            clearance(false)
        } else {
            Vec::new()
        };
        let back_clearance_m = if clearances && back {
            clearance(true)
        } else {
            Vec::new()
        };
        Some(ReliefTable {
            relief_m,
            line_gap_m,
            back_line_gap_m,
            clearance_m,
            back_clearance_m,
            per_position,
            lines,
        })
    }

    /// The pattern at whole-step position `position` (1-based).
    #[inline]
    fn at(&self, position: f64) -> Pattern<'_> {
        self.at_index(position as usize - 1)
    }

    /// The pattern at position index `p` (0-based: position `p + 1`).
    #[inline]
    fn at_index(&self, p: usize) -> Pattern<'_> {
        let lines = p * self.lines..(p + 1) * self.lines;
        let values = p * self.per_position..(p + 1) * self.per_position;
        Pattern {
            relief_m: &self.relief_m[values.clone()],
            line_gap_m: &self.line_gap_m[lines.clone()],
            back_line_gap_m: self.back_line_gap_m.get(lines).unwrap_or(&[]),
            clearance_m: self.clearance_m.get(values.clone()).unwrap_or(&[]),
            back_clearance_m: self.back_clearance_m.get(values).unwrap_or(&[]),
        }
    }
}

/// Both gears' runout per whole-step position for a run of `steps` steps:
/// over a hunting period when that table is small enough (or the run long
/// enough), else each gear's over its revolution; `None` when there is no
/// runout, the steps per mesh are not whole or a gear's table would be too
/// large.
fn runout_table(teeth: &ToothMesh, steps_per_mesh: f64, steps: u64) -> Option<RunoutTable> {
    if teeth.runout_is_zero() || steps_per_mesh.fract() != 0.0 {
        return None;
    }
    let p = steps_per_mesh as usize;
    let t = teeth.teeth();
    let (z1, z2) = (t.pinion() as usize, t.wheel() as usize);
    if z1.max(z2).saturating_mul(p) > MAX_RUNOUT_TABLE {
        return None;
    }
    let fill = |z: usize, f: &dyn Fn(u64, f64) -> f64| -> Vec<f64> {
        (0..z * p)
            .map(|i| f((i / p) as u64, ((i % p) + 1) as f64 / steps_per_mesh))
            .collect()
    };
    let pinion = fill(z1, &|c, u| teeth.pinion_runout_m(c, u));
    let wheel = fill(z2, &|c, u| teeth.wheel_runout_m(c, u));
    let hunting = usize::try_from(t.hunting_meshes())
        .ok()
        .and_then(|h| h.checked_mul(p))
        .filter(|&n| {
            n <= MAX_HUNTING_TABLE
                && (n <= SMALL_HUNTING_TABLE || u64::try_from(n).is_ok_and(|n| n <= steps))
        });
    Some(match hunting {
        Some(n) => {
            // Cycle by cycle, each gear's row in turn (its revolution
            // repeating).
            let mut both_m = Vec::with_capacity(n);
            let (mut rows1, mut rows2) = (
                pinion.chunks_exact(p).cycle(),
                wheel.chunks_exact(p).cycle(),
            );
            while both_m.len() < n {
                let (Some(r1), Some(r2)) = (rows1.next(), rows2.next()) else {
                    break;
                };
                both_m.extend(r1.iter().zip(r2).map(|(a, b)| a + b));
            }
            RunoutTable::Hunting {
                both_m,
                positions: p,
            }
        }
        None => RunoutTable::PerGear { pinion, wheel },
    })
}

impl Simulation {
    /// Prepares a checked design.
    pub fn new(design: &Design) -> Simulation {
        let contact = ContactModel::new(design.mesh());
        let steps_per_mesh = design.steps_per_mesh();
        let teeth = ToothMesh::new(design, &contact);
        let runout_table = teeth
            .as_ref()
            .and_then(|t| runout_table(t, steps_per_mesh, design.total_steps()));
        let errors = teeth.as_ref().is_some_and(|t| !t.errors_are_zero());
        Simulation {
            pair: Pair::new(design),
            relief_table: ReliefTable::new(&contact, steps_per_mesh, errors),
            contact,
            steps_per_mesh,
            total_steps: design.total_steps(),
            time_step_s: design.run().time_step_s(),
            design: design.clone(),
            clock: MeshClock::Steady,
            teeth,
            runout_table,
            start_frequency_hz: design.simulated_frequency_hz(),
        }
    }

    /// The design's pair with its mesh frequency ramped linearly from the
    /// design's (its exact-phase steps per mesh) by `to_hz / from − 1`
    /// over `steps` steps: a run-up or a coast-down. The mesh position is
    /// the integral of the frequency, so a ramp to the same frequency steps
    /// exactly as [`Simulation::new`] of the design in exact phase. The
    /// caller checks the frequencies and the length (the `runup` command's
    /// plan); a ramp needs an exact-phase design.
    pub fn ramp(design: &Design, to_hz: f64, steps: u64) -> Simulation {
        let from_hz = design.simulated_frequency_hz();
        let alpha = (to_hz - from_hz) / (from_hz * steps.max(1) as f64);
        Simulation {
            total_steps: steps,
            clock: MeshClock::Ramp { alpha },
            ..Simulation::new(design)
        }
    }

    /// How this simulation's mesh position advances.
    pub fn clock(&self) -> MeshClock {
        self.clock
    }

    /// The numbered teeth and their errors, when the design counts teeth.
    pub fn teeth(&self) -> Option<&ToothMesh> {
        self.teeth.as_ref()
    }

    /// The mesh frequency at instant `index` (Hz): steady, or on the ramp.
    #[inline]
    pub fn mesh_frequency_at_hz(&self, index: u64) -> f64 {
        let f0 = self.start_frequency_hz;
        match self.clock {
            MeshClock::Steady => f0,
            MeshClock::Ramp { alpha } => f0 * (1.0 + alpha * index as f64),
        }
    }

    /// Steps of the clock at step `step`: `s` steady, `σ = s + α·s²/2` on a
    /// ramp (in steps of the starting frequency).
    #[inline]
    fn clock_steps(&self, step: u64) -> f64 {
        let s = step as f64;
        match self.clock {
            MeshClock::Steady => s,
            MeshClock::Ramp { alpha } => s + 0.5 * alpha * s * s,
        }
    }

    /// The mesh cycle (from 0) and the progress through it (in steps, in
    /// `(0, P]`) used by integration step `step` (1-based).
    #[inline]
    pub fn mesh_cycle_and_position(&self, step: u64) -> (u64, f64) {
        let s = self.clock_steps(step);
        let p = self.steps_per_mesh;
        let m = (s / p).ceil() - 1.0;
        (m.max(0.0) as u64, s - m * p)
    }

    /// The same simulation ending after `steps` integration steps, when
    /// that is fewer than a whole run and more than the settling time (to
    /// look at the start-up, or to end a recording at a chosen instant);
    /// `None` otherwise.
    pub fn stopping_after(&self, steps: u64) -> Option<Simulation> {
        (steps >= self.design.settle_steps() && steps <= self.total_steps).then(|| Simulation {
            total_steps: steps,
            ..self.clone()
        })
    }

    /// The design being simulated.
    pub fn design(&self) -> &Design {
        &self.design
    }

    /// The pair's masses, stiffnesses and damping.
    pub fn pair(&self) -> &Pair {
        &self.pair
    }

    /// The sliced contact model.
    pub fn contact(&self) -> &ContactModel {
        &self.contact
    }

    /// Time steps per mesh cycle (whole in book phase).
    pub fn steps_per_mesh(&self) -> f64 {
        self.steps_per_mesh
    }

    /// Integration steps of a full run.
    pub fn total_steps(&self) -> u64 {
        self.total_steps
    }

    /// Time step (s).
    pub fn time_step_s(&self) -> f64 {
        self.time_step_s
    }

    /// Progress through the mesh cycle used by integration step `step`
    /// (1-based), in steps: a value in `(0, P]`. In book mode this is the
    /// program's `k = 1..kk`.
    #[inline]
    pub fn mesh_position(&self, step: u64) -> f64 {
        self.mesh_cycle_and_position(step).1
    }

    /// Shift of the contact lines along the path of contact at the start of
    /// step `step` (1-based) (m).
    #[inline]
    pub fn mesh_shift_m(&self, step: u64) -> f64 {
        self.contact
            .mesh_shift_m(self.mesh_position(step), self.steps_per_mesh)
    }

    /// Frequencies (Hz) where the pinion's response should be strongest,
    /// likeliest first: the simulated mesh frequency and its second
    /// harmonic, the natural frequencies of each shaft and support with the
    /// teeth apart (where start-up transients and bouncing ring), and the
    /// third and fourth harmonics.
    pub fn expected_response_hz(&self) -> Vec<f64> {
        let mesh_hz = self.design.simulated_frequency_hz();
        let mut hz = vec![mesh_hz, 2.0 * mesh_hz];
        hz.extend(self.pair.separated_natural_frequencies_hz());
        hz.extend([3.0 * mesh_hz, 4.0 * mesh_hz]);
        hz
    }

    /// What observers are told before the run.
    pub fn info(&self) -> RunInfo {
        RunInfo {
            time_step_s: self.time_step_s,
            total_steps: self.total_steps,
            steps_per_mesh: self.steps_per_mesh,
            simulated_frequency_hz: self.design.simulated_frequency_hz(),
            slices: self.contact.slices(),
            contact_lines: self.contact.lines(),
            backlash_m: self.contact.backlash_m(),
            teeth: self.design.teeth(),
            ramp: matches!(self.clock, MeshClock::Ramp { .. }),
        }
    }

    /// Runs from the book's static start.
    pub fn run<O: Observer + ?Sized>(
        &self,
        observer: &mut O,
        stop: Option<&AtomicBool>,
    ) -> Result<RunOutcome, SimError> {
        self.run_from(self.pair.static_start(), 0, observer, stop)
    }

    /// Runs from a given state (the settled state of an earlier run, for
    /// continuation sweeps). `first_step` is the number of steps already
    /// taken before `start` (the mesh position and time carry on from
    /// there; 0 for a fresh run). `stop`, when set, ends the run early; the
    /// observers are still finished.
    pub fn run_from<O: Observer + ?Sized>(
        &self,
        start: State,
        first_step: u64,
        observer: &mut O,
        stop: Option<&AtomicBool>,
    ) -> Result<RunOutcome, SimError> {
        match Isa::detect() {
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2(proof) => self.run_from_avx2(proof, start, first_step, observer, stop),
            Isa::Portable => self.march(start, first_step, observer, stop),
        }
    }

    /// [`Simulation::run_from`] with the whole step compiled for AVX2, so
    /// that the contact evaluation is inlined into the loop and the state
    /// stays in registers (the same operations, no fused multiply-adds: the
    /// same bits). `proof` shows the CPU has AVX2.
    #[cfg(target_arch = "x86_64")]
    fn run_from_avx2<O: Observer + ?Sized>(
        &self,
        proof: Avx2,
        start: State,
        first_step: u64,
        observer: &mut O,
        stop: Option<&AtomicBool>,
    ) -> Result<RunOutcome, SimError> {
        #[target_feature(enable = "avx2")]
        fn compiled<O: Observer + ?Sized>(
            sim: &Simulation,
            start: State,
            first_step: u64,
            observer: &mut O,
            stop: Option<&AtomicBool>,
        ) -> Result<RunOutcome, SimError> {
            sim.march(start, first_step, observer, stop)
        }
        let _ = proof;
        // SAFETY: `proof` is an `Avx2` token, which only `Isa::detect`
        // makes, after checking that the CPU supports AVX2.
        unsafe { compiled(self, start, first_step, observer, stop) }
    }

    /// The time march, always inlined into its caller: the portable build
    /// in [`Simulation::run_from`], the AVX2 build in the wrapper above.
    /// One loop is compiled for each of: teeth numbered or not, with tooth
    /// errors or without, steady clock or ramp, so that the book's case
    /// carries none of the others' branches (the same operations in each:
    /// the same bits). What happens once per mesh cycle or at a change of
    /// contact is kept out of the loop ([`CycleTeeth::enter`],
    /// [`deepest_pair`]).
    #[inline(always)]
    fn march<O: Observer + ?Sized>(
        &self,
        start: State,
        first_step: u64,
        observer: &mut O,
        stop: Option<&AtomicBool>,
    ) -> Result<RunOutcome, SimError> {
        let ramp = matches!(self.clock, MeshClock::Ramp { .. });
        let (s, f) = (start, first_step);
        // Errors that are all zero march as none: the same bits.
        let errors = |t: &ToothMesh| !t.errors_are_zero();
        match (self.teeth.as_ref().map(errors), ramp) {
            (None, false) => self.march_with::<false, false, false, O>(s, f, observer, stop),
            (Some(false), false) => self.march_with::<true, false, false, O>(s, f, observer, stop),
            (Some(true), false) => self.march_with::<true, true, false, O>(s, f, observer, stop),
            (None, true) => self.march_with::<false, false, true, O>(s, f, observer, stop),
            (Some(false), true) => self.march_with::<true, false, true, O>(s, f, observer, stop),
            (Some(true), true) => self.march_with::<true, true, true, O>(s, f, observer, stop),
        }
    }

    /// [`Simulation::march`] for a design with numbered teeth (`TEETH`) or
    /// without, with tooth errors (`ERRORS`, only with `TEETH`) or without,
    /// on a ramp (`RAMP`) or a steady clock.
    #[inline(always)]
    fn march_with<const TEETH: bool, const ERRORS: bool, const RAMP: bool, O: Observer + ?Sized>(
        &self,
        start: State,
        first_step: u64,
        observer: &mut O,
        stop: Option<&AtomicBool>,
    ) -> Result<RunOutcome, SimError> {
        let dt = self.time_step_s;
        let n_steps = self.total_steps;
        let info = self.info();
        // The flank pattern is built from every slice's interference.
        let mut flank = observer
            .wants_flank_pattern()
            .then(|| flank::FlankBuilder::new(&self.contact));
        let want_pattern = observer.wants_interference() || flank.is_some();
        let values = info.slices * info.contact_lines;
        let back = self.contact.backlash_m();
        let mut pattern = vec![0.0; if want_pattern { values } else { 0 }];
        let mut back_pattern = vec![
            0.0;
            if want_pattern && back.is_some() {
                values
            } else {
                0
            }
        ];
        let mut relief_buf = vec![0.0; values];
        let mut gap_buf = vec![0.0; info.contact_lines];
        let mut back_gap_buf = vec![
            0.0;
            if back.is_some() {
                info.contact_lines
            } else {
                0
            }
        ];
        // With tooth errors the evaluation reads each slice's clearance.
        let errors_on = TEETH && ERRORS;
        let mut clearance_buf = vec![0.0; if errors_on { values } else { 0 }];
        let mut back_clearance_buf = vec![
            0.0;
            if errors_on && back.is_some() {
                values
            } else {
                0
            }
        ];
        let mut summarizer = Summarizer::new(
            dt,
            self.design.settle_steps(),
            self.pair.sp(),
            self.pair.mean_load_n(),
            info.simulated_frequency_hz,
            n_steps,
            &self.expected_response_hz(),
        );
        let ramp = RAMP;
        if let MeshClock::Ramp { .. } = self.clock {
            let seconds = n_steps as f64 * dt;
            // The order analysis, when wanted: windows of whole pinion
            // revolutions with the teeth numbered, the natural frequencies
            // to draw across it (none when the linear analysis fails).
            let analysis = observer.wants_order_analysis().then(|| {
                (
                    orders::window_meshes(self.design.teeth().map(|t| t.pinion())),
                    crate::linear::campbell_lines(&self.design).unwrap_or_default(),
                )
            });
            summarizer.ramp(
                self.start_frequency_hz,
                self.mesh_frequency_at_hz(n_steps),
                seconds,
                analysis,
            );
        }
        // The shaft orders of a steady run (a ramp's are its order map).
        if let Some(t) = &self.teeth {
            summarizer.count_teeth(t.teeth());
            if !ramp && observer.wants_tooth_analysis() {
                summarizer.keep_force_for_shaft_orders(t.teeth(), self.steps_per_mesh);
            }
        }
        observer
            .begin(&info)
            .map_err(|cause| SimError::Observer { step: 0, cause })?;
        let mut state = start;
        let mut termination = Termination::Completed;
        let mut k: u64 = 0;
        let c = &self.contact;
        let lines = info.contact_lines;
        let teeth = if TEETH { self.teeth.as_ref() } else { None };
        // With numbered teeth the evaluation adds each line's pitch error
        // (zeros without errors: the same bits) and gives each line's force.
        let teeth_on = teeth.is_some();
        let runout_on = errors_on && teeth.is_some_and(|t| !t.runout_is_zero());
        // Each line's force, for each tooth's largest load, when asked.
        let line_loads = teeth_on && observer.wants_tooth_analysis();
        let mut line_force = [0.0f64; crate::config::MAX_CONTACT_LINES as usize];

        // Each line's largest force in the cycle so far, after settling:
        // handed to its pair of teeth when the cycle ends.
        let mut line_peak = [0.0f64; crate::config::MAX_CONTACT_LINES as usize];
        let settle = self.design.settle_steps();
        let p_steps = self.steps_per_mesh;
        // A steady run, not a run-up: one mesh frequency throughout.
        let steady = !ramp;
        // The numbered pairs on the lines, their pitch errors and both
        // gears' runout through the cycle, moved on once per cycle.
        let per_gear = matches!(self.runout_table, Some(RunoutTable::PerGear { .. }));
        let runout_positions = if runout_on && per_gear {
            p_steps.max(1.0) as usize
        } else {
            0
        };
        let mut track = CycleTeeth::new(runout_positions);
        // The cycle's row of a tabulated runout, on a steady clock (empty
        // otherwise: the runout is then worked out each step).
        let runout_table = self.runout_table.as_ref().filter(|_| runout_on && steady);
        let mut runout_row_m: &[f64] = &[];
        let half_cycle = 0.5 * p_steps;
        let f0 = self.start_frequency_hz;
        // The index of the position in its cycle, on a steady clock.
        let (mut index_cycle, mut position_index) = (u64::MAX, 0usize);
        loop {
            // Instant k: the state after k steps; its force drives step k+1.
            let ccp = state.pitch_interference_m();
            let ccpv = state.relative_velocity_m_per_s();
            let (cycle, position) = self.mesh_cycle_and_position(first_step + k + 1);
            let shift = c.mesh_shift_m(position, p_steps);
            // On a steady clock of whole steps per mesh the position counts
            // up by one a step within a cycle: its index is kept, not
            // converted from the position each step.
            // A new cycle moves the numbered pairs on (with their pitch
            // errors and both shafts' runout through the cycle).
            if cycle != index_cycle {
                index_cycle = cycle;
                position_index = (position as usize).saturating_sub(1);
                if let Some(t) = teeth {
                    if line_loads && track.cycle != u64::MAX {
                        summarizer.tooth_peaks(&track.line_pairs[..lines], &line_peak[..lines]);
                        line_peak = [0.0; crate::config::MAX_CONTACT_LINES as usize];
                    }
                    track.enter(t, cycle, lines, runout_table);
                    runout_row_m = track.runout_row_m(runout_table);
                }
            } else {
                position_index += 1;
            }
            let step_pattern = match &self.relief_table {
                Some(t) if steady => t.at_index(position_index),
                Some(t) if position.fract() == 0.0 => t.at(position),
                _ => {
                    c.relief_pattern_lanes(shift, &mut relief_buf, &mut gap_buf);
                    if back.is_some() {
                        c.back_line_gaps(&relief_buf, &mut back_gap_buf);
                    }
                    if errors_on {
                        c.clearance_pattern(&relief_buf, false, &mut clearance_buf);
                        if back.is_some() {
                            c.clearance_pattern(&relief_buf, true, &mut back_clearance_buf);
                        }
                    }
                    Pattern {
                        relief_m: &relief_buf,
                        line_gap_m: &gap_buf,
                        back_line_gap_m: &back_gap_buf,
                        clearance_m: &clearance_buf,
                        back_clearance_m: &back_clearance_buf,
                    }
                }
            };
            // Both shafts' runout: from the cycle's row when it is
            // tabulated (one test a step), else worked out; the same sum.
            let pitch = if errors_on {
                match (runout_row_m.get(position_index), teeth) {
                    (Some(&runout_m), _) => ccp + runout_m,
                    (None, Some(t)) if runout_on => ccp + t.runout_m(cycle, position / p_steps),
                    _ => ccp,
                }
            } else {
                ccp
            };
            let damping = c.damping_shift_m(ccpv);
            let mis = &c.misalignment_shift_m();
            let (relief, gap) = (step_pattern.relief_m, step_pattern.line_gap_m);
            let clear = step_pattern.clearance_m;
            let offsets = &track.line_err_m[..lines];
            let lf = &mut line_force[..lines];
            // Without errors the offsets are zeros (the book's bits); with
            // them the evaluation takes each slice's clearance.
            let contact = match (want_pattern, errors_on, line_loads) {
                (true, false, false) => {
                    c.evaluate_lanes::<true>(pitch, damping, mis, relief, gap, &mut pattern)
                }
                (false, false, false) => {
                    c.evaluate_lanes::<false>(pitch, damping, mis, relief, gap, &mut [])
                }
                (true, true, false) => c.evaluate_lanes_with::<true, true, false, true>(
                    pitch,
                    damping,
                    mis,
                    clear,
                    gap,
                    offsets,
                    &mut [],
                    &mut pattern,
                ),
                (false, true, false) => c.evaluate_lanes_with::<false, true, false, true>(
                    pitch,
                    damping,
                    mis,
                    clear,
                    gap,
                    offsets,
                    &mut [],
                    &mut [],
                ),
                (true, false, true) => c.evaluate_lanes_with::<true, true, true, false>(
                    pitch,
                    damping,
                    mis,
                    relief,
                    gap,
                    offsets,
                    lf,
                    &mut pattern,
                ),
                (false, false, true) => c.evaluate_lanes_with::<false, true, true, false>(
                    pitch,
                    damping,
                    mis,
                    relief,
                    gap,
                    offsets,
                    lf,
                    &mut [],
                ),
                (true, true, true) => c.evaluate_lanes_with::<true, true, true, true>(
                    pitch,
                    damping,
                    mis,
                    clear,
                    gap,
                    offsets,
                    lf,
                    &mut pattern,
                ),
                (false, true, true) => c.evaluate_lanes_with::<false, true, true, true>(
                    pitch,
                    damping,
                    mis,
                    clear,
                    gap,
                    offsets,
                    lf,
                    &mut [],
                ),
            };
            // The back flanks, only in a design with backlash.
            let back_offsets = &track.back_line_err_m[..lines];
            let back_pitch = back.map(|b| -pitch - b);
            let (back_contact, force_n) = match back_pitch {
                None => (ContactForce::default(), contact.force_n),
                Some(bp) => {
                    let damping = c.damping_shift_m(-ccpv);
                    let mis = &c.back_misalignment_shift_m();
                    let gap = step_pattern.back_line_gap_m;
                    let f = match (want_pattern, errors_on) {
                        (true, false) => c.evaluate_lanes::<true>(
                            bp,
                            damping,
                            mis,
                            relief,
                            gap,
                            &mut back_pattern,
                        ),
                        (false, false) => {
                            c.evaluate_lanes::<false>(bp, damping, mis, relief, gap, &mut [])
                        }
                        (true, true) => c.evaluate_lanes_with::<true, true, false, true>(
                            bp,
                            damping,
                            mis,
                            step_pattern.back_clearance_m,
                            gap,
                            back_offsets,
                            &mut [],
                            &mut back_pattern,
                        ),
                        (false, true) => c.evaluate_lanes_with::<false, true, false, true>(
                            bp,
                            damping,
                            mis,
                            step_pattern.back_clearance_m,
                            gap,
                            back_offsets,
                            &mut [],
                            &mut [],
                        ),
                    };
                    (f, contact.force_n - f.force_n)
                }
            };
            // The numbered pair on the pitch line.
            let mut tooth_pair = None;
            if teeth_on {
                tooth_pair = Some(track.pitch_pairs[usize::from(position > half_cycle)]);
            }
            let mesh_frequency_hz = if ramp {
                self.mesh_frequency_at_hz(first_step + k)
            } else {
                f0
            };
            let is_last = k == n_steps || termination != Termination::Completed;
            let changed = summarizer.sample(
                k,
                contact.force_n,
                contact.slices_in_contact,
                contact.max_interference_m,
                ccpv,
                state.pinion_lateral_m,
                is_last,
                Context {
                    mesh_frequency_hz: ramp.then_some(mesh_frequency_hz),
                    mesh_cycles: ramp.then(|| self.clock_steps(first_step + k) / p_steps),
                },
            );
            // The numbered pair that lost or made contact: the line of
            // the largest `pitch + error − gap`, its deepest slice (where
            // its relief less the misalignment, its gap, is least) the
            // nearest to touching or touching deepest.
            if teeth_on && changed {
                summarizer.name_change(deepest_pair(pitch, offsets, gap, &track.line_pairs));
            }
            if ramp {
                summarizer.sample_ramp(
                    (first_step + k) as f64 * dt,
                    self.pair.pinion_bearing_force_n(&state),
                    ccp,
                );
            }
            if line_loads && k >= settle {
                for (p, &f) in line_peak.iter_mut().zip(&line_force[..lines]) {
                    if f > *p {
                        *p = f;
                    }
                }
                if is_last {
                    summarizer.tooth_peaks(&track.line_pairs[..lines], &line_peak[..lines]);
                }
            }
            if let (Some(b), Some(bp)) = (back, back_pitch) {
                let changed = summarizer.sample_back(
                    k,
                    b,
                    back_contact.force_n,
                    back_contact.slices_in_contact,
                    -ccpv,
                    Context {
                        mesh_frequency_hz: ramp.then_some(mesh_frequency_hz),
                        mesh_cycles: None,
                    },
                );
                if teeth_on && changed {
                    let gap = step_pattern.back_line_gap_m;
                    summarizer.name_back_change(deepest_pair(
                        bp,
                        back_offsets,
                        gap,
                        &track.line_pairs,
                    ));
                }
            }
            // The window of the peak force: the forces that drive the
            // steps after settling.
            if let (Some(f), true) = (flank.as_mut(), k + 1 >= settle && !is_last) {
                f.add(
                    shift,
                    &pattern,
                    back.is_some().then_some(back_pattern.as_slice()),
                    ccpv,
                    contact.force_n,
                );
            }
            let sample = Sample {
                index: k,
                time_s: (first_step + k) as f64 * dt,
                state: &state,
                contact,
                back_contact,
                pitch_interference_m: ccp,
                relative_velocity_m_per_s: ccpv,
                pinion_bearing_force_n: self.pair.pinion_bearing_force_n(&state),
                mesh_shift_m: shift,
                interference_m: if want_pattern { Some(&pattern) } else { None },
                back_interference_m: if want_pattern && back.is_some() {
                    Some(&back_pattern)
                } else {
                    None
                },
                tooth_pair,
                mesh_frequency_hz,
            };
            if let Err(cause) = observer.sample(&sample) {
                return Err(SimError::Observer { step: k, cause });
            }
            if is_last {
                break;
            }
            self.pair.step(&mut state, force_n, dt);
            k += 1;
            if !state.is_sane(DIVERGED_DISPLACEMENT_M, DIVERGED_VELOCITY_M_PER_S) {
                let summary = summarizer.finish(k - 1);
                let _ = observer.finish(Termination::Diverged { step: k }, &summary);
                return Err(SimError::Diverged {
                    step: k,
                    time_s: (first_step + k) as f64 * dt,
                    time_step_s: dt,
                    limit_m: DIVERGED_DISPLACEMENT_M,
                    limit_m_per_s: DIVERGED_VELOCITY_M_PER_S,
                    summary: Box::new(summary),
                });
            }
            if k % 1024 == 0 && stop.is_some_and(|s| s.load(Ordering::Relaxed)) {
                termination = Termination::Interrupted { steps_taken: k };
            }
        }
        let mut summary = summarizer.finish(k);
        summary.flank_pattern = flank.map(|f| Box::new(f.finish()));
        observer
            .finish(termination, &summary)
            .map_err(|cause| SimError::Observer { step: k, cause })?;
        Ok(RunOutcome {
            termination,
            final_state: state,
            summary,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each step's runout as the march reads it from `table`, entering
    /// the cycles in `cycles` in turn, for each whole-step position.
    fn runout_read(t: &ToothMesh, table: &RunoutTable, p: usize, cycles: &[u64]) -> Vec<f64> {
        let per_gear = matches!(table, RunoutTable::PerGear { .. });
        let mut track = CycleTeeth::new(if per_gear { p } else { 0 });
        let mut out = Vec::new();
        for &cycle in cycles {
            track.enter(t, cycle, 4, Some(table));
            let row = track.runout_row_m(Some(table));
            assert_eq!(row.len(), p, "cycle {cycle}: a row of every position");
            out.extend_from_slice(row);
        }
        out
    }

    #[test]
    fn both_runout_tables_give_the_runout_of_every_step_to_the_bit() {
        let overrides: Vec<crate::config::Override> = [
            "pinion.teeth=37",
            "wheel.teeth=59",
            "run.phase=exact",
            "errors.pinion_runout_m=10e-6",
            "errors.wheel_runout_m=12e-6",
            "errors.wheel_runout_phase_rad=1",
        ]
        .iter()
        .map(|o| o.parse().expect("override"))
        .collect();
        let design = crate::config::parse(
            include_str!("../../../../configs/smith-helical.toml"),
            "smith-helical.toml",
            &overrides,
        )
        .expect("design");
        let t = ToothMesh::new(&design, &ContactModel::new(design.mesh())).expect("teeth");
        let steps_per_mesh = design.steps_per_mesh();
        let p = steps_per_mesh as usize;
        // A long run tabulates the hunting period; a short one each gear.
        let long = runout_table(&t, steps_per_mesh, u64::MAX).expect("table");
        let short = runout_table(&t, steps_per_mesh, 0).expect("table");
        assert!(matches!(long, RunoutTable::Hunting { .. }));
        assert!(matches!(short, RunoutTable::PerGear { .. }));
        // Cycle after cycle past the end of a hunting period (2183 meshes),
        // then jumps forward and back.
        let mut cycles: Vec<u64> = (0..2300).collect();
        cycles.extend([5000, 5001, 5002, 17, 18, 4365, 4366, 4367]);
        let want: Vec<u64> = cycles
            .iter()
            .flat_map(|&c| (1..=p).map(move |k| (c, k as f64 / steps_per_mesh)))
            .map(|(c, u)| t.runout_m(c, u).to_bits())
            .collect();
        for table in [&long, &short] {
            let got: Vec<u64> = runout_read(&t, table, p, &cycles)
                .iter()
                .map(|r| r.to_bits())
                .collect();
            assert_eq!(got.len(), want.len());
            assert!(got == want, "a runout differs from the gears' sum");
        }
    }
}
