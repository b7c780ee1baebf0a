//! The grip test: close the jaws on the box with a given force per jaw, lift
//! 0.1 m in 1 s, hold 2 s, and report whether the box stayed in the grip.
//!
//! It is a fixed script on [`Env`], not a controller. The squeeze is set
//! open-loop: the closure is the jaw travel at which the centred box touches
//! all three jaws ([`SceneParams::contact_closure_m`]) plus the pad
//! compression at which the soft-jaw law gives the requested force
//! ([`crate::soft_jaw_compression_m`]). A closed loop on the measured force
//! would overshoot by about 0.4 N per step at the jaw speed limit, which is
//! more than the whole squeeze for a 0.05 kg box.
//!
//! What the measured forces show: jaws 1 and 2 meet the box's vertical edges
//! first and, on the floor, the box wedges there instead of sliding to the
//! centre (Coulomb: the push toward jaw 0 is only `2 F (0.5 - 0.866 mu)`,
//! 0.13 F at mu 0.5, against the floor friction). So jaws 1 and 2 report
//! more than the requested squeeze and jaw 0 less (for a 0.5 kg box at a
//! 4.9 N request: about [0.06, 7.2, 7.2] N). The requested squeeze is the
//! per-jaw force of the centred, three-jaw equilibrium; measured holding
//! thresholds sit at 1.10-1.20 x m g / (3 mu) of it.

use crate::{soft_jaw_compression_m, Command, Env, GrasperError, Observation, SceneParams};
use scene::{check, Rule};

/// Lift height (m) and its duration (s) at the 0.1 m/s gantry limit.
pub const LIFT_M: f64 = 0.1;
/// Hold duration after the lift (s).
pub const HOLD_S: f64 = 2.0;
/// The box counts as held when it slipped less than this (m) relative to the gripper.
pub const HELD_SLIP_LIMIT_M: f64 = 0.01;

/// One grip-test request.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GripTest {
    /// Box mass (kg, > 0).
    pub mass_kg: f64,
    /// Squeeze per jaw (N, > 0 and <= `jaw_max_force_n`).
    pub squeeze_n: f64,
    /// Object friction coefficient (>= 0); `None` keeps `object_friction`.
    /// Jaw-box friction is `jaw_friction` x this (1.0 x mu by default).
    pub friction: Option<f64>,
    /// Pad pressure (psi, > 0).
    pub pressure_psi: f64,
}

/// What the grip test measured.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct GripReport {
    /// True if the box slipped less than [`HELD_SLIP_LIMIT_M`] by the end of the hold.
    pub held: bool,
    /// Gripper rise minus box rise at the end of the hold (mm).
    pub slip_mm: f64,
    /// Mean per-jaw normal force over the last 0.25 s before the lift (N).
    pub jaw_forces_n: [f64; 3],
}

impl GripTest {
    /// Refuses bad requests, naming the parameter and value.
    pub fn validate(&self, params: &SceneParams) -> Result<(), GrasperError> {
        Rule::POSITIVE_KG.check("mass_kg", self.mass_kg)?;
        let limit = params.jaw_max_force_n;
        check(
            "squeeze_n",
            self.squeeze_n,
            |v| v > 0.0 && v <= limit,
            "must be > 0 N and <= the jaw force limit jaw_max_force_n (20 N by default)",
        )?;
        if let Some(mu) = self.friction {
            Rule::NON_NEGATIVE.check("friction", mu)?;
        }
        Rule::PRESSURE_PSI.check("pressure_psi", self.pressure_psi)
    }

    /// The scene of this test: `params` with its mass, pressure and friction, no sensor noise.
    pub fn scene(&self, params: &SceneParams) -> SceneParams {
        SceneParams {
            object_mass_kg: self.mass_kg,
            pressure_psi: self.pressure_psi,
            object_friction: self.friction.unwrap_or(params.object_friction),
            gripper_noise_m: 0.0,
            ..params.clone()
        }
    }
}

/// Closure (m of jaw travel) that squeezes the centred box with `squeeze_n`
/// (N) per jaw, capped at the jaw travel (where the force is then lower).
pub fn squeeze_closure_m(params: &SceneParams, squeeze_n: f64) -> f64 {
    let c = params.contact_closure_m() + soft_jaw_compression_m(params.pressure_psi, squeeze_n);
    c.clamp(0.0, params.jaw_travel_m)
}

/// Runs `cmd` for `seconds` (s) and returns the observations.
pub(crate) fn hold(env: &mut Env, cmd: &Command, seconds: f64) -> Vec<Observation> {
    let steps = (seconds / env.params().dt_s).ceil() as usize;
    (0..steps).map(|_| env.step(cmd)).collect()
}

/// Runs the grip test on the scene `params` modified by `test`.
pub fn run(params: &SceneParams, test: &GripTest) -> Result<GripReport, GrasperError> {
    test.validate(params)?;
    let scene = test.scene(params);
    let mut env = Env::new(scene.clone())?;
    env.reset(0);
    let grasp = scene.object_grasp_point();
    let v = scene.gantry_max_speed_m_s;
    hold(
        &mut env,
        &Command {
            gantry_m: grasp,
            closure_m: 0.0,
        },
        grasp[2].abs() / v + 0.2,
    );

    let closure_m = squeeze_closure_m(&scene, test.squeeze_n);
    let close = Command {
        gantry_m: grasp,
        closure_m,
    };
    hold(&mut env, &close, closure_m / scene.jaw_max_speed_m_s + 0.5);
    let settled = hold(&mut env, &close, 0.25);
    let mut jaw_forces_n = [0.0; 3];
    for o in &settled {
        for (sum, f) in jaw_forces_n.iter_mut().zip(o.jaw_contact_forces_n) {
            *sum += f / settled.len() as f64;
        }
    }
    let before = settled.last().copied().unwrap_or_else(|| env.step(&close));

    let lifted = [grasp[0], grasp[1], grasp[2] + LIFT_M];
    let lift = Command {
        gantry_m: lifted,
        closure_m,
    };
    hold(&mut env, &lift, LIFT_M / v);
    let after = hold(&mut env, &lift, HOLD_S).pop().unwrap_or(before);

    let rise_gripper = after.gantry_m[2] - before.gantry_m[2];
    let rise_object = after.object_position_m[2] - before.object_position_m[2];
    let slip_m = rise_gripper - rise_object;
    Ok(GripReport {
        held: slip_m < HELD_SLIP_LIMIT_M,
        slip_mm: slip_m * 1000.0,
        jaw_forces_n,
    })
}
