//! Scene parameters: every numeric knob of the grasper scene, in SI units,
//! with documented defaults (docs/scene.md describes the scene).
//!
//! This is plain data. `grasper::Env::new` validates it and builds the scene;
//! nothing here touches the physics engine.

use crate::error::{check, GrasperError, Rule};

/// The grasper scene: geometry, jaw pressure, friction, object, gantry
/// limits, time step and solver settings. All lengths in m, forces in N,
/// masses in kg, times in s, speeds in m/s.
///
/// Frames: the gantry frame has x, y (m) with home at (0, 0) and z = 0 at home,
/// negative downward. World z is the height above the floor (m).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct SceneParams {
    /// Physics time step (s). Default 1/240.
    pub dt_s: f64,
    /// Gravitational acceleration (m/s², >= 0). Default 9.81.
    pub gravity_m_s2: f64,
    /// Jaw pad pressure (psi, > 0); sets the pad stiffness through the soft-jaw law. Default 2.5.
    pub pressure_psi: f64,
    /// Friction coefficient of the jaw pads (combined by multiplication). Default 1.0.
    pub jaw_friction: f64,
    /// Friction coefficient of the object (combined by multiplication). Default 0.5,
    /// so jaw-object friction is 1.0 x 0.5 = 0.5, as in PyBullet.
    pub object_friction: f64,
    /// Friction coefficient of the floor (combined by multiplication). Default 1.0,
    /// so object-floor friction equals `object_friction`.
    pub floor_friction: f64,
    /// Box size x, y, z (m). Default [0.039, 0.039, 0.0345].
    pub object_size_m: [f64; 3],
    /// Box mass (kg, > 0). Default 0.5.
    pub object_mass_kg: f64,
    /// Box start position x, y (m) on the floor. Default [0, 0].
    pub object_start_m: [f64; 2],
    /// Place target x, y (m) on the floor. Default [0.15, 0.15].
    pub target_m: [f64; 2],
    /// Gantry z (m) at which the pad centres are level with the box centre. Default -0.315.
    pub grasp_z_m: f64,
    /// Gantry speed limit per axis (m/s). Default 0.1.
    pub gantry_max_speed_m_s: f64,
    /// Force limit (N) of the gantry's vertical axis: pushing the box onto
    /// the floor harder than this stalls it (see `grasper::Env::step`). Default 30.
    pub gantry_z_max_force_n: f64,
    /// Gantry x travel [min, max] (m). Default [-0.2, 0.2].
    pub travel_x_m: [f64; 2],
    /// Gantry y travel [min, max] (m). Default [-0.3, 0.3].
    pub travel_y_m: [f64; 2],
    /// Gantry z travel [min, max] (m). Default [-0.5, 0.0]. The scene additionally
    /// stops z where the pad bottoms reach the floor.
    pub travel_z_m: [f64; 2],
    /// Jaw travel (m): 0 = open, this value = fully closed. Default 0.028.
    pub jaw_travel_m: f64,
    /// Jaw carrier force limit (N). Default 20.
    pub jaw_max_force_n: f64,
    /// Jaw carrier speed limit (m/s). Default 0.1.
    pub jaw_max_speed_m_s: f64,
    /// Distance (m) from the grasper axis to a jaw face at zero travel. Default 0.0456.
    pub jaw_open_radius_m: f64,
    /// Pad size: tangential width, vertical height, radial thickness (m). Default [0.035, 0.033, 0.017].
    pub pad_size_m: [f64; 3],
    /// Mass of each jaw (pad and carrier face) body (kg). Default 0.05.
    pub jaw_mass_kg: f64,
    /// Damping ratio of each jaw's servo spring (1 = critical). Default 1.0.
    pub jaw_damping_ratio: f64,
    /// Solver substeps per step (Rapier `num_solver_iterations`). Default 2
    /// (why: the `grasper` crate docs, "Speed").
    pub solver_iterations: usize,
    /// Contact constraint natural frequency (Hz). Default 300 (Rapier's 30 Hz lets jaws sink in).
    pub contact_frequency_hz: f64,
    /// Contact constraint damping ratio. Default 5.
    pub contact_damping_ratio: f64,
    /// Standard deviation (m) of Gaussian noise added to the sensed gripper position; 0 = none. Default 0.
    pub gripper_noise_m: f64,
    /// Gantry acceleration limit per axis (m/s², in [0, 100]); 0 = none, the
    /// axes reach their speed within a step. Default 0 (the lab's scene); the
    /// hardware scene's G-code planner ramps at 0.5.
    pub gantry_accel_m_s2: f64,
    /// Time constant (s, in [0, 10]) of the closure muscle: the jaws follow
    /// the commanded closure as a first-order lag; 0 = none. Default 0 (the
    /// lab's scene); the hardware scene's pneumatic muscle 0.3.
    pub muscle_tau_s: f64,
    /// Closure-muscle pressure at full closure (psi, in (0, 30], the
    /// sensors' range; the authors' clip). Default 13.5. A rig's reading only.
    pub muscle_full_psi: f64,
    /// Pad pressure rise per newton of contact force (psi/N, in (0, 1]).
    /// Default 0.04. A rig's reading only.
    pub pad_psi_per_n: f64,
    /// Each pad sensor's offset is drawn uniformly in +-this at a reset
    /// (psi, in [0, 1]). Default 0.05. A rig's reading only.
    pub pad_offset_psi: f64,
    /// Standard deviation of the Gaussian noise of one pressure sample
    /// (psi, in [0, 1]). Default 0.002 (about one count). A rig's reading only.
    pub pad_noise_psi: f64,
    /// One count of the pressure sensors (psi, in (0, 0.1]): readings are
    /// rounded to it. Default 0.0023, the ELVH 0-30 psi 14-bit sensors'.
    /// A rig's reading only.
    pub psi_quantum: f64,
    /// Time constant (s, in [0, 10]) of the pads' cavity pressure when a
    /// controller commands it (`grasper::Env::set_pad_pressure_psi`): the
    /// pressure follows the command as a first-order lag; 0 = none. Default
    /// 0.2 (a small regulator feeding three pads; docs/scene.md, "Pad
    /// pressure as an actuator"). Unused while no pressure is commanded.
    pub pad_tau_s: f64,
    /// Highest pad pressure a controller can command (psi, in [1, 10], the
    /// soft-jaw law's valid range; see [`PAD_PSI_MIN`]). Default 3.5; the
    /// hardware scene's regulator 2.0 (the authors ran 0-2 psi).
    pub pad_psi_max: f64,
    /// Time constant (s, in [0, 60]) of the closure muscle while it deflates
    /// (the jaws opening: the muscle vents to ambient, where it inflates
    /// from the supply); 0 = the same as `muscle_tau_s`. Default 0 (a
    /// symmetric lag). The Fig. 7 scene preset (docs/scene.md, "The Fig. 7
    /// preset") sets a slow vent.
    pub muscle_vent_tau_s: f64,
    /// How far (m, in [0, 0.1]) the soft grasper's body gives vertically
    /// between the gantry carriage and the jaws: while the vertical axis is
    /// stalled on the box, the carriage, whose position the gantry sensor
    /// reports, still moves on toward its set-point by up to this. Default
    /// 0 (a rigid body: the sensor reports where the jaws are).
    pub grasper_z_yield_m: f64,
    /// Contact sensors on the jaws' top and outer faces (docs/scene.md,
    /// "Touch sensors"): 1 = fitted, 0 = none (default; every observation's
    /// touch readings are then 0 and nothing is drawn for them).
    pub touch_sensors: f64,
    /// Standard deviation (N, in [0, 10]) of the Gaussian noise of one
    /// touch-sensor reading. Default 0.05.
    pub touch_noise_n: f64,
}

/// Lowest pad pressure a controller can command (psi): below about 0.92 psi
/// the soft-jaw law has no zero (docs/scene.md), so 1 psi is the lower end
/// of the law's valid range for a commanded pressure.
pub const PAD_PSI_MIN: f64 = 1.0;

impl Default for SceneParams {
    fn default() -> Self {
        SceneParams {
            dt_s: 1.0 / 240.0,
            gravity_m_s2: 9.81,
            pressure_psi: 2.5,
            jaw_friction: 1.0,
            object_friction: 0.5,
            floor_friction: 1.0,
            object_size_m: [0.039, 0.039, 0.0345],
            object_mass_kg: 0.5,
            object_start_m: [0.0, 0.0],
            target_m: [0.15, 0.15],
            grasp_z_m: -0.315,
            gantry_max_speed_m_s: 0.1,
            gantry_z_max_force_n: 30.0,
            travel_x_m: [-0.2, 0.2],
            travel_y_m: [-0.3, 0.3],
            travel_z_m: [-0.5, 0.0],
            jaw_travel_m: 0.028,
            jaw_max_force_n: 20.0,
            jaw_max_speed_m_s: 0.1,
            jaw_open_radius_m: 0.0456,
            pad_size_m: [0.035, 0.033, 0.017],
            jaw_mass_kg: 0.05,
            jaw_damping_ratio: 1.0,
            solver_iterations: 2,
            contact_frequency_hz: 300.0,
            contact_damping_ratio: 5.0,
            gripper_noise_m: 0.0,
            gantry_accel_m_s2: 0.0,
            muscle_tau_s: 0.0,
            muscle_full_psi: 13.5,
            pad_psi_per_n: 0.04,
            pad_offset_psi: 0.05,
            pad_noise_psi: 0.002,
            psi_quantum: 0.0023,
            pad_tau_s: 0.2,
            pad_psi_max: 3.5,
            muscle_vent_tau_s: 0.0,
            grasper_z_yield_m: 0.0,
            touch_sensors: 0.0,
            touch_noise_n: 0.05,
        }
    }
}

/// The time step: in (0, 0.1] s.
const TIME_STEP_S: Rule = Rule::new(|v| v > 0.0 && v <= 0.1, "must be in (0, 0.1] s");
/// A travel minimum (m): home (0) is inside the travel.
const TRAVEL_MIN: Rule = Rule::new(|v| v <= 0.0, "minimum must be <= 0 (home is 0)");
/// A travel maximum (m): home (0) is inside the travel.
const TRAVEL_MAX: Rule = Rule::new(|v| v >= 0.0, "maximum must be >= 0 (home is 0)");
/// A gantry z (m) below home.
const BELOW_HOME: Rule = Rule::new(|v| v < 0.0, "must be < 0 m (below home)");

/// A gantry acceleration limit (m/s²): 0 (none) to 100.
const ACCEL_M_S2: Rule = Rule::new(
    |v| (0.0..=100.0).contains(&v),
    "must be in [0, 100] m/s² (0 = no limit)",
);
/// A muscle time constant (s): 0 (no lag) to 10.
const LAG_S: Rule = Rule::new(
    |v| (0.0..=10.0).contains(&v),
    "must be in [0, 10] s (0 = no lag)",
);
/// The muscle's full-scale pressure (psi), within the sensors' 0-30 psi.
const FULL_PSI: Rule = Rule::new(|v| v > 0.0 && v <= 30.0, "must be in (0, 30] psi");
/// A pad sensor's gain (psi/N).
const GAIN_PSI_N: Rule = Rule::new(|v| v > 0.0 && v <= 1.0, "must be in (0, 1] psi/N");
/// A sensor offset or noise (psi).
const SENSOR_PSI: Rule = Rule::new(|v| (0.0..=1.0).contains(&v), "must be in [0, 1] psi");
/// A sensor count (psi).
const QUANTUM_PSI: Rule = Rule::new(|v| v > 0.0 && v <= 0.1, "must be in (0, 0.1] psi");

/// The top of the commanded pad pressure (psi): within the law's valid range.
const PAD_MAX_PSI: Rule = Rule::new(
    |v| (PAD_PSI_MIN..=10.0).contains(&v),
    "must be in [1, 10] psi, where the soft-jaw law is valid",
);

/// The muscle's venting time constant (s): 0 (as `muscle_tau_s`) to 60; a
/// passive vent through a small orifice may be much slower than the supply.
const VENT_S: Rule = Rule::new(
    |v| (0.0..=60.0).contains(&v),
    "must be in [0, 60] s (0 = muscle_tau_s)",
);
/// The body's vertical give (m).
const YIELD_M: Rule = Rule::new(|v| (0.0..=0.1).contains(&v), "must be in [0, 0.1] m");
/// A switch: 0 (off) or 1 (on).
const SWITCH: Rule = Rule::new(|v| v == 0.0 || v == 1.0, "must be 0 (none) or 1 (fitted)");
/// A touch sensor's noise (N).
const TOUCH_NOISE_N: Rule = Rule::new(|v| (0.0..=10.0).contains(&v), "must be in [0, 10] N");

/// Applies each rule to its parameter in order; the first failure is the error.
fn check_each<const N: usize>(checks: [(&'static str, f64, Rule); N]) -> Result<(), GrasperError> {
    checks
        .into_iter()
        .try_for_each(|(name, value, rule)| rule.check(name, value))
}

/// Jaw directions (rad) about the vertical grasper axis.
pub const JAW_ANGLES_RAD: [f64; 3] = [
    0.0,
    2.0 * std::f64::consts::PI / 3.0,
    4.0 * std::f64::consts::PI / 3.0,
];

impl SceneParams {
    /// Refuses non-finite values and values outside their ranges, naming the
    /// parameter and the value: the first failing check, in a fixed order.
    pub fn validate(&self) -> Result<(), GrasperError> {
        self.check_world()?;
        self.check_object()?;
        self.check_gantry()?;
        self.check_jaws()?;
        self.check_solver_and_sensor()?;
        self.check_actuators_and_pressure_sensors()?;
        self.check_box_fits_open_jaws()
    }

    /// Time step, gravity, pad pressure and the friction coefficients.
    fn check_world(&self) -> Result<(), GrasperError> {
        check_each([
            ("dt_s", self.dt_s, TIME_STEP_S),
            ("gravity_m_s2", self.gravity_m_s2, Rule::NON_NEGATIVE),
            ("pressure_psi", self.pressure_psi, Rule::PRESSURE_PSI),
            ("jaw_friction", self.jaw_friction, Rule::NON_NEGATIVE),
            ("object_friction", self.object_friction, Rule::NON_NEGATIVE),
            ("floor_friction", self.floor_friction, Rule::NON_NEGATIVE),
        ])
    }

    /// The box's size and mass; finite start, target and grasp height.
    fn check_object(&self) -> Result<(), GrasperError> {
        let [sx, sy, sz] = self.object_size_m;
        let ([x0, y0], [xt, yt]) = (self.object_start_m, self.target_m);
        check_each([
            ("object_size_m[0]", sx, Rule::POSITIVE_M),
            ("object_size_m[1]", sy, Rule::POSITIVE_M),
            ("object_size_m[2]", sz, Rule::POSITIVE_M),
            ("object_mass_kg", self.object_mass_kg, Rule::POSITIVE_KG),
            ("object_start_m[0]", x0, Rule::FINITE),
            ("object_start_m[1]", y0, Rule::FINITE),
            ("target_m[0]", xt, Rule::FINITE),
            ("target_m[1]", yt, Rule::FINITE),
            ("grasp_z_m", self.grasp_z_m, Rule::FINITE),
        ])
    }

    /// The gantry's speed and force limits, travel ranges that contain home,
    /// and a grasp height below home.
    fn check_gantry(&self) -> Result<(), GrasperError> {
        let [x, y, z] = [self.travel_x_m, self.travel_y_m, self.travel_z_m];
        check_each([
            (
                "gantry_max_speed_m_s",
                self.gantry_max_speed_m_s,
                Rule::POSITIVE_M_S,
            ),
            (
                "gantry_z_max_force_n",
                self.gantry_z_max_force_n,
                Rule::POSITIVE_N,
            ),
            ("travel_x_m", x[0], TRAVEL_MIN),
            ("travel_x_m", x[1], TRAVEL_MAX),
            ("travel_y_m", y[0], TRAVEL_MIN),
            ("travel_y_m", y[1], TRAVEL_MAX),
            ("travel_z_m", z[0], TRAVEL_MIN),
            ("travel_z_m", z[1], TRAVEL_MAX),
            ("grasp_z_m", self.grasp_z_m, BELOW_HOME),
        ])
    }

    /// The jaws' travel (less than the open radius), limits, pads, mass and damping.
    fn check_jaws(&self) -> Result<(), GrasperError> {
        check_each([
            ("jaw_travel_m", self.jaw_travel_m, Rule::POSITIVE_M),
            ("jaw_max_force_n", self.jaw_max_force_n, Rule::POSITIVE_N),
            (
                "jaw_max_speed_m_s",
                self.jaw_max_speed_m_s,
                Rule::POSITIVE_M_S,
            ),
            (
                "jaw_open_radius_m",
                self.jaw_open_radius_m,
                Rule::POSITIVE_M,
            ),
        ])?;
        let r = self.jaw_open_radius_m;
        check(
            "jaw_travel_m",
            self.jaw_travel_m,
            |v| v < r,
            "must be < jaw_open_radius_m",
        )?;
        let [pw, ph, pt] = self.pad_size_m;
        check_each([
            ("pad_size_m[0]", pw, Rule::POSITIVE_M),
            ("pad_size_m[1]", ph, Rule::POSITIVE_M),
            ("pad_size_m[2]", pt, Rule::POSITIVE_M),
            ("jaw_mass_kg", self.jaw_mass_kg, Rule::POSITIVE_KG),
            (
                "jaw_damping_ratio",
                self.jaw_damping_ratio,
                Rule::NON_NEGATIVE,
            ),
        ])
    }

    /// Solver substeps, contact softness and sensor noise.
    fn check_solver_and_sensor(&self) -> Result<(), GrasperError> {
        if !(1..=64).contains(&self.solver_iterations) {
            return Err(GrasperError::InvalidCount {
                name: "solver_iterations",
                value: self.solver_iterations,
                reason: "must be in 1..=64",
            });
        }
        check_each([
            (
                "contact_frequency_hz",
                self.contact_frequency_hz,
                Rule::POSITIVE_HZ,
            ),
            (
                "contact_damping_ratio",
                self.contact_damping_ratio,
                Rule::POSITIVE,
            ),
            (
                "gripper_noise_m",
                self.gripper_noise_m,
                Rule::NON_NEGATIVE_M,
            ),
        ])
    }

    /// The gantry's acceleration limit, the closure muscle's lag and the
    /// pressure sensors' model.
    fn check_actuators_and_pressure_sensors(&self) -> Result<(), GrasperError> {
        check_each([
            ("gantry_accel_m_s2", self.gantry_accel_m_s2, ACCEL_M_S2),
            ("muscle_tau_s", self.muscle_tau_s, LAG_S),
            ("muscle_full_psi", self.muscle_full_psi, FULL_PSI),
            ("pad_psi_per_n", self.pad_psi_per_n, GAIN_PSI_N),
            ("pad_offset_psi", self.pad_offset_psi, SENSOR_PSI),
            ("pad_noise_psi", self.pad_noise_psi, SENSOR_PSI),
            ("psi_quantum", self.psi_quantum, QUANTUM_PSI),
            ("pad_tau_s", self.pad_tau_s, LAG_S),
            ("pad_psi_max", self.pad_psi_max, PAD_MAX_PSI),
            ("muscle_vent_tau_s", self.muscle_vent_tau_s, VENT_S),
            ("grasper_z_yield_m", self.grasper_z_yield_m, YIELD_M),
            ("touch_sensors", self.touch_sensors, SWITCH),
            ("touch_noise_n", self.touch_noise_n, TOUCH_NOISE_N),
        ])
    }

    /// The box fits between the open jaws: its extent along every jaw is
    /// less than the open radius.
    fn check_box_fits_open_jaws(&self) -> Result<(), GrasperError> {
        let reach = self.object_support_m().into_iter().fold(0.0, f64::max);
        let r = self.jaw_open_radius_m;
        check(
            "object_size_m",
            reach,
            |v| v < r,
            "the box must fit between the open jaws (its extent along a jaw < jaw_open_radius_m)",
        )
    }

    /// Offset (m, gantry x) of the box centre from the grasper axis once
    /// all three jaws press it: jaws 1 and 2 meet vertical edges, jaw 0 a
    /// face, so the box sits `(s1 - s0) / 1.5` toward jaw 0 (+x). Under
    /// Coulomb friction the box does not slide there by itself (it wedges
    /// between jaws 1 and 2), so the grasper aims its axis that far from the
    /// box centre instead, and every jaw meets the box at the same travel.
    pub fn grasp_offset_m(&self) -> f64 {
        let s = self.object_support_m();
        (s[1] - s[0]) / 1.5
    }

    /// Gantry set-point (x, y, z in m) at which the three jaws meet the box
    /// at its start together: (object_start - (grasp offset, 0), grasp_z_m).
    pub fn object_grasp_point(&self) -> [f64; 3] {
        [
            self.object_start_m[0] - self.grasp_offset_m(),
            self.object_start_m[1],
            self.grasp_z_m,
        ]
    }

    /// Gantry set-point (x, y, z in m) that puts a held box centred on the
    /// floor at the target: (target - (grasp offset, 0), grasp_z_m).
    pub fn target_release_point(&self) -> [f64; 3] {
        [
            self.target_m[0] - self.grasp_offset_m(),
            self.target_m[1],
            self.grasp_z_m,
        ]
    }

    /// World height (m) of the gantry body (the pad centres) when the gantry z is 0.
    pub fn home_height_m(&self) -> f64 {
        0.5 * self.object_size_m[2] - self.grasp_z_m
    }

    /// The range a commanded pad pressure is clamped to (psi):
    /// [`PAD_PSI_MIN`] to `pad_psi_max`, widened to hold `pressure_psi`
    /// (where the pads start), so a scene's own pressure is always reachable.
    pub fn pad_psi_range(&self) -> [f64; 2] {
        [
            PAD_PSI_MIN.min(self.pressure_psi),
            self.pad_psi_max.max(self.pressure_psi),
        ]
    }

    /// The closure muscle's time constant toward `target` from `x` (s):
    /// `muscle_tau_s` while closing, `muscle_vent_tau_s` (when set) while
    /// opening.
    pub fn muscle_tau_toward_s(&self, x: f64, target: f64) -> f64 {
        if target < x && self.muscle_vent_tau_s > 0.0 {
            self.muscle_vent_tau_s
        } else {
            self.muscle_tau_s
        }
    }

    /// Whether the closure muscle lags at all (either time constant > 0).
    pub fn muscle_lags(&self) -> bool {
        self.muscle_tau_s > 0.0 || self.muscle_vent_tau_s > 0.0
    }

    /// Whether the jaws carry the touch sensors (`touch_sensors` = 1).
    pub fn has_touch_sensors(&self) -> bool {
        self.touch_sensors == 1.0
    }

    /// Lowest gantry z (m): the travel minimum or where the pad bottoms touch the floor.
    pub fn min_gantry_z_m(&self) -> f64 {
        self.travel_z_m[0].max(0.5 * self.pad_size_m[1] - self.home_height_m())
    }

    /// Extent (m) of the centred, axis-aligned box along each jaw direction.
    pub(crate) fn object_support_m(&self) -> [f64; 3] {
        let (hx, hy) = (0.5 * self.object_size_m[0], 0.5 * self.object_size_m[1]);
        JAW_ANGLES_RAD.map(|a| hx * a.cos().abs() + hy * a.sin().abs())
    }

    /// Jaw travel (m) at which all three jaws touch the box once it has slid
    /// to its equilibrium: jaw 0 meets a face, jaws 1 and 2 meet vertical
    /// edges, and the box shifts toward jaw 0 by `(s1 - s0) / 1.5` until the
    /// three compressions are equal.
    pub fn contact_closure_m(&self) -> f64 {
        self.jaw_open_radius_m - self.object_support_m()[0] - self.grasp_offset_m()
    }
}
