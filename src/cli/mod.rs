//! The command line: argument definitions and one function per command.
//! This is the application edge: errors become `anyhow` with context here.

mod run;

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

/// Set by Ctrl-C; long runs poll it and finish their files early.
pub fn interrupt_flag() -> Arc<AtomicBool> {
    static FLAG: std::sync::OnceLock<Arc<AtomicBool>> = std::sync::OnceLock::new();
    FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        let f = flag.clone();
        // If a handler cannot be installed, Ctrl-C simply ends the process.
        let _ = ctrlc::set_handler(move || {
            if f.swap(true, Ordering::SeqCst) {
                std::process::exit(130);
            }
            eprintln!(
                "\ninterrupted: finishing the files with what was computed (Ctrl-C again to abort)"
            );
        });
        flag
    })
    .clone()
}

/// Runs the parsed command.
pub fn dispatch(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Run(a) => run::run(&a),
    }
}
