//! Gradients through electrical synapses (plain and rectified) and gated
//! ion channels (persistent sodium; a channel with three gates and
//! powers): against central finite differences, every kernel and tape
//! alike, the forward pass the engine's step bit for bit (also after an
//! in-place update), a fit that recovers the truth, and the refusals of
//! what has no gradient.

mod common;
use common::{finite_difference, Rng};
use sns::{ChannelSpec, GateSpec, NetworkSpec, NeuronSpec};
use train::engine::Engine;
use train::grad::{accumulate_with, gradient, loss, Gradient, Kernel, Need};
use train::params::{all_params, get, set};
use train::{Dataset, FitParams, Model, ParamSet, Sequence};

const DT: f64 = 0.002;

/// Tutorial 8's persistent-sodium gates in normalized units.
fn nap(g: f64) -> ChannelSpec {
    ChannelSpec::persistent_sodium(
        g,
        5.5,
        GateSpec::new(1.0, 1.0, 1.0),
        GateSpec::new(0.5, -1.0, 0.0).tau_max(0.3),
    )
}

/// Four neurons: n0 and n1 joined by a plain electrical synapse, n1 -> n2
/// a rectified one, persistent sodium on n2 (default gate start), a
/// three-gate channel with powers on n3 (b with an explicit start, c at
/// its steady state), chemical synapses, a tau = 0 neuron, n4 without
/// channels or electrical synapses, two inputs.
fn net() -> NetworkSpec {
    let mut spec = NetworkSpec {
        dt: Some(DT),
        ..NetworkSpec::default()
    };
    for (i, tau) in [0.02, 0.03, 0.025, 0.0, 0.04].into_iter().enumerate() {
        spec.add_neuron(
            NeuronSpec::new(format!("n{i}"), tau)
                .bias(0.1 + 0.05 * i as f64)
                .init(0.2 + 0.1 * i as f64),
        );
    }
    spec.neurons[2].bias = 0.0;
    spec.neurons[2].channels.push(nap(0.3));
    let mut a = GateSpec::new(1.2, 2.0, 0.4);
    a.pow = 2.0;
    let mut b = GateSpec::new(0.7, -1.5, 0.2).tau_max(0.05);
    b.init = Some(0.6);
    let mut c = GateSpec::new(0.9, 1.0, 0.5).tau_max(0.08);
    c.pow = 1.5;
    spec.neurons[3].channels.push(ChannelSpec {
        g: 0.4,
        e: -0.3,
        a: Some(a),
        b: Some(b),
        c: Some(c),
    });
    spec.add_electrical("n0", "n1", 0.4, false);
    spec.add_electrical("n1", "n2", 0.6, true);
    spec.add_synapse("n2", "n3", 0.5, 0.3);
    spec.add_synapse("n3", "n0", -0.3, 0.0);
    spec.add_synapse("n1", "n3", 0.2, 0.0);
    spec.add_synapse("n3", "n4", 0.7, 0.0);
    spec.add_synapse("n4", "n1", 0.3, 0.0);
    spec.add_input("x0", "n0", 0.8);
    spec.add_input("x0", "n1", 1.2);
    spec.add_input("x1", "n2", 0.5);
    spec.add_input("x1", "n3", 0.3);
    spec
}

/// Inputs stepping every 9 steps; targets on `targets` (every 5th cell
/// unscored), or the network's own outputs with `truth`.
fn data(seed: u64, spec: &NetworkSpec, lens: &[usize], truth: Option<&NetworkSpec>) -> Dataset {
    let mut r = Rng(seed);
    let targets = [1usize, 2, 3];
    let nin = spec.input_names().len();
    let sequences = lens
        .iter()
        .enumerate()
        .map(|(s, &steps)| {
            let (mut x, mut cur) = (Vec::new(), vec![0.0; nin]);
            for t in 0..steps {
                if t % 9 == 0 {
                    cur.iter_mut().for_each(|c| *c = 0.8 * r.next());
                }
                x.extend_from_slice(&cur);
            }
            let y = match truth {
                Some(t) => outputs(t, &x, steps, &targets),
                None => (0..steps * targets.len())
                    .map(|c| if c % 5 == 3 { f64::NAN } else { r.next() })
                    .collect(),
            };
            Sequence {
                label: format!("s{s}"),
                steps,
                x,
                y,
            }
        })
        .collect();
    Dataset {
        targets: targets.to_vec(),
        target_names: targets.iter().map(|&i| format!("n{i}")).collect(),
        sequences,
    }
}

/// The outputs of `targets` stepped by sns alone, one state.
fn outputs(spec: &NetworkSpec, x: &[f64], steps: usize, targets: &[usize]) -> Vec<f64> {
    let net = sns::compile(spec, DT).unwrap();
    let mut s = net.state();
    let nin = net.input_names().len();
    let mut y = Vec::new();
    for t in 0..steps {
        net.step(&mut s, &x[t * nin..(t + 1) * nin]);
        y.extend(targets.iter().map(|&i| s.y()[i]));
    }
    y
}

fn loss_at(spec: &NetworkSpec, d: &Dataset) -> f64 {
    loss(
        &Engine::build(spec, DT).unwrap(),
        &Model::new(spec, DT).unwrap(),
        d,
    )
}

/// The network of [`net`] stepped by forward Euler (every tau > 0).
fn net_forward_euler() -> NetworkSpec {
    let mut spec = net();
    spec.neurons[3].tau = 0.01;
    spec.integrator = sns::Integrator::ForwardEuler;
    spec
}

#[test]
fn gated_gradients_match_central_finite_differences() {
    check_against_finite_differences(&net());
}

#[test]
fn forward_euler_gradients_match_central_finite_differences() {
    check_against_finite_differences(&net_forward_euler());
}

fn check_against_finite_differences(spec: &NetworkSpec) {
    let spec = spec.clone();
    let model = Model::new(&spec, DT).unwrap();
    let engine = Engine::build(&spec, DT).unwrap();
    let d = data(5, &spec, &[70, 51, 33], None);
    let all = all_params(&model);
    let ids: Vec<_> = all.iter().map(|p| p.0).collect();
    let (_, grad) = gradient(&engine, &model, &d, &ids);
    let (mut checked, mut skipped) = (Vec::new(), 0);
    for ((id, name), &g) in all.iter().zip(&grad) {
        let p0 = get(&model, *id);
        let at = |e: f64| {
            let (mut m, mut s) = (model.clone(), spec.clone());
            set(&mut m, &mut s, *id, p0 + e);
            loss_at(&s, &d)
        };
        // A clip or a rectified synapse switching within the step shows as
        // disagreeing differences.
        let Some(fdv) = finite_difference(*id, p0, at) else {
            skipped += 1;
            eprintln!("skipped {name}");
            continue;
        };
        let err = (g - fdv).abs();
        assert!(
            err <= 1e-6 * g.abs().max(fdv.abs()) + 1e-10,
            "{name}: analytic {g:e}, finite differences {fdv:e}"
        );
        checked.push(name.as_str());
    }
    eprintln!("{} matched, {skipped} skipped", checked.len());
    // Every gated value is checked, not skipped, and moves the loss.
    for name in [
        "electrical.n0->n1.g",
        "electrical.n1->n2.g",
        "neuron.n2.channel1.g",
        "neuron.n2.channel1.e",
        "neuron.n2.channel1.a.k",
        "neuron.n2.channel1.a.slope",
        "neuron.n2.channel1.a.e",
        "neuron.n2.channel1.b.k",
        "neuron.n2.channel1.b.slope",
        "neuron.n2.channel1.b.e",
        "neuron.n2.channel1.b.tau_max",
        "neuron.n3.channel1.g",
        "neuron.n3.channel1.a.slope",
        "neuron.n3.channel1.b.e",
        "neuron.n3.channel1.b.tau_max",
        "neuron.n3.channel1.c.k",
        "neuron.n3.channel1.c.slope",
        "neuron.n3.channel1.c.tau_max",
        "neuron.n1.tau",
        "neuron.n2.bias",
        "synapse.n2->n3.v",
        "input.x1->n2.gain",
        "neuron.n4.tau",
        "synapse.n3->n4.w",
    ] {
        assert!(checked.contains(&name), "{name} not checked");
        let i = all.iter().position(|p| p.1 == name).unwrap();
        assert!(grad[i].abs() > 1e-9, "{name}: gradient {}", grad[i]);
    }
    assert!(skipped * 10 < checked.len(), "{skipped} skipped");
}

#[test]
fn the_rectified_synapse_switches_during_the_data() {
    // The check above only means something for the rectified synapse if
    // it conducts at some steps and not at others.
    let spec = net();
    let d = data(5, &spec, &[70], None);
    let net = sns::compile(&spec, DT).unwrap();
    let mut s = net.state();
    let (mut on, mut off) = (0, 0);
    for t in 0..70 {
        if s.h()[1] > s.h()[2] {
            on += 1
        } else {
            off += 1
        }
        net.step(&mut s, &d.sequences[0].x[t * 2..(t + 1) * 2]);
    }
    assert!(on > 5 && off > 5, "conducting {on} steps, not {off}");
}

#[test]
fn every_kernel_and_tape_gives_the_same_gated_bits() {
    same_bits(&net());
    same_bits(&net_forward_euler());
}

fn same_bits(spec: &NetworkSpec) {
    let spec = spec.clone();
    let model = Model::new(&spec, DT).unwrap();
    let engine = Engine::build(&spec, DT).unwrap();
    let lens: Vec<usize> = (0..37).map(|s| 20 + (s * 7) % 23).collect();
    let d = data(8, &spec, &lens, None);
    let seqs: Vec<usize> = (0..lens.len()).collect();
    let need = Some(Need::ALL);
    let mut whole = Gradient::zeros(&model);
    accumulate_with(
        Kernel::Portable,
        &engine,
        &model,
        &d,
        &seqs,
        &mut whole,
        need,
        usize::MAX,
    );
    assert!(whole
        .electrical
        .iter()
        .chain(&whole.channel)
        .any(|&g| g != 0.0));
    for k in [Kernel::Portable, Kernel::Avx512] {
        if !k.is_supported() {
            continue;
        }
        for tape in [0, usize::MAX] {
            let mut g = Gradient::zeros(&model);
            accumulate_with(k, &engine, &model, &d, &seqs, &mut g, need, tape);
            assert_eq!(g, whole, "{k:?}, tape {tape}");
        }
    }
}

#[test]
fn the_forward_pass_is_the_engines_step_bit_for_bit() {
    let spec = net();
    let d = data(3, &spec, &[60, 60], None);
    let nin = 2;
    // Train's forward pass steps a batch; each state gets the bits of sns
    // stepping it alone.
    let same = |spec: &NetworkSpec, engine: &Engine| {
        let mut b = engine.batch(2);
        let want: Vec<Vec<f64>> = d
            .sequences
            .iter()
            .map(|s| outputs(spec, &s.x, s.steps, &[0, 1, 2, 3, 4]))
            .collect();
        for t in 0..60 {
            let x: Vec<f64> = d
                .sequences
                .iter()
                .flat_map(|s| s.x[t * nin..(t + 1) * nin].to_vec())
                .collect();
            engine.step(&mut b, &x);
            for (k, want) in want.iter().enumerate() {
                for i in 0..5 {
                    let (got, w) = (engine.y(&b)[i * 2 + k], want[t * 5 + i]);
                    assert_eq!(got.to_bits(), w.to_bits(), "step {t}, state {k}, n{i}");
                }
            }
        }
        want
    };
    let mut model = Model::new(&spec, DT).unwrap();
    let mut engine = Engine::build(&spec, DT).unwrap();
    let before = same(&spec, &engine);
    // After an in-place update of every gated value (the slow gates
    // without init start at the new z_inf(h_0)) the engine steps as a
    // network compiled from the updated file.
    let mut spec2 = spec.clone();
    for (id, name) in all_params(&model) {
        if name.starts_with("electrical") || name.contains(".channel") {
            let v = get(&model, id);
            set(&mut model, &mut spec2, id, v * 1.1 + 0.01);
        }
    }
    engine.update(&model).unwrap();
    let after = same(&spec2, &engine);
    assert_ne!(before, after);
}

#[test]
fn a_fit_recovers_the_electrical_and_channel_conductances() {
    let truth = net();
    let mut student = truth.clone();
    student.electrical[0].g = 0.25;
    student.neurons[2].channels[0].g = 0.45;
    let d = data(21, &truth, &[80; 6], Some(&truth));
    let model = Model::new(&student, DT).unwrap();
    let learn = ParamSet::select(&model, "electrical.n0->n1.g,neuron.n2.channel1.g").unwrap();
    let before = loss_at(&student, &d);
    let params = FitParams {
        epochs: 200,
        batch: 3,
        lr: 0.01,
        lr_decay: 0.985,
        ..FitParams::default()
    };
    train::train(&mut student, DT, &learn, &d, None, &params, |_| {}).unwrap();
    let after = loss_at(&student, &d);
    let (ge, gc) = (student.electrical[0].g, student.neurons[2].channels[0].g);
    assert!(
        (ge - 0.4).abs() < 1e-3 && (gc - 0.3).abs() < 1e-3,
        "electrical g {ge} (truth 0.4), channel g {gc} (truth 0.3); loss {before:e} -> {after:e}"
    );
    assert!(after * 1e3 < before, "loss {before:e} -> {after:e}");
}

#[test]
fn ids_name_every_gated_value() {
    let mut spec = net();
    spec.add_electrical("n0", "n1", 0.1, true);
    let model = Model::new(&spec, DT).unwrap();
    let names: Vec<String> = all_params(&model).into_iter().map(|p| p.1).collect();
    for want in [
        "electrical.n0->n1#1.g",
        "electrical.n0->n1#2.g",
        "electrical.n1->n2.g",
        "neuron.n2.channel1.a.e",
        "neuron.n2.channel1.b.tau_max",
        "neuron.n3.channel1.c.k",
    ] {
        assert!(names.iter().any(|n| n == want), "{want} missing: {names:?}");
    }
    assert!(!names.iter().any(|n| n.ends_with(".a.tau_max")));
    // An update out of range is projected back into the format's range.
    let learn = ParamSet::select(&model, "electrical.*,neuron.n3.channel1.c.k").unwrap();
    let (mut m, mut s) = (model.clone(), spec.clone());
    let mut v = vec![-1.0; learn.len()];
    learn.assign(&mut m, &mut s, &mut v);
    assert!(v[..3].iter().all(|&g| g == 0.0) && v[3] > 0.0, "{v:?}");
    sns::compile(&s, DT).unwrap();
}

#[test]
fn spiking_networks_are_refused_by_name_with_the_reason() {
    let mut spec = net();
    spec.electrical.clear();
    for n in &mut spec.neurons {
        n.channels.clear();
    }
    spec.neurons[1].spike = Some(sns::SpikeSpec::new(0.5, 0.01));
    spec.neurons[2].spike = Some(sns::SpikeSpec::new(0.5, 0.01));
    let e = Model::new(&spec, DT).unwrap_err().to_string();
    assert!(
        e.starts_with("spiking neuron \"n1\", spiking neuron \"n2\" are not differentiable: a spike is a jump"),
        "{e}"
    );
    assert!(e.contains("cannot pass through spike events"), "{e}");
    spec.neurons[2].spike = None;
    spec.add_spiking_synapse("n1", "n3", 0.5, 1.0, 0.01, 0);
    let e = Model::new(&spec, DT).unwrap_err().to_string();
    assert!(
        e.starts_with(
            "spiking neuron \"n1\", spiking_synapse #1 (n1 -> n3) are not differentiable"
        ),
        "{e}"
    );
    // train itself refuses it before any epoch.
    let model = Model::new(&net(), DT).unwrap();
    let learn = ParamSet::select(&model, "electrical.*").unwrap();
    let d = data(1, &spec, &[5], None);
    let p = FitParams::default();
    let e = train::train(&mut spec.clone(), DT, &learn, &d, None, &p, |_| {}).unwrap_err();
    assert!(e.to_string().contains("spike events"), "{e}");
}
