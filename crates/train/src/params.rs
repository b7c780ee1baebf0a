//! Learnable parameters by name.
//!
//! Ids: `neuron.NAME.tau|bias|k|tau_m|beta`, `synapse.FROM->TO.w|v`,
//! `input.INPUT->TO.gain`, `electrical.FROM->TO.g` (`electrical.FROM->TO#k.g`,
//! k = 1, 2, ..., for a pair named by several items), and per gated
//! channel `neuron.NAME.channelJ.g|e` and `neuron.NAME.channelJ.G.k|slope|e`
//! for each of its gates G (`a`, `b`, `c`), with `.tau_max` for `b` and `c`. `k`, `tau_m` and `beta` exist for neurons with a
//! modulatory link (elsewhere `a` stays 0 and they do nothing). Duplicate
//! `[[synapse]]` (or `[[input]]`) items of one pair are one parameter, their
//! sum, as the engine sums them. `--learn` takes a comma list of ids, each
//! may use `*` (any run of characters); a pattern matching nothing is an
//! error.

use sns::{ChannelSpec, NetworkSpec};

use crate::error::TrainError;
use crate::model::Model;

/// The smallest `tau_m` (s) projection keeps (the format requires > 0).
pub const TAU_M_MIN: f64 = 1e-6;

/// The smallest gate `k` projection keeps (the format requires > 0).
pub const GATE_K_MIN: f64 = 1e-12;

/// Which value of a gate of a channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum GateField {
    K,
    Slope,
    E,
    /// Largest time constant (s); gates b and c only.
    TauMax,
}

impl GateField {
    const ALL: [GateField; 4] = [
        GateField::K,
        GateField::Slope,
        GateField::E,
        GateField::TauMax,
    ];

    fn name(self) -> &'static str {
        match self {
            GateField::K => "k",
            GateField::Slope => "slope",
            GateField::E => "e",
            GateField::TauMax => "tau_max",
        }
    }
}

/// Which quantity a parameter is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ParamKind {
    /// Membrane time constant tau (s) of a neuron.
    Tau,
    /// Bias b of a neuron.
    Bias,
    /// Modulation strength k of a neuron.
    K,
    /// Modulation time constant tau_m (s) of a neuron.
    TauM,
    /// Modulation decay ratio beta of a neuron.
    Beta,
    /// Numerator weight W of a synapse entry.
    W,
    /// Conductance V of a synapse entry.
    V,
    /// Gain G of an input entry.
    Gain,
    /// Conductance g of an electrical synapse (index: its file position).
    ElectricalG,
    /// Conductance g of a gated channel (index: the channel in the
    /// engine's order, neuron by neuron).
    ChannelG,
    /// Reversal potential e of a gated channel.
    ChannelE,
    /// A value of gate 0 (`a`), 1 (`b`) or 2 (`c`) of a channel.
    Gate(u8, GateField),
}

impl ParamKind {
    /// The position of a channel's value among its
    /// [`crate::gated::CHANNEL_PARAMS`] (None for other kinds).
    pub fn channel_offset(self) -> Option<usize> {
        match self {
            ParamKind::ChannelG => Some(0),
            ParamKind::ChannelE => Some(1),
            ParamKind::Gate(q, f) => Some(2 + 4 * q as usize + f as usize),
            _ => None,
        }
    }
}

/// One parameter: its kind and the neuron (Tau..Beta), synapse entry (W, V),
/// input entry (Gain), electrical synapse or channel index of the [`Model`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ParamId {
    pub kind: ParamKind,
    pub index: usize,
}

/// The parameters chosen for learning, with their ids, in a fixed order
/// (neurons in file order, then synapses by target, then inputs by target).
#[derive(Debug, Clone, PartialEq)]
pub struct ParamSet {
    pub ids: Vec<ParamId>,
    pub names: Vec<String>,
}

/// Every parameter of `model` with its id, in the [`ParamSet`] order.
pub fn all_params(model: &Model) -> Vec<(ParamId, String)> {
    let mut out = Vec::new();
    let p = |kind, index| ParamId { kind, index };
    for (i, name) in model.names.iter().enumerate() {
        out.push((p(ParamKind::Tau, i), format!("neuron.{name}.tau")));
        out.push((p(ParamKind::Bias, i), format!("neuron.{name}.bias")));
        if model.has_mod(i) {
            out.push((p(ParamKind::K, i), format!("neuron.{name}.k")));
            out.push((p(ParamKind::TauM, i), format!("neuron.{name}.tau_m")));
            out.push((p(ParamKind::Beta, i), format!("neuron.{name}.beta")));
        }
    }
    for i in 0..model.len() {
        for e in model.syn_ptr[i]..model.syn_ptr[i + 1] {
            let pair = format!("{}->{}", model.names[model.syn_from[e]], model.names[i]);
            out.push((p(ParamKind::W, e), format!("synapse.{pair}.w")));
            out.push((p(ParamKind::V, e), format!("synapse.{pair}.v")));
        }
    }
    for i in 0..model.len() {
        for e in model.in_ptr[i]..model.in_ptr[i + 1] {
            let pair = format!("{}->{}", model.input_names[model.in_idx[e]], model.names[i]);
            out.push((p(ParamKind::Gain, e), format!("input.{pair}.gain")));
        }
    }
    gated_params(model, &mut out);
    out
}

/// The ids of the electrical synapses and gated channels.
fn gated_params(model: &Model, out: &mut Vec<(ParamId, String)>) {
    let p = |kind, index| ParamId { kind, index };
    let v = &model.gated;
    let pair =
        |e: &crate::gated::Electrical| format!("{}->{}", model.names[e.from], model.names[e.to]);
    for (i, e) in v.electrical.iter().enumerate() {
        let same = |o: &&crate::gated::Electrical| o.from == e.from && o.to == e.to;
        let name = if v.electrical.iter().filter(same).count() > 1 {
            let k = v.electrical[..=i].iter().filter(same).count();
            format!("electrical.{}#{k}.g", pair(e))
        } else {
            format!("electrical.{}.g", pair(e))
        };
        out.push((p(ParamKind::ElectricalG, i), name));
    }
    for c in 0..v.channels.len() {
        let at = format!(
            "neuron.{}.channel{}",
            model.names[v.chan_neuron[c]],
            v.chan_number[c] + 1
        );
        out.push((p(ParamKind::ChannelG, c), format!("{at}.g")));
        out.push((p(ParamKind::ChannelE, c), format!("{at}.e")));
        for (q, gate) in ["a", "b", "c"].into_iter().enumerate() {
            if v.gate(c, q).is_none() {
                continue;
            }
            for f in GateField::ALL {
                if q > 0 || f != GateField::TauMax {
                    let kind = ParamKind::Gate(q as u8, f);
                    out.push((p(kind, c), format!("{at}.{gate}.{}", f.name())));
                }
            }
        }
    }
}

/// True when `text` matches `pattern`, where `*` stands for any run of
/// characters (possibly empty) and every other character for itself.
pub fn glob_match(pattern: &str, text: &str) -> bool {
    let (p, t): (Vec<char>, Vec<char>) = (pattern.chars().collect(), text.chars().collect());
    // Greedy matching with backtracking to the last star: O(|p| |t|).
    let (mut pi, mut ti, mut star, mut mark) = (0, 0, None, 0);
    while ti < t.len() {
        if pi < p.len() && p[pi] != '*' && p[pi] == t[ti] {
            pi += 1;
            ti += 1;
        } else if pi < p.len() && p[pi] == '*' {
            star = Some(pi);
            mark = ti;
            pi += 1;
        } else if let Some(s) = star {
            pi = s + 1;
            mark += 1;
            ti = mark;
        } else {
            return false;
        }
    }
    p[pi..].iter().all(|&c| c == '*')
}

impl ParamSet {
    /// The parameters matched by a `--learn` list (comma-separated patterns).
    /// Every pattern must match at least one parameter.
    pub fn select(model: &Model, list: &str) -> Result<Self, TrainError> {
        let all = all_params(model);
        let mut chosen = vec![false; all.len()];
        for pattern in list.split(',').map(str::trim) {
            if pattern.is_empty() {
                return Err(TrainError::EmptyPattern {
                    list: list.to_string(),
                });
            }
            let mut any = false;
            for (c, (_, name)) in chosen.iter_mut().zip(&all) {
                if glob_match(pattern, name) {
                    *c = true;
                    any = true;
                }
            }
            if !any {
                return Err(TrainError::NoMatch {
                    pattern: pattern.to_string(),
                });
            }
        }
        let (ids, names) = all
            .into_iter()
            .zip(chosen)
            .filter(|(_, c)| *c)
            .map(|(p, _)| p)
            .unzip();
        Ok(ParamSet { ids, names })
    }

    /// Number of parameters.
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    /// True when nothing is learned.
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }

    /// The current values, in set order.
    pub fn values(&self, model: &Model) -> Vec<f64> {
        self.ids.iter().map(|&id| get(model, id)).collect()
    }

    /// Sets the values (in set order), projected to their valid ranges, in
    /// `model` and in `spec` (the file's items; of summed duplicates the
    /// first item takes the change). Returns the projected values.
    pub fn assign(&self, model: &mut Model, spec: &mut NetworkSpec, values: &mut [f64]) {
        for (&id, v) in self.ids.iter().zip(values.iter_mut()) {
            *v = project(id.kind, *v);
            set(model, spec, id, *v);
        }
    }
}

/// The value projected to the range the format allows: tau, v, k and
/// every conductance g >= 0, tau_m >= [`TAU_M_MIN`], beta in [0, 1], a
/// gate's k >= [`GATE_K_MIN`] and tau_max >= 0; others unchanged.
pub fn project(kind: ParamKind, v: f64) -> f64 {
    match kind {
        ParamKind::Tau | ParamKind::V | ParamKind::K => v.max(0.0),
        ParamKind::ElectricalG | ParamKind::ChannelG => v.max(0.0),
        ParamKind::Gate(_, GateField::TauMax) => v.max(0.0),
        ParamKind::Gate(_, GateField::K) => v.max(GATE_K_MIN),
        ParamKind::TauM => v.max(TAU_M_MIN),
        ParamKind::Beta => v.clamp(0.0, 1.0),
        ParamKind::Bias | ParamKind::W | ParamKind::Gain | ParamKind::ChannelE => v,
        ParamKind::Gate(_, GateField::Slope | GateField::E) => v,
    }
}

/// The value of `kind` (a channel's kind) in channel `ch`.
fn channel_value(ch: &mut ChannelSpec, kind: ParamKind) -> &mut f64 {
    match kind {
        ParamKind::ChannelG => &mut ch.g,
        ParamKind::ChannelE => &mut ch.e,
        ParamKind::Gate(q, f) => {
            let gate = [&mut ch.a, &mut ch.b, &mut ch.c]
                .into_iter()
                .nth(q as usize)
                .and_then(|z| z.as_mut())
                .expect("the id of a gate the channel has");
            match f {
                GateField::K => &mut gate.k,
                GateField::Slope => &mut gate.slope,
                GateField::E => &mut gate.e,
                GateField::TauMax => &mut gate.tau_max,
            }
        }
        _ => unreachable!("not a channel's value"),
    }
}

/// The value of one parameter.
pub fn get(model: &Model, id: ParamId) -> f64 {
    let i = id.index;
    match id.kind {
        ParamKind::Tau => model.tau[i],
        ParamKind::Bias => model.bias[i],
        ParamKind::K => model.k[i],
        ParamKind::TauM => model.tau_m[i],
        ParamKind::Beta => model.beta[i],
        ParamKind::W => model.syn_w[i],
        ParamKind::V => model.syn_v[i],
        ParamKind::Gain => model.in_gain[i],
        ParamKind::ElectricalG => model.gated.electrical[i].g,
        k => *channel_value(&mut model.gated.channels[i].clone(), k),
    }
}

/// Sets one parameter in the model and the spec (no projection).
pub fn set(model: &mut Model, spec: &mut NetworkSpec, id: ParamId, v: f64) {
    let i = id.index;
    // Of summed duplicates, the first item carries value - (sum of the rest).
    let rest = |items: &[usize], f: &dyn Fn(usize) -> f64| -> f64 {
        items[1..].iter().map(|&e| f(e)).sum::<f64>()
    };
    match id.kind {
        ParamKind::Tau => {
            model.tau[i] = v;
            spec.neurons[i].tau = v;
        }
        ParamKind::Bias => {
            model.bias[i] = v;
            spec.neurons[i].bias = v;
        }
        ParamKind::K => {
            model.k[i] = v;
            spec.neurons[i].k = v;
        }
        ParamKind::TauM => {
            model.tau_m[i] = v;
            spec.neurons[i].tau_m = Some(v);
        }
        ParamKind::Beta => {
            model.beta[i] = v;
            spec.neurons[i].beta = Some(v);
        }
        ParamKind::W => {
            model.syn_w[i] = v;
            let items = &model.syn_items[i];
            let r = rest(items, &|e| spec.synapses[e].w);
            spec.synapses[items[0]].w = v - r;
        }
        ParamKind::V => {
            model.syn_v[i] = v;
            let items = &model.syn_items[i];
            let r = rest(items, &|e| spec.synapses[e].v);
            // Keep every item >= 0 as the format requires: the rest are >= 0
            // already, the first takes what remains (>= 0 when v >= sum of rest;
            // otherwise the rest are zeroed and the first takes v).
            if v - r >= 0.0 {
                spec.synapses[items[0]].v = v - r;
            } else {
                for &e in &items[1..] {
                    spec.synapses[e].v = 0.0;
                }
                spec.synapses[items[0]].v = v;
            }
        }
        ParamKind::Gain => {
            model.in_gain[i] = v;
            let items = &model.in_items[i];
            let r = rest(items, &|e| spec.inputs[e].gain);
            spec.inputs[items[0]].gain = v - r;
        }
        ParamKind::ElectricalG => {
            model.gated.electrical[i].g = v;
            spec.electrical[i].g = v;
        }
        k => {
            let g = &mut model.gated;
            *channel_value(&mut g.channels[i], k) = v;
            let (n, j) = (g.chan_neuron[i], g.chan_number[i]);
            *channel_value(&mut spec.neurons[n].channels[j], k) = v;
        }
    }
}
