//! `rig calibrate`: fits named scene parameters to logged `rig run`
//! folders by replaying each run's logged commands through the scene
//! ([`replay`]) and minimising the mismatch with the logged observations
//! (gantry position, closure-muscle and pad pressures, object pose where
//! the rig reports it) with CMA-ES, derivative-free, the runs replayed in
//! parallel. `docs/rig.md` ("Calibrating the scene from rig logs")
//! describes the objective, the interval and the files.
//!
//! The pieces: [`params`] (what can be fitted, the one function that
//! builds a replay model), [`runs`] (reading the folders), [`replay`] (the
//! open-loop replay and the residual), [`interval`] (the 95 % intervals),
//! [`outputs`] (`scene.toml`, `report.json`, `fit.png/.svg`); the search is
//! `train::search::CmaEs`.

pub mod interval;
pub mod outputs;
pub mod params;
mod problem;
pub mod replay;
pub mod runs;

use std::path::Path;
use std::time::Instant;

use crate::error::RigError;

pub use problem::{
    CalibrationSpec, Evaluate, Problem, Progress, SearchResult, DEFAULT_BUDGET, SCAN_POINTS,
};
use problem::{PATIENCE, SIGMA0};

/// The start, then one sweep of 1-D scans: each parameter in `--fit` order
/// over [`SCAN_POINTS`] values of its range, the others at the best so
/// far, keeping the best. Why: a parameter seen through discrete events
/// (the jaw friction, through whether a grip holds) makes the objective a
/// staircase whose lowest step can be narrow (a few % of the range); CMA-ES
/// started far from it wanders on the steps above, while a scan finds it
/// and CMA-ES then refines all parameters together from there. Returns the
/// best point, its objective and the evaluations spent.
fn scan(
    problem: &Problem,
    evaluate: &mut Evaluate<'_>,
    progress: &mut dyn FnMut(&Progress),
) -> Result<(Vec<f64>, f64, usize), RigError> {
    let key = |f: f64| if f.is_nan() { f64::INFINITY } else { f };
    let f0 = evaluate(std::slice::from_ref(&problem.x0))?;
    let mut best = key(f0.first().copied().unwrap_or(f64::NAN));
    let mut x = problem.x0.clone();
    let mut evaluations = 1;
    for (j, f) in problem.fit.iter().enumerate() {
        let ratio = (f.upper / f.lower).ln();
        let xs: Vec<Vec<f64>> = (0..SCAN_POINTS)
            .map(|k| {
                let mut y = x.clone();
                let t = k as f64 / (SCAN_POINTS - 1) as f64;
                y[j] = (f.lower * (ratio * t).exp()).clamp(f.lower, f.upper);
                y
            })
            .collect();
        let fs = evaluate(&xs)?;
        evaluations += xs.len();
        for (y, v) in xs.iter().zip(&fs) {
            if key(*v) < best {
                (best, x) = (key(*v), y.clone());
            }
        }
        progress(&Progress {
            generation: 0,
            evaluations,
            best,
            best_x: x.clone(),
        });
    }
    Ok((x, best, evaluations))
}

/// A scan of each parameter ([`scan`]), then CMA-ES from its best within
/// the ranges, seeded by the spec, until the budget is spent or the best
/// stalls for [`PATIENCE`] generations. `evaluate` gives the objective of a generation's
/// candidates (in process: [`Problem::objectives`]; from Python, an
/// executor's); `progress` hears of every generation.
pub fn search(
    problem: &Problem,
    evaluate: &mut Evaluate<'_>,
    progress: &mut dyn FnMut(&Progress),
) -> Result<SearchResult, RigError> {
    let lower: Vec<f64> = problem.fit.iter().map(|f| f.lower).collect();
    let upper: Vec<f64> = problem.fit.iter().map(|f| f.upper).collect();
    let search_error = |e: train::TrainError| RigError::param("search", e, "CMA-ES refused it");
    let (mut best_x, mut best, mut evaluations) = scan(problem, evaluate, progress)?;
    let mut es = train::CmaEs::new(&best_x, &lower, &upper, SIGMA0, None, problem.spec.seed)
        .map_err(search_error)?;
    let mut stalled = 0;
    let cma_budget = problem.spec.budget - (POLISH_SHARE * problem.spec.budget as f64) as usize;
    // At least one generation (the budget's minimum allows it), then up to
    // the share of the budget not kept for the polish.
    while (es.generation() == 0 || evaluations + es.popsize() <= cma_budget)
        && evaluations + es.popsize() <= problem.spec.budget
        && stalled < PATIENCE
    {
        let xs = es.ask();
        let f = evaluate(&xs)?;
        if f.len() != xs.len() {
            return Err(RigError::param(
                "evaluations",
                f.len(),
                &format!("expected {}", xs.len()),
            ));
        }
        evaluations += xs.len();
        es.tell(&f).map_err(search_error)?;
        let improved = match es.best() {
            Some((bx, bf)) if bf < best => {
                let much = bf < best - 1e-6 * best.abs().max(1e-12);
                (best, best_x) = (bf, bx);
                much
            }
            _ => false,
        };
        stalled = if improved { 0 } else { stalled + 1 };
        progress(&Progress {
            generation: es.generation(),
            evaluations,
            best,
            best_x: best_x.clone(),
        });
    }
    if es.generation() == 0 {
        return Err(RigError::param(
            "--budget",
            problem.spec.budget,
            &format!(
                "too small for the start and one generation of {}",
                es.popsize()
            ),
        ));
    }
    let generations = es.generation();
    let (x, objective, evaluations) =
        polish(problem, evaluate, progress, (best_x, best, evaluations))?;
    Ok(SearchResult {
        x,
        objective,
        evaluations,
        generations,
    })
}

/// The share of the budget the search keeps for [`polish`].
pub const POLISH_SHARE: f64 = 0.6;
/// The polish's first step (a fraction of each value) and its last.
pub const POLISH_STEP: f64 = 0.08;
pub const POLISH_MIN_STEP: f64 = 0.0025;

/// The finish after CMA-ES: a compass search from its best, each round
/// trying every parameter alone at 1 and 2 steps either side (one batch),
/// moving to the best of them if it improves and halving the step if
/// none does, until the step is [`POLISH_MIN_STEP`] or the budget is
/// spent. Why: CMA-ES's step shrinks with its population's spread, and on
/// an objective with flat steps (a slip one tick earlier or later) it
/// stalls some way from the minimum; a coordinate search with a fixed
/// schedule of steps walks the rest of the way down the smooth
/// parameters (the lag, the gain) and across the steps of the others.
fn polish(
    problem: &Problem,
    evaluate: &mut Evaluate<'_>,
    progress: &mut dyn FnMut(&Progress),
    (mut x, mut best, mut evaluations): (Vec<f64>, f64, usize),
) -> Result<(Vec<f64>, f64, usize), RigError> {
    let mut d = POLISH_STEP;
    let mut round = 0;
    while d >= POLISH_MIN_STEP {
        let mut xs = Vec::new();
        for (j, f) in problem.fit.iter().enumerate() {
            for s in [-2.0, -1.0, 1.0, 2.0] {
                let mut y = x.clone();
                y[j] = (x[j] * (1.0 + s * d)).clamp(f.lower, f.upper);
                if y[j] != x[j] {
                    xs.push(y);
                }
            }
        }
        if xs.is_empty() || evaluations + xs.len() > problem.spec.budget {
            break;
        }
        let fs = evaluate(&xs)?;
        evaluations += xs.len();
        round += 1;
        let winner = xs
            .iter()
            .zip(&fs)
            .filter(|(_, v)| v.is_finite())
            .min_by(|a, b| a.1.total_cmp(b.1));
        match winner {
            Some((y, &v)) if v < best => (x, best) = (y.clone(), v),
            _ => d *= 0.5,
        }
        progress(&Progress {
            generation: round,
            evaluations,
            best,
            best_x: x.clone(),
        });
    }
    Ok((x, best, evaluations))
}

/// The whole calibration in process: search, intervals, and the report.
pub fn calibrate(
    problem: &Problem,
    evaluate: &mut Evaluate<'_>,
    progress: &mut dyn FnMut(&Progress),
) -> Result<outputs::Calibration, RigError> {
    let t0 = Instant::now();
    let found = search(problem, evaluate, progress)?;
    let ci = interval::ci95(problem, &found.x)?;
    outputs::Calibration::of(problem, &found, ci, t0.elapsed().as_secs_f64())
}

/// Refuses an `--out` that exists and is not an empty folder.
pub fn check_out(out: &Path) -> Result<(), RigError> {
    match std::fs::read_dir(out) {
        Ok(mut d) => {
            if d.next().is_some() {
                return Err(RigError::File {
                    path: out.to_path_buf(),
                    message: "--out exists and is not empty; give a new folder".into(),
                });
            }
            Ok(())
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(RigError::File {
            path: out.to_path_buf(),
            message: format!("--out: {e}"),
        }),
    }
}
