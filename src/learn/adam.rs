//! Adam (no weight decay) for the CNNs f and g: one fused, in-place pass per parameter tensor,
//! the same update as `candle_nn::AdamW` with `weight_decay = 0`. Element-wise IEEE operations
//! only (no fused multiply-add contraction), so every vector level gives the same bits.

use std::cell::RefCell;

use candle_core::backprop::GradStore;
use candle_core::{bail, CpuStorage, InplaceOp2, Layout, Result, Var};
use serde::{Deserialize, Serialize};

use super::kernels::simd::multiversioned;

/// Adam hyper-parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AdamConfig {
    /// Learning rate.
    pub lr: f64,
    /// Exponential decay of the first moment.
    pub beta1: f64,
    /// Exponential decay of the second moment.
    pub beta2: f64,
    /// Added to the root of the second moment.
    pub eps: f64,
}

impl Default for AdamConfig {
    fn default() -> Self {
        Self { lr: 1e-3, beta1: 0.9, beta2: 0.999, eps: 1e-8 }
    }
}

/// Adam (no weight decay), one fused pass per parameter tensor; same update as
/// `candle_nn::AdamW` with `weight_decay = 0`.
pub struct Adam {
    cfg: AdamConfig,
    vars: Vec<Var>,
    m: Vec<Vec<f32>>,
    v: Vec<Vec<f32>>,
    t: i32,
}

/// `m ← β1·m + (1−β1)·g`, `v ← β2·v + (1−β2)·g²`, `θ ← θ − step·m / (√v·c2 + ε)`, with
/// `hp = [β1, β2, step, c2, ε]`.
#[inline(always)]
fn adam_update_impl(th: &mut [f32], g: &[f32], m: &mut [f32], v: &mut [f32], hp: [f32; 5]) {
    let [b1, b2, step, c2, eps] = hp;
    for (((ti, &gi), mi), vi) in th.iter_mut().zip(g).zip(m.iter_mut()).zip(v.iter_mut()) {
        *mi = b1 * *mi + (1.0 - b1) * gi;
        *vi = b2 * *vi + (1.0 - b2) * gi * gi;
        *ti -= step * *mi / (vi.sqrt() * c2 + eps);
    }
}

multiversioned!(
    /// See [`adam_update_impl`].
    fn adam_update = adam_update_impl(th: &mut [f32], g: &[f32], m: &mut [f32], v: &mut [f32], hp: [f32; 5])
);

/// The fused in-place Adam update of one parameter tensor (θ is the op's destination).
struct AdamUpdate<'a> {
    m: RefCell<&'a mut [f32]>,
    v: RefCell<&'a mut [f32]>,
    b1: f32,
    b2: f32,
    step: f32,
    inv_sqrt_bc2: f32,
    eps: f32,
}

impl InplaceOp2 for AdamUpdate<'_> {
    fn name(&self) -> &'static str {
        "c2f-adam"
    }

    fn cpu_fwd(&self, th: &mut CpuStorage, lt: &Layout, g: &CpuStorage, lg: &Layout) -> Result<()> {
        let (Some((t0, t1)), Some((g0, g1))) = (lt.contiguous_offsets(), lg.contiguous_offsets()) else {
            bail!("Adam: parameter or gradient is not contiguous");
        };
        let th = match th {
            CpuStorage::F32(data) => &mut data[t0..t1],
            _ => bail!("Adam: parameters must be f32"),
        };
        let g = &g.as_slice::<f32>()?[g0..g1];
        let mut m = self.m.borrow_mut();
        let mut v = self.v.borrow_mut();
        if g.len() != th.len() || m.len() != th.len() || v.len() != th.len() {
            bail!("Adam: gradient / moment sizes do not match the parameter");
        }
        let hp = [self.b1, self.b2, self.step, self.inv_sqrt_bc2, self.eps];
        adam_update(th, g, &mut m, &mut v, hp);
        Ok(())
    }
}

impl Adam {
    /// Optimises `vars` (f32 CPU tensors).
    pub fn new(vars: Vec<Var>, cfg: AdamConfig) -> Self {
        let m = vars.iter().map(|v| vec![0f32; v.elem_count()]).collect();
        let v = vars.iter().map(|v| vec![0f32; v.elem_count()]).collect();
        Self { cfg, vars, m, v, t: 0 }
    }

    /// The hyper-parameters.
    pub fn config(&self) -> &AdamConfig {
        &self.cfg
    }

    /// Sets the learning rate.
    pub fn set_lr(&mut self, lr: f64) {
        self.cfg.lr = lr;
    }

    /// One update from the gradients of a backward pass.
    pub fn step(&mut self, grads: &GradStore) -> Result<()> {
        self.t += 1;
        let c = self.cfg;
        let (b1, b2) = (c.beta1 as f32, c.beta2 as f32);
        let bc1 = 1.0 - c.beta1.powi(self.t);
        let bc2 = 1.0 - c.beta2.powi(self.t);
        // θ -= lr·m̂/(√v̂ + ε), m̂ = m/bc1, v̂ = v/bc2
        let step = (c.lr / bc1) as f32;
        let inv_sqrt_bc2 = (1.0 / bc2.sqrt()) as f32;
        let eps = c.eps as f32;
        for ((var, m), v) in self.vars.iter().zip(self.m.iter_mut()).zip(self.v.iter_mut()) {
            let Some(g) = grads.get(var.as_tensor()) else {
                continue;
            };
            let op = AdamUpdate {
                m: RefCell::new(m.as_mut_slice()),
                v: RefCell::new(v.as_mut_slice()),
                b1,
                b2,
                step,
                inv_sqrt_bc2,
                eps,
            };
            var.as_tensor().inplace_op2(&g.contiguous()?, &op)?;
        }
        Ok(())
    }
}
