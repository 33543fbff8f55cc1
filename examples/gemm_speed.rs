//! Single-thread GFLOP/s of the deterministic gemm on the conv layers' shapes (per chunk of 4
//! images), at every vector level this CPU has: `cargo run --release --example gemm_speed`.
use c2f::learn::kernels::{gemm::sgemm, simd};
use std::time::Instant;

fn main() {
    // (label, m, n, k, lhs transposed, rhs transposed)
    let shapes = [
        ("fwd L1", 4096, 16, 27, false, false),
        ("fwd L2", 1024, 32, 144, false, false),
        ("fwd L3", 1024, 32, 288, false, false),
        ("fwd L4", 256, 64, 288, false, false),
        ("dW L1", 27, 16, 4096, true, false),
        ("dW L2", 144, 32, 1024, true, false),
        ("dW L3", 288, 32, 1024, true, false),
        ("dW L4", 288, 64, 256, true, false),
        ("dX L2", 1024, 144, 32, false, true),
        ("dX L3", 1024, 288, 32, false, true),
        ("dX L4", 256, 288, 64, false, true),
        ("fc0 fwd", 32, 256, 1025, false, true),
    ];
    for lvl in simd::available().into_iter().rev() {
        simd::force(Some(lvl));
        for &(label, m, n, k, ta, tb) in &shapes {
            let a = vec![0.5f32; m * k];
            let b = vec![0.25f32; k * n];
            let mut c = vec![0f32; m * n];
            let (a_rs, a_cs) = if ta { (1, m) } else { (k, 1) };
            let (b_rs, b_cs) = if tb { (1, k) } else { (n, 1) };
            let reps = (2e9 / (2.0 * (m * n * k) as f64)).max(1.0) as usize;
            let reps = if lvl == simd::Level::Scalar { reps / 50 + 1 } else { reps };
            let t = Instant::now();
            for _ in 0..reps {
                sgemm(m, n, k, &mut c, n, false, &a, a_rs, a_cs, &b, b_rs, b_cs);
            }
            let s = t.elapsed().as_secs_f64();
            println!(
                "{:>6} {label:8} {m:5}×{n:4}×{k:5}: {:6.1} GFLOP/s",
                lvl.name(),
                2.0 * (m * n * k * reps) as f64 / s / 1e9
            );
        }
    }
}
