//! `gearbounce study` and `gearbounce merge`: a design study run whole or
//! as one shard, and shards merged into the whole study's outputs.

use std::io::IsTerminal as _;
use std::path::{Path, PathBuf};

use anyhow::Result;
use clap::Args;

use gearbounce::archive::study::{
    read_shard, study_of, BASE_COPY, DESIGNS, MANIFEST, POINTS, STUDY_COPY,
};
use gearbounce::config::Limits;
use gearbounce::output::{Completion, Format, OutputId, OutputPlan, Outputs};
use gearbounce::products::study::StudyProduct;
use gearbounce::products::{save_mcap, save_rrd, save_text};
use gearbounce::study::{rank, DesignResult, Shard, Study};

/// Arguments of `gearbounce study`.
#[derive(Debug, Args)]
pub struct StudyArgs {
    /// The study file (TOML; see configs/studies/).
    pub file: PathBuf,
    /// Evaluate only shard I of N (I/N, 1-based): the designs i with
    /// i mod N = I − 1. `merge` combines the shards.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<Shard>,
    /// Folder of the outputs (default: recordings/NAME, or
    /// recordings/NAME-shard-I-of-N for a shard).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    #[command(flatten)]
    pub recordings: Recordings,
}

/// Where the study's recordings go.
#[derive(Debug, Args)]
pub struct Recordings {
    /// Write the study's rerun recording here (default: DIR/study.rrd; a
    /// shard writes none unless told).
    #[arg(long, value_name = "PATH", conflicts_with = "no_rrd")]
    pub rrd: Option<PathBuf>,
    /// Do not write a rerun recording.
    #[arg(long)]
    pub no_rrd: bool,
    /// Write the study's MCAP recording here (default: DIR/study.mcap; a
    /// shard writes none unless told).
    #[arg(long, value_name = "PATH", conflicts_with = "no_mcap")]
    pub mcap: Option<PathBuf>,
    /// Do not write an MCAP recording.
    #[arg(long)]
    pub no_mcap: bool,
}

/// Arguments of `gearbounce merge`.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The shard folders, every shard of one study once.
    #[arg(required = true, num_args = 1..)]
    pub shards: Vec<PathBuf>,
    /// Folder of the merged outputs (what the whole study writes).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    #[command(flatten)]
    pub recordings: Recordings,
}

/// The ids of a study folder's outputs.
struct Declared {
    manifest: OutputId,
    designs: OutputId,
    points: OutputId,
    study: OutputId,
    base: OutputId,
    rrd: Option<(OutputId, PathBuf)>,
    mcap: Option<(OutputId, PathBuf)>,
}

/// Declares the files of a study folder `dir` in `plan`; the recordings by
/// default only for a whole study.
fn declare(plan: &mut OutputPlan, dir: &Path, rec: &Recordings, whole: bool) -> Declared {
    let file =
        |plan: &mut OutputPlan, name: &str, format| plan.output("--out", &dir.join(name), format);
    let rrd = match (&rec.rrd, rec.no_rrd, whole) {
        (Some(p), _, _) => Some(p.clone()),
        (None, false, true) => Some(dir.join("study.rrd")),
        _ => None,
    };
    let mcap = match (&rec.mcap, rec.no_mcap, whole) {
        (Some(p), _, _) => Some(p.clone()),
        (None, false, true) => Some(dir.join("study.mcap")),
        _ => None,
    };
    Declared {
        manifest: file(plan, MANIFEST, Format::Other),
        designs: file(plan, DESIGNS, Format::Csv),
        points: file(plan, POINTS, Format::Csv),
        study: file(plan, STUDY_COPY, Format::Other),
        base: file(plan, BASE_COPY, Format::Other),
        rrd: rrd.map(|p| (plan.output("--rrd", &p, Format::Rrd), p)),
        mcap: mcap.map(|p| (plan.output("--mcap", &p, Format::Mcap), p)),
    }
}

/// Writes a study folder's files and commits them.
fn write(
    mut outputs: Outputs,
    d: &Declared,
    product: &StudyProduct<'_>,
    completion: Completion,
) -> Result<Vec<PathBuf>> {
    let study = product.study;
    save_text(
        &product.designs_csv(),
        outputs.take_file(d.designs)?,
        outputs.path(d.designs),
    )?;
    save_text(
        &product.points_csv(),
        outputs.take_file(d.points)?,
        outputs.path(d.points),
    )?;
    save_text(
        &study.study_text,
        outputs.take_file(d.study)?,
        outputs.path(d.study),
    )?;
    save_text(
        &study.base_text,
        outputs.take_file(d.base)?,
        outputs.path(d.base),
    )?;
    if let Some((id, path)) = &d.rrd {
        save_rrd(product, outputs.take_file(*id)?, path)?;
    }
    if let Some((id, path)) = &d.mcap {
        save_mcap(product, outputs.take_file(*id)?, path)?;
    }
    // The manifest last: a folder is a study folder once it says so.
    save_text(
        &product.manifest_json(),
        outputs.take_file(d.manifest)?,
        outputs.path(d.manifest),
    )?;
    Ok(outputs.commit(completion, &[])?)
}

fn print_best(study: &Study, designs: &[DesignResult], ranks: &[Option<usize>]) {
    let best = designs.iter().zip(ranks).find(|(_, r)| **r == Some(1));
    if let Some((d, _)) = best {
        let values: Vec<String> = study
            .file
            .factors
            .iter()
            .zip(&d.values)
            .map(|(f, v)| format!("{}={v}", f.key))
            .collect();
        let objective = d
            .metrics
            .as_ref()
            .and_then(|m| m.get(&study.file.objective.metric, study.file.plan.loads_n()));
        println!(
            "  best: design {} ({}), {} = {}",
            d.design,
            values.join(", "),
            study.file.objective.metric,
            objective.map_or("–".to_string(), |v| format!("{v:.4}"))
        );
    }
}

/// The flank patterns of the best and the worst ranked designs, each at
/// its own worst operating point (its largest dynamic factor), run once
/// more from the static start: what the ranking means on the flank.
fn best_and_worst_patterns(
    study: &Study,
    designs: &[DesignResult],
    ranks: &[Option<usize>],
) -> Vec<(String, gearbounce::sim::flank::FlankPattern)> {
    let ranked: Vec<(&DesignResult, usize)> = designs
        .iter()
        .zip(ranks)
        .filter_map(|(d, r)| Some((d, (*r)?)))
        .collect();
    let best = ranked.iter().min_by_key(|(_, r)| *r);
    let worst = ranked.iter().max_by_key(|(_, r)| *r);
    let mut picked = Vec::new();
    for (what, pick) in [("best", best), ("worst", worst)] {
        let Some(&(d, rank)) = pick else { continue };
        if picked.iter().any(|(_, n, _)| *n == d.design) {
            continue;
        }
        picked.push((what, d.design, (d, rank)));
    }
    let mut out = Vec::new();
    for (what, _, (d, rank)) in picked {
        let Some(p) = d
            .points
            .iter()
            .max_by(|a, b| a.dynamic_factor.total_cmp(&b.dynamic_factor))
        else {
            continue;
        };
        let pattern = study.design(d.design).ok().and_then(|(_, design)| {
            let design = design.ok()?;
            let at: Vec<gearbounce::config::Override> = [
                format!("run.mean_load_n={}", p.mean_load_n),
                format!("run.mesh_frequency_hz={}", p.mesh_frequency_hz),
            ]
            .iter()
            .filter_map(|o| o.parse().ok())
            .collect();
            let design = design.with_overrides(&at).ok()?;
            gearbounce::sim::flank::pattern_of(&design).ok()
        });
        match pattern {
            Some(pattern) => out.push((
                format!(
                    "{what} (rank {rank}): design {} at {} N, {} Hz",
                    d.design,
                    gearbounce::config::trim_number(p.mean_load_n),
                    gearbounce::config::trim_number(p.mesh_frequency_hz)
                ),
                pattern,
            )),
            None => eprintln!(
                "warning: the flank pattern of design {} could not be run; the study recording leaves it out",
                d.design
            ),
        }
    }
    out
}

/// Runs `gearbounce study`.
pub fn study(args: &StudyArgs, limits: &Limits) -> Result<()> {
    // A signal while the inputs are read ends the command at once; from
    // here on it finishes the files (a scheduler's SIGTERM may come while
    // the designs are checked).
    let study = Study::load(&args.file)?;
    let stop = super::stop_flag();
    let shard = args.shard.unwrap_or(Shard::WHOLE);
    let whole = shard == Shard::WHOLE;
    let name = &study.file.name;
    let dir = args.out.clone().unwrap_or_else(|| {
        let leaf = if whole {
            name.clone()
        } else {
            format!("{name}-shard-{}-of-{}", shard.index, shard.count)
        };
        PathBuf::from("recordings").join(leaf)
    });
    if dir.exists() && !dir.is_dir() {
        anyhow::bail!("--out {}: it exists and is not a folder", dir.display());
    }
    let mut plan = OutputPlan::new();
    plan.input(&args.file);
    plan.input(&study.file.base_path(&args.file));
    let declared = declare(&mut plan, &dir, &args.recordings, whole);
    let designs = (0..study.file.designs())
        .filter(|&i| shard.holds(i))
        .count();
    let work = study.work(shard)?;
    limits.check(
        &format!(
            "the study ({designs} designs × {} operating points{})",
            study.file.plan.len(),
            if whole {
                String::new()
            } else {
                format!(", shard {shard}")
            }
        ),
        &work,
    )?;
    let outputs = plan.open()?;
    let points = designs * study.file.plan.len();
    let bar = indicatif::ProgressBar::new(points as u64);
    if std::io::stderr().is_terminal() {
        bar.set_style(
            indicatif::ProgressStyle::with_template(
                "{wide_bar} {pos}/{len} points ({per_sec}), {msg}, {eta} left",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
    } else {
        bar.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let done = std::sync::atomic::AtomicUsize::new(0);
    let started = std::time::Instant::now();
    let outcome = study.run(shard, Some(&stop), &|n| {
        let k = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        bar.set_message(format!("{k}/{designs} designs"));
        bar.inc(n as u64);
    });
    bar.finish_and_clear();
    let elapsed = started.elapsed().as_secs_f64();
    let ranks = if whole {
        rank(
            &outcome.designs,
            &study.file.objective,
            study.file.plan.loads_n(),
        )
    } else {
        vec![None; outcome.designs.len()]
    };
    let (completion, status) = if outcome.interrupted {
        (Completion::Interrupted, "interrupted")
    } else {
        (Completion::Complete, "complete")
    };
    let evaluated = outcome
        .designs
        .iter()
        .map(|d| d.points.len())
        .sum::<usize>();
    println!(
        "{name}{}: {} of {} designs ({evaluated} points) in {elapsed:.3} s{}",
        if whole {
            String::new()
        } else {
            format!(", shard {shard}")
        },
        outcome.designs.len(),
        designs,
        if outcome.interrupted {
            ", interrupted"
        } else {
            ""
        }
    );
    let patterns = if whole {
        print_best(&study, &outcome.designs, &ranks);
        best_and_worst_patterns(&study, &outcome.designs, &ranks)
    } else {
        Vec::new()
    };
    let product = StudyProduct {
        study: &study,
        results: &outcome.designs,
        ranks: &ranks,
        status,
        shard,
        patterns: &patterns,
    };
    let written = write(outputs, &declared, &product, completion)?;
    super::print_written("table", &written);
    if outcome.interrupted {
        return Err(super::Interrupted::now(format!(
            "after {} of {designs} designs",
            outcome.designs.len()
        ))
        .into());
    }
    Ok(())
}

/// Runs `gearbounce merge`.
pub fn merge(args: &MergeArgs) -> Result<()> {
    let first = args
        .shards
        .first()
        .ok_or_else(|| anyhow::anyhow!("merge needs the shard folders"))?;
    // An interrupted shard is named before anything else is read of it.
    for dir in &args.shards {
        let (m, status) = gearbounce::archive::study::manifest(dir)?;
        if status != "complete" {
            return Err(gearbounce::study::MergeError::Interrupted {
                folder: dir.display().to_string(),
                shard: m.shard,
            }
            .into());
        }
    }
    let study = study_of(first)?;
    let shards = args
        .shards
        .iter()
        .map(|dir| read_shard(dir, &study))
        .collect::<Result<Vec<_>, _>>()?;
    let designs = gearbounce::study::merge(&study, shards)?;
    let mut plan = OutputPlan::new();
    for dir in &args.shards {
        for name in [MANIFEST, DESIGNS, POINTS, STUDY_COPY, BASE_COPY] {
            plan.input(&dir.join(name));
        }
    }
    if args.out.exists() && !args.out.is_dir() {
        anyhow::bail!(
            "--out {}: it exists and is not a folder",
            args.out.display()
        );
    }
    let declared = declare(&mut plan, &args.out, &args.recordings, true);
    let outputs = plan.open()?;
    let ranks = rank(&designs, &study.file.objective, study.file.plan.loads_n());
    println!(
        "{}: {} shards merged, {} designs",
        study.file.name,
        args.shards.len(),
        designs.len()
    );
    print_best(&study, &designs, &ranks);
    let patterns = best_and_worst_patterns(&study, &designs, &ranks);
    let product = StudyProduct {
        study: &study,
        results: &designs,
        ranks: &ranks,
        status: "complete",
        shard: Shard::WHOLE,
        patterns: &patterns,
    };
    let written = write(outputs, &declared, &product, Completion::Complete)?;
    super::print_written("table", &written);
    Ok(())
}
