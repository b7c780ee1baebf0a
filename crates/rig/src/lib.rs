//! # rig — the hardware path
//!
//! The controller of the paper on a physical (or virtual) grasper: the rig
//! protocol ([`frame`]: the frames' bodies; [`wire`]: version 2's lines with
//! their session and MAC; [`gate`]: which host a rig obeys;
//! `docs/rig-protocol.md`), its transports ([`link`]),
//! the host's fixed-rate loop with Eq 12 and watchdogs ([`runner`]), the
//! scenes a rig stands for and its sensor model ([`rig_scene`]), a virtual
//! rig serving the Rapier scene over the protocol (`virtual_rig`), and the
//! paper's hardware trials ([`experiment`]); `docs/rig.md` describes them.
//!
//! The controller is the `pnp` network: this crate only maps the rig's
//! readings to the network's inputs (Eq 12) and its motor neurons to
//! commands, through `pnp::Controller::step_sensed`.
//!
//! The virtual rig is the only part that needs a physics engine: it is
//! behind the default cargo feature `virtual` (grasper and Rapier). Without
//! it the crate drives physical rigs only, and asking for a virtual rig
//! (`RigTarget::Virtual`) is a [`RigError::Feature`].

#[cfg(feature = "virtual")]
pub mod address;
pub mod calibrate;
pub mod error;
pub mod experiment;
pub mod frame;
pub mod fuzz;
pub mod gate;
pub mod legacy;
pub mod link;
pub mod live;
pub mod rig_scene;
pub mod runner;
#[cfg(feature = "virtual")]
pub mod virtual_rig;
pub mod wire;

pub use address::{Address, DEFAULT_BAUD};
pub use error::{DecodeError, MacFault, RigError};
pub use frame::{decode, encode, Body, Frame, Role, SeqTracker, SeqVerdict, Status};
pub use link::{
    Direction, Fate, FaultLink, FaultParams, FrameKey, Link, MemoryLink, Received, SerialLink,
    UdpLink,
};
pub use rig_scene::RigScene;
pub use runner::{
    replay, run_trial, run_trial_logged, write_trial, HostParams, RigSummary, RigTrial, Session,
};
#[cfg(feature = "virtual")]
pub use virtual_rig::{run_lockstep_trial, VirtualParams, VirtualRig};
pub use wire::{Key, Sealed, SessionId, Wire};
