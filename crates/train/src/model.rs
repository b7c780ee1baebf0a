//! A sparse, row-by-target view of a [`NetworkSpec`]'s parameters: what the
//! backward pass differentiates and the optimiser updates.
//!
//! Rows are by target neuron, entries are the file's synapses, input links
//! and modulatory links (duplicates summed, as `sns::compile` does), so a
//! gradient exists only for a link that is in the file. The view is not a
//! simulator: the forward pass is the engine's ([`crate::engine`]).

use std::collections::HashMap;

use sns::{delay_steps, NetworkSpec, SpecError};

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
    /// Synapse rows: neuron i owns `syn_ptr[i]..syn_ptr[i+1]`.
    pub syn_ptr: Vec<usize>,
    pub syn_from: Vec<usize>,
    pub syn_w: Vec<f64>,
    pub syn_v: Vec<f64>,
    /// Per synapse entry: the `[[synapse]]` items (file indices) it sums.
    pub syn_items: Vec<Vec<usize>>,
    /// Input rows: neuron i owns `in_ptr[i]..in_ptr[i+1]`.
    pub in_ptr: Vec<usize>,
    pub in_idx: Vec<usize>,
    pub in_gain: Vec<f64>,
    pub in_items: Vec<Vec<usize>>,
    /// Modulatory rows: neuron i owns `mod_ptr[i]..mod_ptr[i+1]`.
    pub mod_ptr: Vec<usize>,
    pub mod_from: Vec<usize>,
    pub mod_w: Vec<f64>,
    /// Per neuron: its slot among the presynaptic modulators, if it is one.
    pub slot_of: Vec<Option<usize>>,
    /// The presynaptic modulators, by slot.
    pub slots: Vec<usize>,
}

impl Model {
    /// Validates `spec` (as `sns::compile` does) and builds its view at `dt` (s).
    pub fn new(spec: &NetworkSpec, dt: f64) -> Result<Self, SpecError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(SpecError::BadDt(dt));
        }
        spec.validate()?;
        let n = spec.neurons.len();
        let index: HashMap<&str, usize> = spec
            .neurons
            .iter()
            .enumerate()
            .map(|(i, s)| (s.name.as_str(), i))
            .collect();
        let input_names: Vec<String> = spec.input_names().iter().map(|s| s.to_string()).collect();
        let input_index: HashMap<String, usize> = input_names
            .iter()
            .enumerate()
            .map(|(i, s)| (s.clone(), i))
            .collect();
        let m = &spec.modulation;

        // Synapses: one entry per (to, from), duplicates summed.
        // Per target: (from, w, v, the items summed).
        type Entry = (usize, f64, f64, Vec<usize>);
        let mut rows: Vec<Vec<Entry>> = vec![Vec::new(); n];
        for (e, s) in spec.synapses.iter().enumerate() {
            let (to, from) = (index[s.to.as_str()], index[s.from.as_str()]);
            match rows[to].iter_mut().find(|r| r.0 == from) {
                Some(r) => {
                    r.1 += s.w;
                    r.2 += s.v;
                    r.3.push(e);
                }
                None => rows[to].push((from, s.w, s.v, vec![e])),
            }
        }
        let mut model = Model {
            dt,
            names: spec.neurons.iter().map(|s| s.name.clone()).collect(),
            input_names,
            tau: spec.neurons.iter().map(|s| s.tau).collect(),
            bias: spec.neurons.iter().map(|s| s.bias).collect(),
            k: spec.neurons.iter().map(|s| s.k).collect(),
            alpha: spec.neurons.iter().map(|s| s.alpha as f64).collect(),
            tau_m: spec
                .neurons
                .iter()
                .map(|s| s.tau_m.unwrap_or(m.tau_m))
                .collect(),
            beta: spec
                .neurons
                .iter()
                .map(|s| s.beta.unwrap_or(m.beta))
                .collect(),
            delay: spec
                .neurons
                .iter()
                .map(|s| delay_steps(s.delay.unwrap_or(m.delay), dt))
                .collect(),
            y0: spec
                .neurons
                .iter()
                .map(|s| s.init.clamp(0.0, 1.0))
                .collect(),
            syn_ptr: vec![0],
            syn_from: Vec::new(),
            syn_w: Vec::new(),
            syn_v: Vec::new(),
            syn_items: Vec::new(),
            in_ptr: vec![0],
            in_idx: Vec::new(),
            in_gain: Vec::new(),
            in_items: Vec::new(),
            mod_ptr: vec![0],
            mod_from: Vec::new(),
            mod_w: Vec::new(),
            slot_of: vec![None; n],
            slots: Vec::new(),
        };
        for row in rows {
            for (from, w, v, items) in row {
                model.syn_from.push(from);
                model.syn_w.push(w);
                model.syn_v.push(v);
                model.syn_items.push(items);
            }
            model.syn_ptr.push(model.syn_from.len());
        }

        let mut in_rows: Vec<Vec<(usize, f64, Vec<usize>)>> = vec![Vec::new(); n];
        for (e, s) in spec.inputs.iter().enumerate() {
            let (to, idx) = (index[s.to.as_str()], input_index[s.name.as_str()]);
            match in_rows[to].iter_mut().find(|r| r.0 == idx) {
                Some(r) => {
                    r.1 += s.gain;
                    r.2.push(e);
                }
                None => in_rows[to].push((idx, s.gain, vec![e])),
            }
        }
        for row in in_rows {
            for (idx, gain, items) in row {
                model.in_idx.push(idx);
                model.in_gain.push(gain);
                model.in_items.push(items);
            }
            model.in_ptr.push(model.in_idx.len());
        }

        let mut mod_rows: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
        for l in &spec.modulatory {
            let (to, from) = (index[l.to.as_str()], index[l.from.as_str()]);
            match mod_rows[to].iter_mut().find(|r| r.0 == from) {
                Some(r) => r.1 += l.weight,
                None => mod_rows[to].push((from, l.weight)),
            }
        }
        for row in mod_rows {
            for (from, w) in row {
                if model.slot_of[from].is_none() {
                    model.slot_of[from] = Some(model.slots.len());
                    model.slots.push(from);
                }
                model.mod_from.push(from);
                model.mod_w.push(w);
            }
            model.mod_ptr.push(model.mod_from.len());
        }
        Ok(model)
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
