//! What defines a tuning run ([`TuneSpec`]): the controller, the fitted
//! parameters and their search ranges, the path (lab trials or the rig's
//! host loop), the scene, the trials of one evaluation, the objective, the
//! seed and the budget; built from the command line's options
//! ([`TuneOptions`]) and validated, each refusal naming the option.

use std::collections::BTreeMap;
use std::path::PathBuf;

use grasper::SceneParams;
use pnp::{ControllerParams, Variant};
use rig::RigScene;
use serde::{Deserialize, Serialize};

use crate::LabError;

/// Where an evaluation's trials run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TunePath {
    /// Lab closed-loop trials: the network stepped at the scene's 240 Hz.
    Sim,
    /// The rig's 16.7 Hz host loop with Eq 12 against an in-process
    /// lockstep virtual rig of the scene (`rig::run_lockstep_trial`).
    Rig,
}

impl TunePath {
    /// Parses `sim` or `rig`.
    pub fn parse(s: &str) -> Result<TunePath, LabError> {
        match s {
            "sim" => Ok(TunePath::Sim),
            "rig" => Ok(TunePath::Rig),
            _ => Err(usage(format!("--path {s}: must be sim or rig"))),
        }
    }
}

/// Controller parameters `tune` may fit, with their default search range
/// (lower, upper) in the parameter's units. The others shape the network's
/// wiring (thresholds of distance, time constants of the layers) and are
/// not tunable.
pub const TUNABLE: &[(&str, f64, f64)] = &[
    ("k", 0.0, 60.0),
    ("tau_m", 0.1, 5.0),
    ("delay", 0.0, 3.0),
    ("beta", 0.0, 1.0),
    ("tau_grasp", 0.5, 10.0),
    ("k_sns", 1.0, 30.0),
    ("force_threshold_n", 1.0, 40.0),
    ("contact_threshold_n", 0.1, 5.0),
];

/// One fitted parameter and its search range.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FitParam {
    pub name: String,
    pub lower: f64,
    pub upper: f64,
}

/// The objective, maximised: `success * success_rate + force *
/// mean_max_force_n + attempts * mean_attempts` (coefficients, usually
/// 1 and two negative penalties).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Objective {
    pub success: f64,
    pub force: f64,
    pub attempts: f64,
}

/// Named objectives of `--objective`.
pub const OBJECTIVE_PRESETS: &[(&str, &str)] = &[
    ("success", "success"),
    ("default", "success-0.01*force-0.05*attempts"),
    ("gentle", "success-0.05*force-0.05*attempts"),
];

impl Objective {
    /// Parses a preset name or a sum of terms `[+|-][COEF*]NAME` with NAME
    /// in `success`, `force`, `attempts` (e.g. `success-0.01*force`).
    pub fn parse(text: &str) -> Result<Objective, LabError> {
        let expr = OBJECTIVE_PRESETS
            .iter()
            .find(|p| p.0 == text.trim())
            .map_or(text, |p| p.1);
        let bad = |why: &str| usage(format!("--objective {text}: {why}"));
        let mut o = Objective {
            success: 0.0,
            force: 0.0,
            attempts: 0.0,
        };
        let spaced = expr.replace(' ', "").replace('-', "+-");
        for term in spaced.split('+').filter(|t| !t.is_empty()) {
            let (sign, term) = match term.strip_prefix('-') {
                Some(t) => (-1.0, t),
                None => (1.0, term),
            };
            let (coef, name) = match term.split_once('*') {
                Some((c, n)) => (
                    c.parse::<f64>()
                        .map_err(|_| bad("a coefficient is not a number"))?,
                    n,
                ),
                None => (1.0, term),
            };
            if !coef.is_finite() {
                return Err(bad("a coefficient is not finite"));
            }
            let slot = match name {
                "success" => &mut o.success,
                "force" => &mut o.force,
                "attempts" => &mut o.attempts,
                _ => {
                    return Err(bad(&format!(
                        "unknown term {name} (terms: success, force, attempts; presets: {})",
                        OBJECTIVE_PRESETS
                            .iter()
                            .map(|p| p.0)
                            .collect::<Vec<_>>()
                            .join(", ")
                    )))
                }
            };
            *slot += sign * coef;
        }
        if o.success == 0.0 && o.force == 0.0 && o.attempts == 0.0 {
            return Err(bad("every coefficient is 0"));
        }
        Ok(o)
    }

    /// The objective of an evaluation's means.
    pub fn value(&self, success_rate: f64, mean_max_force_n: f64, mean_attempts: f64) -> f64 {
        self.success * success_rate + self.force * mean_max_force_n + self.attempts * mean_attempts
    }

    /// The formula, as `--objective` takes it.
    pub fn formula(&self) -> String {
        format!(
            "{}*success{:+}*force{:+}*attempts",
            self.success, self.force, self.attempts
        )
    }
}

/// Everything that defines a tuning run (and so its result). Threads and
/// executors are not part of it: results do not depend on them.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TuneSpec {
    pub controller: Variant,
    pub fit: Vec<FitParam>,
    pub path: TunePath,
    /// The scene a rig stands for (`--scene`); on the sim path the base
    /// of [`TuneSpec::scene`].
    pub rig_scene: RigScene,
    /// Scene values changed from the base's (`--scene-config`, `--scene-set`).
    pub scene_set: BTreeMap<String, f64>,
    /// The scene: the base with `scene_set` (box mass set per trial).
    pub scene: SceneParams,
    /// Controller parameters before the fitted ones are set.
    pub params: ControllerParams,
    /// Box masses (g), trial `i` of an evaluation gets `masses_g[i % len]`.
    pub masses_g: Vec<f64>,
    pub trials_per_eval: u32,
    pub objective: Objective,
    pub seed: u64,
    /// Evaluations asked for; whole generations of `popsize` are run.
    pub budget: u32,
    pub popsize: u32,
    /// Initial step of CMA-ES, a fraction of each range.
    pub sigma0: f64,
    /// Time limit of a trial (s; rig time on the rig path).
    pub max_time_s: f64,
    /// The rig path's network time step per tick (s; 0 = the tick); 1/240
    /// by default, the authors' stepping, as `rig experiment`'s.
    pub sns_dt_s: f64,
}

/// The command line's options of `tune`, before checking.
#[derive(Debug, Clone, Default)]
pub struct TuneOptions {
    pub controller: String,
    /// `NAME,NAME,...`.
    pub fit: String,
    /// `NAME=LO:HI` search ranges replacing the defaults of [`TUNABLE`].
    pub ranges: Vec<String>,
    pub path: Option<String>,
    pub scene: Option<String>,
    pub scene_config: Option<PathBuf>,
    pub scene_sets: Vec<String>,
    pub config: Option<PathBuf>,
    pub sets: Vec<String>,
    pub masses_g: Option<String>,
    pub trials_per_eval: u32,
    pub objective: String,
    pub seed: u64,
    pub budget: u32,
    pub popsize: Option<u32>,
    pub sigma0: f64,
    pub max_time_s: Option<f64>,
    /// `--sns-dt` of the rig path: `tick`, SECONDS or N/M [default: 1/240].
    pub sns_dt: Option<String>,
}

fn usage(msg: String) -> LabError {
    LabError::Usage(msg)
}

impl TuneOptions {
    /// The options' defaults: 10 trials per evaluation, the `default`
    /// objective, seed 1, sigma0 0.3.
    pub fn new(controller: &str, fit: &str, budget: u32) -> TuneOptions {
        TuneOptions {
            controller: controller.into(),
            fit: fit.into(),
            trials_per_eval: 10,
            objective: "default".into(),
            seed: 1,
            budget,
            sigma0: 0.3,
            ..TuneOptions::default()
        }
    }

    /// The checked spec; every refusal names the option and the value.
    pub fn spec(&self) -> Result<TuneSpec, LabError> {
        let controller: Variant = self.controller.parse().map_err(LabError::Pnp)?;
        let (rig_scene, scene_set) = self.scene()?;
        let path = match &self.path {
            Some(p) => TunePath::parse(p)?,
            None if rig_scene == RigScene::Hardware => TunePath::Rig,
            None => TunePath::Sim,
        };
        let params = self.controller_params(path, controller)?;
        let fit = self.fit_params(controller, &params)?;
        let scene = rig_scene
            .with_set(&scene_set, rig_scene.default_mass_g())
            .map_err(|e| usage(e.to_string()))?;
        let masses_g = self.masses(rig_scene)?;
        if self.budget == 0 {
            return Err(usage(
                "--budget 0: must be at least one generation of evaluations".into(),
            ));
        }
        if self.trials_per_eval == 0 {
            return Err(usage("--trials-per-eval 0: must be >= 1".into()));
        }
        let popsize = self
            .popsize
            .unwrap_or(4 + (3.0 * (fit.len() as f64).ln()).floor() as u32);
        if popsize < 2 {
            return Err(usage(format!("--popsize {popsize}: must be >= 2")));
        }
        if self.budget < popsize {
            return Err(usage(format!(
                "--budget {}: less than one generation of {popsize} evaluations (--popsize)",
                self.budget
            )));
        }
        if !(self.sigma0.is_finite() && self.sigma0 > 0.0 && self.sigma0 <= 1.0) {
            return Err(usage(format!(
                "--sigma0 {}: must be in (0, 1]",
                self.sigma0
            )));
        }
        let max_time_s = self.max_time_s.unwrap_or(match path {
            TunePath::Sim => crate::trial::TRIAL_S,
            TunePath::Rig => rig::experiment::EXPERIMENT_MAX_TIME_S,
        });
        if !(max_time_s.is_finite() && max_time_s > 0.0 && max_time_s <= crate::trial::MAX_TRIAL_S)
        {
            return Err(usage(format!(
                "--max-time {max_time_s}: must be in (0, 3600] s"
            )));
        }
        let sns_dt_s = rig::runner::parse_sns_dt(self.sns_dt.as_deref().unwrap_or("1/240"))
            .map_err(|e| usage(e.to_string()))?;
        Ok(TuneSpec {
            sns_dt_s,
            controller,
            fit,
            path,
            rig_scene,
            scene_set,
            scene,
            params,
            masses_g,
            trials_per_eval: self.trials_per_eval,
            objective: Objective::parse(&self.objective)?,
            seed: self.seed,
            budget: self.budget,
            popsize,
            sigma0: self.sigma0,
            max_time_s,
        })
    }

    /// The base controller parameters: the sim's defaults on the sim path,
    /// the paper's hardware rows' (k = 29, tau_grasp = 5 s) on the rig path,
    /// then `--config`'s `[params]`, then `--set`.
    fn controller_params(&self, path: TunePath, v: Variant) -> Result<ControllerParams, LabError> {
        let mut p = match path {
            TunePath::Sim => ControllerParams::default(),
            TunePath::Rig => rig::runner::hardware_controller_params(),
        };
        if let Some(file) = &self.config {
            let cfg = crate::experiment::ExperimentConfig::from_toml_file(file)?;
            let d = ControllerParams::default();
            for &(name, _) in pnp::PARAM_NAMES {
                let value = cfg.params.get(name).unwrap_or(f64::NAN);
                if value.to_bits() != d.get(name).unwrap_or(f64::NAN).to_bits() {
                    p.set(name, value)?;
                }
            }
        }
        for s in &self.sets {
            let flag = |e: LabError| LabError::Flag {
                flag: format!("--set {s}"),
                source: Box::new(e),
            };
            let sweep = crate::experiment::parse_sweep(s, "--set")?;
            if sweep.values.len() != 1 {
                return Err(usage(format!(
                    "--set {s}: tune takes one value per parameter"
                )));
            }
            p.set(&sweep.name, sweep.values[0])
                .map_err(|e| flag(LabError::Pnp(e)))?;
        }
        let _ = v;
        Ok(p)
    }

    /// The fitted parameters: known, tunable, acting on the controller,
    /// given once, with a non-empty range inside the parameter's rule
    /// that holds its starting value.
    fn fit_params(&self, v: Variant, base: &ControllerParams) -> Result<Vec<FitParam>, LabError> {
        let names: Vec<&str> = self
            .fit
            .split(',')
            .map(str::trim)
            .filter(|n| !n.is_empty())
            .collect();
        if names.is_empty() {
            return Err(usage(format!(
                "--fit {:?}: name at least one parameter",
                self.fit
            )));
        }
        let mut fit = Vec::new();
        for name in &names {
            crate::params::check_name(name, false, "--fit")?;
            let Some(&(_, lower, upper)) = TUNABLE.iter().find(|t| t.0 == *name) else {
                return Err(usage(format!(
                    "--fit {name}: not a tunable parameter; the tunable ones are {}",
                    TUNABLE.iter().map(|t| t.0).collect::<Vec<_>>().join(", ")
                )));
            };
            crate::params::check_acting(&[name], &[v])
                .map_err(|e| usage(format!("--fit {name}: {e}")))?;
            if fit.iter().any(|f: &FitParam| f.name == *name) {
                return Err(usage(format!("--fit {name}: given twice")));
            }
            fit.push(FitParam {
                name: name.to_string(),
                lower,
                upper,
            });
        }
        for r in &self.ranges {
            self.apply_range(r, &mut fit)?;
        }
        for f in &fit {
            let x0 = base.get(&f.name).unwrap_or(f64::NAN);
            if !(x0 >= f.lower && x0 <= f.upper) {
                return Err(usage(format!(
                    "--fit {}: its starting value {x0} is outside its range [{}, {}] (set it with --set or widen it with --range)",
                    f.name, f.lower, f.upper
                )));
            }
        }
        Ok(fit)
    }

    /// Applies `NAME=LO:HI` to a fitted parameter.
    fn apply_range(&self, r: &str, fit: &mut [FitParam]) -> Result<(), LabError> {
        let bad = |why: &str| usage(format!("--range {r}: {why}"));
        let (name, range) = r.split_once('=').ok_or_else(|| bad("must be NAME=LO:HI"))?;
        let (lo, hi) = range
            .split_once(':')
            .ok_or_else(|| bad("must be NAME=LO:HI"))?;
        let (lo, hi): (f64, f64) = (
            lo.trim().parse().map_err(|_| bad("LO is not a number"))?,
            hi.trim().parse().map_err(|_| bad("HI is not a number"))?,
        );
        let f = fit
            .iter_mut()
            .find(|f| f.name == name.trim())
            .ok_or_else(|| bad("not one of the --fit parameters"))?;
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(bad("the range is empty (LO must be below HI)"));
        }
        for v in [lo, hi] {
            ControllerParams::default()
                .set(&f.name, v)
                .map_err(|e| bad(&e.to_string()))?;
        }
        f.lower = lo;
        f.upper = hi;
        Ok(())
    }

    /// The scene: `--scene` (else `--scene-config`'s `base`, else sim),
    /// `--scene-config`'s `[scene]` table, then `--scene-set`, as the rig
    /// commands read them (`rig::rig_scene::scene_from_args`).
    fn scene(&self) -> Result<(RigScene, BTreeMap<String, f64>), LabError> {
        rig::rig_scene::scene_from_args(
            self.scene.as_deref(),
            self.scene_config.as_deref(),
            &self.scene_sets,
            RigScene::Sim,
        )
        .map_err(|e| usage(e.to_string()))
    }

    /// `--masses-g`, else the scene's default object.
    fn masses(&self, scene: RigScene) -> Result<Vec<f64>, LabError> {
        let Some(list) = &self.masses_g else {
            return Ok(vec![scene.default_mass_g()]);
        };
        list.split(',')
            .map(|m| {
                let v: f64 = m
                    .trim()
                    .parse()
                    .map_err(|_| usage(format!("--masses-g {list}: {m:?} is not a number")))?;
                if !(v.is_finite() && v > 0.0) {
                    return Err(usage(format!("--masses-g {list}: {v} must be > 0 g")));
                }
                Ok(v)
            })
            .collect()
    }
}

impl TuneSpec {
    /// Whole generations the budget holds.
    pub fn generations(&self) -> u32 {
        self.budget / self.popsize
    }

    /// Evaluations that will be run (whole generations).
    pub fn evaluations(&self) -> u32 {
        self.generations() * self.popsize
    }

    /// The seed of trial `i` of every evaluation: a function of the run's
    /// seed and `i` only, never of the candidate, so every candidate meets
    /// the same boxes and noise (common random numbers).
    pub fn trial_seed(&self, i: u32) -> u64 {
        let mut z = self.seed ^ (u64::from(i).wrapping_add(1)).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        (z ^ (z >> 31)) >> 1
    }

    /// The box mass of trial `i` (g).
    pub fn trial_mass_g(&self, i: u32) -> f64 {
        self.masses_g[i as usize % self.masses_g.len()]
    }

    /// The controller parameters of `candidate` (one value per fitted
    /// parameter, in `fit`'s order).
    pub fn params_of(&self, candidate: &[f64]) -> Result<ControllerParams, LabError> {
        if candidate.len() != self.fit.len() {
            return Err(usage(format!(
                "a candidate has {} values for the {} fitted parameters",
                candidate.len(),
                self.fit.len()
            )));
        }
        let mut p = self.params.clone();
        for (f, &v) in self.fit.iter().zip(candidate) {
            if !(v >= f.lower && v <= f.upper) {
                return Err(usage(format!(
                    "candidate {} = {v} is outside its range [{}, {}]",
                    f.name, f.lower, f.upper
                )));
            }
            p.set(&f.name, v)?;
        }
        Ok(p)
    }

    /// The starting point: the base parameters' values of the fitted ones.
    pub fn x0(&self) -> Vec<f64> {
        self.fit
            .iter()
            .map(|f| self.params.get(&f.name).unwrap_or(f.lower))
            .collect()
    }
}
