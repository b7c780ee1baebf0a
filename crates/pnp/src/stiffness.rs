//! The stiffness controller's pad pressure (docs/controller.md, "The
//! stiffness controller"): the modulated controller plus a memory of failed
//! lifts and a motor neuron whose output is the pads' commanded cavity
//! pressure. Soft pads for the first grip (a light box is held at a lower
//! force, the pad yielding more per newton), stiff ones once a lift has
//! failed (the pads then reach a larger force within the jaw travel). The
//! decision is the network's (built by `network::pad_pressure`);
//! [`crate::Controller::pad_pressure_psi`] only scales the motor neuron's
//! output.

/// The motor neuron of the pads' pressure: pressure = [`PAD_SCALE_PSI`] y.
pub const PAD_MOTOR: &str = "motor_pad";
/// Full scale of the pad motor neuron (psi at y = 1): the top of the
/// soft-jaw law's valid range.
pub const PAD_SCALE_PSI: f64 = 10.0;
/// The memory of failed lifts (interneuron layer 1).
pub const STIFFEN: &str = "i8_stiffen";
