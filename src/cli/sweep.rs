//! `gearbounce sweep`: mesh-frequency sweeps at one or several loads.

use std::io::{IsTerminal, Write};
use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::{Args, ValueEnum};

use gearbounce::config;
use gearbounce::record::sweep_mcap::write_sweep_mcap;
use gearbounce::record::sweep_rrd::SweepRecording;
use gearbounce::sweep::{
    run_sweep_with, DetailSink, Direction, PointRecord, Start, SweepPlan, SweepPoint, CSV_COLUMNS,
};

use super::{DesignArgs, McapOutput, RrdOutput};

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
    #[arg(long, value_name = "HZ", default_value_t = 50.0)]
    pub from: f64,
    /// Highest mesh frequency (Hz).
    #[arg(long, value_name = "HZ", default_value_t = 2000.0)]
    pub to: f64,
    /// Frequency step (Hz).
    #[arg(long, value_name = "HZ", default_value_t = 50.0)]
    pub step: f64,
    /// Explicit frequencies instead of --from/--to/--step (Hz, comma-separated).
    #[arg(long, value_name = "HZ,HZ,...", value_delimiter = ',')]
    pub frequencies: Vec<f64>,
    /// Mean loads (N, comma-separated).
    #[arg(long, value_name = "N,N,...", value_delimiter = ',')]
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

/// Runs the command.
pub fn sweep(args: &SweepArgs) -> Result<()> {
    let (design, file) = args.design.load()?;
    let mut frequencies = if args.frequencies.is_empty() {
        SweepPlan::frequency_range(args.from, args.to, args.step)?
    } else {
        args.frequencies.clone()
    };
    frequencies.sort_by(f64::total_cmp);
    frequencies.dedup();
    let loads = if args.loads.is_empty() {
        vec![design.run.mean_load_n]
    } else {
        args.loads.clone()
    };
    let plan = SweepPlan {
        frequencies_hz: frequencies.clone(),
        loads_n: loads.clone(),
        directions: match args.direction {
            DirectionArg::Up => vec![Direction::Up],
            DirectionArg::Down => vec![Direction::Down],
            DirectionArg::Both => vec![Direction::Up, Direction::Down],
        },
        start: match args.start {
            StartArg::Static => Start::Static,
            StartArg::Previous => Start::Previous,
        },
    };
    super::check_step(&design, false)?;
    let bar = indicatif::ProgressBar::new(plan.len() as u64);
    if !std::io::stderr().is_terminal() {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    if args.detail && args.rrd.no_rrd {
        eprintln!("warning: --detail goes into the sweep's .rrd, and --no-rrd writes none");
    }
    let config_toml = config::to_toml(&file);
    // The recording is opened first so that each point's detail is written
    // as soon as the point is done, not held in memory for the whole sweep.
    let recording = match args.rrd.path(format!("{}-sweep.rrd", design.name)) {
        Some(path) => Some(SweepRecording::create(
            &path,
            &design.name,
            &config_toml,
            &loads,
            args.detail,
        )?),
        None => None,
    };
    let write_detail = recording.as_ref().filter(|_| args.detail).map(|rec| {
        move |p: &SweepPoint, r: &PointRecord| rec.write_point(p, r).map_err(|e| e.to_string())
    });
    let detail = write_detail.as_ref().map(|f| f as DetailSink);
    let started = std::time::Instant::now();
    let stop = super::interrupt_flag();
    let points = run_sweep_with(&design, &plan, Some(&stop), &|| bar.inc(1), detail)?;
    bar.finish_and_clear();
    let elapsed = started.elapsed();
    println!(
        "{}: {} points ({} frequencies × {} loads × {} directions) in {:.3} s",
        design.name,
        points.len(),
        frequencies.len(),
        loads.len(),
        plan.directions.len(),
        elapsed.as_secs_f64()
    );
    let unsettled = points.iter().filter(|p| !p.settled).count();
    if unsettled > 0 {
        println!("  {unsettled} points did not settle (see the settled column)");
    }
    if let Some(path) = &args.csv {
        let mut out = String::from(CSV_COLUMNS);
        out.push('\n');
        for p in &points {
            out.push_str(&p.csv_row());
            out.push('\n');
        }
        let part = gearbounce::record::PartialFile::new(path)?;
        let mut f = std::fs::File::create(part.temp_path())
            .with_context(|| format!("{}", path.display()))?;
        f.write_all(out.as_bytes())?;
        drop(f);
        println!("points: {}", part.commit()?.display());
    }
    if let Some(rec) = recording {
        let written = rec.finish(&points, &loads, &frequencies)?;
        println!("recording: {}", written.display());
    }
    if let Some(path) = args
        .mcap
        .path(&args.rrd, format!("{}-sweep.mcap", design.name))
    {
        let written = write_sweep_mcap(
            &path,
            &design.name,
            &config_toml,
            &config::numeric_values(&file),
            &points,
            &loads,
            &frequencies,
        )?;
        println!("recording: {}", written.display());
    }
    Ok(())
}
