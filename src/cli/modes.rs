//! `gearbounce modes`: the linear analysis of a design — matrices, natural
//! frequencies, mode shapes, damping, step advice, the receptance model and
//! the static transmission error.

use anyhow::Result;
use clap::Args;

use gearbounce::linear::receptance::{
    force_per_te, mean_stiffness_and_te_harmonic, static_transmission_error,
};
use gearbounce::linear::{full_contact_system, LinearSystem, ModeAnalysis};
use gearbounce::model::ContactModel;
use gearbounce::output::{Completion, OutputPlan};
use gearbounce::products::linear::LinearProduct;

use super::{DesignArgs, RrdOutput};

/// Most mesh positions of the static transmission error.
const MAX_POSITIONS: usize = 100_000;

/// Arguments of `gearbounce modes`.
#[derive(Debug, Args)]
pub struct ModesArgs {
    /// The design and load (the load sets the static mesh stiffness).
    #[command(flatten)]
    pub design: DesignArgs,
    /// Mesh positions over one cycle for the static transmission error
    /// (2 to 100000).
    #[arg(long, default_value_t = 50)]
    pub positions: u64,
    /// The recording (default: recordings/<variant>-<load>N-modes.rrd).
    #[command(flatten)]
    pub rrd: RrdOutput,
}

fn print_analysis(a: &ModeAnalysis, system: &LinearSystem) {
    println!(
        "\n{}: mesh stiffness {:.4e} N/m, mesh damping {:.4e} N·s/m",
        a.case, a.mesh_stiffness_n_per_m, a.mesh_damping_n_s_per_m
    );
    println!(
        "  stiffness matrix (N/m), coordinates [yp, yw, rθp, rθw]:{:.4e}",
        system.stiffness_n_per_m
    );
    println!("  damping matrix (N·s/m):{:.4e}", system.damping_n_s_per_m);
    println!("  mode  frequency (Hz)  damping ratio  shape [yp, yw, rθp, rθw]");
    for (i, m) in a.modes.iter().enumerate() {
        println!(
            "  {:>4}  {:>14.1}  {:>13.4}  [{:+.3}, {:+.3}, {:+.3}, {:+.3}]",
            i + 1,
            m.natural_frequency_hz,
            m.damping_ratio,
            m.shape[0],
            m.shape[1],
            m.shape[2],
            m.shape[3]
        );
    }
    println!(
        "  shortest period {:.1} µs; the book's rule (a tenth of it) {:.1} µs; semi-implicit Euler stable below {:.1} µs",
        a.shortest_period_s * 1e6,
        a.book_rule_step_s * 1e6,
        a.stability_limit_s * 1e6
    );
    println!(
        "  damping check: mesh damping × highest natural frequency / mesh stiffness = {:.3} (the book wants about 0.1 or less)",
        a.damping_check
    );
}

/// Runs the command.
pub fn modes(args: &ModesArgs) -> Result<()> {
    let design = args.design.load()?;
    if !(2..=MAX_POSITIONS as u64).contains(&args.positions) {
        anyhow::bail!(
            "--positions {}: must be a whole number from 2 to {MAX_POSITIONS} (mesh positions over one cycle)",
            args.positions
        );
    }
    let positions = args.positions as usize;
    let name = format!(
        "{}-{}N-modes.rrd",
        design.name(),
        gearbounce::config::trim_number(design.run().mean_load_n())
    );
    let mut plan = OutputPlan::new();
    plan.input(&args.design.config);
    let rrd = args.rrd.declare(&mut plan, name);
    let mut outputs = plan.open()?;
    let contact = ContactModel::new(design.mesh());
    let damping_per_stiffness =
        contact.tooth_damping_n_s_per_m2() / contact.tooth_stiffness_n_per_m2();
    let points = static_transmission_error(&design, positions);
    let (mean_k, te1) = mean_stiffness_and_te_harmonic(&points);
    let max_k = gearbounce::linear::full_contact_stiffness_n_per_m(&design);
    println!(
        "{} at {} N: masses (kg) [yp, yw, rθp, rθw] = {:?}",
        design.name(),
        design.run().mean_load_n(),
        LinearSystem::new(&design, 0.0, 0.0)
            .mass_kg
            .diagonal()
            .as_slice()
    );
    let all = full_contact_system(&design);
    if let Some(b) = design.mesh().backlash_m() {
        // A slice's two flanks cannot touch at once: their interferences
        // add up to −backlash − 2·relief, below zero.
        println!(
            "back flanks (backlash {:.1} µm): a slice touches on one flank at most, so the bound\n  with every slice in contact below still holds with the back flanks engaged\n",
            b * 1e6
        );
    }
    for (case, k, system) in [
        ("mean mesh stiffness at the static load", mean_k, None),
        (gearbounce::linear::FULL_CONTACT_CASE, max_k, None),
        (
            "every modelled slice in contact (the stability bound)",
            all.mesh_stiffness_n_per_m,
            Some(all.clone()),
        ),
    ] {
        let c = system
            .as_ref()
            .map_or(k * damping_per_stiffness, |s| s.mesh_damping_n_s_per_m);
        let system = system.unwrap_or_else(|| LinearSystem::new(&design, k, c));
        print_analysis(&ModeAnalysis::new(&design, case, k, c)?, &system);
    }
    // The teeth apart: the shafts on their bearings alone.
    let apart: Vec<String> = gearbounce::linear::campbell_lines(&design)?
        .iter()
        .filter(|l| l.case == gearbounce::linear::SEPARATED_CASE)
        .map(|l| format!("mode {} {:.1} Hz", l.mode, l.frequency_hz))
        .collect();
    println!(
        "\n{}: {} (the pair turning freely at 0 Hz left out)",
        gearbounce::linear::SEPARATED_CASE,
        apart.join(", ")
    );
    println!(
        "\ntime step {:.1} µs: {}",
        design.run().time_step_s() * 1e6,
        if design.run().time_step_s() <= gearbounce::linear::book_rule_step_s(&design)? {
            "within the book's rule"
        } else {
            "longer than the book's rule: check by halving it (run --check-step)"
        }
    );
    println!(
        "\nstatic transmission error under {} N over one mesh cycle:",
        design.run().mean_load_n()
    );
    println!("  mesh fraction  TE (µm)  mesh stiffness (N/m)  slices in contact");
    for p in &points {
        println!(
            "  {:>13.3}  {:>7.3}  {:>20.4e}  {:>17}",
            p.mesh_fraction,
            p.transmission_error_m * 1e6,
            p.mesh_stiffness_n_per_m,
            p.slices_in_contact
        );
    }
    println!("  first mesh harmonic of the TE: {:.3} µm", te1 * 1e6);
    println!(
        "\nreceptance model (section 5.1), mean mesh stiffness: dynamic mesh force per µm of TE"
    );
    println!("  frequency (Hz)  N/µm     phase (deg)  predicted force at the mesh frequency (N)");
    let c = mean_k * damping_per_stiffness;
    for f in (1..=40).map(|i| i as f64 * 50.0) {
        let h = force_per_te(&design, f, mean_k, c);
        println!(
            "  {:>14.0}  {:>7.3}  {:>11.1}  {:>10.1}",
            f,
            h.norm() * 1e-6,
            h.arg().to_degrees(),
            h.norm() * te1
        );
    }
    if let Some((id, path)) = rrd {
        // A finer frequency grid for the recorded curve.
        let fine: Vec<(f64, f64)> = (1..=400)
            .map(|i| {
                let f = i as f64 * 5.0;
                (f, force_per_te(&design, f, mean_k, c).norm() * 1e-6)
            })
            .collect();
        let product = LinearProduct {
            variant: design.name(),
            points: &points,
            lines: contact.lines(),
            slices: contact.slices(),
            receptance: &fine,
        };
        gearbounce::products::save_rrd(&product, outputs.take_file(id)?, &path)?;
        let written = outputs.commit(Completion::Complete, &[])?;
        println!();
        super::print_written("table", &written);
    }
    Ok(())
}
