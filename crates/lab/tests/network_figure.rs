//! The network drawing's structure, checked on its layout data: every
//! neuron and input drawn once, every synapse, input entry and modulatory
//! link drawn once with its kind, columns in layer order left to right, no
//! two boxes overlapping, inputs leftmost, motor neurons rightmost.

use lab::network_figure::{self, network_graph, MODULATORY, MODULATORY_INERT};
use pnp::{ControllerParams, Variant};
use report::plot::graph::{LayeredGraph, Layout};
use sns::NetworkSpec;

fn check_structure(spec: &NetworkSpec, g: &LayeredGraph, l: &Layout) {
    let inputs = spec.input_names();
    // Every neuron and every input once, by label.
    let mut labels: Vec<&str> = g.nodes.iter().map(|n| n.label.as_str()).collect();
    let mut want: Vec<&str> = spec.neuron_names();
    want.extend(&inputs);
    labels.sort_unstable();
    want.sort_unstable();
    assert_eq!(labels, want);
    // Every synapse, input entry and modulatory link once, in file order.
    let mut links: Vec<(String, String)> = Vec::new();
    links.extend(spec.synapses.iter().map(|s| (s.from.clone(), s.to.clone())));
    links.extend(spec.inputs.iter().map(|i| (i.name.clone(), i.to.clone())));
    links.extend(
        spec.modulatory
            .iter()
            .map(|m| (m.from.clone(), m.to.clone())),
    );
    let drawn: Vec<(String, String)> = g
        .edges
        .iter()
        .map(|e| (g.nodes[e.from].label.clone(), g.nodes[e.to].label.clone()))
        .collect();
    assert_eq!(drawn, links);
    let modulatory = g
        .edges
        .iter()
        .filter(|e| e.kind == MODULATORY || e.kind == MODULATORY_INERT)
        .count();
    assert_eq!(modulatory, spec.modulatory.len());
    // One box per node, in its layer's column; columns left to right.
    assert_eq!(l.boxes.len(), g.nodes.len());
    assert_eq!(l.order.iter().map(Vec::len).sum::<usize>(), g.nodes.len());
    for w in l.column_x.windows(2) {
        assert!(w[0] < w[1], "columns out of order: {:?}", l.column_x);
    }
    for (n, b) in g.nodes.iter().zip(&l.boxes) {
        assert_eq!(b.x, l.column_x[n.layer], "{}", n.label);
        assert!(
            b.x >= 0.0 && b.x + b.w <= f64::from(l.size.0),
            "{}",
            n.label
        );
        assert!(
            b.y >= 0.0 && b.y + b.h <= f64::from(l.size.1),
            "{}",
            n.label
        );
    }
    for i in 0..l.boxes.len() {
        for j in i + 1..l.boxes.len() {
            assert!(
                !l.boxes[i].overlaps(&l.boxes[j]),
                "{} overlaps {}",
                g.nodes[i].label,
                g.nodes[j].label
            );
        }
    }
    // Inputs in the leftmost column, and only they.
    let left = l.column_x[0];
    for (n, b) in g.nodes.iter().zip(&l.boxes) {
        assert_eq!(
            inputs.contains(&n.label.as_str()),
            b.x == left,
            "{}",
            n.label
        );
    }
}

#[test]
fn the_controllers_are_drawn_layer_by_layer() {
    for variant in [
        Variant::Position,
        Variant::Velocity,
        Variant::Modulated,
        Variant::Touch,
    ] {
        let spec = pnp::build(variant, &ControllerParams::default());
        let g = network_graph(&spec, "");
        let l = g.layout();
        check_structure(&spec, &g, &l);
        assert_eq!(g.columns(), pnp::LAYERS.len() + 1, "{variant:?}");
        // Each neuron in the column of its pnp layer; the motors rightmost.
        for n in g.nodes.iter().filter(|n| !n.source) {
            assert_eq!(Some(n.layer), pnp::layer_of(&n.label).map(|l| l + 1));
        }
        let right = *l.column_x.last().unwrap();
        for m in pnp::MOTORS {
            let i = g.nodes.iter().position(|n| n.label == m).unwrap();
            assert_eq!(l.boxes[i].x, right, "{m}");
        }
        // The modulated controller's three lift -> force links are active
        // (drawn red and thick), the velocity baseline's inert.
        let kind = |k| g.edges.iter().filter(|e| e.kind == k).count();
        match variant {
            Variant::Modulated | Variant::Stiffness | Variant::Touch => {
                assert_eq!((kind(MODULATORY), kind(MODULATORY_INERT)), (3, 0))
            }
            // The plastic controller starts at k = 0: inert until k is learned.
            Variant::Velocity | Variant::Plastic => {
                assert_eq!((kind(MODULATORY), kind(MODULATORY_INERT)), (0, 3))
            }
            Variant::Position => assert_eq!(kind(MODULATORY) + kind(MODULATORY_INERT), 0),
        }
    }
}

#[test]
fn the_sweeps_do_not_add_crossings() {
    let spec = pnp::build(Variant::Modulated, &ControllerParams::default());
    let g = network_graph(&spec, "");
    let mut file_order: Vec<Vec<usize>> = vec![Vec::new(); g.columns()];
    for (i, n) in g.nodes.iter().enumerate() {
        file_order[n.layer].push(i);
    }
    let before = report::plot::graph::count_crossings(&g, &file_order);
    let after = g.layout().crossings;
    assert!(after < before, "crossings {before} -> {after}");
}

#[test]
fn another_network_is_drawn_by_depth() {
    // A random network (cycles and all) and a small chain with a loop back.
    let random = sns::bench::random_spec(25, 0.1, 7).unwrap();
    let mut chain = NetworkSpec::default();
    for n in ["a", "b", "c", "out"] {
        chain.add_neuron(sns::NeuronSpec::new(n, 0.01));
    }
    chain.add_input("x", "a", 1.0);
    chain.add_synapse("a", "b", 1.0, 0.0);
    chain.add_synapse("b", "c", -1.0, 0.0);
    chain.add_synapse("c", "a", 2.0, 1.0);
    chain.add_synapse("b", "out", 1.0, 0.0);
    chain.add_modulatory("c", "b", 1.0);
    for spec in [&random, &chain] {
        let g = network_graph(spec, "");
        let l = g.layout();
        check_structure(spec, &g, &l);
    }
    let depth = network_figure::depths(&chain);
    // a = 1, b = 2, c = 3 (the loop c -> a dropped), out (drives nobody) last.
    assert_eq!(depth, vec![1, 2, 3, 3]);
    assert_eq!(
        network_figure::synapse_kind(-1.0, 0.0),
        network_figure::INHIBITORY
    );
    assert_eq!(
        network_figure::synapse_kind(2.0, 1.0),
        network_figure::EXCITATORY
    );
    assert_eq!(
        network_figure::synapse_kind(-0.5, 1.0),
        network_figure::INHIBITORY
    );
    assert_eq!(
        network_figure::synapse_kind(0.0, 1.0),
        network_figure::INHIBITORY
    );
}

#[test]
fn an_unwritable_format_is_refused_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let spec = pnp::build(Variant::Modulated, &ControllerParams::default());
    let path = dir.path().join("fig3.jpg");
    let e = network_figure::draw_network(&spec, "", &path).unwrap_err();
    let text = e.to_string();
    assert!(
        text.contains("fig3.jpg") && text.contains(".svg or .png"),
        "{text}"
    );
    assert!(!path.exists());
    let svg = dir.path().join("fig3.svg");
    network_figure::draw_network(&spec, "", &svg).unwrap();
    let text = std::fs::read_to_string(&svg).unwrap();
    for n in &spec.neurons {
        assert!(
            text.contains(&format!("\n{}\n</text>", n.name)),
            "{}",
            n.name
        );
    }
}
