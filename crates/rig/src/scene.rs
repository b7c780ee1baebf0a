//! The two scenes a virtual rig serves and the parts of a physical rig that
//! the Rapier scene does not model: the gantry servo's feed, the closure
//! muscle's lag and the pressure sensors. `sim` is the lab's simulated
//! grasper; `hardware` models the weaker physical grasper of the paper's
//! hardware trials (its parameters and where they come from are on
//! [`RigScene::Hardware`]).
//!
//! Not here: the physics (grasper's `Env`), the serving loop
//! ([`crate::virtual_rig`]).

use grasper::SceneParams;
use serde::{Deserialize, Serialize};

use crate::error::RigError;

/// One count of the ELVH 0-30 psi, 14-bit pressure sensors (psi).
pub const PSI_QUANTUM: f64 = 0.0023;

/// Which grasper a virtual rig simulates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RigScene {
    /// The lab's simulated grasper (`SceneParams::default()`), with a fast
    /// closure muscle.
    Sim,
    /// The physical grasper of the paper's hardware rows, weaker than the
    /// simulated one ("the heaviest objects the physical soft grasper could
    /// manipulate were generally lighter than those in the simulation").
    /// Chosen as follows (each an assumption from the paper or the
    /// authors' code, not a measurement here):
    /// - jaw force cap 2.5 N (sim: 20 N): with jaw-object friction 0.5 a box
    ///   is held while the squeeze per jaw is above about 1.15 m g / (3 mu)
    ///   (DESIGN §3), so 2.5 N holds at most about 0.33 kg: the 173.4 g
    ///   prism can be lifted, the simulation's 0.5 kg box cannot;
    /// - a 35 x 35 mm prism (the paper's), 34.5 mm tall like the sim box;
    /// - gantry feed 50 mm/s, the authors' `G0 F3000` (mm/min);
    /// - closure muscle a first-order lag of 0.3 s (a pneumatic muscle behind
    ///   bang-bang valves; the authors' code has no figure for it);
    /// - pad sensitivity 0.04 psi/N: the Eq 12 thresholds P_th = 0.010,
    ///   0.020, 0.029 psi then stand for 0.25-0.73 N per jaw, below the
    ///   about 1.3 N per jaw the 173.4 g prism needs, so an unmodulated grasp
    ///   stops short of a hold, as the paper's k = 0 trials did;
    /// - sensor noise 0.002 psi per sample (about one count) and pad offsets
    ///   up to 0.05 psi, which the host's zeroing removes.
    Hardware,
}

impl RigScene {
    /// Parses `sim` or `hardware`.
    pub fn parse(s: &str) -> Result<RigScene, RigError> {
        match s {
            "sim" => Ok(RigScene::Sim),
            "hardware" => Ok(RigScene::Hardware),
            _ => Err(RigError::param("--scene", s, "must be sim or hardware")),
        }
    }

    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            RigScene::Sim => "sim",
            RigScene::Hardware => "hardware",
        }
    }

    /// The default object mass (g): the sim's 500 g box, the paper's 173.4 g prism.
    pub fn default_mass_g(self) -> f64 {
        match self {
            RigScene::Sim => 500.0,
            RigScene::Hardware => 173.4,
        }
    }

    /// The Rapier scene with an object of `mass_g` (validated by grasper).
    pub fn scene_params(self, mass_g: f64) -> Result<SceneParams, RigError> {
        if !(mass_g.is_finite() && mass_g > 0.0) {
            return Err(RigError::param("--mass-g", mass_g, "must be > 0 g"));
        }
        let mut p = SceneParams {
            object_mass_kg: mass_g / 1000.0,
            ..SceneParams::default()
        };
        if self == RigScene::Hardware {
            p.jaw_max_force_n = 2.5;
            p.object_size_m = [0.035, 0.035, 0.0345];
            p.gantry_max_speed_m_s = 0.05;
        }
        p.validate()?;
        Ok(p)
    }

    /// The servo, muscle and sensor model of this scene.
    pub fn sensors(self) -> SensorModel {
        match self {
            RigScene::Sim => SensorModel {
                feed_max_mm_s: 100.0,
                muscle_tau_s: 0.05,
                pad_psi_per_n: 0.04,
                noise_psi: 0.002,
                offset_psi: 0.05,
                muscle_full_psi: 13.5,
            },
            RigScene::Hardware => SensorModel {
                feed_max_mm_s: 50.0,
                muscle_tau_s: 0.3,
                pad_psi_per_n: 0.04,
                noise_psi: 0.002,
                offset_psi: 0.05,
                muscle_full_psi: 13.5,
            },
        }
    }
}

/// What a physical rig adds to the scene. Units in the names.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SensorModel {
    /// Fastest gantry feed per axis (mm/s); a command's feed is capped to it.
    pub feed_max_mm_s: f64,
    /// Time constant of the closure muscle (s): the jaws follow the commanded
    /// closure as a first-order lag.
    pub muscle_tau_s: f64,
    /// Pad pressure rise per newton of contact force (psi/N).
    pub pad_psi_per_n: f64,
    /// Std of the Gaussian noise of one pressure sample (psi).
    pub noise_psi: f64,
    /// Each pad's offset is drawn uniformly in +-this at reset (psi).
    pub offset_psi: f64,
    /// Closure-muscle pressure at full closure (psi; the authors' clip).
    pub muscle_full_psi: f64,
}

/// A reading quantised to the sensor's counts (psi).
pub fn quantise(psi: f64) -> f64 {
    (psi / PSI_QUANTUM).round() * PSI_QUANTUM
}
