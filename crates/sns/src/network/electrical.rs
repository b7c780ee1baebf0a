//! Electrical synapses compiled and stepped (docs/model.md, "Electrical
//! synapses and gated channels"): each one adds `g h_other` to the
//! numerator and `g` to the conductance of both of its neurons, from the
//! membranes of the last step; a rectified one only while
//! `h_from > h_to`. The membrane step then treats the neuron's own `-g h`
//! implicitly, like a synaptic conductance.

use std::collections::HashMap;

use super::gated_rules::Electrical;
use crate::spec::NetworkSpec;

/// The electrical synapses of `spec` (validated), in file order.
pub(super) fn compile_electrical(
    spec: &NetworkSpec,
    index: &HashMap<&str, usize>,
) -> Vec<Electrical> {
    spec.electrical
        .iter()
        .map(|e| Electrical {
            from: index[e.from.as_str()] as u32,
            to: index[e.to.as_str()] as u32,
            g: e.g,
            rectified: e.rectified,
        })
        .collect()
}

/// Adds every synapse's terms to `num` and `g` (per neuron) from the
/// membranes `h` of the last step, in file order.
pub(super) fn electrical_terms(syn: &[Electrical], h: &[f64], num: &mut [f64], g: &mut [f64]) {
    for s in syn {
        let (i, j) = (s.from as usize, s.to as usize);
        let forward = h[i].partial_cmp(&h[j]) == Some(std::cmp::Ordering::Greater);
        if s.rectified && !forward {
            continue;
        }
        num[j] = s.g.mul_add(h[i], num[j]);
        g[j] += s.g;
        num[i] = s.g.mul_add(h[j], num[i]);
        g[i] += s.g;
    }
}
