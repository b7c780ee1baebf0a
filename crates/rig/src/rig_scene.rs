//! The two scenes a rig stands for and the parts of a physical rig that
//! the scene parameters do not model: the gantry servo's feed, the closure
//! muscle's lag and the pressure sensors. `sim` is the lab's simulated
//! grasper; `hardware` models the weaker physical grasper of the paper's
//! hardware trials (its parameters and where they come from are on
//! [`RigScene::Hardware`] and in `docs/rig.md`). The host uses a scene's
//! grasp and release points and pad pressure; a virtual rig also serves it.
//!
//! Plain data (no physics engine): the physics is grasper's `Env`, the
//! serving loop the `virtual_rig` module (feature `virtual`).

use scene::SceneParams;
use serde::{Deserialize, Serialize};

use crate::error::RigError;

/// One count of the ELVH 0-30 psi, 14-bit pressure sensors (psi).
pub const PSI_QUANTUM: f64 = 0.0023;

/// Pad pressure of the hardware scene (psi); see [`RigScene::Hardware`].
pub const HARDWARE_PAD_PSI: f64 = 1.5;
/// Friction coefficient of the hardware scene's pads: with the object's 0.5,
/// jaw-object friction 0.33; see [`RigScene::Hardware`].
pub const HARDWARE_JAW_FRICTION: f64 = 0.66;

/// Which grasper a rig stands for: the grasp points and pad pressure the
/// host uses, and the scene a virtual rig simulates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RigScene {
    /// The lab's simulated grasper (`SceneParams::default()`), with a fast
    /// closure muscle and a fast gantry (100 mm/s, 2000 mm/s^2).
    Sim,
    /// The physical grasper of the paper's hardware rows, weaker than the
    /// simulated one ("the heaviest objects the physical soft grasper could
    /// manipulate were generally lighter than those in the simulation"; the
    /// 173.4 g prism was chosen near that limit). Each value is an
    /// assumption from the paper or the authors' code, or a calibration
    /// against the paper's hardware facts; none is a measurement here
    /// (`docs/rig.md` tabulates them against `sim`):
    /// - a 35 x 35 mm prism (the paper's), 34.5 mm tall like the sim box;
    /// - pads at 1.5 psi (sim: 2.5): the authors ran the pads at a fixed
    ///   0-2 psi (their code), and 1.5 psi is the lowest pressure at which
    ///   the soft-jaw law (`docs/scene.md`) still has its usual shape (its
    ///   slope is given for 1.5-3.5 psi; at 1 psi the full 28 mm travel
    ///   gives only about 1 N, and below about 0.9 psi the law has no zero). The softer pads
    ///   give 0.63 N/mm at first touch instead of 1.03 N/mm, so the closure
    ///   that lag and latency add after the Eq 12 threshold is crossed costs
    ///   less force;
    /// - jaw-object friction 0.33 (pad skin 0.66 x the object's 0.5; sim
    ///   0.5): a smooth 3D-printed face on the pads' skin. Unknown, so it is
    ///   calibrated against the paper's fact that 173.4 g was near the
    ///   heaviest the real grasper could handle: the grip at which the
    ///   unmodulated controller stops (the P_th thresholds plus the
    ///   overshoot, about 0.040 psi, 1 N per jaw) cannot hold the prism,
    ///   the grip a few modulated attempts reach (about 0.053 psi) can;
    ///   with 0.5 the unmodulated grip already holds 173.4 g;
    /// - jaw force cap 2.5 N (sim: 20 N): with the friction above, even at
    ///   the cap the heaviest holdable box is about 1.15^-1 x 3 x 0.33 x
    ///   2.5 N / g = 0.22 kg, so 173.4 g is near the limit, 500 g is out;
    /// - gantry feed 50 mm/s, the authors' `G0 F3000` (mm/min), and an
    ///   acceleration limit of 500 mm/s^2 per axis: a G-code planner ramps
    ///   every move (Marlin's defaults are 3000 mm/s^2 for X/Y, 100 for Z;
    ///   a gantry carrying a grasper is set lower). Without it the servo
    ///   would start and stop at full feed within one 1/240 s step, an
    ///   acceleration of 12 m/s^2 that shakes a held object loose, so
    ///   whether a lift holds would depend on jerks rather than on the grip;
    /// - closure muscle a first-order lag of 0.3 s (a pneumatic muscle
    ///   behind bang-bang valves; the authors' code has no figure for it);
    /// - pad sensitivity 0.04 psi/N: the Eq 12 thresholds P_th = 0.010,
    ///   0.020, 0.029 psi then stand for 0.25-0.73 N per jaw;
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

    /// The scene parameters with an object of `mass_g`, validated
    /// (`SceneParams::validate`).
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
            p.pressure_psi = HARDWARE_PAD_PSI;
            p.jaw_friction = HARDWARE_JAW_FRICTION;
        }
        p.validate()?;
        Ok(p)
    }

    /// The pad pressure the scene's soft jaws are set to (psi); hosts command it.
    pub fn pad_psi(self) -> f64 {
        self.scene_params(self.default_mass_g())
            .map_or(SceneParams::default().pressure_psi, |p| p.pressure_psi)
    }

    /// The servo, muscle and sensor model of this scene.
    pub fn sensors(self) -> SensorModel {
        match self {
            RigScene::Sim => SensorModel {
                feed_max_mm_s: 100.0,
                accel_mm_s2: 2000.0,
                muscle_tau_s: 0.05,
                pad_psi_per_n: 0.04,
                noise_psi: 0.002,
                offset_psi: 0.05,
                muscle_full_psi: 13.5,
            },
            RigScene::Hardware => SensorModel {
                feed_max_mm_s: 50.0,
                accel_mm_s2: 500.0,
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
    /// Gantry acceleration limit per axis (mm/s^2).
    pub accel_mm_s2: f64,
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
