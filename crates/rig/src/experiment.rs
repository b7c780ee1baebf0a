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

use pnp::Variant;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::RigError;
use crate::link::{Address, Link};
use crate::rig_scene::RigScene;
use crate::runner::{run_trial_logged, write_trial, HostParams, RigSummary, RigTrial, Session};

mod journal;
mod outputs;

pub use journal::{PLAN, TRIALS};
pub use outputs::{fig6, files, table, Completion};

/// Trial time limit of the experiment (s of rig time; `rig run` keeps
/// [`HostParams`]' 60 s). With the authors' stepping (the network advances
/// 1/240 s per 60 ms tick) one grasp attempt takes about 30 s, so 240 s
/// leaves room for the repeated attempts the modulation acts on.
pub const EXPERIMENT_MAX_TIME_S: f64 = 240.0;

/// One condition: a value of the modulation gain k.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Condition {
    /// As given, e.g. `k=29`.
    pub label: String,
    pub k: f64,
}

/// Parses `k=29,k=0`: at least one condition, each `k=VALUE` with VALUE >= 0, no repeats.
pub fn parse_conditions(s: &str) -> Result<Vec<Condition>, RigError> {
    let bad = |item: &str, rule: &str| RigError::param("--conditions", item, rule);
    let mut out: Vec<Condition> = Vec::new();
    for item in s.split(',') {
        let item = item.trim();
        let (name, value) = item
            .split_once('=')
            .ok_or_else(|| bad(item, "each condition is k=VALUE, e.g. k=29,k=0"))?;
        if name.trim() != "k" {
            return Err(bad(
                item,
                "only the modulation gain k can be varied (k=VALUE)",
            ));
        }
        let k: f64 = value
            .trim()
            .parse()
            .map_err(|_| bad(item, "the value of k is not a number"))?;
        if !(k.is_finite() && k >= 0.0) {
            return Err(bad(item, "k must be a finite number >= 0"));
        }
        if out.iter().any(|c| c.k.to_bits() == k.to_bits()) {
            return Err(bad(item, "a condition is given twice"));
        }
        out.push(Condition {
            label: format!("k={}", value.trim()),
            k,
        });
    }
    Ok(out)
}

/// Where the trials run.
#[derive(Debug, Clone, PartialEq)]
pub enum RigTarget {
    /// An in-process virtual rig (scored from the object pose).
    Virtual,
    /// A rig at an address (scored by the operator unless it reports the object pose).
    At(Address),
}

impl RigTarget {
    /// Parses `virtual`, `udp:HOST:PORT` or `serial:PATH[@BAUD]`;
    /// `virtual` only in a build with the `virtual` feature.
    pub fn parse(s: &str) -> Result<RigTarget, RigError> {
        if s == "virtual" {
            if cfg!(feature = "virtual") {
                Ok(RigTarget::Virtual)
            } else {
                Err(RigError::no_virtual_rig())
            }
        } else {
            Address::parse(s).map(RigTarget::At).map_err(|e| match e {
                RigError::Address { value, .. } => RigError::Address {
                    value,
                    rule: "expected virtual, udp:HOST:PORT or serial:PATH[@BAUD]".into(),
                },
                e => e,
            })
        }
    }
}

/// The whole experiment.
#[derive(Debug, Clone)]
pub struct ExperimentSpec {
    pub rig: RigTarget,
    pub conditions: Vec<Condition>,
    /// Trials per condition.
    pub trials: u32,
    pub mass_g: f64,
    pub seed: u64,
    pub scene: RigScene,
    pub host: HostParams,
    /// The controller's parameters except k (the paper's hardware row by default).
    pub params: pnp::ControllerParams,
}

impl ExperimentSpec {
    /// Refuses an experiment that cannot run, naming the item and value.
    pub fn validate(&self) -> Result<(), RigError> {
        if self.rig == RigTarget::Virtual && !cfg!(feature = "virtual") {
            return Err(RigError::no_virtual_rig());
        }
        if self.conditions.is_empty() {
            return Err(RigError::param(
                "--conditions",
                "",
                "give at least one condition",
            ));
        }
        if !(1..=1000).contains(&self.trials) {
            return Err(RigError::param(
                "--trials",
                self.trials,
                "must be in 1..=1000",
            ));
        }
        if !(self.mass_g.is_finite() && self.mass_g > 0.0) {
            return Err(RigError::param("--mass-g", self.mass_g, "must be > 0 g"));
        }
        self.host.validate()?;
        self.params.validate()?;
        self.scene.scene_params(self.mass_g)?;
        Ok(())
    }

    /// The blocked-random order: per block, every condition once, shuffled
    /// by a generator seeded with `seed`. Entries are condition indices.
    pub fn order(&self) -> Vec<usize> {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let mut order = Vec::new();
        for _ in 0..self.trials {
            let mut block: Vec<usize> = (0..self.conditions.len()).collect();
            for i in (1..block.len()).rev() {
                let j = (rng.next_u64() % (i as u64 + 1)) as usize;
                block.swap(i, j);
            }
            order.extend(block);
        }
        order
    }
}

/// Asked on a real rig before and after each trial.
pub trait Operator {
    /// Called before trial `n` (1-based) of condition `label`: place the object.
    fn prepare(&mut self, n: usize, label: &str) -> Result<(), RigError>;
    /// The trial's outcome as the operator saw it; `None` if unanswered.
    fn outcome(&mut self, n: usize, label: &str) -> Option<bool>;
}

/// One row of `trials.csv`, the journal of finished trials: a row is
/// appended as soon as its trial's folder is written, so `trials/` and
/// `trials.csv` never disagree.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialRow {
    /// Position in the run (1-based).
    pub order: usize,
    pub block: usize,
    pub condition: String,
    pub k: f64,
    pub seed: u64,
    /// `true`/`false`, empty where unknown.
    pub success: Option<bool>,
    /// Who scored it: `pose` (the rig's object pose) or `operator`.
    pub scored_by: String,
    pub attempts: u32,
    pub ticks: u64,
    pub rate_hz: f64,
    pub deadline_misses: u64,
    pub frames_dropped: u64,
    pub frames_corrupt: u64,
    pub time_to_success_s: Option<f64>,
    pub aborted: Option<String>,
    pub folder: String,
}

/// Per condition: the trials attempted, the scored ones and their successes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ConditionResult {
    pub condition: String,
    /// Trials run to their end (journaled), aborted ones included.
    pub attempted: u32,
    /// Aborted trials (not scored).
    pub aborted: u32,
    pub successes: u32,
    /// Scored trials.
    pub n: u32,
    /// `None` without a scored trial.
    pub percent: Option<f64>,
    /// 95 % Wilson interval (percent).
    pub wilson_lo: f64,
    pub wilson_hi: f64,
    /// The paper's Table 1 value for this k (percent of 10), where it has one.
    pub paper_percent: Option<f64>,
}

/// What [`run`] produced.
#[derive(Debug, Clone, Serialize)]
pub struct ExperimentReport {
    pub results: Vec<ConditionResult>,
    /// Fisher's exact two-sided p between the first two conditions, when
    /// both have scored trials and the experiment is complete.
    pub fisher_p: Option<f64>,
    /// Mean achieved loop rate over trials (Hz of rig time) and total deadline misses.
    pub mean_rate_hz: f64,
    pub deadline_misses: u64,
    pub ticks: u64,
    pub files: Vec<String>,
    pub completion: Completion,
}

impl ExperimentReport {
    /// Every planned trial ran and none aborted.
    pub fn complete(&self) -> bool {
        self.completion.complete()
    }
}
/// 95 % Wilson score interval of `s` successes in `n` (fractions).
pub fn wilson(s: u32, n: u32) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let (n, p, z) = (
        f64::from(n),
        f64::from(s) / f64::from(n),
        1.959_963_984_540_054,
    );
    let d = 1.0 + z * z / n;
    let c = (p + z * z / (2.0 * n)) / d;
    let h = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / d;
    ((c - h).max(0.0), (c + h).min(1.0))
}

fn ln_choose(n: u32, k: u32) -> f64 {
    let lf = |m: u32| (1..=m).map(|i| f64::from(i).ln()).sum::<f64>();
    lf(n) - lf(k) - lf(n - k)
}

/// Fisher's exact test, two-sided: successes `a` of `n1` against `b` of `n2`.
/// The p-value sums the probabilities (hypergeometric) of every table with
/// the same margins that is no more likely than the observed one.
pub fn fisher_exact(a: u32, n1: u32, b: u32, n2: u32) -> f64 {
    let s = a + b;
    let n = n1 + n2;
    let p = |x: u32| (ln_choose(n1, x) + ln_choose(n2, s - x) - ln_choose(n, s)).exp();
    let lo = s.saturating_sub(n2);
    let hi = s.min(n1);
    let observed = p(a);
    let total: f64 = (lo..=hi)
        .map(p)
        .filter(|&q| q <= observed * (1.0 + 1e-7))
        .sum();
    total.min(1.0)
}

/// The paper's hardware success rate for k (percent), where Table 1 has one.
pub fn paper_percent(k: f64) -> Option<f64> {
    if k == 29.0 {
        Some(60.0)
    } else if k == 0.0 {
        Some(0.0)
    } else {
        None
    }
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
                    a.open()?,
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
    let virtual_rig = spec.rig == RigTarget::Virtual;
    if !virtual_rig {
        operator.prepare(n, &cond.label)?;
    }
    let mut params = spec.params.clone();
    params.k = cond.k;
    let trial = RigTrial {
        variant: Variant::Modulated,
        params,
        host: spec.host.clone(),
        scene: spec.scene,
        mass_g: spec.mass_g,
        seed: spec.seed.wrapping_mul(1000).wrapping_add(i as u64),
        reset: virtual_rig,
    };
    let folder = format!("trials/{n:03}_{}", cond.label.replace('=', ""));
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
    let row = TrialRow {
        order: n,
        block: i / spec.conditions.len() + 1,
        condition: cond.label.clone(),
        k: cond.k,
        seed: trial.seed,
        success,
        scored_by: scored_by.into(),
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
