//! Training and inference throughput of the CNN f/g: our fused conv (`ConvImpl::Fast`) vs stock
//! `candle_nn::Conv2d` (`ConvImpl::Stock`), base (16/32/32/64) and wide (32/64/64/128) channels,
//! batch 32; inference latency at batch 1 and 64; MC dropout with K = 50 samples per image.
//!
//! Run: `cargo bench --bench train` (about 2 minutes). Criterion prints its usual estimates; at
//! the end a table gives the median img/s of each case, the fast/stock ratio and the ratio to
//! the JAX/XLA peer measured once on a 2-core machine (numbers below); then the training step's
//! GFLOP/s (counted from the layer shapes) as a share of the cores' fp32 FMA peak, measured in
//! the same run by an FMA loop on every rayon thread, so the share stands on any machine.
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

/// fp32 FLOPs of one training step per image (forward, backward and the weight gradients of
/// the convs and FC layers; the first conv needs no input gradient; ReLU, pooling and Adam are
/// left out, so the count is a lower bound).
fn train_flops_per_image(cfg: &NetConfig) -> f64 {
    let (mut flops, mut cin, mut side) = (0.0, cfg.input.count() as f64, 64.0);
    for (i, &cout) in cfg.channels.iter().enumerate() {
        let macs = side * side * 9.0 * cin * cout as f64;
        flops += 2.0 * macs * if i == 0 { 2.0 } else { 3.0 };
        (cin, side) = (cout as f64, side / 2.0);
    }
    let mut fin = cfg.feature_len() as f64;
    for fout in [cfg.hidden[0], cfg.hidden[1], cfg.hidden[2], 4] {
        flops += 6.0 * fin * fout as f64;
        fin = fout as f64;
    }
    flops
}

/// fp32 FMA lanes of the widest vector unit this CPU has (what the peak loop uses).
fn lanes() -> (usize, &'static str) {
    #[cfg(target_arch = "x86_64")]
    {
        if is_x86_feature_detected!("avx512f") {
            return (16, "AVX-512");
        }
        if is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma") {
            return (8, "AVX2+FMA");
        }
    }
    (1, "scalar")
}

/// `iters` rounds of 12 independent FMA chains of `lanes()` floats; returns a checksum.
fn fma_loop(iters: usize) -> f32 {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::*;
        #[target_feature(enable = "avx512f")]
        unsafe fn avx512(iters: usize) -> f32 {
            let (a, b) = (_mm512_set1_ps(0.999_9), _mm512_set1_ps(1e-7));
            let mut acc = [_mm512_set1_ps(1.0); 12];
            for _ in 0..iters {
                for r in acc.iter_mut() {
                    *r = _mm512_fmadd_ps(*r, a, b);
                }
            }
            acc.iter().map(|&r| _mm512_reduce_add_ps(r)).sum()
        }
        #[target_feature(enable = "avx2,fma")]
        unsafe fn avx2(iters: usize) -> f32 {
            let (a, b) = (_mm256_set1_ps(0.999_9), _mm256_set1_ps(1e-7));
            let mut acc = [_mm256_set1_ps(1.0); 12];
            for _ in 0..iters {
                for r in acc.iter_mut() {
                    *r = _mm256_fmadd_ps(*r, a, b);
                }
            }
            let mut out = [0f32; 8];
            let mut sum = 0.0;
            for r in acc {
                _mm256_storeu_ps(out.as_mut_ptr(), r);
                sum += out.iter().sum::<f32>();
            }
            sum
        }
        match lanes().0 {
            // SAFETY: the features were detected at run time.
            16 => return unsafe { avx512(iters) },
            8 => return unsafe { avx2(iters) },
            _ => {}
        }
    }
    let mut acc = [1.0f32; 12];
    for _ in 0..iters {
        for r in acc.iter_mut() {
            *r = r.mul_add(0.999_9, 1e-7);
        }
    }
    acc.iter().sum()
}

/// The cores' fp32 FMA peak in GFLOP/s: the FMA loop on every rayon thread at once (the way
/// training uses them), best of 7 (it varies by ±20 % from run to run on a shared VM).
fn peak_gflops() -> f64 {
    use rayon::prelude::*;
    let threads = rayon::current_num_threads();
    let iters = 80_000_000;
    let flops = (threads * iters * 12 * lanes().0 * 2) as f64;
    (0..7)
        .map(|_| {
            let t0 = Instant::now();
            let s: f32 = (0..threads).into_par_iter().map(|_| fma_loop(black_box(iters))).sum();
            black_box(s);
            flops / t0.elapsed().as_secs_f64() / 1e9
        })
        .fold(0.0, f64::max)
}

fn peak_share() {
    let peak = peak_gflops();
    let (l, name) = lanes();
    println!();
    println!(
        "## Training step against the cores' fp32 peak ({peak:.0} GFLOP/s: {name}, {l} lanes, {} threads, measured now)",
        rayon::current_num_threads()
    );
    println!();
    println!(
        "| case | MFLOP per image | img/s (median [best]) | GFLOP/s (median [best]) | share of peak (median [best]) |"
    );
    println!("| --- | --- | --- | --- | --- |");
    for (w, cfg) in widths() {
        let id = format!("train/{w}/fast");
        let f = train_flops_per_image(&cfg);
        if let (Some(m), Some(b)) = (median(&id), best(&id)) {
            let (rm, rb) = (BS as f64 / m, BS as f64 / b);
            let (gm, gb) = (rm * f / 1e9, rb * f / 1e9);
            println!(
                "| train bs32 {w} fast | {:.1} | {rm:.0} [{rb:.0}] | {gm:.0} [{gb:.0}] | {:.0} % [{:.0} %] |",
                f / 1e6,
                100.0 * gm / peak,
                100.0 * gb / peak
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
    peak_share();
}
