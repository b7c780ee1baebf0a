//! A small CMA-ES (Hansen's (mu/mu_w, lambda) with rank-one and rank-mu
//! updates and cumulative step-size control), with the interface of
//! `train::search::CmaEs`, used until that one is in this build. It works
//! in coordinates scaled to each parameter's range; a sample outside the
//! bounds is clipped onto them.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::error::RigError;

/// The optimiser's state (minimises).
pub struct CmaEs {
    lower: Vec<f64>,
    width: Vec<f64>,
    mean: Vec<f64>,
    sigma: f64,
    c: Vec<Vec<f64>>,
    a: Vec<Vec<f64>>,
    ps: Vec<f64>,
    pc: Vec<f64>,
    lambda: usize,
    weights: Vec<f64>,
    mu_eff: f64,
    rng: ChaCha8Rng,
    z: Vec<Vec<f64>>,
    x: Vec<Vec<f64>>,
    generation: usize,
    best: Option<(Vec<f64>, f64)>,
}

impl CmaEs {
    /// `x0`, `lower`, `upper` in the parameters' units; `sigma0` a fraction
    /// of each range; `popsize` `None` = 4 + floor(3 ln n).
    pub fn new(
        x0: &[f64],
        lower: &[f64],
        upper: &[f64],
        sigma0: f64,
        popsize: Option<usize>,
        seed: u64,
    ) -> Result<CmaEs, RigError> {
        let n = x0.len();
        if n == 0 || lower.len() != n || upper.len() != n {
            return Err(RigError::param("cma-es", n, "needs one bound pair per parameter"));
        }
        for i in 0..n {
            if !(lower[i] < upper[i] && (lower[i]..=upper[i]).contains(&x0[i])) {
                return Err(RigError::param("cma-es x0", x0[i], "must be inside its bounds"));
            }
        }
        let lambda = popsize.unwrap_or(4 + (3.0 * (n as f64).ln()).floor() as usize).max(2);
        let mu = lambda / 2;
        let raw: Vec<f64> = (0..mu)
            .map(|i| ((lambda as f64 + 1.0) / 2.0).ln() - ((i + 1) as f64).ln())
            .collect();
        let sum: f64 = raw.iter().sum();
        let weights: Vec<f64> = raw.iter().map(|w| w / sum).collect();
        let mu_eff = 1.0 / weights.iter().map(|w| w * w).sum::<f64>();
        let width: Vec<f64> = lower.iter().zip(upper).map(|(l, u)| u - l).collect();
        let eye = |i: usize| (0..n).map(|j| f64::from(u8::from(i == j))).collect::<Vec<_>>();
        Ok(CmaEs {
            mean: (0..n).map(|i| (x0[i] - lower[i]) / width[i]).collect(),
            lower: lower.to_vec(),
            width,
            sigma: sigma0,
            c: (0..n).map(eye).collect(),
            a: (0..n).map(eye).collect(),
            ps: vec![0.0; n],
            pc: vec![0.0; n],
            lambda,
            weights,
            mu_eff,
            rng: ChaCha8Rng::seed_from_u64(seed),
            z: Vec::new(),
            x: Vec::new(),
            generation: 0,
            best: None,
        })
    }

    fn to_units(&self, u: &[f64]) -> Vec<f64> {
        u.iter()
            .enumerate()
            .map(|(i, v)| self.lower[i] + self.width[i] * v.clamp(0.0, 1.0))
            .collect()
    }

    /// One generation of candidates, inside the bounds.
    pub fn ask(&mut self) -> Vec<Vec<f64>> {
        let n = self.mean.len();
        self.z = (0..self.lambda)
            .map(|_| (0..n).map(|_| StandardNormal.sample(&mut self.rng)).collect())
            .collect();
        self.x = self
            .z
            .iter()
            .map(|z| {
                let y = mat_vec(&self.a, z);
                (0..n).map(|i| self.mean[i] + self.sigma * y[i]).collect()
            })
            .collect();
        self.x.iter().map(|u| self.to_units(u)).collect()
    }

    /// The fitness of the last [`CmaEs::ask`]'s candidates (NaN = worst).
    pub fn tell(&mut self, fitness: &[f64]) -> Result<(), RigError> {
        if fitness.len() != self.x.len() || self.x.is_empty() {
            return Err(RigError::param("cma-es tell", fitness.len(), "one fitness per candidate of the last ask"));
        }
        let key = |f: f64| if f.is_nan() { f64::INFINITY } else { f };
        let mut order: Vec<usize> = (0..fitness.len()).collect();
        order.sort_by(|&i, &j| key(fitness[i]).total_cmp(&key(fitness[j])).then(i.cmp(&j)));
        let b = order[0];
        if self.best.as_ref().is_none_or(|(_, f)| key(fitness[b]) < *f) {
            self.best = Some((self.to_units(&self.x[b]), key(fitness[b])));
        }
        self.update(&order);
        self.generation += 1;
        Ok(())
    }

    /// The mean, paths, covariance and step size from the ranked samples.
    fn update(&mut self, order: &[usize]) {
        let n = self.mean.len() as f64;
        let (mu_eff, nn) = (self.mu_eff, self.mean.len());
        let cs = (mu_eff + 2.0) / (n + mu_eff + 5.0);
        let ds = 1.0 + 2.0 * (((mu_eff - 1.0) / (n + 1.0)).sqrt() - 1.0).max(0.0) + cs;
        let cc = (4.0 + mu_eff / n) / (n + 4.0 + 2.0 * mu_eff / n);
        let c1 = 2.0 / ((n + 1.3).powi(2) + mu_eff);
        let cmu = (1.0 - c1).min(2.0 * (mu_eff - 2.0 + 1.0 / mu_eff) / ((n + 2.0).powi(2) + mu_eff));
        let chi_n = n.sqrt() * (1.0 - 1.0 / (4.0 * n) + 1.0 / (21.0 * n * n));
        let ys: Vec<Vec<f64>> = order
            .iter()
            .take(self.weights.len())
            .map(|&k| (0..nn).map(|i| (self.x[k][i] - self.mean[i]) / self.sigma).collect())
            .collect();
        let zs: Vec<&Vec<f64>> = order.iter().take(self.weights.len()).map(|&k| &self.z[k]).collect();
        let mut yw = vec![0.0; nn];
        let mut zw = vec![0.0; nn];
        for (w, (y, z)) in self.weights.iter().zip(ys.iter().zip(&zs)) {
            for i in 0..nn {
                yw[i] += w * y[i];
                zw[i] += w * z[i];
            }
        }
        for i in 0..nn {
            self.mean[i] += self.sigma * yw[i];
            self.ps[i] = (1.0 - cs) * self.ps[i] + (cs * (2.0 - cs) * mu_eff).sqrt() * zw[i];
        }
        let ps_norm = self.ps.iter().map(|v| v * v).sum::<f64>().sqrt();
        let gen = (self.generation + 1) as f64;
        let h = ps_norm / (1.0 - (1.0 - cs).powf(2.0 * gen)).sqrt() / chi_n < 1.4 + 2.0 / (n + 1.0);
        let hs = f64::from(u8::from(h));
        for i in 0..nn {
            self.pc[i] = (1.0 - cc) * self.pc[i] + hs * (cc * (2.0 - cc) * mu_eff).sqrt() * yw[i];
        }
        let keep = 1.0 - c1 - cmu + (1.0 - hs) * c1 * cc * (2.0 - cc);
        for i in 0..nn {
            for j in 0..nn {
                let rank_mu: f64 = self.weights.iter().zip(&ys).map(|(w, y)| w * y[i] * y[j]).sum();
                self.c[i][j] = keep * self.c[i][j] + c1 * self.pc[i] * self.pc[j] + cmu * rank_mu;
            }
        }
        self.sigma *= ((cs / ds) * (ps_norm / chi_n - 1.0)).exp();
        self.sigma = self.sigma.clamp(1e-12, 1.0);
        if let Some(a) = cholesky(&self.c) {
            self.a = a;
        }
    }

    /// The best candidate evaluated so far and its fitness.
    pub fn best(&self) -> Option<(Vec<f64>, f64)> {
        self.best.clone()
    }
    pub fn generation(&self) -> usize {
        self.generation
    }
    pub fn popsize(&self) -> usize {
        self.lambda
    }
    /// The distribution's mean, in the parameters' units.
    pub fn mean(&self) -> Vec<f64> {
        self.to_units(&self.mean)
    }
}

fn mat_vec(a: &[Vec<f64>], z: &[f64]) -> Vec<f64> {
    a.iter().map(|row| row.iter().zip(z).map(|(x, y)| x * y).sum()).collect()
}

/// The lower Cholesky factor of a symmetric positive definite matrix.
pub fn cholesky(c: &[Vec<f64>]) -> Option<Vec<Vec<f64>>> {
    let n = c.len();
    let mut l = vec![vec![0.0; n]; n];
    for i in 0..n {
        for j in 0..=i {
            let s: f64 = (0..j).map(|k| l[i][k] * l[j][k]).sum();
            if i == j {
                let d = c[i][i] - s;
                if !(d > 0.0 && d.is_finite()) {
                    return None;
                }
                l[i][j] = d.sqrt();
            } else {
                l[i][j] = (c[i][j] - s) / l[j][j];
            }
        }
    }
    Some(l)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn it_finds_the_minimum_of_a_shifted_ill_conditioned_quadratic() {
        let f = |x: &[f64]| (x[0] - 0.3).powi(2) + 100.0 * (x[1] + 0.2).powi(2) + 10.0 * (x[2] - 0.7).powi(2);
        let mut es = CmaEs::new(&[0.0; 3], &[-1.0; 3], &[1.0; 3], 0.3, None, 5).unwrap();
        for _ in 0..150 {
            let xs = es.ask();
            let fx: Vec<f64> = xs.iter().map(|x| f(x)).collect();
            es.tell(&fx).unwrap();
        }
        let (x, fx) = es.best().unwrap();
        assert!(fx < 1e-8, "{x:?} {fx}");
    }
}
