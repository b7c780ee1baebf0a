//! A calibration's definition ([`CalibrationSpec`], what a remote
//! evaluation needs) and the problem it poses once the runs are read and
//! the parameters checked ([`Problem`]); `docs/rig.md`, "Calibrating the
//! scene from rig logs".

use std::path::PathBuf;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::params::{self, fittable, replay_scene, Fittable, StartScene};
use super::replay;
use super::runs::{self, LoggedRun};
use crate::error::RigError;
use crate::rig_scene::RigScene;
use scene::SceneParams;

/// A generation done, for a progress line.
#[derive(Debug, Clone, PartialEq)]
pub struct Progress {
    pub generation: usize,
    pub evaluations: usize,
    pub best: f64,
    pub best_x: Vec<f64>,
}

/// What the search found.
#[derive(Debug, Clone, PartialEq)]
pub struct SearchResult {
    pub x: Vec<f64>,
    pub objective: f64,
    pub evaluations: usize,
    pub generations: usize,
}

/// Points of each parameter's scan ([`scan`]), spaced evenly in log over
/// its range: about 10 % apart for the widest ranges (0.05-2).
pub const SCAN_POINTS: usize = 16;

/// Everything that defines a calibration (also what a remote evaluation
/// needs, as JSON: `snsgrasp.calibrate(executor=...)`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrationSpec {
    /// The logged `rig run` folders.
    pub runs: Vec<PathBuf>,
    /// The scene parameters to fit, by name.
    pub fit: Vec<String>,
    /// The scene the fit starts from (unless `scene_config` gives its base).
    pub scene: RigScene,
    /// A scene config (`base` and `[scene]`) to start from instead.
    pub scene_config: Option<PathBuf>,
    /// Seed of the search and of the bootstrap.
    pub seed: u64,
    /// Most evaluations of the objective the search may use (each one a
    /// replay of every run).
    pub budget: usize,
}

/// Default [`CalibrationSpec::budget`].
pub const DEFAULT_BUDGET: usize = 300;
/// The search's initial step after the scans, as a fraction of each
/// parameter's range.
pub const SIGMA0: f64 = 0.05;
/// The search stops when its best has not improved by a relative 1e-6 in
/// this many generations.
pub const PATIENCE: usize = 4;

/// A calibration ready to evaluate: the runs read, the parameters checked.
#[derive(Debug, Clone)]
pub struct Problem {
    pub spec: CalibrationSpec,
    pub start: StartScene,
    pub fit: Vec<Fittable>,
    /// The starting values (the start scene's), inside their ranges.
    pub x0: Vec<f64>,
    pub runs: Vec<LoggedRun>,
}

impl Problem {
    /// Checks the spec and reads the runs: an unknown, fixed or repeated
    /// name in `fit`, a starting value outside its range, an empty budget,
    /// a folder that is not a finished `rig run` folder are each an error
    /// naming it.
    pub fn load(spec: &CalibrationSpec) -> Result<Problem, RigError> {
        if spec.fit.is_empty() {
            return Err(RigError::param(
                "--fit",
                "(none)",
                "name at least one scene parameter",
            ));
        }
        let mut fit = Vec::new();
        for (i, n) in spec.fit.iter().enumerate() {
            if spec.fit[..i].contains(n) {
                return Err(RigError::param("--fit", n, "is named twice"));
            }
            fit.push(fittable(n)?);
        }
        let least = 1 + SCAN_POINTS * fit.len() + train::search::default_popsize(fit.len());
        if spec.budget < least {
            return Err(RigError::param(
                "--budget",
                spec.budget,
                &format!(
                    "must be at least {least} evaluations (the start, {SCAN_POINTS} per \
                     parameter's scan and one generation of {})",
                    train::search::default_popsize(fit.len())
                ),
            ));
        }
        let base = spec.scene.base();
        let start = match &spec.scene_config {
            Some(p) => params::read_scene_config(p, base)?,
            None => StartScene::of_base(base),
        };
        let m = replay_scene(&start, base, start.base_or(base).default_mass_g(), &[])?;
        let mut x0 = Vec::new();
        for f in &fit {
            let v = m.get_named(f.name).unwrap_or(f64::NAN);
            if !(f.lower..=f.upper).contains(&v) {
                return Err(RigError::param(
                    f.name,
                    v,
                    &format!(
                        "the starting value is outside the calibration's range [{}, {}]",
                        f.lower, f.upper
                    ),
                ));
            }
            x0.push(v);
        }
        let runs = runs::read_logged_runs(&spec.runs)?;
        Ok(Problem {
            spec: spec.clone(),
            start,
            fit,
            x0,
            runs,
        })
    }

    /// The scene base the calibration starts from.
    pub fn base(&self) -> scene::SceneBase {
        self.start.base_or(self.spec.scene.base())
    }

    /// The scene run `i` is replayed in at the candidate `x`.
    pub fn model(&self, i: usize, x: &[f64]) -> Result<SceneParams, RigError> {
        let values: Vec<(&str, f64)> = self
            .fit
            .iter()
            .map(|f| f.name)
            .zip(x.iter().copied())
            .collect();
        replay_scene(&self.start, self.base(), self.runs[i].trial.mass_g, &values)
    }

    /// Run `i`'s normalised residuals at `x` (`replay::residuals`).
    pub fn run_residuals(&self, i: usize, x: &[f64]) -> Result<Vec<Option<f64>>, RigError> {
        let m = self.model(i, x)?;
        let p = replay::simulate(&m, &self.runs[i])?;
        Ok(replay::residuals(&self.runs[i], &p))
    }

    /// Run `i`'s per-channel sums at `x`; a candidate the scene refuses has none.
    fn run_sums(&self, i: usize, x: &[f64]) -> Option<[replay::ChannelSums; 4]> {
        self.run_residuals(i, x)
            .ok()
            .map(|r| replay::channel_sums(&r))
    }

    /// The objective at `x`: the mean Huber loss of every normalised
    /// residual of every run (NaN for a candidate the scene refuses). The
    /// runs are replayed in parallel and summed in order, so the value is
    /// the same on any number of threads.
    pub fn objective(&self, x: &[f64]) -> f64 {
        let sums: Vec<Option<[replay::ChannelSums; 4]>> = (0..self.runs.len())
            .into_par_iter()
            .map(|i| self.run_sums(i, x))
            .collect();
        objective_of(&sums)
    }

    /// The objective of every candidate, in order, all (candidate, run)
    /// replays in parallel.
    pub fn objectives(&self, xs: &[Vec<f64>]) -> Vec<f64> {
        let n = self.runs.len();
        let sums: Vec<Option<[replay::ChannelSums; 4]>> = (0..xs.len() * n)
            .into_par_iter()
            .map(|k| self.run_sums(k % n, &xs[k / n]))
            .collect();
        sums.chunks(n).map(objective_of).collect()
    }
}

fn objective_of(sums: &[Option<[replay::ChannelSums; 4]>]) -> f64 {
    let (mut h, mut n) = (0.0, 0usize);
    for s in sums {
        let Some(s) = s else {
            return f64::NAN;
        };
        for c in s {
            h += c.huber;
            n += c.n;
        }
    }
    if n == 0 {
        f64::NAN
    } else {
        h / n as f64
    }
}

/// Gives the objective of each candidate of a batch, in order (in process:
/// [`Problem::objectives`]; from Python, an executor's).
pub type Evaluate<'a> = dyn FnMut(&[Vec<f64>]) -> Result<Vec<f64>, RigError> + 'a;
