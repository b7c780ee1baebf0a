//! The training loop: epochs of shuffled mini-batches, element-wise gradient
//! clipping, an optimiser step, projection to valid ranges, the engine
//! refreshed after every update, and per-epoch learning-rate decay
//! (`lr_e = lr * lr_decay^e`, PyTorch's `ExponentialLR` stepped per epoch).
//!
//! Deterministic: the shuffle is a Fisher-Yates over SplitMix64 from the
//! seed, and everything runs on one thread in a fixed order, so the same
//! inputs and seed give the same bits.

use std::time::Instant;

use sns::NetworkSpec;

use crate::data::Dataset;
use crate::engine::Engine;
use crate::error::TrainError;
use crate::grad::{accumulate_needed, loss, Gradient, Need};
use crate::model::Model;
use crate::optim::{Optimizer, OptimizerKind};
use crate::params::ParamSet;

/// The knobs of one training run.
#[derive(Debug, Clone, PartialEq)]
pub struct FitParams {
    pub epochs: usize,
    /// Sequences per mini-batch.
    pub batch: usize,
    /// Initial learning rate.
    pub lr: f64,
    pub optimizer: OptimizerKind,
    /// Per-epoch multiplicative learning-rate decay (1 = none).
    pub lr_decay: f64,
    /// Element-wise gradient clip (None = no clipping).
    pub clip_grad: Option<f64>,
    pub seed: u64,
}

impl Default for FitParams {
    fn default() -> Self {
        FitParams {
            epochs: 10,
            batch: 32,
            lr: 1e-3,
            optimizer: OptimizerKind::Adam,
            lr_decay: 1.0,
            clip_grad: None,
            seed: 0,
        }
    }
}

impl FitParams {
    /// Refuses values that cannot train.
    pub fn validate(&self) -> Result<(), TrainError> {
        let bad = |name, value: f64, rule| Err(TrainError::BadHyper { name, value, rule });
        if self.epochs == 0 {
            return bad("--epochs", 0.0, "must be >= 1");
        }
        if self.batch == 0 {
            return bad("--batch", 0.0, "must be >= 1");
        }
        if !(self.lr.is_finite() && self.lr >= 0.0) {
            return bad("--lr", self.lr, "must be finite and >= 0");
        }
        if !(self.lr_decay.is_finite() && self.lr_decay > 0.0) {
            return bad("--lr-decay", self.lr_decay, "must be finite and > 0");
        }
        if let Some(c) = self.clip_grad {
            if !(c.is_finite() && c > 0.0) {
                return bad("--clip-grad", c, "must be finite and > 0");
            }
        }
        Ok(())
    }
}

/// One epoch's record.
#[derive(Debug, Clone, PartialEq)]
pub struct Epoch {
    /// 1-based.
    pub epoch: usize,
    /// Mean of the mini-batch losses of the epoch (each before its update).
    pub loss: f64,
    /// Loss on the validation data after the epoch.
    pub val_loss: Option<f64>,
    /// Wall time of the epoch (s); the only non-deterministic field.
    pub seconds: f64,
    /// Learning rate used in the epoch.
    pub lr: f64,
}

/// Trains `spec` in place on `data`; `on_epoch` sees each epoch as it ends.
/// Returns the history. `spec` holds the trained (projected) parameters.
pub fn train(
    spec: &mut NetworkSpec,
    dt: f64,
    learn: &ParamSet,
    data: &Dataset,
    val: Option<&Dataset>,
    params: &FitParams,
    mut on_epoch: impl FnMut(&Epoch),
) -> Result<Vec<Epoch>, TrainError> {
    params.validate()?;
    let net = sns::compile(spec, dt)?;
    let mut model = Model::from_network(&net, spec);
    let mut engine = Engine::from_network(net);
    let mut values = learn.values(&model);
    let mut opt = Optimizer::new(params.optimizer, learn.len());
    let need = Need::of(&learn.ids);
    let mut rng = SplitMix64(params.seed);
    let mut order: Vec<usize> = (0..data.sequences.len()).collect();
    let mut history = Vec::with_capacity(params.epochs);
    for e in 0..params.epochs {
        let start = Instant::now();
        let lr = params.lr * params.lr_decay.powi(e as i32);
        shuffle(&mut order, &mut rng);
        let (mut sum, mut batches) = (0.0, 0usize);
        for chunk in order.chunks(params.batch) {
            let mut g = Gradient::zeros(&model);
            accumulate_needed(&engine, &model, data, chunk, &mut g, Some(need));
            let (l, mut grad) = g.mean(&learn.ids);
            if !l.is_finite() || grad.iter().any(|v| !v.is_finite()) {
                return Err(TrainError::NonFinite { epoch: e + 1 });
            }
            if let Some(c) = params.clip_grad {
                for v in &mut grad {
                    *v = v.clamp(-c, c);
                }
            }
            opt.step(&mut values, &grad, lr);
            learn.assign(&mut model, spec, &mut values);
            engine.update(&model)?;
            sum += l;
            batches += 1;
        }
        let val_loss = val.map(|v| loss(&engine, &model, v));
        let rec = Epoch {
            epoch: e + 1,
            loss: sum / batches.max(1) as f64,
            val_loss,
            seconds: start.elapsed().as_secs_f64(),
            lr,
        };
        if !rec.loss.is_finite() || val_loss.is_some_and(|v| !v.is_finite()) {
            return Err(TrainError::NonFinite { epoch: e + 1 });
        }
        on_epoch(&rec);
        history.push(rec);
    }
    Ok(history)
}

/// SplitMix64 (Steele, Lea, Flood 2014): a small, fixed generator so the
/// shuffle never changes with a dependency's version.
struct SplitMix64(u64);

impl SplitMix64 {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in 0..n (n >= 1), by rejection (no modulo bias).
    fn below(&mut self, n: u64) -> u64 {
        let zone = u64::MAX - u64::MAX % n;
        loop {
            let r = self.next();
            if r < zone {
                return r % n;
            }
        }
    }
}

fn shuffle(v: &mut [usize], rng: &mut SplitMix64) {
    for i in (1..v.len()).rev() {
        let j = rng.below(i as u64 + 1) as usize;
        v.swap(i, j);
    }
}
