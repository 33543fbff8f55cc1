//! Fast CPU convolution layers for candle (im2col + gemm, fused forward/backward).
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
//!   buffer, one `gemm` call (`Parallelism::None`), then one pass that adds the bias, applies
//!   ReLU and max-pools, remembering the argmax of each pooled cell (one byte);
//! - backward: one pass turns the pooled gradient into the pre-activation gradient (ReLU mask
//!   from the block's own output, argmax from the forward pass), the weight gradient is one
//!   `gemm` over the recomputed im2col buffer, accumulated per thread, and the input gradient is
//!   one `gemm` followed by a gather (col2im) that writes every element once (no zero fill); it
//!   is skipped when the input needs no gradient (the image);
//! - the batch is split in one contiguous range per rayon thread, and the trunk runs all its
//!   blocks inside one parallel region per pass, with its activations in recycled buffers and
//!   the gradients between blocks in per-thread buffers: no candle tensors, allocations or
//!   gradient accumulation (zero fill + add) between blocks. A single image runs inline.
//!
//! Gradients are exact (same math as candle's ops, up to f32 rounding); `tests/conv_grad.rs`
//! checks them against stock candle. Note that stock candle 0.11.1's `max_pool2d` backward
//! returns the gradient divided by 4 (it multiplies by the 2×2 average of the argmax mask);
//! this module returns the true gradient (1 at the argmax). Ties within a pooling window go to
//! the first maximum (row-major); the ReLU gradient at exactly 0 is taken as 0.

use std::cell::RefCell;
use std::sync::Mutex;

use candle_core::{bail, CpuStorage, CustomOp1, CustomOp2, CustomOp3, DType, Layout, Result, Shape, Storage, Tensor};
use rayon::prelude::*;

/// Aim for at least this many im2col rows per gemm call (small layers group several images).
const ROWS_PER_GEMM: usize = 1024;

/// Options of the fused block; the convolution itself is always 3×3, padding 1, stride 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BlockOptions {
    /// Apply ReLU after the bias.
    pub relu: bool,
    /// Apply a 2×2 max-pool with stride 2 after the (optional) ReLU; h and w must be even.
    pub pool: bool,
}

impl Default for BlockOptions {
    fn default() -> Self {
        Self { relu: true, pool: true }
    }
}

/// Fused `maxpool2x2(relu(conv3x3(x, w) + b))` (parts switchable with `opts`), NHWC in and out.
///
/// `x`: `[n, h, w, c_in]` f32; `weight`: `[c_out, c_in, 3, 3]`; `bias`: `[c_out]`.
/// Returns `[n, h/2, w/2, c_out]` with pooling, else `[n, h, w, c_out]`. Gradients flow to all
/// three inputs through candle's autograd.
pub fn conv3x3_block(x: &Tensor, weight: &Tensor, bias: &Tensor, opts: BlockOptions) -> Result<Tensor> {
    let op = ConvBlockOp::new(x, weight, bias, opts, true)?;
    x.contiguous()?.apply_op3(&weight.contiguous()?, &bias.contiguous()?, op)
}

/// Same as [`conv3x3_block`] but builds no autograd graph and keeps no argmax (inference).
pub fn conv3x3_block_no_grad(x: &Tensor, weight: &Tensor, bias: &Tensor, opts: BlockOptions) -> Result<Tensor> {
    let op = ConvBlockOp::new(x, weight, bias, opts, false)?;
    x.contiguous()?.apply_op3_no_bwd(&weight.contiguous()?, &bias.contiguous()?, &op)
}

/// 2×2 max-pool, stride 2, on NHWC `[n, h, w, c]` f32 (h, w even), with an argmax backward.
pub fn max_pool2x2(x: &Tensor) -> Result<Tensor> {
    let (_, h, w, _) = x.dims4()?;
    if h % 2 != 0 || w % 2 != 0 {
        bail!("max_pool2x2: spatial size {h}×{w} is not even");
    }
    x.contiguous()?.apply_op1(PoolOp { argmax: Mutex::new(None) })
}

// ---------------------------------------------------------------------------------------------
// Small helpers

/// A `Vec<f32>` of length `len` whose contents are unspecified; every caller writes each element
/// before anything reads it (this avoids the zero fill, which costs as much as a gemm here).
#[allow(clippy::uninit_vec)]
fn alloc_f32(len: usize) -> Vec<f32> {
    let mut v = Vec::with_capacity(len);
    // SAFETY: f32 has no invalid bit patterns and no drop glue; every caller overwrites all
    // `len` elements before reading any of them.
    unsafe { v.set_len(len) };
    v
}

/// `max(a, b)` as one compare-and-select (vectorises; `f32::max`'s NaN rules do not).
#[inline(always)]
fn fmax(a: f32, b: f32) -> f32 {
    if a > b {
        a
    } else {
        b
    }
}

/// ReLU as one compare-and-select.
#[inline(always)]
fn relu0(v: f32) -> f32 {
    if v > 0.0 {
        v
    } else {
        0.0
    }
}

/// Contiguous f32 view of a CPU tensor storage.
fn cpu_slice<'a>(s: &'a CpuStorage, l: &Layout, what: &str) -> Result<&'a [f32]> {
    let data = s.as_slice::<f32>()?;
    match l.contiguous_offsets() {
        Some((a, b)) => Ok(&data[a..b]),
        None => bail!("{what}: input is not contiguous"),
    }
}

/// Splits `n` images into `(tasks, per)`: one contiguous range of `per` images per rayon
/// thread (the last may be shorter), at most `n` tasks.
fn split_batch(n: usize) -> (usize, usize) {
    let threads = rayon::current_num_threads().max(1);
    let per = n.div_ceil(threads.min(n).max(1)).max(1);
    // As many tasks as there are chunks of `per`: 5 images on 4 threads are 3 chunks of 2, 2, 1,
    // not 4 tasks (an empty fourth would index past the batch).
    let tasks = n.div_ceil(per).max(1);
    (tasks, per)
}

thread_local! {
    /// Per-thread scratch: im2col rows, pre-activation values / gradients, col gradients.
    static SCRATCH: RefCell<[Vec<f32>; 3]> = const { RefCell::new([Vec::new(), Vec::new(), Vec::new()]) };
}

/// Borrows three scratch buffers of at least the given lengths (contents unspecified).
fn with_scratch<R>(lens: [usize; 3], f: impl FnOnce(&mut [f32], &mut [f32], &mut [f32]) -> R) -> R {
    SCRATCH.with(|cell| {
        let mut bufs = cell.borrow_mut();
        for (buf, &len) in bufs.iter_mut().zip(lens.iter()) {
            if buf.len() < len {
                *buf = alloc_f32(len);
            }
        }
        let [a, b, c] = &mut *bufs;
        f(&mut a[..lens[0]], &mut b[..lens[1]], &mut c[..lens[2]])
    })
}

/// `dst := (if read { dst } else { 0 }) + lhs · rhs`, all row-major with the given row strides
/// (`*_rs`) and column strides (`*_cs`), single-threaded.
#[allow(clippy::too_many_arguments)]
fn sgemm(
    m: usize,
    n: usize,
    k: usize,
    dst: &mut [f32],
    dst_rs: usize,
    read: bool,
    lhs: &[f32],
    lhs_rs: usize,
    lhs_cs: usize,
    rhs: &[f32],
    rhs_rs: usize,
    rhs_cs: usize,
) {
    let par = gemm::Parallelism::None;
    sgemm_par(m, n, k, dst, dst_rs, read, lhs, lhs_rs, lhs_cs, rhs, rhs_rs, rhs_cs, par);
}

/// [`sgemm`] with a choice of parallelism.
#[allow(clippy::too_many_arguments)]
fn sgemm_par(
    m: usize,
    n: usize,
    k: usize,
    dst: &mut [f32],
    dst_rs: usize,
    read: bool,
    lhs: &[f32],
    lhs_rs: usize,
    lhs_cs: usize,
    rhs: &[f32],
    rhs_rs: usize,
    rhs_cs: usize,
    par: gemm::Parallelism,
) {
    if m == 0 || n == 0 {
        return;
    }
    // Bounds: the last element each matrix touches must be inside its slice.
    let last = |rs: usize, cs: usize, r: usize, c: usize| (r - 1) * rs + (c - 1) * cs;
    assert!(last(dst_rs, 1, m, n) < dst.len(), "sgemm: dst too small");
    if k == 0 {
        if !read {
            for r in 0..m {
                dst[r * dst_rs..r * dst_rs + n].fill(0.0);
            }
        }
        return;
    }
    assert!(last(lhs_rs, lhs_cs, m, k) < lhs.len(), "sgemm: lhs too small");
    assert!(last(rhs_rs, rhs_cs, k, n) < rhs.len(), "sgemm: rhs too small");
    // SAFETY: the asserts above keep every access of the strided matrices inside the slices;
    // dst does not alias lhs or rhs (distinct borrows).
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            dst.as_mut_ptr(),
            1,
            dst_rs as isize,
            read,
            lhs.as_ptr(),
            lhs_cs as isize,
            lhs_rs as isize,
            rhs.as_ptr(),
            rhs_cs as isize,
            rhs_rs as isize,
            1.0f32,
            1.0f32,
            false,
            false,
            false,
            par,
        );
    }
}

/// Defines `fn $name(args)` that runs `$imp(args)` compiled for AVX-512 (x86-64-v4) or
/// AVX2+FMA (v3) when the CPU has them, else for the baseline target. The crate is built for
/// baseline x86-64 (SSE2), which would leave the element-wise kernels 4 lanes wide; `$imp`
/// must be `#[inline(always)]` so that it is compiled inside each variant.
macro_rules! multiversioned {
    ($(#[$m:meta])* $vis:vis fn $name:ident = $imp:ident($($arg:ident: $t:ty),* $(,)?)) => {
        $(#[$m])*
        $vis fn $name($($arg: $t),*) {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx512f,avx512bw,avx512vl,avx512dq,avx2,fma,bmi1,bmi2,lzcnt,popcnt")]
                #[allow(clippy::too_many_arguments)]
                fn v4($($arg: $t),*) {
                    $imp($($arg),*)
                }
                #[target_feature(enable = "avx2,fma,bmi1,bmi2,lzcnt,popcnt")]
                #[allow(clippy::too_many_arguments)]
                fn v3($($arg: $t),*) {
                    $imp($($arg),*)
                }
                if $crate::learn::conv::cpu_level() >= 4 {
                    // SAFETY: the CPU has every feature `v4` is compiled for (checked above).
                    return unsafe { v4($($arg),*) };
                }
                if $crate::learn::conv::cpu_level() >= 3 {
                    // SAFETY: the CPU has every feature `v3` is compiled for (checked above).
                    return unsafe { v3($($arg),*) };
                }
            }
            $imp($($arg),*)
        }
    };
}
pub(crate) use multiversioned;

/// x86-64 feature level of this CPU for [`multiversioned`] kernels: 4 (AVX-512), 3 (AVX2+FMA)
/// or 1 (baseline); detected once.
#[doc(hidden)]
pub fn cpu_level() -> u8 {
    static LEVEL: std::sync::OnceLock<u8> = std::sync::OnceLock::new();
    *LEVEL.get_or_init(|| {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::is_x86_feature_detected as has;
            let v3 = has!("avx2") && has!("fma") && has!("bmi1") && has!("bmi2") && has!("lzcnt") && has!("popcnt");
            if v3 && has!("avx512f") && has!("avx512bw") && has!("avx512vl") && has!("avx512dq") {
                return 4;
            }
            if v3 {
                return 3;
            }
        }
        1
    })
}

// ---------------------------------------------------------------------------------------------
// im2col / col2im on NHWC

/// Writes the im2col rows of `imgs` (NHWC, `h×w×cin` each) into `col`:
/// `col[((i*h + y)*w + x)*9cin + (ky*3 + kx)*cin + ci] = x_i[y+ky-1, x+kx-1, ci]` (0 outside).
#[inline(always)]
fn im2col_impl(imgs: &[f32], h: usize, w: usize, cin: usize, col: &mut [f32]) {
    match cin {
        3 => im2col_c::<3>(imgs, h, w, cin, col),
        4 => im2col_c::<4>(imgs, h, w, cin, col),
        16 => im2col_c::<16>(imgs, h, w, cin, col),
        32 => im2col_c::<32>(imgs, h, w, cin, col),
        64 => im2col_c::<64>(imgs, h, w, cin, col),
        _ => im2col_c::<0>(imgs, h, w, cin, col),
    }
}

/// [`im2col`] with the channel count fixed at compile time (`C > 0`) or taken from `cin`
/// (`C == 0`), so that the short copies inline.
#[inline(always)]
fn im2col_c<const C: usize>(imgs: &[f32], h: usize, w: usize, cin: usize, col: &mut [f32]) {
    let cin = if C > 0 { C } else { cin };
    let k = 9 * cin;
    let img_len = h * w * cin;
    for (i, img) in imgs.chunks_exact(img_len).enumerate() {
        let base = i * h * w * k;
        for y in 0..h {
            for x in 0..w {
                let row = &mut col[base + (y * w + x) * k..][..k];
                for ky in 0..3 {
                    let dst = &mut row[ky * 3 * cin..][..3 * cin];
                    let sy = y + ky;
                    if sy == 0 || sy > h {
                        dst.fill(0.0);
                        continue;
                    }
                    let src_row = &img[(sy - 1) * w * cin..][..w * cin];
                    if x >= 1 && x + 1 < w {
                        dst.copy_from_slice(&src_row[(x - 1) * cin..][..3 * cin]);
                    } else {
                        for kx in 0..3 {
                            let d = &mut dst[kx * cin..][..cin];
                            let sx = x + kx;
                            if sx == 0 || sx > w {
                                d.fill(0.0);
                            } else {
                                d.copy_from_slice(&src_row[(sx - 1) * cin..][..cin]);
                            }
                        }
                    }
                }
            }
        }
    }
}

/// Inverse of [`im2col`] for gradients: `dx[y, x, :] = Σ_{ky,kx} dcol[row(y+1-ky, x+1-kx), tap]`,
/// writing every element of `dx` once (the centre tap is always in range and initialises it).
#[inline(always)]
fn col2im_impl(dcol: &[f32], h: usize, w: usize, cin: usize, dx: &mut [f32]) {
    match cin {
        3 => col2im_c::<3>(dcol, h, w, cin, dx),
        16 => col2im_c::<16>(dcol, h, w, cin, dx),
        32 => col2im_c::<32>(dcol, h, w, cin, dx),
        64 => col2im_c::<64>(dcol, h, w, cin, dx),
        _ => col2im_c::<0>(dcol, h, w, cin, dx),
    }
}

/// [`col2im`] with the channel count fixed at compile time (`C > 0`) or from `cin` (`C == 0`).
#[inline(always)]
fn col2im_c<const C: usize>(dcol: &[f32], h: usize, w: usize, cin: usize, dx: &mut [f32]) {
    let cin = if C > 0 { C } else { cin };
    let k = 9 * cin;
    let img_len = h * w * cin;
    for (i, dimg) in dx.chunks_exact_mut(img_len).enumerate() {
        let base = i * h * w * k;
        for y in 0..h {
            for x in 0..w {
                let d = &mut dimg[(y * w + x) * cin..][..cin];
                d.copy_from_slice(&dcol[base + (y * w + x) * k + 4 * cin..][..cin]);
                for ky in 0..3 {
                    // output row oy = y + 1 - ky must be in 0..h
                    let oy1 = y + 1; // oy + ky
                    if oy1 < ky || oy1 - ky >= h {
                        continue;
                    }
                    let oy = oy1 - ky;
                    for kx in 0..3 {
                        if ky == 1 && kx == 1 {
                            continue;
                        }
                        let ox1 = x + 1;
                        if ox1 < kx || ox1 - kx >= w {
                            continue;
                        }
                        let ox = ox1 - kx;
                        let s = &dcol[base + (oy * w + ox) * k + (ky * 3 + kx) * cin..][..cin];
                        for (a, b) in d.iter_mut().zip(s) {
                            *a += *b;
                        }
                    }
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Pooling kernels

/// `out[cell, c] = act(max over the 2×2 window of z[·, c] + bias[c])`, with the argmax (0..4,
/// row-major in the window) in `arg` when given. `z` holds `count` images of `h×w×c`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn bias_act_pool_impl(
    z: &[f32],
    count: usize,
    h: usize,
    w: usize,
    c: usize,
    bias: &[f32],
    relu: bool,
    out: &mut [f32],
    mut arg: Option<&mut [u8]>,
) {
    let (ph, pw) = (h / 2, w / 2);
    for i in 0..count {
        for py in 0..ph {
            for px in 0..pw {
                let r00 = ((i * h + 2 * py) * w + 2 * px) * c;
                let r10 = r00 + w * c;
                let z00 = &z[r00..r00 + c];
                let z01 = &z[r00 + c..r00 + 2 * c];
                let z10 = &z[r10..r10 + c];
                let z11 = &z[r10 + c..r10 + 2 * c];
                let cell = ((i * ph + py) * pw + px) * c;
                let o = &mut out[cell..cell + c];
                let mut a = arg.as_deref_mut().map(|a| &mut a[cell..cell + c]);
                // blocks of LANES channels: constant trip counts, so each line is one vector op
                let mut j = 0;
                while j < c {
                    let l = (c - j).min(LANES);
                    let r = j..j + l;
                    let zs = [&z00[r.clone()], &z01[r.clone()], &z10[r.clone()], &z11[r.clone()]];
                    let (o, b) = (&mut o[r.clone()], &bias[r.clone()]);
                    let a = a.as_deref_mut().map(|a| &mut a[r]);
                    if l == LANES {
                        pool_lanes::<LANES>(zs, b, relu, o, a);
                    } else {
                        pool_lanes::<0>(zs, b, relu, o, a);
                    }
                    j += l;
                }
            }
        }
    }
}

/// Vector width (f32 lanes) the element-wise kernels are blocked by.
const LANES: usize = 16;

/// One pooled cell for `N` channels (`N == 0`: as many as `o` has): max of the four window
/// values `zs`, plus bias, activation, argmax into `a` when given.
#[inline(always)]
fn pool_lanes<const N: usize>(zs: [&[f32]; 4], bias: &[f32], relu: bool, o: &mut [f32], a: Option<&mut [u8]>) {
    let n = if N > 0 { N } else { o.len() };
    let (z00, z01, z10, z11) = (&zs[0][..n], &zs[1][..n], &zs[2][..n], &zs[3][..n]);
    let (bias, o) = (&bias[..n], &mut o[..n]);
    match a {
        Some(a) => {
            let a = &mut a[..n];
            for j in 0..n {
                let mut m = z00[j];
                let mut idx = 0u8;
                if z01[j] > m {
                    m = z01[j];
                    idx = 1;
                }
                if z10[j] > m {
                    m = z10[j];
                    idx = 2;
                }
                if z11[j] > m {
                    m = z11[j];
                    idx = 3;
                }
                let v = m + bias[j];
                o[j] = if relu { relu0(v) } else { v };
                a[j] = idx;
            }
        }
        None => {
            for j in 0..n {
                let m = fmax(fmax(z00[j], z01[j]), fmax(z10[j], z11[j]));
                let v = m + bias[j];
                o[j] = if relu { relu0(v) } else { v };
            }
        }
    }
}

/// Spreads the pooled gradient `g` back to the 2×2 windows of `dz` (gradient at the argmax,
/// 0 elsewhere), masked by `res > 0` when `relu`; adds the masked gradient into `db`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn unpool_grad_impl(
    g: &[f32],
    res: &[f32],
    arg: &[u8],
    count: usize,
    h: usize,
    w: usize,
    c: usize,
    relu: bool,
    dz: &mut [f32],
    db: &mut [f32],
) {
    let (ph, pw) = (h / 2, w / 2);
    for i in 0..count {
        for py in 0..ph {
            for px in 0..pw {
                let cell = ((i * ph + py) * pw + px) * c;
                let r00 = ((i * h + 2 * py) * w + 2 * px) * c;
                let r10 = r00 + w * c;
                let mut j = 0;
                while j < c {
                    let l = (c - j).min(LANES);
                    let cj = cell + j;
                    // the window's four rows: [r00, r00 + c) … [r10 + c, r10 + 2c), channels j..j+l
                    let (top, bottom) = dz.split_at_mut(r10);
                    let (t0, t1) = top.split_at_mut(r00 + c);
                    let (b0, b1) = bottom.split_at_mut(c);
                    let ds = [&mut t0[r00 + j..r00 + j + l], &mut t1[j..j + l], &mut b0[j..j + l], &mut b1[j..j + l]];
                    let (gc, rc, ac) = (&g[cj..cj + l], &res[cj..cj + l], &arg[cj..cj + l]);
                    let db = &mut db[j..j + l];
                    if l == LANES {
                        unpool_lanes::<LANES>(gc, rc, ac, relu, ds, db);
                    } else {
                        unpool_lanes::<0>(gc, rc, ac, relu, ds, db);
                    }
                    j += l;
                }
            }
        }
    }
}

/// One pooled cell for `N` channels (`N == 0`: as many as `g` has): the (ReLU-masked) gradient
/// goes to the argmax position of the four window rows `ds`, 0 to the others, and into `db`.
#[inline(always)]
fn unpool_lanes<const N: usize>(g: &[f32], res: &[f32], arg: &[u8], relu: bool, ds: [&mut [f32]; 4], db: &mut [f32]) {
    let n = if N > 0 { N } else { g.len() };
    let (g, res, arg, db) = (&g[..n], &res[..n], &arg[..n], &mut db[..n]);
    let mut gm = [0f32; LANES];
    let gm = &mut gm[..n];
    if relu {
        for j in 0..n {
            // branch-free select (`g` where the ReLU output is positive, else +0)
            let keep = 0u32.wrapping_sub(u32::from(res[j] > 0.0));
            gm[j] = f32::from_bits(g[j].to_bits() & keep);
        }
    } else {
        gm.copy_from_slice(g);
    }
    for j in 0..n {
        db[j] += gm[j];
    }
    for (q, d) in ds.into_iter().enumerate() {
        let d = &mut d[..n];
        let q = q as u8;
        for j in 0..n {
            d[j] = if arg[j] == q { gm[j] } else { 0.0 };
        }
    }
}

multiversioned!(
    /// See [`im2col_impl`] (the doc above it): NHWC images → im2col rows.
    fn im2col = im2col_impl(imgs: &[f32], h: usize, w: usize, cin: usize, col: &mut [f32])
);
multiversioned!(
    /// See [`col2im_impl`]: im2col-row gradients → NHWC input gradient.
    fn col2im = col2im_impl(dcol: &[f32], h: usize, w: usize, cin: usize, dx: &mut [f32])
);
multiversioned!(
    /// See [`bias_act_pool_impl`]: bias, activation and 2×2 max-pool with argmax.
    #[allow(clippy::too_many_arguments)]
    fn bias_act_pool = bias_act_pool_impl(
        z: &[f32],
        count: usize,
        h: usize,
        w: usize,
        c: usize,
        bias: &[f32],
        relu: bool,
        out: &mut [f32],
        arg: Option<&mut [u8]>,
    )
);
multiversioned!(
    /// See [`unpool_grad_impl`]: pooled gradient → pre-activation gradient, bias gradient.
    #[allow(clippy::too_many_arguments)]
    fn unpool_grad = unpool_grad_impl(
        g: &[f32],
        res: &[f32],
        arg: &[u8],
        count: usize,
        h: usize,
        w: usize,
        c: usize,
        relu: bool,
        dz: &mut [f32],
        db: &mut [f32],
    )
);

// ---------------------------------------------------------------------------------------------
// The fused conv block op

/// Shapes of one conv block.
#[derive(Debug, Clone, Copy)]
struct Dims {
    n: usize,
    h: usize,
    w: usize,
    cin: usize,
    cout: usize,
}

impl Dims {
    fn k(&self) -> usize {
        9 * self.cin
    }
    fn hw(&self) -> usize {
        self.h * self.w
    }
    /// Floats of one image's output.
    fn out_img(&self, opts: BlockOptions) -> usize {
        if opts.pool {
            (self.h / 2) * (self.w / 2) * self.cout
        } else {
            self.hw() * self.cout
        }
    }
    /// Images per gemm call.
    fn group(&self) -> usize {
        (ROWS_PER_GEMM / self.hw()).max(1)
    }
}

struct ConvBlockOp {
    dims: Dims,
    opts: BlockOptions,
    /// Keep the argmax of each pooled cell for the backward pass.
    keep_argmax: bool,
    /// `[n, h/2, w/2, c_out]` argmax indices written by the forward pass.
    argmax: Mutex<Option<Vec<u8>>>,
}

impl ConvBlockOp {
    fn new(x: &Tensor, wt: &Tensor, b: &Tensor, opts: BlockOptions, grad: bool) -> Result<Self> {
        let (n, h, w, cin) = x.dims4()?;
        let (cout, wcin, kh, kw) = wt.dims4()?;
        if wcin != cin || kh != 3 || kw != 3 {
            bail!("conv3x3_block: weight {:?} does not fit input {:?}", wt.dims(), x.dims());
        }
        if b.dims1()? != cout {
            bail!("conv3x3_block: bias {:?} does not fit {cout} output channels", b.dims());
        }
        if opts.pool && (h % 2 != 0 || w % 2 != 0) {
            bail!("conv3x3_block: spatial size {h}×{w} is not even");
        }
        for (t, name) in [(x, "input"), (wt, "weight"), (b, "bias")] {
            if t.dtype() != DType::F32 {
                bail!("conv3x3_block: {name} must be f32, is {:?}", t.dtype());
            }
        }
        Ok(Self { dims: Dims { n, h, w, cin, cout }, opts, keep_argmax: grad && opts.pool, argmax: Mutex::new(None) })
    }

    fn out_hw(&self) -> (usize, usize) {
        if self.opts.pool {
            (self.dims.h / 2, self.dims.w / 2)
        } else {
            (self.dims.h, self.dims.w)
        }
    }
}

/// `[c_out, c_in, 3, 3]` → `[(ky*3 + kx)*c_in + ci, c_out]` (the gemm's right-hand side).
fn repack_weight(wt: &[f32], cin: usize, cout: usize) -> Vec<f32> {
    let mut wm = alloc_f32(9 * cin * cout);
    for co in 0..cout {
        for ci in 0..cin {
            for t in 0..9 {
                wm[(t * cin + ci) * cout + co] = wt[(co * cin + ci) * 9 + t];
            }
        }
    }
    wm
}

/// Inverse of [`repack_weight`].
fn unpack_weight(wm: &[f32], cin: usize, cout: usize) -> Vec<f32> {
    let mut wt = alloc_f32(9 * cin * cout);
    for co in 0..cout {
        for ci in 0..cin {
            for t in 0..9 {
                wt[(co * cin + ci) * 9 + t] = wm[(t * cin + ci) * cout + co];
            }
        }
    }
    wt
}

/// Runs `f(first_image, out_chunk, argmax_chunk)` for one contiguous image range per thread.
fn par_images<F>(n: usize, out: &mut [f32], out_img: usize, arg: Option<&mut [u8]>, arg_img: usize, f: F)
where
    F: Fn(usize, &mut [f32], Option<&mut [u8]>) + Sync,
{
    let (tasks, per) = split_batch(n);
    if tasks <= 1 {
        f(0, out, arg);
        return;
    }
    match arg {
        Some(arg) => out
            .par_chunks_mut(per * out_img)
            .zip(arg.par_chunks_mut(per * arg_img))
            .enumerate()
            .for_each(|(t, (o, a))| f(t * per, o, Some(a))),
        None => out.par_chunks_mut(per * out_img).enumerate().for_each(|(t, o)| f(t * per, o, None)),
    }
}

/// Forward of one block on `count` images: `x` holds their inputs, `out` (and `arg`) their
/// outputs; `wm` is the repacked weight. Runs on the calling thread.
#[allow(clippy::too_many_arguments)]
fn block_fwd_chunk(
    d: Dims,
    opts: BlockOptions,
    x: &[f32],
    count: usize,
    wm: &[f32],
    bias: &[f32],
    out: &mut [f32],
    mut arg: Option<&mut [u8]>,
) {
    let (k, hw) = (d.k(), d.hw());
    let out_img = d.out_img(opts);
    let in_img = hw * d.cin;
    let g = d.group().min(count.max(1));
    let zlen = if opts.pool { g * hw * d.cout } else { 0 };
    with_scratch([g * hw * k, zlen, 0], |col, zbuf, _| {
        let mut done = 0;
        while done < count {
            let c = g.min(count - done);
            let col = &mut col[..c * hw * k];
            im2col(&x[done * in_img..(done + c) * in_img], d.h, d.w, d.cin, col);
            let o = &mut out[done * out_img..(done + c) * out_img];
            if opts.pool {
                let z = &mut zbuf[..c * hw * d.cout];
                sgemm(c * hw, d.cout, k, z, d.cout, false, col, k, 1, wm, d.cout, 1);
                let a = arg.as_deref_mut().map(|a| &mut a[done * out_img..(done + c) * out_img]);
                bias_act_pool(z, c, d.h, d.w, d.cout, bias, opts.relu, o, a);
            } else {
                sgemm(c * hw, d.cout, k, o, d.cout, false, col, k, 1, wm, d.cout, 1);
                for row in o.chunks_exact_mut(d.cout) {
                    for (v, b) in row.iter_mut().zip(bias) {
                        let s = *v + *b;
                        *v = if opts.relu { relu0(s) } else { s };
                    }
                }
            }
            done += c;
        }
    })
}

/// Backward of one block on `count` images: from the output gradient `grad` (and the block's
/// output `res`, input `x`, argmax `arg`), adds the weight gradient (gemm layout) into `dwm`
/// (overwrites it when `first`), the bias gradient into `db`, and writes the input gradient into
/// `dx` when given (`wm` is then the repacked weight). Runs on the calling thread.
#[allow(clippy::too_many_arguments)]
fn block_bwd_chunk(
    d: Dims,
    opts: BlockOptions,
    x: &[f32],
    res: &[f32],
    grad: &[f32],
    arg: Option<&[u8]>,
    count: usize,
    wm: &[f32],
    dwm: &mut [f32],
    first: bool,
    db: &mut [f32],
    mut dx: Option<&mut [f32]>,
) {
    let (k, hw) = (d.k(), d.hw());
    let out_img = d.out_img(opts);
    let in_img = hw * d.cin;
    let g = d.group().min(count.max(1));
    if count == 0 {
        if first {
            dwm.fill(0.0);
        }
        return;
    }
    let dcol_len = if dx.is_some() { g * hw * k } else { 0 };
    let dz_len = if opts.pool || opts.relu { g * hw * d.cout } else { 0 };
    with_scratch([g * hw * k, dz_len, dcol_len], |col, dzbuf, dcol| {
        let mut done = 0;
        while done < count {
            let c = g.min(count - done);
            let gr = &grad[done * out_img..(done + c) * out_img];
            let rs = &res[done * out_img..(done + c) * out_img];
            // pre-activation gradient dz: [c*hw, cout]
            let dz: &[f32] = if opts.pool {
                let dz = &mut dzbuf[..c * hw * d.cout];
                let a = arg.map(|a| &a[done * out_img..(done + c) * out_img]).unwrap_or(&[]);
                unpool_grad(gr, rs, a, c, d.h, d.w, d.cout, opts.relu, dz, db);
                dz
            } else if opts.relu {
                let dz = &mut dzbuf[..c * hw * d.cout];
                for ((o, gv), rv) in dz.iter_mut().zip(gr).zip(rs) {
                    *o = if *rv > 0.0 { *gv } else { 0.0 };
                }
                for row in dz.chunks_exact(d.cout) {
                    for (b, v) in db.iter_mut().zip(row) {
                        *b += *v;
                    }
                }
                dz
            } else {
                for row in gr.chunks_exact(d.cout) {
                    for (b, v) in db.iter_mut().zip(row) {
                        *b += *v;
                    }
                }
                gr
            };
            let rows = c * hw;
            let col = &mut col[..rows * k];
            im2col(&x[done * in_img..(done + c) * in_img], d.h, d.w, d.cin, col);
            // dW[k, cout] (+)= colᵀ · dz
            let read = !(first && done == 0);
            sgemm(k, d.cout, rows, dwm, d.cout, read, col, 1, k, dz, d.cout, 1);
            if let Some(dx) = dx.as_deref_mut() {
                // dcol[rows, k] = dz · Wmᵀ, then gather into dx
                let dcol = &mut dcol[..rows * k];
                sgemm(rows, k, d.cout, dcol, k, false, dz, d.cout, 1, wm, 1, d.cout);
                col2im(dcol, d.h, d.w, d.cin, &mut dx[done * in_img..(done + c) * in_img]);
            }
            done += c;
        }
    })
}

/// Sums per-thread gradient buffers into the first one.
fn sum_parts(parts: Vec<Vec<f32>>) -> Option<Vec<f32>> {
    let mut iter = parts.into_iter();
    let mut acc = iter.next()?;
    for p in iter {
        for (a, b) in acc.iter_mut().zip(&p) {
            *a += *b;
        }
    }
    Some(acc)
}

impl ConvBlockOp {
    fn forward(&self, x: &[f32], wt: &[f32], bias: &[f32]) -> Vec<f32> {
        let d = self.dims;
        let out_img = d.out_img(self.opts);
        let in_img = d.hw() * d.cin;
        let wm = repack_weight(wt, d.cin, d.cout);
        let mut out = alloc_f32(d.n * out_img);
        let mut argmax = if self.keep_argmax { Some(vec![0u8; d.n * out_img]) } else { None };
        let opts = self.opts;
        par_images(d.n, &mut out, out_img, argmax.as_deref_mut(), out_img, |i0, out, arg| {
            let count = out.len() / out_img;
            block_fwd_chunk(d, opts, &x[i0 * in_img..(i0 + count) * in_img], count, &wm, bias, out, arg);
        });
        if let Some(a) = argmax {
            if let Ok(mut slot) = self.argmax.lock() {
                *slot = Some(a);
            }
        }
        out
    }

    /// Returns (dx if wanted, dw, db), dw in candle's `[c_out, c_in, 3, 3]` layout.
    #[allow(clippy::type_complexity)]
    fn backward(
        &self,
        x: &[f32],
        wt: &[f32],
        res: &[f32],
        grad: &[f32],
        argmax: Option<&[u8]>,
        want_dx: bool,
    ) -> Result<(Option<Vec<f32>>, Vec<f32>, Vec<f32>)> {
        let d = self.dims;
        let opts = self.opts;
        let out_img = d.out_img(opts);
        let in_img = d.hw() * d.cin;
        let wlen = 9 * d.cin * d.cout;
        if opts.pool && argmax.is_none() {
            bail!("conv3x3_block backward: the forward pass kept no argmax");
        }
        let wm = if want_dx { repack_weight(wt, d.cin, d.cout) } else { Vec::new() };
        let (tasks, per) = split_batch(d.n);
        let mut dx = if want_dx { Some(alloc_f32(d.n * in_img)) } else { None };
        // One task: images [i0, i0 + count); returns dW (gemm layout) followed by db.
        let task = |i0: usize, count: usize, dx: Option<&mut [f32]>| -> Vec<f32> {
            let mut acc = alloc_f32(wlen + d.cout);
            let (dwm, db) = acc.split_at_mut(wlen);
            db.fill(0.0);
            let r = i0 * out_img..(i0 + count) * out_img;
            let a = argmax.map(|a| &a[r.clone()]);
            let xs = &x[i0 * in_img..(i0 + count) * in_img];
            block_bwd_chunk(d, opts, xs, &res[r.clone()], &grad[r], a, count, &wm, dwm, true, db, dx);
            acc
        };
        let parts: Vec<Vec<f32>> = if tasks <= 1 {
            vec![task(0, d.n, dx.as_deref_mut())]
        } else {
            match dx.as_deref_mut() {
                Some(dx) => dx
                    .par_chunks_mut(per * in_img)
                    .enumerate()
                    .map(|(t, chunk)| task(t * per, chunk.len() / in_img, Some(chunk)))
                    .collect(),
                None => (0..tasks)
                    .into_par_iter()
                    .map(|t| {
                        let i0 = t * per;
                        task(i0, per.min(d.n.saturating_sub(i0)), None)
                    })
                    .collect(),
            }
        };
        let acc = sum_parts(parts).unwrap_or_else(|| vec![0f32; wlen + d.cout]);
        let (dwm, db) = acc.split_at(wlen);
        Ok((dx, unpack_weight(dwm, d.cin, d.cout), db.to_vec()))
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

impl CustomOp3 for ConvBlockOp {
    fn name(&self) -> &'static str {
        "c2f-conv3x3-block"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
        s3: &CpuStorage,
        l3: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let x = cpu_slice(s1, l1, "conv3x3_block input")?;
        let wt = cpu_slice(s2, l2, "conv3x3_block weight")?;
        let b = cpu_slice(s3, l3, "conv3x3_block bias")?;
        let d = self.dims;
        if x.len() != d.n * d.hw() * d.cin || wt.len() != 9 * d.cin * d.cout || b.len() != d.cout {
            bail!("conv3x3_block: storage sizes do not match the shapes seen at construction");
        }
        let out = self.forward(x, wt, b);
        let (oh, ow) = self.out_hw();
        Ok((CpuStorage::F32(out), Shape::from((d.n, oh, ow, d.cout))))
    }

    fn bwd(
        &self,
        arg1: &Tensor,
        arg2: &Tensor,
        arg3: &Tensor,
        res: &Tensor,
        grad_res: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let want_dx = arg1.track_op();
        let grad_res = grad_res.contiguous()?;
        let saved =
            self.argmax.lock().map_err(|_| candle_core::Error::Msg("conv3x3_block: argmax lock poisoned".into()))?;
        let (dx, dw, db) = with_cpu_data(arg1, |x| {
            with_cpu_data(arg2, |wt| {
                with_cpu_data(res, |r| {
                    with_cpu_data(&grad_res, |g| self.backward(x, wt, r, g, saved.as_deref(), want_dx))
                })
            })
        })?;
        drop(saved);
        let dev = arg1.device();
        let dx = match dx {
            Some(v) => Some(Tensor::from_vec(v, arg1.shape(), dev)?),
            None => None,
        };
        let dw = Tensor::from_vec(dw, arg2.shape(), dev)?;
        let db = Tensor::from_vec(db, arg3.shape(), dev)?;
        Ok((dx, Some(dw), Some(db)))
    }
}

// ---------------------------------------------------------------------------------------------
// The fused trunk: a stack of conv blocks as one op

/// Fused stack of conv blocks (each `maxpool2x2(relu(conv3x3(x) + b))`), NHWC in and out, as
/// one custom op: one parallel region per pass, intermediate activations kept in recycled
/// buffers, no candle tensors (or gradient accumulation) in between.
///
/// `layers`: `(weight [c_out, c_in, 3, 3], bias [c_out])` per block. `grad`: build the autograd
/// graph (gradients flow to `x` and every weight and bias) or not. Returns
/// `[n, h / 2^L, w / 2^L, c_last]`. Same math as chaining [`conv3x3_block`].
pub fn conv_trunk(x: &Tensor, layers: &[(Tensor, Tensor)], grad: bool) -> Result<Tensor> {
    let op = TrunkOp::new(x, layers, grad)?;
    let mut parts = Vec::with_capacity(2 * layers.len());
    for (w, b) in layers {
        if grad {
            parts.push(w.flatten_all()?);
            parts.push(b.flatten_all()?);
        } else {
            parts.push(w.detach().flatten_all()?);
            parts.push(b.detach().flatten_all()?);
        }
    }
    let packed = Tensor::cat(&parts, 0)?;
    let x = x.contiguous()?;
    if grad {
        x.apply_op2(&packed, op)
    } else {
        x.apply_op2_no_bwd(&packed, &op)
    }
}

/// Recycled activation / argmax buffers of the trunk (avoids page faults and allocator work).
static F32_POOL: Mutex<Vec<Vec<f32>>> = Mutex::new(Vec::new());
static U8_POOL: Mutex<Vec<Vec<u8>>> = Mutex::new(Vec::new());
const POOL_MAX: usize = 64;

/// A buffer of `len` elements with unspecified contents, from `pool` when one fits.
fn pool_take<T: Copy>(pool: &Mutex<Vec<Vec<T>>>, len: usize) -> Vec<T> {
    let found = pool.lock().ok().and_then(|mut p| {
        let best = p
            .iter()
            .enumerate()
            .filter(|(_, v)| v.capacity() >= len)
            .min_by_key(|(_, v)| v.capacity())
            .map(|(i, _)| i)?;
        Some(p.swap_remove(best))
    });
    let mut v = found.unwrap_or_else(|| Vec::with_capacity(len));
    v.clear();
    // SAFETY: `T` is f32 or u8 here (no invalid bit patterns, no drop glue) and every caller
    // writes all `len` elements before reading any.
    #[allow(clippy::uninit_vec)]
    unsafe {
        v.set_len(len)
    };
    v
}

fn pool_give<T>(pool: &Mutex<Vec<Vec<T>>>, v: Vec<T>) {
    if let Ok(mut p) = pool.lock() {
        if p.len() < POOL_MAX {
            p.push(v);
        }
    }
}

/// What the trunk's forward pass keeps for its backward pass.
struct TrunkSaved {
    /// Output of every block but the last (the last is the op's result).
    acts: Vec<Vec<f32>>,
    /// Argmax of every block's pooling.
    argmax: Vec<Vec<u8>>,
}

struct TrunkOp {
    dims: Vec<Dims>,
    /// Offset of each block's weight in the packed parameter vector (its bias follows).
    offsets: Vec<usize>,
    plen: usize,
    keep: bool,
    saved: Mutex<Option<TrunkSaved>>,
}

const TRUNK_OPTS: BlockOptions = BlockOptions { relu: true, pool: true };

impl Drop for TrunkOp {
    fn drop(&mut self) {
        if let Ok(mut slot) = self.saved.lock() {
            if let Some(s) = slot.take() {
                for a in s.acts {
                    pool_give(&F32_POOL, a);
                }
                for a in s.argmax {
                    pool_give(&U8_POOL, a);
                }
            }
        }
    }
}

impl TrunkOp {
    fn new(x: &Tensor, layers: &[(Tensor, Tensor)], grad: bool) -> Result<Self> {
        let (n, mut h, mut w, mut cin) = x.dims4()?;
        if x.dtype() != DType::F32 {
            bail!("conv_trunk: input must be f32, is {:?}", x.dtype());
        }
        if layers.is_empty() {
            bail!("conv_trunk: no layers");
        }
        let mut dims = Vec::new();
        let mut offsets = Vec::new();
        let mut off = 0;
        for (i, (wt, b)) in layers.iter().enumerate() {
            let (cout, wcin, kh, kw) = wt.dims4()?;
            if wcin != cin || kh != 3 || kw != 3 || b.dims1()? != cout {
                bail!(
                    "conv_trunk: layer {i} weight {:?} / bias {:?} do not fit {cin} input channels",
                    wt.dims(),
                    b.dims()
                );
            }
            if wt.dtype() != DType::F32 || b.dtype() != DType::F32 {
                bail!("conv_trunk: layer {i} parameters must be f32");
            }
            if h % 2 != 0 || w % 2 != 0 {
                bail!("conv_trunk: layer {i} input {h}×{w} is not even");
            }
            dims.push(Dims { n, h, w, cin, cout });
            offsets.push(off);
            off += 9 * cin * cout + cout;
            (h, w, cin) = (h / 2, w / 2, cout);
        }
        Ok(Self { dims, offsets, plen: off, keep: grad, saved: Mutex::new(None) })
    }

    fn out_shape(&self) -> (usize, usize, usize, usize) {
        let last = self.dims[self.dims.len() - 1];
        (last.n, last.h / 2, last.w / 2, last.cout)
    }

    fn params<'a>(&self, packed: &'a [f32], l: usize) -> (&'a [f32], &'a [f32]) {
        let d = self.dims[l];
        let o = self.offsets[l];
        let wl = 9 * d.cin * d.cout;
        (&packed[o..o + wl], &packed[o + wl..o + wl + d.cout])
    }

    fn forward(&self, x: &[f32], packed: &[f32]) -> Vec<f32> {
        let nl = self.dims.len();
        let n = self.dims[0].n;
        let wms: Vec<Vec<f32>> =
            (0..nl).map(|l| repack_weight(self.params(packed, l).0, self.dims[l].cin, self.dims[l].cout)).collect();
        let out_img: Vec<usize> = self.dims.iter().map(|d| d.out_img(TRUNK_OPTS)).collect();
        let mut outs: Vec<Vec<f32>> = (0..nl)
            .map(|l| if l + 1 < nl { pool_take(&F32_POOL, n * out_img[l]) } else { alloc_f32(n * out_img[l]) })
            .collect();
        let mut args: Vec<Vec<u8>> =
            if self.keep { out_img.iter().map(|&o| pool_take(&U8_POOL, n * o)).collect() } else { Vec::new() };
        let (tasks, per) = split_batch(n);
        // per-task views of every layer's output / argmax
        type Views<'a> = (Vec<&'a mut [f32]>, Vec<&'a mut [u8]>);
        let mut views: Vec<Views> = (0..tasks).map(|_| (Vec::with_capacity(nl), Vec::with_capacity(nl))).collect();
        for (l, o) in outs.iter_mut().enumerate() {
            for (t, ch) in o.chunks_mut(per * out_img[l]).enumerate() {
                views[t].0.push(ch);
            }
        }
        for (l, a) in args.iter_mut().enumerate() {
            for (t, ch) in a.chunks_mut(per * out_img[l]).enumerate() {
                views[t].1.push(ch);
            }
        }
        let in_img0 = self.dims[0].hw() * self.dims[0].cin;
        let run = |t: usize, (mut o, mut a): (Vec<&mut [f32]>, Vec<&mut [u8]>)| {
            let i0 = t * per;
            let count = o.first().map_or(0, |c| c.len() / out_img[0]);
            for l in 0..nl {
                let (prev, cur) = o.split_at_mut(l);
                let input: &[f32] = if l == 0 { &x[i0 * in_img0..(i0 + count) * in_img0] } else { &*prev[l - 1] };
                let arg = a.get_mut(l).map(|s| &mut **s);
                let bias = self.params(packed, l).1;
                block_fwd_chunk(self.dims[l], TRUNK_OPTS, input, count, &wms[l], bias, &mut *cur[0], arg);
            }
        };
        if views.len() <= 1 {
            for (t, v) in views.into_iter().enumerate() {
                run(t, v);
            }
        } else {
            views.into_par_iter().enumerate().for_each(|(t, v)| run(t, v));
        }
        let last = outs.pop().unwrap_or_default();
        if self.keep {
            if let Ok(mut slot) = self.saved.lock() {
                *slot = Some(TrunkSaved { acts: outs, argmax: args });
            }
        } else {
            for o in outs {
                pool_give(&F32_POOL, o);
            }
        }
        last
    }

    /// Returns (dx if wanted, gradient of the packed parameters in candle's layouts).
    fn backward(
        &self,
        x: &[f32],
        packed: &[f32],
        res: &[f32],
        grad: &[f32],
        want_dx: bool,
    ) -> Result<(Option<Vec<f32>>, Vec<f32>)> {
        let saved =
            self.saved.lock().map_err(|_| candle_core::Error::Msg("conv_trunk: saved state lock poisoned".into()))?;
        let Some(saved) = saved.as_ref() else {
            bail!("conv_trunk backward: the forward pass kept no state");
        };
        let nl = self.dims.len();
        let n = self.dims[0].n;
        let wms: Vec<Vec<f32>> = (0..nl)
            .map(|l| {
                if l > 0 || want_dx {
                    repack_weight(self.params(packed, l).0, self.dims[l].cin, self.dims[l].cout)
                } else {
                    Vec::new()
                }
            })
            .collect();
        let out_img: Vec<usize> = self.dims.iter().map(|d| d.out_img(TRUNK_OPTS)).collect();
        let in_img: Vec<usize> = self.dims.iter().map(|d| d.hw() * d.cin).collect();
        let (tasks, per) = split_batch(n);
        let mut dx = if want_dx { Some(alloc_f32(n * in_img[0])) } else { None };

        let task = |i0: usize, count: usize, mut dx: Option<&mut [f32]>| -> Vec<f32> {
            let mut acc = alloc_f32(self.plen);
            GRADS.with(|cell| {
                let mut bufs = cell.borrow_mut();
                for l in (0..nl).rev() {
                    let d = self.dims[l];
                    let (o, wl) = (self.offsets[l], 9 * d.cin * d.cout);
                    let (dwm, rest) = acc[o..o + wl + d.cout].split_at_mut(wl);
                    rest.fill(0.0);
                    let r = i0 * out_img[l]..(i0 + count) * out_img[l];
                    let res_l = if l + 1 == nl { &res[r.clone()] } else { &saved.acts[l][r.clone()] };
                    let xin = i0 * in_img[l]..(i0 + count) * in_img[l];
                    let input = if l == 0 { &x[xin] } else { &saved.acts[l - 1][xin] };
                    let arg = Some(&saved.argmax[l][r.clone()]);
                    // gradient of this block's output: from candle for the last block, else the
                    // buffer the block above wrote; this block writes its input gradient into the
                    // other buffer.
                    let [ga, gb] = &mut *bufs;
                    let (gin, gout) = if (nl - 1 - l).is_multiple_of(2) { (&*ga, gb) } else { (&*gb, ga) };
                    let g_l: &[f32] = if l + 1 == nl { &grad[r] } else { &gin[..count * out_img[l]] };
                    let dest: Option<&mut [f32]> = if l > 0 {
                        let need = count * in_img[l];
                        if gout.len() < need {
                            *gout = alloc_f32(need);
                        }
                        Some(&mut gout[..need])
                    } else {
                        dx.as_deref_mut()
                    };
                    block_bwd_chunk(d, TRUNK_OPTS, input, res_l, g_l, arg, count, &wms[l], dwm, true, rest, dest);
                }
            });
            acc
        };
        let parts: Vec<Vec<f32>> = if tasks <= 1 {
            vec![task(0, n, dx.as_deref_mut())]
        } else {
            match dx.as_deref_mut() {
                Some(dx) => dx
                    .par_chunks_mut(per * in_img[0])
                    .enumerate()
                    .map(|(t, chunk)| task(t * per, chunk.len() / in_img[0], Some(chunk)))
                    .collect(),
                None => (0..tasks)
                    .into_par_iter()
                    .map(|t| {
                        let i0 = t * per;
                        task(i0, per.min(n.saturating_sub(i0)), None)
                    })
                    .collect(),
            }
        };
        let mut acc = sum_parts(parts).unwrap_or_else(|| vec![0f32; self.plen]);
        for (l, d) in self.dims.iter().enumerate() {
            let (o, wl) = (self.offsets[l], 9 * d.cin * d.cout);
            let w = unpack_weight(&acc[o..o + wl], d.cin, d.cout);
            acc[o..o + wl].copy_from_slice(&w);
        }
        Ok((dx, acc))
    }
}

thread_local! {
    /// Per-thread ping-pong buffers for the trunk's gradients between blocks.
    static GRADS: RefCell<[Vec<f32>; 2]> = const { RefCell::new([Vec::new(), Vec::new()]) };
}

impl CustomOp2 for TrunkOp {
    fn name(&self) -> &'static str {
        "c2f-conv-trunk"
    }

    fn cpu_fwd(&self, s1: &CpuStorage, l1: &Layout, s2: &CpuStorage, l2: &Layout) -> Result<(CpuStorage, Shape)> {
        let x = cpu_slice(s1, l1, "conv_trunk input")?;
        let packed = cpu_slice(s2, l2, "conv_trunk parameters")?;
        let d0 = self.dims[0];
        if x.len() != d0.n * d0.hw() * d0.cin || packed.len() != self.plen {
            bail!("conv_trunk: storage sizes do not match the shapes seen at construction");
        }
        let out = self.forward(x, packed);
        Ok((CpuStorage::F32(out), Shape::from(self.out_shape())))
    }

    fn bwd(
        &self,
        arg1: &Tensor,
        arg2: &Tensor,
        res: &Tensor,
        grad_res: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>)> {
        let want_dx = arg1.track_op();
        let grad_res = grad_res.contiguous()?;
        let (dx, dp) = with_cpu_data(arg1, |x| {
            with_cpu_data(arg2, |p| {
                with_cpu_data(res, |r| with_cpu_data(&grad_res, |g| self.backward(x, p, r, g, want_dx)))
            })
        })?;
        let dev = arg1.device();
        let dx = match dx {
            Some(v) => Some(Tensor::from_vec(v, arg1.shape(), dev)?),
            None => None,
        };
        Ok((dx, Some(Tensor::from_vec(dp, arg2.shape(), dev)?)))
    }
}

// ---------------------------------------------------------------------------------------------
// Fused fully connected layer

/// Fully connected layer `y = x · wᵀ + b`, optionally fused with ReLU, with a direct-gemm
/// backward (contiguous gradients; candle's `Linear` returns the weight gradient transposed,
/// which candle then adds element by element through a strided path).
///
/// `x`: `[m, k]`; `weight`: `[n, k]` (candle_nn's layout); `bias`: `[n]`. Returns `[m, n]`.
/// `grad`: build the autograd graph or not.
pub fn linear(x: &Tensor, weight: &Tensor, bias: &Tensor, relu: bool, grad: bool) -> Result<Tensor> {
    let (m, k) = x.dims2()?;
    let (n, wk) = weight.dims2()?;
    if wk != k || bias.dims1()? != n {
        bail!("linear: weight {:?} / bias {:?} do not fit input {:?}", weight.dims(), bias.dims(), x.dims());
    }
    for (t, name) in [(x, "input"), (weight, "weight"), (bias, "bias")] {
        if t.dtype() != DType::F32 {
            bail!("linear: {name} must be f32, is {:?}", t.dtype());
        }
    }
    let op = LinearOp { m, n, k, relu };
    let (x, w, b) = (x.contiguous()?, weight.contiguous()?, bias.contiguous()?);
    if grad {
        x.apply_op3(&w, &b, op)
    } else {
        x.apply_op3_no_bwd(&w, &b, &op)
    }
}

struct LinearOp {
    m: usize,
    n: usize,
    k: usize,
    relu: bool,
}

/// Parallel gemm only where the product is large enough to pay for waking the pool.
fn gemm_par_for(m: usize, n: usize, k: usize) -> gemm::Parallelism {
    let threads = rayon::current_num_threads();
    if threads > 1 && m * n * k >= 1 << 21 {
        gemm::Parallelism::Rayon(threads)
    } else {
        gemm::Parallelism::None
    }
}

impl CustomOp3 for LinearOp {
    fn name(&self) -> &'static str {
        "c2f-linear"
    }

    fn cpu_fwd(
        &self,
        s1: &CpuStorage,
        l1: &Layout,
        s2: &CpuStorage,
        l2: &Layout,
        s3: &CpuStorage,
        l3: &Layout,
    ) -> Result<(CpuStorage, Shape)> {
        let x = cpu_slice(s1, l1, "linear input")?;
        let w = cpu_slice(s2, l2, "linear weight")?;
        let b = cpu_slice(s3, l3, "linear bias")?;
        let (m, n, k) = (self.m, self.n, self.k);
        if x.len() != m * k || w.len() != n * k || b.len() != n {
            bail!("linear: storage sizes do not match the shapes seen at construction");
        }
        let mut y = alloc_f32(m * n);
        // y[m, n] = x[m, k] · wᵀ, wᵀ(kk, j) = w[j*k + kk]
        sgemm_par(m, n, k, &mut y, n, false, x, k, 1, w, 1, k, gemm_par_for(m, n, k));
        for row in y.chunks_exact_mut(n.max(1)) {
            for (v, bb) in row.iter_mut().zip(b) {
                let s = *v + *bb;
                *v = if self.relu { relu0(s) } else { s };
            }
        }
        Ok((CpuStorage::F32(y), Shape::from((m, n))))
    }

    fn bwd(
        &self,
        arg1: &Tensor,
        arg2: &Tensor,
        arg3: &Tensor,
        res: &Tensor,
        grad_res: &Tensor,
    ) -> Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let (m, n, k) = (self.m, self.n, self.k);
        let want_dx = arg1.track_op();
        let grad_res = grad_res.contiguous()?;
        let (dx, dw, db) = with_cpu_data(&grad_res, |g| {
            with_cpu_data(res, |r| {
                let masked;
                let dz: &[f32] = if self.relu {
                    masked = g.iter().zip(r).map(|(&gv, &rv)| if rv > 0.0 { gv } else { 0.0 }).collect::<Vec<f32>>();
                    &masked
                } else {
                    g
                };
                let mut db = vec![0f32; n];
                for row in dz.chunks_exact(n.max(1)) {
                    for (a, v) in db.iter_mut().zip(row) {
                        *a += *v;
                    }
                }
                // dw[n, k] = dzᵀ · x
                let mut dw = alloc_f32(n * k);
                with_cpu_data(arg1, |x| {
                    sgemm_par(n, k, m, &mut dw, k, false, dz, 1, n, x, k, 1, gemm_par_for(n, k, m));
                    Ok(())
                })?;
                // dx[m, k] = dz · w
                let dx = if want_dx {
                    let mut dx = alloc_f32(m * k);
                    with_cpu_data(arg2, |w| {
                        sgemm_par(m, k, n, &mut dx, k, false, dz, n, 1, w, k, 1, gemm_par_for(m, k, n));
                        Ok(())
                    })?;
                    Some(dx)
                } else {
                    None
                };
                Ok((dx, dw, db))
            })
        })?;
        let dev = arg1.device();
        let dx = match dx {
            Some(v) => Some(Tensor::from_vec(v, arg1.shape(), dev)?),
            None => None,
        };
        Ok((dx, Some(Tensor::from_vec(dw, arg2.shape(), dev)?), Some(Tensor::from_vec(db, arg3.shape(), dev)?)))
    }
}

// ---------------------------------------------------------------------------------------------
// Stand-alone max-pool

struct PoolOp {
    argmax: Mutex<Option<Vec<u8>>>,
}

impl CustomOp1 for PoolOp {
    fn name(&self) -> &'static str {
        "c2f-maxpool2x2"
    }

    fn cpu_fwd(&self, s: &CpuStorage, l: &Layout) -> Result<(CpuStorage, Shape)> {
        let x = cpu_slice(s, l, "max_pool2x2")?;
        let (n, h, w, c) = l.shape().dims4()?;
        let out_img = (h / 2) * (w / 2) * c;
        let mut out = alloc_f32(n * out_img);
        let mut arg = vec![0u8; n * out_img];
        let zero = vec![0f32; c];
        let in_img = h * w * c;
        par_images(n, &mut out, out_img, Some(&mut arg), out_img, |i0, o, a| {
            let count = o.len() / out_img;
            bias_act_pool(&x[i0 * in_img..(i0 + count) * in_img], count, h, w, c, &zero, false, o, a);
        });
        if let Ok(mut slot) = self.argmax.lock() {
            *slot = Some(arg);
        }
        Ok((CpuStorage::F32(out), Shape::from((n, h / 2, w / 2, c))))
    }

    fn bwd(&self, arg: &Tensor, res: &Tensor, grad_res: &Tensor) -> Result<Option<Tensor>> {
        let (n, h, w, c) = arg.dims4()?;
        let grad_res = grad_res.contiguous()?;
        let saved =
            self.argmax.lock().map_err(|_| candle_core::Error::Msg("max_pool2x2: argmax lock poisoned".into()))?;
        let Some(am) = saved.as_deref() else {
            bail!("max_pool2x2 backward: the forward pass kept no argmax");
        };
        let mut dx = alloc_f32(n * h * w * c);
        with_cpu_data(res, |r| {
            with_cpu_data(&grad_res, |g| {
                let mut db = vec![0f32; c];
                unpool_grad(g, r, am, n, h, w, c, false, &mut dx, &mut db);
                Ok(())
            })
        })?;
        Ok(Some(Tensor::from_vec(dx, arg.shape(), arg.device())?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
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
