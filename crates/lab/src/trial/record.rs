//! What a trial yields: its summary, per-attempt statistics and, when
//! recorded, its trace, inputs, neuron outputs and poses.

use pnp::Outcome;
use serde::Serialize;

/// The max force of a trial is the max over time of the median of the
/// summed jaw forces over this many steps (5 steps = 21 ms): it rejects the
/// impulse spikes of a few steps when a descending pad lands on the box's
/// edge (the gantry is rigid), which are not squeeze.
pub const FORCE_MEDIAN_STEPS: usize = 5;

/// One grasp attempt (Fig. 6): from the grasp neuron rising through 1/2 to
/// the next attempt (or the end of the trial).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AttemptStats {
    /// One-based attempt number.
    pub attempt: u32,
    pub start_s: f64,
    /// Max of the summed jaw forces (5-step median) during the attempt (N).
    pub max_force_n: f64,
    /// Max commanded closure during the attempt (mm of jaw travel).
    pub max_closure_mm: f64,
}

/// The result of a trial (`summary.json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrialSummary {
    pub outcome: Outcome,
    pub success: bool,
    pub time_to_success_s: Option<f64>,
    /// Grasp attempts before success: the grasp neuron's output rising
    /// through 1/2 and staying above it for [`pnp::score::MIN_ATTEMPT_S`].
    pub attempts: u32,
    /// Max over time of the summed jaw forces (N), each a median over
    /// [`FORCE_MEDIAN_STEPS`] steps.
    pub max_force_n: f64,
    /// Object to target distance at the end (m, xy).
    pub final_distance_m: f64,
    /// Per attempt: its start, max force and max commanded closure.
    pub per_attempt: Vec<AttemptStats>,
    /// The paper's Fig. 7 failure happened: the jaws were stuck on the
    /// box's top during a re-attempt (`pnp::stuck`, docs/experiment.md).
    pub stuck_on_top: bool,
}

/// One row of `trace.csv`.
#[derive(Debug, Clone, Serialize)]
pub struct TraceRow {
    pub time_s: f64,
    pub phase: usize,
    pub phase_name: &'static str,
    pub force_1_n: f64,
    pub force_2_n: f64,
    pub force_3_n: f64,
    /// Commanded closure as the grasper takes it (clipped to the jaw travel), m.
    pub closure_cmd_m: f64,
    /// True gantry position (m, gantry frame), no noise.
    pub gantry_true_x_m: f64,
    pub gantry_true_y_m: f64,
    pub gantry_true_z_m: f64,
    /// Gantry position as the controller sensed it (true + sensor noise), m.
    pub gantry_sensed_x_m: f64,
    pub gantry_sensed_y_m: f64,
    pub gantry_sensed_z_m: f64,
    pub object_x_m: f64,
    pub object_y_m: f64,
    pub object_z_m: f64,
    pub mod_a_1: f64,
    pub mod_a_2: f64,
    pub mod_a_3: f64,
}

/// The scene's pose at one step (for the snapshots).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// True gantry position (m, gantry frame).
    pub gantry_m: [f64; 3],
    /// Travel of each jaw's pad face (m, 0 = open).
    pub jaw_travel_m: [f64; 3],
    /// Box centre (x, y gantry frame, z height) and orientation (x, y, z, w).
    pub object_m: [f64; 3],
    pub object_rotation: [f64; 4],
}

/// What a recorded trial keeps besides its summary.
#[derive(Debug, Clone, Default)]
pub struct Recording {
    pub trace: Vec<TraceRow>,
    /// Network inputs per step, in [`pnp::INPUTS`] order.
    pub inputs: Vec<[f64; 12]>,
    /// Every neuron's output y per step.
    pub neurons: Vec<Vec<f64>>,
    /// The scene's pose per step.
    pub poses: Vec<Pose>,
}
