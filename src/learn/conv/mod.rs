//! Fast CPU layers for candle (im2col + gemm, fused forward/backward), as custom ops:
//! [`block`] (one conv block), [`trunk`] (the whole conv stack as one op), [`linear`] and
//! [`pool`]; the kernels under them are in [`crate::learn::kernels`].
//!
//! Stock candle 0.11.1 computes the CPU conv2d backward with a direct `conv_transpose2d` loop
//! (huggingface/candle#3119), which makes training ~4× slower than XLA on two cores. This module
//! provides, as candle custom ops with exact backward passes:
//! - [`conv_trunk`]: the network's whole conv stack (L × [conv 3×3 pad 1 + bias → ReLU →
//!   max-pool 2×2]) as **one** op — what [`super::net::Net`] uses;
//! - [`conv3x3_block`]: one such block (ReLU and pooling switchable), for other networks/tests;
//! - [`max_pool2x2`]: a stand-alone 2×2 max-pool with an argmax backward;
//! - [`linear`]: a fully connected layer fused with ReLU, with contiguous gradients.
//!
//! Layout: activations are **NHWC** f32 (`[n, h, w, c]`, channels innermost), so an im2col row
//! is nine contiguous copies of `c` floats. Weights keep candle's layout `[c_out, c_in, 3, 3]`
//! and biases `[c_out]`, so a `VarMap` is interchangeable with `candle_nn::conv2d` layers (which
//! see the same data as NCHW).
//!
//! How it is fast:
//! - forward: per group of images (≥ 1024 im2col rows), im2col into a reused thread-local
//!   buffer, one gemm call on the calling thread, then one pass that adds the bias, applies
//!   ReLU and max-pools, remembering the argmax of each pooled cell (one byte);
//! - backward: one pass turns the pooled gradient into the pre-activation gradient (ReLU mask
//!   from the block's own output, argmax from the forward pass), the weight gradient is one
//!   `gemm` over the recomputed im2col buffer, accumulated per thread, and the input gradient is
//!   one `gemm` followed by a gather (col2im) that writes every element once (no zero fill); it
//!   is skipped when the input needs no gradient (the image);
//! - the batch is split in fixed chunks (a function of the batch size only, never of the
//!   thread count: [`crate::learn::kernels::batch_chunks`]) that rayon deals to its threads;
//!   each chunk's weight and bias gradients are summed in chunk order, so the result is the
//!   same on any number of threads; the trunk runs all its blocks inside one parallel region
//!   per pass, with its activations in recycled buffers and
//!   the gradients between blocks in per-thread buffers: no candle tensors, allocations or
//!   gradient accumulation (zero fill + add) between blocks. A single image runs inline.
//!
//! Gradients are exact (same math as candle's ops, up to f32 rounding); `tests/conv_grad.rs`
//! checks them against stock candle. Note that stock candle 0.11.1's `max_pool2d` backward
//! returns the gradient divided by 4 (it multiplies by the 2×2 average of the argmax mask);
//! this module returns the true gradient (1 at the argmax). Ties within a pooling window go to
//! the first maximum (row-major); the ReLU gradient at exactly 0 is taken as 0.

mod block;
mod linear;
mod pool;
mod trunk;

pub use block::{conv3x3_block, conv3x3_block_no_grad, BlockOptions};
pub use linear::linear;
pub use pool::max_pool2x2;
pub use trunk::conv_trunk;

use candle_core::{bail, CpuStorage, Layout, Result, Storage, Tensor};

/// Contiguous f32 view of a CPU tensor storage.
fn cpu_slice<'a>(s: &'a CpuStorage, l: &Layout, what: &str) -> Result<&'a [f32]> {
    let data = s.as_slice::<f32>()?;
    match l.contiguous_offsets() {
        Some((a, b)) => Ok(&data[a..b]),
        None => bail!("{what}: input is not contiguous"),
    }
}

/// Reads a whole contiguous f32 CPU tensor.
fn with_cpu_data<R>(t: &Tensor, f: impl FnOnce(&[f32]) -> Result<R>) -> Result<R> {
    let (storage, layout) = t.storage_and_layout();
    match &*storage {
        Storage::Cpu(s) => f(cpu_slice(s, layout, "conv3x3_block")?),
        _ => bail!("conv3x3_block: only CPU tensors are supported"),
    }
}

#[cfg(test)]
mod tests {
    use super::block::{repack_weight, unpack_weight};
    use super::*;
    use candle_core::DType;
    use candle_core::Device;

    #[test]
    fn repack_roundtrip() {
        let w: Vec<f32> = (0..(5 * 3 * 9)).map(|i| i as f32).collect();
        let wm = repack_weight(&w, 3, 5);
        assert_eq!(unpack_weight(&wm, 3, 5), w);
    }

    #[test]
    fn identity_kernel_passes_input_through() {
        // centre tap = 1 on the diagonal: conv is the identity, bias 0, no relu/pool
        let dev = Device::Cpu;
        let (n, h, w, c) = (2, 4, 6, 3);
        let x: Vec<f32> = (0..n * h * w * c).map(|i| (i as f32 * 0.37).sin()).collect();
        let mut wt = vec![0f32; c * c * 9];
        for i in 0..c {
            wt[(i * c + i) * 9 + 4] = 1.0;
        }
        let xt = Tensor::from_vec(x.clone(), (n, h, w, c), &dev).unwrap();
        let wt = Tensor::from_vec(wt, (c, c, 3, 3), &dev).unwrap();
        let b = Tensor::zeros(c, DType::F32, &dev).unwrap();
        let y = conv3x3_block(&xt, &wt, &b, BlockOptions { relu: false, pool: false }).unwrap();
        assert_eq!(y.flatten_all().unwrap().to_vec1::<f32>().unwrap(), x);
    }
}
