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
use serde::{Deserialize, Serialize};

use crate::LabError;

mod eval;
mod outputs;
mod session;
mod spec;

pub use eval::{evaluate, EvalResult};
pub use outputs::{convergence_figure, params_toml, TuneReport};
pub use session::Session;
pub use spec::{FitParam, Objective, TuneOptions, TunePath, TuneSpec, OBJECTIVE_PRESETS, TUNABLE};

/// The journal of finished evaluations while a run is in progress.
pub const JOURNAL: &str = "evals.journal.csv";
/// The spec a resume must match.
pub const MANIFEST: &str = "tune.json";
/// Written last: its presence marks a finished folder.
pub const REPORT: &str = "report.json";

/// One finished evaluation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalRow {
    pub generation: u32,
    pub index: u32,
    /// One value per fitted parameter, in the spec's order.
    pub candidate: Vec<f64>,
    pub result: EvalResult,
}

/// CMA-ES over a spec's fitted parameters, with the evaluations told so far.
pub struct Tuner {
    spec: TuneSpec,
    es: train::search::CmaEs,
    rows: Vec<EvalRow>,
}

impl Tuner {
    /// A fresh search from the spec's starting point.
    pub fn new(spec: &TuneSpec) -> Result<Tuner, LabError> {
        let lower: Vec<f64> = spec.fit.iter().map(|f| f.lower).collect();
        let upper: Vec<f64> = spec.fit.iter().map(|f| f.upper).collect();
        let es = train::search::CmaEs::new(
            &spec.x0(),
            &lower,
            &upper,
            spec.sigma0,
            Some(spec.popsize as usize),
            spec.seed,
        )?;
        Ok(Tuner {
            spec: spec.clone(),
            es,
            rows: Vec::new(),
        })
    }

    /// Whether every generation of the budget has been told.
    pub fn finished(&self) -> bool {
        self.es.generation() >= self.spec.generations() as usize
    }

    /// The next generation's candidates (the same until told).
    pub fn ask(&mut self) -> Vec<Vec<f64>> {
        self.es.ask()
    }

    /// Tells the results of the asked generation, in candidate order.
    pub fn tell(&mut self, results: &[EvalResult]) -> Result<(), LabError> {
        let cands = self.es.ask();
        if results.len() != cands.len() {
            return Err(LabError::Usage(format!(
                "tell: {} results for a generation of {} candidates",
                results.len(),
                cands.len()
            )));
        }
        let generation = self.es.generation() as u32;
        let fitness: Vec<f64> = results.iter().map(|r| -r.objective).collect();
        self.es.tell(&fitness)?;
        for (i, (c, r)) in cands.into_iter().zip(results).enumerate() {
            self.rows.push(EvalRow {
                generation,
                index: i as u32,
                candidate: c,
                result: *r,
            });
        }
        Ok(())
    }

    /// Every evaluation told, in order.
    pub fn rows(&self) -> &[EvalRow] {
        &self.rows
    }

    /// The best evaluation so far (CMA-ES's best).
    pub fn best(&self) -> Option<&EvalRow> {
        let (x, _) = self.es.best()?;
        let same = |a: &[f64]| a.iter().zip(&x).all(|(p, q)| p.to_bits() == q.to_bits());
        self.rows.iter().find(|r| same(&r.candidate))
    }

    pub fn spec(&self) -> &TuneSpec {
        &self.spec
    }
}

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

/// `tune.json`: program, version and spec.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Manifest {
    program: String,
    version: String,
    spec: TuneSpec,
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
            return Ok(TuneReport::unfinished(spec, &tuner, &state, start));
        };
        tuner.tell(&results)?;
    }
    drop(journal);
    let report = TuneReport::of(spec, &tuner, state.ran, state.resumed, start);
    outputs::write(out, spec, &tuner, &report)?;
    let _ = std::fs::remove_file(out.join(JOURNAL));
    Ok(report)
}

/// Opens `out` for a run of `spec`: refused when it holds a finished run,
/// another spec or another process's lock; then `tune.json` is written and
/// the journaled evaluations read, and the journal opened for appending.
#[allow(clippy::type_complexity)]
fn open_folder(
    spec: &TuneSpec,
    out: &Path,
) -> Result<
    (
        crate::experiment::FolderLock,
        BTreeMap<(u32, u32), EvalRow>,
        report::journal::Journal,
    ),
    LabError,
> {
    if out.join(REPORT).exists() {
        return Err(LabError::Usage(format!(
            "{} holds a finished tuning run ({REPORT}); use another --out",
            out.display()
        )));
    }
    std::fs::create_dir_all(out).map_err(|source| LabError::Io {
        path: out.to_path_buf(),
        source,
    })?;
    let lock = crate::experiment::FolderLock::acquire(out)?;
    let manifest = Manifest {
        program: "snsgrasp".into(),
        version: env!("CARGO_PKG_VERSION").into(),
        spec: spec.clone(),
    };
    check_manifest(out, &manifest)?;
    report::files::write_json_atomic(&out.join(MANIFEST), &manifest)?;
    let journaled = read_journal(spec, &out.join(JOURNAL))?;
    let journal = report::journal::Journal::open(&out.join(JOURNAL), &outputs::header(spec))?;
    Ok((lock, journaled, journal))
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
    let g = tuner.es.generation() as u32;
    let cands = tuner.ask();
    let spec = tuner.spec.clone();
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

/// Refuses a journaled evaluation whose candidate is not the one asked now.
fn check_candidate(journaled: &[f64], asked: &[f64], g: u32, i: usize) -> Result<(), LabError> {
    let same = journaled.len() == asked.len()
        && journaled
            .iter()
            .zip(asked)
            .all(|(a, b)| a.to_bits() == b.to_bits());
    if same {
        return Ok(());
    }
    Err(LabError::Journal {
        path: JOURNAL.into(),
        line: 0,
        message: format!(
            "generation {g} candidate {i} was {journaled:?} there, {asked:?} now (another optimiser build?); use another --out"
        ),
    })
}

/// Compiles the network of the start and of both ends of every range, so
/// a parameter value that makes the network impossible fails before files.
fn check_networks(spec: &TuneSpec) -> Result<(), LabError> {
    let dt = spec.scene.dt_s;
    for c in [
        spec.x0(),
        spec.fit.iter().map(|f| f.lower).collect(),
        spec.fit.iter().map(|f| f.upper).collect(),
    ] {
        let p = spec.params_of(&c)?;
        sns::compile(&pnp::build(spec.controller, &p), dt)
            .map_err(|e| LabError::Pnp(pnp::PnpError::Network(e)))?;
    }
    Ok(())
}

/// Refuses a folder whose `tune.json` holds another spec, naming each difference.
fn check_manifest(out: &Path, now: &Manifest) -> Result<(), LabError> {
    let path = out.join(MANIFEST);
    let Ok(text) = std::fs::read_to_string(&path) else {
        return Ok(());
    };
    let there: serde_json::Value =
        serde_json::from_str(&text).map_err(|source| LabError::JsonRead {
            path: path.clone(),
            source,
        })?;
    let now = serde_json::to_value(now).map_err(|e| LabError::Usage(e.to_string()))?;
    let differences = report::diff::differences(&there, &now, "tune.json", &|_| false);
    if differences.is_empty() {
        return Ok(());
    }
    Err(LabError::ManifestMismatch {
        dir: out.to_path_buf(),
        differences,
    })
}

/// The journaled evaluations by (generation, index).
fn read_journal(spec: &TuneSpec, path: &Path) -> Result<BTreeMap<(u32, u32), EvalRow>, LabError> {
    let Ok(bytes) = std::fs::read(path) else {
        return Ok(BTreeMap::new());
    };
    let keep = report::journal::complete_lines(&bytes);
    let mut rd = csv::Reader::from_reader(&bytes[..keep]);
    let mut rows = BTreeMap::new();
    for (n, rec) in rd.records().enumerate() {
        let bad = |message: String| LabError::Journal {
            path: path.to_path_buf(),
            line: n + 2,
            message,
        };
        let rec = rec.map_err(|e| bad(e.to_string()))?;
        let row = outputs::parse_row(spec, &rec).map_err(bad)?;
        rows.insert((row.generation, row.index), row);
    }
    Ok(rows)
}
