//! Gated ion channels compiled and stepped, and the step of a network
//! with channels or electrical synapses (docs/model.md, "Electrical
//! synapses and gated channels").
//!
//! [`Gated`] holds every channel by neuron (gates `b` and `c` with a slot
//! of the state: a [`BatchState`] of such a network carries each slow
//! gate's value, `gate[slot * len + k]`) and the electrical synapses.
//! Such a network steps each state on its own through the portable
//! arithmetic of the kernel (`row_sums`, `eq5`, `mod_chunk`, the same
//! operations in the same order as the row classes), the channel and
//! electrical terms added to each neuron's numerator and conductance. A
//! network without them never comes here.

use std::collections::HashMap;

use super::electrical::{compile_electrical, electrical_terms};
use super::gated_rules::{Channel, Gated, SlowGate};
use super::kernel::{clip01, flush, output_factor};
use super::layout::Network;
use super::state::BatchState;
use crate::channels::GateSpec;
use crate::spec::NetworkSpec;

/// The channels and electrical synapses of `spec` (validated); `None`
/// without any.
pub(super) fn compile_gated(
    spec: &NetworkSpec,
    index: &HashMap<&str, usize>,
) -> Option<Box<Gated>> {
    if !spec.steps_per_state() {
        return None;
    }
    let mut g = Gated {
        channels: Vec::new(),
        electrical: compile_electrical(spec, index),
        init: Vec::new(),
        names: Vec::new(),
        coupled: vec![false; spec.neurons.len()],
        forward: spec.integrator == crate::channels::Integrator::ForwardEuler,
    };
    for (i, n) in spec.neurons.iter().enumerate() {
        for (j, c) in n.channels.iter().enumerate() {
            let mut slow = |z: &Option<GateSpec>, which: &str| {
                z.as_ref().map(|z| {
                    g.init.push(z.init.unwrap_or_else(|| z.steady(n.init)));
                    g.names.push(format!("{}.channel{}.{which}", n.name, j + 1));
                    SlowGate {
                        gate: z.clone(),
                        slot: g.init.len() as u32 - 1,
                    }
                })
            };
            let (b, c2) = (slow(&c.b, "b"), slow(&c.c, "c"));
            g.channels.push(Channel {
                neuron: i as u32,
                g: c.g,
                e: c.e,
                a: c.a.clone(),
                b,
                c: c2,
            });
            g.coupled[i] = true;
        }
    }
    for e in &g.electrical {
        g.coupled[e.from as usize] = true;
        g.coupled[e.to as usize] = true;
    }
    Some(Box::new(g))
}

/// A slow gate's step at membrane `h` (of the last step): backward Euler
/// `(tau_z z + dt z_inf) / (tau_z + dt)`, or forward Euler
/// `z + dt (z_inf - z) / tau_z` (`z_inf` where `tau_z` is 0).
#[inline]
fn gate_step(z: &GateSpec, value: f64, h: f64, dt: f64, forward: bool) -> f64 {
    let tau = z.tau(h);
    flush(if !forward {
        (tau * value + dt * z.steady(h)) / (tau + dt)
    } else if tau > 0.0 {
        value + dt * ((z.steady(h) - value) / tau)
    } else {
        z.steady(h)
    })
}

impl Network {
    /// True when the network has gated channels or electrical synapses
    /// (it then steps each state through the portable kernel; see `gated`).
    pub fn has_gated(&self) -> bool {
        self.gated.is_some()
    }

    /// The names of the slow gates (`neuron.channel<j>.<b|c>`), in the order of [`Network::gates`].
    pub fn gate_names(&self) -> Vec<&str> {
        self.gated
            .iter()
            .flat_map(|g| g.names.iter().map(|s| s.as_str()))
            .collect()
    }

    /// Every slow gate's value in `s`, in the order of [`Network::gate_names`].
    ///
    /// Panics if `s` is a state of another network.
    pub fn gates(&self, s: &super::State) -> Vec<f64> {
        assert_eq!(
            s.0.gate.len(),
            self.gate_slots(),
            "Network::gates: a state of another network"
        );
        s.0.gate.to_vec()
    }

    /// Sets the values of the gated channels and electrical synapses
    /// without recompiling (training updates them so): `channels` in the
    /// compiled order (neuron by neuron, each neuron's `[[neuron.channel]]`
    /// in file order), `electrical` the conductances of the
    /// `[[electrical]]` items in file order. Each must keep its channel's
    /// gates (which of `a`, `b`, `c` it has); the values are checked as
    /// the file's are, and a slow gate without an explicit `init` starts
    /// again at `z_inf(h_0)` of its new parameters.
    ///
    /// Panics if the counts or the gates present differ from the
    /// network's (a programming error, like a state of another network).
    pub fn set_gated(
        &mut self,
        channels: &[crate::ChannelSpec],
        electrical: &[f64],
    ) -> Result<(), crate::SpecError> {
        let Some(gt) = self.gated.as_deref_mut() else {
            assert!(
                channels.is_empty() && electrical.is_empty(),
                "set_gated: no gated parts"
            );
            return Ok(());
        };
        assert!(
            channels.len() == gt.channels.len() && electrical.len() == gt.electrical.len(),
            "set_gated: other channels or electrical synapses than the network's"
        );
        let (mut j, mut last) = (0, usize::MAX);
        for (number, (c, s)) in gt.channels.iter_mut().zip(channels).enumerate() {
            let i = c.neuron as usize;
            j = if last == i { j + 1 } else { 1 };
            last = i;
            let label = format!("{} channel {j}", self.names[i]);
            crate::channels_check::check_channel(s, || crate::ItemRef {
                kind: "neuron.channel",
                index: number,
                label: label.clone(),
            })?;
            assert!(
                c.a.is_some() == s.a.is_some()
                    && c.b.is_some() == s.b.is_some()
                    && c.c.is_some() == s.c.is_some(),
                "set_gated: a channel with other gates"
            );
            (c.g, c.e, c.a) = (s.g, s.e, s.a.clone());
            let h0 = self.params.init[i];
            for (z, spec) in [(&mut c.b, &s.b), (&mut c.c, &s.c)] {
                if let (Some(z), Some(spec)) = (z, spec) {
                    z.gate = spec.clone();
                    gt.init[z.slot as usize] = spec.init.unwrap_or_else(|| spec.steady(h0));
                }
            }
        }
        for (number, (e, &g)) in gt.electrical.iter_mut().zip(electrical).enumerate() {
            let (from, to) = (&self.names[e.from as usize], &self.names[e.to as usize]);
            crate::channels_check::CHANNEL_G.check(g, || crate::ItemRef {
                kind: "electrical",
                index: number,
                label: format!("{from} -> {to}"),
            })?;
            e.g = g;
        }
        Ok(())
    }

    /// The number of slow-gate values of one state.
    pub(super) fn gate_slots(&self) -> usize {
        self.gated.as_ref().map_or(0, |g| g.init.len())
    }

    /// The step of every state of a batch of a network with gated
    /// channels or electrical synapses.
    pub(super) fn step_gated(&self, gt: &Gated, b: &mut BatchState, x: &[f64]) {
        let (n, nb) = (self.len(), b.len);
        self.inputs_of_states(b, x);
        for k in 0..nb {
            self.gated_terms(gt, b, k);
            self.gated_membranes(gt, b, k);
            self.modulation_of_state(b, k);
            for i in 0..n {
                b.u[i * nb + k] = clip01(b.h[i * nb + k]);
            }
            for r in self.mods.iter().filter(|r| r.scaled) {
                let i = r.neuron as usize;
                b.u[i * nb + k] *= output_factor(r.k, b.a[i * nb + k], r.divide);
            }
        }
        self.history_of_states(b);
    }

    /// State `k`'s membranes of the last step into the scratch, and the
    /// electrical and channel terms (numerator, conductance) per neuron;
    /// the slow gates step from the last membranes.
    fn gated_terms(&self, gt: &Gated, b: &mut BatchState, k: usize) {
        let (nb, dt) = (b.len, self.dt);
        let sc = &mut b.scratch;
        for (i, h) in sc.h.iter_mut().enumerate() {
            *h = b.h[i * nb + k];
        }
        sc.num.fill(0.0);
        sc.g.fill(0.0);
        electrical_terms(&gt.electrical, &sc.h, &mut sc.num, &mut sc.g);
        for c in &gt.channels {
            let i = c.neuron as usize;
            let h = sc.h[i];
            let mut gc = c.g;
            if let Some(a) = &c.a {
                gc *= a.raised(a.steady(h));
            }
            for z in [&c.b, &c.c].into_iter().flatten() {
                let at = z.slot as usize * nb + k;
                let v = gate_step(&z.gate, b.gate[at], h, dt, gt.forward);
                b.gate[at] = v;
                gc *= z.gate.raised(v);
            }
            sc.num[i] = gc.mul_add(c.e, sc.num[i]);
            sc.g[i] += gc;
        }
    }

    /// Step 1 of every neuron of state `k` in the row classes'
    /// arithmetic, with the terms of [`Network::gated_terms`] added to
    /// `num` and `V y` of the coupled neurons.
    fn gated_membranes(&self, gt: &Gated, b: &mut BatchState, k: usize) {
        let (nb, dt, p) = (b.len, self.dt, &self.params);
        for i in 0..self.len() {
            let (s, e) = (self.row_ptr[i] as usize, self.row_ptr[i + 1] as usize);
            let (w, v) = (&p.w[s..e], &p.v[s..e]);
            let has_v = gt.forward || gt.coupled[i] || v.iter().any(|&v| v != 0.0);
            let tau = p.tau[i];
            let (row, num, vy) = self.row_of_state(i, (w, v), (tau, p.bias[i]), has_v, &b.u, nb, k);
            let (num, vy) = (num + b.scratch.num[i], vy + b.scratch.g[i]);
            let h = b.h[i * nb + k];
            b.h[i * nb + k] = if gt.forward {
                // validated: tau > 0
                flush(h + (dt / tau) * (num - (1.0 + vy) * h))
            } else {
                self.membrane_of_state(h, num, vy, &row, has_v, tau)
            };
        }
    }
}
