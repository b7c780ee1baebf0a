//! The loss and its exact gradient: the engine's forward pass, then the
//! hand-written reverse-mode adjoint of Eqs 1-11 (docs/training.md derives
//! the gradients of one step), checkpointed.
//!
//! Loss: the sum of squared errors (y - target)^2 over every scored target
//! cell (an empty cell, NaN here, is not scored);
//! [`Gradient::mean`] divides by the number of cells (the mean squared
//! error). Memory: the forward pass keeps a clone of the batch state every
//! `K` steps and the outputs of the presynaptic modulators at every step;
//! the backward pass recomputes one segment of `K` steps at a time with the
//! engine and walks it backwards. `K` is `ceil(sqrt(T))`, shortened so that
//! a segment's tape stays near [`SEGMENT_BYTES`] (in cache), but never below
//! `T / 1000`, in whole blocks of [`BLOCK`] steps; a batch whose whole tape
//! fits in [`TAPE_BYTES`] keeps it and recomputes nothing. For 4000
//! neurons, 10,000 steps and a batch of 1 that is 625 checkpoints of ~100
//! kB and a 16-step tape (bench/train_memory.py measures the peak RSS).
//!
//! Layout: the engine's, neuron-major across the batch (`v[i * nb + k]` is
//! neuron i of lane k), so every pass runs across the lanes in vector
//! registers. One backward step is a few elementwise passes over every
//! neuron and lane, then `lambda_y(t-1)` pulled presynaptic neuron by
//! presynaptic neuron (its outgoing synapses in the order of their targets,
//! summed in registers, the order of the equations). The parameter sums
//! (w, v, bias, tau, gains) are formed per block of [`BLOCK`] steps from
//! the tape of `lnum = lambda_h dt / (tau + dt g)`: per lane over the
//! block's steps, then over the lanes, then added block after block
//! (latest first); k, tau_m and beta per lane over every step, then over the
//! lanes. None of these orders depend on the segments, the CPU or the
//! vector width ([`Kernel`]), so every path gives the same bits.
//!
//! Conventions at the kinks: the clip's derivative is 1 for 0 < h < 1 and
//! 0 elsewhere (h exactly at 0 or 1 gets 0); with beta = 0 and u = 0, `a`
//! holds and only `lambda_a` passes. `y_0` (from `init`) is constant.

// Index loops over neurons, lanes and steps read like the equations here.
#![allow(clippy::needless_range_loop)]

use std::ops::Range;

use crate::data::{Dataset, Sequence};
use crate::engine::{Batch, Engine};
use crate::gated::{self as gated, StepOut, StepRows, CHANNEL_PARAMS};
use crate::model::Model;
use crate::params::{ParamId, ParamKind};

/// Sum of squared errors over some sequences and its gradient with respect
/// to every parameter of the [`Model`] (same shapes as the model's arrays).
#[derive(Debug, Clone, PartialEq)]
pub struct Gradient {
    /// Sum of (y - target)^2.
    pub sse: f64,
    /// Number of target cells summed.
    pub cells: usize,
    pub tau: Vec<f64>,
    pub bias: Vec<f64>,
    pub k: Vec<f64>,
    pub tau_m: Vec<f64>,
    pub beta: Vec<f64>,
    pub w: Vec<f64>,
    pub v: Vec<f64>,
    pub gain: Vec<f64>,
    /// Per electrical synapse (file order): its g.
    pub electrical: Vec<f64>,
    /// Per channel, [`CHANNEL_PARAMS`] values: g, e, then k, slope, e,
    /// tau_max of gates a, b, c (0 where the channel has no such value).
    pub channel: Vec<f64>,
}

impl Gradient {
    /// Zero sums for `model`.
    pub fn zeros(model: &Model) -> Self {
        let n = model.len();
        Gradient {
            sse: 0.0,
            cells: 0,
            tau: vec![0.0; n],
            bias: vec![0.0; n],
            k: vec![0.0; n],
            tau_m: vec![0.0; n],
            beta: vec![0.0; n],
            w: vec![0.0; model.syn_w.len()],
            v: vec![0.0; model.syn_v.len()],
            gain: vec![0.0; model.in_gain.len()],
            electrical: vec![0.0; model.gated.electrical.len()],
            channel: vec![0.0; model.gated.channel_params()],
        }
    }

    /// The sum's derivative with respect to one parameter.
    pub fn get(&self, id: ParamId) -> f64 {
        let i = id.index;
        match id.kind {
            ParamKind::Tau => self.tau[i],
            ParamKind::Bias => self.bias[i],
            ParamKind::K => self.k[i],
            ParamKind::TauM => self.tau_m[i],
            ParamKind::Beta => self.beta[i],
            ParamKind::W => self.w[i],
            ParamKind::V => self.v[i],
            ParamKind::Gain => self.gain[i],
            ParamKind::ElectricalG => self.electrical[i],
            k => self.channel[i * CHANNEL_PARAMS + k.channel_offset().expect("a channel's kind")],
        }
    }

    /// The mean squared error (sse / cells) and its gradient for `ids`.
    pub fn mean(&self, ids: &[ParamId]) -> (f64, Vec<f64>) {
        let c = self.cells.max(1) as f64;
        (
            self.sse / c,
            ids.iter().map(|&id| self.get(id) / c).collect(),
        )
    }
}

/// Largest tape (h, y, lnum, x and the modulated neurons' a of every step
/// of a batch, bytes) the forward pass keeps whole; longer batches are
/// checkpointed. Small on purpose: a recomputed segment's tape stays in
/// cache, and the second forward pass costs less than reading a tape from
/// memory.
pub const TAPE_BYTES: usize = 1 << 20;

/// Tape bytes a recomputed segment aims to stay within (cache-sized: 16
/// steps of 64 neurons x 32 sequences).
pub const SEGMENT_BYTES: usize = 1 << 20;

/// Sequences per batch when the whole data set is evaluated at once.
pub const EVAL_BATCH: usize = 64;

/// Mean squared error over every sequence of `data` and its gradient for
/// `ids`, at the parameters of `engine`/`model` (the same spec).
pub fn gradient(
    engine: &Engine,
    model: &Model,
    data: &Dataset,
    ids: &[ParamId],
) -> (f64, Vec<f64>) {
    let mut g = Gradient::zeros(model);
    let all: Vec<usize> = (0..data.sequences.len()).collect();
    let need = Need::of(ids);
    for chunk in all.chunks(EVAL_BATCH) {
        accumulate_needed(engine, model, data, chunk, &mut g, Some(need));
    }
    g.mean(ids)
}

/// Mean squared error over every sequence of `data` (forward only).
pub fn loss(engine: &Engine, model: &Model, data: &Dataset) -> f64 {
    let mut g = Gradient::zeros(model);
    let all: Vec<usize> = (0..data.sequences.len()).collect();
    for chunk in all.chunks(EVAL_BATCH) {
        accumulate(engine, model, data, chunk, &mut g, false);
    }
    g.sse / g.cells.max(1) as f64
}

/// Which kinds of gradient sums to form (the adjoint passes through every
/// parameter regardless; a kind not needed is left at 0 in [`Gradient`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Need {
    pub tau: bool,
    pub bias: bool,
    pub k: bool,
    pub tau_m: bool,
    pub beta: bool,
    pub w: bool,
    pub v: bool,
    pub gain: bool,
    /// The electrical synapses' and channels' values.
    pub gated: bool,
}

impl Need {
    /// Every kind.
    pub const ALL: Need = Need {
        tau: true,
        bias: true,
        k: true,
        tau_m: true,
        beta: true,
        w: true,
        v: true,
        gain: true,
        gated: true,
    };

    /// The kinds of `ids`.
    pub fn of(ids: &[ParamId]) -> Self {
        let has = |k: ParamKind| ids.iter().any(|id| id.kind == k);
        Need {
            tau: has(ParamKind::Tau),
            bias: has(ParamKind::Bias),
            k: has(ParamKind::K),
            tau_m: has(ParamKind::TauM),
            beta: has(ParamKind::Beta),
            w: has(ParamKind::W),
            v: has(ParamKind::V),
            gain: has(ParamKind::Gain),
            gated: ids
                .iter()
                .any(|id| id.kind == ParamKind::ElectricalG || id.kind.channel_offset().is_some()),
        }
    }
}

/// Adds the squared errors of sequences `seqs` (run as one batch) to `g`,
/// and, with `backward`, their gradient (every kind).
pub fn accumulate(
    engine: &Engine,
    model: &Model,
    data: &Dataset,
    seqs: &[usize],
    g: &mut Gradient,
    backward: bool,
) {
    accumulate_needed(engine, model, data, seqs, g, backward.then_some(Need::ALL));
}

/// [`accumulate`] forming only the gradient sums of `need` (None: the
/// forward pass and the squared errors only).
pub fn accumulate_needed(
    engine: &Engine,
    model: &Model,
    data: &Dataset,
    seqs: &[usize],
    g: &mut Gradient,
    need: Option<Need>,
) {
    accumulate_tape(engine, model, data, seqs, g, need, TAPE_BYTES);
}

/// [`accumulate_needed`] keeping the whole tape only when it fits in
/// `tape_bytes` (0: always checkpointed). The result is the same bits
/// either way: a recomputed segment is the forward pass again, and the
/// gradient sums run over blocks of [`BLOCK`] steps counted from the first
/// step, which do not depend on where the segments begin.
pub fn accumulate_tape(
    engine: &Engine,
    model: &Model,
    data: &Dataset,
    seqs: &[usize],
    g: &mut Gradient,
    need: Option<Need>,
    tape_bytes: usize,
) {
    let k = Kernel::detect();
    accumulate_with(k, engine, model, data, seqs, g, need, tape_bytes);
}

/// Which compilation of the backward pass runs. Both are the same code in
/// the same order (no fused multiply-add), so both give the same bits.
/// AVX-512 (512-bit registers, `lambda_y` 32 lanes at a time) speeds up
/// the adjoint's arithmetic enough to be worth a second build; AVX2 does
/// not, so there is no AVX2 build.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kernel {
    /// The baseline target's instructions.
    Portable,
    /// x86-64 with AVX-512F.
    Avx512,
}

impl Kernel {
    /// The widest kernel this CPU runs.
    pub fn detect() -> Self {
        Kernel::Avx512.or_portable()
    }

    /// True when this CPU runs `self`.
    pub fn is_supported(self) -> bool {
        match self {
            Kernel::Portable => true,
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx512 => std::is_x86_feature_detected!("avx512f"),
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// `self` if this CPU runs it, else [`Kernel::Portable`].
    pub fn or_portable(self) -> Self {
        if self.is_supported() {
            self
        } else {
            Kernel::Portable
        }
    }
}

/// [`accumulate_tape`] with the backward pass of `kernel` (the portable one
/// when this CPU does not run `kernel`): for tests and benchmarks.
#[allow(clippy::too_many_arguments)]
pub fn accumulate_with(
    kernel: Kernel,
    engine: &Engine,
    model: &Model,
    data: &Dataset,
    seqs: &[usize],
    g: &mut Gradient,
    need: Option<Need>,
    tape_bytes: usize,
) {
    let nb = seqs.len();
    if nb == 0 {
        return;
    }
    let lay = Layout::new(model, data, seqs, need.is_some(), tape_bytes);
    let mut tape = Tape::new(&lay, need.is_some());
    let fwd = forward(
        engine,
        model,
        data,
        seqs,
        &lay,
        &mut tape,
        g,
        need.is_some(),
    );
    if let Some(need) = need {
        let args = BackArgs {
            engine,
            model,
            data,
            lay: &lay,
        };
        match kernel.or_portable() {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: `or_portable` keeps Avx512 only on a CPU with AVX-512F.
            Kernel::Avx512 => unsafe { simd::backward512(&args, &mut tape, fwd, g, need) },
            _ => backward::<16>(&args, &mut tape, fwd, g, need),
        }
    }
}

/// Steps per block of the gradient sums: each sum over a block runs per
/// batch lane over the block's steps (in vector registers), then over the
/// lanes (`sum`), and the block sums are added to [`Gradient`] latest
/// block first. A block's per-lane sums of w take `8 * synapses * lanes`
/// bytes (20 MB for 40,000 synapses and [`EVAL_BATCH`] lanes).
pub const BLOCK: usize = 8;

/// Lanes of the batch held together in vector registers (a modulated
/// neuron's step, `lambda_y` of one neuron; `W` lanes first where the
/// kernel is wider); the rest run one at a time.
const CHUNK: usize = 16;

/// Lanes of the batch summed together in vector registers (the w sums of
/// a block).
const SUM_CHUNK: usize = 16;

/// Sizes of one batch's forward and backward passes.
struct Layout {
    /// Sequences (lanes), neurons, inputs, presynaptic modulators, targets,
    /// slow-gate slots.
    nb: usize,
    n: usize,
    nin: usize,
    ns: usize,
    nt: usize,
    ng: usize,
    /// Electrical synapses plus [`CHANNEL_PARAMS`] per channel.
    gated_params: usize,
    /// Steps of the longest sequence.
    steps: usize,
    /// The modulated neurons.
    modulated: Vec<usize>,
    /// Synapse entries.
    ne: usize,
    /// Per neuron, its synapses with v != 0 (row order): `vrow_ptr[i]..vrow_ptr[i + 1]`.
    vrow_ptr: Vec<usize>,
    vrow_from: Vec<usize>,
    vrow_v: Vec<f64>,
    /// Per presynaptic neuron j, its outgoing synapses, targets ascending:
    /// `col_ptr[j]..col_ptr[j + 1]`, target, w and v of each.
    col_ptr: Vec<usize>,
    col_row: Vec<usize>,
    col_w: Vec<f64>,
    col_v: Vec<f64>,
    /// Per synapse entry (row order), its column entry.
    col_of: Vec<usize>,
    /// One segment holding every step (nothing recomputed).
    full: bool,
    /// Steps per segment (a multiple of BLOCK unless `full`).
    seg: usize,
}

impl Layout {
    fn new(
        model: &Model,
        data: &Dataset,
        seqs: &[usize],
        backward: bool,
        tape_bytes: usize,
    ) -> Self {
        let (nb, n, nin) = (seqs.len(), model.len(), model.input_names.len());
        let steps = seqs
            .iter()
            .map(|&s| data.sequences[s].steps)
            .max()
            .unwrap_or(0);
        let modulated: Vec<usize> = (0..n).filter(|&i| model.has_mod(i)).collect();
        let (mut vrow_ptr, mut vrow_from, mut vrow_v) = (vec![0], Vec::new(), Vec::new());
        let mut col_ptr = vec![0; n + 1];
        for &j in &model.syn_from {
            col_ptr[j + 1] += 1;
        }
        for j in 0..n {
            col_ptr[j + 1] += col_ptr[j];
        }
        let ne = model.syn_from.len();
        let (mut col_row, mut col_w, mut col_v) = (vec![0; ne], vec![0.0; ne], vec![0.0; ne]);
        let mut fill = col_ptr.clone();
        let mut col_of = vec![0; ne];
        for i in 0..n {
            for e in model.syn_ptr[i]..model.syn_ptr[i + 1] {
                let (j, v) = (model.syn_from[e], model.syn_v[e]);
                if v != 0.0 {
                    vrow_from.push(j);
                    vrow_v.push(v);
                }
                let f = &mut fill[j];
                (col_row[*f], col_w[*f], col_v[*f]) = (i, model.syn_w[e], v);
                col_of[e] = *f;
                *f += 1;
            }
            vrow_ptr.push(vrow_from.len());
        }
        // Tape bytes per step: h, y, lnum; a of the modulated neurons; x
        // transposed; the slow gates.
        let ng = model.gated.slots;
        let step_bytes = (3 * n * nb + modulated.len() * nb + nb * nin + ng * nb) * 8;
        // One segment when the whole tape fits in `tape_bytes`; else
        // segments of ~sqrt(T) steps, shorter when that keeps a segment's
        // tape in cache (SEGMENT_BYTES), with at most ~sqrt(T) + 1000
        // checkpoints, in whole blocks.
        let full = backward && (steps + 1) * step_bytes <= tape_bytes;
        let seg = if full {
            steps.max(1)
        } else {
            let sqrt = (steps as f64).sqrt().ceil() as usize;
            let s = sqrt.min(SEGMENT_BYTES / step_bytes);
            (s / BLOCK).max(steps.div_ceil(1000).div_ceil(BLOCK)).max(1) * BLOCK
        };
        Layout {
            nb,
            n,
            nin,
            ns: model.slots.len(),
            nt: data.targets.len(),
            ng,
            gated_params: model.gated.electrical.len() + model.gated.channel_params(),
            steps,
            modulated,
            ne,
            vrow_ptr,
            vrow_from,
            vrow_v,
            col_ptr,
            col_row,
            col_w,
            col_v,
            col_of,
            full,
            seg,
        }
    }

    fn nn(&self) -> usize {
        self.n * self.nb
    }
}

/// One segment's record, row r for step t0 + r (row 0: the state at t0):
/// neuron-major like the engine's batch (`h[r * nn + i * nb + k]`).
struct Tape {
    h: Vec<f64>,
    y: Vec<f64>,
    /// `a` of the modulated neurons only (`a` of the others stays 0).
    a: Vec<f64>,
    /// Inputs transposed, `xt[(r * nin + m) * nb + k]`.
    xt: Vec<f64>,
    /// dL/d(numerator) of each neuron, `lnum = lambda_h dt / (tau + dt g)`.
    lnum: Vec<f64>,
    /// The slow gates, `gate[(r * ng + slot) * nb + k]`.
    gate: Vec<f64>,
}

impl Tape {
    fn new(lay: &Layout, backward: bool) -> Self {
        let rows = if backward { lay.seg + 1 } else { 0 };
        let (nn, nb) = (lay.nn(), lay.nb);
        Tape {
            h: vec![0.0; rows * nn],
            y: vec![0.0; rows * nn],
            a: vec![0.0; rows * lay.modulated.len() * nb],
            xt: vec![0.0; rows * nb * lay.nin],
            lnum: vec![0.0; rows * nn],
            gate: vec![0.0; rows * lay.ng * nb],
        }
    }

    /// The state of `b` as row `r`.
    fn record(&mut self, engine: &Engine, lay: &Layout, b: &Batch, r: usize) {
        let (nn, nb) = (lay.nn(), lay.nb);
        let (h, y, a) = engine.views(b);
        self.h[r * nn..(r + 1) * nn].copy_from_slice(h);
        self.y[r * nn..(r + 1) * nn].copy_from_slice(y);
        let nm = lay.modulated.len();
        for (p, &i) in lay.modulated.iter().enumerate() {
            self.a[(r * nm + p) * nb..][..nb].copy_from_slice(&a[i * nb..][..nb]);
        }
        let ng = lay.ng * nb;
        self.gate[r * ng..(r + 1) * ng].copy_from_slice(engine.gates(b));
    }
}

/// Rows of `width` values of every step (1-based t) and lane, laid out as
/// the engine reads inputs: `v[((t - 1) * nb + k) * width + m]` is value m
/// of step t of lane k (`row(sequence)`, `width` values per step), `fill`
/// past the end of a lane's sequence. Gathered once per batch, sequence by
/// sequence.
fn gather(
    data: &Dataset,
    seqs: &[usize],
    steps: usize,
    width: usize,
    fill: f64,
    row: impl Fn(&Sequence) -> &[f64],
) -> Vec<f64> {
    let nb = seqs.len();
    let mut v = vec![fill; steps * nb * width];
    if width == 0 {
        return v;
    }
    for (k, &s) in seqs.iter().enumerate() {
        let sq = &data.sequences[s];
        for (t, x) in row(sq).chunks_exact(width).take(sq.steps).enumerate() {
            copy_small(&mut v[(t * nb + k) * width..][..width], x);
        }
    }
    v
}

/// `dst.copy_from_slice(src)` for a few values (a lane's inputs), in
/// blocks of four: no call to `memcpy` per lane.
#[inline(always)]
fn copy_small(dst: &mut [f64], src: &[f64]) {
    let (mut d, mut s) = (dst.chunks_exact_mut(4), src.chunks_exact(4));
    for (d, s) in (&mut d).zip(&mut s) {
        let s: &[f64; 4] = s.try_into().expect("four values");
        let d: &mut [f64; 4] = d.try_into().expect("four values");
        *d = *s;
    }
    for (d, &s) in d.into_remainder().iter_mut().zip(s.remainder()) {
        *d = s;
    }
}

/// What the backward pass needs of the forward pass.
struct Forward {
    /// Batch states at the start of each segment (checkpointed only).
    checkpoints: Vec<Batch>,
    /// Outputs of the presynaptic modulators, `ymod[(t * ns + slot) * nb + k]`.
    ymod: Vec<f64>,
    /// dL/dy of each target at each step, `dy[(t * nt + c) * nb + k]` (0
    /// where not scored).
    dy: Vec<f64>,
    /// The batch's inputs ([`gather`]).
    xs: Vec<f64>,
}

/// The forward pass: squared errors into `g`; with `backward`, the
/// checkpoints (or the whole tape) and the modulators' outputs.
#[allow(clippy::too_many_arguments)]
fn forward(
    engine: &Engine,
    model: &Model,
    data: &Dataset,
    seqs: &[usize],
    lay: &Layout,
    tape: &mut Tape,
    g: &mut Gradient,
    backward: bool,
) -> Forward {
    let (nb, nin, ns, nt, steps) = (lay.nb, lay.nin, lay.ns, lay.nt, lay.steps);
    let mut b = engine.batch(nb);
    let mut checkpoints = Vec::with_capacity(steps / lay.seg + 1);
    let mut ymod = vec![0.0; if backward { (steps + 1) * ns * nb } else { 0 }];
    let mut dy = vec![0.0; if backward { (steps + 1) * nt * nb } else { 0 }];
    let xs = gather(data, seqs, steps, nin, 0.0, |sq| &sq.x);
    // Targets, NaN (not scored) past the end of a lane's sequence.
    let ts = gather(data, seqs, steps, nt, f64::NAN, |sq| &sq.y);
    if lay.full {
        tape.record(engine, lay, &b, 0);
    }
    for t in 1..=steps {
        if backward && !lay.full && (t - 1) % lay.seg == 0 {
            checkpoints.push(b.clone());
        }
        engine.step(&mut b, &xs[(t - 1) * nb * nin..t * nb * nin]);
        if lay.full {
            tape.record(engine, lay, &b, t);
        }
        let y = engine.y(&b);
        for kb in 0..nb {
            let tg = &ts[((t - 1) * nb + kb) * nt..][..nt];
            for (c, &i) in data.targets.iter().enumerate() {
                if !tg[c].is_nan() {
                    let e = y[i * nb + kb] - tg[c];
                    g.sse += e * e;
                    g.cells += 1;
                    if backward {
                        dy[(t * nt + c) * nb + kb] = 2.0 * e;
                    }
                }
            }
        }
        if backward {
            for (slot, &j) in model.slots.iter().enumerate() {
                ymod[(t * ns + slot) * nb..][..nb].copy_from_slice(&y[j * nb..(j + 1) * nb]);
            }
        }
    }
    if backward {
        for (slot, &j) in model.slots.iter().enumerate() {
            ymod[slot * nb..][..nb].fill(model.y0[j]);
        }
    }
    Forward {
        checkpoints,
        ymod,
        dy,
        xs,
    }
}

/// Adjoint state of one step: lambda of h, y and a of every neuron and
/// lane, and of every slow gate (`z[slot * nb + k]`).
struct Adjoint {
    h: Vec<f64>,
    y: Vec<f64>,
    a: Vec<f64>,
    z: Vec<f64>,
}

impl Adjoint {
    fn zeros(lay: &Layout) -> Self {
        let nn = lay.nn();
        Adjoint {
            h: vec![0.0; nn],
            y: vec![0.0; nn],
            a: vec![0.0; nn],
            z: vec![0.0; lay.ng * lay.nb],
        }
    }
}

/// What the backward pass reads.
struct BackArgs<'a> {
    engine: &'a Engine,
    model: &'a Model,
    data: &'a Dataset,
    lay: &'a Layout,
}

#[cfg(target_arch = "x86_64")]
mod simd {
    use super::{BackArgs, Forward, Gradient, Need, Tape};

    /// [`super::backward`] compiled with AVX-512F.
    ///
    /// # Safety
    /// The CPU must support AVX-512F.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn backward512(
        a: &BackArgs,
        tape: &mut Tape,
        fwd: Forward,
        g: &mut Gradient,
        need: Need,
    ) {
        super::backward::<32>(a, tape, fwd, g, need)
    }
}

/// The backward pass, one recomputed segment at a time, latest first;
/// `lambda_y` is pulled `W` lanes at a time where the batch allows.
#[inline(always)]
fn backward<const W: usize>(
    a: &BackArgs,
    tape: &mut Tape,
    fwd: Forward,
    g: &mut Gradient,
    need: Need,
) {
    let BackArgs {
        engine,
        model,
        data,
        lay,
    } = *a;
    let (nb, nin, ns, steps) = (lay.nb, lay.nin, lay.ns, lay.steps);
    let Forward {
        mut checkpoints,
        ymod,
        dy,
        xs,
    } = fwd;
    let mut lam_ymod = vec![0.0; (steps + 1) * ns * nb];
    let (mut next, mut prev) = (Adjoint::zeros(lay), Adjoint::zeros(lay));
    let mut s = Scratch::new(lay);
    let segments = if lay.full { 1 } else { checkpoints.len() };
    for c in (0..segments).rev() {
        let t0 = c * lay.seg;
        let t1 = (t0 + lay.seg).min(steps);
        if !lay.full {
            // Recompute the segment from its checkpoint.
            let mut bb = checkpoints.pop().expect("one checkpoint per segment");
            tape.record(engine, lay, &bb, 0);
            for t in t0 + 1..=t1 {
                engine.step(&mut bb, &xs[(t - 1) * nb * nin..t * nb * nin]);
                tape.record(engine, lay, &bb, t - t0);
            }
        }
        if need.gain {
            for r in 1..=t1 - t0 {
                let x = &xs[(t0 + r - 1) * nb * nin..(t0 + r) * nb * nin];
                for k in 0..nb {
                    for m in 0..nin {
                        tape.xt[(r * nin + m) * nb + k] = x[k * nin + m];
                    }
                }
            }
        }
        let ctx = StepCtx {
            model,
            lay,
            targets_of: &data.targets,
            ymod: &ymod,
            dy: &dy,
        };
        for t in (t0 + 1..=t1).rev() {
            back_step::<W>(
                &ctx,
                tape,
                t,
                t0,
                &mut lam_ymod,
                &mut next,
                &mut prev,
                &mut s,
            );
            std::mem::swap(&mut next, &mut prev);
        }
        // The gradient sums of the segment's blocks, latest first.
        let blocks = (t1 - t0).div_ceil(BLOCK);
        for q in (0..blocks).rev() {
            let ra = q * BLOCK + 1;
            let rb = (ra + BLOCK - 1).min(t1 - t0);
            block_sums(model, lay, tape, ra..rb + 1, need, &mut s, g);
        }
    }
    // k, tau_m, beta: per lane over every step, then over the lanes.
    for (p, &i) in lay.modulated.iter().enumerate() {
        let l = p * nb..(p + 1) * nb;
        g.k[i] += sum(&s.dk[l.clone()]);
        g.tau_m[i] += sum(&s.dtm[l.clone()]);
        g.beta[i] += sum(&s.dbeta[l]);
    }
    // The gated values: per lane over every step (and the slow gates'
    // default start), then over the lanes.
    if need.gated {
        let gv = &model.gated;
        gated::initial_gates(gv, &next.z, nb, &mut s.gsum);
        let ne = gv.electrical.len();
        for (p, e) in g.electrical.iter_mut().enumerate() {
            *e += sum(&s.gsum[p * nb..(p + 1) * nb]);
        }
        for (p, c) in g.channel.iter_mut().enumerate() {
            *c += sum(&s.gsum[(ne + p) * nb..(ne + p + 1) * nb]);
        }
    }
}

/// What every backward step reads besides the tape.
struct StepCtx<'a> {
    model: &'a Model,
    lay: &'a Layout,
    /// The target neurons, by column.
    targets_of: &'a [usize],
    ymod: &'a [f64],
    dy: &'a [f64],
}

/// One step t (tape row t - t0) backwards: `prev` (the adjoint at t - 1)
/// from `next` (at t), the modulators' adjoints into `lam_ymod`, the
/// per-lane sums of k, tau_m and beta into `s`, and `lnum` of step t into
/// the tape (the other sums are formed per block, [`block_sums`]). Like the
/// engine's step: elementwise passes over every neuron and lane, then
/// `lambda_y(t-1)` pulled column by column (each presynaptic neuron's
/// outgoing synapses, in the order of their targets) in vector registers.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn back_step<const W: usize>(
    ctx: &StepCtx,
    tape: &mut Tape,
    t: usize,
    t0: usize,
    lam_ymod: &mut [f64],
    next: &mut Adjoint,
    prev: &mut Adjoint,
    s: &mut Scratch,
) {
    let (model, lay) = (ctx.model, ctx.lay);
    let (nb, ns, nt, nn) = (lay.nb, lay.ns, lay.nt, lay.nn());
    let dt = model.dt;
    let r = t - t0;
    // dL/dy_t: from step t+1's synapses (`next.y`, completed in place:
    // `next` is not read after this step), later modulation, the loss.
    for (slot, &j) in model.slots.iter().enumerate() {
        let l = &lam_ymod[(t * ns + slot) * nb..][..nb];
        for (y, &l) in next.y[j * nb..(j + 1) * nb].iter_mut().zip(l) {
            *y += l;
        }
    }
    for (c, &i) in ctx.targets_of.iter().enumerate() {
        let d = &ctx.dy[(t * nt + c) * nb..][..nb];
        for (y, &d) in next.y[i * nb..(i + 1) * nb].iter_mut().zip(d) {
            *y += d;
        }
    }
    // Eqs 1, 6 without modulation: y = clip(h).
    let hc = &tape.h[r * nn..(r + 1) * nn];
    for (((lh, &ln), &h), &ly) in s.lh.iter_mut().zip(&next.h).zip(hc).zip(&next.y) {
        *lh = ln + if h > 0.0 && h < 1.0 { ly } else { 0.0 };
    }
    // Eqs 1, 6-11 for the modulated neurons (their rows of `lh` again).
    for p in 0..lay.modulated.len() {
        let mut k0 = 0;
        while k0 + CHUNK <= nb {
            mod_lanes::<CHUNK>(ctx, tape, t, t0, p, k0, lam_ymod, next, prev, s);
            k0 += CHUNK;
        }
        while k0 < nb {
            mod_lanes::<1>(ctx, tape, t, t0, p, k0, lam_ymod, next, prev, s);
            k0 += 1;
        }
    }
    let gv = &model.gated;
    let (ng, gated) = (lay.ng * nb, !gv.is_empty());
    membranes(model, lay, tape, r, prev, s);
    // The electrical synapses' and channels' paths into h_{t-1}, the
    // gates' adjoints and their values' per-lane sums.
    let lnum_t = &tape.lnum[r * nn..(r + 1) * nn];
    if gated {
        let rows = StepRows {
            hp: &tape.h[(r - 1) * nn..r * nn],
            z: &tape.gate[r * ng..(r + 1) * ng],
            zp: &tape.gate[(r - 1) * ng..r * ng],
            lnum: lnum_t,
            lg: &s.lg,
            lz_next: &next.z,
            nb,
            dt,
        };
        let mut out = StepOut {
            lh_prev: &mut prev.h,
            lz_prev: &mut prev.z,
            gsum: &mut s.gsum,
        };
        gated::adjoint(gv, &rows, &mut out);
    }
    // lambda_y(t-1)_j = sum over synapses j -> i of w lnum_i + v lg_i.
    for j in 0..lay.n {
        let out = &mut prev.y[j * nb..(j + 1) * nb];
        let mut k0 = 0;
        while k0 + W <= nb {
            *lanes_mut::<W>(out, k0) = pull::<W>(lay, j, lnum_t, &s.lg, k0);
            k0 += W;
        }
        while k0 + CHUNK <= nb {
            *lanes_mut::<CHUNK>(out, k0) = pull::<CHUNK>(lay, j, lnum_t, &s.lg, k0);
            k0 += CHUNK;
        }
        while k0 < nb {
            out[k0] = pull::<1>(lay, j, lnum_t, &s.lg, k0)[0];
            k0 += 1;
        }
    }
}

/// Eqs 2-5 of step t (tape row r) backwards for every neuron: from `lh`
/// (in `s`), `lnum` of step t into the tape, `lg` into `s`, and
/// `dL/dh_{t-1}` through the membrane into `prev.h` (overwritten).
/// Implicit: `h_t = (tau h_{t-1} + dt num) / (tau + dt g)`, so
/// `lnum = lh dt / (tau + dt g)`, `lg = -lnum h_t`, `dh_{t-1} = lh tau /
/// (tau + dt g)`. Forward Euler: `h_t = h_{t-1} + (dt / tau) (num - g
/// h_{t-1})`, so `lnum = lh dt / tau`, `lg = -lnum h_{t-1}`, `dh_{t-1} = lh -
/// lnum g`. With channels or electrical synapses, g also holds their
/// conductance (from h_{t-1} and the gates of step t).
#[inline(always)]
fn membranes(
    model: &Model,
    lay: &Layout,
    tape: &mut Tape,
    r: usize,
    prev: &mut Adjoint,
    s: &mut Scratch,
) {
    let (nb, nn, dt) = (lay.nb, lay.nn(), model.dt);
    let hc = &tape.h[r * nn..(r + 1) * nn];
    let hp = &tape.h[(r - 1) * nn..r * nn];
    let yp = &tape.y[(r - 1) * nn..r * nn];
    let gv = &model.gated;
    let (ng, gated, fe) = (lay.ng * nb, !gv.is_empty(), model.forward_euler);
    if gated {
        gated::extra_conductance(gv, hp, &tape.gate[r * ng..(r + 1) * ng], nb, &mut s.gx);
    }
    let lnum_t = &mut tape.lnum[r * nn..(r + 1) * nn];
    for i in 0..lay.n {
        let x = i * nb..(i + 1) * nb;
        let tau = model.tau[i];
        let lh = &s.lh[x.clone()];
        let (lnum, lhp) = (&mut lnum_t[x.clone()], &mut prev.h[x.clone()]);
        let (vs, ve) = (lay.vrow_ptr[i], lay.vrow_ptr[i + 1]);
        let coupled = gated && gv.coupled[i];
        if !(vs < ve || coupled || fe) {
            let inv = 1.0 / (tau + dt);
            for k in 0..nb {
                let l = lh[k] * inv;
                lnum[k] = l * dt;
                lhp[k] = l * tau;
            }
            continue;
        }
        s.g.fill(1.0);
        for e in vs..ve {
            let (v, yj) = (lay.vrow_v[e], &yp[lay.vrow_from[e] * nb..][..nb]);
            for (g, &y) in s.g.iter_mut().zip(yj) {
                *g += v * y;
            }
        }
        if coupled {
            for (g, &gx) in s.g.iter_mut().zip(&s.gx[x.clone()]) {
                *g += gx;
            }
        }
        let lg = &mut s.lg[x.clone()];
        if fe {
            let (h, z) = (&hp[x], dt / tau);
            for k in 0..nb {
                lnum[k] = lh[k] * z;
                lg[k] = -lnum[k] * h[k];
                lhp[k] = lh[k] - lnum[k] * s.g[k];
            }
        } else {
            let h = &hc[x];
            for k in 0..nb {
                let l = lh[k] * (1.0 / (tau + dt * s.g[k]));
                lnum[k] = l * dt;
                lg[k] = -l * dt * h[k];
                lhp[k] = l * tau;
            }
        }
    }
}

/// Lanes `k0..k0 + C` of `lambda_y(t-1)` of neuron j: the sum over its
/// outgoing synapses (targets ascending) of `w lnum_i + v lg_i`, from 0.
#[inline(always)]
fn pull<const C: usize>(lay: &Layout, j: usize, lnum: &[f64], lg: &[f64], k0: usize) -> [f64; C] {
    let nb = lay.nb;
    let mut acc = [0.0; C];
    for e in lay.col_ptr[j]..lay.col_ptr[j + 1] {
        let (at, w, v) = (lay.col_row[e] * nb + k0, lay.col_w[e], lay.col_v[e]);
        let a = lanes::<C>(lnum, at);
        if v != 0.0 {
            let b = lanes::<C>(lg, at);
            for c in 0..C {
                acc[c] += w * a[c] + v * b[c];
            }
        } else {
            for c in 0..C {
                acc[c] += w * a[c];
            }
        }
    }
    acc
}

/// Lanes `k0..k0 + C` of modulated neuron `modulated[p]` in [`back_step`]:
/// its `lh` (Eqs 1, 6), `lambda_a(t-1)` (Eq 11), the adjoints of its
/// modulators' delayed outputs (Eq 7) and its k, tau_m, beta terms.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn mod_lanes<const C: usize>(
    ctx: &StepCtx,
    tape: &Tape,
    t: usize,
    t0: usize,
    p: usize,
    k0: usize,
    lam_ymod: &mut [f64],
    next: &Adjoint,
    prev: &mut Adjoint,
    s: &mut Scratch,
) {
    let (model, lay) = (ctx.model, ctx.lay);
    let (nb, ns, nm, nn) = (lay.nb, lay.ns, lay.modulated.len(), lay.nn());
    let dt = model.dt;
    let (r, i) = (t - t0, lay.modulated[p]);
    let at = i * nb + k0;
    let ly = *lanes::<C>(&next.y, at);
    let hv = *lanes::<C>(&tape.h, r * nn + at);
    let ac = *lanes::<C>(&tape.a, (r * nm + p) * nb + k0);
    let ap = *lanes::<C>(&tape.a, ((r - 1) * nm + p) * nb + k0);
    let (kk, divide) = (model.k[i], model.alpha[i] < 0.0);
    let (tau_m, beta) = (model.tau_m[i], model.beta[i]);
    let d = model.delay[i];
    let (ms, me) = (model.mod_ptr[i], model.mod_ptr[i + 1]);
    // Eq 7: u = Wm y_{t-d} (y_s = y_0 for s <= 0).
    let mut u = [0.0; C];
    for e in ms..me {
        let (j, w) = (model.mod_from[e], model.mod_w[e]);
        if t > d {
            let slot = model.slot_of[j].expect("a modulator has a slot");
            let yd = lanes::<C>(ctx.ymod, ((t - d) * ns + slot) * nb + k0);
            for c in 0..C {
                u[c] += w * yd[c];
            }
        } else {
            for c in 0..C {
                u[c] += w * model.y0[j];
            }
        }
    }
    let la_next = *lanes::<C>(&next.a, at);
    let mut lh = *lanes::<C>(&next.h, at);
    let (mut la_prev, mut lu) = ([0.0; C], [0.0; C]);
    let (mut dk, mut dtm, mut dbeta) = ([0.0; C], [0.0; C], [0.0; C]);
    for c in 0..C {
        let av = ac[c];
        let base = 1.0 + kk * av;
        // f = base^alpha and df/dbase (-1/base^2 = -f^2 for alpha = -1).
        let (f, df) = if divide {
            let f = 1.0 / base;
            (f, -(f * f))
        } else {
            (base, 1.0)
        };
        let m = if hv[c] > 0.0 && hv[c] < 1.0 { 1.0 } else { 0.0 };
        let clip = hv[c].clamp(0.0, 1.0);
        lh[c] += ly[c] * f * m;
        let la = la_next[c] + ly[c] * clip * df * kk;
        dk[c] = ly[c] * clip * df * av;
        // Eq 11; with c = 0 (beta = 0, u = 0) `a` holds.
        let cc = beta + (1.0 - beta) * u[c];
        let hold = cc == 0.0;
        let le = la / (tau_m + dt * cc);
        lu[c] = if hold {
            0.0
        } else {
            le * dt * (1.0 - (1.0 - beta) * av)
        };
        dtm[c] = if hold { 0.0 } else { le * (ap[c] - av) };
        dbeta[c] = if hold {
            0.0
        } else {
            le * av * dt * (1.0 - u[c])
        };
        la_prev[c] = if hold { la } else { le * tau_m };
    }
    *lanes_mut::<C>(&mut s.lh, at) = lh;
    *lanes_mut::<C>(&mut prev.a, at) = la_prev;
    let q = p * nb + k0;
    let (sk, stm, sbeta) = (
        lanes_mut::<C>(&mut s.dk, q),
        lanes_mut::<C>(&mut s.dtm, q),
        lanes_mut::<C>(&mut s.dbeta, q),
    );
    for c in 0..C {
        sk[c] += dk[c];
        stm[c] += dtm[c];
        sbeta[c] -= dbeta[c];
    }
    if t > d {
        for e in ms..me {
            let slot = model.slot_of[model.mod_from[e]].expect("slot");
            let w = model.mod_w[e];
            let l = lanes_mut::<C>(lam_ymod, ((t - d) * ns + slot) * nb + k0);
            for c in 0..C {
                l[c] += w * lu[c];
            }
        }
    }
}

/// Lanes `at..at + C` of `v`.
#[inline(always)]
fn lanes<const C: usize>(v: &[f64], at: usize) -> &[f64; C] {
    v[at..at + C].try_into().expect("C lanes")
}

/// Lanes `at..at + C` of `v`, mutable.
#[inline(always)]
fn lanes_mut<const C: usize>(v: &mut [f64], at: usize) -> &mut [f64; C] {
    (&mut v[at..at + C]).try_into().expect("C lanes")
}

/// The gradient sums of the block of tape rows `rows` (one block of
/// [`BLOCK`] steps): bias, tau, w, v and gain of every neuron's row.
#[inline(always)]
fn block_sums(
    model: &Model,
    lay: &Layout,
    tape: &Tape,
    rows: Range<usize>,
    need: Need,
    s: &mut Scratch,
    g: &mut Gradient,
) {
    let (nb, nin, nn) = (lay.nb, lay.nin, lay.nn());
    let len = rows.len();
    let ra = rows.start;
    let dt = model.dt;
    // w: per presynaptic neuron j and chunk of lanes, the block's rows of
    // y_j in registers, then every synapse j -> i: per-lane block sums
    // into `wsum`, then over the lanes.
    if need.w {
        let mut k0 = 0;
        while k0 + SUM_CHUNK <= nb {
            w_lanes::<SUM_CHUNK>(lay, tape, rows.clone(), &mut s.wsum, k0);
            k0 += SUM_CHUNK;
        }
        while k0 < nb {
            w_lanes::<1>(lay, tape, rows.clone(), &mut s.wsum, k0);
            k0 += 1;
        }
        for (e, &c) in lay.col_of.iter().enumerate() {
            g.w[e] += sum(&s.wsum[c * nb..(c + 1) * nb]);
        }
    }
    for i in 0..lay.n {
        let idx = i * nb;
        let l = Rows::new(&tape.lnum, ra * nn + idx, nn);
        if need.bias {
            g.bias[i] += block_dot(l, None, len, &mut s.lane_sums);
        }
        // dL/dtau = sum lambda_h (h_{t-1} - h_t) / (tau + dt g) = sum lnum (h_{t-1} - h_t) / dt.
        if need.tau {
            for q in 0..len {
                let at = (ra + q) * nn + idx;
                for k in 0..nb {
                    let (hc, hp) = (tape.h[at + k], tape.h[at - nn + k]);
                    s.blk[q * nb + k] = tape.lnum[at + k] * (hp - hc);
                }
            }
            g.tau[i] += block_dot(Rows::new(&s.blk, 0, nb), None, len, &mut s.lane_sums) / dt;
        }
        // lambda_g = -lnum h_t (h_{t-1} with forward Euler), kept as
        // lnum h (the sums' signs flipped).
        if need.v {
            let back = if model.forward_euler { nn } else { 0 };
            for q in 0..len {
                let at = (ra + q) * nn + idx;
                for k in 0..nb {
                    s.blk[q * nb + k] = tape.lnum[at + k] * tape.h[at - back + k];
                }
            }
        }
        let (start, end) = (model.syn_ptr[i], model.syn_ptr[i + 1]);
        for e in start..end {
            let yj = Rows::new(&tape.y, (ra - 1) * nn + model.syn_from[e] * nb, nn);
            if need.v {
                g.v[e] -= block_dot(Rows::new(&s.blk, 0, nb), Some(yj), len, &mut s.lane_sums);
            }
        }
        if need.gain {
            for e in model.in_ptr[i]..model.in_ptr[i + 1] {
                let xm = Rows::new(&tape.xt, (ra * nin + model.in_idx[e]) * nb, nin * nb);
                g.gain[e] += block_dot(l, Some(xm), len, &mut s.lane_sums);
            }
        }
    }
}

/// Lanes `k0..k0 + C` of the per-lane block sums of w over rows `rows`,
/// `wsum[c * nb + k]` for column entry c (see [`Layout`]).
#[inline(always)]
fn w_lanes<const C: usize>(
    lay: &Layout,
    tape: &Tape,
    rows: Range<usize>,
    wsum: &mut [f64],
    k0: usize,
) {
    let (nb, nn) = (lay.nb, lay.nn());
    let (len, ra) = (rows.len(), rows.start);
    let mut yb = [[0.0; C]; BLOCK];
    for j in 0..lay.n {
        for (q, y) in yb.iter_mut().enumerate().take(len) {
            *y = *lanes::<C>(&tape.y, (ra - 1 + q) * nn + j * nb + k0);
        }
        for c in lay.col_ptr[j]..lay.col_ptr[j + 1] {
            let at = ra * nn + lay.col_row[c] * nb + k0;
            let mut acc = [0.0; C];
            for (q, y) in yb.iter().enumerate().take(len) {
                let l = lanes::<C>(&tape.lnum, at + q * nn);
                for k in 0..C {
                    acc[k] += l[k] * y[k];
                }
            }
            *lanes_mut::<C>(wsum, c * nb + k0) = acc;
        }
    }
}

/// Rows of `nb` lanes in a tape: row q starts at `at + q * stride`.
#[derive(Clone, Copy)]
struct Rows<'a> {
    v: &'a [f64],
    at: usize,
    stride: usize,
}

impl<'a> Rows<'a> {
    fn new(v: &'a [f64], at: usize, stride: usize) -> Self {
        Rows { v, at, stride }
    }

    /// Lanes `k0..k0 + C` of row `q`.
    #[inline(always)]
    fn chunk<const C: usize>(&self, q: usize, k0: usize) -> &'a [f64; C] {
        self.v[self.at + q * self.stride + k0..][..C]
            .try_into()
            .expect("C lanes")
    }
}

/// The sum over rows q < len and lanes k of `a[q][k] * b[q][k]` (b = 1
/// when None): per lane over the rows ([`lane_block`]), then over the
/// lanes (`lanes.len()` of them) with [`sum`].
#[inline(always)]
fn block_dot(a: Rows, b: Option<Rows>, len: usize, lanes: &mut [f64]) -> f64 {
    let nb = lanes.len();
    let mut k0 = 0;
    while k0 + SUM_CHUNK <= nb {
        *lanes_mut::<SUM_CHUNK>(lanes, k0) = lane_block::<SUM_CHUNK>(a, b, len, k0);
        k0 += SUM_CHUNK;
    }
    while k0 < nb {
        lanes[k0] = lane_block::<1>(a, b, len, k0)[0];
        k0 += 1;
    }
    sum(lanes)
}

/// Lanes `k0..k0 + C` of the sum over rows q < len of `a[q] * b[q]`, in
/// row order.
#[inline(always)]
fn lane_block<const C: usize>(a: Rows, b: Option<Rows>, len: usize, k0: usize) -> [f64; C] {
    let mut acc = [0.0; C];
    for q in 0..len {
        let x = a.chunk::<C>(q, k0);
        match b {
            Some(b) => {
                let y = b.chunk::<C>(q, k0);
                for c in 0..C {
                    acc[c] += x[c] * y[c];
                }
            }
            None => {
                for c in 0..C {
                    acc[c] += x[c];
                }
            }
        }
    }
    acc
}

/// sum a_k in four interleaved partial sums (lane k to sum k % 4,
/// combined as `(s0 + s1) + (s2 + s3)`, then the tail in order).
#[inline(always)]
fn sum(a: &[f64]) -> f64 {
    let ca = a.chunks_exact(4);
    let ra = ca.remainder();
    let mut acc = [0.0; 4];
    for x in ca {
        for (s, &p) in acc.iter_mut().zip(x) {
            *s += p;
        }
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for x in ra {
        s += x;
    }
    s
}

/// Per-neuron work vectors over the batch.
struct Scratch {
    /// lambda_h (before the division) and lambda_g of every neuron and
    /// lane at one step.
    lh: Vec<f64>,
    lg: Vec<f64>,
    /// g = 1 + V y of one neuron, per lane.
    g: Vec<f64>,
    /// Per modulated neuron and lane, the sums of k, tau_m and beta.
    dk: Vec<f64>,
    dtm: Vec<f64>,
    dbeta: Vec<f64>,
    /// One lane sum each ([`block_dot`]).
    lane_sums: Vec<f64>,
    /// Per-lane block sums of w, `wsum[c * nb + k]` for column entry c.
    wsum: Vec<f64>,

    /// A block of per-step terms, `blk[q * nb + k]`.
    blk: Vec<f64>,
    /// The electrical and channel conductance of every neuron and lane at
    /// one step, and the per-lane sums of the gated values
    /// (`gsum[p * nb + k]`, electrical synapses first).
    gx: Vec<f64>,
    gsum: Vec<f64>,
}

impl Scratch {
    fn new(lay: &Layout) -> Self {
        let nb = lay.nb;
        let nm = lay.modulated.len() * nb;
        Scratch {
            lh: vec![0.0; lay.nn()],
            lg: vec![0.0; lay.nn()],
            g: vec![0.0; nb],
            dk: vec![0.0; nm],
            dtm: vec![0.0; nm],
            dbeta: vec![0.0; nm],
            lane_sums: vec![0.0; nb],
            wsum: vec![0.0; lay.ne * nb],

            blk: vec![0.0; BLOCK * nb],
            gx: vec![0.0; lay.nn()],
            gsum: vec![0.0; lay.gated_params * nb],
        }
    }
}
