//! `gearbounce inspect` and `gearbounce compare`: archived recordings read
//! back from the files alone.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;

use gearbounce::archive::compare::{compare, load, Comparison, EventMatch};
use gearbounce::archive::{self, Archived, ArchivedRun, ReadOptions, DEFAULT_MAX_FILE_BYTES};
use gearbounce::output::{Completion, Format, OutputPlan};
use gearbounce::products::overlay::{OverlayProduct, TracksOverlayProduct};
use gearbounce::schema::TraceRow;

/// Arguments of `gearbounce inspect`.
#[derive(Debug, Args)]
pub struct InspectArgs {
    /// A `.rrd` or `.mcap` recording (a run, a sweep or a study; a study
    /// folder stands for its recording).
    pub file: PathBuf,
    /// Print the lines × slices interference (µm) at an impact: N for the
    /// drive-flank impact ending loss-of-contact event N, BN for back-flank
    /// impact N (both 1-based, as the listing numbers them).
    #[arg(long, value_name = "N|BN", value_parser = parse_event)]
    pub event: Option<EventRef>,
    /// Print what each entity costs on disk (`.rrd` only), per step and in all.
    #[arg(long)]
    pub sizes: bool,
    /// Largest file read (bytes; default 4294967296, 4 GiB).
    #[arg(long, value_name = "BYTES", default_value_t = DEFAULT_MAX_FILE_BYTES)]
    pub max_file_bytes: u64,
}

/// Arguments of `gearbounce compare`.
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// Two or more recordings: all runs, all sweeps or all studies (`.rrd`
    /// or `.mcap`; a study folder stands for its recording).
    #[arg(required = true, num_args = 2..)]
    pub files: Vec<PathBuf>,
    /// Print the comparison as JSON instead of tables.
    #[arg(long)]
    pub json: bool,
    /// Also write a recording with the runs overlaid in the same plots.
    #[arg(long, value_name = "OUT")]
    pub rrd: Option<PathBuf>,
    /// Largest file read (bytes; default 4294967296, 4 GiB).
    #[arg(long, value_name = "BYTES", default_value_t = DEFAULT_MAX_FILE_BYTES)]
    pub max_file_bytes: u64,
}

/// An impact named on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EventRef {
    /// The impact that ends loss-of-contact event N (1-based).
    Drive(usize),
    /// Back-flank impact N (1-based).
    Back(usize),
}

fn parse_event(text: &str) -> std::result::Result<EventRef, String> {
    let (back, digits) = match text.strip_prefix(['B', 'b']) {
        Some(rest) => (true, rest),
        None => (false, text),
    };
    let n: usize = digits.parse().ok().filter(|&n| n >= 1).ok_or_else(|| {
        format!("{text:?} is not an event: give N (1, 2, …) for loss-of-contact event N, or BN (B1, B2, …) for back-flank impact N")
    })?;
    Ok(if back {
        EventRef::Back(n)
    } else {
        EventRef::Drive(n)
    })
}

/// A study folder stands for its recording (`study.rrd`, else
/// `study.mcap`); any other path is itself.
pub fn study_recording(path: &std::path::Path) -> PathBuf {
    if path.is_dir() {
        for name in ["study.rrd", "study.mcap"] {
            let p = path.join(name);
            if p.is_file() {
                return p;
            }
        }
    }
    path.to_path_buf()
}

/// Prints a study: what it is, its counts and its best designs.
fn print_study(file: &std::path::Path, s: &gearbounce::study::StudySummary) {
    use gearbounce::study::DesignStatus;
    let count = |f: fn(&DesignStatus) -> bool| s.designs.iter().filter(|d| f(&d.status)).count();
    println!(
        "{}: gearbounce study {} of {}, {} (study hash {})",
        file.display(),
        s.name,
        s.variant,
        s.status,
        &s.hash[..s.hash.len().min(16)]
    );
    if !s.description.trim().is_empty() {
        println!("  {}", s.description.trim().replace('\n', "\n  "));
    }
    println!(
        "  {} designs: {} evaluated, {} rejected, {} failed; {} loads × {} frequencies each",
        s.designs.len(),
        count(|x| matches!(x, DesignStatus::Ok)),
        count(|x| matches!(x, DesignStatus::Rejected(_))),
        count(|x| matches!(x, DesignStatus::Failed(_))),
        s.loads_n.len(),
        s.frequencies_hz.len()
    );
    println!("  factors: {}", s.factors.join(", "));
    println!(
        "  ranked by {} ({})",
        s.objective,
        if s.minimize {
            "smallest first"
        } else {
            "largest first"
        }
    );
    let mut ranked: Vec<&gearbounce::study::DesignSummary> =
        s.designs.iter().filter(|d| d.rank.is_some()).collect();
    ranked.sort_by_key(|d| d.rank);
    println!(
        "  rank  design  {:<14}  worst DF  bounce  factors",
        s.objective.chars().take(14).collect::<String>()
    );
    for d in ranked.iter().take(10) {
        let m = d.metrics.as_ref();
        println!(
            "  {:>4}  {:>6}  {:>14}  {:>8.3}  {:>5.0} %  {}",
            d.rank.unwrap_or(0),
            d.design,
            m.and_then(|m| m.get(&s.objective, &s.loads_n))
                .map_or("–".to_string(), |v| format!("{v:.4}")),
            m.map_or(f64::NAN, |m| m.worst_dynamic_factor),
            100.0 * m.map_or(f64::NAN, |m| m.bounce_fraction),
            s.factors
                .iter()
                .zip(&d.values)
                .map(|(k, v)| format!("{k}={v}"))
                .collect::<Vec<_>>()
                .join(" ")
        );
    }
    for d in s
        .designs
        .iter()
        .filter(|d| d.status != DesignStatus::Ok)
        .take(5)
    {
        println!("  design {}: {}", d.design, d.status.as_text());
    }
}

/// Prints one interference array (µm), a row per contact line.
fn print_pattern(pattern: &[f32], slices: usize) {
    for line in pattern.chunks(slices.max(1)) {
        let row: Vec<String> = line.iter().map(|v| format!("{v:.1}")).collect();
        println!("{}", row.join(","));
    }
}

fn design_value(run: &ArchivedRun, key: &str) -> f64 {
    run.design
        .iter()
        .find(|(k, _)| k == key)
        .map_or(f64::NAN, |(_, v)| *v)
}

/// Prints the disk cost of each entity of an `.rrd`, and of the scalar
/// traces plus the interference array together.
fn print_sizes(file: &std::path::Path, max_file_bytes: u64) -> Result<()> {
    use gearbounce::schema::{INTERFERENCE, SCALAR_TRACES};
    if file.extension().is_some_and(|e| e == "mcap") {
        anyhow::bail!(
            "{}: --sizes reads the chunk manifest of an .rrd; an .mcap mixes channels in its chunks",
            file.display()
        );
    }
    let sizes = archive::rrd::entity_sizes(file, max_file_bytes)?;
    let total: u64 = std::fs::metadata(file)?.len();
    let steps = sizes
        .iter()
        .find(|e| e.entity == SCALAR_TRACES[0].path)
        .map_or(0, |e| e.rows);
    let per_step = |b: u64| {
        if steps == 0 {
            "-".to_string()
        } else {
            format!("{:.1}", b as f64 / steps as f64)
        }
    };
    println!("{}: {} bytes, {} steps", file.display(), total, steps);
    println!("  entity                                   chunks      rows  bytes on disk  B/step  uncompressed");
    for e in &sizes {
        println!(
            "  {:<38} {:>7} {:>9} {:>14} {:>7} {:>13}",
            e.entity,
            e.chunks,
            e.rows,
            e.bytes_on_disk,
            per_step(e.bytes_on_disk),
            e.bytes_uncompressed
        );
    }
    let core: u64 = sizes
        .iter()
        .filter(|e| e.entity == INTERFERENCE || SCALAR_TRACES.iter().any(|t| t.path == e.entity))
        .map(|e| e.bytes_on_disk)
        .sum();
    println!(
        "  scalar traces + interference: {} bytes, {} B/step; whole file {} B/step",
        core,
        per_step(core),
        per_step(total)
    );
    Ok(())
}

/// The per-tooth table and the strongest sidebands of a run whose teeth
/// are numbered.
fn print_teeth(t: &gearbounce::sim::TeethSummary, back: bool) {
    use gearbounce::sim::shaft::Gear;
    let g = |a: u64, b: u64| -> u64 {
        let (mut x, mut y) = (a, b);
        while y != 0 {
            (x, y) = (y, x % y);
        }
        x
    };
    let (z1, z2) = (u64::from(t.pinion_teeth), u64::from(t.wheel_teeth));
    println!(
        "  teeth: {z1} on the pinion, {z2} on the wheel (a hunting period of {} meshes); per tooth, after settling:",
        z1 / g(z1, z2) * z2
    );
    for gear in [Gear::Pinion, Gear::Wheel] {
        let rows = t.per_tooth.of(gear);
        let hardest = t.per_tooth.hardest(gear).map(|s| s.tooth);
        let hardest_release = t.per_tooth.hardest_release(gear).map(|s| s.tooth);
        let back_head = if back {
            "  back impacts  peak back force (N)"
        } else {
            ""
        };
        println!(
            "  {:>6} tooth  impacts  peak load (N)  peak force after impact (N)  time apart (ms)  peak force after its release (N){back_head}",
            gear.as_str()
        );
        for r in rows {
            let back_cols = if back {
                format!("  {:>12}  {:>19.0}", r.back_impacts, r.back_peak_force_n)
            } else {
                String::new()
            };
            let marks = [
                (hardest, "hardest striker"),
                (hardest_release, "hardest impact after its release"),
            ]
            .iter()
            .filter(|(tooth, _)| *tooth == Some(r.tooth))
            .map(|(_, mark)| *mark)
            .collect::<Vec<_>>()
            .join(", ");
            println!(
                "  {:>12}  {:>7}  {:>13.0}  {:>27.0}  {:>15.3}  {:>31.0}{back_cols}{}",
                r.tooth,
                r.impacts,
                r.peak_load_n,
                r.peak_force_n,
                r.time_apart_s * 1e3,
                r.release_peak_force_n,
                if marks.is_empty() {
                    String::new()
                } else {
                    format!("  <- {marks}")
                }
            );
        }
    }
    if !t.sidebands.is_empty() {
        println!("  strongest sidebands of the contact force (mesh harmonic ± shaft orders):");
        println!("    sideband                      frequency (Hz)  contact force (N)  bearing force (N)");
        for b in &t.sidebands {
            println!(
                "    {:<28}  {:>14.2}  {:>17.2}  {:>17.2}",
                b.label, b.frequency_hz, b.force_n, b.bearing_n
            );
        }
    }
}

/// Runs `inspect`.
pub fn inspect(args: &InspectArgs) -> Result<()> {
    if args.sizes {
        return print_sizes(&args.file, args.max_file_bytes);
    }
    let options = ReadOptions {
        max_file_bytes: args.max_file_bytes,
        ..ReadOptions::ALL
    };
    let file = study_recording(&args.file);
    match archive::open_with(&file, options)? {
        Archived::Study(s) => {
            if args.event.is_some() {
                anyhow::bail!(
                    "{}: --event applies to run recordings; this is a study",
                    file.display()
                );
            }
            print_study(&file, &s);
        }
        Archived::Sweep(s) => {
            if args.event.is_some() {
                anyhow::bail!(
                    "{}: --event applies to run recordings; this is a sweep",
                    args.file.display()
                );
            }
            println!(
                "{}: gearbounce sweep recording of {}, {}{} (gearbounce {})",
                args.file.display(),
                s.variant,
                s.status,
                if s.truncated {
                    ", truncated (the file ends before its footer: it was cut short)"
                } else {
                    ""
                },
                s.gearbounce_version
            );
            println!("  {} points", s.points.len());
            if s.detail {
                println!(
                    "  every point's instants are stored too, under /detail/<load>N/<direction>/<frequency>Hz (sim_time timeline)"
                );
            }
            println!("  frequency (Hz)  load (N)  direction  peak force (N)  dynamic factor  out of contact  events  settled");
            for p in &s.points {
                println!(
                    "  {:>14.2}  {:>8.0}  {:>9}  {:>14.1}  {:>14.3}  {:>13.1} %  {:>6}  {}",
                    p.mesh_frequency_hz,
                    p.mean_load_n,
                    p.direction.as_str(),
                    p.max_contact_force_n,
                    p.dynamic_factor,
                    100.0 * p.loss_of_contact_fraction,
                    p.loss_of_contact_events,
                    p.settled
                );
            }
        }
        Archived::Run(r) => {
            let s = &r.summary;
            println!(
                "{}: gearbounce {} recording, {}{}",
                args.file.display(),
                r.kind,
                r.status,
                if r.truncated {
                    ", truncated (the file ends before its footer: it was cut short)"
                } else {
                    ""
                }
            );
            println!(
                "  variant {} at {} N, {} Hz (simulated {:.3} Hz); written by gearbounce {}{}",
                r.variant,
                design_value(&r, "run_mean_load_n"),
                design_value(&r, "run_mesh_frequency_hz"),
                s.simulated_frequency_hz,
                r.gearbounce_version,
                if r.rerun_version.is_empty() {
                    String::new()
                } else {
                    format!(" with rerun {}", r.rerun_version)
                }
            );
            println!(
                "  {} steps of {} s ({} instants recorded)",
                s.steps,
                s.time_step_s,
                r.rows.len()
            );
            println!(
                "  peak contact force after settling: {:.1} N",
                s.max_contact_force_n
            );
            println!("  dynamic factor: {:.3}", s.dynamic_factor);
            println!(
                "  time out of contact: {:.1} %",
                100.0 * s.loss_of_contact_fraction
            );
            println!(
                "  pinion bearing force, peak to peak: {:.2} N",
                s.pinion_bearing_force_pp_n
            );
            println!("  loss-of-contact events: {}", s.loss_of_contact_events);
            if let Some(p) = &s.flank_pattern {
                let flanks = std::iter::once(("drive", Some(&p.drive)))
                    .chain(p.back.as_ref().map(|b| ("back", Some(b))));
                for (flank, cells) in flanks {
                    match cells.and_then(|c| p.centre(c)) {
                        Some(c) => println!(
                            "  contact pattern on the {flank} flank ({} slices × {} bins of {:.3} mm, after settling): load centre {:+.2} mm across the face, {:+.2} mm along the path; largest cell peak load {:.0} N; {:.1} % of the load beyond the relief start (±{:.2} mm)",
                            p.slices(),
                            p.bins(),
                            p.bin_width_mm,
                            c.face_mm,
                            c.path_mm,
                            c.peak_load_n,
                            100.0 * cells.map_or(0.0, |x| p.share_beyond(x, p.relief_start_mm)),
                            p.relief_start_mm
                        ),
                        None => println!("  contact pattern on the {flank} flank: it carried no load after settling"),
                    }
                }
            }
            if let Some(u) = &s.runup {
                let z = design_value(&r, "pinion_teeth");
                let z = (z.is_finite() && z >= 1.0).then_some(z as u32);
                let rpm = |f: f64| super::orders::rpm(z, f);
                println!(
                    "  {} from {} Hz{} to {} Hz{} in {} s; peak contact force {:.1} N at {:.1} Hz{}",
                    if u.to_hz >= u.from_hz { "run-up" } else { "coast-down" },
                    u.from_hz,
                    rpm(u.from_hz),
                    u.to_hz,
                    rpm(u.to_hz),
                    u.seconds,
                    u.max_contact_force_n,
                    u.max_force_frequency_hz,
                    rpm(u.max_force_frequency_hz)
                );
                super::orders::print_bands(&u.bounce_bands_hz);
                match (&u.orders, &u.orders_error) {
                    (Some(a), _) => super::orders::print_analysis(a, z),
                    (None, Some(why)) => println!("  no order analysis: {why}"),
                    (None, None) => {}
                }
                if !u.campbell.is_empty() {
                    let lines: Vec<String> = u
                        .campbell
                        .iter()
                        .map(|c| format!("{:.0} Hz ({})", c.frequency_hz, c.case))
                        .collect();
                    println!(
                        "  natural frequencies drawn across the waterfall: {}",
                        lines.join(", ")
                    );
                }
            }
            let pair = |p: Option<gearbounce::model::ToothPair>| {
                p.map_or("-".to_string(), |p| format!("{}/{}", p.pinion, p.wheel))
            };
            if !s.events.is_empty() {
                let teeth_head = if s.teeth.is_some() {
                    "  lost by (pinion/wheel)  struck by (pinion/wheel)"
                } else {
                    ""
                };
                println!("     #  start (ms)  duration (ms)  deepest separation (µm)  impact velocity (mm/s)  peak force after impact (N){teeth_head}");
                for (i, e) in s.events.iter().enumerate() {
                    let teeth = if s.teeth.is_some() {
                        format!("  {:>22}  {:>24}", pair(e.lost_pair), pair(e.impact_pair))
                    } else {
                        String::new()
                    };
                    println!(
                        "  {:>4}  {:>10.3}  {:>13.3}  {:>23.2}  {:>22}  {:>27}{teeth}",
                        i + 1,
                        e.start_time_s * 1e3,
                        e.duration_s * 1e3,
                        e.deepest_separation_m * 1e6,
                        e.impact_velocity_m_per_s
                            .map_or("(open)".to_string(), |v| format!("{:.1}", v * 1e3)),
                        e.peak_force_after_impact_n
                            .map_or("(open)".to_string(), |f| format!("{f:.0}"))
                    );
                }
            }
            if let Some(t) = &s.teeth {
                print_teeth(t, s.back_flank.is_some());
            }
            if let Some(back) = &s.back_flank {
                println!(
                    "  back flanks (backlash {:.1} µm): {} impacts, peak back-flank force {:.0} N, in contact {:.1} % of the time",
                    back.backlash_m * 1e6,
                    back.impacts,
                    back.max_force_n,
                    100.0 * back.contact_fraction
                );
                if !back.events.is_empty() {
                    println!("     #  impact (ms)  release (ms)  closing velocity (mm/s)  peak back-flank force (N)");
                    for (i, e) in back.events.iter().enumerate() {
                        println!(
                            "  {:>4}  {:>11.3}  {:>12}  {:>23.1}  {:>25.0}",
                            format!("B{}", i + 1),
                            e.impact_time_s * 1e3,
                            e.release_time_s
                                .map_or("(open)".to_string(), |t| format!("{:.3}", t * 1e3)),
                            e.impact_velocity_m_per_s * 1e3,
                            e.peak_force_n
                        );
                    }
                }
            }
            match args.event {
                Some(EventRef::Drive(n)) => {
                    let ev = s.events.get(n - 1).ok_or_else(|| {
                        anyhow::anyhow!(
                            "--event {n}: the run has loss-of-contact events 1 to {}",
                            s.events.len()
                        )
                    })?;
                    let at = ev.impact_index.ok_or_else(|| {
                        anyhow::anyhow!(
                            "--event {n}: contact never returned, so there is no impact"
                        )
                    })?;
                    let pattern = r.interference_um.get(at as usize).ok_or_else(|| {
                        anyhow::anyhow!(
                            "--event {n}: the recording has no interference at step {at}"
                        )
                    })?;
                    println!(
                        "\nsigned interference (µm, negative is a gap) at the impact of event {n}, step {at} (t = {:.3} ms): one row per contact line, one column per slice",
                        at as f64 * s.time_step_s * 1e3
                    );
                    print_pattern(pattern, r.interference_shape.1);
                }
                Some(EventRef::Back(n)) => {
                    let events = s.back_flank.as_ref().map_or(&[][..], |b| &b.events[..]);
                    if s.back_flank.is_none() {
                        anyhow::bail!(
                            "--event B{n}: the design has no backlash, so no back-flank impacts"
                        );
                    }
                    let ev = events.get(n - 1).ok_or_else(|| {
                        anyhow::anyhow!(
                            "--event B{n}: the run has back-flank impacts B1 to B{}",
                            events.len()
                        )
                    })?;
                    let at = ev.impact_index;
                    let pattern = r.back_interference_um.get(at as usize).ok_or_else(|| {
                        anyhow::anyhow!("--event B{n}: the recording has no back-flank interference at step {at}")
                    })?;
                    println!(
                        "\nsigned back-flank interference (µm, negative is a gap) at back-flank impact B{n}, step {at} (t = {:.3} ms): one row per contact line, one column per slice",
                        at as f64 * s.time_step_s * 1e3
                    );
                    print_pattern(pattern, r.interference_shape.1);
                }
                None => {}
            }
        }
        Archived::Tour(chapters) => {
            println!(
                "{}: the gearbounce tour, {} chapters",
                file.display(),
                chapters.len()
            );
            for c in &chapters {
                println!("  {c}");
            }
        }
        Archived::Orders(o) => {
            if args.event.is_some() {
                anyhow::bail!(
                    "{}: --event applies to run recordings; this is the order analysis of a table",
                    file.display()
                );
            }
            println!(
                "{}: gearbounce order analysis of a table, {} (gearbounce {})",
                file.display(),
                o.status,
                o.gearbounce_version
            );
            super::orders::print_orders(&o.runup);
        }
        other => anyhow::bail!(
            "{}: a recording of a kind this command cannot describe ({:?})",
            file.display(),
            std::mem::discriminant(&other)
        ),
    }
    Ok(())
}

fn print_comparison(c: &Comparison) {
    println!(
        "comparing {} {} recordings (changes against the first):",
        c.files.len(),
        c.kind
    );
    for (i, f) in c.files.iter().enumerate() {
        println!("  [{}] {f}", i + 1);
    }
    println!("\ndesign parameters that differ:");
    if c.design_differences.is_empty() {
        println!("  none");
    }
    for d in &c.design_differences {
        println!("  {:<40} {}", d.key, d.values.join("  |  "));
    }
    if !c.figures.is_empty() {
        println!("\nsummary figures:");
        for f in &c.figures {
            let cells: Vec<String> = f
                .values
                .iter()
                .enumerate()
                .map(|(i, v)| {
                    if i == 0 {
                        format!("{v:.3}")
                    } else {
                        format!(
                            "{v:.3} ({:+.3}, {:+.2} %)",
                            f.change[i], f.change_percent[i]
                        )
                    }
                })
                .collect();
            println!("  {:<40} {}", f.name, cells.join("  |  "));
        }
    }
    if !c.traces.is_empty() {
        println!("\ntrace differences against [1] (same time base):");
        for t in &c.traces {
            println!(
                "  {:<24} {:<34} RMS {:.6e}, max {:.6e} at t = {:.3} ms",
                t.label,
                t.quantity,
                t.rms,
                t.max_abs,
                t.at_time_s * 1e3
            );
        }
    }
    for f in &c.different_time_base {
        println!("  {f}: not on the first file's time base (step or length differs); traces not compared");
    }
    print_event_matches(
        "loss-of-contact events matched by order (start ms / peak force after impact N)",
        "#",
        &c.events,
    );
    print_event_matches(
        "back-flank impacts matched by order (impact ms / peak back-flank force N)",
        "B",
        &c.back_events,
    );
    print_pair_matches(&c.pair_events, 12);
    if !c.patterns.is_empty() {
        println!("\ncontact pattern on the flank against [1] (load centre across the face / along the path, mm; largest cell peak load, N):");
        let at = |c: &Option<gearbounce::sim::flank::LoadCentre>| match c {
            Some(c) => format!(
                "{:+.2} / {:+.2}, peak {:.0}",
                c.face_mm, c.path_mm, c.peak_load_n
            ),
            None => "no load".to_string(),
        };
        for p in &c.patterns {
            let moved = match (p.face_move_mm, p.path_move_mm) {
                (Some(f), Some(y)) => format!(
                    "; centre moved {f:+.2} mm across the face ({}), {y:+.2} mm along the path ({}); peak {:+.1} %",
                    if f >= 0.0 { "to +x" } else { "to −x" },
                    if y >= 0.0 { "towards the pinion tip" } else { "towards its root" },
                    p.peak_change_percent.unwrap_or(f64::NAN)
                ),
                _ => String::new(),
            };
            println!(
                "  {:<24} {:<5} [1] {}  |  {}{moved}",
                p.label,
                p.flank,
                at(&p.first),
                at(&p.centre)
            );
        }
    }
    if !c.runups.is_empty() {
        println!("\nrun-ups: where the teeth part, and where each tracked order peaks:");
        for r in &c.runups {
            let bands = match &r.bounce_bands_hz {
                None => "no contact force to tell".to_string(),
                Some(b) if b.is_empty() => "in contact all the way".to_string(),
                Some(b) => b
                    .iter()
                    .map(|b| format!("{:.0}–{:.0} Hz", b[0], b[1]))
                    .collect::<Vec<_>>()
                    .join(", "),
            };
            println!(
                "  {} ({}, {:.0} → {:.0} Hz): apart {bands}",
                r.label, r.source, r.from_hz, r.to_hz
            );
            for p in &r.peaks {
                println!(
                    "      {:<28} order {:<4} peak {:.4} at {:.1} Hz",
                    p.signal, p.order, p.amplitude, p.speed_hz
                );
            }
        }
    }
    if !c.study_rows.is_empty() {
        println!("\ndesigns matched by factor values (rank; objective):");
        for r in &c.study_rows {
            let cells: Vec<String> = r
                .ranks
                .iter()
                .zip(&r.objective)
                .map(|(k, o)| {
                    format!(
                        "{}; {}",
                        k.map_or("–".to_string(), |k| format!("#{k}")),
                        o.map_or("–".to_string(), |o| format!("{o:.4}"))
                    )
                })
                .collect();
            println!(
                "  design {:>5}  {}  {}",
                r.design,
                cells.join("  |  "),
                r.values.join(" ")
            );
        }
    }
    if !c.sweep_rows.is_empty() {
        println!("\ncurves at common frequencies (dynamic factor; share out of contact):");
        for r in &c.sweep_rows {
            let cells: Vec<String> = r
                .dynamic_factor
                .iter()
                .zip(&r.loss_of_contact_fraction)
                .map(|(d, l)| format!("{d:.3}; {:.1} %", 100.0 * l))
                .collect();
            println!(
                "  {:>8.0} N {:>4} {:>9.2} Hz  {}",
                r.mean_load_n,
                r.direction.as_str(),
                r.mesh_frequency_hz,
                cells.join("  |  ")
            );
        }
        println!("\nbounce ranges (any time out of contact):");
        for b in &c.bounce_ranges {
            println!(
                "  {:<24} {:>8.0} N {:>4}: {:.2} to {:.2} Hz",
                b.label,
                b.mean_load_n,
                b.direction.as_str(),
                b.from_hz,
                b.to_hz
            );
        }
    }
}

/// Prints the impacts matched by the pair of teeth that struck them: the
/// pairs whose largest force after impact changed most, at most `top`.
fn print_pair_matches(pairs: &[gearbounce::archive::compare::PairMatch], top: usize) {
    if pairs.is_empty() {
        return;
    }
    let change = |p: &gearbounce::archive::compare::PairMatch| {
        (p.peak_force_n.unwrap_or(0.0) - p.first_peak_force_n.unwrap_or(0.0)).abs()
    };
    let mut sorted: Vec<_> = pairs.iter().collect();
    sorted.sort_by(|a, b| change(b).total_cmp(&change(a)));
    println!(
        "\nimpacts matched by the pair of teeth that struck them ({} pairs; the {} whose peak force after impact moved most): [1] impacts / peak force (N)   this impacts / peak force (N)",
        pairs.len(),
        top.min(pairs.len())
    );
    let show = |v: Option<f64>| v.map_or("—".to_string(), |x| format!("{x:.0}"));
    for p in sorted.into_iter().take(top) {
        println!(
            "  {:<24} pinion {:>3} / wheel {:>3}   [1] {:>3} / {:>6}   this {:>3} / {:>6}",
            p.label,
            p.pair.pinion,
            p.pair.wheel,
            p.first_impacts,
            show(p.first_peak_force_n),
            p.impacts,
            show(p.peak_force_n)
        );
    }
}

/// Prints events of each file matched to the first file's by order, under
/// `title`, each numbered after `marker` (`#3`, `B3`); nothing when there
/// are none.
fn print_event_matches(title: &str, marker: &str, events: &[EventMatch]) {
    if events.is_empty() {
        return;
    }
    println!("\n{title}:");
    let show =
        |v: Option<f64>, scale: f64| v.map_or("—".to_string(), |x| format!("{:.3}", x * scale));
    for e in events {
        println!(
            "  {:<24} {marker}{:<3} [1] {} / {}   this {} / {}",
            e.label,
            e.event,
            show(e.first_start_s, 1e3),
            show(e.first_peak_force_n, 1.0),
            show(e.start_s, 1e3),
            show(e.peak_force_n, 1.0)
        );
    }
}

/// Runs `compare`.
pub fn compare_files(args: &CompareArgs) -> Result<()> {
    // The overlay's path is checked against the inputs before any work.
    let mut plan = OutputPlan::new();
    for f in &args.files {
        plan.input(f);
    }
    let overlay = args
        .rrd
        .as_ref()
        .map(|p| (plan.output("--rrd", p, Format::Rrd), p.clone()));
    plan.check()?;
    let paths: Vec<PathBuf> = args.files.iter().map(|f| study_recording(f)).collect();
    let files = load(&paths, args.max_file_bytes)?;
    let c = compare(&files)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&c)?);
    } else {
        print_comparison(&c);
    }
    if let Some((id, path)) = overlay {
        // Run-ups overlay their order tracks; runs their traces and flank
        // patterns.
        let (tracks, traces);
        let product: &dyn gearbounce::products::Product = if !c.runups.is_empty() {
            let runups: Vec<(&str, &gearbounce::sim::orders::OrderAnalysis)> = files
                .iter()
                .filter_map(|f| {
                    let a = match &f.archived {
                        Archived::Run(r) => r.summary.runup.as_ref()?.orders.as_ref()?,
                        Archived::Orders(o) => &o.runup.orders,
                        _ => return None,
                    };
                    Some((f.label.as_str(), a))
                })
                .collect();
            if runups.len() != files.len() {
                anyhow::bail!("--rrd overlays the order tracks of run-ups, and some of these have no order analysis");
            }
            tracks = runups;
            &TracksOverlayProduct { runups: &tracks }
        } else {
            let runs: Vec<(&str, &[TraceRow])> = files
                .iter()
                .filter_map(|f| Some((f.label.as_str(), f.archived.as_run()?.rows.as_slice())))
                .collect();
            if runs.len() != files.len() {
                anyhow::bail!("--rrd overlays runs; sweeps are compared in the tables only");
            }
            let patterns: Vec<(&str, &gearbounce::sim::flank::FlankPattern)> = files
                .iter()
                .filter_map(|f| {
                    Some((
                        f.label.as_str(),
                        f.archived.as_run()?.summary.flank_pattern.as_deref()?,
                    ))
                })
                .collect();
            traces = (runs, patterns);
            &OverlayProduct {
                runs: &traces.0,
                patterns: &traces.1,
            }
        };
        let mut outputs = plan.open()?;
        gearbounce::products::save_rrd(product, outputs.take_file(id)?, &path)?;
        let written = outputs.commit(Completion::Complete, &[])?;
        if !args.json {
            for w in written {
                println!("\noverlay recording: {}", w.display());
            }
        }
    }
    Ok(())
}
