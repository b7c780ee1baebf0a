//! Training SNS networks by gradient descent.
//!
//! The forward pass is the engine's own kernel ([`sns::compile`],
//! `Network::step_batch`), reached through one adapter ([`engine`]); the
//! backward pass is the exact, hand-written f64 adjoint of Eqs 1-11 and of
//! the electrical synapses, gated channels and forward Euler ([`gated`])
//! (docs/model.md states the equations, docs/training.md the adjoint) over
//! a sparse view of the [`sns::NetworkSpec`] ([`model`]), so
//! gradients exist only for the synapses, inputs, modulatory links,
//! electrical synapses and channels that are in the file. Spiking networks
//! and plasticity are refused by name, with the reason. Long sequences are checkpointed: the forward pass keeps
//! the batch state every `K ~ sqrt(T)` steps and the backward pass recomputes
//! one segment at a time ([`grad`]).
//!
//! - [`params`]: parameter ids (`neuron.NAME.tau`, `synapse.FROM->TO.w`,
//!   `input.INPUT->TO.gain`, ...), `*` globs, projection to valid ranges.
//! - [`data`]: the training CSV (`sequence`, input columns, `y:NEURON`).
//! - [`optim`]: Adam and NAdam exactly as PyTorch defines them.
//! - [`search`]: CMA-ES, the derivative-free search of calibration and tuning.
//! - [`fit`]: epochs, seeded shuffling, clipping, learning-rate decay, the
//!   per-epoch losses and which epoch's parameters to keep.
//!
//! This crate writes no files; `lab::fit` writes the training products.

pub mod data;
pub mod engine;
pub mod error;
pub mod fit;
pub mod gated;
pub mod grad;
pub mod model;
pub mod optim;
pub mod params;
pub mod search;

pub use data::{Dataset, Sequence};
pub use error::TrainError;
pub use fit::{kept_epoch, train, Epoch, FitParams, Keep};
pub use grad::{gradient, Gradient};
pub use model::Model;
pub use optim::{Optimizer, OptimizerKind};
pub use params::{ParamId, ParamKind, ParamSet};
pub use search::CmaEs;
