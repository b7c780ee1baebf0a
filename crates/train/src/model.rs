//! A sparse, row-by-target view of a [`NetworkSpec`]'s parameters: what the
//! backward pass differentiates and the optimiser updates.
//!
//! The rows are the engine's own ([`sns::Network::row`],
//! [`sns::Network::mod_row`]): a row's columns are sorted, duplicates of a
//! pair summed, neurons first and inputs after, so a gradient exists only
//! for a link that is in the file, and every entry knows its place in the
//! engine's [`sns::Params`] (`syn_entry`, `in_entry`, `mod_entry`), which is
//! how [`crate::engine::Engine::update`] writes trained values back without
//! recompiling. The view is not a simulator: the forward pass is the
//! engine's ([`crate::engine`]).

use std::collections::HashMap;

use sns::{Network, NetworkSpec, SpecError};

use crate::gated::GatedView;

/// Parameter values of one network, laid out for the adjoint.
#[derive(Debug, Clone)]
pub struct Model {
    /// Time step (s).
    pub dt: f64,
    /// Neuron names in file order.
    pub names: Vec<String>,
    /// Input names in the engine's order (first appearance in the file).
    pub input_names: Vec<String>,
    /// Per neuron: tau (s), bias, k, alpha (+1 or -1), tau_m (s), beta.
    pub tau: Vec<f64>,
    pub bias: Vec<f64>,
    pub k: Vec<f64>,
    pub alpha: Vec<f64>,
    pub tau_m: Vec<f64>,
    pub beta: Vec<f64>,
    /// Per neuron: the modulation delay in steps (meaningful with a row).
    pub delay: Vec<usize>,
    /// Initial outputs y_0 = clip(init, 0, 1).
    pub y0: Vec<f64>,
    /// Synapse rows: neuron i owns `syn_ptr[i]..syn_ptr[i+1]`, sorted by
    /// presynaptic neuron (the engine's order).
    pub syn_ptr: Vec<usize>,
    pub syn_from: Vec<usize>,
    pub syn_w: Vec<f64>,
    pub syn_v: Vec<f64>,
    /// Per synapse entry: its index in the engine's `Params::w` / `v`.
    pub syn_entry: Vec<usize>,
    /// Per synapse entry: the `[[synapse]]` items (file indices) it sums.
    pub syn_items: Vec<Vec<usize>>,
    /// Input rows: neuron i owns `in_ptr[i]..in_ptr[i+1]`.
    pub in_ptr: Vec<usize>,
    pub in_idx: Vec<usize>,
    pub in_gain: Vec<f64>,
    /// Per input entry: its index in the engine's `Params::w`.
    pub in_entry: Vec<usize>,
    pub in_items: Vec<Vec<usize>>,
    /// Modulatory rows: neuron i owns `mod_ptr[i]..mod_ptr[i+1]` (these
    /// are the engine's `Params::wm` indices too).
    pub mod_ptr: Vec<usize>,
    pub mod_from: Vec<usize>,
    pub mod_w: Vec<f64>,
    /// Per neuron: its slot among the presynaptic modulators, if it is one.
    pub slot_of: Vec<Option<usize>>,
    /// The presynaptic modulators, by slot.
    pub slots: Vec<usize>,
    /// The gated channels and electrical synapses (empty without any).
    pub gated: GatedView,
    /// The membranes step by forward Euler (`integrator = "forward_euler"`).
    pub forward_euler: bool,
}

impl Model {
    /// Validates and compiles `spec` (`sns::compile`) and builds its view at
    /// `dt` (s). Refused, by name and with the reason: plasticity (the
    /// gradients do not cover the plastic state) and spiking (spike
    /// events have no derivative).
    pub fn new(spec: &NetworkSpec, dt: f64) -> Result<Self, SpecError> {
        spec.refuse_plasticity()?;
        spec.refuse_spiking()?;
        Ok(Self::from_network(&sns::compile(spec, dt)?, spec))
    }

    /// The view of `net`, compiled from `spec` (which gives the file items
    /// each entry sums). It ignores plasticity: [`Model::new`] and
    /// [`crate::train`] refuse a network with any.
    pub fn from_network(net: &Network, spec: &NetworkSpec) -> Self {
        let mut items = FileItems::of(net, spec);
        let mut model = Model::values_of(net);
        for i in 0..net.len() {
            model.push_rows(net, i, &mut items);
        }
        model.gated = GatedView::of(spec, net);
        model.forward_euler = spec.integrator == sns::Integrator::ForwardEuler;
        model
    }

    /// The per-neuron values of `net`, with no rows yet.
    fn values_of(net: &Network) -> Self {
        let n = net.len();
        let p = net.params();
        Model {
            dt: net.dt(),
            names: net.names().to_vec(),
            input_names: net.input_names().to_vec(),
            tau: p.tau.clone(),
            bias: p.bias.clone(),
            k: p.k.clone(),
            alpha: p.alpha.iter().map(|&a| a as f64).collect(),
            tau_m: p.tau_m.clone(),
            beta: p.beta.clone(),
            delay: (0..n).map(|i| net.mod_row(i).delay).collect(),
            y0: p.init.iter().map(|v| v.clamp(0.0, 1.0)).collect(),
            syn_ptr: vec![0],
            syn_from: Vec::new(),
            syn_w: Vec::new(),
            syn_v: Vec::new(),
            syn_entry: Vec::new(),
            syn_items: Vec::new(),
            in_ptr: vec![0],
            in_idx: Vec::new(),
            in_gain: Vec::new(),
            in_entry: Vec::new(),
            in_items: Vec::new(),
            mod_ptr: vec![0],
            mod_from: Vec::new(),
            mod_w: Vec::new(),
            slot_of: vec![None; n],
            slots: Vec::new(),
            gated: GatedView::default(),
            forward_euler: false,
        }
    }

    /// Appends neuron `i`'s synapses, inputs and modulatory links (in the
    /// compiled row order), giving presynaptic modulators their slots.
    fn push_rows(&mut self, net: &Network, i: usize, items: &mut FileItems) {
        let (n, p) = (net.len(), net.params());
        let row = net.row(i);
        for (&c, e) in row.cols.iter().zip(row.entries) {
            let c = c as usize;
            if c < n {
                self.syn_from.push(c);
                self.syn_w.push(p.w[e]);
                self.syn_v.push(p.v[e]);
                self.syn_entry.push(e);
                self.syn_items
                    .push(items.synapses.remove(&(c, i)).unwrap_or_default());
            } else {
                self.in_idx.push(c - n);
                self.in_gain.push(p.w[e]);
                self.in_entry.push(e);
                self.in_items
                    .push(items.inputs.remove(&(c - n, i)).unwrap_or_default());
            }
        }
        self.syn_ptr.push(self.syn_from.len());
        self.in_ptr.push(self.in_idx.len());
        let m = net.mod_row(i);
        for (&from, e) in m.from.iter().zip(m.entries) {
            let from = from as usize;
            if self.slot_of[from].is_none() {
                self.slot_of[from] = Some(self.slots.len());
                self.slots.push(from);
            }
            self.mod_from.push(from);
            self.mod_w.push(p.wm[e]);
        }
        self.mod_ptr.push(self.mod_from.len());
    }

    /// Number of neurons.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// True for a network without neurons (never, after `new`).
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// True when neuron `i` has a modulatory row (so `a` can move).
    pub fn has_mod(&self, i: usize) -> bool {
        self.mod_ptr[i + 1] > self.mod_ptr[i]
    }

    /// The largest modulation delay (steps) of any row, 0 without rows.
    pub fn max_delay(&self) -> usize {
        (0..self.len())
            .filter(|&i| self.has_mod(i))
            .map(|i| self.delay[i])
            .max()
            .unwrap_or(0)
    }
}

/// The file items (indices into the spec's synapses and inputs) that each
/// compiled entry sums, by (from, to) and (input, to) pair.
struct FileItems {
    synapses: HashMap<(usize, usize), Vec<usize>>,
    inputs: HashMap<(usize, usize), Vec<usize>>,
}

impl FileItems {
    fn of(net: &Network, spec: &NetworkSpec) -> Self {
        let mut synapses: HashMap<(usize, usize), Vec<usize>> = HashMap::new();
        for (e, s) in spec.synapses.iter().enumerate() {
            let (from, to) = (net.index_of(&s.from), net.index_of(&s.to));
            if let (Some(from), Some(to)) = (from, to) {
                synapses.entry((from, to)).or_default().push(e);
            }
        }
        let mut inputs: HashMap<(usize, usize), Vec<usize>> = HashMap::new();
        for (e, s) in spec.inputs.iter().enumerate() {
            if let (Some(m), Some(to)) = (net.input_index(&s.name), net.index_of(&s.to)) {
                inputs.entry((m, to)).or_default().push(e);
            }
        }
        FileItems { synapses, inputs }
    }
}
