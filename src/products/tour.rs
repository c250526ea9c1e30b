//! The narrated tour (`gearbounce tour`): one `.rrd` with a tab per
//! chapter, each a Markdown text beside the views it talks about. Every
//! figure the text quotes is computed from the chapter's own runs of the
//! configs in `configs/`, never typed in.
//!
//! Chapters: the mesh at rest (contact lines sweeping across the face,
//! helical against spur); tip relief at the ends of the path;
//! misalignment and the flank pattern; loss of contact in the book's
//! case; the speed sweep's jumps and hysteresis; backlash and the back
//! flank; a run-up through the bounce band; real teeth.

use std::path::{Path, PathBuf};

use rerun::blueprint::{
    Blueprint, ContainerLike, Horizontal, Spatial2DView, Tabs, TextDocumentView, Vertical,
};
use rerun::{AnyValues, Color, LineStrips2D, Points2D, TextDocument};

use super::Product;
use crate::config::{self, ConfigError, Design, Override};
use crate::format::rrd::map::LabelledMap;
use crate::format::rrd::plot::{Plot, Series};
use crate::record::{RecordError, RrdStream};
use crate::schema::{key, MemoryRecorder, PROPERTY_GEARBOUNCE};
use crate::sim::flank::{FlankPattern, PatternOnly};
use crate::sim::runup::Runup;
use crate::sim::{Fanout, RunSummary, SimError, Simulation};
use crate::sweep::{run_sweep, Direction, Start, SweepPlan, SweepPoint};

/// Why the tour could not be made.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum TourError {
    /// A config of the tour could not be read.
    #[error("{path}: {cause} (the tour runs the configs in the folder given with --configs)")]
    Config {
        /// The config.
        path: PathBuf,
        /// Why.
        cause: ConfigError,
    },
    /// A run failed.
    #[error("chapter {chapter}: {cause}")]
    Sim {
        /// The chapter.
        chapter: usize,
        /// Why.
        cause: SimError,
    },
    /// The sweep failed.
    #[error("chapter {chapter}: {cause}")]
    Other {
        /// The chapter.
        chapter: usize,
        /// Why.
        cause: String,
    },
}

/// What a chapter shows beside its text.
#[derive(Debug, Clone)]
enum Drawing {
    /// A plot against an axis.
    Plot(Plot),
    /// A coloured grid (a flank pattern).
    Map(Box<LabelledMap>),
    /// The contact lines over one mesh cycle, animated on the
    /// `mesh_step` timeline.
    Sweep(Box<LineSweep>),
    /// The order analysis of the tour's run-up (its own entities).
    Orders(Box<RunSummary>),
    /// The per-tooth views of the tour's run with real teeth.
    Teeth(Box<RunSummary>),
}

/// One view of a chapter.
#[derive(Debug, Clone)]
struct View {
    title: String,
    drawing: Drawing,
}

/// A chapter: its title, its text with the figures of its runs, its views.
#[derive(Debug, Clone)]
pub struct Chapter {
    /// Chapter number, from 1.
    pub number: usize,
    /// Title.
    pub title: String,
    /// The text (Markdown).
    pub text: String,
    views: Vec<View>,
}

/// The contact lines over one mesh cycle: per frame, each slice's place on
/// the plane (mm across the face, mm along the path) and its load (N, or
/// none when apart).
#[derive(Debug, Clone)]
struct LineSweep {
    /// Half the face (mm) and the path shown (mm either way).
    half_face_mm: f64,
    half_path_mm: f64,
    /// Frames: per slice of every line, (x mm, y mm, load N or NaN).
    frames: Vec<Vec<(f64, f64, f64)>>,
}

/// The tour, ready to be written.
#[derive(Debug, Clone)]
pub struct TourProduct {
    /// The chapters, in order.
    pub chapters: Vec<Chapter>,
    /// The chapter the viewer opens on (1-based; the tabs start there and
    /// wrap round, so they stay in reading order).
    pub open_chapter: usize,
}

/// Frames of the line animation over one mesh cycle.
const SWEEP_FRAMES: usize = 40;
/// The load of a slice drawn at full colour (N).
const FULL_LOAD_N: f64 = 1500.0;

/// Loads a config of the tour with overrides.
fn design(configs: &Path, name: &str, sets: &[String]) -> Result<Design, TourError> {
    let path = configs.join(name);
    let overrides: Vec<Override> = sets
        .iter()
        .map(|s| s.parse::<Override>())
        .collect::<Result<_, _>>()
        .map_err(|cause| TourError::Config {
            path: path.clone(),
            cause,
        })?;
    config::load(&path, &overrides).map_err(|cause| TourError::Config { path, cause })
}

fn sets(s: &[&str]) -> Vec<String> {
    s.iter().map(|x| x.to_string()).collect()
}

/// A run kept in memory with its flank pattern (and every interference
/// array when `interference`): its rows and its summary.
fn run(
    chapter: usize,
    d: &Design,
    interference: bool,
) -> Result<(MemoryRecorder, RunSummary), TourError> {
    let mut mem = if interference {
        MemoryRecorder::with_interference()
    } else {
        MemoryRecorder::default()
    };
    let mut want = PatternOnly;
    let mut fan = Fanout::default();
    fan.observers.push(&mut mem);
    fan.observers.push(&mut want);
    let out = Simulation::new(d)
        .run(&mut fan, None)
        .map_err(|cause| TourError::Sim { chapter, cause })?;
    drop(fan);
    Ok((mem, out.summary))
}

/// The flank pattern of a run that wanted it.
fn pattern(chapter: usize, s: &RunSummary) -> Result<&FlankPattern, TourError> {
    s.flank_pattern.as_deref().ok_or_else(|| TourError::Other {
        chapter,
        cause: "the run has no flank pattern".to_string(),
    })
}

/// Mean of `v` (0 for none).
fn mean(v: impl Iterator<Item = f64>) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for x in v {
        sum += x;
        n += 1;
    }
    if n > 0 {
        sum / n as f64
    } else {
        0.0
    }
}

/// The rows of the last whole mesh cycle of a run.
fn last_mesh(m: &MemoryRecorder, d: &Design) -> std::ops::Range<usize> {
    let per = d.steps_per_mesh().round().max(1.0) as usize;
    let n = m.rows.len();
    n.saturating_sub(per + 1)..n.saturating_sub(1)
}

/// The contact lines of the last mesh cycle of `m` (kept with its
/// interference), as frames.
fn line_sweep(m: &MemoryRecorder, d: &Design) -> LineSweep {
    let c = crate::model::ContactModel::new(d.mesh());
    let (lines, slices) = (c.lines(), c.slices());
    let k_w = c.tooth_stiffness_n_per_m2() * c.slice_width_m();
    let cycle = last_mesh(m, d);
    let every = (cycle.len() / SWEEP_FRAMES).max(1);
    let mut frames = Vec::new();
    for k in cycle.step_by(every) {
        let (Some(row), Some(delta)) = (m.rows.get(k), m.interference_m.get(k)) else {
            continue;
        };
        let mut frame = Vec::with_capacity(lines * slices);
        for j in 0..lines {
            for i in 0..slices {
                let x = c.slice_offset()[i] * c.slice_width_m() * 1e3;
                let y = c.position_m(j, i, row.mesh_shift_m) * 1e3;
                let e = c.equivalent_interference_m(
                    delta[j * slices + i],
                    row.relative_velocity_m_per_s,
                );
                frame.push((x, y, if e > 0.0 { k_w * e } else { f64::NAN }));
            }
        }
        frames.push(frame);
    }
    let pb_mm = c.base_pitch_m() * 1e3;
    LineSweep {
        half_face_mm: 0.5 * c.slices() as f64 * c.slice_width_m() * 1e3,
        half_path_mm: pb_mm * (lines as f64 / 2.0 + 0.6),
        frames,
    }
}

/// A named, coloured curve of a plot.
type Curve = (String, [u8; 3], Vec<(f64, f64)>);

/// A plot of one quantity of each run's rows against an axis.
fn time_plot(
    x_title: &str,
    y_title: &str,
    series: Vec<Curve>,
    picks: Vec<((f64, f64), String)>,
) -> Plot {
    Plot {
        x_title: x_title.to_string(),
        y_title: y_title.to_string(),
        series: series
            .into_iter()
            .map(|(name, rgb, points)| Series {
                name,
                rgb,
                line: true,
                points,
            })
            .collect(),
        picks,
        y_max: None,
    }
}

/// A flank pattern's picture for the tour, on the scale `top`.
fn flank_view(title: String, p: &FlankPattern, top: f64) -> View {
    let centre = p.centre(&p.drive).map(|c| (c.face_mm, c.path_mm));
    View {
        title,
        drawing: Drawing::Map(Box::new(crate::record::flank::picture(
            p,
            &p.drive.mean_load_n,
            Some(top),
            "mean load per cell (N)",
            centre,
            p.active_bins(crate::record::flank::ACTIVE_MARGIN_BINS),
        ))),
    }
}

/// The largest mean cell load of the patterns.
fn top_of(ps: &[&FlankPattern]) -> f64 {
    ps.iter()
        .flat_map(|p| p.drive.mean_load_n.iter().copied())
        .fold(0.0f64, f64::max)
}

/// Load carried by each slice across the face, whole path (N).
fn across_face(p: &FlankPattern) -> Vec<f64> {
    let s = p.slices();
    let mut out = vec![0.0; s];
    for (n, v) in p.drive.mean_load_n.iter().enumerate() {
        out[n % s] += v;
    }
    out
}

const RED: [u8; 3] = [220, 50, 47];
const BLUE: [u8; 3] = [38, 139, 210];

fn chapter_1(configs: &Path) -> Result<Chapter, TourError> {
    // Heavily loaded and aligned, so that every line carries load where it
    // can and the hand-over from tooth to tooth shows.
    let at = sets(&[
        "run.mean_load_n=20000",
        "mesh.misalignment_m=0",
        "run.mesh_frequency_hz=50",
        "run.meshes=3",
        "run.phase=book",
    ]);
    let helical = design(configs, "smith-helical.toml", &at)?;
    let spur = design(configs, "spur-no-helix.toml", &at)?;
    let (mh, _) = run(1, &helical, true)?;
    let (ms, _) = run(1, &spur, true)?;
    let figures = |m: &MemoryRecorder, d: &Design| {
        let r = last_mesh(m, d);
        let rows = &m.rows[r];
        let slices: Vec<u32> = rows.iter().map(|r| r.slices_in_contact).collect();
        let f: Vec<f64> = rows.iter().map(|r| r.contact_force_n).collect();
        let (lo, hi) = f.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |a, v| {
            (a.0.min(*v), a.1.max(*v))
        });
        let avg = mean(f.iter().copied());
        (
            slices.iter().min().copied().unwrap_or(0),
            slices.iter().max().copied().unwrap_or(0),
            mean(slices.iter().map(|s| f64::from(*s))),
            100.0 * (hi - lo) / avg.max(1e-9),
        )
    };
    let (h_min, h_max, h_mean, h_ripple) = figures(&mh, &helical);
    let (s_min, s_max, s_mean, s_ripple) = figures(&ms, &spur);
    let c = crate::model::ContactModel::new(helical.mesh());
    let helix = c.helix_shift_m();
    let span_mm = (helix.iter().copied().fold(f64::NEG_INFINITY, f64::max)
        - helix.iter().copied().fold(f64::INFINITY, f64::min))
        * 1e3;
    let pb_mm = c.base_pitch_m() * 1e3;
    let total = c.slices() * c.lines();
    let text = format!(
        "# 1. The mesh at rest

Two pairs turning slowly ({} Hz of mesh frequency, so nothing vibrates) under a heavy {} N, aligned: the book's **helical** pair and the same pair cut **spur**.

**Look at** the two animations: one mesh cycle of each. The plane of action is drawn face across, path of contact up; every dot is a slice of a contact line, coloured by the load it carries, from green (light) to red ({full:.0} N or more), grey where it does not touch; the grey line is the pitch point. Press play, or drag the time slider (`mesh_step`).

- The lines move up the path by one base pitch ({pb_mm:.1} mm) each mesh, and a new one enters at the bottom.
- On the helical pair a line runs **diagonally**: its two ends are {span_mm:.1} mm apart along the path (face × tan βb), so a line enters the mesh one end first.
- The spur pair's lines are **square** to the face: a whole line enters and leaves at once.

**The figures of these runs** (last mesh cycle):

| | helical | spur |
|---|---|---|
| slices in contact (of {total}) | {h_min} to {h_max}, mean {h_mean:.1} | {s_min} to {s_max}, mean {s_mean:.1} |
| contact force ripple, peak to peak / mean | {h_ripple:.1} % | {s_ripple:.1} % |

**What it means.** The helical pair hands the load from tooth to tooth gradually, so its mesh stiffness and its force vary less over the cycle: that variation is what excites the vibration of the chapters to come.
",
        helical.run().mesh_frequency_hz(),
        helical.run().mean_load_n(),
        full = FULL_LOAD_N,
    );
    let in_contact = |m: &MemoryRecorder, d: &Design| -> Vec<(f64, f64)> {
        m.rows[last_mesh(m, d)]
            .iter()
            .enumerate()
            .map(|(k, row)| {
                (
                    k as f64 / d.steps_per_mesh(),
                    f64::from(row.slices_in_contact),
                )
            })
            .collect()
    };
    Ok(Chapter {
        number: 1,
        title: "the mesh at rest: contact lines sweeping across the face, helical against spur"
            .into(),
        text,
        views: vec![
            View {
                title: "Helical: the contact lines over one mesh (face × path, mm)".into(),
                drawing: Drawing::Sweep(Box::new(line_sweep(&mh, &helical))),
            },
            View {
                title: "Spur: the contact lines over one mesh (face × path, mm)".into(),
                drawing: Drawing::Sweep(Box::new(line_sweep(&ms, &spur))),
            },
            View {
                title: "Slices in contact over one mesh cycle".into(),
                drawing: Drawing::Plot(time_plot(
                    "mesh cycle (fraction)",
                    "slices in contact",
                    vec![
                        ("helical".into(), RED, in_contact(&mh, &helical)),
                        ("spur".into(), BLUE, in_contact(&ms, &spur)),
                    ],
                    Vec::new(),
                )),
            },
        ],
    })
}

/// Two flank patterns at the same heavy, slow point: `a` against `b`.
fn two_patterns(
    chapter: usize,
    configs: &Path,
    a: (&str, &[&str]),
    b: (&str, &[&str]),
) -> Result<(RunSummary, RunSummary), TourError> {
    let at = ["run.mean_load_n=20000", "run.mesh_frequency_hz=100"];
    let with =
        |extra: &[&str]| -> Vec<String> { at.iter().chain(extra).map(|x| x.to_string()).collect() };
    let da = design(configs, a.0, &with(a.1))?;
    let db = design(configs, b.0, &with(b.1))?;
    Ok((run(chapter, &da, false)?.1, run(chapter, &db, false)?.1))
}

fn chapter_2(configs: &Path) -> Result<Chapter, TourError> {
    let (with, without) = two_patterns(
        2,
        configs,
        ("aligned.toml", &[]),
        ("aligned.toml", &["mesh.tip_relief_m=0"]),
    )?;
    let (pw, po) = (pattern(2, &with)?, pattern(2, &without)?);
    let start = pw.relief_start_mm;
    let half_pitch = 0.5 * crate::sim::flank::BINS_PER_PITCH as f64 * pw.bin_width_mm;
    let peak = |p: &FlankPattern| p.centre(&p.drive).map_or(0.0, |c| c.peak_load_n);
    let top = top_of(&[pw, po]);
    let text = format!(
        "# 2. What tip relief does at the ends of the path\n\n\
The aligned pair heavily loaded (20 kN) and turning slowly (100 Hz), with the book's 25 µm of linear tip relief and with none.\n\n\
**Look at** the two flank patterns: the tooth flank as a marking test shows it, face across, the path of contact up (the pinion's tip at the top), each cell coloured by the mean load it carried. The white lines are where the relief starts, ±{start:.2} mm from the pitch point.\n\n\
**The figures of these runs:**\n\n\
| | with relief | without |\n|---|---|---|\n\
| load beyond the relief start | {:.1} % | {:.1} % |\n\
| load beyond half a base pitch (±{half_pitch:.2} mm) | {:.1} % | {:.1} % |\n\
| largest load of one cell | {:.0} N | {:.0} N |\n\n\
**What it means.** Without relief the tooth tips take load as soon as they enter the mesh, with the full stiffness at once: the pattern reaches the ends of the path. The relief lets each tooth take up its load gradually over the first part of its path and hand it over gradually at the end, which is what keeps the entry smooth at the working load. Too much relief, at light loads, shortens the contact and makes the pair bounce (chapter 4).\n",
        100.0 * pw.share_beyond(&pw.drive, start),
        100.0 * po.share_beyond(&po.drive, start),
        100.0 * pw.share_beyond(&pw.drive, half_pitch),
        100.0 * po.share_beyond(&po.drive, half_pitch),
        peak(pw),
        peak(po),
    );
    Ok(Chapter {
        number: 2,
        title: "what tip relief does at the ends of the path".into(),
        text,
        views: vec![
            flank_view(
                "With 25 µm of tip relief: mean load per cell (N)".into(),
                pw,
                top,
            ),
            flank_view("Without tip relief: mean load per cell (N)".into(), po, top),
        ],
    })
}

fn chapter_3(configs: &Path) -> Result<Chapter, TourError> {
    let (aligned, book) = two_patterns(
        3,
        configs,
        ("aligned.toml", &[]),
        ("smith-helical.toml", &[]),
    )?;
    let (pa, pb) = (pattern(3, &aligned)?, pattern(3, &book)?);
    let centre = |p: &FlankPattern| p.centre(&p.drive);
    let (ca, cb) = (centre(pa), centre(pb));
    let face = |p: &FlankPattern| {
        let f = across_face(p);
        (
            f.first().copied().unwrap_or(0.0),
            f.last().copied().unwrap_or(0.0),
        )
    };
    let ((a0, a1), (b0, b1)) = (face(pa), face(pb));
    let fmt = |c: Option<crate::sim::flank::LoadCentre>| {
        c.map_or("no load".to_string(), |c| {
            format!("{:+.1} / {:+.1} mm", c.face_mm, c.path_mm)
        })
    };
    let moved = ca.zip(cb).map_or(0.0, |(a, b)| b.face_mm - a.face_mm);
    let peaks = ca
        .zip(cb)
        .map_or((0.0, 0.0), |(a, b)| (a.peak_load_n, b.peak_load_n));
    let top = top_of(&[pa, pb]);
    let text = format!(
        "# 3. Misalignment and the flank pattern\n\n\
The same heavy, slow point (20 kN, 100 Hz): the pair **aligned**, and with the book's **40 µm of misalignment** across the face, which adds `m·x_i/S` to the interference of slice `i`: the slices at +x close first.\n\n\
**Look at** the two patterns (one colour scale): the aligned pair loads the face evenly; the misaligned one piles the load at the +x end. The white dot is the load centre.\n\n\
**The figures of these runs:**\n\n\
| | aligned | misaligned |\n|---|---|---|\n\
| load centre, across / along | {} | {} |\n\
| end slices' load, −x / +x | {a0:.0} / {a1:.0} N | {b0:.0} / {b1:.0} N |\n\
| largest load of one cell | {:.0} N | {:.0} N |\n\n\
The load centre moved **{moved:+.1} mm** across the face, and the most loaded cell carries **{:.0} %** more. That is what a marking test on a misaligned gearbox shows, and why crowning and helix correction exist: they take the edge load back towards the centre.\n",
        fmt(ca),
        fmt(cb),
        peaks.0,
        peaks.1,
        if peaks.0 > 0.0 { 100.0 * (peaks.1 - peaks.0) / peaks.0 } else { 0.0 },
    );
    Ok(Chapter {
        number: 3,
        title: "misalignment and the flank pattern".into(),
        text,
        views: vec![
            flank_view("Aligned: mean load per cell (N)".into(), pa, top),
            flank_view("40 µm misalignment: mean load per cell (N)".into(), pb, top),
        ],
    })
}

fn chapter_4(configs: &Path) -> Result<Chapter, TourError> {
    let d = design(configs, "smith-helical.toml", &[])?;
    let (m, s) = run(4, &d, false)?;
    let force: Vec<(f64, f64)> = m
        .rows
        .iter()
        .map(|r| (r.time_s * 1e3, r.contact_force_n))
        .collect();
    let mut picks = Vec::new();
    if let Some(e) = s.events.first() {
        picks.push((
            (e.start_time_s * 1e3, 0.0),
            "event 1: contact lost".to_string(),
        ));
        if let (Some(t), Some(f)) = (e.impact_time_s, e.peak_force_after_impact_n) {
            picks.push(((t * 1e3, f), "its impact".to_string()));
        }
    }
    let first = s.events.first();
    let event_text = first.map_or("The run has no events.".to_string(), |e| {
        format!(
            "Event 1 starts at {:.3} ms: the teeth part for {:.3} ms, open up to {:.2} µm apart, strike again at {} and the force after the impact peaks at {}.",
            e.start_time_s * 1e3,
            e.duration_s * 1e3,
            e.deepest_separation_m * 1e6,
            e.impact_velocity_m_per_s.map_or("(still open)".to_string(), |v| format!("{:.1} mm/s", v * 1e3)),
            e.peak_force_after_impact_n.map_or("(open)".to_string(), |f| format!("{f:.0} N")),
        )
    });
    let text = format!(
        "# 4. Loss of contact in the book's case\n\n\
The book's own case: {} N at {} Hz, 25 µm of relief and 40 µm of misalignment, lightly loaded for its stiffness.\n\n\
**Look at** the contact force: it drops to zero between meshes. Each zero is a loss of contact: the pinion and wheel fly apart, the gap closes, and the teeth strike again; the force after the impact is far above the mean load.\n\n\
**The figures of this run** (after the first {:.0} ms of start-up):\n\n\
- loss-of-contact events: **{}**, the teeth apart **{:.1} %** of the time;\n\
- the peak force **{:.0} N**, a dynamic factor of **{:.2}** on the {:.0} N mean;\n\
- the pinion bearing force peak to peak: {:.1} N (the book's FFT measure).\n\n\
**What each event says.** {event_text} `gearbounce inspect` lists every event like this; `--event N` prints the interference of every slice at its impact.\n",
        d.run().mean_load_n(),
        d.run().mesh_frequency_hz(),
        d.settle_steps() as f64 * d.run().time_step_s() * 1e3,
        s.loss_of_contact_events,
        100.0 * s.loss_of_contact_fraction,
        s.max_contact_force_n,
        s.dynamic_factor,
        d.run().mean_load_n(),
        s.pinion_bearing_force_pp_n,
    );
    Ok(Chapter {
        number: 4,
        title: "loss of contact in the book's case: impacts, gaps, what each event says".into(),
        text,
        views: vec![View {
            title: "Contact force (N) against time (ms)".into(),
            drawing: Drawing::Plot(time_plot(
                "time (ms)",
                "contact force (N)",
                vec![("contact force".into(), RED, force)],
                picks,
            )),
        }],
    })
}

fn chapter_5(configs: &Path) -> Result<Chapter, TourError> {
    let d = design(configs, "smith-helical.toml", &sets(&["run.phase=exact"]))?;
    let other = |cause: String| TourError::Other { chapter: 5, cause };
    let freqs =
        SweepPlan::frequency_range(400.0, 1400.0, 20.0).map_err(|e| other(e.to_string()))?;
    let plan = SweepPlan::new(
        freqs,
        vec![d.run().mean_load_n()],
        vec![Direction::Up, Direction::Down],
        Start::Previous,
    )
    .map_err(|e| other(e.to_string()))?;
    let points = run_sweep(&d, &plan, None, &|| {})
        .map_err(|e| other(e.to_string()))?
        .points;
    let curve = |dir: Direction| -> Vec<&SweepPoint> {
        let mut v: Vec<&SweepPoint> = points.iter().filter(|p| p.direction == dir).collect();
        v.sort_by(|a, b| a.mesh_frequency_hz.total_cmp(&b.mesh_frequency_hz));
        v
    };
    let (up, down) = (curve(Direction::Up), curve(Direction::Down));
    let bounces = |p: &&SweepPoint| p.loss_of_contact_fraction > 0.0;
    // Going up: where the teeth part for good; going down: the last point
    // still apart.
    let up_for_good = up
        .iter()
        .rposition(|p| !bounces(p))
        .and_then(|i| up.get(i + 1))
        .map(|p| p.mesh_frequency_hz);
    let down_lowest = down
        .iter()
        .find(|p| bounces(p))
        .map(|p| p.mesh_frequency_hz);
    let series = |v: &[&SweepPoint]| {
        v.iter()
            .map(|p| (p.mesh_frequency_hz, p.dynamic_factor))
            .collect::<Vec<_>>()
    };
    let hz = |f: Option<f64>| f.map_or("–".to_string(), |f| format!("{f:.0} Hz"));
    let text = format!(
        "# 5. The speed sweep: jumps and hysteresis\n\n\
The book's pair at {} N swept from 400 to 1400 Hz and back, every point started from the settled state of the one before (`sweep --start previous --direction both`), as a drive speeding up and slowing down would carry its vibration along.\n\n\
**Look at** the dynamic factor (peak force / mean load) up (red) and down (blue): they lie on top of each other where the teeth stay in contact, and split where they part.\n\n\
**The figures of this sweep:**\n\n\
- going **up**, the teeth part for good from **{}**;\n\
- coming **down**, they keep bouncing down to **{}**;\n\
- in between, the pair has two ways to run at one speed: in contact, or bouncing. Which it takes depends on where it came from: **jump hysteresis**, the signature of a nonlinear system. A sweep that restarts every point from rest, as the book's program does, cannot show it.\n\n\
`gearbounce runup` runs the same band as a continuous ramp (chapter 7).\n",
        d.run().mean_load_n(),
        hz(up_for_good),
        hz(down_lowest),
    );
    Ok(Chapter {
        number: 5,
        title: "the speed sweep: jumps and hysteresis".into(),
        text,
        views: vec![View {
            title: "Dynamic factor against mesh frequency: up and down".into(),
            drawing: Drawing::Plot(time_plot(
                "mesh frequency (Hz)",
                "dynamic factor (peak / mean load)",
                vec![
                    ("up".into(), RED, series(&up)),
                    ("down".into(), BLUE, series(&down)),
                ],
                Vec::new(),
            )),
        }],
    })
}

fn chapter_6(configs: &Path) -> Result<Chapter, TourError> {
    let double = design(
        configs,
        "smith-helical.toml",
        &sets(&[
            "mesh.backlash_m=100e-6",
            "run.mean_load_n=500",
            "run.mesh_frequency_hz=1150",
            "run.phase=exact",
            "run.meshes=80",
        ]),
    )?;
    let single = design(
        configs,
        "smith-helical.toml",
        &sets(&["mesh.backlash_m=100e-6"]),
    )?;
    let (m, s) = run(6, &double, false)?;
    let (_, s1) = run(6, &single, false)?;
    let back = s.back_flank.as_ref();
    let drive: Vec<(f64, f64)> = m
        .rows
        .iter()
        .map(|r| (r.time_s * 1e3, r.contact_force_n))
        .collect();
    let coast: Vec<(f64, f64)> = m
        .rows
        .iter()
        .map(|r| (r.time_s * 1e3, r.back_contact_force_n))
        .collect();
    let p = pattern(6, &s)?;
    let back_view = p.back.as_ref().map(|cells| {
        let top = cells.mean_load_n.iter().copied().fold(0.0f64, f64::max);
        let centre = p.centre(cells).map(|c| (c.face_mm, c.path_mm));
        View {
            title: "Back-flank pattern: mean load per cell (N)".into(),
            drawing: Drawing::Map(Box::new(crate::record::flank::picture(
                p,
                &cells.mean_load_n,
                Some(top),
                "mean load per cell (N)",
                centre,
                p.active_bins(crate::record::flank::ACTIVE_MARGIN_BINS),
            ))),
        }
    });
    let back_load = p
        .back
        .as_ref()
        .map_or(0.0, |c| c.mean_load_n.iter().sum::<f64>());
    let text = format!(
        "# 6. Backlash and the back flank\n\n\
Real teeth have a gap behind them: **backlash** ({:.0} µm here). Lightly loaded ({} N) and fast ({} Hz), the pair bounces so hard that it crosses the gap and strikes the **back flanks**, the coast side of the teeth.\n\n\
**Look at** the two forces: drive flank (red) and back flank (blue). Each blue spike is a back-flank impact, and it throws the pair back onto the drive flanks.\n\n\
**The figures of this run:**\n\n\
- back-flank impacts: **{}**, the largest back-flank force **{:.0} N**, the back flanks in contact **{:.1} %** of the time;\n\
- the back flanks carried a mean of {back_load:.1} N, in the pattern below: at the −x end, because the misalignment that closes the drive flanks at +x opens them there and closes the back flanks instead;\n\
- the book's case with the same backlash ({} N, {} Hz) bounces too, but only on the drive flanks: **{}** back-flank impacts. That is the difference between a *single-sided* and a *double-sided* impact regime, and `sweep --loads ...` maps where each occurs.\n",
        double.mesh().backlash_m().unwrap_or(0.0) * 1e6,
        double.run().mean_load_n(),
        double.run().mesh_frequency_hz(),
        back.map_or(0, |b| b.impacts),
        back.map_or(0.0, |b| b.max_force_n),
        100.0 * back.map_or(0.0, |b| b.contact_fraction),
        single.run().mean_load_n(),
        single.run().mesh_frequency_hz(),
        s1.back_flank.as_ref().map_or(0, |b| b.impacts),
    );
    let mut views = vec![View {
        title: "Drive- and back-flank forces (N) against time (ms)".into(),
        drawing: Drawing::Plot(time_plot(
            "time (ms)",
            "contact force (N)",
            vec![
                ("drive flank".into(), RED, drive),
                ("back flank".into(), BLUE, coast),
            ],
            Vec::new(),
        )),
    }];
    views.extend(back_view);
    Ok(Chapter {
        number: 6,
        title: "backlash and the back flank".into(),
        text,
        views,
    })
}

fn chapter_7(configs: &Path) -> Result<Chapter, TourError> {
    let d = design(configs, "runup.toml", &[])?;
    let r = Runup::new(&d, 400.0, 1400.0, 2.0).map_err(|e| TourError::Other {
        chapter: 7,
        cause: e.to_string(),
    })?;
    let mut mem = MemoryRecorder::default();
    let out = r
        .simulation()
        .run(&mut mem, None)
        .map_err(|cause| TourError::Sim { chapter: 7, cause })?;
    let s = out.summary;
    let u = s.runup.as_deref();
    let bands = u.map_or(String::new(), |u| {
        u.bounce_bands_hz
            .iter()
            .map(|b| format!("{:.0}–{:.0} Hz", b[0], b[1]))
            .collect::<Vec<_>>()
            .join(", ")
    });
    let (peak, at) = u.map_or((0.0, 0.0), |u| {
        (u.max_contact_force_n, u.max_force_frequency_hz)
    });
    let text = format!(
        "# 7. A run-up through the bounce band\n\n\
What a test rig records: the book's pair (with numbered teeth, so the speed also reads in rpm) run up from 400 to 1400 Hz of mesh frequency in 2 s at {} N.\n\n\
**Look at** the order map (the first tab at the right; speed across, mesh order up): the mesh orders 1, 2, 3 are the horizontal bands; the white curves are the natural frequencies in contact, which cross the orders where a harmonic of the mesh meets a resonance. The waterfall (the next tab) shows the same against frequency, with the Campbell lines; the order tracks (the last) follow orders 1 to 3 of three signals, in orange where the teeth were apart.\n\n\
**The figures of this run-up:** the teeth part at **{bands}**; the force peaks at **{peak:.0} N** at {at:.0} Hz. A slower ramp gives the sweep's up curve (chapter 5); a coast-down keeps bouncing lower, the hysteresis again. `gearbounce orders` reads a rig's own CSV the same way, and `compare` holds the two against each other.\n",
        d.run().mean_load_n(),
    );
    Ok(Chapter {
        number: 7,
        title: "a run-up through the bounce band: order map, waterfall, Campbell lines".into(),
        text,
        views: vec![View {
            title: String::new(),
            drawing: Drawing::Orders(Box::new(s)),
        }],
    })
}

fn chapter_8(configs: &Path) -> Result<Chapter, TourError> {
    let d = design(configs, "pitch-errors.toml", &[])?;
    let (_, s) = run(8, &d, false)?;
    let t = s.teeth.as_ref();
    let hardest = |rows: &[crate::sim::ToothStats]| {
        rows.iter()
            .max_by(|a, b| a.peak_force_n.total_cmp(&b.peak_force_n))
            .map(|r| (r.tooth as usize, r.peak_force_n))
    };
    let (p, w) = t.map_or((None, None), |t| {
        (hardest(&t.per_tooth.pinion), hardest(&t.per_tooth.wheel))
    });
    let side = t
        .and_then(|t| t.sidebands.first())
        .map_or("none".to_string(), |b| {
            format!("{:.1} Hz ({}, {:.0} N)", b.frequency_hz, b.label, b.force_n)
        });
    let tooth = |x: Option<(usize, f64)>| {
        x.map_or("–".to_string(), |(n, f)| format!("tooth {n} ({f:.0} N)"))
    };
    let text = format!(
        "# 8. Real teeth: which tooth strikes\n\n\
Real gears are not perfect: every tooth stands a little ahead of or behind its place (pitch error), and each gear turns slightly off its centre (runout). `configs/pitch-errors.toml` gives the book's pair 37 and 59 teeth with the errors of an ISO 1328 grade 6 pair.\n\n\
**Look at** the per-tooth plots (the tabs at the right, one for each gear): every tooth's largest load, the peak force after the impacts it struck, how long it spent apart, and the force of the impacts that followed its release. The errors make some teeth strike harder than others, and the tooth to blame is not always the one that strikes. Where the pair bounces every mesh anyway, a tooth standing proud holds the mesh apart, and its follower strikes when it leaves; at a speed where ideal teeth would stay in contact, a proud tooth can be what makes the pair bounce, and then it strikes itself, once a turn (`configs/proud-tooth.toml`). The Revolutions tab averages the forces over one revolution of each gear, the once-per-revolution pattern runout leaves; Shaft orders holds their spectra, with the sidebands round each mesh harmonic named.\n\n\
**The figures of this run:** the hardest striker on the pinion is **{}**, on the wheel **{}**; the strongest sideband of the contact force is at {side}. These are what an engineer looks for on a rig when the question is *which tooth, on which gear*.\n",
        tooth(p),
        tooth(w),
    );
    Ok(Chapter {
        number: 8,
        title: "real teeth: which tooth strikes".into(),
        text,
        views: vec![View {
            title: String::new(),
            drawing: Drawing::Teeth(Box::new(s)),
        }],
    })
}

impl TourProduct {
    /// Runs every chapter's runs of the configs in `configs`.
    pub fn build(configs: &Path) -> Result<TourProduct, TourError> {
        Ok(TourProduct {
            chapters: vec![
                chapter_1(configs)?,
                chapter_2(configs)?,
                chapter_3(configs)?,
                chapter_4(configs)?,
                chapter_5(configs)?,
                chapter_6(configs)?,
                chapter_7(configs)?,
                chapter_8(configs)?,
            ],
            open_chapter: 1,
        })
    }

    /// The chapter titles, numbered, as `inspect` lists them.
    pub fn titles(&self) -> Vec<String> {
        self.chapters
            .iter()
            .map(|c| format!("chapter {}: {}", c.number, c.title))
            .collect()
    }
}

/// The entity of view `v` of chapter `c`.
fn view_entity(c: usize, v: usize) -> String {
    format!("/tour/{c}/view_{}", v + 1)
}

impl Product for TourProduct {
    fn title(&self) -> String {
        "gearbounce tour".to_string()
    }

    fn blueprint(&self) -> Blueprint {
        let tabs: Vec<ContainerLike> = self
            .chapters
            .iter()
            .map(|c| {
                let text: ContainerLike =
                    TextDocumentView::new(format!("{}. {}", c.number, c.title))
                        .with_origin(format!("/tour/{}/text", c.number))
                        .into();
                let views: Vec<ContainerLike> = c
                    .views
                    .iter()
                    .enumerate()
                    .map(|(v, view)| match &view.drawing {
                        // Beside the text, the run's views go in tabs of
                        // their own, so that each draws large enough to read.
                        Drawing::Orders(_) => crate::record::tabbed_orders_view(
                            &crate::sim::orders::RUNUP_SIGNALS
                                .iter()
                                .map(|s| s.to_string())
                                .collect::<Vec<_>>(),
                        ),
                        Drawing::Teeth(s) => {
                            Tabs::new(crate::record::teeth_views(s.shaft.is_some())).into()
                        }
                        _ => Spatial2DView::new(view.title.clone())
                            .with_origin(view_entity(c.number, v))
                            .into(),
                    })
                    .collect();
                let side: ContainerLike = if views.len() > 2 {
                    let mut it = views.into_iter();
                    let first: Vec<ContainerLike> = it.by_ref().take(2).collect();
                    Vertical::new([
                        Horizontal::new(first).into(),
                        Vertical::new(it.collect::<Vec<_>>()).into(),
                    ])
                    .into()
                } else {
                    Vertical::new(views).into()
                };
                Horizontal::new([text, side])
                    .with_column_shares([1.2, 2.0])
                    .with_name(format!("{}. {}", c.number, short_title(&c.title)))
                    .into()
            })
            .collect();
        let mut tabs = tabs;
        let first = self.open_chapter.clamp(1, tabs.len().max(1)) - 1;
        let n = tabs.len();
        tabs.rotate_left(first.min(n));
        crate::format::rrd::collapsed_panels(Blueprint::new(Tabs::new(tabs)))
    }

    fn write_rrd(&self, out: &RrdStream) -> Result<(), RecordError> {
        let (rec, path) = (out.rec(), out.path());
        let e = |x: rerun::RecordingStreamError| RecordError::rerun(path, x);
        for c in &self.chapters {
            rec.log_static(
                format!("/tour/{}/text", c.number),
                &TextDocument::from_markdown(c.text.clone()),
            )
            .map_err(e)?;
            for (v, view) in c.views.iter().enumerate() {
                let entity = view_entity(c.number, v);
                match &view.drawing {
                    Drawing::Plot(p) => p.log(rec, &entity).map_err(e)?,
                    Drawing::Map(m) => m.log(rec, &entity).map_err(e)?,
                    Drawing::Sweep(s) => log_sweep(rec, &entity, s).map_err(e)?,
                    Drawing::Orders(s) => {
                        if let Some(u) = &s.runup {
                            if let Some(a) = &u.orders {
                                crate::record::log_orders(
                                    rec,
                                    path,
                                    a,
                                    &u.campbell,
                                    &u.bounce_bands_hz,
                                    s.teeth.as_ref().map(|t| t.pinion_teeth),
                                )?;
                            }
                        }
                    }
                    Drawing::Teeth(s) => crate::record::log_teeth(rec, path, s)?,
                }
            }
        }
        let text = |s: &str| [rerun::components::Text::from(s)];
        let titles =
            serde_json::to_string(&self.titles()).map_err(|x| RecordError::rerun(path, x))?;
        rec.send_property(
            PROPERTY_GEARBOUNCE,
            &AnyValues::default()
                .with_component::<rerun::components::Text>(key::KIND, text("tour"))
                .with_component::<rerun::components::Text>(key::STATUS, text("complete"))
                .with_component::<rerun::components::Text>(key::VARIANT, text("tour"))
                .with_component::<rerun::components::Text>(
                    key::GEARBOUNCE_VERSION,
                    text(crate::VERSION),
                )
                .with_component::<rerun::components::Text>(key::CHAPTERS_JSON, text(&titles)),
        )
        .map_err(e)
    }
}

/// A chapter's tab name: its title up to the first colon.
fn short_title(title: &str) -> String {
    title.split(':').next().unwrap_or(title).to_string()
}

/// Colour of a slice by its load: grey apart, green to red at
/// [`FULL_LOAD_N`].
fn load_rgb(load_n: f64) -> [u8; 3] {
    if !load_n.is_finite() {
        return [150, 150, 150];
    }
    let heat = (load_n / FULL_LOAD_N).clamp(0.0, 1.0);
    [
        (60.0 + 195.0 * heat) as u8,
        (180.0 * (1.0 - heat) + 40.0) as u8,
        (60.0 * (1.0 - heat)) as u8,
    ]
}

/// Logs the line animation: the face and the pitch line static, the
/// slices on the `mesh_step` timeline.
fn log_sweep(
    rec: &rerun::RecordingStream,
    entity: &str,
    s: &LineSweep,
) -> Result<(), rerun::RecordingStreamError> {
    // Screen y grows downwards: the path is drawn with its + (the pinion
    // tip) up.
    let (w, h) = (s.half_face_mm as f32, s.half_path_mm as f32);
    rec.log_static(
        format!("{entity}/outline"),
        &LineStrips2D::new([
            vec![[-w, -h], [w, -h], [w, h], [-w, h], [-w, -h]],
            vec![[-w, 0.0], [w, 0.0]],
        ])
        .with_colors([Color::from_rgb(90, 90, 90), Color::from_rgb(200, 200, 200)]),
    )?;
    for (k, frame) in s.frames.iter().enumerate() {
        rec.set_time_sequence("mesh_step", k as i64);
        let (points, colours): (Vec<[f32; 2]>, Vec<Color>) = frame
            .iter()
            .filter(|p| (p.1 as f32).abs() <= h)
            .map(|(x, y, load)| {
                let c = load_rgb(*load);
                ([*x as f32, -(*y as f32)], Color::from_rgb(c[0], c[1], c[2]))
            })
            .unzip();
        rec.log(
            format!("{entity}/slices"),
            &Points2D::new(points).with_colors(colours).with_radii([1.6]),
        )?;
    }
    rec.reset_time();
    Ok(())
}
