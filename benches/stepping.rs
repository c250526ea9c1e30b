//! Criterion benchmarks of the hot loops: the contact evaluation alone, and
//! whole runs of the book case with no observer (time per step = time per
//! run / steps).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use gearbounce::config::{self, Override};
use gearbounce::sim::{NoObserver, Simulation};
use std::hint::black_box;
use std::path::Path;

fn book(overrides: &[&str]) -> Simulation {
    let o: Vec<Override> = overrides
        .iter()
        .map(|s| s.parse().expect("override"))
        .collect();
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/smith-helical.toml");
    let (design, _) = config::load(&path, &o).expect("book config");
    Simulation::new(&design)
}

fn contact(c: &mut Criterion) {
    let sim = book(&[]);
    let shift = sim.mesh_shift_m(7);
    let mut relief = vec![0.0; 84];
    let mut gap = vec![0.0; 4];
    sim.contact.relief_pattern(shift, &mut relief, &mut gap);
    c.bench_function("contact_evaluate_relieved_4x21", |b| {
        b.iter(|| {
            black_box(sim.contact.evaluate_relieved(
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
        g.throughput(Throughput::Elements(sim.total_steps));
        g.bench_with_input(
            BenchmarkId::new("book_800Hz_steps", sim.total_steps),
            &sim,
            |b, sim| b.iter(|| black_box(sim.run(&mut NoObserver, None).expect("run"))),
        );
    }
    g.finish();
}

criterion_group!(benches, contact, stepping);
criterion_main!(benches);
