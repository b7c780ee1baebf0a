//! Electrical synapses and voltage-gated ion channels: their description
//! (`[[electrical]]`, `[[neuron.channel]]`) and its checks
//! (docs/model.md, "Electrical synapses and gated channels").
//!
//! A channel is SNS-Toolbox's gated ion channel in this project's
//! normalized units: conductance `g` (relative to the leak), reversal `e`,
//! and up to three gates `a` (instantaneous), `b` and `c` (with their own
//! voltage-dependent time constant); persistent sodium is a channel with
//! gates `a` (m) and `b` (h). An electrical synapse couples the membranes
//! of two neurons, both ways; a rectified one only while `h_from > h_to`.

use serde::{Deserialize, Serialize};

fn default_one() -> f64 {
    1.0
}
fn is_one(x: &f64) -> bool {
    *x == 1.0
}
fn is_zero(x: &f64) -> bool {
    *x == 0.0 && x.is_sign_positive()
}
fn is_false(b: &bool) -> bool {
    !*b
}

/// One gate of a channel: steady state `z_inf(h) = 1 / (1 + k exp(slope (e - h)))`,
/// time constant `tau_z(h) = tau_max z_inf(h) sqrt(k exp(slope (e - h)))`,
/// raised to `pow` in the channel's conductance.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GateSpec {
    /// k > 0 (default 1).
    #[serde(default = "default_one", skip_serializing_if = "is_one")]
    pub k: f64,
    /// Slope (per normalized unit; any sign, finite).
    pub slope: f64,
    /// Half-activation point (normalized units, finite).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub e: f64,
    /// Exponent >= 0 (default 1).
    #[serde(default = "default_one", skip_serializing_if = "is_one")]
    pub pow: f64,
    /// Largest time constant (s, >= 0) of gates `b` and `c`; 0 (and gate
    /// `a` always) follows `z_inf` within the step.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub tau_max: f64,
    /// Value before the first step, in [0, 1] (gates `b`, `c`); default
    /// `z_inf(h_0)`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub init: Option<f64>,
}

impl GateSpec {
    /// A gate of steady state `1 / (1 + k exp(slope (e - h)))`, power 1,
    /// instantaneous.
    pub fn new(k: f64, slope: f64, e: f64) -> Self {
        GateSpec {
            k,
            slope,
            e,
            pow: 1.0,
            tau_max: 0.0,
            init: None,
        }
    }
    /// Sets the largest time constant (s).
    pub fn tau_max(mut self, tau_max: f64) -> Self {
        self.tau_max = tau_max;
        self
    }
    /// `k exp(slope (e - h))`.
    #[inline]
    pub fn ratio(&self, h: f64) -> f64 {
        self.k * (self.slope * (self.e - h)).exp()
    }
    /// The steady state `z_inf(h)`.
    #[inline]
    pub fn steady(&self, h: f64) -> f64 {
        1.0 / (1.0 + self.ratio(h))
    }
    /// `z^pow`, the gate's factor in the channel's conductance: exactly
    /// `z` for pow 1 (and 1 for pow 0).
    #[inline]
    pub fn raised(&self, z: f64) -> f64 {
        if self.pow == 1.0 {
            z
        } else {
            z.powf(self.pow)
        }
    }
    /// The time constant `tau_z(h)` (s).
    #[inline]
    pub fn tau(&self, h: f64) -> f64 {
        let r = self.ratio(h);
        self.tau_max * (1.0 / (1.0 + r)) * r.sqrt()
    }
}

/// A voltage-gated ion channel of a neuron: conductance
/// `g a_inf(h)^pa b^pb c^pc` with reversal `e`; an absent gate is 1.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChannelSpec {
    /// Largest conductance relative to the leak (>= 0).
    pub g: f64,
    /// Reversal potential (normalized units).
    pub e: f64,
    /// Instantaneous gate (SNS-Toolbox's A, persistent sodium's m).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub a: Option<GateSpec>,
    /// Slow gate (SNS-Toolbox's B, persistent sodium's h).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub b: Option<GateSpec>,
    /// Second slow gate (SNS-Toolbox's C).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub c: Option<GateSpec>,
}

impl ChannelSpec {
    /// A persistent-sodium channel: activation `m` (instantaneous) and
    /// inactivation `h` (slow).
    pub fn persistent_sodium(g: f64, e: f64, m: GateSpec, h: GateSpec) -> Self {
        ChannelSpec {
            g,
            e,
            a: Some(m),
            b: Some(h),
            c: None,
        }
    }
}

/// An electrical synapse (gap junction) of conductance `g` (relative to
/// the leak) between `from` and `to`: each neuron's numerator gets
/// `g h_other` and its conductance `g`. A rectified one conducts only
/// while `h_from > h_to` (at the last step).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ElectricalSpec {
    pub from: String,
    pub to: String,
    /// Conductance relative to the leak (>= 0).
    pub g: f64,
    /// Conducts only from `from` to `to` (default false).
    #[serde(default, skip_serializing_if = "is_false")]
    pub rectified: bool,
}

/// How the membranes and slow gates are stepped (docs/model.md,
/// "Electrical synapses and gated channels").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// The implicit step of docs/model.md: stable at every dt.
    #[default]
    BackwardEuler,
    /// SNS-Toolbox's explicit step `h += dt/tau (num - g h)` (and
    /// `z += dt (z_inf - z) / tau_z` for the slow gates), all from the last
    /// step: reproduces its simulation; stable only for `dt` well below
    /// `tau / g`. Needs every `tau > 0` and every slow gate's `tau_max > 0`.
    ForwardEuler,
}

impl Integrator {
    pub(crate) fn is_default(&self) -> bool {
        *self == Integrator::BackwardEuler
    }
}
