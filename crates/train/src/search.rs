//! A small deterministic CMA-ES (separable: a diagonal covariance) that
//! minimises a function of a few bounded parameters without gradients.
//!
//! The search runs in the unit cube (each parameter scaled by its range),
//! so `sigma0` is a fraction of every range; candidates are clipped into the
//! bounds. [`CmaEs::ask`] is a pure function of the seed and of every
//! fitness told so far, so a run resumes by replaying its told values.

use crate::TrainError;

/// splitmix64: a tiny, portable, seeded generator (no dependency).
#[derive(Debug, Clone)]
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in (0, 1).
    fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    /// Standard normal (Box-Muller).
    fn normal(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// The optimiser's state; it minimises.
#[derive(Debug, Clone)]
pub struct CmaEs {
    lower: Vec<f64>,
    upper: Vec<f64>,
    /// Mean in the unit cube.
    m: Vec<f64>,
    sigma: f64,
    /// Diagonal covariance.
    c: Vec<f64>,
    ps: Vec<f64>,
    pc: Vec<f64>,
    lambda: usize,
    weights: Vec<f64>,
    mueff: f64,
    rng: Rng,
    /// The unit-cube steps (before clipping) of the asked generation.
    asked: Vec<Vec<f64>>,
    generation: usize,
    best: Option<(Vec<f64>, f64)>,
}

impl CmaEs {
    /// x0, lower, upper in the parameters' own units; `sigma0` a fraction of
    /// each range; `popsize` `None` = 4 + floor(3 ln n).
    pub fn new(
        x0: &[f64],
        lower: &[f64],
        upper: &[f64],
        sigma0: f64,
        popsize: Option<usize>,
        seed: u64,
    ) -> Result<CmaEs, TrainError> {
        let n = x0.len();
        let bad = |name, value: f64, rule| Err(TrainError::BadHyper { name, value, rule });
        if n == 0 || lower.len() != n || upper.len() != n {
            return bad(
                "dimension",
                n as f64,
                "x0, lower and upper of one length >= 1",
            );
        }
        if !(sigma0.is_finite() && sigma0 > 0.0) {
            return bad("sigma0", sigma0, "must be > 0");
        }
        for i in 0..n {
            if !(lower[i].is_finite() && upper[i].is_finite() && lower[i] < upper[i]) {
                return bad("bounds", lower[i], "lower < upper, both finite");
            }
            if !(x0[i] >= lower[i] && x0[i] <= upper[i]) {
                return bad("x0", x0[i], "must be inside its bounds");
            }
        }
        let lambda = popsize.unwrap_or(4 + (3.0 * (n as f64).ln()).floor() as usize);
        if lambda < 2 {
            return bad("popsize", lambda as f64, "must be >= 2");
        }
        let mu = lambda / 2;
        let raw: Vec<f64> = (0..mu)
            .map(|i| ((lambda as f64 + 1.0) / 2.0).ln() - ((i + 1) as f64).ln())
            .collect();
        let sum: f64 = raw.iter().sum();
        let weights: Vec<f64> = raw.iter().map(|w| w / sum).collect();
        let mueff = 1.0 / weights.iter().map(|w| w * w).sum::<f64>();
        let m = (0..n)
            .map(|i| (x0[i] - lower[i]) / (upper[i] - lower[i]))
            .collect();
        Ok(CmaEs {
            lower: lower.to_vec(),
            upper: upper.to_vec(),
            m,
            sigma: sigma0,
            c: vec![1.0; n],
            ps: vec![0.0; n],
            pc: vec![0.0; n],
            lambda,
            weights,
            mueff,
            rng: Rng(seed),
            asked: Vec::new(),
            generation: 0,
            best: None,
        })
    }

    fn to_units(&self, u: &[f64]) -> Vec<f64> {
        u.iter()
            .enumerate()
            .map(|(i, &v)| self.lower[i] + v.clamp(0.0, 1.0) * (self.upper[i] - self.lower[i]))
            .collect()
    }

    /// One generation of candidates, inside the bounds. Asking again
    /// before telling returns the same generation.
    pub fn ask(&mut self) -> Vec<Vec<f64>> {
        if self.asked.is_empty() {
            let n = self.m.len();
            self.asked = (0..self.lambda)
                .map(|_| {
                    (0..n)
                        .map(|i| self.c[i].sqrt() * self.rng.normal())
                        .collect()
                })
                .collect();
        }
        self.asked
            .iter()
            .map(|y| {
                let u: Vec<f64> = (0..y.len())
                    .map(|i| self.m[i] + self.sigma * y[i])
                    .collect();
                self.to_units(&u)
            })
            .collect()
    }

    /// Updates from the fitness of the last asked generation (NaN = worst).
    pub fn tell(&mut self, fitness: &[f64]) -> Result<(), TrainError> {
        let xs = self.ask();
        if fitness.len() != self.lambda {
            return Err(TrainError::BadHyper {
                name: "fitness values",
                value: fitness.len() as f64,
                rule: "one per candidate of the generation",
            });
        }
        let key = |f: f64| if f.is_nan() { f64::INFINITY } else { f };
        let mut order: Vec<usize> = (0..self.lambda).collect();
        order.sort_by(|&a, &b| key(fitness[a]).total_cmp(&key(fitness[b])).then(a.cmp(&b)));
        let first = order[0];
        if !fitness[first].is_nan() && self.best.as_ref().is_none_or(|b| fitness[first] < b.1) {
            self.best = Some((xs[first].clone(), fitness[first]));
        }
        self.update(&order);
        self.asked.clear();
        self.generation += 1;
        Ok(())
    }

    /// The separable CMA-ES update of mean, paths, covariance and step.
    fn update(&mut self, order: &[usize]) {
        let n = self.m.len() as f64;
        let mueff = self.mueff;
        let cs = (mueff + 2.0) / (n + mueff + 5.0);
        let ds = 1.0 + cs + 2.0 * (((mueff - 1.0) / (n + 1.0)).sqrt() - 1.0).max(0.0);
        let cc = (4.0 + mueff / n) / (n + 4.0 + 2.0 * mueff / n);
        let c1 = (n + 2.0) / 3.0 * 2.0 / ((n + 1.3).powi(2) + mueff);
        let cmu = ((n + 2.0) / 3.0 * 2.0 * (mueff - 2.0 + 1.0 / mueff)
            / ((n + 2.0).powi(2) + mueff))
            .min(1.0 - c1);
        let chi_n = n.sqrt() * (1.0 - 1.0 / (4.0 * n) + 1.0 / (21.0 * n * n));
        let dims = self.m.len();
        let mut yw = vec![0.0; dims];
        for (w, &k) in self.weights.iter().zip(order) {
            for (i, v) in yw.iter_mut().enumerate() {
                *v += w * self.asked[k][i];
            }
        }
        for i in 0..dims {
            self.m[i] = (self.m[i] + self.sigma * yw[i]).clamp(0.0, 1.0);
            let z = yw[i] / self.c[i].sqrt();
            self.ps[i] = (1.0 - cs) * self.ps[i] + (cs * (2.0 - cs) * mueff).sqrt() * z;
            self.pc[i] = (1.0 - cc) * self.pc[i] + (cc * (2.0 - cc) * mueff).sqrt() * yw[i];
            let rank_mu: f64 = self
                .weights
                .iter()
                .zip(order)
                .map(|(w, &k)| w * self.asked[k][i].powi(2))
                .sum();
            self.c[i] =
                ((1.0 - c1 - cmu) * self.c[i] + c1 * self.pc[i].powi(2) + cmu * rank_mu).max(1e-20);
        }
        let norm = self.ps.iter().map(|v| v * v).sum::<f64>().sqrt();
        self.sigma = (self.sigma * ((cs / ds) * (norm / chi_n - 1.0)).exp()).clamp(1e-12, 1.0);
    }

    /// The best candidate evaluated so far and its fitness.
    pub fn best(&self) -> Option<(Vec<f64>, f64)> {
        self.best.clone()
    }

    /// Generations told so far.
    pub fn generation(&self) -> usize {
        self.generation
    }

    /// Candidates per generation.
    pub fn popsize(&self) -> usize {
        self.lambda
    }

    /// The mean, in the parameters' units.
    pub fn mean(&self) -> Vec<f64> {
        self.to_units(&self.m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn minimise(f: &dyn Fn(&[f64]) -> f64, n: usize, gens: usize) -> (Vec<f64>, f64) {
        let mut es =
            CmaEs::new(&vec![3.0; n], &vec![-5.0; n], &vec![5.0; n], 0.3, None, 7).unwrap();
        for _ in 0..gens {
            let xs = es.ask();
            let fit: Vec<f64> = xs.iter().map(|x| f(x)).collect();
            es.tell(&fit).unwrap();
        }
        es.best().unwrap()
    }

    #[test]
    fn it_finds_the_minimum_of_the_sphere_and_an_ellipsoid() {
        let sphere = |x: &[f64]| x.iter().map(|v| (v - 1.0).powi(2)).sum::<f64>();
        let (x, f) = minimise(&sphere, 4, 200);
        assert!(f < 1e-8, "{f} at {x:?}");
        // An ill-conditioned (1e4) separable ellipsoid, minimum at (-2, 0.5, 1).
        let c = [-2.0, 0.5, 1.0];
        let ellipsoid = |x: &[f64]| {
            (0..3)
                .map(|i| 100f64.powi(i as i32) * (x[i] - c[i]).powi(2))
                .sum::<f64>()
        };
        let (x, f) = minimise(&ellipsoid, 3, 400);
        assert!(f < 1e-6 && (x[0] + 2.0).abs() < 1e-3, "{f} at {x:?}");
    }
}
