//! Sweeps over mesh frequency and load: the book's sweep (each point from the
//! static start, fixed meshes), and exact sweeps that continue each point
//! from the settled state of the one before (up, down or both, revealing jump
//! hysteresis), with settling judged rather than assumed.
//!
//! Settling rule (exact phase): a point runs `run.meshes` meshes, then
//! blocks of the same length from where it stopped, until the peak contact
//! force and the peak-to-peak bearing force of two successive blocks agree
//! within [`SETTLE_TOLERANCE`] (relative to the mean load and to the larger
//! of the two bearing figures) or [`MAX_BLOCKS`] blocks have run; the figures
//! reported are those of the last block, and `settled` says whether the rule
//! was met. Book phase runs exactly `run.meshes` meshes per point, as printed.
//!
//! From the static start, points that simulate the same thing (the same
//! load and simulated frequency, whatever the direction; in book phase every
//! frequency with the same whole steps per mesh) are run once and reported at
//! each requested frequency.
//!
//! Every point's design is checked ([`Design::with`]) and the work bounded
//! ([`work`]) before any point runs. A plan is made only by
//! [`SweepPlan::new`], which checks it:
//!
//! ```compile_fail
//! use gearbounce_core::sweep::{Direction, Start, SweepPlan};
//! let plan = SweepPlan {
//!     frequencies_hz: vec![0.0],
//!     loads_n: vec![3000.0],
//!     directions: vec![Direction::Up],
//!     start: Start::Static,
//! };
//! ```
//!
//! ```
//! use gearbounce_core::sweep::{Direction, PlanError, Start, SweepPlan};
//! let refused = SweepPlan::new(vec![0.0], vec![3000.0], vec![Direction::Up], Start::Static);
//! assert_eq!(refused, Err(PlanError::Frequency { value: 0.0 }));
//! ```
//!
//! A stop request (SIGINT, SIGTERM) ends the running points at their next
//! check and keeps every point already computed
//! ([`SweepOutcome::interrupted`]).

use std::sync::atomic::{AtomicBool, Ordering};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::config::{ConfigError, Design, Phase, Work};
use crate::model::State;
use crate::schema::TraceRow;
use crate::sim::{
    ImpactRegime, NoObserver, Observer, ObserverError, RunInfo, RunSummary, Sample, SimError,
    Simulation, Termination,
};

/// Relative agreement of successive blocks that counts as settled.
pub const SETTLE_TOLERANCE: f64 = 0.01;
/// Most blocks of `run.meshes` meshes run for one point.
pub const MAX_BLOCKS: u32 = 10;

/// Direction of a continuation sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, PartialOrd, Ord)]
#[serde(rename_all = "lowercase")]
pub enum Direction {
    /// Rising frequency.
    Up,
    /// Falling frequency.
    Down,
}

impl Direction {
    /// Name used in files.
    pub fn as_str(self) -> &'static str {
        match self {
            Direction::Up => "up",
            Direction::Down => "down",
        }
    }
}

/// Where each point starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Start {
    /// From the book's static position, every point.
    Static,
    /// From the settled state of the point before (a run-up or run-down).
    Previous,
}

/// What to sweep: checked when made ([`SweepPlan::new`]), so that a plan
/// always has points, every frequency and load is finite and positive, and
/// both lists rise without repeats.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepPlan {
    frequencies_hz: Vec<f64>,
    loads_n: Vec<f64>,
    directions: Vec<Direction>,
    start: Start,
}

/// Most frequencies in one sweep.
pub const MAX_FREQUENCIES: usize = 100_000;
/// Most loads in one sweep.
pub const MAX_LOADS: usize = 1_000;
/// Most points in one sweep (frequencies × loads × directions).
pub const MAX_POINTS: usize = 1_000_000;

/// Why a sweep plan cannot be made. The messages name the value; the
/// command line adds the option it came from.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PlanError {
    /// No frequency, load or direction.
    #[error("no {0} to sweep")]
    Empty(&'static str),
    /// A frequency that is not a positive finite number.
    #[error("{value} Hz: a frequency must be a positive finite number (Hz)")]
    Frequency {
        /// The value.
        value: f64,
    },
    /// A load that is not a positive finite number.
    #[error("{value} N: a load must be a positive finite number (N)")]
    Load {
        /// The value.
        value: f64,
    },
    /// Values not in rising order, or repeated.
    #[error("{what} must rise without repeats: {earlier} is followed by {later}")]
    Order {
        /// `frequencies` or `loads`.
        what: &'static str,
        /// The earlier value.
        earlier: f64,
        /// The value after it.
        later: f64,
    },
    /// A direction given twice.
    #[error("the direction {0} is given twice")]
    RepeatedDirection(&'static str),
    /// Too many values.
    #[error("{count} {what}: at most {max} per sweep")]
    TooMany {
        /// `frequencies`, `loads` or `points`.
        what: &'static str,
        /// How many were asked for.
        count: usize,
        /// The most allowed.
        max: usize,
    },
    /// A malformed range.
    #[error(
        "--from {from} --to {to} --step {step}: need 0 < from ≤ to and step > 0 (Hz), all finite"
    )]
    Range {
        /// First frequency (Hz).
        from: f64,
        /// Last frequency (Hz).
        to: f64,
        /// Step (Hz).
        step: f64,
    },
}

/// Why a sweep could not run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SweepError {
    /// The plan is malformed.
    #[error(transparent)]
    Plan(#[from] PlanError),
    /// A point's design is invalid (a frequency the step cannot resolve...).
    #[error("point at {load_n} N, {frequency_hz} Hz: {cause}")]
    Config {
        /// Load of the point (N).
        load_n: f64,
        /// Frequency of the point (Hz).
        frequency_hz: f64,
        /// The error.
        cause: ConfigError,
    },
    /// A point diverged.
    #[error("point at {load_n} N, {frequency_hz} Hz: {cause}")]
    Sim {
        /// Load of the point (N).
        load_n: f64,
        /// Frequency of the point (Hz).
        frequency_hz: f64,
        /// The error.
        cause: SimError,
    },
    /// A point's detail could not be written.
    #[error("point at {load_n} N, {frequency_hz} Hz: writing its detail: {cause}")]
    Detail {
        /// Load of the point (N).
        load_n: f64,
        /// Frequency of the point (Hz).
        frequency_hz: f64,
        /// The writer's error.
        cause: ObserverError,
    },
}

/// A point that stopped because a stop was requested (not an error: the
/// sweep keeps what it computed).
#[derive(Debug)]
struct Stopped;

/// A point's result: computed, failed, or stopped by a request.
type PointResult<T> = Result<T, PointEnd>;

#[derive(Debug)]
enum PointEnd {
    Failed(SweepError),
    Stopped(Stopped),
}

impl From<SweepError> for PointEnd {
    fn from(e: SweepError) -> Self {
        PointEnd::Failed(e)
    }
}

/// One point of a sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepPoint {
    /// Mesh frequency asked for (Hz).
    pub mesh_frequency_hz: f64,
    /// Mean load (N).
    pub mean_load_n: f64,
    /// Direction of the sweep it belongs to.
    pub direction: Direction,
    /// Peak contact force after settling (N).
    pub max_contact_force_n: f64,
    /// Peak over mean load (–).
    pub dynamic_factor: f64,
    /// Peak-to-peak pinion bearing force, book measure (N).
    pub pinion_bearing_force_pp_n: f64,
    /// Share of instants out of contact in the reported block (–).
    pub loss_of_contact_fraction: f64,
    /// Loss-of-contact events in the reported block.
    pub loss_of_contact_events: usize,
    /// Whether the settling rule was met (always true in book phase).
    pub settled: bool,
    /// Meshes simulated for this point.
    pub meshes_run: u64,
    /// Back-flank impacts after settling (designs with backlash only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub back_flank_impacts: Option<usize>,
    /// How the teeth meet after settling (designs with backlash only: a
    /// design without cannot reach its back flanks).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub impact_regime: Option<ImpactRegime>,
}

/// CSV column names of a sweep's table, in order.
pub const CSV_COLUMNS: &str = "mesh_frequency_hz,mean_load_n,direction,max_contact_force_n,dynamic_factor,pinion_bearing_force_pp_n,loss_of_contact_fraction,loss_of_contact_events,settled,meshes_run";

/// Columns a sweep of a design with backlash adds after [`CSV_COLUMNS`]
/// (a design without keeps the columns it always had).
pub const CSV_BACK_COLUMNS: &str = "back_flank_impacts,impact_regime";

impl SweepPoint {
    /// The point as a CSV row (numbers in round-trip form), with the
    /// back-flank columns when the point has them.
    pub fn csv_row(&self) -> String {
        use crate::schema::csv::Num;
        let back = match (self.back_flank_impacts, self.impact_regime) {
            (Some(n), Some(r)) => format!(",{n},{}", r.as_str()),
            _ => String::new(),
        };
        format!(
            "{},{},{},{},{},{},{},{},{},{}{back}",
            Num(self.mesh_frequency_hz),
            Num(self.mean_load_n),
            self.direction.as_str(),
            Num(self.max_contact_force_n),
            Num(self.dynamic_factor),
            Num(self.pinion_bearing_force_pp_n),
            Num(self.loss_of_contact_fraction),
            self.loss_of_contact_events,
            self.settled,
            self.meshes_run
        )
    }
}

impl SweepPlan {
    /// Checks a plan: frequencies (Hz) and loads (N) positive, finite,
    /// rising without repeats and bounded in number ([`MAX_FREQUENCIES`],
    /// [`MAX_LOADS`], [`MAX_POINTS`]), directions without repeats.
    pub fn new(
        frequencies_hz: Vec<f64>,
        loads_n: Vec<f64>,
        directions: Vec<Direction>,
        start: Start,
    ) -> Result<SweepPlan, PlanError> {
        fn rising(what: &'static str, v: &[f64]) -> Result<(), PlanError> {
            match v
                .windows(2)
                .find(|w| w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater))
            {
                Some(w) => Err(PlanError::Order {
                    what,
                    earlier: w[0],
                    later: w[1],
                }),
                None => Ok(()),
            }
        }
        if frequencies_hz.is_empty() {
            return Err(PlanError::Empty("frequency"));
        }
        if loads_n.is_empty() {
            return Err(PlanError::Empty("load"));
        }
        if directions.is_empty() {
            return Err(PlanError::Empty("direction"));
        }
        if let Some(&value) = frequencies_hz
            .iter()
            .find(|f| !(f.is_finite() && **f > 0.0))
        {
            return Err(PlanError::Frequency { value });
        }
        if let Some(&value) = loads_n.iter().find(|l| !(l.is_finite() && **l > 0.0)) {
            return Err(PlanError::Load { value });
        }
        rising("frequencies", &frequencies_hz)?;
        rising("loads", &loads_n)?;
        if directions.len() == 2 && directions[0] == directions[1] {
            return Err(PlanError::RepeatedDirection(directions[0].as_str()));
        }
        for (what, count, max) in [
            ("frequencies", frequencies_hz.len(), MAX_FREQUENCIES),
            ("loads", loads_n.len(), MAX_LOADS),
            ("directions", directions.len(), 2),
            (
                "points",
                frequencies_hz.len() * loads_n.len() * directions.len(),
                MAX_POINTS,
            ),
        ] {
            if count > max {
                return Err(PlanError::TooMany { what, count, max });
            }
        }
        Ok(SweepPlan {
            frequencies_hz,
            loads_n,
            directions,
            start,
        })
    }

    /// Frequencies `from..=to` by `step` (Hz), checked.
    pub fn frequency_range(from: f64, to: f64, step: f64) -> Result<Vec<f64>, PlanError> {
        if !(from.is_finite() && to.is_finite() && step.is_finite())
            || from <= 0.0
            || step <= 0.0
            || to < from
        {
            return Err(PlanError::Range { from, to, step });
        }
        let count = ((to - from) / step + 1e-9).floor() + 1.0;
        if count > MAX_FREQUENCIES as f64 {
            return Err(PlanError::TooMany {
                what: "frequencies",
                count: count.min(usize::MAX as f64) as usize,
                max: MAX_FREQUENCIES,
            });
        }
        let n = count as usize;
        Ok((0..n).map(|i| from + i as f64 * step).collect())
    }

    /// Mesh frequencies in rising order (Hz).
    pub fn frequencies_hz(&self) -> &[f64] {
        &self.frequencies_hz
    }

    /// Mean loads in rising order (N).
    pub fn loads_n(&self) -> &[f64] {
        &self.loads_n
    }

    /// Directions to run.
    pub fn directions(&self) -> &[Direction] {
        &self.directions
    }

    /// Where points start.
    pub fn start(&self) -> Start {
        self.start
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.frequencies_hz.len() * self.loads_n.len() * self.directions.len()
    }

    /// Always false: a plan has at least one point.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The checked design of a point.
fn point_design(base: &Design, load_n: f64, frequency_hz: f64) -> Result<Design, SweepError> {
    base.with(load_n, frequency_hz)
        .map_err(|cause| SweepError::Config {
            load_n,
            frequency_hz,
            cause,
        })
}

/// An upper bound on the work of a sweep, with every point's design
/// checked first: book phase runs `run.meshes` meshes a point, exact phase
/// up to [`MAX_BLOCKS`] times that. `detail_bytes_per_instant` (bytes) is
/// what storing one instant of a point's detail costs, 0 without detail.
pub fn work(
    base: &Design,
    plan: &SweepPlan,
    detail_bytes_per_instant: u64,
) -> Result<Work, SweepError> {
    let blocks = match base.run().phase() {
        Phase::Book => 1,
        Phase::Exact => MAX_BLOCKS as u64,
    };
    let mut total = Work::default();
    for &load in &plan.loads_n {
        for &f in &plan.frequencies_hz {
            let d = point_design(base, load, f)?;
            let steps = d.total_steps().saturating_mul(blocks);
            let point = Work::of_steps(steps, d.values_per_instant())
                .writing(steps.saturating_mul(detail_bytes_per_instant));
            total = total.plus(point.times(plan.directions.len() as u64));
        }
    }
    Ok(total)
}

/// The points of `jobs` (direction, frequency) in order, each from
/// the point that ran for it (`source[j]`, whose result is in `ran`). A
/// copy comes after the point it copies, so the first error in job order
/// is the one reported; a point that was stopped (and its copies) is left
/// out, and so reported as not computed.
fn copy_points(
    jobs: &[(Direction, f64)],
    source: &[usize],
    mut ran: Vec<Option<PointResult<SweepPoint>>>,
) -> Result<(Vec<SweepPoint>, bool), SweepError> {
    let mut points: Vec<Option<SweepPoint>> = Vec::with_capacity(jobs.len());
    let mut stopped = false;
    for (j, &(direction, frequency_hz)) in jobs.iter().enumerate() {
        let p = match source[j] {
            s if s == j => match ran[j].take() {
                Some(Ok(p)) => Some(p),
                Some(Err(PointEnd::Failed(e))) => return Err(e),
                Some(Err(PointEnd::Stopped(_))) | None => None,
            },
            s => points[s].clone(),
        };
        stopped |= p.is_none();
        points.push(p.map(|p| SweepPoint {
            mesh_frequency_hz: frequency_hz,
            direction,
            ..p
        }));
    }
    Ok((points.into_iter().flatten().collect(), stopped))
}

/// What a point's simulation from the static start depends on besides
/// the base design: the load, and the simulated mesh frequency (whole
/// steps per mesh in book phase, the frequency itself in exact phase).
fn simulation_key(d: &Design) -> (u64, u64) {
    let frequency = match d.run().phase() {
        Phase::Book => d.steps_per_mesh(),
        Phase::Exact => d.run().mesh_frequency_hz(),
    };
    (d.run().mean_load_n().to_bits(), frequency.to_bits())
}

fn close(a: &RunSummary, b: &RunSummary, load_n: f64) -> bool {
    let force = (a.max_contact_force_n - b.max_contact_force_n).abs() <= SETTLE_TOLERANCE * load_n;
    let scale = a
        .pinion_bearing_force_pp_n
        .max(b.pinion_bearing_force_pp_n)
        .max(1e-9 * load_n);
    let bearing = (a.pinion_bearing_force_pp_n - b.pinion_bearing_force_pp_n).abs()
        <= SETTLE_TOLERANCE * scale;
    force && bearing
}

/// Every instant of one sweep point, kept when a sweep is asked for its
/// detail: the scalar state and the interference of every slice.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PointRecord {
    /// One row per instant, steps counted from the point's start.
    pub rows: Vec<TraceRow>,
    /// Contact lines of the interference arrays.
    pub lines: usize,
    /// Slices per line.
    pub slices: usize,
    /// Signed local interference per instant (µm, lines × slices, line-major),
    /// all instants one after another.
    pub interference_um: Vec<f32>,
}

/// Collects a point's instants over its settling blocks.
struct PointRecorder<'a> {
    record: &'a mut PointRecord,
    /// Steps run in earlier blocks.
    offset: u64,
}

impl Observer for PointRecorder<'_> {
    fn wants_interference(&self) -> bool {
        true
    }
    fn begin(&mut self, info: &RunInfo) -> Result<(), ObserverError> {
        self.record.lines = info.contact_lines;
        self.record.slices = info.slices;
        self.record.rows.reserve(info.total_steps as usize + 1);
        Ok(())
    }
    fn sample(&mut self, s: &Sample<'_>) -> Result<(), ObserverError> {
        // A later block starts from the instant the one before ended on.
        if self.offset > 0 && s.index == 0 {
            return Ok(());
        }
        let mut row = TraceRow::from_sample(s);
        row.step += self.offset;
        self.record.rows.push(row);
        if let Some(d) = s.interference_m {
            self.record
                .interference_um
                .extend(crate::schema::trace::interference_um(d));
        }
        Ok(())
    }
    fn finish(&mut self, _t: Termination, _summary: &RunSummary) -> Result<(), ObserverError> {
        Ok(())
    }
}

/// Runs one point, whose checked design is `first`, from `start` (None:
/// the static start); returns the point and the state it ended in.
fn run_point(
    first: &Design,
    direction: Direction,
    start: Option<State>,
    stop: Option<&AtomicBool>,
    mut record: Option<&mut PointRecord>,
) -> PointResult<(SweepPoint, State)> {
    let (load_n, frequency_hz) = (first.run().mean_load_n(), first.run().mesh_frequency_hz());
    let wrap = |cause| {
        PointEnd::Failed(SweepError::Sim {
            load_n,
            frequency_hz,
            cause,
        })
    };
    let sim = Simulation::new(first);
    let state0 = start.unwrap_or_else(|| sim.pair().static_start());
    let run_block =
        |sim: &Simulation, state: State, offset: u64, record: &mut Option<&mut PointRecord>| {
            let outcome = match record.as_deref_mut() {
                Some(r) => sim.run_from(
                    state,
                    offset,
                    &mut PointRecorder { record: r, offset },
                    stop,
                ),
                None => sim.run_from(state, offset, &mut NoObserver, stop),
            }
            .map_err(wrap)?;
            match outcome.termination {
                Termination::Completed => Ok(outcome),
                _ => Err(PointEnd::Stopped(Stopped)),
            }
        };
    let outcome = run_block(&sim, state0, 0, &mut record)?;
    let mut summary = outcome.summary;
    let mut state = outcome.final_state;
    let mut steps = sim.total_steps();
    let mut settled = true;
    if first.run().phase() == Phase::Exact {
        // Later blocks carry on from where the last stopped: nothing to settle out.
        let more = first
            .with_settle_s(0.0)
            .map_err(|cause| SweepError::Config {
                load_n,
                frequency_hz,
                cause,
            })?;
        let more = Simulation::new(&more);
        settled = false;
        for _ in 1..MAX_BLOCKS {
            let next = run_block(&more, state, steps, &mut record)?;
            steps += more.total_steps();
            state = next.final_state;
            let done = close(&summary, &next.summary, load_n);
            summary = next.summary;
            if done {
                settled = true;
                break;
            }
        }
    }
    let meshes_run = (steps as f64 / sim.steps_per_mesh()).round() as u64;
    Ok((
        SweepPoint {
            mesh_frequency_hz: frequency_hz,
            mean_load_n: load_n,
            direction,
            max_contact_force_n: summary.max_contact_force_n,
            dynamic_factor: summary.dynamic_factor,
            pinion_bearing_force_pp_n: summary.pinion_bearing_force_pp_n,
            loss_of_contact_fraction: summary.loss_of_contact_fraction,
            loss_of_contact_events: summary.loss_of_contact_events,
            settled,
            meshes_run,
            back_flank_impacts: summary.back_flank_impacts_after_settling(),
            impact_regime: summary.back_flank.as_ref().map(|_| summary.impact_regime()),
        },
        state,
    ))
}

/// What a sweep gives back.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepOutcome {
    /// The points computed, in sweep order: by load, then direction (up
    /// before down), then in the order the direction visits frequencies.
    pub points: Vec<SweepPoint>,
    /// True when a stop request ended the sweep before every point was
    /// computed: `points` holds those that were (a continuation chain up to
    /// where it stopped).
    pub interrupted: bool,
}

/// Runs a sweep. Points are computed in parallel (independent points, or
/// independent load × direction chains for continuation), and returned in
/// the same order whatever the number of threads. `on_point` is called
/// after each point (for a progress bar). Every point's design is checked
/// before the first runs.
pub fn run_sweep(
    base: &Design,
    plan: &SweepPlan,
    stop: Option<&AtomicBool>,
    on_point: &(dyn Fn() + Sync),
) -> Result<SweepOutcome, SweepError> {
    run_sweep_with(base, plan, stop, on_point, None)
}

/// Takes each point's instants as soon as the point is done (from any of
/// the sweep's threads); an error stops the sweep.
pub type DetailSink<'a> =
    &'a (dyn Fn(&SweepPoint, &PointRecord) -> Result<(), ObserverError> + Sync);

/// [`run_sweep`], also handing every point's instants to `detail` when
/// given.
pub fn run_sweep_with(
    base: &Design,
    plan: &SweepPlan,
    stop: Option<&AtomicBool>,
    on_point: &(dyn Fn() + Sync),
    detail: Option<DetailSink<'_>>,
) -> Result<SweepOutcome, SweepError> {
    // Every point's design is checked before any runs, once:
    // `designs[load index · frequencies + frequency index]`.
    let nf = plan.frequencies_hz.len();
    let mut designs = Vec::with_capacity(plan.loads_n.len() * nf);
    for &l in &plan.loads_n {
        for &f in &plan.frequencies_hz {
            designs.push(point_design(base, l, f)?);
        }
    }
    let mut chains: Vec<(usize, Direction)> = Vec::new();
    for li in 0..plan.loads_n.len() {
        for &d in &plan.directions {
            chains.push((li, d));
        }
    }
    // Frequency indices in the order a direction visits them.
    let ordered = |d: Direction| -> Vec<usize> {
        let mut f: Vec<usize> = (0..nf).collect();
        if d == Direction::Down {
            f.reverse();
        }
        f
    };
    let stopped = || stop.is_some_and(|s| s.load(Ordering::Relaxed));
    let point = |li: usize, fi: usize, d: Direction, start: Option<State>| {
        let (l, f) = (plan.loads_n[li], plan.frequencies_hz[fi]);
        let mut record = detail.map(|_| PointRecord::default());
        let (p, state) = run_point(&designs[li * nf + fi], d, start, stop, record.as_mut())?;
        if let (Some(sink), Some(r)) = (detail, &record) {
            sink(&p, r).map_err(|cause| SweepError::Detail {
                load_n: l,
                frequency_hz: f,
                cause,
            })?;
        }
        Ok::<_, PointEnd>((p, state))
    };
    let (points, interrupted) = match plan.start {
        Start::Static => {
            let jobs: Vec<(usize, Direction, usize)> = chains
                .iter()
                .flat_map(|&(l, d)| ordered(d).into_iter().map(move |f| (l, d, f)))
                .collect();
            // Points that simulate the same thing run once: from the static
            // start a point depends on its load and simulated frequency only,
            // not on the direction, and book phase gives every frequency
            // with the same whole steps per mesh the same simulation. (Not
            // when each point's detail is stored under its own name.)
            let mut source = Vec::with_capacity(jobs.len());
            let mut unique: Vec<usize> = Vec::new();
            let mut seen = std::collections::HashMap::new();
            for (i, &(l, _, f)) in jobs.iter().enumerate() {
                let key = detail
                    .is_none()
                    .then(|| simulation_key(&designs[l * nf + f]));
                let first = match key {
                    Some(k) => *seen.entry(k).or_insert(i),
                    None => i,
                };
                if first == i {
                    unique.push(i);
                }
                source.push(first);
            }
            let mut copies = vec![0usize; jobs.len()];
            for &s in &source {
                copies[s] += 1;
            }
            let computed: Vec<PointResult<SweepPoint>> = unique
                .par_iter()
                .map(|&i| {
                    if stopped() {
                        return Err(PointEnd::Stopped(Stopped));
                    }
                    let (l, d, f) = jobs[i];
                    let p = point(l, f, d, None).map(|r| r.0);
                    if p.is_ok() {
                        for _ in 0..copies[i] {
                            on_point();
                        }
                    }
                    p
                })
                .collect();
            let mut ran: Vec<Option<PointResult<SweepPoint>>> =
                (0..jobs.len()).map(|_| None).collect();
            for (&i, r) in unique.iter().zip(computed) {
                ran[i] = Some(r);
            }
            let labels: Vec<(Direction, f64)> = jobs
                .iter()
                .map(|&(_, d, f)| (d, plan.frequencies_hz[f]))
                .collect();
            copy_points(&labels, &source, ran)?
        }
        Start::Previous => {
            let results: Vec<Result<(Vec<SweepPoint>, bool), SweepError>> = chains
                .par_iter()
                .map(|&(l, d)| {
                    let mut state = None;
                    let mut out = Vec::new();
                    for f in ordered(d) {
                        if stopped() {
                            return Ok((out, true));
                        }
                        match point(l, f, d, state) {
                            Ok((p, s)) => {
                                state = Some(s);
                                out.push(p);
                                on_point();
                            }
                            Err(PointEnd::Stopped(_)) => return Ok((out, true)),
                            Err(PointEnd::Failed(e)) => return Err(e),
                        }
                    }
                    Ok((out, false))
                })
                .collect();
            let mut points = Vec::with_capacity(plan.len());
            let mut interrupted = false;
            for r in results {
                let (chain, stopped) = r?;
                points.extend(chain);
                interrupted |= stopped;
            }
            (points, interrupted)
        }
    };
    Ok(SweepOutcome {
        points,
        interrupted,
    })
}

/// A load × frequency map of `value` (row-major: one row per load of
/// `loads_n`, one column per frequency of `frequencies_hz`; NaN where no
/// point). The up sweep is used when there is one, else the down sweep.
pub fn load_frequency_map(
    points: &[SweepPoint],
    loads_n: &[f64],
    frequencies_hz: &[f64],
    value: impl Fn(&SweepPoint) -> f64,
) -> Vec<f32> {
    let has_up = points.iter().any(|p| p.direction == Direction::Up);
    let mut grid = vec![f32::NAN; loads_n.len() * frequencies_hz.len()];
    for p in points
        .iter()
        .filter(|p| !has_up || p.direction == Direction::Up)
    {
        let li = loads_n.iter().position(|&l| l == p.mean_load_n);
        let fi = frequencies_hz
            .iter()
            .position(|&f| f == p.mesh_frequency_hz);
        if let (Some(li), Some(fi)) = (li, fi) {
            grid[li * frequencies_hz.len() + fi] = value(p) as f32;
        }
    }
    grid
}

/// Where a direction's curve crosses `threshold` of dynamic factor: the
/// frequencies (Hz) of the points just after each crossing, in the order
/// the sweep visited them.
pub fn jumps(points: &[SweepPoint], load_n: f64, direction: Direction, threshold: f64) -> Vec<f64> {
    let curve: Vec<&SweepPoint> = points
        .iter()
        .filter(|p| p.mean_load_n == load_n && p.direction == direction)
        .collect();
    curve
        .windows(2)
        .filter(|w| (w[0].dynamic_factor > threshold) != (w[1].dynamic_factor > threshold))
        .map(|w| w[1].mesh_frequency_hz)
        .collect()
}
