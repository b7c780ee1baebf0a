//! The hardware rows of the paper's Table 1 on a rig: conditions (values of
//! the modulation gain k) run in blocked-random order from a seed, the
//! pads re-zeroed before each trial, each trial scored from the object pose
//! on a virtual rig or by the operator on a real one. `trials.csv` is the
//! journal of finished trials (a row appended once the trial's folder is
//! written), so an interrupted run resumes with the next trial of the
//! order and a finished folder is refused; `experiment.json` holds the
//! plan a resume must match, `experiment.lock` keeps one process per
//! folder. At the end: `table_hw.md` (attempted, completed, aborted and
//! why, successes/n, percent with a 95 % Wilson interval, the paper's
//! values, Fisher's exact p; marked incomplete when trials are missing or
//! aborted), the Fig. 6-style per-attempt plot (`fig6_hw.png`/`.svg`) and
//! `manifest.json`, all written atomically.
//!
//! Not here: one trial ([`crate::runner`]), the operator's terminal (the binary).

use std::path::Path;
use std::sync::atomic::AtomicBool;

use crate::error::RigError;
use crate::link::Link;
use crate::runner::{run_trial_logged, write_trial, RigSummary, RigTrial, Session};

mod journal;
mod outputs;
mod spec;
mod stats;

pub use journal::{PLAN, TRIALS};
pub use outputs::{fig6, files, table, Completion, ConditionResult, ExperimentReport};
pub use spec::{
    parse_conditions, Condition, ExperimentSpec, RigTarget, TrialRow, EXPERIMENT_MAX_TIME_S,
    STUCK_EVENT, UNSTUCK_EVENT,
};
pub use stats::{fisher_exact, paper_percent, wilson};

/// Asked on a real rig before and after each trial.
pub trait Operator {
    /// Called before trial `n` (1-based) of condition `label`: place the object.
    fn prepare(&mut self, n: usize, label: &str) -> Result<(), RigError>;
    /// The trial's outcome as the operator saw it; `None` if unanswered.
    fn outcome(&mut self, n: usize, label: &str) -> Option<bool>;
}

/// The session an experiment runs on and, for `--rig virtual`, the
/// in-process virtual rig behind it (stopped by [`Connected::close`], or on
/// drop when a trial fails).
struct Connected {
    session: Session<Box<dyn Link>>,
    #[cfg(feature = "virtual")]
    virtual_rig: Option<crate::virtual_rig::VirtualHandle>,
}

impl Connected {
    /// Opens a session with the experiment's rig (starting it first if virtual).
    fn open(spec: &ExperimentSpec, out: &Path) -> Result<Connected, RigError> {
        match &spec.rig {
            RigTarget::Virtual => Connected::open_virtual(spec, out),
            RigTarget::At(a) => Ok(Connected {
                session: Session::open_clock(
                    a.open_scaled(spec.host.time_scale)?,
                    spec.host.time_scale,
                    spec.host.lockstep_tick_s(),
                )?,
                #[cfg(feature = "virtual")]
                virtual_rig: None,
            }),
        }
    }

    /// Starts a virtual rig of the experiment's scene, logging into `out/rig`.
    #[cfg(feature = "virtual")]
    fn open_virtual(spec: &ExperimentSpec, out: &Path) -> Result<Connected, RigError> {
        use crate::virtual_rig::{spawn_in_memory, VirtualParams};
        let scale = spec.host.time_scale;
        let (link, handle) = spawn_in_memory(
            VirtualParams {
                scene: spec.scene,
                scene_params: spec.scene.with_set(&spec.scene_set, spec.mass_g)?,
                mass_g: spec.mass_g,
                seed: spec.seed,
                time_scale: scale,
                lockstep: spec.host.lockstep,
            },
            Some(&out.join("rig")),
        )?;
        Ok(Connected {
            session: Session::open_clock(
                Box::new(link) as Box<dyn Link>,
                scale,
                spec.host.lockstep_tick_s(),
            )?,
            virtual_rig: Some(handle),
        })
    }

    #[cfg(not(feature = "virtual"))]
    fn open_virtual(_: &ExperimentSpec, _: &Path) -> Result<Connected, RigError> {
        Err(RigError::no_virtual_rig())
    }

    /// Stops the virtual rig, if any, and waits for it.
    fn close(self) -> Result<(), RigError> {
        #[cfg(feature = "virtual")]
        if let Some(h) = self.virtual_rig {
            h.stop()?;
        }
        Ok(())
    }
}

/// Runs the experiment into `out` (resuming the trials journaled there)
/// and writes its files. Refused: a folder another process holds, one with
/// another plan, one whose every trial is done. Ctrl-C (`stop`) ends the
/// run before the next trial or aborts the running one, which is not
/// journaled (a resume runs it again); the report says what was kept.
pub fn run(
    spec: &ExperimentSpec,
    out: &Path,
    operator: &mut dyn Operator,
    stop: &AtomicBool,
    progress: &mut dyn FnMut(&TrialRow),
) -> Result<ExperimentReport, RigError> {
    spec.validate()?;
    std::fs::create_dir_all(out).map_err(|e| RigError::File {
        path: out.to_path_buf(),
        message: e.to_string(),
    })?;
    let _lock = report::lock::FolderLock::acquire(out)?;
    journal::check_plan(spec, out)?;
    let order = spec.order();
    let mut rows = journal::read(spec, out)?;
    if rows.len() == order.len() {
        return Err(RigError::Finished {
            dir: out.to_path_buf(),
            trials: rows.len(),
        });
    }
    let resumed = rows.len();
    let mut trials_csv = journal::open(out)?;
    let mut rig = Connected::open(spec, out)?;
    let mut interrupted = false;
    for (i, &c) in order.iter().enumerate().skip(rows.len()) {
        if stop.load(std::sync::atomic::Ordering::SeqCst) {
            interrupted = true;
            break;
        }
        let (row, summary) = run_one(spec, i, c, &mut rig.session, out, operator, stop)?;
        if summary
            .aborted
            .as_deref()
            .is_some_and(|a| a.starts_with("interrupted"))
        {
            set_aside(out, &row.folder)?;
            interrupted = true;
            break;
        }
        trials_csv.append(&journal::cells(&row)?)?;
        progress(&row);
        rows.push((row, summary));
    }
    rig.close()?;
    let completion = Completion::of(&order, &rows, resumed, interrupted);
    outputs::write(spec, out, &order, &rows, completion)
}

/// Moves the folder of a trial cut short by Ctrl-C from `trials/` to
/// `interrupted/` (replacing an older one there), so that `trials/` holds
/// the journaled trials only; its logs stay for a look.
fn set_aside(out: &Path, folder: &str) -> Result<(), RigError> {
    let from = out.join(folder);
    let name = from
        .file_name()
        .map(|n| n.to_os_string())
        .unwrap_or_default();
    let to = out.join("interrupted").join(name);
    clear_unfinished(&to)?;
    let err = |e: std::io::Error| RigError::File {
        path: from.clone(),
        message: format!("cannot move it to {}: {e}", to.display()),
    };
    std::fs::create_dir_all(out.join("interrupted")).map_err(err)?;
    std::fs::rename(&from, &to).map_err(err)
}

/// Removes what an unfinished run left of trial folder `dir` (never a
/// journaled trial's: those come before the first trial run).
fn clear_unfinished(dir: &Path) -> Result<(), RigError> {
    match std::fs::remove_dir_all(dir) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(RigError::File {
            path: dir.to_path_buf(),
            message: e.to_string(),
        }),
        _ => Ok(()),
    }
}
/// Trial `i` of the run (condition index `c`): the operator places the
/// object on a real rig, the trial runs and its folder is written, and the
/// trial is scored from the object pose, or by the operator where the rig
/// cannot tell; an aborted trial is not scored.
fn run_one(
    spec: &ExperimentSpec,
    i: usize,
    c: usize,
    session: &mut Session<Box<dyn Link>>,
    out: &Path,
    operator: &mut dyn Operator,
    stop: &AtomicBool,
) -> Result<(TrialRow, RigSummary), RigError> {
    let cond = &spec.conditions[c];
    let n = i + 1;
    // A rig that resets its own scene: a virtual one, or the legacy emulators.
    let virtual_rig =
        spec.rig == RigTarget::Virtual || session.rig_name == crate::legacy::EMULATOR_NAME;
    if !virtual_rig {
        operator.prepare(n, &cond.label)?;
    }
    let mut params = spec.params.clone();
    params.k = cond.k;
    let trial = RigTrial {
        variant: cond.variant,
        params,
        host: spec.host.clone(),
        scene: spec.scene,
        scene_set: spec.scene_set.clone(),
        mass_g: spec.mass_g,
        seed: spec.seed.wrapping_mul(1000).wrapping_add(i as u64),
        // Every trial asks for a reset (the trial's seed and mass): a
        // virtual rig, in process or over a link, puts the object back at
        // its start as a run's replay (`rig calibrate`) assumes; a real
        // rig ignores it, the operator resets the object.
        reset: true,
    };
    let folder = format!(
        "trials/{n:03}_{}",
        cond.label.replace('=', "").replace(':', "_")
    );
    let dir = out.join(&folder);
    clear_unfinished(&dir)?;
    let log = run_trial_logged(session, &trial, stop, Some(&dir))?;
    write_trial(&dir, &trial, &log)?;
    let s = log.summary;
    let (success, scored_by) = match s.success {
        Some(v) if s.aborted.is_none() => (Some(v), "pose"),
        _ if s.aborted.is_some() => (None, "aborted"),
        _ => (operator.outcome(n, &cond.label), "operator"),
    };
    let stuck = format!("seed {} at ", trial.seed);
    // The last word of this trial's stuck / cleared events.
    let of_trial = |e: &str, name: &str| {
        e.strip_prefix(name)
            .and_then(|d| d.strip_prefix(": "))
            .is_some_and(|d| d.starts_with(&stuck))
    };
    let stuck_on_top = success == Some(false)
        && s.rig_events
            .iter()
            .rev()
            .find_map(|e| {
                if of_trial(e, UNSTUCK_EVENT) {
                    Some(false)
                } else if of_trial(e, STUCK_EVENT) {
                    Some(true)
                } else {
                    None
                }
            })
            .unwrap_or(false);
    let row = TrialRow {
        order: n,
        block: i / spec.conditions.len() + 1,
        condition: cond.label.clone(),
        k: cond.k,
        seed: trial.seed,
        success,
        scored_by: scored_by.into(),
        stuck_on_top: u8::from(stuck_on_top),
        attempts: s.attempts,
        ticks: s.ticks,
        rate_hz: s.rate_hz,
        deadline_misses: s.deadline_misses,
        frames_dropped: s.frames_dropped,
        frames_corrupt: s.frames_corrupt,
        time_to_success_s: s.time_to_success_s,
        aborted: s.aborted.clone(),
        folder,
    };
    Ok((row, s))
}
