//! Sleeping of resting bodies (`grasper::sleep`): the box falls asleep
//! while it rests, wakes when a jaw touches it, the jaws sleep with a
//! resting gantry and wake on a new command, and a scripted trial with
//! sleeping equals one without within stated tolerances.

use grasper::scripted::pick_and_place_in;
use grasper::*;

fn scene() -> SceneParams {
    SceneParams {
        object_mass_kg: 0.3,
        ..SceneParams::default()
    }
}

fn hold(env: &mut Env, cmd: &Command, steps: usize) -> Observation {
    let mut obs = env.step(cmd);
    for _ in 1..steps {
        obs = env.step(cmd);
    }
    obs
}

/// The scene, an environment whose open jaws have stood around the box at
/// the grasp point for 900 steps (3.75 s: the box has come to rest), and
/// the command that holds them there. The resting box is not paused
/// (`grasper::flight`), so that it sleeps.
fn open_jaws_around_the_resting_box() -> (SceneParams, Env, Command) {
    let p = scene();
    let mut env = Env::new(p.clone()).unwrap();
    env.set_pausing(false);
    env.reset(0);
    let open = Command {
        gantry_m: p.object_grasp_point(),
        closure_m: 0.0,
    };
    hold(&mut env, &open, 900);
    (p, env, open)
}

#[test]
fn a_sleeping_box_wakes_when_a_jaw_touches_it() {
    let (p, mut env, open) = open_jaws_around_the_resting_box();
    let g = open.gantry_m;
    assert!(env.object_sleeping(), "the resting box should be asleep");
    let rest = env.step(&open).object_position_m;
    let close = Command {
        gantry_m: g,
        closure_m: p.contact_closure_m() + 0.003,
    };
    let mut touched = None;
    for k in 0..240 {
        let o = env.step(&close);
        if o.jaw_contact_forces_n.iter().any(|f| *f > 0.0) {
            touched = Some(k);
            break;
        }
    }
    assert!(touched.is_some(), "the jaws never touched the box");
    // Rapier wakes it as the jaws come within its contact prediction
    // distance, so at the latest at the first touch.
    assert!(!env.object_sleeping(), "a touched box must be awake");
    // Awake, it is squeezed and lifted with the grasper.
    hold(&mut env, &close, 120);
    let lift = Command {
        gantry_m: [g[0], g[1], g[2] + 0.03],
        ..close
    };
    let o = hold(&mut env, &lift, 120);
    let rise = o.object_position_m[2] - rest[2];
    assert!(
        (rise - 0.03).abs() < 0.005,
        "box rose {rise} m, not with the grasper"
    );
}

#[test]
fn resting_jaws_sleep_and_follow_a_new_command() {
    let p = scene();
    let mut env = Env::new(p.clone()).unwrap();
    // Far from the box the steps would fly (`grasper::flight`), and Rapier,
    // not stepped, would never put the jaws to sleep.
    env.set_free_flight(false);
    env.reset(0);
    let home = Command {
        gantry_m: [0.0, 0.0, -0.1],
        closure_m: 0.0,
    };
    hold(&mut env, &home, 400);
    assert!(env.jaws_sleeping(), "jaws of a resting gantry should sleep");
    // A closure command wakes them: they travel at the jaw speed.
    let close = Command {
        closure_m: 0.01,
        ..home
    };
    let o = hold(&mut env, &close, 240);
    for x in o.jaw_positions_m {
        assert!((x - 0.01).abs() < 5e-4, "jaw at {x} m, commanded 0.01 m");
    }
    // So does a gantry move: the jaws stay on the gantry.
    let moved = Command {
        gantry_m: [0.05, 0.0, -0.1],
        ..close
    };
    hold(&mut env, &close, 200);
    let o = hold(&mut env, &moved, 240);
    assert!((o.gantry_m[0] - 0.05).abs() < 1e-9, "{:?}", o.gantry_m);
    for x in o.jaw_positions_m {
        assert!((x - 0.01).abs() < 5e-4, "jaw at {x} m after the move");
    }
}

/// Tolerances: the final box position within 1 mm, the peak summed jaw
/// force within 2 %, the same verdict. A sleeping body has exactly zero
/// velocity where an awake resting one jitters at well under 1 mm/s.
#[test]
fn a_trial_with_sleeping_equals_one_without_within_tolerance() {
    let run = |sleeping: bool| {
        let mut env = Env::new(scene()).unwrap();
        env.set_sleeping(sleeping);
        env.set_pausing(false);
        pick_and_place_in(&mut env, 3.0, 1).unwrap()
    };
    let (asleep, awake) = (run(true), run(false));
    assert!(asleep.placed && awake.placed, "{asleep:?} {awake:?}");
    let d = (asleep.final_distance_m - awake.final_distance_m).abs();
    assert!(d < 1e-3, "final distances differ by {d} m");
    let f = (asleep.max_force_n / awake.max_force_n - 1.0).abs();
    assert!(f < 0.02, "peak forces differ by {:.2} %", 100.0 * f);
}

/// A box the pads touch never falls asleep, not even when it and the
/// commands rest: a held box may be slipping slowly, and sleep would
/// freeze the slip. Nor does one with the open pads still around it
/// (within the clearance). Once released, resting and the pads gone, it
/// sleeps again.
#[test]
fn a_held_box_never_sleeps() {
    let (p, mut env, open) = open_jaws_around_the_resting_box();
    let g = open.gantry_m;
    let close = Command {
        closure_m: p.contact_closure_m() + 0.003,
        ..open
    };
    hold(&mut env, &close, 240);
    let lift = Command {
        gantry_m: [g[0], g[1], g[2] + 0.03],
        ..close
    };
    let mut o = env.step(&lift);
    for k in 0..960 {
        o = env.step(&lift);
        let touched = o.jaw_contact_forces_n.iter().any(|f| *f > 0.0);
        assert!(
            !(touched && env.object_sleeping()),
            "held box asleep at step {k}"
        );
    }
    assert!(
        o.object_position_m[2] > 0.5 * 0.0345 + 0.02,
        "not held: {o:?}"
    );
    let release = Command {
        closure_m: 0.0,
        ..lift
    };
    hold(&mut env, &release, 720);
    assert!(
        !env.object_sleeping(),
        "the released box asleep with the pads around it"
    );
    let away = Command {
        gantry_m: [g[0], g[1], g[2] + 0.1],
        ..release
    };
    hold(&mut env, &away, 720);
    assert!(
        env.object_sleeping(),
        "the released, resting box should sleep once the pads are gone"
    );
}
