//! A trial's figures (the paper's Fig. 4 and Fig. 6) and the debounced
//! phase runs they shade.

use pnp::score::MIN_PHASE_S;
use pnp::{Outcome, Variant, PHASES};
use report::plot::{counted, Band, Figure, Panel, Series, SeriesStyle};

use super::record::{AttemptStats, TraceRow, TrialSummary};
use super::spec::TrialSpec;

/// Runs of one phase as `(first step, last step, phase)`, with runs shorter
/// than [`MIN_PHASE_S`] (flicker) merged into the run before them (the
/// first run into the one after it).
pub fn phase_runs(trace: &[TraceRow]) -> Vec<(usize, usize, usize)> {
    let dt = match trace {
        [a, b, ..] => b.time_s - a.time_s,
        _ => 1.0,
    };
    let min = ((MIN_PHASE_S / dt).round() as usize).max(1);
    let mut raw: Vec<(usize, usize, usize)> = Vec::new();
    for (i, r) in trace.iter().enumerate() {
        match raw.last_mut() {
            Some(run) if run.2 == r.phase => run.1 = i,
            _ => raw.push((i, i, r.phase)),
        }
    }
    let mut out: Vec<(usize, usize, usize)> = Vec::new();
    for run in raw {
        let short = run.1 - run.0 + 1 < min;
        match out.last_mut() {
            Some(prev) if short || prev.2 == run.2 => prev.1 = run.1,
            _ => out.push(run),
        }
    }
    // The first run may be flicker merged with nothing before it.
    if out.len() > 1 && out[0].1 - out[0].0 + 1 < min {
        let first = out.remove(0);
        out[0].0 = first.0;
    }
    out
}

/// Phase shading: one band per (debounced) run of the same phase, without
/// labels (the figure carries one phase legend, [`phase_legend`]).
pub fn phase_bands(trace: &[TraceRow]) -> Vec<Band> {
    phase_runs(trace)
        .into_iter()
        .map(|(a, b, phase)| Band {
            x0: trace[a].time_s - if a == 0 { trace[a].time_s } else { 0.0 },
            x1: trace[b].time_s,
            label: String::new(),
            color: phase,
        })
        .collect()
}

/// The phases that appear in `trace`, in phase order, for a figure legend.
pub fn phase_legend(trace: &[TraceRow]) -> Vec<(String, usize)> {
    let mut seen: Vec<usize> = phase_runs(trace).into_iter().map(|r| r.2).collect();
    seen.sort_unstable();
    seen.dedup();
    seen.into_iter()
        .map(|p| (PHASES[p].to_string(), p))
        .collect()
}

/// What a trial's figure titles say about its end: success or failure,
/// the outcome and why, and the attempts, e.g. `success: placed at 8.9 s,
/// 2 grasp attempts` or `failure: timeout (still trying at 15 s), 5 grasp
/// attempts`.
pub fn outcome_phrase(spec: &TrialSpec, s: &TrialSummary) -> String {
    let why = match s.outcome {
        Outcome::Placed => match s.time_to_success_s {
            Some(t) => format!("placed at {t:.1} s"),
            None => "placed".to_string(),
        },
        Outcome::Dropped => "dropped (the box fell from the grip)".to_string(),
        Outcome::Timeout => format!("timeout (still trying at {} s)", spec.max_time_s),
        Outcome::NotReleased => "not released (still held at the end)".to_string(),
        Outcome::MissedTarget => format!(
            "missed the target (released {:.1} cm from it)",
            100.0 * s.final_distance_m
        ),
        Outcome::Diverged => "diverged (the physics went non-finite)".to_string(),
    };
    format!(
        "{}: {why}, {}",
        if s.success { "success" } else { "failure" },
        counted(s.attempts, "grasp attempt", "grasp attempts")
    )
}

/// The paper's Fig. 4 panels: contact force per jaw (solid, dashed, dotted,
/// so overlapping jaws stay apart), commanded closure, heights, and the
/// modulation activity of the three force neurons on its own axis (solid,
/// dashed, dotted likewise); one phase legend for the figure; the title
/// says the outcome ([`outcome_phrase`]).
pub fn trial_figure(spec: &TrialSpec, summary: &TrialSummary, trace: &[TraceRow]) -> Figure {
    let bands = phase_bands(trace);
    let line = |label: &str, f: &dyn Fn(&TraceRow) -> f64, style: SeriesStyle| {
        Series::new(
            label,
            trace.iter().map(|r| (r.time_s, f(r))).collect(),
            style,
        )
    };
    let mut force = Panel::new("A: contact force per jaw", "time (s)", "jaw force (N)");
    force.series = vec![
        line("jaw 1", &|r| r.force_1_n, SeriesStyle::Line),
        line("jaw 2", &|r| r.force_2_n, SeriesStyle::Dashed),
        line("jaw 3", &|r| r.force_3_n, SeriesStyle::Dotted),
    ];
    force.bands = bands.clone();
    let mut closure = Panel::new("B: commanded grasper closure", "time (s)", "closure (mm)");
    closure.series = vec![line(
        "command",
        &|r| 1000.0 * r.closure_cmd_m,
        SeriesStyle::Line,
    )];
    closure.bands = bands.clone();
    let home = spec.scene().object_size_m[2] * 0.5 - spec.scene().grasp_z_m;
    let mut height = Panel::new("C: heights above the floor", "time (s)", "height (cm)");
    height.series = vec![
        line(
            "gripper (pad centres)",
            &|r| 100.0 * (home + r.gantry_true_z_m),
            SeriesStyle::Line,
        ),
        line("box centre", &|r| 100.0 * r.object_z_m, SeriesStyle::Dashed),
    ];
    height.bands = bands.clone();
    let mut modulation = Panel::new(
        "D: modulation activity of the force neurons",
        "time (s)",
        "activity a",
    );
    modulation.series = vec![
        line("a, force neuron 1", &|r| r.mod_a_1, SeriesStyle::Line),
        line(
            "a, force neuron 2 (dashed)",
            &|r| r.mod_a_2,
            SeriesStyle::Dashed,
        ),
        line(
            "a, force neuron 3 (dotted)",
            &|r| r.mod_a_3,
            SeriesStyle::Dotted,
        ),
    ];
    if spec.variant != Variant::Modulated {
        modulation.title = format!("D: modulation activity (none: {} control)", spec.variant);
    } else if modulations_coincide(trace) {
        modulation.title.push_str(" (the three coincide)");
    }
    modulation.bands = bands;
    Figure {
        title: Some(format!(
            "{}; {}",
            spec.title(),
            outcome_phrase(spec, summary)
        )),
        panels: vec![force, closure, height, modulation],
        cols: 1,
        panel_size: (1100, 300),
        legend: phase_legend(trace),
    }
}

/// Whether the three force neurons' modulation activities agree to 1e-9 at
/// every step (their lines then lie on top of each other).
fn modulations_coincide(trace: &[TraceRow]) -> bool {
    trace
        .iter()
        .all(|r| (r.mod_a_1 - r.mod_a_2).abs() <= 1e-9 && (r.mod_a_1 - r.mod_a_3).abs() <= 1e-9)
}

/// Fig. 6 of the paper for one trial: the max summed jaw force and the max
/// commanded closure of each grasp attempt.
pub fn attempts_figure(spec: &TrialSpec, s: &TrialSummary) -> Figure {
    let pts = |f: &dyn Fn(&AttemptStats) -> f64| {
        s.per_attempt
            .iter()
            .map(|a| (f64::from(a.attempt), f(a)))
            .collect()
    };
    let mut force = Panel::new(
        "A: max force per attempt",
        "attempt",
        "max summed jaw force (N)",
    );
    force.series = vec![Series::new(
        spec.variant.to_string(),
        pts(&|a| a.max_force_n),
        SeriesStyle::LineMarkers,
    )];
    let mut closure = Panel::new(
        "B: max commanded closure per attempt",
        "attempt",
        "max closure (mm)",
    );
    closure.series = vec![Series::new(
        spec.variant.to_string(),
        pts(&|a| a.max_closure_mm),
        SeriesStyle::LineMarkers,
    )];
    let n = s.per_attempt.len().max(1) as f64;
    force.x_range = Some((0.5, n + 0.5));
    closure.x_range = Some((0.5, n + 0.5));
    force.x_integer = true;
    closure.x_integer = true;
    force.y_range = Some((
        0.0,
        1.1 * s
            .per_attempt
            .iter()
            .map(|a| a.max_force_n)
            .fold(1.0, f64::max),
    ));
    closure.y_range = Some((
        0.0,
        1.1 * s
            .per_attempt
            .iter()
            .map(|a| a.max_closure_mm)
            .fold(1.0, f64::max),
    ));
    Figure {
        title: Some(format!(
            "Per attempt: {}; {}",
            spec.title(),
            outcome_phrase(spec, s)
        )),
        panels: vec![force, closure],
        cols: 2,
        panel_size: (620, 420),
        legend: Vec::new(),
    }
}
