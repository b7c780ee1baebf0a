//! The named starting points of a scene: `sim`, the lab's simulated grasper
//! (`SceneParams::default()`), and `hardware`, the weaker physical grasper
//! of the paper's hardware trials. A rig stands for one of them (`rig
//! --scene`), a scene config file starts from one (`base = "..."`), and any
//! settable value can then be changed by name (`docs/scene.md`,
//! `docs/rig.md`).

use serde::{Deserialize, Serialize};

use crate::params::SceneParams;

/// Which grasper a scene starts from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SceneBase {
    /// The lab's simulated grasper, `SceneParams::default()`: a 500 g box,
    /// a 100 mm/s gantry without an acceleration limit, a closure muscle
    /// without lag.
    Sim,
    /// The physical grasper of the paper's hardware rows, weaker than the
    /// simulated one ("the heaviest objects the physical soft grasper could
    /// manipulate were generally lighter than those in the simulation"; the
    /// 173.4 g prism was chosen near that limit). Each value is an
    /// assumption from the paper or the authors' code, or a calibration
    /// against the paper's hardware facts; none is a measurement here
    /// (`docs/rig.md` tabulates them against `sim`):
    /// - a 35 x 35 mm prism of 173.4 g (the paper's), 34.5 mm tall like the sim box;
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
    /// - gantry feed 50 mm/s (`gantry_max_speed_m_s` 0.05), the authors'
    ///   `G0 F3000` (mm/min), and an acceleration limit of 500 mm/s^2 per
    ///   axis (`gantry_accel_m_s2` 0.5): a G-code planner ramps every move
    ///   (Marlin's defaults are 3000 mm/s^2 for X/Y, 100 for Z; a gantry
    ///   carrying a grasper is set lower). Without it the servo would start
    ///   and stop at full feed within one 1/240 s step, an acceleration of
    ///   12 m/s^2 that shakes a held object loose, so whether a lift holds
    ///   would depend on jerks rather than on the grip;
    /// - closure muscle a first-order lag of 0.3 s (`muscle_tau_s`; a
    ///   pneumatic muscle behind bang-bang valves; the authors' code has no
    ///   figure for it);
    /// - the pressure sensors as in `sim`: pad sensitivity 0.04 psi/N (the
    ///   Eq 12 thresholds P_th = 0.010, 0.020, 0.029 psi then stand for
    ///   0.25-0.73 N per jaw), noise 0.002 psi per sample (about one count),
    ///   pad offsets up to 0.05 psi (which the host's zeroing removes),
    ///   0.0023 psi counts, 13.5 psi of muscle at full closure.
    Hardware,
}

/// Pad pressure of the hardware scene (psi); see [`SceneBase::Hardware`].
pub const HARDWARE_PAD_PSI: f64 = 1.5;
/// Highest commandable pad pressure of the hardware scene (psi): the
/// authors ran the pads at 0-2 psi (docs/scene.md, "Pad pressure as an actuator").
pub const HARDWARE_PAD_PSI_MAX: f64 = 2.0;
/// Friction coefficient of the hardware scene's pads: with the object's 0.5,
/// jaw-object friction 0.33; see [`SceneBase::Hardware`].
pub const HARDWARE_JAW_FRICTION: f64 = 0.66;

impl SceneBase {
    /// Every base, in listing order.
    pub const ALL: [SceneBase; 2] = [SceneBase::Sim, SceneBase::Hardware];

    /// `sim` or `hardware`; `None` for another name.
    pub fn parse(s: &str) -> Option<SceneBase> {
        SceneBase::ALL.into_iter().find(|b| b.name() == s)
    }

    /// The name on the command line and in a scene config file.
    pub fn name(self) -> &'static str {
        match self {
            SceneBase::Sim => "sim",
            SceneBase::Hardware => "hardware",
        }
    }

    /// The default object mass (g): the sim's 500 g box, the paper's 173.4 g prism.
    pub fn default_mass_g(self) -> f64 {
        match self {
            SceneBase::Sim => 500.0,
            SceneBase::Hardware => 173.4,
        }
    }

    /// The full scene of this base, with an object of `mass_g` (not
    /// validated: a mass is checked by `SceneParams::validate`).
    pub fn params_with_mass(self, mass_g: f64) -> SceneParams {
        let mut p = SceneParams {
            object_mass_kg: mass_g / 1000.0,
            ..SceneParams::default()
        };
        if self == SceneBase::Hardware {
            p.jaw_max_force_n = 2.5;
            p.object_size_m = [0.035, 0.035, 0.0345];
            p.gantry_max_speed_m_s = 0.05;
            p.pressure_psi = HARDWARE_PAD_PSI;
            p.jaw_friction = HARDWARE_JAW_FRICTION;
            p.gantry_accel_m_s2 = 0.5;
            p.muscle_tau_s = 0.3;
            p.pad_psi_max = HARDWARE_PAD_PSI_MAX;
        }
        p
    }

    /// The full scene of this base with its default mass.
    pub fn params(self) -> SceneParams {
        self.params_with_mass(self.default_mass_g())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sim_is_the_lab_scene_and_both_bases_are_valid() {
        assert_eq!(SceneBase::Sim.params(), SceneParams::default());
        for b in SceneBase::ALL {
            b.params().validate().unwrap();
            assert_eq!(SceneBase::parse(b.name()), Some(b));
        }
        assert_eq!(SceneBase::parse("Hardware"), None);
        let h = SceneBase::Hardware.params();
        // The rig's servo in its own units: exactly 50 mm/s and 500 mm/s^2.
        assert_eq!(1000.0 * h.gantry_max_speed_m_s, 50.0);
        assert_eq!(1000.0 * h.gantry_accel_m_s2, 500.0);
        assert_eq!((h.muscle_tau_s, h.pad_psi_per_n), (0.3, 0.04));
    }
}
