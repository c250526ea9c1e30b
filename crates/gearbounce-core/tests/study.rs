//! Design studies in the library, with no file written: a grid design's
//! metrics are those of a sweep of that design, the designs do not depend
//! on the shard or the thread count, shards merge into the whole study,
//! and the merge refuses mixed, missing, duplicate and interrupted shards.

mod common;

use gearbounce_core::study::{merge, MergeError, Shard, ShardResults, Study};
use gearbounce_core::sweep::run_sweep;

const GRID: &str = r#"
[operating]
loads_n = [1000, 3000]
frequencies_hz = { from = 600, to = 1000, step = 100 }
phase = "exact"
[factors]
"mesh.tip_relief_m" = [20e-6, 30e-6]
"mesh.relief_start_fraction" = [0.2]
"#;

const MONTE_CARLO: &str = r#"
[operating]
loads_n = [3000]
frequencies_hz = [700, 800, 900]
[factors]
"mesh.relief_start_fraction" = [0.2, 0.3]
"mesh.misalignment_m" = { distribution = "normal", mean = 40e-6, std = 10e-6, min = 0.0 }
"mesh.tip_relief_m" = { distribution = "triangular", min = 20e-6, mode = 25e-6, max = 35e-6 }
[sampling]
samples = 4
seed = 7
[objective]
minimize = "bounce_fraction"
"#;

/// A study of the book's config with `body` as its factors and plan.
fn study(body: &str) -> Study {
    let base_path = common::root().join("configs/smith-helical.toml");
    let base_text = std::fs::read_to_string(&base_path).expect("base config");
    let text = format!("base = {:?}\n{body}", base_path.display().to_string());
    Study::from_texts(
        &text,
        &base_text,
        "study.toml",
        &base_path.display().to_string(),
        "study",
    )
    .expect("the study is valid")
}

#[test]
fn a_grid_design_has_the_metrics_of_a_sweep_of_it() {
    let s = study(GRID);
    let outcome = s.run(Shard::WHOLE, None, &|_| {});
    assert!(!outcome.interrupted);
    assert_eq!(outcome.designs.len(), 2);
    for (i, relief) in [(0usize, "20e-6"), (1, "30e-6")] {
        let r = &outcome.designs[i];
        let design = common::design(&[
            &format!("mesh.tip_relief_m={relief}"),
            "mesh.relief_start_fraction=0.2",
            "run.phase=exact",
        ]);
        let sweep = run_sweep(&design, &s.file.plan, None, &|| {}).expect("sweep");
        assert_eq!(
            r.points, sweep.points,
            "design {i}: its points are the sweep's"
        );
        let m = r.metrics.as_ref().expect("metrics");
        let worst = sweep
            .points
            .iter()
            .map(|p| p.dynamic_factor)
            .fold(f64::MIN, f64::max);
        let bouncing = sweep
            .points
            .iter()
            .filter(|p| p.loss_of_contact_fraction > 0.0)
            .count() as f64
            / sweep.points.len() as f64;
        let loads = s.file.plan.loads_n().to_vec();
        assert_eq!(m.get("worst_dynamic_factor", &loads), Some(worst));
        assert_eq!(m.get("bounce_fraction", &loads), Some(bouncing));
    }
}

#[test]
fn shards_of_any_count_merge_into_the_whole_study() {
    let s = study(MONTE_CARLO);
    let whole = s.run(Shard::WHOLE, None, &|_| {});
    assert_eq!(whole.designs.len(), 8, "2 grid designs × 4 samples");
    for count in [2u32, 3] {
        let mut shards = Vec::new();
        // Given out of order: the merge orders them itself.
        for index in (1..=count).rev() {
            let shard = Shard { index, count };
            let o = s.run(shard, None, &|_| {});
            shards.push(ShardResults {
                folder: format!("shard-{index}-of-{count}"),
                shard,
                hash: s.hash.clone(),
                status: "complete".into(),
                designs: o.designs,
            });
        }
        let merged = merge(&s, shards).expect("merges");
        assert_eq!(merged, whole.designs, "{count} shards merged");
    }
}

#[test]
fn designs_do_not_depend_on_the_thread_count() {
    let s = study(MONTE_CARLO);
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool")
        .install(|| s.run(Shard::WHOLE, None, &|_| {}));
    let two = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .expect("pool")
        .install(|| s.run(Shard::WHOLE, None, &|_| {}));
    assert_eq!(one.designs, two.designs);
}

#[test]
fn the_merge_refuses_mixed_missing_duplicate_and_interrupted_shards() {
    let s = study(GRID);
    let shard = |index, count, status: &str, hash: &str| ShardResults {
        folder: format!("shard-{index}-of-{count}"),
        shard: Shard { index, count },
        hash: hash.to_string(),
        status: status.to_string(),
        designs: s.run(Shard { index, count }, None, &|_| {}).designs,
    };
    let h = s.hash.clone();
    let e = merge(
        &s,
        vec![
            shard(1, 2, "complete", &h),
            shard(2, 2, "complete", "other"),
        ],
    );
    assert!(matches!(e, Err(MergeError::Mixed { .. })), "{e:?}");
    let e = merge(&s, vec![shard(1, 2, "complete", &h)]);
    assert!(
        matches!(&e, Err(MergeError::Missing { missing, .. }) if missing == "2"),
        "{e:?}"
    );
    let e = merge(
        &s,
        vec![shard(1, 2, "complete", &h), shard(1, 2, "complete", &h)],
    );
    assert!(matches!(e, Err(MergeError::Duplicate { .. })), "{e:?}");
    let e = merge(
        &s,
        vec![shard(1, 2, "complete", &h), shard(2, 2, "interrupted", &h)],
    );
    assert!(matches!(e, Err(MergeError::Interrupted { .. })), "{e:?}");
    let e = merge(
        &s,
        vec![shard(1, 2, "complete", &h), shard(1, 3, "complete", &h)],
    );
    assert!(matches!(e, Err(MergeError::Counts { .. })), "{e:?}");
}
