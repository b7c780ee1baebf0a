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

use std::collections::HashMap;

use serde::{Deserialize, Serialize};

use crate::error::{ItemRef, SpecError};
use crate::rules::Rule;
use crate::spec::NetworkSpec;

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

const NONNEG: fn(f64) -> bool = |v| v >= 0.0;
const ANY: fn(f64) -> bool = |_| true;

/// The rules of a gate's fields, by gate (`a`, `b`, `c`): the field names
/// carry the gate so that an error names it.
const GATE_RULES: [[Rule; 6]; 3] = [
    gate_rules(["a.k", "a.slope", "a.e", "a.pow", "a.tau_max", "a.init"]),
    gate_rules(["b.k", "b.slope", "b.e", "b.pow", "b.tau_max", "b.init"]),
    gate_rules(["c.k", "c.slope", "c.e", "c.pow", "c.tau_max", "c.init"]),
];

const fn gate_rules(f: [&'static str; 6]) -> [Rule; 6] {
    [
        Rule::new(f[0], |v| v > 0.0, "must be > 0"),
        Rule::new(f[1], ANY, "must be finite"),
        Rule::new(f[2], ANY, "must be finite"),
        Rule::new(f[3], NONNEG, "must be >= 0"),
        Rule::new(f[4], NONNEG, "must be >= 0 s"),
        Rule::new(f[5], |v| (0.0..=1.0).contains(&v), "must be in [0, 1]"),
    ]
}
const CHANNEL_G: Rule = Rule::new("g", NONNEG, "must be >= 0");
const CHANNEL_E: Rule = Rule::new("e", ANY, "must be finite");
/// Forward Euler divides by tau and by the gates' time constants.
const FORWARD_TAU: Rule = Rule::new(
    "tau",
    |v| v > 0.0,
    "must be > 0 s with integrator = \"forward_euler\"",
);
const FORWARD_TAU_MAX: [Rule; 2] = [
    Rule::new(
        "b.tau_max",
        |v| v > 0.0,
        "must be > 0 s with integrator = \"forward_euler\"",
    ),
    Rule::new(
        "c.tau_max",
        |v| v > 0.0,
        "must be > 0 s with integrator = \"forward_euler\"",
    ),
];
/// Gate `a` is instantaneous: no `tau_max`, no `init`.
const A_TAU: Rule = Rule::new(
    "a.tau_max",
    |v| v == 0.0,
    "must be 0 (gate a is instantaneous)",
);

/// The channels of every neuron, then the electrical synapses (after the
/// neurons have passed their checks; `index`: name to position).
pub(crate) fn check(spec: &NetworkSpec, index: &HashMap<&str, usize>) -> Result<(), SpecError> {
    let mut number = 0;
    for n in &spec.neurons {
        for (j, c) in n.channels.iter().enumerate() {
            let item = || ItemRef {
                kind: "neuron.channel",
                index: number,
                label: format!("{} channel {}", n.name, j + 1),
            };
            check_channel(c, item)?;
            if spec.integrator == Integrator::ForwardEuler {
                for (gi, z) in [&c.b, &c.c].into_iter().enumerate() {
                    if let Some(z) = z {
                        FORWARD_TAU_MAX[gi].check(z.tau_max, item)?;
                    }
                }
            }
            number += 1;
        }
    }
    if spec.integrator == Integrator::ForwardEuler {
        for (i, n) in spec.neurons.iter().enumerate() {
            FORWARD_TAU.check(n.tau, || ItemRef {
                kind: "neuron",
                index: i,
                label: n.name.clone(),
            })?;
        }
    }
    for (i, s) in spec.electrical.iter().enumerate() {
        let item = || ItemRef {
            kind: "electrical",
            index: i,
            label: format!("{} -> {}", s.from, s.to),
        };
        for (field, name) in [("from", &s.from), ("to", &s.to)] {
            if !index.contains_key(name.as_str()) {
                return Err(SpecError::UnknownNeuron {
                    item: item(),
                    field,
                    name: name.clone(),
                });
            }
        }
        if s.from == s.to {
            return Err(SpecError::BadName {
                item: item(),
                field: "to",
                name: format!(
                    "{} (an electrical synapse joins two different neurons)",
                    s.to
                ),
            });
        }
        CHANNEL_G.check(s.g, item)?;
    }
    Ok(())
}

fn check_channel(c: &ChannelSpec, item: impl Fn() -> ItemRef) -> Result<(), SpecError> {
    CHANNEL_G.check(c.g, &item)?;
    CHANNEL_E.check(c.e, &item)?;
    for (gi, gate) in [&c.a, &c.b, &c.c].into_iter().enumerate() {
        let Some(z) = gate else { continue };
        let r = &GATE_RULES[gi];
        r[0].check(z.k, &item)?;
        r[1].check(z.slope, &item)?;
        r[2].check(z.e, &item)?;
        r[3].check(z.pow, &item)?;
        r[4].check(z.tau_max, &item)?;
        if gi == 0 {
            A_TAU.check(z.tau_max, &item)?;
            if let Some(v) = z.init {
                return Err(Rule::new(
                    "a.init",
                    |_| false,
                    "must be absent (gate a is instantaneous)",
                )
                .error(item(), v));
            }
        } else if let Some(v) = z.init {
            r[5].check(v, &item)?;
        }
    }
    Ok(())
}

impl NetworkSpec {
    /// `Ok` without gated channels and electrical synapses; else the
    /// refusal of gradient training naming every one (`train` calls it).
    pub fn refuse_gated(&self) -> Result<(), SpecError> {
        let mut items: Vec<String> = Vec::new();
        for n in &self.neurons {
            for j in 0..n.channels.len() {
                items.push(format!("neuron {:?} channel {}", n.name, j + 1));
            }
        }
        for (i, e) in self.electrical.iter().enumerate() {
            items.push(format!("electrical #{} ({} -> {})", i + 1, e.from, e.to));
        }
        if self.integrator == Integrator::ForwardEuler {
            items.push("integrator = \"forward_euler\"".to_string());
        }
        match items.len() {
            0 => Ok(()),
            1 => Err(SpecError::NotDifferentiableGated {
                items: format!("{} is", items[0]),
            }),
            _ => Err(SpecError::NotDifferentiableGated {
                items: format!("{} are", items.join(", ")),
            }),
        }
    }

    /// True when a neuron has a gated channel or the network an
    /// electrical synapse.
    pub fn has_gated(&self) -> bool {
        !self.electrical.is_empty() || self.neurons.iter().any(|n| !n.channels.is_empty())
    }

    /// True when the network steps outside the row-class kernel: with
    /// gated channels, electrical synapses or forward Euler.
    pub fn steps_per_state(&self) -> bool {
        self.has_gated() || self.integrator == Integrator::ForwardEuler
    }

    /// Adds an electrical synapse between `from` and `to`.
    pub fn add_electrical(&mut self, from: &str, to: &str, g: f64, rectified: bool) {
        self.electrical.push(ElectricalSpec {
            from: from.into(),
            to: to.into(),
            g,
            rectified,
        });
    }
}
