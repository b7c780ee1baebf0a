//! # rig — the hardware path
//!
//! The controller of the paper on a physical (or virtual) grasper: the rig
//! protocol ([`frame`], `docs/rig-protocol.md`), its transports ([`link`]),
//! the host's fixed-rate loop with Eq 12 and watchdogs ([`runner`]), a
//! virtual rig serving the Rapier scene over the protocol ([`virtual_rig`]),
//! and the paper's hardware trials ([`experiment`]).
//!
//! The controller is the `pnp` network: this crate only maps the rig's
//! readings to the network's inputs (Eq 12) and its motor neurons to
//! commands, through `pnp::Controller::step_sensed`.

pub mod error;
pub mod experiment;
pub mod frame;
pub mod fuzz;
pub mod link;
pub mod runner;
pub mod scene;
pub mod virtual_rig;

pub use error::{DecodeError, RigError};
pub use frame::{decode, encode, Body, Frame, Role, SeqTracker, SeqVerdict, Status};
pub use link::{
    Address, Direction, Fate, FaultLink, FaultParams, FrameKey, Link, MemoryLink, Received,
    SerialLink, UdpLink,
};
pub use runner::{replay, run_trial, write_trial, HostParams, RigSummary, RigTrial, Session};
pub use scene::RigScene;
pub use virtual_rig::{VirtualParams, VirtualRig};
