//! Errors of the `pnp` crate; each names the parameter and the value.

/// A controller that cannot be built as asked.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PnpError {
    #[error("unknown controller {0:?} (choose position, velocity, modulated or plastic)")]
    UnknownVariant(String),
    #[error("unknown controller parameter {0:?} (known: {known})", known = crate::params::PARAM_NAMES.iter().map(|p| p.0).collect::<Vec<_>>().join(", "))]
    UnknownParam(String),
    #[error("{0:?} is not of the form NAME=VALUE")]
    BadAssignment(String),
    #[error("parameter {name}: {value:?} is not a number")]
    BadValue { name: String, value: String },
    #[error("parameter {name} = {value} is out of range (must be {rule})")]
    OutOfRange {
        name: String,
        value: f64,
        rule: &'static str,
    },
    #[error("the network lacks what the controller needs: {0}")]
    MissingNames(String),
    #[error(
        "the network has inputs the controller does not drive: {0} (it drives {drives})",
        drives = crate::network::INPUTS.join(", ")
    )]
    UnknownInputs(String),
    #[error("cannot read the controller configuration: {0}")]
    Config(String),
    #[error("the controller network has no neuron {0:?}")]
    MissingNeuron(String),
    #[error("learned values: {0}")]
    Learned(String),
    #[error("the controller network does not compile: {0}")]
    Network(#[from] sns::SpecError),
}
