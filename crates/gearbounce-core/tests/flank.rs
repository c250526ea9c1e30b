//! The contact pattern on the flank against what it must be: its cells add
//! up to the mean contact force of the trace; an aligned pair under a
//! heavy load at low speed loads the face symmetrically; the book's
//! misalignment moves the load toward the end where it adds interference;
//! without tip relief more load reaches the ends of the path; the back
//! flanks get a pattern only when they are struck.

mod common;

use common::design_from;
use gearbounce_core::config::Design;
use gearbounce_core::sim::flank::FlankPattern;
use gearbounce_core::sim::{Observer, ObserverError, RunSummary, Sample, Simulation};

/// Wants the flank pattern, and keeps the contact force of every instant.
#[derive(Default)]
struct Forces {
    force_n: Vec<f64>,
}

impl Observer for Forces {
    fn wants_flank_pattern(&self) -> bool {
        true
    }
    fn sample(&mut self, s: &Sample<'_>) -> Result<(), ObserverError> {
        self.force_n.push(s.contact.force_n);
        Ok(())
    }
}

fn run(d: &Design) -> (RunSummary, Vec<f64>) {
    let mut forces = Forces::default();
    let out = Simulation::new(d).run(&mut forces, None).expect("runs");
    (out.summary, forces.force_n)
}

fn pattern(s: &RunSummary) -> &FlankPattern {
    s.flank_pattern.as_deref().expect("a flank pattern")
}

/// The mean load of each slice across the face, over the whole path.
fn across_face(p: &FlankPattern) -> Vec<f64> {
    let s = p.slices();
    let mut out = vec![0.0; s];
    for (n, v) in p.drive.mean_load_n.iter().enumerate() {
        out[n % s] += v;
    }
    out
}

#[test]
fn the_cells_add_up_to_the_mean_contact_force() {
    for (config, sets) in [
        ("configs/smith-helical.toml", vec![]),
        ("configs/heavy-load.toml", vec![]),
        (
            "configs/spur-no-helix.toml",
            vec!["run.mesh_frequency_hz=600"],
        ),
        ("configs/pitch-errors.toml", vec![]),
    ] {
        let d = design_from(config, &sets);
        let (summary, force_n) = run(&d);
        let p = pattern(&summary);
        // The window of the peak force: the instants whose force drives a
        // step after settling (the last instant drives none).
        let settle = d.settle_steps() as usize;
        let window = &force_n[settle.saturating_sub(1)..force_n.len() - 1];
        let mean = window.iter().sum::<f64>() / window.len() as f64;
        let cells: f64 = p.drive.mean_load_n.iter().sum();
        assert_eq!(p.window_instants as usize, window.len(), "{config}");
        assert!(
            ((cells - mean) / mean).abs() < 1e-9,
            "{config}: cells {cells} N against the trace's mean {mean} N"
        );
        assert_eq!(p.drive.mean_load_n.len(), p.slices() * p.bins());
        assert!(p
            .drive
            .contact_share
            .iter()
            .all(|s| (0.0..=1.0).contains(s)));
        assert!(p.back.is_none(), "{config}: no backlash, no back pattern");
    }
}

#[test]
fn an_aligned_pair_heavily_loaded_at_low_speed_loads_the_face_symmetrically() {
    let d = design_from(
        "configs/aligned.toml",
        &[
            "run.mean_load_n=20000",
            "run.mesh_frequency_hz=100",
            "run.meshes=20",
        ],
    );
    let (summary, _) = run(&d);
    let face = across_face(pattern(&summary));
    let top = face.iter().fold(0.0f64, |m, v| m.max(*v));
    let worst = face
        .iter()
        .zip(face.iter().rev())
        .map(|(a, b)| (a - b).abs())
        .fold(0.0f64, f64::max);
    assert!(
        worst <= 0.03 * top,
        "mirror difference {worst:.1} N against {top:.1} N: {face:?}"
    );
    let c = pattern(&summary)
        .centre(&pattern(&summary).drive)
        .expect("loaded");
    assert!(
        c.face_mm.abs() < 0.5,
        "centre {:.3} mm across the face",
        c.face_mm
    );
}

#[test]
fn the_books_misalignment_moves_the_load_to_the_end_it_closes() {
    let load = ["run.mean_load_n=20000", "run.mesh_frequency_hz=100"];
    let aligned = run(&design_from("configs/aligned.toml", &load)).0;
    let book = run(&design_from("configs/smith-helical.toml", &load)).0;
    let a = pattern(&aligned)
        .centre(&pattern(&aligned).drive)
        .expect("loaded");
    let b = pattern(&book)
        .centre(&pattern(&book).drive)
        .expect("loaded");
    // The misalignment adds `m·x_i/S` to slice i: the slices at positive x
    // close first.
    assert!(
        b.face_mm > a.face_mm + 5.0,
        "aligned centre {:.2} mm, misaligned {:.2} mm",
        a.face_mm,
        b.face_mm
    );
    let face = across_face(pattern(&book));
    assert!(face[face.len() - 1] > 2.0 * face[0], "{face:?}");
}

#[test]
fn without_tip_relief_more_load_reaches_the_ends_of_the_path() {
    let at = ["run.mean_load_n=20000", "run.mesh_frequency_hz=100"];
    let with = run(&design_from("configs/aligned.toml", &at)).0;
    let mut without_sets = at.to_vec();
    without_sets.push("mesh.tip_relief_m=0");
    let without = run(&design_from("configs/aligned.toml", &without_sets)).0;
    let (pw, po) = (pattern(&with), pattern(&without));
    // Beyond the relief's start, and beyond half a base pitch.
    for beyond in [pw.relief_start_mm, 0.5 * 17.7] {
        let (a, b) = (
            pw.share_beyond(&pw.drive, beyond),
            po.share_beyond(&po.drive, beyond),
        );
        assert!(
            b > a + 0.05,
            "beyond {beyond} mm: {:.1} % with relief, {:.1} % without",
            100.0 * a,
            100.0 * b
        );
    }
}

#[test]
fn only_a_pair_that_strikes_its_back_flanks_has_a_back_pattern() {
    // Double-sided: 500 N at 1150 Hz with 100 µm backlash strikes the back
    // flanks (tests/back_flank.rs counts the impacts).
    let double = design_from(
        "configs/smith-helical.toml",
        &[
            "mesh.backlash_m=100e-6",
            "run.mean_load_n=500",
            "run.mesh_frequency_hz=1150",
            "run.phase=exact",
        ],
    );
    let (summary, _) = run(&double);
    assert!(summary.back_flank.as_ref().is_some_and(|b| b.impacts > 0));
    let p = pattern(&summary);
    let back = p.back.as_ref().expect("a back-flank pattern with backlash");
    let carried: f64 = back.mean_load_n.iter().sum();
    assert!(carried > 1.0, "back flanks carried {carried} N on average");
    assert!(back.contact_share.iter().any(|s| *s > 0.0));
    // Single-sided: the book's bouncing case with the same backlash parts
    // and strikes again on the drive flanks only.
    let single = design_from("configs/smith-helical.toml", &["mesh.backlash_m=100e-6"]);
    let (summary, _) = run(&single);
    assert_eq!(summary.back_flank.as_ref().map(|b| b.impacts), Some(0));
    let p = pattern(&summary);
    let back = p.back.as_ref().expect("a back-flank pattern with backlash");
    assert!(back.mean_load_n.iter().all(|v| *v == 0.0));
    assert!(back.contact_share.iter().all(|v| *v == 0.0));
    assert!(p.drive.mean_load_n.iter().sum::<f64>() > 100.0);
}
