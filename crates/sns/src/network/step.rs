//! The step of a batch: the one kernel, which puts the row classes of
//! every part (in parallel when there are several), the modulated neurons
//! and the outputs together; compiled portable, for AVX2 and for AVX-512,
//! and chosen by [`Network::step_batch`] from what the CPU has.

use rayon::prelude::*;

use super::kernel::{class_rows, clip01, mod_chunk, output_factor, WideLoad, CHUNK, SMALL_CHUNK};
use super::layout::{class_of, Network, Part, Storage};
#[cfg(target_arch = "x86_64")]
use super::simd;
use super::state::{BatchState, State};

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
        // has `columns + 1` values (asserted by `step_batch`) and `h` has
        // the part's `end - first` neurons (`rows`); `build_groups` checked
        // every group column `<= columns` and every group's neurons
        // (counted from `first`) and entries in range; `validate_layout`
        // checked every column `< columns` (also in `col16`) and every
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
                x86::part_rows512::<W>(net, part, wv, u, h, nb)
            } else {
                x86::part_rows::<NB, W>(net, part, wv, u, h, nb)
            }
        }
        return;
    }
    all_rows::<false, NB, W>(net, part, wv, u, h, nb)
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
    // Spiking step 0: thresholds, decayed conductance traces.
    if let Some(sp) = &net.spiking {
        sp.before(b);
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
    // Spikes and resets.
    if let Some(sp) = &net.spiking {
        sp.spikes(b);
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
    // The spiking synapses' conductance jumps.
    if let Some(sp) = &net.spiking {
        sp.channels_jump(b, b.t);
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

/// The same kernel compiled with AVX2 and FMA enabled (so the batch
/// chunks run in 256-bit registers and one state's rows take the AVX2
/// paths of `simd`), or with AVX-512F for batches. Same operations in the
/// same order as the portable code, so the results are bit-identical to it.
#[cfg(target_arch = "x86_64")]
mod x86 {
    use super::{BatchState, Network, Part, WideLoad};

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
}

impl Network {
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
                && b.u.len() == (self.columns() + 1) * nb
                && b.sp.len() == self.spiking.as_ref().map_or(n, |s| s.slots()) * nb
                && b.hist.len() == self.hist_neuron.len() * self.hist_depth * nb
                && b.pl.len() == self.plastic.as_ref().map_or(0, |p| p.slots()) * nb
                && b.scratch.w.len() == self.plastic.as_ref().map_or(0, |_| self.col.len())
                && b.gate.len() == self.gate_slots() * nb
                && b.scratch.h.len() == self.gated.as_ref().map_or(0, |_| n),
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
        if let Some(pl) = &self.plastic {
            return self.step_plastic(pl, b, x);
        }
        if let Some(gt) = &self.gated {
            return self.step_gated(gt, b, x);
        }
        // The same kernel; a batch of one gets its size as a constant, and
        // with AVX2 the whole kernel is compiled for it.
        #[cfg(target_arch = "x86_64")]
        if self.avx2 {
            // SAFETY: `avx2` is set only when the CPU reports AVX2 and FMA, `avx512`
            // only with `avx2` and AVX-512F (`compile`).
            unsafe {
                if nb == 1 {
                    x86::kernel::<1>(self, b, x)
                } else if self.avx512 {
                    x86::kernel512(self, b, x)
                } else {
                    x86::kernel::<0>(self, b, x)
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
