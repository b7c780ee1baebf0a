//! One closed-loop pick-and-place trial: the grasper scene, the SNS
//! controller, the success test of the paper, and the trial's files.
//!
//! Success (DESIGN.md §5): the box rests on the floor within 2 cm (xy) of
//! the target, released (no jaw force), within the time limit. "Rests"
//! means the conditions hold for [`SETTLE_S`] without a break; the success
//! time is the start of that window.

use std::io::Write;
use std::path::Path;

use grasper::{Env, SceneParams};
use pnp::{Controller, ControllerParams, Task, Variant, INPUTS, PHASES};
use serde::Serialize;

use crate::files::{write_csv_atomic, write_json_atomic};
use crate::plot::{Band, Figure, Panel, Series, SeriesStyle};
use crate::LabError;

/// Time limit of a trial (s).
pub const TRIAL_S: f64 = 15.0;
/// Longest time limit a [`TrialSpec`] may ask for (s).
pub const MAX_TRIAL_S: f64 = 3600.0;
/// Success radius around the target (m, xy).
pub const SUCCESS_RADIUS_M: f64 = 0.02;
/// How long the success conditions must hold (s).
pub const SETTLE_S: f64 = 0.25;
/// The max force of a trial is the max over time of the median of the
/// summed jaw forces over this many steps (5 steps = 21 ms): it rejects the
/// impulse spikes of a few steps when a descending pad lands on the box's
/// edge (the gantry is rigid), which are not squeeze.
pub const FORCE_MEDIAN_STEPS: usize = 5;
/// Largest summed jaw force of a released box (N).
pub const RELEASED_FORCE_N: f64 = 0.05;
/// Largest height of the box centre above its resting height (m).
pub const RESTING_TOLERANCE_M: f64 = 0.003;

/// Everything that defines one trial.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrialSpec {
    pub variant: Variant,
    pub params: ControllerParams,
    pub mass_kg: f64,
    pub seed: u64,
    /// Std of the Gaussian noise on the sensed gripper position (m).
    pub noise_m: f64,
    /// Time limit (s).
    pub max_time_s: f64,
    /// Stop this long after success (s; 0 for experiments), else run to the limit.
    pub after_success_s: f64,
}

impl TrialSpec {
    /// A trial of `variant` on a box of `mass_kg` with default parameters.
    pub fn new(variant: Variant, mass_kg: f64) -> TrialSpec {
        TrialSpec {
            variant,
            params: ControllerParams::default(),
            mass_kg,
            seed: 0,
            noise_m: 0.0,
            max_time_s: TRIAL_S,
            after_success_s: 1.0,
        }
    }

    /// Refuses a spec that cannot be run, naming the field and the value:
    /// the box mass and noise (through the scene's own rules), the time
    /// limit, the stop after success and the controller parameters.
    pub fn validate(&self) -> Result<(), LabError> {
        let bad = |field: &str, value: f64, rule: &str| {
            Err(LabError::Config {
                field: format!("trial {field}"),
                value: value.to_string(),
                rule: rule.into(),
            })
        };
        if !(self.mass_kg.is_finite() && self.mass_kg > 0.0) {
            return bad("mass_kg", self.mass_kg, "must be > 0 kg");
        }
        if !(self.noise_m.is_finite() && self.noise_m >= 0.0) {
            return bad("noise_m", self.noise_m, "must be >= 0 m");
        }
        if !(self.max_time_s.is_finite() && self.max_time_s > 0.0 && self.max_time_s <= MAX_TRIAL_S)
        {
            return bad("max_time_s", self.max_time_s, "must be in (0, 3600] s");
        }
        if !(self.after_success_s.is_finite() && self.after_success_s >= 0.0) {
            return bad("after_success_s", self.after_success_s, "must be >= 0 s");
        }
        self.scene().validate()?;
        self.params.validate()?;
        Ok(())
    }

    /// The scene of this trial.
    pub fn scene(&self) -> SceneParams {
        SceneParams {
            object_mass_kg: self.mass_kg,
            gripper_noise_m: self.noise_m,
            ..SceneParams::default()
        }
    }
}

/// The outcome of a trial (`summary.json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrialSummary {
    pub success: bool,
    pub time_to_success_s: Option<f64>,
    /// Grasp attempts: entries into the grasp phase.
    pub attempts: u32,
    /// Max over time of the summed jaw forces (N), each a median over
    /// [`FORCE_MEDIAN_STEPS`] steps.
    pub max_force_n: f64,
    /// Object to target distance at the end (m, xy).
    pub final_distance_m: f64,
    /// The physics diverged (a non-finite state): the trial stopped there
    /// and is not a success.
    pub diverged: bool,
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
    pub gripper_x_m: f64,
    pub gripper_y_m: f64,
    pub gripper_z_m: f64,
    pub object_x_m: f64,
    pub object_y_m: f64,
    pub object_z_m: f64,
    pub mod_a_1: f64,
    pub mod_a_2: f64,
    pub mod_a_3: f64,
}

/// What a recorded trial keeps besides its summary.
#[derive(Debug, Clone, Default)]
pub struct Recording {
    pub trace: Vec<TraceRow>,
    /// Network inputs per step, in [`INPUTS`] order.
    pub inputs: Vec<[f64; 12]>,
    /// Every neuron's output y per step.
    pub neurons: Vec<Vec<f64>>,
}

/// Runs one trial; with `record`, keeps the trace, inputs and neuron outputs.
pub fn run(spec: &TrialSpec, record: bool) -> Result<(TrialSummary, Option<Recording>), LabError> {
    spec.validate()?;
    let env = Env::new(spec.scene()).map_err(LabError::Grasper)?;
    run_in(spec, env, record)
}

/// [`run`] in a given environment (built from `spec.scene()`; tests use it to
/// inject a fault with [`Env::inject_fault_after`]). A diverged scene stops
/// the trial at once, recorded as `diverged`, never as a success.
pub fn run_in(
    spec: &TrialSpec,
    mut env: Env,
    record: bool,
) -> Result<(TrialSummary, Option<Recording>), LabError> {
    let scene = env.params().clone();
    let mut ctl = Controller::new(
        spec.variant,
        &spec.params,
        Task::of_scene(&scene),
        scene.dt_s,
    )
    .map_err(LabError::Pnp)?;
    let mut rec = record.then(Recording::default);
    let mut obs = env.reset(spec.seed);
    let steps = (spec.max_time_s / scene.dt_s).round() as usize;
    let settle = (SETTLE_S / scene.dt_s).round() as usize;
    let rest_z = 0.5 * scene.object_size_m[2];
    let (mut attempts, mut max_force, mut last_grasp) = (0u32, 0.0f64, 0.0f64);
    let (mut ok_since, mut success_at): (Option<f64>, Option<f64>) = (None, None);
    let mut ok_run = 0usize;
    let mut recent = [0.0; FORCE_MEDIAN_STEPS];
    for step in 0..steps {
        let cmd = ctl.step(&obs);
        obs = env.step(&cmd);
        let phase = ctl.phase();
        // An attempt: the grasp neuron's output rises through 1/2.
        let grasp = ctl.phase_activity(2);
        if grasp > 0.5 && last_grasp <= 0.5 && success_at.is_none() {
            attempts += 1;
        }
        last_grasp = grasp;
        if obs.diverged {
            break;
        }
        // Physics truth for the metrics; the controller saw the sensors.
        let c = obs.jaw_contact_forces_n;
        let total = c[0] + c[1] + c[2];
        let f = obs.sensed_jaw_forces_n;
        recent[step % FORCE_MEDIAN_STEPS] = total;
        max_force = max_force.max(median(&recent));
        let o = obs.object_position_m;
        let dist = distance_xy(o, scene.target_m);
        let resting = dist < SUCCESS_RADIUS_M
            && (o[2] - rest_z).abs() < RESTING_TOLERANCE_M
            && total < RELEASED_FORCE_N;
        if resting {
            ok_since.get_or_insert(obs.time_s);
            ok_run += 1;
        } else {
            ok_since = None;
            ok_run = 0;
        }
        if success_at.is_none() && ok_run >= settle {
            success_at = ok_since;
        }
        if let Some(r) = rec.as_mut() {
            let a = ctl.modulation();
            r.trace.push(TraceRow {
                time_s: obs.time_s,
                phase,
                phase_name: PHASES[phase],
                force_1_n: f[0],
                force_2_n: f[1],
                force_3_n: f[2],
                closure_cmd_m: cmd.closure_m.clamp(0.0, scene.jaw_travel_m),
                gripper_x_m: obs.sensed_gantry_m[0],
                gripper_y_m: obs.sensed_gantry_m[1],
                gripper_z_m: obs.sensed_gantry_m[2],
                object_x_m: o[0],
                object_y_m: o[1],
                object_z_m: o[2],
                mod_a_1: a[0],
                mod_a_2: a[1],
                mod_a_3: a[2],
            });
            r.inputs.push(*ctl.last_inputs());
            r.neurons.push(ctl.state().y().to_vec());
        }
        if success_at.is_some_and(|t| obs.time_s >= t + SETTLE_S + spec.after_success_s) {
            break;
        }
    }
    let diverged = obs.diverged;
    let summary = TrialSummary {
        success: success_at.is_some() && !diverged,
        time_to_success_s: success_at.filter(|_| !diverged),
        attempts,
        max_force_n: max_force,
        final_distance_m: distance_xy(obs.object_position_m, scene.target_m),
        diverged,
    };
    Ok((summary, rec))
}

/// Median of a short window.
fn median(w: &[f64; FORCE_MEDIAN_STEPS]) -> f64 {
    let mut v = *w;
    v.sort_by(f64::total_cmp);
    v[FORCE_MEDIAN_STEPS / 2]
}

fn distance_xy(o: [f64; 3], t: [f64; 2]) -> f64 {
    ((o[0] - t[0]).powi(2) + (o[1] - t[1]).powi(2)).sqrt()
}

/// Runs a trial and writes `trace.csv`, `inputs.csv`, `neurons.csv`,
/// `summary.json`, `trial.png` and `trial.svg` into `dir`.
pub fn write_trial(spec: &TrialSpec, dir: &Path) -> Result<TrialSummary, LabError> {
    spec.validate()?;
    std::fs::create_dir_all(dir).map_err(|source| LabError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let (summary, rec) = run(spec, true)?;
    let rec = rec.unwrap_or_default();
    write_csv_atomic(&dir.join("trace.csv"), &rec.trace)?;
    let names = pnp::build(spec.variant, &spec.params)
        .neuron_names()
        .join(",");
    write_table(
        &dir.join("inputs.csv"),
        &INPUTS.join(","),
        rec.inputs.iter().map(|r| &r[..]),
    )?;
    write_table(
        &dir.join("neurons.csv"),
        &names,
        rec.neurons.iter().map(|r| &r[..]),
    )?;
    write_json_atomic(&dir.join("summary.json"), &summary)?;
    trial_figure(spec, &rec.trace).render(&dir.join("trial"))?;
    Ok(summary)
}

/// Writes `step,<header>` and one row per step in the `simulate` format.
fn write_table<'a>(
    path: &Path,
    header: &str,
    rows: impl Iterator<Item = &'a [f64]>,
) -> Result<(), LabError> {
    let io = |source| LabError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut out = sns::io::AtomicFile::create(path).map_err(io)?;
    writeln!(out, "step,{header}").map_err(io)?;
    for (t, row) in rows.enumerate() {
        sns::io::write_row(&mut out, t as u64 + 1, row).map_err(io)?;
    }
    out.commit().map_err(io)
}

/// Phase shading: one band per run of the same phase.
pub fn phase_bands(trace: &[TraceRow]) -> Vec<Band> {
    let mut bands: Vec<Band> = Vec::new();
    for r in trace {
        match bands.last_mut() {
            Some(b) if b.color == r.phase => b.x1 = r.time_s,
            _ => bands.push(Band {
                x0: r.time_s,
                x1: r.time_s,
                label: PHASES[r.phase].to_string(),
                color: r.phase,
            }),
        }
    }
    bands
}

/// The paper's Fig. 4 panels: contact force, commanded closure, heights.
pub fn trial_figure(spec: &TrialSpec, trace: &[TraceRow]) -> Figure {
    let bands = phase_bands(trace);
    let line = |label: &str, f: &dyn Fn(&TraceRow) -> f64| {
        Series::new(
            label,
            trace.iter().map(|r| (r.time_s, f(r))).collect(),
            SeriesStyle::Line,
        )
    };
    let mut force = Panel::new("A: contact force", "time (s)", "jaw force (N)");
    force.series = vec![
        line("jaw 1", &|r| r.force_1_n),
        line("jaw 2", &|r| r.force_2_n),
        line("jaw 3", &|r| r.force_3_n),
    ];
    force.bands = bands.clone();
    let mut closure = Panel::new("B: commanded grasper closure", "time (s)", "closure (mm)");
    closure.series = vec![line("command", &|r| 1000.0 * r.closure_cmd_m)];
    closure.bands = bands.clone();
    let mut height = Panel::new(
        "C: heights (m) and modulation activity a",
        "time (s)",
        "z (m), a",
    );
    height.series = vec![
        line("gripper z + 0.315 m", &|r| r.gripper_z_m + 0.315),
        line("box centre height (m)", &|r| r.object_z_m),
        line("modulation a (force neuron 1)", &|r| r.mod_a_1),
    ];
    height.bands = bands;
    Figure {
        title: Some(format!(
            "{} control, {:.3} kg box (seed {})",
            spec.variant, spec.mass_kg, spec.seed
        )),
        panels: vec![force, closure, height],
        cols: 1,
        panel_size: (1100, 330),
    }
}
