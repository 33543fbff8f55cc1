//! The network's whole conv stack (L fused blocks) as **one** candle op: one parallel region
//! per pass over fixed chunks of the batch, activations in recycled buffers, gradients between
//! blocks in per-thread buffers, no candle tensors or gradient accumulation in between.

use std::cell::RefCell;
use std::sync::Mutex;

use candle_core::{bail, CpuStorage, CustomOp2, DType, Layout, Result, Shape, Tensor};
use rayon::prelude::*;

use super::block::{block_bwd_chunk, block_fwd_chunk, repack_weight, sum_parts, unpack_weight, BlockOptions, Dims};
use super::{cpu_slice, with_cpu_data};
use crate::learn::kernels::batch_chunks;
use crate::learn::kernels::buffers::{alloc_f32, pool_give, pool_take, F32_POOL, U8_POOL};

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
        let (tasks, per) = batch_chunks(n);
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
        let (tasks, per) = batch_chunks(n);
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
