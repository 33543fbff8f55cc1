//! The same seed gives the same network on any number of threads and at every vector level
//! this CPU has (AVX-512, AVX2, scalar: what AVX-512 and AVX2-only machines run): a few Adam
//! steps of f, and the Predicted-σ network, compared byte for byte.
//!
//! One test function, so that forcing the level (a process-wide setting) cannot race another
//! test of this binary.

use c2f::learn::kernels::simd::{self, Level};
use c2f::learn::net::{
    heights_to_tensor, images_to_tensor, targets_to_tensor, AdamConfig, ConvImpl, Net, NetConfig, Trainer, IMAGE_BYTES,
};
use c2f::learn::uncertainty::PredictedNet;
use c2f::sim::Channels;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Weights (as bits) after `steps` Adam steps on batches of `n` random images, and the σ of a
/// Predicted-σ network trained on random errors.
fn train(n: usize, steps: usize) -> (Vec<u32>, Vec<u64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let net = Net::new(NetConfig::default(), ConvImpl::Fast, 11).unwrap();
    let mut tr = Trainer::new(net, AdamConfig::default(), 12);
    for _ in 0..steps {
        let imgs: Vec<Vec<u8>> = (0..n).map(|_| (0..IMAGE_BYTES).map(|_| rng.gen()).collect()).collect();
        let x = images_to_tensor(&imgs, Channels::Rgb, Some((0.1, &mut rng))).unwrap();
        let h = heights_to_tensor(&(0..n).map(|_| rng.gen_range(0.05..0.5)).collect::<Vec<f32>>()).unwrap();
        let t: Vec<[f32; 4]> = (0..n).map(|_| [rng.gen_range(-0.2..0.2), rng.gen_range(-0.2..0.2), 0.6, 0.8]).collect();
        tr.train_step(&x, Some(&h), &targets_to_tensor(&t).unwrap()).unwrap();
    }
    let weights = tr
        .net()
        .vars()
        .iter()
        .flat_map(|(_, v)| v.as_tensor().flatten_all().unwrap().to_vec1::<f32>().unwrap())
        .map(f32::to_bits)
        .collect();
    let pred: Vec<[f64; 3]> = (0..300).map(|i| [(i as f64 / 300.0 - 0.5) * 0.2, 0.01, 0.1]).collect();
    let err: Vec<[f64; 3]> = pred.iter().map(|p| [0.002 + 0.1 * p[0].abs(), 0.003, 0.05]).collect();
    let cfg = c2f::learn::uncertainty::PredictedConfig { epochs: 30, ..Default::default() };
    let sigma = PredictedNet::train(&pred, &err, &cfg, 5).unwrap().sigma(&pred).unwrap();
    (weights, sigma.iter().flatten().map(|v| v.to_bits()).collect())
}

#[test]
fn training_gives_the_same_bits_on_any_thread_count_and_vector_level() {
    let pool = |t: usize| rayon::ThreadPoolBuilder::new().num_threads(t).build().unwrap();
    let levels = simd::available();
    assert!(levels.contains(&Level::Scalar));
    // Batch 32 (the default) and 13 (chunks of uneven size).
    for (n, steps) in [(32, 3), (13, 2)] {
        simd::force(None);
        let want = pool(1).install(|| train(n, steps));
        for &level in levels.iter().rev() {
            simd::force(Some(level));
            // The scalar path calls libm's fmaf on CPUs without FMA: slow, so one thread count.
            let threads: &[usize] = if level == Level::Scalar { &[2] } else { &[1, 2, 3] };
            for &t in threads {
                let got = pool(t).install(|| train(n, steps));
                assert!(got.0 == want.0, "f's weights differ: batch {n}, {t} threads, {}", level.name());
                assert!(got.1 == want.1, "Predicted σ differs: batch {n}, {t} threads, {}", level.name());
            }
        }
        simd::force(None);
    }
}
