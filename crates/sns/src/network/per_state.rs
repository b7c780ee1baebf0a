//! The pieces of the step shared by the networks that step each state on
//! its own (gated channels, electrical synapses and forward Euler in
//! `gated`, plasticity in `plastic`): the inputs into their columns, one
//! neuron's membrane in the row classes' arithmetic (`row_sums`, `eq5`:
//! the same operations in the same order as the kernel), the modulation of
//! one state, and the history of the outputs.

use super::kernel::{eq5, mod_chunk, row_sums};
use super::layout::{Network, Row, LONG_ROW};
use super::state::BatchState;

impl Network {
    /// x_t into the input columns of every state (`x[k * inputs + m]`).
    pub(super) fn inputs_of_states(&self, b: &mut BatchState, x: &[f64]) {
        let (n, nin, nb) = (self.len(), self.input_names.len(), b.len);
        for m in 0..nin {
            for k in 0..nb {
                b.u[(n + m) * nb + k] = x[k * nin + m];
            }
        }
    }

    /// The row of neuron `i` and its sums `(num, V y)` in state `k`, from
    /// the outputs and inputs `u`, with the row's entries `w`, `v` and the
    /// neuron's `tau`, `bias`; `has_v` picks the conductance form.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub(super) fn row_of_state(
        &self,
        i: usize,
        (w, v): (&[f64], &[f64]),
        (tau, bias): (f64, f64),
        has_v: bool,
        u: &[f64],
        nb: usize,
        k: usize,
    ) -> (Row, f64, f64) {
        let (s, e) = (self.row_ptr[i] as usize, self.row_ptr[i + 1] as usize);
        let cols = &self.col[s..e];
        let z0 = self.dt / (tau + self.dt);
        let row = Row {
            neuron: i as u32,
            start: s as u32,
            end: e as u32,
            bias: bias + 0.0,
            p: if has_v { tau } else { z0 },
            q: 1.0 - z0,
        };
        let (num, vy) = match (has_v, e - s > LONG_ROW) {
            (false, false) => row_sums::<0, 1, false, false, f64>(cols, w, v, u, nb, k, row.bias),
            (true, false) => row_sums::<0, 1, true, false, f64>(cols, w, v, u, nb, k, row.bias),
            (false, true) => row_sums::<0, 1, false, true, f64>(cols, w, v, u, nb, k, row.bias),
            (true, true) => row_sums::<0, 1, true, true, f64>(cols, w, v, u, nb, k, row.bias),
        };
        (row, num[0], vy[0])
    }

    /// Step 1 of one neuron (Eq 5 in the form of its row class).
    #[inline(always)]
    pub(super) fn membrane_of_state(
        &self,
        h: f64,
        num: f64,
        vy: f64,
        row: &Row,
        has_v: bool,
        tau: f64,
    ) -> f64 {
        let dt = self.dt;
        match (has_v, tau == 0.0) {
            (false, false) => eq5::<false, false>(h, num, vy, row, dt),
            (true, false) => eq5::<true, false>(h, num, vy, row, dt),
            (false, true) => eq5::<false, true>(h, num, vy, row, dt),
            (true, true) => eq5::<true, true>(h, num, vy, row, dt),
        }
    }

    /// Step 2 (Eqs 7-11) of every modulated neuron of state `k`.
    pub(super) fn modulation_of_state(&self, b: &mut BatchState, k: usize) {
        let (nb, depth) = (b.len, self.hist_depth);
        for r in &self.mods {
            let at = (b.t as usize + 1 + depth - r.delay as usize) % depth;
            let a = &mut b.a[r.neuron as usize * nb..][..nb];
            mod_chunk::<0, 1>(self, r, &b.hist, a, at, nb, k);
        }
    }

    /// The end of a step of every state: `t + 1`, and the outputs of the
    /// modulating neurons into the delayed-output history.
    pub(super) fn history_of_states(&self, b: &mut BatchState) {
        let nb = b.len;
        b.t += 1;
        let depth = self.hist_depth;
        if depth > 0 {
            let at = b.t as usize % depth;
            for (slot, &j) in self.hist_neuron.iter().enumerate() {
                let src = &b.u[j as usize * nb..][..nb];
                b.hist[(slot * depth + at) * nb..][..nb].copy_from_slice(src);
            }
        }
    }
}
