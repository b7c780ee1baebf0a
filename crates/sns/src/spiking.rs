//! Spiking neurons and spiking synapses in the network description
//! (docs/model.md, "Spiking neurons and synapses"): a neuron becomes
//! spiking with a `spike = { .. }` table (an adaptive threshold, SNS-Toolbox
//! 1.5's `SpikingNeuron`), and `[[spiking_synapse]]` entries are
//! conductances that jump at each presynaptic spike (after a delay in whole
//! steps) and decay with their own time constant. The checks of every
//! field are here; the compiled form and its step are in
//! `network::spiking`.

use serde::{Deserialize, Serialize};

fn is_zero(x: &f64) -> bool {
    *x == 0.0 && x.is_sign_positive()
}
fn is_one(x: &f64) -> bool {
    *x == 1.0
}
fn one() -> f64 {
    1.0
}
fn is_zero_i(x: &i64) -> bool {
    *x == 0
}

/// The adaptive threshold of a spiking neuron (normalized units, like `h`).
///
/// Each step `theta` moves by the backward-Euler step of
/// `tau_theta dtheta/dt = leak (theta0 - theta) + m h`; the neuron spikes
/// when `h > theta`, and then `h` becomes `reset` and `theta` becomes
/// `max(theta + increment, floor)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpikeSpec {
    /// Baseline and initial threshold theta_0.
    pub theta0: f64,
    /// Threshold time constant (s, > 0).
    pub tau_theta: f64,
    /// Proportionality constant m: how the membrane moves the threshold
    /// (m > 0 adapts: the rate falls under constant input). Default 0.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub m: f64,
    /// The membrane state after a spike. Default 0.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub reset: f64,
    /// Leak rate of the threshold toward theta_0 (>= 0). Default 1.
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub leak: f64,
    /// Added to the threshold at each spike. Default 0.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub increment: f64,
    /// Lowest threshold after a spike; none by default.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub floor: Option<f64>,
}

impl SpikeSpec {
    /// A threshold of baseline `theta0` and time constant `tau_theta` (s),
    /// m = 0, reset to 0, leak 1, no increment, no floor.
    pub fn new(theta0: f64, tau_theta: f64) -> Self {
        SpikeSpec {
            theta0,
            tau_theta,
            m: 0.0,
            reset: 0.0,
            leak: 1.0,
            increment: 0.0,
            floor: None,
        }
    }
}

/// A spiking synapse `from -> to`: its conductance `g` (relative to the
/// leak of `to`) decays as `tau_s dg/dt = -g` and, `delay` steps after
/// each spike of `from`, becomes `min(g + increment, g_max)`; it adds
/// `g (e - h)` to the membrane equation of `to`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpikingSynapseSpec {
    /// A spiking neuron.
    pub from: String,
    pub to: String,
    /// Largest conductance (>= 0, relative to the leak of `to`).
    pub g_max: f64,
    /// Reversal potential (normalized, like `h` of `to`).
    pub e: f64,
    /// Decay time constant of the conductance (s, > 0).
    pub tau_s: f64,
    /// Transmission delay in whole steps (>= 0). Default 0: the spike of
    /// this step raises `g`, which the membrane sees from the next step.
    #[serde(default, skip_serializing_if = "is_zero_i")]
    pub delay: i64,
    /// Conductance added at each spike (>= 0); default `g_max`, so a
    /// spike sets `g` to `g_max` (SNS-Toolbox 1.5's default).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub increment: Option<f64>,
}

impl SpikingSynapseSpec {
    /// The increment at each spike: `increment`, else `g_max`.
    pub fn increment(&self) -> f64 {
        self.increment.unwrap_or(self.g_max)
    }
}

/// Longest transmission delay in steps.
pub const MAX_SPIKE_DELAY: i64 = 1_000_000;
