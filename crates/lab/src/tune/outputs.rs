//! The files of a finished tuning run: `evals.csv` (the journal's rows in
//! order), `params.toml` (the best parameters as a `--config` file),
//! `report.json` and `convergence.png/.svg`, all written atomically.

use std::path::Path;
use std::time::Instant;

use report::plot::{Figure, Panel, Series, SeriesStyle};
use serde::Serialize;

use super::eval::EvalResult;
use super::spec::TuneSpec;
use super::tuner::{EvalRow, Tuner};

/// Written last: its presence marks a finished folder.
pub const REPORT: &str = "report.json";
use crate::LabError;

/// The columns of `evals.csv` and of the journal.
pub(super) fn header(spec: &TuneSpec) -> Vec<String> {
    let mut h = vec!["generation".to_string(), "index".to_string()];
    h.extend(spec.fit.iter().map(|f| f.name.clone()));
    h.extend(
        [
            "objective",
            "success_rate",
            "mean_max_force_n",
            "mean_attempts",
            "trials",
            "failed_runs",
        ]
        .map(String::from),
    );
    h
}

/// One row's cells; floats in Rust's shortest exact form, so a journal
/// read back gives the same bits.
pub(super) fn cells(row: &EvalRow) -> Vec<String> {
    let r = &row.result;
    let mut c = vec![row.generation.to_string(), row.index.to_string()];
    c.extend(row.candidate.iter().map(|v| format!("{v:?}")));
    c.extend(
        [
            r.objective,
            r.success_rate,
            r.mean_max_force_n,
            r.mean_attempts,
        ]
        .map(|v| format!("{v:?}")),
    );
    c.push(r.trials.to_string());
    c.push(r.failed_runs.to_string());
    c
}

/// Parses a row written by [`cells`].
pub(super) fn parse_row(spec: &TuneSpec, rec: &csv::StringRecord) -> Result<EvalRow, String> {
    let n = spec.fit.len();
    if rec.len() != n + 8 {
        return Err(format!("{} cells, expected {}", rec.len(), n + 8));
    }
    let f = |i: usize| -> Result<f64, String> {
        rec[i]
            .parse::<f64>()
            .map_err(|_| format!("cell {} = {:?} is not a number", i + 1, &rec[i]))
    };
    let u = |i: usize| -> Result<u32, String> {
        rec[i]
            .parse::<u32>()
            .map_err(|_| format!("cell {} = {:?} is not a count", i + 1, &rec[i]))
    };
    Ok(EvalRow {
        generation: u(0)?,
        index: u(1)?,
        candidate: (0..n).map(|i| f(2 + i)).collect::<Result<_, _>>()?,
        result: EvalResult {
            objective: f(n + 2)?,
            success_rate: f(n + 3)?,
            mean_max_force_n: f(n + 4)?,
            mean_attempts: f(n + 5)?,
            trials: u(n + 6)?,
            failed_runs: u(n + 7)?,
        },
    })
}

/// The best evaluation in `report.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Best {
    pub generation: u32,
    pub index: u32,
    /// The fitted parameters' values.
    pub params: std::collections::BTreeMap<String, f64>,
    #[serde(flatten)]
    pub result: EvalResult,
}

/// `report.json`: what a run found and what it cost.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TuneReport {
    pub finished: bool,
    pub controller: String,
    pub path: super::TunePath,
    pub scene: String,
    pub objective: String,
    pub best: Option<Best>,
    pub budget: u32,
    pub popsize: u32,
    pub generations: u32,
    pub evaluations: usize,
    /// Trials of all evaluations.
    pub trials: usize,
    /// Evaluations run by this call and taken from the journal.
    pub ran: usize,
    pub resumed: usize,
    /// Wall time of this call (s).
    pub wall_s: f64,
    /// Trials run by this call per wall second.
    pub trials_per_s: f64,
}

impl TuneReport {
    /// The report of a finished search.
    pub(super) fn of(
        spec: &TuneSpec,
        tuner: &Tuner,
        ran: usize,
        resumed: usize,
        start: Instant,
    ) -> TuneReport {
        let wall_s = start.elapsed().as_secs_f64();
        let per = spec.trials_per_eval as usize;
        TuneReport {
            finished: tuner.finished(),
            controller: spec.controller.name().into(),
            path: spec.path,
            scene: spec.rig_scene.name().into(),
            objective: spec.objective.formula(),
            best: tuner.best().map(|b| Best {
                generation: b.generation,
                index: b.index,
                params: spec
                    .fit
                    .iter()
                    .zip(&b.candidate)
                    .map(|(f, &v)| (f.name.clone(), v))
                    .collect(),
                result: b.result,
            }),
            budget: spec.budget,
            popsize: spec.popsize,
            generations: spec.generations(),
            evaluations: tuner.rows().len(),
            trials: tuner.rows().len() * per,
            ran,
            resumed,
            wall_s,
            trials_per_s: (ran * per) as f64 / wall_s.max(1e-9),
        }
    }

    /// The report of a run stopped before its end (nothing written), with
    /// the evaluations done, run by this call and resumed from the journal.
    pub(super) fn unfinished(
        spec: &TuneSpec,
        tuner: &Tuner,
        (done, ran, resumed): (usize, usize, usize),
        start: Instant,
    ) -> TuneReport {
        let mut r = TuneReport::of(spec, tuner, ran, resumed, start);
        r.finished = false;
        r.evaluations = done;
        r.trials = done * spec.trials_per_eval as usize;
        r
    }
}

/// `params.toml`: a `[params]` table of the best parameters (every
/// controller parameter that differs from the defaults and acts on the
/// controller), readable by `--config` of `trial`, `experiment` and `rig run`.
pub fn params_toml(spec: &TuneSpec, candidate: &[f64]) -> Result<String, LabError> {
    let p = spec.params_of(candidate)?;
    let d = pnp::ControllerParams::default();
    let mut s = format!(
        "# Tuned by `snsgrasp tune` ({} controller, {} path, {} scene, objective {}).\n\
         # Use as `--config params.toml` with trial, experiment and rig run.\n[params]\n",
        spec.controller,
        match spec.path {
            super::TunePath::Sim => "sim",
            super::TunePath::Rig => "rig",
        },
        spec.rig_scene.name(),
        spec.objective.formula()
    );
    for &(name, _) in pnp::PARAM_NAMES {
        let (a, b) = (p.get(name), d.get(name));
        if a != b && crate::params::acts(name, spec.controller) {
            s.push_str(&format!("{name} = {:?}\n", a.unwrap_or(f64::NAN)));
        }
    }
    Ok(s)
}

/// The convergence figure: each evaluation's objective, each generation's
/// best and the best so far, against evaluations.
pub fn convergence_figure(spec: &TuneSpec, rows: &[EvalRow]) -> Figure {
    let each: Vec<(f64, f64)> = rows
        .iter()
        .enumerate()
        .map(|(i, r)| ((i + 1) as f64, r.result.objective))
        .collect();
    let mut best = f64::NEG_INFINITY;
    let so_far: Vec<(f64, f64)> = each
        .iter()
        .map(|&(x, y)| {
            best = best.max(y);
            (x, best)
        })
        .collect();
    let per_gen: Vec<(f64, f64)> = each
        .chunks(spec.popsize as usize)
        .map(|g| {
            let top = g.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
            (g[g.len() - 1].0, top)
        })
        .collect();
    let mut panel = Panel::new(
        format!("objective {}", spec.objective.formula()),
        "evaluations",
        "objective",
    );
    panel.series = vec![
        Series::new("each evaluation", each, SeriesStyle::Markers),
        Series::new("generation's best", per_gen, SeriesStyle::LineMarkers),
        Series::new("best so far", so_far, SeriesStyle::Line),
    ];
    panel.x_integer = true;
    let fitted: Vec<&str> = spec.fit.iter().map(|f| f.name.as_str()).collect();
    Figure {
        title: Some(format!(
            "tune {} ({} path, {} scene): fit {}",
            spec.controller,
            match spec.path {
                super::TunePath::Sim => "sim",
                super::TunePath::Rig => "rig",
            },
            spec.rig_scene.name(),
            fitted.join(", ")
        )),
        panels: vec![panel],
        ..Figure::default()
    }
}

/// Writes the final files (`report.json` last: it marks the folder finished).
pub(super) fn write(
    out: &Path,
    spec: &TuneSpec,
    tuner: &Tuner,
    report: &TuneReport,
) -> Result<(), LabError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let io = |e: csv::Error| LabError::CsvRead {
        path: out.join("evals.csv"),
        source: e,
    };
    w.write_record(header(spec)).map_err(io)?;
    for row in tuner.rows() {
        w.write_record(cells(row)).map_err(io)?;
    }
    let bytes = w.into_inner().map_err(|e| LabError::Usage(e.to_string()))?;
    report::files::write_atomic(&out.join("evals.csv"), &bytes)?;
    if let Some(b) = tuner.best() {
        report::files::write_atomic(
            &out.join("params.toml"),
            params_toml(spec, &b.candidate)?.as_bytes(),
        )?;
    }
    convergence_figure(spec, tuner.rows()).render(&out.join("convergence"))?;
    report::files::write_json_atomic(&out.join(REPORT), report)?;
    Ok(())
}
