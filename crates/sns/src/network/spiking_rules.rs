//! The compiled spiking part of a network, as data (its compilation and
//! step are in `spiking`; docs/model.md, "Spiking neurons and synapses").

/// The compiled spiking part of a network.
#[derive(Debug, Clone, Default)]
pub(super) struct Spiking {
    /// The spiking neurons, in file order.
    pub(super) neuron: Vec<u32>,
    /// Per spiking neuron: `tau_theta / (tau_theta + dt leak)`.
    pub(super) keep: Vec<f64>,
    /// Per spiking neuron: `dt / (tau_theta + dt leak)`.
    pub(super) gain: Vec<f64>,
    /// Per spiking neuron: `leak theta0`, `m`, `reset`, `increment`, `floor` (-inf for none).
    pub(super) lt0: Vec<f64>,
    pub(super) m: Vec<f64>,
    pub(super) reset: Vec<f64>,
    pub(super) increment: Vec<f64>,
    pub(super) floor: Vec<f64>,
    /// Per spiking neuron: theta_0, the initial threshold.
    pub(super) theta0: Vec<f64>,
    /// The first channel column (`n + inputs`).
    pub(super) col0: usize,
    /// Per channel: its presynaptic neuron, delay (steps), decay factor
    /// `tau_s / (tau_s + dt)` and jump `increment / g_max`.
    pub(super) chan_from: Vec<u32>,
    pub(super) chan_delay: Vec<u32>,
    pub(super) chan_decay: Vec<f64>,
    pub(super) chan_jump: Vec<f64>,
    /// Per channel: the ring slot of its presynaptic neuron (delayed channels only).
    pub(super) chan_ring: Vec<u32>,
    /// The neurons whose past spikes are kept, by ring slot.
    pub(super) ring_neuron: Vec<u32>,
    /// Steps kept per ring slot: the largest delay + 1 (0 without delays).
    pub(super) depth: usize,
    /// Neurons of the network.
    pub(super) n: usize,
}
