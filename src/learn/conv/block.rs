//! One fused convolution block as a candle op: `maxpool2x2(relu(conv3x3(x, w) + b))` (ReLU and
//! pooling switchable), NHWC, with its exact backward pass; and the per-chunk forward and
//! backward passes that [`super::trunk`] chains.

use std::sync::Mutex;

use candle_core::{bail, CpuStorage, CustomOp3, DType, Layout, Result, Shape, Tensor};
use rayon::prelude::*;

use super::{cpu_slice, with_cpu_data};
use crate::learn::kernels::batch_chunks;
use crate::learn::kernels::buffers::{alloc_f32, with_scratch};
use crate::learn::kernels::gemm::sgemm;
use crate::learn::kernels::im2col::{col2im, im2col};
use crate::learn::kernels::pool::{bias_act_pool, relu0, unpool_grad};

/// Aim for at least this many im2col rows per gemm call (small layers group several images).
pub(super) const ROWS_PER_GEMM: usize = 1024;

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

// ---------------------------------------------------------------------------------------------
// The fused conv block op

/// Shapes of one conv block.
#[derive(Debug, Clone, Copy)]
pub(super) struct Dims {
    pub(super) n: usize,
    pub(super) h: usize,
    pub(super) w: usize,
    pub(super) cin: usize,
    pub(super) cout: usize,
}

impl Dims {
    pub(super) fn k(&self) -> usize {
        9 * self.cin
    }
    pub(super) fn hw(&self) -> usize {
        self.h * self.w
    }
    /// Floats of one image's output.
    pub(super) fn out_img(&self, opts: BlockOptions) -> usize {
        if opts.pool {
            (self.h / 2) * (self.w / 2) * self.cout
        } else {
            self.hw() * self.cout
        }
    }
    /// Images per gemm call.
    pub(super) fn group(&self) -> usize {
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
pub(super) fn repack_weight(wt: &[f32], cin: usize, cout: usize) -> Vec<f32> {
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
pub(super) fn unpack_weight(wm: &[f32], cin: usize, cout: usize) -> Vec<f32> {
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
pub(super) fn par_images<F>(n: usize, out: &mut [f32], out_img: usize, arg: Option<&mut [u8]>, arg_img: usize, f: F)
where
    F: Fn(usize, &mut [f32], Option<&mut [u8]>) + Sync,
{
    let (tasks, per) = batch_chunks(n);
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
pub(super) fn block_fwd_chunk(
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
pub(super) fn block_bwd_chunk(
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

/// Sums per-chunk gradient buffers into the first one, in chunk order (so the sum does not
/// depend on how the chunks were dealt to threads).
pub(super) fn sum_parts(parts: Vec<Vec<f32>>) -> Option<Vec<f32>> {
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
        let (tasks, per) = batch_chunks(d.n);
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
