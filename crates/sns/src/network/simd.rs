//! The AVX2 paths of one state's step: groups of four short rows of a
//! class, one row per vector lane, and the long rows' sums with gathers.
//! Same operations in the same order as the portable code ([`kernel`](super::kernel)),
//! so the results are bit-identical to it. `step` calls them from the
//! kernel it compiles for AVX2.

use std::arch::x86_64::*;

use super::kernel::{combine, eq5, WideLoad};
use super::layout::{Group, Network, Row};

/// Eqs 2-5 for groups of four short rows of one class, one state: each
/// row in a lane, its sum in entry order from its bias (as
/// [`row_sums`](super::kernel::row_sums)), then the class's update ([`eq5`]) in
/// the same operations, lane by lane.
///
/// # Safety
/// The CPU must support AVX2 and FMA; `u.len() > ` every group column,
/// `h.len() >` every group neuron, and every group's entries lie within
/// `net.group_*` (all checked by `build_groups` and `step_batch`).
#[target_feature(enable = "avx2,fma")]
#[inline] // into the kernel of one state, which is in another module (codegen unit)
pub(super) unsafe fn groups<const V: bool, const INSTANT: bool>(
    groups: &[Group],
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
            // `kernel::flush`: |h| < f64::MIN_POSITIVE to +0.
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
/// the class's update ([`eq5`]).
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
        *hi = eq5::<V, INSTANT>(*hi, r.bias + sw, sv, r, net.dt);
    }
}

/// A column index type of the layout: u32, or u16 when every column fits.
trait Column: Copy {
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
/// ([`combine`]), as two registers of four lanes filled by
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
/// the combined sums (as the portable [`row_sums`](super::kernel::row_sums)).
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
    (combine(lw), combine(lv))
}
