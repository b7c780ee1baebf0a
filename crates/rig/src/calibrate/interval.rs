//! The 95 % interval of each fitted value: a bootstrap over runs of the
//! fit linearised at the optimum.
//!
//! Why runs, and why linearised: the residuals of one run are strongly
//! correlated in time (a lag mis-fitted shows in hundreds of consecutive
//! ticks), so the textbook Gauss-Newton covariance s^2 (J^T J)^-1, which
//! counts every tick as an independent sample, would give intervals far
//! too narrow. The runs are the independent repetitions, so the bootstrap
//! resamples runs. Refitting each resample with CMA-ES would cost the
//! whole search again per resample; linearised, one Gauss-Newton step
//! from the optimum per resample, it costs one central-difference
//! Jacobian per run at the optimum (2 x parameters replays of every run)
//! and is exact for a model linear in its parameters near the optimum.
//! The Huber loss enters as the weights of iteratively reweighted least
//! squares. An interval is never narrower than the difference step (the
//! objective is probed no finer), and it always holds the plateau of the
//! objective along the parameter around the optimum (the values that fit
//! exactly as well, [`plateau`]): a parameter seen only through discrete
//! events, such as the jaw friction through whether a grip holds, is
//! bracketed by them rather than measured, and has no curvature there. With a single run
//! there is nothing to resample: the interval is then the Gauss-Newton
//! one, with the caveat above.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Serialize;

use super::problem::Problem;
use super::replay::huber_weight;
use crate::error::RigError;

/// Bootstrap resamples.
pub const RESAMPLES: usize = 2000;
/// The central-difference step: this fraction of the value, at least
/// 1e-3 of the parameter's range.
pub const STEP_FRACTION: f64 = 0.02;

/// One parameter's interval.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Interval {
    pub lo: f64,
    pub hi: f64,
    /// False when no run's residual changes with the parameter.
    pub identified: bool,
}

/// The intervals and how they were made.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Intervals {
    pub per_parameter: Vec<Interval>,
    pub method: String,
    /// Replays of a run spent on the Jacobians.
    pub replays: usize,
}

/// Per run: the weighted normal matrix J^T W J and gradient J^T W r.
struct RunCurvature {
    a: Vec<Vec<f64>>,
    g: Vec<f64>,
    /// Weighted sum of squares and count, for the single-run interval.
    ssr: f64,
    n: usize,
}

/// The central-difference steps at `x` (each inside the bounds).
fn steps(p: &Problem, x: &[f64]) -> Vec<(f64, f64)> {
    p.fit
        .iter()
        .zip(x)
        .map(|(f, &v)| {
            let h = (STEP_FRACTION * v.abs()).max(1e-3 * (f.upper - f.lower));
            ((v - h).max(f.lower), (v + h).min(f.upper))
        })
        .collect()
}

fn curvature(
    p: &Problem,
    i: usize,
    x: &[f64],
    st: &[(f64, f64)],
) -> Result<RunCurvature, RigError> {
    let r0 = p.run_residuals(i, x)?;
    let np = x.len();
    let mut cols = Vec::with_capacity(np);
    for (j, &(lo, hi)) in st.iter().enumerate() {
        let mut a = x.to_vec();
        let mut b = x.to_vec();
        a[j] = lo;
        b[j] = hi;
        let (ra, rb) = (p.run_residuals(i, &a)?, p.run_residuals(i, &b)?);
        let col: Vec<f64> = ra
            .iter()
            .zip(&rb)
            .map(|(u, v)| match (u, v) {
                (Some(u), Some(v)) => (v - u) / (hi - lo),
                _ => 0.0,
            })
            .collect();
        cols.push(col);
    }
    let mut c = RunCurvature {
        a: vec![vec![0.0; np]; np],
        g: vec![0.0; np],
        ssr: 0.0,
        n: 0,
    };
    for (k, r) in r0.iter().enumerate() {
        let Some(r) = r else { continue };
        let w = huber_weight(*r);
        c.ssr += w * r * r;
        c.n += 1;
        for j in 0..np {
            c.g[j] += w * cols[j][k] * r;
            for l in 0..np {
                c.a[j][l] += w * cols[j][k] * cols[l][k];
            }
        }
    }
    Ok(c)
}

/// The 95 % interval of every fitted value at the optimum `x`.
pub fn ci95(p: &Problem, x: &[f64]) -> Result<Intervals, RigError> {
    let st = steps(p, x);
    let curv: Vec<RunCurvature> = (0..p.runs.len())
        .into_par_iter()
        .map(|i| curvature(p, i, x, &st))
        .collect::<Result<_, _>>()?;
    let np = x.len();
    let total = sum_a(curv.iter());
    let (mut lo, mut hi, method) = if curv.len() >= 2 {
        let (lo, hi) = bootstrap(&curv, x, p.spec.seed);
        (
            lo,
            hi,
            format!(
                "bootstrap over runs ({RESAMPLES} resamples) of the fit linearised at the optimum \
             (one Gauss-Newton step per resample, Huber weights, central differences of \
             {STEP_FRACTION} x the value); percentile interval"
            ),
        )
    } else {
        let c = &curv[0];
        let s2 = c.ssr / (c.n.saturating_sub(np).max(1)) as f64;
        let inv: Vec<Vec<f64>> = (0..np)
            .map(|j| solve(&total, &unit(np, j)).unwrap_or_else(|| vec![f64::INFINITY; np]))
            .collect();
        let half: Vec<f64> = (0..np)
            .map(|j| 1.96 * (s2 * inv[j][j]).max(0.0).sqrt())
            .collect();
        (
            (0..np).map(|j| x[j] - half[j]).collect(),
            (0..np).map(|j| x[j] + half[j]).collect(),
            "Gauss-Newton s^2 (J^T W J)^-1 of a single run (its ticks counted as independent: \
             too narrow where they are not; log more runs for the bootstrap)"
                .to_string(),
        )
    };
    let best = p.objective(x);
    let mut out = Vec::with_capacity(np);
    for j in 0..np {
        let f = &p.fit[j];
        let (flat_lo, flat_hi) = plateau(p, x, j, best, st[j].1 - x[j]);
        let identified = total[j][j] > 0.0 || flat_lo > f.lower || flat_hi < f.upper;
        lo[j] = lo[j].min(st[j].0).min(flat_lo).max(f.lower);
        hi[j] = hi[j].max(st[j].1).max(flat_hi).min(f.upper);
        if !(lo[j].is_finite() && hi[j].is_finite()) {
            (lo[j], hi[j]) = (f.lower, f.upper);
        }
        out.push(Interval {
            lo: lo[j],
            hi: hi[j],
            identified,
        });
    }
    Ok(Intervals {
        per_parameter: out,
        method,
        replays: p.runs.len() * (2 * np + 1),
    })
}

/// Bisections of a plateau's edge.
const EDGE_BISECTIONS: usize = 6;

/// Where the objective along parameter `j` (the others at `x`) first
/// rises above its optimum `best` on either side: the values that fit the
/// runs exactly as well. A parameter the runs inform only through discrete
/// events (whether a grip holds the object: the jaw friction) has such a
/// plateau, the values between the events' thresholds, and no curvature
/// inside it. Steps of `h`, doubling, then bisection of the edge; the
/// outer point of the edge is returned (the conservative side).
fn plateau(p: &Problem, x: &[f64], j: usize, best: f64, h: f64) -> (f64, f64) {
    let f = &p.fit[j];
    let worse = |v: f64| {
        let mut y = x.to_vec();
        y[j] = v;
        let o = p.objective(&y);
        let tie = best + 1e-9 * best.abs() + 1e-15;
        // NaN (a candidate the scene refuses) is worse too.
        !matches!(
            o.partial_cmp(&tie),
            Some(std::cmp::Ordering::Less | std::cmp::Ordering::Equal)
        )
    };
    let edge = |dir: f64, bound: f64| {
        let (mut inside, mut step) = (x[j], h.max(1e-12));
        loop {
            let v = x[j] + dir * step;
            let v = if dir < 0.0 {
                v.max(bound)
            } else {
                v.min(bound)
            };
            if worse(v) && inside == x[j] {
                // Curvature at the first step: the difference step bounds it.
                return v;
            }
            if worse(v) {
                let mut out = v;
                for _ in 0..EDGE_BISECTIONS {
                    let mid = 0.5 * (inside + out);
                    if worse(mid) {
                        out = mid;
                    } else {
                        inside = mid;
                    }
                }
                return out;
            }
            if v == bound {
                return bound;
            }
            inside = v;
            step *= 2.0;
        }
    };
    (edge(-1.0, f.lower), edge(1.0, f.upper))
}

fn sum_a<'a>(cs: impl Iterator<Item = &'a RunCurvature>) -> Vec<Vec<f64>> {
    let mut a: Vec<Vec<f64>> = Vec::new();
    for c in cs {
        if a.is_empty() {
            a = vec![vec![0.0; c.g.len()]; c.g.len()];
        }
        for (ar, cr) in a.iter_mut().zip(&c.a) {
            for (x, y) in ar.iter_mut().zip(cr) {
                *x += y;
            }
        }
    }
    a
}

fn unit(n: usize, j: usize) -> Vec<f64> {
    (0..n).map(|i| f64::from(u8::from(i == j))).collect()
}

/// Percentile bounds of x + delta over resamples of runs, delta the
/// Gauss-Newton step of the resample.
fn bootstrap(curv: &[RunCurvature], x: &[f64], seed: u64) -> (Vec<f64>, Vec<f64>) {
    let np = x.len();
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0xb007_57ab);
    let mut draws: Vec<Vec<f64>> = vec![Vec::with_capacity(RESAMPLES); np];
    for _ in 0..RESAMPLES {
        let pick: Vec<&RunCurvature> = (0..curv.len())
            .map(|_| &curv[(rng.next_u64() % curv.len() as u64) as usize])
            .collect();
        let a = sum_a(pick.iter().copied());
        let mut g = vec![0.0; np];
        for c in &pick {
            for (s, v) in g.iter_mut().zip(&c.g) {
                *s -= v;
            }
        }
        let d = solve(&a, &g).unwrap_or_else(|| vec![0.0; np]);
        for j in 0..np {
            draws[j].push(x[j] + d[j]);
        }
    }
    let q = |v: &mut Vec<f64>, p: f64| {
        v.sort_by(f64::total_cmp);
        v[((p * (v.len() - 1) as f64).round() as usize).min(v.len() - 1)]
    };
    let lo = draws.iter_mut().map(|v| q(v, 0.025)).collect();
    let hi = draws.iter_mut().map(|v| q(v, 0.975)).collect();
    (lo, hi)
}

/// Solves A d = b (Gaussian elimination with partial pivoting; a tiny
/// ridge keeps an uninformed direction at 0); `None` if singular.
pub fn solve(a: &[Vec<f64>], b: &[f64]) -> Option<Vec<f64>> {
    let n = b.len();
    let scale = (0..n)
        .map(|i| a[i][i].abs())
        .fold(0.0, f64::max)
        .max(1e-300);
    let mut m: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            let mut row = a[i].clone();
            row[i] += 1e-12 * scale;
            row.push(b[i]);
            row
        })
        .collect();
    for c in 0..n {
        let p = (c..n).max_by(|&i, &j| m[i][c].abs().total_cmp(&m[j][c].abs()))?;
        if m[p][c].abs() < 1e-300 {
            return None;
        }
        m.swap(c, p);
        for r in 0..n {
            if r != c {
                let f = m[r][c] / m[c][c];
                let pivot = m[c].clone();
                for (a, b) in m[r].iter_mut().zip(&pivot).skip(c) {
                    *a -= f * b;
                }
            }
        }
    }
    Some((0..n).map(|i| m[i][n] / m[i][i]).collect())
}
