//! A calibration's files: `scene.toml` (the start scene with the fitted
//! values, loadable by `--scene-config`), `report.json` and `fit.png/.svg`
//! (logged and replayed traces of the worst and best fitted run).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use report::plot::{Figure, Panel, Series, SeriesStyle};
use serde::Serialize;

use super::interval::Intervals;
use super::params;
use super::problem::{Problem, SearchResult};
use super::replay::{self, ChannelSums, CHANNELS};
use crate::error::RigError;

/// One fitted parameter in `report.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FittedParam {
    pub name: String,
    pub start: f64,
    pub value: f64,
    pub ci95: [f64; 2],
    /// False when no run's residual changes with it (its interval is its range).
    pub identified: bool,
    /// The range the search stayed in.
    pub range: [f64; 2],
}

/// One run's objective before and after.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunFit {
    pub run: String,
    pub objective_before: f64,
    pub objective_after: f64,
}

/// `report.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Calibration {
    pub program: &'static str,
    pub version: &'static str,
    pub base: String,
    pub scene_config: Option<PathBuf>,
    pub seed: u64,
    pub parameters: Vec<FittedParam>,
    /// Root mean square of the normalised residual per channel (1 = one
    /// scale unit), at the start and at the fitted values.
    pub residual_before: BTreeMap<String, f64>,
    pub residual_after: BTreeMap<String, f64>,
    /// The scale of each channel's residual (its unit in brackets).
    pub residual_scales: BTreeMap<String, String>,
    pub objective_before: f64,
    pub objective_after: f64,
    pub runs: Vec<RunFit>,
    pub evaluations: usize,
    pub generations: usize,
    pub interval_method: String,
    pub seconds: f64,
}

/// Per-channel RMS over every run at `x` and the runs' objectives.
fn residual_table(p: &Problem, x: &[f64]) -> Result<(BTreeMap<String, f64>, Vec<f64>), RigError> {
    let mut total = [ChannelSums::default(); 4];
    let mut per_run = Vec::new();
    for i in 0..p.runs.len() {
        let s = replay::channel_sums(&p.run_residuals(i, x)?);
        let (h, n) = s.iter().fold((0.0, 0), |(h, n), c| (h + c.huber, n + c.n));
        per_run.push(if n > 0 { h / n as f64 } else { f64::NAN });
        for (t, c) in total.iter_mut().zip(&s) {
            t.squares += c.squares;
            t.n += c.n;
        }
    }
    let rms = CHANNELS
        .iter()
        .zip(&total)
        .filter(|(_, t)| t.n > 0)
        .map(|(ch, t)| (ch.name.to_string(), (t.squares / t.n as f64).sqrt()))
        .collect();
    Ok((rms, per_run))
}

impl Calibration {
    /// The report of a search and its intervals.
    pub fn of(
        p: &Problem,
        found: &SearchResult,
        ci: Intervals,
        seconds: f64,
    ) -> Result<Calibration, RigError> {
        let (before, run_before) = residual_table(p, &p.x0)?;
        let (after, run_after) = residual_table(p, &found.x)?;
        let parameters = p
            .fit
            .iter()
            .zip(&p.x0)
            .zip(&found.x)
            .zip(&ci.per_parameter)
            .map(|(((f, s), v), c)| FittedParam {
                name: f.name.to_string(),
                start: *s,
                value: *v,
                ci95: [c.lo, c.hi],
                identified: c.identified,
                range: [f.lower, f.upper],
            })
            .collect();
        Ok(Calibration {
            program: "snsgrasp",
            version: env!("CARGO_PKG_VERSION"),
            base: p.base().name().to_string(),
            scene_config: p.spec.scene_config.clone(),
            seed: p.spec.seed,
            parameters,
            residual_before: before,
            residual_after: after,
            residual_scales: CHANNELS
                .iter()
                .map(|c| (c.name.to_string(), format!("{} {}", c.scale, c.unit)))
                .collect(),
            objective_before: p.objective(&p.x0),
            objective_after: found.objective,
            runs: p
                .runs
                .iter()
                .zip(run_before.iter().zip(&run_after))
                .map(|(r, (b, a))| RunFit {
                    run: r.dir.display().to_string(),
                    objective_before: *b,
                    objective_after: *a,
                })
                .collect(),
            evaluations: found.evaluations,
            generations: found.generations,
            interval_method: ci.method,
            seconds,
        })
    }

    /// The fitted values by name.
    pub fn fitted(&self) -> Vec<(&str, f64)> {
        self.parameters
            .iter()
            .map(|f| (f.name.as_str(), f.value))
            .collect()
    }
}

/// The traces of one run: logged and replayed, a few channels.
fn run_panels(p: &Problem, i: usize, x: &[f64], what: &str) -> Result<Vec<Panel>, RigError> {
    let run = &p.runs[i];
    let sim = replay::simulate(&p.model(i, x)?, run)?;
    let cols: [(usize, &str, &str); 4] = [
        (2, "gantry z", "mm"),
        (3, "closure muscle", "psi"),
        (4, "pad 1", "psi"),
        (9, "object z", "mm"),
    ];
    let mut panels = Vec::new();
    for (c, label, unit) in cols {
        let mut logged = Vec::new();
        let mut replayed = Vec::new();
        for (r, s) in run.rows.iter().zip(&sim) {
            if r.fresh == 1 {
                logged.push((r.rig_time_s, replay::logged(r)[c]));
                replayed.push((r.rig_time_s, s[c]));
            }
        }
        if logged.iter().all(|(_, y)| !y.is_finite()) {
            continue;
        }
        let mut panel = Panel::new(
            format!("{what} run {}: {label}", run.name()),
            "rig time (s)",
            format!("{label} ({unit})"),
        );
        panel
            .series
            .push(Series::new("logged", logged, SeriesStyle::Line));
        panel.series.push(Series::new(
            "replayed, fitted",
            replayed,
            SeriesStyle::Dashed,
        ));
        panels.push(panel);
    }
    Ok(panels)
}

/// The figure: the worst and best fitted run (by their objective).
pub fn figure(p: &Problem, cal: &Calibration, x: &[f64]) -> Result<Figure, RigError> {
    let by = |a: &usize, b: &usize| {
        cal.runs[*a]
            .objective_after
            .total_cmp(&cal.runs[*b].objective_after)
    };
    let idx: Vec<usize> = (0..p.runs.len()).collect();
    let worst = idx.iter().copied().max_by(by).unwrap_or(0);
    let best = idx.iter().copied().min_by(by).unwrap_or(0);
    let mut panels = run_panels(p, worst, x, "worst")?;
    if best != worst {
        panels.extend(run_panels(p, best, x, "best")?);
    }
    let fitted: Vec<String> = cal
        .parameters
        .iter()
        .map(|f| format!("{} = {:.4}", f.name, f.value))
        .collect();
    Ok(Figure {
        title: Some(format!(
            "Calibration on {} runs: logged and replayed ({})",
            p.runs.len(),
            fitted.join(", ")
        )),
        cols: 4,
        panel_size: (520, 360),
        panels,
        ..Figure::default()
    })
}

/// Writes `fit.png`, `fit.svg`, `scene.toml` and, last, `report.json`
/// into `out` (created), each atomically; returns their paths.
pub fn write(p: &Problem, cal: &Calibration, out: &Path) -> Result<Vec<PathBuf>, RigError> {
    std::fs::create_dir_all(out).map_err(|e| RigError::File {
        path: out.to_path_buf(),
        message: e.to_string(),
    })?;
    let x: Vec<f64> = cal.parameters.iter().map(|f| f.value).collect();
    figure(p, cal, &x)?.render(&out.join("fit"))?;
    let scene = out.join("scene.toml");
    report::files::write_atomic(
        &scene,
        params::fitted_config(&p.start, &cal.fitted())
            .to_toml()
            .as_bytes(),
    )?;
    let rep = out.join("report.json");
    report::files::write_json_atomic(&rep, cal)?;
    Ok(vec![out.join("fit.png"), out.join("fit.svg"), scene, rep])
}
