//! The paper's Fig. 2C and 2E: time-history-dependent enhancement of a
//! postsynaptic neuron that a presynaptic neuron both excites and modulates.
//!
//! Parameters as in the paper: tau_m = 1 s, delay = 2 s, beta = 0.1,
//! k = 40, alpha = +1. The presynaptic neuron fires in patterns (bursts of
//! full activity, [`PATTERN_S`] long); the postsynaptic response to a burst
//! is `w y_pre (1 + k a)`, and `a` carries the history of earlier bursts.

use std::path::Path;

use serde::Serialize;
use sns::{compile, Network, NetworkSpec, NeuronSpec};

use crate::LabError;
use report::files::{write_csv_atomic, write_json_atomic};
use report::plot::{Figure, Panel, Series, SeriesStyle};

/// Time step of the demo (s).
pub const DT: f64 = 0.01;
/// Duration of one firing pattern (s).
pub const PATTERN_S: f64 = 1.0;
/// Period of the repeated patterns of panel C (s).
pub const PERIOD_S: f64 = 4.0;
/// Number of patterns in panel C.
pub const PATTERNS: usize = 8;

/// The two-neuron network of Fig. 2 (pre -> post, excitatory w = 0.02, and
/// a modulatory link pre -> post).
pub fn network() -> NetworkSpec {
    let mut spec = NetworkSpec::default();
    spec.modulation.tau_m = 1.0;
    spec.modulation.delay = 2.0;
    spec.modulation.beta = 0.1;
    spec.add_neuron(NeuronSpec::new("pre", 0.05));
    spec.add_neuron(NeuronSpec::new("post", 0.05).modulated(40.0, 1));
    spec.add_input("drive", "pre", 1.0);
    spec.add_synapse("pre", "post", 0.02, 0.0);
    spec.add_modulatory("pre", "post", 1.0);
    spec
}

/// One row of the panel C trace.
#[derive(Debug, Clone, Serialize)]
pub struct TraceRow {
    pub time_s: f64,
    pub drive: f64,
    pub pre_y: f64,
    pub post_y: f64,
    pub post_a: f64,
}

/// One point of panel E.
#[derive(Debug, Clone, Serialize)]
pub struct EnhancementRow {
    pub interval_s: f64,
    pub first_peak: f64,
    pub second_peak: f64,
    /// 100 (second / first - 1), %.
    pub enhancement_pct: f64,
}

/// Runs the network on `drive(t)` for `duration` s; returns the trace.
fn run(net: &Network, duration: f64, drive: impl Fn(f64) -> f64) -> Vec<TraceRow> {
    let (pre, post) = (0, 1);
    let mut s = net.state();
    let steps = (duration / net.dt()).round() as usize;
    (1..=steps)
        .map(|t| {
            let time_s = t as f64 * net.dt();
            let d = drive(time_s);
            net.step(&mut s, &[d]);
            TraceRow {
                time_s,
                drive: d,
                pre_y: s.y()[pre],
                post_y: s.y()[post],
                post_a: s.a()[post],
            }
        })
        .collect()
}

fn burst(t: f64, start: f64) -> f64 {
    if t > start && t <= start + PATTERN_S {
        1.0
    } else {
        0.0
    }
}

/// Panel C: [`PATTERNS`] patterns every [`PERIOD_S`] s; returns the trace
/// and the peak postsynaptic response of each pattern.
pub fn repeated_patterns() -> (Vec<TraceRow>, Vec<f64>) {
    let net = compile(&network(), DT).expect("the demo network is valid");
    let starts: Vec<f64> = (0..PATTERNS).map(|i| 1.0 + i as f64 * PERIOD_S).collect();
    let total = 1.0 + PATTERNS as f64 * PERIOD_S + 4.0;
    let trace = run(&net, total, |t| starts.iter().map(|&s| burst(t, s)).sum());
    let peaks = starts
        .iter()
        .map(|&s| peak(&trace, s, s + PERIOD_S))
        .collect();
    (trace, peaks)
}

fn peak(trace: &[TraceRow], from: f64, to: f64) -> f64 {
    trace
        .iter()
        .filter(|r| r.time_s > from && r.time_s <= to)
        .map(|r| r.post_y)
        .fold(0.0, f64::max)
}

/// Panel E: two patterns `interval` s apart (end of the first to start of
/// the second); the second's enhancement over the first.
pub fn enhancement_vs_interval(intervals: &[f64]) -> Vec<EnhancementRow> {
    let net = compile(&network(), DT).expect("the demo network is valid");
    intervals
        .iter()
        .map(|&interval_s| {
            let second = 1.0 + PATTERN_S + interval_s;
            let trace = run(&net, second + PATTERN_S + 1.0, |t| {
                burst(t, 1.0) + burst(t, second)
            });
            let first_peak = peak(&trace, 1.0, 1.0 + PATTERN_S);
            let second_peak = peak(&trace, second, second + PATTERN_S);
            EnhancementRow {
                interval_s,
                first_peak,
                second_peak,
                enhancement_pct: 100.0 * (second_peak / first_peak - 1.0),
            }
        })
        .collect()
}

/// The intervals of panel E (s).
pub fn default_intervals() -> Vec<f64> {
    vec![
        1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0, 15.0, 20.0, 30.0, 45.0, 60.0,
    ]
}

/// Summary written to `fig2.json`.
#[derive(Debug, Serialize)]
pub struct DemoSummary {
    pub pattern_peaks: Vec<f64>,
    pub enhancement: Vec<EnhancementRow>,
}

/// Writes `fig2c_trace.csv`, `fig2e_enhancement.csv`, `fig2.json`,
/// `fig2.png` and `fig2.svg` into `dir` (created if missing).
pub fn write_modulation_demo(dir: &Path) -> Result<DemoSummary, LabError> {
    std::fs::create_dir_all(dir).map_err(|source| LabError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let (trace, pattern_peaks) = repeated_patterns();
    let enhancement = enhancement_vs_interval(&default_intervals());
    write_csv_atomic(&dir.join("fig2c_trace.csv"), &trace)?;
    write_csv_atomic(&dir.join("fig2e_enhancement.csv"), &enhancement)?;

    let mut c = Panel::new(
        "C: repeated firing enhances the response",
        "time (s)",
        "activity (normalized)",
    );
    let pts = |f: fn(&TraceRow) -> f64| trace.iter().map(|r| (r.time_s, f(r))).collect();
    c.series.push(Series::new(
        "presynaptic y (x0.05)",
        trace.iter().map(|r| (r.time_s, 0.05 * r.pre_y)).collect(),
        SeriesStyle::Line,
    ));
    c.series.push(Series::new(
        "postsynaptic y",
        pts(|r| r.post_y),
        SeriesStyle::Line,
    ));
    let mut e = Panel::new(
        "E: enhancement decays with the interval",
        "inter-pattern interval (s)",
        "enhancement of 2nd pattern (%)",
    );
    e.series.push(Series::new(
        "2nd / 1st peak - 1",
        enhancement
            .iter()
            .map(|r| (r.interval_s, r.enhancement_pct))
            .collect(),
        SeriesStyle::LineMarkers,
    ));
    let fig = Figure {
        title: Some(
            "Time-history-dependent modulation (tau_m = 1 s, t_d = 2 s, beta = 0.1, k = 40, alpha = 1)"
                .into(),
        ),
        panels: vec![c, e],
        cols: 2,
        panel_size: (720, 460),
        legend: Vec::new(),
    };
    fig.render(&dir.join("fig2"))?;
    let summary = DemoSummary {
        pattern_peaks,
        enhancement,
    };
    write_json_atomic(&dir.join("fig2.json"), &summary)?;
    Ok(summary)
}
