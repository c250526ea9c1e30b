//! The command line: argument definitions and one function per command.
//! This is the application edge: library errors become `anyhow` errors
//! here, with the option the user typed as context.

mod archive;
mod modes;
mod orders;
mod run;
mod runup;
mod signals;
mod study;
mod sweep;
mod tour;

use std::path::PathBuf;

use anyhow::Result;
use clap::{Args, Parser, Subcommand};

use gearbounce::config::{self, Design, Limits, Override};
use gearbounce::output::{Format, OutputId, OutputPlan};

pub use signals::{install as install_signal_handlers, stop_flag, Interrupted};

/// Gear-pair dynamics with loss of tooth contact, recorded to rerun and MCAP files.
#[derive(Debug, Parser)]
#[command(name = "gearbounce", version, about, long_about = None)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
    /// Limits on the work of one command (checked before it starts).
    #[command(flatten)]
    pub limits: LimitArgs,
}

/// The commands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Simulate one design at one load and mesh frequency.
    Run(run::RunArgs),
    /// Run up or coast down through a band of mesh frequencies, with the
    /// order analysis of the run.
    Runup(runup::RunupArgs),
    /// The order analysis of a run-up read from a CSV table (a rig's
    /// measurement or a run-up's trace), recorded like a simulated one.
    Orders(orders::OrdersArgs),
    /// Sweep the mesh frequency at one or several loads.
    Sweep(sweep::SweepArgs),
    /// Linear analysis: natural frequencies, step advice, receptances, static TE.
    Modes(modes::ModesArgs),
    /// Describe a recording: what it is, its figures and its events.
    Inspect(archive::InspectArgs),
    /// Compare recordings of design variants, from the files alone.
    Compare(archive::CompareArgs),
    /// Run a design study: many variants of a design, swept, measured and
    /// ranked (whole, or one shard of it).
    Study(study::StudyArgs),
    /// Merge the shards of a study into the whole study's outputs.
    Merge(study::MergeArgs),
    /// Write the narrated tour for teaching: one recording, a chapter per
    /// tab, each quoting the figures of its own runs.
    Tour(tour::TourArgs),
}

/// A count given as a whole number or in scientific notation (`2e9`).
fn parse_count(s: &str) -> Result<u64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("{s:?} is not a number"))?;
    if v.is_finite() && v >= 1.0 && v <= u64::MAX as f64 {
        Ok(v.round() as u64)
    } else {
        Err(format!("{s}: must be a positive number"))
    }
}

/// The options that raise the work limits.
#[derive(Debug, Args, Clone)]
pub struct LimitArgs {
    /// Most integration steps one command may take, over all its runs and
    /// points (default 2e9).
    #[arg(long, global = true, value_name = "N", value_parser = parse_count)]
    pub max_steps: Option<u64>,
    /// Most slice evaluations (steps × slices × lines) one command may take
    /// (default 2e11, about a minute of one core).
    #[arg(long, global = true, value_name = "N", value_parser = parse_count)]
    pub max_slice_steps: Option<u64>,
    /// Most bytes one command may write, as estimated before it starts
    /// (default 4294967296, 4 GiB).
    #[arg(long, global = true, value_name = "BYTES", value_parser = parse_count)]
    pub max_output_bytes: Option<u64>,
}

impl LimitArgs {
    /// The limits, defaults where not given.
    pub fn limits(&self) -> Limits {
        let d = Limits::default();
        Limits {
            max_steps: self.max_steps.unwrap_or(d.max_steps),
            max_slice_steps: self.max_slice_steps.unwrap_or(d.max_slice_steps),
            max_output_bytes: self.max_output_bytes.unwrap_or(d.max_output_bytes),
        }
    }
}

/// The design to use: a config file, the book's two prompts, and overrides.
#[derive(Debug, Args, Clone)]
pub struct DesignArgs {
    /// Design-variant config file (TOML), e.g. configs/smith-helical.toml.
    pub config: PathBuf,
    /// Mean load (N); same as --set run.mean_load_n=N.
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    pub load: Option<String>,
    /// Mesh frequency (Hz); same as --set run.mesh_frequency_hz=HZ.
    #[arg(long, value_name = "HZ", allow_hyphen_values = true)]
    pub frequency: Option<String>,
    /// Override any config key, e.g. --set mesh.tip_relief_m=40e-6 (repeatable).
    #[arg(long = "set", value_name = "SECTION.KEY=VALUE")]
    pub set: Vec<String>,
}

impl DesignArgs {
    /// The overrides in the order they apply: `--set` first, then `--load`
    /// and `--frequency`.
    pub fn overrides(&self) -> Result<Vec<Override>> {
        let mut out = Vec::new();
        for s in &self.set {
            out.push(s.parse::<Override>()?);
        }
        if let Some(load) = &self.load {
            out.push(Override::option("--load", load, "run.mean_load_n")?);
        }
        if let Some(f) = &self.frequency {
            out.push(Override::option("--frequency", f, "run.mesh_frequency_hz")?);
        }
        Ok(out)
    }

    /// Loads and checks the design.
    pub fn load(&self) -> Result<Design> {
        let overrides = self.overrides()?;
        Ok(config::load(&self.config, &overrides)?)
    }
}

/// Where to write the rerun recording, if anywhere.
#[derive(Debug, Args, Clone)]
pub struct RrdOutput {
    /// Write the rerun recording here (default: under recordings/, named
    /// after the variant and operating point).
    #[arg(long, value_name = "PATH", conflicts_with = "no_rrd")]
    pub rrd: Option<PathBuf>,
    /// Do not write a rerun recording.
    #[arg(long)]
    pub no_rrd: bool,
}

/// Where to write the MCAP recording, if anywhere.
#[derive(Debug, Args, Clone)]
pub struct McapOutput {
    /// Write the MCAP recording here (default: beside the .rrd given with
    /// --rrd, same name; else under recordings/).
    #[arg(long, value_name = "PATH", conflicts_with = "no_mcap")]
    pub mcap: Option<PathBuf>,
    /// Do not write an MCAP recording.
    #[arg(long)]
    pub no_mcap: bool,
}

/// The output path: none when skipped, else the one given, else
/// `recordings/<default_name>`.
fn output_path(given: &Option<PathBuf>, skip: bool, default_name: String) -> Option<PathBuf> {
    (!skip).then(|| {
        given
            .clone()
            .unwrap_or_else(|| PathBuf::from("recordings").join(default_name))
    })
}

impl RrdOutput {
    /// The path to write, `recordings/<default_name>` unless told otherwise.
    pub fn path(&self, default_name: String) -> Option<PathBuf> {
        output_path(&self.rrd, self.no_rrd, default_name)
    }

    /// Declares the `.rrd` in `plan`; its id and path.
    pub fn declare(
        &self,
        plan: &mut OutputPlan,
        default_name: String,
    ) -> Option<(OutputId, PathBuf)> {
        let path = self.path(default_name)?;
        Some((plan.output("--rrd", &path, Format::Rrd), path))
    }
}

impl McapOutput {
    /// The path to write: the one given; else beside an `.rrd` given with
    /// `--rrd`, with the same name; else `recordings/<default_name>`.
    pub fn path(&self, rrd: &RrdOutput, default_name: String) -> Option<PathBuf> {
        if self.mcap.is_none() && !self.no_mcap {
            if let Some(r) = &rrd.rrd {
                return Some(r.with_extension("mcap"));
            }
        }
        output_path(&self.mcap, self.no_mcap, default_name)
    }

    /// Declares the `.mcap` in `plan`; its id and path.
    pub fn declare(
        &self,
        plan: &mut OutputPlan,
        rrd: &RrdOutput,
        default_name: String,
    ) -> Option<(OutputId, PathBuf)> {
        let path = self.path(rrd, default_name)?;
        let option = if self.mcap.is_some() {
            "--mcap"
        } else {
            "the .mcap beside --rrd"
        };
        Some((plan.output(option, &path, Format::Mcap), path))
    }
}

/// Applies the step policy of the library: an error beyond the stability
/// limit (unless allowed), a warning printed beyond the book's rule.
pub fn check_step(design: &Design, allow_unstable: bool) -> Result<()> {
    if let Some(warning) = gearbounce::linear::check_time_step(design, allow_unstable)? {
        eprintln!("warning: {warning}");
    }
    Ok(())
}

/// The estimated size (bytes) of the recordings of `instants` instants of a
/// design with `values` slices × lines per instant: generous figures from
/// measured files (book case, 100,000 steps: 271 B/instant in the `.rrd`,
/// 317 in the `.mcap`, 192 in the CSV), plus a fixed part.
pub fn recording_bytes(format: Format, instants: u64, values: usize) -> u64 {
    let values = values as u64;
    let per_instant = match format {
        Format::Rrd => 100 + 3 * values,
        Format::Mcap => 100 + 4 * values,
        _ => 220,
    };
    (1 << 20) + instants.saturating_mul(per_instant)
}

/// Prints where each file went: `recording: PATH` for a recording,
/// `<csv_label>: PATH` for a table.
pub fn print_written(csv_label: &str, paths: &[PathBuf]) {
    for p in paths {
        let recording = p.extension().is_some_and(|e| e == "rrd" || e == "mcap");
        let label = if recording { "recording" } else { csv_label };
        println!("{label}: {}", p.display());
    }
}

/// Runs the parsed command.
pub fn dispatch(cli: Cli) -> Result<()> {
    let limits = cli.limits.limits();
    match cli.command {
        Command::Run(a) => run::run(&a, &limits),
        Command::Runup(a) => runup::runup(&a, &limits),
        Command::Orders(a) => orders::orders(&a, &limits),
        Command::Sweep(a) => sweep::sweep(&a, &limits),
        Command::Modes(a) => modes::modes(&a),
        Command::Inspect(a) => archive::inspect(&a),
        Command::Compare(a) => archive::compare_files(&a),
        Command::Study(a) => study::study(&a, &limits),
        Command::Merge(a) => study::merge(&a),
        Command::Tour(a) => tour::tour(&a),
    }
}
