//! The knobs of the pick-and-place controller: the variant, Table 1's
//! parameters (k, tau_grasp, K_SNS), the modulation dynamics, thresholds
//! and time constants. Every field can be set by name (`--set NAME=VALUE`
//! or a TOML table), and every value is checked.

use serde::{Deserialize, Serialize};

use crate::error::PnpError;

/// The three controllers of the paper.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Variant {
    /// Fixed, maximal closure while grasping (the paper's baseline 1).
    Position,
    /// Jaw velocity integrated by the integrator pair, k = 0 (baseline 2).
    Velocity,
    /// Velocity control plus modulation of the force neurons by the lift neuron.
    Modulated,
    /// The modulated controller whose k and tau_grasp are learned online by
    /// three-factor plasticity rules (docs/controller.md, "The plastic controller").
    Plastic,
    /// The modulated controller that also commands the pads' cavity
    /// pressure through a motor neuron: soft pads for the first grip,
    /// stiffer ones once a lift has failed (docs/controller.md, "The
    /// stiffness controller").
    Stiffness,
    /// The modulated controller with touch beyond the pads: contact sensors
    /// on the jaws' top and outer faces end a grasp stuck on the object's
    /// top (back off, open, re-descend; docs/controller.md, "The touch
    /// controller").
    Touch,
}

impl Variant {
    /// The paper's three controllers, in its order (an experiment's default).
    pub const ALL: [Variant; 3] = [Variant::Position, Variant::Velocity, Variant::Modulated];
    /// Every controller: the paper's three, the plastic, the stiffness and
    /// the touch one.
    pub const EVERY: [Variant; 6] = [
        Variant::Position,
        Variant::Velocity,
        Variant::Modulated,
        Variant::Plastic,
        Variant::Stiffness,
        Variant::Touch,
    ];

    /// The lowercase name used on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            Variant::Position => "position",
            Variant::Velocity => "velocity",
            Variant::Modulated => "modulated",
            Variant::Plastic => "plastic",
            Variant::Stiffness => "stiffness",
            Variant::Touch => "touch",
        }
    }
}

impl std::fmt::Display for Variant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Variant {
    type Err = PnpError;
    fn from_str(s: &str) -> Result<Self, PnpError> {
        Variant::EVERY
            .into_iter()
            .find(|v| v.name() == s)
            .ok_or_else(|| PnpError::UnknownVariant(s.to_string()))
    }
}

/// Numeric parameters of the controller network. Units: s, m, N.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControllerParams {
    /// Modulation strength k of the force neurons (Table 1: 4; the
    /// velocity baseline uses 0). Ignored (0) unless the variant is modulated.
    pub k: f64,
    /// Modulation time constant tau_m (s).
    pub tau_m: f64,
    /// Modulation delay t_d (s).
    pub delay: f64,
    /// Modulation decay ratio beta.
    pub beta: f64,
    /// Integrator time constant tau_grasp (s): closing speed 0.1 / tau_grasp m/s.
    pub tau_grasp: f64,
    /// Sensory gain K_SNS: the per-jaw force threshold is `force_threshold_n / k_sns`.
    pub k_sns: f64,
    /// Per-jaw force threshold of the trained layer before K_SNS (N).
    pub force_threshold_n: f64,
    /// Total-force threshold of the contact neuron (N).
    pub contact_threshold_n: f64,
    /// Full-scale force of the force sensory neurons (N): h = F / f_max_n.
    pub f_max_n: f64,
    /// L1 distance of "far" (s0, s2), m.
    pub far_m: f64,
    /// L1 distance of "reached" (s1, s3), m.
    pub near_m: f64,
    /// Steepness of the distance thresholds (per m).
    pub steep_per_m: f64,
    /// Steepness of the force thresholds (per N).
    pub steep_per_n: f64,
    /// Time constant of the sensory layers' position path (s).
    pub tau_perceptor: f64,
    /// Time constant of the command (phase) neurons (s).
    pub tau_command: f64,
    /// Time constant of the interneuron and motor layers (s).
    pub tau_layer: f64,
    /// Time constant of the force path: force sensory neurons, grip and contact thresholds (s).
    pub tau_force: f64,
    /// Conductance of the open (reset) synapses onto the integrator pair.
    pub open_gain: f64,
    /// Height of the lift above the grasp height at full lift activity (m).
    pub lift_m: f64,
    /// The plastic controller's k before any learning (the velocity
    /// controller's 0 by default); its learned k stays in [0, `k_max`].
    pub k_start: f64,
    /// Upper bound of the plastic controller's learned k.
    pub k_max: f64,
    /// Learning rate of the plastic controller's k (per s of failure signal
    /// times eligibility).
    pub eta_k: f64,
    /// Learning rate of the plastic controller's tau_grasp (s per s of
    /// signal times eligibility): raised by a placed box, lowered by a failed lift.
    pub eta_tau: f64,
    /// The stiffness controller's pad pressure before any failed lift (psi,
    /// in [1, 10], the soft-jaw law's valid range): soft pads for a light grip.
    pub pad_soft_psi: f64,
    /// The stiffness controller's pad pressure once a lift has failed (psi,
    /// in [1, 10], >= `pad_soft_psi`).
    pub pad_stiff_psi: f64,
    /// Time constant of the stiffness controller's memory of failed lifts
    /// (s): one failure pulse (about 0.5 s) raises it by about 0.5 s / this.
    pub tau_stiffen: f64,
}

impl Default for ControllerParams {
    fn default() -> Self {
        ControllerParams {
            k: 4.0,
            tau_m: 1.2,
            delay: 1.0,
            beta: 0.1,
            tau_grasp: 3.3,
            k_sns: 10.0,
            force_threshold_n: 12.0,
            contact_threshold_n: 0.5,
            f_max_n: 50.0,
            far_m: 0.08,
            near_m: 0.01,
            steep_per_m: 500.0,
            steep_per_n: 10.0,
            tau_perceptor: 0.05,
            tau_command: 0.01,
            tau_layer: 0.1,
            tau_force: 0.005,
            open_gain: 100.0,
            lift_m: 0.1,
            k_start: 0.0,
            k_max: 16.0,
            eta_k: 6.0,
            eta_tau: 0.02,
            pad_soft_psi: 1.5,
            pad_stiff_psi: 3.0,
            tau_stiffen: 0.5,
        }
    }
}

/// Names accepted by [`ControllerParams::set`], with their rule.
pub const PARAM_NAMES: &[(&str, &str)] = &[
    ("k", ">= 0"),
    ("tau_m", "> 0 s"),
    ("delay", ">= 0 s"),
    ("beta", "in [0, 1]"),
    ("tau_grasp", "> 0 s"),
    ("k_sns", "> 0"),
    ("force_threshold_n", "> 0 N"),
    ("contact_threshold_n", "> 0 N"),
    ("f_max_n", "> 0 N"),
    ("far_m", "> 0 m"),
    ("near_m", "> 0 m"),
    ("steep_per_m", "> 0 per m"),
    ("steep_per_n", "> 0 per N"),
    ("tau_perceptor", ">= 0 s"),
    ("tau_command", ">= 0 s"),
    ("tau_layer", ">= 0 s"),
    ("tau_force", ">= 0 s"),
    ("open_gain", ">= 0"),
    ("lift_m", "> 0 m"),
    ("k_start", ">= 0"),
    ("k_max", ">= 0"),
    ("eta_k", ">= 0"),
    ("eta_tau", ">= 0 s"),
    ("pad_soft_psi", PAD_PSI_RULE),
    ("pad_stiff_psi", PAD_PSI_RULE),
    ("tau_stiffen", "> 0 s"),
];

/// The rule of a commanded pad pressure: the soft-jaw law's valid range
/// (docs/scene.md, "Pad pressure as an actuator").
const PAD_PSI_RULE: &str = "in [1, 10] psi, where the soft-jaw law is valid";

impl ControllerParams {
    /// The per-jaw force threshold the network applies (N).
    pub fn jaw_threshold_n(&self) -> f64 {
        self.force_threshold_n / self.k_sns
    }

    fn slot(&mut self, name: &str) -> Option<&mut f64> {
        Some(match name {
            "k" => &mut self.k,
            "tau_m" => &mut self.tau_m,
            "delay" => &mut self.delay,
            "beta" => &mut self.beta,
            "tau_grasp" => &mut self.tau_grasp,
            "k_sns" => &mut self.k_sns,
            "force_threshold_n" => &mut self.force_threshold_n,
            "contact_threshold_n" => &mut self.contact_threshold_n,
            "f_max_n" => &mut self.f_max_n,
            "far_m" => &mut self.far_m,
            "near_m" => &mut self.near_m,
            "steep_per_m" => &mut self.steep_per_m,
            "steep_per_n" => &mut self.steep_per_n,
            "tau_perceptor" => &mut self.tau_perceptor,
            "tau_command" => &mut self.tau_command,
            "tau_layer" => &mut self.tau_layer,
            "tau_force" => &mut self.tau_force,
            "open_gain" => &mut self.open_gain,
            "lift_m" => &mut self.lift_m,
            "k_start" => &mut self.k_start,
            "k_max" => &mut self.k_max,
            "eta_k" => &mut self.eta_k,
            "eta_tau" => &mut self.eta_tau,
            "pad_soft_psi" => &mut self.pad_soft_psi,
            "pad_stiff_psi" => &mut self.pad_stiff_psi,
            "tau_stiffen" => &mut self.tau_stiffen,
            _ => return None,
        })
    }

    /// The value of a parameter by name.
    pub fn get(&self, name: &str) -> Option<f64> {
        self.clone().slot(name).map(|v| *v)
    }

    /// Sets one parameter by name, checking its rule.
    ///
    /// On error the parameters are unchanged: a refused value never stays in place.
    pub fn set(&mut self, name: &str, value: f64) -> Result<(), PnpError> {
        let mut next = self.clone();
        let slot = next
            .slot(name)
            .ok_or_else(|| PnpError::UnknownParam(name.to_string()))?;
        *slot = value;
        next.validate()?;
        *self = next;
        Ok(())
    }

    /// Parses and applies `NAME=VALUE`.
    pub fn set_assignment(&mut self, assignment: &str) -> Result<(), PnpError> {
        let (name, value) = assignment
            .split_once('=')
            .ok_or_else(|| PnpError::BadAssignment(assignment.to_string()))?;
        let value: f64 = value.trim().parse().map_err(|_| PnpError::BadValue {
            name: name.trim().to_string(),
            value: value.to_string(),
        })?;
        self.set(name.trim(), value)
    }

    /// Reads a controller configuration (TOML, the fields of
    /// [`ControllerParams`], all optional over the defaults) and validates it.
    pub fn from_toml_str(text: &str) -> Result<ControllerParams, PnpError> {
        let params: ControllerParams =
            toml::from_str(text).map_err(|e| PnpError::Config(e.to_string()))?;
        params.validate()?;
        Ok(params)
    }

    /// Checks every parameter against its rule.
    pub fn validate(&self) -> Result<(), PnpError> {
        for &(name, rule) in PARAM_NAMES {
            let v = self.get(name).unwrap_or(f64::NAN);
            let ok = v.is_finite()
                && match rule {
                    r if r.starts_with(">= 0") => v >= 0.0,
                    r if r.starts_with("> 0") => v > 0.0,
                    PAD_PSI_RULE => (1.0..=10.0).contains(&v),
                    _ => (0.0..=1.0).contains(&v),
                };
            if !ok {
                return Err(PnpError::OutOfRange {
                    name: name.to_string(),
                    value: v,
                    rule,
                });
            }
        }
        if self.k_start > self.k_max {
            return Err(PnpError::OutOfRange {
                name: "k_start".into(),
                value: self.k_start,
                rule: "<= k_max",
            });
        }
        if self.pad_soft_psi > self.pad_stiff_psi {
            return Err(PnpError::OutOfRange {
                name: "pad_soft_psi".into(),
                value: self.pad_soft_psi,
                rule: "<= pad_stiff_psi",
            });
        }
        Ok(())
    }
}
