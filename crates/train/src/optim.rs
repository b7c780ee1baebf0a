//! Adam and NAdam, step for step as PyTorch 2.x defines them
//! (`torch.optim.Adam`, `torch.optim.NAdam`, single-tensor path, no weight
//! decay, no amsgrad): defaults betas = (0.9, 0.999), eps = 1e-8, NAdam
//! momentum_decay = 4e-3.

/// Which update rule.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OptimizerKind {
    Adam,
    NAdam,
}

impl OptimizerKind {
    /// PyTorch's default learning rate: Adam 1e-3, NAdam 2e-3.
    pub fn default_lr(self) -> f64 {
        match self {
            OptimizerKind::Adam => 1e-3,
            OptimizerKind::NAdam => 2e-3,
        }
    }

    /// The CLI name (`adam`, `nadam`).
    pub fn name(self) -> &'static str {
        match self {
            OptimizerKind::Adam => "adam",
            OptimizerKind::NAdam => "nadam",
        }
    }
}

/// Optimiser state for a fixed parameter vector.
#[derive(Debug, Clone)]
pub struct Optimizer {
    pub kind: OptimizerKind,
    pub beta1: f64,
    pub beta2: f64,
    pub eps: f64,
    /// NAdam's momentum decay psi.
    pub momentum_decay: f64,
    step: u64,
    m: Vec<f64>,
    v: Vec<f64>,
    mu_product: f64,
}

impl Optimizer {
    /// PyTorch's defaults for `len` parameters.
    pub fn new(kind: OptimizerKind, len: usize) -> Self {
        Optimizer {
            kind,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            momentum_decay: 4e-3,
            step: 0,
            m: vec![0.0; len],
            v: vec![0.0; len],
            mu_product: 1.0,
        }
    }

    /// One update of `params` with gradient `grad` at learning rate `lr`.
    pub fn step(&mut self, params: &mut [f64], grad: &[f64], lr: f64) {
        assert!(params.len() == self.m.len() && grad.len() == self.m.len());
        self.step += 1;
        let t = self.step as f64;
        let (b1, b2, eps) = (self.beta1, self.beta2, self.eps);
        let bc2 = 1.0 - b2.powf(t);
        match self.kind {
            OptimizerKind::Adam => {
                let bc1 = 1.0 - b1.powf(t);
                let step_size = lr / bc1;
                let bc2_sqrt = bc2.sqrt();
                for ((p, &g), (m, v)) in params
                    .iter_mut()
                    .zip(grad)
                    .zip(self.m.iter_mut().zip(self.v.iter_mut()))
                {
                    *m += (1.0 - b1) * (g - *m);
                    *v = *v * b2 + (1.0 - b2) * g * g;
                    let denom = v.sqrt() / bc2_sqrt + eps;
                    *p -= step_size * (*m / denom);
                }
            }
            OptimizerKind::NAdam => {
                let psi = self.momentum_decay;
                let mu = b1 * (1.0 - 0.5 * 0.96f64.powf(t * psi));
                let mu_next = b1 * (1.0 - 0.5 * 0.96f64.powf((t + 1.0) * psi));
                self.mu_product *= mu;
                let mu_product_next = self.mu_product * mu_next;
                let c_grad = -lr * (1.0 - mu) / (1.0 - self.mu_product);
                let c_avg = (-lr * mu_next) / (1.0 - mu_product_next);
                for ((p, &g), (m, v)) in params
                    .iter_mut()
                    .zip(grad)
                    .zip(self.m.iter_mut().zip(self.v.iter_mut()))
                {
                    *m += (1.0 - b1) * (g - *m);
                    *v = *v * b2 + (1.0 - b2) * g * g;
                    let denom = (*v / bc2).sqrt() + eps;
                    *p += c_grad * (g / denom);
                    *p += c_avg * (*m / denom);
                }
            }
        }
    }
}
