//! The grasper's world as plain data: the scene parameters of the paper's
//! Fig. 1C ([`SceneParams`], with their defaults, validation and the table
//! of parameters settable by name), the soft-jaw force law of the pads
//! ([`soft_jaw_force_n`] and its relatives), and the controller's interface
//! to the grasper ([`Command`] in, [`Observation`] out).
//!
//! Nothing here touches a physics engine: a controller or a hardware rig
//! depends on this crate alone, and only the simulated scene (`grasper`,
//! which re-exports everything here) brings in Rapier. See docs/scene.md
//! for the scene itself.
//!
//! ```
//! use scene::{soft_jaw_force_n, SceneParams};
//! let p = SceneParams::default();
//! assert!(p.validate().is_ok());
//! assert!(soft_jaw_force_n(p.pressure_psi, 0.005) > 5.0);
//! ```

mod actuators;
mod bases;
mod config;
mod error;
mod interface;
mod named;
mod params;
mod soft_jaw;

pub use actuators::{lag_step, servo_axis_step};
pub use bases::{SceneBase, HARDWARE_JAW_FRICTION, HARDWARE_PAD_PSI, HARDWARE_PAD_PSI_MAX};
pub use config::SceneConfig;
pub use error::{check, GrasperError, Rule};
pub use interface::{Command, Observation};
pub use named::{SceneParamInfo, SCENE_PARAMS};
pub use params::{SceneParams, JAW_ANGLES_RAD, PAD_PSI_MIN};
pub use soft_jaw::{
    soft_jaw_compression_m, soft_jaw_force_n, soft_jaw_secant_stiffness_n_m,
    soft_jaw_stiffness_n_m, zero_root_mm, SoftJawLaw,
};

/// The commonly used names in one import.
pub mod prelude {
    pub use crate::{soft_jaw_force_n, Command, GrasperError, Observation, SceneParams};
}
