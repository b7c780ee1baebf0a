//! The one place that touches the engine: build and refresh a compiled
//! network, step a batch, read `h`, `y`, `a` of every state.
//!
//! Everything else in this crate is written against [`Engine`] and
//! [`Batch`], so a change of the engine's internals is a change here only.
//! Layout of what [`Engine::read`] fills: neuron-major, `v[i * len + k]` is
//! neuron `i` of state `k` (the engine's batch layout).

use sns::{BatchState, Network, NetworkSpec, SpecError};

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

    /// Makes the compiled network follow `spec` after a parameter update
    /// (same neurons, links and delays; new values). Today the engine has no
    /// in-place refresh, so this recompiles, which re-derives every cached
    /// value (z0, "row has no V", "neuron is modulated").
    pub fn refresh(&mut self, spec: &NetworkSpec) -> Result<(), SpecError> {
        self.net = sns::compile(spec, self.net.dt())?;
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
