//! The paper's Fig. 5 / Table 1 experiment: many closed-loop trials over
//! groups of light and heavy boxes, run in parallel, journaled, resumable,
//! shardable, then summarized into result files.
//!
//! [`run`] plans every trial of an [`ExperimentConfig`] in a canonical
//! order (controller, sweep point, repetition, group, object), runs the
//! ones not yet done on a rayon pool, appends each finished trial to
//! `trials.journal.csv` at once, and finally writes `trials.csv`,
//! `summary.csv`, `table1.md`, `fig5.png`, `fig5.svg` and `manifest.json`
//! (atomically) and removes the journal. Every trial is a pure function of
//! the configuration, so the outputs depend neither on the thread count nor
//! on interruptions. [`merge`] joins the outputs of shards into those of one
//! unsharded run.
//!
//! Not here: one trial's physics and success test ([`crate::trial`]), the
//! progress bar and flags (the `snsgrasp` binary).

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::{resume, LabError};
use grasper::SceneParams;
use report::files::write_json_atomic;
pub use report::BuildInfo;

mod config;
mod lock;
mod outputs;
mod plan;
mod records;

pub use config::{
    configure_trial, heavy_fraction, params_settings, parse_controllers, parse_single, parse_sweep,
    set_param, ExperimentConfig, ExperimentOptions, NetworkFile, Shard, Sweep, GROUPS, MAX_THREADS,
};
pub use lock::{FolderLock, LOCK};
pub use outputs::{
    fig5, fig6, force_norms, label, mean_sem, summarize, sweep_figure, table1, ForceUnits,
    SummaryRow,
};
pub use plan::{heavy_count, masses, plan, trial_spec, PlannedTrial};
pub use records::{header, Outcome};

/// The journal of finished trials while a run is in progress.
pub const JOURNAL: &str = "trials.journal.csv";
/// The manifest: configuration, program version, shard.
pub const MANIFEST: &str = "manifest.json";

/// `manifest.json`: what produced the outputs of a folder.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub program: String,
    /// `CARGO_PKG_VERSION` of the program that ran the trials.
    pub version: String,
    /// The build that ran the trials.
    pub build: BuildInfo,
    /// The full configuration, including the shard (`null` for all trials).
    pub config: ExperimentConfig,
    /// Trials in this folder's outputs (the shard's share).
    pub trials: usize,
    /// Trials of the whole experiment.
    pub trials_total: usize,
    /// The largest max_force_n of the outputs (N): force_norm = max_force_n
    /// / this. `null` until the outputs are written.
    #[serde(default)]
    pub force_normaliser_n: Option<f64>,
    /// Units of Fig. 5's force panel (`n` or `norm`); `null` until written.
    #[serde(default)]
    pub force_units: Option<ForceUnits>,
}

/// Manifest keys that describe the outputs, not the experiment: ignored
/// when a folder's manifest is compared with a configuration.
const OUTPUT_KEYS: [&str; 2] = ["force_normaliser_n", "force_units"];

impl Manifest {
    /// The manifest of `cfg` as run by this program.
    pub fn of(cfg: &ExperimentConfig) -> Manifest {
        let total = cfg.total_trials();
        let trials = match cfg.shard {
            Some(s) => (0..total).filter(|&i| s.holds(i)).count(),
            None => total,
        };
        Manifest {
            program: "snsgrasp".into(),
            version: env!("CARGO_PKG_VERSION").into(),
            build: BuildInfo::current(&pnp::defaults()),
            config: cfg.clone(),
            trials,
            trials_total: total,
            force_normaliser_n: None,
            force_units: None,
        }
    }

    /// This manifest with what the outputs of `done` used.
    fn with_outputs(mut self, done: &[(PlannedTrial, Outcome)], units: ForceUnits) -> Manifest {
        self.force_normaliser_n = Some(outputs::force_normaliser(done));
        self.force_units = Some(units);
        self
    }
}

/// How to run (does not change the results).
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Worker threads; `None` or 0 uses all cores.
    pub threads: Option<usize>,
    /// Stop after this many newly finished trials, without writing the final
    /// outputs (simulates an interruption; for tests).
    pub stop_after: Option<usize>,
    /// Units of Fig. 5's force panel.
    pub force_units: ForceUnits,
    /// Fail every write after this many journal rows as a full disk would
    /// (`StorageFull`), including the final outputs (for tests).
    pub full_disk_after: Option<usize>,
    /// Stop once this is set (say by Ctrl-C): the trials finished by then
    /// are journaled, the final outputs are not written, and the report
    /// says `finished: false`; the same call resumes.
    pub stop: Option<std::sync::Arc<AtomicBool>>,
}

/// A snapshot of a run's progress, reported after every trial.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Progress {
    /// Trials done, including those resumed from an earlier run.
    pub done: usize,
    /// Trials of this run (the shard's share).
    pub total: usize,
    /// Of `done`, how many were successes.
    pub successes: usize,
    /// Of `done`, how many were resumed.
    pub resumed: usize,
}

/// Success per controller line (controller and sweep point).
#[derive(Debug, Clone, PartialEq)]
pub struct LineResult {
    pub label: String,
    pub trials: usize,
    pub successes: usize,
    /// Trials whose physics diverged (counted as failures).
    pub diverged: usize,
}

/// What [`run`] or [`merge`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct ExperimentReport {
    /// Trials in the outputs (or planned, if stopped early).
    pub trials: usize,
    /// Trials run now.
    pub ran: usize,
    /// Trials taken from an earlier, interrupted run.
    pub resumed: usize,
    /// False if stopped by [`RunOptions::stop_after`] or [`RunOptions::stop`]:
    /// no final outputs (the journal keeps the finished trials).
    pub finished: bool,
    pub lines: Vec<LineResult>,
    /// Wall time of this call (s).
    pub wall_s: f64,
}

/// Compiles every controller network of the protocol (each controller at
/// each sweep point) before anything is written, so a parameter that makes
/// a network impossible (say a modulation delay of 1e9 s) leaves no files.
fn check_networks(cfg: &ExperimentConfig) -> Result<(), LabError> {
    let dt = grasper::SceneParams::default().dt_s;
    for values in cfg.sweep_points() {
        let params = cfg.params_at(&values)?;
        cfg.scene_at(&values)?;
        for &variant in &cfg.controllers {
            match cfg.networks.iter().find(|n| n.variant == variant) {
                Some(n) => n.check(dt)?,
                None => sns::compile(&pnp::build(variant, &params), dt)
                    .map(|_| ())
                    .map_err(|e| LabError::Pnp(pnp::PnpError::Network(e)))?,
            }
        }
    }
    Ok(())
}

/// Runs (or resumes) the experiment `cfg` into `out`; see the module docs.
///
/// Refuses an `out` whose manifest differs from `cfg`'s, naming the first
/// differing field. `progress` is called on the calling thread.
pub fn run(
    cfg: &ExperimentConfig,
    out: &Path,
    opts: &RunOptions,
    progress: &dyn Fn(Progress),
) -> Result<ExperimentReport, LabError> {
    let start = Instant::now();
    cfg.validate()?;
    check_networks(cfg)?;
    create_dir(out)?;
    let _lock = FolderLock::acquire(out)?;
    let manifest = Manifest::of(cfg);
    check_manifest(out, &manifest)?;
    write_json_atomic(&out.join(MANIFEST), &manifest)?;

    let full = plan(cfg);
    let points = cfg.sweep_points();
    let mut share = Share::new(cfg, &full);
    share.resume(cfg, &points, out)?;
    let mut tally = share.tally();
    progress(tally.progress());
    let todo = share.todo();
    if !todo.is_empty() {
        let batch = Batch {
            cfg,
            points: &points,
            mine: &share.mine,
            opts,
            progress,
        };
        batch.run(&todo, out, &mut tally, &mut share.outcomes)?;
    }
    share.copy_representatives();
    let done = share.done();
    let finished = done.len() == share.mine.len();
    if finished {
        finish(cfg, out, opts, &manifest, &done)?;
    }
    Ok(ExperimentReport {
        trials: share.mine.len(),
        ran: tally.ran,
        resumed: tally.resumed,
        finished,
        lines: lines(cfg, &done),
        wall_s: start.elapsed().as_secs_f64(),
    })
}

/// Creates the output folder `out` (and its parents).
fn create_dir(out: &Path) -> Result<(), LabError> {
    std::fs::create_dir_all(out).map_err(|source| LabError::Io {
        path: out.to_path_buf(),
        source,
    })
}

/// The trials of a run (the shard's share) and what is known of them.
struct Share {
    mine: Vec<PlannedTrial>,
    /// Position in `mine` by canonical index.
    slot: HashMap<usize, usize>,
    /// The canonical index of the trial each one repeats (itself, unless a
    /// swept parameter does not act on its controller).
    source: Vec<usize>,
    /// Whether each is run: a representative, or a copy whose source is in
    /// another shard.
    runs: Vec<bool>,
    outcomes: Vec<Option<Outcome>>,
}

impl Share {
    /// The share of `cfg`'s shard in the plan `full`, with no outcomes yet.
    fn new(cfg: &ExperimentConfig, full: &[PlannedTrial]) -> Share {
        let mine: Vec<PlannedTrial> = full
            .iter()
            .filter(|t| cfg.shard.is_none_or(|s| s.holds(t.index)))
            .cloned()
            .collect();
        let slot: HashMap<usize, usize> =
            mine.iter().enumerate().map(|(i, t)| (t.index, i)).collect();
        // By (controller, point, repetition, group, object).
        let key = |t: &PlannedTrial, p: usize| (t.controller, p, t.repetition, t.group, t.object);
        let by_key: HashMap<_, usize> = full.iter().map(|t| (key(t, t.point), t.index)).collect();
        let source: Vec<usize> = mine
            .iter()
            .map(|t| by_key[&key(t, cfg.representative(t.controller, t.point))])
            .collect();
        let runs: Vec<bool> = mine
            .iter()
            .zip(&source)
            .map(|(t, &s)| s == t.index || !slot.contains_key(&s))
            .collect();
        let outcomes = vec![None; mine.len()];
        Share {
            mine,
            slot,
            source,
            runs,
            outcomes,
        }
    }

    /// Takes the outcomes already in `out`'s `trials.csv` and journal.
    fn resume(
        &mut self,
        cfg: &ExperimentConfig,
        points: &[Vec<f64>],
        out: &Path,
    ) -> Result<(), LabError> {
        let index = records::Index::new(cfg, points, &self.mine);
        for (file, norm) in [("trials.csv", true), (JOURNAL, false)] {
            let path = out.join(file);
            if path.exists() {
                for (t, o) in index.read(&path, norm)? {
                    self.outcomes[self.slot[&t.index]].get_or_insert(o);
                }
            }
        }
        Ok(())
    }

    /// The counts before any trial runs.
    fn tally(&self) -> Tally {
        let run = |i: &usize| self.runs[*i];
        let resumed = (0..self.mine.len())
            .filter(|&i| run(&i) && self.outcomes[i].is_some())
            .count();
        let successes = (0..self.mine.len())
            .filter(|&i| run(&i) && self.outcomes[i].as_ref().is_some_and(|o| o.success))
            .count();
        Tally {
            total: self.runs.iter().filter(|&&r| r).count(),
            resumed,
            successes,
            ran: 0,
        }
    }

    /// Positions of the trials still to run.
    fn todo(&self) -> Vec<usize> {
        (0..self.mine.len())
            .filter(|&i| self.runs[i] && self.outcomes[i].is_none())
            .collect()
    }

    /// Copies take their representative's outcome.
    fn copy_representatives(&mut self) {
        for i in 0..self.mine.len() {
            if self.outcomes[i].is_none() && !self.runs[i] {
                self.outcomes[i] = self.outcomes[self.slot[&self.source[i]]].clone();
            }
        }
    }

    /// The trials with an outcome, in plan order.
    fn done(&self) -> Vec<(PlannedTrial, Outcome)> {
        self.mine
            .iter()
            .zip(&self.outcomes)
            .filter_map(|(t, o)| o.clone().map(|o| (t.clone(), o)))
            .collect()
    }
}

/// The counts [`Progress`] reports.
struct Tally {
    /// Trials to run, including those resumed.
    total: usize,
    resumed: usize,
    successes: usize,
    /// Trials run by this call.
    ran: usize,
}

impl Tally {
    fn progress(&self) -> Progress {
        Progress {
            done: self.resumed + self.ran,
            total: self.total,
            successes: self.successes,
            resumed: self.resumed,
        }
    }
}

/// What the trials of one run share.
struct Batch<'a> {
    cfg: &'a ExperimentConfig,
    points: &'a [Vec<f64>],
    mine: &'a [PlannedTrial],
    opts: &'a RunOptions,
    progress: &'a dyn Fn(Progress),
}

impl Batch<'_> {
    /// Runs the trials at positions `todo` of `mine` on a rayon pool and
    /// journals each as it ends, into `outcomes`; stops at the first failure
    /// or after [`RunOptions::stop_after`] trials.
    fn run(
        &self,
        todo: &[usize],
        out: &Path,
        tally: &mut Tally,
        outcomes: &mut [Option<Outcome>],
    ) -> Result<(), LabError> {
        let journal_path = out.join(JOURNAL);
        let mut journal = records::Journal::open(&journal_path, &header(self.cfg, false))?;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(self.opts.threads.unwrap_or(0))
            .build()
            .map_err(|e| LabError::ThreadPool(e.to_string()))?;
        let cancel = AtomicBool::new(false);
        let (tx, rx) = std::sync::mpsc::channel::<(usize, Result<Outcome, LabError>)>();
        let mut result = Ok(());
        std::thread::scope(|s| {
            let (cfg, points, mine, pool, cancel) =
                (self.cfg, self.points, self.mine, &pool, &cancel);
            s.spawn(move || {
                pool.install(|| {
                    todo.par_iter().for_each_with(tx, |tx, &i| {
                        if cancel.load(Ordering::Relaxed) {
                            return;
                        }
                        let r = trial_spec(cfg, points, &mine[i])
                            .and_then(|spec| crate::trial::run(&spec, false))
                            .map(|(s, _)| Outcome::of(&s));
                        // The receiver is gone only after a stop or failure.
                        let _ = tx.send((i, r));
                    })
                })
            });
            result = self.record(rx, &mut journal, &journal_path, tally, outcomes);
            cancel.store(true, Ordering::Relaxed);
        });
        result.map_err(|e| interrupted(e, &journal_path, tally.resumed + tally.ran))
    }

    /// Whether [`RunOptions::stop`] is set.
    fn stopped(&self) -> bool {
        self.opts
            .stop
            .as_ref()
            .is_some_and(|s| s.load(Ordering::SeqCst))
    }

    /// Journals the trials `rx` delivers as they end, until it runs dry, a
    /// trial or a journal write fails, or the run is to stop.
    fn record(
        &self,
        rx: std::sync::mpsc::Receiver<(usize, Result<Outcome, LabError>)>,
        journal: &mut records::Journal,
        journal_path: &Path,
        tally: &mut Tally,
        outcomes: &mut [Option<Outcome>],
    ) -> Result<(), LabError> {
        for (i, r) in rx {
            let o = r?;
            let row = records::cells(self.cfg, self.points, &self.mine[i], &o, None);
            if self.opts.full_disk_after.is_some_and(|k| tally.ran >= k) {
                return Err(full_disk(journal_path));
            }
            journal.append(&row)?;
            tally.ran += 1;
            tally.successes += usize::from(o.success);
            outcomes[i] = Some(o);
            (self.progress)(tally.progress());
            if self.opts.stop_after.is_some_and(|k| tally.ran >= k) || self.stopped() {
                break;
            }
        }
        Ok(())
    }
}

/// Writes the final outputs of a finished run and the manifest that records
/// them, then removes the journal (only once the outputs are written: a
/// failed write keeps it).
fn finish(
    cfg: &ExperimentConfig,
    out: &Path,
    opts: &RunOptions,
    manifest: &Manifest,
    done: &[(PlannedTrial, Outcome)],
) -> Result<(), LabError> {
    let written = if opts.full_disk_after.is_some() {
        Err(full_disk(&out.join("trials.csv")))
    } else {
        outputs::write_outputs(cfg, done, out, opts.force_units).and_then(|()| {
            Ok(write_json_atomic(
                &out.join(MANIFEST),
                &manifest.clone().with_outputs(done, opts.force_units),
            )?)
        })
    };
    written.map_err(|e| interrupted(e, &out.join(JOURNAL), done.len()))?;
    resume::remove_journal(&out.join(JOURNAL))
}

/// The error a full disk gives (see [`RunOptions::full_disk_after`]).
fn full_disk(path: &Path) -> LabError {
    LabError::Io {
        path: path.to_path_buf(),
        source: std::io::Error::new(
            std::io::ErrorKind::StorageFull,
            "no space left on device (injected)",
        ),
    }
}

/// A write error of a run: I/O errors say that the journal keeps the
/// finished trials for a resume; other errors pass unchanged.
fn interrupted(e: LabError, journal: &Path, done: usize) -> LabError {
    match e {
        LabError::Io { .. } | LabError::Report(_) => LabError::Interrupted {
            source: Box::new(e),
            journal: journal.to_path_buf(),
            done,
        },
        other => other,
    }
}

fn lines(cfg: &ExperimentConfig, done: &[(PlannedTrial, Outcome)]) -> Vec<LineResult> {
    let mut out = Vec::new();
    for (c, v, p, point) in cfg.shown_points() {
        let of = outputs::outcomes_at(done, c, p);
        out.push(LineResult {
            label: label(cfg, v, &point),
            trials: of.len(),
            successes: of.iter().filter(|o| o.success).count(),
            diverged: of
                .iter()
                .filter(|o| o.outcome == pnp::Outcome::Diverged)
                .count(),
        });
    }
    out
}

/// Joins the finished outputs of shard folders `dirs` into `out`, as one
/// unsharded run would have written them (the manifest records no shard).
///
/// Every folder must hold a manifest of the same configuration (apart from
/// the shard) and program version and a `trials.csv`; together they must
/// cover every trial exactly once.
pub fn merge(
    dirs: &[PathBuf],
    out: &Path,
    force_units: ForceUnits,
) -> Result<ExperimentReport, LabError> {
    let start = Instant::now();
    let first = dirs
        .first()
        .ok_or_else(|| LabError::Merge("no input folders given".into()))?;
    let (m0, v0) = read_manifest(first)?;
    let mut cfg = m0.config.clone();
    cfg.shard = None;
    cfg.validate()?;
    let full = plan(&cfg);
    let points = cfg.sweep_points();
    let owner = shard_outcomes(dirs, &v0, &cfg, &points, &full)?;
    let missing: Vec<usize> = (0..full.len()).filter(|&i| owner[i].is_none()).collect();
    if let Some(&i) = missing.first() {
        return Err(LabError::Merge(format!(
            "{} of {} trials are in none of the folders, the first: {}",
            missing.len(),
            full.len(),
            describe(&cfg, &points, &full[i])
        )));
    }
    create_dir(out)?;
    let _lock = FolderLock::acquire(out)?;
    let manifest = Manifest::of(&cfg);
    check_manifest(out, &manifest)?;
    let done: Vec<(PlannedTrial, Outcome)> = full
        .iter()
        .zip(&owner)
        .filter_map(|(t, o)| o.clone().map(|(_, o)| (t.clone(), o)))
        .collect();
    outputs::write_outputs(&cfg, &done, out, force_units)?;
    write_json_atomic(
        &out.join(MANIFEST),
        &manifest.with_outputs(&done, force_units),
    )?;
    Ok(ExperimentReport {
        trials: done.len(),
        ran: 0,
        resumed: done.len(),
        finished: true,
        lines: lines(&cfg, &done),
        wall_s: start.elapsed().as_secs_f64(),
    })
}

/// The manifest of folder `dir`, typed and as JSON.
fn read_manifest(dir: &Path) -> Result<(Manifest, serde_json::Value), LabError> {
    let path = dir.join(MANIFEST);
    let value = resume::read_json(&path)?;
    let m: Manifest =
        serde_json::from_value(value.clone()).map_err(|source| LabError::JsonRead {
            path: path.clone(),
            source,
        })?;
    Ok((m, value))
}

/// Every trial of the plan `full` with the folder of `dirs` (its position)
/// that holds it and its outcome, `None` for a trial in none of them.
/// Refuses a folder of another experiment than the first (`v0` is its
/// manifest), without a `trials.csv`, or holding a trial another holds.
fn shard_outcomes(
    dirs: &[PathBuf],
    v0: &serde_json::Value,
    cfg: &ExperimentConfig,
    points: &[Vec<f64>],
    full: &[PlannedTrial],
) -> Result<Vec<Option<(usize, Outcome)>>, LabError> {
    let index = records::Index::new(cfg, points, full);
    let mut owner: Vec<Option<(usize, Outcome)>> = vec![None; full.len()];
    for (d, dir) in dirs.iter().enumerate() {
        let (_, v) = read_manifest(dir)?;
        let differences = manifest_differences(&experiment(v0), &experiment(&v));
        if let Some((field, va, vb)) = differences.into_iter().next() {
            return Err(LabError::Merge(format!(
                "{} and {} are different experiments: {field} is {va} in the first and {vb} in the second",
                dirs[0].join(MANIFEST).display(),
                dir.join(MANIFEST).display()
            )));
        }
        let path = dir.join("trials.csv");
        if !path.exists() {
            return Err(LabError::Merge(format!(
                "{} is missing: is that shard finished?",
                path.display()
            )));
        }
        for (t, o) in index.read(&path, true)? {
            if let Some((other, _)) = &owner[t.index] {
                return Err(LabError::Merge(format!(
                    "trial {} is in both {} and {}",
                    describe(cfg, points, t),
                    dirs[*other].display(),
                    dir.display()
                )));
            }
            owner[t.index] = Some((d, o));
        }
    }
    Ok(owner)
}

/// What of a shard's manifest names the experiment: all but the shard, the
/// shard's trial count and the output keys.
fn experiment(manifest: &serde_json::Value) -> serde_json::Value {
    let mut x = manifest.clone();
    with_scene_defaults(&mut x);
    if let Some(c) = x.get_mut("config").and_then(|c| c.as_object_mut()) {
        c.remove("shard");
    }
    if let Some(o) = x.as_object_mut() {
        o.remove("trials");
        for k in OUTPUT_KEYS {
            o.remove(k);
        }
    }
    x
}

fn describe(cfg: &ExperimentConfig, points: &[Vec<f64>], t: &PlannedTrial) -> String {
    format!(
        "#{} ({}, repetition {}, heavy_fraction {}, object {})",
        t.index + 1,
        label(cfg, cfg.controllers[t.controller], &points[t.point]),
        t.repetition,
        heavy_fraction(t.group),
        t.object
    )
}

/// Fills the scene fields a manifest lacks with their defaults (a manifest
/// written before a scene parameter existed ran with its default), so that
/// such a folder still resumes and merges; a manifest whose scene does not
/// read as one is left as it is, to be reported as a difference.
fn with_scene_defaults(manifest: &mut serde_json::Value) {
    let Some(scene) = manifest.get_mut("config").and_then(|c| c.get_mut("scene")) else {
        return;
    };
    if let Ok(p) = serde_json::from_value::<SceneParams>(scene.clone()) {
        if let Ok(full) = serde_json::to_value(p) {
            *scene = full;
        }
    }
}

/// Refuses a folder whose existing manifest differs from `manifest` (its
/// scene filled with defaults, the output keys set aside), or that holds
/// trial files without a manifest.
fn check_manifest(out: &Path, manifest: &Manifest) -> Result<(), LabError> {
    let prepare = |there: &mut serde_json::Value, now: &mut serde_json::Value| {
        with_scene_defaults(there);
        for v in [there, now] {
            if let Some(o) = v.as_object_mut() {
                for k in OUTPUT_KEYS {
                    o.remove(k);
                }
            }
        }
    };
    let check = resume::ManifestCheck {
        manifest: MANIFEST,
        results: &["trials.csv", JOURNAL],
        prepare: &prepare,
        whole: &whole_values,
    };
    check.check(out, manifest)
}

/// Where two manifests differ ([`report::diff::differences`]); a sweep's
/// `values` read best whole.
fn manifest_differences(
    a: &serde_json::Value,
    b: &serde_json::Value,
) -> Vec<(String, String, String)> {
    report::diff::differences(a, b, "manifest", &whole_values)
}

/// The arrays of a manifest compared as one value: a sweep's `values`.
fn whole_values(path: &str) -> bool {
    path.ends_with("values")
}
