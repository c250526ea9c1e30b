//! The `.rrd` views of a run whose teeth are numbered: the per-tooth table
//! as labelled plots (each tooth's own peak load, the force after its
//! impacts, the time apart after it was last in contact, the force of the
//! impacts that followed its release), the spectrum of
//! the contact and pinion bearing forces with the mesh harmonics and the
//! strongest shaft-order sidebands named, a close view of the sidebands
//! round the mesh frequency, and the forces averaged over one revolution of
//! each shaft. Written at the end of the run, from its summary.

use rerun::blueprint::{ContainerLike, Grid, Spatial2DView, Vertical};
use rerun::RecordingStream;

use crate::format::rrd::plot::{Plot, Series};
use crate::format::RecordError;
use crate::schema::{SHAFT, TEETH};
use crate::sim::shaft::{Gear, ShaftAnalysis, Sideband};
use crate::sim::{PerTooth, RunSummary, ToothStats};

/// Colours of the contact force and the bearing force.
const FORCE_RGB: [u8; 3] = [220, 50, 47];
const BEARING_RGB: [u8; 3] = [211, 54, 130];
/// Colour of each gear's per-tooth figures.
const GEAR_RGB: [[u8; 3]; 2] = [[38, 139, 210], [133, 153, 0]];

/// The per-tooth figures drawn: (entity leaf, title, y axis, value).
type Figure = (
    &'static str,
    &'static str,
    &'static str,
    fn(&ToothStats) -> f64,
);
const FIGURES: [Figure; 4] = [
    ("peak_load", "largest load carried", "peak load (N)", |s| {
        s.peak_load_n
    }),
    (
        "impact_force",
        "force after its impacts",
        "peak force after impact (N)",
        |s| s.peak_force_n,
    ),
    (
        "time_apart",
        "time apart after contact",
        "time apart (ms)",
        |s| s.time_apart_s * 1e3,
    ),
    (
        "release_force",
        "force after its release",
        "peak force after its release (N)",
        |s| s.release_peak_force_n,
    ),
];

/// The entity of one gear's figure.
fn figure_entity(gear: Gear, leaf: &str) -> String {
    format!("{TEETH}/{}/{leaf}", gear.as_str())
}

/// The views of the teeth and (with `shaft`, at a steady speed) of the
/// revolutions and the shaft orders, for the run's layout: a tab for each
/// gear's teeth (its four figures two by two), one for the forces over a
/// revolution of each shaft (one above the other, each across the window)
/// and one for the spectra. Four plots to a tab is what a window of 1600
/// by 1000 pixels shows at the size their labels are laid out for; the
/// names match [`super::rrd::run_tabs`].
pub(crate) fn views(shaft: bool) -> Vec<ContainerLike> {
    let mut tabs: Vec<ContainerLike> = [Gear::Pinion, Gear::Wheel]
        .into_iter()
        .map(|gear| {
            let figures: Vec<ContainerLike> = FIGURES
                .iter()
                .map(|(leaf, title, _, _)| {
                    Spatial2DView::new(format!("{} teeth: {title}", gear.as_str()))
                        .with_origin(figure_entity(gear, leaf))
                        .into()
                })
                .collect();
            let name = match gear {
                Gear::Pinion => "Pinion teeth",
                Gear::Wheel => "Wheel teeth",
            };
            Grid::new(figures)
                .with_grid_columns(2)
                .with_name(name)
                .into()
        })
        .collect();
    if shaft {
        tabs.push(
            Vertical::new([
                Spatial2DView::new("Forces over one pinion revolution (time-synchronous average)")
                    .with_origin(format!("{SHAFT}/revolution/pinion"))
                    .into(),
                Spatial2DView::new("Forces over one wheel revolution (time-synchronous average)")
                    .with_origin(format!("{SHAFT}/revolution/wheel"))
                    .into(),
            ])
            .with_name("Revolutions")
            .into(),
        );
        tabs.push(
            Grid::new([
                Spatial2DView::new(
                    "Contact-force spectrum: mesh harmonics and the strongest sidebands",
                )
                .with_origin(format!("{SHAFT}/spectrum/contact_force"))
                .into(),
                Spatial2DView::new("Pinion-bearing-force spectrum")
                    .with_origin(format!("{SHAFT}/spectrum/bearing_force"))
                    .into(),
                Spatial2DView::new(
                    "Sidebands round the mesh frequency: f_mesh ± n f_pinion, ± n f_wheel",
                )
                .with_origin(format!("{SHAFT}/sidebands"))
                .into(),
            ])
            .with_grid_columns(2)
            .with_name("Shaft orders")
            .into(),
        );
    }
    tabs
}

/// The labels of the mesh harmonics, at their amplitudes, for the spectrum
/// of `force` (`true`) or of the bearing force.
fn named_lines(s: &ShaftAnalysis, force: bool) -> Vec<((f64, f64), String)> {
    let amp = |l: &Sideband| if force { l.force_n } else { l.bearing_n };
    s.lines
        .iter()
        .filter(|l| l.order == 0)
        .map(|l| {
            (
                (l.frequency_hz, amp(l)),
                format!("{}: {:.0} N", l.label, amp(l)),
            )
        })
        .collect()
}

/// Logs the per-tooth plots, the spectra and the revolution averages of
/// `summary`, when it has them.
pub(crate) fn log(
    rec: &RecordingStream,
    path: &std::path::Path,
    summary: &RunSummary,
) -> Result<(), RecordError> {
    let e = |x: rerun::RecordingStreamError| RecordError::rerun(path, x);
    let Some(teeth) = &summary.teeth else {
        return Ok(());
    };
    log_per_tooth(rec, &teeth.per_tooth).map_err(e)?;
    let Some(s) = &summary.shaft else {
        return Ok(());
    };
    let spectrum = |force: bool| -> Plot {
        let amps = if force {
            &s.force_amplitude_n
        } else {
            &s.bearing_amplitude_n
        };
        Plot {
            x_title: "frequency (Hz)".to_string(),
            y_title: if force {
                "contact-force amplitude (N)".to_string()
            } else {
                "pinion-bearing-force amplitude (N)".to_string()
            },
            series: vec![Series {
                name: String::new(),
                rgb: if force { FORCE_RGB } else { BEARING_RGB },
                line: true,
                // Bin 0 (the mean is taken off) left out.
                points: s
                    .frequencies_hz
                    .iter()
                    .zip(amps)
                    .skip(1)
                    .map(|(&f, &a)| (f, a))
                    .collect(),
            }],
            picks: named_lines(s, force),
            y_max: None,
        }
    };
    spectrum(true)
        .log(rec, &format!("{SHAFT}/spectrum/contact_force"))
        .map_err(e)?;
    spectrum(false)
        .log(rec, &format!("{SHAFT}/spectrum/bearing_force"))
        .map_err(e)?;
    // The close view: f_mesh ± 3.5 pinion orders (or wheel orders, if those
    // reach further).
    let half = 3.5 * s.pinion_hz.max(s.wheel_hz);
    let (lo, hi) = (s.mesh_frequency_hz - half, s.mesh_frequency_hz + half);
    let near: Vec<(f64, f64)> = s
        .frequencies_hz
        .iter()
        .zip(&s.force_amplitude_n)
        .filter(|(f, _)| **f >= lo && **f <= hi)
        .map(|(&f, &a)| (f, a))
        .collect();
    // The strongest sidebands of the first mesh harmonic, named with their
    // amplitudes; the scale is theirs (the mesh line goes off the top).
    let mut beside: Vec<&Sideband> = s
        .lines
        .iter()
        .filter(|l| l.harmonic == 1 && l.order != 0)
        .collect();
    beside.sort_by(|a, b| b.force_n.total_cmp(&a.force_n));
    beside.truncate(4);
    let tallest = beside.first().map_or(0.0, |l| l.force_n);
    let named: Vec<((f64, f64), String)> = beside
        .iter()
        .map(|l| {
            let sign = if l.order < 0 { '−' } else { '+' };
            let shaft = if l.shaft == Gear::Pinion { "p" } else { "w" };
            (
                (l.frequency_hz, l.force_n),
                format!("{sign}{} f_{shaft}: {:.0} N", l.order.abs(), l.force_n),
            )
        })
        .collect();
    Plot {
        x_title: format!(
            "frequency (Hz): f_mesh {:.1} Hz, f_p (pinion) {:.2} Hz, f_w (wheel) {:.2} Hz",
            s.mesh_frequency_hz, s.pinion_hz, s.wheel_hz
        ),
        y_title: "contact-force amplitude (N)".to_string(),
        series: vec![Series {
            name: String::new(),
            rgb: FORCE_RGB,
            line: true,
            points: near,
        }],
        picks: named,
        y_max: (tallest > 0.0).then_some(1.6 * tallest),
    }
    .log(rec, &format!("{SHAFT}/sidebands"))
    .map_err(e)?;
    for (gear, r) in [
        (Gear::Pinion, &s.pinion_revolution),
        (Gear::Wheel, &s.wheel_revolution),
    ] {
        if r.revolutions == 0 {
            continue;
        }
        let points = |v: &[f64]| -> Vec<(f64, f64)> {
            r.angle_deg.iter().zip(v).map(|(&a, &f)| (a, f)).collect()
        };
        // The tooth with the largest average contact force, named.
        let peak = r
            .force_n
            .iter()
            .enumerate()
            .filter(|(_, v)| v.is_finite())
            .max_by(|a, b| a.1.total_cmp(b.1));
        let picks = peak
            .map(|(i, &f)| {
                let angle = r.angle_deg[i];
                let tooth = (angle / 360.0 * f64::from(r.teeth)).floor() as u32 + 1;
                vec![(
                    (angle, f),
                    format!("{} tooth {tooth} on the pitch line", gear.as_str()),
                )]
            })
            .unwrap_or_default();
        Plot {
            x_title: format!(
                "{} angle from tooth 1 on the pitch line (degrees; {:.2}° a tooth; {} revolutions averaged)",
                gear.as_str(),
                360.0 / f64::from(r.teeth),
                r.revolutions
            ),
            y_title: "force (N)".to_string(),
            series: vec![
                Series {
                    name: "contact force".to_string(),
                    rgb: FORCE_RGB,
                    line: true,
                    points: points(&r.force_n),
                },
                Series {
                    name: "pinion bearing force".to_string(),
                    rgb: BEARING_RGB,
                    line: true,
                    points: points(&r.bearing_n),
                },
            ],
            picks,
            y_max: None,
        }
        .log_wide(rec, &format!("{SHAFT}/revolution/{}", gear.as_str()))
        .map_err(e)?;
    }
    Ok(())
}

/// The per-tooth plots of both gears.
fn log_per_tooth(
    rec: &RecordingStream,
    table: &PerTooth,
) -> Result<(), rerun::RecordingStreamError> {
    for (k, gear) in [Gear::Pinion, Gear::Wheel].into_iter().enumerate() {
        let rows = table.of(gear);
        for (leaf, _, y_title, value) in FIGURES {
            let points: Vec<(f64, f64)> = rows
                .iter()
                .map(|s| (f64::from(s.tooth), value(s)))
                .collect();
            let top = rows
                .iter()
                .max_by(|a, b| value(a).total_cmp(&value(b)))
                .filter(|s| value(s) > 0.0);
            Plot {
                x_title: format!("{} tooth", gear.as_str()),
                y_title: y_title.to_string(),
                series: vec![Series {
                    name: String::new(),
                    rgb: GEAR_RGB[k],
                    line: true,
                    points,
                }],
                picks: top
                    .map(|s| vec![((f64::from(s.tooth), value(s)), format!("tooth {}", s.tooth))])
                    .unwrap_or_default(),
                y_max: None,
            }
            .log(rec, &figure_entity(gear, leaf))?;
        }
    }
    Ok(())
}
