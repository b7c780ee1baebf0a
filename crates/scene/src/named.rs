//! The scene parameters settable by name: one flat name per number, the
//! same in `--scene-set NAME=VALUE`, a config file's `[scene]` table, a
//! swept `--scene-set NAME=V1,V2,...` and Python's `GraspEnv(NAME=...)`.
//! Why flat names and not the fields of [`SceneParams`]: a field such as
//! `object_size_m` holds three numbers, and a name must carry one value on
//! a command line, in a TOML table and as a column of `trials.csv`.
//! docs/scene.md lists them.

use crate::error::GrasperError;
use crate::params::{SceneParams, JAW_ANGLES_RAD};

/// One scene parameter settable by name: its name, unit, valid range (at
/// the defaults of the others, where it depends on them) and meaning.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SceneParamInfo {
    pub name: &'static str,
    pub unit: &'static str,
    pub range: &'static str,
    pub meaning: &'static str,
}

const fn info(
    name: &'static str,
    unit: &'static str,
    range: &'static str,
    meaning: &'static str,
) -> SceneParamInfo {
    SceneParamInfo {
        name,
        unit,
        range,
        meaning,
    }
}

/// The scene parameters settable by name, in listing order. The box mass
/// and the sensor noise are not here: they are set per trial (`--mass`,
/// `--noise`, the experiment's mass ranges).
pub const SCENE_PARAMS: &[SceneParamInfo] = &[
    info(
        "object_friction",
        "",
        ">= 0",
        "friction coefficient of the box; jaw-box friction = jaw_friction x this",
    ),
    info(
        "jaw_friction",
        "",
        ">= 0",
        "friction coefficient of the jaw pads (combined by multiplication)",
    ),
    info(
        "floor_friction",
        "",
        ">= 0",
        "friction coefficient of the floor; box-floor friction = object_friction x this",
    ),
    info(
        "box_x_m",
        "m",
        "(0, 0.0912): the box fits between the open jaws",
        "box size along x",
    ),
    info(
        "box_y_m",
        "m",
        "(0, 0.0828): the box fits between the open jaws",
        "box size along y",
    ),
    info("box_z_m", "m", "> 0", "box height"),
    info(
        "start_x_m",
        "m",
        "finite",
        "box start x on the floor (gantry frame)",
    ),
    info(
        "start_y_m",
        "m",
        "finite",
        "box start y on the floor (gantry frame)",
    ),
    info(
        "target_x_m",
        "m",
        "finite",
        "place target x on the floor (gantry frame)",
    ),
    info(
        "target_y_m",
        "m",
        "finite",
        "place target y on the floor (gantry frame)",
    ),
    info(
        "grasp_z_m",
        "m",
        "< 0 (below home)",
        "gantry z at which the pad centres are level with the box centre",
    ),
    info(
        "pressure_psi",
        "psi",
        "(0, 10]",
        "jaw pad pressure; sets the pad stiffness (about 1 kN/m at 2.5 psi)",
    ),
    info("gravity_m_s2", "m/s²", ">= 0", "gravitational acceleration"),
    info(
        "jaw_max_force_n",
        "N",
        "> 0",
        "force limit of each jaw carrier; bounds the mass the jaws can hold",
    ),
    info(
        "jaw_max_speed_m_s",
        "m/s",
        "> 0",
        "speed limit of each jaw carrier",
    ),
    info(
        "jaw_travel_m",
        "m",
        "(0, 0.0456): < jaw_open_radius_m",
        "jaw travel from open (0) to fully closed",
    ),
    info(
        "jaw_open_radius_m",
        "m",
        "> 0.028: > jaw_travel_m, and the box fits",
        "distance from the grasper axis to a jaw face at zero travel",
    ),
    info(
        "jaw_mass_kg",
        "kg",
        "> 0",
        "mass of each jaw body (pad and carrier face)",
    ),
    info(
        "jaw_damping_ratio",
        "",
        ">= 0",
        "damping ratio of each jaw's servo spring (1 = critical)",
    ),
    info(
        "gantry_max_speed_m_s",
        "m/s",
        "> 0",
        "gantry speed limit per axis",
    ),
    info(
        "gantry_z_max_force_n",
        "N",
        "> 0",
        "force at which the vertical axis stalls pushing onto the floor",
    ),
    info(
        "contact_frequency_hz",
        "Hz",
        "> 0",
        "natural frequency of the contact constraints",
    ),
    info(
        "contact_damping_ratio",
        "",
        "> 0",
        "damping ratio of the contact constraints",
    ),
    info(
        "gantry_accel_m_s2",
        "m/s²",
        "[0, 100] (0 = no limit)",
        "acceleration limit of each gantry axis (a G-code planner's ramp)",
    ),
    info(
        "muscle_tau_s",
        "s",
        "[0, 10] (0 = no lag)",
        "time constant of the closure muscle: the jaws follow the commanded closure as a first-order lag",
    ),
    info(
        "muscle_full_psi",
        "psi",
        "(0, 30]",
        "closure-muscle pressure at full closure (a rig's reading)",
    ),
    info(
        "pad_psi_per_n",
        "psi/N",
        "(0, 1]",
        "pad pressure rise per newton of contact force (a rig's reading)",
    ),
    info(
        "pad_offset_psi",
        "psi",
        "[0, 1]",
        "each pad sensor's offset, drawn uniformly in +-this at a reset (a rig's reading)",
    ),
    info(
        "pad_noise_psi",
        "psi",
        "[0, 1]",
        "standard deviation of the noise of one pressure sample (a rig's reading)",
    ),
    info(
        "psi_quantum",
        "psi",
        "(0, 0.1]",
        "one count of the pressure sensors; readings are rounded to it (a rig's reading)",
    ),
    info(
        "pad_tau_s",
        "s",
        "[0, 10] (0 = no lag)",
        "time constant of the pads' cavity pressure when a controller commands it",
    ),
    info(
        "pad_psi_max",
        "psi",
        "[1, 10]: where the soft-jaw law is valid",
        "highest pad pressure a controller can command (the lowest is 1 psi)",
    ),
    info(
        "muscle_vent_tau_s",
        "s",
        "[0, 60] (0 = muscle_tau_s)",
        "time constant of the closure muscle while it deflates (the jaws opening)",
    ),
    info(
        "grasper_z_yield_m",
        "m",
        "[0, 0.1] (0 = rigid)",
        "vertical give of the soft grasper's body: a stalled z axis's carriage still moves on by up to this",
    ),
    info(
        "touch_sensors",
        "",
        "0 or 1",
        "contact sensors on the jaws' top and outer faces (1 = fitted)",
    ),
    info(
        "touch_noise_n",
        "N",
        "[0, 10]",
        "standard deviation of the noise of one touch-sensor reading",
    ),
];

impl SceneParams {
    /// The number a settable name stands for, and the name
    /// [`SceneParams::validate`] gives it in its errors.
    fn named_slot(&mut self, name: &str) -> Option<(&mut f64, &'static str)> {
        Some(match name {
            "object_friction" => (&mut self.object_friction, "object_friction"),
            "jaw_friction" => (&mut self.jaw_friction, "jaw_friction"),
            "floor_friction" => (&mut self.floor_friction, "floor_friction"),
            "box_x_m" => (&mut self.object_size_m[0], "object_size_m[0]"),
            "box_y_m" => (&mut self.object_size_m[1], "object_size_m[1]"),
            "box_z_m" => (&mut self.object_size_m[2], "object_size_m[2]"),
            "start_x_m" => (&mut self.object_start_m[0], "object_start_m[0]"),
            "start_y_m" => (&mut self.object_start_m[1], "object_start_m[1]"),
            "target_x_m" => (&mut self.target_m[0], "target_m[0]"),
            "target_y_m" => (&mut self.target_m[1], "target_m[1]"),
            "grasp_z_m" => (&mut self.grasp_z_m, "grasp_z_m"),
            "pressure_psi" => (&mut self.pressure_psi, "pressure_psi"),
            "gravity_m_s2" => (&mut self.gravity_m_s2, "gravity_m_s2"),
            "jaw_max_force_n" => (&mut self.jaw_max_force_n, "jaw_max_force_n"),
            "jaw_max_speed_m_s" => (&mut self.jaw_max_speed_m_s, "jaw_max_speed_m_s"),
            "jaw_travel_m" => (&mut self.jaw_travel_m, "jaw_travel_m"),
            "jaw_open_radius_m" => (&mut self.jaw_open_radius_m, "jaw_open_radius_m"),
            "jaw_mass_kg" => (&mut self.jaw_mass_kg, "jaw_mass_kg"),
            "jaw_damping_ratio" => (&mut self.jaw_damping_ratio, "jaw_damping_ratio"),
            "gantry_max_speed_m_s" => (&mut self.gantry_max_speed_m_s, "gantry_max_speed_m_s"),
            "gantry_z_max_force_n" => (&mut self.gantry_z_max_force_n, "gantry_z_max_force_n"),
            "contact_frequency_hz" => (&mut self.contact_frequency_hz, "contact_frequency_hz"),
            "contact_damping_ratio" => (&mut self.contact_damping_ratio, "contact_damping_ratio"),
            "gantry_accel_m_s2" => (&mut self.gantry_accel_m_s2, "gantry_accel_m_s2"),
            "muscle_tau_s" => (&mut self.muscle_tau_s, "muscle_tau_s"),
            "muscle_full_psi" => (&mut self.muscle_full_psi, "muscle_full_psi"),
            "pad_psi_per_n" => (&mut self.pad_psi_per_n, "pad_psi_per_n"),
            "pad_offset_psi" => (&mut self.pad_offset_psi, "pad_offset_psi"),
            "pad_noise_psi" => (&mut self.pad_noise_psi, "pad_noise_psi"),
            "psi_quantum" => (&mut self.psi_quantum, "psi_quantum"),
            "pad_tau_s" => (&mut self.pad_tau_s, "pad_tau_s"),
            "pad_psi_max" => (&mut self.pad_psi_max, "pad_psi_max"),
            "muscle_vent_tau_s" => (&mut self.muscle_vent_tau_s, "muscle_vent_tau_s"),
            "grasper_z_yield_m" => (&mut self.grasper_z_yield_m, "grasper_z_yield_m"),
            "touch_sensors" => (&mut self.touch_sensors, "touch_sensors"),
            "touch_noise_n" => (&mut self.touch_noise_n, "touch_noise_n"),
            _ => return None,
        })
    }

    /// Whether `name` is a [`SCENE_PARAMS`] entry.
    pub fn is_named(name: &str) -> bool {
        SCENE_PARAMS.iter().any(|i| i.name == name)
    }

    /// The value of a [`SCENE_PARAMS`] entry by name; `None` for other names.
    pub fn get_named(&self, name: &str) -> Option<f64> {
        self.clone().named_slot(name).map(|(v, _)| *v)
    }

    /// Sets a [`SCENE_PARAMS`] entry by name and validates the scene; on an
    /// error the previous value is kept, and the error
    /// ([`GrasperError::Setting`]) names `name` and `value` as given, the
    /// limit and the rule. `None` if `name` is not settable.
    pub fn set_named(&mut self, name: &str, value: f64) -> Option<Result<(), GrasperError>> {
        let (slot, field) = self.named_slot(name)?;
        let old = std::mem::replace(slot, value);
        let Err(e) = self.validate() else {
            return Some(Ok(()));
        };
        let rule = self.rule_broken(name, field, &e);
        if let Some((slot, _)) = self.named_slot(name) {
            *slot = old;
        }
        Some(Err(GrasperError::Setting {
            name: name.to_string(),
            value,
            rule,
        }))
    }

    /// The rule that `name` (validated as `field`) broke in `e`, with its
    /// limit where it depends on other parameters (this scene's values).
    fn rule_broken(&self, name: &str, field: &str, e: &GrasperError) -> String {
        let (failed, reason) = match e {
            GrasperError::InvalidParameter { name, reason, .. } => (*name, *reason),
            GrasperError::InvalidCount { name, reason, .. } => (*name, *reason),
            GrasperError::Setting { rule, .. } => return rule.clone(),
            other => return other.to_string(),
        };
        let r = self.jaw_open_radius_m;
        let fits =
            "the box must fit between the open jaws (its extent along each jaw < jaw_open_radius_m";
        match (name, failed) {
            ("jaw_travel_m", "jaw_travel_m") if reason.contains("jaw_open_radius_m") => {
                format!("must be < jaw_open_radius_m = {r} m")
            }
            (_, f) if f == field => reason.to_string(),
            ("box_x_m" | "box_y_m", "object_size_m") => {
                let other = if name == "box_x_m" {
                    "box_y_m"
                } else {
                    "box_x_m"
                };
                format!(
                    "must be < {:.4} m: {fits} = {r} m, at {other} = {} m)",
                    self.box_limit_m(name == "box_x_m"),
                    self.get_named(other).unwrap_or(f64::NAN)
                )
            }
            ("jaw_open_radius_m", _) => format!(
                "must be > {:.4} m: > jaw_travel_m ({} m) and {fits})",
                self.jaw_travel_m
                    .max(self.object_support_m().into_iter().fold(0.0, f64::max)),
                self.jaw_travel_m
            ),
            ("jaw_travel_m", _) => format!("must be < jaw_open_radius_m = {r} m"),
            _ => format!("{reason} ({e})"),
        }
    }

    /// The largest box size along x (`along_x`) or y that fits between the
    /// open jaws with the other side as it is (m, exclusive): each jaw's
    /// extent `hx |cos a| + hy |sin a|` must stay below the open radius.
    pub fn box_limit_m(&self, along_x: bool) -> f64 {
        let r = self.jaw_open_radius_m;
        let [sx, sy, _] = self.object_size_m;
        JAW_ANGLES_RAD
            .iter()
            .map(|a| {
                let (c, s) = (a.cos().abs(), a.sin().abs());
                let (mine, other, half_other) = if along_x {
                    (c, s, 0.5 * sy)
                } else {
                    (s, c, 0.5 * sx)
                };
                if mine < 1e-12 {
                    f64::INFINITY
                } else {
                    2.0 * (r - other * half_other) / mine
                }
            })
            .fold(f64::INFINITY, f64::min)
    }

    /// The heaviest box the jaws can hold (kg): three jaws pressing at most
    /// `jaw_max_force_n` each, with jaw-box friction `jaw_friction x
    /// object_friction`, carry at most `3 mu F_max / g`. Infinite without
    /// gravity. A heavier box slips whatever the controller does.
    pub fn max_held_mass_kg(&self) -> f64 {
        let mu = self.jaw_friction * self.object_friction;
        if self.gravity_m_s2 > 0.0 {
            3.0 * mu * self.jaw_max_force_n / self.gravity_m_s2
        } else {
            f64::INFINITY
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_listed_scene_parameter_is_settable_and_bad_values_are_not_kept() {
        let mut p = SceneParams::default();
        for info in SCENE_PARAMS {
            let v = p.get_named(info.name).expect("listed names are settable");
            assert!(matches!(p.set_named(info.name, v), Some(Ok(()))));
            let e = p.set_named(info.name, f64::NAN).unwrap().unwrap_err();
            assert!(
                e.to_string()
                    .starts_with(&format!("invalid {} = NaN: ", info.name)),
                "{e}"
            );
            assert_eq!(p.get_named(info.name), Some(v), "{}", info.name);
        }
        assert!(p.set_named("gravity", 1.0).is_none());
        assert_eq!(p, SceneParams::default());
    }

    #[test]
    fn a_refusal_names_the_parameter_typed_its_value_and_its_limit() {
        let mut p = SceneParams::default();
        let e = p.set_named("box_x_m", 0.1).unwrap().unwrap_err();
        assert_eq!(
            e.to_string(),
            "invalid box_x_m = 0.1: must be < 0.0912 m: the box must fit between the open jaws \
             (its extent along each jaw < jaw_open_radius_m = 0.0456 m, at box_y_m = 0.039 m)"
        );
        let e = p.set_named("box_y_m", 0.09).unwrap().unwrap_err();
        assert!(e.to_string().contains("must be < 0.0828 m"), "{e}");
        let e = p.set_named("jaw_travel_m", 0.05).unwrap().unwrap_err();
        assert_eq!(
            e.to_string(),
            "invalid jaw_travel_m = 0.05: must be < jaw_open_radius_m = 0.0456 m"
        );
        let e = p.set_named("pressure_psi", 12.0).unwrap().unwrap_err();
        assert_eq!(
            e.to_string(),
            "invalid pressure_psi = 12: must be in (0, 10] psi"
        );
        assert_eq!(p, SceneParams::default());
    }

    #[test]
    fn the_rig_models_are_settable_by_name_and_refused_outside_their_ranges() {
        let mut p = SceneParams::default();
        for (name, ok, bad, message) in [
            (
                "gantry_accel_m_s2",
                0.5,
                -1.0,
                "must be in [0, 100] m/s² (0 = no limit)",
            ),
            (
                "muscle_tau_s",
                0.3,
                11.0,
                "must be in [0, 10] s (0 = no lag)",
            ),
            ("muscle_full_psi", 15.0, 0.0, "must be in (0, 30] psi"),
            ("pad_psi_per_n", 0.05, 2.0, "must be in (0, 1] psi/N"),
            ("pad_offset_psi", 0.0, -0.01, "must be in [0, 1] psi"),
            ("pad_noise_psi", 0.0, 1.01, "must be in [0, 1] psi"),
            ("psi_quantum", 0.001, 0.2, "must be in (0, 0.1] psi"),
        ] {
            assert!(matches!(p.set_named(name, ok), Some(Ok(()))), "{name}");
            assert_eq!(p.get_named(name), Some(ok));
            let e = p.set_named(name, bad).unwrap().unwrap_err();
            assert_eq!(e.to_string(), format!("invalid {name} = {bad}: {message}"));
            assert_eq!(
                p.get_named(name),
                Some(ok),
                "{name}: the refused value is not kept"
            );
        }
    }

    #[test]
    fn the_box_limits_are_the_largest_sizes_that_pass_validation() {
        let d = SceneParams::default();
        for (name, along_x) in [("box_x_m", true), ("box_y_m", false)] {
            let lim = d.box_limit_m(along_x);
            let mut p = d.clone();
            assert!(
                p.set_named(name, lim * (1.0 - 1e-9)).unwrap().is_ok(),
                "{name}"
            );
            assert!(
                p.set_named(name, lim * (1.0 + 1e-9)).unwrap().is_err(),
                "{name}"
            );
            // The table's range states the limit at the defaults.
            let info = SCENE_PARAMS.iter().find(|i| i.name == name).unwrap();
            assert!(info.range.contains(&format!("{lim:.4}")), "{name}: {lim}");
        }
        assert!((d.max_held_mass_kg() - 3.0 * 0.5 * 20.0 / 9.81).abs() < 1e-12);
    }
}
