//! Functional subnetworks (Szczecinski, Hunt & Quinn 2017), built from the
//! function they must perform, in normalized units (R = 1).
//!
//! Each constructor adds neurons and synapses to a [`NetworkSpec`]; the
//! tests check each against its analytic steady state or rate. A
//! conductance synapse with reversal potential `E` and gain `g` (relative
//! to the leak) is `V = g`, `W = g E`.

use crate::error::{ItemRef, SpecError};
use crate::spec::{NetworkSpec, NeuronSpec};

/// Where a signal comes from: another neuron's output or a named input.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source<'a> {
    Neuron(&'a str),
    Input(&'a str),
}

/// Adds `w * source` to the numerator of `to`'s `h_hat` (current synapse or input gain).
pub fn connect(spec: &mut NetworkSpec, source: Source<'_>, to: &str, w: f64) {
    match source {
        Source::Neuron(from) => spec.add_synapse(from, to, w, 0.0),
        Source::Input(name) => spec.add_input(name, to, w),
    }
}

/// The error for a design-rule synapse `from -> to` (the next synapse of `spec`).
fn bad_synapse(
    spec: &NetworkSpec,
    from: &str,
    to: &str,
    field: &'static str,
    value: f64,
    rule: &'static str,
) -> SpecError {
    SpecError::InvalidValue {
        item: ItemRef {
            kind: "synapse",
            index: spec.synapses.len(),
            label: format!("{from} -> {to}"),
        },
        field,
        value,
        rule,
    }
}

/// Transmission with gain `k` as a current synapse (the `E -> inf` limit):
/// steady state `h_to = k y_from` (plus whatever else drives `to`).
pub fn transmission(spec: &mut NetworkSpec, from: &str, to: &str, k: f64) {
    spec.add_synapse(from, to, k, 0.0);
}

/// Transmission with gain `k` as a conductance synapse of reversal `e` (> k > 0):
/// `g = k / (e - k)`, so a lone postsynaptic neuron settles at
/// `h = g e y / (1 + g y)`, which is exactly `k` at `y = 1`.
pub fn transmission_conductance(
    spec: &mut NetworkSpec,
    from: &str,
    to: &str,
    k: f64,
    e: f64,
) -> Result<(), SpecError> {
    if !(k.is_finite() && e.is_finite() && k > 0.0 && e > k) {
        let rule = "transmission needs E > k > 0";
        return Err(bad_synapse(spec, from, to, "reversal potential", e, rule));
    }
    let g = k / (e - k);
    spec.add_synapse(from, to, g * e, g);
    Ok(())
}

/// Addition: `h_to = y_a + y_b`.
pub fn addition(spec: &mut NetworkSpec, a: &str, b: &str, to: &str) {
    transmission(spec, a, to, 1.0);
    transmission(spec, b, to, 1.0);
}

/// Subtraction: `h_to = y_plus - y_minus`.
pub fn subtraction(spec: &mut NetworkSpec, plus: &str, minus: &str, to: &str) {
    transmission(spec, plus, to, 1.0);
    transmission(spec, minus, to, -1.0);
}

/// Division (shunting modulation) by ratio `c` in (0, 1] at full
/// presynaptic activity: a conductance synapse with `E = 0`, `g = 1/c - 1`,
/// so `h_to = numerator / (1 + g y_from)`.
pub fn division(spec: &mut NetworkSpec, from: &str, to: &str, c: f64) -> Result<(), SpecError> {
    if !(c.is_finite() && c > 0.0 && c <= 1.0) {
        let rule = "must be in (0, 1]";
        return Err(bad_synapse(spec, from, to, "division ratio", c, rule));
    }
    spec.add_synapse(from, to, 0.0, 1.0 / c - 1.0);
    Ok(())
}

/// Multiplication `out ~ y_a y_b` as Szczecinski et al. build it: an
/// inverter `{out}_inv` (bias 1, `h = 1 - y_b`) shunts `out`, which is
/// excited by `a`: `h_out = y_a / (1 + g (1 - y_b))` with `g = 1/c - 1`;
/// exact at `y_b = 1` (`y_a`) and `y_b = 0` (`c y_a`). Adds the inverter
/// and `out` with time constant `tau` (s).
pub fn multiplication(
    spec: &mut NetworkSpec,
    a: &str,
    b: &str,
    out: &str,
    tau: f64,
    c: f64,
) -> Result<(), SpecError> {
    let inv = format!("{out}_inv");
    spec.add_neuron(NeuronSpec::new(&inv, tau).bias(1.0));
    spec.add_synapse(b, &inv, -1.0, 0.0);
    spec.add_neuron(NeuronSpec::new(out, tau));
    transmission(spec, a, out, 1.0);
    division(spec, &inv, out, c)
}

/// The two neurons of an integrator: their output difference is the integral.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Integrator {
    /// Rises with the `up` drive.
    pub pos: String,
    /// Rises with the `down` drive.
    pub neg: String,
}

/// Integrator: two neurons with bias 1 inhibiting each other with `W = -1`
/// (a line attractor). Inside the linear range the difference
/// `d = y_pos - y_neg` obeys `d_t = d_{t-1} + z (u_up - u_down)` with
/// `z = dt / (tau + dt)`: it integrates the drive difference at
/// `1 / (tau + dt)` per second (`1/tau` in continuous time), and
/// `y_pos + y_neg` relaxes to `1 + (u_up + u_down) / 2`. `init` is `d_0`
/// (split symmetrically around 1/2). Connect drives with [`connect`].
pub fn integrator(spec: &mut NetworkSpec, name: &str, tau: f64, init: f64) -> Integrator {
    let pos = format!("{name}_pos");
    let neg = format!("{name}_neg");
    spec.add_neuron(NeuronSpec::new(&pos, tau).bias(1.0).init(0.5 + init / 2.0));
    spec.add_neuron(NeuronSpec::new(&neg, tau).bias(1.0).init(0.5 - init / 2.0));
    spec.add_synapse(&neg, &pos, -1.0, 0.0);
    spec.add_synapse(&pos, &neg, -1.0, 0.0);
    Integrator { pos, neg }
}

/// Differentiator: a fast (`tau_fast`) and a slow (`tau_slow`) copy of
/// `source`, and `name` (tau 0) = `gain (y_fast - y_slow)`. For a ramp of
/// slope `r` (per s) each copy lags by exactly `r tau`, so the output
/// settles at `gain r (tau_slow - tau_fast)` (rising inputs; clipped at 0).
pub fn differentiator(
    spec: &mut NetworkSpec,
    name: &str,
    source: Source<'_>,
    tau_fast: f64,
    tau_slow: f64,
    gain: f64,
) {
    let fast = format!("{name}_fast");
    let slow = format!("{name}_slow");
    spec.add_neuron(NeuronSpec::new(&fast, tau_fast));
    spec.add_neuron(NeuronSpec::new(&slow, tau_slow));
    connect(spec, source, &fast, 1.0);
    connect(spec, source, &slow, 1.0);
    spec.add_neuron(NeuronSpec::new(name, 0.0));
    spec.add_synapse(&fast, name, gain, 0.0);
    spec.add_synapse(&slow, name, -gain, 0.0);
}

/// A steep threshold neuron: `h = steepness (sum_i w_i s_i - theta)`, so
/// the output `clip(h, 0, 1)` switches from 0 to 1 over `1/steepness`
/// just above `theta`. With large `steepness` it is the step `sum > theta`.
pub fn threshold(
    spec: &mut NetworkSpec,
    name: &str,
    tau: f64,
    theta: f64,
    steepness: f64,
    sources: &[(Source<'_>, f64)],
) {
    spec.add_neuron(NeuronSpec::new(name, tau).bias(-steepness * theta));
    for &(s, w) in sources {
        connect(spec, s, name, steepness * w);
    }
}
