//! A network drawn as a layered diagram (the paper's Fig. 3): inputs on
//! the left, motor neurons on the right, synapses coloured by kind.
//!
//! Columns: the named inputs first; then, for a network whose every neuron
//! has a layer of the controller ([`pnp::LAYERS`], matched by the names the
//! controller's build uses), those layers in the paper's order; for any
//! other network (the file format has no groups) the longest path from the
//! inputs, cycles broken, with the neurons that drive no other neuron in
//! the last column.
//!
//! Kinds (docs/model.md): a synapse with conductance `v > 0` has the
//! reversal potential `E = w / v`; it is excitatory when `E` is above rest
//! (0 in normalized units) and inhibitory at or below it (at rest it only
//! shunts); a synapse with `v = 0` adds `w` to the drive, excitatory for
//! `w > 0`. An input entry is excitatory for a positive gain. A modulatory
//! link (`Wm`) drives the time-history modulation of its target (Eqs 6-11);
//! it is drawn red and thick when the target is modulated (`k > 0`), and
//! faint when `k = 0` leaves it inert (the velocity baseline). Modulated
//! neurons have a red outline.

use std::collections::HashMap;
use std::path::Path;

use report::plot::graph::{Arrowhead, Edge, EdgeKind, LayeredGraph, Node};
use report::plot::RGBColor;
use sns::NetworkSpec;

use crate::LabError;

/// Index of each kind in [`LayeredGraph::kinds`].
pub const EXCITATORY: usize = 0;
pub const INHIBITORY: usize = 1;
pub const MODULATORY: usize = 2;
pub const MODULATORY_INERT: usize = 3;

const RED: RGBColor = RGBColor(0xD0, 0x10, 0x20);

fn kinds() -> Vec<EdgeKind> {
    vec![
        EdgeKind {
            label: "excitatory (E above rest, or w > 0)".into(),
            color: RGBColor(0x00, 0x72, 0xB2),
            width: 1,
            dashed: false,
            head: Arrowhead::Triangle,
        },
        EdgeKind {
            label: "inhibitory (E at or below rest, or w < 0)".into(),
            color: RGBColor(0x55, 0x55, 0x55),
            width: 1,
            dashed: false,
            head: Arrowhead::Bar,
        },
        EdgeKind {
            label: "modulatory (drives a, Eqs 7-11)".into(),
            color: RED,
            width: 4,
            dashed: false,
            head: Arrowhead::Dot,
        },
        EdgeKind {
            label: "modulatory, inert (k = 0)".into(),
            color: RGBColor(0xF0, 0x90, 0x90),
            width: 2,
            dashed: true,
            head: Arrowhead::Dot,
        },
    ]
}

/// The kind of a synapse with `W += w`, `V += v` (see the module docs).
pub fn synapse_kind(w: f64, v: f64) -> usize {
    let excitatory = if v > 0.0 { w / v > 0.0 } else { w > 0.0 };
    if excitatory {
        EXCITATORY
    } else {
        INHIBITORY
    }
}

/// The column of every neuron (in file order), counting the inputs as
/// column 0, and the column headers.
pub fn columns(spec: &NetworkSpec) -> (Vec<usize>, Vec<String>) {
    let by_layer: Option<Vec<usize>> = spec
        .neurons
        .iter()
        .map(|n| pnp::layer_of(&n.name).map(|l| l + 1))
        .collect();
    match by_layer {
        Some(layers) if !spec.neurons.is_empty() => {
            let mut headers = vec!["inputs".to_string()];
            headers.extend(pnp::layers().iter().map(|l| wrap_header(l.name)));
            (layers, headers)
        }
        _ => {
            let depth = depths(spec);
            let deepest = depth.iter().copied().max().unwrap_or(0);
            let mut headers = vec!["inputs".to_string()];
            headers.extend((1..=deepest).map(|d| format!("depth {d}")));
            (depth, headers)
        }
    }
}

/// A layer name in two lines at its middle space ("sensory\nlayer 1").
fn wrap_header(name: &str) -> String {
    let spaces: Vec<usize> = name.match_indices(' ').map(|(i, _)| i).collect();
    match spaces.get(spaces.len().saturating_sub(1) / 2) {
        Some(&i) if name.len() > 12 => format!("{}\n{}", &name[..i], &name[i + 1..]),
        _ => name.to_string(),
    }
}

/// Each neuron's depth: 1 + the longest path to it from the inputs over
/// the synapses, with the edges that close a cycle (found by a depth-first
/// search from the input-fed neurons, then the rest, in file order)
/// dropped; the neurons that drive no other neuron go to the deepest column.
pub fn depths(spec: &NetworkSpec) -> Vec<usize> {
    let n = spec.neurons.len();
    let index: HashMap<&str, usize> = spec
        .neurons
        .iter()
        .enumerate()
        .map(|(i, x)| (x.name.as_str(), i))
        .collect();
    let mut out: Vec<Vec<usize>> = vec![Vec::new(); n];
    for s in &spec.synapses {
        if let (Some(&a), Some(&b)) = (index.get(s.from.as_str()), index.get(s.to.as_str())) {
            if a != b && !out[a].contains(&b) {
                out[a].push(b);
            }
        }
    }
    let fed: Vec<usize> = spec
        .inputs
        .iter()
        .filter_map(|i| index.get(i.to.as_str()).copied())
        .collect();
    let roots = fed.into_iter().chain(0..n);
    let dag = acyclic(&out, roots);
    let mut depth = vec![1usize; n];
    for &v in topological(&dag).iter() {
        for &w in &dag[v] {
            depth[w] = depth[w].max(depth[v] + 1);
        }
    }
    let deepest = depth.iter().copied().max().unwrap_or(1);
    for v in 0..n {
        if out[v].is_empty() {
            depth[v] = deepest;
        }
    }
    depth
}

/// `out` without the edges that point back into the current DFS path.
fn acyclic(out: &[Vec<usize>], roots: impl Iterator<Item = usize>) -> Vec<Vec<usize>> {
    #[derive(Clone, Copy, PartialEq)]
    enum Mark {
        New,
        Open,
        Done,
    }
    let mut mark = vec![Mark::New; out.len()];
    let mut dag: Vec<Vec<usize>> = vec![Vec::new(); out.len()];
    for root in roots {
        if mark[root] != Mark::New {
            continue;
        }
        // Iterative DFS: (node, next child index).
        let mut stack = vec![(root, 0usize)];
        mark[root] = Mark::Open;
        while let Some(&mut (v, ref mut next)) = stack.last_mut() {
            if let Some(&w) = out[v].get(*next) {
                *next += 1;
                match mark[w] {
                    Mark::Open => {}
                    Mark::Done => dag[v].push(w),
                    Mark::New => {
                        dag[v].push(w);
                        mark[w] = Mark::Open;
                        stack.push((w, 0));
                    }
                }
            } else {
                mark[v] = Mark::Done;
                stack.pop();
            }
        }
    }
    dag
}

/// A topological order of the acyclic `dag` (Kahn).
fn topological(dag: &[Vec<usize>]) -> Vec<usize> {
    let mut indegree = vec![0usize; dag.len()];
    for ws in dag {
        for &w in ws {
            indegree[w] += 1;
        }
    }
    let mut queue: Vec<usize> = (0..dag.len()).filter(|&v| indegree[v] == 0).collect();
    let mut order = Vec::with_capacity(dag.len());
    while let Some(v) = queue.pop() {
        order.push(v);
        for &w in &dag[v] {
            indegree[w] -= 1;
            if indegree[w] == 0 {
                queue.push(w);
            }
        }
    }
    order
}

/// The diagram of `spec`: node `i < spec.neurons.len()` is neuron `i`, the
/// distinct inputs follow in order of first appearance; the edges are the
/// synapses, then the input entries, then the modulatory links, each once,
/// in file order.
pub fn network_graph(spec: &NetworkSpec, title: &str) -> LayeredGraph {
    let (layer, headers) = columns(spec);
    let mut nodes: Vec<Node> = spec
        .neurons
        .iter()
        .zip(&layer)
        .map(|(n, &l)| Node {
            label: n.name.clone(),
            layer: l,
            outline: (n.k > 0.0).then_some(RED),
            source: false,
        })
        .collect();
    let mut index: HashMap<&str, usize> = spec
        .neurons
        .iter()
        .enumerate()
        .map(|(i, n)| (n.name.as_str(), i))
        .collect();
    for name in spec.input_names() {
        index.insert(name, nodes.len());
        nodes.push(Node {
            label: name.to_string(),
            layer: 0,
            outline: None,
            source: true,
        });
    }
    let mut edges = Vec::new();
    let mut link = |from: &str, to: &str, kind: usize| {
        if let (Some(&a), Some(&b)) = (index.get(from), index.get(to)) {
            edges.push(Edge {
                from: a,
                to: b,
                kind,
            });
        }
    };
    for s in &spec.synapses {
        link(&s.from, &s.to, synapse_kind(s.w, s.v));
    }
    for i in &spec.inputs {
        let kind = if i.gain > 0.0 { EXCITATORY } else { INHIBITORY };
        link(&i.name, &i.to, kind);
    }
    let modulated: HashMap<&str, bool> = spec
        .neurons
        .iter()
        .map(|n| (n.name.as_str(), n.k > 0.0))
        .collect();
    for m in &spec.modulatory {
        let active = modulated.get(m.to.as_str()).copied().unwrap_or(false);
        link(
            &m.from,
            &m.to,
            if active { MODULATORY } else { MODULATORY_INERT },
        );
    }
    let any_modulated = spec.neurons.iter().any(|n| n.k > 0.0);
    LayeredGraph {
        title: title.to_string(),
        headers,
        nodes,
        edges,
        kinds: kinds(),
        outlines: if any_modulated {
            vec![("modulated neuron (k > 0)".to_string(), RED)]
        } else {
            Vec::new()
        },
    }
}

/// Draws `spec` to `path` (`.svg` or `.png`, written atomically).
pub fn draw_network(spec: &NetworkSpec, title: &str, path: &Path) -> Result<(), LabError> {
    Ok(network_graph(spec, title).render(path)?)
}
