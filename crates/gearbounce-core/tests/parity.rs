//! Book mode against the book's program run in GNU Octave: the published
//! 3000 N / 800 Hz case and cases of other loads, frequencies, geometries,
//! slice and line counts and time steps (tests/fixtures, made by
//! scripts/make-fixtures.sh).

mod common;

use common::{design, fixture, numbers_csv, octave_trace};
use gearbounce_core::config::Design;
use gearbounce_core::schema::MemoryRecorder;
use gearbounce_core::sim::Simulation;

/// Runs a design and checks every step against an Octave trace: force
/// within `1e-9 ×` the peak force, pinion displacement within `1e-9 ×` its
/// largest magnitude. Returns the number of steps that agree to the bit.
fn check_trace(design: &Design, trace: &str) -> usize {
    let reference = octave_trace(&fixture(trace));
    let sim = Simulation::new(design);
    assert_eq!(
        sim.total_steps() as usize,
        reference.len(),
        "{trace}: step count"
    );
    let mut rec = MemoryRecorder::default();
    sim.run(&mut rec, None).expect("run completes");
    assert_eq!(rec.rows.len(), reference.len() + 1);
    let peak = reference.iter().map(|r| r.0.abs()).fold(0.0, f64::max);
    let peak_x = reference.iter().map(|r| r.1.abs()).fold(0.0, f64::max);
    let mut exact = 0;
    for (i, &(force, x_um)) in reference.iter().enumerate() {
        // Book step n = i + 1: its force from instant n − 1, its
        // displacement after the step (instant n).
        let f = rec.rows[i].contact_force_n;
        let x = rec.rows[i + 1].pinion_lateral_m * 1e6;
        assert!(
            (f - force).abs() <= 1e-9 * peak,
            "{trace}: step {}: force {f} vs {force}",
            i + 1
        );
        assert!(
            (x - x_um).abs() <= 1e-9 * peak_x,
            "{trace}: step {}: displacement {x} vs {x_um}",
            i + 1
        );
        exact += usize::from(f == force && x == x_um);
    }
    exact
}

/// The equivalent-interference pattern at book step 30, µm rounded.
fn pattern_at(design: &Design, step: u64) -> Vec<Vec<f64>> {
    let sim = Simulation::new(design);
    let mut rec = MemoryRecorder::with_interference();
    sim.run(&mut rec, None).expect("run");
    let i = (step - 1) as usize;
    let v = rec.rows[i].relative_velocity_m_per_s;
    rec.interference_m[i]
        .chunks(sim.contact().slices())
        .map(|line| {
            line.iter()
                .map(|&d| (sim.contact().equivalent_interference_m(d, v) * 1e6).round())
                .collect()
        })
        .collect()
}

#[test]
fn book_case_matches_the_published_trace_to_the_bit() {
    let d = design(&[]);
    let exact = check_trace(&d, "book_3000N_800Hz_trace.csv");
    assert_eq!(exact, 500, "every step equal to the last bit");
}

#[test]
fn book_case_step_30_pattern_matches_exactly() {
    let got = pattern_at(&design(&[]), 30);
    let want = numbers_csv(&fixture("book_3000N_800Hz_pattern30.csv"), false);
    assert_eq!(got, want);
}

#[test]
fn other_load_and_frequency_match() {
    let d = design(&["run.mean_load_n=1500", "run.mesh_frequency_hz=1234"]);
    check_trace(&d, "case_1500N_1234Hz_trace.csv");
    let got = pattern_at(&d, 30);
    assert_eq!(
        got,
        numbers_csv(&fixture("case_1500N_1234Hz_pattern30.csv"), false)
    );
}

#[test]
fn other_geometry_on_15_slices_and_3_lines_matches() {
    let d = design(&[
        "run.mean_load_n=10000",
        "run.mesh_frequency_hz=450",
        "mesh.face_width_m=0.08",
        "mesh.base_pitch_m=0.01476",
        "mesh.misalignment_m=15e-6",
        "mesh.tip_relief_m=40e-6",
        "mesh.relief_start_fraction=0.25",
        "mesh.tan_base_helix=0.25",
        "mesh.tooth_stiffness_n_per_m2=1.2e10",
        "mesh.tooth_damping_n_s_per_m2=8e4",
        "mesh.slices=15",
        "mesh.contact_lines=3",
    ]);
    check_trace(&d, "geom15x3_10000N_450Hz_trace.csv");
    let got = pattern_at(&d, 30);
    assert_eq!(
        got,
        numbers_csv(&fixture("geom15x3_10000N_450Hz_pattern30.csv"), false)
    );
}

#[test]
fn spur_pair_on_20_slices_2_lines_half_step_matches() {
    let d = design(&[
        "run.mean_load_n=5000",
        "run.mesh_frequency_hz=600",
        "run.time_step_s=2.5e-5",
        "run.meshes=30",
        "pinion.lateral_stiffness_n_per_m=3e7",
        "wheel.lateral_stiffness_n_per_m=5e7",
        "pinion.lateral_mass_kg=25",
        "wheel.lateral_mass_kg=60",
        "pinion.torsional_stiffness_n_per_m=6e6",
        "wheel.torsional_stiffness_n_per_m=1.2e7",
        "pinion.torsional_mass_kg=15",
        "wheel.torsional_mass_kg=80",
        "mesh.tan_base_helix=0",
        "mesh.slices=20",
        "mesh.contact_lines=2",
    ]);
    check_trace(&d, "spur20x2_5000N_600Hz_trace.csv");
    let got = pattern_at(&d, 30);
    assert_eq!(
        got,
        numbers_csv(&fixture("spur20x2_5000N_600Hz_pattern30.csv"), false)
    );
}

#[test]
fn exact_phase_equals_book_phase_bit_for_bit_at_whole_steps_per_mesh() {
    // 800 Hz at 50 µs is 25 steps per mesh; 1000 Hz is 20.
    for f in ["800", "1000", "625"] {
        let book = design(&[&format!("run.mesh_frequency_hz={f}")]);
        let exact = design(&[&format!("run.mesh_frequency_hz={f}"), "run.phase=exact"]);
        let mut a = MemoryRecorder::default();
        let mut b = MemoryRecorder::default();
        Simulation::new(&book).run(&mut a, None).expect("run");
        Simulation::new(&exact).run(&mut b, None).expect("run");
        assert_eq!(a.rows.len(), b.rows.len());
        for (x, y) in a.rows.iter().zip(&b.rows) {
            assert_eq!(
                x.contact_force_n.to_bits(),
                y.contact_force_n.to_bits(),
                "{f} Hz step {}",
                x.step
            );
            assert_eq!(x.pinion_lateral_m.to_bits(), y.pinion_lateral_m.to_bits());
        }
    }
}

#[test]
fn exact_phase_differs_from_book_where_book_quantises() {
    // 1150 Hz: book uses round(17.39) = 17 steps per mesh (1176.5 Hz).
    let book = design(&["run.mesh_frequency_hz=1150"]);
    let exact = design(&["run.mesh_frequency_hz=1150", "run.phase=exact"]);
    assert_eq!(book.steps_per_mesh(), 17.0);
    assert!((exact.steps_per_mesh() - 20000.0 / 1150.0).abs() < 1e-9);
    assert!((book.simulated_frequency_hz() - 20000.0 / 17.0).abs() < 1e-9);
    assert_eq!(exact.simulated_frequency_hz(), 1150.0);
    // The run covers the same number of meshes: 20 × 17.39 steps.
    assert_eq!(Simulation::new(&exact).total_steps(), 348);
}
