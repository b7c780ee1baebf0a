//! A scripted pick-and-place on [`Env`], for tests and benchmarks only: reach
//! the box, close with a given squeeze, lift, carry to the target, lower,
//! open, retreat; 15 s of simulated time in all.
//!
//! It is open-loop on time (each move lasts its distance over the speed limit
//! plus a settle time), not a controller and not the paper's SNS.

use crate::grip::squeeze_closure_m;
use crate::{Command, Env, GrasperError, SceneParams};
use scene::check;

/// Simulated duration of one trial (s).
pub const TRIAL_S: f64 = 15.0;
/// Height (m) above the grasp height at which the box is carried.
pub const CARRY_LIFT_M: f64 = 0.05;
/// Settle time (s) added after each move.
const SETTLE_S: f64 = 0.25;

/// The result of one scripted trial.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct ScriptedOutcome {
    /// Box on the floor (centre within 2 mm of its rest height), released (no
    /// jaw force), and within 0.02 m (xy) of the target at the end.
    pub placed: bool,
    /// Final xy distance (m) from the box centre to the target.
    pub final_distance_m: f64,
    /// Maximum over time of the summed jaw forces (N).
    pub max_force_n: f64,
    /// Physics steps run.
    pub steps: usize,
}

/// One scripted move: gantry set-point (m), closure (m), duration (s).
struct Move {
    gantry_m: [f64; 3],
    closure_m: f64,
    duration_s: f64,
}

/// The moves of the script for `p` with grasp closure `closure_m` (m).
fn script(p: &SceneParams, closure_m: f64) -> Vec<Move> {
    let v = p.gantry_max_speed_m_s;
    let travel = |a: [f64; 3], b: [f64; 3]| {
        let d = (0..3).map(|i| (a[i] - b[i]).abs()).fold(0.0, f64::max);
        d / v + SETTLE_S
    };
    let jaw_time = closure_m / p.jaw_max_speed_m_s + 0.5;
    let grasp = p.object_grasp_point();
    let above_object = [grasp[0], grasp[1], grasp[2] + CARRY_LIFT_M];
    let release = p.target_release_point();
    let above_target = [release[0], release[1], release[2] + CARRY_LIFT_M];
    let mv = |gantry_m, closure_m, duration_s| Move {
        gantry_m,
        closure_m,
        duration_s,
    };
    vec![
        mv(grasp, 0.0, travel([0.0; 3], grasp)),
        mv(grasp, closure_m, jaw_time),
        mv(above_object, closure_m, travel(grasp, above_object)),
        mv(above_target, closure_m, travel(above_object, above_target)),
        mv(release, closure_m, travel(above_target, release)),
        mv(release, 0.0, jaw_time),
        mv(above_target, 0.0, f64::INFINITY),
    ]
}

/// Runs one 15 s scripted trial with `squeeze_n` (N) per jaw on the scene
/// `params`; `seed` drives the sensor noise.
pub fn pick_and_place(
    params: &SceneParams,
    squeeze_n: f64,
    seed: u64,
) -> Result<ScriptedOutcome, GrasperError> {
    pick_and_place_in(&mut Env::new(params.clone())?, squeeze_n, seed)
}

/// [`pick_and_place`] in a given environment (reset first), e.g. one with
/// sleeping turned off ([`Env::set_sleeping`]).
pub fn pick_and_place_in(
    env: &mut Env,
    squeeze_n: f64,
    seed: u64,
) -> Result<ScriptedOutcome, GrasperError> {
    let params = &env.params().clone();
    let limit = params.jaw_max_force_n;
    check(
        "squeeze_n",
        squeeze_n,
        |v| v > 0.0 && v <= limit,
        "must be > 0 N and <= jaw_max_force_n",
    )?;
    let mut obs = env.reset(seed);
    let moves = script(params, squeeze_closure_m(params, squeeze_n));
    let steps = (TRIAL_S / params.dt_s).round() as usize;
    let (mut index, mut move_start_s, mut max_force_n) = (0, 0.0, 0.0_f64);
    for _ in 0..steps {
        while index + 1 < moves.len() && obs.time_s - move_start_s >= moves[index].duration_s {
            move_start_s += moves[index].duration_s;
            index += 1;
        }
        let m = &moves[index];
        obs = env.step(&Command {
            gantry_m: m.gantry_m,
            closure_m: m.closure_m,
        });
        max_force_n = max_force_n.max(obs.jaw_contact_forces_n.iter().sum());
    }
    let [x, y, z] = obs.object_position_m;
    let final_distance_m = (x - params.target_m[0]).hypot(y - params.target_m[1]);
    let on_floor = (z - 0.5 * params.object_size_m[2]).abs() < 0.002;
    let released = obs.jaw_contact_forces_n.iter().all(|f| *f == 0.0);
    Ok(ScriptedOutcome {
        placed: on_floor && released && final_distance_m < 0.02,
        final_distance_m,
        max_force_n,
        steps,
    })
}
