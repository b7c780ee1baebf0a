//! Which scene parameters a calibration may fit, their search ranges, and
//! the one function that turns a starting scene and a set of named values
//! into the scene a replay runs ([`replay_scene`]).

use scene::{SceneBase, SceneConfig, SceneParams};

use crate::error::RigError;

/// A parameter a calibration can fit and the box its search stays in (in
/// the parameter's own units). The box is wider than any plausible rig and
/// inside the scene's validation rules; a starting value outside it is
/// refused.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fittable {
    pub name: &'static str,
    pub lower: f64,
    pub upper: f64,
}

const fn fit(name: &'static str, lower: f64, upper: f64) -> Fittable {
    Fittable { name, lower, upper }
}

/// The fittable parameters: the physics a log can show (friction, pad
/// stiffness, jaw and gantry dynamics) and the rig's servo, muscle and pad
/// sensor gain.
pub const FITTABLE: &[Fittable] = &[
    fit("jaw_friction", 0.05, 2.0),
    fit("object_friction", 0.05, 2.0),
    fit("floor_friction", 0.05, 2.0),
    fit("pressure_psi", 1.0, 5.0),
    fit("jaw_max_force_n", 0.5, 30.0),
    fit("jaw_max_speed_m_s", 0.005, 1.0),
    fit("jaw_mass_kg", 0.005, 0.5),
    fit("jaw_damping_ratio", 0.1, 5.0),
    fit("gantry_max_speed_m_s", 0.005, 0.5),
    fit("gantry_z_max_force_n", 1.0, 200.0),
    fit("contact_frequency_hz", 30.0, 1000.0),
    fit("contact_damping_ratio", 0.2, 20.0),
    fit("gantry_accel_m_s2", 0.05, 10.0),
    fit("muscle_tau_s", 0.01, 2.0),
    fit("muscle_full_psi", 1.0, 30.0),
    fit("pad_psi_per_n", 0.005, 0.2),
];

/// Settable parameters a calibration does not fit, and why.
pub const FIXED: &[(&str, &str)] = &[
    ("box_x_m", "the object's size is measured, not fitted"),
    ("box_y_m", "the object's size is measured, not fitted"),
    ("box_z_m", "the object's size is measured, not fitted"),
    ("start_x_m", "the task's points are measured, not fitted"),
    ("start_y_m", "the task's points are measured, not fitted"),
    ("target_x_m", "the task's points are measured, not fitted"),
    ("target_y_m", "the task's points are measured, not fitted"),
    ("grasp_z_m", "the task's points are measured, not fitted"),
    (
        "jaw_travel_m",
        "the grasper's geometry is measured, not fitted",
    ),
    (
        "jaw_open_radius_m",
        "the grasper's geometry is measured, not fitted",
    ),
    ("gravity_m_s2", "a constant of the place, not of the rig"),
    (
        "pad_offset_psi",
        "each run's pad offsets are estimated from its zeroing ticks",
    ),
    (
        "pad_noise_psi",
        "the replay is noise-free; the noise shows in the residual, not in a fit",
    ),
    (
        "psi_quantum",
        "the sensor's count is a datasheet value (0.0023 psi)",
    ),
];

/// The fittable entry of `name`, or an error naming it: unknown names and
/// fixed ones (with the reason) are refused.
pub fn fittable(name: &str) -> Result<Fittable, RigError> {
    if let Some(f) = FITTABLE.iter().find(|f| f.name == name) {
        return Ok(*f);
    }
    if let Some((_, why)) = FIXED.iter().find(|(n, _)| *n == name) {
        return Err(RigError::param(
            "--fit",
            name,
            &format!("is fixed in a calibration: {why}"),
        ));
    }
    let names: Vec<&str> = FITTABLE.iter().map(|f| f.name).collect();
    Err(RigError::param(
        "--fit",
        name,
        &format!(
            "is not a scene parameter that can be fitted (one of: {})",
            names.join(", ")
        ),
    ))
}

/// Where a calibration starts: a scene base and the values a scene config
/// sets on it (the same file `--scene-config` reads and `scene.toml` is).
pub type StartScene = SceneConfig;

/// The scene a replay runs for a run with an object of `mass_g`: the start
/// scene (its base, `default` if it names none, and its values), then the
/// candidate's `values`, each set by name and validated as `--scene-set`
/// validates it. The only place a replay's scene is built; the rig's
/// models (servo, muscle lag, pad sensors) are its fields, as the virtual
/// rig serves them.
pub fn replay_scene(
    start: &StartScene,
    default: SceneBase,
    mass_g: f64,
    values: &[(&str, f64)],
) -> Result<SceneParams, RigError> {
    let mut cfg = start.clone();
    for (n, v) in values {
        cfg.set.insert((*n).to_string(), *v);
    }
    Ok(cfg.params_with_mass(default, mass_g)?)
}

/// Reads a scene config (`base` and a `[scene]` table of NAME = VALUE),
/// every value checked on the base scene; a file without a base starts
/// from `default`.
pub fn read_scene_config(
    path: &std::path::Path,
    default: SceneBase,
) -> Result<StartScene, RigError> {
    let mut cfg = SceneConfig::read(path)?;
    cfg.base = Some(cfg.base_or(default));
    Ok(cfg)
}

/// The scene config of the start scene with `fitted` over its values,
/// loadable by `--scene-config`.
pub fn fitted_config(start: &StartScene, fitted: &[(&str, f64)]) -> StartScene {
    let mut cfg = start.clone();
    for (n, v) in fitted {
        cfg.set.insert((*n).to_string(), *v);
    }
    cfg
}
