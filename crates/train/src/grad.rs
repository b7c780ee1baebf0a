//! The loss and its exact gradient: the engine's forward pass, then the
//! hand-written reverse-mode adjoint of Eqs 1-11 (DESIGN §6, "Gradients of
//! one step"), checkpointed.
//!
//! Loss: the sum of squared errors (y - target)^2 over every scored target
//! cell (an empty cell, NaN here, is not scored);
//! [`Gradient::mean`] divides by the number of cells (the mean squared
//! error). Memory: the forward pass keeps a clone of the batch state every
//! `K` steps and the outputs of the presynaptic modulators at every step;
//! the backward pass recomputes one segment of `K` steps at a time with the
//! engine and walks it backwards. `K` is `ceil(sqrt(T))`, shortened so that
//! a segment's tape stays near [`SEGMENT_BYTES`] (in cache), but never below
//! `T / 1000`; a batch whose whole tape fits in [`TAPE_BYTES`] keeps it and
//! recomputes nothing. For 4000 neurons, 10,000 steps and a batch of 1 that
//! is 1000 checkpoints of ~100 kB and a 10-step tape: 127 MB peak RSS for
//! `snsgrasp gradient` (bench/train_memory.py).
//!
//! Conventions at the kinks: the clip's derivative is 1 for 0 < h < 1 and
//! 0 elsewhere (h exactly at 0 or 1 gets 0); with beta = 0 and u = 0, `a`
//! holds and only `lambda_a` passes. `y_0` (from `init`) is constant.

use crate::data::Dataset;
use crate::engine::Engine;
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

/// Largest tape (h, y, a and x of every step of a batch, bytes) the
/// forward pass keeps whole; longer batches are checkpointed. Small on
/// purpose: a recomputed segment's tape stays in cache, and the second
/// forward pass costs less than reading a tape from memory (64 neurons x
/// 32 sequences x 1000 steps: 0.25 s per epoch whole, 0.14 s checkpointed).
pub const TAPE_BYTES: usize = 1 << 20;

/// Tape bytes a recomputed segment aims to stay within (cache-sized).
pub const SEGMENT_BYTES: usize = 512 << 10;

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
/// either way: a recomputed segment is the forward pass again.
// Index loops over neurons and batch lanes read like the equations here.
#[allow(clippy::needless_range_loop)]
pub fn accumulate_tape(
    engine: &Engine,
    model: &Model,
    data: &Dataset,
    seqs: &[usize],
    g: &mut Gradient,
    need: Option<Need>,
    tape_bytes: usize,
) {
    let backward = need.is_some();
    let need = need.unwrap_or(Need::ALL);
    let (nb, n, nin, ns) = (
        seqs.len(),
        model.len(),
        model.input_names.len(),
        model.slots.len(),
    );
    if nb == 0 {
        return;
    }
    let nt = data.targets.len();
    let lens: Vec<usize> = seqs.iter().map(|&s| data.sequences[s].steps).collect();
    let steps = lens.iter().copied().max().unwrap_or(0);
    let nn = n * nb;
    // One segment (the whole tape kept by the forward pass, nothing
    // recomputed) when it fits in TAPE_BYTES, else ~sqrt(T) segments.
    let full = backward && (steps + 1) * (3 * nn + nb * nin) * 8 <= tape_bytes;
    // Checkpointed: segments of ~sqrt(T) steps, shorter when that keeps a
    // segment's tape in cache (SEGMENT_BYTES), with at most ~sqrt(T) + 1000
    // checkpoints.
    let step_bytes = (3 * nn + nb * nin) * 8;
    let seg = if full {
        steps.max(1)
    } else {
        let sqrt = ((steps as f64).sqrt().ceil() as usize).max(1);
        sqrt.min(SEGMENT_BYTES / step_bytes)
            .max(steps.div_ceil(1000))
            .max(1)
    };
    let mut tape_h = vec![0.0; if backward { (seg + 1) * nn } else { 0 }];
    let mut tape_y = vec![0.0; tape_h.len()];
    let mut tape_a = vec![0.0; tape_h.len()];
    let mut tape_x = vec![0.0; if backward { (seg + 1) * nb * nin } else { 0 }];
    let fill_x = |t: usize, x: &mut [f64]| {
        for (kb, &s) in seqs.iter().enumerate() {
            let sq = &data.sequences[s];
            let row = &mut x[kb * nin..(kb + 1) * nin];
            if t <= sq.steps {
                row.copy_from_slice(&sq.x[(t - 1) * nin..t * nin]);
            } else {
                row.fill(0.0);
            }
        }
    };

    // Forward: checkpoints, modulator outputs, squared errors.
    let mut b = engine.batch(nb);
    let mut checkpoints = Vec::with_capacity(steps / seg + 1);
    let mut ymod = vec![0.0; if backward { (steps + 1) * ns * nb } else { 0 }];
    // dL/dy of each target at each step, [t][target][lane] (0 where unscored).
    let mut dy_loss = vec![0.0; if backward { (steps + 1) * nt * nb } else { 0 }];
    let mut x = vec![0.0; nb * nin];
    if full {
        engine.read(&b, &mut tape_h[..nn], &mut tape_y[..nn], &mut tape_a[..nn]);
    }
    for t in 1..=steps {
        if backward && !full && (t - 1) % seg == 0 {
            checkpoints.push(b.clone());
        }
        fill_x(t, &mut x);
        engine.step(&mut b, &x);
        if full {
            let r = t * nn..(t + 1) * nn;
            engine.read(
                &b,
                &mut tape_h[r.clone()],
                &mut tape_y[r.clone()],
                &mut tape_a[r],
            );
            tape_x[t * nb * nin..(t + 1) * nb * nin].copy_from_slice(&x);
        }
        let y = engine.y(&b);
        for (kb, &s) in seqs.iter().enumerate() {
            if t <= lens[kb] {
                let tg = &data.sequences[s].y[(t - 1) * nt..t * nt];
                for (c, &i) in data.targets.iter().enumerate() {
                    if !tg[c].is_nan() {
                        let e = y[i * nb + kb] - tg[c];
                        g.sse += e * e;
                        g.cells += 1;
                        if backward {
                            dy_loss[(t * nt + c) * nb + kb] = 2.0 * e;
                        }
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
    if !backward {
        return;
    }
    for (slot, &j) in model.slots.iter().enumerate() {
        ymod[slot * nb..][..nb].fill(model.y0[j]);
    }

    // Backward, one recomputed segment at a time.
    let target_col: Vec<Option<usize>> = {
        let mut v = vec![None; n];
        for (c, &i) in data.targets.iter().enumerate() {
            v[i] = Some(c);
        }
        v
    };
    let mut lam_ymod = vec![0.0; (steps + 1) * ns * nb];
    let (mut lh_next, mut ly_next, mut la_next) = (vec![0.0; nn], vec![0.0; nn], vec![0.0; nn]);
    let (mut lh_prev, mut ly_prev, mut la_prev) = (vec![0.0; nn], vec![0.0; nn], vec![0.0; nn]);
    let mut s = Scratch::new(nb);
    let dt = model.dt;
    let modulated: Vec<usize> = (0..n).filter(|&i| model.has_mod(i)).collect();
    let segments = if full { 1 } else { checkpoints.len() };
    for c in (0..segments).rev() {
        let t0 = c * seg;
        let t1 = (t0 + seg).min(steps);
        if !full {
            // Recompute the segment from its checkpoint.
            let mut bb = checkpoints[c].clone();
            engine.read(&bb, &mut tape_h[..nn], &mut tape_y[..nn], &mut tape_a[..nn]);
            for t in t0 + 1..=t1 {
                let r = t - t0;
                fill_x(t, &mut tape_x[r * nb * nin..(r + 1) * nb * nin]);
                engine.step(&mut bb, &tape_x[r * nb * nin..(r + 1) * nb * nin]);
                // `a` moves only in neurons with a modulatory row.
                let (h, y, a) = engine.views(&bb);
                tape_h[r * nn..(r + 1) * nn].copy_from_slice(h);
                tape_y[r * nn..(r + 1) * nn].copy_from_slice(y);
                for &i in &modulated {
                    let k = i * nb..(i + 1) * nb;
                    tape_a[r * nn + k.start..r * nn + k.end].copy_from_slice(&a[k]);
                }
            }
        }
        for t in (t0 + 1..=t1).rev() {
            let r = t - t0;
            let (hc, ac) = (&tape_h[r * nn..(r + 1) * nn], &tape_a[r * nn..(r + 1) * nn]);
            let (hp, yp, ap) = (
                &tape_h[(r - 1) * nn..r * nn],
                &tape_y[(r - 1) * nn..r * nn],
                &tape_a[(r - 1) * nn..r * nn],
            );
            let xt = &tape_x[r * nb * nin..(r + 1) * nb * nin];
            ly_prev.fill(0.0);
            for i in 0..n {
                let idx = i * nb;
                // dL/dy_t: from step t+1's synapses, later modulation, the loss.
                s.ly.copy_from_slice(&ly_next[idx..idx + nb]);
                if let Some(slot) = model.slot_of[i] {
                    let l = &lam_ymod[(t * ns + slot) * nb..][..nb];
                    for kb in 0..nb {
                        s.ly[kb] += l[kb];
                    }
                }
                if let Some(col) = target_col[i] {
                    let d = &dy_loss[(t * nt + col) * nb..][..nb];
                    for (l, &d) in s.ly.iter_mut().zip(d) {
                        *l += d;
                    }
                }
                // Eqs 1, 6: y = f(a) clip(h).
                if model.has_mod(i) {
                    for kb in 0..nb {
                        let hv = hc[idx + kb];
                        s.lh[kb] = lh_next[idx + kb];
                        s.m[kb] = if hv > 0.0 && hv < 1.0 { 1.0 } else { 0.0 };
                        s.clip[kb] = hv.clamp(0.0, 1.0);
                    }
                    let (kk, divide) = (model.k[i], model.alpha[i] < 0.0);
                    let (tau_m, beta) = (model.tau_m[i], model.beta[i]);
                    let d = model.delay[i];
                    let (mut dk, mut dtm, mut dbeta) = (0.0, 0.0, 0.0);
                    for kb in 0..nb {
                        let av = ac[idx + kb];
                        let base = 1.0 + kk * av;
                        // f = base^alpha and df/dbase.
                        let (f, df) = if divide {
                            (1.0 / base, -1.0 / (base * base))
                        } else {
                            (base, 1.0)
                        };
                        let ly = s.ly[kb];
                        s.lh[kb] += ly * f * s.m[kb];
                        let mut la = la_next[idx + kb] + ly * s.clip[kb] * df * kk;
                        dk += ly * s.clip[kb] * df * av;
                        // Eq 11 with u = Wm y_{t-d} (y_s = y_0 for s <= 0).
                        let mut u = 0.0;
                        for e in model.mod_ptr[i]..model.mod_ptr[i + 1] {
                            let j = model.mod_from[e];
                            let yd = if t > d {
                                let slot = model.slot_of[j].expect("a modulator has a slot");
                                ymod[((t - d) * ns + slot) * nb + kb]
                            } else {
                                model.y0[j]
                            };
                            u += model.mod_w[e] * yd;
                        }
                        let cc = beta + (1.0 - beta) * u;
                        if cc == 0.0 {
                            la_prev[idx + kb] = la; // a holds
                            continue;
                        }
                        let big_e = tau_m + dt * cc;
                        let lu = la * dt * (1.0 - (1.0 - beta) * av) / big_e;
                        dtm += la * (ap[idx + kb] - av) / big_e;
                        dbeta -= la * av * dt * (1.0 - u) / big_e;
                        la = la * tau_m / big_e;
                        la_prev[idx + kb] = la;
                        if t > d {
                            for e in model.mod_ptr[i]..model.mod_ptr[i + 1] {
                                let slot = model.slot_of[model.mod_from[e]].expect("slot");
                                lam_ymod[((t - d) * ns + slot) * nb + kb] += model.mod_w[e] * lu;
                            }
                        }
                    }
                    g.k[i] += dk;
                    g.tau_m[i] += dtm;
                    g.beta[i] += dbeta;
                } else {
                    let (hci, lhn) = (&hc[idx..idx + nb], &lh_next[idx..idx + nb]);
                    for kb in 0..nb {
                        let hv = hci[kb];
                        let pass = if hv > 0.0 && hv < 1.0 { s.ly[kb] } else { 0.0 };
                        s.lh[kb] = lhn[kb] + pass;
                    }
                }
                // Eqs 2-5: h_t = (tau h_{t-1} + dt num) / (tau + dt g).
                let (start, end) = (model.syn_ptr[i], model.syn_ptr[i + 1]);
                let tau = model.tau[i];
                if model.syn_v[start..end].iter().any(|&v| v != 0.0) {
                    s.g.fill(1.0);
                    for e in start..end {
                        let v = model.syn_v[e];
                        if v != 0.0 {
                            let yj = &yp[model.syn_from[e] * nb..][..nb];
                            for (g, &y) in s.g.iter_mut().zip(yj) {
                                *g += v * y;
                            }
                        }
                    }
                    for (inv, &g) in s.inv.iter_mut().zip(&s.g) {
                        *inv = 1.0 / (tau + dt * g);
                    }
                } else {
                    s.inv.fill(1.0 / (tau + dt));
                }
                // lh / (tau + dt g), then the adjoints of num, g and h_{t-1}.
                let hci = &hc[idx..idx + nb];
                for kb in 0..nb {
                    let lh = s.lh[kb] * s.inv[kb];
                    s.lh[kb] = lh;
                    s.lnum[kb] = lh * dt;
                    s.lg[kb] = -lh * dt * hci[kb];
                }
                for (p, &lh) in lh_prev[idx..idx + nb].iter_mut().zip(&s.lh) {
                    *p = lh * tau;
                }
                if need.tau {
                    let hpi = &hp[idx..idx + nb];
                    for ((m, &a), &b) in s.m.iter_mut().zip(hpi).zip(hci) {
                        *m = a - b;
                    }
                    g.tau[i] += dot(&s.lh, &s.m);
                }
                if need.bias {
                    g.bias[i] += sum(&s.lnum);
                }
                for e in start..end {
                    let j = model.syn_from[e];
                    let (w, v) = (model.syn_w[e], model.syn_v[e]);
                    let yj = &yp[j * nb..][..nb];
                    if need.w {
                        g.w[e] += dot(&s.lnum, yj);
                    }
                    if need.v {
                        g.v[e] += dot(&s.lg, yj);
                    }
                    let lyj = &mut ly_prev[j * nb..][..nb];
                    if v != 0.0 {
                        for ((l, &a), &b) in lyj.iter_mut().zip(&s.lnum).zip(&s.lg) {
                            *l += w * a + v * b;
                        }
                    } else {
                        for (l, &a) in lyj.iter_mut().zip(&s.lnum) {
                            *l += w * a;
                        }
                    }
                }
                if need.gain {
                    for e in model.in_ptr[i]..model.in_ptr[i + 1] {
                        let m = model.in_idx[e];
                        let mut dg = 0.0;
                        for kb in 0..nb {
                            dg += s.lnum[kb] * xt[kb * nin + m];
                        }
                        g.gain[e] += dg;
                    }
                }
            }
            std::mem::swap(&mut lh_next, &mut lh_prev);
            std::mem::swap(&mut ly_next, &mut ly_prev);
            std::mem::swap(&mut la_next, &mut la_prev);
        }
    }
}

/// sum a_k b_k in four interleaved partial sums (lane k to sum k % 4,
/// combined as `(s0 + s1) + (s2 + s3)`, then the tail in order).
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    let mut acc = [0.0; 4];
    for (x, y) in ca.zip(cb) {
        for ((s, &p), &q) in acc.iter_mut().zip(x).zip(y) {
            *s += p * q;
        }
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for (x, y) in ra.iter().zip(rb) {
        s += x * y;
    }
    s
}

/// sum a_k in four interleaved partial sums, as [`dot`].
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
    ly: Vec<f64>,
    lh: Vec<f64>,
    m: Vec<f64>,
    clip: Vec<f64>,
    g: Vec<f64>,
    inv: Vec<f64>,
    lnum: Vec<f64>,
    lg: Vec<f64>,
}

impl Scratch {
    fn new(nb: usize) -> Self {
        let z = || vec![0.0; nb];
        Scratch {
            ly: z(),
            lh: z(),
            m: z(),
            clip: z(),
            g: z(),
            inv: z(),
            lnum: z(),
            lg: z(),
        }
    }
}
