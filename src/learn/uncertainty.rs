//! The three uncertainty sources of the paper (§III-D) for one prediction of f:
//! - *Prior*: f's validation RMS error per dimension, a constant σ ([`super::train::ValErrors`]);
//! - *Dropout*: MC dropout, K stochastic passes (default 50), σ = their spread per dimension
//!   (yaw as a circular spread), masks from our seeded RNG;
//! - *Predicted*: a small network ([`PredictedNet`]) trained on the validation split that maps a
//!   predicted pose to its expected absolute error per dimension, clipped below at 1 mm, 1 mm and
//!   1° (the author's code: 0.0175 rad).

use std::path::Path;

use candle_core::{DType, Device, Tensor, Var};
use candle_nn::{Optimizer, VarMap};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::conv::linear;
use crate::error::Result;

/// Settings of the *Predicted* uncertainty network.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PredictedConfig {
    /// Hidden layer widths (two layers, ReLU).
    pub hidden: usize,
    /// Full-batch training epochs.
    pub epochs: usize,
    /// Adam learning rate.
    pub lr: f64,
    /// Lower clip of the predicted σ: x and y in m, yaw in rad (the author: 1 mm, 1 mm, 0.0175).
    pub floor: [f64; 3],
}

impl Default for PredictedConfig {
    fn default() -> Self {
        PredictedConfig { hidden: 32, epochs: 300, lr: 3e-3, floor: [0.001, 0.001, 0.0175] }
    }
}

/// Input/output scales: positions in 10 cm / 1 cm units, angles in radians / 0.05 rad.
const IN_POS: f64 = 0.1;
const OUT_SCALE: [f64; 3] = [0.01, 0.01, 0.05];

/// The small MLP (4 → h → h → 3, softplus output) from predicted pose (x, y, sin θ, cos θ) to
/// expected absolute error (x, y, θ).
pub struct PredictedNet {
    varmap: VarMap,
    vars: Vec<Var>,
    cfg: PredictedConfig,
}

fn features(p: &[[f64; 3]]) -> Result<Tensor> {
    let v: Vec<f32> = p
        .iter()
        .flat_map(|q| [(q[0] / IN_POS) as f32, (q[1] / IN_POS) as f32, q[2].sin() as f32, q[2].cos() as f32])
        .collect();
    Ok(Tensor::from_vec(v, (p.len(), 4), &Device::Cpu)?)
}

impl PredictedNet {
    fn new(cfg: &PredictedConfig, seed: u64) -> Result<Self> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let varmap = VarMap::new();
        let mut vars = Vec::new();
        let h = cfg.hidden.max(1);
        for (i, (fin, fout)) in [(4, h), (h, h), (h, 3)].into_iter().enumerate() {
            let a = (6.0 / fin as f32).sqrt() * if i == 2 { 0.3 } else { 1.0 };
            let w: Vec<f32> = (0..fin * fout).map(|_| rng.gen_range(-a..a)).collect();
            let wv = Var::from_tensor(&Tensor::from_vec(w, (fout, fin), &Device::Cpu)?)?;
            let bv = Var::from_tensor(&Tensor::zeros(fout, DType::F32, &Device::Cpu)?)?;
            if let Ok(mut d) = varmap.data().lock() {
                d.insert(format!("p{i}.weight"), wv.clone());
                d.insert(format!("p{i}.bias"), bv.clone());
            }
            vars.push(wv);
            vars.push(bv);
        }
        Ok(PredictedNet { varmap, vars, cfg: cfg.clone() })
    }

    /// The MLP's output; `grad`: build the autograd graph (training). The layers are the fused
    /// [`linear`] op, whose gemm gives the same bits on any thread count and CPU.
    fn forward(&self, x: &Tensor, grad: bool) -> Result<Tensor> {
        let mut h = x.clone();
        for i in 0..3 {
            h = linear(&h, self.vars[2 * i].as_tensor(), self.vars[2 * i + 1].as_tensor(), i < 2, grad)?;
        }
        // softplus keeps the error positive.
        Ok((h.exp()? + 1.0)?.log()?)
    }

    /// Trains on (predicted pose, absolute error) pairs, full batch, seeded.
    pub fn train(pred: &[[f64; 3]], abs_err: &[[f64; 3]], cfg: &PredictedConfig, seed: u64) -> Result<Self> {
        let net = Self::new(cfg, seed)?;
        if pred.is_empty() {
            return Ok(net);
        }
        let x = features(pred)?;
        let y: Vec<f32> = abs_err.iter().flat_map(|e| [0, 1, 2].map(|d| (e[d] / OUT_SCALE[d]) as f32)).collect();
        let y = Tensor::from_vec(y, (abs_err.len(), 3), &Device::Cpu)?;
        let params = candle_nn::ParamsAdamW { lr: cfg.lr, weight_decay: 0.0, ..Default::default() };
        let mut opt = candle_nn::AdamW::new(net.vars.clone(), params)?;
        for _ in 0..cfg.epochs {
            let loss = (net.forward(&x, true)? - &y)?.sqr()?.mean_all()?;
            opt.backward_step(&loss)?;
        }
        Ok(net)
    }

    /// Expected absolute error (σ) per dimension for each predicted pose, floored.
    pub fn sigma(&self, pred: &[[f64; 3]]) -> Result<Vec<[f64; 3]>> {
        if pred.is_empty() {
            return Ok(vec![]);
        }
        let out = self.forward(&features(pred)?, false)?.to_vec2::<f32>()?;
        Ok(out.iter().map(|r| [0, 1, 2].map(|d| (r[d] as f64 * OUT_SCALE[d]).max(self.cfg.floor[d]))).collect())
    }

    /// Writes the weights as safetensors.
    pub fn save(&self, path: &Path) -> Result<()> {
        Ok(self.varmap.save(path)?)
    }

    /// Reads weights written by [`PredictedNet::save`].
    pub fn load(path: &Path, cfg: &PredictedConfig) -> Result<Self> {
        let mut net = Self::new(cfg, 0)?;
        net.varmap.load(path)?;
        Ok(net)
    }
}

/// σ per dimension of MC-dropout samples (x, y, yaw) of one image: standard deviations of x and
/// y, and the circular spread of yaw, sqrt(−2 ln R) with R the mean resultant length.
pub fn dropout_sigma(samples: &[[f64; 3]]) -> [f64; 3] {
    let n = samples.len().max(1) as f64;
    let mx = samples.iter().map(|s| s[0]).sum::<f64>() / n;
    let my = samples.iter().map(|s| s[1]).sum::<f64>() / n;
    let sx = (samples.iter().map(|s| (s[0] - mx).powi(2)).sum::<f64>() / n).sqrt();
    let sy = (samples.iter().map(|s| (s[1] - my).powi(2)).sum::<f64>() / n).sqrt();
    let c = samples.iter().map(|s| s[2].cos()).sum::<f64>() / n;
    let s = samples.iter().map(|s| s[2].sin()).sum::<f64>() / n;
    let r = (c * c + s * s).sqrt().clamp(1e-12, 1.0);
    [sx, sy, (-2.0 * r.ln()).sqrt()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dropout_sigma_matches_hand_values() {
        // x: 1, 3 → mean 2, std 1; y constant → 0; yaw ±0.1 → R = cos 0.1, σ = sqrt(−2 ln cos 0.1) ≈ 0.1.
        let s = dropout_sigma(&[[1.0, 5.0, 0.1], [3.0, 5.0, -0.1]]);
        assert!((s[0] - 1.0).abs() < 1e-12 && s[1].abs() < 1e-12);
        assert!((s[2] - (-2.0 * 0.1f64.cos().ln()).sqrt()).abs() < 1e-12 && (s[2] - 0.1).abs() < 1e-3);
        // Wrap-around: 179° and −179° are 2° apart, not 358°.
        let a = 179f64.to_radians();
        let s = dropout_sigma(&[[0.0, 0.0, a], [0.0, 0.0, -a]]);
        assert!(s[2] < 2f64.to_radians());
    }

    #[test]
    fn predicted_net_learns_an_error_that_grows_with_x() {
        let pred: Vec<[f64; 3]> = (0..200).map(|i| [(i as f64 / 200.0 - 0.5) * 0.2, 0.0, 0.0]).collect();
        let err: Vec<[f64; 3]> = pred.iter().map(|p| [0.002 + 0.1 * p[0].abs(), 0.003, 0.05]).collect();
        let net = PredictedNet::train(&pred, &err, &PredictedConfig::default(), 1).unwrap();
        let s = net.sigma(&[[0.0, 0.0, 0.0], [0.09, 0.0, 0.0]]).unwrap();
        assert!(s[1][0] > s[0][0] * 2.0, "{s:?}");
        assert!((s[0][1] - 0.003).abs() < 0.0015, "{s:?}");
        // Floors hold.
        assert!(s.iter().all(|r| r[0] >= 0.001 && r[2] >= 0.0175));
    }
}
