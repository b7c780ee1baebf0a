//! Derivative-free search: CMA-ES (the covariance matrix adaptation
//! evolution strategy, Hansen's standard `(mu/mu_w, lambda)` form) over a box
//! of bounded parameters, for objectives that have no gradient here: a
//! scene calibrated by replaying rig logs, a controller tuned by closed-loop
//! trials. `docs/training.md` ("Derivative-free search") states the
//! algorithm, its constants and how bounds are kept.
//!
//! The search works in coordinates normalised to `[0, 1]` per parameter, so
//! one step size serves parameters of any unit; a sample outside the box is
//! mirrored back into it, and that mirrored point is both what is evaluated
//! and what the update learns from. It is deterministic: the candidates of
//! every generation are a pure function of the seed and of the fitness
//! values told so far, so a journaled run resumes by telling the journaled
//! values again.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::error::TrainError;

/// A CMA-ES minimiser over a box. Call [`CmaEs::ask`] for a generation's
/// candidates, evaluate them, give their fitness to [`CmaEs::tell`].
#[derive(Debug, Clone)]
pub struct CmaEs {
    lower: Vec<f64>,
    upper: Vec<f64>,
    constants: Constants,
    rng: ChaCha8Rng,
    /// Mean of the search distribution (normalised coordinates).
    mean: Vec<f64>,
    /// Overall step size (normalised coordinates).
    sigma: f64,
    /// Covariance matrix, row-major `n x n`.
    cov: Vec<f64>,
    /// Eigenvectors of `cov` (columns of a row-major `n x n`).
    basis: Vec<f64>,
    /// Square roots of the eigenvalues of `cov`.
    scales: Vec<f64>,
    path_sigma: Vec<f64>,
    path_cov: Vec<f64>,
    generation: usize,
    /// The candidates asked for and not yet told (normalised coordinates).
    pending: Option<Vec<Vec<f64>>>,
    best: Option<(Vec<f64>, f64)>,
}

/// The strategy's constants for dimension `n` and population `lambda`
/// (Hansen, "The CMA Evolution Strategy: A Tutorial", 2016, Table 1).
#[derive(Debug, Clone)]
struct Constants {
    lambda: usize,
    weights: Vec<f64>,
    mu_eff: f64,
    c_sigma: f64,
    d_sigma: f64,
    c_c: f64,
    c_1: f64,
    c_mu: f64,
    chi_n: f64,
}

impl Constants {
    fn new(n: usize, lambda: usize) -> Constants {
        let nf = n as f64;
        let mu = lambda / 2;
        let raw: Vec<f64> = (1..=mu)
            .map(|i| (mu as f64 + 0.5).ln() - (i as f64).ln())
            .collect();
        let total: f64 = raw.iter().sum();
        let weights: Vec<f64> = raw.iter().map(|w| w / total).collect();
        let mu_eff = 1.0 / weights.iter().map(|w| w * w).sum::<f64>();
        let c_sigma = (mu_eff + 2.0) / (nf + mu_eff + 5.0);
        let d_sigma = 1.0 + 2.0 * (((mu_eff - 1.0) / (nf + 1.0)).sqrt() - 1.0).max(0.0) + c_sigma;
        let c_c = (4.0 + mu_eff / nf) / (nf + 4.0 + 2.0 * mu_eff / nf);
        let c_1 = 2.0 / ((nf + 1.3).powi(2) + mu_eff);
        let c_mu =
            (1.0 - c_1).min(2.0 * (mu_eff - 2.0 + 1.0 / mu_eff) / ((nf + 2.0).powi(2) + mu_eff));
        let chi_n = nf.sqrt() * (1.0 - 1.0 / (4.0 * nf) + 1.0 / (21.0 * nf * nf));
        Constants {
            lambda,
            weights,
            mu_eff,
            c_sigma,
            d_sigma,
            c_c,
            c_1,
            c_mu,
            chi_n,
        }
    }
}

fn bad(name: &'static str, value: f64, rule: &'static str) -> TrainError {
    TrainError::BadHyper { name, value, rule }
}

/// The default population of dimension `n`: `4 + floor(3 ln n)`.
pub fn default_popsize(n: usize) -> usize {
    4 + (3.0 * (n.max(1) as f64).ln()).floor() as usize
}

impl CmaEs {
    /// A search started at `x0` inside `[lower, upper]` (each in the
    /// parameter's own unit), with step size `sigma0` as a fraction of each
    /// range, `popsize` candidates per generation (default
    /// [`default_popsize`], at least 2) and a seed.
    pub fn new(
        x0: &[f64],
        lower: &[f64],
        upper: &[f64],
        sigma0: f64,
        popsize: Option<usize>,
        seed: u64,
    ) -> Result<CmaEs, TrainError> {
        let n = x0.len();
        if n == 0 {
            return Err(bad("search dimension", 0.0, "at least one parameter"));
        }
        if lower.len() != n || upper.len() != n {
            return Err(bad(
                "search bounds",
                lower.len().min(upper.len()) as f64,
                "one lower and one upper bound per parameter",
            ));
        }
        for i in 0..n {
            if !(lower[i].is_finite() && upper[i].is_finite() && lower[i] < upper[i]) {
                return Err(bad(
                    "search lower bound",
                    lower[i],
                    "finite and below the upper bound",
                ));
            }
            if !(x0[i] >= lower[i] && x0[i] <= upper[i]) {
                return Err(bad("search start", x0[i], "inside its bounds"));
            }
        }
        if !(sigma0.is_finite() && sigma0 > 0.0 && sigma0 <= 1.0) {
            return Err(bad("sigma0", sigma0, "a fraction of the range in (0, 1]"));
        }
        let lambda = popsize.unwrap_or_else(|| default_popsize(n));
        if lambda < 2 {
            return Err(bad("popsize", lambda as f64, "at least 2"));
        }
        let mut identity = vec![0.0; n * n];
        for i in 0..n {
            identity[i * n + i] = 1.0;
        }
        Ok(CmaEs {
            lower: lower.to_vec(),
            upper: upper.to_vec(),
            constants: Constants::new(n, lambda),
            rng: ChaCha8Rng::seed_from_u64(seed),
            mean: (0..n)
                .map(|i| (x0[i] - lower[i]) / (upper[i] - lower[i]))
                .collect(),
            sigma: sigma0,
            cov: identity.clone(),
            basis: identity,
            scales: vec![1.0; n],
            path_sigma: vec![0.0; n],
            path_cov: vec![0.0; n],
            generation: 0,
            pending: None,
            best: None,
        })
    }

    /// Number of parameters.
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// Candidates per generation.
    pub fn popsize(&self) -> usize {
        self.constants.lambda
    }

    /// Generations told so far.
    pub fn generation(&self) -> usize {
        self.generation
    }

    /// The distribution's mean, in the parameters' units.
    pub fn mean(&self) -> Vec<f64> {
        self.to_units(&self.mean)
    }

    /// The overall step size as a fraction of the ranges.
    pub fn sigma(&self) -> f64 {
        self.sigma
    }

    /// The best candidate told so far and its fitness (the earlier one on a tie).
    pub fn best(&self) -> Option<(Vec<f64>, f64)> {
        self.best.clone()
    }

    fn to_units(&self, y: &[f64]) -> Vec<f64> {
        y.iter()
            .enumerate()
            .map(|(i, v)| self.lower[i] + v * (self.upper[i] - self.lower[i]))
            .collect()
    }

    /// The candidates of the current generation, inside the bounds, in the
    /// parameters' units. Asking again before [`CmaEs::tell`] gives the same
    /// candidates.
    pub fn ask(&mut self) -> Vec<Vec<f64>> {
        if self.pending.is_none() {
            let n = self.dim();
            let mut generation = Vec::with_capacity(self.popsize());
            for _ in 0..self.popsize() {
                let z: Vec<f64> = (0..n)
                    .map(|_| StandardNormal.sample(&mut self.rng))
                    .collect();
                let y: Vec<f64> = (0..n)
                    .map(|r| {
                        let step: f64 = (0..n)
                            .map(|c| self.basis[r * n + c] * self.scales[c] * z[c])
                            .sum();
                        mirror(self.mean[r] + self.sigma * step)
                    })
                    .collect();
                generation.push(y);
            }
            self.pending = Some(generation);
        }
        let pending = self.pending.as_ref().map_or(&[][..], |p| p.as_slice());
        pending.iter().map(|y| self.to_units(y)).collect()
    }

    /// Gives the fitness of each candidate of [`CmaEs::ask`], in its order
    /// (lower is better; NaN counts as worst), and updates the distribution.
    pub fn tell(&mut self, fitness: &[f64]) -> Result<(), TrainError> {
        let Some(candidates) = self.pending.take() else {
            return Err(bad(
                "tell",
                fitness.len() as f64,
                "ask for a generation first",
            ));
        };
        if fitness.len() != candidates.len() {
            let told = fitness.len() as f64;
            self.pending = Some(candidates);
            return Err(bad(
                "fitness values",
                told,
                "one per candidate of the generation",
            ));
        }
        let mut order: Vec<usize> = (0..fitness.len()).collect();
        let key = |i: usize| {
            if fitness[i].is_nan() {
                f64::INFINITY
            } else {
                fitness[i]
            }
        };
        order.sort_by(|&a, &b| key(a).total_cmp(&key(b)).then(a.cmp(&b)));
        let first = order[0];
        if self.best.as_ref().is_none_or(|(_, f)| key(first) < *f) {
            self.best = Some((self.to_units(&candidates[first]), key(first)));
        }
        self.update(&candidates, &order);
        self.generation += 1;
        Ok(())
    }

    /// One generation's update of mean, paths, covariance and step size.
    fn update(&mut self, candidates: &[Vec<f64>], order: &[usize]) {
        let n = self.dim();
        let k = &self.constants;
        let old = self.mean.clone();
        let steps: Vec<Vec<f64>> = order
            .iter()
            .take(k.weights.len())
            .map(|&i| {
                (0..n)
                    .map(|d| (candidates[i][d] - old[d]) / self.sigma)
                    .collect()
            })
            .collect();
        let y_w: Vec<f64> = (0..n)
            .map(|d| k.weights.iter().zip(&steps).map(|(w, y)| w * y[d]).sum())
            .collect();
        for d in 0..n {
            self.mean[d] = old[d] + self.sigma * y_w[d];
        }
        let whitened = self.inv_sqrt_times(&y_w);
        let a = (k.c_sigma * (2.0 - k.c_sigma) * k.mu_eff).sqrt();
        for (p, w) in self.path_sigma.iter_mut().zip(&whitened) {
            *p = (1.0 - k.c_sigma) * *p + a * w;
        }
        let ps_norm = norm(&self.path_sigma);
        let decay = 1.0 - (1.0 - k.c_sigma).powi(2 * (self.generation as i32 + 1));
        let h_sigma = ps_norm / decay.sqrt() < (1.4 + 2.0 / (n as f64 + 1.0)) * k.chi_n;
        let hs = if h_sigma { 1.0 } else { 0.0 };
        let b = (k.c_c * (2.0 - k.c_c) * k.mu_eff).sqrt();
        for (p, y) in self.path_cov.iter_mut().zip(&y_w) {
            *p = (1.0 - k.c_c) * *p + hs * b * y;
        }
        let keep = 1.0 - k.c_1 - k.c_mu + (1.0 - hs) * k.c_1 * k.c_c * (2.0 - k.c_c);
        for r in 0..n {
            for c in 0..n {
                let rank_mu: f64 = k
                    .weights
                    .iter()
                    .zip(&steps)
                    .map(|(w, y)| w * y[r] * y[c])
                    .sum();
                self.cov[r * n + c] = keep * self.cov[r * n + c]
                    + k.c_1 * self.path_cov[r] * self.path_cov[c]
                    + k.c_mu * rank_mu;
            }
        }
        self.sigma *= ((k.c_sigma / k.d_sigma) * (ps_norm / k.chi_n - 1.0)).exp();
        // The box has width 1: a larger step only mirrors samples around it.
        self.sigma = self.sigma.min(1.0);
        self.decompose();
    }

    /// `C^(-1/2) v` through the eigen decomposition.
    fn inv_sqrt_times(&self, v: &[f64]) -> Vec<f64> {
        let n = self.dim();
        let projected: Vec<f64> = (0..n)
            .map(|c| (0..n).map(|r| self.basis[r * n + c] * v[r]).sum::<f64>() / self.scales[c])
            .collect();
        (0..n)
            .map(|r| (0..n).map(|c| self.basis[r * n + c] * projected[c]).sum())
            .collect()
    }

    /// Refreshes `basis` and `scales` from `cov` (symmetrised first).
    fn decompose(&mut self) {
        let n = self.dim();
        for r in 0..n {
            for c in r + 1..n {
                let m = 0.5 * (self.cov[r * n + c] + self.cov[c * n + r]);
                self.cov[r * n + c] = m;
                self.cov[c * n + r] = m;
            }
        }
        let (values, vectors) = jacobi_eigen(&self.cov, n);
        self.basis = vectors;
        self.scales = values.iter().map(|v| v.max(1e-20).sqrt()).collect();
    }
}

/// Mirrors a normalised coordinate into `[0, 1]` (period 2).
fn mirror(y: f64) -> f64 {
    if !y.is_finite() {
        return 0.5;
    }
    let r = y.rem_euclid(2.0);
    if r > 1.0 {
        2.0 - r
    } else {
        r
    }
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Eigenvalues and eigenvectors (columns, row-major) of a symmetric
/// `n x n` matrix by cyclic Jacobi rotations: exact to rounding for the
/// small matrices of a search (tens of parameters at most).
fn jacobi_eigen(matrix: &[f64], n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut a = matrix.to_vec();
    let mut v = vec![0.0; n * n];
    for i in 0..n {
        v[i * n + i] = 1.0;
    }
    for _sweep in 0..64 {
        let off: f64 = (0..n)
            .flat_map(|r| (0..n).filter(move |&c| c != r).map(move |c| (r, c)))
            .map(|(r, c)| a[r * n + c] * a[r * n + c])
            .sum();
        let diag: f64 = (0..n).map(|i| a[i * n + i] * a[i * n + i]).sum();
        if off <= 1e-30 * diag.max(1e-300) {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                rotate(&mut a, &mut v, n, p, q);
            }
        }
    }
    ((0..n).map(|i| a[i * n + i]).collect(), v)
}

/// One Jacobi rotation zeroing `a[p][q]`.
fn rotate(a: &mut [f64], v: &mut [f64], n: usize, p: usize, q: usize) {
    let apq = a[p * n + q];
    if apq == 0.0 {
        return;
    }
    let theta = (a[q * n + q] - a[p * n + p]) / (2.0 * apq);
    let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
    let t = if theta == 0.0 { 1.0 } else { t };
    let c = 1.0 / (t * t + 1.0).sqrt();
    let s = t * c;
    for k in 0..n {
        let akp = a[k * n + p];
        let akq = a[k * n + q];
        a[k * n + p] = c * akp - s * akq;
        a[k * n + q] = s * akp + c * akq;
    }
    for k in 0..n {
        let apk = a[p * n + k];
        let aqk = a[q * n + k];
        a[p * n + k] = c * apk - s * aqk;
        a[q * n + k] = s * apk + c * aqk;
    }
    for k in 0..n {
        let vkp = v[k * n + p];
        let vkq = v[k * n + q];
        v[k * n + p] = c * vkp - s * vkq;
        v[k * n + q] = s * vkp + c * vkq;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Runs a search to `generations` and returns the best point and value.
    fn minimise(
        f: impl Fn(&[f64]) -> f64,
        x0: &[f64],
        lo: f64,
        hi: f64,
        generations: usize,
        seed: u64,
    ) -> (Vec<f64>, f64) {
        let n = x0.len();
        let mut es = CmaEs::new(x0, &vec![lo; n], &vec![hi; n], 0.3, None, seed).unwrap();
        for _ in 0..generations {
            let xs = es.ask();
            let fs: Vec<f64> = xs.iter().map(|x| f(x)).collect();
            es.tell(&fs).unwrap();
        }
        es.best().unwrap()
    }

    fn sphere(x: &[f64]) -> f64 {
        x.iter().map(|v| (v - 1.0) * (v - 1.0)).sum()
    }

    fn rosenbrock(x: &[f64]) -> f64 {
        x.windows(2)
            .map(|w| 100.0 * (w[1] - w[0] * w[0]).powi(2) + (1.0 - w[0]).powi(2))
            .sum()
    }

    fn rastrigin(x: &[f64]) -> f64 {
        10.0 * x.len() as f64
            + x.iter()
                .map(|v| v * v - 10.0 * (2.0 * std::f64::consts::PI * v).cos())
                .sum::<f64>()
    }

    #[test]
    fn finds_the_sphere_minimum() {
        let (x, f) = minimise(sphere, &[-3.0; 5], -5.0, 5.0, 150, 1);
        assert!(f < 1e-10, "f = {f}");
        assert!(x.iter().all(|v| (v - 1.0).abs() < 1e-4), "{x:?}");
    }

    #[test]
    fn finds_the_rosenbrock_valley_minimum() {
        let (x, f) = minimise(rosenbrock, &[-1.5, 2.0], -3.0, 3.0, 300, 2);
        assert!(f < 1e-8, "f = {f}");
        assert!(
            (x[0] - 1.0).abs() < 1e-3 && (x[1] - 1.0).abs() < 1e-3,
            "{x:?}"
        );
    }

    #[test]
    fn a_minimum_on_the_bound_is_reached_from_inside() {
        // The unconstrained minimum (1) lies outside [-2, 0.5]: the best is the bound.
        let (x, _) = minimise(sphere, &[-1.0, -1.5], -2.0, 0.5, 120, 3);
        assert!(
            x.iter().all(|v| (v - 0.5).abs() < 1e-3 && *v <= 0.5),
            "{x:?}"
        );
    }

    /// How many of 20 seeds reach Rastrigin's global minimum (f < 1e-6)
    /// from (3, -2) with `popsize` candidates per generation.
    fn rastrigin_hits(popsize: Option<usize>) -> usize {
        (0..20)
            .filter(|&seed| {
                let mut es =
                    CmaEs::new(&[3.0, -2.0], &[-5.12; 2], &[5.12; 2], 0.5, popsize, seed).unwrap();
                for _ in 0..150 {
                    let xs = es.ask();
                    let fs: Vec<f64> = xs.iter().map(|x| rastrigin(x)).collect();
                    es.tell(&fs).unwrap();
                }
                es.best().unwrap().1 < 1e-6
            })
            .count()
    }

    #[test]
    fn a_larger_population_escapes_rastrigin_local_minima_more_often() {
        let small = rastrigin_hits(None);
        let large = rastrigin_hits(Some(60));
        eprintln!(
            "rastrigin global minimum: {small}/20 with the default population, {large}/20 with 60"
        );
        assert!(large > small && large >= 10, "{small} vs {large}");
    }

    #[test]
    fn candidates_stay_inside_the_bounds() {
        let mut es = CmaEs::new(&[0.0, 10.0], &[0.0, 9.0], &[1.0, 10.0], 1.0, Some(50), 5).unwrap();
        for _ in 0..20 {
            let xs = es.ask();
            assert!(xs
                .iter()
                .all(|x| (0.0..=1.0).contains(&x[0]) && (9.0..=10.0).contains(&x[1])));
            let fs: Vec<f64> = xs.iter().map(|x| -x[0] + x[1]).collect();
            es.tell(&fs).unwrap();
        }
    }

    #[test]
    fn the_same_seed_gives_the_same_search_and_another_seed_another() {
        let run = |seed| {
            let mut es =
                CmaEs::new(&[2.0, 2.0, 2.0], &[-4.0; 3], &[4.0; 3], 0.3, None, seed).unwrap();
            let mut all = Vec::new();
            for _ in 0..10 {
                let xs = es.ask();
                let fs: Vec<f64> = xs.iter().map(|x| sphere(x)).collect();
                es.tell(&fs).unwrap();
                all.extend(xs.into_iter().flatten().map(f64::to_bits));
            }
            all
        };
        assert_eq!(run(7), run(7));
        assert_ne!(run(7), run(8));
    }

    #[test]
    fn asking_twice_gives_the_same_generation_and_nan_counts_as_worst() {
        let mut es = CmaEs::new(&[0.5], &[0.0], &[1.0], 0.2, Some(4), 9).unwrap();
        let a = es.ask();
        assert_eq!(a, es.ask());
        let fs = [f64::NAN, 3.0, 2.0, 1.0];
        es.tell(&fs).unwrap();
        assert_eq!(es.best().unwrap(), (a[3].clone(), 1.0));
        assert_eq!(es.generation(), 1);
    }

    #[test]
    fn bad_requests_are_refused_by_name() {
        let e = CmaEs::new(&[2.0], &[0.0], &[1.0], 0.3, None, 1).unwrap_err();
        assert!(e.to_string().contains("search start = 2"), "{e}");
        let e = CmaEs::new(&[0.5], &[1.0], &[1.0], 0.3, None, 1).unwrap_err();
        assert!(e.to_string().contains("search lower bound = 1"), "{e}");
        let e = CmaEs::new(&[0.5], &[0.0], &[1.0], 0.0, None, 1).unwrap_err();
        assert!(e.to_string().contains("sigma0 = 0"), "{e}");
        let e = CmaEs::new(&[], &[], &[], 0.3, None, 1).unwrap_err();
        assert!(e.to_string().contains("at least one parameter"), "{e}");
        let mut es = CmaEs::new(&[0.5], &[0.0], &[1.0], 0.3, Some(3), 1).unwrap();
        assert!(es.tell(&[1.0, 2.0, 3.0]).is_err(), "tell before ask");
        es.ask();
        let e = es.tell(&[1.0]).unwrap_err();
        assert!(e.to_string().contains("one per candidate"), "{e}");
        assert!(
            es.tell(&[1.0, 2.0, 3.0]).is_ok(),
            "the generation is still pending"
        );
    }

    #[test]
    fn jacobi_diagonalises_a_symmetric_matrix() {
        let m = [4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 1.0];
        let (vals, vecs) = jacobi_eigen(&m, 3);
        for k in 0..3 {
            for r in 0..3 {
                let mv: f64 = (0..3).map(|c| m[r * 3 + c] * vecs[c * 3 + k]).sum();
                assert!((mv - vals[k] * vecs[r * 3 + k]).abs() < 1e-12);
            }
        }
        let trace: f64 = vals.iter().sum();
        assert!((trace - 8.0).abs() < 1e-12);
    }
}
