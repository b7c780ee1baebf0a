//! The Fig. 7 failure's detector (`pnp::stuck`, docs/experiment.md "Stuck
//! on top") on scripted scenes: a re-attempt whose jaws come down too
//! closed onto the box's top is found, an ordinary failed lift (the box
//! dropped, the jaws open for the re-descent) is not.

use grasper::{Command, Env, SceneParams};
use pnp::stuck::StuckOnTop;

/// Grips a light box, lifts it 2 cm, drops it (jaws open), then comes back
/// down to the grasp height with the jaws at `redescent_closure_m` and
/// stays 1.5 s; with `recover`, then backs off (up, jaws open), comes back
/// down open and grips again; the detector after every step.
fn scripted(redescent_closure_m: f64) -> StuckOnTop {
    scripted_then(redescent_closure_m, false)
}

fn scripted_then(redescent_closure_m: f64, recover: bool) -> StuckOnTop {
    let p = SceneParams {
        object_mass_kg: 0.05,
        ..SceneParams::default()
    };
    let mut env = Env::new(p.clone()).unwrap();
    env.reset(0);
    let g = p.object_grasp_point();
    let grip = p.contact_closure_m() + 0.004;
    let up = [g[0], g[1], g[2] + 0.02];
    let high = [g[0], g[1], g[2] + 0.08];
    // (seconds, gantry set-point, closure)
    let mut script = vec![
        (3.0, g, 0.0),
        (1.0, g, grip),
        (1.0, up, grip),
        (1.0, up, 0.0),
        (1.0, high, 0.0),
        (0.5, high, redescent_closure_m),
        (2.5, g, redescent_closure_m),
    ];
    if recover {
        script.extend([
            (1.0, high, redescent_closure_m),
            (1.0, high, 0.0),
            (3.0, g, 0.0),
            (1.0, g, grip),
        ]);
    }
    let mut d = StuckOnTop::new(p.dt_s);
    for (secs, gantry_m, closure_m) in script {
        for _ in 0..(secs / p.dt_s).round() as usize {
            let o = env.step(&Command {
                gantry_m,
                closure_m,
            });
            let f = o.jaw_contact_forces_n;
            d.sample(o.time_s, f[0] + f[1] + f[2], o.floor_push_n);
        }
    }
    d
}

#[test]
fn jaws_coming_down_too_closed_on_a_re_attempt_are_stuck_on_top() {
    let p = SceneParams::default();
    let d = scripted(p.contact_closure_m() + 0.005);
    let at = d.at_s().expect("the pads on the box's top are detected");
    // Found during the re-descent, after the drop (7.5 s into the script).
    assert!(at > 7.0, "{at}");
}

#[test]
fn an_ordinary_failed_lift_is_not_stuck_on_top() {
    let d = scripted(0.0);
    assert!(!d.stuck(), "{:?}", d.at_s());
}

#[test]
fn a_grasper_that_backs_off_the_top_and_grips_again_was_not_stuck() {
    let p = SceneParams::default();
    let closed = p.contact_closure_m() + 0.005;
    assert!(scripted_then(closed, false).stuck());
    let d = scripted_then(closed, true);
    assert!(!d.stuck(), "{:?}", d.at_s());
}
