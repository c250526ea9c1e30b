//! `gearbounce runup`: a run-up or coast-down of one design through a band
//! of mesh frequencies, recorded step by step with its order analysis.

use std::path::PathBuf;

use anyhow::{Context as _, Result};
use clap::Args;

use gearbounce::config::{Limits, Teeth};
use gearbounce::record::RecordingMeta;
use gearbounce::sim::runup::Runup;
use gearbounce::sim::{RunSummary, Termination};

use super::run::{record, Recorded};
use super::{DesignArgs, McapOutput, RrdOutput};

/// Arguments of `gearbounce runup`.
#[derive(Debug, Args)]
pub struct RunupArgs {
    /// The design and load (its mesh frequency is replaced by the ramp's).
    #[command(flatten)]
    pub design: DesignArgs,
    /// Mesh frequency at the start (Hz).
    #[arg(long, value_name = "HZ", allow_hyphen_values = true)]
    pub from: f64,
    /// Mesh frequency at the end (Hz): below --from for a coast-down.
    #[arg(long, value_name = "HZ", allow_hyphen_values = true)]
    pub to: f64,
    /// Length of the ramp (s of simulated time).
    #[arg(long, value_name = "S", allow_hyphen_values = true)]
    pub seconds: f64,
    /// Write the per-step trace to this CSV file (with the mesh frequency,
    /// and the shaft speeds in rpm when the teeth are numbered).
    #[arg(long, value_name = "PATH")]
    pub csv: Option<PathBuf>,
    /// The rerun recording.
    #[command(flatten)]
    pub rrd: RrdOutput,
    /// The MCAP recording.
    #[command(flatten)]
    pub mcap: McapOutput,
    /// Run even if the time step is beyond the stability limit of the
    /// stepping scheme.
    #[arg(long)]
    pub allow_unstable_step: bool,
    /// The tab the recording opens on: run, orders, or with numbered teeth
    /// pinion-teeth or wheel-teeth.
    #[arg(long, value_name = "TAB")]
    pub open_tab: Option<String>,
}

/// The default name of a run-up's recordings.
fn stem(variant: &str, load_n: f64, from_hz: f64, to_hz: f64, seconds: f64) -> String {
    let n = gearbounce::config::trim_number;
    format!(
        "{variant}-{}N-runup-{}-{}Hz-{}s",
        n(load_n),
        n(from_hz),
        n(to_hz),
        n(seconds)
    )
}

/// Prints a run-up's figures: the ramp, where the teeth parted, the peak
/// and the strongest order.
fn print_runup(r: &Runup, teeth: Option<Teeth>, summary: &RunSummary, termination: Termination) {
    let d = r.design();
    let what = if r.to_hz() >= r.from_hz() {
        "run-up"
    } else {
        "coast-down"
    };
    let z = teeth.map(|t| t.pinion());
    let rpm = |f: f64| super::orders::rpm(z, f);
    println!(
        "{} at {} N, {what} {} Hz{} to {} Hz{} in {} s: {} steps of {} s, {}",
        d.name(),
        d.run().mean_load_n(),
        r.from_hz(),
        rpm(r.from_hz()),
        r.to_hz(),
        rpm(r.to_hz()),
        r.seconds(),
        summary.steps,
        d.run().time_step_s(),
        termination.as_str()
    );
    println!(
        "  speed imposed, torque held: accelerating the heavier inertia at this rate would take {:.0} N along the line of action ({:.1} % of the mean load), left out",
        r.inertia_force_n(),
        100.0 * r.inertia_force_n() / d.run().mean_load_n()
    );
    let Some(u) = &summary.runup else {
        return;
    };
    super::orders::print_bands(&u.bounce_bands_hz);
    println!(
        "  loss-of-contact events: {}, time out of contact {:.1} %",
        summary.loss_of_contact_events,
        100.0 * summary.loss_of_contact_fraction
    );
    println!(
        "  peak contact force after settling: {:.1} N at {:.1} Hz{}",
        u.max_contact_force_n,
        u.max_force_frequency_hz,
        rpm(u.max_force_frequency_hz)
    );
    if let Some(a) = &u.orders {
        super::orders::print_analysis(a, z);
    } else if let Some(why) = &u.orders_error {
        println!("  no order analysis: {why}");
    }
}

/// Runs the command.
pub fn runup(args: &RunupArgs, limits: &Limits) -> Result<()> {
    let design = args.design.load()?;
    if args.design.frequency.is_some() {
        anyhow::bail!(
            "--frequency: a run-up takes its mesh frequencies from --from and --to, not --frequency"
        );
    }
    let r = Runup::new(&design, args.from, args.to, args.seconds)
        .with_context(|| format!("{}: the run-up", args.design.config.display()))?;
    let layout = gearbounce::record::rrd::RunLayout {
        backlash: design.mesh().backlash_m().is_some(),
        teeth: design.teeth().is_some(),
        ramp: true,
    };
    let tabs = gearbounce::record::rrd::run_tabs(layout);
    if let Some(t) = &args.open_tab {
        if !tabs.contains(&t.as_str()) {
            anyhow::bail!(
                "--open-tab {t}: this run-up's recording has the tabs {}",
                tabs.join(", ")
            );
        }
    }
    // The step's stability does not depend on the speed: one check.
    super::check_step(r.design(), args.allow_unstable_step)?;
    let mut meta = RecordingMeta::of(r.design());
    meta.first_tab = Some(
        args.open_tab
            .clone()
            .unwrap_or_else(|| "orders".to_string()),
    );
    meta.ramp = true;
    let teeth = design.teeth();
    record(
        Recorded {
            design: r.design(),
            sim: r.simulation(),
            config: &args.design.config,
            stem: stem(
                design.name(),
                design.run().mean_load_n(),
                args.from,
                args.to,
                args.seconds,
            ),
            csv: args.csv.as_ref(),
            pattern_csv: None,
            rrd: &args.rrd,
            mcap: &args.mcap,
            meta,
            extra_work: None,
            what: format!(
                "the run-up (--seconds {} at run.time_step_s = {}: {} steps)",
                args.seconds,
                design.run().time_step_s(),
                r.steps()
            ),
        },
        limits,
        None,
        &|summary, termination| print_runup(&r, teeth, summary, termination),
    )?;
    Ok(())
}
