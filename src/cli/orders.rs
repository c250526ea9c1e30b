//! `gearbounce orders`: the order analysis of a run-up read from a table, a
//! rig's measurement or a run's own trace CSV, recorded with the same views
//! as a simulated run-up.

use std::path::PathBuf;

use anyhow::{Context as _, Result};
use clap::Args;

use gearbounce::archive::csv::{read_table, MAX_TABLE_BYTES};
use gearbounce::config::Limits;
use gearbounce::output::{Completion, OutputPlan};
use gearbounce::products::orders::OrdersProduct;
use gearbounce::products::{save_mcap, save_rrd};
use gearbounce::sim::orders::{analyse_table, OrderAnalysis, PhaseSource, TableRunup};

use super::{McapOutput, RrdOutput};

/// Most signals one table's analysis takes: each is a map and a waterfall
/// of up to 2000 windows × 512 bins in the recordings.
pub const MAX_SIGNALS: usize = 16;

/// Arguments of `gearbounce orders`.
#[derive(Debug, Args)]
pub struct OrdersArgs {
    /// A CSV table with a `time_s` column, the mesh frequency
    /// (`mesh_frequency_hz`) or a once-per-mesh tacho pulse, and signals
    /// whose names end in their unit (`contact_force_n`, `accel_m_s2`).
    pub table: PathBuf,
    /// A column to analyse (repeatable; default: every column named with a
    /// unit).
    #[arg(long = "signal", value_name = "COLUMN")]
    pub signals: Vec<String>,
    /// The column of a once-per-mesh tacho pulse to take the mesh phase
    /// from (default: `mesh_frequency_hz` when there is one, else a column
    /// whose name starts with `tacho`).
    #[arg(long, value_name = "COLUMN")]
    pub tacho: Option<String>,
    /// Pinion teeth: windows of whole pinion revolutions, and speeds in rpm.
    #[arg(long, value_name = "Z1", value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub pinion_teeth: Option<u32>,
    /// The rerun recording.
    #[command(flatten)]
    pub rrd: RrdOutput,
    /// The MCAP recording.
    #[command(flatten)]
    pub mcap: McapOutput,
}

/// ` (N pinion rpm)` after a mesh frequency, when the teeth are known.
pub(super) fn rpm(pinion_teeth: Option<u32>, mesh_hz: f64) -> String {
    match pinion_teeth {
        Some(z) => format!(" ({:.0} pinion rpm)", 60.0 * mesh_hz / f64::from(z)),
        None => String::new(),
    }
}

/// Prints the bands where the teeth were apart.
pub(super) fn print_bands(bands_hz: &[[f64; 2]]) {
    if bands_hz.is_empty() {
        println!("  the teeth stay in contact all the way");
    } else {
        let bands: Vec<String> = bands_hz
            .iter()
            .map(|b| format!("{:.0} to {:.0} Hz", b[0], b[1]))
            .collect();
        println!("  teeth apart: {}", bands.join("; "));
    }
}

/// Prints each signal's strongest tracked order and the windows.
pub(super) fn print_analysis(a: &OrderAnalysis, pinion_teeth: Option<u32>) {
    for s in &a.signals {
        let best = a
            .tracked_orders
            .iter()
            .zip(&s.tracks)
            .flat_map(|(o, t)| t.iter().enumerate().map(move |(w, v)| (*o, w, *v)))
            .max_by(|x, y| x.2.total_cmp(&y.2));
        if let Some((o, w, v)) = best {
            println!(
                "  {}: strongest tracked order {o} at {:.1} Hz{}, {v:.4}",
                s.name,
                a.speeds_hz[w],
                rpm(pinion_teeth, a.speeds_hz[w])
            );
        }
    }
    println!(
        "  order analysis: {} windows of {} meshes, orders 0 to {} by {:.4}",
        a.speeds_hz.len(),
        a.window_meshes,
        a.orders.last().copied().unwrap_or(0.0),
        1.0 / a.window_meshes as f64
    );
}

/// Prints what the analysis of a table found.
pub(super) fn print_orders(r: &TableRunup) {
    let phase = match &r.phase {
        PhaseSource::MeshFrequency => "phase from mesh_frequency_hz".to_string(),
        PhaseSource::Tacho(c) => format!("phase from the tacho pulses of {c}"),
    };
    println!(
        "{}: {} instants, {:.1} Hz{} to {:.1} Hz{}, {phase}",
        r.source,
        r.instants,
        r.from_hz,
        rpm(r.pinion_teeth, r.from_hz),
        r.to_hz,
        rpm(r.pinion_teeth, r.to_hz)
    );
    match &r.bounce_bands_hz {
        None => println!("  no contact_force_n column: no bands of the teeth apart"),
        Some(b) => print_bands(b),
    }
    print_analysis(&r.orders, r.pinion_teeth);
}

/// Runs the command.
pub fn orders(args: &OrdersArgs, limits: &Limits) -> Result<()> {
    if args.signals.len() > MAX_SIGNALS {
        anyhow::bail!(
            "--signal given {} times: at most {MAX_SIGNALS} signals are analysed at once",
            args.signals.len()
        );
    }
    let stem = args
        .table
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "table".to_string());
    let mut plan = OutputPlan::new();
    plan.input(&args.table);
    let rrd = args.rrd.declare(&mut plan, format!("{stem}-orders.rrd"));
    let mcap = args
        .mcap
        .declare(&mut plan, &args.rrd, format!("{stem}-orders.mcap"));
    plan.check()?;
    // A row is an instant: the step limit bounds the table too.
    let rows = usize::try_from(limits.max_steps).unwrap_or(usize::MAX);
    let table = read_table(&args.table, MAX_TABLE_BYTES, rows)?;
    let source = args.table.display().to_string();
    let runup = analyse_table(
        &table,
        &source,
        &args.signals,
        args.tacho.as_deref(),
        args.pinion_teeth,
    )
    .with_context(|| source.clone())?;
    if runup.orders.signals.len() > MAX_SIGNALS {
        anyhow::bail!(
            "{source}: {} columns are named with a unit; pick at most {MAX_SIGNALS} with --signal",
            runup.orders.signals.len()
        );
    }
    print_orders(&runup);
    let mut outputs = plan.open()?;
    let product = OrdersProduct {
        runup: &runup,
        variant: &stem,
    };
    if let Some((id, path)) = &rrd {
        save_rrd(&product, outputs.take_file(*id)?, path)?;
    }
    if let Some((id, path)) = &mcap {
        save_mcap(&product, outputs.take_file(*id)?, path)?;
    }
    let written = outputs.commit(Completion::Complete, &[])?;
    super::print_written("table", &written);
    Ok(())
}
