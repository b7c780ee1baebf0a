//! The hierarchical pick-and-place network, built as one [`NetworkSpec`]
//! from the engine's subnetwork constructors (normalized units, R = 1).
//!
//! Layers (names are the neuron names in files and traces):
//! - sensory layer 1: `d_go_x` ... rectified signed distances gripper-object
//!   and gripper-target per axis (x, y scaled by 1/0.4 m, z by 1/1 m, as the
//!   authors map positions to [0, 1]);
//! - force sensory neurons `force_1..3` (h = F / f_max; the modulated ones);
//! - sensory layer 2: steep thresholds `s0_obj_far`, `s1_obj_off`,
//!   `s2_tgt_far`, `s3_tgt_off`, `s4_grip_1..s6_grip_3`, `s7_contact`;
//! - command layer: the eight phase neurons [`PHASES`];
//! - interneuron layer 1: `i0_to_object`, `i1_to_target`, `i2_lift`,
//!   `i3_close` and, for velocity control, `i4_open`;
//! - interneuron layer 2: gated coordinates `c_obj_x+` ..., and for velocity
//!   control the integrator pair `jaw_int_pos` / `jaw_int_neg`;
//! - motor layer: `motor_x`, `motor_y`, `motor_z`, `motor_jaw`.
//!
//! Nothing here steps the network or reads sensors: see [`crate::Controller`].

use sns::subnet::{self, Source};
use sns::{NetworkSpec, NeuronSpec, PlasticitySpec};

use crate::params::{ControllerParams, Variant};
use crate::stiffness::{PAD_MOTOR, PAD_SCALE_PSI, STIFFEN};

/// The command (phase) neurons, in order N0..N7.
pub const PHASES: [&str; 8] = [
    "n0_pre_grasp",
    "n1_move_to_grasp",
    "n2_grasp",
    "n3_lift",
    "n4_pre_release",
    "n5_move_to_release",
    "n6_release",
    "n7_post_release",
];

/// The network's inputs, in order: gripper, object and target positions
/// (m, gantry frame; z negative downward) and the three jaw forces (N).
pub const INPUTS: [&str; 12] = [
    "gx", "gy", "gz", "ox", "oy", "oz", "tx", "ty", "tz", "F1", "F2", "F3",
];

/// The force sensory neurons (the targets of modulation).
pub const FORCE_NEURONS: [&str; 3] = ["force_1", "force_2", "force_3"];

/// The motor neurons: x, y, z set-points and the jaw closure.
pub const MOTORS: [&str; 4] = ["motor_x", "motor_y", "motor_z", "motor_jaw"];

/// One layer of the controller (the paper's Fig. 3): its name and the
/// prefixes of the names of its neurons, as [`build`] names them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layer {
    pub name: &'static str,
    pub prefixes: &'static [&'static str],
}

/// The controller's layers from the inputs to the motors, in the order of
/// the paper's Fig. 3 (A sensory, B command, C interneurons, D motor); the
/// inputs ([`INPUTS`]) come before the first.
pub const LAYERS: [Layer; 7] = [
    Layer {
        name: "sensory layer 1",
        prefixes: &["d_"],
    },
    Layer {
        name: "force sensory neurons",
        prefixes: &["force_"],
    },
    Layer {
        name: "sensory layer 2",
        prefixes: &[
            "s0_", "s1_", "s2_", "s3_", "s4_", "s5_", "s6_", "s7_", "s8_",
        ],
    },
    Layer {
        name: "command (phase) neurons",
        prefixes: &["n0_", "n1_", "n2_", "n3_", "n4_", "n5_", "n6_", "n7_"],
    },
    Layer {
        name: "interneuron layer 1",
        prefixes: &[
            "i0_", "i1_", "i2_", "i3_", "i4_", "i5_", "i6_", "i7_", "i8_", "i9_",
        ],
    },
    Layer {
        name: "interneuron layer 2",
        prefixes: &["c_", "jaw_int_"],
    },
    Layer {
        name: "motor layer",
        prefixes: &["motor_"],
    },
];

/// The controller's layers ([`LAYERS`]).
pub fn layers() -> &'static [Layer] {
    &LAYERS
}

/// The index in [`LAYERS`] of the neuron called `name`, `None` for a name
/// the controller's build does not use.
pub fn layer_of(name: &str) -> Option<usize> {
    LAYERS
        .iter()
        .position(|l| l.prefixes.iter().any(|p| name.starts_with(p)))
}

/// Position range of sensory layer 1 per axis (m): x, y in [-0.2, 0.2], z in [0, -1].
const AXIS_RANGE_M: [f64; 3] = [0.4, 0.4, -1.0];
/// Range of the signed coordinate neurons of interneuron layer 2 (m).
const COORD_RANGE_M: [f64; 3] = [0.2, 0.2, -1.0];
/// Full scale of the jaw motor neuron (m of closure at y = 1).
pub const JAW_SCALE_M: f64 = 0.1;

const AXES: [&str; 3] = ["x", "y", "z"];

/// Builds the controller network of `variant` with `p`.
pub fn build(variant: Variant, p: &ControllerParams) -> NetworkSpec {
    let mut spec = NetworkSpec::default();
    spec.modulation.tau_m = p.tau_m;
    spec.modulation.delay = p.delay;
    spec.modulation.beta = p.beta;
    sensory_layer_1(&mut spec, p);
    sensory_layer_2(&mut spec, variant, p);
    command_layer(&mut spec, variant, p);
    interneurons(&mut spec, variant, p);
    motor_layer(&mut spec, variant, p);
    match variant {
        Variant::Plastic => experience(&mut spec, p),
        Variant::Stiffness => pad_pressure(&mut spec, p),
        Variant::Touch => crate::touch::touch_layer(&mut spec, p, PHASES[2]),
        _ => {}
    }
    order_inputs(&mut spec);
    spec
}

/// The plastic controller's experience neurons (interneuron layer 1).
pub const EXPERIENCE: [&str; 3] = ["i5_lift_memory", "i6_failure", "i7_placed"];
/// Time constant of the lift memory (s): how long a lift is remembered.
pub const LIFT_MEMORY_TAU_S: f64 = 0.5;
/// Time constant of the eligibility traces of the plastic rules (s).
pub const ELIGIBILITY_TAU_S: f64 = 1.0;
/// Bounds of the learned tau_grasp (s).
pub const TAU_GRASP_BOUNDS_S: [f64; 2] = [2.5, 4.5];

/// The neurons and rules that learn k and tau_grasp from experience
/// (docs/controller.md, "The plastic controller"):
/// - `i5_lift_memory` follows the lift neuron N3 with a 0.5 s lag, so it
///   is still up just after a lift ends;
/// - `i6_failure` fires when the controller goes back to approaching the
///   box (N0 or N1) while the lift is remembered: the box slipped;
/// - `i7_placed` follows the release neuron N6: a box carried to the target.
///
/// k of the three force neurons (one value, tied) is raised by the failure
/// neuron, gated by an eligibility trace of the lift's activity; tau_grasp
/// of the integrator pair (tied) is raised by a placed box and lowered by a
/// failure, gated by a trace of the force neuron's output (the grip reached).
fn experience(spec: &mut NetworkSpec, p: &ControllerParams) {
    let [memory, failure, placed] = EXPERIENCE;
    failed_lift(spec, p);
    spec.add_neuron(NeuronSpec::new(placed, p.tau_command));
    subnet::transmission(spec, PHASES[6], placed, 1.0);
    let mut k = PlasticitySpec::neuron(
        "k",
        FORCE_NEURONS[0],
        failure,
        p.eta_k,
        ELIGIBILITY_TAU_S,
        0.0,
        p.k_max,
    );
    k.name = Some("k".into());
    k.tied = FORCE_NEURONS[1..].iter().map(|n| n.to_string()).collect();
    k.post = Some(memory.into());
    spec.plasticity.push(k);
    let mut tau = PlasticitySpec::neuron(
        "tau",
        "jaw_int_pos",
        placed,
        p.eta_tau,
        ELIGIBILITY_TAU_S,
        TAU_GRASP_BOUNDS_S[0].min(p.tau_grasp),
        TAU_GRASP_BOUNDS_S[1].max(p.tau_grasp),
    );
    tau.name = Some("tau_grasp".into());
    tau.tied = vec!["jaw_int_neg".into()];
    tau.down = Some(failure.into());
    tau.post = Some(FORCE_NEURONS[0].into());
    spec.plasticity.push(tau);
}

/// The failed-lift detector (interneuron layer 1): `i5_lift_memory`
/// follows the lift neuron N3 with a 0.5 s lag, and `i6_failure` fires
/// when the controller goes back to approaching the box (N0 or N1) while
/// the lift is remembered: the box slipped. The plastic controller learns
/// from it, the stiffness controller stiffens its pads on it.
pub(crate) fn failed_lift(spec: &mut NetworkSpec, p: &ControllerParams) {
    let [memory, failure, _] = EXPERIENCE;
    spec.add_neuron(NeuronSpec::new(memory, LIFT_MEMORY_TAU_S));
    subnet::transmission(spec, PHASES[3], memory, 1.0);
    // Fires (output 1) at N0 + N1 + memory >= 1.5, silent below 1.25.
    subnet::threshold(
        spec,
        failure,
        p.tau_command,
        1.25,
        4.0,
        &[
            (Source::Neuron(PHASES[0]), 1.0),
            (Source::Neuron(PHASES[1]), 1.0),
            (Source::Neuron(memory), 1.0),
        ],
    );
}

/// Adds the failed-lift detector, the memory `i8_stiffen` (a neuron that
/// excites itself with weight 1, so it integrates the failure neuron with
/// time constant `tau_stiffen` and holds what it reached, between 0 and 1)
/// and `motor_pad` (tau 0): h = (pad_soft_psi + (pad_stiff_psi -
/// pad_soft_psi) y(i8_stiffen)) / [`PAD_SCALE_PSI`](crate::stiffness::PAD_SCALE_PSI).
pub(crate) fn pad_pressure(spec: &mut NetworkSpec, p: &ControllerParams) {
    failed_lift(spec, p);
    let failure = EXPERIENCE[1];
    spec.add_neuron(NeuronSpec::new(STIFFEN, p.tau_stiffen));
    subnet::transmission(spec, STIFFEN, STIFFEN, 1.0);
    subnet::transmission(spec, failure, STIFFEN, 1.0);
    spec.add_neuron(NeuronSpec::new(PAD_MOTOR, 0.0).bias(p.pad_soft_psi / PAD_SCALE_PSI));
    subnet::transmission(
        spec,
        STIFFEN,
        PAD_MOTOR,
        (p.pad_stiff_psi - p.pad_soft_psi) / PAD_SCALE_PSI,
    );
}

/// Orders the input entries of `spec` so that its input names, in order
/// of first appearance, are [`INPUTS`]: in the built network, in its file
/// and in the compiled `Network`, one order everywhere, the order of
/// `inputs.csv`. An entry is moved only to list its input before a later
/// one: when an input appears before one of [`INPUTS`] that precedes it,
/// that one's first entry is moved just before it. So the file's entries
/// stay grouped by layer, each neuron keeps its inputs, and since the step
/// sums a neuron's inputs in column order, which the build's order already
/// follows (gripper before object before target, `F1` before `F2`), no
/// simulated number changes. Names not in [`INPUTS`] keep their place.
pub fn order_inputs(spec: &mut NetworkSpec) {
    let rank = |n: &str| INPUTS.iter().position(|m| *m == n);
    let old = std::mem::take(&mut spec.inputs);
    let mut moved = vec![false; old.len()];
    let mut seen: Vec<&str> = Vec::new();
    let mut out = Vec::with_capacity(old.len());
    for i in 0..old.len() {
        if moved[i] {
            continue;
        }
        let name = old[i].name.as_str();
        if let (false, Some(r)) = (seen.contains(&name), rank(name)) {
            for &earlier in &INPUTS[..r] {
                let first = (i + 1..old.len()).find(|&j| !moved[j] && old[j].name == earlier);
                if let (false, Some(j)) = (seen.contains(&earlier), first) {
                    moved[j] = true;
                    out.push(old[j].clone());
                    seen.push(earlier);
                }
            }
        }
        if !seen.contains(&name) {
            seen.push(name);
        }
        out.push(old[i].clone());
    }
    spec.inputs = out;
}

fn sensory_layer_1(spec: &mut NetworkSpec, p: &ControllerParams) {
    for (a, axis) in AXES.iter().enumerate() {
        let gain = 1.0 / AXIS_RANGE_M[a];
        let g = format!("g{axis}");
        for (pair, other) in [("o", format!("o{axis}")), ("t", format!("t{axis}"))] {
            // (g - other)+ and (other - g)+, each h = gain (difference).
            let plus = format!("d_g{pair}_{axis}");
            let minus = format!("d_{pair}g_{axis}");
            spec.add_neuron(NeuronSpec::new(&plus, p.tau_perceptor));
            spec.add_neuron(NeuronSpec::new(&minus, p.tau_perceptor));
            spec.add_input(&g, &plus, gain);
            spec.add_input(&other, &plus, -gain);
            spec.add_input(&g, &minus, -gain);
            spec.add_input(&other, &minus, gain);
        }
    }
}

/// L1 distance (m) from sensory layer 1, as threshold sources.
fn l1_sources(pair: &str) -> Vec<(String, f64)> {
    let mut v = Vec::new();
    for (a, axis) in AXES.iter().enumerate() {
        let range = AXIS_RANGE_M[a].abs();
        v.push((format!("d_g{pair}_{axis}"), range));
        v.push((format!("d_{pair}g_{axis}"), range));
    }
    v
}

fn sensory_layer_2(spec: &mut NetworkSpec, variant: Variant, p: &ControllerParams) {
    // The gripper starts far from object and target: the distance
    // thresholds start at 1 (h_0 = 1), as their inputs will have them.
    let dist = |spec: &mut NetworkSpec, name: &str, pair: &str, theta: f64| {
        let src = l1_sources(pair);
        let sources: Vec<(Source<'_>, f64)> =
            src.iter().map(|(n, w)| (Source::Neuron(n), *w)).collect();
        subnet::threshold(spec, name, p.tau_perceptor, theta, p.steep_per_m, &sources);
        if let Some(n) = spec.neuron_mut(name) {
            n.init = 1.0;
        }
    };
    dist(spec, "s0_obj_far", "o", p.far_m);
    dist(spec, "s1_obj_off", "o", p.near_m);
    dist(spec, "s2_tgt_far", "t", p.far_m);
    dist(spec, "s3_tgt_off", "t", p.near_m);
    // Force sensory neurons: h = F / f_max, divided by (1 + k a) when modulated.
    let k = match variant {
        Variant::Modulated | Variant::Stiffness | Variant::Touch => p.k,
        Variant::Plastic => p.k_start,
        _ => 0.0,
    };
    for (i, f) in FORCE_NEURONS.iter().enumerate() {
        spec.add_neuron(NeuronSpec::new(*f, p.tau_force).modulated(k, -1));
        spec.add_input(&format!("F{}", i + 1), f, 1.0 / p.f_max_n);
    }
    // s4..s6: jaw i's (perceived) force above the threshold.
    for (i, f) in FORCE_NEURONS.iter().enumerate() {
        subnet::threshold(
            spec,
            &format!("s{}_grip_{}", i + 4, i + 1),
            p.tau_force,
            p.jaw_threshold_n(),
            p.steep_per_n,
            &[(Source::Neuron(f), p.f_max_n)],
        );
    }
    // s7: total measured force above the contact threshold (not modulated).
    subnet::threshold(
        spec,
        "s7_contact",
        p.tau_force,
        p.contact_threshold_n,
        p.steep_per_n,
        &[
            (Source::Input("F1"), 1.0),
            (Source::Input("F2"), 1.0),
            (Source::Input("F3"), 1.0),
        ],
    );
}

fn command_layer(spec: &mut NetworkSpec, variant: Variant, p: &ControllerParams) {
    // Drives (docs/controller.md): bias + sum w s.
    let drives: [(f64, &[(&str, f64)]); 8] = [
        (
            -1.0,
            &[
                ("s0_obj_far", 1.0),
                ("s2_tgt_far", 1.0),
                ("s7_contact", -1.0),
            ],
        ),
        (
            0.0,
            &[
                ("s0_obj_far", -1.0),
                ("s1_obj_off", 1.0),
                ("s7_contact", -1.0),
            ],
        ),
        (
            3.0,
            &[
                ("s1_obj_off", -3.0),
                ("s4_grip_1", -1.0),
                ("s5_grip_2", -1.0),
                ("s6_grip_3", -1.0),
            ],
        ),
        (0.0, &[("s7_contact", 1.0), ("s0_obj_far", -1.0)]),
        (
            -2.0,
            &[
                ("s0_obj_far", 1.0),
                ("s2_tgt_far", 1.0),
                ("s7_contact", 1.0),
            ],
        ),
        (
            -1.0,
            &[
                ("s2_tgt_far", -1.0),
                ("s3_tgt_off", 1.0),
                ("s7_contact", 1.0),
            ],
        ),
        (0.0, &[("s7_contact", 1.0), ("s3_tgt_off", -1.0)]),
        (1.0, &[("s2_tgt_far", -1.0), ("s7_contact", -1.0)]),
    ];
    for (i, (bias, inputs)) in drives.iter().enumerate() {
        // Initial states of the authors' network (N1 = N7 = -1), and the
        // gripper starts far from the object: N0 (pre-grasp) starts at 1.
        let init = match i {
            0 => 1.0,
            1 | 7 => -1.0,
            _ => 0.0,
        };
        spec.add_neuron(
            NeuronSpec::new(PHASES[i], p.tau_command)
                .bias(*bias)
                .init(init),
        );
        for (from, w) in inputs.iter() {
            subnet::transmission(spec, from, PHASES[i], *w);
        }
    }
    // Position control: lift waits for the grasp to end (N2 inhibits N3).
    // (The authors' code has this synapse in the velocity networks too; it
    // belongs to position control only: velocity control's grasp ends when
    // the force neurons fire. See docs/controller.md.)
    if variant == Variant::Position {
        subnet::transmission(spec, PHASES[2], PHASES[3], -1.0);
    }
}

/// An interneuron of layer 1: name, tau (s), h_0, and (phase index, weight) inputs.
type Interneuron = (&'static str, f64, f64, Vec<(usize, f64)>);

fn interneurons(spec: &mut NetworkSpec, variant: Variant, p: &ControllerParams) {
    let velocity = variant != Variant::Position;
    let layer1: Vec<Interneuron> = {
        let mut v = vec![
            (
                "i0_to_object",
                p.tau_layer,
                1.0,
                (0..4).map(|n| (n, 1.0)).collect(),
            ),
            (
                "i1_to_target",
                p.tau_layer,
                -1.0,
                (4..8).map(|n| (n, 1.0)).collect(),
            ),
            (
                "i2_lift",
                p.tau_layer,
                0.0,
                vec![(0, 0.5), (3, 1.0), (4, 0.5), (7, 1.0)],
            ),
        ];
        if velocity {
            v.push(("i3_close", 0.0, 0.0, vec![(2, 1.0)]));
            v.push(("i4_open", 0.0, 0.0, vec![(1, 1.0), (6, 1.0), (7, 1.0)]));
        } else {
            v.push(("i3_close", 0.0, 0.0, (2..6).map(|n| (n, 1.0)).collect()));
        }
        v
    };
    for (name, tau, init, from) in layer1 {
        spec.add_neuron(NeuronSpec::new(name, tau).init(init));
        for (n, w) in from {
            subnet::transmission(spec, PHASES[n], name, w);
        }
    }
    // Interneuron layer 2: signed coordinates, the object's gated off by
    // "to target" and the target's by "to object".
    for (a, axis) in AXES.iter().enumerate() {
        let gain = 1.0 / COORD_RANGE_M[a];
        let signs: &[(&str, f64)] = if a < 2 {
            &[("+", 1.0), ("-", -1.0)]
        } else {
            &[("", 1.0)]
        };
        for (what, gate) in [("obj", "i1_to_target"), ("tgt", "i0_to_object")] {
            let input = format!("{}{axis}", &what[..1]);
            for (sign, s) in signs {
                let name = format!("c_{what}_{axis}{sign}");
                spec.add_neuron(NeuronSpec::new(&name, p.tau_layer));
                spec.add_input(&input, &name, s * gain);
                subnet::transmission(spec, gate, &name, -1.0);
            }
        }
    }
    if velocity {
        let int = subnet::integrator(spec, "jaw_int", p.tau_grasp, 0.0);
        subnet::transmission(spec, "i3_close", &int.pos, 1.0);
        // Open = reset both neurons to their initial 1/2 (conductance synapses
        // with reversal 1/2): every attempt starts from the same open closure.
        for n in [&int.pos, &int.neg] {
            spec.add_synapse("i4_open", n, 0.5 * p.open_gain, p.open_gain);
        }
    }
}

fn motor_layer(spec: &mut NetworkSpec, variant: Variant, p: &ControllerParams) {
    // x, y: h = 1/2 + 1/2 (obj+ - obj- + tgt+ - tgt-), set-point 0.4 h - 0.2 m.
    for axis in ["x", "y"] {
        let m = format!("motor_{axis}");
        spec.add_neuron(NeuronSpec::new(&m, p.tau_layer).bias(0.5).init(0.5));
        for what in ["obj", "tgt"] {
            subnet::transmission(spec, &format!("c_{what}_{axis}+"), &m, 0.5);
            subnet::transmission(spec, &format!("c_{what}_{axis}-"), &m, -0.5);
        }
    }
    // z: h = obj_z + tgt_z - lift, set-point -h m.
    spec.add_neuron(NeuronSpec::new("motor_z", p.tau_layer));
    subnet::transmission(spec, "c_obj_z", "motor_z", 1.0);
    subnet::transmission(spec, "c_tgt_z", "motor_z", 1.0);
    subnet::transmission(spec, "i2_lift", "motor_z", -p.lift_m);
    // Jaw: closure 0.1 y m.
    spec.add_neuron(NeuronSpec::new("motor_jaw", 0.0));
    match variant {
        Variant::Position => subnet::transmission(spec, "i3_close", "motor_jaw", 1.0),
        Variant::Velocity
        | Variant::Modulated
        | Variant::Plastic
        | Variant::Stiffness
        | Variant::Touch => subnet::subtraction(spec, "jaw_int_pos", "jaw_int_neg", "motor_jaw"),
    }
    // The modulatory links: lift -> force neurons (present in every
    // velocity network; k = 0 makes them inert in the baseline).
    if variant != Variant::Position {
        for f in FORCE_NEURONS {
            spec.add_modulatory(PHASES[3], f, 1.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every neuron of every variant is in one layer, and every synapse
    /// runs from a layer to the same or a later one (the modulatory links
    /// run back, from the command layer to the force neurons).
    #[test]
    fn every_neuron_has_a_layer_and_synapses_run_forward() {
        for variant in Variant::EVERY {
            let spec = build(variant, &ControllerParams::default());
            for n in &spec.neurons {
                let hits = LAYERS
                    .iter()
                    .filter(|l| l.prefixes.iter().any(|p| n.name.starts_with(p)))
                    .count();
                assert_eq!(hits, 1, "{variant:?}: {}", n.name);
            }
            for s in &spec.synapses {
                let (a, b) = (layer_of(&s.from), layer_of(&s.to));
                assert!(a <= b, "{variant:?}: {} -> {}", s.from, s.to);
            }
            for m in &spec.modulatory {
                assert_eq!(layer_of(&m.from), Some(3), "{}", m.from);
                assert_eq!(layer_of(&m.to), Some(1), "{}", m.to);
            }
            assert_eq!(layer_of("motor_jaw"), Some(LAYERS.len() - 1));
            assert_eq!(layer_of("gx"), None);
        }
    }
}
