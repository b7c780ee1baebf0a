//! # sns — Synthetic Nervous Systems with time-history-dependent modulation
//!
//! Description, compilation and stepping of networks of normalized
//! non-spiking neurons (the paper's Eqs 1-11, R = 1):
//!
//! - [`NetworkSpec`]: plain, validated, serializable data (neurons,
//!   synapses, modulatory links, inputs), read from and written to TOML;
//! - [`compile`] checks a spec once and lays it out as one sparse matrix
//!   over the columns `[y; x]` (inputs are entries like synapses), its
//!   numbers in [`Params`]; [`Network::refresh`] recomputes what the step
//!   derives from them (training calls it after each update);
//! - [`Network::step_batch`] advances a [`BatchState`] (states stored
//!   neuron-major, `h[i * len + k]`) by one time step, infallibly and
//!   without allocating; [`Network::step`] is the same kernel on a
//!   [`State`], a batch of one; f64 throughout, with an opt-in
//!   [`Storage::F32`] of the entries' `w` and `v` for large networks;
//! - [`subnet`]: functional subnetworks built from the function they perform;
//! - [`io`]: the input and recording CSV formats;
//! - `bench` (cargo feature `bench`): random networks for benchmarks.
//!
//! The layout and the kernel are described in [`network`].
//!
//! It does not know about grasping: the pick-and-place controller lives in
//! the `pnp` crate and only produces a [`NetworkSpec`].
//!
//! ```
//! use sns::{compile, NetworkSpec, NeuronSpec};
//! let mut spec = NetworkSpec::default();
//! spec.add_neuron(NeuronSpec::new("n", 0.1));
//! spec.add_input("x", "n", 1.0);
//! let net = compile(&spec, 0.01).unwrap();
//! let mut s = net.state();
//! net.step(&mut s, &[0.5]);
//! // h_1 = z * 0.5 with z = dt / (tau + dt) = 1/11
//! assert!((s.h()[0] - 0.5 / 11.0).abs() < 1e-15);
//! ```

#[cfg(feature = "bench")]
pub mod bench;
pub mod channels;
mod channels_check;
pub mod error;
pub mod fuzz;
pub mod io;
pub mod network;
pub mod plasticity;
mod rules;
pub mod spec;
pub mod spiking;
mod spiking_check;
pub mod subnet;
mod validate;

pub use channels::{ChannelSpec, ElectricalSpec, GateSpec, Integrator};
pub use error::{CsvError, CsvFault, FileError, ItemRef, SpecError, StateError};
pub use network::{
    compile, delay_steps, BatchState, ModRowView, Network, Params, RowView, State, Storage, Var,
};
pub use plasticity::{PlasticParam, PlasticitySpec, ShortTermSpec};
pub use spec::{InputSpec, ModulationSpec, ModulatorySpec, NetworkSpec, NeuronSpec, SynapseSpec};
pub use spiking::{SpikeSpec, SpikingSynapseSpec};
