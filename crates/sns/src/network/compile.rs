//! [`compile`]: a [`NetworkSpec`] checked once and laid out as the sparse
//! rows the kernel reads, in named steps: the sizes, the rows over
//! `[y; x]`, the modulatory rows with their delays and history slots, the
//! numbers, then the network with the SIMD paths the CPU has.

use std::collections::HashMap;

use super::layout::{Network, Params, Storage};
use crate::error::{ItemRef, SpecError};
use crate::rules;
use crate::spec::{NetworkSpec, NeuronSpec};

/// Most delayed output values a state keeps (presynaptic modulators x
/// delay steps): 50 M values, 400 MB.
pub const MAX_HISTORY: usize = 50_000_000;

/// Delay in whole steps: `max(1, floor(delay / dt + 0.5))`.
pub fn delay_steps(delay_s: f64, dt: f64) -> usize {
    ((delay_s / dt + 0.5).floor() as usize).max(1)
}

/// Validates `spec` and compiles it for time step `dt` (s).
pub fn compile(spec: &NetworkSpec, dt: f64) -> Result<Network, SpecError> {
    rules::dt(dt)?;
    spec.validate()?;
    let input_names: Vec<String> = spec.input_names().iter().map(|s| s.to_string()).collect();
    check_sizes(spec, input_names.len())?;
    let index: HashMap<&str, usize> = spec
        .neurons
        .iter()
        .enumerate()
        .map(|(i, s)| (s.name.as_str(), i))
        .collect();
    let cols = spec.neurons.len() + input_names.len();
    let (spiking, spike_entries) = match super::spiking::compile_spiking(spec, &index, dt, cols) {
        Some((s, e)) => (Some(s), e),
        None => (None, Vec::new()),
    };
    check_spike_history(spiking.as_deref())?;
    let rows = Rows::of(spec, &index, &input_names, &spike_entries);
    let mods = ModRows::of(spec, &index, dt)?;
    let mut net = assemble(spec, dt, input_names, rows, mods);
    net.spiking = spiking;
    if let Some(s) = &net.spiking {
        if s.channels() > 0 && net.columns() > u16::MAX as usize {
            net.col16 = Vec::new();
        }
    }
    net.plastic = super::plastic::compile_rules(spec, &index, &net);
    net.gated = super::gated::compile_gated(spec, &index);
    if net.gated.is_some() && net.plastic.is_some() {
        return Err(SpecError::Plasticity {
            item: ItemRef {
                kind: "network",
                index: 0,
                label: String::new(),
            },
            field: "plasticity",
            message: "plasticity with gated channels, electrical synapses or forward Euler is not supported (remove one or the other)".into(),
        });
    }
    if net.gated.is_some() && net.spiking.is_some() {
        return Err(SpecError::Spiking {
            item: ItemRef {
                kind: "network",
                index: 0,
                label: String::new(),
            },
            field: "spike",
            message: "spiking neurons or synapses together with gated channels, electrical synapses or forward Euler are not supported (the two step in different kernels; remove one or the other)".into(),
        });
    }
    net.validate_layout();
    net.detect_simd();
    net.refresh()?;
    Ok(net)
}

/// Refuses a ring of past spikes (delayed presynaptic neurons x the
/// largest delay) of more than [`MAX_HISTORY`] values.
fn check_spike_history(sp: Option<&super::spiking_rules::Spiking>) -> Result<(), SpecError> {
    let Some(sp) = sp else { return Ok(()) };
    let values = sp.slots();
    if values > MAX_HISTORY {
        return Err(SpecError::TooLarge {
            what: "past spikes to keep (delayed presynaptic neurons x the largest delay + 1)",
            count: values,
            max: MAX_HISTORY,
        });
    }
    Ok(())
}

/// Refuses more neurons, entries or links than the layout's u32 indices hold.
fn check_sizes(spec: &NetworkSpec, inputs: usize) -> Result<(), SpecError> {
    let max = u32::MAX as usize;
    for (what, count) in [
        ("neurons and inputs", spec.neurons.len() + inputs),
        (
            "synapses and inputs",
            spec.synapses.len() + spec.inputs.len() + spec.spiking_synapses.len(),
        ),
        ("modulatory links", spec.modulatory.len()),
    ] {
        if count > max {
            return Err(SpecError::TooLarge { what, count, max });
        }
    }
    Ok(())
}

/// The rows over `[y; x]` (CSR): each row's columns sorted, duplicates
/// summed in file order, with their `w` and `v`.
struct Rows {
    row_ptr: Vec<u32>,
    col: Vec<u32>,
    w: Vec<f64>,
    v: Vec<f64>,
}

impl Rows {
    /// Synapses, then inputs as columns `n + m`, then the spiking
    /// synapses' entries `(to, column, w, v)`; sorted by column (stable,
    /// so duplicates are summed in file order).
    fn of(
        spec: &NetworkSpec,
        index: &HashMap<&str, usize>,
        input_names: &[String],
        spiking: &[(usize, u32, f64, f64)],
    ) -> Rows {
        let n = spec.neurons.len();
        let input_index: HashMap<&str, usize> = input_names
            .iter()
            .enumerate()
            .map(|(i, s)| (s.as_str(), i))
            .collect();
        let mut rows: Vec<Vec<(u32, f64, f64)>> = vec![Vec::new(); n];
        for s in &spec.synapses {
            let (to, from) = (index[s.to.as_str()], index[s.from.as_str()] as u32);
            rows[to].push((from, s.w, s.v));
        }
        for s in &spec.inputs {
            let (to, m) = (index[s.to.as_str()], input_index[s.name.as_str()]);
            rows[to].push(((n + m) as u32, s.gain, 0.0));
        }
        for &(to, c, w, v) in spiking {
            rows[to].push((c, w, v));
        }
        let mut csr = Rows {
            row_ptr: vec![0u32],
            col: vec![],
            w: vec![],
            v: vec![],
        };
        for row in &mut rows {
            row.sort_by_key(|e| e.0);
            csr.push_row(row);
        }
        csr
    }

    /// Appends one sorted row, summing the entries of equal columns.
    fn push_row(&mut self, row: &[(u32, f64, f64)]) {
        let start = self.col.len();
        for &(c, wc, vc) in row {
            if self.col.len() > start && self.col.last() == Some(&c) {
                *self.w.last_mut().expect("non-empty") += wc;
                *self.v.last_mut().expect("non-empty") += vc;
            } else {
                self.col.push(c);
                self.w.push(wc);
                self.v.push(vc);
            }
        }
        self.row_ptr.push(self.col.len() as u32);
    }
}

/// The modulatory rows (CSR over presynaptic neurons, duplicates summed),
/// the history slot of each presynaptic neuron and each row's delay.
struct ModRows {
    mod_ptr: Vec<u32>,
    mod_from: Vec<u32>,
    mod_slot: Vec<u32>,
    wm: Vec<f64>,
    /// Per neuron: delay in steps (1 where there is no modulatory row).
    delay: Vec<u32>,
    /// The presynaptic neurons, by history slot (in order of first use).
    hist_neuron: Vec<u32>,
    /// The largest delay in steps, 0 without modulation.
    hist_depth: usize,
}

impl ModRows {
    /// The rows of `spec`'s modulatory links at time step `dt`; refuses
    /// a history of delayed outputs longer than [`MAX_HISTORY`].
    fn of(spec: &NetworkSpec, index: &HashMap<&str, usize>, dt: f64) -> Result<ModRows, SpecError> {
        let n = spec.neurons.len();
        let mut rows: Vec<Vec<(u32, f64)>> = vec![Vec::new(); n];
        for m in &spec.modulatory {
            let (to, from) = (index[m.to.as_str()], index[m.from.as_str()] as u32);
            rows[to].push((from, m.weight));
        }
        let mut mods = ModRows {
            mod_ptr: vec![0u32],
            mod_from: vec![],
            mod_slot: vec![],
            wm: vec![],
            delay: vec![1u32; n],
            hist_neuron: Vec::new(),
            hist_depth: 0,
        };
        let mut slot_of: HashMap<u32, u32> = HashMap::new();
        for (i, row) in rows.iter_mut().enumerate() {
            row.sort_by_key(|e| e.0);
            mods.push_row(row, &mut slot_of);
            if row.is_empty() {
                continue;
            }
            let d = modulation_delay(spec, i, dt)?;
            mods.hist_depth = mods.hist_depth.max(d);
            mods.delay[i] = d as u32;
        }
        let values = mods.hist_neuron.len().saturating_mul(mods.hist_depth);
        if values > MAX_HISTORY {
            return Err(SpecError::TooLarge {
                what: "delayed output values to keep (presynaptic modulators x delay steps)",
                count: values,
                max: MAX_HISTORY,
            });
        }
        Ok(mods)
    }

    /// Appends one sorted row, summing the weights of equal presynaptic
    /// neurons; a presynaptic neuron seen for the first time gets the
    /// next history slot.
    fn push_row(&mut self, row: &[(u32, f64)], slot_of: &mut HashMap<u32, u32>) {
        let start = self.mod_from.len();
        for &(from, wt) in row {
            if self.mod_from.len() > start && self.mod_from.last() == Some(&from) {
                *self.wm.last_mut().expect("non-empty") += wt;
                continue;
            }
            let slot = *slot_of.entry(from).or_insert_with(|| {
                self.hist_neuron.push(from);
                (self.hist_neuron.len() - 1) as u32
            });
            self.mod_from.push(from);
            self.mod_slot.push(slot);
            self.wm.push(wt);
        }
        self.mod_ptr.push(self.mod_from.len() as u32);
    }
}

/// The delay in steps of neuron `i`'s modulatory row (its own delay or
/// the network's); refuses one of more than [`MAX_HISTORY`] steps.
fn modulation_delay(spec: &NetworkSpec, i: usize, dt: f64) -> Result<usize, SpecError> {
    let s = &spec.neurons[i];
    let delay_s = s.delay.unwrap_or(spec.modulation.delay);
    let steps = (delay_s / dt + 0.5).floor();
    if steps > MAX_HISTORY as f64 {
        return Err(SpecError::DelayTooLong {
            item: ItemRef {
                kind: "neuron",
                index: i,
                label: s.name.clone(),
            },
            delay: delay_s,
            dt,
            steps,
            max: MAX_HISTORY,
        });
    }
    Ok(delay_steps(delay_s, dt))
}

/// The per-neuron numbers of `spec` (overrides of the network's
/// modulation resolved) and the entries' `w`, `v`, `wm`.
fn neuron_params(spec: &NetworkSpec, w: Vec<f64>, v: Vec<f64>, wm: Vec<f64>) -> Params {
    let m = &spec.modulation;
    let each = |f: fn(&NeuronSpec) -> f64| -> Vec<f64> { spec.neurons.iter().map(f).collect() };
    Params {
        tau: each(|s| s.tau),
        bias: each(|s| s.bias),
        init: each(|s| s.init),
        k: each(|s| s.k),
        alpha: spec.neurons.iter().map(|s| s.alpha).collect(),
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
        w,
        v,
        wm,
    }
}

/// The network of the compiled rows, before its layout is derived (no
/// SIMD, automatic threads, f64 storage; the u16 columns when they fit).
fn assemble(
    spec: &NetworkSpec,
    dt: f64,
    input_names: Vec<String>,
    rows: Rows,
    mods: ModRows,
) -> Network {
    let n = spec.neurons.len();
    let columns = n + input_names.len();
    let synapses = rows.col.iter().filter(|&&c| (c as usize) < n).count();
    let col16 = if columns <= u16::MAX as usize {
        rows.col.iter().map(|&c| c as u16).collect()
    } else {
        Vec::new()
    };
    Network {
        dt,
        names: spec.neurons.iter().map(|s| s.name.clone()).collect(),
        input_names,
        params: neuron_params(spec, rows.w, rows.v, mods.wm),
        row_ptr: rows.row_ptr,
        col: rows.col,
        synapses,
        mod_ptr: mods.mod_ptr,
        mod_from: mods.mod_from,
        mod_slot: mods.mod_slot,
        delay: mods.delay,
        hist_neuron: mods.hist_neuron,
        hist_depth: mods.hist_depth,
        avx2: false,
        avx512: false,
        threads: 0,
        parts: Vec::new(),
        group_col: Vec::new(),
        group_w: Vec::new(),
        group_v: Vec::new(),
        mods: Vec::new(),
        col16,
        storage: Storage::F64,
        w32: Vec::new(),
        v32: Vec::new(),
        plastic: None,
        gated: None,
        spiking: None,
    }
}

impl Network {
    /// Turns on the SIMD paths the CPU has (detected at run time): AVX2
    /// with FMA when the columns fit its gathers' i32 indices, AVX-512F
    /// for batches on top of it.
    fn detect_simd(&mut self) {
        #[cfg(target_arch = "x86_64")]
        {
            let columns = self.columns();
            self.avx2 = std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
                && columns < i32::MAX as usize;
            self.avx512 = self.avx2 && std::arch::is_x86_feature_detected!("avx512f");
        }
    }
}
