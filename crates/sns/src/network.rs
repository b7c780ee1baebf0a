//! The compiled network and its step: the paper's Eqs 1-11 exactly as the
//! README states them (the backward-Euler form that never divides by zero).
//!
//! [`compile`] validates a [`NetworkSpec`] once and lays it out as sparse
//! rows (CSR). [`Network::step`] is infallible and allocation-free; all
//! mutable data lives in a [`State`], so one network serves many states
//! ([`Network::step_batch`] steps many at once, bit-identical to one by one).

use std::collections::HashMap;

use crate::error::{ItemRef, SpecError};
use crate::spec::NetworkSpec;

/// A compiled, immutable network for one time step `dt`.
#[derive(Debug, Clone)]
pub struct Network {
    dt: f64,
    names: Vec<String>,
    input_names: Vec<String>,
    tau: Vec<f64>,
    bias: Vec<f64>,
    init: Vec<f64>,
    /// Synapse rows: for neuron i, entries `syn_ptr[i]..syn_ptr[i+1]`.
    syn_ptr: Vec<u32>,
    syn_from: Vec<u32>,
    syn_w: Vec<f64>,
    syn_v: Vec<f64>,
    /// Input rows: for neuron i, entries `in_ptr[i]..in_ptr[i+1]`.
    in_ptr: Vec<u32>,
    in_idx: Vec<u32>,
    in_gain: Vec<f64>,
    /// Neurons with a modulatory row, and their parameters.
    mod_rows: Vec<ModRow>,
    /// Modulatory entries: (history slot of the presynaptic neuron, weight).
    mod_slot: Vec<u32>,
    mod_w: Vec<f64>,
    /// Neurons whose past outputs are kept (presynaptic to a modulatory link).
    hist_neuron: Vec<u32>,
    /// Depth of the output history (the largest delay in steps).
    hist_depth: usize,
    /// Per neuron: output factor applies (k > 0 and a row exists).
    modulated: Vec<bool>,
    /// Per neuron: no synapse of the row has a conductance (g = 1).
    no_v: Vec<bool>,
    /// Per neuron: dt / (tau + dt), the update weight when g = 1.
    z0: Vec<f64>,
    /// Per neuron, packed for the step's hot loop.
    rows: Vec<Row>,
}

/// What the step needs of one neuron, in one place. The ranges index
/// `syn_*` and `in_*`; `compile` makes them in bounds.
#[derive(Debug, Clone, Copy)]
struct Row {
    syn: (u32, u32),
    inp: (u32, u32),
    bias: f64,
    tau: f64,
    z0: f64,
    no_v: bool,
}

#[derive(Debug, Clone, Copy)]
struct ModRow {
    neuron: u32,
    start: u32,
    end: u32,
    k: f64,
    divide: bool,
    tau_m: f64,
    beta: f64,
    delay: usize,
}

/// The mutable state of one network: `h`, `y`, `a` per neuron, the output
/// history that feeds delayed modulation, and the step counter.
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    h: Vec<f64>,
    y: Vec<f64>,
    a: Vec<f64>,
    hist: Vec<f64>,
    t: u64,
}

impl State {
    /// Membrane states h_t (normalized).
    pub fn h(&self) -> &[f64] {
        &self.h
    }
    /// Outputs y_t.
    pub fn y(&self) -> &[f64] {
        &self.y
    }
    /// Modulation activities a_t.
    pub fn a(&self) -> &[f64] {
        &self.a
    }
    /// Steps taken since the initial state.
    pub fn steps(&self) -> u64 {
        self.t
    }
    /// True when every h, y and a is finite.
    pub fn is_finite(&self) -> bool {
        self.h
            .iter()
            .chain(&self.y)
            .chain(&self.a)
            .all(|v| v.is_finite())
    }
}

/// Which variable a recording takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Var {
    /// Output y.
    Y,
    /// Membrane state h.
    H,
    /// Modulation activity a.
    A,
}

impl State {
    /// The chosen variable for every neuron.
    pub fn var(&self, var: Var) -> &[f64] {
        match var {
            Var::Y => &self.y,
            Var::H => &self.h,
            Var::A => &self.a,
        }
    }
}

/// Most delayed output values a state keeps (presynaptic modulators x
/// delay steps): 50 M values, 400 MB.
pub const MAX_HISTORY: usize = 50_000_000;

/// Delay in whole steps: `max(1, floor(delay / dt + 0.5))`.
pub fn delay_steps(delay_s: f64, dt: f64) -> usize {
    ((delay_s / dt + 0.5).floor() as usize).max(1)
}

/// Validates `spec` and compiles it for time step `dt` (s).
pub fn compile(spec: &NetworkSpec, dt: f64) -> Result<Network, SpecError> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(SpecError::BadDt(dt));
    }
    spec.validate()?;
    let n = spec.neurons.len();
    let max = u32::MAX as usize;
    for (what, count) in [
        ("neurons", n),
        ("synapses", spec.synapses.len()),
        ("inputs", spec.inputs.len()),
        ("modulatory links", spec.modulatory.len()),
    ] {
        if count > max {
            return Err(SpecError::TooLarge { what, count, max });
        }
    }
    let index: HashMap<&str, usize> = spec
        .neurons
        .iter()
        .enumerate()
        .map(|(i, s)| (s.name.as_str(), i))
        .collect();
    let input_names: Vec<String> = spec.input_names().iter().map(|s| s.to_string()).collect();
    let input_index: HashMap<&str, usize> = input_names
        .iter()
        .enumerate()
        .map(|(i, s)| (s.as_str(), i))
        .collect();

    // Synapses: sum duplicates, keep rows sorted by presynaptic index.
    let mut rows: Vec<Vec<(u32, f64, f64)>> = vec![Vec::new(); n];
    for s in &spec.synapses {
        let (to, from) = (index[s.to.as_str()], index[s.from.as_str()] as u32);
        rows[to].push((from, s.w, s.v));
    }
    let (mut syn_ptr, mut syn_from, mut syn_w, mut syn_v) = (vec![0u32], vec![], vec![], vec![]);
    for row in &mut rows {
        // Stable sort keeps file order among duplicates, which are summed.
        row.sort_by_key(|e| e.0);
        for &(f, w, v) in row.iter() {
            if syn_from.len() > *syn_ptr.last().unwrap_or(&0) as usize
                && syn_from.last() == Some(&f)
            {
                *syn_w.last_mut().expect("non-empty") += w;
                *syn_v.last_mut().expect("non-empty") += v;
            } else {
                syn_from.push(f);
                syn_w.push(w);
                syn_v.push(v);
            }
        }
        syn_ptr.push(syn_from.len() as u32);
    }

    let mut in_rows: Vec<Vec<(u32, f64)>> = vec![Vec::new(); n];
    for s in &spec.inputs {
        let (to, idx) = (index[s.to.as_str()], input_index[s.name.as_str()] as u32);
        match in_rows[to].iter_mut().find(|e| e.0 == idx) {
            Some(e) => e.1 += s.gain,
            None => in_rows[to].push((idx, s.gain)),
        }
    }
    let (mut in_ptr, mut in_idx, mut in_gain) = (vec![0u32], vec![], vec![]);
    for row in &in_rows {
        for &(i, g) in row {
            in_idx.push(i);
            in_gain.push(g);
        }
        in_ptr.push(in_idx.len() as u32);
    }

    // Modulatory rows: presynaptic neurons get history slots.
    let mut mrows: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
    for m in &spec.modulatory {
        let (to, from) = (index[m.to.as_str()], index[m.from.as_str()]);
        match mrows[to].iter_mut().find(|e| e.0 == from) {
            Some(e) => e.1 += m.weight,
            None => mrows[to].push((from, m.weight)),
        }
    }
    let mut slot_of: HashMap<usize, u32> = HashMap::new();
    let mut hist_neuron = Vec::new();
    let (mut mod_rows, mut mod_slot, mut mod_w) = (Vec::new(), Vec::new(), Vec::new());
    let mut hist_depth = 0;
    let mut modulated = vec![false; n];
    for (i, row) in mrows.iter_mut().enumerate() {
        if row.is_empty() {
            continue;
        }
        row.sort_by_key(|e| e.0);
        let s = &spec.neurons[i];
        let m = &spec.modulation;
        let delay_s = s.delay.unwrap_or(m.delay);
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
        let delay = delay_steps(delay_s, dt);
        hist_depth = hist_depth.max(delay);
        let start = mod_slot.len() as u32;
        for &(from, w) in row.iter() {
            let slot = *slot_of.entry(from).or_insert_with(|| {
                hist_neuron.push(from as u32);
                (hist_neuron.len() - 1) as u32
            });
            mod_slot.push(slot);
            mod_w.push(w);
        }
        modulated[i] = s.k > 0.0;
        mod_rows.push(ModRow {
            neuron: i as u32,
            start,
            end: mod_slot.len() as u32,
            k: s.k,
            divide: s.alpha == -1,
            tau_m: s.tau_m.unwrap_or(m.tau_m),
            beta: s.beta.unwrap_or(m.beta),
            delay,
        });
    }

    if hist_neuron.len().saturating_mul(hist_depth) > MAX_HISTORY {
        return Err(SpecError::TooLarge {
            what: "delayed output values to keep (presynaptic modulators x delay steps)",
            count: hist_neuron.len().saturating_mul(hist_depth),
            max: MAX_HISTORY,
        });
    }
    let no_v: Vec<bool> = (0..n)
        .map(|i| {
            syn_v[syn_ptr[i] as usize..syn_ptr[i + 1] as usize]
                .iter()
                .all(|&v| v == 0.0)
        })
        .collect();
    let z0: Vec<f64> = spec.neurons.iter().map(|s| dt / (s.tau + dt)).collect();
    let rows = (0..n)
        .map(|i| Row {
            syn: (syn_ptr[i], syn_ptr[i + 1]),
            inp: (in_ptr[i], in_ptr[i + 1]),
            bias: spec.neurons[i].bias,
            tau: spec.neurons[i].tau,
            z0: z0[i],
            no_v: no_v[i],
        })
        .collect();
    Ok(Network {
        dt,
        names: spec.neurons.iter().map(|s| s.name.clone()).collect(),
        input_names,
        tau: spec.neurons.iter().map(|s| s.tau).collect(),
        bias: spec.neurons.iter().map(|s| s.bias).collect(),
        init: spec.neurons.iter().map(|s| s.init).collect(),
        in_ptr,
        in_idx,
        in_gain,
        mod_rows,
        mod_slot,
        mod_w,
        hist_neuron,
        hist_depth,
        modulated,
        no_v,
        z0,
        rows,
        syn_ptr,
        syn_from,
        syn_w,
        syn_v,
    })
}

/// Partial sums per synapse row (see [`row_sums`]).
const LANES: usize = 4;
/// `(sum w y, sum v y)` over one synapse row, in [`LANES`] interleaved
/// partial sums (synapse p to lane p % LANES, combined in a fixed order),
/// which breaks the floating-point add dependency chain. With `V = false`
/// the conductances are skipped (they are all zero). [`Network::step_batch`]
/// follows the same order.
///
/// # Safety
/// Every entry of `from` must be `< y.len()` (true of the rows `compile`
/// builds, whose entries are neuron indices, with `y` a state of the same
/// network).
#[inline(always)]
unsafe fn row_sums<const V: bool>(from: &[u32], w: &[f64], v: &[f64], y: &[f64]) -> (f64, f64) {
    let n = from.len();
    assert!(w.len() == n && v.len() == n);
    debug_assert!(from.iter().all(|&j| (j as usize) < y.len()));
    let mut wy = [0.0; LANES];
    let mut vy = [0.0; LANES];
    // SAFETY (every `get_unchecked` below): `e < n`, the common length of
    // `from`, `w` and `v` (asserted above), and `from[e] < y.len()` (the
    // caller's contract).
    let term = |e: usize| unsafe {
        let yj = *y.get_unchecked(*from.get_unchecked(e) as usize);
        (
            *w.get_unchecked(e) * yj,
            if V { *v.get_unchecked(e) * yj } else { 0.0 },
        )
    };
    let mut e = 0;
    while e + LANES <= n {
        for l in 0..LANES {
            let (a, b) = term(e + l);
            wy[l] += a;
            if V {
                vy[l] += b;
            }
        }
        e += LANES;
    }
    for l in 0..n - e {
        let (a, b) = term(e + l);
        wy[l] += a;
        if V {
            vy[l] += b;
        }
    }
    (combine(&wy), combine(&vy))
}

/// The fixed combination order of the lane sums.
#[inline]
fn combine(acc: &[f64; LANES]) -> f64 {
    (acc[0] + acc[1]) + (acc[2] + acc[3])
}

#[inline]
fn clip01(h: f64) -> f64 {
    h.clamp(0.0, 1.0)
}

/// Eqs 2-5 for one neuron: the new membrane state from `h_{t-1}`, the
/// numerator `num = b + W y + G x` and the conductance sum `vy = V y`.
/// Without conductances (`no_v`, g = 1) the weight `z0 = dt/(tau + dt)` is
/// precomputed; with them, `(1 - z) h + z num/g` with `z = dt g/(tau + dt g)`
/// is evaluated as `(tau h + dt num)/(tau + dt g)`, one division (tau = 0
/// gives `num/g`).
#[inline(always)]
fn eq5(h: f64, num: f64, vy: f64, no_v: bool, tau: f64, z0: f64, dt: f64) -> f64 {
    if no_v {
        (1.0 - z0) * h + z0 * num
    } else {
        let g = 1.0 + vy;
        (tau * h + dt * num) / (tau + dt * g)
    }
}

/// Eqs 8-11 for one neuron: the new modulation activity from `a_{t-1}` and
/// `u_t`. `(1 - z~) a + z~ u~` with `u~ = u/c` and `z~ = dt c/(tau_m + dt c)`
/// is evaluated as `(tau_m a + dt u)/(tau_m + dt c)`: one division and no
/// 0/0 at u = 0; with beta = 0 and u = 0 (c = 0) `a` is returned unchanged.
#[inline]
fn modulation_update(a: f64, u: f64, tau_m: f64, beta: f64, dt: f64) -> f64 {
    let c = beta + (1.0 - beta) * u;
    if c == 0.0 {
        return a; // beta = 0 and u = 0: z~ = 0, a holds exactly
    }
    (tau_m * a + dt * u) / (tau_m + dt * c)
}

/// Eq 6: the output factor `(1 + k a)^alpha`.
#[inline]
fn output_factor(k: f64, a: f64, divide: bool) -> f64 {
    if divide {
        1.0 / (1.0 + k * a)
    } else {
        1.0 + k * a
    }
}

impl Network {
    /// Number of neurons.
    pub fn len(&self) -> usize {
        self.names.len()
    }
    /// Always false: a compiled network has at least one neuron.
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }
    /// Time step (s).
    pub fn dt(&self) -> f64 {
        self.dt
    }
    /// Neuron names, in spec order (the index of every per-neuron slice).
    pub fn names(&self) -> &[String] {
        &self.names
    }
    /// Input names, in the order `step` expects them.
    pub fn input_names(&self) -> &[String] {
        &self.input_names
    }
    /// Index of a neuron by name.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }
    /// Index of an input by name.
    pub fn input_index(&self, name: &str) -> Option<usize> {
        self.input_names.iter().position(|n| n == name)
    }
    /// Number of synapse entries after merging duplicates.
    pub fn synapse_count(&self) -> usize {
        self.syn_from.len()
    }

    /// The initial state: h_0 = init, y_0 = clip(h_0, 0, 1), a_0 = 0, and
    /// y_s = y_0 for every s <= 0 in the modulation history.
    pub fn state(&self) -> State {
        let y: Vec<f64> = self.init.iter().map(|&h| clip01(h)).collect();
        let mut hist = vec![0.0; self.hist_neuron.len() * self.hist_depth];
        for (slot, &j) in self.hist_neuron.iter().enumerate() {
            hist[slot * self.hist_depth..(slot + 1) * self.hist_depth].fill(y[j as usize]);
        }
        State {
            h: self.init.clone(),
            y,
            a: vec![0.0; self.len()],
            hist,
            t: 0,
        }
    }

    /// One step t-1 -> t with inputs `x` (one value per [`Network::input_names`]).
    ///
    /// Panics only if `x.len()` differs from the number of inputs (a
    /// programming error, like an out-of-bounds index).
    pub fn step(&self, s: &mut State, x: &[f64]) {
        assert_eq!(
            x.len(),
            self.input_names.len(),
            "Network::step: {} inputs given, the network has {}",
            x.len(),
            self.input_names.len()
        );
        let dt = self.dt;
        // Eqs 2-5 for every neuron, from y_{t-1}; y is rewritten below.
        assert!(
            s.h.len() == self.len()
                && s.y.len() == self.len()
                && s.hist.len() == self.hist_neuron.len() * self.hist_depth,
            "Network::step: a state of another network"
        );
        let y = &s.y;
        for (h, row) in s.h.iter_mut().zip(&self.rows) {
            let (a, b) = (row.syn.0 as usize, row.syn.1 as usize);
            let (c, d) = (row.inp.0 as usize, row.inp.1 as usize);
            // SAFETY: `compile` makes every row's ranges lie within `syn_*`
            // and `in_*`, every `syn_from` entry a neuron index (< y.len(),
            // asserted above) and every `in_idx` entry an input index
            // (< x.len(), asserted above).
            let (from, w, v, idx, gain) = unsafe {
                (
                    self.syn_from.get_unchecked(a..b),
                    self.syn_w.get_unchecked(a..b),
                    self.syn_v.get_unchecked(a..b),
                    self.in_idx.get_unchecked(c..d),
                    self.in_gain.get_unchecked(c..d),
                )
            };
            // SAFETY: as above, `from` holds neuron indices of this network.
            let (wy, vy) = unsafe {
                if row.no_v {
                    row_sums::<false>(from, w, v, y)
                } else {
                    row_sums::<true>(from, w, v, y)
                }
            };
            let mut num = row.bias + wy;
            for (&m, &g) in idx.iter().zip(gain) {
                num += g * unsafe { *x.get_unchecked(m as usize) };
            }
            *h = eq5(*h, num, vy, row.no_v, row.tau, row.z0, dt);
        }
        // Eqs 7-11: u_t from the delayed outputs y_{t-d}, stored at (t - d) mod depth
        // (a row exists only when depth >= 1).
        let depth = self.hist_depth;
        for r in &self.mod_rows {
            let mut u = 0.0;
            let at = (s.t as usize + 1 + depth - r.delay) % depth;
            for e in r.start as usize..r.end as usize {
                u += self.mod_w[e] * s.hist[self.mod_slot[e] as usize * depth + at];
            }
            let i = r.neuron as usize;
            s.a[i] = modulation_update(s.a[i], u, r.tau_m, r.beta, dt);
        }
        // Eqs 1 and 6.
        for i in 0..self.len() {
            s.y[i] = clip01(s.h[i]);
        }
        for r in &self.mod_rows {
            let i = r.neuron as usize;
            if self.modulated[i] {
                s.y[i] *= output_factor(r.k, s.a[i], r.divide);
            }
        }
        s.t += 1;
        if depth > 0 {
            let at = s.t as usize % depth;
            for (slot, &j) in self.hist_neuron.iter().enumerate() {
                s.hist[slot * depth + at] = s.y[j as usize];
            }
        }
    }

    /// A batch of `len` independent copies of the initial state.
    pub fn batch_state(&self, len: usize) -> BatchState {
        let one = self.state();
        let mut b = BatchState {
            len,
            h: vec![0.0; self.len() * len],
            y: vec![0.0; self.len() * len],
            a: vec![0.0; self.len() * len],
            hist: vec![0.0; one.hist.len() * len],
            t: 0,
            num: vec![0.0; len],
            g: vec![0.0; len],
            wy: vec![0.0; LANES * len],
            vy: vec![0.0; LANES * len],
        };
        for k in 0..len {
            b.set(k, &one);
        }
        b
    }

    /// Steps every state of the batch once. `x` holds the inputs state by
    /// state: `x[k * n_inputs + m]` is input m of state k. The result is
    /// bit-identical to calling [`Network::step`] on each state alone
    /// (same operations in the same order); weights are read once per batch.
    pub fn step_batch(&self, b: &mut BatchState, x: &[f64]) {
        let (nb, nin) = (b.len, self.input_names.len());
        assert!(
            b.h.len() == self.len() * nb
                && b.hist.len() == self.hist_neuron.len() * self.hist_depth * nb,
            "Network::step_batch: a batch of another network"
        );
        assert_eq!(
            x.len(),
            nb * nin,
            "Network::step_batch: {} inputs given, expected {} states x {} inputs",
            x.len(),
            nb,
            nin
        );
        let dt = self.dt;
        for i in 0..self.len() {
            b.wy.fill(0.0);
            b.vy.fill(0.0);
            let (start, end) = (self.syn_ptr[i] as usize, self.syn_ptr[i + 1] as usize);
            for e in start..end {
                let (w, v) = (self.syn_w[e], self.syn_v[e]);
                let lane = (e - start) % LANES;
                let yj = &b.y[self.syn_from[e] as usize * nb..][..nb];
                let wy = &mut b.wy[lane * nb..][..nb];
                let vy = &mut b.vy[lane * nb..][..nb];
                for ((wy, vy), &y) in wy.iter_mut().zip(vy.iter_mut()).zip(yj) {
                    *wy += w * y;
                    *vy += v * y;
                }
            }
            for k in 0..nb {
                let lanes = |acc: &[f64]| std::array::from_fn::<f64, LANES, _>(|l| acc[l * nb + k]);
                b.num[k] = self.bias[i] + combine(&lanes(&b.wy));
                b.g[k] = combine(&lanes(&b.vy));
            }
            for e in self.in_ptr[i] as usize..self.in_ptr[i + 1] as usize {
                let (gain, m) = (self.in_gain[e], self.in_idx[e] as usize);
                for (k, num) in b.num.iter_mut().enumerate() {
                    *num += gain * x[k * nin + m];
                }
            }
            let (tau, no_v, z0) = (self.tau[i], self.no_v[i], self.z0[i]);
            let h = &mut b.h[i * nb..][..nb];
            for ((h, &num), &vy) in h.iter_mut().zip(&b.num).zip(&b.g) {
                *h = eq5(*h, num, vy, no_v, tau, z0, dt);
            }
        }
        let depth = self.hist_depth;
        let slots = self.hist_neuron.len();
        for r in &self.mod_rows {
            let at = (b.t as usize + 1 + depth - r.delay) % depth;
            let i = r.neuron as usize;
            for k in 0..nb {
                let hist = &b.hist[k * slots * depth..];
                let mut u = 0.0;
                for e in r.start as usize..r.end as usize {
                    u += self.mod_w[e] * hist[self.mod_slot[e] as usize * depth + at];
                }
                let a = &mut b.a[i * nb + k];
                *a = modulation_update(*a, u, r.tau_m, r.beta, dt);
            }
        }
        for (y, &h) in b.y.iter_mut().zip(&b.h) {
            *y = clip01(h);
        }
        for r in &self.mod_rows {
            let i = r.neuron as usize;
            if self.modulated[i] {
                for k in 0..nb {
                    b.y[i * nb + k] *= output_factor(r.k, b.a[i * nb + k], r.divide);
                }
            }
        }
        b.t += 1;
        if depth > 0 {
            let at = b.t as usize % depth;
            for k in 0..nb {
                for (slot, &j) in self.hist_neuron.iter().enumerate() {
                    b.hist[(k * slots + slot) * depth + at] = b.y[j as usize * nb + k];
                }
            }
        }
    }
}

/// Many independent states of one network, stored neuron-major
/// (`v[i * len + k]` is neuron i of state k) so a weight is read once per step.
#[derive(Debug, Clone)]
pub struct BatchState {
    len: usize,
    h: Vec<f64>,
    y: Vec<f64>,
    a: Vec<f64>,
    hist: Vec<f64>,
    t: u64,
    num: Vec<f64>,
    /// Per state: the conductance sum V y of the current row.
    g: Vec<f64>,
    wy: Vec<f64>,
    vy: Vec<f64>,
}

impl BatchState {
    /// Number of states.
    pub fn len(&self) -> usize {
        self.len
    }
    /// True for an empty batch.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// A copy of state `k` as a single [`State`].
    pub fn get(&self, k: usize) -> State {
        let n = self.h.len() / self.len.max(1);
        let per = self.hist.len() / self.len.max(1);
        State {
            h: (0..n).map(|i| self.h[i * self.len + k]).collect(),
            y: (0..n).map(|i| self.y[i * self.len + k]).collect(),
            a: (0..n).map(|i| self.a[i * self.len + k]).collect(),
            hist: self.hist[k * per..(k + 1) * per].to_vec(),
            t: self.t,
        }
    }
    /// Overwrites state `k` (the batch's step counter is shared and kept).
    /// Panics if `k` is out of range or `s` has another shape.
    pub fn set(&mut self, k: usize, s: &State) {
        assert!(
            k < self.len
                && s.h.len() * self.len == self.h.len()
                && s.hist.len() * self.len == self.hist.len(),
            "BatchState::set: state {k} of {} or a state of another network",
            self.len
        );
        for (i, ((&h, &y), &a)) in s.h.iter().zip(&s.y).zip(&s.a).enumerate() {
            self.h[i * self.len + k] = h;
            self.y[i * self.len + k] = y;
            self.a[i * self.len + k] = a;
        }
        let per = s.hist.len();
        self.hist[k * per..(k + 1) * per].copy_from_slice(&s.hist);
    }
}
