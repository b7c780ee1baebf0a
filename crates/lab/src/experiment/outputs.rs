//! The finished outputs of an experiment (or of one shard): `trials.csv`,
//! `summary.csv`, `table1.md`, `fig5.png`/`fig5.svg` and the summary
//! statistics behind them. Pure functions of the configuration and the
//! trial outcomes in canonical order, so a resumed run, a merge of shards
//! and a single run write the same bytes.

use std::path::Path;

use pnp::Variant;

use super::config::{heavy_fraction, ExperimentConfig, GROUPS};
use super::plan::PlannedTrial;
use super::records::{cells, header, to_csv, Outcome};
use crate::files::write_atomic;
use crate::plot::{Figure, Panel, Series, SeriesStyle};
use crate::LabError;

/// Mean and standard error of the mean of `values`: SEM = sample standard
/// deviation (n - 1) / sqrt(n). Where every value is the same, the mean is
/// that value and the SEM exactly 0 (no rounding residue); the SEM of a
/// single value is undefined (`None`, an empty cell in `summary.csv`); the
/// mean of none is NaN.
pub fn mean_sem(values: &[f64]) -> (f64, Option<f64>) {
    let Some(&first) = values.first() else {
        return (f64::NAN, None);
    };
    if values.len() == 1 {
        return (first, None);
    }
    if values.iter().all(|&v| v == first) {
        return (first, Some(0.0));
    }
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, Some((var / n).sqrt()))
}

/// One row of `summary.csv`: a controller (and sweep point) and group, with
/// the success rate and the mean normalized max force per repetition
/// averaged over repetitions.
#[derive(Debug, Clone, PartialEq)]
pub struct SummaryRow {
    pub controller: Variant,
    /// The sweep point's values, one per sweep.
    pub sweep: Vec<f64>,
    pub heavy_fraction: f64,
    /// Repetitions that contributed (all of them unless sharded).
    pub reps: usize,
    pub success_mean: f64,
    /// `None` with one repetition (undefined).
    pub success_sem: Option<f64>,
    pub force_mean: f64,
    /// `None` with one repetition (undefined).
    pub force_sem: Option<f64>,
}

/// force_norm of each trial: max_force_n over the largest max_force_n of
/// all `trials` (0 when every force is 0).
pub fn force_norms(trials: &[(PlannedTrial, Outcome)]) -> Vec<f64> {
    let max = trials
        .iter()
        .map(|(_, o)| o.max_force_n)
        .fold(0.0f64, f64::max);
    trials
        .iter()
        .map(|(_, o)| if max > 0.0 { o.max_force_n / max } else { 0.0 })
        .collect()
}

/// The summary rows of `trials` (canonical order), one per controller,
/// sweep point and group that has trials, in canonical order. Per repetition:
/// success rate = successes / objects, force = mean force_norm over objects;
/// then [`mean_sem`] over repetitions.
pub fn summarize(cfg: &ExperimentConfig, trials: &[(PlannedTrial, Outcome)]) -> Vec<SummaryRow> {
    let norms = force_norms(trials);
    let points = cfg.sweep_points();
    let mut rows = Vec::new();
    for c in 0..cfg.controllers.len() {
        for (p, point) in points.iter().enumerate() {
            for g in 0..GROUPS {
                let (mut succ, mut force) = (Vec::new(), Vec::new());
                for r in 1..=cfg.reps {
                    let cell: Vec<(f64, f64)> = trials
                        .iter()
                        .zip(&norms)
                        .filter(|((t, _), _)| {
                            t.controller == c && t.point == p && t.group == g && t.repetition == r
                        })
                        .map(|((_, o), &f)| (f64::from(u8::from(o.success)), f))
                        .collect();
                    if cell.is_empty() {
                        continue;
                    }
                    let n = cell.len() as f64;
                    succ.push(cell.iter().map(|x| x.0).sum::<f64>() / n);
                    force.push(cell.iter().map(|x| x.1).sum::<f64>() / n);
                }
                if succ.is_empty() {
                    continue;
                }
                let (success_mean, success_sem) = mean_sem(&succ);
                let (force_mean, force_sem) = mean_sem(&force);
                rows.push(SummaryRow {
                    controller: cfg.controllers[c],
                    sweep: point.clone(),
                    heavy_fraction: heavy_fraction(g),
                    reps: succ.len(),
                    success_mean,
                    success_sem,
                    force_mean,
                    force_sem,
                });
            }
        }
    }
    rows
}

/// The plot and table label of a controller at a sweep point, e.g.
/// `modulated k=2`.
pub fn label(cfg: &ExperimentConfig, controller: Variant, point: &[f64]) -> String {
    let mut s = controller.to_string();
    for (sw, v) in cfg.sweeps.iter().zip(point) {
        s.push_str(&format!(" {}={}", sw.name, v));
    }
    s
}

/// Writes `trials.csv`, `summary.csv`, `table1.md`, `fig5.png` and
/// `fig5.svg` into `dir`, each atomically.
pub fn write_outputs(
    cfg: &ExperimentConfig,
    trials: &[(PlannedTrial, Outcome)],
    dir: &Path,
) -> Result<(), LabError> {
    let points = cfg.sweep_points();
    let norms = force_norms(trials);
    let path = dir.join("trials.csv");
    let rows: Vec<Vec<String>> = trials
        .iter()
        .zip(&norms)
        .map(|((t, o), &f)| cells(cfg, &points, t, o, Some(f)))
        .collect();
    write_atomic(&path, &to_csv(&path, &header(cfg, true), &rows)?)?;

    let summary = summarize(cfg, trials);
    let path = dir.join("summary.csv");
    let mut h = vec!["controller".to_string()];
    h.extend(cfg.sweeps.iter().map(|s| s.name.clone()));
    h.extend(
        [
            "heavy_fraction",
            "success_mean",
            "success_sem",
            "force_mean",
            "force_sem",
        ]
        .map(String::from),
    );
    let rows: Vec<Vec<String>> = summary
        .iter()
        .map(|r| {
            let mut c = vec![r.controller.to_string()];
            c.extend(r.sweep.iter().map(|v| v.to_string()));
            let opt = |v: Option<f64>| v.map(|v| v.to_string()).unwrap_or_default();
            c.extend([
                r.heavy_fraction.to_string(),
                r.success_mean.to_string(),
                opt(r.success_sem),
                r.force_mean.to_string(),
                opt(r.force_sem),
            ]);
            c
        })
        .collect();
    write_atomic(&path, &to_csv(&path, &h, &rows)?)?;

    write_atomic(&dir.join("table1.md"), table1(cfg, trials)?.as_bytes())?;
    fig5(cfg, &summary).render(&dir.join("fig5"))
}

/// Table 1 of the paper as Markdown: per controller (and sweep point) its
/// k, tau_grasp, K_SNS, K_p and overall success rate with n.
pub fn table1(
    cfg: &ExperimentConfig,
    trials: &[(PlannedTrial, Outcome)],
) -> Result<String, LabError> {
    let points = cfg.sweep_points();
    let mut s = String::from(
        "# Table 1: controller parameters and success rate\n\n\
         | Controller | k | τ_grasp (s) | K_SNS | K_p | Success rate |\n\
         |---|---|---|---|---|---|\n",
    );
    for (c, &variant) in cfg.controllers.iter().enumerate() {
        for (p, point) in points.iter().enumerate() {
            let params = cfg.params_at(point)?;
            let (n, ok) = trials
                .iter()
                .filter(|(t, _)| t.controller == c && t.point == p)
                .fold((0usize, 0usize), |(n, ok), (_, o)| {
                    (n + 1, ok + usize::from(o.success))
                });
            let (k, tau) = match variant {
                Variant::Position => ("—".to_string(), "—".to_string()),
                Variant::Velocity => ("0".to_string(), params.tau_grasp.to_string()),
                Variant::Modulated => (params.k.to_string(), params.tau_grasp.to_string()),
            };
            let rate = if n > 0 {
                format!("{:.1} % (n = {n})", 100.0 * ok as f64 / n as f64)
            } else {
                "— (n = 0)".to_string()
            };
            s.push_str(&format!(
                "| {} | {k} | {tau} | {} | — | {rate} |\n",
                label(cfg, variant, point),
                params.k_sns
            ));
        }
    }
    let diverged = trials.iter().filter(|(_, o)| o.diverged).count();
    s.push_str(&format!(
        "\nDiverged trials (physics went non-finite; stopped and counted as failures): \
         {diverged} of {}.\n",
        trials.len()
    ));
    s.push_str(&format!(
        "\nSimulation: K_p (the hardware position gain) has no counterpart (—); \
         position control has no modulation and no integrator. Protocol: {} \
         repetition(s) x {GROUPS} groups x {} object(s), heavy {}-{} kg, light {}-{} kg, \
         seed {}, sensor noise {} m{}.\n",
        cfg.reps,
        cfg.objects,
        cfg.heavy_kg[0],
        cfg.heavy_kg[1],
        cfg.light_kg[0],
        cfg.light_kg[1],
        cfg.seed,
        cfg.noise_m,
        cfg.shard
            .map(|s| format!(", shard {s} only"))
            .unwrap_or_default()
    ));
    Ok(s)
}

/// Fig. 5: normalized max force and success rate vs the fraction of heavy
/// objects, one line per controller (and sweep point), SEM error bars.
pub fn fig5(cfg: &ExperimentConfig, summary: &[SummaryRow]) -> Figure {
    let points = cfg.sweep_points();
    let mut force = Panel::new(
        "A: max force",
        "fraction of heavy objects P_h",
        "normalized max force",
    );
    let mut success = Panel::new(
        "B: success rate",
        "fraction of heavy objects P_h",
        "success rate",
    );
    for &variant in &cfg.controllers {
        for point in &points {
            let rows: Vec<&SummaryRow> = summary
                .iter()
                .filter(|r| r.controller == variant && r.sweep == *point)
                .collect();
            let name = label(cfg, variant, point);
            // An undefined SEM (one repetition) draws no error bar.
            let line = |f: &dyn Fn(&SummaryRow) -> (f64, Option<f64>)| {
                Series::new(
                    name.clone(),
                    rows.iter().map(|r| (r.heavy_fraction, f(r).0)).collect(),
                    SeriesStyle::LineMarkers,
                )
                .with_y_err(rows.iter().map(|r| f(r).1.unwrap_or(0.0)).collect())
            };
            force.series.push(line(&|r| (r.force_mean, r.force_sem)));
            success
                .series
                .push(line(&|r| (r.success_mean, r.success_sem)));
        }
    }
    force.x_range = Some((-0.05, 1.05));
    success.x_range = Some((-0.05, 1.05));
    force.y_range = Some((0.0, 1.05));
    success.y_range = Some((0.0, 1.05));
    Figure {
        title: Some(format!(
            "Fig. 5: {} repetition(s) x {GROUPS} groups x {} object(s){}",
            cfg.reps,
            cfg.objects,
            cfg.shard
                .map(|s| format!(", shard {s}"))
                .unwrap_or_default()
        )),
        panels: vec![force, success],
        cols: 2,
        panel_size: (640, 420),
    }
}
