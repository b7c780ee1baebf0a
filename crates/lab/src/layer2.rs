//! The authors' training of sensory layer 2, reproduced (see
//! `docs/training.md`).
//!
//! - [`write_data`]: their synthetic data set (constant inputs per
//!   sequence, labels from the closed-form threshold rules with the
//!   thresholds our controller uses); [`write_data_labelled`] with
//!   [`Labels::Ramp`] labels the same inputs with the hand-set layer's own
//!   ramps instead (what `snsgrasp layer2 data` writes by default);
//! - [`untrained`]: the controller network with sensory layer 2 at the
//!   authors' initialisation (every synapse W = 1, V = 0, b = 0, the 3 x 3
//!   jaw-force synapses and the contact neuron's force inputs, 36 links as
//!   theirs), and tau = 0 in the sensory layers for training;
//! - [`install`]: a trained layer put into the built controller network,
//!   deployment time constants kept;
//! - [`thresholds`], [`label_errors`]: the tables of the closing report.
//!
//! Not here: the training itself (`snsgrasp train`, crate `train`).

use std::path::Path;

use pnp::{ControllerParams, Variant, INPUTS};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use sns::NetworkSpec;

use crate::LabError;
use report::files::write_atomic;

/// The eight neurons of sensory layer 2, s0..s7.
pub const LAYER2: [&str; 8] = [
    "s0_obj_far",
    "s1_obj_off",
    "s2_tgt_far",
    "s3_tgt_off",
    "s4_grip_1",
    "s5_grip_2",
    "s6_grip_3",
    "s7_contact",
];

/// The `--learn` list of the recipe: layer 2's synapses (W, V), biases and
/// the contact neuron's input gains.
pub const LEARN: &str = "synapse.*->s*.w,synapse.*->s*.v,neuron.s*.bias,input.*->s7_contact.gain";

/// Axis ranges of the gripper workspace (m): x, y in [-0.2, 0.2], z in [-1, 0].
const RANGE: [[f64; 2]; 3] = [[-0.2, 0.2], [-0.2, 0.2], [-1.0, 0.0]];

fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    let u = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
    lo + (hi - lo) * u
}

/// A standard normal draw (Box-Muller, one of the pair).
fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1 = 1.0 - uniform(rng, 0.0, 1.0); // (0, 1]
    let u2 = uniform(rng, 0.0, 1.0);
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// How the synthetic data labels a sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Labels {
    /// The authors' labels: 1 above the threshold, else 0.
    Step,
    /// The hand-set layer's steady-state output: clip(steepness (x -
    /// theta), 0, 1), a ramp that starts at the threshold (0 at theta, 1/2 at
    /// theta + 0.5 / steepness), which is what the controller's later layers
    /// were built for.
    Ramp,
}

impl std::str::FromStr for Labels {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "step" => Ok(Labels::Step),
            "ramp" => Ok(Labels::Ramp),
            _ => Err(format!("{s:?} is not a label kind (step or ramp)")),
        }
    }
}

/// One sequence's constant inputs ([`INPUTS`] order) and step labels s0..s7.
pub fn sample(rng: &mut ChaCha8Rng, p: &ControllerParams) -> ([f64; 12], [f64; 8]) {
    sample_labelled(rng, p, Labels::Step)
}

/// One sequence's constant inputs ([`INPUTS`] order) and labels s0..s7 of
/// kind `labels`.
pub fn sample_labelled(
    rng: &mut ChaCha8Rng,
    p: &ControllerParams,
    labels: Labels,
) -> ([f64; 12], [f64; 8]) {
    let g: [f64; 3] = std::array::from_fn(|a| uniform(rng, RANGE[a][0], RANGE[a][1]));
    // Object and target: uniform with p = 0.4, else the gripper position
    // plus noise of std 0.04 or 0.005 x range per axis.
    let near = |rng: &mut ChaCha8Rng| -> [f64; 3] {
        if uniform(rng, 0.0, 1.0) < 0.4 {
            std::array::from_fn(|a| uniform(rng, RANGE[a][0], RANGE[a][1]))
        } else {
            let s = if uniform(rng, 0.0, 1.0) < 0.5 {
                0.04
            } else {
                0.005
            };
            std::array::from_fn(|a| g[a] + s * (RANGE[a][1] - RANGE[a][0]) * normal(rng))
        }
    };
    let (o, t) = (near(rng), near(rng));
    // Jaw forces, one kind per sequence: a third near the per-jaw threshold
    // (std 10 %), a third near a third of the contact threshold (std 30 %,
    // so the total sits near the contact threshold), a third uniform up to
    // 50 N / K_SNS; negative draws are 0.
    let jaw = p.jaw_threshold_n();
    let kind = uniform(rng, 0.0, 3.0);
    let f: [f64; 3] = std::array::from_fn(|_| {
        let v = if kind < 1.0 {
            jaw * (1.0 + 0.1 * normal(rng))
        } else if kind < 2.0 {
            p.contact_threshold_n / 3.0 * (1.0 + 0.3 * normal(rng))
        } else {
            uniform(rng, 0.0, 50.0 / p.k_sns)
        };
        v.max(0.0)
    });
    let l1 = |a: &[f64; 3], b: &[f64; 3]| (0..3).map(|i| (a[i] - b[i]).abs()).sum::<f64>();
    let (d_o, d_t) = (l1(&g, &o), l1(&g, &t));
    let label = |x: f64, theta: f64, steepness: f64| match labels {
        Labels::Step => {
            if x > theta {
                1.0
            } else {
                0.0
            }
        }
        Labels::Ramp => (steepness * (x - theta)).clamp(0.0, 1.0),
    };
    let (m, n) = (p.steep_per_m, p.steep_per_n);
    let labels = [
        label(d_o, p.far_m, m),
        label(d_o, p.near_m, m),
        label(d_t, p.far_m, m),
        label(d_t, p.near_m, m),
        label(f[0], jaw, n),
        label(f[1], jaw, n),
        label(f[2], jaw, n),
        label(f[0] + f[1] + f[2], p.contact_threshold_n, n),
    ];
    (
        [
            g[0], g[1], g[2], o[0], o[1], o[2], t[0], t[1], t[2], f[0], f[1], f[2],
        ],
        labels,
    )
}

/// Writes `sequences` sequences of `steps` constant rows to `path` in the
/// training CSV format (`sequence`, the 12 inputs, `y:s0..` targets; the
/// first row of a sequence has empty targets), with step labels.
pub fn write_data(
    path: &Path,
    sequences: usize,
    steps: usize,
    seed: u64,
    p: &ControllerParams,
) -> Result<(), LabError> {
    write_data_labelled(path, sequences, steps, seed, p, Labels::Step)
}

/// [`write_data`] with labels of kind `labels` (the same inputs for a seed
/// whatever the kind).
pub fn write_data_labelled(
    path: &Path,
    sequences: usize,
    steps: usize,
    seed: u64,
    p: &ControllerParams,
    labels: Labels,
) -> Result<(), LabError> {
    if sequences == 0 || steps < 2 {
        return Err(LabError::Config {
            field: "--sequences/--steps".into(),
            value: format!("{sequences}/{steps}"),
            rule: "at least 1 sequence of at least 2 steps".into(),
        });
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut s = String::from("sequence");
    for i in INPUTS {
        s.push(',');
        s.push_str(i);
    }
    for n in LAYER2 {
        s.push_str(",y:");
        s.push_str(n);
    }
    s.push('\n');
    for q in 0..sequences {
        let (x, y) = sample_labelled(&mut rng, p, labels);
        // The first step has no targets: sensory layer 2 reads layer 1's
        // y_0 then (one synaptic step), not the inputs.
        let mut row = format!("{q}");
        for v in &x {
            row.push(',');
            row.push_str(&v.to_string());
        }
        s.push_str(&row);
        s.push_str(&",".repeat(y.len()));
        s.push('\n');
        for v in &y {
            row.push(',');
            row.push_str(&v.to_string());
        }
        row.push('\n');
        for _ in 1..steps {
            s.push_str(&row);
        }
    }
    Ok(write_atomic(path, s.as_bytes())?)
}

fn is_layer1(name: &str) -> bool {
    name.starts_with("d_g") || name.starts_with("d_o") || name.starts_with("d_t")
}

/// The modulated controller network with sensory layer 2 at the authors'
/// initialisation and tau = 0 for sensory layers 1 and 2 and the force
/// neurons (the authors trained layer 2 with tau = 0).
pub fn untrained(p: &ControllerParams, dt: f64) -> NetworkSpec {
    let mut spec = pnp::build(Variant::Modulated, p);
    spec.dt = Some(dt);
    let l2 = |n: &str| LAYER2.contains(&n);
    for s in &mut spec.synapses {
        if l2(&s.to) {
            s.w = 1.0;
            s.v = 0.0;
        }
    }
    // The cross-jaw force synapses the authors' layer has (3 x 3).
    for i in 0..3 {
        for j in 0..3 {
            if i != j {
                spec.add_synapse(&format!("force_{}", j + 1), LAYER2[4 + i], 1.0, 0.0);
            }
        }
    }
    for inp in &mut spec.inputs {
        if l2(&inp.to) {
            inp.gain = 1.0;
        }
    }
    for n in &mut spec.neurons {
        if l2(&n.name) {
            n.bias = 0.0;
        }
        if l2(&n.name) || is_layer1(&n.name) || n.name.starts_with("force_") {
            n.tau = 0.0;
        }
    }
    spec
}

/// `base` (a built controller network) with sensory layer 2's synapses,
/// input links and biases taken from `trained`; every time constant and
/// everything else stays `base`'s.
pub fn install(trained: &NetworkSpec, mut base: NetworkSpec) -> NetworkSpec {
    let l2 = |n: &str| LAYER2.contains(&n);
    base.synapses.retain(|s| !l2(&s.to));
    base.synapses
        .extend(trained.synapses.iter().filter(|s| l2(&s.to)).cloned());
    base.inputs.retain(|s| !l2(&s.to));
    base.inputs
        .extend(trained.inputs.iter().filter(|s| l2(&s.to)).cloned());
    for n in &mut base.neurons {
        if let Some(t) = trained
            .neurons
            .iter()
            .find(|t| t.name == n.name && l2(&t.name))
        {
            n.bias = t.bias;
        }
    }
    base
}

/// One row of the threshold table: where a layer-2 neuron's output
/// crosses 1/2 when one source alone is active.
#[derive(Debug, Clone, Serialize)]
pub struct ThresholdRow {
    pub neuron: String,
    pub source: String,
    /// Unit of the thresholds (m of L1 distance along the source's axis, or N).
    pub unit: &'static str,
    /// The hand-set threshold parameter theta (`far_m`, `near_m`, the jaw
    /// and contact thresholds): where the hand-set ramp starts.
    pub theta: f64,
    /// The hand-set network's 1/2 crossing (theta + 0.5 / steepness).
    pub hand: f64,
    /// The trained layer's 1/2 crossing.
    pub trained: f64,
    /// Where the trained layer's output leaves 0 (its ramp's start; theta
    /// for the hand-set layer).
    pub trained_start: f64,
    /// (trained_start - theta) / theta, percent.
    pub start_error_pct: f64,
    /// (trained - theta) / theta, percent.
    pub error_pct: f64,
    /// (trained - hand) / hand, percent.
    pub error_vs_crossing_pct: f64,
}

/// Where the steady state of `neuron` driven by `source` alone reaches
/// `level`: with y_src = x / scale, h = (b + w y)/(1 + v y) = c at
/// x = scale (c - b)/(w - c v).
fn crossing(spec: &NetworkSpec, neuron: &str, source: &str, scale: f64, level: f64) -> f64 {
    let b = spec
        .neurons
        .iter()
        .find(|n| n.name == neuron)
        .map_or(0.0, |n| n.bias);
    let (mut w, mut v) = (0.0, 0.0);
    for s in spec
        .synapses
        .iter()
        .filter(|s| s.to == neuron && s.from == source)
    {
        w += s.w;
        v += s.v;
    }
    for i in spec
        .inputs
        .iter()
        .filter(|i| i.to == neuron && i.name == source)
    {
        w += i.gain;
    }
    scale * (level - b) / (w - level * v)
}

/// Thresholds of the hand-set and the trained layer, source by source:
/// s0..s3 on each of their six layer-1 sources (m), s4..s6 on their own
/// jaw's force neuron (N), s7 on each jaw force input (N).
pub fn thresholds(
    hand: &NetworkSpec,
    trained: &NetworkSpec,
    p: &ControllerParams,
) -> Vec<ThresholdRow> {
    let mut rows = Vec::new();
    let theta_of = |neuron: &str| match neuron {
        "s0_obj_far" | "s2_tgt_far" => p.far_m,
        "s1_obj_off" | "s3_tgt_off" => p.near_m,
        "s7_contact" => p.contact_threshold_n,
        _ => p.jaw_threshold_n(),
    };
    let mut push = |neuron: &str, source: String, unit, scale| {
        let (h, t) = (
            crossing(hand, neuron, &source, scale, 0.5),
            crossing(trained, neuron, &source, scale, 0.5),
        );
        let t0 = crossing(trained, neuron, &source, scale, 0.0);
        let theta = theta_of(neuron);
        rows.push(ThresholdRow {
            neuron: neuron.to_string(),
            source,
            unit,
            theta,
            hand: h,
            trained: t,
            trained_start: t0,
            start_error_pct: 100.0 * (t0 - theta) / theta,
            error_pct: 100.0 * (t - theta) / theta,
            error_vs_crossing_pct: 100.0 * (t - h) / h,
        });
    };
    for (k, pair) in ["o", "o", "t", "t"].iter().enumerate() {
        for (a, axis) in ["x", "y", "z"].iter().enumerate() {
            let range = [0.4, 0.4, 1.0][a];
            push(LAYER2[k], format!("d_g{pair}_{axis}"), "m", range);
            push(LAYER2[k], format!("d_{pair}g_{axis}"), "m", range);
        }
    }
    let f_max = p.f_max_n;
    for i in 0..3 {
        push(LAYER2[4 + i], format!("force_{}", i + 1), "N", f_max);
    }
    for i in 0..3 {
        push(LAYER2[7], format!("F{}", i + 1), "N", 1.0);
    }
    rows
}

/// One row of the held-out error table.
#[derive(Debug, Clone, Serialize)]
pub struct LabelError {
    pub neuron: String,
    /// Sequences whose last-step output is on the wrong side of 1/2 (percent).
    pub misclassified_pct: f64,
    /// Mean |y - label| at the last step.
    pub mean_abs_error: f64,
}

/// Steady-state (last step) error per label of `spec` on `data`.
pub fn label_errors(
    spec: &NetworkSpec,
    dt: f64,
    data: &train::Dataset,
) -> Result<Vec<LabelError>, LabError> {
    let net = sns::compile(spec, dt).map_err(|e| LabError::Pnp(pnp::PnpError::Network(e)))?;
    let nt = data.targets.len();
    let (mut wrong, mut abs) = (vec![0usize; nt], vec![0.0; nt]);
    for s in &data.sequences {
        let mut st = net.state();
        let nin = net.input_names().len();
        for t in 0..s.steps {
            net.step(&mut st, &s.x[t * nin..(t + 1) * nin]);
        }
        let last = s.steps - 1;
        for (c, &i) in data.targets.iter().enumerate() {
            let (y, l) = (st.y()[i], s.y[last * nt + c]);
            abs[c] += (y - l).abs();
            if (y > 0.5) != (l > 0.5) {
                wrong[c] += 1;
            }
        }
    }
    let n = data.sequences.len() as f64;
    Ok(data
        .target_names
        .iter()
        .enumerate()
        .map(|(c, name)| LabelError {
            neuron: name.clone(),
            misclassified_pct: 100.0 * wrong[c] as f64 / n,
            mean_abs_error: abs[c] / n,
        })
        .collect())
}
