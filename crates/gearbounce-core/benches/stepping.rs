//! Criterion benchmarks of the hot loops: the contact evaluation and the
//! relief pattern alone, whole runs of the book case with no observer (time
//! per step = time per run / steps), the bearing-force spectra of the book
//! sweep's windows (from the expected bins, and by whole FFT), and the book
//! sweep itself and the 200-frequency × 20-load map (in process); a 2 s
//! run-up of the book pair (40,000 steps) bare, with its order analysis,
//! and with the flank pattern, so that each one's share shows.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use designs::{book, book_design, strs, teeth_kernels};
use gearbounce_core::sim::NoObserver;
use gearbounce_core::sweep::{run_sweep, Direction, Start, SweepPlan};
use std::hint::black_box;

mod designs;

fn contact(c: &mut Criterion) {
    let sim = book(&[]);
    let shift = sim.mesh_shift_m(7);
    let mut relief = vec![0.0; 84];
    let mut gap = vec![0.0; 4];
    sim.contact().relief_pattern(shift, &mut relief, &mut gap);
    c.bench_function("contact_relief_pattern_4x21", |b| {
        b.iter(|| {
            sim.contact()
                .relief_pattern(black_box(shift), &mut relief, &mut gap);
            black_box(gap[0])
        })
    });
    c.bench_function("contact_evaluate_relieved_4x21", |b| {
        b.iter(|| {
            black_box(sim.contact().evaluate(
                black_box(1.2e-5),
                black_box(0.01),
                &relief,
                &gap,
                None,
            ))
        })
    });
}

fn stepping(c: &mut Criterion) {
    let mut g = c.benchmark_group("run_no_observer");
    for meshes in [20u32, 4000] {
        let sim = book(&[&format!("run.meshes={meshes}")]);
        g.throughput(Throughput::Elements(sim.total_steps()));
        g.bench_with_input(
            BenchmarkId::new("book_800Hz_steps", sim.total_steps()),
            &sim,
            |b, sim| b.iter(|| black_box(sim.run(&mut NoObserver, None).expect("run"))),
        );
    }
    g.finish();
}

/// The book kernel against the same 100,000 steps with real teeth: the
/// tooth numbering alone, and with every error (pitch deviations of both
/// gears and both runouts, as configs/pitch-errors.toml has them), side by
/// side. The same errors a billion times smaller (femtometres) take the
/// errors' code through the book's own motion, so that what the errors'
/// arithmetic costs shows apart from what their different motion costs (a
/// pair that stays in contact longer touches more slices a step). The
/// figures of the run are taken over its last 1,000 steps only
/// (`run.settle_s`), so that the time is the march's: a run's bearing-force
/// spectrum over a long stretch, proved from a few bins when the spectrum
/// is clean and transformed whole when errors spread it, is timed apart
/// (`teeth_whole_runs`).
fn teeth(c: &mut Criterion) {
    teeth_group(c, "teeth_100k_steps", &["run.settle_s=4.95"]);
    teeth_group(c, "teeth_whole_runs", &[]);
}

fn teeth_group(c: &mut Criterion, group: &str, settle: &[&str]) {
    let mut g = c.benchmark_group(group);
    g.sample_size(20);
    for (name, overrides) in teeth_kernels(settle) {
        let sim = book(&strs(&overrides));
        g.throughput(Throughput::Elements(sim.total_steps()));
        g.bench_function(name, |b| {
            b.iter(|| black_box(sim.run(&mut NoObserver, None).expect("run")))
        });
    }
    g.finish();
}

/// The book sweep: 50 to 2000 Hz by 50 at 3 kN, book phase.
fn book_sweep_plan() -> SweepPlan {
    SweepPlan::new(
        SweepPlan::frequency_range(50.0, 2000.0, 50.0).expect("range"),
        vec![3000.0],
        vec![Direction::Up],
        Start::Static,
    )
    .expect("plan")
}

fn spectra(c: &mut Criterion) {
    // The pinion-displacement windows of the book sweep: 20 meshes of
    // round(20000/f) steps, from step 100 on (7901 samples at 50 Hz).
    let windows: Vec<Vec<f64>> = book_sweep_plan()
        .frequencies_hz()
        .iter()
        .map(|f| {
            let n = 20 * (20000.0 / f).round() as usize - 99;
            (0..n)
                .map(|k| (k as f64 * 0.37).sin() + 0.1 * (k as f64 * 0.011).cos())
                .collect()
        })
        .collect();
    // Both tones of the windows, in cycles per sample.
    let tones = [0.37 / std::f64::consts::TAU, 0.011 / std::f64::consts::TAU];
    c.bench_function("spectrum_book_sweep_40_windows_expected", |b| {
        b.iter(|| {
            windows
                .iter()
                .map(|x| gearbounce_core::__bench::bearing_force_pp_n(x, 20.0, &tones))
                .sum::<f64>()
        })
    });
    c.bench_function("spectrum_book_sweep_40_windows_fft", |b| {
        b.iter(|| {
            windows
                .iter()
                .map(|x| gearbounce_core::__bench::spectrum_peak(x))
                .sum::<f64>()
        })
    });
}

fn sweep(c: &mut Criterion) {
    let design = book_design(&["run.phase=book"]);
    let plan = book_sweep_plan();
    c.bench_function("book_sweep_40_points", |b| {
        b.iter(|| black_box(run_sweep(&design, &plan, None, &|| {}).expect("sweep")))
    });
}

/// The load × frequency map: 10 to 2000 Hz by 10 at 1 to 20 kN by 1 kN,
/// exact phase, each point settled (4000 points).
fn map(c: &mut Criterion) {
    let design = book_design(&["run.phase=exact"]);
    let plan = SweepPlan::new(
        SweepPlan::frequency_range(10.0, 2000.0, 10.0).expect("range"),
        (1..=20).map(|k| k as f64 * 1000.0).collect(),
        vec![Direction::Up],
        Start::Static,
    )
    .expect("plan");
    let mut g = c.benchmark_group("map");
    g.sample_size(10);
    g.bench_function("map_200_frequencies_x_20_loads", |b| {
        b.iter(|| black_box(run_sweep(&design, &plan, None, &|| {}).expect("map")))
    });
    g.finish();
}

/// Wants what its flags say, nothing else.
struct Wants {
    orders: bool,
    flank: bool,
}

impl gearbounce_core::sim::Observer for Wants {
    fn wants_order_analysis(&self) -> bool {
        self.orders
    }
    fn wants_flank_pattern(&self) -> bool {
        self.flank
    }
}

/// The 2 s run-up of the book pair from 400 to 1400 Hz at 3 kN: the march
/// alone, with the order analysis (the signals kept, resampled and
/// transformed at the end), and with the flank pattern.
fn runup(c: &mut Criterion) {
    let design = book_design(&[]);
    let r = gearbounce_core::sim::runup::Runup::new(&design, 400.0, 1400.0, 2.0).expect("ramp");
    let sim = r.simulation();
    let mut g = c.benchmark_group("runup_2s");
    g.sample_size(10);
    for (name, orders, flank) in [
        ("march_only", false, false),
        ("with_order_analysis", true, false),
        ("with_flank_pattern", false, true),
    ] {
        g.bench_function(name, |b| {
            b.iter(|| black_box(sim.run(&mut Wants { orders, flank }, None).expect("run")))
        });
    }
    g.finish();
}

criterion_group!(benches, contact, stepping, teeth, spectra, sweep, map, runup);
criterion_main!(benches);
