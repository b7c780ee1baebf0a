//! One closed-loop pick-and-place trial: the grasper scene stepped with the
//! SNS controller, scored by [`pnp::Scorer`] (`docs/experiment.md`).

use grasper::{Env, Observation};
use pnp::score::{distance_xy, Sample, Scorer, RELEASED_FORCE_N};
use pnp::stuck::StuckOnTop;
use pnp::{Controller, Task, PHASES};

use super::record::{AttemptStats, Pose, Recording, TraceRow, TrialSummary, FORCE_MEDIAN_STEPS};
use super::spec::TrialSpec;
use crate::LabError;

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
    env: Env,
    record: bool,
) -> Result<(TrialSummary, Option<Recording>), LabError> {
    let scene = env.params().clone();
    let task = Task::of_scene(&scene);
    let ctl = match &spec.network {
        Some(net) => Controller::from_spec(spec.variant, (**net).clone(), task, scene.dt_s),
        None => Controller::new(spec.variant, &spec.params, task, scene.dt_s),
    }
    .map_err(LabError::Pnp)?;
    let (summary, rec, _) = run_controller(spec, env, ctl, record);
    Ok((summary, rec))
}

/// [`run_in`] with a given controller (compiled for `env`'s scene and task),
/// which is handed back as the trial left it: `learn` reads the values its
/// plasticity rules learned from it (`docs/learning.md`).
pub fn run_controller(
    spec: &TrialSpec,
    mut env: Env,
    ctl: Controller,
    record: bool,
) -> (TrialSummary, Option<Recording>, Controller) {
    let scene = env.params().clone();
    let mut obs = env.reset(spec.seed);
    let mut trial = Trial {
        ctl,
        scorer: Scorer::new(
            scene.dt_s,
            scene.target_m,
            Some(0.5 * scene.object_size_m[2]),
            0.0,
        ),
        jaw_travel_m: scene.jaw_travel_m,
        recent: [0.0; FORCE_MEDIAN_STEPS],
        max_force_n: 0.0,
        stuck: StuckOnTop::new(scene.dt_s),
        rec: record.then(Recording::default),
    };
    let steps = (spec.max_time_s / scene.dt_s).round() as usize;
    let mut diverged = false;
    for step in 0..steps {
        let cmd = trial.ctl.step(&obs);
        if let Some(psi) = trial.ctl.pad_pressure_psi() {
            env.set_pad_pressure_psi(psi);
        }
        obs = env.step(&cmd);
        if obs.diverged {
            diverged = true;
            break;
        }
        trial.score(step, &obs, cmd.closure_m);
        let settled = trial.scorer.success_at().map(|t| t + pnp::score::SETTLE_S);
        if settled.is_some_and(|t| obs.time_s >= t + spec.after_success_s) {
            break;
        }
    }
    let final_distance_m = distance_xy(obs.object_position_m, scene.target_m);
    trial.finish(diverged, final_distance_m)
}

/// A running trial: the controller, the scorer, the force window and the recording.
struct Trial {
    ctl: Controller,
    scorer: Scorer,
    jaw_travel_m: f64,
    /// The summed jaw forces of the last [`FORCE_MEDIAN_STEPS`] steps (N).
    recent: [f64; FORCE_MEDIAN_STEPS],
    max_force_n: f64,
    /// The Fig. 7 failure's detector, on the physics truth.
    stuck: StuckOnTop,
    rec: Option<Recording>,
}

impl Trial {
    /// Scores (and records) step `step`, whose observation is `obs` after
    /// the command closure `closure_m` (m). The metrics read the physics
    /// truth; the controller saw the sensors.
    fn score(&mut self, step: usize, obs: &Observation, closure_m: f64) {
        let c = obs.jaw_contact_forces_n;
        let total = c[0] + c[1] + c[2];
        self.recent[step % FORCE_MEDIAN_STEPS] = total;
        let force = median(&self.recent);
        self.max_force_n = self.max_force_n.max(force);
        let closure = closure_m.clamp(0.0, self.jaw_travel_m);
        self.stuck.sample(obs.time_s, total, obs.floor_push_n);
        let phase = self.ctl.phase();
        self.scorer.sample(&Sample {
            time_s: obs.time_s,
            phase,
            grasp: self.ctl.phase_activity(pnp::score::GRASP_PHASE),
            load: force,
            closure_mm: 1000.0 * closure,
            object_m: Some(obs.object_position_m),
            released: total < RELEASED_FORCE_N,
        });
        if self.rec.is_some() {
            self.record(obs, phase, closure);
        }
    }

    /// Appends one step to the recording.
    fn record(&mut self, obs: &Observation, phase: usize, closure: f64) {
        let Some(r) = self.rec.as_mut() else {
            return;
        };
        let (a, f, g, s, o) = (
            self.ctl.modulation(),
            obs.sensed_jaw_forces_n,
            obs.gantry_m,
            obs.sensed_gantry_m,
            obs.object_position_m,
        );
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
            gantry_sensed_x_m: s[0],
            gantry_sensed_y_m: s[1],
            gantry_sensed_z_m: s[2],
            object_x_m: o[0],
            object_y_m: o[1],
            object_z_m: o[2],
            mod_a_1: a[0],
            mod_a_2: a[1],
            mod_a_3: a[2],
        });
        r.inputs.push(*self.ctl.last_inputs());
        r.neurons.push(self.ctl.state().y().to_vec());
        r.poses.push(Pose {
            gantry_m: g,
            jaw_travel_m: obs.jaw_positions_m,
            object_m: o,
            object_rotation: obs.object_rotation,
        });
    }

    /// The summary (and recording) of the finished trial.
    fn finish(
        self,
        diverged: bool,
        final_distance_m: f64,
    ) -> (TrialSummary, Option<Recording>, Controller) {
        let score = self.scorer.finish(diverged);
        let summary = TrialSummary {
            outcome: score.outcome,
            success: score.success_at_s.is_some(),
            time_to_success_s: score.success_at_s,
            attempts: score.attempts.len() as u32,
            max_force_n: self.max_force_n,
            final_distance_m,
            per_attempt: score
                .attempts
                .iter()
                .map(|a| AttemptStats {
                    attempt: a.attempt,
                    start_s: a.start_s,
                    max_force_n: a.max_load,
                    max_closure_mm: a.max_closure_mm,
                })
                .collect(),
            stuck_on_top: score.success_at_s.is_none() && self.stuck.stuck(),
        };
        (summary, self.rec, self.ctl)
    }
}

/// Median of a short window.
fn median(w: &[f64; FORCE_MEDIAN_STEPS]) -> f64 {
    let mut v = *w;
    v.sort_by(f64::total_cmp);
    v[FORCE_MEDIAN_STEPS / 2]
}
