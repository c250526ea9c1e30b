//! `gearbounce tour`: the narrated tour for teaching, one recording with a
//! chapter per tab, from real runs of the configs.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use gearbounce::output::{Completion, Format, OutputPlan};
use gearbounce::products::save_rrd;
use gearbounce::products::tour::TourProduct;

/// Arguments of `gearbounce tour`.
#[derive(Debug, Args)]
pub struct TourArgs {
    /// Folder of the recording `tour.rrd`.
    #[arg(long, value_name = "DIR", default_value = "recordings/tour")]
    pub out: PathBuf,
    /// Folder of the configs the chapters run (smith-helical.toml,
    /// aligned.toml, spur-no-helix.toml, runup.toml, pitch-errors.toml).
    #[arg(long, value_name = "DIR", default_value = "configs")]
    pub configs: PathBuf,
    /// The chapter the recording opens on (its tabs start there and wrap
    /// round).
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub open_chapter: usize,
}

/// Runs the command.
pub fn tour(args: &TourArgs) -> Result<()> {
    if args.out.exists() && !args.out.is_dir() {
        anyhow::bail!(
            "--out {}: it exists and is not a folder",
            args.out.display()
        );
    }
    let path = args.out.join("tour.rrd");
    let mut plan = OutputPlan::new();
    let id = plan.output("--out", &path, Format::Rrd);
    plan.check()?;
    let started = std::time::Instant::now();
    let mut tour = TourProduct::build(&args.configs)?;
    if !(1..=tour.chapters.len()).contains(&args.open_chapter) {
        anyhow::bail!(
            "--open-chapter {}: the tour has chapters 1 to {}",
            args.open_chapter,
            tour.chapters.len()
        );
    }
    tour.open_chapter = args.open_chapter;
    let ran = started.elapsed().as_secs_f64();
    std::fs::create_dir_all(&args.out)
        .map_err(|e| anyhow::anyhow!("--out {}: {e}", args.out.display()))?;
    let mut outputs = plan.open()?;
    save_rrd(&tour, outputs.take_file(id)?, &path)?;
    let written = outputs.commit(Completion::Complete, &[])?;
    println!(
        "tour: {} chapters, their runs in {ran:.2} s, written in {:.2} s",
        tour.chapters.len(),
        started.elapsed().as_secs_f64()
    );
    for t in tour.titles() {
        println!("  {t}");
    }
    super::print_written("table", &written);
    Ok(())
}
