//! The rig experiment's results: `table_hw.md`, `fig6_hw.png`/`.svg` and
//! `manifest.json`, written atomically from the journaled trials, marked
//! incomplete when planned trials are missing or aborted.

use std::path::Path;

use report::plot::{Figure, Panel, Series, SeriesStyle};
use serde::Serialize;

use super::spec::{Condition, ExperimentSpec, TrialRow};
use super::stats::{fisher_exact, paper_percent, wilson};
use crate::error::RigError;
use crate::rig_scene::RigScene;
use crate::runner::{HostParams, RigSummary};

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
    /// Failed scored trials, and those of them stuck on the object's top
    /// during a re-attempt (the paper's Fig. 7 failure).
    pub failures: u32,
    pub stuck_on_top: u32,
}

/// What [`super::run`] produced.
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

/// How far the experiment got.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Completion {
    /// Trials in the plan.
    pub planned: usize,
    /// Trials journaled (run to their end, aborted ones included).
    pub done: usize,
    /// Of those, journaled by earlier runs (this run resumed after them).
    pub resumed: usize,
    /// This run was interrupted (Ctrl-C) before the plan's end.
    pub interrupted: bool,
    /// Aborted trials: order, condition, why.
    pub aborted: Vec<(usize, String, String)>,
}

impl Completion {
    /// From the plan's `order` and the journaled `rows`.
    pub fn of(
        order: &[usize],
        rows: &[(TrialRow, RigSummary)],
        resumed: usize,
        interrupted: bool,
    ) -> Completion {
        Completion {
            planned: order.len(),
            done: rows.len(),
            resumed,
            interrupted,
            aborted: rows
                .iter()
                .filter_map(|(r, _)| {
                    r.aborted
                        .as_ref()
                        .map(|a| (r.order, r.condition.clone(), a.clone()))
                })
                .collect(),
        }
    }

    /// Every planned trial ran and none aborted.
    pub fn complete(&self) -> bool {
        self.done == self.planned && self.aborted.is_empty()
    }
}

/// Per condition: the journaled trials, the aborted ones, and the
/// successes among the scored ones with the Wilson interval and the
/// paper's value.
fn condition_results(
    spec: &ExperimentSpec,
    rows: &[(TrialRow, RigSummary)],
) -> Vec<ConditionResult> {
    spec.conditions
        .iter()
        .map(|c| {
            let of: Vec<&TrialRow> = rows
                .iter()
                .map(|(r, _)| r)
                .filter(|r| r.condition == c.label)
                .collect();
            let scored: Vec<bool> = of.iter().filter_map(|r| r.success).collect();
            let succ = scored.iter().filter(|&&v| v).count() as u32;
            let n = scored.len() as u32;
            let (lo, hi) = wilson(succ, n);
            ConditionResult {
                condition: c.label.clone(),
                attempted: of.len() as u32,
                aborted: of.iter().filter(|r| r.aborted.is_some()).count() as u32,
                successes: succ,
                n,
                percent: (n > 0).then(|| 100.0 * f64::from(succ) / f64::from(n)),
                wilson_lo: 100.0 * lo,
                wilson_hi: 100.0 * hi,
                paper_percent: (c.variant == pnp::Variant::Modulated)
                    .then(|| paper_percent(c.k))
                    .flatten(),
                failures: n - succ,
                stuck_on_top: of.iter().filter(|r| r.stuck_on_top == 1).count() as u32,
            }
        })
        .collect()
}

/// The paper's hardware result for k (successes of 10), where Table 1 has one.
fn paper_cell(p: Option<f64>) -> String {
    p.map_or("-".to_string(), |p| {
        format!("{}/10 ({p:.0} %)", (p / 10.0).round())
    })
}

/// The scene's base name, with the values set over it (`--scene-config`,
/// `--scene-set`) in brackets, so a table says which scene it is of.
fn scene_label(spec: &ExperimentSpec) -> String {
    let name = spec.scene.name();
    if spec.scene_set.is_empty() {
        return name.to_string();
    }
    let set: Vec<String> = spec
        .scene_set
        .iter()
        .map(|(k, v)| format!("{k} = {v}"))
        .collect();
    format!("{name} [{}]", set.join(", "))
}

/// `table_hw.md`: per condition the trials attempted, completed (scored)
/// and aborted, the success rate beside the paper's, Fisher's p where the
/// experiment is complete enough to give one, and every aborted trial with
/// its reason. An incomplete experiment says so first.
pub fn table(
    results: &[ConditionResult],
    fisher_p: Option<f64>,
    spec: &ExperimentSpec,
    done: &Completion,
) -> String {
    let mut t = format!(
        "# Hardware rows of Table 1 ({} g object, {} trials per condition planned, scene {}, seed {})\n\n",
        spec.mass_g,
        spec.trials,
        scene_label(spec),
        spec.seed
    );
    if done.done < done.planned {
        t.push_str(&format!(
            "**INCOMPLETE: {} of {} planned trials done{}.** Not a result: run the same \
             command again to resume with the next trial.\n\n",
            done.done,
            done.planned,
            if done.interrupted {
                " (interrupted)"
            } else {
                ""
            }
        ));
    } else if !done.aborted.is_empty() {
        t.push_str(&format!(
            "**INCOMPLETE: {} of {} trials aborted** (not scored; listed below): the rates \
             are over the completed trials only.\n\n",
            done.aborted.len(),
            done.planned
        ));
    }
    t.push_str(
        "| condition | attempted | completed | aborted | successes/completed | success % (95 % Wilson) | stuck on top/failures | paper (hardware) |\n\
         |---|---|---|---|---|---|---|---|\n",
    );
    for r in results {
        let rate = r.percent.map_or("- (no completed trial)".to_string(), |p| {
            format!("{p:.0} % ({:.0}-{:.0} %)", r.wilson_lo, r.wilson_hi)
        });
        t.push_str(&format!(
            "| {} | {} | {} | {} | {}/{} | {rate} | {}/{} | {} |\n",
            r.condition,
            r.attempted,
            r.n,
            r.aborted,
            r.successes,
            r.n,
            r.stuck_on_top,
            r.failures,
            paper_cell(r.paper_percent)
        ));
    }
    match fisher_p {
        Some(p) => t.push_str(&format!(
            "\nFisher's exact test (two-sided), {} against {}: p = {:.4} (paper: 6/10 against 0/10, p = 0.0108).\n",
            results[0].condition, results[1].condition, p
        )),
        None if results.len() >= 2 => t.push_str(
            "\nFisher's exact test: not computed (the planned trials are not all done, \
             or a condition has no completed trial).\n",
        ),
        None => {}
    }
    t.push_str(
        "\nStuck on top: failed trials whose jaws pressed on the object's top without \
         gripping it during a re-attempt, and did not grip it again after \
         (docs/experiment.md, \"Stuck on top\"); the paper gives this as the main cause \
         of its k = 29 failures (Fig. 7).\n",
    );
    if !done.aborted.is_empty() {
        t.push_str("\nAborted trials:\n\n");
        for (order, cond, why) in &done.aborted {
            t.push_str(&format!("- trial {order} ({cond}): {why}\n"));
        }
    }
    t
}

/// One number of an attempt.
type AttemptValue = fn(&crate::runner::Attempt) -> f64;

/// Most attempts drawn in the figure.
const MAX_ATTEMPTS: usize = 8;

/// Per attempt k = 1, 2, ...: `(k, mean, SEM)` over the condition's
/// completed trials that have an attempt k, of `value`. A failed trial's
/// last attempt, cut off by the time limit, is left out (as in the
/// simulated Fig. 6).
fn per_attempt(summaries: &[&RigSummary], value: AttemptValue) -> (Vec<(f64, f64)>, Vec<f64>) {
    let (mut pts, mut errs) = (Vec::new(), Vec::new());
    for k in 0..MAX_ATTEMPTS {
        let at: Vec<f64> = summaries
            .iter()
            .filter(|s| s.success == Some(true) || k + 1 < s.per_attempt.len())
            .filter_map(|s| s.per_attempt.get(k).map(value))
            .collect();
        if at.is_empty() {
            break;
        }
        let n = at.len() as f64;
        let mean = at.iter().sum::<f64>() / n;
        let sem = if at.len() > 1 {
            (at.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt() / n.sqrt()
        } else {
            0.0
        };
        pts.push(((k + 1) as f64, mean));
        errs.push(sem);
    }
    (pts, errs)
}

/// The Fig. 6-style figure: per attempt, the mean (SEM bars) over each
/// condition's completed trials of the max jaw pressure and of the max
/// commanded closure, one colour per condition; aborted trials and the
/// cut-off last attempt of a failed trial are left out. Headroom above the
/// data keeps the legend off it.
pub fn fig6(spec: &ExperimentSpec, rows: &[(TrialRow, RigSummary)]) -> Figure {
    let what: [(&str, &str, AttemptValue); 2] = [
        (
            "A: max zeroed jaw pressure",
            "max pad pressure (psi)",
            |a| a.max_pressure_psi,
        ),
        ("B: max commanded closure", "max closure (mm)", |a| {
            a.max_closure_mm
        }),
    ];
    let mut panels = Vec::new();
    for (title, y_label, value) in what {
        let mut p = Panel::new(format!("{title} per attempt"), "attempt", y_label);
        p.x_integer = true;
        let mut most = 1usize;
        let mut top = f64::NEG_INFINITY;
        for c in &spec.conditions {
            let of: Vec<&RigSummary> = rows
                .iter()
                .filter(|(r, s)| r.condition == c.label && s.aborted.is_none())
                .map(|(_, s)| s)
                .collect();
            let (pts, errs) = per_attempt(&of, value);
            most = most.max(pts.len());
            for ((_, y), e) in pts.iter().zip(&errs) {
                top = top.max(y + e);
            }
            p.series.push(
                Series::new(
                    format!("{} (n = {})", c.label, of.len()),
                    pts,
                    SeriesStyle::LineMarkers,
                )
                .with_y_err(errs),
            );
        }
        p.x_range = Some((0.5, most as f64 + 0.5));
        if top.is_finite() && top > 0.0 {
            p.y_range = Some((0.0, 1.35 * top));
        }
        panels.push(p);
    }
    Figure {
        title: Some(format!(
            "Per grasp attempt on the rig (mean, SEM; cut-off attempts left out), {} g, {} scene",
            spec.mass_g,
            spec.scene.name()
        )),
        cols: 2,
        panels,
        ..Figure::default()
    }
}

#[derive(Serialize)]
struct Manifest<'a> {
    program: &'static str,
    version: &'static str,
    build: report::BuildInfo,
    rig: String,
    conditions: &'a [Condition],
    trials_per_condition: u32,
    mass_g: f64,
    seed: u64,
    scene: RigScene,
    /// Settable values changed from the base's.
    scene_set: &'a std::collections::BTreeMap<String, f64>,
    /// The full scene the host's grasp points (and a virtual rig) came from.
    scene_params: scene::SceneParams,
    host: &'a HostParams,
    params: &'a pnp::ControllerParams,
    order: Vec<String>,
    completion: &'a Completion,
    files: Vec<String>,
}

/// Writes `table_hw.md`, the figure and `manifest.json` into `out`
/// (`trials.csv` is the journal, already written) and reports.
pub fn write(
    spec: &ExperimentSpec,
    out: &Path,
    order: &[usize],
    rows: &[(TrialRow, RigSummary)],
    completion: Completion,
) -> Result<ExperimentReport, RigError> {
    let results = condition_results(spec, rows);
    let fisher_p = (results.len() >= 2
        && completion.done == completion.planned
        && results[0].n > 0
        && results[1].n > 0)
        .then(|| {
            fisher_exact(
                results[0].successes,
                results[0].n,
                results[1].successes,
                results[1].n,
            )
        });
    let files = vec![
        "trials.csv".to_string(),
        "table_hw.md".into(),
        "fig6_hw.png".into(),
        "fig6_hw.svg".into(),
        "manifest.json".into(),
    ];
    report::files::write_atomic(
        &out.join("table_hw.md"),
        table(&results, fisher_p, spec, &completion).as_bytes(),
    )?;
    fig6(spec, rows).render(&out.join("fig6_hw"))?;
    let manifest = Manifest {
        program: "snsgrasp",
        version: env!("CARGO_PKG_VERSION"),
        build: report::BuildInfo::current(&pnp::defaults()),
        rig: spec.rig.label(),
        conditions: &spec.conditions,
        trials_per_condition: spec.trials,
        mass_g: spec.mass_g,
        seed: spec.seed,
        scene: spec.scene,
        scene_set: &spec.scene_set,
        scene_params: spec.scene.with_set(&spec.scene_set, spec.mass_g)?,
        host: &spec.host,
        params: &spec.params,
        order: order
            .iter()
            .map(|&c| spec.conditions[c].label.clone())
            .collect(),
        completion: &completion,
        files: files.clone(),
    };
    report::files::write_json_atomic(&out.join("manifest.json"), &manifest)?;
    let n = rows.len().max(1) as f64;
    Ok(ExperimentReport {
        mean_rate_hz: rows.iter().map(|(_, s)| s.rate_hz).sum::<f64>() / n,
        deadline_misses: rows.iter().map(|(_, s)| s.deadline_misses).sum(),
        ticks: rows.iter().map(|(_, s)| s.ticks).sum(),
        results,
        fisher_p,
        files,
        completion,
    })
}

/// Paths of the experiment's files in `out`.
pub fn files(out: &Path, report: &ExperimentReport) -> Vec<std::path::PathBuf> {
    report.files.iter().map(|f| out.join(f)).collect()
}
