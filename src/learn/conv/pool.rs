//! A stand-alone 2×2 max-pool (stride 2, NHWC) as a candle op with an argmax backward.

use std::sync::Mutex;

use candle_core::{bail, CpuStorage, CustomOp1, Layout, Result, Shape, Tensor};

use super::block::par_images;
use super::{cpu_slice, with_cpu_data};
use crate::learn::kernels::buffers::alloc_f32;
use crate::learn::kernels::pool::{bias_act_pool, unpool_grad};

/// 2×2 max-pool, stride 2, on NHWC `[n, h, w, c]` f32 (h, w even), with an argmax backward.
pub fn max_pool2x2(x: &Tensor) -> Result<Tensor> {
    let (_, h, w, _) = x.dims4()?;
    if h % 2 != 0 || w % 2 != 0 {
        bail!("max_pool2x2: spatial size {h}×{w} is not even");
    }
    x.contiguous()?.apply_op1(PoolOp { argmax: Mutex::new(None) })
}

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
