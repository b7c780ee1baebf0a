//! The touch sensors on the jaws' top and outer faces (docs/scene.md,
//! "Touch sensors"): a scripted descent with the jaws too closed onto the
//! box's top is felt by the top sensors and not by the pads; without the
//! sensors every touch reading is 0; the carriage's give
//! (`grasper_z_yield_m`) lets the sensed gantry reach the set-point while
//! the jaws rest on the top.

use grasper::{Command, Env, Observation, SceneParams};

/// Comes down onto the box with the jaws at `closure_m` for 4 s; the
/// last observation.
fn descend(p: SceneParams, closure_m: f64) -> Observation {
    let mut env = Env::new(p.clone()).unwrap();
    let mut obs = env.reset(3);
    let g = p.object_grasp_point();
    let high = [g[0], g[1], g[2] + 0.08];
    for (secs, gantry_m) in [(3.5, high), (4.0, g)] {
        for _ in 0..(secs / p.dt_s).round() as usize {
            obs = env.step(&Command {
                gantry_m,
                closure_m,
            });
        }
    }
    obs
}

fn with_touch() -> SceneParams {
    SceneParams {
        touch_sensors: 1.0,
        ..SceneParams::default()
    }
}

#[test]
fn jaws_on_the_box_top_are_felt_by_the_top_sensors_and_not_by_the_pads() {
    let p = with_touch();
    let obs = descend(p.clone(), p.contact_closure_m() + 0.005);
    let top: f64 = obs.sensed_touch_n[..3].iter().sum();
    let pads: f64 = obs.sensed_jaw_forces_n.iter().sum();
    assert!(top > 2.0, "top sensors {:?}", obs.sensed_touch_n);
    assert!(pads < 0.5, "pads {:?}", obs.sensed_jaw_forces_n);
    assert!(obs.floor_push_n > 1.0, "{}", obs.floor_push_n);
    // The gantry stalled above the grasp height: the jaws rest on the top.
    assert!(obs.gantry_m[2] > p.object_grasp_point()[2] + 0.02);
}

#[test]
fn open_jaws_around_the_box_feel_nothing_on_top_and_no_sensors_read_zero() {
    let p = with_touch();
    let obs = descend(p, 0.0);
    assert!(
        obs.touch_n[..3].iter().all(|&f| f < 0.1),
        "{:?}",
        obs.touch_n
    );
    let off = descend(SceneParams::default(), 0.026);
    assert_eq!(off.touch_n, [0.0; 6]);
    assert_eq!(off.sensed_touch_n, [0.0; 6]);
}

#[test]
fn the_soft_body_gives_so_the_sensed_gantry_reaches_the_set_point_on_top() {
    let p = SceneParams {
        grasper_z_yield_m: 0.04,
        ..SceneParams::default()
    };
    let g = p.object_grasp_point();
    let obs = descend(p.clone(), p.contact_closure_m() + 0.005);
    assert!(obs.z_stalled);
    assert!(obs.gantry_m[2] > g[2] + 0.02, "{:?}", obs.gantry_m);
    assert!(
        (obs.sensed_gantry_m[2] - g[2]).abs() < 1e-9,
        "{:?}",
        obs.sensed_gantry_m
    );
}
