//! The pads' cavity pressure as an actuator (docs/scene.md, "Pad pressure
//! as an actuator"): a controller commands a pressure, the cavity follows
//! it as a first-order lag of `pad_tau_s` (`scene::lag_step`), clamped to
//! [`SceneParams::pad_psi_range`], and the soft-jaw law, and with it the
//! pads' stiffness, follows the pressure. Until a pressure is commanded the
//! pads stay at the scene's fixed `pressure_psi`, and so does every result.

use scene::{SceneParams, SoftJawLaw};

/// The pad pressure's state: the pressure now and the last command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PadPressure {
    /// The cavity pressure now (psi).
    psi: f64,
    /// The last valid, clamped command (psi); `None` until one is given.
    command_psi: Option<f64>,
}

impl PadPressure {
    /// At the scene's fixed pressure, nothing commanded.
    pub(crate) fn new(p: &SceneParams) -> PadPressure {
        PadPressure {
            psi: p.pressure_psi,
            command_psi: None,
        }
    }

    /// The cavity pressure now (psi).
    pub(crate) fn psi(&self) -> f64 {
        self.psi
    }

    /// Takes a command (psi): clamped to the scene's range; a non-finite
    /// one keeps the previous command.
    pub(crate) fn command(&mut self, p: &SceneParams, psi: f64) {
        if psi.is_finite() {
            let [lo, hi] = p.pad_psi_range();
            self.command_psi = Some(psi.clamp(lo, hi));
        }
    }

    /// One step of `dt_s` toward the command; the law at the new pressure
    /// when it changed (else `None`: the law in use stays, bit for bit).
    pub(crate) fn step(&mut self, p: &SceneParams) -> Option<SoftJawLaw> {
        let target = self.command_psi?;
        let next = scene::lag_step(self.psi, target, p.pad_tau_s, p.dt_s);
        if next.to_bits() == self.psi.to_bits() {
            return None;
        }
        self.psi = next;
        Some(SoftJawLaw::new(next))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_uncommanded_pad_keeps_the_scene_pressure_and_a_command_is_clamped() {
        let p = SceneParams::default();
        let mut pad = PadPressure::new(&p);
        assert_eq!(pad.step(&p), None);
        assert_eq!(pad.psi(), 2.5);
        pad.command(&p, 0.2);
        assert_eq!(pad.command_psi, Some(1.0));
        pad.command(&p, f64::NAN);
        assert_eq!(pad.command_psi, Some(1.0));
        pad.command(&p, 50.0);
        assert_eq!(pad.command_psi, Some(p.pad_psi_max));
    }
}
