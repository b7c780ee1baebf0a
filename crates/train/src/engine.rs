//! The one place that touches the engine: build and refresh a compiled
//! network, step a batch, read `h`, `y`, `a` of every state.
//!
//! Everything else in this crate is written against [`Engine`] and
//! [`Batch`], so a change of the engine's internals is a change here only.
//! Layout of what [`Engine::read`] fills: neuron-major, `v[i * len + k]` is
//! neuron `i` of state `k` (the engine's batch layout).

use sns::{BatchState, Network, NetworkSpec, SpecError};

use crate::model::Model;

/// A compiled network for one `dt`.
#[derive(Debug, Clone)]
pub struct Engine {
    net: Network,
}

/// A batch of independent states of an [`Engine`]'s network; cloning it is
/// a checkpoint (it holds the delayed-output history too).
#[derive(Debug, Clone)]
pub struct Batch {
    state: BatchState,
}

impl Engine {
    /// Validates and compiles `spec` for time step `dt` (s).
    pub fn build(spec: &NetworkSpec, dt: f64) -> Result<Self, SpecError> {
        Ok(Engine {
            net: sns::compile(spec, dt)?,
        })
    }

    /// The engine of an already compiled network.
    pub fn from_network(net: Network) -> Self {
        Engine { net }
    }

    /// The compiled network.
    pub fn network(&self) -> &Network {
        &self.net
    }

    /// Makes the compiled network follow `spec` after a parameter update
    /// (same neurons, links and delays; new values), by recompiling.
    pub fn refresh(&mut self, spec: &NetworkSpec) -> Result<(), SpecError> {
        self.net = sns::compile(spec, self.net.dt())?;
        Ok(())
    }

    /// Makes the compiled network follow `model`'s values (a view of this
    /// network, [`Model::from_network`]) in place: the parameters are
    /// written at their entries and the engine re-derives its cached values
    /// (`Network::refresh`); nothing is recompiled or reallocated.
    pub fn update(&mut self, model: &Model) -> Result<(), SpecError> {
        let p = self.net.params_mut();
        p.tau.copy_from_slice(&model.tau);
        p.bias.copy_from_slice(&model.bias);
        p.k.copy_from_slice(&model.k);
        p.tau_m.copy_from_slice(&model.tau_m);
        p.beta.copy_from_slice(&model.beta);
        for (k, &e) in model.syn_entry.iter().enumerate() {
            p.w[e] = model.syn_w[k];
            p.v[e] = model.syn_v[k];
        }
        for (k, &e) in model.in_entry.iter().enumerate() {
            p.w[e] = model.in_gain[k];
        }
        p.wm.copy_from_slice(&model.mod_w);
        self.net.refresh()?;
        if !model.gated.is_empty() {
            let g = &model.gated;
            self.net.set_gated(&g.channels, &g.electrical_g())?;
        }
        Ok(())
    }

    /// Number of neurons.
    pub fn len(&self) -> usize {
        self.net.len()
    }

    /// True for a network without neurons (never, after `build`).
    pub fn is_empty(&self) -> bool {
        self.net.is_empty()
    }

    /// Number of inputs.
    pub fn inputs(&self) -> usize {
        self.net.input_names().len()
    }

    /// `len` copies of the initial state.
    pub fn batch(&self, len: usize) -> Batch {
        Batch {
            state: self.net.batch_state(len),
        }
    }

    /// One step of every state; `x[k * inputs + m]` is input m of state k.
    pub fn step(&self, b: &mut Batch, x: &[f64]) {
        self.net.step_batch(&mut b.state, x);
    }

    /// `y` of every state, neuron-major (`y[i * b.len() + k]`).
    pub fn y<'a>(&self, b: &'a Batch) -> &'a [f64] {
        b.state.y()
    }

    /// `h`, `y`, `a` of every state, neuron-major, in place.
    pub fn views<'a>(&self, b: &'a Batch) -> (&'a [f64], &'a [f64], &'a [f64]) {
        (b.state.h(), b.state.y(), b.state.a())
    }

    /// The slow gates of every state, slot-major (`z[slot * b.len() + k]`).
    pub fn gates<'a>(&self, b: &'a Batch) -> &'a [f64] {
        b.state.gates()
    }

    /// Copies `h`, `y`, `a` of every state into neuron-major slices of
    /// length `len() * b.len()`.
    pub fn read(&self, b: &Batch, h: &mut [f64], y: &mut [f64], a: &mut [f64]) {
        h.copy_from_slice(b.state.h());
        y.copy_from_slice(b.state.y());
        a.copy_from_slice(b.state.a());
    }
}

impl Batch {
    /// Number of states.
    pub fn len(&self) -> usize {
        self.state.len()
    }

    /// True for an empty batch.
    pub fn is_empty(&self) -> bool {
        self.state.is_empty()
    }
}
