//! The touch controller's layer (docs/controller.md, "The touch
//! controller"): the modulated controller plus the contact sensors on the
//! jaws' top and outer faces (docs/scene.md, "Touch sensors"). A grasp stuck
//! on the object's top (the paper's Fig. 7: the jaws came down too closed,
//! rest on the top, and the pads, which sense radial force, register too
//! little to end the grasp) is ended by the network: a touch threshold
//! neuron fires, a back-off memory suppresses the grasp phase, opens the
//! jaws (the open interneuron resets the closure integrator) and raises the
//! gripper; as the memory fades the move-to-grasp phase re-descends with
//! the jaws open. Rust only feeds the six readings to their inputs
//! ([`crate::Controller`]).

use sns::subnet::{self, Source};
use sns::{NetworkSpec, NeuronSpec};

use crate::params::ControllerParams;

/// The touch inputs, in order: the top faces of jaws 1-3, then their outer
/// faces (N), as `Observation::sensed_touch_n` orders them.
pub const TOUCH_INPUTS: [&str; 6] = ["top1", "top2", "top3", "out1", "out2", "out3"];
/// The touch threshold neuron (sensory layer 2).
pub const TOUCH: &str = "s8_touch";
/// The back-off memory (sensory layer 2, after the touch neuron, so every
/// synapse runs forward).
pub const BACK_OFF: &str = "s8_back_off";
/// Summed touch force (N) above which the touch neuron starts to fire (the
/// pads' contact threshold, `contact_threshold_n`'s default).
pub const TOUCH_THRESHOLD_N: f64 = 0.5;
/// Time constant of the back-off memory (s of network time): short, so a
/// touch raises the gripper at once (it charges toward 2 + [`BACK_OFF_HOLD`]
/// while touched, reaching 0.8 within 0.03 s: the soft body's 4 cm of
/// give, `grasper_z_yield_m`, taken back within about a second of rig time
/// at the hardware's stepping).
pub const BACK_OFF_TAU_S: f64 = 0.05;
/// Weight of the memory's synapse onto itself: it holds what it reached,
/// fading after the touch ends with time constant `BACK_OFF_TAU_S / (1 -
/// BACK_OFF_HOLD)` = 0.25 s of network time (about 3.6 s of rig time at
/// the hardware's stepping): the jaws, commanded open, vent while the
/// gripper is up, and the re-descent comes soon enough that the lift's
/// modulation (tau_m 1.2 s) still stiffens the next grasp.
pub const BACK_OFF_HOLD: f64 = 0.8;
/// How far the gripper backs off upward at full memory (m).
pub const BACK_OFF_M: f64 = 0.05;

/// Adds the touch inputs, `s8_touch` and `s8_back_off` with their links to
/// the grasp phase `grasp` (N2) (W = -3, which silences it), the open interneuron
/// (W = 1) and the z motor (W = -[`BACK_OFF_M`], up).
pub(crate) fn touch_layer(spec: &mut NetworkSpec, p: &ControllerParams, grasp: &str) {
    let sources: Vec<(Source<'_>, f64)> = TOUCH_INPUTS
        .iter()
        .map(|n| (Source::Input(n), 1.0))
        .collect();
    subnet::threshold(
        spec,
        TOUCH,
        p.tau_force,
        TOUCH_THRESHOLD_N,
        p.steep_per_n,
        &sources,
    );
    spec.add_neuron(NeuronSpec::new(BACK_OFF, BACK_OFF_TAU_S));
    subnet::transmission(spec, TOUCH, BACK_OFF, 2.0);
    subnet::transmission(spec, BACK_OFF, BACK_OFF, BACK_OFF_HOLD);
    subnet::transmission(spec, BACK_OFF, grasp, -3.0);
    subnet::transmission(spec, BACK_OFF, "i4_open", 1.0);
    subnet::transmission(spec, BACK_OFF, "motor_z", -BACK_OFF_M);
}
