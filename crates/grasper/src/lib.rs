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
//! bodies on impulse joints that leave only the radial (jaw travel) axis
//! free. The soft pad is the jaw's own force-based position servo: target =
//! carrier position, stiffness = secant stiffness of the soft-jaw law
//! [`soft_jaw_force_n`] at the current compression (re-set every step),
//! force capped at `jaw_max_force_n`. Contacts are stiff (300 Hz) with
//! recycling off.
//!
//! # Speed (issue 14)
//! A trial is bound by the physics, and the physics was bound by the jaw
//! joints: a profile of the scripted trial had Rapier's joint constraints at
//! about half the time, most of it in the three angular locks of each
//! prismatic joint (`lock_angular`, quaternion error terms, constraint
//! finalisation, once per substep). The jaw bodies therefore lock their own
//! rotations (`RigidBodyBuilder::lock_rotations`: infinite angular inertia,
//! no constraint rows at all), and each joint keeps only its two linear
//! locks plus the limit and the motor on the travel axis. Since the gantry is
//! kinematic and never turns, this is the same constraint as the prismatic
//! joint; it cut the scripted trial about 3.3x (`snsgrasp bench grasper
//! --trials 5`, three interleaved rounds against the old build: medians
//! 128-171 ms before, 38-55 ms after). Every physics test holds unchanged;
//! the golden digest was re-recorded (different floats).
//!
//! Second, the solver runs 2 substeps per 1/240 s step instead of 4
//! (`SceneParams::solver_iterations`): every physics test holds, and the
//! default experiment's CPU time fell from 60 s to 38 s (1,980 trials,
//! `/usr/bin/time`, same window). What it costs: the stalled vertical axis
//! sees a softer pads-box-floor chain, so its assumed stiffness went from
//! 1e7 to 1.5e5 N/m (else it hunts between 0 and several times its limit; see
//! `stall_stiffness_n_m` in `env.rs`), and the modulated controller drops a
//! few more heavy boxes (Table 1: 88.3 % at 4 substeps, 86.2 % at 2).
//!
//! Both together, against the construction before (same window, load 7-8
//! on the 2 cores): the default experiment took 152.9 s of CPU before and
//! 37.9 s after (19 ms per trial), and the scripted trial runs about 3.9x
//! faster than `bench/pybullet_pick_place.py` (`bench/grasper_vs_pybullet.py`,
//! median of three runs of 3 rounds).
//!
//! Measured and not kept:
//! - 1 substep: 30 s of CPU for the experiment and the physics tests hold
//!   (with the stall stiffness above), but the modulated controller then
//!   drops twice as many of the heaviest boxes (82.0 %): a change of the
//!   physics the static slip test does not see.
//! - No stabilisation pass (`num_internal_stabilization_iterations = 0`, at 4 substeps):
//!   about 10 % faster, fails the slip thresholds.
//! - Multibody (reduced-coordinate) jaws: a kinematic multibody root does
//!   not follow its kinematic target, and a fixed root with a kinematic
//!   3-DOF gantry joint panics in rapier3d 0.36.1 as soon as a jaw joint has
//!   a motor or limit (`LU solve matrix dimension mismatch` in
//!   `unit_joint_motor_constraint`), so it cannot carry the servo pads.
//! - Smaller contact prediction distance (0.002 m), CCD off
//!   (`max_ccd_substeps = 0`), no joint limits: each within the noise
//!   (< 10 %) of one interleaved A/B window, not worth a physics change.
//!
//! Already in place before: one cuboid collider per pad, none on the
//! gantry, and collision groups so the pads test only against the box
//! (never each other or the floor). Nothing sleeps: the jaws are jointed
//! to a moving gantry, and the box rests only while the gantry travels to it.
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
pub mod grip;
pub mod scripted;

pub use env::Env;
pub use scene::{
    soft_jaw_compression_m, soft_jaw_force_n, soft_jaw_secant_stiffness_n_m,
    soft_jaw_stiffness_n_m, zero_root_mm, Command, GrasperError, Observation, SceneParamInfo,
    SceneParams, SCENE_PARAMS,
};

/// The commonly used names in one import.
pub mod prelude {
    pub use crate::grip::{GripReport, GripTest};
    pub use crate::scripted::ScriptedOutcome;
    pub use crate::Env;
    pub use scene::prelude::*;
}
