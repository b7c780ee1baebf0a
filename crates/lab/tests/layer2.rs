//! The layer-2 recipe's pieces: the synthetic labels follow the controller's
//! thresholds, the untrained layer is the authors' initialisation, a layer
//! installs into the built network, the threshold table reads the hand-set
//! values.

use lab::layer2::{self, LAYER2};
use pnp::{ControllerParams, Variant};

const DT: f64 = 1.0 / 240.0;

#[test]
fn the_hand_set_layer_classifies_the_synthetic_data() {
    let p = ControllerParams::default();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("d.csv");
    layer2::write_data(&path, 400, 3, 5, &p).unwrap();
    // The untrained network's tau = 0 sensory layers with the hand-set layer 2.
    let hand = pnp::build(Variant::Modulated, &p);
    let net = layer2::install(&hand, layer2::untrained(&p, DT));
    let model = train::Model::new(&net, DT).unwrap();
    let data = train::Dataset::load(&path, &model).unwrap();
    assert_eq!(data.sequences.len(), 400);
    assert_eq!(data.target_names, LAYER2);
    let errors = layer2::label_errors(&net, DT, &data).unwrap();
    for e in &errors {
        // Only samples within the hand-set ramp (its 1/2 crossing is
        // 0.5/steepness above the threshold: 1 mm, 0.05 N) can be on the
        // wrong side; a third of the jaw forces are drawn near 1.2 N with a
        // std of 0.12 N, about 16 % of them within 0.05 N above it.
        // The same holds for the total force near 0.5 N (std 0.09 N).
        let force = ["s4", "s5", "s6", "s7"]
            .iter()
            .any(|p| e.neuron.starts_with(p));
        let bound = if force { 12.0 } else { 3.0 };
        assert!(e.misclassified_pct <= bound, "{e:?}");
    }
    // Each label is sometimes 0 and sometimes 1.
    for (c, name) in LAYER2.iter().enumerate() {
        let ones = data
            .sequences
            .iter()
            .filter(|s| s.y[(s.steps - 1) * 8 + c] > 0.5)
            .count();
        assert!(ones > 5 && ones < 399, "{name}: {ones} of 400");
    }
    // Ramp labels (same seed, same inputs) are the hand-set layer's own
    // steady-state outputs: it matches them to rounding, and some labels
    // lie strictly inside the ramps (the far ramps, 2 mm wide at 0.08 m,
    // are rarely hit by 400 samples: not asked).
    let ramp = dir.path().join("r.csv");
    layer2::write_data_labelled(&ramp, 400, 3, 5, &p, layer2::Labels::Ramp).unwrap();
    let rdata = train::Dataset::load(&ramp, &model).unwrap();
    assert_eq!(rdata.sequences[7].x, data.sequences[7].x);
    for e in layer2::label_errors(&net, DT, &rdata).unwrap() {
        assert!(e.mean_abs_error < 1e-9, "{e:?}");
    }
    for (c, name) in LAYER2
        .iter()
        .enumerate()
        .filter(|(_, n)| !n.ends_with("_far"))
    {
        let inside = rdata
            .sequences
            .iter()
            .filter(|s| (0.01..0.99).contains(&s.y[(s.steps - 1) * 8 + c]))
            .count();
        assert!(inside > 0, "{name}: no label inside the ramp");
    }
}

#[test]
fn untrained_layer_is_the_authors_initialisation_and_installs_back() {
    let p = ControllerParams::default();
    let u = layer2::untrained(&p, DT);
    let into_l2: Vec<_> = u
        .synapses
        .iter()
        .filter(|s| LAYER2.contains(&s.to.as_str()))
        .collect();
    let inputs: Vec<_> = u
        .inputs
        .iter()
        .filter(|s| LAYER2.contains(&s.to.as_str()))
        .collect();
    assert_eq!(into_l2.len() + inputs.len(), 36); // 4 x 6 distances, 3 x 3 forces, 3 contact inputs
    assert!(into_l2.iter().all(|s| s.w == 1.0 && s.v == 0.0));
    assert!(inputs.iter().all(|s| s.gain == 1.0));
    for n in u
        .neurons
        .iter()
        .filter(|n| LAYER2.contains(&n.name.as_str()))
    {
        assert_eq!((n.bias, n.tau), (0.0, 0.0), "{}", n.name);
    }
    // Installing the hand-set layer back gives the hand-set network.
    let hand = pnp::build(Variant::Modulated, &p);
    let back = layer2::install(&hand, hand.clone());
    let key = |s: &sns::NetworkSpec| {
        let mut v: Vec<String> = s.synapses.iter().map(|x| format!("{x:?}")).collect();
        v.sort();
        v
    };
    assert_eq!(key(&back), key(&hand));
    assert_eq!(back.neurons, hand.neurons);
    // Hand-set crossings: theta + 0.5 / steepness.
    for r in layer2::thresholds(&hand, &hand, &p) {
        let want = match r.neuron.as_str() {
            "s0_obj_far" | "s2_tgt_far" => 0.08 + 0.5 / 500.0,
            "s1_obj_off" | "s3_tgt_off" => 0.01 + 0.5 / 500.0,
            "s7_contact" => 0.5 + 0.5 / 10.0,
            _ => 1.2 + 0.5 / 10.0,
        };
        assert!((r.hand - want).abs() < 1e-12, "{r:?}");
        assert!(
            r.error_vs_crossing_pct.abs() < 1e-9 && r.theta < r.hand,
            "{r:?}"
        );
        // The hand-set ramp starts at theta.
        assert!(r.start_error_pct.abs() < 1e-9, "{r:?}");
    }
}
