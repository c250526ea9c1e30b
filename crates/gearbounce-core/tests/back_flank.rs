//! Back-flank contact (`mesh.backlash_m`): checked against a clearance
//! oscillator written here from the model's equations, shown to change
//! nothing while the backlash is never taken up, and shown to bound the
//! separation by the backlash plus the back flank's compression.

mod common;

use common::design;
use gearbounce_core::config::Design;
use gearbounce_core::schema::MemoryRecorder;
use gearbounce_core::sim::{Observer, ObserverError, Sample, Simulation};

/// Per instant: drive force, back force, pitch interference (N, N, m).
#[derive(Default)]
struct Forces(Vec<(f64, f64, f64)>);

impl Observer for Forces {
    fn sample(&mut self, s: &Sample<'_>) -> Result<(), ObserverError> {
        self.0.push((
            s.contact.force_n,
            s.back_contact.force_n,
            s.pitch_interference_m,
        ));
        Ok(())
    }
}

fn forces(d: &Design) -> Vec<(f64, f64, f64)> {
    let mut f = Forces::default();
    Simulation::new(d).run(&mut f, None).expect("runs");
    f.0
}

/// The reduced pair: spur, one contact line, one slice over the whole
/// face, so the contact is one piecewise-linear spring on each flank whose
/// clearance the tip relief changes through each mesh cycle.
const REDUCED: [&str; 6] = [
    "mesh.tan_base_helix=0",
    "mesh.contact_lines=1",
    "mesh.slices=1",
    "run.mean_load_n=500",
    "run.mesh_frequency_hz=1150",
    "mesh.backlash_m=20e-6",
];

/// The same pair stepped by a separate implementation of the book's
/// equations (see `notes`: four coordinates along the line of action,
/// symplectic Euler, the static start, damping only in contact) with a
/// second flank `backlash` behind the first. Per instant: drive force,
/// back force, pitch interference.
fn clearance_oscillator(d: &Design) -> Vec<(f64, f64, f64)> {
    let (p, w, m, r) = (d.pinion(), d.wheel(), d.mesh(), d.run());
    let (sp, mp, bp) = (
        p.lateral_stiffness_n_per_m(),
        p.lateral_mass_kg(),
        p.lateral_damping_n_s_per_m(),
    );
    let (sw, mw, bw) = (
        w.lateral_stiffness_n_per_m(),
        w.lateral_mass_kg(),
        w.lateral_damping_n_s_per_m(),
    );
    let (kp, ip, qp) = (
        p.torsional_stiffness_n_per_m(),
        p.torsional_mass_kg(),
        p.torsional_damping_n_s_per_m(),
    );
    let (kw, iw, qw) = (
        w.torsional_stiffness_n_per_m(),
        w.torsional_mass_kg(),
        w.torsional_damping_n_s_per_m(),
    );
    let load = r.mean_load_n();
    let dt = r.time_step_s();
    let b = m.backlash_m().expect("a backlash");
    // One slice spanning the face, at the face centre: no helix, no
    // misalignment term.
    let k_line = m.tooth_stiffness_n_per_m2() * m.face_width_m();
    let c_over_k = m.tooth_damping_n_s_per_m2() / m.tooth_stiffness_n_per_m2();
    let pb = m.base_pitch_m();
    let start = m.relief_start_fraction() * pb;
    let span = (0.5 - m.relief_start_fraction()) * pb;
    let relief_at = |y: f64| (m.tip_relief_m() * (y.abs() - start) / span).max(0.0);
    // Book mode: whole steps per mesh; the line sweeps from the pitch point
    // one base pitch outwards, then the next tooth takes over.
    let steps_per_mesh = (1.0 / (r.mesh_frequency_hz() * dt)).round();
    let total = (r.meshes() as f64 * steps_per_mesh) as u64;
    let pretwist = load * (1.0 / kp + 1.0 / sp + 1.0 / sw + 1.0 / kw);
    let mut x = [-load / sp, -load / sw, 0.0, -load / kw];
    x[2] = -(x[0] + x[1] + x[3]);
    let mut v = [0.0f64; 4];
    let mut out = Vec::new();
    for k in 0..=total {
        let ccp = x[0] + x[1] + x[2] + x[3];
        let ccpv = v[0] + v[1] + v[2] + v[3];
        let step = (k + 1) as f64;
        let position = step - ((step / steps_per_mesh).ceil() - 1.0) * steps_per_mesh;
        let relief = relief_at(position * pb / steps_per_mesh);
        let drive = ccp - relief;
        let f_drive = if drive > 0.0 {
            k_line * (drive + c_over_k * ccpv)
        } else {
            0.0
        };
        let back = -ccp - b - relief;
        let f_back = if back > 0.0 {
            k_line * (back - c_over_k * ccpv)
        } else {
            0.0
        };
        out.push((f_drive, f_back, ccp));
        let f = f_drive - f_back;
        let a = [
            -(f + sp * x[0] + bp * v[0]) / mp,
            -(f + sw * x[1] + bw * v[1]) / mw,
            -(f + kp * (x[2] - pretwist) + qp * v[2]) / ip,
            -(f + kw * x[3] + qw * v[3]) / iw,
        ];
        for i in 0..4 {
            v[i] += a[i] * dt;
            x[i] += v[i] * dt;
        }
    }
    out
}

#[test]
fn the_reduced_pair_equals_a_separately_written_clearance_oscillator() {
    let d = design(&REDUCED);
    let ours = forces(&d);
    let theirs = clearance_oscillator(&d);
    assert_eq!(ours.len(), theirs.len(), "instants");
    let scale_n = ours
        .iter()
        .map(|f| f.0.abs().max(f.1.abs()))
        .fold(0.0, f64::max);
    let scale_m = ours.iter().map(|f| f.2.abs()).fold(0.0, f64::max);
    let back_impacts = ours
        .windows(2)
        .filter(|w| w[0].1 == 0.0 && w[1].1 > 0.0)
        .count();
    assert!(
        back_impacts >= 3,
        "the case must hit the back flank: {back_impacts} impacts"
    );
    let mut worst = 0.0f64;
    for (k, (a, b)) in ours.iter().zip(&theirs).enumerate() {
        let e = ((a.0 - b.0).abs() / scale_n)
            .max((a.1 - b.1).abs() / scale_n)
            .max((a.2 - b.2).abs() / scale_m);
        assert!(
            e <= 1e-9,
            "instant {k}: ours {a:?}, the oscillator's {b:?} (relative {e:.2e})"
        );
        worst = worst.max(e);
    }
    println!(
        "{} instants, {back_impacts} back-flank impacts, largest relative difference {worst:.2e}",
        ours.len()
    );
}

#[test]
fn a_backlash_never_taken_up_changes_nothing() {
    // The book case separates by at most about 60 µm; 1 mm is never taken up.
    let plain = design(&[]);
    let wide = design(&["mesh.backlash_m=1e-3"]);
    let mut a = MemoryRecorder::with_interference();
    let mut b = MemoryRecorder::with_interference();
    Simulation::new(&plain).run(&mut a, None).expect("runs");
    Simulation::new(&wide).run(&mut b, None).expect("runs");
    assert_eq!(a.rows.len(), b.rows.len());
    for (x, y) in a.rows.iter().zip(&b.rows) {
        assert_eq!(
            x.scalars_si().map(f64::to_bits),
            y.scalars_si().map(f64::to_bits)
        );
        assert_eq!(x.slices_in_contact, y.slices_in_contact);
        assert_eq!(y.back_contact_force_n, 0.0);
    }
    assert_eq!(a.interference_m, b.interference_m);
    let (sa, sb) = (a.summary.expect("summary"), b.summary.expect("summary"));
    let back = sb.back_flank.clone().expect("back-flank figures");
    assert_eq!(back.impacts, 0);
    assert_eq!(back.max_force_n, 0.0);
    let mut sb = sb;
    sb.back_flank = None;
    assert_eq!(sa, sb, "every other figure is bit-identical");
}

/// Largest compression of the back flanks (m) carrying `force_n` statically,
/// over every mesh position of a run: the interference at the pitch point
/// beyond the backlash at which the undamped back-flank force equals it.
fn static_back_compression_m(sim: &Simulation, force_n: f64) -> f64 {
    let c = sim.contact();
    let b = c.backlash_m().expect("a backlash");
    let n = c.lines() * c.slices();
    let (mut relief, mut gaps, mut back_gaps) =
        (vec![0.0; n], vec![0.0; c.lines()], vec![0.0; c.lines()]);
    let mut worst = 0.0f64;
    let positions = sim.steps_per_mesh().ceil() as u64;
    for step in 1..=positions {
        c.relief_pattern(sim.mesh_shift_m(step), &mut relief, &mut gaps);
        c.back_line_gaps(&relief, &mut back_gaps);
        let force_at = |compression: f64| {
            c.evaluate_back(-b - compression, 0.0, &relief, &back_gaps, None)
                .force_n
        };
        // The force grows with the compression: bisect for `force_n`.
        let (mut lo, mut hi) = (0.0, 1e-6);
        while force_at(hi) < force_n {
            hi *= 2.0;
            assert!(hi < 1.0, "no compression carries {force_n} N");
        }
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if force_at(mid) < force_n {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        worst = worst.max(hi);
    }
    worst
}

#[test]
fn separation_is_bounded_by_the_backlash_and_the_back_flank_compression() {
    let backlash_m = 100e-6;
    let d = design(&[
        "run.mean_load_n=500",
        "run.mesh_frequency_hz=1150",
        "mesh.backlash_m=100e-6",
    ]);
    let sim = Simulation::new(&d);
    let mut rec = MemoryRecorder::default();
    sim.run(&mut rec, None).expect("runs");
    let summary = rec.summary.expect("summary");
    let back = summary.back_flank.expect("back-flank figures");
    assert!(
        back.impacts > 0,
        "500 N at 1150 Hz with 100 µm backlash hits the back flanks"
    );
    let separation_m = rec
        .rows
        .iter()
        .map(|r| -r.pitch_interference_m)
        .fold(f64::MIN, f64::max);
    let compression_m = static_back_compression_m(&sim, back.max_force_n);
    println!(
        "{} back-flank impacts, peak back force {:.0} N, largest separation {:.2} µm \
         = backlash + {:.2} µm; static compression under the peak {:.2} µm",
        back.impacts,
        back.max_force_n,
        separation_m * 1e6,
        (separation_m - backlash_m) * 1e6,
        compression_m * 1e6
    );
    assert!(separation_m > backlash_m, "the back flanks were reached");
    assert!(
        separation_m <= backlash_m + compression_m,
        "separation {separation_m:e} m beyond backlash {backlash_m:e} m + compression {compression_m:e} m"
    );
}
