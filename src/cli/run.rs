//! `gearbounce run`: one design at one operating point, with its outputs.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use gearbounce::config;
use gearbounce::config::Design;
use gearbounce::model::ContactModel;
use gearbounce::record::csv::CsvRecorder;
use gearbounce::record::mcap::McapRecorder;
use gearbounce::record::rrd::{RecordingMeta, RrdRecorder};
use gearbounce::sim::{
    Fanout, Observer, ObserverError, RunSummary, Sample, Simulation, Termination,
};

use super::{DesignArgs, McapOutput, RrdOutput};

/// Arguments of `gearbounce run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// The design and operating point.
    #[command(flatten)]
    pub design: DesignArgs,
    /// Write the per-step trace to this CSV file.
    #[arg(long, value_name = "PATH")]
    pub csv: Option<PathBuf>,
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
        design.name,
        design.run.mean_load_n,
        design.run.mesh_frequency_hz,
        design.run.phase.as_str(),
        if (summary.simulated_frequency_hz - design.run.mesh_frequency_hz).abs() > 1e-9 {
            format!(", simulated {:.3} Hz", summary.simulated_frequency_hz)
        } else {
            String::new()
        },
        summary.steps,
        design.run.time_step_s,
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
pub fn run(args: &RunArgs) -> Result<()> {
    let (design, file) = args.design.load()?;
    super::check_step(&design, args.allow_unstable_step)?;
    let sim = Simulation::new(&design);
    let meta = RecordingMeta {
        variant: design.name.clone(),
        mean_load_n: design.run.mean_load_n,
        mesh_frequency_hz: design.run.mesh_frequency_hz,
        config_toml: config::to_toml(&file),
        design_values: config::numeric_values(&file),
    };
    let stem = design.recording_stem();
    let mut rrd = match args.rrd.path(format!("{stem}.rrd")) {
        Some(path) => Some(RrdRecorder::new(&path, meta.clone(), sim.contact.clone())?),
        None => None,
    };
    let mut mcap = match args.mcap.path(&args.rrd, format!("{stem}.mcap")) {
        Some(path) => Some(McapRecorder::new(
            &path,
            &meta,
            sim.contact.lines,
            sim.contact.slices,
        )?),
        None => None,
    };
    let mut csv = match &args.csv {
        Some(p) => Some(CsvRecorder::new(p)?),
        None => None,
    };
    let mut pattern = args.print_pattern.map(|step| PatternCapture {
        step,
        contact: sim.contact.clone(),
        captured: None,
    });
    if let Some(step) = args.print_pattern {
        if step == 0 || step > sim.total_steps {
            anyhow::bail!(
                "--print-pattern {step}: the run has steps 1 to {}",
                sim.total_steps
            );
        }
    }
    let mut fan = Fanout::default();
    if let Some(r) = rrd.as_mut() {
        fan.observers.push(r);
    }
    if let Some(m) = mcap.as_mut() {
        fan.observers.push(m);
    }
    if let Some(c) = csv.as_mut() {
        fan.observers.push(c);
    }
    if let Some(p) = pattern.as_mut() {
        fan.observers.push(p);
    }
    let stop = super::interrupt_flag();
    let outcome = sim.run(&mut fan, Some(&stop));
    drop(fan);
    let outcome = outcome?;
    print_summary(&design, &outcome.summary, outcome.termination);
    if let Some(path) = rrd.as_ref().and_then(|r| r.written_path()) {
        println!("recording: {}", path.display());
    }
    if let Some(path) = mcap.as_ref().and_then(|m| m.written_path()) {
        println!("recording: {}", path.display());
    }
    if let Some(path) = csv.as_ref().and_then(|c| c.written_path()) {
        println!("trace: {}", path.display());
    }
    if let Termination::Interrupted { steps_taken } = outcome.termination {
        return Err(super::Interrupted { steps_taken }.into());
    }
    if args.check_step {
        let mut half = design.clone();
        half.run.time_step_s /= 2.0;
        let fine = Simulation::new(&half).run(&mut gearbounce::sim::NoObserver, Some(&stop))?;
        let (a, b) = (&outcome.summary, &fine.summary);
        let change = |x: f64, y: f64| 100.0 * (y - x) / x.abs().max(f64::MIN_POSITIVE);
        println!("check at half the time step ({} s):", half.run.time_step_s);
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
            for line in values.chunks(sim.contact.slices) {
                let row: Vec<String> = line.iter().map(|v| v.to_string()).collect();
                println!("{}", row.join(","));
            }
        }
    }
    Ok(())
}
