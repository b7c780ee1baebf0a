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

/// A grasp attempt counts when the grasp neuron's output stays above 1/2 for
/// at least this long (s): shorter excursions (the phase flicker of the
/// network's first steps) are not attempts.
pub const MIN_ATTEMPT_S: f64 = 0.1;
/// A phase shorter than this (s) is flicker: phase bands, snapshots and the
/// outcome ignore it.
pub const MIN_PHASE_S: f64 = 0.05;
/// The box counts as lifted when its centre is this far (m) above its resting height.
pub const LIFTED_M: f64 = 0.005;

/// Everything that defines one trial.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrialSpec {
    pub variant: Variant,
    pub params: ControllerParams,
    /// The scene; its box mass and sensor noise are replaced by `mass_kg`
    /// and `noise_m` (see [`TrialSpec::scene`]).
    pub scene: SceneParams,
    pub mass_kg: f64,
    pub seed: u64,
    /// Std of the Gaussian noise on the sensed gripper position (m).
    pub noise_m: f64,
    /// Time limit (s).
    pub max_time_s: f64,
    /// Stop this long after success (s; 0 for experiments), else run to the limit.
    pub after_success_s: f64,
    /// A network file that replaces the built network of `variant`
    /// (`--network VARIANT=FILE`); `None` builds it from `params`.
    #[serde(skip)]
    pub network: Option<std::sync::Arc<sns::NetworkSpec>>,
}

impl TrialSpec {
    /// A trial of `variant` on a box of `mass_kg` with default parameters.
    pub fn new(variant: Variant, mass_kg: f64) -> TrialSpec {
        TrialSpec {
            variant,
            params: ControllerParams::default(),
            scene: SceneParams::default(),
            mass_kg,
            seed: 0,
            noise_m: 0.0,
            max_time_s: TRIAL_S,
            after_success_s: 1.0,
            network: None,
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
            ..self.scene.clone()
        }
    }

    /// What differs from the defaults (acting controller parameters, scene
    /// parameters, sensor noise), as `NAME=VALUE`.
    pub fn differences(&self) -> Vec<String> {
        let mut d = crate::params::controller_differences(&self.params, self.variant);
        d.extend(crate::params::scene_differences(&self.scene));
        if self.noise_m != 0.0 {
            d.push(format!("noise={} m", self.noise_m));
        }
        d
    }

    /// The figure title: controller, box, seed and what differs from the defaults.
    pub fn title(&self) -> String {
        let d = self.differences();
        format!(
            "{} control, {:.3} kg box, seed {}{}",
            self.variant,
            self.mass_kg,
            self.seed,
            if d.is_empty() {
                ", default parameters".to_string()
            } else {
                format!(", {}", d.join(", "))
            }
        )
    }
}

/// Why a trial ended as it did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Success: the box rests released within the radius of the target.
    Placed,
    /// The box left the grip: it was lifted and fell back to the floor
    /// before the release phase, away from the target (and was not placed later).
    Dropped,
    /// Still trying at the time limit: the box slipped at every lift-off (it
    /// never rose off the floor), or is still being carried.
    Timeout,
    /// The controller reached its release phase but the jaws still hold the box at the end.
    NotReleased,
    /// The box was released but rests farther than the success radius from the target.
    MissedTarget,
    /// The physics produced a non-finite observation; the trial stopped there.
    Diverged,
}

impl Outcome {
    /// Every outcome, in the order of the columns that count them.
    pub const ALL: [Outcome; 6] = [
        Outcome::Placed,
        Outcome::Dropped,
        Outcome::Timeout,
        Outcome::NotReleased,
        Outcome::MissedTarget,
        Outcome::Diverged,
    ];

    /// The name used in files (`placed`, `not_released`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Placed => "placed",
            Outcome::Dropped => "dropped",
            Outcome::Timeout => "timeout",
            Outcome::NotReleased => "not_released",
            Outcome::MissedTarget => "missed_target",
            Outcome::Diverged => "diverged",
        }
    }
}

impl std::fmt::Display for Outcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Outcome {
    type Err = String;
    fn from_str(s: &str) -> Result<Outcome, String> {
        Outcome::ALL
            .into_iter()
            .find(|o| o.name() == s)
            .ok_or_else(|| format!("{s:?} is not an outcome"))
    }
}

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
    /// through 1/2 and staying above it for [`MIN_ATTEMPT_S`].
    pub attempts: u32,
    /// Max over time of the summed jaw forces (N), each a median over
    /// [`FORCE_MEDIAN_STEPS`] steps.
    pub max_force_n: f64,
    /// Object to target distance at the end (m, xy).
    pub final_distance_m: f64,
    /// Per attempt: its start, max force and max commanded closure.
    pub per_attempt: Vec<AttemptStats>,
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
    /// Network inputs per step, in [`INPUTS`] order.
    pub inputs: Vec<[f64; 12]>,
    /// Every neuron's output y per step.
    pub neurons: Vec<Vec<f64>>,
    /// The scene's pose per step.
    pub poses: Vec<Pose>,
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
    let mut ctl = match &spec.network {
        Some(net) => Controller::from_spec(
            spec.variant,
            (**net).clone(),
            Task::of_scene(&scene),
            scene.dt_s,
        ),
        None => Controller::new(
            spec.variant,
            &spec.params,
            Task::of_scene(&scene),
            scene.dt_s,
        ),
    }
    .map_err(LabError::Pnp)?;
    let mut rec = record.then(Recording::default);
    let mut obs = env.reset(spec.seed);
    let steps = (spec.max_time_s / scene.dt_s).round() as usize;
    let settle = (SETTLE_S / scene.dt_s).round() as usize;
    let min_attempt = (MIN_ATTEMPT_S / scene.dt_s).round() as usize;
    let min_phase = (MIN_PHASE_S / scene.dt_s).round() as usize;
    let rest_z = 0.5 * scene.object_size_m[2];
    let mut max_force = 0.0f64;
    let (mut ok_since, mut success_at): (Option<f64>, Option<f64>) = (None, None);
    let mut ok_run = 0usize;
    let mut recent = [0.0; FORCE_MEDIAN_STEPS];
    // Attempts: steps the grasp neuron has been above 1/2, and stats since it rose.
    let (mut grasp_run, mut candidate) = (0usize, None::<AttemptStats>);
    let mut per_attempt: Vec<AttemptStats> = Vec::new();
    let mut current: Option<usize> = None;
    // Debounced phase, and what it tells about the outcome.
    let (mut phase_run, mut last_phase, mut stable_phase) = (0usize, usize::MAX, 0usize);
    let mut reached_release = false;
    let (mut lifted, mut dropped, mut diverged) = (false, false, false);
    let mut total = 0.0;
    for step in 0..steps {
        let cmd = ctl.step(&obs);
        obs = env.step(&cmd);
        if obs.diverged {
            diverged = true;
            break;
        }
        let phase = ctl.phase();
        phase_run = if phase == last_phase {
            phase_run + 1
        } else {
            1
        };
        last_phase = phase;
        if phase_run >= min_phase {
            stable_phase = phase;
            reached_release |= phase == 6;
        }
        // Physics truth for the metrics; the controller saw the sensors.
        let c = obs.jaw_contact_forces_n;
        total = c[0] + c[1] + c[2];
        let f = obs.sensed_jaw_forces_n;
        recent[step % FORCE_MEDIAN_STEPS] = total;
        let force = median(&recent);
        max_force = max_force.max(force);
        let closure = cmd.closure_m.clamp(0.0, scene.jaw_travel_m);
        // An attempt: the grasp neuron's output above 1/2 for MIN_ATTEMPT_S.
        let grasp = ctl.phase_activity(2);
        if grasp > 0.5 {
            grasp_run += 1;
            if grasp_run == 1 {
                current = None;
                candidate = Some(AttemptStats {
                    attempt: per_attempt.len() as u32 + 1,
                    start_s: obs.time_s,
                    max_force_n: 0.0,
                    max_closure_mm: 0.0,
                });
            }
            if grasp_run == min_attempt.max(1) && success_at.is_none() {
                if let Some(c) = candidate.take() {
                    per_attempt.push(c);
                    current = Some(per_attempt.len() - 1);
                }
            }
        } else {
            grasp_run = 0;
        }
        for a in candidate
            .iter_mut()
            .chain(current.and_then(|i| per_attempt.get_mut(i)))
        {
            a.max_force_n = a.max_force_n.max(force);
            a.max_closure_mm = a.max_closure_mm.max(1000.0 * closure);
        }
        let o = obs.object_position_m;
        let dist = distance_xy(o, scene.target_m);
        let on_floor = (o[2] - rest_z).abs() < RESTING_TOLERANCE_M;
        if o[2] > rest_z + LIFTED_M {
            lifted = true;
        } else if lifted && on_floor {
            lifted = false;
            dropped |= stable_phase < 6 && dist > SUCCESS_RADIUS_M;
        }
        let resting = dist < SUCCESS_RADIUS_M && on_floor && total < RELEASED_FORCE_N;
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
            let g = obs.gantry_m;
            r.trace.push(TraceRow {
                time_s: obs.time_s,
                phase,
                phase_name: PHASES[phase],
                force_1_n: f[0],
                force_2_n: f[1],
                force_3_n: f[2],
                closure_cmd_m: closure,
                gantry_true_x_m: g[0],
                gantry_true_y_m: g[1],
                gantry_true_z_m: g[2],
                gantry_sensed_x_m: obs.sensed_gantry_m[0],
                gantry_sensed_y_m: obs.sensed_gantry_m[1],
                gantry_sensed_z_m: obs.sensed_gantry_m[2],
                object_x_m: o[0],
                object_y_m: o[1],
                object_z_m: o[2],
                mod_a_1: a[0],
                mod_a_2: a[1],
                mod_a_3: a[2],
            });
            r.inputs.push(*ctl.last_inputs());
            r.neurons.push(ctl.state().y().to_vec());
            r.poses.push(Pose {
                gantry_m: g,
                jaw_travel_m: obs.jaw_positions_m,
                object_m: o,
                object_rotation: obs.object_rotation,
            });
        }
        if success_at.is_some_and(|t| obs.time_s >= t + SETTLE_S + spec.after_success_s) {
            break;
        }
    }
    let final_distance_m = distance_xy(obs.object_position_m, scene.target_m);
    let outcome = if diverged {
        Outcome::Diverged
    } else if success_at.is_some() {
        Outcome::Placed
    } else if reached_release && total >= RELEASED_FORCE_N {
        Outcome::NotReleased
    } else if reached_release && final_distance_m >= SUCCESS_RADIUS_M {
        Outcome::MissedTarget
    } else if dropped {
        Outcome::Dropped
    } else {
        Outcome::Timeout
    };
    let summary = TrialSummary {
        outcome,
        success: success_at.is_some(),
        time_to_success_s: success_at,
        attempts: per_attempt.len() as u32,
        max_force_n: max_force,
        final_distance_m,
        per_attempt,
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

/// `manifest.json` of a trial folder: everything that produced it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrialManifest {
    pub program: String,
    /// `CARGO_PKG_VERSION` of the program that ran the trial.
    pub version: String,
    pub controller: Variant,
    /// Every controller parameter in effect (those that do not act on this
    /// controller are listed in `not_acting`).
    pub params: ControllerParams,
    /// Controller parameters that do not change this controller's network.
    pub not_acting: Vec<String>,
    /// The whole scene as run (box mass and sensor noise included).
    pub scene: SceneParams,
    pub mass_kg: f64,
    pub seed: u64,
    pub noise_m: f64,
    pub max_time_s: f64,
    /// What differs from the defaults, as `NAME=VALUE` (also in the figure titles).
    pub differs_from_defaults: Vec<String>,
    /// The files this trial wrote, in this folder.
    pub files: Vec<String>,
}

/// The files [`write_trial`] writes, in order.
pub const TRIAL_FILES: [&str; 13] = [
    "trace.csv",
    "inputs.csv",
    "neurons.csv",
    "attempts.csv",
    "summary.json",
    "manifest.json",
    "trial.png",
    "trial.svg",
    "attempts.png",
    "attempts.svg",
    "snapshots.png",
    "snapshots.svg",
    "snapshots.csv",
];

impl TrialManifest {
    /// The manifest of `spec` as run by this program.
    pub fn of(spec: &TrialSpec) -> TrialManifest {
        TrialManifest {
            program: "snsgrasp".into(),
            version: env!("CARGO_PKG_VERSION").into(),
            controller: spec.variant,
            params: spec.params.clone(),
            not_acting: pnp::PARAM_NAMES
                .iter()
                .filter(|(n, _)| !crate::params::acts(n, spec.variant))
                .map(|(n, _)| n.to_string())
                .collect(),
            scene: spec.scene(),
            mass_kg: spec.mass_kg,
            seed: spec.seed,
            noise_m: spec.noise_m,
            max_time_s: spec.max_time_s,
            differs_from_defaults: spec.differences(),
            files: TRIAL_FILES.iter().map(|f| f.to_string()).collect(),
        }
    }
}

/// Runs a trial and writes [`TRIAL_FILES`] into `dir`; returns the summary
/// and the paths written.
pub fn write_trial(
    spec: &TrialSpec,
    dir: &Path,
) -> Result<(TrialSummary, Vec<std::path::PathBuf>), LabError> {
    let (summary, _, files) = write_trial_recorded(spec, dir)?;
    Ok((summary, files))
}

/// [`write_trial`], also returning the recording it wrote (one run for the
/// files and the caller, e.g. the Python module).
pub fn write_trial_recorded(
    spec: &TrialSpec,
    dir: &Path,
) -> Result<(TrialSummary, Recording, Vec<std::path::PathBuf>), LabError> {
    spec.validate()?; // before the folder is made
    std::fs::create_dir_all(dir).map_err(|source| LabError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let (summary, rec) = run(spec, true)?;
    let rec = rec.unwrap_or_default();
    write_csv_atomic(&dir.join("trace.csv"), &rec.trace)?;
    let built;
    let net = match &spec.network {
        Some(n) => &**n,
        None => {
            built = pnp::build(spec.variant, &spec.params);
            &built
        }
    };
    let names = net.neuron_names().join(",");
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
    write_csv_atomic(&dir.join("attempts.csv"), &summary.per_attempt)?;
    write_json_atomic(&dir.join("summary.json"), &summary)?;
    write_json_atomic(&dir.join("manifest.json"), &TrialManifest::of(spec))?;
    trial_figure(spec, &rec.trace).render(&dir.join("trial"))?;
    attempts_figure(spec, &summary).render(&dir.join("attempts"))?;
    let shots = crate::snapshots::transitions(&rec);
    crate::snapshots::write_snapshots(spec, &rec, &shots, &dir.join("snapshots"))?;
    let files = TRIAL_FILES.iter().map(|f| dir.join(f)).collect();
    Ok((summary, rec, files))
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
    let mut out = crate::files::AtomicFile::create(path).map_err(io)?;
    writeln!(out, "step,{header}").map_err(io)?;
    for (t, row) in rows.enumerate() {
        sns::io::write_row(&mut out, t as u64 + 1, row).map_err(io)?;
    }
    out.commit().map_err(io)
}

/// Runs of one phase as `(first step, last step, phase)`, with runs shorter
/// than [`MIN_PHASE_S`] (flicker) merged into the run before them (the
/// first run into the one after it).
pub fn phase_runs(trace: &[TraceRow]) -> Vec<(usize, usize, usize)> {
    let dt = match trace {
        [a, b, ..] => b.time_s - a.time_s,
        _ => 1.0,
    };
    let min = ((MIN_PHASE_S / dt).round() as usize).max(1);
    let mut raw: Vec<(usize, usize, usize)> = Vec::new();
    for (i, r) in trace.iter().enumerate() {
        match raw.last_mut() {
            Some(run) if run.2 == r.phase => run.1 = i,
            _ => raw.push((i, i, r.phase)),
        }
    }
    let mut out: Vec<(usize, usize, usize)> = Vec::new();
    for run in raw {
        let short = run.1 - run.0 + 1 < min;
        match out.last_mut() {
            Some(prev) if short || prev.2 == run.2 => prev.1 = run.1,
            _ => out.push(run),
        }
    }
    // The first run may be flicker merged with nothing before it.
    if out.len() > 1 && out[0].1 - out[0].0 + 1 < min {
        let first = out.remove(0);
        out[0].0 = first.0;
    }
    out
}

/// Phase shading: one band per (debounced) run of the same phase, without
/// labels (the figure carries one phase legend, [`phase_legend`]).
pub fn phase_bands(trace: &[TraceRow]) -> Vec<Band> {
    phase_runs(trace)
        .into_iter()
        .map(|(a, b, phase)| Band {
            x0: trace[a].time_s - if a == 0 { trace[a].time_s } else { 0.0 },
            x1: trace[b].time_s,
            label: String::new(),
            color: phase,
        })
        .collect()
}

/// The phases that appear in `trace`, in phase order, for a figure legend.
pub fn phase_legend(trace: &[TraceRow]) -> Vec<(String, usize)> {
    let mut seen: Vec<usize> = phase_runs(trace).into_iter().map(|r| r.2).collect();
    seen.sort_unstable();
    seen.dedup();
    seen.into_iter()
        .map(|p| (PHASES[p].to_string(), p))
        .collect()
}

/// The paper's Fig. 4 panels: contact force per jaw (solid, dashed, dotted,
/// so overlapping jaws stay apart), commanded closure, heights, and the
/// modulation activity on its own axis; one phase legend for the figure.
pub fn trial_figure(spec: &TrialSpec, trace: &[TraceRow]) -> Figure {
    let bands = phase_bands(trace);
    let line = |label: &str, f: &dyn Fn(&TraceRow) -> f64, style: SeriesStyle| {
        Series::new(
            label,
            trace.iter().map(|r| (r.time_s, f(r))).collect(),
            style,
        )
    };
    let mut force = Panel::new("A: contact force per jaw", "time (s)", "jaw force (N)");
    force.series = vec![
        line("jaw 1", &|r| r.force_1_n, SeriesStyle::Line),
        line("jaw 2", &|r| r.force_2_n, SeriesStyle::Dashed),
        line("jaw 3", &|r| r.force_3_n, SeriesStyle::Dotted),
    ];
    force.bands = bands.clone();
    let mut closure = Panel::new("B: commanded grasper closure", "time (s)", "closure (mm)");
    closure.series = vec![line(
        "command",
        &|r| 1000.0 * r.closure_cmd_m,
        SeriesStyle::Line,
    )];
    closure.bands = bands.clone();
    let home = spec.scene().object_size_m[2] * 0.5 - spec.scene().grasp_z_m;
    let mut height = Panel::new("C: heights above the floor", "time (s)", "height (cm)");
    height.series = vec![
        line(
            "gripper (pad centres)",
            &|r| 100.0 * (home + r.gantry_true_z_m),
            SeriesStyle::Line,
        ),
        line("box centre", &|r| 100.0 * r.object_z_m, SeriesStyle::Dashed),
    ];
    height.bands = bands.clone();
    let mut modulation = Panel::new(
        "D: modulation activity of the force neurons",
        "time (s)",
        "activity a",
    );
    modulation.series = vec![line(
        "a (force neuron 1)",
        &|r| r.mod_a_1,
        SeriesStyle::Line,
    )];
    if spec.variant != Variant::Modulated {
        modulation.title = format!("D: modulation activity (none: {} control)", spec.variant);
    }
    modulation.bands = bands;
    Figure {
        title: Some(spec.title()),
        panels: vec![force, closure, height, modulation],
        cols: 1,
        panel_size: (1100, 300),
        legend: phase_legend(trace),
    }
}

/// Fig. 6 of the paper for one trial: the max summed jaw force and the max
/// commanded closure of each grasp attempt.
pub fn attempts_figure(spec: &TrialSpec, s: &TrialSummary) -> Figure {
    let pts = |f: &dyn Fn(&AttemptStats) -> f64| {
        s.per_attempt
            .iter()
            .map(|a| (f64::from(a.attempt), f(a)))
            .collect()
    };
    let mut force = Panel::new(
        "A: max force per attempt",
        "attempt",
        "max summed jaw force (N)",
    );
    force.series = vec![Series::new(
        spec.variant.to_string(),
        pts(&|a| a.max_force_n),
        SeriesStyle::LineMarkers,
    )];
    let mut closure = Panel::new(
        "B: max commanded closure per attempt",
        "attempt",
        "max closure (mm)",
    );
    closure.series = vec![Series::new(
        spec.variant.to_string(),
        pts(&|a| a.max_closure_mm),
        SeriesStyle::LineMarkers,
    )];
    let n = s.per_attempt.len().max(1) as f64;
    force.x_range = Some((0.5, n + 0.5));
    closure.x_range = Some((0.5, n + 0.5));
    force.x_integer = true;
    closure.x_integer = true;
    force.y_range = Some((
        0.0,
        1.1 * s
            .per_attempt
            .iter()
            .map(|a| a.max_force_n)
            .fold(1.0, f64::max),
    ));
    closure.y_range = Some((
        0.0,
        1.1 * s
            .per_attempt
            .iter()
            .map(|a| a.max_closure_mm)
            .fold(1.0, f64::max),
    ));
    Figure {
        title: Some(format!("Per attempt ({}): {}", s.outcome, spec.title())),
        panels: vec![force, closure],
        cols: 2,
        panel_size: (620, 420),
        legend: Vec::new(),
    }
}

/// Builds a trial's spec from the same sources as an experiment: an optional
/// experiment config file (its `[params]` and `[scene]` tables and `noise`;
/// sweeps are refused), then `--set NAME=VALUE` and `--scene-set NAME=VALUE`
/// assignments, with the experiment's messages. A controller parameter that
/// does not act on `variant` is refused.
pub fn configure(
    variant: Variant,
    config: Option<&Path>,
    sets: &[String],
    scene_sets: &[String],
) -> Result<TrialSpec, LabError> {
    let mut cfg = match config {
        Some(p) => crate::experiment::ExperimentConfig::from_toml_file(p)?,
        None => crate::experiment::ExperimentConfig::default(),
    };
    if let Some(s) = cfg.sweeps.first() {
        return Err(LabError::Config {
            field: format!("[params] {}", s.name),
            value: format!("{:?}", s.values),
            rule: "a trial runs one value; sweeps are for `snsgrasp experiment`".into(),
        });
    }
    for s in sets {
        let (name, value) = crate::experiment::parse_single(s, "--set")?;
        crate::experiment::set_param(&mut cfg.params, &name, value)?;
    }
    for s in scene_sets {
        let (name, value) = crate::experiment::parse_single(s, "--scene-set")?;
        crate::params::set_scene(&mut cfg.scene, &name, value)?;
    }
    crate::params::check_acting(&cfg.set_names(), &[variant])?;
    let mut spec = TrialSpec::new(variant, SceneParams::default().object_mass_kg);
    spec.params = cfg.params;
    spec.scene = cfg.scene;
    spec.noise_m = cfg.noise_m;
    Ok(spec)
}
