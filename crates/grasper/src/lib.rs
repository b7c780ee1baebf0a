//! The physical world of the paper (its Fig. 1C): an *Aplysia*-inspired soft
//! grasper with three jaws at 120 degrees on a Cartesian gantry, a box on a
//! floor, simulated headless and deterministically in Rapier.
//!
//! This crate is the only one that depends on `rapier3d`. It is not a
//! controller: it exposes [`Env::reset`] / [`Env::step`] for one, plus a
//! grip test ([`grip`]) and a scripted pick-and-place ([`scripted`]) for tests
//! and benchmarks.
//!
//! # Construction
//! A kinematic gantry body, rate-limited per axis, carries three dynamic jaw
//! bodies on impulse prismatic joints. The soft pad is the jaw's own
//! force-based position servo: target = carrier position, stiffness =
//! secant stiffness of the soft-jaw law [`soft_jaw_force_n`] at the current
//! compression (re-set every step), force capped at `jaw_max_force_n`.
//! Contacts are stiff (300 Hz) with recycling off.
//!
//! # Friction
//! Every collider uses `CoefficientCombineRule::Multiply`: jaw-box friction
//! is `jaw_friction x object_friction` (1.0 x 0.5 = 0.5 by default, as in
//! PyBullet), box-floor friction is `object_friction x floor_friction`.
//!
//! ```
//! use grasper::{Command, Env, SceneParams};
//! let mut env = Env::new(SceneParams::default()).unwrap();
//! let obs = env.reset(1);
//! let obs2 = env.step(&Command { gantry_m: [0.0, 0.0, -0.01], closure_m: 0.0 });
//! assert!(obs2.time_s > obs.time_s);
//! ```

mod env;
mod error;
pub mod grip;
mod params;
pub mod scripted;
mod soft_jaw;

pub use env::{Command, Env, Observation};
pub use error::GrasperError;
pub use params::{SceneParamInfo, SceneParams, SCENE_PARAMS};
pub use soft_jaw::{
    soft_jaw_compression_m, soft_jaw_force_n, soft_jaw_secant_stiffness_n_m,
    soft_jaw_stiffness_n_m, zero_root_mm,
};

/// The commonly used names in one import.
pub mod prelude {
    pub use crate::grip::{GripReport, GripTest};
    pub use crate::scripted::ScriptedOutcome;
    pub use crate::{soft_jaw_force_n, Command, Env, GrasperError, Observation, SceneParams};
}
