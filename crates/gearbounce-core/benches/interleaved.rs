//! The teeth kernels of `stepping`'s `teeth_100k_steps` group timed in turn
//! inside one process: each round runs every kernel once (100,000 steps
//! with no observer, the run's figures taken over its last 1,000 as in that
//! group), in an order rotated from round to round, so that the host's
//! drift falls on all kernels alike. Prints, per kernel, the
//! fastest, tenth-percentile and median run (ms), and the median and
//! quartiles of its time over the book kernel's in the same round: on a
//! shared machine these ratios are steadier than separate criterion runs.
//!
//! `cargo bench -p gearbounce-core --bench interleaved -- [ROUNDS]`
//! (default 300 rounds, 6 to 8 s).

use designs::{book, strs, teeth_kernels};
use gearbounce_core::sim::{NoObserver, Simulation};
use std::hint::black_box;
use std::time::Instant;

mod designs;

/// Rounds when none is given.
const DEFAULT_ROUNDS: usize = 300;

fn main() {
    // `cargo bench` adds `--bench`; the first number is the round count.
    let rounds = std::env::args()
        .skip(1)
        .find_map(|a| a.parse::<usize>().ok())
        .unwrap_or(DEFAULT_ROUNDS)
        .max(1);
    let kernels: Vec<(&str, Simulation)> = teeth_kernels(&["run.settle_s=4.95"])
        .into_iter()
        .map(|(name, overrides)| (name, book(&strs(&overrides))))
        .collect();
    let run = |sim: &Simulation| black_box(sim.run(&mut NoObserver, None).expect("run"));
    for (_, sim) in &kernels {
        run(sim);
    }
    let n = kernels.len();
    // run_ms[r][k]: kernel k's run in round r (ms).
    let run_ms: Vec<Vec<f64>> = (0..rounds)
        .map(|r| {
            let mut round_ms = vec![0.0; n];
            for i in 0..n {
                let k = (i + r) % n;
                let start = Instant::now();
                run(&kernels[k].1);
                round_ms[k] = start.elapsed().as_secs_f64() * 1e3;
            }
            round_ms
        })
        .collect();
    let steps = kernels[0].1.total_steps();
    println!("{rounds} rounds of {n} kernels, {steps} steps a run, order rotated each round");
    println!(
        "{:<30} {:>8} {:>8} {:>8}   {:>9} {:>15}",
        "kernel", "min ms", "p10 ms", "med ms", "÷book med", "÷book q1–q3"
    );
    for (k, (name, _)) in kernels.iter().enumerate() {
        let ms = sorted(run_ms.iter().map(|round| round[k]).collect());
        let ratio = sorted(run_ms.iter().map(|round| round[k] / round[0]).collect());
        println!(
            "{:<30} {:>8.3} {:>8.3} {:>8.3}   {:>9.3} {:>7.3}–{:.3}",
            name,
            quantile(&ms, 0.0),
            quantile(&ms, 0.1),
            quantile(&ms, 0.5),
            quantile(&ratio, 0.5),
            quantile(&ratio, 0.25),
            quantile(&ratio, 0.75),
        );
    }
}

/// `values` in ascending order.
fn sorted(mut values: Vec<f64>) -> Vec<f64> {
    values.sort_by(f64::total_cmp);
    values
}

/// The `p` quantile (0 to 1, nearest rank) of `sorted`, which is in
/// ascending order and not empty.
fn quantile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}
