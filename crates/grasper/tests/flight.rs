//! Free flight (`grasper::flight`): steps far from the box are integrated
//! without Rapier's jaws, the jaws then move as Rapier moves them and the
//! box, asleep or awake, as Rapier moves it, a pad nearing the box is
//! Rapier's steps before it could touch, and a scripted trial with flight
//! equals one without.

use grasper::flight::clearance_m;
use grasper::scripted::pick_and_place_in;
use grasper::*;

fn scene() -> SceneParams {
    SceneParams {
        object_mass_kg: 0.3,
        ..SceneParams::default()
    }
}

fn env(flight: bool) -> Env {
    let mut env = Env::new(scene()).unwrap();
    env.set_free_flight(flight);
    env.reset(0);
    env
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

#[test]
fn a_pad_nearing_the_box_is_solved_by_rapier_steps_before_it_could_touch() {
    let p = scene();
    let mut env = env(true);
    let g = p.object_grasp_point();
    // From home down to the grasp point, jaws open, then close on the box.
    let descend = Command {
        gantry_m: g,
        closure_m: 0.0,
    };
    let close = Command {
        closure_m: p.contact_closure_m() + 0.003,
        ..descend
    };
    let mut last_flown = None;
    let mut first_touch = None;
    for k in 0..1500 {
        let before = env.flight_steps();
        let cmd = if k < 900 { &descend } else { &close };
        let o = env.step(cmd);
        if env.flight_steps() > before {
            assert!(first_touch.is_none(), "step {k} flew after the touch");
            last_flown = Some(k);
        }
        if first_touch.is_none() && o.jaw_contact_forces_n.iter().any(|f| *f > 0.0) {
            first_touch = Some(k);
        }
    }
    let (flown, touch) = (last_flown.unwrap(), first_touch.unwrap());
    // A pad closes on the box by at most the gantry's and the jaw's speed
    // limits times a step, so the last flown step comes at least the
    // clearance (Rapier's default prediction distance, 2 cm, and a step's
    // closing) over that many steps before the touch: 24 at the defaults.
    let closing = (p.gantry_max_speed_m_s + p.jaw_max_speed_m_s) * p.dt_s;
    let steps = (clearance_m(&p, 0.02) / closing).floor() as usize;
    assert!(steps >= 24, "{steps}");
    assert!(
        touch >= flown + steps,
        "flew at step {flown}, touched at {touch}: fewer than {steps} steps apart"
    );
}

/// A scripted trial with flight and one without: the same verdict, the
/// final box position within 0.1 mm and the peak jaw force within 0.5 %
/// (measured: equal to every printed digit). Most of its steps fly.
#[test]
fn a_scripted_trial_with_flight_equals_one_without() {
    let run = |flight: bool| {
        let mut env = Env::new(scene()).unwrap();
        env.set_free_flight(flight);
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
