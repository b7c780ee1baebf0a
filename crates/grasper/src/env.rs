//! The grasper scene in Rapier and the environment that steps it.
//!
//! Construction (see the crate docs for why): a kinematic gantry body carries
//! three dynamic, rotation-locked jaw bodies on impulse joints that lock the
//! two linear axes across the jaw's travel. Each jaw's
//! force-based position servo *is* the soft pad: its target is the jaw
//! carrier position (rate-limited closure), its stiffness is re-set every
//! step to the secant stiffness of the soft-jaw law at the current
//! compression, and its force is capped at the carrier limit. The jaw body's
//! collider is the pad face. Jaws collide only with the object.
//!
//! This module is not a controller: [`Env::step`] applies one [`Command`] for
//! one time step and reports an [`Observation`].

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rapier3d::glamx::DVec3;
use rapier3d::prelude::*;

use crate::flight::{self, Flight, JawLimits, Servo};
use crate::pad::PadPressure;
use crate::sleep;
use crate::touch::{touch_forces_n, TouchNoise, TOUCH_READINGS};
use scene::{
    soft_jaw_secant_stiffness_n_m, Command, GrasperError, Observation, SceneParams, SoftJawLaw,
    JAW_ANGLES_RAD,
};

/// Rapier handles of one built scene.
struct Scene {
    world: PhysicsWorld,
    gantry: RigidBodyHandle,
    jaws: [RigidBodyHandle; 3],
    jaw_colliders: [ColliderHandle; 3],
    joints: [ImpulseJointHandle; 3],
    object: RigidBodyHandle,
    object_collider: ColliderHandle,
    floor_collider: ColliderHandle,
}

/// Stiffness (N/m) the stalled vertical axis assumes for the pads, box and
/// floor in series when it yields to bring the push back to its limit
/// (`solver_iterations` = Rapier substeps per step). It must sit above the
/// chain's stiffness as the solver resolves it, else the yield overshoots
/// and the axis hunts between losing the box and hitting it again, and not
/// so far above that the first impact's overshoot bleeds off too slowly.
/// That stiffness rises with the substep count. Measured (push within
/// 1.5 N of the limit over the last second of the stall test's motion, boxes
/// 0.05, 0.3, 0.5 and 1 kg at 1.5, 2.5 and 3.5 psi): with 2 substeps 1.5e5
/// holds for all of them (2e5 hunts with 1 kg; the test's 0.5 kg box alone
/// holds from 1e5 to 3e5); with 1 substep 1.5e5 holds except at 0.05 kg;
/// with 3 or 4 substeps 1e7 holds except at 0.05 kg, and at 1 kg with 3.
fn stall_stiffness_n_m(solver_iterations: usize) -> f64 {
    if solver_iterations <= 2 {
        1.5e5
    } else {
        1.0e7
    }
}

/// Collision groups: jaws touch only the object; object and floor touch everything.
const JAW_GROUP: Group = Group::GROUP_1;
const OBJECT_GROUP: Group = Group::GROUP_2;
const FLOOR_GROUP: Group = Group::GROUP_3;

/// Distance (m) from the grasper axis to a pad centre at zero travel.
fn pad_centre_radius_m(p: &SceneParams) -> f64 {
    p.jaw_open_radius_m + 0.5 * p.pad_size_m[2]
}

/// Radial unit vector (world = gantry orientation) of jaw `i`.
fn radial(i: usize) -> Vec3 {
    let a = JAW_ANGLES_RAD[i];
    Vec3::new(a.cos() as f32, a.sin() as f32, 0.0)
}

/// Builds the scene of `p` (assumed valid) with the gantry at home and jaws
/// open; the box and jaws may fall asleep if `sleeping` ([`crate::sleep`]).
fn build_scene(p: &SceneParams, sleeping: bool) -> Scene {
    let mut world = PhysicsWorld::new();
    world.gravity = Vec3::new(0.0, 0.0, -p.gravity_m_s2 as f32);
    let ip = &mut world.integration_parameters;
    ip.dt = p.dt_s as f32;
    ip.num_solver_iterations = p.solver_iterations;
    let soft = SpringCoefficients::new(
        p.contact_frequency_hz as f32,
        p.contact_damping_ratio as f32,
    );
    ip.contact_softness = soft;
    ip.static_contact_softness = soft;
    ip.contact_recycling = false;
    // No continuous collision detection: nothing here moves fast enough to
    // tunnel (the gantry and jaws at 0.1 m/s, 0.4 mm per step, against
    // 17 mm pads and a 34.5 mm box), and its pass was 2 % of a trial's
    // time (docs/performance.md). Bit-identical on the golden scenes.
    ip.max_ccd_substeps = 0;

    // Floor: top face at world z = 0.
    let floor_collider = world.insert_collider(
        ColliderBuilder::cuboid(2.0, 2.0, 0.05)
            .translation(Vec3::new(0.0, 0.0, -0.05))
            .friction(p.floor_friction as f32)
            .friction_combine_rule(CoefficientCombineRule::Multiply)
            .collision_groups(InteractionGroups::new(
                FLOOR_GROUP,
                Group::ALL,
                InteractionTestMode::And,
            )),
        None,
    );

    let [sx, sy, sz] = p.object_size_m.map(|v| v as f32);
    let (object, object_collider) = world.insert(
        RigidBodyBuilder::dynamic()
            .translation(Vec3::new(
                p.object_start_m[0] as f32,
                p.object_start_m[1] as f32,
                0.5 * sz,
            ))
            .can_sleep(false),
        ColliderBuilder::cuboid(0.5 * sx, 0.5 * sy, 0.5 * sz)
            .mass(p.object_mass_kg as f32)
            .friction(p.object_friction as f32)
            .friction_combine_rule(CoefficientCombineRule::Multiply)
            .collision_groups(InteractionGroups::new(
                OBJECT_GROUP,
                Group::ALL,
                InteractionTestMode::And,
            )),
    );

    let home = Vec3::new(0.0, 0.0, p.home_height_m() as f32);
    let gantry = world.insert_body(RigidBodyBuilder::kinematic_position_based().translation(home));

    let jaws = [0, 1, 2].map(|i| add_jaw(&mut world, p, gantry, i));
    sleep::set_activation(&mut world, object, &jaws.map(|j| j.0), sleeping);
    Scene {
        gantry,
        jaws: jaws.map(|j| j.0),
        jaw_colliders: jaws.map(|j| j.1),
        joints: jaws.map(|j| j.2),
        object,
        object_collider,
        floor_collider,
        world,
    }
}

/// Adds jaw `i` (pad body, pad collider, prismatic joint to the gantry) at zero travel.
fn add_jaw(
    world: &mut PhysicsWorld,
    p: &SceneParams,
    gantry: RigidBodyHandle,
    i: usize,
) -> (RigidBodyHandle, ColliderHandle, ImpulseJointHandle) {
    let r = radial(i);
    let rc = pad_centre_radius_m(p) as f32;
    let home = Vec3::new(0.0, 0.0, p.home_height_m() as f32);
    let [pw, ph, pt] = p.pad_size_m.map(|v| v as f32);
    // The body keeps the gantry's orientation (so both joint frames agree);
    // only the collider is turned to face the axis.
    // Rotations locked on the body itself (infinite angular inertia), so the
    // joint needs only the two linear locks: see the crate docs.
    let (jaw, collider) = world.insert(
        RigidBodyBuilder::dynamic()
            .translation(home + rc * r)
            .lock_rotations()
            .can_sleep(false),
        ColliderBuilder::cuboid(0.5 * pt, 0.5 * pw, 0.5 * ph)
            .rotation(Vec3::new(0.0, 0.0, JAW_ANGLES_RAD[i] as f32))
            .mass(p.jaw_mass_kg as f32)
            .friction(p.jaw_friction as f32)
            .friction_combine_rule(CoefficientCombineRule::Multiply)
            .collision_groups(InteractionGroups::new(
                JAW_GROUP,
                OBJECT_GROUP,
                InteractionTestMode::And,
            )),
    );
    let k0 = soft_jaw_secant_stiffness_n_m(p.pressure_psi, 0.0);
    // Free axis (LinX of the joint frame) points inward: coordinate = jaw travel.
    // A prismatic joint without its three angular locks (the body's locked
    // rotations stand in for them).
    let free = JointAxis::LinX;
    let joint = GenericJointBuilder::new(JointAxesMask::LIN_Y | JointAxesMask::LIN_Z)
        .local_axis1(-r)
        .local_axis2(-r)
        .local_anchor1(rc * r)
        .local_anchor2(Vec3::ZERO)
        .limits(free, [0.0, p.jaw_travel_m as f32])
        .motor_model(free, MotorModel::ForceBased)
        .motor_position(free, 0.0, k0 as f32, servo_damping(p, k0) as f32)
        .motor_max_force(free, p.jaw_max_force_n as f32)
        .contacts_enabled(false);
    let handle = world.insert_impulse_joint(gantry, jaw, joint);
    (jaw, collider, handle)
}

/// Takes the jaws out of Rapier while they fly (kinematic bodies, their
/// joints and pad colliders disabled), or puts them back.
fn set_jaws_flying(scene: &mut Scene, flying: bool) {
    let world = &mut scene.world;
    let body_type = if flying {
        RigidBodyType::KinematicPositionBased
    } else {
        RigidBodyType::Dynamic
    };
    for i in 0..3 {
        if let Some(b) = world.bodies.get_mut(scene.jaws[i]) {
            b.set_body_type(body_type, !flying);
        }
        if let Some(joint) = world.impulse_joints.get_mut(scene.joints[i], !flying) {
            joint.data.set_enabled(!flying);
        }
        if let Some(c) = world.colliders.get_mut(scene.jaw_colliders[i]) {
            c.set_enabled(!flying);
        }
    }
}

/// Servo damping (N s/m) for stiffness `k` (N/m): `jaw_damping_ratio` x critical.
fn servo_damping(p: &SceneParams, k: f64) -> f64 {
    2.0 * p.jaw_damping_ratio * (k * p.jaw_mass_kg).sqrt()
}

/// The headless, deterministic grasper environment.
pub struct Env {
    params: SceneParams,
    scene: Scene,
    /// Current (rate-limited) gantry position (m, gantry frame).
    gantry_m: [f64; 3],
    /// Last valid, clamped gantry set-point (m).
    gantry_setpoint_m: [f64; 3],
    /// Gantry velocity per axis (m/s), kept under an acceleration limit
    /// (`gantry_accel_m_s2` > 0; else unused).
    gantry_v_m_s: [f64; 3],
    /// The closure after the muscle's lag (m; `muscle_tau_s` > 0, else unused).
    muscle_closure_m: f64,
    /// Current (rate-limited) jaw carrier position = servo target (m of travel).
    carrier_m: f64,
    /// Last valid, clamped closure command (m).
    closure_setpoint_m: f64,
    time_s: f64,
    /// Steps since reset.
    steps: u64,
    /// Push (N) of the last step; the vertical axis stalls above its limit.
    floor_push_n: f64,
    /// The pads touched the box at the last step.
    touching: bool,
    z_stalled: bool,
    diverged: bool,
    /// Test hook: corrupt the box's pose after this many steps since reset.
    fault_after_steps: Option<u64>,
    rng: ChaCha8Rng,
    noise: Option<Normal<f64>>,
    /// The soft-jaw law at the pads' pressure now (evaluated every step).
    law: SoftJawLaw,
    /// The pads' cavity pressure: `params.pressure_psi` until a controller
    /// commands another ([`Env::set_pad_pressure_psi`]).
    pad: PadPressure,
    /// [`radial`] of each jaw (used every step).
    radials: [Vec3; 3],
    /// Pad-face travel of each jaw (m) as of the last observation: the
    /// bodies have not moved since, so the next step reads it from here.
    jaw_positions_m: [f64; 3],
    /// The carriage's offset below the jaws (m, `crate::body_yield`).
    give_m: f64,
    /// The touch sensors' noise (`crate::touch`; drawn only when fitted).
    touch_noise: TouchNoise,
    /// Resting bodies may fall asleep ([`crate::sleep`]; on by default).
    sleeping: bool,
    /// Steps in which nothing can touch are integrated here instead of by
    /// Rapier ([`crate::flight`]; on by default, and only while sleeping).
    free_flight: bool,
    /// The jaws' state while flying (`None` while Rapier steps them).
    flight: Option<Flight>,
    /// The gantry body's target of the last step (m, world).
    prev_target: Vec3,
    /// The gantry's velocity over the last step (m/s, world).
    gantry_vel: DVec3,
    /// Steps flown since reset.
    flight_steps: u64,
    /// Rapier steps of the box in a row after which it rested untouched
    /// ([`flight::resting`]).
    box_rest_steps: u64,
    /// Steps since reset in which the resting box was paused.
    paused_steps: u64,
    /// A resting box may be paused while the jaws fly ([`crate::flight`];
    /// on by default).
    pausing: bool,
    /// The jaw carrier of the last step: the jaws are woken when it or the
    /// gantry target (`prev_target`) changes.
    prev_carrier_m: f64,
}

impl Env {
    /// Validates `params` and builds the scene (as after `reset(0)`).
    pub fn new(params: SceneParams) -> Result<Env, GrasperError> {
        params.validate()?;
        let noise = if params.gripper_noise_m > 0.0 {
            Some(Normal::new(0.0, params.gripper_noise_m).map_err(|_| {
                GrasperError::InvalidParameter {
                    name: "gripper_noise_m",
                    value: params.gripper_noise_m,
                    reason: "must be a valid standard deviation",
                }
            })?)
        } else {
            None
        };
        let scene = build_scene(&params, true);
        let law = SoftJawLaw::new(params.pressure_psi);
        let pad = PadPressure::new(&params);
        let touch_noise = TouchNoise::new(&params, 0);
        let mut env = Env {
            params,
            scene,
            gantry_m: [0.0; 3],
            gantry_setpoint_m: [0.0; 3],
            gantry_v_m_s: [0.0; 3],
            muscle_closure_m: 0.0,
            carrier_m: 0.0,
            closure_setpoint_m: 0.0,
            time_s: 0.0,
            steps: 0,
            floor_push_n: 0.0,
            touching: false,
            z_stalled: false,
            diverged: false,
            fault_after_steps: None,
            rng: ChaCha8Rng::seed_from_u64(0),
            noise,
            law,
            pad,
            radials: [0, 1, 2].map(radial),
            jaw_positions_m: [0.0; 3],
            give_m: 0.0,
            touch_noise,
            sleeping: true,
            free_flight: true,
            flight: None,
            prev_target: Vec3::ZERO,
            gantry_vel: DVec3::ZERO,
            flight_steps: 0,
            box_rest_steps: 0,
            paused_steps: 0,
            pausing: true,
            prev_carrier_m: 0.0,
        };
        env.jaw_positions_m = env.read_jaw_positions_m();
        env.prev_target = env.home_target();
        Ok(env)
    }

    /// Fault injection for tests of the divergence path: after `steps`
    /// steps since each reset, the box's pose is set to NaN, as a diverging
    /// solver would leave it. The observation then reports `diverged`.
    pub fn inject_fault_after(&mut self, steps: u64) {
        self.fault_after_steps = Some(steps);
    }

    /// Lets resting bodies fall asleep (`true`, the default) or never
    /// (`false`: every body is solved at every step), from now on and after
    /// every reset. See [`crate::sleep`].
    pub fn set_sleeping(&mut self, sleeping: bool) {
        self.sleeping = sleeping;
        let (object, jaws) = (self.scene.object, self.scene.jaws);
        sleep::set_activation(&mut self.scene.world, object, &jaws, sleeping);
    }

    /// Whether the box is asleep (Rapier does not solve it) after the last step.
    pub fn object_sleeping(&self) -> bool {
        let w = &self.scene.world;
        w.bodies
            .get(self.scene.object)
            .is_some_and(|b| b.is_sleeping())
    }

    /// Whether every jaw is asleep after the last step.
    pub fn jaws_sleeping(&self) -> bool {
        let w = &self.scene.world;
        self.scene
            .jaws
            .iter()
            .all(|&h| w.bodies.get(h).is_some_and(|b| b.is_sleeping()))
    }

    /// Lets the steps in which nothing can touch fly (`true`, the default)
    /// or has Rapier solve every step (`false`), from now on. See
    /// [`crate::flight`]; flight needs sleeping ([`Env::set_sleeping`]).
    pub fn set_free_flight(&mut self, free_flight: bool) {
        self.free_flight = free_flight;
    }

    /// Steps since the last reset that flew ([`crate::flight`]).
    pub fn flight_steps(&self) -> u64 {
        self.flight_steps
    }

    /// Lets a resting box be paused while the jaws fly (`true`, the
    /// default) or has Rapier step it whenever it is awake (`false`), from
    /// now on. See [`crate::flight`].
    pub fn set_pausing(&mut self, pausing: bool) {
        self.pausing = pausing;
    }

    /// Flown steps since the last reset in which the resting box was
    /// paused ([`crate::flight`]).
    pub fn paused_steps(&self) -> u64 {
        self.paused_steps
    }

    /// The gantry body's position at home (m, world).
    fn home_target(&self) -> Vec3 {
        Vec3::new(0.0, 0.0, self.params.home_height_m() as f32)
    }

    /// The parameters this environment was built from.
    pub fn params(&self) -> &SceneParams {
        &self.params
    }

    /// Rebuilds the scene from the parameters: gantry at home, jaws open, box
    /// at rest on the floor at `object_start_m`, time 0. `seed` drives the
    /// sensor noise.
    pub fn reset(&mut self, seed: u64) -> Observation {
        self.scene = build_scene(&self.params, self.sleeping);
        self.prev_carrier_m = 0.0;
        self.flight = None;
        self.prev_target = self.home_target();
        self.gantry_vel = DVec3::ZERO;
        self.flight_steps = 0;
        self.box_rest_steps = 0;
        self.paused_steps = 0;
        self.gantry_m = [0.0; 3];
        self.gantry_setpoint_m = [0.0; 3];
        self.gantry_v_m_s = [0.0; 3];
        self.muscle_closure_m = 0.0;
        self.carrier_m = 0.0;
        self.closure_setpoint_m = 0.0;
        self.time_s = 0.0;
        self.steps = 0;
        self.floor_push_n = 0.0;
        self.touching = false;
        self.z_stalled = false;
        self.diverged = false;
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        self.pad = PadPressure::new(&self.params);
        self.law = SoftJawLaw::new(self.params.pressure_psi);
        self.give_m = 0.0;
        self.touch_noise = TouchNoise::new(&self.params, seed);
        self.observe()
    }

    /// Commands the pads' cavity pressure (psi) from the next step on: the
    /// pressure follows it with the lag `pad_tau_s`, clamped to
    /// [`SceneParams::pad_psi_range`] (a non-finite command keeps the last
    /// one), and the pads' stiffness follows the soft-jaw law at it. Until
    /// the first command (and after a reset) the pads are at `pressure_psi`.
    pub fn set_pad_pressure_psi(&mut self, psi: f64) {
        self.pad.command(&self.params, psi);
    }

    /// The pads' cavity pressure now (psi).
    pub fn pad_pressure_psi(&self) -> f64 {
        self.pad.psi()
    }

    /// Advances the scene by one step of `dt_s` under `cmd`. Never panics:
    /// non-finite command entries hold the previous set-point, out-of-range
    /// ones are clamped. A diverged scene (see [`Observation::diverged`]) only
    /// advances its clock.
    ///
    /// The vertical axis is force-limited like a stepper gantry's: while the
    /// grasper pushes the box onto the floor with more than
    /// `gantry_z_max_force_n`, it does not descend and is back-driven up at
    /// its speed limit (a stalled stepper slips), so the pads are never
    /// driven onto the box by an infinitely strong axis.
    pub fn step(&mut self, cmd: &Command) -> Observation {
        if self.diverged {
            self.time_s += self.params.dt_s;
            self.steps += 1;
            return self.observe();
        }
        self.move_gantry(&cmd.gantry_m);
        self.move_carrier(cmd.closure_m);
        if let Some(law) = self.pad.step(&self.params) {
            self.law = law;
        }
        let p = &self.params;
        let dt = p.dt_s;
        let home_z = p.home_height_m();
        let target = Vec3::new(
            self.gantry_m[0] as f32,
            self.gantry_m[1] as f32,
            (home_z + self.gantry_m[2]) as f32,
        );
        let (positions, carrier) = (self.jaw_positions_m, self.carrier_m);
        let servos = [0, 1, 2].map(|i| {
            let k = self.law.secant_stiffness_n_m(carrier - positions[i]);
            Servo {
                target_m: carrier,
                stiffness_n_m: k,
                damping_n_s_m: servo_damping(p, k),
            }
        });
        let vel = (target - self.prev_target).as_dvec3() / dt;
        let (near, flight) = self.plan(target, &servos, vel);
        if near {
            // A pad near the box: it may not fall asleep ([`crate::sleep`]).
            sleep::keep_awake(&mut self.scene.world, self.scene.object);
        }
        let mut stepped_box = false;
        let pause_after = flight::pause_steps(dt);
        if let Some(f) = flight {
            self.fly(target, f);
            if self.object_sleeping() {
                // Nothing for Rapier to step.
            } else if self.pausing && self.box_rest_steps >= pause_after {
                // The resting box is paused ([`crate::flight`]).
                self.paused_steps += 1;
            } else {
                // The awake box alone: the flying jaws are out of the solver.
                self.scene.world.step();
                stepped_box = true;
            }
        } else {
            self.land();
            self.solve(target, &servos);
            stepped_box = true;
        }
        self.prev_target = target;
        self.prev_carrier_m = carrier;
        self.gantry_vel = vel;
        self.time_s += dt;
        self.steps += 1;
        if self.fault_after_steps.is_some_and(|n| self.steps >= n) {
            if let Some(b) = self.scene.world.bodies.get_mut(self.scene.object) {
                b.set_translation(Vec3::splat(f32::NAN), true);
            }
        }
        let obs = self.observe();
        if self.object_sleeping() {
            // Asleep, the box has lost its contact impulses (Rapier's
            // sleep): its rest for a pause restarts when it wakes.
            self.box_rest_steps = 0;
        } else if stepped_box {
            self.count_box_rest();
        }
        if self.sleeping && self.touching {
            // A box the pads touch is held, pushed or slipping: neither it
            // nor the jaws touching it may fall asleep ([`crate::sleep`]).
            sleep::keep_awake(&mut self.scene.world, self.scene.object);
        }
        obs
    }

    /// What this step to `target` (the gantry body's next position) is,
    /// with sleeping on: whether a pad is near the box (within
    /// [`flight::clearance_m`], so the box is kept awake), and the jaws'
    /// flight over it if the step flies ([`crate::flight`]): free flight
    /// on, the box untouched at the last step, and every pad apart from the
    /// box by more than it moves over the step, the box's motion and
    /// [`flight::margin_m`].
    fn plan(&self, target: Vec3, servos: &[Servo; 3], vel: DVec3) -> (bool, Option<Flight>) {
        if !self.sleeping {
            return (false, None);
        }
        let world = &self.scene.world;
        // A box's or pad's collider as a cuboid: its half extents and the
        // pose of the collider relative to its body.
        let cuboid = |h: ColliderHandle| {
            let c = world.colliders.get(h)?;
            let rel = c.position_wrt_parent().copied().unwrap_or(Pose::IDENTITY);
            Some((c.shape().as_cuboid()?.half_extents, *c.position(), rel))
        };
        let Some((object_half, object_at, _)) = cuboid(self.scene.object_collider) else {
            return (false, None);
        };
        let object = flight::Cube::at(&object_at, object_half);
        let p = &self.params;
        let prediction = f64::from(world.integration_parameters.prediction_distance());
        let clearance = flight::clearance_m(p, prediction);
        let flight = (self.free_flight && !self.touching).then(|| self.flight_after(servos, vel));
        let object_reach = object_half.as_dvec3().length();
        let box_move = world
            .bodies
            .get(self.scene.object)
            .map_or(f64::INFINITY, |b| {
                flight::body_move_m(
                    b.linvel().as_dvec3(),
                    b.angvel().as_dvec3(),
                    object_reach,
                    p.gravity_m_s2,
                    p.dt_s,
                )
            });
        let margin = flight::margin_m(p);
        let rc = pad_centre_radius_m(p);
        let (mut near, mut apart) = (false, flight.is_some());
        for i in 0..3 {
            let Some((pad_half, _, rel)) = cuboid(self.scene.jaw_colliders[i]) else {
                return (true, None);
            };
            // The pad where it is now, and the gap it must keep to fly:
            // its sweep over the step, the box's motion and the margin.
            let start = self.prev_target + (rc - self.jaw_positions_m[i]) as f32 * self.radials[i];
            let need = flight.map_or(f64::INFINITY, |f| {
                let end = target + (rc - f.travel_m[i]) as f32 * self.radials[i];
                f64::from((end - start).length()) + box_move + margin
            });
            let pad = flight::Cube::at(&(Pose::from_translation(start) * rel), pad_half);
            // The centres' distance less both reaches bounds the gap from
            // below; where it already clears both tests, the exact gap
            // decides nothing more.
            let spheres =
                (pad.centre - object.centre).length() - pad_half.as_dvec3().length() - object_reach;
            let gap = if spheres > clearance && spheres > need {
                spheres
            } else {
                flight::gap_m(&object, &pad)
            };
            near |= gap.partial_cmp(&clearance) != Some(std::cmp::Ordering::Greater);
            apart &= gap > need;
        }
        (near, flight.filter(|_| apart))
    }

    /// The jaws' flight after this step under `servos`, the gantry moving
    /// at `vel` (m/s, world) over it: from the flight under way, or from
    /// the bodies as Rapier left them.
    fn flight_after(&self, servos: &[Servo; 3], vel: DVec3) -> Flight {
        let p = &self.params;
        let radials = self.radials.map(|r| r.as_dvec3());
        let mut f = self.flight.unwrap_or_else(|| {
            let bodies = &self.scene.world.bodies;
            let rate = [0, 1, 2].map(|i| {
                let v = bodies
                    .get(self.scene.jaws[i])
                    .map_or(Vec3::ZERO, |b| b.linvel());
                -(v.as_dvec3() - self.gantry_vel).dot(radials[i])
            });
            Flight {
                travel_m: self.jaw_positions_m,
                rate_m_s: rate,
            }
        });
        let jaw = JawLimits {
            mass_kg: p.jaw_mass_kg,
            max_force_n: p.jaw_max_force_n,
            travel_m: p.jaw_travel_m,
        };
        let dv = vel - self.gantry_vel;
        f.step(servos, &jaw, dv, &radials, p.dt_s, p.solver_iterations);
        f
    }

    /// One flown step, the jaws' flight `f` after it ([`Env::flight_after`]):
    /// the gantry and jaw bodies set to where they are after it, so Rapier
    /// can take over at any step ([`Env::land`]).
    fn fly(&mut self, target: Vec3, f: Flight) {
        if self.flight.is_none() {
            // The jaws leave Rapier.
            set_jaws_flying(&mut self.scene, true);
        }
        let world = &mut self.scene.world;
        if let Some(g) = world.bodies.get_mut(self.scene.gantry) {
            g.set_translation(target, false);
        }
        // Kinematic while they fly: their poses only (`Env::land` gives
        // them the flight's velocities back).
        let rc = pad_centre_radius_m(&self.params);
        for (i, &h) in self.scene.jaws.iter().enumerate() {
            if let Some(b) = world.bodies.get_mut(h) {
                b.set_translation(
                    target + (rc - f.travel_m[i]) as f32 * self.radials[i],
                    false,
                );
            }
        }
        self.flight = Some(f);
        self.flight_steps += 1;
    }

    /// Counts the box's rest after a step in which Rapier stepped it
    /// ([`flight::PAUSE_SPEED_M_S`]).
    fn count_box_rest(&mut self) {
        let reach = self
            .params
            .object_size_m
            .iter()
            .map(|v| v * v)
            .sum::<f64>()
            .sqrt()
            / 2.0;
        let resting = !self.touching
            && self
                .scene
                .world
                .bodies
                .get(self.scene.object)
                .is_some_and(|b| {
                    flight::resting(b.linvel().as_dvec3(), b.angvel().as_dvec3(), reach)
                });
        self.box_rest_steps = if resting { self.box_rest_steps + 1 } else { 0 };
    }

    /// Ends a flight, if one is under way: the jaws are dynamic again, with
    /// the velocities the flight left them.
    fn land(&mut self) {
        let Some(f) = self.flight.take() else {
            return;
        };
        let vel = self.gantry_vel.as_vec3();
        set_jaws_flying(&mut self.scene, false);
        let world = &mut self.scene.world;
        for (i, &h) in self.scene.jaws.iter().enumerate() {
            if let Some(b) = world.bodies.get_mut(h) {
                b.set_linvel(vel - f.rate_m_s[i] as f32 * self.radials[i], true);
            }
        }
    }

    /// One step solved by Rapier, the servos set to `servos`.
    fn solve(&mut self, target: Vec3, servos: &[Servo; 3]) {
        let carrier = self.carrier_m;
        let world = &mut self.scene.world;
        if target != self.prev_target || carrier != self.prev_carrier_m {
            sleep::wake(world, &self.scene.jaws);
        }
        if let Some(gantry) = world.bodies.get_mut(self.scene.gantry) {
            gantry.set_next_kinematic_translation(target);
        }
        for (handle, s) in self.scene.joints.iter().zip(servos) {
            if let Some(joint) = world.impulse_joints.get_mut(*handle, false) {
                joint.data.set_motor_position(
                    JointAxis::LinX,
                    s.target_m as f32,
                    s.stiffness_n_m as f32,
                    s.damping_n_s_m as f32,
                );
            }
        }
        world.step();
    }

    /// Moves each gantry axis one step toward its set-point (the last
    /// valid one, clamped to the travel): at most at the speed limit, under
    /// the acceleration limit when one is set (`gantry_accel_m_s2` > 0, a
    /// trapezoidal move by `scene::servo_axis_step`), the vertical axis
    /// yielding while it stalls.
    fn move_gantry(&mut self, setpoint_m: &[f64; 3]) {
        let p = &self.params;
        let dt = p.dt_s;
        let lo = [p.travel_x_m[0], p.travel_y_m[0], p.min_gantry_z_m()];
        let hi = [p.travel_x_m[1], p.travel_y_m[1], p.travel_z_m[1]];
        let max_move = p.gantry_max_speed_m_s * dt;
        let limit = p.gantry_z_max_force_n;
        for axis in 0..3 {
            if setpoint_m[axis].is_finite() {
                self.gantry_setpoint_m[axis] = setpoint_m[axis].clamp(lo[axis], hi[axis]);
            }
            let err = self.gantry_setpoint_m[axis] - self.gantry_m[axis];
            let mut mv = if p.gantry_accel_m_s2 > 0.0 {
                let (x, v) = scene::servo_axis_step(
                    self.gantry_m[axis],
                    self.gantry_v_m_s[axis],
                    self.gantry_setpoint_m[axis],
                    p.gantry_max_speed_m_s,
                    p.gantry_accel_m_s2,
                    dt,
                );
                self.gantry_v_m_s[axis] = v;
                x - self.gantry_m[axis]
            } else {
                err.clamp(-max_move, max_move)
            };
            if axis == 2 {
                // The stall: entered when the push exceeds the limit, left
                // when the pads lose the box or the axis is sent up. While
                // stalled the axis yields so that the push settles at the
                // limit (at most as fast as it moves).
                self.z_stalled =
                    (self.z_stalled || self.floor_push_n > limit) && self.touching && err <= 0.0;
                if self.z_stalled {
                    // Up (positive) while the push exceeds the limit, down below it.
                    let give =
                        (self.floor_push_n - limit) / stall_stiffness_n_m(p.solver_iterations);
                    mv = give.clamp(-max_move, max_move).max(err);
                    // The stalled axis moves as it yields.
                    self.gantry_v_m_s[axis] = mv / dt;
                }
            }
            self.gantry_m[axis] = (self.gantry_m[axis] + mv).clamp(lo[axis], hi[axis]);
        }
        self.give_m = crate::body_yield::give_step(
            self.give_m,
            p.grasper_z_yield_m,
            self.z_stalled,
            self.gantry_setpoint_m[2],
            self.gantry_m[2],
            max_move,
        );
    }

    /// Moves the jaw carriers one step toward the closure (the last valid
    /// command, clamped to the travel), after the closure muscle's
    /// first-order lag when one is set (`muscle_tau_s` or
    /// `muscle_vent_tau_s` > 0, `scene::lag_step`; the vent's while
    /// opening), at most at the jaw speed limit.
    fn move_carrier(&mut self, closure_m: f64) {
        let p = &self.params;
        let dt = p.dt_s;
        if closure_m.is_finite() {
            self.closure_setpoint_m = closure_m.clamp(0.0, p.jaw_travel_m);
        }
        let max_jaw_move = p.jaw_max_speed_m_s * dt;
        let closure = if p.muscle_lags() {
            let (x, target) = (self.muscle_closure_m, self.closure_setpoint_m);
            self.muscle_closure_m =
                scene::lag_step(x, target, p.muscle_tau_toward_s(x, target), dt);
            self.muscle_closure_m
        } else {
            self.closure_setpoint_m
        };
        let err = closure - self.carrier_m;
        self.carrier_m += err.clamp(-max_jaw_move, max_jaw_move);
    }

    /// Pad-face travel of each jaw (m), from the body poses.
    fn read_jaw_positions_m(&self) -> [f64; 3] {
        let bodies = &self.scene.world.bodies;
        let rc = pad_centre_radius_m(&self.params);
        let g = bodies
            .get(self.scene.gantry)
            .map(|b| b.translation())
            .unwrap_or(Vec3::ZERO);
        [0, 1, 2].map(|i| {
            let j = bodies
                .get(self.scene.jaws[i])
                .map(|b| b.translation())
                .unwrap_or(g);
            rc - f64::from((j - g).dot(self.radials[i]))
        })
    }

    /// Each jaw's contact force on the box along its radial axis (N), and
    /// whether any pad touches the box at all. The soft jaw senses pressure
    /// from its radial compression: a pad pressed onto the top of the box (a
    /// vertical normal) therefore reads ~0.
    fn jaw_contacts(&self) -> ([f64; 3], bool) {
        let world = &self.scene.world;
        let inv_dt = 1.0 / self.params.dt_s;
        let mut contact = [0.0; 3];
        let mut touched = false;
        for (i, (&c, f)) in self
            .scene
            .jaw_colliders
            .iter()
            .zip(&mut contact)
            .enumerate()
        {
            let axis = self.radials[i];
            let impulse: f32 = world
                .narrow_phase
                .contact_pair(c, self.scene.object_collider)
                .map_or(0.0, |pair| {
                    pair.manifolds()
                        .iter()
                        .map(|m| {
                            let total = m.points.iter().map(|p| p.data.impulse).sum::<f32>();
                            touched |= total > 0.0;
                            m.data.normal.dot(axis).abs() * total
                        })
                        .sum()
                });
            *f = f64::from(impulse) * inv_dt;
        }
        (contact, touched)
    }

    /// The push of the box onto the floor beyond its weight (N): only a box
    /// the pads touch (in any direction) can be pushed by the grasper.
    fn floor_push_n(&self, touched: bool) -> f64 {
        let world = &self.scene.world;
        let inv_dt = 1.0 / self.params.dt_s;
        let floor_impulse: f32 = world
            .narrow_phase
            .contact_pair(self.scene.floor_collider, self.scene.object_collider)
            .map_or(0.0, |pair| {
                pair.manifolds()
                    .iter()
                    .flat_map(|m| m.points.iter().map(|p| p.data.impulse))
                    .sum()
            });
        let weight = self.params.object_mass_kg * self.params.gravity_m_s2;
        let floor_n = f64::from(floor_impulse) * inv_dt;
        let push = if touched {
            (floor_n - weight).max(0.0)
        } else {
            0.0
        };
        if floor_n.is_finite() {
            push
        } else {
            floor_n
        }
    }

    /// The touch sensors' truth and readings (`crate::touch`); zeros, and
    /// no draw, without them.
    fn touch(&mut self) -> ([f64; TOUCH_READINGS], [f64; TOUCH_READINGS]) {
        if !self.params.has_touch_sensors() {
            return ([0.0; TOUCH_READINGS], [0.0; TOUCH_READINGS]);
        }
        let f = touch_forces_n(
            &self.scene.world.narrow_phase,
            &self.scene.jaw_colliders,
            self.scene.object_collider,
            &self.radials,
            1.0 / self.params.dt_s,
        );
        (f, self.touch_noise.sense(&f, self.params.jaw_max_force_n))
    }

    /// Whether every body's position, rotation and velocities are finite.
    fn bodies_finite(&self) -> bool {
        let world = &self.scene.world;
        std::iter::once(self.scene.gantry)
            .chain(self.scene.jaws)
            .chain([self.scene.object])
            .all(|h| {
                world.bodies.get(h).is_some_and(|b| {
                    b.translation().is_finite()
                        && b.rotation().is_finite()
                        && b.linvel().is_finite()
                        && b.angvel().is_finite()
                })
            })
    }

    /// Reads the physics state and the sensors; sets `diverged` on any
    /// non-finite physics value.
    fn observe(&mut self) -> Observation {
        let (contact, touched) = self.jaw_contacts();
        let push = self.floor_push_n(touched);
        let world = &self.scene.world;
        let (pos, rot) = world
            .bodies
            .get(self.scene.object)
            .map(|b| (b.translation(), *b.rotation()))
            .unwrap_or((Vec3::NAN, Rotation::from_xyzw(f32::NAN, 0.0, 0.0, 0.0)));
        let bodies_finite = self.bodies_finite();
        let jaw_positions_m = self.read_jaw_positions_m();
        self.jaw_positions_m = jaw_positions_m;
        let finite = bodies_finite
            && self.gantry_m.iter().all(|v| v.is_finite())
            && self.carrier_m.is_finite()
            && push.is_finite()
            && contact
                .iter()
                .chain(&jaw_positions_m)
                .all(|v| v.is_finite());
        self.diverged |= !finite;
        self.floor_push_n = push;
        self.touching = touched;
        let mut sensed_gantry_m = self.gantry_m;
        if self.give_m != 0.0 {
            sensed_gantry_m[2] += self.give_m;
        }
        let (touch_n, sensed_touch_n) = self.touch();
        if let Some(noise) = &self.noise {
            for g in &mut sensed_gantry_m {
                *g += noise.sample(&mut self.rng);
            }
        }
        let limit = self.params.jaw_max_force_n;
        Observation {
            time_s: self.time_s,
            gantry_m: self.gantry_m,
            sensed_gantry_m,
            jaw_contact_forces_n: contact,
            // The pad's range is the jaw's force range (NaN stays NaN).
            sensed_jaw_forces_n: contact.map(|f| f.clamp(0.0, limit)),
            jaw_positions_m,
            object_position_m: [pos.x, pos.y, pos.z].map(f64::from),
            object_rotation: [rot.x, rot.y, rot.z, rot.w].map(f64::from),
            floor_push_n: push,
            touch_n,
            sensed_touch_n,
            z_stalled: self.z_stalled,
            diverged: self.diverged,
        }
    }
}
