//! The checks of spiking neurons and synapses (docs/model.md, "Spiking
//! neurons and synapses"), and the builder methods of [`NetworkSpec`] for
//! them; the description itself is in `spiking`.

use std::collections::HashMap;

use crate::error::{ItemRef, SpecError};
use crate::rules::Rule;
use crate::spec::NetworkSpec;
use crate::spiking::MAX_SPIKE_DELAY;
const THETA0: Rule = Rule::new("theta0", |_| true, "must be finite");
const TAU_THETA: Rule = Rule::new("tau_theta", |v| v > 0.0, "must be > 0 s");
const M: Rule = Rule::new("m", |_| true, "must be finite");
const RESET: Rule = Rule::new("reset", |_| true, "must be finite");
const LEAK: Rule = Rule::new("leak", |v| v >= 0.0, "must be >= 0");
const INCREMENT: Rule = Rule::new("increment", |_| true, "must be finite");
const FLOOR: Rule = Rule::new("floor", |_| true, "must be finite");
const G_MAX: Rule = Rule::new("g_max", |v| v >= 0.0, "must be >= 0");
const E: Rule = Rule::new("e", |_| true, "must be finite");
const TAU_S: Rule = Rule::new("tau_s", |v| v > 0.0, "must be > 0 s");
const G_INCREMENT: Rule = Rule::new("increment", |v| v >= 0.0, "must be >= 0");

impl NetworkSpec {
    /// True when a neuron spikes or a spiking synapse exists.
    pub fn has_spiking(&self) -> bool {
        !self.spiking_synapses.is_empty() || self.neurons.iter().any(|n| n.spike.is_some())
    }

    /// `Ok` without spiking neurons and synapses; else the refusal of
    /// gradient training naming every spiking neuron and synapse.
    pub fn refuse_spiking(&self) -> Result<(), SpecError> {
        let mut items: Vec<String> = self
            .neurons
            .iter()
            .filter(|n| n.spike.is_some())
            .map(|n| format!("spiking neuron {:?}", n.name))
            .collect();
        for (i, s) in self.spiking_synapses.iter().enumerate() {
            items.push(format!(
                "spiking_synapse #{} ({} -> {})",
                i + 1,
                s.from,
                s.to
            ));
        }
        match items.len() {
            0 => Ok(()),
            1 => Err(SpecError::SpikesNotDifferentiable {
                what: format!("{} is", items[0]),
            }),
            _ => Err(SpecError::SpikesNotDifferentiable {
                what: format!("{} are", items.join(", ")),
            }),
        }
    }
}

/// The checks of every `spike` table and `[[spiking_synapse]]` (after the
/// neurons and links passed theirs; `index`: name to position).
pub(crate) fn check(spec: &NetworkSpec, index: &HashMap<&str, usize>) -> Result<(), SpecError> {
    for (i, n) in spec.neurons.iter().enumerate() {
        let Some(s) = &n.spike else { continue };
        let item = || ItemRef {
            kind: "neuron",
            index: i,
            label: n.name.clone(),
        };
        for (rule, v) in [
            (THETA0, s.theta0),
            (TAU_THETA, s.tau_theta),
            (M, s.m),
            (RESET, s.reset),
            (LEAK, s.leak),
            (INCREMENT, s.increment),
        ] {
            rule.check(v, item)?;
        }
        if let Some(f) = s.floor {
            FLOOR.check(f, item)?;
        }
    }
    for (i, s) in spec.spiking_synapses.iter().enumerate() {
        let item = ItemRef {
            kind: "spiking_synapse",
            index: i,
            label: format!("{} -> {}", s.from, s.to),
        };
        for (field, name) in [("from", &s.from), ("to", &s.to)] {
            if !index.contains_key(name.as_str()) {
                return Err(SpecError::UnknownNeuron {
                    item,
                    field,
                    name: name.clone(),
                });
            }
        }
        if spec.neurons[index[s.from.as_str()]].spike.is_none() {
            return Err(SpecError::Spiking {
                item,
                field: "from",
                message: format!(
                    "from = {:?} is not a spiking neuron (give it a `spike` table)",
                    s.from
                ),
            });
        }
        for (rule, v) in [(G_MAX, s.g_max), (E, s.e), (TAU_S, s.tau_s)] {
            rule.check(v, || item.clone())?;
        }
        G_INCREMENT.check(s.increment(), || item.clone())?;
        if !(0..=MAX_SPIKE_DELAY).contains(&s.delay) {
            return Err(SpecError::Spiking {
                item,
                field: "delay",
                message: format!(
                    "delay = {} is not allowed (whole steps, 0 to {MAX_SPIKE_DELAY})",
                    s.delay
                ),
            });
        }
    }
    if spec.has_spiking() && spec.has_plasticity() {
        let item = ItemRef {
            kind: if spec.plasticity.is_empty() {
                "short_term"
            } else {
                "plasticity"
            },
            index: 0,
            label: String::new(),
        };
        return Err(SpecError::Spiking {
            item,
            field: "from",
            message: "plasticity is not supported in a network with spiking neurons or synapses"
                .into(),
        });
    }
    Ok(())
}
