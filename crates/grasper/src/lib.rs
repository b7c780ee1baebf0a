//! The physical world of the paper (its Fig. 1C): an *Aplysia*-inspired soft
//! grasper with three jaws at 120 degrees on a Cartesian gantry, a box on a
//! floor, simulated headless and deterministically in Rapier.
//!
//! This crate is the only one that depends on `rapier3d`. The plain
//! description of the scene (its parameters, the soft-jaw law, the
//! controller's [`Command`] and [`Observation`], the validation errors) lives
//! in the `scene` crate, which has no physics engine, and is re-exported here
//! under the same names. This crate is not a controller: it exposes
//! [`Env::reset`] / [`Env::step`] for one, plus a grip test ([`grip`]) and a
//! scripted pick-and-place ([`scripted`]) for tests and benchmarks.
//!
//! # Construction
//! A kinematic gantry body, rate-limited per axis, carries three dynamic jaw
//! bodies on impulse joints that leave only the radial (jaw travel) axis
//! free. The soft pad is the jaw's own force-based position servo: target =
//! carrier position, stiffness = secant stiffness of the soft-jaw law
//! [`soft_jaw_force_n`] at the current compression (re-set every step),
//! force capped at `jaw_max_force_n`. Contacts are stiff (300 Hz) with
//! recycling off. One cuboid collider per pad, none on the gantry, and
//! collision groups so the pads test only against the box (never each other
//! or the floor). The box (while no pad touches it) and the jaws fall
//! asleep while they rest and wake when the commands move them or a jaw
//! touches the box ([`sleep`]).
//!
//! # Speed
//! A trial is bound by the physics, and the physics by the jaw joints and
//! the contacts. These choices keep both small:
//! - The jaw bodies lock their own rotations
//!   (`RigidBodyBuilder::lock_rotations`: infinite angular inertia), so the
//!   joints have no angular constraint rows at all: each keeps only its two
//!   linear locks plus the limit and the motor on the travel axis. Since the
//!   gantry is kinematic and never turns, this is the constraint of a
//!   prismatic joint without the three angular locks it would solve every
//!   substep.
//! - The solver runs 2 substeps per 1/240 s step
//!   (`SceneParams::solver_iterations`). Every physics test holds at 2. The
//!   stalled vertical axis then sees a softer pads-box-floor chain, so it
//!   assumes 1.5e5 N/m for it (see `stall_stiffness_n_m` in `env.rs`). One
//!   substep would change the grasp of the heaviest boxes, which the static
//!   slip test does not see.
//!
//! - Resting bodies sleep ([`sleep`]): the box rests on the floor for most
//!   of a trial (while the gantry travels to it, and once it is placed) and
//!   the jaws rest with a resting gantry, and Rapier skips what sleeps.
//!   This cuts a scripted trial's time by about a third; with [`Env::set_sleeping`]
//!   `(false)` the scene is the one from before, bit for bit.
//! - Steps in which no pad can touch the box fly ([`flight`]): while every
//!   pad stays apart from the box over the step, the jaws' servos are
//!   integrated here and the jaws are out of Rapier, which steps the box
//!   alone while it is awake and nothing while it sleeps or rests (a box
//!   resting for 0.6 s is paused while they fly). About 70 % of a
//!   closed-loop trial's steps fly; with
//!   [`Env::set_free_flight`]`(false)` Rapier solves every step.
//! - No continuous collision detection pass: nothing moves fast enough to
//!   tunnel.
//!
//! Reduced-coordinate (multibody) jaws cannot carry the servo pads in
//! rapier3d 0.36: a kinematic multibody root does not follow its kinematic
//! target, and a fixed root with a kinematic gantry joint fails as soon as a
//! jaw joint has a motor or limit. See docs/performance.md for the
//! measurements behind these choices.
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

mod body_yield;
mod env;
pub mod flight;
pub mod grip;
mod pad;
pub mod scripted;
mod touch;

pub use touch::TOUCH_READINGS;
pub mod sleep;

pub use env::Env;
pub use scene::{
    soft_jaw_compression_m, soft_jaw_force_n, soft_jaw_secant_stiffness_n_m,
    soft_jaw_stiffness_n_m, zero_root_mm, Command, GrasperError, Observation, SceneBase,
    SceneConfig, SceneParamInfo, SceneParams, SCENE_PARAMS,
};

/// The commonly used names in one import.
pub mod prelude {
    pub use crate::grip::{GripReport, GripTest};
    pub use crate::scripted::ScriptedOutcome;
    pub use crate::Env;
    pub use scene::prelude::*;
}
