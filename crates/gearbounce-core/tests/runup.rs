//! Run-ups and coast-downs against the steady runs and sweeps they must
//! agree with: a ramp that does not ramp is the steady run in exact phase,
//! bit for bit; a slow run-up of the book's pair meets loss of contact
//! where the up sweep with continuation does, and the coast-down keeps
//! bouncing where the down sweep does (the jump hysteresis); the Campbell
//! lines are the linear analysis's natural frequencies.

mod common;

use common::design;
use gearbounce_core::linear::{self, ModeAnalysis, FULL_CONTACT_CASE, SEPARATED_CASE};
use gearbounce_core::schema::MemoryRecorder;
use gearbounce_core::sim::runup::{Runup, RunupError};
use gearbounce_core::sim::{RunSummary, Simulation};
use gearbounce_core::sweep::{run_sweep, Direction, Start, SweepPlan, SweepPoint};

/// The bits of every row's state and force.
fn bits(rec: &MemoryRecorder) -> Vec<[u64; 9]> {
    rec.rows
        .iter()
        .map(|r| {
            let mut out = [0u64; 9];
            for (o, v) in out.iter_mut().zip(r.scalars_si()) {
                *o = v.to_bits();
            }
            out[8] = r.mesh_shift_m.to_bits();
            out
        })
        .collect()
}

fn runup_summary(from_hz: f64, to_hz: f64, seconds: f64) -> RunSummary {
    let d = design(&["run.mean_load_n=3000"]);
    let r = Runup::new(&d, from_hz, to_hz, seconds).expect("a valid ramp");
    r.simulation()
        .run(&mut gearbounce_core::sim::NoObserver, None)
        .expect("runs")
        .summary
}

/// The points of a sweep of the book's pair at 3 kN, 400 to 1400 Hz by
/// 20 Hz, each from the state the point before left (as a rig's slow
/// change of speed would).
fn continuation_sweep(direction: Direction) -> Vec<SweepPoint> {
    let d = design(&["run.mean_load_n=3000", "run.phase=exact"]);
    let freqs = SweepPlan::frequency_range(400.0, 1400.0, 20.0).expect("range");
    let plan = SweepPlan::new(freqs, vec![3000.0], vec![direction], Start::Previous).expect("plan");
    run_sweep(&d, &plan, None, &|| {}).expect("sweep").points
}

/// Whether `f` (Hz) lies in one of `bands` (Hz, either way round), with
/// `margin` (Hz) of slack at the edges.
fn in_bands(bands: &[[f64; 2]], f: f64, margin: f64) -> bool {
    bands.iter().any(|b| {
        let (lo, hi) = (b[0].min(b[1]), b[0].max(b[1]));
        f >= lo - margin && f <= hi + margin
    })
}

#[test]
fn a_ramp_to_the_same_frequency_is_the_steady_run_in_exact_phase() {
    for (f, load) in [(800.0, 3000.0), (1234.0, 1500.0)] {
        let d = design(&[
            &format!("run.mean_load_n={load}"),
            &format!("run.mesh_frequency_hz={f}"),
            "run.phase=exact",
        ]);
        let steady_sim = Simulation::new(&d);
        let mut steady = MemoryRecorder::default();
        let a = steady_sim.run(&mut steady, None).expect("runs");
        let seconds = steady_sim.total_steps() as f64 * d.run().time_step_s();
        let r = Runup::new(&d, f, f, seconds).expect("ramp");
        assert_eq!(r.steps(), steady_sim.total_steps());
        let mut ramped = MemoryRecorder::default();
        let b = r.simulation().run(&mut ramped, None).expect("runs");
        assert_eq!(steady.rows.len(), ramped.rows.len());
        assert!(bits(&steady) == bits(&ramped), "{f} Hz: the traces differ");
        assert_eq!(
            a.summary.max_contact_force_n.to_bits(),
            b.summary.max_contact_force_n.to_bits()
        );
        assert_eq!(
            a.summary.loss_of_contact_events,
            b.summary.loss_of_contact_events
        );
        let runup = b.summary.runup.expect("a ramp's summary");
        assert_eq!((runup.from_hz, runup.to_hz), (f, f));
    }
}

#[test]
fn a_slow_run_up_parts_where_the_up_sweep_does_and_a_coast_down_where_the_down_sweep_does() {
    let up = runup_summary(400.0, 1400.0, 8.0);
    let down = runup_summary(1400.0, 400.0, 8.0);
    let up_bands = up.runup.as_ref().expect("ramp").bounce_bands_hz.clone();
    let down_bands = down.runup.as_ref().expect("ramp").bounce_bands_hz.clone();
    let sweep_up = continuation_sweep(Direction::Up);
    let sweep_down = continuation_sweep(Direction::Down);
    let bouncing = |p: &SweepPoint| p.loss_of_contact_events > 0;
    let first_up = sweep_up
        .iter()
        .find(|p| bouncing(p))
        .map(|p| p.mesh_frequency_hz);
    let last_down = sweep_down
        .iter()
        .filter(|p| bouncing(p))
        .map(|p| p.mesh_frequency_hz)
        .fold(f64::INFINITY, f64::min);
    println!("run-up bands {up_bands:?}; up sweep first bounces at {first_up:?} Hz");
    for (n, pts) in [("up", &sweep_up), ("down", &sweep_down)] {
        let b: Vec<f64> = pts
            .iter()
            .filter(|p| bouncing(p))
            .map(|p| p.mesh_frequency_hz)
            .collect();
        println!("{n} sweep bounces at {b:?}");
    }
    println!("coast-down bands {down_bands:?}; down sweep bounces down to {last_down} Hz");
    // Each sweep point, in contact or bouncing, is met the same way by the
    // ramp through it (one sweep step of slack at a band's edge, where
    // the ramp's transient lags the settled point).
    for (points, bands, what) in [
        (&sweep_up, &up_bands, "run-up"),
        (&sweep_down, &down_bands, "coast-down"),
    ] {
        for p in points {
            let f = p.mesh_frequency_hz;
            if bouncing(p) {
                assert!(
                    in_bands(bands, f, 20.0),
                    "{what}: the sweep bounces at {f} Hz, the ramp does not ({bands:?})"
                );
            } else {
                assert!(
                    !bands.iter().any(|b| {
                        let (lo, hi) = (b[0].min(b[1]), b[0].max(b[1]));
                        f > lo + 20.0 && f < hi - 20.0
                    }),
                    "{what}: the sweep is in contact at {f} Hz, the ramp bounces ({bands:?})"
                );
            }
        }
    }
    // The hysteresis: going up, the band that reaches the top starts well
    // above 800 Hz; coming down, the teeth bounce through 620-860 Hz in
    // that one band.
    let top = up_bands.last().expect("the run-up bounces");
    assert!(
        top[0] > 840.0 && top[1] > 1390.0,
        "the run-up's top band is {top:?}"
    );
    assert!(
        down_bands.iter().any(|b| b[0] >= 860.0 && b[1] <= 620.0),
        "the coast-down is not apart through 620-860 Hz: {down_bands:?}"
    );
    // The peak force and where it was met are on the ramp.
    let r = up.runup.as_ref().expect("ramp");
    assert!(r.max_force_frequency_hz >= 400.0 && r.max_force_frequency_hz <= 1400.0);
    assert_eq!(r.max_contact_force_n, up.max_contact_force_n);
}

#[test]
fn the_campbell_lines_are_the_natural_frequencies_of_the_linear_analysis() {
    let d = design(&["run.mean_load_n=3000"]);
    let lines = linear::campbell_lines(&d).expect("linear analysis");
    let k = linear::full_contact_stiffness_n_per_m(&d);
    let contact = gearbounce_core::model::ContactModel::new(d.mesh());
    let c = k / contact.tooth_stiffness_n_per_m2() * contact.tooth_damping_n_s_per_m2();
    let full = ModeAnalysis::new(&d, FULL_CONTACT_CASE, k, c).expect("modes");
    let of = |case: &str| -> Vec<f64> {
        lines
            .iter()
            .filter(|l| l.case == case)
            .map(|l| l.frequency_hz)
            .collect()
    };
    let want: Vec<f64> = full.modes.iter().map(|m| m.natural_frequency_hz).collect();
    assert_eq!(of(FULL_CONTACT_CASE), want);
    // Apart, each coordinate on its own spring: each gear on its bearing
    // and each on its shaft, sqrt(k/m)/2π.
    let p = gearbounce_core::model::Pair::new(&d);
    let mut lateral: Vec<f64> = [
        (p.sp(), p.mp()),
        (p.sw(), p.mw()),
        (p.kpr(), p.iprr()),
        (p.kwr(), p.iwrr()),
    ]
    .iter()
    .map(|(k, m)| (k / m).sqrt() / std::f64::consts::TAU)
    .collect();
    lateral.sort_by(f64::total_cmp);
    let apart = of(SEPARATED_CASE);
    assert_eq!(apart.len(), 4, "{apart:?}");
    for (a, b) in apart.iter().zip(&lateral) {
        assert!((a / b - 1.0).abs() < 1e-9, "{a} against {b}");
    }
}

#[test]
fn a_ramp_is_checked_before_it_runs() {
    let d = design(&[]);
    let cases: [(f64, f64, f64, &str); 4] = [
        (400.0, 1400.0, 0.0, "--seconds"),
        (400.0, 1400.0, f64::NAN, "--seconds"),
        (-1.0, 1400.0, 1.0, "--from"),
        (400.0, 1e9, 1.0, "--to"),
    ];
    for (from, to, seconds, option) in cases {
        let e = Runup::new(&d, from, to, seconds).expect_err("refused");
        let text = e.to_string();
        assert!(text.contains(option), "{text}");
        if option == "--seconds" {
            assert!(matches!(e, RunupError::Value { .. }), "{e:?}");
        }
    }
}
