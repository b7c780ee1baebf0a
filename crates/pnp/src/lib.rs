//! # pnp — the hierarchical pick-and-place SNS controller
//!
//! Builds the paper's controller network ([`build`]) in three variants
//! ([`Variant`]): position control, velocity control, and velocity control
//! with modulation of the force neurons by the lift neuron. [`Controller`]
//! only maps an observation to the network's named inputs and its motor
//! neurons to a gantry/closure command: every phase decision is made by
//! neuron dynamics. What a trial's success, attempts and outcome are is
//! [`score`], for the simulated trial and the rig alike; running trials and
//! experiments is the `lab` crate's.

pub mod controller;
pub mod error;
pub mod fuzz;
pub mod learned;
pub mod network;
pub mod params;
pub mod score;
pub mod stiffness;
pub mod stuck;
pub mod touch;

pub use controller::{check_network, inputs, sensed_inputs, Controller, Task};
pub use error::PnpError;
pub use learned::{learned_names, with_learned};
pub use network::{
    build, layer_of, layers, order_inputs, Layer, FORCE_NEURONS, INPUTS, LAYERS, MOTORS, PHASES,
};
pub use params::{ControllerParams, Variant, PARAM_NAMES};
pub use score::{Outcome, Score, Scorer};

/// The default scene and controller parameters: what every result depends
/// on unless a run sets them (digested into a folder's build info).
pub fn defaults() -> (scene::SceneParams, ControllerParams) {
    (scene::SceneParams::default(), ControllerParams::default())
}
