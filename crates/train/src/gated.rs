//! The adjoint of the electrical synapses and gated channels of a step
//! (docs/model.md, "Electrical synapses and gated channels"; the
//! derivation is in docs/training.md, "Electrical synapses and gated
//! channels").
//!
//! Before the membrane step, from the membranes `h_{t-1}`: an electrical
//! synapse `i -> j` adds `g h_j` to the numerator of `i`, `g h_i` to that
//! of `j` and `g` to both conductances (a rectified one only while
//! `h_i > h_j`); a channel of neuron `i` adds `gc e` and `gc`, with
//! `gc = g a_inf(h)^pa b_t^pb c_t^pc`, its slow gates stepped first,
//! `z_t = (tau_z(h) z_{t-1} + dt z_inf(h)) / (tau_z(h) + dt)` (forward
//! Euler: `z_t = z_{t-1} + dt (z_inf(h) - z_{t-1}) / tau_z(h)`). Given
//! `lnum = dL/dnum` and `lg = dL/dG` of every neuron at step t (from the
//! membrane's adjoint), this module adds their paths to `dL/dh_{t-1}`,
//! carries `dL/dz` of every slow gate one step back and sums the
//! parameters' gradients per lane.
//!
//! Conventions: the switch of a rectified synapse is not differentiated
//! (the gradient is that of the branch the forward pass took; at
//! `h_from = h_to` exactly, not conducting); the gates' flush of subnormal
//! values counts as the identity.

// Index loops over neurons, lanes and slots read like the equations here.
#![allow(clippy::needless_range_loop)]

use sns::{ChannelSpec, GateSpec, Network, NetworkSpec};

/// Learnable values per channel: g, e, then for gates a, b, c each k,
/// slope, e and tau_max (a's tau_max is always 0 and never learnable).
pub const CHANNEL_PARAMS: usize = 14;

/// One electrical synapse by neuron index, in file order.
#[derive(Debug, Clone, PartialEq)]
pub struct Electrical {
    pub from: usize,
    pub to: usize,
    pub g: f64,
    pub rectified: bool,
}

/// The gated channels and electrical synapses of a network, laid out as
/// the engine steps them.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct GatedView {
    pub electrical: Vec<Electrical>,
    /// Every channel, neuron by neuron, each neuron's in file order (the
    /// engine's order; `Network::set_gated` takes them so).
    pub channels: Vec<ChannelSpec>,
    /// Per channel: its neuron and its position among the neuron's channels.
    pub chan_neuron: Vec<usize>,
    pub chan_number: Vec<usize>,
    /// Per channel: the state slots of its gates b and c.
    pub chan_slot: Vec<[Option<usize>; 2]>,
    /// Number of slow-gate slots of one state.
    pub slots: usize,
    /// Per neuron: true with a channel or an electrical synapse.
    pub coupled: Vec<bool>,
    /// Per neuron: h_0 (a slow gate without `init` starts at z_inf(h_0)).
    pub h0: Vec<f64>,
    /// The slow gates step by forward Euler (`integrator = "forward_euler"`).
    pub forward: bool,
}

impl GatedView {
    /// The view of `spec` compiled as `net` (slots assigned as the
    /// engine does: neuron by neuron, channel by channel, b then c).
    pub fn of(spec: &NetworkSpec, net: &Network) -> Self {
        let n = spec.neurons.len();
        let mut v = GatedView {
            coupled: vec![false; n],
            h0: net.params().init.clone(),
            forward: spec.integrator == sns::Integrator::ForwardEuler,
            ..GatedView::default()
        };
        for (i, nr) in spec.neurons.iter().enumerate() {
            for (j, c) in nr.channels.iter().enumerate() {
                let mut slot = |z: &Option<GateSpec>| {
                    z.as_ref().map(|_| {
                        v.slots += 1;
                        v.slots - 1
                    })
                };
                let s = [slot(&c.b), slot(&c.c)];
                v.channels.push(c.clone());
                v.chan_neuron.push(i);
                v.chan_number.push(j);
                v.chan_slot.push(s);
                v.coupled[i] = true;
            }
        }
        for e in &spec.electrical {
            let (from, to) = (net.index_of(&e.from), net.index_of(&e.to));
            let (from, to) = (from.expect("validated"), to.expect("validated"));
            v.coupled[from] = true;
            v.coupled[to] = true;
            v.electrical.push(Electrical {
                from,
                to,
                g: e.g,
                rectified: e.rectified,
            });
        }
        v
    }

    /// True without channels and electrical synapses.
    pub fn is_empty(&self) -> bool {
        self.channels.is_empty() && self.electrical.is_empty()
    }

    /// Length of the gradient's per-channel values.
    pub fn channel_params(&self) -> usize {
        self.channels.len() * CHANNEL_PARAMS
    }

    /// The electrical synapses' conductances, in file order.
    pub fn electrical_g(&self) -> Vec<f64> {
        self.electrical.iter().map(|e| e.g).collect()
    }

    /// The gate (0 a, 1 b, 2 c) of channel c, if it has it.
    pub fn gate(&self, c: usize, gate: usize) -> Option<&GateSpec> {
        let ch = &self.channels[c];
        [&ch.a, &ch.b, &ch.c][gate].as_ref()
    }
}

/// d(z^pow)/dz.
#[inline]
fn dpower(z: f64, pow: f64) -> f64 {
    if pow == 1.0 {
        1.0
    } else if pow == 0.0 {
        0.0
    } else {
        pow * z.powf(pow - 1.0)
    }
}

/// True when the synapse conducts at membranes `h` (lane k).
#[inline]
fn conducts(e: &Electrical, h: &[f64], nb: usize, k: usize) -> bool {
    !e.rectified
        || h[e.from * nb + k].partial_cmp(&h[e.to * nb + k]) == Some(std::cmp::Ordering::Greater)
}

/// The factors of channel c's conductance in lane k: `(a_inf(h), A, B,
/// C)` with `A = a_inf^pa` (1 without gate a), `B = b_t^pb`, `C = c_t^pc`.
#[inline]
fn factors(v: &GatedView, c: usize, h: f64, z: &[f64], nb: usize, k: usize) -> (f64, [f64; 3]) {
    let ch = &v.channels[c];
    let za = ch.a.as_ref().map_or(1.0, |a| a.steady(h));
    let mut f = [ch.a.as_ref().map_or(1.0, |a| a.raised(za)), 1.0, 1.0];
    for (q, gate) in [&ch.b, &ch.c].into_iter().enumerate() {
        if let (Some(gate), Some(s)) = (gate, v.chan_slot[c][q]) {
            f[q + 1] = gate.raised(z[s * nb + k]);
        }
    }
    (za, f)
}

/// The extra conductance `gx[i * nb + k]` of every neuron and lane at one
/// step, from the membranes `hp` (step t-1) and the slow gates `z` (step
/// t), both neuron- or slot-major across the `nb` lanes.
pub(crate) fn extra_conductance(v: &GatedView, hp: &[f64], z: &[f64], nb: usize, gx: &mut [f64]) {
    gx.fill(0.0);
    for k in 0..nb {
        for e in &v.electrical {
            if conducts(e, hp, nb, k) {
                gx[e.to * nb + k] += e.g;
                gx[e.from * nb + k] += e.g;
            }
        }
        for c in 0..v.channels.len() {
            let i = v.chan_neuron[c];
            let (_, f) = factors(v, c, hp[i * nb + k], z, nb, k);
            gx[i * nb + k] += v.channels[c].g * f[0] * f[1] * f[2];
        }
    }
}

/// One step's rows of what [`adjoint`] reads: the membranes of step t-1,
/// the slow gates of steps t and t-1, `lnum`, `lg` of step t, and
/// `dL/dz_t` through the later steps (`lz_next`); `nb` lanes, time step `dt`.
pub(crate) struct StepRows<'a> {
    pub hp: &'a [f64],
    pub z: &'a [f64],
    pub zp: &'a [f64],
    pub lnum: &'a [f64],
    pub lg: &'a [f64],
    pub lz_next: &'a [f64],
    pub nb: usize,
    pub dt: f64,
}

/// What [`adjoint`] writes: `dL/dh_{t-1}` (added to), `dL/dz_{t-1}`
/// (set), and the per-lane sums of the values' gradients,
/// `gsum[p * nb + k]` (electrical synapses first, then [`CHANNEL_PARAMS`]
/// per channel).
pub(crate) struct StepOut<'a> {
    pub lh_prev: &'a mut [f64],
    pub lz_prev: &'a mut [f64],
    pub gsum: &'a mut [f64],
}

/// The adjoint of the electrical and channel terms of one step, every lane.
pub(crate) fn adjoint(v: &GatedView, rows: &StepRows, out: &mut StepOut) {
    for k in 0..rows.nb {
        electrical_adjoint(v, rows, k, out);
        for c in 0..v.channels.len() {
            channel_adjoint(v, c, rows, k, out);
        }
    }
}

/// Lane k of every electrical synapse: `num_j += g h_i`, `num_i += g h_j`,
/// `G_i += g`, `G_j += g` when it conducts.
#[inline]
fn electrical_adjoint(v: &GatedView, rows: &StepRows, k: usize, out: &mut StepOut) {
    let (hp, lnum, lg, nb) = (rows.hp, rows.lnum, rows.lg, rows.nb);
    for (p, e) in v.electrical.iter().enumerate() {
        if !conducts(e, hp, nb, k) {
            continue;
        }
        let (i, j) = (e.from * nb + k, e.to * nb + k);
        out.lh_prev[i] += e.g * lnum[j];
        out.lh_prev[j] += e.g * lnum[i];
        out.gsum[p * nb + k] += (lnum[j] * hp[i] + lg[j]) + (lnum[i] * hp[j] + lg[i]);
    }
}

/// Lane k of channel c: `num += gc e`, `G += gc`, through gate a's
/// steady state and the slow gates' step.
#[inline]
fn channel_adjoint(v: &GatedView, c: usize, rows: &StepRows, k: usize, out: &mut StepOut) {
    let (z, nb, dt) = (rows.z, rows.nb, rows.dt);
    let ch = &v.channels[c];
    let at = v.chan_neuron[c] * nb + k;
    let h = rows.hp[at];
    let (za, f) = factors(v, c, h, z, nb, k);
    let gc = ch.g * f[0] * f[1] * f[2];
    let lnum = rows.lnum[at];
    let lgc = lnum * ch.e + rows.lg[at];
    let base = (v.electrical.len() + c * CHANNEL_PARAMS) * nb + k;
    out.gsum[base] += lgc * f[0] * f[1] * f[2];
    out.gsum[base + nb] += lnum * gc;
    if let Some(a) = &ch.a {
        // dL/d(a_inf), then through a_inf(h) = 1 / (1 + r).
        let la = lgc * ch.g * f[1] * f[2] * dpower(za, a.pow);
        let m = la * -(za * (1.0 - za));
        out.lh_prev[at] += m * -a.slope;
        gate_terms(out.gsum, base + 2 * nb, nb, a, h, m, 0.0);
    }
    for q in 0..2 {
        let (Some(gate), Some(s)) = ([&ch.b, &ch.c][q], v.chan_slot[c][q]) else {
            continue;
        };
        let zs = s * nb + k;
        let others = f[0] * f[2 - q];
        let lz = rows.lz_next[zs] + lgc * ch.g * others * dpower(z[zs], gate.pow);
        let (tau, zin) = (gate.tau(h), gate.steady(h));
        // Backward Euler: dz_t/dz_{t-1} = tau / (tau + dt), and
        // dz_t/d(ln r) = (dtau/dln r (z_{t-1} - z_t) + dt dz_inf/dln r) / (tau + dt);
        // forward Euler (tau > 0): (tau - dt) / tau and the same
        // numerator over tau.
        let (l, keep) = if v.forward && tau > 0.0 {
            (lz / tau, tau - dt)
        } else {
            (lz / (tau + dt), tau)
        };
        out.lz_prev[zs] = l * keep;
        let dz = rows.zp[zs] - z[zs];
        let m = l * (tau * (zin - 0.5) * dz - dt * zin * (1.0 - zin));
        out.lh_prev[at] += m * -gate.slope;
        let dtau_max = l * zin * gate.ratio(h).sqrt() * dz;
        gate_terms(
            out.gsum,
            base + (2 + 4 * (q + 1)) * nb,
            nb,
            gate,
            h,
            m,
            dtau_max,
        );
    }
}

/// Adds a gate's k, slope, e and tau_max terms at `at`, `at + nb`, ...:
/// `m` is dL/d(ln r) with `r = k exp(slope (e - h))`, `dtau_max` the
/// tau_max term.
#[inline]
fn gate_terms(gsum: &mut [f64], at: usize, nb: usize, z: &GateSpec, h: f64, m: f64, dtau_max: f64) {
    gsum[at] += m / z.k;
    gsum[at + nb] += m * (z.e - h);
    gsum[at + 2 * nb] += m * z.slope;
    gsum[at + 3 * nb] += dtau_max;
}

/// The terms of the slow gates' default start `z_0 = z_inf(h_0)` (no
/// `init` in the file), from `lz0 = dL/dz_0` of every lane.
pub(crate) fn initial_gates(v: &GatedView, lz0: &[f64], nb: usize, gsum: &mut [f64]) {
    let ne = v.electrical.len();
    for c in 0..v.channels.len() {
        let h = v.h0[v.chan_neuron[c]];
        let base = (ne + c * CHANNEL_PARAMS) * nb;
        for q in 0..2 {
            let (Some(gate), Some(s)) =
                ([&v.channels[c].b, &v.channels[c].c][q], v.chan_slot[c][q])
            else {
                continue;
            };
            if gate.init.is_some() {
                continue;
            }
            let zin = gate.steady(h);
            for k in 0..nb {
                let m = lz0[s * nb + k] * -(zin * (1.0 - zin));
                gate_terms(gsum, base + (2 + 4 * (q + 1)) * nb + k, nb, gate, h, m, 0.0);
            }
        }
    }
}
