//! The stiffness controller in closed loop (docs/controller.md, "The
//! stiffness controller"): a light box is held with the soft pads, at a
//! lower force than the modulated controller's, and a heavy box's failed
//! lift stiffens the pads, all from the network's `motor_pad`.

use grasper::Env;
use lab::trial::{run, run_controller, TrialSpec};
use pnp::{Controller, ControllerParams, Task, Variant};

/// Runs `spec` with the stiffness controller; the summary and the pad
/// pressure the network commands at the end (psi).
fn stiffness_trial(mass_kg: f64) -> (lab::trial::TrialSummary, f64) {
    let spec = TrialSpec::new(Variant::Stiffness, mass_kg);
    let env = Env::new(spec.scene()).unwrap();
    let scene = env.params().clone();
    let ctl = Controller::new(
        Variant::Stiffness,
        &ControllerParams::default(),
        Task::of_scene(&scene),
        scene.dt_s,
    )
    .unwrap();
    let (summary, _, ctl) = run_controller(&spec, env, ctl, false);
    (summary, ctl.pad_pressure_psi().expect("motor_pad"))
}

#[test]
fn a_light_box_is_held_softly_and_a_failed_lift_stiffens_the_pads() {
    let p = ControllerParams::default();
    let (light, light_psi) = stiffness_trial(0.1);
    assert!(light.success && light.attempts == 1, "{light:?}");
    assert!((light_psi - p.pad_soft_psi).abs() < 1e-9, "{light_psi}");
    let (modulated, _) = run(&TrialSpec::new(Variant::Modulated, 0.1), false).unwrap();
    assert!(
        light.max_force_n < 0.9 * modulated.max_force_n,
        "stiffness {} N, modulated {} N",
        light.max_force_n,
        modulated.max_force_n
    );
    let (heavy, heavy_psi) = stiffness_trial(0.9);
    assert!(heavy.attempts >= 2, "{heavy:?}");
    assert!(heavy_psi > 0.9 * p.pad_stiff_psi, "{heavy_psi}");
}
