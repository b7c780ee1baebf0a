//! Learning across trials (`snsgrasp learn`, `docs/learning.md`): N trials
//! one after another on an object sequence, the network's learned values
//! carried from each trial to the next.
//!
//! Between trials the scene is reset and the network is compiled afresh
//! from its description with the learned values written in
//! ([`pnp::with_learned`]): every neuron's voltage, modulation and
//! eligibility starts from its initial value again; only the learned
//! parameters carry over. A controller without plasticity learns nothing,
//! and runs the sequence as a fixed baseline.
//!
//! Each finished trial is appended to `curve.journal.csv` with the learned
//! values after it (printed so that they read back bit for bit), so an
//! interrupted run resumes from the last journaled trial and ends with
//! outputs byte-identical to an uninterrupted run's.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Instant;

use grasper::Env;
use pnp::{Controller, Task};

use crate::experiment::FolderLock;
use crate::{resume, LabError};
use report::files::write_json_atomic;
pub use report::BuildInfo;

mod config;
mod outputs;
pub mod sequence;

pub use config::{LearnConfig, LearnManifest, LearnOptions, CURVE, JOURNAL, LEARNED, MANIFEST};

pub use outputs::{curve_figure, CurveRow, CURVE_COLUMNS, MOVING_AVERAGE};
pub use sequence::{Block, Sequence, SequenceTrial, MAX_TRIALS};

/// How to run (does not change the results).
#[derive(Debug, Clone, Default)]
pub struct LearnRunOptions {
    /// Stop after this many newly finished trials without the final outputs
    /// (simulates an interruption; for tests).
    pub stop_after: Option<usize>,
    /// Stop once this is set (Ctrl-C): finished trials stay journaled.
    pub stop: Option<Arc<AtomicBool>>,
}

/// Progress after each trial.
#[derive(Debug, Clone, PartialEq)]
pub struct LearnProgress {
    /// Trials done, including resumed ones.
    pub done: usize,
    pub total: usize,
    /// Successes among the done trials.
    pub successes: usize,
    pub resumed: usize,
    /// The row of the trial just finished (`None` before the first).
    pub last: Option<CurveRow>,
}

/// What [`run`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct LearnReport {
    pub trials: usize,
    pub ran: usize,
    pub resumed: usize,
    /// False when stopped early: no final outputs, the journal keeps the trials.
    pub finished: bool,
    pub successes: usize,
    /// The learned parameters and their values after the last trial done.
    pub learned: Vec<(String, f64)>,
    pub wall_s: f64,
}

/// Runs (or resumes) `cfg` into `out`; see the module docs.
pub fn run(
    cfg: &LearnConfig,
    out: &Path,
    opts: &LearnRunOptions,
    progress: &dyn Fn(&LearnProgress),
) -> Result<LearnReport, LabError> {
    let start = Instant::now();
    cfg.validate()?;
    std::fs::create_dir_all(out).map_err(|source| LabError::Io {
        path: out.to_path_buf(),
        source,
    })?;
    let _lock = FolderLock::acquire(out)?;
    let manifest = LearnManifest::of(cfg);
    check_manifest(out, &manifest)?;
    write_json_atomic(&out.join(MANIFEST), &manifest)?;
    let plan = cfg.plan();
    let initial = cfg.initial_network();
    let mut rows = outputs::resume(out, &plan, manifest.learned.len())?;
    let resumed = rows.len();
    let mut chain = Chain::new(cfg, &initial, rows.last())?;
    let mut tally = LearnProgress {
        done: resumed,
        total: plan.len(),
        successes: rows.iter().filter(|r| r.success).count(),
        resumed,
        last: None,
    };
    progress(&tally);
    let ran = chain.run_rest(
        &plan,
        out,
        &manifest.learned,
        opts,
        &mut rows,
        &mut tally,
        progress,
    )?;
    let finished = rows.len() == plan.len();
    if finished {
        outputs::finish(cfg, out, &manifest, &rows, &chain.network)?;
    }
    Ok(LearnReport {
        trials: plan.len(),
        ran,
        resumed,
        finished,
        successes: tally.successes,
        learned: manifest
            .learned
            .iter()
            .cloned()
            .zip(chain.values.iter().copied())
            .collect(),
        wall_s: start.elapsed().as_secs_f64(),
    })
}

/// The carried state of a run: the initial network, the learned values so
/// far, and the network they make.
struct Chain<'a> {
    cfg: &'a LearnConfig,
    initial: &'a sns::NetworkSpec,
    values: Vec<f64>,
    network: sns::NetworkSpec,
}

impl<'a> Chain<'a> {
    /// The chain after the trial of `last` (the start without one).
    fn new(
        cfg: &'a LearnConfig,
        initial: &'a sns::NetworkSpec,
        last: Option<&CurveRow>,
    ) -> Result<Chain<'a>, LabError> {
        let network = match last {
            Some(r) => pnp::with_learned(initial, &r.learned)?,
            None => initial.clone(),
        };
        let values = match last {
            Some(r) => r.learned.clone(),
            None => start_values(cfg, initial)?,
        };
        Ok(Chain {
            cfg,
            initial,
            values,
            network,
        })
    }

    /// One trial on the current network; carries its learned values on.
    fn trial(&mut self, t: &SequenceTrial) -> Result<CurveRow, LabError> {
        let spec = self.cfg.trial_spec(t);
        let scene = spec.scene();
        let env = Env::new(scene.clone()).map_err(LabError::Grasper)?;
        let ctl = Controller::from_spec(
            self.cfg.controller,
            self.network.clone(),
            Task::of_scene(&scene),
            scene.dt_s,
        )?;
        let (summary, _, ctl) = crate::trial::run_controller(&spec, env, ctl, false);
        self.values = ctl.learned();
        self.network = pnp::with_learned(self.initial, &self.values)?;
        Ok(CurveRow::of(t, &summary, self.values.clone()))
    }

    /// Runs the trials after `rows`, journaling each; returns how many ran.
    #[allow(clippy::too_many_arguments)]
    fn run_rest(
        &mut self,
        plan: &[SequenceTrial],
        out: &Path,
        names: &[String],
        opts: &LearnRunOptions,
        rows: &mut Vec<CurveRow>,
        tally: &mut LearnProgress,
        progress: &dyn Fn(&LearnProgress),
    ) -> Result<usize, LabError> {
        let journal_path = out.join(JOURNAL);
        let mut journal = report::journal::Journal::open(&journal_path, &outputs::header(names))?;
        let mut ran = 0;
        for t in &plan[rows.len()..] {
            let row = self.trial(t)?;
            journal.append(&row.cells())?;
            ran += 1;
            tally.done += 1;
            tally.successes += usize::from(row.success);
            tally.last = Some(row.clone());
            rows.push(row);
            progress(tally);
            let stop = opts.stop.as_ref().is_some_and(|s| s.load(Ordering::SeqCst));
            if stop || opts.stop_after.is_some_and(|k| ran >= k) {
                break;
            }
        }
        Ok(ran)
    }
}

/// The learned values of the network before any trial.
fn start_values(cfg: &LearnConfig, initial: &sns::NetworkSpec) -> Result<Vec<f64>, LabError> {
    let scene = cfg.scene.clone();
    let ctl = Controller::from_spec(
        cfg.controller,
        initial.clone(),
        Task::of_scene(&scene),
        scene.dt_s,
    )?;
    Ok(ctl.learned())
}

/// Refuses a folder that holds another run (its manifest differs), or
/// trial files without a manifest.
fn check_manifest(out: &Path, manifest: &LearnManifest) -> Result<(), LabError> {
    let check = resume::ManifestCheck {
        manifest: MANIFEST,
        results: &[CURVE, JOURNAL],
        prepare: &|_, _| {},
        whole: &|_| false,
    };
    check.check(out, manifest)
}
