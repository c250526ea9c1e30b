//! Linear analysis against independent calculations: a hand-derived
//! two-mass case, the matrices rebuilt by differentiating the time-stepping
//! equations, the stability limit of an undamped system, and the receptance
//! model against the time-marching response where the teeth stay in contact.

mod common;

use common::{design, design_from};
use gearbounce_core::linear::receptance::{
    force_per_te, mean_stiffness_and_te_harmonic, static_transmission_error,
};
use gearbounce_core::linear::{semi_implicit_euler_limit_s, LinearSystem};
use gearbounce_core::model::{Pair, State};
use gearbounce_core::schema::MemoryRecorder;
use gearbounce_core::sim::Simulation;
use nalgebra::{Matrix4, SymmetricEigen};

#[test]
fn two_torsional_masses_match_the_closed_form() {
    // Lateral supports made rigid: what is left is the two inertias on their
    // shafts coupled by the mesh spring, whose eigenvalues are
    // ω² = ((a+d) ± √((a−d)² + 4b²))/2, a = (K1+k)/I1, d = (K2+k)/I2, b² = k²/(I1·I2).
    let d = design(&[
        "pinion.lateral_stiffness_n_per_m=1e16",
        "wheel.lateral_stiffness_n_per_m=1e16",
    ]);
    let k = 5e8;
    let modes = LinearSystem::new(&d, k, 0.0).modes().expect("modes");
    let (k1, i1, k2, i2) = (4e6, 20.0, 1.5e7, 90.0);
    let (a, dd) = ((k1 + k) / i1, (k2 + k) / i2);
    let b2 = k * k / (i1 * i2);
    let root = ((a - dd).powi(2) + 4.0 * b2).sqrt();
    let hz = |w2: f64| w2.sqrt() / (2.0 * std::f64::consts::PI);
    let (low, high) = (hz((a + dd - root) / 2.0), hz((a + dd + root) / 2.0));
    assert!(
        (modes[0].natural_frequency_hz - low).abs() <= 1e-6 * low,
        "{} vs {low}",
        modes[0].natural_frequency_hz
    );
    assert!(
        (modes[1].natural_frequency_hz - high).abs() <= 1e-6 * high,
        "{} vs {high}",
        modes[1].natural_frequency_hz
    );
}

#[test]
fn matrices_equal_the_derivatives_of_the_stepping_equations() {
    // M·a = −(K x + C v) with the mesh force k·ccp + c·ccpv: differentiate the
    // accelerations the stepper uses, column by column.
    let d = design(&[]);
    let (k, c) = (6e8, 4e3);
    let pair = Pair::new(&d);
    let system = LinearSystem::new(&d, k, c);
    let at = |x: [f64; 4], v: [f64; 4]| {
        let s = State {
            pinion_lateral_m: x[0],
            wheel_lateral_m: x[1],
            pinion_torsion_m: x[2],
            wheel_torsion_m: x[3],
            pinion_lateral_m_per_s: v[0],
            wheel_lateral_m_per_s: v[1],
            pinion_torsion_m_per_s: v[2],
            wheel_torsion_m_per_s: v[3],
        };
        pair.accelerations(
            &s,
            k * s.pitch_interference_m() + c * s.relative_velocity_m_per_s(),
        )
    };
    let masses = [pair.mp(), pair.mw(), pair.iprr(), pair.iwrr()];
    let h = 1e-9;
    let mut kk = Matrix4::zeros();
    let mut cc = Matrix4::zeros();
    for j in 0..4 {
        let mut xp = [0.0; 4];
        let mut xm = [0.0; 4];
        xp[j] = h;
        xm[j] = -h;
        let (ap, am) = (at(xp, [0.0; 4]), at(xm, [0.0; 4]));
        let (vp, vm) = (at([0.0; 4], xp), at([0.0; 4], xm));
        for i in 0..4 {
            kk[(i, j)] = -masses[i] * (ap[i] - am[i]) / (2.0 * h);
            cc[(i, j)] = -masses[i] * (vp[i] - vm[i]) / (2.0 * h);
        }
    }
    for i in 0..4 {
        for j in 0..4 {
            let (a, b) = (kk[(i, j)], system.stiffness_n_per_m[(i, j)]);
            assert!(
                (a - b).abs() <= 1e-5 * b.abs().max(1.0),
                "K[{i}][{j}] {a} vs {b}"
            );
            let (a, b) = (cc[(i, j)], system.damping_n_s_per_m[(i, j)]);
            assert!(
                (a - b).abs() <= 1e-5 * b.abs().max(1.0),
                "C[{i}][{j}] {a} vs {b}"
            );
        }
    }
    // Eigenvalues of M⁻¹K from the differentiated matrix, by another route
    // (symmetrised with M^½), equal the modes.
    let mh = Matrix4::from_diagonal(&nalgebra::Vector4::from(masses.map(|m| 1.0 / m.sqrt())));
    let mut w2: Vec<f64> = SymmetricEigen::new(mh * kk * mh)
        .eigenvalues
        .iter()
        .copied()
        .collect();
    w2.sort_by(f64::total_cmp);
    for (m, w2) in system.modes().expect("modes").iter().zip(w2) {
        let f = w2.sqrt() / (2.0 * std::f64::consts::PI);
        assert!(
            (m.natural_frequency_hz - f).abs() <= 1e-6 * f,
            "{} vs {f}",
            m.natural_frequency_hz
        );
    }
}

#[test]
fn undamped_stability_limit_is_two_over_the_highest_frequency() {
    let d = design(&[
        "pinion.lateral_damping_n_s_per_m=0",
        "wheel.lateral_damping_n_s_per_m=0",
        "pinion.torsional_damping_n_s_per_m=0",
        "wheel.torsional_damping_n_s_per_m=0",
    ]);
    let system = LinearSystem::new(&d, 7e8, 0.0);
    let w = system
        .modes()
        .expect("modes")
        .last()
        .expect("a mode")
        .angular_frequency_rad_per_s;
    let limit = semi_implicit_euler_limit_s(&system).expect("limit");
    assert!(
        (limit - 2.0 / w).abs() <= 1e-6 * limit,
        "{limit} vs {}",
        2.0 / w
    );
}

#[test]
fn the_books_step_is_within_its_rule_and_the_stability_limit() {
    let d = design(&[]);
    let rule = gearbounce_core::linear::book_rule_step_s(&d).expect("rule");
    let limit = gearbounce_core::linear::stable_step_limit_s(&d).expect("limit");
    assert!(
        d.run().time_step_s() < rule && rule < limit,
        "{rule} {limit}"
    );
    // Full contact (stiffest static mesh position): about 1460 Hz, a 68.5 µs
    // rule; the book says "of the order of 1600 Hz" and took 50 µs.
    assert!((rule - 68.5e-6).abs() < 0.5e-6, "{rule}");
}

/// Amplitude (N) of the contact force at the mesh frequency over the last
/// 100 meshes of a 200-mesh exact-phase run at a small step.
fn simulated_mesh_harmonic_n(f: f64) -> (f64, f64) {
    let d = design_from(
        "configs/heavy-load.toml",
        &[
            &format!("run.mesh_frequency_hz={f}"),
            "run.phase=exact",
            "run.meshes=200",
            "run.time_step_s=1e-5",
        ],
    );
    let points = static_transmission_error(&d, 400);
    let (k, te1) = mean_stiffness_and_te_harmonic(&points);
    let c = k / d.mesh().tooth_stiffness_n_per_m2() * d.mesh().tooth_damping_n_s_per_m2();
    let predicted = force_per_te(&d, f, k, c).norm() * te1;
    let sim = Simulation::new(&d);
    let mut rec = MemoryRecorder::default();
    sim.run(&mut rec, None).expect("run");
    assert_eq!(
        rec.summary
            .as_ref()
            .expect("summary")
            .loss_of_contact_events,
        0,
        "stays in contact"
    );
    let n = rec.rows.len();
    let m = (100.0 * sim.steps_per_mesh()).round() as usize;
    let rows = &rec.rows[n - 1 - m..n - 1];
    let (mut re, mut im) = (0.0, 0.0);
    for r in rows {
        let a = 2.0 * std::f64::consts::PI * f * r.time_s;
        re += r.contact_force_n * a.cos();
        im += r.contact_force_n * a.sin();
    }
    (
        2.0 * (re * re + im * im).sqrt() / rows.len() as f64,
        predicted,
    )
}

#[test]
fn time_marching_agrees_with_the_receptance_model_away_from_resonance() {
    for f in [100.0, 200.0, 300.0, 400.0] {
        let (simulated, predicted) = simulated_mesh_harmonic_n(f);
        let ratio = simulated / predicted;
        assert!(
            (ratio - 1.0).abs() < 0.05,
            "{f} Hz: simulated {simulated} N, receptance model {predicted} N"
        );
    }
}
