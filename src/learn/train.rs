//! Training f (on D) and g (on E): minibatch Adam with colour-jitter augmentation, a 20 %
//! validation split by trajectory (neighbouring frames of one trajectory never straddle the
//! split), early stopping on the validation loss, and the validation errors per dimension that
//! become the *Prior* uncertainty. A trained network is a cache unit ([`crate::cache`]).
//!
//! Files of one network unit (`<cache>/nets/<scene>/<f|g>-s<seed>-<key>/`): `weights.safetensors`
//! (the CNN), `predicted.safetensors` (the *Predicted* uncertainty network), `model.json`
//! ([`ModelInfo`]); the cache checksums all three.

use std::path::Path;
use std::time::Instant;

use candle_core::Tensor;
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::cache::Artefact;
use crate::error::{Error, Result};
use crate::learn::dataset::Dataset;
use crate::learn::net::{
    heights_to_tensor, images_to_tensor, targets_to_tensor, AdamConfig, ConvImpl, Net, NetConfig, Trainer,
};
use crate::learn::uncertainty::{PredictedConfig, PredictedNet};

/// Training settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainConfig {
    /// Network shape and loss balance.
    pub net: NetConfig,
    /// Adam hyper-parameters.
    pub adam: AdamConfig,
    /// Minibatch size (the author: 32).
    pub batch_size: usize,
    /// Most epochs to train.
    pub max_epochs: usize,
    /// Stop after this many epochs without a better validation loss (early stopping).
    pub patience: usize,
    /// Halve the learning rate after this many epochs without a better validation loss
    /// (0 = never).
    pub lr_patience: usize,
    /// Weight of the newest epoch in the running (exponential) average of the validation loss
    /// that early stopping and the learning-rate schedule watch (1 = the raw loss). The weights
    /// kept are still those of the best raw validation loss.
    pub smoothing: f64,
    /// Fraction of trajectories held out for validation (the paper: 20 %).
    pub val_fraction: f64,
    /// Per-channel additive colour jitter, ± this in [0, 1] units (the author: 0.1).
    pub jitter: f32,
    /// The *Predicted* uncertainty network.
    pub predicted: PredictedConfig,
}

impl TrainConfig {
    /// Checks every value, the network's and the Predicted-σ network's too.
    pub fn validate(&self) -> std::result::Result<(), String> {
        use crate::validate::{float, int, non_negative, positive};
        let n = &self.net;
        for (i, &c) in n.channels.iter().enumerate() {
            int(&format!("train.net.channels[{i}]"), c, 1, 1024)?;
        }
        for (i, &h) in n.hidden.iter().enumerate() {
            int(&format!("train.net.hidden[{i}]"), h, 1, 16_384)?;
        }
        float("train.net.dropout", n.dropout as f64, 0.0, 1.0, false, true)?;
        positive("train.net.pos_scale", n.pos_scale as f64, 10.0)?;
        non_negative("train.net.w_translation", n.w_translation as f64, 1e3)?;
        non_negative("train.net.w_rotation", n.w_rotation as f64, 1e3)?;
        if n.w_translation == 0.0 && n.w_rotation == 0.0 {
            return Err("train.net.w_translation and train.net.w_rotation are both 0: nothing would be learned".into());
        }
        let a = &self.adam;
        positive("train.adam.lr", a.lr, 1.0)?;
        float("train.adam.beta1", a.beta1, 0.0, 1.0, false, true)?;
        float("train.adam.beta2", a.beta2, 0.0, 1.0, false, true)?;
        positive("train.adam.eps", a.eps, 1.0)?;
        int("train.batch_size", self.batch_size, 1, 4096)?;
        int("train.max_epochs", self.max_epochs, 1, 100_000)?;
        int("train.patience", self.patience, 1, 100_000)?;
        int("train.lr_patience", self.lr_patience, 0, 100_000)?;
        float("train.val_fraction", self.val_fraction, 0.0, 1.0, true, true)?;
        float("train.smoothing", self.smoothing, 0.0, 1.0, true, false)?;
        non_negative("train.jitter", self.jitter as f64, 1.0)?;
        let p = &self.predicted;
        int("train.predicted.hidden", p.hidden, 1, 4096)?;
        int("train.predicted.epochs", p.epochs, 1, 1_000_000)?;
        positive("train.predicted.lr", p.lr, 1.0)?;
        for (i, &f) in p.floor.iter().enumerate() {
            positive(&format!("train.predicted.floor[{i}]"), f, 1.0)?;
        }
        Ok(())
    }
}

/// Validation errors of a trained network, per dimension.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ValErrors {
    /// RMS error of x, m (the *Prior* σx).
    pub rms_x: f64,
    /// RMS error of y, m (σy).
    pub rms_y: f64,
    /// RMS error of yaw, rad (σθ).
    pub rms_yaw: f64,
    /// Mean absolute error of x, m.
    pub mae_x: f64,
    /// Mean absolute error of y, m.
    pub mae_y: f64,
    /// Mean absolute error of yaw, rad.
    pub mae_yaw: f64,
    /// Mean horizontal position error, m.
    pub mean_pos: f64,
    /// Standard deviation of the validation labels' x and y (pooled), m: the scale to judge
    /// the position error against.
    pub label_std_pos: f64,
    /// Validation samples.
    pub n: usize,
    /// RMS error (x m, y m, yaw rad) over the validation samples within 10 cm above the
    /// bottleneck height, where the approach ends (all samples for E).
    pub near_rms: [f64; 3],
    /// The validation errors binned by height above the bottleneck, [`HEIGHT_BIN`] apart from
    /// 0 (the last bin holds everything above; empty bins have `n == 0`). Networks trained
    /// before this was measured read back all zeros.
    #[serde(default)]
    pub by_height: [HeightBin; HEIGHT_BINS],
}

/// Width of a height bin of [`ValErrors::by_height`], m.
pub const HEIGHT_BIN: f64 = 0.05;
/// Number of height bins (0–5 cm, …, 35 cm and above).
pub const HEIGHT_BINS: usize = 8;

/// f's validation errors in one band of heights above the bottleneck.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct HeightBin {
    /// Validation samples in the band.
    pub n: usize,
    /// Their RMS error: x m, y m, yaw rad.
    pub rms: [f64; 3],
}

impl ValErrors {
    /// The height bins that hold samples, as (upper edge m, RMS error x, y, yaw), ascending; the
    /// last is open above. Empty for a network trained before the bins were measured.
    pub fn height_sigmas(&self) -> Vec<(f64, [f64; 3])> {
        let filled: Vec<(usize, &HeightBin)> = self.by_height.iter().enumerate().filter(|(_, b)| b.n > 0).collect();
        let last = filled.len().saturating_sub(1);
        filled
            .iter()
            .enumerate()
            .map(|(j, (i, b))| (if j == last { f64::INFINITY } else { (*i as f64 + 1.0) * HEIGHT_BIN }, b.rms))
            .collect()
    }
}

/// What `model.json` holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelInfo {
    /// Key of the cache unit that holds it (empty until stored).
    pub key: String,
    /// The scene and network ("f" or "g").
    pub scene: String,
    /// "f" or "g".
    pub role: String,
    /// The training configuration.
    pub train: TrainConfig,
    /// Key of the dataset it was trained on.
    pub dataset_key: String,
    /// Seed of initialisation, shuffling, dropout and jitter.
    pub seed: u64,
    /// Epochs run, and the epoch whose weights were kept.
    pub epochs: usize,
    /// Epoch of the best validation loss (weights kept from it).
    pub best_epoch: usize,
    /// Validation loss per epoch.
    pub val_loss: Vec<f64>,
    /// Training loss per epoch.
    pub train_loss: Vec<f64>,
    /// Validation errors per dimension.
    pub val: ValErrors,
    /// Training samples and validation samples.
    pub split: (usize, usize),
    /// Wall time of training, s.
    pub wall_time_s: f64,
    /// Training throughput, images per second.
    pub images_per_s: f64,
}

/// A trained network with its uncertainty models.
pub struct Trained {
    /// The CNN.
    pub net: Net,
    /// The *Predicted* uncertainty network.
    pub predicted: PredictedNet,
    /// Metadata (validation errors = *Prior* σ).
    pub info: ModelInfo,
}

/// Splits trajectories into train/validation index sets (seeded).
pub fn split(ds: &Dataset, val_fraction: f64, seed: u64) -> (Vec<usize>, Vec<usize>) {
    let ntraj = ds.samples.iter().map(|s| s.trajectory as usize).max().map_or(0, |m| m + 1);
    let mut ids: Vec<usize> = (0..ntraj).collect();
    ids.shuffle(&mut ChaCha8Rng::seed_from_u64(seed));
    let nval = ((ntraj as f64 * val_fraction).round() as usize).clamp(1, ntraj.saturating_sub(1).max(1));
    let val: std::collections::HashSet<usize> = ids[..nval].iter().copied().collect();
    let (mut tr, mut va) = (Vec::new(), Vec::new());
    for (i, s) in ds.samples.iter().enumerate() {
        if val.contains(&(s.trajectory as usize)) {
            va.push(i);
        } else {
            tr.push(i);
        }
    }
    if tr.is_empty() {
        // A single trajectory: fall back to a frame split (every fifth frame validates).
        tr = (0..ds.len()).filter(|i| i % 5 != 0).collect();
        va = (0..ds.len()).filter(|i| i % 5 == 0).collect();
    }
    (tr, va)
}

/// Tensors of a batch: images, heights (tcp z above the table, m), targets (x, y, sin, cos).
pub fn batch(ds: &Dataset, idx: &[usize], jitter: Option<(f32, &mut ChaCha8Rng)>) -> Result<(Tensor, Tensor, Tensor)> {
    let imgs: Vec<&[u8]> = idx.iter().map(|&i| ds.image(i)).collect();
    let x = images_to_tensor(&imgs, ds.channels(), jitter)?;
    let h = heights_to_tensor(&idx.iter().map(|&i| ds.samples[i].tcp[2] as f32).collect::<Vec<_>>())?;
    let t: Vec<[f32; 4]> = idx
        .iter()
        .map(|&i| {
            let s = &ds.samples[i];
            [s.x as f32, s.y as f32, s.yaw.sin() as f32, s.yaw.cos() as f32]
        })
        .collect();
    Ok((x, h, targets_to_tensor(&t)?))
}

/// Predictions (x, y, yaw) of `net` for samples `idx`, in batches.
pub fn predict_indices(net: &Net, ds: &Dataset, idx: &[usize]) -> Result<Vec<[f64; 3]>> {
    let mut out = Vec::with_capacity(idx.len());
    for chunk in idx.chunks(256) {
        let (x, h, _) = batch(ds, chunk, None)?;
        let p = net.predict(&x, if net.config().height_input { Some(&h) } else { None })?;
        for row in p.to_vec2::<f32>()? {
            out.push([row[0] as f64, row[1] as f64, (row[2] as f64).atan2(row[3] as f64)]);
        }
    }
    Ok(out)
}

fn wrap(a: f64) -> f64 {
    crate::sim::pose::wrap_angle(a)
}

/// Validation errors of predictions against labels.
pub fn val_errors(ds: &Dataset, idx: &[usize], pred: &[[f64; 3]]) -> ValErrors {
    let n = idx.len().max(1) as f64;
    let (mut sx, mut sy, mut st, mut ax, mut ay, mut at, mut pos) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    let (mut mx, mut my) = (0.0, 0.0);
    for (&i, p) in idx.iter().zip(pred) {
        let s = &ds.samples[i];
        let (ex, ey, et) = (p[0] - s.x, p[1] - s.y, wrap(p[2] - s.yaw));
        sx += ex * ex;
        sy += ey * ey;
        st += et * et;
        ax += ex.abs();
        ay += ey.abs();
        at += et.abs();
        pos += (ex * ex + ey * ey).sqrt();
        mx += s.x;
        my += s.y;
    }
    mx /= n;
    my /= n;
    let near: Vec<(usize, &[f64; 3])> =
        idx.iter().copied().zip(pred).filter(|(i, _)| ds.samples[*i].dz < 0.1).collect();
    let nn = near.len().max(1) as f64;
    let near_rms = [
        (near.iter().map(|(i, p)| (p[0] - ds.samples[*i].x).powi(2)).sum::<f64>() / nn).sqrt(),
        (near.iter().map(|(i, p)| (p[1] - ds.samples[*i].y).powi(2)).sum::<f64>() / nn).sqrt(),
        (near.iter().map(|(i, p)| wrap(p[2] - ds.samples[*i].yaw).powi(2)).sum::<f64>() / nn).sqrt(),
    ];
    let var =
        idx.iter().map(|&i| (ds.samples[i].x - mx).powi(2) + (ds.samples[i].y - my).powi(2)).sum::<f64>() / (2.0 * n);
    let mut by_height = [HeightBin::default(); HEIGHT_BINS];
    let mut sums = [[0.0f64; 3]; HEIGHT_BINS];
    for (&i, p) in idx.iter().zip(pred) {
        let s = &ds.samples[i];
        let bin = ((s.dz.max(0.0) / HEIGHT_BIN) as usize).min(HEIGHT_BINS - 1);
        by_height[bin].n += 1;
        sums[bin][0] += (p[0] - s.x).powi(2);
        sums[bin][1] += (p[1] - s.y).powi(2);
        sums[bin][2] += wrap(p[2] - s.yaw).powi(2);
    }
    for (b, s) in by_height.iter_mut().zip(sums) {
        if b.n > 0 {
            b.rms = s.map(|v| (v / b.n as f64).sqrt());
        }
    }
    ValErrors {
        rms_x: (sx / n).sqrt(),
        rms_y: (sy / n).sqrt(),
        rms_yaw: (st / n).sqrt(),
        mae_x: ax / n,
        mae_y: ay / n,
        mae_yaw: at / n,
        mean_pos: pos / n,
        label_std_pos: var.sqrt(),
        n: idx.len(),
        near_rms,
        by_height,
    }
}

/// Progress callback: (epoch, epochs max, train loss, val loss).
pub type EpochProgress<'a> = &'a (dyn Fn(usize, usize, f64, f64) + Sync);

/// Trains a network on `ds` ("f" on D, "g" on E) from scratch.
pub fn train(
    ds: &Dataset,
    cfg: &TrainConfig,
    seed: u64,
    scene: &str,
    role: &str,
    progress: EpochProgress,
) -> Result<Trained> {
    cfg.validate().map_err(|m| Error::Config { source_name: "train".into(), message: m })?;
    if ds.len() < 2 {
        return Err(Error::Invalid(format!("dataset for {scene} has {} samples; need at least 2", ds.len())));
    }
    if ds.channels() != cfg.net.input {
        return Err(Error::Invalid(format!(
            "the dataset for {scene} holds {} images but train.net.input is {}; collect it again with the same input",
            ds.channels().name(),
            cfg.net.input.name()
        )));
    }
    let t0 = Instant::now();
    // The streams `train/{scene}/{role}/…` of the training seed (`crate::seeds`).
    let node = crate::seeds::training(seed, scene, role);
    let (tr, va) = split(ds, cfg.val_fraction, node.child("split").value());
    let net = Net::new(cfg.net.clone(), ConvImpl::Fast, node.child("init").value())?;
    let mut trainer = Trainer::new(net, cfg.adam, node.child("dropout").value());
    let mut rng = node.child("batches").rng();
    let use_h = cfg.net.height_input;
    // Validation tensors once.
    let val_batches: Vec<(Tensor, Tensor, Tensor)> =
        va.chunks(256).map(|c| batch(ds, c, None)).collect::<Result<_>>()?;
    let eval = |t: &Trainer| -> Result<f64> {
        let mut s = 0.0;
        for (x, h, y) in &val_batches {
            s += t.eval_loss(x, if use_h { Some(h) } else { None }, y)? as f64 * x.dim(0)? as f64;
        }
        Ok(s / va.len().max(1) as f64)
    };
    let mut best = (f64::INFINITY, 0usize, snapshot(trainer.net())?);
    // The smoothed validation loss, its best value and epoch: what stopping and the LR watch.
    let (mut smooth, mut best_smooth, mut best_smooth_epoch) = (f64::NAN, f64::INFINITY, 0usize);
    let (mut train_hist, mut val_hist) = (Vec::new(), Vec::new());
    let mut order = tr.clone();
    let mut images = 0usize;
    let train_start = Instant::now();
    let mut lr = cfg.adam.lr;
    let mut since_lr = 0usize;
    for epoch in 1..=cfg.max_epochs {
        order.shuffle(&mut rng);
        let (mut sum, mut cnt) = (0.0, 0usize);
        for chunk in order.chunks(cfg.batch_size) {
            let (x, h, y) = batch(ds, chunk, Some((cfg.jitter, &mut rng)))?;
            let l = trainer.train_step(&x, if use_h { Some(&h) } else { None }, &y)?;
            if !l.is_finite() {
                return Err(Error::Invalid(format!(
                    "training {role} for {scene} diverged (loss {l}) at epoch {epoch}; lower train.adam.lr"
                )));
            }
            sum += l as f64 * chunk.len() as f64;
            cnt += chunk.len();
            images += chunk.len();
        }
        let vl = eval(&trainer)?;
        train_hist.push(sum / cnt.max(1) as f64);
        val_hist.push(vl);
        progress(epoch, cfg.max_epochs, sum / cnt.max(1) as f64, vl);
        if vl < best.0 {
            best = (vl, epoch, snapshot(trainer.net())?);
        }
        smooth = if epoch == 1 { vl } else { cfg.smoothing * vl + (1.0 - cfg.smoothing) * smooth };
        if smooth < best_smooth {
            (best_smooth, best_smooth_epoch) = (smooth, epoch);
            since_lr = 0;
        } else if epoch - best_smooth_epoch >= cfg.patience {
            break;
        } else {
            since_lr += 1;
            if cfg.lr_patience > 0 && since_lr >= cfg.lr_patience {
                lr *= 0.5;
                trainer.adam_mut().set_lr(lr);
                since_lr = 0;
            }
        }
    }
    let train_secs = train_start.elapsed().as_secs_f64();
    let mut net = trainer.into_net();
    restore(&net, &best.2)?;
    net.set_conv_impl(ConvImpl::Fast);
    let pred = predict_indices(&net, ds, &va)?;
    let val = val_errors(ds, &va, &pred);
    // The Predicted uncertainty: a small network from predicted pose to its error, trained on
    // the validation split (paper §III-D).
    let feats: Vec<[f64; 3]> = pred.clone();
    let errs: Vec<[f64; 3]> = va
        .iter()
        .zip(&pred)
        .map(|(&i, p)| {
            let s = &ds.samples[i];
            [(p[0] - s.x).abs(), (p[1] - s.y).abs(), wrap(p[2] - s.yaw).abs()]
        })
        .collect();
    let predicted = PredictedNet::train(&feats, &errs, &cfg.predicted, node.child("predicted").value())?;
    let info = ModelInfo {
        key: String::new(),
        scene: scene.to_string(),
        role: role.to_string(),
        train: cfg.clone(),
        dataset_key: ds.meta.key.clone(),
        seed,
        epochs: val_hist.len(),
        best_epoch: best.1,
        val_loss: val_hist,
        train_loss: train_hist,
        val,
        split: (tr.len(), va.len()),
        wall_time_s: t0.elapsed().as_secs_f64(),
        images_per_s: images as f64 / train_secs.max(1e-9),
    };
    Ok(Trained { net, predicted, info })
}

fn snapshot(net: &Net) -> Result<Vec<Tensor>> {
    net.vars().iter().map(|(_, v)| Ok(v.as_tensor().copy()?)).collect()
}

fn restore(net: &Net, saved: &[Tensor]) -> Result<()> {
    for ((_, v), t) in net.vars().iter().zip(saved) {
        v.set(t)?;
    }
    Ok(())
}

impl Artefact for Trained {
    fn write_files(&self, dir: &Path) -> Result<()> {
        self.net.save(dir.join("weights.safetensors"))?;
        self.predicted.save(&dir.join("predicted.safetensors"))?;
        crate::cache::write_json(dir, "model.json", &self.info)
    }

    fn read_files(dir: &Path) -> std::result::Result<Trained, String> {
        let info: ModelInfo = crate::cache::read_json(dir, "model.json")?;
        let mut net = Net::new(info.train.net.clone(), ConvImpl::Fast, 0).map_err(|e| e.to_string())?;
        net.load(dir.join("weights.safetensors")).map_err(|e| format!("weights.safetensors: {e}"))?;
        let predicted = PredictedNet::load(&dir.join("predicted.safetensors"), &info.train.predicted)
            .map_err(|e| format!("predicted.safetensors: {e}"))?;
        Ok(Trained { net, predicted, info })
    }
}
