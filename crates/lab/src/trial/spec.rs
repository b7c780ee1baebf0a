//! What defines one trial ([`TrialSpec`]) and its limits.

use grasper::SceneParams;
use pnp::{ControllerParams, Variant};
use serde::Serialize;

use crate::LabError;

/// Time limit of a trial (s).
pub const TRIAL_S: f64 = 15.0;
/// Longest time limit a [`TrialSpec`] may ask for (s).
pub const MAX_TRIAL_S: f64 = 3600.0;

/// Everything that defines one trial.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrialSpec {
    pub variant: Variant,
    pub params: ControllerParams,
    /// The scene; its box mass and sensor noise are replaced by `mass_kg`
    /// and `noise_m` (see [`TrialSpec::scene`]).
    pub scene: SceneParams,
    pub mass_kg: f64,
    pub seed: u64,
    /// Std of the Gaussian noise on the sensed gripper position (m).
    pub noise_m: f64,
    /// Time limit (s).
    pub max_time_s: f64,
    /// Stop this long after success (s; 0 for experiments), else run to the limit.
    pub after_success_s: f64,
    /// A network file that replaces the built network of `variant`
    /// (`--network VARIANT=FILE`); `None` builds it from `params`.
    #[serde(skip)]
    pub network: Option<std::sync::Arc<sns::NetworkSpec>>,
}

impl TrialSpec {
    /// A trial of `variant` on a box of `mass_kg` with default parameters.
    pub fn new(variant: Variant, mass_kg: f64) -> TrialSpec {
        TrialSpec {
            variant,
            params: ControllerParams::default(),
            scene: SceneParams::default(),
            mass_kg,
            seed: 0,
            noise_m: 0.0,
            max_time_s: TRIAL_S,
            after_success_s: 1.0,
            network: None,
        }
    }

    /// Refuses a spec that cannot be run, naming the field and the value:
    /// the box mass and noise (through the scene's own rules), the time
    /// limit, the stop after success and the controller parameters.
    pub fn validate(&self) -> Result<(), LabError> {
        let bad = |field: &str, value: f64, rule: &str| {
            Err(LabError::Config {
                field: format!("trial {field}"),
                value: value.to_string(),
                rule: rule.into(),
            })
        };
        if !(self.mass_kg.is_finite() && self.mass_kg > 0.0) {
            return bad("mass_kg", self.mass_kg, "must be > 0 kg");
        }
        if !(self.noise_m.is_finite() && self.noise_m >= 0.0) {
            return bad("noise_m", self.noise_m, "must be >= 0 m");
        }
        if !(self.max_time_s.is_finite() && self.max_time_s > 0.0 && self.max_time_s <= MAX_TRIAL_S)
        {
            return bad("max_time_s", self.max_time_s, "must be in (0, 3600] s");
        }
        if !(self.after_success_s.is_finite() && self.after_success_s >= 0.0) {
            return bad("after_success_s", self.after_success_s, "must be >= 0 s");
        }
        self.scene().validate()?;
        self.params.validate()?;
        Ok(())
    }

    /// A warning when the box is heavier than the scene's jaws can hold
    /// ([`SceneParams::max_held_mass_kg`]: three jaws at `jaw_max_force_n`
    /// with jaw-box friction `jaw_friction x object_friction` carry at most
    /// `3 mu F / g`, 3.06 kg at the defaults): the box slips whatever the
    /// controller does, and a mass typed in grams is the likely cause.
    /// `None` within the supported range (0, that limit].
    pub fn mass_warning(&self) -> Option<String> {
        let s = &self.scene;
        let max = s.max_held_mass_kg();
        (self.mass_kg > max).then(|| {
            format!(
                "a box of {m} kg is above the {max:.2} kg this scene can hold (3 jaws x \
                 jaw_max_force_n {f} N x jaw-box friction {mu} / g {g} m/s²), so it will slip \
                 whatever the controller does; the supported masses are (0, {max:.2}] kg \
                 (the mass is in kg: {m} g is {kg} kg)",
                m = self.mass_kg,
                f = s.jaw_max_force_n,
                mu = s.jaw_friction * s.object_friction,
                g = s.gravity_m_s2,
                kg = self.mass_kg / 1000.0,
            )
        })
    }

    /// The scene of this trial.
    pub fn scene(&self) -> SceneParams {
        SceneParams {
            object_mass_kg: self.mass_kg,
            gripper_noise_m: self.noise_m,
            ..self.scene.clone()
        }
    }

    /// What differs from the defaults (acting controller parameters, scene
    /// parameters, sensor noise), as `NAME=VALUE`.
    pub fn differences(&self) -> Vec<String> {
        let mut d = crate::params::controller_differences(&self.params, self.variant);
        d.extend(crate::params::scene_differences(&self.scene));
        if self.noise_m != 0.0 {
            d.push(format!("noise={} m", self.noise_m));
        }
        d
    }

    /// The figure title: controller, box, seed and what differs from the defaults.
    pub fn title(&self) -> String {
        let d = self.differences();
        format!(
            "{} control, {:.3} kg box, seed {}{}",
            self.variant,
            self.mass_kg,
            self.seed,
            if d.is_empty() {
                ", default parameters".to_string()
            } else {
                format!(", {}", d.join(", "))
            }
        )
    }
}
