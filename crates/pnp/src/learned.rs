//! The values a network's plasticity rules learn, read out of a running
//! controller and written back into its network description, so that
//! `learn` carries them from one trial to the next (`docs/learning.md`).
//! A network without plastic parameters learns nothing: its list is empty.

use sns::NetworkSpec;

use crate::controller::Controller;
use crate::error::PnpError;

/// The names of the learned parameters of `spec`, in the order of
/// [`Controller::learned`] (the column names of `learn`'s `curve.csv`).
pub fn learned_names(spec: &NetworkSpec) -> Vec<String> {
    let _ = spec;
    Vec::new()
}

/// `spec` with its learned parameters set to `values` (in the order of
/// [`learned_names`]); refuses a list of another length.
pub fn with_learned(spec: &NetworkSpec, values: &[f64]) -> Result<NetworkSpec, PnpError> {
    let names = learned_names(spec);
    if names.len() != values.len() {
        return Err(PnpError::Learned(format!(
            "{} learned values given for the {} learned parameters of the network",
            values.len(),
            names.len()
        )));
    }
    Ok(spec.clone())
}

impl Controller {
    /// The current values of the learned parameters (see [`learned_names`]).
    pub fn learned(&self) -> Vec<f64> {
        Vec::new()
    }
}
