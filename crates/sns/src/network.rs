//! The compiled network and its step: the paper's Eqs 1-11 exactly as the
//! README states them (the backward-Euler form that never divides by zero).
//!
//! # Layout
//!
//! [`compile`] validates a [`NetworkSpec`] once and lays it out as one
//! sparse matrix (CSR): row i lists the columns that feed neuron i, sorted,
//! duplicates summed. Columns `0..n` are the neurons' outputs `y`, columns
//! `n..n + inputs` are the external inputs `x`, so an input gain is just
//! another entry of the row (its `w`, with `v = 0`). The numbers live in
//! [`Params`] (per neuron, per entry, per modulatory entry); everything the
//! step derives from them (`z0 = dt/(tau + dt)`, which rows have
//! conductances, which neurons have tau = 0) is recomputed by
//! [`Network::refresh`], which sorts the rows into classes so that each class
//! is one branch-free loop: current-only rows (`g = 1`), rows with
//! conductances, tau = 0 rows of either kind; rows longer than
//! [`LONG_ROW`] entries sum in eight interleaved partial sums. Modulated
//! neurons (Eqs 7-11) are a further list. Every sum of products (`W y`,
//! `V y`, `G x`, `Wm y`) adds each term with one rounding, a fused
//! multiply-add (`f64::mul_add`): the FMA instruction where the CPU has
//! it, a correctly rounded library call otherwise, so the bits do not
//! depend on the CPU. It halves the floating-point operations of a row.
//!
//! There is one kernel. A [`BatchState`] holds `len` independent states
//! neuron-major (`v[i * len + k]` is neuron i of state k), so a row's sum
//! runs across the batch in vector registers while its weights are read
//! once; a [`State`] is a batch of one, and [`Network::step`] is
//! [`Network::step_batch`] on it. Every state's arithmetic is the same in
//! any batch size, so a state stepped alone and in a batch agree bit for bit.
//!
//! On x86-64 with AVX2 and FMA (detected at run time) the same kernel is
//! compiled for them (batches: AVX-512F when present); one state then steps the
//! short rows of a class four at a time, one row per vector lane (entries
//! interleaved and padded with zeros that read a column of zeros), and
//! long rows with gathers (eight partial sums in two registers of four
//! lanes), reading the columns as u16 when every column
//! fits (`col16`: 18 instead of 20 bytes per entry, what bounds a large
//! network's step). Those gathers are the only `unsafe` code; the
//! indices they rely on are checked once when the layout is built
//! (`validate_layout`, `build_groups`), and the lengths at each step.
//! Every path gives the bits of the portable kernel
//! ([`Network::limit_simd`] lets the tests compare them).
//!
//! The rows are cut into parts of consecutive neurons (`Part`), each with
//! its own classes and groups; a network of at least 2^18 entries steps
//! its parts in parallel on rayon's pool ([`Network::set_threads`]), each
//! part writing its own slice of `h`, so no `unsafe` is needed for it. A
//! large network's step is bound by memory bandwidth (18 bytes per entry
//! streamed from cache), which a second core doubles. A batch's values sit
//! on 64-byte boundaries (`Lanes`), so a neuron's states load in whole
//! cache lines.
//!
//! [`Storage::F32`] (opt-in, [`Network::set_storage`]) makes `refresh`
//! keep every `w` and `v` rounded to f32 (`w32`, `v32`, and the rounded
//! values in the row groups), which the step reads with f64 arithmetic:
//! 10 bytes per entry, exactly the f64 step of the rounded network.
//! Magnitudes of h and a below `f64::MIN_POSITIVE` are set to +0 (see
//! `flush`).

use std::collections::HashMap;
use std::ops::Range;

use rayon::prelude::*;

use crate::error::{ItemRef, SpecError, StateError};
use crate::spec::NetworkSpec;

/// Rows with more entries than this sum in eight interleaved partial sums
/// (entry e to partial sum e % 8, combined as
/// `((s0 + s1) + (s2 + s3)) + ((s4 + s5) + (s6 + s7))`), which breaks the
/// add dependency chain of long rows (two 4-lane registers); shorter
/// rows sum in entry order.
pub const LONG_ROW: usize = 16;

/// Partial sums of a long row.
const PARTS: usize = 8;

/// `((s0 + s1) + (s2 + s3)) + ((s4 + s5) + (s6 + s7))`.
#[inline(always)]
fn combine(s: &[f64; PARTS]) -> f64 {
    ((s[0] + s[1]) + (s[2] + s[3])) + ((s[4] + s[5]) + (s[6] + s[7]))
}

/// How the kernel stores the entries' `w` and `v` (see
/// [`Network::set_storage`]). The arithmetic is f64 in both.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Storage {
    /// The parameters as they are (the arithmetic of record).
    #[default]
    F64,
    /// Every entry's `w` and `v` rounded to the nearest f32 when
    /// [`Network::refresh`] runs, and read as f32 by the step: half the
    /// bytes per entry for large networks, whose step is bound by memory
    /// bandwidth. The step is then exactly the f64 step of the network
    /// with those rounded values (relative change of each value at most
    /// 2^-24, about 6e-8, for magnitudes in f32's normal range 1.2e-38 to
    /// 3.4e38; larger values become infinite, smaller ones lose precision).
    F32,
}

/// Most delayed output values a state keeps (presynaptic modulators x
/// delay steps): 50 M values, 400 MB.
pub const MAX_HISTORY: usize = 50_000_000;

/// Delay in whole steps: `max(1, floor(delay / dt + 0.5))`.
pub fn delay_steps(delay_s: f64, dt: f64) -> usize {
    ((delay_s / dt + 0.5).floor() as usize).max(1)
}

/// The numbers of a compiled network, in the layout the kernel reads.
///
/// Per neuron (spec order): `tau`, `bias`, `init`, `k`, `alpha`, `tau_m`,
/// `beta`. Per row entry (see [`Network::row`]): `w` and `v`; an entry of
/// an input column holds the input's gain in `w` and must keep `v = 0`.
/// Per modulatory entry (see [`Network::mod_row`]): `wm`. Change them
/// through [`Network::params_mut`] and call [`Network::refresh`] before the
/// next step.
#[derive(Debug, Clone, PartialEq)]
pub struct Params {
    /// Membrane time constant (s, >= 0).
    pub tau: Vec<f64>,
    /// Bias b.
    pub bias: Vec<f64>,
    /// Initial membrane state h_0 (used by [`Network::state`]).
    pub init: Vec<f64>,
    /// Modulation strength k (>= 0).
    pub k: Vec<f64>,
    /// Modulation exponent, +1 or -1.
    pub alpha: Vec<i64>,
    /// Modulation time constant tau_m (s, > 0).
    pub tau_m: Vec<f64>,
    /// Modulation decay ratio beta in [0, 1].
    pub beta: Vec<f64>,
    /// Numerator weight of each row entry (W, or G for an input column).
    pub w: Vec<f64>,
    /// Conductance of each row entry (V, >= 0; 0 for input columns).
    pub v: Vec<f64>,
    /// Weight of each modulatory entry (Wm, >= 0).
    pub wm: Vec<f64>,
}

/// One row of the matrix: the columns feeding a neuron and where their
/// entries sit in [`Params::w`] and [`Params::v`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RowView<'a> {
    /// Sorted columns: `< n` a neuron's output, `>= n` input `col - n`.
    pub cols: &'a [u32],
    /// Indices of the entries in [`Params::w`] / [`Params::v`].
    pub entries: Range<usize>,
}

/// The modulatory row of a neuron (Eq 7).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ModRowView<'a> {
    /// Presynaptic neurons, sorted.
    pub from: &'a [u32],
    /// Indices of the entries in [`Params::wm`].
    pub entries: Range<usize>,
    /// The delay d in steps (>= 1; meaningful only for a non-empty row).
    pub delay: usize,
}

/// What the kernel needs of one row, packed.
#[derive(Debug, Clone, Copy)]
struct Row {
    neuron: u32,
    start: u32,
    end: u32,
    bias: f64,
    /// z0 (current-only rows) or tau (rows with conductances).
    p: f64,
    /// 1 - z0 (current-only rows).
    q: f64,
}

/// Four short rows of one class stepped together for one state (one row
/// per vector lane): their entries interleaved and padded to the longest
/// with `w = v = 0` entries that read the zero column, which adds exactly
/// +0 to a sum (sums start at a bias normalised to +0, so none is -0).
#[derive(Debug, Clone, Copy)]
struct Group {
    neuron: [u32; 4],
    /// Rows in use (the last group of a class may hold fewer than 4).
    count: u32,
    /// First entry in `Network::group_*`; `len` entries per row follow, row-interleaved.
    start: u32,
    len: u32,
    bias: [f64; 4],
    p: [f64; 4],
    q: [f64; 4],
}

/// The rows of neurons `first..end`, which one thread steps: their row
/// classes and groups, with `Row::neuron` and `Group::neuron` counted from
/// `first` (so a part writes only its own slice of the state).
#[derive(Debug, Clone, Default)]
struct Part {
    first: u32,
    end: u32,
    classes: [Vec<Row>; CLASSES],
    /// The short classes (0..4) again as groups of four rows, for one state with AVX2.
    groups: [Vec<Group>; 4],
}

/// Entries per part when the number of parts is automatic: a part of
/// this size takes about 0.1 ms per step, far more than handing it to
/// another thread costs.
pub const PART_ENTRIES: usize = 1 << 17;

/// What the kernel needs of one modulated neuron, packed.
#[derive(Debug, Clone, Copy)]
struct ModRow {
    neuron: u32,
    start: u32,
    end: u32,
    delay: u32,
    tau_m: f64,
    beta: f64,
    k: f64,
    /// alpha = -1.
    divide: bool,
    /// k > 0: the output is scaled.
    scaled: bool,
}

/// Number of row classes: (conductances?, tau = 0?, long?).
const CLASSES: usize = 8;

fn class_of(v: bool, instant: bool, long: bool) -> usize {
    v as usize | (instant as usize) << 1 | (long as usize) << 2
}

/// A compiled network for one time step `dt`.
#[derive(Debug, Clone)]
pub struct Network {
    dt: f64,
    names: Vec<String>,
    input_names: Vec<String>,
    params: Params,
    /// CSR rows over columns `[y; x]`.
    row_ptr: Vec<u32>,
    col: Vec<u32>,
    synapses: usize,
    /// Modulatory rows: presynaptic neuron and its history slot per entry.
    mod_ptr: Vec<u32>,
    mod_from: Vec<u32>,
    mod_slot: Vec<u32>,
    /// Per neuron: delay in steps (1 where there is no modulatory row).
    delay: Vec<u32>,
    /// Neurons whose past outputs are kept (presynaptic to a modulatory link).
    hist_neuron: Vec<u32>,
    /// Depth of the output history (the largest delay in steps, 0 without modulation).
    hist_depth: usize,
    /// The CPU has AVX2 and FMA, and the columns fit its gathers' 32-bit indices.
    avx2: bool,
    /// The CPU has AVX-512F (used for batches).
    avx512: bool,
    /// Parts the step runs in parallel: 0 = automatic (see [`Network::set_threads`]).
    threads: usize,
    // Derived by `refresh`:
    /// The rows in parts of consecutive neurons, each stepped by one thread.
    parts: Vec<Part>,
    group_col: Vec<u32>,
    group_w: Vec<f64>,
    group_v: Vec<f64>,
    mods: Vec<ModRow>,
    /// The columns again as u16 when every column (and the zero column)
    /// fits, else empty: what one state's long rows read with AVX2.
    col16: Vec<u16>,
    storage: Storage,
    /// `w` and `v` rounded to f32 (all entries) when `storage` is F32, else empty.
    w32: Vec<f32>,
    v32: Vec<f32>,
}

/// Validates `spec` and compiles it for time step `dt` (s).
pub fn compile(spec: &NetworkSpec, dt: f64) -> Result<Network, SpecError> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(SpecError::BadDt(dt));
    }
    spec.validate()?;
    let n = spec.neurons.len();
    let input_names: Vec<String> = spec.input_names().iter().map(|s| s.to_string()).collect();
    let nin = input_names.len();
    let max = u32::MAX as usize;
    for (what, count) in [
        ("neurons and inputs", n + nin),
        (
            "synapses and inputs",
            spec.synapses.len() + spec.inputs.len(),
        ),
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
    let input_index: HashMap<&str, usize> = input_names
        .iter()
        .enumerate()
        .map(|(i, s)| (s.as_str(), i))
        .collect();

    // Rows over [y; x]: synapses, then inputs as columns n + m; sorted by
    // column (stable, so duplicates are summed in file order).
    let mut rows: Vec<Vec<(u32, f64, f64)>> = vec![Vec::new(); n];
    for s in &spec.synapses {
        let (to, from) = (index[s.to.as_str()], index[s.from.as_str()] as u32);
        rows[to].push((from, s.w, s.v));
    }
    for s in &spec.inputs {
        let (to, m) = (index[s.to.as_str()], input_index[s.name.as_str()]);
        rows[to].push(((n + m) as u32, s.gain, 0.0));
    }
    let (mut row_ptr, mut col, mut w, mut v) = (vec![0u32], vec![], vec![], vec![]);
    for row in &mut rows {
        row.sort_by_key(|e| e.0);
        let start = col.len();
        for &(c, wc, vc) in row.iter() {
            if col.len() > start && col.last() == Some(&c) {
                *w.last_mut().expect("non-empty") += wc;
                *v.last_mut().expect("non-empty") += vc;
            } else {
                col.push(c);
                w.push(wc);
                v.push(vc);
            }
        }
        row_ptr.push(col.len() as u32);
    }
    let synapses = col.iter().filter(|&&c| (c as usize) < n).count();

    // Modulatory rows: presynaptic neurons get history slots.
    let mut mrows: Vec<Vec<(u32, f64)>> = vec![Vec::new(); n];
    for m in &spec.modulatory {
        let (to, from) = (index[m.to.as_str()], index[m.from.as_str()] as u32);
        mrows[to].push((from, m.weight));
    }
    let mut slot_of: HashMap<u32, u32> = HashMap::new();
    let mut hist_neuron = Vec::new();
    let (mut mod_ptr, mut mod_from, mut mod_slot, mut wm) = (vec![0u32], vec![], vec![], vec![]);
    let mut delay = vec![1u32; n];
    let mut hist_depth = 0;
    for (i, row) in mrows.iter_mut().enumerate() {
        row.sort_by_key(|e| e.0);
        let start = mod_from.len();
        for &(from, wt) in row.iter() {
            if mod_from.len() > start && mod_from.last() == Some(&from) {
                *wm.last_mut().expect("non-empty") += wt;
                continue;
            }
            let slot = *slot_of.entry(from).or_insert_with(|| {
                hist_neuron.push(from);
                (hist_neuron.len() - 1) as u32
            });
            mod_from.push(from);
            mod_slot.push(slot);
            wm.push(wt);
        }
        mod_ptr.push(mod_from.len() as u32);
        if row.is_empty() {
            continue;
        }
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
        let d = delay_steps(delay_s, dt);
        hist_depth = hist_depth.max(d);
        delay[i] = d as u32;
    }
    if hist_neuron.len().saturating_mul(hist_depth) > MAX_HISTORY {
        return Err(SpecError::TooLarge {
            what: "delayed output values to keep (presynaptic modulators x delay steps)",
            count: hist_neuron.len().saturating_mul(hist_depth),
            max: MAX_HISTORY,
        });
    }
    let m = &spec.modulation;
    let params = Params {
        tau: spec.neurons.iter().map(|s| s.tau).collect(),
        bias: spec.neurons.iter().map(|s| s.bias).collect(),
        init: spec.neurons.iter().map(|s| s.init).collect(),
        k: spec.neurons.iter().map(|s| s.k).collect(),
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
    };
    let mut net = Network {
        dt,
        names: spec.neurons.iter().map(|s| s.name.clone()).collect(),
        input_names,
        params,
        row_ptr,
        col,
        synapses,
        mod_ptr,
        mod_from,
        mod_slot,
        delay,
        hist_neuron,
        hist_depth,
        avx2: false,
        avx512: false,
        threads: 0,
        parts: Vec::new(),
        group_col: Vec::new(),
        group_w: Vec::new(),
        group_v: Vec::new(),
        mods: Vec::new(),
        col16: Vec::new(),
        storage: Storage::F64,
        w32: Vec::new(),
        v32: Vec::new(),
    };
    if n + nin <= u16::MAX as usize {
        net.col16 = net.col.iter().map(|&c| c as u16).collect();
    }
    net.validate_layout();
    #[cfg(target_arch = "x86_64")]
    {
        net.avx2 = std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma")
            && n + nin < i32::MAX as usize;
        net.avx512 = net.avx2 && std::arch::is_x86_feature_detected!("avx512f");
    }
    net.refresh()?;
    Ok(net)
}

/// Where the parts of a network with rows `row_ptr` begin and end
/// (neuron indices, first 0, last n): `threads` parts (at most one per
/// neuron), or with 0 one per [`PART_ENTRIES`] entries and at most one per
/// thread of rayon's pool; consecutive neurons of about equal cost (a
/// row's entries plus 8).
fn part_bounds(row_ptr: &[u32], threads: usize) -> Vec<u32> {
    let n = row_ptr.len() - 1;
    let parts = match threads {
        0 => (row_ptr[n] as usize / PART_ENTRIES).clamp(1, rayon::current_num_threads()),
        t => t,
    }
    .min(n)
    .max(1);
    let cost = |i: usize| row_ptr[i] as usize + 8 * i;
    let mut bounds = vec![0u32];
    let mut i = 0;
    for k in 1..parts {
        let target = cost(n) * k / parts;
        while i < n && cost(i) < target {
            i += 1;
        }
        bounds.push(i as u32);
    }
    bounds.push(n as u32);
    bounds
}

#[inline]
fn clip01(h: f64) -> f64 {
    h.clamp(0.0, 1.0)
}

/// Eqs 8-11 for one neuron: the new modulation activity from `a_{t-1}` and
/// `u_t`. `(1 - z~) a + z~ u~` with `u~ = u/c` and `z~ = dt c/(tau_m + dt c)`
/// is evaluated as `(tau_m a + dt u)/(tau_m + dt c)`: one division and no
/// 0/0 at u = 0; with beta = 0 and u = 0 (c = 0) `a` is returned unchanged.
#[inline(always)]
fn modulation_update(a: f64, u: f64, tau_m: f64, beta: f64, dt: f64) -> f64 {
    let c = beta + (1.0 - beta) * u;
    let next = flush((tau_m * a + dt * u) / (tau_m + dt * c));
    if c == 0.0 {
        a // beta = 0 and u = 0: z~ = 0, a holds exactly
    } else {
        next
    }
}

/// Eq 6: the output factor `(1 + k a)^alpha`.
#[inline(always)]
fn output_factor(k: f64, a: f64, divide: bool) -> f64 {
    let f = 1.0 + k * a;
    if divide {
        1.0 / f
    } else {
        f
    }
}

/// Eqs 2-5 for one neuron of a row class: the new membrane state from
/// `h_{t-1}`, the numerator `num = b + W y + G x` and the conductance sum
/// `vy = V y` (g = 1 + vy). Current-only rows: `(1 - z0) h + z0 num`; with
/// conductances `(1 - z) h + z num/g`, `z = dt g/(tau + dt g)`, evaluated as
/// `(tau h + dt num)/(tau + dt g)`; tau = 0: `num/g`.
#[inline(always)]
fn eq5<const V: bool, const INSTANT: bool>(h: f64, num: f64, vy: f64, r: &Row, dt: f64) -> f64 {
    flush(match (V, INSTANT) {
        (false, false) => r.q * h + r.p * num,
        (true, false) => (r.p * h + dt * num) / (r.p + dt * (1.0 + vy)),
        (false, true) => num,
        (true, true) => num / (1.0 + vy),
    })
}

/// A state value of magnitude below `f64::MIN_POSITIVE` (2.2e-308, a
/// subnormal number) becomes +0. Decaying neurons otherwise settle on
/// subnormal fixed points such as h = -5e-324, and every operation on a
/// subnormal costs about a hundred times a normal one on x86. The step
/// differs from the exact equations by at most 2.2e-308 in h and a.
#[inline(always)]
fn flush(x: f64) -> f64 {
    if x.abs() < f64::MIN_POSITIVE {
        0.0
    } else {
        x
    }
}

/// Row sums `(b + sum w u, sum v u)` for states `k0..k0 + C` of a batch of
/// `nb`, `u` neuron-major over the columns, `w` and `v` read as f64 from
/// `W` (f64 or f32, see [`Storage`]). Short rows sum in entry order from
/// `b`; long rows (`LONG`) in eight partial sums from 0 (entry e to sum
/// e % 8), `b + combine(s)`, the same order for every `C`.
#[inline(always)]
fn row_sums<const NB: usize, const C: usize, const V: bool, const LONG: bool, W>(
    cols: &[u32],
    w: &[W],
    v: &[W],
    u: &[f64],
    nb: usize,
    k0: usize,
    bias: f64,
) -> ([f64; C], [f64; C])
where
    W: Copy + Into<f64>,
{
    let nb = if NB > 0 { NB } else { nb };
    let at = |j: u32| &u[j as usize * nb + k0..][..C];
    if !LONG {
        let mut num = [bias; C];
        let mut vy = [0.0; C];
        for ((&j, wj), vj) in cols.iter().zip(w).zip(v) {
            let y = at(j);
            let (wj, vj): (f64, f64) = ((*wj).into(), (*vj).into());
            for c in 0..C {
                num[c] = wj.mul_add(y[c], num[c]);
                if V {
                    vy[c] = vj.mul_add(y[c], vy[c]);
                }
            }
        }
        return (num, vy);
    }
    let mut wl = [[0.0; C]; PARTS];
    let mut vl = [[0.0; C]; PARTS];
    if C == 1 {
        // One state: the partial sums interleaved, for instruction-level parallelism.
        let mut e = 0;
        let len = cols.len();
        while e + PARTS <= len {
            for l in 0..PARTS {
                let y = at(cols[e + l]);
                wl[l][0] = w[e + l].into().mul_add(y[0], wl[l][0]);
                if V {
                    vl[l][0] = v[e + l].into().mul_add(y[0], vl[l][0]);
                }
            }
            e += PARTS;
        }
        for l in 0..len - e {
            let y = at(cols[e + l]);
            wl[l][0] = w[e + l].into().mul_add(y[0], wl[l][0]);
            if V {
                vl[l][0] = v[e + l].into().mul_add(y[0], vl[l][0]);
            }
        }
    } else {
        // Several states: one partial sum at a time, the states in lanes.
        for l in 0..PARTS {
            let (wl, vl) = (&mut wl[l], &mut vl[l]);
            for ((&j, &wj), &vj) in cols.iter().zip(w).zip(v).skip(l).step_by(PARTS) {
                let (wj, vj): (f64, f64) = (wj.into(), vj.into());
                let y = at(j);
                for c in 0..C {
                    wl[c] = wj.mul_add(y[c], wl[c]);
                    if V {
                        vl[c] = vj.mul_add(y[c], vl[c]);
                    }
                }
            }
        }
    }
    let mut num = [0.0; C];
    let mut vy = [0.0; C];
    for c in 0..C {
        num[c] = bias + combine(&std::array::from_fn(|l| wl[l][c]));
        vy[c] = combine(&std::array::from_fn(|l| vl[l][c]));
    }
    (num, vy)
}

/// States per chunk of the batch kernel (held in vector registers).
const CHUNK: usize = 16;
/// States per chunk of what is left of a batch after its chunks of
/// [`CHUNK`] (one AVX-512 register); the last `nb % 8` states go one by one.
const SMALL_CHUNK: usize = 8;

/// Eqs 2-5 for every row of one class, every state of the batch; `w` and
/// `v` are the entries' values as stored (see [`Storage`]).
#[inline(always)]
fn class_rows<const NB: usize, const V: bool, const INSTANT: bool, const LONG: bool, W>(
    rows: &[Row],
    col: &[u32],
    (w, v): (&[W], &[W]),
    u: &[f64],
    h: &mut [f64],
    nb: usize,
    dt: f64,
) where
    W: Copy + Into<f64>,
{
    let nb = if NB > 0 { NB } else { nb };
    for r in rows {
        let (s, e) = (r.start as usize, r.end as usize);
        let (cols, w, v) = (&col[s..e], &w[s..e], &v[s..e]);
        let h = &mut h[r.neuron as usize * nb..][..nb];
        let mut k0 = 0;
        while k0 + CHUNK <= nb {
            chunk_update::<NB, CHUNK, V, INSTANT, LONG, W>(r, (cols, w, v), u, h, nb, k0, dt);
            k0 += CHUNK;
        }
        while k0 + SMALL_CHUNK <= nb {
            chunk_update::<NB, SMALL_CHUNK, V, INSTANT, LONG, W>(r, (cols, w, v), u, h, nb, k0, dt);
            k0 += SMALL_CHUNK;
        }
        while k0 < nb {
            let (num, vy) = row_sums::<NB, 1, V, LONG, W>(cols, w, v, u, nb, k0, r.bias);
            h[k0] = eq5::<V, INSTANT>(h[k0], num[0], vy[0], r, dt);
            k0 += 1;
        }
    }
}

/// Eqs 2-5 for one row, states `k0..k0 + C` of a batch of `nb` (`h` is
/// the row's neuron's states).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn chunk_update<
    const NB: usize,
    const C: usize,
    const V: bool,
    const INSTANT: bool,
    const LONG: bool,
    W,
>(
    r: &Row,
    (cols, w, v): (&[u32], &[W], &[W]),
    u: &[f64],
    h: &mut [f64],
    nb: usize,
    k0: usize,
    dt: f64,
) where
    W: Copy + Into<f64>,
{
    let (num, vy) = row_sums::<NB, C, V, LONG, W>(cols, w, v, u, nb, k0, r.bias);
    let hc: &mut [f64; C] = (&mut h[k0..k0 + C]).try_into().expect("a chunk");
    for ((h, &num), &vy) in hc.iter_mut().zip(&num).zip(&vy) {
        *h = eq5::<V, INSTANT>(*h, num, vy, r, dt);
    }
}

/// Eqs 2-5 for every row class. With `X86` and one state, the short
/// classes step as groups of four rows and the long ones with gathers
/// (`mod simd`); otherwise every class is [`class_rows`].
#[inline(always)]
fn all_rows<const X86: bool, const NB: usize, W>(
    net: &Network,
    part: &Part,
    wv: (&[W], &[W]),
    u: &[f64],
    h: &mut [f64],
    nb: usize,
) where
    W: Copy + Into<f64> + WideLoad,
{
    let (c, col, dt) = (&part.classes, &net.col[..], net.dt);
    #[cfg(target_arch = "x86_64")]
    if X86 && NB == 1 {
        // SAFETY: `X86` only with AVX2 and FMA (`step_batch`); one state, whose `u`
        // has `n + inputs + 1` values (asserted by `step_batch`) and `h` has
        // the part's `end - first` neurons (`rows`); `build_groups` checked
        // every group column `<= n + inputs` and every group's neurons
        // (counted from `first`) and entries in range; `validate_layout`
        // checked every column `< n + inputs` (also in `col16`) and every
        // row's entries within `col`; `refresh` made `w32`, `v32` as long
        // as `col` when they are used.
        unsafe {
            let g = &part.groups;
            simd::groups::<false, false>(&g[0], net, u, h, dt);
            simd::groups::<true, false>(&g[1], net, u, h, dt);
            simd::groups::<false, true>(&g[2], net, u, h, dt);
            simd::groups::<true, true>(&g[3], net, u, h, dt);
            simd::long_rows::<false, false, W>(&c[class_of(false, false, true)], net, wv, u, h);
            simd::long_rows::<true, false, W>(&c[class_of(true, false, true)], net, wv, u, h);
            simd::long_rows::<false, true, W>(&c[class_of(false, true, true)], net, wv, u, h);
            simd::long_rows::<true, true, W>(&c[class_of(true, true, true)], net, wv, u, h);
        }
        return;
    }
    class_rows::<NB, false, false, false, W>(&c[0], col, wv, u, h, nb, dt);
    class_rows::<NB, true, false, false, W>(&c[1], col, wv, u, h, nb, dt);
    class_rows::<NB, false, true, false, W>(&c[2], col, wv, u, h, nb, dt);
    class_rows::<NB, true, true, false, W>(&c[3], col, wv, u, h, nb, dt);
    class_rows::<NB, false, false, true, W>(&c[4], col, wv, u, h, nb, dt);
    class_rows::<NB, true, false, true, W>(&c[5], col, wv, u, h, nb, dt);
    class_rows::<NB, false, true, true, W>(&c[6], col, wv, u, h, nb, dt);
    class_rows::<NB, true, true, true, W>(&c[7], col, wv, u, h, nb, dt);
}

/// Eqs 2-5 for every part of the network: one part in this thread,
/// several in parallel on rayon's pool, each writing its own slice of `h`
/// (its neurons are consecutive). A row's arithmetic does not depend on
/// its part, so the bits do not depend on the number of parts.
#[inline(always)]
fn rows<const X86: bool, const NB: usize, W>(
    net: &Network,
    wv: (&[W], &[W]),
    u: &[f64],
    h: &mut [f64],
    nb: usize,
) where
    W: Copy + Into<f64> + WideLoad + Sync,
{
    if let [part] = &net.parts[..] {
        return all_rows::<X86, NB, W>(net, part, wv, u, h, nb);
    }
    let per = if NB > 0 { NB } else { nb };
    let mut slices = Vec::with_capacity(net.parts.len());
    let mut rest = h;
    for p in &net.parts {
        let (mine, tail) = rest.split_at_mut((p.end - p.first) as usize * per);
        slices.push(mine);
        rest = tail;
    }
    net.parts
        .par_iter()
        .zip(slices)
        .for_each(|(part, h)| part_rows::<X86, NB, W>(net, part, wv, u, h, nb));
}

/// [`all_rows`] of one part in a thread of the pool, compiled for the
/// instruction set the calling kernel was compiled for.
#[inline(always)]
fn part_rows<const X86: bool, const NB: usize, W>(
    net: &Network,
    part: &Part,
    wv: (&[W], &[W]),
    u: &[f64],
    h: &mut [f64],
    nb: usize,
) where
    W: Copy + Into<f64> + WideLoad,
{
    #[cfg(target_arch = "x86_64")]
    if X86 {
        // SAFETY: `X86` only with AVX2 and FMA, and batches (`NB = 0`) only with
        // AVX-512F when `avx512` is set (`step_batch`); `h` is the part's
        // slice (`rows`), the rest is `all_rows`'s contract, which
        // `step_batch` and `refresh` established.
        unsafe {
            if NB == 0 && net.avx512 {
                simd::part_rows512::<W>(net, part, wv, u, h, nb)
            } else {
                simd::part_rows::<NB, W>(net, part, wv, u, h, nb)
            }
        }
        return;
    }
    all_rows::<false, NB, W>(net, part, wv, u, h, nb)
}

/// Eqs 7-11 for one modulated neuron, states `k0..k0 + C`.
#[inline(always)]
fn mod_chunk<const NB: usize, const C: usize>(
    net: &Network,
    r: &ModRow,
    hist: &[f64],
    a: &mut [f64],
    at: usize,
    nb: usize,
    k0: usize,
) {
    let nb = if NB > 0 { NB } else { nb };
    let depth = net.hist_depth;
    let mut u = [0.0; C];
    let (s, e) = (r.start as usize, r.end as usize);
    for (&slot, &wm) in net.mod_slot[s..e].iter().zip(&net.params.wm[s..e]) {
        let past = &hist[(slot as usize * depth + at) * nb + k0..][..C];
        for c in 0..C {
            u[c] = wm.mul_add(past[c], u[c]);
        }
    }
    for (a, &u) in a[k0..k0 + C].iter_mut().zip(&u) {
        *a = modulation_update(*a, u, r.tau_m, r.beta, net.dt);
    }
}

/// The step of every state of a batch: the one kernel.
#[inline(always)]
fn kernel<const X86: bool, const NB: usize>(net: &Network, b: &mut BatchState, x: &[f64]) {
    let (n, nin) = (net.len(), net.input_names.len());
    let nb = if NB > 0 { NB } else { b.len };
    // x_t into the input columns, neuron-major.
    for m in 0..nin {
        let dst = &mut b.u[(n + m) * nb..][..nb];
        for (k, d) in dst.iter_mut().enumerate() {
            *d = x[k * nin + m];
        }
    }
    // Eqs 2-5 from y_{t-1}: every row class, one loop each.
    let (u, h, p) = (&b.u[..], &mut b.h[..], &net.params);
    match net.storage {
        Storage::F64 => rows::<X86, NB, f64>(net, (&p.w, &p.v), u, h, nb),
        Storage::F32 => rows::<X86, NB, f32>(net, (&net.w32, &net.v32), u, h, nb),
    }
    // Eqs 7-11: u_t from y_{t-d}, kept at slot (t - d) mod depth.
    let depth = net.hist_depth;
    for r in &net.mods {
        let at = (b.t as usize + 1 + depth - r.delay as usize) % depth;
        let a = &mut b.a[r.neuron as usize * nb..][..nb];
        let mut k0 = 0;
        while k0 + CHUNK <= nb {
            mod_chunk::<NB, CHUNK>(net, r, &b.hist, a, at, nb, k0);
            k0 += CHUNK;
        }
        while k0 + SMALL_CHUNK <= nb {
            mod_chunk::<NB, SMALL_CHUNK>(net, r, &b.hist, a, at, nb, k0);
            k0 += SMALL_CHUNK;
        }
        while k0 < nb {
            mod_chunk::<NB, 1>(net, r, &b.hist, a, at, nb, k0);
            k0 += 1;
        }
    }
    // Eqs 1 and 6.
    let y = &mut b.u[..n * nb];
    for (y, &h) in y.iter_mut().zip(b.h.iter()) {
        *y = clip01(h);
    }
    for r in net.mods.iter().filter(|r| r.scaled) {
        let i = r.neuron as usize;
        let (y, a) = (&mut y[i * nb..][..nb], &b.a[i * nb..][..nb]);
        for (y, &a) in y.iter_mut().zip(a) {
            *y *= output_factor(r.k, a, r.divide);
        }
    }
    b.t += 1;
    if depth > 0 {
        let at = b.t as usize % depth;
        for (slot, &j) in net.hist_neuron.iter().enumerate() {
            let src = &b.u[j as usize * nb..][..nb];
            b.hist[(slot * depth + at) * nb..][..nb].copy_from_slice(src);
        }
    }
}

/// The AVX2 versions: the same kernel compiled with AVX2 and FMA enabled (so the
/// batch chunks run in 256-bit registers), and the long-row sums of one
/// state with AVX2 gathers. Same operations in the same order as the
/// portable code, so the results are bit-identical to it.
#[cfg(target_arch = "x86_64")]
mod simd {
    use super::{BatchState, Network, Part, Row, WideLoad};
    use std::arch::x86_64::*;

    /// [`super::kernel`] compiled with AVX2.
    ///
    /// # Safety
    /// The CPU must support AVX2 and FMA.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn kernel<const NB: usize>(net: &Network, b: &mut BatchState, x: &[f64]) {
        super::kernel::<true, NB>(net, b, x)
    }

    /// [`super::kernel`] compiled with AVX-512, for batches.
    ///
    /// # Safety
    /// The CPU must support AVX-512F and FMA.
    #[target_feature(enable = "avx512f,fma")]
    pub(super) unsafe fn kernel512(net: &Network, b: &mut BatchState, x: &[f64]) {
        super::kernel::<true, 0>(net, b, x)
    }

    /// [`super::all_rows`] of one part compiled with AVX2 (a thread of a
    /// parallel step of [`kernel`]).
    ///
    /// # Safety
    /// The CPU must support AVX2 and FMA; `all_rows`'s contract.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn part_rows<const NB: usize, W: WideLoad>(
        net: &Network,
        part: &Part,
        wv: (&[W], &[W]),
        u: &[f64],
        h: &mut [f64],
        nb: usize,
    ) {
        super::all_rows::<true, NB, W>(net, part, wv, u, h, nb)
    }

    /// [`super::all_rows`] of one part compiled with AVX-512 (a thread of
    /// a parallel step of [`kernel512`]).
    ///
    /// # Safety
    /// The CPU must support AVX-512F and FMA; `all_rows`'s contract.
    #[target_feature(enable = "avx512f,fma")]
    pub(super) unsafe fn part_rows512<W: WideLoad>(
        net: &Network,
        part: &Part,
        wv: (&[W], &[W]),
        u: &[f64],
        h: &mut [f64],
        nb: usize,
    ) {
        super::all_rows::<true, 0, W>(net, part, wv, u, h, nb)
    }

    /// Eqs 2-5 for groups of four short rows of one class, one state: each
    /// row in a lane, its sum in entry order from its bias (as
    /// [`super::row_sums`]), then the class's update ([`super::eq5`]) in
    /// the same operations, lane by lane.
    ///
    /// # Safety
    /// The CPU must support AVX2 and FMA; `u.len() > ` every group column,
    /// `h.len() >` every group neuron, and every group's entries lie within
    /// `net.group_*` (all checked by `build_groups` and `step_batch`).
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn groups<const V: bool, const INSTANT: bool>(
        groups: &[super::Group],
        net: &Network,
        u: &[f64],
        h: &mut [f64],
        dt: f64,
    ) {
        let (gc, gw, gv) = (&net.group_col, &net.group_w, &net.group_v);
        for g in groups {
            // SAFETY: the group's `4 * len` entries from `start` lie within
            // the group arrays, the columns within `u`, the neurons within
            // `h` (the caller's contract).
            unsafe {
                let mut num = _mm256_loadu_pd(g.bias.as_ptr());
                let mut vy = _mm256_setzero_pd();
                let mut e = g.start as usize;
                for _ in 0..g.len {
                    let idx = _mm_loadu_si128(gc.as_ptr().add(e) as *const __m128i);
                    let y = _mm256_i32gather_pd::<8>(u.as_ptr(), idx);
                    num = _mm256_fmadd_pd(_mm256_loadu_pd(gw.as_ptr().add(e)), y, num);
                    if V {
                        vy = _mm256_fmadd_pd(_mm256_loadu_pd(gv.as_ptr().add(e)), y, vy);
                    }
                    e += 4;
                }
                // Scalar loads, not a gather: a gather waits for the
                // stores of the previous groups to retire.
                let hv = |l: usize| *h.get_unchecked(g.neuron[l] as usize);
                let h0 = _mm256_set_pd(hv(3), hv(2), hv(1), hv(0));
                let p = _mm256_loadu_pd(g.p.as_ptr());
                let dtv = _mm256_set1_pd(dt);
                let one = _mm256_set1_pd(1.0);
                let new = match (V, INSTANT) {
                    (false, false) => _mm256_add_pd(
                        _mm256_mul_pd(_mm256_loadu_pd(g.q.as_ptr()), h0),
                        _mm256_mul_pd(p, num),
                    ),
                    (true, false) => _mm256_div_pd(
                        _mm256_add_pd(_mm256_mul_pd(p, h0), _mm256_mul_pd(dtv, num)),
                        _mm256_add_pd(p, _mm256_mul_pd(dtv, _mm256_add_pd(one, vy))),
                    ),
                    (false, true) => num,
                    (true, true) => _mm256_div_pd(num, _mm256_add_pd(one, vy)),
                };
                // `super::flush`: |h| < f64::MIN_POSITIVE to +0.
                let abs = _mm256_andnot_pd(_mm256_set1_pd(-0.0), new);
                let tiny = _mm256_cmp_pd::<_CMP_LT_OQ>(abs, _mm256_set1_pd(f64::MIN_POSITIVE));
                let new = _mm256_andnot_pd(tiny, new);
                let mut out = [0.0; 4];
                _mm256_storeu_pd(out.as_mut_ptr(), new);
                for (&i, &v) in g.neuron.iter().zip(&out).take(g.count as usize) {
                    *h.get_unchecked_mut(i as usize) = v;
                }
            }
        }
    }

    /// Eqs 2-5 for the long rows of one class, one state: each row's sums
    /// with gathers ([`long_row`], the u16 columns when they exist), then
    /// the class's update ([`super::eq5`]).
    ///
    /// # Safety
    /// The CPU must support AVX2 and FMA; every row's
    /// entries lie within `net.col` (and `net.col16` when not empty), `w`
    /// and `v`; every column `< u.len() <= i32::MAX`, every neuron `< h.len()`
    /// (checked by `validate_layout` and `step_batch`).
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn long_rows<const V: bool, const INSTANT: bool, W: WideLoad>(
        rows: &[Row],
        net: &Network,
        (w, v): (&[W], &[W]),
        u: &[f64],
        h: &mut [f64],
    ) {
        for r in rows {
            let (s, e) = (r.start as usize, r.end as usize);
            let (w, v) = (&w[s..e], &v[s..e]);
            // SAFETY: the CPU features and the columns' bounds are the
            // caller's contract; the slices have the row's length.
            let (sw, sv) = unsafe {
                if net.col16.is_empty() {
                    long_row::<V, u32, W>(&net.col[s..e], w, v, u)
                } else {
                    long_row::<V, u16, W>(&net.col16[s..e], w, v, u)
                }
            };
            let hi = &mut h[r.neuron as usize];
            *hi = super::eq5::<V, INSTANT>(*hi, r.bias + sw, sv, r, net.dt);
        }
    }

    /// A column index type of the layout: u32, or u16 when every column fits.
    pub(super) trait Column: Copy {
        /// The index as usize.
        fn ix(self) -> usize;
        /// Four indices from `p` as i32 lanes.
        ///
        /// # Safety
        /// AVX2; four values readable from `p`.
        unsafe fn load4(p: *const Self) -> __m128i;
    }

    impl Column for u32 {
        #[inline(always)]
        fn ix(self) -> usize {
            self as usize
        }
        #[inline(always)]
        unsafe fn load4(p: *const u32) -> __m128i {
            // SAFETY: the caller's contract (16 bytes readable).
            unsafe { _mm_loadu_si128(p as *const __m128i) }
        }
    }

    impl Column for u16 {
        #[inline(always)]
        fn ix(self) -> usize {
            self as usize
        }
        #[inline(always)]
        unsafe fn load4(p: *const u16) -> __m128i {
            // SAFETY: the caller's contract (8 bytes readable).
            unsafe { _mm_cvtepu16_epi32(_mm_loadl_epi64(p as *const __m128i)) }
        }
    }

    /// `(sum w u[col], sum v u[col])` over one row in eight partial sums
    /// ([`super::combine`]), as two registers of four lanes filled by
    /// gathers: lanes 0-3 hold partial sums 0-3, lanes 4-7 sums 4-7.
    ///
    /// # Safety
    /// The CPU must support AVX2 and FMA; `cols`, `w` and `v` have one length and
    /// every `cols[e] < u.len()`, with `u.len() <= i32::MAX`.
    #[target_feature(enable = "avx2,fma")]
    unsafe fn long_row<const V: bool, C: Column, W: WideLoad>(
        cols: &[C],
        w: &[W],
        v: &[W],
        u: &[f64],
    ) -> (f64, f64) {
        let len = cols.len();
        debug_assert!(w.len() == len && v.len() == len);
        debug_assert!(cols.iter().all(|&j| j.ix() < u.len()));
        let z = _mm256_setzero_pd();
        let (mut aw, mut bw, mut av, mut bv) = (z, z, z, z);
        let mut e = 0;
        while e + 8 <= len {
            // SAFETY: e + 8 <= len bounds the loads of cols, w and v; the
            // gathered indices are < u.len() (the caller's contract) and
            // fit an i32.
            unsafe {
                let (c, wp, vp) = (cols.as_ptr().add(e), w.as_ptr().add(e), v.as_ptr().add(e));
                let y0 = _mm256_i32gather_pd::<8>(u.as_ptr(), C::load4(c));
                let y1 = _mm256_i32gather_pd::<8>(u.as_ptr(), C::load4(c.add(4)));
                aw = _mm256_fmadd_pd(W::load4(wp), y0, aw);
                bw = _mm256_fmadd_pd(W::load4(wp.add(4)), y1, bw);
                if V {
                    av = _mm256_fmadd_pd(W::load4(vp), y0, av);
                    bv = _mm256_fmadd_pd(W::load4(vp.add(4)), y1, bv);
                }
            }
            e += 8;
        }
        let (mut lw, mut lv) = ([0.0; 8], [0.0; 8]);
        // SAFETY: 2 x 4 f64 into arrays of eight.
        unsafe {
            _mm256_storeu_pd(lw.as_mut_ptr(), aw);
            _mm256_storeu_pd(lw.as_mut_ptr().add(4), bw);
            _mm256_storeu_pd(lv.as_mut_ptr(), av);
            _mm256_storeu_pd(lv.as_mut_ptr().add(4), bv);
        }
        tail::<V, C, W>(cols, w, v, u, e, &mut lw, &mut lv)
    }

    /// The last `len - e < 8` entries into partial sums `0..len - e`, then
    /// the combined sums (as the portable [`super::row_sums`]).
    #[inline(always)]
    fn tail<const V: bool, C: Column, W: WideLoad>(
        cols: &[C],
        w: &[W],
        v: &[W],
        u: &[f64],
        e: usize,
        lw: &mut [f64; 8],
        lv: &mut [f64; 8],
    ) -> (f64, f64) {
        for l in 0..cols.len() - e {
            let y = u[cols[e + l].ix()];
            lw[l] = w[e + l].into().mul_add(y, lw[l]);
            if V {
                lv[l] = v[e + l].into().mul_add(y, lv[l]);
            }
        }
        (super::combine(lw), super::combine(lv))
    }
}

/// A stored entry value: f64, or f32 read as f64 (see [`Storage`]).
trait WideLoad: Copy + Into<f64> {
    /// Four values from `p` as f64 lanes.
    ///
    /// # Safety
    /// AVX2; four values readable from `p`.
    #[cfg(target_arch = "x86_64")]
    unsafe fn load4(p: *const Self) -> std::arch::x86_64::__m256d;
}

impl WideLoad for f64 {
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    unsafe fn load4(p: *const f64) -> std::arch::x86_64::__m256d {
        // SAFETY: the caller's contract (32 bytes readable, AVX2).
        unsafe { std::arch::x86_64::_mm256_loadu_pd(p) }
    }
}

impl WideLoad for f32 {
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    unsafe fn load4(p: *const f32) -> std::arch::x86_64::__m256d {
        use std::arch::x86_64::*;
        // SAFETY: the caller's contract (16 bytes readable, AVX2); the
        // conversion f32 -> f64 is exact.
        unsafe { _mm256_cvtps_pd(_mm_loadu_ps(p)) }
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
    /// Number of synapse entries after merging duplicates (input columns not counted).
    pub fn synapse_count(&self) -> usize {
        self.synapses
    }

    /// The parameters the kernel reads.
    pub fn params(&self) -> &Params {
        &self.params
    }
    /// Mutable parameters; call [`Network::refresh`] after changing them
    /// (the step reads the values `refresh` derived).
    pub fn params_mut(&mut self) -> &mut Params {
        &mut self.params
    }

    /// How the step stores `w` and `v` (default [`Storage::F64`]).
    pub fn storage(&self) -> Storage {
        self.storage
    }
    /// Chooses how the step stores `w` and `v` and refreshes (see
    /// [`Storage`]). [`Storage::F32`] is an opt-in approximation for large
    /// networks; [`Network::params`] keep their f64 values either way.
    /// Refuses (and keeps the storage) while the parameters are invalid.
    pub fn set_storage(&mut self, storage: Storage) -> Result<(), SpecError> {
        self.check_params()?;
        self.storage = storage;
        self.refresh()
    }

    /// How many threads step this network. `0` (the default): one part
    /// of consecutive neurons per [`PART_ENTRIES`] row entries, at most
    /// one per thread of rayon's pool, so a network of fewer than 2^18
    /// entries steps in the calling thread; `t > 0`: `min(t, neurons)`
    /// parts. Parts have about equal entries and step in parallel; a row's
    /// arithmetic is the same in any part, so every setting gives the same
    /// bits. Refreshes; refuses (and keeps the setting) while the
    /// parameters are invalid.
    pub fn set_threads(&mut self, threads: usize) -> Result<(), SpecError> {
        self.check_params()?;
        self.threads = threads;
        self.refresh()
    }
    /// The number of parts the step runs in parallel (see [`Network::set_threads`]).
    pub fn threads(&self) -> usize {
        self.parts.len()
    }

    /// For tests and benchmarks of the `unsafe` paths: turns off AVX-512F,
    /// AVX2 (every SIMD path; the portable kernel) or the u16 columns.
    /// It cannot turn on what the CPU or the layout lacks. Results are the
    /// same bit for bit in every combination.
    #[doc(hidden)]
    pub fn limit_simd(&mut self, avx2: bool, avx512: bool, u16_columns: bool) {
        self.avx2 &= avx2;
        self.avx512 &= avx512 && self.avx2;
        if !u16_columns {
            self.col16 = Vec::new();
        }
    }

    /// Row `i` of the matrix (the columns feeding neuron i).
    ///
    /// Panics if `i >= self.len()`.
    pub fn row(&self, i: usize) -> RowView<'_> {
        let (s, e) = (self.row_ptr[i] as usize, self.row_ptr[i + 1] as usize);
        RowView {
            cols: &self.col[s..e],
            entries: s..e,
        }
    }
    /// The entry of synapse `from -> to` (neuron indices), if it exists.
    pub fn synapse_entry(&self, from: usize, to: usize) -> Option<usize> {
        let r = self.row(to);
        let c = u32::try_from(from)
            .ok()
            .filter(|&c| (c as usize) < self.len())?;
        r.cols.binary_search(&c).ok().map(|e| r.entries.start + e)
    }
    /// The entry of input `input` into neuron `to`, if it exists.
    pub fn input_entry(&self, input: usize, to: usize) -> Option<usize> {
        if input >= self.input_names.len() {
            return None;
        }
        let r = self.row(to);
        let c = u32::try_from(self.len() + input).ok()?;
        r.cols.binary_search(&c).ok().map(|e| r.entries.start + e)
    }
    /// The modulatory row of neuron `i` (empty when it is not modulated).
    ///
    /// Panics if `i >= self.len()`.
    pub fn mod_row(&self, i: usize) -> ModRowView<'_> {
        let (s, e) = (self.mod_ptr[i] as usize, self.mod_ptr[i + 1] as usize);
        ModRowView {
            from: &self.mod_from[s..e],
            entries: s..e,
            delay: self.delay[i] as usize,
        }
    }

    /// Checks the parameters and recomputes every value the step derives
    /// from them: `z0 = dt/(tau + dt)` and `1 - z0`, the row classes
    /// (conductances or not, tau = 0 or not), the packed rows of
    /// modulated neurons, and with [`Storage::F32`] the rounded `w`, `v`.
    /// O(neurons + entries); allocates only when a class grows. Training
    /// calls it after each parameter update.
    ///
    /// Errors name the neuron or entry and the value that breaks a rule of
    /// the network format; the network is then left unchanged for stepping
    /// (its parameters hold the refused values until fixed).
    pub fn refresh(&mut self) -> Result<(), SpecError> {
        self.check_params()?;
        let (p, dt) = (&self.params, self.dt);
        let bounds = part_bounds(&self.row_ptr, self.threads);
        self.parts.resize_with(bounds.len() - 1, Part::default);
        for (part, b) in self.parts.iter_mut().zip(bounds.windows(2)) {
            (part.first, part.end) = (b[0], b[1]);
            for c in &mut part.classes {
                c.clear();
            }
            for i in b[0] as usize..b[1] as usize {
                let (s, e) = (self.row_ptr[i] as usize, self.row_ptr[i + 1] as usize);
                let has_v = p.v[s..e].iter().any(|&v| v != 0.0);
                let (tau, instant) = (p.tau[i], p.tau[i] == 0.0);
                let z0 = dt / (tau + dt);
                part.classes[class_of(has_v, instant, e - s > LONG_ROW)].push(Row {
                    neuron: i as u32 - b[0],
                    start: s as u32,
                    end: e as u32,
                    bias: p.bias[i] + 0.0, // -0 to +0: see `Group`
                    p: if has_v { tau } else { z0 },
                    q: 1.0 - z0,
                });
            }
        }
        self.w32.clear();
        self.v32.clear();
        if self.storage == Storage::F32 {
            self.w32.extend(self.params.w.iter().map(|&w| w as f32));
            self.v32.extend(self.params.v.iter().map(|&v| v as f32));
        }
        self.build_groups();
        let p = &self.params;
        self.mods.clear();
        for i in 0..self.names.len() {
            let (s, e) = (self.mod_ptr[i], self.mod_ptr[i + 1]);
            if s == e {
                continue;
            }
            self.mods.push(ModRow {
                neuron: i as u32,
                start: s,
                end: e,
                delay: self.delay[i],
                tau_m: p.tau_m[i],
                beta: p.beta[i],
                k: p.k[i],
                divide: p.alpha[i] == -1,
                scaled: p.k[i] > 0.0,
            });
        }
        Ok(())
    }

    /// Groups the rows of each short class of every part by four (see
    /// [`Network::class_groups`]).
    fn build_groups(&mut self) {
        self.group_col.clear();
        self.group_w.clear();
        self.group_v.clear();
        let mut parts = std::mem::take(&mut self.parts);
        for part in &mut parts {
            for class in 0..4 {
                part.groups[class] = self.class_groups(&part.classes[class]);
            }
        }
        self.parts = parts;
        let zero = (self.len() + self.input_names.len()) as u32;
        assert!(
            self.group_col.iter().all(|&c| c <= zero)
                && self.parts.iter().all(|p| {
                    p.groups.iter().flatten().all(|g| {
                        g.neuron.iter().all(|&i| i < p.end - p.first)
                            && (g.start + 4 * g.len) as usize <= self.group_col.len()
                    })
                }),
            "refresh: a row group out of range"
        );
    }

    /// The groups of four of one class's `rows`, longest first (so the
    /// padding is small), their entries appended row-interleaved to
    /// `group_col`, `group_w`, `group_v` (padding reads the zero column).
    fn class_groups(&mut self, rows: &[Row]) -> Vec<Group> {
        let zero = (self.len() + self.input_names.len()) as u32;
        let mut rows = rows.to_vec();
        rows.sort_by_key(|r| std::cmp::Reverse(r.end - r.start));
        let mut groups = Vec::with_capacity(rows.len().div_ceil(4));
        for chunk in rows.chunks(4) {
            let len = chunk.iter().map(|r| r.end - r.start).max().unwrap_or(0);
            let mut g = Group {
                neuron: [0; 4],
                count: chunk.len() as u32,
                start: self.group_col.len() as u32,
                len,
                bias: [0.0; 4],
                p: [0.0; 4],
                q: [0.0; 4],
            };
            for (l, r) in chunk.iter().enumerate() {
                g.neuron[l] = r.neuron;
                g.bias[l] = r.bias;
                g.p[l] = r.p;
                g.q[l] = r.q;
            }
            for k in 0..len {
                for l in 0..4 {
                    let (c, w, v) = match chunk.get(l).filter(|r| r.start + k < r.end) {
                        Some(r) => {
                            let e = (r.start + k) as usize;
                            let (w, v) = (self.params.w[e], self.params.v[e]);
                            match self.storage {
                                Storage::F64 => (self.col[e], w, v),
                                Storage::F32 => (self.col[e], w as f32 as f64, v as f32 as f64),
                            }
                        }
                        None => (zero, 0.0, 0.0),
                    };
                    self.group_col.push(c);
                    self.group_w.push(w);
                    self.group_v.push(v);
                }
            }
            groups.push(g);
        }
        groups
    }

    /// The invariants the `unsafe` gathers rely on, checked once, O(entries):
    /// rows are ordered ranges of `col`, every column is `< n + inputs`.
    /// A failure is a bug of `compile`, hence a panic.
    fn validate_layout(&self) {
        let (n, nin) = (self.len(), self.input_names.len());
        assert_eq!(self.row_ptr.len(), n + 1, "compile: row pointers");
        assert!(
            self.row_ptr.windows(2).all(|w| w[0] <= w[1])
                && self.row_ptr[n] as usize == self.col.len(),
            "compile: rows out of order"
        );
        assert!(
            self.col.iter().all(|&c| (c as usize) < n + nin),
            "compile: a column out of range"
        );
        assert!(
            self.col16.is_empty()
                || (self.col16.len() == self.col.len()
                    && self
                        .col16
                        .iter()
                        .zip(&self.col)
                        .all(|(&a, &b)| a as u32 == b)),
            "compile: the u16 columns differ"
        );
    }

    fn check_params(&self) -> Result<(), SpecError> {
        let p = &self.params;
        let n = self.names.len();
        let shape_ok = [&p.tau, &p.bias, &p.init, &p.k, &p.tau_m, &p.beta]
            .iter()
            .all(|v| v.len() == n)
            && p.alpha.len() == n
            && p.w.len() == self.col.len()
            && p.v.len() == self.col.len()
            && p.wm.len() == self.mod_from.len();
        if !shape_ok {
            return Err(SpecError::ParamsShape);
        }
        let bad = |item: ItemRef, field: &'static str, value: f64, rule: &'static str| {
            SpecError::InvalidValue {
                item,
                field,
                value,
                rule: if value.is_finite() {
                    rule
                } else {
                    "must be finite"
                },
            }
        };
        for i in 0..n {
            let item = || ItemRef {
                kind: "neuron",
                index: i,
                label: self.names[i].clone(),
            };
            let checks = [
                ("tau", p.tau[i], p.tau[i] >= 0.0, "must be >= 0 s"),
                ("bias", p.bias[i], true, "must be finite"),
                ("init", p.init[i], true, "must be finite"),
                ("k", p.k[i], p.k[i] >= 0.0, "must be >= 0"),
                ("tau_m", p.tau_m[i], p.tau_m[i] > 0.0, "must be > 0 s"),
                (
                    "beta",
                    p.beta[i],
                    (0.0..=1.0).contains(&p.beta[i]),
                    "must be in [0, 1]",
                ),
            ];
            for (field, value, ok, rule) in checks {
                if !(value.is_finite() && ok) {
                    return Err(bad(item(), field, value, rule));
                }
            }
            if p.alpha[i] != 1 && p.alpha[i] != -1 {
                return Err(bad(item(), "alpha", p.alpha[i] as f64, "must be +1 or -1"));
            }
            for e in self.row_ptr[i] as usize..self.row_ptr[i + 1] as usize {
                let c = self.col[e] as usize;
                let (kind, from, vrule, vok) = if c < n {
                    ("synapse", &self.names[c], "must be >= 0", p.v[e] >= 0.0)
                } else {
                    (
                        "input",
                        &self.input_names[c - n],
                        "must be 0 (an input has no conductance)",
                        p.v[e] == 0.0,
                    )
                };
                let item = || ItemRef {
                    kind,
                    index: e,
                    label: format!("{from} -> {}", self.names[i]),
                };
                if !p.w[e].is_finite() {
                    return Err(bad(item(), if c < n { "w" } else { "gain" }, p.w[e], ""));
                }
                if !(p.v[e].is_finite() && vok) {
                    return Err(bad(item(), "v", p.v[e], vrule));
                }
            }
            for e in self.mod_ptr[i] as usize..self.mod_ptr[i + 1] as usize {
                if !(p.wm[e].is_finite() && p.wm[e] >= 0.0) {
                    let item = ItemRef {
                        kind: "modulatory",
                        index: e,
                        label: format!(
                            "{} -> {}",
                            self.names[self.mod_from[e] as usize], self.names[i]
                        ),
                    };
                    return Err(bad(item, "weight", p.wm[e], "must be >= 0"));
                }
            }
        }
        Ok(())
    }

    /// The initial state: h_0 = init, y_0 = clip(h_0, 0, 1), a_0 = 0, and
    /// y_s = y_0 for every s <= 0 in the modulation history.
    pub fn state(&self) -> State {
        State(self.batch_state(1))
    }

    /// A batch of `len` independent copies of the initial state.
    pub fn batch_state(&self, len: usize) -> BatchState {
        let (n, nin) = (self.len(), self.input_names.len());
        let mut b = BatchState {
            len,
            n,
            h: Lanes::new(n * len, 0.0),
            u: Lanes::new((n + nin + 1) * len, 0.0),
            a: Lanes::new(n * len, 0.0),
            hist: Lanes::new(self.hist_neuron.len() * self.hist_depth * len, 0.0),
            t: 0,
        };
        for (i, &h0) in self.params.init.iter().enumerate() {
            b.h[i * len..][..len].fill(h0);
            b.u[i * len..][..len].fill(clip01(h0));
        }
        for (slot, &j) in self.hist_neuron.iter().enumerate() {
            let y0 = clip01(self.params.init[j as usize]);
            b.hist[slot * self.hist_depth * len..][..self.hist_depth * len].fill(y0);
        }
        b
    }

    /// One step t-1 -> t with inputs `x` (one value per [`Network::input_names`]).
    /// It is [`Network::step_batch`] on a batch of one.
    ///
    /// Panics only if `x.len()` differs from the number of inputs or `s` is
    /// a state of another network (programming errors, like an
    /// out-of-bounds index).
    pub fn step(&self, s: &mut State, x: &[f64]) {
        self.step_batch(&mut s.0, x)
    }

    /// Steps every state of the batch once. `x` holds the inputs state by
    /// state: `x[k * n_inputs + m]` is input m of state k. Each state
    /// gets the same operations in the same order as alone.
    ///
    /// Panics if `x.len()` is not `b.len()` times the number of inputs, or
    /// `b` is a batch of another network.
    pub fn step_batch(&self, b: &mut BatchState, x: &[f64]) {
        let (nb, n, nin) = (b.len, self.len(), self.input_names.len());
        assert!(
            b.n == n
                && b.u.len() == (n + nin + 1) * nb
                && b.hist.len() == self.hist_neuron.len() * self.hist_depth * nb,
            "Network::step_batch: a state of another network"
        );
        assert_eq!(
            x.len(),
            nb * nin,
            "Network::step: {} inputs given, expected {} states x {} inputs",
            x.len(),
            nb,
            nin
        );
        // The same kernel; a batch of one gets its size as a constant, and
        // with AVX2 the whole kernel is compiled for it.
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: `avx2` is set only when the CPU reports AVX2 and FMA, `avx512`
            // only with `avx2` and AVX-512F (`compile`).
            unsafe {
                if nb == 1 {
                    simd::kernel::<1>(self, b, x)
                } else if self.avx512 {
                    simd::kernel512(self, b, x)
                } else {
                    simd::kernel::<0>(self, b, x)
                }
            }
            return;
        }
        if nb == 1 {
            kernel::<false, 1>(self, b, x)
        } else {
            kernel::<false, 0>(self, b, x)
        }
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

/// Many independent states of one network, stored neuron-major:
/// `h()[i * len() + k]` is neuron i of state k (likewise `y`, `a`), so the
/// kernel reads a weight once per step for the whole batch.
#[derive(Debug, Clone)]
pub struct BatchState {
    len: usize,
    n: usize,
    h: Lanes,
    /// Neuron-major over the columns `[y; x; 0]`: the outputs, the inputs
    /// of the last step (scratch, not part of the state) and a column of
    /// zeros (what the padding entries of row groups read).
    u: Lanes,
    a: Lanes,
    /// Past outputs of presynaptic modulators: `hist[(slot * depth + s) * len + k]`.
    hist: Lanes,
    t: u64,
}

/// f64 values whose first one sits on a 64-byte boundary, so that the
/// batch kernel's vector loads of a neuron's states (a multiple of eight
/// values when the batch is) never straddle two cache lines. A `Vec` with
/// up to seven values of slack in front; derefs to the values.
#[derive(Debug)]
struct Lanes {
    buf: Vec<f64>,
    off: usize,
    len: usize,
}

impl Lanes {
    fn new(len: usize, value: f64) -> Lanes {
        let buf = vec![value; len + 7];
        // Values (8 bytes each) up to the next multiple of 64 bytes.
        let off = (8 - (buf.as_ptr() as usize / 8) % 8) % 8;
        Lanes { buf, off, len }
    }

    fn from_slice(values: &[f64]) -> Lanes {
        let mut l = Lanes::new(values.len(), 0.0);
        l.copy_from_slice(values);
        l
    }
}

impl std::ops::Deref for Lanes {
    type Target = [f64];
    fn deref(&self) -> &[f64] {
        &self.buf[self.off..self.off + self.len]
    }
}

impl std::ops::DerefMut for Lanes {
    fn deref_mut(&mut self) -> &mut [f64] {
        &mut self.buf[self.off..self.off + self.len]
    }
}

impl Clone for Lanes {
    fn clone(&self) -> Lanes {
        Lanes::from_slice(self)
    }
}

impl PartialEq for Lanes {
    fn eq(&self, o: &Lanes) -> bool {
        self[..] == o[..]
    }
}

impl FromIterator<f64> for Lanes {
    fn from_iter<I: IntoIterator<Item = f64>>(values: I) -> Lanes {
        Lanes::from_slice(&values.into_iter().collect::<Vec<f64>>())
    }
}

impl PartialEq for BatchState {
    /// Equal states: same h, y, a, history and step count (the last inputs do not count).
    fn eq(&self, o: &Self) -> bool {
        self.len == o.len
            && self.n == o.n
            && self.h == o.h
            && self.y() == o.y()
            && self.a == o.a
            && self.hist == o.hist
            && self.t == o.t
    }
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
    /// Number of neurons of each state.
    pub fn neurons(&self) -> usize {
        self.n
    }
    /// Membrane states h_t, neuron-major (`[i * len + k]`).
    pub fn h(&self) -> &[f64] {
        &self.h
    }
    /// Outputs y_t, neuron-major.
    pub fn y(&self) -> &[f64] {
        &self.u[..self.n * self.len]
    }
    /// Modulation activities a_t, neuron-major.
    pub fn a(&self) -> &[f64] {
        &self.a
    }
    /// The chosen variable, neuron-major.
    pub fn var(&self, var: Var) -> &[f64] {
        match var {
            Var::Y => self.y(),
            Var::H => self.h(),
            Var::A => self.a(),
        }
    }
    /// Neuron `i` of every state: `len` values.
    ///
    /// Panics if `i` is not a neuron index.
    pub fn neuron(&self, var: Var, i: usize) -> &[f64] {
        &self.var(var)[i * self.len..][..self.len]
    }
    /// Steps taken since the initial state (shared by all states).
    pub fn steps(&self) -> u64 {
        self.t
    }
    /// True when every h, y and a is finite.
    pub fn is_finite(&self) -> bool {
        self.h
            .iter()
            .chain(self.y())
            .chain(self.a.iter())
            .all(|v| v.is_finite())
    }
    /// A copy of state `k` as a single [`State`].
    pub fn get(&self, k: usize) -> Result<State, StateError> {
        if k >= self.len {
            return Err(StateError::OutOfRange {
                index: k,
                len: self.len,
            });
        }
        let (n, len) = (self.n, self.len);
        let cols = self.u.len() / len;
        let pick = |v: &[f64], rows: usize| (0..rows).map(|i| v[i * len + k]).collect();
        let per = self.hist.len() / len;
        Ok(State(BatchState {
            len: 1,
            n,
            h: pick(&self.h, n),
            u: pick(&self.u, cols),
            a: pick(&self.a, n),
            hist: pick(&self.hist, per),
            t: self.t,
        }))
    }
    /// Overwrites state `k` with `s` (the batch's step counter is shared and kept).
    pub fn set(&mut self, k: usize, s: &State) -> Result<(), StateError> {
        let s = &s.0;
        if k >= self.len {
            return Err(StateError::OutOfRange {
                index: k,
                len: self.len,
            });
        }
        if s.n != self.n
            || s.u.len() * self.len != self.u.len()
            || s.hist.len() * self.len != self.hist.len()
        {
            return Err(StateError::OtherNetwork {
                neurons: s.n,
                expected: self.n,
            });
        }
        let len = self.len;
        let put = |dst: &mut [f64], src: &[f64]| {
            for (i, &v) in src.iter().enumerate() {
                dst[i * len + k] = v;
            }
        };
        put(&mut self.h, &s.h);
        put(&mut self.u, &s.u);
        put(&mut self.a, &s.a);
        put(&mut self.hist, &s.hist);
        Ok(())
    }
}

/// The state of one network: a [`BatchState`] of one, so `h()`, `y()` and
/// `a()` have one value per neuron.
#[derive(Debug, Clone, PartialEq)]
pub struct State(BatchState);

impl State {
    /// Membrane states h_t (normalized).
    pub fn h(&self) -> &[f64] {
        self.0.h()
    }
    /// Outputs y_t.
    pub fn y(&self) -> &[f64] {
        self.0.y()
    }
    /// Modulation activities a_t.
    pub fn a(&self) -> &[f64] {
        self.0.a()
    }
    /// The chosen variable for every neuron.
    pub fn var(&self, var: Var) -> &[f64] {
        self.0.var(var)
    }
    /// Steps taken since the initial state.
    pub fn steps(&self) -> u64 {
        self.0.steps()
    }
    /// True when every h, y and a is finite.
    pub fn is_finite(&self) -> bool {
        self.0.is_finite()
    }
    /// The state as a batch of one.
    pub fn as_batch(&self) -> &BatchState {
        &self.0
    }
}
