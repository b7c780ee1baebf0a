//! The training loop: epochs of shuffled mini-batches, element-wise gradient
//! clipping, an optimiser step, projection to valid ranges, the engine
//! refreshed after every update, and per-epoch learning-rate decay
//! (`lr_e = lr * lr_decay^e`, PyTorch's `ExponentialLR` stepped per epoch).
//! After every epoch the loss is evaluated on the whole training data (and
//! the validation data) at the parameters the epoch ends with, so the
//! history's losses are those of networks that exist, and [`Keep::Best`]
//! can end the run with the parameters of the epoch of least validation
//! loss.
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

/// Which epoch's parameters a run ends with (`--keep`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Keep {
    /// The last epoch's: the parameters after the final update.
    #[default]
    Last,
    /// The epoch with the lowest validation loss (the earlier one on a
    /// tie); needs validation data.
    Best,
}

impl Keep {
    /// `last` or `best`, as typed after `--keep`.
    pub fn name(self) -> &'static str {
        match self {
            Keep::Last => "last",
            Keep::Best => "best",
        }
    }
}

impl std::str::FromStr for Keep {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "last" => Ok(Keep::Last),
            "best" => Ok(Keep::Best),
            _ => Err(format!("{s:?} is not a --keep rule (last or best)")),
        }
    }
}

/// The epoch whose parameters `keep` keeps: the last one, or the one with
/// the lowest `val_loss` (the earlier of equal ones). `None` for an empty
/// history, or for [`Keep::Best`] without validation losses.
pub fn kept_epoch(history: &[Epoch], keep: Keep) -> Option<&Epoch> {
    match keep {
        Keep::Last => history.last(),
        Keep::Best => history
            .iter()
            .filter_map(|e| e.val_loss.map(|v| (e, v)))
            .fold(None, |best: Option<(&Epoch, f64)>, (e, v)| match best {
                Some((_, b)) if b <= v => best,
                _ => Some((e, v)),
            })
            .map(|(e, _)| e),
    }
}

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
    /// Which epoch's parameters the run ends with.
    pub keep: Keep,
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
            keep: Keep::Last,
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

    /// Refuses [`Keep::Best`] when there is no validation data.
    pub fn check_val(&self, has_val: bool) -> Result<(), TrainError> {
        if self.keep == Keep::Best && !has_val {
            return Err(TrainError::KeepBestWithoutVal);
        }
        Ok(())
    }
}

/// One epoch's record (a row of `history.csv`). `loss` and `val_loss` are
/// the same quantity, the mean squared error over every scored target cell
/// of a data set, at the same parameters: those the epoch ends with, which
/// are the network's if this epoch is kept.
#[derive(Debug, Clone, PartialEq)]
pub struct Epoch {
    /// 1-based.
    pub epoch: usize,
    /// Loss on the whole training data after the epoch's last update.
    pub loss: f64,
    /// Loss on the validation data after the epoch's last update.
    pub val_loss: Option<f64>,
    /// Mean over the epoch's mini-batches of each one's loss, taken at the
    /// parameters before its own update (what a PyTorch loop usually
    /// prints; the parameters change within the epoch, so it is not the
    /// loss of any one network).
    pub batch_loss: f64,
    /// Wall time of the epoch's updates (s), not counting the evaluation of
    /// `loss` and `val_loss`; the only non-deterministic field.
    pub seconds: f64,
    /// Learning rate used in the epoch.
    pub lr: f64,
}

/// The state a run carries from one mini-batch to the next.
struct Run<'a> {
    learn: &'a ParamSet,
    model: Model,
    engine: Engine,
    values: Vec<f64>,
    opt: Optimizer,
    need: Need,
    rng: SplitMix64,
    order: Vec<usize>,
}

impl Run<'_> {
    /// One pass over the shuffled data at learning rate `lr`: an update per
    /// mini-batch; returns the mean of the mini-batch losses.
    fn epoch(
        &mut self,
        spec: &mut NetworkSpec,
        data: &Dataset,
        params: &FitParams,
        lr: f64,
        epoch: usize,
    ) -> Result<f64, TrainError> {
        shuffle(&mut self.order, &mut self.rng);
        let (mut sum, mut batches) = (0.0, 0usize);
        for chunk in self.order.chunks(params.batch) {
            let mut g = Gradient::zeros(&self.model);
            accumulate_needed(
                &self.engine,
                &self.model,
                data,
                chunk,
                &mut g,
                Some(self.need),
            );
            let (l, mut grad) = g.mean(&self.learn.ids);
            if !l.is_finite() || grad.iter().any(|v| !v.is_finite()) {
                return Err(TrainError::NonFinite { epoch });
            }
            if let Some(c) = params.clip_grad {
                for v in &mut grad {
                    *v = v.clamp(-c, c);
                }
            }
            self.opt.step(&mut self.values, &grad, lr);
            self.learn.assign(&mut self.model, spec, &mut self.values);
            self.engine.update(&self.model)?;
            sum += l;
            batches += 1;
        }
        Ok(sum / batches.max(1) as f64)
    }
}

/// Trains `spec` in place on `data`; `on_epoch` sees each epoch as it ends.
/// Returns the history of every epoch. `spec` ends with the (projected)
/// parameters of the epoch `params.keep` keeps ([`kept_epoch`]).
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
    params.check_val(val.is_some())?;
    spec.refuse_plasticity()?;
    spec.refuse_spiking()?;
    let net = sns::compile(spec, dt)?;
    let model = Model::from_network(&net, spec);
    let mut run = Run {
        learn,
        values: learn.values(&model),
        model,
        engine: Engine::from_network(net),
        opt: Optimizer::new(params.optimizer, learn.len()),
        need: Need::of(&learn.ids),
        rng: SplitMix64(params.seed),
        order: (0..data.sequences.len()).collect(),
    };
    let mut history = Vec::with_capacity(params.epochs);
    let mut best: Option<NetworkSpec> = None;
    for e in 1..=params.epochs {
        let start = Instant::now();
        let lr = params.lr * params.lr_decay.powi(e as i32 - 1);
        let batch_loss = run.epoch(spec, data, params, lr, e)?;
        let seconds = start.elapsed().as_secs_f64();
        let loss = loss_of(&run, data);
        let val_loss = val.map(|v| loss_of(&run, v));
        if !loss.is_finite() || val_loss.is_some_and(|v| !v.is_finite()) {
            return Err(TrainError::NonFinite { epoch: e });
        }
        let rec = Epoch {
            epoch: e,
            loss,
            val_loss,
            batch_loss,
            seconds,
            lr,
        };
        on_epoch(&rec);
        history.push(rec);
        if params.keep == Keep::Best && kept_epoch(&history, Keep::Best).map(|k| k.epoch) == Some(e)
        {
            best = Some(spec.clone());
        }
    }
    if let Some(b) = best {
        *spec = b;
    }
    Ok(history)
}

/// The loss on `data` at the run's current parameters (forward only).
fn loss_of(run: &Run<'_>, data: &Dataset) -> f64 {
    loss(&run.engine, &run.model, data)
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
