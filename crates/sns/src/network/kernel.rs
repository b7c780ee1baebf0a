//! The portable arithmetic of the step: the sums of one row (in entry
//! order, or in eight partial sums for a long row), Eqs 2-5 for every row
//! of a class across the states of a batch, Eqs 7-11 for one modulated
//! neuron, and the clipping and output factor of Eqs 1 and 6. `step`
//! drives these for a whole network; `simd` gives the same operations in
//! AVX2 registers.

use super::layout::{ModRow, Network, Row};

/// Partial sums of a long row.
pub(super) const PARTS: usize = 8;

/// `((s0 + s1) + (s2 + s3)) + ((s4 + s5) + (s6 + s7))`.
#[inline(always)]
pub(super) fn combine(s: &[f64; PARTS]) -> f64 {
    ((s[0] + s[1]) + (s[2] + s[3])) + ((s[4] + s[5]) + (s[6] + s[7]))
}

#[inline]
pub(super) fn clip01(h: f64) -> f64 {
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
pub(super) fn output_factor(k: f64, a: f64, divide: bool) -> f64 {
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
pub(super) fn eq5<const V: bool, const INSTANT: bool>(
    h: f64,
    num: f64,
    vy: f64,
    r: &Row,
    dt: f64,
) -> f64 {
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
pub(super) fn flush(x: f64) -> f64 {
    if x.abs() < f64::MIN_POSITIVE {
        0.0
    } else {
        x
    }
}

/// Row sums `(b + sum w u, sum v u)` for states `k0..k0 + C` of a batch of
/// `nb`, `u` neuron-major over the columns, `w` and `v` read as f64 from
/// `W` (f64 or f32, see [`Storage`](super::Storage)). Short rows sum in entry order from
/// `b`; long rows (`LONG`) in eight partial sums from 0 (entry e to sum
/// e % 8), `b + combine(s)`, the same order for every `C`.
#[inline(always)]
pub(super) fn row_sums<const NB: usize, const C: usize, const V: bool, const LONG: bool, W>(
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
pub(super) const CHUNK: usize = 16;
/// States per chunk of what is left of a batch after its chunks of
/// [`CHUNK`] (one AVX-512 register); the last `nb % 8` states go one by one.
pub(super) const SMALL_CHUNK: usize = 8;

/// Eqs 2-5 for every row of one class, every state of the batch; `w` and
/// `v` are the entries' values as stored (see [`Storage`](super::Storage)).
#[inline(always)]
pub(super) fn class_rows<const NB: usize, const V: bool, const INSTANT: bool, const LONG: bool, W>(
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

/// Eqs 7-11 for one modulated neuron, states `k0..k0 + C`.
#[inline(always)]
pub(super) fn mod_chunk<const NB: usize, const C: usize>(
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

/// A stored entry value: f64, or f32 read as f64 (see [`Storage`](super::Storage)).
pub(super) trait WideLoad: Copy + Into<f64> {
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
