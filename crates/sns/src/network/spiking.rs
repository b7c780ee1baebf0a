//! Spiking neurons and synapses compiled and stepped (docs/model.md,
//! "Spiking neurons and synapses").
//!
//! A spiking synapse's conductance depends only on its presynaptic spike
//! train and on its time constant, delay and `increment / g_max`; so the
//! synapses that share those four share one *channel*: a trace `q` in
//! [0, 1] per state, with the synapse's conductance `g = g_max q`. Each
//! channel is one more column of the rows (after the inputs: columns
//! `[y; x; q; 0]`), and a synapse is one more entry of its target's row,
//! with `w = g_max e` and `v = g_max`: the membrane step of the kernel is
//! unchanged, and a population connected all to all costs one trace per
//! presynaptic neuron, not one per synapse.
//!
//! The per-state values (`BatchState::sp`, `sp[slot * len + k]`): the
//! spike flag (0 or 1) of every neuron in the last step, the threshold of
//! each spiking neuron, and the past spikes of each neuron that feeds
//! a delayed channel (a ring of `depth` steps). The traces live in their
//! columns of `BatchState::u`.

use std::collections::HashMap;

use super::kernel::flush;
use super::spiking_rules::Spiking;
use super::state::BatchState;
use crate::spec::NetworkSpec;

/// A channel's key: presynaptic neuron and the bits of tau_s, delay and jump.
type Key = (usize, u64, i64, u64);

impl Spiking {
    /// Channels (conductance traces) of the network.
    pub(super) fn channels(&self) -> usize {
        self.chan_from.len()
    }

    /// Values per state in `BatchState::sp`: the spike flags of every
    /// neuron (slots `0..n`, what [`super::Var::S`] reads), the thresholds,
    /// the ring of past spikes.
    pub(super) fn slots(&self) -> usize {
        self.n + self.neuron.len() + self.ring_neuron.len() * self.depth
    }

    /// The slot of spiking neuron `j`'s threshold.
    pub(super) fn theta_slot(&self, j: usize) -> usize {
        self.n + j
    }

    /// The slot of neuron `i`'s spike flag.
    pub(super) fn spike_slot(&self, i: usize) -> usize {
        i
    }

    fn ring_slot(&self, r: usize, step: usize) -> usize {
        self.n + self.neuron.len() + r * self.depth + step % self.depth
    }

    /// Step 0 of a spiking network: every threshold from `theta_{t-1}` and
    /// `h_{t-1}`, and every channel's trace decayed (in its column of `u`).
    pub(super) fn before(&self, b: &mut BatchState) {
        let nb = b.len;
        for (j, &i) in self.neuron.iter().enumerate() {
            let th = &mut b.sp[self.theta_slot(j) * nb..][..nb];
            let h = &b.h[i as usize * nb..][..nb];
            let (keep, gain, lt0, m) = (self.keep[j], self.gain[j], self.lt0[j], self.m[j]);
            for (th, &h) in th.iter_mut().zip(h) {
                *th = keep * *th + gain * (lt0 + m * h);
            }
        }
        for (c, &d) in self.chan_decay.iter().enumerate() {
            for q in &mut b.u[(self.col0 + c) * nb..][..nb] {
                *q = flush(*q * d);
            }
        }
    }

    /// The spikes of this step, after the membrane step: a spiking neuron
    /// with `h > theta` spikes, `h` becomes `reset` and `theta`
    /// `max(theta + increment, floor)`; every spike flag is set.
    pub(super) fn spikes(&self, b: &mut BatchState) {
        let nb = b.len;
        for (j, &i) in self.neuron.iter().enumerate() {
            let i = i as usize;
            let (reset, inc, floor) = (self.reset[j], self.increment[j], self.floor[j]);
            for k in 0..nb {
                let (it, is) = (self.theta_slot(j) * nb + k, self.spike_slot(i) * nb + k);
                let spiked = b.h[i * nb + k] > b.sp[it];
                if spiked {
                    b.h[i * nb + k] = reset;
                    b.sp[it] = (b.sp[it] + inc).max(floor);
                }
                b.sp[is] = if spiked { 1.0 } else { 0.0 };
            }
        }
    }

    /// After the outputs: this step's spikes into the ring (`step` = the
    /// steps before this one), then every channel whose presynaptic neuron
    /// spiked `delay` steps ago jumps: `q = min(q + jump, 1)`.
    pub(super) fn channels_jump(&self, b: &mut BatchState, step: u64) {
        let nb = b.len;
        let step = step as usize;
        if self.depth > 0 {
            for (r, &i) in self.ring_neuron.iter().enumerate() {
                let (src, dst) = (self.spike_slot(i as usize), self.ring_slot(r, step));
                for k in 0..nb {
                    b.sp[dst * nb + k] = b.sp[src * nb + k];
                }
            }
        }
        for c in 0..self.channels() {
            let d = self.chan_delay[c] as usize;
            let from = if d == 0 {
                self.spike_slot(self.chan_from[c] as usize)
            } else {
                self.ring_slot(self.chan_ring[c] as usize, step + self.depth - d)
            };
            let jump = self.chan_jump[c];
            for k in 0..nb {
                if b.sp[from * nb + k] != 0.0 {
                    let q = &mut b.u[(self.col0 + c) * nb + k];
                    *q = (*q + jump).min(1.0);
                }
            }
        }
    }
}

/// The spiking part of `spec` (validated) at time step `dt` with `cols`
/// columns before the channels (`n + inputs`), and the row entries of its
/// synapses: `(to, column, w, v)` in file order. `None` without spiking.
#[allow(clippy::type_complexity)]
pub(super) fn compile_spiking(
    spec: &NetworkSpec,
    index: &HashMap<&str, usize>,
    dt: f64,
    cols: usize,
) -> Option<(Box<Spiking>, Vec<(usize, u32, f64, f64)>)> {
    if !spec.has_spiking() {
        return None;
    }
    let mut sp = Spiking {
        col0: cols,
        n: spec.neurons.len(),
        ..Default::default()
    };
    for (i, n) in spec.neurons.iter().enumerate() {
        let Some(s) = &n.spike else { continue };
        let den = s.tau_theta + dt * s.leak;
        sp.neuron.push(i as u32);
        sp.keep.push(s.tau_theta / den);
        sp.gain.push(dt / den);
        sp.lt0.push(s.leak * s.theta0);
        sp.m.push(s.m);
        sp.reset.push(s.reset);
        sp.increment.push(s.increment);
        sp.floor.push(s.floor.unwrap_or(f64::NEG_INFINITY));
        sp.theta0.push(s.theta0);
    }
    let mut chan_of: HashMap<Key, usize> = HashMap::new();
    let mut ring_of: HashMap<usize, u32> = HashMap::new();
    let mut entries = Vec::new();
    for s in &spec.spiking_synapses {
        if s.g_max == 0.0 {
            continue; // no conductance at all: nothing to step
        }
        let (from, to) = (index[s.from.as_str()], index[s.to.as_str()]);
        let jump = s.increment() / s.g_max;
        let key = (from, s.tau_s.to_bits(), s.delay, jump.to_bits());
        let c = *chan_of.entry(key).or_insert_with(|| {
            sp.chan_from.push(from as u32);
            sp.chan_delay.push(s.delay as u32);
            sp.chan_decay.push(s.tau_s / (s.tau_s + dt));
            sp.chan_jump.push(jump);
            let ring = if s.delay > 0 {
                let next = ring_of.len() as u32;
                let r = *ring_of.entry(from).or_insert(next);
                if r == next {
                    sp.ring_neuron.push(from as u32);
                }
                sp.depth = sp.depth.max(s.delay as usize + 1);
                r
            } else {
                u32::MAX
            };
            sp.chan_ring.push(ring);
            sp.chan_from.len() - 1
        });
        entries.push((to, (cols + c) as u32, s.g_max * s.e, s.g_max));
    }
    Some((Box::new(sp), entries))
}

impl super::Network {
    /// True when the network has spiking neurons or spiking synapses.
    pub fn has_spiking(&self) -> bool {
        self.spiking.is_some()
    }

    /// Number of spiking synapse entries after merging duplicates.
    pub fn spiking_synapse_count(&self) -> usize {
        let Some(sp) = &self.spiking else { return 0 };
        self.col.iter().filter(|&&c| c as usize >= sp.col0).count()
    }

    /// Every neuron's firing threshold in `s`: theta of a spiking neuron,
    /// +infinity for a neuron that does not spike.
    ///
    /// Panics if `s` is a state of another network.
    pub fn thresholds(&self, s: &super::State) -> Vec<f64> {
        let mut out = vec![f64::INFINITY; self.len()];
        let Some(sp) = &self.spiking else { return out };
        assert_eq!(
            s.0.sp.len(),
            sp.slots(),
            "Network::thresholds: a state of another network"
        );
        for (j, &i) in sp.neuron.iter().enumerate() {
            out[i as usize] = s.0.sp[sp.theta_slot(j)];
        }
        out
    }

    /// The conductance of every spiking synapse entry of neuron `to`'s
    /// row in `s`, summed: `sum g_max q` over its channels (0 without any).
    ///
    /// Panics if `to` is not a neuron or `s` is a state of another network.
    pub fn spike_conductance(&self, s: &super::State, to: usize) -> f64 {
        let Some(sp) = &self.spiking else { return 0.0 };
        let r = self.row(to);
        r.cols
            .iter()
            .zip(r.entries)
            .filter(|(&c, _)| c as usize >= sp.col0)
            .map(|(&c, e)| self.params.v[e] * s.0.u[c as usize])
            .sum()
    }
}
