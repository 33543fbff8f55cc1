//! The paper-shaped CNN that regresses (x, y, sin θ, cos θ) of the bottleneck from a 64×64 image.
//!
//! Shape (Johns, ICRA 2021, with the author's code for the details the paper leaves open):
//! a 64×64×3 image in [0, 1] → 4 × [conv 3×3 pad 1 → ReLU → max-pool 2×2] → flatten
//! (`c4 × 4 × 4` features, in h, w, c order) → optionally append the end-effector height →
//! 3 × [fully connected → ReLU → dropout] → a linear layer to the 4 outputs.
//!
//! - Images are NHWC f32 tensors `[n, 64, 64, 3]` (RGB interleaved, top row first), the layout
//!   the fast im2col convolution of [`super::conv`] wants; [`images_to_tensor`] builds one from
//!   RGB bytes, with optional per-channel colour jitter.
//! - Outputs: the network's raw outputs are `(x / pos_scale, y / pos_scale, sin θ, cos θ)`, so
//!   every output is O(1); [`Net::predict`] and [`Net::predict_mc`] return metres for x and y.
//! - Loss (PoseNet-style fixed balance, see [`NetConfig`]):
//!   `w_translation · mean(((x−x̂)/s)² + ((y−ŷ)/s)²) + w_rotation · mean((sin−ŝ)² + (cos−ĉ)²)`,
//!   with `s = pos_scale` = 0.1 m: a 1 cm position error costs as much as a 0.1 sin/cos error
//!   (≈ 5.7°), so both terms are comparable with the default weights 1 and 1.
//! - Dropout masks come from a caller-owned seeded `ChaCha8Rng`, never from candle's device RNG,
//!   so training and MC dropout are deterministic for a given seed. Weight initialisation is
//!   seeded too.
//! - Two interchangeable implementations ([`ConvImpl`]) on the same `VarMap`: `Fast` runs the
//!   whole conv stack as one fused im2col + gemm op ([`super::conv::conv_trunk`]) and the FC
//!   layers as fused linear + ReLU ops ([`super::conv::linear`]); `Stock` runs
//!   `candle_nn::Conv2d` + ReLU + `max_pool2d` and `candle_nn::Linear` (the baseline).
//!   Caveat: candle 0.11.1's `max_pool2d` backward divides the gradient by 4, so `Stock` gives
//!   conv-layer gradients scaled by 4^-(number of pools after the layer); Adam is invariant to
//!   such per-tensor scales (up to its ε), and `Fast` returns the true gradient.
//! - Training uses Adam ([`super::adam::Adam`], fused per parameter tensor, no weight decay).

use std::path::Path;

use candle_core::{bail, DType, Device, Module, Result, Tensor, Var};
use candle_nn::{Conv2d, Conv2dConfig, Linear, VarMap};
use rand::Rng;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

pub use super::adam::{Adam, AdamConfig};
use super::conv::{conv_trunk, linear};
use crate::sim::camera::Channels;

/// Side of the square input image, in pixels.
pub const IMAGE_SIZE: usize = 64;
/// Bytes of one RGB input image (`64 × 64 × 3`, row-major, top row first, RGB interleaved).
pub const IMAGE_BYTES: usize = IMAGE_SIZE * IMAGE_SIZE * 3;

/// Bytes of one input image with `channels` bytes per pixel.
pub fn image_bytes(channels: Channels) -> usize {
    IMAGE_SIZE * IMAGE_SIZE * channels.count()
}
/// Network outputs: x, y (metres after scaling), sin θ, cos θ.
pub const OUTPUTS: usize = 4;

/// Network shape and loss balance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NetConfig {
    /// Input image: `rgb` (the paper's) or `rgbd` (the wrist camera's depth as a fourth channel;
    /// collection and the approach then render depth too).
    pub input: Channels,
    /// Output channels of the four conv 3×3 layers (each followed by ReLU and a 2×2 max-pool);
    /// "base" 16/32/32/64 (default), "wide" 32/64/64/128.
    pub channels: [usize; 4],
    /// Widths of the three hidden fully connected layers (ReLU + dropout after each).
    pub hidden: [usize; 3],
    /// Dropout probability after each hidden fully connected layer.
    pub dropout: f32,
    /// Append the end-effector height (metres, one scalar per image) to the conv features.
    pub height_input: bool,
    /// Position scale s in metres: the network predicts x/s and y/s (0.1 m makes them O(1)).
    pub pos_scale: f32,
    /// Loss weight of the translation term, on errors in units of `pos_scale`.
    pub w_translation: f32,
    /// Loss weight of the rotation term, on sin θ / cos θ errors.
    pub w_rotation: f32,
}

impl Default for NetConfig {
    fn default() -> Self {
        Self {
            input: Channels::Rgb,
            channels: [16, 32, 32, 64],
            hidden: [256, 128, 64],
            dropout: 0.2,
            height_input: true,
            pos_scale: 0.1,
            w_translation: 1.0,
            w_rotation: 1.0,
        }
    }
}

impl NetConfig {
    /// The "wide" variant: channels 32/64/64/128, everything else default.
    pub fn wide() -> Self {
        Self { channels: [32, 64, 64, 128], ..Self::default() }
    }

    /// Length of the feature vector entering the first fully connected layer.
    pub fn feature_len(&self) -> usize {
        let side = IMAGE_SIZE >> 4;
        self.channels[3] * side * side + usize::from(self.height_input)
    }
}

/// Which convolution implementation [`Net`] runs; both use the same parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ConvImpl {
    /// The fused custom ops of [`super::conv`] (conv trunk in NHWC, linear + ReLU).
    #[default]
    Fast,
    /// Stock `candle_nn::Conv2d` + ReLU + `Tensor::max_pool2d` (NCHW inside), `candle_nn::Linear`.
    Stock,
}

/// The CNN f (or g). Parameters live in a `VarMap` with names `conv{i}.weight`
/// (`[c_out, c_in, 3, 3]`), `conv{i}.bias`, `fc{i}.weight` (`[out, in]`), `fc{i}.bias`.
pub struct Net {
    cfg: NetConfig,
    conv_impl: ConvImpl,
    varmap: VarMap,
    /// (name, var) in a fixed order: conv0..3 weight, bias, then fc0..3 weight, bias.
    vars: Vec<(String, Var)>,
    convs: Vec<(Tensor, Tensor)>,
    fcs: Vec<(Tensor, Tensor)>,
    device: Device,
}

/// He-uniform initial values: U(−a, a), a = gain·sqrt(3 / fan_in).
fn uniform_init(rng: &mut ChaCha8Rng, len: usize, fan_in: usize, gain: f32) -> Vec<f32> {
    let a = gain * (3.0 / fan_in as f32).sqrt();
    (0..len).map(|_| rng.gen_range(-a..a)).collect()
}

impl Net {
    /// Builds the network with seeded initial weights (He-uniform for ReLU layers, LeCun-uniform
    /// for the output layer, zero biases).
    pub fn new(cfg: NetConfig, conv_impl: ConvImpl, seed: u64) -> Result<Self> {
        if !(0.0..1.0).contains(&cfg.dropout) {
            bail!("NetConfig.dropout must be in [0, 1), is {}", cfg.dropout);
        }
        if cfg.pos_scale <= 0.0 {
            bail!("NetConfig.pos_scale must be positive, is {}", cfg.pos_scale);
        }
        let device = Device::Cpu;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let varmap = VarMap::new();
        let mut vars = Vec::new();
        let mut add = |name: String, data: Vec<f32>, shape: &[usize]| -> Result<Tensor> {
            let var = Var::from_tensor(&Tensor::from_vec(data, shape, &device)?)?;
            let t = var.as_tensor().clone();
            varmap
                .data()
                .lock()
                .map_err(|_| candle_core::Error::Msg("VarMap lock poisoned".into()))?
                .insert(name.clone(), var.clone());
            vars.push((name, var));
            Ok(t)
        };
        let mut convs = Vec::new();
        let mut cin = cfg.input.count();
        for (i, &cout) in cfg.channels.iter().enumerate() {
            let fan_in = cin * 9;
            let w = uniform_init(&mut rng, cout * fan_in, fan_in, 2f32.sqrt());
            let w = add(format!("conv{i}.weight"), w, &[cout, cin, 3, 3])?;
            let b = add(format!("conv{i}.bias"), vec![0.0; cout], &[cout])?;
            convs.push((w, b));
            cin = cout;
        }
        let mut fcs = Vec::new();
        let mut fin = cfg.feature_len();
        let outs = [cfg.hidden[0], cfg.hidden[1], cfg.hidden[2], OUTPUTS];
        for (i, &fout) in outs.iter().enumerate() {
            let gain = if i + 1 == outs.len() { 1.0 } else { 2f32.sqrt() };
            let w = uniform_init(&mut rng, fout * fin, fin, gain);
            let w = add(format!("fc{i}.weight"), w, &[fout, fin])?;
            let b = add(format!("fc{i}.bias"), vec![0.0; fout], &[fout])?;
            fcs.push((w, b));
            fin = fout;
        }
        Ok(Self { cfg, conv_impl, varmap, vars, convs, fcs, device })
    }

    /// The network's configuration.
    pub fn config(&self) -> &NetConfig {
        &self.cfg
    }

    /// The convolution implementation in use.
    pub fn conv_impl(&self) -> ConvImpl {
        self.conv_impl
    }

    /// Switches the convolution implementation (parameters are shared).
    pub fn set_conv_impl(&mut self, conv_impl: ConvImpl) {
        self.conv_impl = conv_impl;
    }

    /// The parameters, e.g. for a candle optimizer.
    pub fn varmap(&self) -> &VarMap {
        &self.varmap
    }

    /// The parameters in a fixed order (conv0..3 weight, bias; fc0..3 weight, bias).
    pub fn vars(&self) -> &[(String, Var)] {
        &self.vars
    }

    /// Writes the parameters as safetensors.
    pub fn save<P: AsRef<Path>>(&self, path: P) -> Result<()> {
        self.varmap.save(path)
    }

    /// Reads parameters saved by [`Net::save`] of a network with the same configuration.
    pub fn load<P: AsRef<Path>>(&mut self, path: P) -> Result<()> {
        self.varmap.load(path)
    }

    /// Number of scalar parameters.
    pub fn param_count(&self) -> usize {
        self.vars.iter().map(|(_, v)| v.elem_count()).sum()
    }

    /// Conv features `[n, feature_len]` (h, w, c order, then the height if configured).
    /// `grad`: build the autograd graph (training) or not (inference).
    pub fn features(&self, images: &Tensor, heights: Option<&Tensor>, grad: bool) -> Result<Tensor> {
        let (n, h, w, c) = images.dims4()?;
        let cin = self.cfg.input.count();
        if h != IMAGE_SIZE || w != IMAGE_SIZE || c != cin {
            bail!("Net: images must be [n, {IMAGE_SIZE}, {IMAGE_SIZE}, {cin}] (NHWC), got {:?}", images.dims());
        }
        let param = |t: &Tensor| if grad { t.clone() } else { t.detach() };
        let feat = match self.conv_impl {
            ConvImpl::Fast => conv_trunk(images, &self.convs, grad)?.reshape((n, ()))?,
            ConvImpl::Stock => {
                let cfg = Conv2dConfig { padding: 1, ..Default::default() };
                let mut x = images.permute((0, 3, 1, 2))?.contiguous()?;
                for (wt, b) in &self.convs {
                    let conv = Conv2d::new(param(wt), Some(param(b)), cfg);
                    x = conv.forward(&x)?.relu()?.max_pool2d(2)?;
                }
                x.permute((0, 2, 3, 1))?.contiguous()?.reshape((n, ()))?
            }
        };
        match (self.cfg.height_input, heights) {
            (true, Some(hgt)) => {
                let hgt = hgt.reshape((n, 1))?.to_dtype(DType::F32)?;
                Tensor::cat(&[&feat, &hgt], 1)
            }
            (true, None) => bail!("Net: this network takes the end-effector height; pass heights"),
            (false, Some(_)) => {
                bail!("Net: this network takes no height input (height_input = false)")
            }
            (false, None) => Ok(feat),
        }
    }

    /// Fully connected head on features: raw outputs `[m, 4]`; dropout iff `dropout` is given.
    pub fn head(&self, feat: &Tensor, dropout: Option<&mut ChaCha8Rng>, grad: bool) -> Result<Tensor> {
        self.fc_layers(feat, 0, dropout, grad)
    }

    /// Fully connected layers `first..` on `x` (ReLU, then dropout iff `dropout` is given,
    /// after each but the last).
    fn fc_layers(&self, x: &Tensor, first: usize, mut dropout: Option<&mut ChaCha8Rng>, grad: bool) -> Result<Tensor> {
        let mut x = x.clone();
        let last = self.fcs.len() - 1;
        for (i, (wt, b)) in self.fcs.iter().enumerate().skip(first) {
            let (wt, b) = if grad { (wt.clone(), b.clone()) } else { (wt.detach(), b.detach()) };
            x = match self.conv_impl {
                ConvImpl::Fast => linear(&x, &wt, &b, i < last, grad)?,
                ConvImpl::Stock => {
                    let y = Linear::new(wt, Some(b)).forward(&x)?;
                    if i < last {
                        y.relu()?
                    } else {
                        y
                    }
                }
            };
            if i < last {
                if let Some(rng) = dropout.as_deref_mut() {
                    x = self.apply_dropout(&x, rng)?;
                }
            }
        }
        Ok(x)
    }

    fn apply_dropout(&self, x: &Tensor, rng: &mut ChaCha8Rng) -> Result<Tensor> {
        let p = self.cfg.dropout;
        if p <= 0.0 {
            return Ok(x.clone());
        }
        let keep = 1.0 / (1.0 - p);
        let mask: Vec<f32> = (0..x.elem_count()).map(|_| if rng.gen::<f32>() < p { 0.0 } else { keep }).collect();
        x.mul(&Tensor::from_vec(mask, x.shape(), &self.device)?)
    }

    /// Training forward pass: raw outputs `[n, 4]` = (x/s, y/s, sin, cos), with autograd;
    /// dropout iff `dropout` is given (pass the trainer's seeded RNG).
    pub fn forward(
        &self,
        images: &Tensor,
        heights: Option<&Tensor>,
        dropout: Option<&mut ChaCha8Rng>,
    ) -> Result<Tensor> {
        let feat = self.features(images, heights, true)?;
        self.head(&feat, dropout, true)
    }

    /// Balanced MSE loss (scalar) of raw outputs against targets `[n, 4]` = (x m, y m, sin, cos).
    pub fn loss(&self, raw: &Tensor, targets: &Tensor) -> Result<Tensor> {
        let n = raw.dim(0)?;
        let s = 1.0 / self.cfg.pos_scale;
        let scale = Tensor::new(&[s, s, 1.0, 1.0], &self.device)?;
        let (wt, wr) = (self.cfg.w_translation, self.cfg.w_rotation);
        let weight = Tensor::new(&[wt, wt, wr, wr], &self.device)?;
        let t = targets.to_dtype(DType::F32)?.broadcast_mul(&scale)?;
        (raw - t)?.sqr()?.broadcast_mul(&weight)?.sum_all()? / n as f64
    }

    /// Raw outputs → (x m, y m, sin, cos).
    fn to_pose(&self, raw: &Tensor) -> Result<Tensor> {
        let s = self.cfg.pos_scale;
        let scale = Tensor::new(&[s, s, 1.0, 1.0], &self.device)?;
        raw.broadcast_mul(&scale)
    }

    /// Inference without dropout: `[n, 4]` = (x m, y m, sin θ, cos θ) (sin/cos not normalised).
    pub fn predict(&self, images: &Tensor, heights: Option<&Tensor>) -> Result<Tensor> {
        self.predict_features(&self.features(images, heights, false)?)
    }

    /// [`Net::predict`] from conv features already computed by [`Net::features`].
    pub fn predict_features(&self, feat: &Tensor) -> Result<Tensor> {
        self.to_pose(&self.head(feat, None, false)?)
    }

    /// MC dropout: `k` stochastic predictions per image, `[n, k, 4]` (units as [`Net::predict`]).
    /// The conv trunk and the first FC layer have no dropout before them, so they run once per
    /// image; only the rest of the head runs `k` times (masks from `rng`).
    pub fn predict_mc(
        &self,
        images: &Tensor,
        heights: Option<&Tensor>,
        k: usize,
        rng: &mut ChaCha8Rng,
    ) -> Result<Tensor> {
        self.predict_mc_features(&self.features(images, heights, false)?, k, rng)
    }

    /// [`Net::predict_mc`] from conv features already computed by [`Net::features`].
    pub fn predict_mc_features(&self, feat: &Tensor, k: usize, rng: &mut ChaCha8Rng) -> Result<Tensor> {
        // Dropout first acts after the first FC layer's ReLU: everything before is the same
        // for all k samples, so it runs once per image.
        let (w0, b0) = &self.fcs[0];
        let h1 = match self.conv_impl {
            ConvImpl::Fast => linear(feat, w0, b0, true, false)?,
            ConvImpl::Stock => Linear::new(w0.detach(), Some(b0.detach())).forward(feat)?.relu()?,
        };
        let (n, f) = h1.dims2()?;
        let rep = h1.unsqueeze(1)?.broadcast_as((n, k, f))?.reshape((n * k, f))?;
        let rep = self.apply_dropout(&rep, rng)?;
        let raw = self.fc_layers(&rep, 1, Some(rng), false)?;
        self.to_pose(&raw)?.reshape((n, k, OUTPUTS))
    }
}

/// Builds the NHWC batch `[n, 64, 64, c]` f32 in [0, 1] from byte images of `channels` bytes
/// per pixel (64·64·c bytes each, row-major, top row first, R, G, B and for RGB-D the depth
/// byte). With `jitter = Some((a, rng))` each image gets one additive offset per colour channel,
/// uniform in [−a, a] (the author uses a = 0.1), and the result is clamped to [0, 1]; depth is
/// never jittered.
pub fn images_to_tensor<I: AsRef<[u8]>>(
    images: &[I],
    channels: Channels,
    jitter: Option<(f32, &mut ChaCha8Rng)>,
) -> Result<Tensor> {
    let n = images.len();
    let c = channels.count();
    let bytes = image_bytes(channels);
    let mut data = Vec::with_capacity(n * bytes);
    let mut jitter = jitter;
    for (i, img) in images.iter().enumerate() {
        let img = img.as_ref();
        if img.len() != bytes {
            bail!("images_to_tensor: image {i} has {} bytes, expected {bytes} ({})", img.len(), channels.name());
        }
        let mut offs = [0.0f32; 4];
        if let Some((a, rng)) = jitter.as_mut() {
            if *a > 0.0 {
                let a = *a;
                offs[..3].copy_from_slice(&[rng.gen_range(-a..=a), rng.gen_range(-a..=a), rng.gen_range(-a..=a)]);
            }
        }
        if offs == [0.0; 4] {
            data.extend(img.iter().map(|&b| b as f32 * (1.0 / 255.0)));
        } else {
            data.extend(img.chunks_exact(c).flat_map(|px| {
                px.iter().zip(offs).map(|(&b, o)| {
                    let v = b as f32 * (1.0 / 255.0);
                    if o == 0.0 {
                        v
                    } else {
                        (v + o).clamp(0.0, 1.0)
                    }
                })
            }));
        }
    }
    Tensor::from_vec(data, (n, IMAGE_SIZE, IMAGE_SIZE, c), &Device::Cpu)
}

/// Heights (metres) as the `[n, 1]` tensor [`Net::forward`] takes.
pub fn heights_to_tensor(heights: &[f32]) -> Result<Tensor> {
    Tensor::from_slice(heights, (heights.len(), 1), &Device::Cpu)
}

/// Targets (x m, y m, sin θ, cos θ) as the `[n, 4]` tensor [`Net::loss`] takes.
pub fn targets_to_tensor(targets: &[[f32; OUTPUTS]]) -> Result<Tensor> {
    let flat: Vec<f32> = targets.iter().flatten().copied().collect();
    Tensor::from_vec(flat, (targets.len(), OUTPUTS), &Device::Cpu)
}

/// A network with its optimizer and dropout RNG: one call per minibatch.
pub struct Trainer {
    net: Net,
    adam: Adam,
    rng: ChaCha8Rng,
}

impl Trainer {
    /// Trains `net` with Adam; `seed` drives the dropout masks.
    pub fn new(net: Net, adam: AdamConfig, seed: u64) -> Self {
        let vars = net.vars.iter().map(|(_, v)| v.clone()).collect();
        Self { net, adam: Adam::new(vars, adam), rng: ChaCha8Rng::seed_from_u64(seed) }
    }

    /// One Adam step on a minibatch (images `[n,64,64,3]`, heights `[n,1]` if configured,
    /// targets `[n,4]` in metres / sin / cos); returns the minibatch loss before the step.
    pub fn train_step(&mut self, images: &Tensor, heights: Option<&Tensor>, targets: &Tensor) -> Result<f32> {
        let raw = self.net.forward(images, heights, Some(&mut self.rng))?;
        let loss = self.net.loss(&raw, targets)?;
        let grads = loss.backward()?;
        self.adam.step(&grads)?;
        loss.to_scalar::<f32>()
    }

    /// Loss without dropout and without gradients (validation / early stopping).
    pub fn eval_loss(&self, images: &Tensor, heights: Option<&Tensor>, targets: &Tensor) -> Result<f32> {
        let feat = self.net.features(images, heights, false)?;
        let raw = self.net.head(&feat, None, false)?;
        self.net.loss(&raw, targets)?.to_scalar::<f32>()
    }

    /// The network being trained.
    pub fn net(&self) -> &Net {
        &self.net
    }

    /// Mutable access (e.g. to load weights or switch the conv implementation).
    pub fn net_mut(&mut self) -> &mut Net {
        &mut self.net
    }

    /// The optimizer (e.g. to change the learning rate).
    pub fn adam_mut(&mut self) -> &mut Adam {
        &mut self.adam
    }

    /// Ends training, returning the network.
    pub fn into_net(self) -> Net {
        self.net
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn batch(n: usize, seed: u64) -> (Tensor, Tensor, Tensor) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let imgs: Vec<Vec<u8>> = (0..n).map(|_| (0..IMAGE_BYTES).map(|_| rng.gen()).collect()).collect();
        let x = images_to_tensor(&imgs, Channels::Rgb, None).unwrap();
        let h = heights_to_tensor(&(0..n).map(|i| 0.1 + 0.01 * i as f32).collect::<Vec<_>>()).unwrap();
        let t: Vec<[f32; 4]> = (0..n).map(|i| [0.01 * i as f32, -0.02, 0.5, 0.8]).collect();
        (x, h, targets_to_tensor(&t).unwrap())
    }

    #[test]
    fn config_roundtrip_and_unknown_fields() {
        let cfg = NetConfig::wide();
        let s = serde_json::to_string(&cfg).unwrap();
        assert_eq!(serde_json::from_str::<NetConfig>(&s).unwrap(), cfg);
        assert!(serde_json::from_str::<NetConfig>("{\"chanels\": [1,2,3,4]}").is_err());
        assert_eq!(serde_json::from_str::<NetConfig>("{}").unwrap(), NetConfig::default());
        assert_eq!(NetConfig::default().feature_len(), 1025);
    }

    #[test]
    fn shapes_and_determinism() {
        let (x, h, _) = batch(3, 1);
        let net = Net::new(NetConfig::default(), ConvImpl::Fast, 7).unwrap();
        let net2 = Net::new(NetConfig::default(), ConvImpl::Fast, 7).unwrap();
        let p = net.predict(&x, Some(&h)).unwrap();
        assert_eq!(p.dims(), &[3, 4]);
        let p2 = net2.predict(&x, Some(&h)).unwrap();
        assert_eq!(p.to_vec2::<f32>().unwrap(), p2.to_vec2::<f32>().unwrap());
        let mc1 = net.predict_mc(&x, Some(&h), 5, &mut ChaCha8Rng::seed_from_u64(3)).unwrap();
        let mc2 = net.predict_mc(&x, Some(&h), 5, &mut ChaCha8Rng::seed_from_u64(3)).unwrap();
        assert_eq!(mc1.dims(), &[3, 5, 4]);
        assert_eq!(
            mc1.flatten_all().unwrap().to_vec1::<f32>().unwrap(),
            mc2.flatten_all().unwrap().to_vec1::<f32>().unwrap()
        );
        assert!(net.predict(&x, None).is_err());
    }

    #[test]
    fn mc_dropout_matches_naive_head_on_replicated_features() {
        let (x, h, _) = batch(2, 4);
        let net = Net::new(NetConfig::default(), ConvImpl::Fast, 3).unwrap();
        let k = 7;
        let mc = net.predict_mc(&x, Some(&h), k, &mut ChaCha8Rng::seed_from_u64(5)).unwrap();
        // naive: the whole head on k copies of every image's features, same mask order
        let feat = net.features(&x, Some(&h), false).unwrap();
        let (n, f) = feat.dims2().unwrap();
        let rep = feat.unsqueeze(1).unwrap().broadcast_as((n, k, f)).unwrap().reshape((n * k, f)).unwrap();
        let raw = net.head(&rep, Some(&mut ChaCha8Rng::seed_from_u64(5)), false).unwrap();
        let naive = net.to_pose(&raw).unwrap().reshape((n, k, 4)).unwrap();
        let a = mc.flatten_all().unwrap().to_vec1::<f32>().unwrap();
        let b = naive.flatten_all().unwrap().to_vec1::<f32>().unwrap();
        for (u, v) in a.iter().zip(&b) {
            assert!((u - v).abs() < 1e-5, "{u} vs {v}");
        }
        // the samples differ from each other, and without dropout they equal `predict`
        assert!(a[..4] != a[4..8]);
        let cfg = NetConfig { dropout: 0.0, ..NetConfig::default() };
        let net0 = Net::new(cfg, ConvImpl::Fast, 3).unwrap();
        let mc0 = net0.predict_mc(&x, Some(&h), 3, &mut ChaCha8Rng::seed_from_u64(1)).unwrap();
        let p0 = net0.predict(&x, Some(&h)).unwrap().to_vec2::<f32>().unwrap();
        let mc0 = mc0.to_vec3::<f32>().unwrap();
        for (i, row) in mc0.iter().enumerate() {
            for s in row {
                for (u, v) in s.iter().zip(&p0[i]) {
                    assert!((u - v).abs() < 1e-5);
                }
            }
        }
    }

    #[test]
    fn training_reduces_loss_and_is_deterministic() {
        let (x, h, t) = batch(8, 2);
        let run = || {
            let net = Net::new(NetConfig::default(), ConvImpl::Fast, 1).unwrap();
            let mut tr = Trainer::new(net, AdamConfig::default(), 5);
            let first = tr.eval_loss(&x, Some(&h), &t).unwrap();
            let mut last = 0.0;
            for _ in 0..30 {
                last = tr.train_step(&x, Some(&h), &t).unwrap();
            }
            (first, last, tr.eval_loss(&x, Some(&h), &t).unwrap())
        };
        let (first, _, end) = run();
        assert!(end < first * 0.5, "loss {first} -> {end}");
        assert_eq!(run(), run());
    }

    #[test]
    fn save_load_roundtrip() {
        let (x, h, _) = batch(2, 3);
        let a = Net::new(NetConfig::default(), ConvImpl::Fast, 1).unwrap();
        let mut b = Net::new(NetConfig::default(), ConvImpl::Stock, 2).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("net.safetensors");
        a.save(&path).unwrap();
        b.load(&path).unwrap();
        let pa = a.predict(&x, Some(&h)).unwrap().to_vec2::<f32>().unwrap();
        let pb = b.predict(&x, Some(&h)).unwrap().to_vec2::<f32>().unwrap();
        for (ra, rb) in pa.iter().zip(&pb) {
            for (u, v) in ra.iter().zip(rb) {
                assert!((u - v).abs() < 1e-4, "{u} vs {v}");
            }
        }
    }

    #[test]
    fn jitter_is_seeded_and_clamped() {
        let img = vec![[255u8; IMAGE_BYTES], [0u8; IMAGE_BYTES]];
        let a = images_to_tensor(&img, Channels::Rgb, Some((0.1, &mut ChaCha8Rng::seed_from_u64(1)))).unwrap();
        let b = images_to_tensor(&img, Channels::Rgb, Some((0.1, &mut ChaCha8Rng::seed_from_u64(1)))).unwrap();
        let av = a.flatten_all().unwrap().to_vec1::<f32>().unwrap();
        assert_eq!(av, b.flatten_all().unwrap().to_vec1::<f32>().unwrap());
        assert!(av.iter().all(|v| (0.0..=1.0).contains(v)));
    }

    #[test]
    fn rgbd_net_takes_four_channels_and_jitter_leaves_depth_alone() {
        let bytes = image_bytes(Channels::Rgbd);
        let img: Vec<u8> = (0..bytes).map(|i| (i * 37 % 251) as u8).collect();
        let x = images_to_tensor(&[&img], Channels::Rgbd, Some((0.1, &mut ChaCha8Rng::seed_from_u64(3)))).unwrap();
        assert_eq!(x.dims(), &[1, IMAGE_SIZE, IMAGE_SIZE, 4]);
        let v = x.flatten_all().unwrap().to_vec1::<f32>().unwrap();
        for (k, (&got, &b)) in v.iter().zip(&img).enumerate() {
            let raw = b as f32 * (1.0 / 255.0);
            if k % 4 == 3 {
                assert_eq!(got, raw, "depth byte {k} was jittered");
            }
        }
        assert!(v.iter().zip(&img).enumerate().any(|(k, (&g, &b))| k % 4 != 3 && g != b as f32 * (1.0 / 255.0)));
        let cfg = NetConfig { input: Channels::Rgbd, ..NetConfig::default() };
        let net = Net::new(cfg, ConvImpl::Fast, 1).unwrap();
        let h = heights_to_tensor(&[0.2]).unwrap();
        assert_eq!(net.predict(&x, Some(&h)).unwrap().dims(), &[1, OUTPUTS]);
        // An RGB batch is refused by an RGB-D network, naming the shape it wants.
        let rgb = images_to_tensor(&[vec![0u8; IMAGE_BYTES]], Channels::Rgb, None).unwrap();
        let e = net.predict(&rgb, Some(&h)).unwrap_err().to_string();
        assert!(e.contains("[n, 64, 64, 4]"), "{e}");
        // And the stock convolution agrees with the fast one on four channels.
        let mut stock =
            Net::new(NetConfig { input: Channels::Rgbd, ..NetConfig::default() }, ConvImpl::Fast, 1).unwrap();
        stock.set_conv_impl(ConvImpl::Stock);
        let a = net.predict(&x, Some(&h)).unwrap().to_vec2::<f32>().unwrap();
        let b = stock.predict(&x, Some(&h)).unwrap().to_vec2::<f32>().unwrap();
        for (u, w) in a[0].iter().zip(&b[0]) {
            assert!((u - w).abs() < 1e-4, "{u} vs {w}");
        }
    }
}
