//! Criterion benchmarks of recording and reading back: a 100,000-step book
//! run recorded to `.rrd` (against the same run with no observer), and the
//! traces of that recording read back through its chunk manifest.

use criterion::{criterion_group, criterion_main, Criterion};
use gearbounce::archive::{rrd, ReadOptions};
use gearbounce::config::{self, Override};
use gearbounce::model::ContactModel;
use gearbounce::record::rrd::RrdRecorder;
use gearbounce::record::RecordingMeta;
use gearbounce::sim::{NoObserver, Simulation};
use std::hint::black_box;
use std::path::Path;

fn design() -> (config::Design, String) {
    let o: Vec<Override> = vec!["run.meshes=4000".parse().expect("override")];
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/smith-helical.toml");
    let design = config::load(&path, &o).expect("book config");
    let toml = design.config_toml();
    (design, toml)
}

fn record(c: &mut Criterion) {
    let (design, toml) = design();
    let sim = Simulation::new(&design);
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("bench.rrd");
    let mut g = c.benchmark_group("run_100k_steps");
    g.sample_size(10);
    g.bench_function("no_observer", |b| {
        b.iter(|| black_box(sim.run(&mut NoObserver, None).expect("run")))
    });
    g.bench_function("recording_rrd", |b| {
        b.iter(|| {
            let meta = RecordingMeta {
                variant: design.name().to_string(),
                mean_load_n: design.run().mean_load_n(),
                mesh_frequency_hz: design.run().mesh_frequency_hz(),
                config_toml: toml.clone(),
                design_values: Vec::new(),
                teeth: None,
                first_tab: None,
                ramp: false,
            };
            let file = std::fs::File::create(&out).expect("file");
            let mut rec = RrdRecorder::new(file, &out, meta, ContactModel::new(design.mesh()))
                .expect("recorder");
            black_box(sim.run(&mut rec, None).expect("run"))
        })
    });
    g.finish();
    let mut g = c.benchmark_group("read_back_100k_steps");
    g.sample_size(10);
    g.bench_function("rrd_traces_through_manifest", |b| {
        b.iter(|| black_box(rrd::read_with(&out, ReadOptions::TRACES).expect("read")))
    });
    g.finish();
}

criterion_group!(benches, record);
criterion_main!(benches);
