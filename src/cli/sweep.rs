//! `gearbounce sweep`: mesh-frequency sweeps at one or several loads.

use std::io::IsTerminal;
use std::path::PathBuf;

use anyhow::Result;
use clap::{Args, ValueEnum};

use gearbounce::config::Limits;
use gearbounce::output::{Completion, Format, OutputPlan};
use gearbounce::products::sweep::{SweepDetail, SweepProduct};
use gearbounce::products::{save_mcap, save_text};
use gearbounce::sweep::{
    run_sweep_with, DetailSink, Direction, PointRecord, Start, SweepPlan, SweepPoint,
};

use super::{recording_bytes, DesignArgs, McapOutput, RrdOutput};

/// Which directions to sweep.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum DirectionArg {
    /// Rising frequency.
    Up,
    /// Falling frequency.
    Down,
    /// Both, overlaid.
    Both,
}

/// Where each point starts.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum StartArg {
    /// The book's static position.
    Static,
    /// The settled state of the point before.
    Previous,
}

/// Arguments of `gearbounce sweep`.
#[derive(Debug, Args)]
pub struct SweepArgs {
    /// The design (its run.mean_load_n is used when --loads is absent).
    #[command(flatten)]
    pub design: DesignArgs,
    /// Lowest mesh frequency (Hz).
    #[arg(
        long,
        value_name = "HZ",
        default_value_t = 50.0,
        allow_hyphen_values = true
    )]
    pub from: f64,
    /// Highest mesh frequency (Hz).
    #[arg(
        long,
        value_name = "HZ",
        default_value_t = 2000.0,
        allow_hyphen_values = true
    )]
    pub to: f64,
    /// Frequency step (Hz).
    #[arg(
        long,
        value_name = "HZ",
        default_value_t = 50.0,
        allow_hyphen_values = true
    )]
    pub step: f64,
    /// Explicit frequencies instead of --from/--to/--step (Hz, comma-separated;
    /// sorted, repeats dropped).
    #[arg(
        long,
        value_name = "HZ,HZ,...",
        value_delimiter = ',',
        allow_hyphen_values = true
    )]
    pub frequencies: Vec<f64>,
    /// Mean loads (N, comma-separated; sorted, repeats dropped).
    #[arg(
        long,
        value_name = "N,N,...",
        value_delimiter = ',',
        allow_hyphen_values = true
    )]
    pub loads: Vec<f64>,
    /// Sweep direction.
    #[arg(long, value_enum, default_value_t = DirectionArg::Up)]
    pub direction: DirectionArg,
    /// Where each point starts.
    #[arg(long, value_enum, default_value_t = StartArg::Static)]
    pub start: StartArg,
    /// Write the points to this CSV.
    #[arg(long, value_name = "PATH")]
    pub csv: Option<PathBuf>,
    /// Also store every point's instants (scalar traces and interference)
    /// in the sweep's `.rrd`, under /detail/<load>N/<direction>/<frequency>Hz.
    #[arg(long)]
    pub detail: bool,
    /// The sweep recording (default: recordings/<variant>-sweep.rrd).
    #[command(flatten)]
    pub rrd: RrdOutput,
    /// The sweep's MCAP recording (default: beside the .rrd, else
    /// recordings/<variant>-sweep.mcap).
    #[command(flatten)]
    pub mcap: McapOutput,
}

/// Sorted, without repeats (NaN kept, at the end, for the plan to refuse).
fn sorted_unique(mut v: Vec<f64>) -> Vec<f64> {
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

/// The typed list of an option, for messages.
fn typed(values: &[f64]) -> String {
    values
        .iter()
        .map(|v| v.to_string())
        .collect::<Vec<_>>()
        .join(",")
}

/// Runs the command.
pub fn sweep(args: &SweepArgs, limits: &Limits) -> Result<()> {
    let design = args.design.load()?;
    let frequencies = if args.frequencies.is_empty() {
        SweepPlan::frequency_range(args.from, args.to, args.step)?
    } else {
        sorted_unique(args.frequencies.clone())
    };
    let loads = if args.loads.is_empty() {
        vec![design.run().mean_load_n()]
    } else {
        sorted_unique(args.loads.clone())
    };
    let directions = match args.direction {
        DirectionArg::Up => vec![Direction::Up],
        DirectionArg::Down => vec![Direction::Down],
        DirectionArg::Both => vec![Direction::Up, Direction::Down],
    };
    let start = match args.start {
        StartArg::Static => Start::Static,
        StartArg::Previous => Start::Previous,
    };
    let plan =
        SweepPlan::new(frequencies.clone(), loads.clone(), directions, start).map_err(|e| {
            use gearbounce::sweep::PlanError;
            let option = match &e {
                PlanError::Frequency { .. }
                | PlanError::Order {
                    what: "frequencies",
                    ..
                } if !args.frequencies.is_empty() => {
                    format!("--frequencies {}: ", typed(&args.frequencies))
                }
                PlanError::Load { .. } | PlanError::Order { what: "loads", .. } => {
                    format!("--loads {}: ", typed(&args.loads))
                }
                _ => String::new(),
            };
            anyhow::anyhow!("{option}{e}")
        })?;
    super::check_step(&design, false)?;
    if args.detail && args.rrd.no_rrd {
        anyhow::bail!("--detail goes into the sweep's .rrd, and --no-rrd writes none");
    }
    // Outputs and work, checked before any point runs.
    let mut outputs_plan = OutputPlan::new();
    outputs_plan.input(&args.design.config);
    let rrd = args
        .rrd
        .declare(&mut outputs_plan, format!("{}-sweep.rrd", design.name()));
    let mcap = args.mcap.declare(
        &mut outputs_plan,
        &args.rrd,
        format!("{}-sweep.mcap", design.name()),
    );
    let csv = args
        .csv
        .as_ref()
        .map(|p| (outputs_plan.output("--csv", p, Format::Csv), p.clone()));
    let values = design.values_per_instant();
    let detail_bytes = if args.detail {
        recording_bytes(Format::Rrd, 1, values) - (1 << 20)
    } else {
        0
    };
    let work = gearbounce::sweep::work(&design, &plan, detail_bytes)?;
    limits.check(
        &format!(
            "the sweep ({} frequencies × {} loads × {} directions, {} phase)",
            plan.frequencies_hz().len(),
            plan.loads_n().len(),
            plan.directions().len(),
            design.run().phase().as_str()
        ),
        &work,
    )?;
    // Signals from here on finish the files, even while they are opened.
    let stop = super::stop_flag();
    let mut outputs = outputs_plan.open()?;
    let config_toml = design.config_toml();
    let design_values = design.numeric_values();
    let header = SweepProduct {
        variant: design.name(),
        config_toml: &config_toml,
        design_values: &design_values,
        loads_n: plan.loads_n(),
        frequencies_hz: plan.frequencies_hz(),
        points: &[],
        detail: args.detail,
        status: "complete",
        backlash: design.mesh().backlash_m().is_some(),
    };
    // The recording is opened first so that each point's detail is written
    // as soon as the point is done, not held in memory for the whole sweep.
    let recording = match &rrd {
        Some((id, path)) => Some(SweepDetail::open(&header, outputs.take_file(*id)?, path)?),
        None => None,
    };
    let write_detail = recording.as_ref().filter(|_| args.detail).map(|rec| {
        move |p: &SweepPoint, r: &PointRecord| {
            rec.write_point(p, r)
                .map_err(|e| Box::new(e) as gearbounce::sim::ObserverError)
        }
    });
    let detail = write_detail.as_ref().map(|f| f as DetailSink);
    let bar = indicatif::ProgressBar::new(plan.len() as u64);
    if !std::io::stderr().is_terminal() {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let started = std::time::Instant::now();
    let outcome = run_sweep_with(&design, &plan, Some(&stop), &|| bar.inc(1), detail);
    bar.finish_and_clear();
    let outcome = outcome?;
    let elapsed = started.elapsed();
    let points = &outcome.points;
    println!(
        "{}: {} points ({} frequencies × {} loads × {} directions) in {:.3} s{}",
        design.name(),
        points.len(),
        plan.frequencies_hz().len(),
        plan.loads_n().len(),
        plan.directions().len(),
        elapsed.as_secs_f64(),
        if outcome.interrupted {
            format!(", interrupted: {} of {} computed", points.len(), plan.len())
        } else {
            String::new()
        }
    );
    let unsettled = points.iter().filter(|p| !p.settled).count();
    if unsettled > 0 {
        println!("  {unsettled} points did not settle (see the settled column)");
    }
    let (completion, status) = if outcome.interrupted {
        (Completion::Interrupted, "interrupted")
    } else {
        (Completion::Complete, "complete")
    };
    let product = SweepProduct {
        points,
        status,
        ..header
    };
    if let Some((id, path)) = &csv {
        save_text(&product.csv(), outputs.take_file(*id)?, path)?;
    }
    if let Some(rec) = recording {
        rec.finish(&product)?;
    }
    if let Some((id, path)) = &mcap {
        save_mcap(&product, outputs.take_file(*id)?, path)?;
    }
    let written = outputs.commit(completion, &[])?;
    super::print_written("points", &written);
    if outcome.interrupted {
        return Err(super::Interrupted::now(format!(
            "after {} of {} points",
            points.len(),
            plan.len()
        ))
        .into());
    }
    Ok(())
}
