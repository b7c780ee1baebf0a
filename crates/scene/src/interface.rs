//! The controller's interface to the grasper: the [`Command`] a controller
//! sends each step and the [`Observation`] it gets back. Plain data, the same
//! for the simulated scene (`grasper::Env`) and for hardware.

/// One step's command.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Command {
    /// Gantry set-point x, y, z (m, gantry frame). Clamped to the travel; a
    /// non-finite axis keeps its previous set-point.
    pub gantry_m: [f64; 3],
    /// Grasper closure (m of jaw travel, the same for all three jaws): 0 =
    /// open, `jaw_travel_m` = fully closed. Clamped; non-finite keeps the previous value.
    pub closure_m: f64,
}

/// The state after a step: the physics readings as the simulation has them
/// (never cleaned: a non-finite value stays non-finite and sets
/// [`Observation::diverged`]) and, separately, what the sensors report
/// (the controller's inputs: noisy gantry position, pad readings saturated
/// at the jaw force limit).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Observation {
    /// Simulated time (s) since reset.
    pub time_s: f64,
    /// True gantry position x, y, z (m, gantry frame).
    pub gantry_m: [f64; 3],
    /// Sensed gantry position (m): [`Observation::gantry_m`] plus Gaussian
    /// noise of std `gripper_noise_m`.
    pub sensed_gantry_m: [f64; 3],
    /// Per jaw, the radial component of its contact force on the object (N),
    /// as the solver has it (not saturated).
    pub jaw_contact_forces_n: [f64; 3],
    /// Per jaw, the pad sensor's reading (N): the contact force clamped to
    /// [0, `jaw_max_force_n`], the range of the pad.
    pub sensed_jaw_forces_n: [f64; 3],
    /// Per jaw, the travel of its pad face (m): 0 = open. While squeezing, the
    /// carrier is ahead of this by the pad compression.
    pub jaw_positions_m: [f64; 3],
    /// Box centre (m): x, y as the gantry frame, z = height above the floor.
    pub object_position_m: [f64; 3],
    /// Box orientation as a unit quaternion x, y, z, w.
    pub object_rotation: [f64; 4],
    /// Force (N) with which the grasper pushes the box down onto the floor:
    /// the floor's normal force on the box less the box's weight, >= 0.
    /// This is the load that stalls the gantry's vertical axis.
    pub floor_push_n: f64,
    /// Per jaw, the force (N) on its top face (jaws 1-3) and on its outer
    /// face (jaws 1-3) from the object, as the solver has it: the touch
    /// sensors' truth (docs/scene.md, "Touch sensors"); all 0 without them.
    pub touch_n: [f64; 6],
    /// What the touch sensors report (N): [`Observation::touch_n`] plus
    /// noise, clipped to [0, `jaw_max_force_n`]; all 0 without them.
    pub sensed_touch_n: [f64; 6],
    /// True while the gantry's vertical axis is stalled (the push exceeded
    /// `gantry_z_max_force_n`).
    pub z_stalled: bool,
    /// True once any physics state (a body pose or velocity, a contact
    /// force) has become non-finite. Sticky until `grasper::Env::reset`; a
    /// diverged scene is no longer stepped.
    pub diverged: bool,
}
