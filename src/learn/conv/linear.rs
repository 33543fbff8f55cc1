//! A fully connected layer `y = x · wᵀ + b`, optionally fused with ReLU, as a candle op with a
//! direct-gemm backward (contiguous gradients; candle's `Linear` returns the weight gradient
//! transposed, which candle then adds element by element through a strided path).

use candle_core::{bail, CpuStorage, CustomOp3, DType, Layout, Result, Shape, Tensor};

use super::{cpu_slice, with_cpu_data};
use crate::learn::kernels::buffers::alloc_f32;
use crate::learn::kernels::gemm::sgemm_par;
use crate::learn::kernels::pool::relu0;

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

/// Parallel gemm only where the product is large enough to pay for waking the pool (the bits
/// are the same either way).
fn gemm_par_for(m: usize, n: usize, k: usize) -> bool {
    m * n * k >= 1 << 21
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
