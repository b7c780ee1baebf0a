//! Compiled gated channels and electrical synapses, as data (their
//! compilation and step are in `gated` and `electrical`; docs/model.md,
//! "Electrical synapses and gated channels").

use crate::channels::GateSpec;

/// One electrical synapse by neuron index.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Electrical {
    pub(super) from: u32,
    pub(super) to: u32,
    pub(super) g: f64,
    pub(super) rectified: bool,
}

/// A slow gate and its state slot.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct SlowGate {
    pub(super) gate: GateSpec,
    pub(super) slot: u32,
}

/// One channel of neuron `neuron`.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Channel {
    pub(super) neuron: u32,
    pub(super) g: f64,
    pub(super) e: f64,
    pub(super) a: Option<GateSpec>,
    pub(super) b: Option<SlowGate>,
    pub(super) c: Option<SlowGate>,
}

/// The channels (in neuron, then file order) and electrical synapses of a network.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Gated {
    pub(super) channels: Vec<Channel>,
    pub(super) electrical: Vec<Electrical>,
    /// Each slow gate's value before the first step, by slot.
    pub(super) init: Vec<f64>,
    /// Each slot's name, `neuron.channel<j>.<b|c>`.
    pub(super) names: Vec<String>,
    /// Neurons with a channel or an electrical synapse (always stepped
    /// in the conductance form).
    pub(super) coupled: Vec<bool>,
    /// Forward Euler (`integrator = "forward_euler"`).
    pub(super) forward: bool,
}
