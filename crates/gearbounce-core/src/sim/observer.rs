//! The interface through which outputs watch a run. The stepping code calls
//! an [`Observer`] at the start, at every instant and at the end; it knows
//! nothing of what the observer does with it (memory, CSV, rerun, MCAP).

use crate::config::Teeth;
use crate::model::{ContactForce, State, ToothPair};
use crate::sim::summary::RunSummary;

/// Error an observer may return; it stops the run.
pub type ObserverError = Box<dyn std::error::Error + Send + Sync + 'static>;

/// What is known about a run before its first step.
#[derive(Debug, Clone)]
pub struct RunInfo {
    /// Time step (s).
    pub time_step_s: f64,
    /// Integration steps that will be taken if the run completes.
    pub total_steps: u64,
    /// Time steps per mesh cycle (whole in book mode).
    pub steps_per_mesh: f64,
    /// Mesh frequency actually simulated (Hz).
    pub simulated_frequency_hz: f64,
    /// Slices across the face.
    pub slices: usize,
    /// Contact lines.
    pub contact_lines: usize,
    /// Normal backlash (m), when the design has back flanks.
    pub backlash_m: Option<f64>,
    /// The tooth counts, when the design numbers its teeth.
    pub teeth: Option<Teeth>,
    /// Whether the mesh frequency ramps (a run-up or coast-down).
    pub ramp: bool,
}

/// The system at one instant `t = index·dt`, every field evaluated there.
#[derive(Debug, Clone, Copy)]
pub struct Sample<'a> {
    /// Instant number `k` (0 is the initial state).
    pub index: u64,
    /// Simulation time `k·dt` (s).
    pub time_s: f64,
    /// Positions and velocities.
    pub state: &'a State,
    /// Drive-flank contact force and contact extent from this state.
    pub contact: ContactForce,
    /// Back-flank contact (all zeros in a design without backlash); the
    /// pair carries `contact.force_n − back_contact.force_n`.
    pub back_contact: ContactForce,
    /// Interference at the pitch point (m).
    pub pitch_interference_m: f64,
    /// Relative velocity at the mesh (m/s, positive closing).
    pub relative_velocity_m_per_s: f64,
    /// Force carried by the pinion bearings, `−sp·yp` (N).
    pub pinion_bearing_force_n: f64,
    /// Shift of the contact lines along the path of contact (m).
    pub mesh_shift_m: f64,
    /// Signed local interference of every slice (m, line-major: lines ×
    /// slices; negative is a gap), present when an observer asked for it.
    pub interference_m: Option<&'a [f64]>,
    /// Signed back-flank interference of every slice (m, the same layout;
    /// negative: the back flanks are apart), when an observer asked for the
    /// interference and the design has backlash.
    pub back_interference_m: Option<&'a [f64]>,
    /// The pair of teeth nearest the pitch point, when the design numbers
    /// its teeth.
    pub tooth_pair: Option<ToothPair>,
    /// The mesh frequency at this instant (Hz): the simulated one, or the
    /// ramp's.
    pub mesh_frequency_hz: f64,
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Termination {
    /// Every step was taken.
    Completed,
    /// Stopped on request (Ctrl-C) after this many steps.
    Interrupted {
        /// Steps taken before stopping.
        steps_taken: u64,
    },
    /// The state became non-finite or absurd at this step.
    Diverged {
        /// Step at which the state became unusable.
        step: u64,
    },
}

impl Termination {
    /// Short status word stored in recordings.
    pub fn as_str(&self) -> &'static str {
        match self {
            Termination::Completed => "complete",
            Termination::Interrupted { .. } => "interrupted",
            Termination::Diverged { .. } => "diverged",
        }
    }
}

/// Watches a run. Every method has a do-nothing default.
pub trait Observer {
    /// Whether [`Sample::interference_m`] should be filled (costs time).
    fn wants_interference(&self) -> bool {
        false
    }
    /// Whether the run's summary should carry, for a design whose teeth are
    /// numbered, each tooth's own largest load (the force of every line at
    /// every step) and the shaft orders (spectra and revolution averages, a
    /// transform of the whole settled stretch at the end).
    fn wants_tooth_analysis(&self) -> bool {
        false
    }
    /// Whether the run's summary should carry, for a run-up or coast-down,
    /// its order analysis (the signals of every instant resampled onto the
    /// mesh angle and transformed at the end).
    fn wants_order_analysis(&self) -> bool {
        false
    }
    /// Whether the run's summary should carry the contact pattern on the
    /// flank (every slice's load at every instant after settling, binned
    /// along the path of contact: see [`crate::sim::flank`]).
    fn wants_flank_pattern(&self) -> bool {
        false
    }
    /// Called once before the first sample.
    fn begin(&mut self, _info: &RunInfo) -> Result<(), ObserverError> {
        Ok(())
    }
    /// Called for every instant `k = 0..=N`.
    fn sample(&mut self, _sample: &Sample<'_>) -> Result<(), ObserverError> {
        Ok(())
    }
    /// Called once at the end, whatever the termination, before
    /// [`Observer::finish`]: an observer that writes on threads of its own
    /// hands them the end of the run here and returns without waiting, so
    /// that the observers of a run close their files side by side rather
    /// than one after another. `finish` then waits. By default nothing.
    fn end(
        &mut self,
        _termination: Termination,
        _summary: &RunSummary,
    ) -> Result<(), ObserverError> {
        Ok(())
    }
    /// Called once at the end, whatever the termination.
    fn finish(
        &mut self,
        _termination: Termination,
        _summary: &RunSummary,
    ) -> Result<(), ObserverError> {
        Ok(())
    }
}

/// Observes nothing (the fastest run, for sweeps).
#[derive(Debug, Default, Clone, Copy)]
pub struct NoObserver;

impl Observer for NoObserver {}

/// Passes every call on to several observers in order.
#[derive(Default)]
pub struct Fanout<'a> {
    /// The observers.
    pub observers: Vec<&'a mut dyn Observer>,
}

impl Observer for Fanout<'_> {
    fn wants_interference(&self) -> bool {
        self.observers.iter().any(|o| o.wants_interference())
    }
    fn wants_tooth_analysis(&self) -> bool {
        self.observers.iter().any(|o| o.wants_tooth_analysis())
    }
    fn wants_order_analysis(&self) -> bool {
        self.observers.iter().any(|o| o.wants_order_analysis())
    }
    fn wants_flank_pattern(&self) -> bool {
        self.observers.iter().any(|o| o.wants_flank_pattern())
    }
    fn begin(&mut self, info: &RunInfo) -> Result<(), ObserverError> {
        self.observers.iter_mut().try_for_each(|o| o.begin(info))
    }
    fn sample(&mut self, sample: &Sample<'_>) -> Result<(), ObserverError> {
        self.observers.iter_mut().try_for_each(|o| o.sample(sample))
    }
    fn end(&mut self, t: Termination, summary: &RunSummary) -> Result<(), ObserverError> {
        self.every(|o| o.end(t, summary))
    }
    fn finish(&mut self, t: Termination, summary: &RunSummary) -> Result<(), ObserverError> {
        // Every observer's writers are told first, then each is waited on.
        let ended = self.end(t, summary);
        let finished = self.every(|o| o.finish(t, summary));
        ended.and(finished)
    }
}

impl Fanout<'_> {
    /// Calls `f` on every observer even if one fails, so that files get
    /// closed; returns the first error.
    fn every(
        &mut self,
        mut f: impl FnMut(&mut dyn Observer) -> Result<(), ObserverError>,
    ) -> Result<(), ObserverError> {
        let mut first_err = None;
        for o in self.observers.iter_mut() {
            if let Err(e) = f(&mut **o) {
                first_err.get_or_insert(e);
            }
        }
        first_err.map_or(Ok(()), Err)
    }
}
