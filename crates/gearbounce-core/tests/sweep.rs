//! Sweeps: book-mode parity with the book's sweep listing run in Octave,
//! jump hysteresis between up and down continuation sweeps, results
//! independent of the number of threads, and points that simulate the same
//! thing (computed once) equal to each computed on its own.

mod common;

use common::{design, fixture, numbers_csv};
use gearbounce_core::sweep::{
    jumps, run_sweep, run_sweep_with, Direction, PointRecord, Start, SweepPlan, SweepPoint,
};

fn book_plan(load: f64) -> SweepPlan {
    plan(
        SweepPlan::frequency_range(50.0, 2000.0, 50.0).expect("range"),
        vec![load],
        vec![Direction::Up],
        Start::Static,
    )
}

fn plan(f: Vec<f64>, loads: Vec<f64>, directions: Vec<Direction>, start: Start) -> SweepPlan {
    SweepPlan::new(f, loads, directions, start).expect("plan")
}

/// The points of a sweep that ran to the end.
fn points(d: &gearbounce_core::config::Design, plan: &SweepPlan) -> Vec<SweepPoint> {
    let out = run_sweep(d, plan, None, &|| {}).expect("sweep");
    assert!(!out.interrupted);
    out.points
}

fn check_book_sweep(load: f64, fixture_name: &str) {
    let d = design(&["run.phase=book"]);
    let points = points(&d, &book_plan(load));
    let reference = numbers_csv(&fixture(fixture_name), true);
    assert_eq!(points.len(), reference.len());
    for (p, r) in points.iter().zip(&reference) {
        assert_eq!(p.mesh_frequency_hz, r[0]);
        let force_kn = p.max_contact_force_n / 1000.0;
        assert!(
            (force_kn - r[1]).abs() <= 1e-9 * r[1],
            "{} Hz: {force_kn} vs {}",
            r[0],
            r[1]
        );
        assert!(
            (p.pinion_bearing_force_pp_n - r[2]).abs() <= 1e-9 * r[2],
            "{} Hz: {} vs {}",
            r[0],
            p.pinion_bearing_force_pp_n,
            r[2]
        );
        assert!(p.settled);
    }
}

#[test]
fn book_sweep_at_3000_n_matches_the_reference() {
    check_book_sweep(3000.0, "book_sweep_3000N.csv");
}

#[test]
fn book_sweep_at_6000_n_matches_octave() {
    check_book_sweep(6000.0, "book_sweep_6000N.csv");
}

#[test]
fn up_and_down_continuation_sweeps_show_jump_hysteresis() {
    let d = design(&["run.phase=exact"]);
    let plan = plan(
        SweepPlan::frequency_range(400.0, 1800.0, 50.0).expect("range"),
        vec![3000.0],
        vec![Direction::Up, Direction::Down],
        Start::Previous,
    );
    let points = points(&d, &plan);
    // Rising, the pair jumps onto the violent bouncing branch at 1600 Hz;
    // falling, it stays there down to 1200 Hz and drops off at 1150 Hz.
    // (Regression pins: gearbounce's own figures, the book has none.)
    const PIN_JUMP_UP_HZ: f64 = 1600.0;
    const PIN_JUMP_DOWN_HZ: f64 = 1150.0;
    assert_eq!(
        jumps(&points, 3000.0, Direction::Up, 4.5),
        vec![PIN_JUMP_UP_HZ]
    );
    let down = jumps(&points, 3000.0, Direction::Down, 4.5);
    assert_eq!(down.first(), Some(&PIN_JUMP_DOWN_HZ), "{down:?}");
    for f in [1200.0, 1300.0, 1400.0, 1500.0, 1550.0] {
        let at = |dir| {
            points
                .iter()
                .find(|p| p.mesh_frequency_hz == f && p.direction == dir)
                .expect("point")
                .dynamic_factor
        };
        assert!(at(Direction::Down) > 2.0 * at(Direction::Up), "{f} Hz");
    }
}

#[test]
fn results_do_not_depend_on_the_number_of_threads() {
    let d = design(&["run.phase=exact"]);
    let frequencies = SweepPlan::frequency_range(300.0, 1500.0, 75.0).expect("range");
    let loads = vec![2000.0, 3000.0, 6000.0];
    let both = vec![Direction::Up, Direction::Down];
    let plan = plan(
        frequencies.clone(),
        loads.clone(),
        both.clone(),
        Start::Previous,
    );
    let on = |threads: usize, plan: &SweepPlan| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool")
            .install(|| points(&d, plan))
    };
    let one = on(1, &plan);
    let four = on(4, &plan);
    assert_eq!(one.len(), plan.len());
    assert_eq!(one, four);
    let static_plan = SweepPlan::new(frequencies, loads, both, Start::Static).expect("plan");
    let a = on(1, &static_plan);
    let b = on(3, &static_plan);
    assert_eq!(a, b);
}

/// From the static start a point depends only on its load and simulated
/// frequency, and book phase rounds the frequency to whole steps per mesh
/// (1000 to 1020 Hz all simulate 1000 Hz at 50 µs): such points are run
/// once. Each must equal the point computed on its own, which a sweep
/// storing every point's detail does (its points are never shared).
#[test]
fn points_that_simulate_the_same_thing_equal_those_computed_alone() {
    let plan = plan(
        vec![1000.0, 1010.0, 1020.0, 1030.0, 1100.0],
        vec![3000.0, 6000.0],
        vec![Direction::Up, Direction::Down],
        Start::Static,
    );
    for phase in ["run.phase=book", "run.phase=exact"] {
        let d = design(&[phase]);
        let shared = points(&d, &plan);
        let keep = |_: &SweepPoint, _: &PointRecord| Ok(());
        let alone = run_sweep_with(&d, &plan, None, &|| {}, Some(&keep))
            .expect("sweep")
            .points;
        assert_eq!(shared.len(), plan.len());
        assert_eq!(shared, alone, "{phase}");
        let at = |f: f64, dir: Direction| {
            shared
                .iter()
                .find(|p| p.mesh_frequency_hz == f && p.direction == dir && p.mean_load_n == 3000.0)
                .expect("point")
        };
        assert_eq!(at(1010.0, Direction::Down).direction, Direction::Down);
        if phase == "run.phase=book" {
            // Same simulation, its own frequency label.
            assert_eq!(
                at(1000.0, Direction::Up).max_contact_force_n,
                at(1020.0, Direction::Down).max_contact_force_n
            );
            assert_ne!(
                at(1000.0, Direction::Up).max_contact_force_n,
                at(1030.0, Direction::Up).max_contact_force_n
            );
        }
    }
}
