//! The stiffness controller's pad pressure (docs/controller.md, "The
//! stiffness controller"): the modulated controller plus a memory of failed
//! lifts and a motor neuron whose output is the pads' commanded cavity
//! pressure. Soft pads for the first grip (a light box is held at a lower
//! force, the pad yielding more per newton), stiff ones once a lift has
//! failed (the pads then reach a larger force within the jaw travel). The
//! decision is the network's; [`crate::Controller::pad_pressure_psi`] only
//! scales the motor neuron's output.

use sns::subnet;
use sns::{NetworkSpec, NeuronSpec};

use crate::network::EXPERIENCE;
use crate::params::ControllerParams;

/// The motor neuron of the pads' pressure: pressure = [`PAD_SCALE_PSI`] y.
pub const PAD_MOTOR: &str = "motor_pad";
/// Full scale of the pad motor neuron (psi at y = 1): the top of the
/// soft-jaw law's valid range.
pub const PAD_SCALE_PSI: f64 = 10.0;
/// The memory of failed lifts (interneuron layer 1).
pub const STIFFEN: &str = "i8_stiffen";

/// Adds the failed-lift detector, the memory `i8_stiffen` (a neuron that
/// excites itself with weight 1, so it integrates the failure neuron with
/// time constant `tau_stiffen` and holds what it reached, between 0 and 1)
/// and `motor_pad` (tau 0): h = (pad_soft_psi + (pad_stiff_psi -
/// pad_soft_psi) y(i8_stiffen)) / [`PAD_SCALE_PSI`].
pub(crate) fn pad_pressure(spec: &mut NetworkSpec, p: &ControllerParams) {
    crate::network::failed_lift(spec, p);
    let failure = EXPERIENCE[1];
    spec.add_neuron(NeuronSpec::new(STIFFEN, p.tau_stiffen));
    subnet::transmission(spec, STIFFEN, STIFFEN, 1.0);
    subnet::transmission(spec, failure, STIFFEN, 1.0);
    spec.add_neuron(NeuronSpec::new(PAD_MOTOR, 0.0).bias(p.pad_soft_psi / PAD_SCALE_PSI));
    subnet::transmission(
        spec,
        STIFFEN,
        PAD_MOTOR,
        (p.pad_stiff_psi - p.pad_soft_psi) / PAD_SCALE_PSI,
    );
}
