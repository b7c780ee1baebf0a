//! Gradient checks against central finite differences, a teacher-student
//! fit, the optimisers against hand-computed PyTorch steps, the data and
//! `--learn` errors.

use std::path::Path;

mod common;
use common::{finite_difference, Rng};

use sns::{NetworkSpec, NeuronSpec};
use train::engine::Engine;
use train::grad::{accumulate_tape, accumulate_with, gradient, loss, Gradient, Kernel, Need};
use train::params::{all_params, glob_match, set, ParamKind};
use train::{Dataset, FitParams, Model, Optimizer, OptimizerKind, ParamSet, Sequence, TrainError};

const DT: f64 = 0.01;

/// A random network of `n` neurons: current and conductance synapses,
/// tau = 0 neurons, modulated neurons with alpha = +1 and -1, beta in
/// (0, 1), delays of 3 and 5 steps, three inputs.
fn random_net(seed: u64, n: usize) -> NetworkSpec {
    let mut r = Rng(seed);
    let mut spec = NetworkSpec {
        dt: Some(DT),
        ..NetworkSpec::default()
    };
    for i in 0..n {
        let tau = if i % 4 == 1 { 0.0 } else { r.range(0.02, 0.1) };
        let mut nr = NeuronSpec::new(format!("n{i}"), tau)
            .bias(r.range(0.1, 0.5))
            .init(r.range(0.1, 0.6));
        if i == 2 || i == 3 {
            let alpha = if i == 2 { 1 } else { -1 };
            let delay = if i == 2 { 0.03 } else { 0.05 };
            nr = nr.modulated(r.range(1.0, 4.0), alpha).modulation(
                r.range(0.05, 0.2),
                delay,
                r.range(0.2, 0.8),
            );
        }
        spec.add_neuron(nr);
    }
    for to in 0..n {
        for from in 0..n {
            if from != to && r.next() < 0.5 {
                let v = if r.next() < 0.4 {
                    r.range(0.2, 1.0)
                } else {
                    0.0
                };
                spec.add_synapse(
                    &format!("n{from}"),
                    &format!("n{to}"),
                    r.range(-0.6, 0.6),
                    v,
                );
            }
        }
    }
    spec.add_modulatory("n0", "n2", r.range(0.5, 1.5));
    spec.add_modulatory("n4", "n2", r.range(0.5, 1.5));
    spec.add_modulatory("n0", "n3", r.range(0.5, 1.5));
    for (m, name) in ["x0", "x1", "x2"].iter().enumerate() {
        spec.add_input(name, &format!("n{}", m % n), r.range(-0.6, 0.6));
        spec.add_input(name, &format!("n{}", (m + 3) % n), r.range(-0.6, 0.6));
    }
    spec
}

/// Random data: piecewise-constant inputs, random targets for `targets`.
fn random_data(seed: u64, spec: &NetworkSpec, targets: &[usize], lens: &[usize]) -> Dataset {
    let mut r = Rng(seed);
    let nin = spec.input_names().len();
    let sequences = lens
        .iter()
        .enumerate()
        .map(|(s, &steps)| {
            let mut x = Vec::new();
            let mut cur = vec![0.0; nin];
            for t in 0..steps {
                if t % 7 == 0 {
                    cur.iter_mut().for_each(|c| *c = r.next());
                }
                x.extend_from_slice(&cur);
            }
            // Every 5th cell unscored (empty in a file).
            let y = (0..steps * targets.len())
                .map(|c| if c % 5 == 3 { f64::NAN } else { r.next() })
                .collect();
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

fn loss_at(spec: &NetworkSpec, data: &Dataset) -> f64 {
    let model = Model::new(spec, DT).unwrap();
    let engine = Engine::build(spec, DT).unwrap();
    loss(&engine, &model, data)
}

#[test]
fn every_gradient_matches_central_finite_differences() {
    let (mut checked, mut skipped) = (0, 0);
    for seed in 1..=4u64 {
        let spec = random_net(seed, 6);
        let model = Model::new(&spec, DT).unwrap();
        let engine = Engine::build(&spec, DT).unwrap();
        // Lengths 30 > 5 steps of delay, unequal (padding), 30 = 4 segments
        // of 8 checkpointed (the last of 6).
        let data = random_data(100 + seed, &spec, &[1, 2, 3, 5], &[30, 23, 11]);
        let all = all_params(&model);
        let ids: Vec<_> = all.iter().map(|p| p.0).collect();
        let (l0, grad) = gradient(&engine, &model, &data, &ids);
        assert!((l0 - loss_at(&spec, &data)).abs() <= 1e-15 * l0.max(1.0));
        // Checkpointed (4 recomputed segments) and whole-tape backward
        // passes give the same bits.
        let seqs: Vec<usize> = (0..data.sequences.len()).collect();
        let (mut whole, mut ckpt) = (Gradient::zeros(&model), Gradient::zeros(&model));
        let need = Some(Need::ALL);
        accumulate_tape(&engine, &model, &data, &seqs, &mut whole, need, usize::MAX);
        accumulate_tape(&engine, &model, &data, &seqs, &mut ckpt, need, 0);
        assert_eq!(whole, ckpt);
        for ((id, name), &g) in all.iter().zip(&grad) {
            let p0 = train::params::get(&model, *id);
            let at = |d: f64| {
                let (mut m, mut s) = (model.clone(), spec.clone());
                set(&mut m, &mut s, *id, p0 + d);
                loss_at(&s, &data)
            };
            let Some(fdv) = finite_difference(*id, p0, at) else {
                skipped += 1;
                continue;
            };
            let err = (g - fdv).abs();
            assert!(
                err <= 1e-6 * g.abs().max(fdv.abs()) + 1e-10,
                "seed {seed}, {name}: analytic {g:e}, finite differences {fdv:e}"
            );
            checked += 1;
        }
    }
    eprintln!(
        "gradient check: {checked} parameters matched, {skipped} skipped (clip pattern unstable)"
    );
    assert!(
        checked > 200 && skipped * 20 < checked,
        "checked {checked}, skipped {skipped}"
    );
}

#[test]
fn every_kernel_and_tape_gives_the_same_bits() {
    // 37 sequences: the lanes run in chunks of 32, 16 and one at a time;
    // unequal lengths (padding), 5-step delays across segments of 8.
    let spec = random_net(3, 10);
    let model = Model::new(&spec, DT).unwrap();
    let engine = Engine::build(&spec, DT).unwrap();
    let lens: Vec<usize> = (0..37).map(|s| 20 + (s * 7) % 23).collect();
    let data = random_data(41, &spec, &[0, 2, 3, 7], &lens);
    let seqs: Vec<usize> = (0..lens.len()).collect();
    let need = Some(Need::ALL);
    let mut whole = Gradient::zeros(&model);
    accumulate_with(
        Kernel::Portable,
        &engine,
        &model,
        &data,
        &seqs,
        &mut whole,
        need,
        usize::MAX,
    );
    assert!(whole.w.iter().chain(&whole.v).any(|&g| g != 0.0));
    let mut ran = 0;
    for k in [Kernel::Portable, Kernel::Avx512] {
        if !k.is_supported() {
            continue;
        }
        for tape in [0, usize::MAX] {
            let mut g = Gradient::zeros(&model);
            accumulate_with(k, &engine, &model, &data, &seqs, &mut g, need, tape);
            assert_eq!(g, whole, "{k:?}, tape {tape}");
            ran += 1;
        }
    }
    eprintln!("{ran} kernel and tape combinations agree");
}

#[test]
fn a_student_learns_its_teachers_parameters() {
    // Teacher: a random 6-neuron network; student: the same mask with every
    // synapse weight and bias perturbed by up to 0.15.
    let teacher = random_net(7, 6);
    let t_engine = Engine::build(&teacher, DT).unwrap();
    let t_model = Model::new(&teacher, DT).unwrap();
    let targets = [1usize, 2, 3, 5];
    let make = |seed| {
        let mut d = random_data(seed, &teacher, &targets, &[40; 12]);
        // Targets: the teacher's outputs.
        for s in &mut d.sequences {
            let mut b = t_engine.batch(1);
            let n = t_model.len();
            let (mut h, mut y, mut a) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
            for t in 0..s.steps {
                t_engine.step(&mut b, &s.x[t * 3..(t + 1) * 3]);
                t_engine.read(&b, &mut h, &mut y, &mut a);
                for (c, &i) in targets.iter().enumerate() {
                    s.y[t * targets.len() + c] = y[i];
                }
            }
        }
        d
    };
    let (data, held_out) = (make(11), make(12));
    let mut student = teacher.clone();
    let mut r = Rng(99);
    for s in &mut student.synapses {
        s.w += r.range(-0.15, 0.15);
    }
    for n in &mut student.neurons {
        n.bias += r.range(-0.15, 0.15);
    }
    let model = Model::new(&student, DT).unwrap();
    let learn = ParamSet::select(&model, "synapse.*.w,neuron.*.bias").unwrap();
    let before = loss_at(&student, &held_out);
    let params = FitParams {
        epochs: 150,
        batch: 4,
        lr: 0.01,
        lr_decay: 0.98,
        seed: 3,
        ..FitParams::default()
    };
    let hist = train::train(&mut student, DT, &learn, &data, None, &params, |_| {}).unwrap();
    let after = loss_at(&student, &held_out);
    assert_eq!(hist.len(), 150);
    assert!(
        after * 100.0 <= before,
        "held-out loss {before:e} -> {after:e} (train loss {:e})",
        hist.last().unwrap().loss
    );
}

#[test]
fn training_is_deterministic() {
    let spec = random_net(5, 6);
    let model = Model::new(&spec, DT).unwrap();
    let data = random_data(1, &spec, &[2, 3], &[15; 6]);
    let learn = ParamSet::select(&model, "neuron.n2.*,synapse.*->n3.v").unwrap();
    let params = FitParams {
        epochs: 3,
        batch: 4,
        lr: 0.01,
        optimizer: OptimizerKind::NAdam,
        clip_grad: Some(0.05),
        seed: 9,
        ..FitParams::default()
    };
    let run = || {
        let mut s = spec.clone();
        let h = train::train(&mut s, DT, &learn, &data, Some(&data), &params, |_| {}).unwrap();
        let losses: Vec<u64> = h.iter().map(|e| e.loss.to_bits()).collect();
        (s.to_toml_string(), losses)
    };
    assert_eq!(run(), run());
}

#[test]
fn adam_and_nadam_follow_pytorch() {
    // One parameter, gradient 1 at every step. Adam step 1: m = 0.1,
    // v = 0.001, step_size = lr / 0.1, denom = sqrt(0.001)/sqrt(0.001) + eps,
    // so p = -lr / (1 + 1e-8).
    let mut p = [0.0];
    let mut o = Optimizer::new(OptimizerKind::Adam, 1);
    o.step(&mut p, &[1.0], 0.1);
    assert!((p[0] + 0.1 / (1.0 + 1e-8)).abs() < 1e-15);
    // NAdam step 1 (PyTorch 2.x): mu1 = 0.9 (1 - 0.5 * 0.96^0.004),
    // mu2 = 0.9 (1 - 0.5 * 0.96^0.008), denom = 1 + 1e-8,
    // p = -lr [(1 - mu1)/(1 - mu1) + 0.1 mu2 / (1 - mu1 mu2)] / denom.
    let mu1 = 0.9 * (1.0 - 0.5 * 0.96f64.powf(0.004));
    let mu2 = 0.9 * (1.0 - 0.5 * 0.96f64.powf(0.008));
    let want = -0.1 * (1.0 + 0.1 * mu2 / (1.0 - mu1 * mu2)) / (1.0 + 1e-8);
    let mut p = [0.0];
    let mut o = Optimizer::new(OptimizerKind::NAdam, 1);
    o.step(&mut p, &[1.0], 0.1);
    assert!((p[0] - want).abs() < 1e-15, "{} vs {want}", p[0]);
}

#[test]
fn learn_patterns_match_ids_and_refuse_what_matches_nothing() {
    assert!(glob_match("synapse.*->s*.w", "synapse.a->s1.w"));
    assert!(!glob_match("synapse.*->s*.w", "synapse.a->s1.v"));
    assert!(glob_match("*", ""));
    let spec = random_net(2, 6);
    let model = Model::new(&spec, DT).unwrap();
    let set = ParamSet::select(&model, "neuron.n2.*").unwrap();
    assert_eq!(
        set.names,
        [
            "neuron.n2.tau",
            "neuron.n2.bias",
            "neuron.n2.k",
            "neuron.n2.tau_m",
            "neuron.n2.beta"
        ]
    );
    assert!(ParamSet::select(&model, "input.x0->n0.gain")
        .unwrap()
        .ids
        .iter()
        .all(|i| i.kind == ParamKind::Gain));
    for bad in ["neuron.n1.k", "synapse.n9->n0.w", "neuron.n0.tau,nope"] {
        let e = ParamSet::select(&model, bad).unwrap_err();
        assert!(matches!(e, TrainError::NoMatch { .. }), "{bad}: {e}");
    }
    let e = FitParams {
        lr: -0.1,
        ..FitParams::default()
    }
    .validate()
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "--lr = -0.1 is not allowed (must be finite and >= 0)"
    );
}

#[test]
fn bad_data_is_refused_naming_file_line_and_column() {
    let spec = random_net(2, 6);
    let model = Model::new(&spec, DT).unwrap();
    let p = Path::new("d.csv");
    let parse = |text: &str| Dataset::parse(text, p, &model).unwrap_err().to_string();
    let ok = "sequence,x0,x1,x2,y:n1\na,0,0,0,0.5\na,1,0,0,0.5\nb,0,0,0,0\n";
    let d = Dataset::parse(ok, p, &model).unwrap();
    assert_eq!(d.sequences.len(), 2);
    assert_eq!(d.sequences[0].steps, 2);
    assert_eq!(d.cells(), 3);
    // An empty target cell is not scored; an empty input cell is an error.
    let d = Dataset::parse("sequence,x0,x1,x2,y:n1\na,0,0,0,\na,0,0,0,1\n", p, &model).unwrap();
    assert_eq!((d.cells(), d.sequences[0].y[0].is_nan()), (1, true));
    assert!(parse("sequence,x0,x1,x2,y:n1\na,0,,0,1\n").contains("line 2, column \"x1\": \"\""));
    for (text, want) in [
        (
            "sequence,x0,x1,y:n1\na,0,0,0\n",
            "d.csv: header has no column \"x2\"",
        ),
        (
            "sequence,x0,x1,x2,y:zz\na,0,0,0,0\n",
            "d.csv: column \"y:zz\" names no neuron",
        ),
        (
            "sequence,x0,x1,x2,y:n1\na,0,abc,0,0\n",
            "d.csv: line 2, column \"x1\": \"abc\" is not a finite number",
        ),
        (
            "sequence,x0,x1,x2,y:n1\na,0,0,0,0\na,0,0,0,NaN\n",
            "d.csv: line 3, column \"y:n1\": \"NaN\"",
        ),
        (
            "sequence,x0,x1,x2,y:n1\na,0,0,0\n",
            "d.csv: line 2 has 4 cells, the header has 5",
        ),
        (
            "sequence,x0,x1,x2,y:n1\n,0,0,0,0\n",
            "d.csv: line 2, column \"sequence\": the sequence label is empty",
        ),
        ("sequence,x0,x1,x2,y:n1\n", "d.csv: no data rows"),
        (
            "sequence,x0,x1,x2,y:n1\na,0,0,0,0\nb,0,0,0,0\na,0,0,0,0\n",
            "d.csv: line 4, column \"sequence\": sequence \"a\" continues",
        ),
        (
            "x0,x1,x2,y:n1\n0,0,0,0\n",
            "d.csv: header has no column \"sequence\"",
        ),
        (
            "sequence,x0,x1,x2\na,0,0,0\n",
            "d.csv: header has no target column",
        ),
    ] {
        let got = parse(text);
        assert!(got.starts_with(want), "{text:?}: {got}");
    }
}

#[test]
fn keep_best_is_the_least_validation_loss_and_the_earlier_on_a_tie() {
    let row = |epoch, val: Option<f64>| train::Epoch {
        epoch,
        loss: 1.0 / epoch as f64,
        val_loss: val,
        batch_loss: 0.0,
        seconds: 0.0,
        lr: 0.1,
    };
    let h = [
        row(1, Some(0.5)),
        row(2, Some(0.2)),
        row(3, Some(0.3)),
        row(4, Some(0.2)),
        row(5, Some(0.4)),
    ];
    let best = |h: &[train::Epoch]| train::kept_epoch(h, train::Keep::Best).map(|e| e.epoch);
    assert_eq!(best(&h), Some(2));
    assert_eq!(
        train::kept_epoch(&h, train::Keep::Last).map(|e| e.epoch),
        Some(5)
    );
    assert_eq!(best(&[row(1, None)]), None);
    assert_eq!(best(&[]), None);
    assert_eq!("best".parse::<train::Keep>(), Ok(train::Keep::Best));
    assert!("first"
        .parse::<train::Keep>()
        .unwrap_err()
        .contains("last or best"));
}

#[test]
fn keep_best_trains_every_epoch_and_ends_with_the_best_epochs_parameters() {
    let spec = random_net(5, 6);
    let model = Model::new(&spec, DT).unwrap();
    let data = random_data(1, &spec, &[2, 3], &[15; 6]);
    let val = random_data(2, &spec, &[2, 3], &[15; 4]);
    let learn = ParamSet::select(&model, "neuron.*.bias").unwrap();
    let params = |epochs, keep| FitParams {
        epochs,
        batch: 3,
        lr: 0.2,
        seed: 4,
        keep,
        ..FitParams::default()
    };
    let run = |p: &FitParams| {
        let mut s = spec.clone();
        let h = train::train(&mut s, DT, &learn, &data, Some(&val), p, |_| {}).unwrap();
        (s, h)
    };
    let (best, h) = run(&params(8, train::Keep::Best));
    assert_eq!(h.len(), 8);
    let k = train::kept_epoch(&h, train::Keep::Best).unwrap().epoch;
    let (stopped, hk) = run(&params(k, train::Keep::Last));
    assert_eq!(best.to_toml_string(), stopped.to_toml_string());
    let losses = |h: &[train::Epoch]| -> Vec<(u64, u64)> {
        h.iter()
            .map(|e| (e.loss.to_bits(), e.val_loss.unwrap().to_bits()))
            .collect()
    };
    assert_eq!(losses(&hk), losses(&h[..k]));
    // The loss of each epoch is the loss of its network on the whole data.
    assert_eq!(loss_at(&best, &data).to_bits(), h[k - 1].loss.to_bits());
    let no_val = train::train(
        &mut spec.clone(),
        DT,
        &learn,
        &data,
        None,
        &params(2, train::Keep::Best),
        |_| {},
    );
    assert!(matches!(no_val, Err(TrainError::KeepBestWithoutVal)));
}

#[test]
fn a_network_with_plasticity_is_refused_by_name() {
    let mut spec = random_net(3, 6);
    spec.plasticity.push(sns::PlasticitySpec::neuron(
        "bias", "n1", "n2", 0.1, 0.5, -1.0, 1.0,
    ));
    let e = Model::new(&spec, DT).unwrap_err().to_string();
    assert_eq!(
        e,
        "plasticity rule 1 (n1.bias) is not differentiable here: train's gradients do not cover plasticity (remove the network's [[plasticity]] and [[short_term]] entries to train it)"
    );
}

#[test]
fn a_spiking_network_is_refused_by_name_with_the_reason() {
    let mut spec = random_net(3, 6);
    spec.neuron_mut("n4").unwrap().spike = Some(sns::SpikeSpec::new(0.5, 0.01));
    let e = Model::new(&spec, DT).unwrap_err().to_string();
    assert!(
        e.starts_with("spiking neuron \"n4\" is not differentiable: a spike is a jump"),
        "{e}"
    );
    assert!(e.contains("cannot pass through spike events"), "{e}");
    // the fit refuses it as well, before any epoch
    let plain = random_net(3, 6);
    let model = Model::new(&plain, DT).unwrap();
    let data = random_data(1, &plain, &[2, 3], &[15; 4]);
    let learn = ParamSet::select(&model, "neuron.*.bias").unwrap();
    let p = FitParams {
        epochs: 1,
        ..FitParams::default()
    };
    let mut s = spec.clone();
    let e = train::train(&mut s, DT, &learn, &data, None, &p, |_| {}).unwrap_err();
    assert!(e.to_string().contains("spiking neuron \"n4\""), "{e}");
}
