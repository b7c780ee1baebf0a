//! # pnp — the hierarchical pick-and-place SNS controller
//!
//! Builds the paper's controller network ([`build`]) in three variants
//! ([`Variant`]): position control, velocity control, and velocity control
//! with modulation of the force neurons by the lift neuron. [`Controller`]
//! only maps an observation to the network's named inputs and its motor
//! neurons to a gantry/closure command: every phase decision is made by
//! neuron dynamics. Trials, metrics and files live in the `lab` crate.

pub mod controller;
pub mod error;
pub mod fuzz;
pub mod network;
pub mod params;

pub use controller::{check_network, inputs, sensed_inputs, Controller, Task};
pub use error::PnpError;
pub use network::{build, FORCE_NEURONS, INPUTS, MOTORS, PHASES};
pub use params::{ControllerParams, Variant, PARAM_NAMES};
