//! The touch controller's back-off memory (`pnp::touch`, docs/controller.md
//! "The touch controller"): a touch raises the gripper at once, and the
//! memory holds after the touch ends, fading with its slow time constant.

use pnp::touch::{BACK_OFF, BACK_OFF_HOLD, BACK_OFF_M, BACK_OFF_TAU_S};
use pnp::{Controller, ControllerParams, Task, Variant};

const DT: f64 = 1.0 / 240.0;

/// Steps a touch controller at the grasp point for `secs` with `touch_n`
/// on jaw 1's top; returns the memory's output and the commanded z (m).
fn run(ctl: &mut Controller, secs: f64, touch_n: f64, at: [f64; 3]) -> (f64, f64) {
    let i = ctl.network().index_of(BACK_OFF).unwrap();
    let mut z = 0.0;
    for _ in 0..(secs / DT).round() as usize {
        ctl.set_touch_n([touch_n, 0.0, 0.0, 0.0, 0.0, 0.0]);
        z = ctl.step_sensed(at, [0.0; 3]).gantry_m[2];
    }
    (ctl.state().y()[i], z)
}

#[test]
fn a_touch_backs_off_at_once_and_the_memory_holds_then_fades() {
    let task = Task::of_scene(&scene::SceneParams::default());
    let at = task.object_m;
    let mut ctl = Controller::new(Variant::Touch, &ControllerParams::default(), task, DT).unwrap();
    // Settle at the grasp point untouched: no back-off.
    let (y0, z0) = run(&mut ctl, 1.0, 0.0, at);
    assert!(y0 < 1e-6, "{y0}");
    // Touched: within 0.03 s the memory is past 0.8; held touched for
    // 0.3 s (three of motor_z's tau_layer), the set-point is up by nearly
    // the whole back-off.
    let (y1, _) = run(&mut ctl, 0.03, 5.0, at);
    assert!(y1 > 0.8, "{y1}");
    let (_, z1) = run(&mut ctl, 0.27, 5.0, at);
    assert!(z1 - z0 > 0.9 * BACK_OFF_M, "{z0} -> {z1}");
    // Held: a fade of tau / (1 - hold) after the touch ended (without the
    // hold it would be gone within a few tau), then gone.
    let fade = BACK_OFF_TAU_S / (1.0 - BACK_OFF_HOLD);
    let (y2, _) = run(&mut ctl, fade, 0.0, at);
    assert!((0.5..0.8).contains(&y2), "after {fade} s: {y2}");
    let (y3, _) = run(&mut ctl, 5.0 * fade, 0.0, at);
    assert!(y3 < 0.02, "{y3}");
}
