//! Training and inference throughput of the CNN f/g: our fused conv (`ConvImpl::Fast`) vs stock
//! `candle_nn::Conv2d` (`ConvImpl::Stock`), base (16/32/32/64) and wide (32/64/64/128) channels,
//! batch 32; inference latency at batch 1 and 64; MC dropout with K = 50 samples per image.
//!
//! Run: `cargo bench --bench train` (about 2 minutes). Criterion prints its usual estimates; at
//! the end a table gives the median img/s of each case, the fast/stock ratio and the ratio to
//! the JAX/XLA peer measured on the same 2-core machine (shared/design/facts.md).
//! `C2F_BENCH_QUICK=1` shortens every measurement (smoke run).

use std::collections::BTreeMap;
use std::hint::black_box;
use std::sync::Mutex;
use std::time::{Duration, Instant};

use c2f::learn::net::{
    heights_to_tensor, images_to_tensor, targets_to_tensor, AdamConfig, ConvImpl, Net, NetConfig, Trainer, IMAGE_BYTES,
};
use c2f::sim::Channels;
use candle_core::Tensor;
use criterion::{Criterion, SamplingMode, Throughput};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Seconds per iteration of every criterion sample, by benchmark id.
static SAMPLES: Mutex<BTreeMap<String, Vec<f64>>> = Mutex::new(BTreeMap::new());

fn timed(id: &str, iters: u64, mut f: impl FnMut()) -> Duration {
    let t0 = Instant::now();
    for _ in 0..iters {
        f();
    }
    let d = t0.elapsed();
    if let Ok(mut s) = SAMPLES.lock() {
        s.entry(id.to_string()).or_default().push(d.as_secs_f64() / iters.max(1) as f64);
    }
    d
}

fn best(id: &str) -> Option<f64> {
    let s = SAMPLES.lock().ok()?;
    s.get(id)?.iter().copied().min_by(|a, b| a.total_cmp(b))
}

fn median(id: &str) -> Option<f64> {
    let s = SAMPLES.lock().ok()?;
    let mut v = s.get(id)?.clone();
    v.sort_by(|a, b| a.total_cmp(b));
    v.get(v.len() / 2).copied()
}

struct Batch {
    x: Tensor,
    h: Tensor,
    t: Tensor,
}

fn batch(n: usize, seed: u64) -> Batch {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let imgs: Vec<Vec<u8>> = (0..n).map(|_| (0..IMAGE_BYTES).map(|_| rng.gen()).collect()).collect();
    let heights: Vec<f32> = (0..n).map(|_| rng.gen_range(0.05..0.5)).collect();
    let targets: Vec<[f32; 4]> = (0..n)
        .map(|_| {
            let th: f32 = rng.gen_range(-0.8..0.8);
            [rng.gen_range(-0.2..0.2), rng.gen_range(-0.2..0.2), th.sin(), th.cos()]
        })
        .collect();
    Batch {
        x: images_to_tensor(&imgs, Channels::Rgb, Some((0.1, &mut rng))).expect("images"),
        h: heights_to_tensor(&heights).expect("heights"),
        t: targets_to_tensor(&targets).expect("targets"),
    }
}

const BS: usize = 32;
const MC_K: usize = 50;

fn widths() -> [(&'static str, NetConfig); 2] {
    [("base", NetConfig::default()), ("wide", NetConfig::wide())]
}

fn impls() -> [(&'static str, ConvImpl); 2] {
    [("fast", ConvImpl::Fast), ("stock", ConvImpl::Stock)]
}

fn bench_train(c: &mut Criterion, quick: bool) {
    let b = batch(BS, 1);
    let mut g = c.benchmark_group("train_bs32");
    g.sampling_mode(SamplingMode::Flat);
    g.sample_size(10);
    g.warm_up_time(Duration::from_millis(if quick { 200 } else { 1500 }));
    g.measurement_time(Duration::from_secs(if quick { 1 } else { 5 }));
    g.throughput(Throughput::Elements(BS as u64));
    for (wname, cfg) in widths() {
        for (iname, imp) in impls() {
            let net = Net::new(cfg.clone(), imp, 1).expect("net");
            let mut tr = Trainer::new(net, AdamConfig::default(), 2);
            let id = format!("train/{wname}/{iname}");
            g.bench_function(format!("{wname}/{iname}"), |bch| {
                bch.iter_custom(|iters| {
                    timed(&id, iters, || {
                        black_box(tr.train_step(&b.x, Some(&b.h), &b.t).expect("train step"));
                    })
                })
            });
        }
    }
    g.finish();
}

fn bench_infer(c: &mut Criterion, quick: bool) {
    let b1 = batch(1, 2);
    let b64 = batch(64, 3);
    let mut g = c.benchmark_group("infer");
    g.sample_size(20);
    g.warm_up_time(Duration::from_millis(if quick { 200 } else { 500 }));
    g.measurement_time(Duration::from_secs(if quick { 1 } else { 2 }));
    for (wname, cfg) in widths() {
        for (iname, imp) in impls() {
            let net = Net::new(cfg.clone(), imp, 1).expect("net");
            let id = format!("infer1/{wname}/{iname}");
            g.throughput(Throughput::Elements(1));
            g.bench_function(format!("bs1/{wname}/{iname}"), |bch| {
                bch.iter_custom(|iters| {
                    timed(&id, iters, || {
                        black_box(net.predict(&b1.x, Some(&b1.h)).expect("predict"));
                    })
                })
            });
            let id = format!("infer64/{wname}/{iname}");
            g.throughput(Throughput::Elements(64));
            g.bench_function(format!("bs64/{wname}/{iname}"), |bch| {
                bch.iter_custom(|iters| {
                    timed(&id, iters, || {
                        black_box(net.predict(&b64.x, Some(&b64.h)).expect("predict"));
                    })
                })
            });
            if imp == ConvImpl::Fast {
                let id = format!("mc50/{wname}/{iname}");
                let mut rng = ChaCha8Rng::seed_from_u64(4);
                g.throughput(Throughput::Elements(1));
                g.bench_function(format!("mc{MC_K}_bs1/{wname}/{iname}"), |bch| {
                    bch.iter_custom(|iters| {
                        timed(&id, iters, || {
                            black_box(net.predict_mc(&b1.x, Some(&b1.h), MC_K, &mut rng).expect("mc"));
                        })
                    })
                });
            }
        }
    }
    g.finish();
}

fn summary() {
    println!();
    println!(
        "## Summary: median img/s over criterion samples (best sample in brackets; {} rayon threads)",
        rayon::current_num_threads()
    );
    println!("The best sample is the better guide when other processes share the cores.");
    println!();
    println!("| case | fast | stock | fast/stock | fast vs JAX/XLA |");
    println!("| --- | --- | --- | --- | --- |");
    let rate = |id: &str, n: usize, pick: fn(&str) -> Option<f64>| pick(id).map(|s| n as f64 / s);
    let cell = |id: &str, n: usize| match (rate(id, n, median), rate(id, n, best)) {
        (Some(m), Some(b)) => format!("{m:.0} [{b:.0}]"),
        _ => "-".to_string(),
    };
    let rows = [
        ("train bs32", "train", BS, [Some(534.0), Some(188.0)]),
        ("infer bs1", "infer1", 1, [Some(1943.0), None]),
        ("infer bs64", "infer64", 64, [Some(4719.0), None]),
    ];
    for (label, key, n, jax) in rows {
        for ((w, _), jax) in widths().into_iter().zip(jax) {
            let (fid, sid) = (format!("{key}/{w}/fast"), format!("{key}/{w}/stock"));
            let ratio =
                rate(&fid, n, median).zip(rate(&sid, n, median)).map_or("-".into(), |(f, s)| format!("{:.2}×", f / s));
            let vs = match (jax, rate(&fid, n, median), rate(&fid, n, best)) {
                (Some(j), Some(m), Some(b)) => format!("{:.2}× [{:.2}×] (JAX {j})", m / j, b / j),
                _ => "-".into(),
            };
            println!("| {label} {w} | {} | {} | {ratio} | {vs} |", cell(&fid, n), cell(&sid, n));
        }
    }
    println!();
    for (w, _) in widths() {
        if let (Some(mc), Some(one)) = (median(&format!("mc50/{w}/fast")), median(&format!("infer1/{w}/fast"))) {
            println!(
                "- {w}: bs1 latency {:.3} ms; MC dropout K={MC_K}: {:.3} ms per image ({:.2}× one plain prediction)",
                one * 1e3,
                mc * 1e3,
                mc / one
            );
        }
    }
}

fn main() {
    let quick = std::env::var_os("C2F_BENCH_QUICK").is_some();
    let mut c = Criterion::default().configure_from_args();
    bench_train(&mut c, quick);
    bench_infer(&mut c, quick);
    c.final_summary();
    summary();
}
