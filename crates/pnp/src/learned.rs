//! The values a network's plasticity rules learn (`[[plasticity]]`,
//! docs/model.md), read out of a running controller and written back into
//! its network description, so that `learn` carries them from one trial to
//! the next (docs/learning.md). A network without long-term plasticity
//! learns nothing: its list is empty.

use sns::NetworkSpec;

use crate::controller::Controller;
use crate::error::PnpError;

/// The names of the learned values of `spec`, in rule order (the order of
/// [`Controller::learned`] and the last columns of `learn`'s `curve.csv`).
pub fn learned_names(spec: &NetworkSpec) -> Vec<String> {
    spec.plasticity.iter().map(|r| r.value_name()).collect()
}

/// `spec` with its learned values set to `values` (in the order of
/// [`learned_names`]) as their start values; every eligibility trace keeps
/// the start value `spec` gives it. Refuses a list of another length, and
/// a value outside its rule's bounds, naming it.
pub fn with_learned(spec: &NetworkSpec, values: &[f64]) -> Result<NetworkSpec, PnpError> {
    let names = learned_names(spec);
    if names.len() != values.len() {
        return Err(PnpError::Learned(format!(
            "{} learned values given for the {} learned values of the network",
            values.len(),
            names.len()
        )));
    }
    if names.is_empty() {
        return Ok(spec.clone());
    }
    let dt = spec.dt.unwrap_or(1.0 / 240.0);
    let net = sns::compile(spec, dt)?;
    let mut state = net.state();
    for (name, &v) in names.iter().zip(values) {
        net.set_learned(&mut state, name, v)?;
    }
    Ok(spec.with_learned(&net, &state)?)
}

impl Controller {
    /// The current learned values (see [`learned_names`]).
    pub fn learned(&self) -> Vec<f64> {
        self.network()
            .learned(self.state())
            .into_iter()
            .map(|(_, v)| v)
            .collect()
    }
}
