//! The states of a network: [`BatchState`], many independent states
//! stored neuron-major, and [`State`], a batch of one; both start from
//! [`Network::state`] / [`Network::batch_state`].

use super::kernel::clip01;
use super::layout::Network;
use crate::error::StateError;

impl Network {
    /// The initial state: h_0 = init, y_0 = clip(h_0, 0, 1), a_0 = 0, and
    /// y_s = y_0 for every s <= 0 in the modulation history.
    pub fn state(&self) -> State {
        State(self.batch_state(1))
    }

    /// A batch of `len` independent copies of the initial state.
    pub fn batch_state(&self, len: usize) -> BatchState {
        let n = self.len();
        let mut b = BatchState {
            len,
            n,
            h: Lanes::new(n * len, 0.0),
            u: Lanes::new((self.columns() + 1) * len, 0.0),
            a: Lanes::new(n * len, 0.0),
            hist: Lanes::new(self.hist_neuron.len() * self.hist_depth * len, 0.0),
            pl: Lanes::new(0, 0.0),
            gate: Lanes::new(0, 0.0),
            sp: Lanes::new(self.spiking.as_ref().map_or(n, |s| s.slots()) * len, 0.0),
            qcols: self
                .spiking
                .as_ref()
                .map_or((0, 0), |s| (s.col0, s.channels())),
            scratch: self.scratch(),
            t: 0,
        };
        let gates = self.gated.as_ref().map_or(&[][..], |g| &g.init[..]);
        b.gate = Lanes::new(gates.len() * len, 0.0);
        for (slot, &v) in gates.iter().enumerate() {
            b.gate[slot * len..][..len].fill(v);
        }
        if let Some(s) = &self.spiking {
            for (j, &th) in s.theta0.iter().enumerate() {
                b.sp[s.theta_slot(j) * len..][..len].fill(th);
            }
        }
        let start = self.plastic_start();
        b.pl = Lanes::new(start.len() * len, 0.0);
        for (slot, &v) in start.iter().enumerate() {
            b.pl[slot * len..][..len].fill(v);
        }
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
    /// Spikes: 1 where the neuron spiked in the last step, else 0
    /// (always 0 in a network without spiking neurons).
    S,
}

/// Many independent states of one network, stored neuron-major:
/// `h()[i * len() + k]` is neuron i of state k (likewise `y`, `a`), so the
/// kernel reads a weight once per step for the whole batch.
#[derive(Debug, Clone)]
pub struct BatchState {
    pub(super) len: usize,
    pub(super) n: usize,
    pub(super) h: Lanes,
    /// Neuron-major over the columns `[y; x; 0]`: the outputs, the inputs
    /// of the last step (scratch, not part of the state) and a column of
    /// zeros (what the padding entries of row groups read).
    pub(super) u: Lanes,
    pub(super) a: Lanes,
    /// Past outputs of presynaptic modulators: `hist[(slot * depth + s) * len + k]`.
    pub(super) hist: Lanes,
    /// The plastic values (learned values, traces, short-term u and x):
    /// `pl[slot * len + k]`; empty without plasticity.
    pub(super) pl: Lanes,
    /// The slow gates of gated channels: `gate[slot * len + k]`; empty without any.
    pub(super) gate: Lanes,
    /// The spiking values (spike flags of every neuron, thresholds, past
    /// spikes; see `spiking`): `sp[slot * len + k]`; only the spike flags
    /// (all 0) without spiking.
    pub(super) sp: Lanes,
    /// The columns of `u` holding the spiking synapses' conductance
    /// traces (state, unlike the inputs' columns): first, count.
    pub(super) qcols: (usize, usize),
    /// One state's effective parameters while a network with plasticity
    /// steps (not part of the state); empty without plasticity.
    pub(super) scratch: Scratch,
    pub(super) t: u64,
}

/// The effective parameters of one state of a network with plasticity.
#[derive(Debug, Clone, Default)]
pub(super) struct Scratch {
    pub(super) w: Vec<f64>,
    pub(super) v: Vec<f64>,
    pub(super) tau: Vec<f64>,
    pub(super) bias: Vec<f64>,
    pub(super) k: Vec<f64>,
    /// A network with gated channels or electrical synapses: one state's
    /// membranes of the last step and the extra numerator and
    /// conductance terms per neuron (else empty).
    pub(super) h: Vec<f64>,
    pub(super) num: Vec<f64>,
    pub(super) g: Vec<f64>,
}

impl Network {
    /// The scratch of a state: sized for a network with plasticity, else empty.
    fn scratch(&self) -> Scratch {
        if self.gated.is_some() {
            let n = self.len();
            return Scratch {
                h: vec![0.0; n],
                num: vec![0.0; n],
                g: vec![0.0; n],
                ..Scratch::default()
            };
        }
        if self.plastic.is_none() {
            return Scratch::default();
        }
        let (e, n) = (self.col.len(), self.len());
        Scratch {
            w: vec![0.0; e],
            v: vec![0.0; e],
            tau: vec![0.0; n],
            bias: vec![0.0; n],
            k: vec![0.0; n],
            ..Scratch::default()
        }
    }
}

/// f64 values whose first one sits on a 64-byte boundary, so that the
/// batch kernel's vector loads of a neuron's states (a multiple of eight
/// values when the batch is) never straddle two cache lines. A `Vec` with
/// up to seven values of slack in front; derefs to the values.
#[derive(Debug)]
pub(super) struct Lanes {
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
            && self.pl == o.pl
            && self.gate == o.gate
            && self.sp == o.sp
            && self.qcols == o.qcols
            && self.traces() == o.traces()
            && self.t == o.t
    }
}

impl BatchState {
    /// The conductance traces of the spiking synapses' channels.
    fn traces(&self) -> &[f64] {
        &self.u[self.qcols.0 * self.len..][..self.qcols.1 * self.len]
    }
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
    /// The slow gates of the gated channels, slot-major
    /// (`[slot * len + k]`, slots in the order of
    /// [`Network::gate_names`](super::Network::gate_names)); empty without any.
    pub fn gates(&self) -> &[f64] {
        &self.gate
    }
    /// The chosen variable, neuron-major.
    pub fn var(&self, var: Var) -> &[f64] {
        match var {
            Var::Y => self.y(),
            Var::H => self.h(),
            Var::A => self.a(),
            Var::S => &self.sp[..self.n * self.len],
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
        let scratch = self.scratch.clone();
        Ok(State(BatchState {
            len: 1,
            n,
            h: pick(&self.h, n),
            u: pick(&self.u, cols),
            a: pick(&self.a, n),
            hist: pick(&self.hist, per),
            pl: pick(&self.pl, self.pl.len() / len),
            gate: pick(&self.gate, self.gate.len() / len),
            sp: pick(&self.sp, self.sp.len() / len),
            qcols: self.qcols,
            scratch,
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
            || s.pl.len() * self.len != self.pl.len()
            || s.gate.len() * self.len != self.gate.len()
            || s.sp.len() * self.len != self.sp.len()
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
        put(&mut self.pl, &s.pl);
        put(&mut self.gate, &s.gate);
        put(&mut self.sp, &s.sp);
        Ok(())
    }
}

/// The state of one network: a [`BatchState`] of one, so `h()`, `y()` and
/// `a()` have one value per neuron.
#[derive(Debug, Clone, PartialEq)]
pub struct State(pub(super) BatchState);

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
