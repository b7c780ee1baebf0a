//! One evaluation of a candidate: the trials `0..trials_per_eval` of the
//! spec (each trial's seed and box mass a function of the run's seed and the
//! trial's index only) run with the candidate's parameters, summarized into
//! success rate, mean max force, mean attempts and the objective. A pure
//! function of (spec, candidate): the same on any thread, process or machine.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::spec::{TunePath, TuneSpec};
use crate::LabError;

/// What one evaluation measured.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvalResult {
    /// The objective (maximised; see [`super::spec::Objective`]).
    pub objective: f64,
    /// Successful trials / trials.
    pub success_rate: f64,
    /// Mean over trials of each trial's largest grip force (N): on the sim
    /// path the summed jaw contact force (5-step median, physics truth), on
    /// the rig path the largest zeroed pad pressure of any jaw divided by
    /// the pad gain (psi/N), what the host can know.
    pub mean_max_force_n: f64,
    /// Mean grasp attempts per trial.
    pub mean_attempts: f64,
    pub trials: u32,
    /// Trials that diverged (sim) or were aborted (rig), counted as failures.
    pub failed_runs: u32,
}

/// One trial's numbers.
struct TrialNumbers {
    success: bool,
    max_force_n: f64,
    attempts: u32,
    failed_run: bool,
}

/// Evaluates `candidate` (one value per fitted parameter, `spec.fit`'s order).
pub fn evaluate(spec: &TuneSpec, candidate: &[f64]) -> Result<EvalResult, LabError> {
    let params = spec.params_of(candidate)?;
    let trials: Vec<TrialNumbers> = (0..spec.trials_per_eval)
        .into_par_iter()
        .map(|i| match spec.path {
            TunePath::Sim => sim_trial(spec, &params, i),
            TunePath::Rig => rig_trial(spec, &params, i),
        })
        .collect::<Result<_, _>>()?;
    let n = trials.len() as f64;
    let success_rate = trials.iter().filter(|t| t.success).count() as f64 / n;
    let mean_max_force_n = trials.iter().map(|t| t.max_force_n).sum::<f64>() / n;
    let mean_attempts = trials.iter().map(|t| f64::from(t.attempts)).sum::<f64>() / n;
    Ok(EvalResult {
        objective: spec
            .objective
            .value(success_rate, mean_max_force_n, mean_attempts),
        success_rate,
        mean_max_force_n,
        mean_attempts,
        trials: spec.trials_per_eval,
        failed_runs: trials.iter().filter(|t| t.failed_run).count() as u32,
    })
}

/// Trial `i` as a lab closed-loop trial.
fn sim_trial(
    spec: &TuneSpec,
    params: &pnp::ControllerParams,
    i: u32,
) -> Result<TrialNumbers, LabError> {
    let t = crate::trial::TrialSpec {
        variant: spec.controller,
        params: params.clone(),
        scene: spec.scene.clone(),
        mass_kg: spec.trial_mass_g(i) / 1000.0,
        seed: spec.trial_seed(i),
        noise_m: 0.0,
        max_time_s: spec.max_time_s,
        after_success_s: 0.0,
        network: None,
    };
    let (s, _) = crate::trial::run(&t, false)?;
    Ok(TrialNumbers {
        success: s.success,
        max_force_n: s.max_force_n,
        attempts: s.attempts,
        failed_run: s.outcome == pnp::Outcome::Diverged,
    })
}

/// Trial `i` on the rig path: the host loop against a lockstep virtual rig.
fn rig_trial(
    spec: &TuneSpec,
    params: &pnp::ControllerParams,
    i: u32,
) -> Result<TrialNumbers, LabError> {
    let mut t = rig::RigTrial::new(spec.controller, spec.rig_scene);
    t.set_scene(spec.scene_set.clone())
        .map_err(|e| LabError::Usage(e.to_string()))?;
    t.params = params.clone();
    t.mass_g = spec.trial_mass_g(i);
    t.seed = spec.trial_seed(i);
    t.host.max_time_s = spec.max_time_s;
    t.host.sns_dt_s = spec.sns_dt_s;
    // Lockstep: the result does not depend on the pace; the fastest allowed.
    t.host.time_scale = 100.0;
    let s = rig::run_lockstep_trial(&t).map_err(|e| LabError::Usage(e.to_string()))?;
    let gain = spec.scene.pad_psi_per_n;
    let max_psi = s
        .per_attempt
        .iter()
        .map(|a| a.max_pressure_psi)
        .fold(0.0, f64::max);
    Ok(TrialNumbers {
        success: s.success == Some(true),
        max_force_n: max_psi / gain,
        attempts: s.attempts,
        failed_run: s.aborted.is_some(),
    })
}
