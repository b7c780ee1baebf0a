//! Which scene parameters a calibration may fit, their search ranges, and
//! the one function that turns a starting scene and a set of named values
//! into the model a replay runs ([`replay_model`]).

use scene::SceneParams;

use crate::error::RigError;
use crate::rig_scene::{RigScene, SensorModel};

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

/// The rig-side parameters (`docs/scene.md`) that are not fields of
/// [`SceneParams`] in this build and live in [`SensorModel`].
const SENSOR_NAMES: &[&str] = &[
    "gantry_accel_m_s2",
    "muscle_tau_s",
    "muscle_full_psi",
    "pad_psi_per_n",
    "pad_offset_psi",
    "pad_noise_psi",
];

/// The model a replay runs: the scene's physics and the rig's servo,
/// closure muscle and pad sensors.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayModel {
    pub scene: SceneParams,
    pub sensors: SensorModel,
}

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

/// Sets one named value on a replay model, validating it.
fn set_value(m: &mut ReplayModel, name: &str, v: f64) -> Result<(), RigError> {
    if SENSOR_NAMES.contains(&name) {
        let ok = v.is_finite()
            && if name == "pad_offset_psi" || name == "pad_noise_psi" {
                v >= 0.0
            } else {
                v > 0.0
            };
        if !ok {
            return Err(RigError::param(name, v, "must be finite and > 0"));
        }
        let s = &mut m.sensors;
        match name {
            "gantry_accel_m_s2" => s.accel_mm_s2 = 1000.0 * v,
            "muscle_tau_s" => s.muscle_tau_s = v,
            "muscle_full_psi" => s.muscle_full_psi = v,
            "pad_psi_per_n" => s.pad_psi_per_n = v,
            "pad_offset_psi" => s.offset_psi = v,
            _ => s.noise_psi = v,
        }
        return Ok(());
    }
    match m.scene.set_named(name, v) {
        Some(r) => r?,
        None => return Err(RigError::param(name, v, "is not a scene parameter")),
    }
    if name == "gantry_max_speed_m_s" {
        m.sensors.feed_max_mm_s = 1000.0 * v;
    }
    Ok(())
}

/// The value of a named parameter in a replay model.
pub fn get_value(m: &ReplayModel, name: &str) -> Option<f64> {
    let s = &m.sensors;
    Some(match name {
        "gantry_accel_m_s2" => s.accel_mm_s2 / 1000.0,
        "muscle_tau_s" => s.muscle_tau_s,
        "muscle_full_psi" => s.muscle_full_psi,
        "pad_psi_per_n" => s.pad_psi_per_n,
        "pad_offset_psi" => s.offset_psi,
        "pad_noise_psi" => s.noise_psi,
        _ => return m.scene.get_named(name),
    })
}

/// Where a calibration starts: a rig scene and the values a scene config
/// sets on it.
#[derive(Debug, Clone, PartialEq)]
pub struct StartScene {
    pub scene: RigScene,
    pub values: Vec<(String, f64)>,
}

/// The replay model of a run with an object of `mass_g`: the start scene,
/// its config's values, then the candidate's `values`. The only place a
/// replay model is built.
pub fn replay_model(
    start: &StartScene,
    mass_g: f64,
    values: &[(&str, f64)],
) -> Result<ReplayModel, RigError> {
    let mut m = ReplayModel {
        scene: start.scene.scene_params(mass_g)?,
        sensors: start.scene.sensors(),
    };
    for (n, v) in &start.values {
        set_value(&mut m, n, *v)?;
    }
    for (n, v) in values {
        set_value(&mut m, n, *v)?;
    }
    Ok(m)
}

/// Reads a scene config (`base = "hardware"` and a `[scene]` table of
/// NAME = VALUE), every value checked on the base scene.
pub fn read_scene_config(path: &std::path::Path) -> Result<StartScene, RigError> {
    let err = |message: String| RigError::File {
        path: path.to_path_buf(),
        message,
    };
    let text = std::fs::read_to_string(path).map_err(|e| err(e.to_string()))?;
    let doc: toml::Table = text
        .parse()
        .map_err(|e: toml::de::Error| err(e.to_string()))?;
    let base = match doc.get("base") {
        Some(toml::Value::String(s)) => RigScene::parse(s).map_err(|e| err(e.to_string()))?,
        Some(v) => return Err(err(format!("base = {v}: must be \"hardware\" or \"sim\""))),
        None => RigScene::Hardware,
    };
    for k in doc.keys() {
        if k != "base" && k != "scene" {
            return Err(err(format!(
                "unknown key {k:?} (expected base and [scene])"
            )));
        }
    }
    let mut values = Vec::new();
    if let Some(t) = doc.get("scene") {
        let t = t
            .as_table()
            .ok_or_else(|| err("scene must be a table".into()))?;
        for (k, v) in t {
            let x = v
                .as_float()
                .or_else(|| v.as_integer().map(|i| i as f64))
                .ok_or_else(|| err(format!("[scene] {k} = {v}: not a number")))?;
            values.push((k.clone(), x));
        }
    }
    let start = StartScene {
        scene: base,
        values,
    };
    replay_model(&start, start.scene.default_mass_g(), &[])
        .map_err(|e| err(format!("[scene]: {e}")))?;
    Ok(start)
}

/// The text of a scene config: `base` and the `[scene]` table of the start
/// scene's values with `fitted` over them, loadable by `--scene-config`.
pub fn scene_config_text(start: &StartScene, fitted: &[(&str, f64)]) -> String {
    let mut t = format!(
        "# Written by snsgrasp rig calibrate.\nbase = \"{}\"\n\n[scene]\n",
        start.scene.name()
    );
    let mut all: Vec<(String, f64)> = start.values.clone();
    for (n, v) in fitted {
        all.retain(|(m, _)| m != n);
        all.push(((*n).to_string(), *v));
    }
    for (n, v) in all {
        t.push_str(&format!("{n} = {v:?}\n"));
    }
    t
}
