//! The MCAP writer of `format::mcap` against the `mcap` crate's `Writer`, on
//! the messages of a 20,000-step book run (180,000 messages, as the run
//! recorder writes them), zstd at the same level, 1 MiB chunks: with one
//! compressing thread each (the crate's on the calling thread, ours on a
//! thread beside it) and with two (the crate's zstd workers, our two
//! compressors), at the level the recordings use (−3) and at zstd's
//! default (3).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use gearbounce::format::mcap::bench::{run_messages, write_crate, write_own};
use std::hint::black_box;

fn writers(c: &mut Criterion) {
    let messages = run_messages(20_000);
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("bench.mcap");
    let mut g = c.benchmark_group("mcap_20k_steps");
    g.sample_size(10);
    for level in [-3, 3] {
        for threads in [1u32, 2] {
            let at = format!("level {level}, {threads} thread(s)");
            g.bench_with_input(BenchmarkId::new("gearbounce", &at), &(), |b, _| {
                b.iter(|| {
                    black_box(write_own(&path, &messages, threads as usize, level).expect("own"))
                })
            });
            // The crate's zstd workers: 0 compresses on the calling thread.
            let workers = if threads == 1 { 0 } else { threads };
            g.bench_with_input(BenchmarkId::new("mcap_crate", &at), &(), |b, _| {
                b.iter(|| black_box(write_crate(&path, &messages, workers, level).expect("crate")))
            });
        }
    }
    g.finish();
}

criterion_group!(benches, writers);
criterion_main!(benches);
