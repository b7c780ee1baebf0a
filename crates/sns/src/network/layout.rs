//! The compiled network's data and the layout the kernel reads: the
//! sparse rows over `[y; x]`, the numbers ([`Params`]), and what
//! [`Network::refresh`] derives from them (row classes, groups of four
//! short rows, parts of consecutive neurons, packed modulated neurons).

/// Rows with more entries than this sum in eight interleaved partial sums
/// (entry e to partial sum e % 8, combined as
/// `((s0 + s1) + (s2 + s3)) + ((s4 + s5) + (s6 + s7))`), which breaks the
/// add dependency chain of long rows (two 4-lane registers); shorter
/// rows sum in entry order.
pub const LONG_ROW: usize = 16;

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

/// What the kernel needs of one row, packed.
#[derive(Debug, Clone, Copy)]
pub(super) struct Row {
    pub(super) neuron: u32,
    pub(super) start: u32,
    pub(super) end: u32,
    pub(super) bias: f64,
    /// z0 (current-only rows) or tau (rows with conductances).
    pub(super) p: f64,
    /// 1 - z0 (current-only rows).
    pub(super) q: f64,
}

/// Four short rows of one class stepped together for one state (one row
/// per vector lane): their entries interleaved and padded to the longest
/// with `w = v = 0` entries that read the zero column, which adds exactly
/// +0 to a sum (sums start at a bias normalised to +0, so none is -0).
#[derive(Debug, Clone, Copy)]
pub(super) struct Group {
    pub(super) neuron: [u32; 4],
    /// Rows in use (the last group of a class may hold fewer than 4).
    pub(super) count: u32,
    /// First entry in `Network::group_*`; `len` entries per row follow, row-interleaved.
    pub(super) start: u32,
    pub(super) len: u32,
    pub(super) bias: [f64; 4],
    pub(super) p: [f64; 4],
    pub(super) q: [f64; 4],
}

/// The rows of neurons `first..end`, which one thread steps: their row
/// classes and groups, with `Row::neuron` and `Group::neuron` counted from
/// `first` (so a part writes only its own slice of the state).
#[derive(Debug, Clone, Default)]
pub(super) struct Part {
    pub(super) first: u32,
    pub(super) end: u32,
    pub(super) classes: [Vec<Row>; CLASSES],
    /// The short classes (0..4) again as groups of four rows, for one state with AVX2.
    pub(super) groups: [Vec<Group>; 4],
}

/// Entries per part when the number of parts is automatic: a part of
/// this size takes about 0.1 ms per step, far more than handing it to
/// another thread costs.
pub const PART_ENTRIES: usize = 1 << 17;

/// What the kernel needs of one modulated neuron, packed.
#[derive(Debug, Clone, Copy)]
pub(super) struct ModRow {
    pub(super) neuron: u32,
    pub(super) start: u32,
    pub(super) end: u32,
    pub(super) delay: u32,
    pub(super) tau_m: f64,
    pub(super) beta: f64,
    pub(super) k: f64,
    /// alpha = -1.
    pub(super) divide: bool,
    /// k > 0: the output is scaled.
    pub(super) scaled: bool,
}

/// Number of row classes: (conductances?, tau = 0?, long?).
pub(super) const CLASSES: usize = 8;

pub(super) fn class_of(v: bool, instant: bool, long: bool) -> usize {
    v as usize | (instant as usize) << 1 | (long as usize) << 2
}

/// A compiled network for one time step `dt`.
#[derive(Debug, Clone)]
pub struct Network {
    pub(super) dt: f64,
    pub(super) names: Vec<String>,
    pub(super) input_names: Vec<String>,
    pub(super) params: Params,
    /// CSR rows over columns `[y; x]`.
    pub(super) row_ptr: Vec<u32>,
    pub(super) col: Vec<u32>,
    pub(super) synapses: usize,
    /// Modulatory rows: presynaptic neuron and its history slot per entry.
    pub(super) mod_ptr: Vec<u32>,
    pub(super) mod_from: Vec<u32>,
    pub(super) mod_slot: Vec<u32>,
    /// Per neuron: delay in steps (1 where there is no modulatory row).
    pub(super) delay: Vec<u32>,
    /// Neurons whose past outputs are kept (presynaptic to a modulatory link).
    pub(super) hist_neuron: Vec<u32>,
    /// Depth of the output history (the largest delay in steps, 0 without modulation).
    pub(super) hist_depth: usize,
    /// The CPU has AVX2 and FMA, and the columns fit its gathers' 32-bit indices.
    pub(super) avx2: bool,
    /// The CPU has AVX-512F (used for batches).
    pub(super) avx512: bool,
    /// Parts the step runs in parallel: 0 = automatic (see [`Network::set_threads`]).
    pub(super) threads: usize,
    // Derived by `refresh`:
    /// The rows in parts of consecutive neurons, each stepped by one thread.
    pub(super) parts: Vec<Part>,
    pub(super) group_col: Vec<u32>,
    pub(super) group_w: Vec<f64>,
    pub(super) group_v: Vec<f64>,
    pub(super) mods: Vec<ModRow>,
    /// The columns again as u16 when every column (and the zero column)
    /// fits, else empty: what one state's long rows read with AVX2.
    pub(super) col16: Vec<u16>,
    pub(super) storage: Storage,
    /// `w` and `v` rounded to f32 (all entries) when `storage` is F32, else empty.
    pub(super) w32: Vec<f32>,
    pub(super) v32: Vec<f32>,
    /// The plasticity rules; `None` for a network without any (which
    /// then steps in the kernel alone).
    pub(super) plastic: Option<Box<super::plastic_rules::Plastic>>,
    /// Gated channels and electrical synapses; `None` for a network
    /// without any (which then steps in the kernel alone).
    pub(super) gated: Option<Box<super::gated_rules::Gated>>,
    /// The spiking neurons and the channels of the spiking synapses;
    /// `None` for a network without any.
    pub(super) spiking: Option<Box<super::spiking_rules::Spiking>>,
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

impl Network {
    /// The columns of the rows before the zero column: the outputs, the
    /// inputs and the channels of the spiking synapses (`[y; x; q]`).
    pub(super) fn columns(&self) -> usize {
        self.names.len()
            + self.input_names.len()
            + self.spiking.as_ref().map_or(0, |s| s.channels())
    }

    /// Recomputes every value the step derives from the parameters (see
    /// [`Network::refresh`], which checks them first).
    pub(super) fn arrange(&mut self) {
        self.arrange_parts();
        self.w32.clear();
        self.v32.clear();
        if self.storage == Storage::F32 {
            self.w32.extend(self.params.w.iter().map(|&w| w as f32));
            self.v32.extend(self.params.v.iter().map(|&v| v as f32));
        }
        self.build_groups();
        self.arrange_mods();
    }

    /// The parts (see [`part_bounds`]) and the rows of each part sorted
    /// into classes, with `z0 = dt/(tau + dt)` and `1 - z0` per row.
    fn arrange_parts(&mut self) {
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
    }

    /// The packed rows of the modulated neurons.
    fn arrange_mods(&mut self) {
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
        let zero = self.columns() as u32;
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
        let zero = self.columns() as u32;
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
    /// rows are ordered ranges of `col`, every column is `< n + inputs +
    /// channels` ([`Network::columns`]).
    /// A failure is a bug of `compile`, hence a panic.
    pub(super) fn validate_layout(&self) {
        let (n, columns) = (self.len(), self.columns());
        assert_eq!(self.row_ptr.len(), n + 1, "compile: row pointers");
        assert!(
            self.row_ptr.windows(2).all(|w| w[0] <= w[1])
                && self.row_ptr[n] as usize == self.col.len(),
            "compile: rows out of order"
        );
        assert!(
            self.col.iter().all(|&c| (c as usize) < columns),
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
}
