//! Time stepping: the book's semi-implicit Euler march of the gear pair
//! through the sliced contact model, with the mesh position advanced in
//! book or exact phase. Outputs watch through [`Observer`]; the stepping
//! code itself writes nothing anywhere.

pub mod observer;
pub(crate) mod spectrum;
pub(crate) mod summary;

pub use observer::{Fanout, NoObserver, Observer, ObserverError, RunInfo, Sample, Termination};
pub(crate) use summary::Summarizer;
pub use summary::{
    BackFlankEvent, BackFlankSummary, ContactEvent, ImpactRegime, RunSummary, MAX_SPECTRUM_SAMPLES,
};

use std::sync::atomic::{AtomicBool, Ordering};

use crate::config::Design;
#[cfg(target_arch = "x86_64")]
use crate::model::isa::Avx2;
use crate::model::isa::Isa;
use crate::model::{ContactForce, ContactModel, Pair, State};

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
}

impl ReliefTable {
    fn new(contact: &ContactModel, steps_per_mesh: f64) -> Option<ReliefTable> {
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
        Some(ReliefTable {
            relief_m,
            line_gap_m,
            back_line_gap_m,
            per_position,
            lines,
        })
    }

    /// The pattern at whole-step position `position` (1-based).
    #[inline]
    fn at(&self, position: f64) -> Pattern<'_> {
        let p = position as usize - 1;
        let lines = p * self.lines..(p + 1) * self.lines;
        Pattern {
            relief_m: &self.relief_m[p * self.per_position..(p + 1) * self.per_position],
            line_gap_m: &self.line_gap_m[lines.clone()],
            back_line_gap_m: self.back_line_gap_m.get(lines).unwrap_or(&[]),
        }
    }
}

impl Simulation {
    /// Prepares a checked design.
    pub fn new(design: &Design) -> Simulation {
        let contact = ContactModel::new(design.mesh());
        let steps_per_mesh = design.steps_per_mesh();
        Simulation {
            pair: Pair::new(design),
            relief_table: ReliefTable::new(&contact, steps_per_mesh),
            contact,
            steps_per_mesh,
            total_steps: design.total_steps(),
            time_step_s: design.run().time_step_s(),
            design: design.clone(),
        }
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
        let s = step as f64;
        let p = self.steps_per_mesh;
        let m = (s / p).ceil() - 1.0;
        s - m * p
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
    #[inline(always)]
    fn march<O: Observer + ?Sized>(
        &self,
        start: State,
        first_step: u64,
        observer: &mut O,
        stop: Option<&AtomicBool>,
    ) -> Result<RunOutcome, SimError> {
        let dt = self.time_step_s;
        let n_steps = self.total_steps;
        let info = self.info();
        let want_pattern = observer.wants_interference();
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
        let mut summarizer = Summarizer::new(
            dt,
            self.design.settle_steps(),
            self.pair.sp(),
            self.pair.mean_load_n(),
            info.simulated_frequency_hz,
            n_steps,
            &self.expected_response_hz(),
        );
        observer
            .begin(&info)
            .map_err(|cause| SimError::Observer { step: 0, cause })?;
        let mut state = start;
        let mut termination = Termination::Completed;
        let mut k: u64 = 0;
        let c = &self.contact;
        loop {
            // Instant k: the state after k steps; its force drives step k+1.
            let ccp = state.pitch_interference_m();
            let ccpv = state.relative_velocity_m_per_s();
            let position = self.mesh_position(first_step + k + 1);
            let shift = c.mesh_shift_m(position, self.steps_per_mesh);
            let step_pattern = match &self.relief_table {
                Some(t) => t.at(position),
                None => {
                    c.relief_pattern_lanes(shift, &mut relief_buf, &mut gap_buf);
                    if back.is_some() {
                        c.back_line_gaps(&relief_buf, &mut back_gap_buf);
                    }
                    Pattern {
                        relief_m: &relief_buf,
                        line_gap_m: &gap_buf,
                        back_line_gap_m: &back_gap_buf,
                    }
                }
            };
            let damping = c.damping_shift_m(ccpv);
            let mis = &c.misalignment_shift_m();
            let (relief, gap) = (step_pattern.relief_m, step_pattern.line_gap_m);
            let contact = if want_pattern {
                c.evaluate_lanes::<true>(ccp, damping, mis, relief, gap, &mut pattern)
            } else {
                c.evaluate_lanes::<false>(ccp, damping, mis, relief, gap, &mut [])
            };
            // The back flanks, only in a design with backlash.
            let (back_contact, force_n) = match back {
                None => (ContactForce::default(), contact.force_n),
                Some(b) => {
                    let (pitch, damping) = (-ccp - b, c.damping_shift_m(-ccpv));
                    let mis = &c.back_misalignment_shift_m();
                    let gap = step_pattern.back_line_gap_m;
                    let f = if want_pattern {
                        c.evaluate_lanes::<true>(
                            pitch,
                            damping,
                            mis,
                            relief,
                            gap,
                            &mut back_pattern,
                        )
                    } else {
                        c.evaluate_lanes::<false>(pitch, damping, mis, relief, gap, &mut [])
                    };
                    (f, contact.force_n - f.force_n)
                }
            };
            let is_last = k == n_steps || termination != Termination::Completed;
            summarizer.sample(
                k,
                contact.force_n,
                contact.slices_in_contact,
                contact.max_interference_m,
                ccpv,
                state.pinion_lateral_m,
                is_last,
            );
            if let Some(b) = back {
                summarizer.sample_back(
                    k,
                    b,
                    back_contact.force_n,
                    back_contact.slices_in_contact,
                    -ccpv,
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
        let summary = summarizer.finish(k);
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
