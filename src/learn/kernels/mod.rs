//! The CPU kernels under the network's layers, one concern a file: the vector level and its
//! dispatch ([`simd`]), the deterministic gemm ([`gemm`]), im2col / col2im ([`im2col`]), bias +
//! ReLU + max-pool and their gradients ([`pool`]), and buffers ([`buffers`]).
//!
//! Every kernel gives the same bits on every x86-64 CPU, at every vector level and on any
//! number of threads (`tests/determinism.rs`): the gemm is one fused multiply-add chain per
//! output element, element-wise kernels do one IEEE operation per element, and a batch is cut
//! into chunks by [`batch_chunks`], which looks at the batch size only, so per-chunk gradient
//! sums are combined in the same order whatever rayon's pool looks like.

pub mod buffers;
pub mod gemm;
pub mod im2col;
pub mod pool;
pub mod simd;

/// Chunks a batch of `n` images is cut into for the parallel passes: `(chunks, per)`, `per`
/// images each (the last may be shorter). A function of `n` alone (at most [`BATCH_CHUNKS`]
/// chunks), so the order in which per-chunk gradients are summed never depends on the thread
/// count; rayon deals the chunks to however many threads it has.
pub fn batch_chunks(n: usize) -> (usize, usize) {
    let per = n.div_ceil(BATCH_CHUNKS).max(1);
    (n.div_ceil(per).max(1), per)
}

/// At most this many chunks per batch: 4 images each at batch 32, enough to keep up to 8
/// threads busy, few enough that the per-chunk gradient buffers stay small.
pub const BATCH_CHUNKS: usize = 8;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chunks_cover_the_batch_and_ignore_the_pool() {
        for n in 0..200 {
            let (c, per) = batch_chunks(n);
            assert!(c <= BATCH_CHUNKS.max(1) && per >= 1);
            assert!(c * per >= n && (c - 1) * per < n.max(1), "{n}: {c} × {per}");
        }
        assert_eq!(batch_chunks(32), (8, 4));
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        assert_eq!(one.install(|| batch_chunks(37)), batch_chunks(37));
    }
}
