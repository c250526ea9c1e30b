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

use std::sync::atomic::{AtomicBool, Ordering};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::config::{Design, Phase};
use crate::model::State;
use crate::record::TraceRow;
use crate::sim::{
    NoObserver, Observer, ObserverError, RunInfo, RunSummary, Sample, SimError, Simulation,
    Termination,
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

/// What to sweep.
#[derive(Debug, Clone)]
pub struct SweepPlan {
    /// Mesh frequencies in rising order (Hz).
    pub frequencies_hz: Vec<f64>,
    /// Mean loads (N).
    pub loads_n: Vec<f64>,
    /// Directions to run.
    pub directions: Vec<Direction>,
    /// Where points start.
    pub start: Start,
}

/// Why a sweep could not run.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The plan is empty or malformed.
    #[error("{0}")]
    Plan(String),
    /// A point's design is invalid (frequency the step cannot resolve, ...).
    #[error("point at {load_n} N, {frequency_hz} Hz: {source}")]
    Config {
        /// Load of the point (N).
        load_n: f64,
        /// Frequency of the point (Hz).
        frequency_hz: f64,
        /// The error.
        source: crate::config::ConfigError,
    },
    /// A point diverged.
    #[error("point at {load_n} N, {frequency_hz} Hz: {source}")]
    Sim {
        /// Load of the point (N).
        load_n: f64,
        /// Frequency of the point (Hz).
        frequency_hz: f64,
        /// The error.
        source: SimError,
    },
    /// Stopped by Ctrl-C.
    #[error("the sweep was interrupted")]
    Interrupted,
    /// A point's detail could not be written.
    #[error("writing a point's detail: {0}")]
    Detail(String),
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
}

/// CSV column names, in order.
pub const CSV_COLUMNS: &str = "mesh_frequency_hz,mean_load_n,direction,max_contact_force_n,dynamic_factor,pinion_bearing_force_pp_n,loss_of_contact_fraction,loss_of_contact_events,settled,meshes_run";

impl SweepPoint {
    /// The point as a CSV row (numbers in round-trip form).
    pub fn csv_row(&self) -> String {
        use crate::record::csv::Num;
        format!(
            "{},{},{},{},{},{},{},{},{},{}",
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
    /// Frequencies `from..=to` by `step` (Hz), checked.
    pub fn frequency_range(from: f64, to: f64, step: f64) -> Result<Vec<f64>, SweepError> {
        if !(from.is_finite() && to.is_finite() && step.is_finite())
            || from <= 0.0
            || step <= 0.0
            || to < from
        {
            return Err(SweepError::Plan(format!(
                "--from {from} --to {to} --step {step}: need 0 < from ≤ to and step > 0 (Hz)"
            )));
        }
        let n = ((to - from) / step + 1e-9).floor() as usize + 1;
        if n > 100_000 {
            return Err(SweepError::Plan(format!(
                "{n} frequencies: at most 100000 per sweep"
            )));
        }
        Ok((0..n).map(|i| from + i as f64 * step).collect())
    }

    fn check(&self) -> Result<(), SweepError> {
        if self.frequencies_hz.is_empty() {
            return Err(SweepError::Plan("no frequencies to sweep".into()));
        }
        if self.loads_n.is_empty() {
            return Err(SweepError::Plan("no loads to sweep".into()));
        }
        if self.directions.is_empty() {
            return Err(SweepError::Plan("no direction to sweep".into()));
        }
        if let Some(l) = self.loads_n.iter().find(|l| !(l.is_finite() && **l > 0.0)) {
            return Err(SweepError::Plan(format!(
                "--loads: {l} is not a positive load (N)"
            )));
        }
        Ok(())
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.frequencies_hz.len() * self.loads_n.len() * self.directions.len()
    }

    /// True when the plan has no points.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

fn point_design(
    base: &Design,
    load_n: f64,
    frequency_hz: f64,
    settle_s: Option<f64>,
) -> Result<Design, SweepError> {
    let mut d = base.clone();
    d.run.mean_load_n = load_n;
    d.run.mesh_frequency_hz = frequency_hz;
    if let Some(s) = settle_s {
        d.run.settle_s = s;
    }
    crate::config::check_resolvable("sweep", frequency_hz, d.run.time_step_s).map_err(
        |source| SweepError::Config {
            load_n,
            frequency_hz,
            source,
        },
    )?;
    Ok(d)
}

/// The points of `jobs` (load, direction, frequency) in order, each from
/// the point that ran for it (`source[j]`, whose result is in `ran`). A
/// copy comes after the point it copies, so the first error in job order
/// is the one reported.
fn copy_points(
    jobs: &[(f64, Direction, f64)],
    source: &[usize],
    mut ran: Vec<Option<Result<SweepPoint, SweepError>>>,
) -> Result<Vec<SweepPoint>, SweepError> {
    let mut points: Vec<SweepPoint> = Vec::with_capacity(jobs.len());
    for (j, &(_, direction, frequency_hz)) in jobs.iter().enumerate() {
        let p = match source[j] {
            s if s == j => ran[j].take().unwrap_or(Err(SweepError::Interrupted))?,
            s => points[s].clone(),
        };
        points.push(SweepPoint {
            mesh_frequency_hz: frequency_hz,
            direction,
            ..p
        });
    }
    Ok(points)
}

/// What a point's simulation from the static start depends on besides
/// the base design: the load, and the simulated mesh frequency (whole
/// steps per mesh in book phase, the frequency itself in exact phase).
fn simulation_key(d: &Design) -> (u64, u64) {
    let frequency = match d.run.phase {
        Phase::Book => d.steps_per_mesh(),
        Phase::Exact => d.run.mesh_frequency_hz,
    };
    (d.run.mean_load_n.to_bits(), frequency.to_bits())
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
                .extend(crate::record::trace::interference_um(d));
        }
        Ok(())
    }
    fn finish(&mut self, _t: Termination, _summary: &RunSummary) -> Result<(), ObserverError> {
        Ok(())
    }
}

/// Runs one point from `start` (None: the static start); returns the point
/// and the state it ended in.
fn run_point(
    base: &Design,
    load_n: f64,
    frequency_hz: f64,
    direction: Direction,
    start: Option<State>,
    mut record: Option<&mut PointRecord>,
) -> Result<(SweepPoint, State), SweepError> {
    let wrap = |source| SweepError::Sim {
        load_n,
        frequency_hz,
        source,
    };
    let first = point_design(base, load_n, frequency_hz, None)?;
    let sim = Simulation::new(&first);
    let state0 = start.unwrap_or_else(|| sim.pair.static_start());
    let run_block =
        |sim: &Simulation, state: State, offset: u64, record: &mut Option<&mut PointRecord>| {
            match record.as_deref_mut() {
                Some(r) => sim.run_from(
                    state,
                    offset,
                    &mut PointRecorder { record: r, offset },
                    None,
                ),
                None => sim.run_from(state, offset, &mut NoObserver, None),
            }
        };
    let outcome = run_block(&sim, state0, 0, &mut record).map_err(wrap)?;
    let mut summary = outcome.summary;
    let mut state = outcome.final_state;
    let mut steps = sim.total_steps;
    let mut settled = true;
    if base.run.phase == Phase::Exact {
        // Later blocks carry on from where the last stopped: nothing to settle out.
        let more = Simulation::new(&point_design(base, load_n, frequency_hz, Some(0.0))?);
        settled = false;
        for _ in 1..MAX_BLOCKS {
            let next = run_block(&more, state, steps, &mut record).map_err(wrap)?;
            steps += more.total_steps;
            state = next.final_state;
            let done = close(&summary, &next.summary, load_n);
            summary = next.summary;
            if done {
                settled = true;
                break;
            }
        }
    }
    let meshes_run = (steps as f64 / sim.steps_per_mesh).round() as u64;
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
        },
        state,
    ))
}

/// Runs a sweep. Points are computed in parallel (independent points, or
/// independent load × direction chains for continuation), and returned in
/// the same order whatever the number of threads: by load, then direction
/// (up before down), then in the order the direction visits frequencies.
/// `on_point` is called after each point (for a progress bar).
pub fn run_sweep(
    base: &Design,
    plan: &SweepPlan,
    stop: Option<&AtomicBool>,
    on_point: &(dyn Fn() + Sync),
) -> Result<Vec<SweepPoint>, SweepError> {
    run_sweep_with(base, plan, stop, on_point, None)
}

/// Takes each point's instants as soon as the point is done (from any of
/// the sweep's threads); an error stops the sweep.
pub type DetailSink<'a> = &'a (dyn Fn(&SweepPoint, &PointRecord) -> Result<(), String> + Sync);

/// [`run_sweep`], also handing every point's instants to `detail` when
/// given.
pub fn run_sweep_with(
    base: &Design,
    plan: &SweepPlan,
    stop: Option<&AtomicBool>,
    on_point: &(dyn Fn() + Sync),
    detail: Option<DetailSink<'_>>,
) -> Result<Vec<SweepPoint>, SweepError> {
    plan.check()?;
    let mut chains: Vec<(f64, Direction)> = Vec::new();
    for &l in &plan.loads_n {
        for &d in &plan.directions {
            chains.push((l, d));
        }
    }
    let ordered = |d: Direction| -> Vec<f64> {
        let mut f = plan.frequencies_hz.clone();
        if d == Direction::Down {
            f.reverse();
        }
        f
    };
    let stopped = || stop.is_some_and(|s| s.load(Ordering::Relaxed));
    let point = |l: f64, f: f64, d: Direction, start: Option<State>| {
        let mut record = detail.map(|_| PointRecord::default());
        let (p, state) = run_point(base, l, f, d, start, record.as_mut())?;
        if let (Some(sink), Some(r)) = (detail, &record) {
            sink(&p, r).map_err(SweepError::Detail)?;
        }
        Ok::<_, SweepError>((p, state))
    };
    let results: Vec<Result<Vec<SweepPoint>, SweepError>> = match plan.start {
        Start::Static => {
            let jobs: Vec<(f64, Direction, f64)> = chains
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
                let key = point_design(base, l, f, None)
                    .ok()
                    .filter(|_| detail.is_none())
                    .map(|d| simulation_key(&d));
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
            let computed: Vec<Result<SweepPoint, SweepError>> = unique
                .par_iter()
                .map(|&i| {
                    if stopped() {
                        return Err(SweepError::Interrupted);
                    }
                    let (l, d, f) = jobs[i];
                    let p = point(l, f, d, None).map(|r| r.0);
                    for _ in 0..copies[i] {
                        on_point();
                    }
                    p
                })
                .collect();
            let mut ran: Vec<Option<Result<SweepPoint, SweepError>>> =
                (0..jobs.len()).map(|_| None).collect();
            for (&i, r) in unique.iter().zip(computed) {
                ran[i] = Some(r);
            }
            vec![copy_points(&jobs, &source, ran)]
        }
        Start::Previous => chains
            .par_iter()
            .map(|&(l, d)| {
                let mut state = None;
                let mut out = Vec::new();
                for f in ordered(d) {
                    if stopped() {
                        return Err(SweepError::Interrupted);
                    }
                    let (p, s) = point(l, f, d, state)?;
                    state = Some(s);
                    out.push(p);
                    on_point();
                }
                Ok(out)
            })
            .collect(),
    };
    let mut points = Vec::with_capacity(plan.len());
    for r in results {
        points.extend(r?);
    }
    Ok(points)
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
