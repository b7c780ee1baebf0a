//! The compiled network's parameters: their check (the rules of the
//! network format, [`crate::rules`], on the values of [`Params`]) and the
//! refresh that re-derives the layout from them.

use super::layout::{Network, Params};
use crate::error::{ItemRef, SpecError};
use crate::rules;

impl Network {
    /// Checks the parameters and recomputes every value the step derives
    /// from them: `z0 = dt/(tau + dt)` and `1 - z0`, the row classes
    /// (conductances or not, tau = 0 or not), the packed rows of
    /// modulated neurons, and with [`Storage::F32`](super::Storage::F32)
    /// the rounded `w`, `v`. O(neurons + entries); allocates only when a
    /// class grows. Training calls it after each parameter update.
    ///
    /// Errors name the neuron or entry and the value that breaks a rule of
    /// the network format; the network is then left unchanged for stepping
    /// (its parameters hold the refused values until fixed).
    pub fn refresh(&mut self) -> Result<(), SpecError> {
        self.check_params()?;
        self.arrange();
        Ok(())
    }

    /// The first parameter that breaks a rule, neuron by neuron: the
    /// neuron's values, then its row's entries, then its modulatory entries.
    pub(super) fn check_params(&self) -> Result<(), SpecError> {
        if !self.params_fit() {
            return Err(SpecError::ParamsShape);
        }
        for i in 0..self.names.len() {
            self.check_neuron(i)?;
            self.check_row(i)?;
            self.check_mod_row(i)?;
        }
        self.check_plastic_starts()
    }

    /// Every learned value starts inside its rule's bounds.
    fn check_plastic_starts(&self) -> Result<(), SpecError> {
        for (r, rule) in self.plastic.iter().flat_map(|p| p.ltp.iter().enumerate()) {
            let start = self.start_value(rule);
            if !(rule.lo..=rule.hi).contains(&start) {
                return Err(SpecError::Plasticity {
                    item: ItemRef {
                        kind: "plasticity",
                        index: r,
                        label: rule.name.clone(),
                    },
                    field: "lo",
                    message: format!(
                        "the start value {start} is outside [lo, hi] = [{}, {}]",
                        rule.lo, rule.hi
                    ),
                });
            }
        }
        Ok(())
    }

    /// True when every vector of [`Params`] has the network's shape.
    fn params_fit(&self) -> bool {
        let p = &self.params;
        let n = self.names.len();
        [&p.tau, &p.bias, &p.init, &p.k, &p.tau_m, &p.beta]
            .iter()
            .all(|v| v.len() == n)
            && p.alpha.len() == n
            && p.w.len() == self.col.len()
            && p.v.len() == self.col.len()
            && p.wm.len() == self.mod_from.len()
    }

    /// The values of neuron `i`.
    fn check_neuron(&self, i: usize) -> Result<(), SpecError> {
        let p: &Params = &self.params;
        let item = || ItemRef {
            kind: "neuron",
            index: i,
            label: self.names[i].clone(),
        };
        let checks = [
            (rules::TAU, p.tau[i]),
            (rules::BIAS, p.bias[i]),
            (rules::INIT, p.init[i]),
            (rules::K, p.k[i]),
            (rules::TAU_M, p.tau_m[i]),
            (rules::BETA, p.beta[i]),
        ];
        for (rule, value) in checks {
            rule.check(value, item)?;
        }
        rules::alpha(p.alpha[i], item)
    }

    /// The entries of row `i`: a synapse's `w` and `v`, an input's gain
    /// and its `v = 0`.
    fn check_row(&self, i: usize) -> Result<(), SpecError> {
        let (p, n) = (&self.params, self.names.len());
        for e in self.row_ptr[i] as usize..self.row_ptr[i + 1] as usize {
            let c = self.col[e] as usize;
            let nin = self.input_names.len();
            let (kind, from, w, v) = if c < n {
                ("synapse", &self.names[c], rules::W, rules::V)
            } else if c >= n + nin {
                let sp = self.spiking.as_ref().expect("a channel column");
                let from = &self.names[sp.chan_from[c - n - nin] as usize];
                ("spiking_synapse", from, rules::W, rules::V)
            } else {
                (
                    "input",
                    &self.input_names[c - n],
                    rules::GAIN,
                    rules::INPUT_V,
                )
            };
            let item = || ItemRef {
                kind,
                index: e,
                label: format!("{from} -> {}", self.names[i]),
            };
            w.check(p.w[e], item)?;
            v.check(p.v[e], item)?;
        }
        Ok(())
    }

    /// The modulatory entries of neuron `i`.
    fn check_mod_row(&self, i: usize) -> Result<(), SpecError> {
        for e in self.mod_ptr[i] as usize..self.mod_ptr[i + 1] as usize {
            rules::WEIGHT.check(self.params.wm[e], || ItemRef {
                kind: "modulatory",
                index: e,
                label: format!(
                    "{} -> {}",
                    self.names[self.mod_from[e] as usize], self.names[i]
                ),
            })?;
        }
        Ok(())
    }
}
