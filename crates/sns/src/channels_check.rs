//! The checks of electrical synapses, gated channels and the integrator
//! (docs/model.md, "Electrical synapses and gated channels"), and the
//! builder methods of [`NetworkSpec`] for them; the description itself is
//! in `channels`.

use std::collections::HashMap;

use crate::channels::{ChannelSpec, ElectricalSpec, Integrator};
use crate::error::{ItemRef, SpecError};
use crate::rules::Rule;
use crate::spec::NetworkSpec;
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
pub(crate) const CHANNEL_G: Rule = Rule::new("g", NONNEG, "must be >= 0");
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

pub(crate) fn check_channel(c: &ChannelSpec, item: impl Fn() -> ItemRef) -> Result<(), SpecError> {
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
