//! Criterion benches of the bottleneck estimators (`c2f::estimate`): one Filtering update on a
//! warm filter, and a full 100-step Batch approach (reset + 100 updates), plus one 100-step run
//! of every Table I method through the `Box<dyn Estimator>` the harness uses. Short warm-up and
//! measurement times keep the whole bench to a few seconds.

use c2f::estimate::{Batch, Estimator, Filtering, Method, Pose2, Prediction, Sigma3, Uncertainty};
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use std::time::Duration;

const PRIOR: Sigma3 = Sigma3::new(0.005, 0.005, 0.05);

/// A deterministic stream of noisy predictions around (0.1, −0.05, 170°), with per-image σ.
fn predictions(n: usize) -> Vec<Prediction> {
    (0..n)
        .map(|i| {
            let t = i as f64;
            let pose = Pose2::new(
                0.1 + 0.004 * (0.7 * t).sin(),
                -0.05 + 0.004 * (1.3 * t).cos(),
                170f64.to_radians() + 0.2 * (0.9 * t).sin(),
            );
            let s = 1.0 + 0.5 * (0.3 * t).sin();
            Prediction::with_sigma(pose, Sigma3::new(0.005 * s, 0.005 * s, 0.05 * s))
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let preds = predictions(100);

    let mut filter = Filtering::new(Uncertainty::Dropout, PRIOR);
    filter.update(&preds[0]);
    let mut i = 0usize;
    c.bench_function("filtering_update_1", |b| {
        b.iter(|| {
            i = (i + 1) % preds.len();
            black_box(filter.update(black_box(&preds[i])))
        })
    });

    let mut batch = Batch::new(Uncertainty::Dropout, PRIOR);
    c.bench_function("batch_approach_100", |b| {
        b.iter(|| {
            batch.reset();
            let mut e = Pose2::default();
            for p in &preds {
                e = batch.update(black_box(p));
            }
            black_box(e)
        })
    });

    let mut all: Vec<_> = Method::all().into_iter().map(|m| m.build(PRIOR)).collect();
    c.bench_function("all_methods_dyn_approach_100", |b| {
        b.iter(|| {
            for est in all.iter_mut() {
                est.reset();
                est.set_truth(Pose2::new(0.1, -0.05, 170f64.to_radians()));
                for p in &preds {
                    black_box(est.update(black_box(p)));
                }
            }
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(1))
        .sample_size(30);
    targets = bench
}
criterion_main!(benches);
