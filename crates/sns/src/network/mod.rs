//! The compiled network and its step: the paper's Eqs 1-11 exactly as
//! `docs/model.md` states them (the backward-Euler form that never divides by zero).
//!
//! # Layout
//!
//! [`compile()`] validates a [`NetworkSpec`](crate::NetworkSpec) once and lays it out as one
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
//! ([`Network::limit_simd`] and [`Network::simd_paths`] let the tests
//! compare them).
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
//!
//! # Files
//!
//! `layout` holds the compiled data ([`Network`], [`Params`]) and derives
//! the row classes, groups and parts from the parameters; `params` checks
//! the parameters and refreshes; `compile` builds a network from a
//! [`NetworkSpec`](crate::NetworkSpec); `kernel` is the portable
//! arithmetic of a row or a modulated neuron; `state` holds
//! [`BatchState`] and [`State`]; `simd` the AVX2 gathers; `step` the step
//! of a batch that puts them together (compiled portable, for AVX2 and
//! for AVX-512). Each file uses only files listed before it, and this one
//! (the public API) uses them all.

use std::ops::Range;

mod compile;
mod electrical;
mod gated;
mod gated_rules;
mod kernel;
mod layout;
mod params;
mod per_state;
mod plastic;
mod plastic_rules;
#[cfg(target_arch = "x86_64")]
mod simd;
mod spiking;
mod spiking_rules;
mod state;
mod step;

pub use compile::{compile, delay_steps, MAX_HISTORY};
pub use layout::{Network, Params, Storage, LONG_ROW, PART_ENTRIES};
pub use state::{BatchState, State, Var};

use crate::error::SpecError;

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
    /// For tests of the `unsafe` paths: which of AVX2, AVX-512F (for
    /// batches) and the u16 columns the step uses, in the order of
    /// [`Network::limit_simd`]'s arguments: what the CPU and the layout
    /// allow, less what `limit_simd` turned off.
    #[doc(hidden)]
    pub fn simd_paths(&self) -> (bool, bool, bool) {
        (self.avx2, self.avx512, self.avx2 && !self.col16.is_empty())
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
}

/// The learned values of a network with plasticity (docs/model.md,
/// "Plasticity"): each `[[plasticity]]` rule's name, its value and its
/// eligibility trace in one state.
impl Network {
    /// True when the network has short-term or long-term plasticity (it
    /// then steps each state through the portable kernel; see `plastic`).
    pub fn has_plasticity(&self) -> bool {
        self.plastic.is_some()
    }

    /// The names of the learned values, in rule (file) order.
    pub fn learned_names(&self) -> Vec<&str> {
        self.plastic
            .iter()
            .flat_map(|p| p.ltp.iter().map(|r| r.name.as_str()))
            .collect()
    }

    /// Each rule's learned value in `s`: `(name, theta)`, in rule order
    /// (empty without long-term plasticity).
    ///
    /// Panics if `s` is a state of another network.
    pub fn learned(&self, s: &State) -> Vec<(String, f64)> {
        self.rule_table(s, |v| v.0)
    }

    /// Each rule's eligibility trace in `s`: `(name, e)`, in rule order.
    pub fn traces(&self, s: &State) -> Vec<(String, f64)> {
        self.rule_table(s, |v| v.1)
    }

    fn rule_table(&self, s: &State, pick: fn((f64, f64)) -> f64) -> Vec<(String, f64)> {
        let Some(pl) = &self.plastic else {
            return Vec::new();
        };
        assert_eq!(
            s.0.pl.len(),
            pl.slots(),
            "Network::learned: a state of another network"
        );
        (0..pl.ltp.len())
            .map(|r| (pl.ltp[r].name.clone(), pick(self.rule_values(&s.0, r, 0))))
            .collect()
    }

    /// Sets the learned value `name` of `s` to `value` (within the rule's
    /// bounds); refuses an unknown name or a value outside `[lo, hi]`.
    pub fn set_learned(&self, s: &mut State, name: &str, value: f64) -> Result<(), SpecError> {
        let pl = self.plastic.as_deref().map(|p| &p.ltp[..]).unwrap_or(&[]);
        let Some(r) = pl.iter().position(|r| r.name == name) else {
            return Err(SpecError::UnknownLearned {
                name: name.to_string(),
                known: self.learned_names().join(", "),
            });
        };
        let rule = &pl[r];
        if !(value >= rule.lo && value <= rule.hi) {
            return Err(SpecError::Plasticity {
                item: crate::ItemRef {
                    kind: "plasticity",
                    index: r,
                    label: rule.name.clone(),
                },
                field: "lo",
                message: format!(
                    "the value {value} is outside [lo, hi] = [{}, {}]",
                    rule.lo, rule.hi
                ),
            });
        }
        self.set_rule_value(&mut s.0, r, 0, value);
        Ok(())
    }

    /// A fresh initial state (h_0, a = 0, short-term plasticity at rest)
    /// carrying the learned values and traces of `from`: the state a new
    /// trial starts from after the last one.
    ///
    /// Panics if `from` is a state of another network.
    pub fn carry_learned(&self, from: &State) -> State {
        let mut s = self.state();
        if let Some(pl) = &self.plastic {
            assert_eq!(
                from.0.pl.len(),
                pl.slots(),
                "Network::carry_learned: a state of another network"
            );
            let keep = 2 * pl.ltp.len();
            s.0.pl[..keep].copy_from_slice(&from.0.pl[..keep]);
        }
        s
    }
}
