//! Plasticity compiled and stepped (docs/model.md, "Plasticity").
//!
//! [`Plastic`] holds the rules of a network with `[[short_term]]` or
//! `[[plasticity]]` entries, by index: the synapse entry a short-term rule
//! scales, the parameter a long-term rule sets, and the neurons of its
//! factors. The learned values are state: a [`BatchState`] of such a
//! network carries, per state, each rule's value `theta` and trace `e` and
//! each short-term rule's `u` and `x` (`pl[slot * len + k]`).
//!
//! A network with plasticity steps each state on its own through the
//! portable arithmetic of the kernel (`row_sums`, `eq5`, `mod_chunk`, the
//! same operations in the same order), with that state's effective
//! parameters: so a rule of learning rate 0 steps bit for bit like the
//! network without it. A network without plasticity never comes here.

use std::collections::HashMap;

use super::kernel::{clip01, flush, output_factor};
use super::layout::Network;
use super::plastic_rules::{Ltp, Plastic, Stp, Target};
use super::state::BatchState;
use crate::plasticity::PlasticParam;
use crate::spec::NetworkSpec;

impl Network {
    /// The start value of long-term rule `r`: the parameter in [`super::Params`].
    pub(super) fn start_value(&self, r: &Ltp) -> f64 {
        let p = &self.params;
        match &r.target {
            Target::Neurons(PlasticParam::K, n) => p.k[n[0] as usize],
            Target::Neurons(PlasticParam::Tau, n) => p.tau[n[0] as usize],
            Target::Neurons(_, n) => p.bias[n[0] as usize],
            Target::Entry(PlasticParam::V, e) => p.v[*e as usize],
            Target::Entry(_, e) => p.w[*e as usize],
        }
    }

    /// The initial plastic values of one state, by slot.
    pub(super) fn plastic_start(&self) -> Vec<f64> {
        let Some(pl) = &self.plastic else {
            return Vec::new();
        };
        let mut v = vec![0.0; pl.slots()];
        for (r, rule) in pl.ltp.iter().enumerate() {
            v[pl.theta(r)] = self.start_value(rule);
            v[pl.trace(r)] = rule.trace;
        }
        for (j, s) in pl.stp.iter().enumerate() {
            v[pl.u(j)] = s.base;
            v[pl.x(j)] = 1.0;
        }
        v
    }

    /// Rule `r`'s value and trace in state `k` of `b`.
    pub(super) fn rule_values(&self, b: &BatchState, r: usize, k: usize) -> (f64, f64) {
        let pl = self.plastic.as_ref().expect("a network with plasticity");
        let len = b.len;
        (b.pl[pl.theta(r) * len + k], b.pl[pl.trace(r) * len + k])
    }

    /// Sets rule `r`'s value in state `k` of `b`.
    pub(super) fn set_rule_value(&self, b: &mut BatchState, r: usize, k: usize, theta: f64) {
        let pl = self.plastic.as_ref().expect("a network with plasticity");
        let len = b.len;
        b.pl[pl.theta(r) * len + k] = theta;
    }

    /// The step of every state of a batch of a network with plasticity.
    pub(super) fn step_plastic(&self, pl: &Plastic, b: &mut BatchState, x: &[f64]) {
        self.inputs_of_states(b, x);
        for k in 0..b.len {
            self.short_term(pl, b, k);
            self.effective(pl, b, k);
            self.membranes(b, k);
            self.modulation_of_state(b, k);
            self.outputs(b, k);
            self.learn(pl, b, k);
        }
        self.history_of_states(b);
    }

    /// Step 0: u and x of every short-term rule from the presynaptic y_{t-1}.
    fn short_term(&self, pl: &Plastic, b: &mut BatchState, k: usize) {
        let (nb, dt) = (b.len, self.dt);
        for (j, s) in pl.stp.iter().enumerate() {
            let p = clip01(b.u[s.pre as usize * nb + k]);
            let (iu, ix) = (pl.u(j) * nb + k, pl.x(j) * nb + k);
            let fp = s.fac * p;
            let u = (s.tau_f * b.pl[iu] + dt * (s.base + fp)) / (s.tau_f + dt * (1.0 + fp));
            let dp = s.dep * p * u;
            let xr = (s.tau_d * b.pl[ix] + dt) / (s.tau_d + dt * (1.0 + dp));
            b.pl[iu] = u;
            b.pl[ix] = xr;
        }
    }

    /// State `k`'s effective parameters into the batch's scratch: the
    /// network's, the learned values over them, then the short-term
    /// factors `s = (u / base) x` on the entries' `w` and `v`.
    fn effective(&self, pl: &Plastic, b: &mut BatchState, k: usize) {
        let (p, nb) = (&self.params, b.len);
        let sc = &mut b.scratch;
        sc.w.copy_from_slice(&p.w);
        sc.v.copy_from_slice(&p.v);
        sc.tau.copy_from_slice(&p.tau);
        sc.bias.copy_from_slice(&p.bias);
        sc.k.copy_from_slice(&p.k);
        for (r, rule) in pl.ltp.iter().enumerate() {
            let theta = b.pl[pl.theta(r) * nb + k];
            match &rule.target {
                Target::Neurons(param, neurons) => {
                    let dst = match param {
                        PlasticParam::K => &mut sc.k,
                        PlasticParam::Tau => &mut sc.tau,
                        _ => &mut sc.bias,
                    };
                    for &i in neurons {
                        dst[i as usize] = theta;
                    }
                }
                Target::Entry(PlasticParam::V, e) => sc.v[*e as usize] = theta,
                Target::Entry(_, e) => sc.w[*e as usize] = theta,
            }
        }
        for (j, s) in pl.stp.iter().enumerate() {
            let f = (b.pl[pl.u(j) * nb + k] / s.base) * b.pl[pl.x(j) * nb + k];
            let e = s.entry as usize;
            sc.w[e] *= f;
            sc.v[e] *= f;
        }
    }

    /// Step 1 (Eqs 2-5) of every neuron of state `k`, with the scratch's
    /// parameters, in the row classes' arithmetic.
    fn membranes(&self, b: &mut BatchState, k: usize) {
        let nb = b.len;
        let sc = &b.scratch;
        for i in 0..self.len() {
            let (s, e) = (self.row_ptr[i] as usize, self.row_ptr[i + 1] as usize);
            let (w, v) = (&sc.w[s..e], &sc.v[s..e]);
            let has_v = v.iter().any(|&v| v != 0.0);
            let tau = sc.tau[i];
            let (row, num, vy) =
                self.row_of_state(i, (w, v), (tau, sc.bias[i]), has_v, &b.u, nb, k);
            let h = b.h[i * nb + k];
            b.h[i * nb + k] = self.membrane_of_state(h, num, vy, &row, has_v, tau);
        }
    }

    /// Step 3 (Eqs 1 and 6) of state `k`, with its effective k.
    fn outputs(&self, b: &mut BatchState, k: usize) {
        let nb = b.len;
        for i in 0..self.len() {
            b.u[i * nb + k] = clip01(b.h[i * nb + k]);
        }
        for r in &self.mods {
            let i = r.neuron as usize;
            let kk = b.scratch.k[i];
            if kk > 0.0 {
                b.u[i * nb + k] *= output_factor(kk, b.a[i * nb + k], r.divide);
            }
        }
    }

    /// Step 5: every long-term rule's trace and value from the outputs y_t.
    fn learn(&self, pl: &Plastic, b: &mut BatchState, k: usize) {
        let (nb, dt) = (b.len, self.dt);
        let y = |b: &BatchState, i: Option<u32>| i.map(|i| b.u[i as usize * nb + k]);
        for (r, rule) in pl.ltp.iter().enumerate() {
            let q = match (y(b, rule.pre), y(b, rule.post)) {
                (Some(a), Some(c)) => a * c,
                (Some(a), None) | (None, Some(a)) => a,
                (None, None) => 1.0,
            };
            let m = y(b, rule.up).unwrap_or(0.0) - y(b, rule.down).unwrap_or(0.0);
            let (ie, it) = (pl.trace(r) * nb + k, pl.theta(r) * nb + k);
            let e = flush((rule.tau_e * b.pl[ie] + dt * q) / (rule.tau_e + dt));
            b.pl[ie] = e;
            b.pl[it] = (b.pl[it] + rule.eta * m * e * dt).clamp(rule.lo, rule.hi);
        }
    }
}

/// The rules of `spec` (validated) by index into `net`'s layout; `None`
/// without any.
pub(super) fn compile_rules(
    spec: &NetworkSpec,
    index: &HashMap<&str, usize>,
    net: &Network,
) -> Option<Box<Plastic>> {
    if !spec.has_plasticity() {
        return None;
    }
    let at = |name: &str| index[name] as u32;
    let entry = |from: &str, to: &str| {
        net.synapse_entry(index[from], index[to])
            .expect("a validated synapse") as u32
    };
    let stp = spec
        .short_term
        .iter()
        .map(|s| Stp {
            entry: entry(&s.from, &s.to),
            pre: at(&s.from),
            tau_f: s.tau_f,
            tau_d: s.tau_d,
            base: s.base,
            fac: s.facilitation,
            dep: s.depression,
        })
        .collect();
    let ltp = spec
        .plasticity
        .iter()
        .map(|r| {
            let param = PlasticParam::parse(&r.param).expect("a validated param");
            let (target, pre, post) = match (&r.neuron, &r.from, &r.to) {
                (Some(n), _, _) => {
                    let neurons = std::iter::once(n).chain(&r.tied).map(|n| at(n)).collect();
                    (Target::Neurons(param, neurons), None, Some(at(n)))
                }
                (None, Some(f), Some(t)) => {
                    (Target::Entry(param, entry(f, t)), Some(at(f)), Some(at(t)))
                }
                _ => unreachable!("a validated target"),
            };
            let opt = |n: &Option<String>| n.as_deref().map(at);
            Ltp {
                name: r.value_name(),
                target,
                pre: opt(&r.pre).or(pre),
                post: opt(&r.post).or(post),
                up: opt(&r.up),
                down: opt(&r.down),
                eta: r.eta,
                tau_e: r.tau_e,
                lo: r.lo,
                hi: r.hi,
                trace: r.trace,
            }
        })
        .collect();
    Some(Box::new(Plastic { stp, ltp }))
}
