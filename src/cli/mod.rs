//! The command line: argument definitions and one function per command.
//! This is the application edge: errors become `anyhow` with context here.

mod archive;
mod modes;
mod run;
mod sweep;

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use anyhow::Result;
use clap::{Args, Parser, Subcommand};

use gearbounce::config::{self, ConfigFile, Design, Override};

/// Gear-pair dynamics with loss of tooth contact, recorded to rerun and MCAP files.
#[derive(Debug, Parser)]
#[command(name = "gearbounce", version, about, long_about = None)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The commands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Simulate one design at one load and mesh frequency.
    Run(run::RunArgs),
    /// Sweep the mesh frequency at one or several loads.
    Sweep(sweep::SweepArgs),
    /// Linear analysis: natural frequencies, step advice, receptances, static TE.
    Modes(modes::ModesArgs),
    /// Describe a recording: what it is, its figures and its events.
    Inspect(archive::InspectArgs),
    /// Compare recordings of design variants, from the files alone.
    Compare(archive::CompareArgs),
}

/// The design to use: a config file, the book's two prompts, and overrides.
#[derive(Debug, Args, Clone)]
pub struct DesignArgs {
    /// Design-variant config file (TOML), e.g. configs/smith-helical.toml.
    pub config: PathBuf,
    /// Mean load (N); same as --set run.mean_load_n=N.
    #[arg(long, value_name = "N")]
    pub load: Option<f64>,
    /// Mesh frequency (Hz); same as --set run.mesh_frequency_hz=HZ.
    #[arg(long, value_name = "HZ")]
    pub frequency: Option<f64>,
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
        if let Some(load) = self.load {
            out.push(format!("run.mean_load_n={load:?}").parse()?);
        }
        if let Some(f) = self.frequency {
            out.push(format!("run.mesh_frequency_hz={f:?}").parse()?);
        }
        Ok(out)
    }

    /// Loads and checks the design.
    pub fn load(&self) -> Result<(Design, ConfigFile)> {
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
}

/// Refuses a time step beyond the stability limit of the semi-implicit
/// Euler scheme (every slice in contact, the stiffest mesh) unless allowed,
/// and warns beyond the book's rule of a tenth of the shortest period.
pub fn check_step(design: &Design, allow_unstable: bool) -> Result<()> {
    let dt = design.run.time_step_s;
    if !allow_unstable && !gearbounce::linear::step_is_stable(design, dt) {
        let limit = gearbounce::linear::stable_step_limit_s(design);
        anyhow::bail!(
            "run.time_step_s = {dt:e} s is beyond the stability limit of the stepping scheme, {limit:.3e} s (every slice in contact); use a smaller step, or --allow-unstable-step to run anyway"
        );
    }
    let advice = gearbounce::linear::book_rule_step_s(design);
    if dt > advice {
        eprintln!(
            "warning: run.time_step_s = {dt:e} s is longer than a tenth of the shortest natural period in full contact ({advice:.3e} s, the book's rule); check by halving it"
        );
    }
    Ok(())
}

/// A run stopped by Ctrl-C after finishing its files; the process exits
/// with status 130, as an interrupted command does.
#[derive(Debug, thiserror::Error)]
#[error("interrupted after {steps_taken} steps; the files hold what was computed and say so")]
pub struct Interrupted {
    /// Steps computed before the interruption.
    pub steps_taken: u64,
}

/// Set by Ctrl-C; long runs poll it and finish their files early. A second
/// Ctrl-C ends the process at once with status 130.
///
/// The handler runs in the signal itself (no thread to start, which costs
/// about 40 µs here, a few percent of a short sweep), so it does only what
/// is safe there: an atomic swap, a `write` to standard error, `_exit`.
pub fn interrupt_flag() -> Arc<AtomicBool> {
    static FLAG: std::sync::OnceLock<Arc<AtomicBool>> = std::sync::OnceLock::new();
    FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        let f = flag.clone();
        const NOTICE: &[u8] =
            b"\ninterrupted: finishing the files with what was computed (Ctrl-C again to abort)\n";
        // If a handler cannot be installed, Ctrl-C simply ends the process.
        // SAFETY: the action only swaps an atomic, writes a static buffer
        // with `write(2)` and calls `_exit`, all async-signal-safe.
        let _ = unsafe {
            signal_hook::low_level::register(signal_hook::consts::SIGINT, move || {
                if f.swap(true, Ordering::SeqCst) {
                    signal_hook::low_level::exit(130);
                }
                libc::write(2, NOTICE.as_ptr().cast(), NOTICE.len());
            })
        };
        flag
    })
    .clone()
}

/// Runs the parsed command.
pub fn dispatch(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Run(a) => run::run(&a),
        Command::Sweep(a) => sweep::sweep(&a),
        Command::Modes(a) => modes::modes(&a),
        Command::Inspect(a) => archive::inspect(&a),
        Command::Compare(a) => archive::compare_files(&a),
    }
}
