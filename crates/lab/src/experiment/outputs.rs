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
use crate::LabError;
use report::files::write_atomic;
use report::plot::{counted, Figure, Panel, Series, SeriesStyle};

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

/// Units of Fig. 5's force panel: newtons (`n`) or normalized by the
/// largest max force of the outputs (`norm`, the paper's).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ForceUnits {
    N,
    #[default]
    Norm,
}

impl std::str::FromStr for ForceUnits {
    type Err = LabError;
    fn from_str(s: &str) -> Result<ForceUnits, LabError> {
        match s {
            "n" => Ok(ForceUnits::N),
            "norm" => Ok(ForceUnits::Norm),
            _ => Err(LabError::Config {
                field: "--force-units".into(),
                value: s.into(),
                rule: "must be n (newtons) or norm (normalized)".into(),
            }),
        }
    }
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
    /// The same for the raw max force (N).
    pub force_n_mean: f64,
    pub force_n_sem: Option<f64>,
    /// Trials of each outcome, in [`pnp::Outcome::ALL`] order.
    pub outcomes: [usize; 6],
    /// Failed trials stuck on the box's top during a re-attempt (Fig. 7).
    pub stuck_on_top: usize,
}

/// force_norm of each trial: max_force_n over the largest max_force_n of
/// all `trials` (0 when every force is 0).
pub fn force_norms(trials: &[(PlannedTrial, Outcome)]) -> Vec<f64> {
    let max = force_normaliser(trials);
    trials
        .iter()
        .map(|(_, o)| if max > 0.0 { o.max_force_n / max } else { 0.0 })
        .collect()
}

/// The largest max_force_n of `trials` (N; 0 for none): the normaliser of force_norm.
pub fn force_normaliser(trials: &[(PlannedTrial, Outcome)]) -> f64 {
    trials
        .iter()
        .map(|(_, o)| o.max_force_n)
        .fold(0.0f64, f64::max)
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
                let (mut succ, mut force, mut newton) = (Vec::new(), Vec::new(), Vec::new());
                let mut outcomes = [0usize; 6];
                let mut stuck_on_top = 0;
                for r in 1..=cfg.reps {
                    let cell: Vec<(f64, f64, f64)> = trials
                        .iter()
                        .zip(&norms)
                        .filter(|((t, _), _)| {
                            t.controller == c && t.point == p && t.group == g && t.repetition == r
                        })
                        .map(|((_, o), &f)| {
                            let k = pnp::Outcome::ALL
                                .iter()
                                .position(|x| *x == o.outcome)
                                .unwrap_or(0);
                            outcomes[k] += 1;
                            stuck_on_top += usize::from(o.stuck_on_top);
                            (f64::from(u8::from(o.success)), f, o.max_force_n)
                        })
                        .collect();
                    if cell.is_empty() {
                        continue;
                    }
                    let n = cell.len() as f64;
                    succ.push(cell.iter().map(|x| x.0).sum::<f64>() / n);
                    force.push(cell.iter().map(|x| x.1).sum::<f64>() / n);
                    newton.push(cell.iter().map(|x| x.2).sum::<f64>() / n);
                }
                if succ.is_empty() {
                    continue;
                }
                let (success_mean, success_sem) = mean_sem(&succ);
                let (force_mean, force_sem) = mean_sem(&force);
                let (force_n_mean, force_n_sem) = mean_sem(&newton);
                rows.push(SummaryRow {
                    controller: cfg.controllers[c],
                    sweep: point.clone(),
                    heavy_fraction: heavy_fraction(g),
                    reps: succ.len(),
                    success_mean,
                    success_sem,
                    force_mean,
                    force_sem,
                    force_n_mean,
                    force_n_sem,
                    outcomes,
                    stuck_on_top,
                });
            }
        }
    }
    rows
}

/// The plot and table label of a controller at a sweep point, with the
/// value in effect: `modulated k=2`, or `velocity (k not used)` for a swept
/// parameter that does not act on the controller.
pub fn label(cfg: &ExperimentConfig, controller: Variant, point: &[f64]) -> String {
    let mut s = controller.to_string();
    let mut unused = Vec::new();
    for (sw, v) in cfg.sweeps.iter().zip(point) {
        if crate::params::acts(&sw.name, controller) {
            s.push_str(&format!(" {}={}", sw.name, v));
        } else {
            unused.push(sw.name.as_str());
        }
    }
    if !unused.is_empty() {
        s.push_str(&format!(" ({} not used)", unused.join(", ")));
    }
    s
}

/// What the figures' titles say about the protocol: repetitions, groups,
/// objects, seed, swept values and what differs from the defaults.
fn protocol_caption(cfg: &ExperimentConfig) -> String {
    let mut s = format!(
        "{} x {GROUPS} groups x {}, seed {}",
        counted(cfg.reps, "repetition", "repetitions"),
        counted(cfg.objects, "object", "objects"),
        cfg.seed
    );
    for sw in &cfg.sweeps {
        let v: Vec<String> = sw.values.iter().map(|v| v.to_string()).collect();
        s.push_str(&format!(", {} = {}", sw.name, v.join(", ")));
    }
    let mut d: Vec<String> = cfg
        .set_names()
        .into_iter()
        .filter(|n| !cfg.sweeps.iter().any(|s| s.name == *n))
        .filter_map(|n| cfg.params.get(n).map(|v| format!("{n}={v}")))
        .collect();
    d.extend(crate::params::scene_differences(&cfg.scene));
    if cfg.noise_m != 0.0 {
        d.push(format!("noise={} m", cfg.noise_m));
    }
    if !d.is_empty() {
        s.push_str(&format!(", {}", d.join(", ")));
    }
    if let Some(sh) = cfg.shard {
        s.push_str(&format!(", shard {sh}"));
    }
    s
}

/// Writes `trials.csv`, `summary.csv`, `table1.md`, `fig5.png` and
/// `fig5.svg` into `dir`, each atomically.
pub fn write_outputs(
    cfg: &ExperimentConfig,
    trials: &[(PlannedTrial, Outcome)],
    dir: &Path,
    units: ForceUnits,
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
            "force_n_mean",
            "force_n_sem",
        ]
        .map(String::from),
    );
    h.extend(pnp::Outcome::ALL.iter().map(|o| o.name().to_string()));
    h.push("stuck_on_top".into());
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
                r.force_n_mean.to_string(),
                opt(r.force_n_sem),
            ]);
            c.extend(r.outcomes.iter().map(|n| n.to_string()));
            c.push(r.stuck_on_top.to_string());
            c
        })
        .collect();
    write_atomic(&path, &to_csv(&path, &h, &rows)?)?;

    write_atomic(&dir.join("table1.md"), table1(cfg, trials)?.as_bytes())?;
    fig5(cfg, &summary, units, force_normaliser(trials)).render(&dir.join("fig5"))?;
    fig6(cfg, trials).render(&dir.join("fig6"))?;
    if !cfg.sweeps.is_empty() {
        sweep_figure(cfg, trials).render(&dir.join("sweep"))?;
    }
    Ok(())
}

/// The simulation rows of the paper's Table 1 (Li et al.) for a
/// controller: its k, tau_grasp, K_SNS and success rate. Position control
/// has no row there; the paper's text says it succeeds in every group.
pub fn paper_table1(variant: Variant) -> &'static str {
    match variant {
        Variant::Position => "not in Table 1 (text: a high success rate in every group)",
        Variant::Velocity => "k 0, τ_grasp 3.3 s, K_SNS 10: 48.3 % (n = 660)",
        Variant::Modulated => "k 4, τ_grasp 3.3 s, K_SNS 10: 90.5 % (n = 660)",
        Variant::Plastic => "not in the paper (its next step: k and τ_grasp learned online)",
        Variant::Stiffness => "not in the paper (its future work: real-time stiffness tuning)",
    }
}

/// Table 1 of the paper as Markdown: per controller (and sweep point) its
/// k, tau_grasp, K_SNS, K_p and overall success rate with n, beside the
/// paper's row for that controller ([`paper_table1`]).
pub fn table1(
    cfg: &ExperimentConfig,
    trials: &[(PlannedTrial, Outcome)],
) -> Result<String, LabError> {
    let mut s = String::from(
        "# Table 1: controller parameters and success rate\n\n\
         | Controller | k | τ_grasp (s) | K_SNS | K_p | Success rate | The paper's Table 1 |\n\
         |---|---|---|---|---|---|---|\n",
    );
    for (c, variant, p, point) in cfg.shown_points() {
        let params = cfg.params_at(&point)?;
        let (n, ok) = trials
            .iter()
            .filter(|(t, _)| t.controller == c && t.point == p)
            .fold((0usize, 0usize), |(n, ok), (_, o)| {
                (n + 1, ok + usize::from(o.success))
            });
        let (k, tau) = match variant {
            Variant::Position => ("—".to_string(), "—".to_string()),
            Variant::Velocity => ("0".to_string(), params.tau_grasp.to_string()),
            Variant::Modulated | Variant::Stiffness => {
                (params.k.to_string(), params.tau_grasp.to_string())
            }
            Variant::Plastic => (
                format!("learned from {}", params.k_start),
                format!("learned from {}", params.tau_grasp),
            ),
        };
        let rate = if n > 0 {
            format!("{:.1} % (n = {n})", 100.0 * ok as f64 / n as f64)
        } else {
            "— (n = 0)".to_string()
        };
        s.push_str(&format!(
            "| {} | {k} | {tau} | {} | — | {rate} | {} |\n",
            label(cfg, variant, &point),
            params.k_sns,
            paper_table1(variant)
        ));
    }
    s.push_str(&table1_notes(cfg, trials));
    Ok(s)
}

/// The lines under Table 1: diverged trials, what K_p is and the protocol.
fn table1_notes(cfg: &ExperimentConfig, trials: &[(PlannedTrial, Outcome)]) -> String {
    let diverged = trials
        .iter()
        .filter(|(_, o)| o.outcome == pnp::Outcome::Diverged)
        .count();
    format!(
        "\nDiverged trials (physics went non-finite; stopped and counted as failures): \
         {diverged} of {}.\n\
         \nK_p is the paper's Eq 12 scale from the jaws' measured pressures to the \
         contact forces fed to the network, F_C = max(K_p (P_C - P_th), 0) (1750 on \
         the hardware); the simulation senses contact forces directly, so it has no \
         K_p (—). Position control has no modulation and no integrator. The last \
         column quotes the simulation rows of the paper's Table 1 (PyBullet, \
         3 repetitions x 11 groups x 20 objects). Protocol here: {} x {GROUPS} groups \
         x {}, heavy {}-{} kg, light {}-{} kg, seed {}, sensor noise {} m{}.\n",
        trials.len(),
        counted(cfg.reps, "repetition", "repetitions"),
        counted(cfg.objects, "object", "objects"),
        cfg.heavy_kg[0],
        cfg.heavy_kg[1],
        cfg.light_kg[0],
        cfg.light_kg[1],
        cfg.seed,
        cfg.noise_m,
        cfg.shard
            .map(|s| format!(", shard {s} only"))
            .unwrap_or_default()
    )
}

/// Fig. 5: max force (normalized or in N) and success rate vs the fraction
/// of heavy objects, one line per controller (and sweep point whose values
/// act on it), SEM error bars. Normalized forces are labelled with their
/// normaliser, `normaliser_n` (N, [`force_normaliser`]), so two runs'
/// figures can be compared.
pub fn fig5(
    cfg: &ExperimentConfig,
    summary: &[SummaryRow],
    units: ForceUnits,
    normaliser_n: f64,
) -> Figure {
    let mut force = match units {
        ForceUnits::Norm => Panel::new(
            "A: max force, normalized by the run's largest",
            "fraction of heavy objects P_h",
            format!("normalized max force (1 = {normaliser_n:.2} N)"),
        ),
        ForceUnits::N => Panel::new(
            "A: max force",
            "fraction of heavy objects P_h",
            "max summed jaw force (N)",
        ),
    };
    let mut success = Panel::new(
        "B: success rate",
        "fraction of heavy objects P_h",
        "success rate",
    );
    for (_, variant, _, point) in cfg.shown_points() {
        let rows: Vec<&SummaryRow> = summary
            .iter()
            .filter(|r| r.controller == variant && r.sweep == point)
            .collect();
        let name = label(cfg, variant, &point);
        // An undefined SEM (one repetition) draws no error bar.
        let line = |f: &dyn Fn(&SummaryRow) -> (f64, Option<f64>)| {
            Series::new(
                name.clone(),
                rows.iter().map(|r| (r.heavy_fraction, f(r).0)).collect(),
                SeriesStyle::LineMarkers,
            )
            .with_y_err(rows.iter().map(|r| f(r).1.unwrap_or(0.0)).collect())
        };
        force.series.push(match units {
            ForceUnits::Norm => line(&|r| (r.force_mean, r.force_sem)),
            ForceUnits::N => line(&|r| (r.force_n_mean, r.force_n_sem)),
        });
        success
            .series
            .push(line(&|r| (r.success_mean, r.success_sem)));
    }
    force.x_range = Some((-0.05, 1.05));
    success.x_range = Some((-0.05, 1.05));
    force.y_range = Some(match units {
        ForceUnits::Norm => (0.0, 1.05),
        ForceUnits::N => (0.0, 1.1 * top(&force)),
    });
    success.y_range = Some((0.0, 1.05));
    Figure {
        title: Some(format!("Fig. 5: {}", protocol_caption(cfg))),
        panels: vec![force, success],
        cols: 2,
        panel_size: (640, 420),
        legend: Vec::new(),
    }
}

/// The largest finite point plus error bar of a panel (1 if none).
fn top(panel: &Panel) -> f64 {
    panel
        .series
        .iter()
        .flat_map(|s| {
            let errs = s.y_err.clone().unwrap_or_default();
            s.points
                .iter()
                .enumerate()
                .map(move |(i, p)| p.1 + errs.get(i).copied().unwrap_or(0.0))
        })
        .filter(|v| v.is_finite())
        .fold(1.0, f64::max)
}

/// Most attempts shown in Fig. 6.
pub const FIG6_MAX_ATTEMPTS: usize = 8;

/// The outcomes of controller `c` at sweep point `p` among `trials`, in
/// their order.
pub(super) fn outcomes_at(trials: &[(PlannedTrial, Outcome)], c: usize, p: usize) -> Vec<&Outcome> {
    trials
        .iter()
        .filter(|(t, _)| t.controller == c && t.point == p)
        .map(|(_, o)| o)
        .collect()
}

/// Fig. 6 of the paper over an experiment: per controller line, the mean
/// (SEM bars) over trials of the max summed jaw force and of the max
/// commanded closure of attempt 1, 2, ... (trials with that many attempts;
/// the last attempt of a failed trial, cut by the time limit, is left out).
pub fn fig6(cfg: &ExperimentConfig, trials: &[(PlannedTrial, Outcome)]) -> Figure {
    let mut force = Panel::new(
        "A: max force per attempt",
        "attempt",
        "max summed jaw force (N)",
    );
    let mut closure = Panel::new(
        "B: max commanded closure per attempt",
        "attempt",
        "max closure (mm)",
    );
    let mut most = 1usize;
    for (c, variant, p, point) in cfg.shown_points() {
        let [(fp, fe), (cp, ce)] = per_attempt(&outcomes_at(trials, c, p));
        most = most.max(fp.len());
        let name = label(cfg, variant, &point);
        force
            .series
            .push(Series::new(name.clone(), fp, SeriesStyle::LineMarkers).with_y_err(fe));
        closure
            .series
            .push(Series::new(name, cp, SeriesStyle::LineMarkers).with_y_err(ce));
    }
    force.x_range = Some((0.5, most as f64 + 0.5));
    closure.x_range = Some((0.5, most as f64 + 0.5));
    force.x_integer = true;
    closure.x_integer = true;
    // The legend sits over the figure (the panels share it): little headroom.
    force.y_range = Some((0.0, 1.1 * top(&force)));
    let low = closure
        .series
        .iter()
        .flat_map(|s| s.points.iter().map(|p| p.1))
        .filter(|v| v.is_finite())
        .fold(f64::INFINITY, f64::min);
    let high = top(&closure);
    if low < high {
        let span = high - low;
        closure.y_range = Some(((low - 0.2 * span).max(0.0), high + 0.2 * span));
    }
    Figure {
        title: Some(format!(
            "Fig. 6: per grasp attempt (mean, SEM; attempts cut at 15 s left out); {}",
            protocol_caption(cfg)
        )),
        panels: vec![force, closure],
        cols: 2,
        panel_size: (640, 420),
        legend: Vec::new(),
    }
}

/// Points `(x, mean)` of a series and the SEM of each.
type PointsSem = (Vec<(f64, f64)>, Vec<f64>);

/// Per attempt k = 1, 2, ... while a trial of `of` has one (at most
/// [`FIG6_MAX_ATTEMPTS`]): the points `(k, mean)` and the SEMs over those
/// trials of the max summed jaw force (N) and of the max commanded closure
/// (mm). The last attempt of a failed trial, cut by the time limit, is left
/// out.
fn per_attempt(of: &[&Outcome]) -> [PointsSem; 2] {
    let (mut fp, mut fe, mut cp, mut ce) = (vec![], vec![], vec![], vec![]);
    for k in 0..FIG6_MAX_ATTEMPTS {
        let at: Vec<(f64, f64)> = of
            .iter()
            .filter(|o| o.success || k + 1 < o.per_attempt.len())
            .filter_map(|o| o.per_attempt.get(k).copied())
            .collect();
        if at.is_empty() {
            break;
        }
        let x = (k + 1) as f64;
        let (m, e) = mean_sem(&at.iter().map(|a| a.0).collect::<Vec<_>>());
        fp.push((x, m));
        fe.push(e.unwrap_or(0.0));
        let (m, e) = mean_sem(&at.iter().map(|a| a.1).collect::<Vec<_>>());
        cp.push((x, m));
        ce.push(e.unwrap_or(0.0));
    }
    [(fp, fe), (cp, ce)]
}

/// For sweeps: success rate and mean max force (N) over all groups against
/// the first swept parameter, one line per controller (and value of the
/// other sweeps), SEM over repetitions.
pub fn sweep_figure(cfg: &ExperimentConfig, trials: &[(PlannedTrial, Outcome)]) -> Figure {
    let points = cfg.sweep_points();
    let name = cfg
        .sweeps
        .first()
        .map(|s| s.name.clone())
        .unwrap_or_default();
    let mut success = Panel::new("A: success rate", name.clone(), "success rate");
    let mut force = Panel::new("B: max force", name.clone(), "max summed jaw force (N)");
    for (c, &variant) in cfg.controllers.iter().enumerate() {
        // One line per value of the other sweeps.
        let mut lines: Vec<(Vec<f64>, Vec<usize>)> = Vec::new();
        for (p, point) in points.iter().enumerate() {
            let rest = point.get(1..).unwrap_or(&[]).to_vec();
            match lines.iter_mut().find(|l| l.0 == rest) {
                Some(l) => l.1.push(p),
                None => lines.push((rest, vec![p])),
            }
        }
        for (rest, ps) in lines {
            let (mut sp, mut se, mut fp, mut fe) = (vec![], vec![], vec![], vec![]);
            for &p in &ps {
                let x = points[p].first().copied().unwrap_or(0.0);
                let (mut succ, mut newton) = (Vec::new(), Vec::new());
                for r in 1..=cfg.reps {
                    let cell: Vec<&Outcome> = trials
                        .iter()
                        .filter(|(t, _)| t.controller == c && t.point == p && t.repetition == r)
                        .map(|(_, o)| o)
                        .collect();
                    if cell.is_empty() {
                        continue;
                    }
                    let n = cell.len() as f64;
                    succ.push(cell.iter().filter(|o| o.success).count() as f64 / n);
                    newton.push(cell.iter().map(|o| o.max_force_n).sum::<f64>() / n);
                }
                let (m, e) = mean_sem(&succ);
                sp.push((x, m));
                se.push(e.unwrap_or(0.0));
                let (m, e) = mean_sem(&newton);
                fp.push((x, m));
                fe.push(e.unwrap_or(0.0));
            }
            let mut point = vec![points[ps[0]].first().copied().unwrap_or(0.0)];
            point.extend(rest);
            let mut l = label(cfg, variant, &point);
            // The line spans the first sweep: drop its value from the label.
            if let Some(sw) = cfg.sweeps.first() {
                l = l.replace(&format!(" {}={}", sw.name, point[0]), "");
            }
            success
                .series
                .push(Series::new(l.clone(), sp, SeriesStyle::LineMarkers).with_y_err(se));
            force
                .series
                .push(Series::new(l, fp, SeriesStyle::LineMarkers).with_y_err(fe));
        }
    }
    success.y_range = Some((0.0, 1.05));
    force.y_range = Some((0.0, 1.1 * top(&force)));
    Figure {
        title: Some(format!("Sweep of {name}: {}", protocol_caption(cfg))),
        panels: vec![success, force],
        cols: 2,
        panel_size: (640, 420),
        legend: Vec::new(),
    }
}
