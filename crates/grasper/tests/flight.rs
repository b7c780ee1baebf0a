//! Free flight (`grasper::flight`): steps in which no pad can touch the
//! box are integrated without Rapier's jaws, the jaws then move as Rapier
//! moves them and the box, asleep or awake, far from the pads or beside
//! them, as Rapier moves it; a pad closing on the box is Rapier's before it
//! touches; a scripted trial with flight equals one without. And the pause
//! of a resting box while the jaws fly: the box stays where Rapier keeps
//! it, and trials with it equal trials without.

use grasper::scripted::pick_and_place_in;
use grasper::*;

fn scene() -> SceneParams {
    SceneParams {
        object_mass_kg: 0.3,
        ..SceneParams::default()
    }
}

/// The scene with free flight on or off; a resting box is never paused
/// (the pause has its own tests below), so that the box flown is bit for
/// bit the box Rapier steps.
fn env(flight: bool) -> Env {
    let mut env = Env::new(scene()).unwrap();
    env.set_free_flight(flight);
    env.set_pausing(false);
    env.reset(0);
    env
}

/// The commands of `legs`: each (gantry set-point, closure, steps) held
/// for its steps.
fn commands(legs: &[([f64; 3], f64, usize)]) -> Vec<Command> {
    legs.iter()
        .flat_map(|&(gantry_m, closure_m, n)| {
            std::iter::repeat_n(
                Command {
                    gantry_m,
                    closure_m,
                },
                n,
            )
        })
        .collect()
}

/// Through the air beside the box: a rest (the box, awake for its first
/// second, falls asleep), then gantry moves with accelerations, the jaws
/// closing and opening on the way.
fn moves() -> Vec<Command> {
    let legs = [
        ([0.0, 0.0, -0.05], 0.0, 300),
        ([0.06, 0.04, -0.1], 0.02, 400),
        ([-0.05, 0.08, -0.05], 0.005, 400),
        ([0.0, 0.0, -0.05], 0.0, 300),
    ];
    commands(&legs)
}

/// The bound (m) on the jaws' difference from Rapier's solution: measured
/// 2.2e-8 m (a few f32 rounding steps of a 0.3 m position); a servo
/// integrated wrongly (the gantry's velocity changes not passed on, no
/// damping, the wrong substep) is off by 1e-4 m or more.
const JAW_BOUND_M: f64 = 1.0e-6;

#[test]
fn steps_far_from_the_box_fly_and_the_jaws_and_box_move_as_rapier_moves_them() {
    let run = |flight: bool| {
        let mut env = env(flight);
        let obs: Vec<Observation> = moves().iter().map(|c| env.step(c)).collect();
        (obs, env.flight_steps())
    };
    let ((flown, n), (solved, m)) = (run(true), run(false));
    assert_eq!(m, 0, "flight off, yet {m} steps flew");
    // Every step, the box's first second awake included.
    assert_eq!(
        n as usize,
        flown.len(),
        "only {n} of {} steps flew",
        flown.len()
    );
    let mut worst = 0.0f64;
    for (k, (a, b)) in flown.iter().zip(&solved).enumerate() {
        assert_eq!(a.gantry_m, b.gantry_m, "step {k}");
        // A sleeping box is not integrated, and an awake one is the only
        // body of its island either way: bit for bit the same.
        assert_eq!(a.object_position_m, b.object_position_m, "step {k}");
        assert_eq!(a.object_rotation, b.object_rotation, "step {k}");
        assert_eq!(a.jaw_contact_forces_n, [0.0; 3], "step {k}");
        for (x, y) in a.jaw_positions_m.iter().zip(b.jaw_positions_m) {
            worst = worst.max((x - y).abs());
        }
    }
    assert!(worst < JAW_BOUND_M, "jaws differ by {worst} m");
    // And they went where they were sent.
    let last = flown.last().unwrap();
    assert!(
        last.jaw_positions_m.iter().all(|q| q.abs() < 1e-4),
        "{last:?}"
    );
}

/// Down to the box, the jaws open, then closing to `short_m` short of
/// the box (m of travel) and holding there, then opening and up again.
fn hover(short_m: f64) -> Vec<Command> {
    let p = scene();
    let g = p.object_grasp_point();
    let mut up = g;
    up[2] += 0.03;
    let legs = [
        (g, 0.0, 700),
        (g, p.contact_closure_m() - short_m, 700),
        (g, 0.0, 200),
        (up, 0.0, 400),
    ];
    commands(&legs)
}

/// Each step's observation and whether it flew.
fn run_flights(flight: bool, cmds: &[Command]) -> Vec<(Observation, bool)> {
    run_in(&mut env(flight), cmds)
}

/// Each step's observation in `env` and whether it flew.
fn run_in(env: &mut Env, cmds: &[Command]) -> Vec<(Observation, bool)> {
    cmds.iter()
        .map(|c| {
            let before = env.flight_steps();
            let o = env.step(c);
            (o, env.flight_steps() > before)
        })
        .collect()
}

#[test]
fn pads_hovering_near_the_awake_box_fly_and_the_box_moves_as_rapier_moves_it() {
    let cmds = hover(0.004);
    let (flown, solved) = (run_flights(true, &cmds), run_flights(false, &cmds));
    assert!(
        solved.iter().all(|(_, f)| !f),
        "flight off, yet a step flew"
    );
    let p = scene();
    // Where every pad sits within Rapier's prediction distance of the box
    // (2 cm, its contacts there speculative) and 4 mm from it: the hold.
    let held = 1000..1400;
    assert!(
        held.clone().all(|k| flown[k].1),
        "a step of the hold was solved by Rapier"
    );
    for k in held.clone() {
        let travel = flown[k].0.jaw_positions_m;
        let gap = p.contact_closure_m() - travel[0];
        assert!(
            (0.003..0.005).contains(&gap),
            "step {k}: {gap} m from the box"
        );
    }
    // The box, awake beside the pads the whole time (they keep it awake),
    // is bit for bit Rapier's at every step, flown or not.
    for (k, ((a, _), (b, _))) in flown.iter().zip(&solved).enumerate() {
        assert_eq!(a.object_position_m, b.object_position_m, "step {k}");
        assert_eq!(a.object_rotation, b.object_rotation, "step {k}");
        assert_eq!(a.jaw_contact_forces_n, b.jaw_contact_forces_n, "step {k}");
        for (x, y) in a.jaw_positions_m.iter().zip(b.jaw_positions_m) {
            assert!((x - y).abs() < JAW_BOUND_M, "step {k}: jaws {x} and {y}");
        }
    }
}

#[test]
fn a_pad_closing_on_the_box_is_solved_by_rapier_before_it_touches() {
    let p = scene();
    // Closing through the box: the pads reach it in the second leg.
    let flown = run_flights(true, &hover(-0.003));
    let touch = flown
        .iter()
        .position(|(o, _)| o.jaw_contact_forces_n.iter().any(|f| *f > 0.0))
        .expect("the pads never touched the box");
    let last_flown = flown[..touch].iter().rposition(|(_, f)| *f).unwrap();
    // The last flown step leaves the pads apart from the box by more than
    // their sweep, the box's motion and a step's closing: Rapier solves at
    // least the step before the touch.
    assert!(
        last_flown + 1 < touch,
        "flew at {last_flown}, touched at {touch}"
    );
    // And not much earlier: within 3 mm of the box (a step's closing is
    // 0.83 mm at the defaults).
    let travel = flown[last_flown].0.jaw_positions_m;
    let gap = p.contact_closure_m() - travel.iter().cloned().fold(0.0, f64::max);
    assert!(gap < 0.003, "last flown {gap} m from the box");
}

/// A scripted trial with flight and one without: the same verdict, the
/// final box position within 0.1 mm and the peak jaw force within 0.5 %
/// (measured: equal to every printed digit). Most of its steps fly.
#[test]
fn a_scripted_trial_with_flight_equals_one_without() {
    let run = |flight: bool| {
        let mut env = Env::new(scene()).unwrap();
        env.set_free_flight(flight);
        env.set_pausing(false);
        let o = pick_and_place_in(&mut env, 3.0, 1).unwrap();
        (o, env.flight_steps())
    };
    let ((flown, n), (solved, _)) = (run(true), run(false));
    assert!(flown.placed && solved.placed, "{flown:?} {solved:?}");
    assert!(n >= 1900, "only {n} of {} steps flew", flown.steps);
    let d = (flown.final_distance_m - solved.final_distance_m).abs();
    assert!(d < 1e-4, "final distances differ by {d} m");
    let f = (flown.max_force_n / solved.max_force_n - 1.0).abs();
    assert!(f < 0.005, "peak forces differ by {:.3} %", 100.0 * f);
}

/// The bound (m) on the paused box's difference from Rapier's: measured
/// 8e-8 m over the hover's 1,842 paused steps (the resting box's jitter,
/// which the pause leaves out).
const PAUSED_BOUND_M: f64 = 1.0e-6;

#[test]
fn a_resting_box_beside_flying_pads_is_paused_and_stays_where_rapier_keeps_it() {
    let cmds = hover(0.004);
    let mut paused_env = env(true);
    paused_env.set_pausing(true);
    let (paused, solved) = (run_in(&mut paused_env, &cmds), run_flights(false, &cmds));
    let n = paused_env.paused_steps();
    // The box rests from its first steps on; the pads hover around it
    // for 1,600 steps, all flown: all but the rest before the pause.
    assert!(n >= 1400, "only {n} steps paused");
    assert!(n as usize <= cmds.len(), "{n}");
    let mut worst = 0.0f64;
    for (k, ((a, _), (b, _))) in paused.iter().zip(&solved).enumerate() {
        for (x, y) in a.object_position_m.iter().zip(b.object_position_m) {
            worst = worst.max((x - y).abs());
        }
        for (x, y) in a.object_rotation.iter().zip(b.object_rotation) {
            assert!((x - y).abs() < 1e-5, "step {k}: rotation {x} and {y}");
        }
        assert_eq!(a.jaw_contact_forces_n, [0.0; 3], "step {k}");
    }
    assert!(
        worst < PAUSED_BOUND_M,
        "the paused box {worst} m off Rapier's"
    );
    // Without the pause the same run is bit for bit Rapier's (the test
    // above): the pause is what differs.
    assert!(worst > 0.0, "the paused box never left Rapier's path");
}

/// Scripted trials of three boxes with the pause and without: the same
/// verdict, the final box position within 0.1 mm and the peak jaw force
/// within 0.5 % (measured: 0.05-0.3 %; 0.2-0.9 % over 0.1-0.5 kg in steps
/// of 0.1 kg). A pause before the floor's contact impulses have settled
/// (0.1 s of rest instead of 0.6 s) is 2.3 % off.
#[test]
fn a_scripted_trial_with_pausing_equals_one_without() {
    for mass in [0.2, 0.3, 0.5] {
        let run = |pausing: bool| {
            let mut env = Env::new(SceneParams {
                object_mass_kg: mass,
                ..SceneParams::default()
            })
            .unwrap();
            env.set_pausing(pausing);
            let o = pick_and_place_in(&mut env, 3.0, 1).unwrap();
            (o, env.paused_steps())
        };
        let ((paused, n), (stepped, m)) = (run(true), run(false));
        assert_eq!(m, 0);
        assert!(
            n >= 2000,
            "{mass} kg: only {n} of {} steps paused",
            paused.steps
        );
        assert_eq!(
            paused.placed, stepped.placed,
            "{mass} kg: {paused:?} {stepped:?}"
        );
        let d = (paused.final_distance_m - stepped.final_distance_m).abs();
        assert!(d < 1e-4, "{mass} kg: final distances differ by {d} m");
        let f = (paused.max_force_n / stepped.max_force_n - 1.0).abs();
        assert!(
            f < 0.005,
            "{mass} kg: peak forces differ by {:.3} %",
            100.0 * f
        );
    }
}

/// A box woken from Rapier's sleep has lost its contact impulses, so its
/// rest for a pause starts again: after resting asleep with flight off,
/// then woken by the pads coming near with flight on, it is stepped for
/// at least the pause's rest before it is paused.
#[test]
fn a_box_woken_from_sleep_rests_again_before_it_is_paused() {
    let p = scene();
    let mut env = Env::new(p.clone()).unwrap();
    env.set_free_flight(false);
    env.reset(0);
    let home = Command {
        gantry_m: [0.0; 3],
        closure_m: 0.0,
    };
    for _ in 0..400 {
        env.step(&home);
    }
    assert!(env.object_sleeping(), "the resting box should be asleep");
    env.set_free_flight(true);
    let cmds = hover(0.004);
    let mut woken = None;
    for (k, c) in cmds.iter().enumerate() {
        env.step(c);
        if woken.is_none() && !env.object_sleeping() {
            woken = Some(k);
        }
        if let Some(w) = woken {
            if env.paused_steps() > 0 {
                let rest = (grasper::flight::PAUSE_AFTER_S / p.dt_s).round() as usize;
                assert!(k >= w + rest, "woken at step {w}, paused at {k}");
                return;
            }
        }
    }
    panic!("the box was never paused (woken at {woken:?})");
}
