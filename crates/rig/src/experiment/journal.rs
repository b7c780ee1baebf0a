//! The rig experiment's folder between runs: the plan `experiment.json`
//! (written by the first run, matched by every resume) and `trials.csv`,
//! the journal of finished trials, read back against the plan.

use std::path::Path;

use report::journal::{complete_lines, Journal};
use serde::Serialize;

use super::spec::{Condition, ExperimentSpec, TrialRow};
use crate::error::RigError;
use crate::runner::{HostParams, RigSummary};

/// The plan of the folder's experiment.
pub const PLAN: &str = "experiment.json";
/// The journal of finished trials.
pub const TRIALS: &str = "trials.csv";

/// What a resume must repeat: everything that decides the trials. The
/// time scale does not in lockstep (the trials are the same at any speed),
/// so it is left out there.
#[derive(Serialize)]
struct Plan<'a> {
    rig: String,
    conditions: &'a [Condition],
    trials_per_condition: u32,
    mass_g: f64,
    seed: u64,
    scene: crate::rig_scene::RigScene,
    #[serde(skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    scene_set: &'a std::collections::BTreeMap<String, f64>,
    host: HostParams,
    params: &'a pnp::ControllerParams,
}

fn plan_json(spec: &ExperimentSpec) -> Result<serde_json::Value, RigError> {
    let host = spec.host.clone();
    let plan = Plan {
        rig: spec.rig.label(),
        conditions: &spec.conditions,
        trials_per_condition: spec.trials,
        mass_g: spec.mass_g,
        seed: spec.seed,
        scene: spec.scene,
        scene_set: &spec.scene_set,
        host,
        params: &spec.params,
    };
    let mut v = serde_json::to_value(&plan).map_err(|e| RigError::File {
        path: PLAN.into(),
        message: e.to_string(),
    })?;
    if spec.host.lockstep {
        if let Some(h) = v.get_mut("host").and_then(|h| h.as_object_mut()) {
            h.remove("time_scale");
        }
    }
    Ok(v)
}

/// Writes the plan into a new folder; in a folder with one, refuses another
/// plan naming the fields that differ, old and new.
pub fn check_plan(spec: &ExperimentSpec, out: &Path) -> Result<(), RigError> {
    let path = out.join(PLAN);
    let new = plan_json(spec)?;
    let err = |message: String| RigError::File {
        path: path.clone(),
        message,
    };
    match std::fs::read_to_string(&path) {
        Ok(text) => {
            // What was written against what would be written now: a
            // scene value read back one ulp off is not a difference.
            let now = serde_json::to_string_pretty(&new).map_err(|e| err(e.to_string()))?;
            let diff: Vec<String> = report::diff::text_differences(&text, &now, "plan", &|_| true)
                .map_err(|e| err(e.to_string()))?
                .into_iter()
                .map(|(field, there, now)| format!("{field} is {there} there but {now} now"))
                .collect();
            if diff.is_empty() {
                Ok(())
            } else {
                Err(RigError::OtherPlan {
                    dir: out.to_path_buf(),
                    differences: diff.join("; "),
                })
            }
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            if out.join(TRIALS).exists() {
                return Err(err(format!(
                    "missing beside {TRIALS}: this folder was not written by `rig experiment` \
                     (or its plan was removed); use another --out"
                )));
            }
            Ok(report::files::write_json_atomic(&path, &new)?)
        }
        Err(e) => Err(err(e.to_string())),
    }
}

/// The column names of `trials.csv`, as serde writes them.
fn header() -> Result<Vec<String>, RigError> {
    let row = TrialRow {
        order: 0,
        block: 0,
        condition: String::new(),
        k: 0.0,
        seed: 0,
        success: None,
        scored_by: String::new(),
        stuck_on_top: 0,
        attempts: 0,
        ticks: 0,
        rate_hz: 0.0,
        deadline_misses: 0,
        frames_dropped: 0,
        frames_corrupt: 0,
        time_to_success_s: None,
        aborted: None,
        folder: String::new(),
    };
    first_record(&row, true)
}

/// The first line serde writes for `row`: the header with `header`, else its cells.
fn first_record(row: &TrialRow, header: bool) -> Result<Vec<String>, RigError> {
    let mut w = csv::WriterBuilder::new()
        .has_headers(header)
        .from_writer(Vec::new());
    w.serialize(row).map_err(|e| csv_error(e.to_string()))?;
    let bytes = w.into_inner().map_err(|e| csv_error(e.to_string()))?;
    let mut r = csv::ReaderBuilder::new()
        .has_headers(false)
        .from_reader(&bytes[..]);
    let rec = r
        .records()
        .next()
        .ok_or_else(|| csv_error("nothing serialized".into()))?
        .map_err(|e| csv_error(e.to_string()))?;
    Ok(rec.iter().map(String::from).collect())
}

fn csv_error(message: String) -> RigError {
    RigError::File {
        path: TRIALS.into(),
        message,
    }
}

/// A row's cells, as serde writes them.
pub fn cells(row: &TrialRow) -> Result<Vec<String>, RigError> {
    first_record(row, false)
}

/// Opens `trials.csv` for appending (the header when new).
pub fn open(out: &Path) -> Result<Journal, RigError> {
    Ok(Journal::open(&out.join(TRIALS), &header()?)?)
}

/// The finished trials journaled in `out/trials.csv` with their summaries
/// (from their folders): each row must be the plan's trial of its position
/// (order, condition, seed, folder). A last line without its newline (a
/// write cut short by a kill) is ignored. None without the file.
pub fn read(spec: &ExperimentSpec, out: &Path) -> Result<Vec<(TrialRow, RigSummary)>, RigError> {
    let path = out.join(TRIALS);
    let bytes = match std::fs::read(&path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => {
            return Err(RigError::File {
                path,
                message: e.to_string(),
            })
        }
    };
    let bad = |line: usize, message: String| RigError::Journal {
        path: path.clone(),
        line,
        message,
    };
    let mut r = csv::Reader::from_reader(&bytes[..complete_lines(&bytes)]);
    let head: Vec<String> = r
        .headers()
        .map_err(|e| bad(1, e.to_string()))?
        .iter()
        .map(String::from)
        .collect();
    if !head.is_empty() && head != header()? {
        return Err(bad(
            1,
            format!(
                "header is {:?}, expected {:?}",
                head.join(","),
                header()?.join(",")
            ),
        ));
    }
    let order = spec.order();
    let mut rows = Vec::new();
    for (i, rec) in r.deserialize::<TrialRow>().enumerate() {
        let line = i + 2;
        let row = rec.map_err(|e| bad(line, e.to_string()))?;
        let planned = order
            .get(i)
            .map(|&c| &spec.conditions[c])
            .ok_or_else(|| bad(line, "more trials than the plan has".into()))?;
        let seed = spec.seed.wrapping_mul(1000).wrapping_add(i as u64);
        if row.order != i + 1 || row.condition != planned.label || row.seed != seed {
            return Err(bad(
                line,
                format!(
                    "trial {} ({}, seed {}) is not the plan's trial {} ({}, seed {seed})",
                    row.order,
                    row.condition,
                    row.seed,
                    i + 1,
                    planned.label
                ),
            ));
        }
        let summary_path = out.join(&row.folder).join("summary.json");
        let text = std::fs::read_to_string(&summary_path).map_err(|e| RigError::File {
            path: summary_path.clone(),
            message: format!("{e} (trial {} is journaled in {TRIALS})", row.order),
        })?;
        let summary: RigSummary = serde_json::from_str(&text).map_err(|e| RigError::File {
            path: summary_path.clone(),
            message: e.to_string(),
        })?;
        rows.push((row, summary));
    }
    Ok(rows)
}
