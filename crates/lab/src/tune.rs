//! `snsgrasp tune`: a derivative-free search (CMA-ES, `train::search`) over
//! controller parameters, each evaluation a set of closed-loop trials on a
//! scene, on the lab's 240 Hz loop or the rig's 16.7 Hz host loop against a
//! lockstep virtual rig (`docs/tuning.md`).
//!
//! [`run`] asks CMA-ES for a generation, evaluates its candidates in
//! parallel ([`evaluate`], a pure function of spec and candidate), appends
//! each finished evaluation to `evals.journal.csv` at once, tells CMA-ES the
//! generation's fitness (minus the objective) and goes on until the budget's
//! whole generations are done; then it writes `evals.csv`, `params.toml`,
//! `report.json` and `convergence.png/.svg` atomically and removes the
//! journal. An interrupted run resumes by replaying the journaled fitness
//! through CMA-ES ([`Tuner`]), whose candidates are a pure function of the
//! seed and what it was told, so the result does not depend on
//! interruptions, threads, or where evaluations ran. [`Session`] is the
//! same loop driven from outside, a generation's evaluations done by the
//! caller anywhere (the Python package's executors, `docs/python.md`).

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use rayon::prelude::*;

use crate::LabError;

mod eval;
mod folder;
mod outputs;
mod session;
mod spec;
mod tuner;

pub use eval::{evaluate, EvalResult};
use folder::{check_candidate, check_networks, open_folder};
pub use folder::{JOURNAL, MANIFEST};
pub use outputs::{convergence_figure, params_toml, TuneReport, REPORT};
pub use session::Session;
pub use spec::{FitParam, Objective, TuneOptions, TunePath, TuneSpec, OBJECTIVE_PRESETS, TUNABLE};
pub use tuner::{EvalRow, Tuner};

/// How to run (does not change the results).
#[derive(Debug, Clone, Default)]
pub struct TuneRunOptions {
    /// Worker threads; `None` or 0 uses all cores.
    pub threads: Option<usize>,
    /// Stop once this is set (Ctrl-C): finished evaluations stay journaled.
    pub stop: Option<std::sync::Arc<AtomicBool>>,
    /// Stop after this many newly finished evaluations (tests).
    pub stop_after: Option<usize>,
}

/// Progress after each evaluation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TuneProgress {
    pub done: usize,
    pub total: usize,
    pub resumed: usize,
    /// The best objective among the evaluations done.
    pub best_objective: f64,
}

/// Runs (or resumes) the search `spec` into `out`; see the module docs.
/// Refused before anything is written: a finished folder, a folder with
/// another spec (naming each difference), one another process holds.
pub fn run(
    spec: &TuneSpec,
    out: &Path,
    opts: &TuneRunOptions,
    progress: &(dyn Fn(TuneProgress) + Sync),
) -> Result<TuneReport, LabError> {
    let start = Instant::now();
    check_networks(spec)?;
    let (_lock, journaled, journal) = open_folder(spec, out)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads.unwrap_or(0))
        .build()
        .map_err(|e| LabError::ThreadPool(e.to_string()))?;
    let mut tuner = Tuner::new(spec)?;
    let journal = Mutex::new(journal);
    let mut state = RunState {
        done: journaled.len(),
        started: 0,
        resumed: journaled.len(),
        ran: 0,
        best: journaled
            .values()
            .map(|r| r.result.objective)
            .fold(f64::NEG_INFINITY, f64::max),
    };
    progress(state.progress(spec));
    while !tuner.finished() {
        let Some(results) = pool
            .install(|| generation(&mut tuner, &journaled, &journal, opts, &mut state, progress))?
        else {
            return Ok(TuneReport::unfinished(
                spec,
                &tuner,
                (state.done, state.ran, state.resumed),
                start,
            ));
        };
        tuner.tell(&results)?;
    }
    drop(journal);
    let report = TuneReport::of(spec, &tuner, state.ran, state.resumed, start);
    outputs::write(out, spec, &tuner, &report)?;
    let _ = std::fs::remove_file(out.join(JOURNAL));
    Ok(report)
}

/// Counts of a run in progress.
struct RunState {
    done: usize,
    /// Evaluations started by this call.
    started: usize,
    resumed: usize,
    ran: usize,
    best: f64,
}

impl RunState {
    fn progress(&self, spec: &TuneSpec) -> TuneProgress {
        TuneProgress {
            done: self.done,
            total: spec.evaluations() as usize,
            resumed: self.resumed,
            best_objective: self.best,
        }
    }
}

/// Evaluates the asked generation: journaled results are taken (their
/// candidates checked bit for bit), the others run in parallel and are
/// journaled as they finish. `None` when stopped before all finished.
fn generation(
    tuner: &mut Tuner,
    journaled: &BTreeMap<(u32, u32), EvalRow>,
    journal: &Mutex<report::journal::Journal>,
    opts: &TuneRunOptions,
    state: &mut RunState,
    progress: &(dyn Fn(TuneProgress) + Sync),
) -> Result<Option<Vec<EvalResult>>, LabError> {
    let g = tuner.generation();
    let cands = tuner.ask();
    let spec = tuner.spec().clone();
    let shared = Mutex::new(&mut *state);
    let stopped = |s: &RunState| {
        opts.stop.as_ref().is_some_and(|f| f.load(Ordering::SeqCst))
            || opts.stop_after.is_some_and(|n| s.started >= n)
    };
    let results: Vec<Option<EvalResult>> = cands
        .par_iter()
        .enumerate()
        .map(|(i, c)| -> Result<Option<EvalResult>, LabError> {
            if let Some(row) = journaled.get(&(g, i as u32)) {
                check_candidate(&row.candidate, c, g, i)?;
                return Ok(Some(row.result));
            }
            {
                let mut s = shared.lock().unwrap_or_else(|e| e.into_inner());
                if stopped(&s) {
                    return Ok(None);
                }
                s.started += 1;
            }
            let r = evaluate(&spec, c)?;
            let row = EvalRow {
                generation: g,
                index: i as u32,
                candidate: c.clone(),
                result: r,
            };
            let mut s = shared.lock().unwrap_or_else(|e| e.into_inner());
            journal
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .append(&outputs::cells(&row))?;
            s.done += 1;
            s.ran += 1;
            s.best = s.best.max(r.objective);
            progress(s.progress(&spec));
            Ok(Some(r))
        })
        .collect::<Result<_, _>>()?;
    Ok(results.into_iter().collect())
}
