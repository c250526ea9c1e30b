//! `gearbounce run`: one design at one operating point, with its outputs.

use std::path::PathBuf;

use anyhow::{Context as _, Result};
use clap::Args;

use gearbounce::config::{Design, Limits};
use gearbounce::model::ContactModel;
use gearbounce::output::{Completion, Format, OutputPlan};
use gearbounce::record::csv::CsvRecorder;
use gearbounce::record::flank::PatternCsvRecorder;
use gearbounce::record::mcap::McapRecorder;
use gearbounce::record::rrd::RrdRecorder;
use gearbounce::record::RecordingMeta;
use gearbounce::sim::{
    Fanout, Observer, ObserverError, RunSummary, Sample, SimError, Simulation, Termination,
};

use super::{recording_bytes, DesignArgs, McapOutput, RrdOutput};

/// Arguments of `gearbounce run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// The design and operating point.
    #[command(flatten)]
    pub design: DesignArgs,
    /// Write the per-step trace to this CSV file.
    #[arg(long, value_name = "PATH")]
    pub csv: Option<PathBuf>,
    /// Write the contact pattern on the flank (every slice × bin of the
    /// path of contact after settling: mean and peak load, share in
    /// contact) to this CSV file.
    #[arg(long, value_name = "PATH")]
    pub pattern_csv: Option<PathBuf>,
    /// The rerun recording.
    #[command(flatten)]
    pub rrd: RrdOutput,
    /// The MCAP recording.
    #[command(flatten)]
    pub mcap: McapOutput,
    /// Run even if the time step is beyond the stability limit of the
    /// stepping scheme (the run will probably diverge).
    #[arg(long)]
    pub allow_unstable_step: bool,
    /// Repeat the run at half the time step and report the change in peak
    /// force and pinion bearing force (the book's convergence check).
    #[arg(long)]
    pub check_step: bool,
    /// Print the equivalent interference (µm, rounded) of every line and
    /// slice used by integration step STEP (1-based, as the book counts).
    #[arg(long, value_name = "STEP")]
    pub print_pattern: Option<u64>,
    /// End the run after integration step STEP, short of its whole meshes
    /// (to look at the start-up, or to end a recording at a chosen instant).
    #[arg(long, value_name = "STEP")]
    pub stop_after: Option<u64>,
    /// Run N whole hunting periods (lcm(Z1, Z2) meshes each, every pair of
    /// teeth meeting N times) after the settling time, instead of
    /// run.meshes: needs [pinion] teeth and [wheel] teeth.
    #[arg(long, value_name = "N")]
    pub hunting_periods: Option<u64>,
    /// The tab the recording opens on: run, or with numbered teeth
    /// pinion-teeth, wheel-teeth, revolutions or shaft-orders.
    #[arg(long, value_name = "TAB")]
    pub open_tab: Option<String>,
}

/// The design with `periods` hunting periods after its settling time.
fn with_hunting_periods(design: Design, periods: u64) -> Result<Design> {
    let Some(teeth) = design.teeth() else {
        anyhow::bail!(
            "--hunting-periods {periods}: the design has no tooth counts; give [pinion] teeth and [wheel] teeth (or --set pinion.teeth=Z1 --set wheel.teeth=Z2)"
        );
    };
    if periods == 0 {
        anyhow::bail!("--hunting-periods 0: give at least one period");
    }
    let settle_meshes = (design.settle_steps() as f64 / design.steps_per_mesh()).ceil() as u64;
    let meshes = periods
        .checked_mul(teeth.hunting_meshes())
        .and_then(|m| m.checked_add(settle_meshes))
        .filter(|&m| m <= gearbounce::config::MAX_MESHES as u64)
        .ok_or_else(|| {
            anyhow::anyhow!(
                "--hunting-periods {periods}: {periods} × {} meshes is more than the {} meshes a run may have",
                teeth.hunting_meshes(),
                gearbounce::config::MAX_MESHES
            )
        })?;
    let o: gearbounce::config::Override = format!("run.meshes={meshes}").parse()?;
    design
        .with_overrides(&[o])
        .with_context(|| format!("--hunting-periods {periods}"))
}

/// Captures the book's contact-pattern check at one step.
struct PatternCapture {
    /// Integration step (1-based) whose pattern is wanted.
    step: u64,
    contact: ContactModel,
    /// Equivalent interference, µm rounded, line-major.
    captured: Option<Vec<i64>>,
}

impl Observer for PatternCapture {
    fn wants_interference(&self) -> bool {
        true
    }
    fn sample(&mut self, s: &Sample<'_>) -> Result<(), ObserverError> {
        // Step n's force comes from instant n − 1.
        if s.index + 1 == self.step {
            if let Some(delta) = s.interference_m {
                self.captured = Some(
                    delta
                        .iter()
                        .map(|&d| {
                            (self
                                .contact
                                .equivalent_interference_m(d, s.relative_velocity_m_per_s)
                                * 1e6)
                                .round() as i64
                        })
                        .collect(),
                );
            }
        }
        Ok(())
    }
}

/// Prints the summary figures of a run.
pub fn print_summary(design: &Design, summary: &RunSummary, termination: Termination) {
    println!(
        "{} at {} N, {} Hz ({} phase{}): {} steps of {} s, {}",
        design.name(),
        design.run().mean_load_n(),
        design.run().mesh_frequency_hz(),
        design.run().phase().as_str(),
        if (summary.simulated_frequency_hz - design.run().mesh_frequency_hz()).abs() > 1e-9 {
            format!(", simulated {:.3} Hz", summary.simulated_frequency_hz)
        } else {
            String::new()
        },
        summary.steps,
        design.run().time_step_s(),
        termination.as_str()
    );
    println!(
        "  peak contact force after {:.4} s: {:.1} N",
        (summary.settle_steps as f64 - 1.0) * summary.time_step_s,
        summary.max_contact_force_n
    );
    println!(
        "  dynamic factor (peak / mean load): {:.3}",
        summary.dynamic_factor
    );
    println!(
        "  time out of contact: {:.1} %",
        100.0 * summary.loss_of_contact_fraction
    );
    println!(
        "  loss-of-contact events: {}",
        summary.loss_of_contact_events
    );
    println!(
        "  pinion bearing force, peak to peak: {:.2} N",
        summary.pinion_bearing_force_pp_n
    );
}

/// Runs the command.
pub fn run(args: &RunArgs, limits: &Limits) -> Result<()> {
    let design = match args.hunting_periods {
        None => args.design.load()?,
        Some(n) => {
            // The periods replace run.meshes, so the settling time is
            // checked against the periods' length, not the config's.
            let mut overrides = args.design.overrides()?;
            overrides.push(format!("run.meshes={}", gearbounce::config::MAX_MESHES).parse()?);
            let design = gearbounce::config::load(&args.design.config, &overrides)?;
            with_hunting_periods(design, n)?
        }
    };
    let tabs = gearbounce::record::rrd::run_tabs(gearbounce::record::rrd::RunLayout {
        backlash: design.mesh().backlash_m().is_some(),
        teeth: design.teeth().is_some(),
        ramp: false,
    });
    if let Some(t) = &args.open_tab {
        if !tabs.contains(&t.as_str()) {
            anyhow::bail!(
                "--open-tab {t}: this run's recording has the tabs {}",
                tabs.join(", ")
            );
        }
    }
    super::check_step(&design, args.allow_unstable_step)?;
    let mut sim = Simulation::new(&design);
    if let Some(steps) = args.stop_after {
        sim = sim.stopping_after(steps).ok_or_else(|| {
            anyhow::anyhow!(
                "--stop-after {steps}: must be from the settling time, step {}, to the run's last step, {}",
                design.settle_steps(),
                sim.total_steps()
            )
        })?;
    }
    let total = sim.total_steps();
    if let Some(step) = args.print_pattern {
        if step == 0 || step > total {
            anyhow::bail!("--print-pattern {step}: the run has steps 1 to {total}");
        }
    }
    let mut extra_work = None;
    if args.check_step {
        // The check repeats the run at half the time step: twice the steps.
        extra_work = Some(gearbounce::config::Work::of_steps(
            2 * total,
            design.values_per_instant(),
        ));
    }
    let mut meta = RecordingMeta::of(&design);
    meta.first_tab = args.open_tab.clone();
    let contact = sim.contact().clone();
    let mut pattern = args.print_pattern.map(|step| PatternCapture {
        step,
        contact: contact.clone(),
        captured: None,
    });
    let outcome = record(
        Recorded {
            design: &design,
            sim,
            config: &args.design.config,
            stem: design.recording_stem(),
            csv: args.csv.as_ref(),
            pattern_csv: args.pattern_csv.as_ref(),
            rrd: &args.rrd,
            mcap: &args.mcap,
            meta,
            extra_work,
            what: format!(
                "the run (run.meshes = {} of {} steps at run.mesh_frequency_hz = {} and run.time_step_s = {})",
                design.run().meshes(),
                design.steps_per_mesh(),
                design.run().mesh_frequency_hz(),
                design.run().time_step_s()
            ),
        },
        limits,
        pattern.as_mut().map(|p| p as &mut dyn Observer),
        &|summary, termination| print_summary(&design, summary, termination),
    )?;
    let stop = super::stop_flag();
    if args.check_step {
        let half = design
            .with_time_step_s(design.run().time_step_s() / 2.0)
            .context("--check-step: the design at half the time step")?;
        let fine = Simulation::new(&half).run(&mut gearbounce::sim::NoObserver, Some(&stop))?;
        if let Termination::Interrupted { steps_taken } = fine.termination {
            return Err(super::Interrupted::now(format!(
                "after {steps_taken} steps of the check at half the time step"
            ))
            .into());
        }
        let (a, b) = (&outcome.summary, &fine.summary);
        let change = |x: f64, y: f64| 100.0 * (y - x) / x.abs().max(f64::MIN_POSITIVE);
        println!(
            "check at half the time step ({} s):",
            half.run().time_step_s()
        );
        println!(
            "  peak contact force {:.1} N -> {:.1} N ({:+.2} %)",
            a.max_contact_force_n,
            b.max_contact_force_n,
            change(a.max_contact_force_n, b.max_contact_force_n)
        );
        println!(
            "  pinion bearing force p-p {:.2} N -> {:.2} N ({:+.2} %)",
            a.pinion_bearing_force_pp_n,
            b.pinion_bearing_force_pp_n,
            change(a.pinion_bearing_force_pp_n, b.pinion_bearing_force_pp_n)
        );
    }
    if let Some(p) = pattern {
        if let Some(values) = p.captured {
            println!(
                "# equivalent interference (µm) used by step {}: one row per contact line, one column per slice",
                p.step
            );
            for line in values.chunks(contact.slices()) {
                let row: Vec<String> = line.iter().map(|v| v.to_string()).collect();
                println!("{}", row.join(","));
            }
        }
    }
    Ok(())
}

/// A simulation to run with its outputs: what [`record`] needs.
pub(super) struct Recorded<'a> {
    /// The design (for the divergence advice and the step check).
    pub design: &'a Design,
    /// The simulation, ready to step.
    pub sim: Simulation,
    /// The config file, an input no output may replace.
    pub config: &'a std::path::Path,
    /// The default file name of the recordings, without extension.
    pub stem: String,
    /// The trace CSV, when asked for.
    pub csv: Option<&'a PathBuf>,
    /// The flank pattern's CSV, when asked for.
    pub pattern_csv: Option<&'a PathBuf>,
    /// The `.rrd` options.
    pub rrd: &'a RrdOutput,
    /// The `.mcap` options.
    pub mcap: &'a McapOutput,
    /// What the recordings say about themselves.
    pub meta: RecordingMeta,
    /// Work beyond the simulation itself (a check run), counted in the
    /// limits.
    pub extra_work: Option<gearbounce::config::Work>,
    /// The work in words, for a refusal by the limits.
    pub what: String,
}

/// Runs `r.sim` into its outputs: the outputs and the work checked before
/// anything runs, SIGINT and SIGTERM ending the run with its files marked
/// interrupted, a divergence with them marked failed. `report` prints the
/// figures before the files' names. Returns the outcome of a completed
/// run; an interrupted or diverged one is an error.
pub(super) fn record(
    r: Recorded<'_>,
    limits: &Limits,
    extra: Option<&mut dyn Observer>,
    report: &dyn Fn(&RunSummary, Termination),
) -> Result<gearbounce::sim::RunOutcome> {
    let Recorded {
        design,
        sim,
        config,
        stem,
        csv,
        pattern_csv,
        rrd,
        mcap,
        meta,
        extra_work,
        what,
    } = r;
    let mut plan = OutputPlan::new();
    plan.input(config);
    let rrd_out = rrd.declare(&mut plan, format!("{stem}.rrd"));
    let mcap_out = mcap.declare(&mut plan, rrd, format!("{stem}.mcap"));
    let csv = csv.map(|p| (plan.output("--csv", p, Format::Csv), p.clone()));
    let pattern_csv =
        pattern_csv.map(|p| (plan.output("--pattern-csv", p, Format::Csv), p.clone()));
    let values = design.values_per_instant();
    let instants = sim.total_steps() + 1;
    let mut work = gearbounce::config::Work::of_steps(sim.total_steps(), values);
    for (format, present) in [
        (Format::Rrd, rrd_out.is_some()),
        (Format::Mcap, mcap_out.is_some()),
        (Format::Csv, csv.is_some()),
    ] {
        if present {
            work = work.writing(recording_bytes(format, instants, values));
        }
    }
    if let Some(w) = extra_work {
        work = work.plus(w);
    }
    limits.check(&what, &work)?;
    // Signals from here on finish the files, even while they are opened.
    let stop = super::stop_flag();
    let mut outputs = plan.open()?;
    let contact = sim.contact().clone();
    let mut rrd_rec = match &rrd_out {
        Some((id, path)) => Some(RrdRecorder::new(
            outputs.take_file(*id)?,
            path,
            meta.clone(),
            contact.clone(),
        )?),
        None => None,
    };
    let mut mcap_rec = match &mcap_out {
        Some((id, path)) => Some(McapRecorder::new(
            outputs.take_file(*id)?,
            path,
            &meta,
            &contact,
        )?),
        None => None,
    };
    let mut csv_rec = match &csv {
        Some((id, path)) => Some(CsvRecorder::new(outputs.take_file(*id)?, path)),
        None => None,
    };
    let mut pattern_rec = match &pattern_csv {
        Some((id, path)) => Some(PatternCsvRecorder::new(outputs.take_file(*id)?, path)),
        None => None,
    };
    let mut fan = Fanout::default();
    if let Some(r) = rrd_rec.as_mut() {
        fan.observers.push(r);
    }
    if let Some(m) = mcap_rec.as_mut() {
        fan.observers.push(m);
    }
    if let Some(c) = csv_rec.as_mut() {
        fan.observers.push(c);
    }
    if let Some(c) = pattern_rec.as_mut() {
        fan.observers.push(c);
    }
    if let Some(x) = extra {
        fan.observers.push(x);
    }
    let outcome = sim.run(&mut fan, Some(&stop));
    drop(fan);
    drop((rrd_rec, mcap_rec, csv_rec, pattern_rec));
    let outcome = match outcome {
        Ok(o) => o,
        Err(SimError::Diverged {
            step,
            time_s,
            limit_m,
            limit_m_per_s,
            time_step_s,
            summary,
        }) => {
            // A diverged run keeps what it computed, under names that say so.
            let written = outputs.commit(Completion::Failed, &[])?;
            report(&summary, Termination::Diverged { step });
            super::print_written("trace", &written);
            let cause = SimError::Diverged {
                step,
                time_s,
                limit_m,
                limit_m_per_s,
                time_step_s,
                summary,
            };
            return Err(explain_divergence(design, cause));
        }
        Err(e) => return Err(e.into()),
    };
    let completion = match outcome.termination {
        Termination::Completed => Completion::Complete,
        _ => Completion::Interrupted,
    };
    let written = outputs.commit(completion, &[])?;
    report(&outcome.summary, outcome.termination);
    super::print_written("trace", &written);
    if let Termination::Interrupted { steps_taken } = outcome.termination {
        return Err(super::Interrupted::now(format!("after {steps_taken} steps")).into());
    }
    Ok(outcome)
}

/// A divergence, with what the time step has to do with it.
pub fn explain_divergence(design: &Design, cause: SimError) -> anyhow::Error {
    let dt = design.run().time_step_s();
    match gearbounce::linear::stable_step_limit_s(design) {
        Ok(limit) if dt > limit => anyhow::Error::new(cause).context(format!(
            "run.time_step_s = {dt:e} s is beyond the stability limit of the stepping scheme ({limit:.3e} s, every slice in contact), which --allow-unstable-step let through"
        )),
        Ok(limit) => anyhow::Error::new(cause).context(format!(
            "the time step ({dt:e} s) is within the stability limit ({limit:.3e} s), so the design itself drives the pair apart: check its damping, misalignment and relief"
        )),
        Err(_) => cause.into(),
    }
}
