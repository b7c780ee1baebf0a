//! Plasticity (docs/model.md, "Plasticity"): each rule's update against a
//! hand computation from the documented equations, bounds, saving and
//! reloading what was learned, learning rate 0 against the network
//! without the rule, batches, and the refusals of bad rules.

use sns::{compile, Network, NetworkSpec, NeuronSpec, PlasticitySpec, ShortTermSpec, State};

const DT: f64 = 0.01;

fn close(a: f64, b: f64, what: &str) {
    assert!(
        (a - b).abs() <= 1e-12 * (1.0 + b.abs()),
        "{what}: {a} vs hand {b}"
    );
}

/// `pre` (tau 0, bias 1: y = 1 from step 1) drives `post` (tau 0.1) through
/// `w`, `v`; `good` (tau 0, bias `good_bias`) is the experience signal.
fn tiny(w: f64, v: f64, good_bias: f64) -> NetworkSpec {
    let mut spec = NetworkSpec::default();
    spec.add_neuron(NeuronSpec::new("pre", 0.0).bias(1.0));
    spec.add_neuron(NeuronSpec::new("post", 0.1));
    spec.add_neuron(NeuronSpec::new("good", 0.0).bias(good_bias));
    spec.add_synapse("pre", "post", w, v);
    spec
}

#[test]
fn short_term_plasticity_matches_hand_computation() {
    let mut spec = tiny(0.8, 0.0, 0.0);
    spec.short_term.push(ShortTermSpec {
        from: "pre".into(),
        to: "post".into(),
        tau_f: 0.05,
        tau_d: 0.2,
        base: 0.4,
        facilitation: 3.0,
        depression: 2.0,
    });
    let net = compile(&spec, DT).unwrap();
    let mut s = net.state();
    // By hand: u_0 = base, x_0 = 1, y_pre,0 = 0, h_post,0 = 0.
    let (tau_f, tau_d, base, f, d) = (0.05, 0.2, 0.4, 3.0, 2.0);
    let (mut u, mut x, mut y_pre, mut h) = (base, 1.0, 0.0f64, 0.0);
    let z0 = DT / (0.1 + DT);
    for t in 1..=40 {
        let p = y_pre.clamp(0.0, 1.0);
        u = (tau_f * u + DT * (base + f * p)) / (tau_f + DT * (1.0 + f * p));
        x = (tau_d * x + DT) / (tau_d + DT * (1.0 + d * p * u));
        let w_eff = 0.8 * ((u / base) * x);
        h = (1.0 - z0) * h + z0 * (w_eff * y_pre);
        net.step(&mut s, &[]);
        close(s.h()[1], h, &format!("h_post at step {t}"));
        y_pre = 1.0;
    }
    // Facilitation first raises the synapse above its static strength,
    // depression then wears it down below its peak.
    assert!(u > 0.84 && x < 0.5, "u = {u}, x = {x}");
}

#[test]
fn three_factor_rule_matches_hand_computation() {
    // post's k is learned: trace of y_pre y_post, gated by good's output 0.6.
    let mut spec = tiny(0.5, 0.0, 0.6);
    spec.neuron_mut("post").unwrap().k = 0.5;
    spec.add_modulatory("pre", "post", 1.0);
    let mut rule = PlasticitySpec::neuron("k", "post", "good", 2.0, 0.3, 0.0, 10.0);
    rule.pre = Some("pre".into());
    spec.plasticity.push(rule);
    let net = compile(&spec, DT).unwrap();
    assert_eq!(net.learned_names(), ["post.k"]);
    let mut s = net.state();
    let (tau_m, beta, z0) = (1.0, 0.1, DT / (0.1 + DT));
    let (mut h, mut a, mut theta, mut e) = (0.0f64, 0.0f64, 0.5, 0.0);
    let (mut y_pre, mut y_post) = (0.0f64, 0.0f64);
    for t in 1..=50 {
        h = (1.0 - z0) * h + z0 * (0.5 * y_pre);
        let um = y_pre; // delay 0 s: one step
        let c = beta + (1.0 - beta) * um;
        a = (tau_m * a + DT * um) / (tau_m + DT * c);
        y_post = h.clamp(0.0, 1.0) * (1.0 + theta * a);
        y_pre = 1.0;
        e = (0.3 * e + DT * (y_pre * y_post)) / (0.3 + DT);
        theta = (theta + 2.0 * 0.6 * e * DT).clamp(0.0, 10.0);
        net.step(&mut s, &[]);
        close(s.y()[1], y_post, &format!("y_post at step {t}"));
        let (l, tr) = (net.learned(&s), net.traces(&s));
        close(l[0].1, theta, &format!("k at step {t}"));
        close(tr[0].1, e, &format!("trace at step {t}"));
    }
    assert!(theta > 0.6, "k learned upward: {theta}");
    let _ = y_post;
}

#[test]
fn synapse_rule_with_down_modulator_lowers_w_and_stays_in_bounds() {
    // w of pre -> post with trace y_pre y_post, lowered by good (y = 1).
    let mut spec = tiny(0.9, 0.0, 1.0);
    let mut rule = PlasticitySpec::synapse("w", "pre", "post", "good", 50.0, 0.02, 0.25, 1.0);
    rule.down = rule.up.take();
    spec.plasticity.push(rule);
    let net = compile(&spec, DT).unwrap();
    assert_eq!(net.learned_names(), ["pre->post.w"]);
    let mut s = net.state();
    let (mut h, mut theta, mut e, mut y_pre) = (0.0f64, 0.9, 0.0, 0.0f64);
    let z0 = DT / (0.1 + DT);
    let mut lowest = f64::INFINITY;
    for t in 1..=400 {
        h = (1.0 - z0) * h + z0 * (theta * y_pre);
        y_pre = 1.0;
        e = (0.02 * e + DT * (y_pre * h.clamp(0.0, 1.0))) / (0.02 + DT);
        theta = (theta + 50.0 * (0.0 - 1.0) * e * DT).clamp(0.25, 1.0);
        net.step(&mut s, &[]);
        let got = net.learned(&s)[0].1;
        close(got, theta, &format!("w at step {t}"));
        assert!((0.25..=1.0).contains(&got), "w = {got} left its bounds");
        lowest = lowest.min(got);
    }
    assert_eq!(lowest, 0.25, "the lower bound is reached and held");
}

#[test]
fn upper_bound_holds_for_tied_integrator_tau() {
    // Two tied neurons' tau learned together, driven up hard by good.
    let mut spec = tiny(0.5, 0.0, 1.0);
    spec.add_neuron(NeuronSpec::new("twin", 0.1));
    let mut rule = PlasticitySpec::neuron("tau", "post", "good", 1e3, 0.0, 0.0, 0.3);
    rule.tied = vec!["twin".into()];
    rule.post = Some("good".into());
    spec.plasticity.push(rule);
    let net = compile(&spec, DT).unwrap();
    let mut s = net.state();
    for _ in 0..200 {
        net.step(&mut s, &[]);
        let k = net.learned(&s)[0].1;
        assert!((0.0..=0.3).contains(&k), "tau = {k}");
    }
    assert_eq!(net.learned(&s)[0].1, 0.3);
    let learned = spec.with_learned(&net, &s).unwrap();
    assert_eq!(learned.neurons[1].tau, 0.3);
    assert_eq!(learned.neurons[3].tau, 0.3, "the tied neuron follows");
}

/// A network with long rows (> 16 entries), conductances, tau = 0 neurons,
/// modulation (both signs) and inputs: the kernel's every row class.
fn busy() -> NetworkSpec {
    let mut spec = NetworkSpec::default();
    let n = 24;
    for i in 0..n {
        let tau = if i % 5 == 3 {
            0.0
        } else {
            0.02 + 0.003 * i as f64
        };
        let mut nr = NeuronSpec::new(format!("n{i}"), tau).bias(0.05 * (i % 7) as f64 - 0.1);
        if i % 6 == 2 {
            nr = nr.modulated(1.5, if i % 4 == 2 { 1 } else { -1 });
        }
        spec.add_neuron(nr);
    }
    for i in 0..n {
        for j in 0..n {
            let long = i == 0 || i == 7;
            if long || (i * 7 + j * 3) % 5 == 0 {
                let w = ((i * 13 + j * 7) % 11) as f64 / 11.0 - 0.45;
                let v = if (i + j) % 4 == 0 { 0.3 } else { 0.0 };
                spec.add_synapse(&format!("n{j}"), &format!("n{i}"), w, v);
            }
        }
    }
    for i in (2..n).step_by(6) {
        spec.add_modulatory(&format!("n{}", (i + 1) % n), &format!("n{i}"), 0.8);
    }
    spec.add_input("x", "n1", 1.0);
    spec.add_input("z", "n5", 0.7);
    spec
}

fn inputs(t: usize, k: usize) -> [f64; 2] {
    [
        ((t + 3 * k) as f64 * 0.05).sin() + 0.5,
        ((t * k) % 7) as f64 / 7.0,
    ]
}

/// Zero-rate rules on a k, a tau, a bias, a w and a v of [`busy`].
fn with_zero_rules(mut spec: NetworkSpec) -> NetworkSpec {
    let r = |p: &str, n: &str| PlasticitySpec::neuron(p, n, "n4", 0.0, 0.1, -5.0, 5.0);
    spec.plasticity.push(PlasticitySpec {
        lo: 0.0,
        ..r("k", "n2")
    });
    spec.plasticity.push(PlasticitySpec {
        lo: 0.0,
        ..r("tau", "n6")
    });
    spec.plasticity.push(r("bias", "n9"));
    let (f, t) = ("n4", "n0");
    let w = spec
        .synapses
        .iter()
        .find(|s| s.from == f && s.to == t)
        .unwrap()
        .clone();
    assert!(w.v > 0.0, "a conductance synapse");
    spec.plasticity.push(PlasticitySpec::synapse(
        "w", f, t, "n4", 0.0, 0.0, -5.0, 5.0,
    ));
    spec.plasticity
        .push(PlasticitySpec::synapse("v", f, t, "n3", 0.0, 0.5, 0.0, 5.0));
    spec
}

fn assert_same(a: &State, b: &State, what: &str) {
    let bits = |s: &State| {
        (s.h().iter().chain(s.y()).chain(s.a()))
            .map(|v| v.to_bits())
            .collect::<Vec<_>>()
    };
    assert_eq!(bits(a), bits(b), "{what}");
}

#[test]
fn zero_learning_rate_steps_bit_identically_to_the_network_without_rules() {
    let plain = compile(&busy(), DT).unwrap();
    let rules = compile(&with_zero_rules(busy()), DT).unwrap();
    assert!(!plain.has_plasticity() && rules.has_plasticity());
    let (mut a, mut b) = (plain.state(), rules.state());
    let mut batch = rules.batch_state(3);
    for t in 0..600 {
        let x = inputs(t, 0);
        plain.step(&mut a, &x);
        rules.step(&mut b, &x);
        assert_same(&a, &b, &format!("step {t}"));
        let xb: Vec<f64> = (0..3).flat_map(|k| inputs(t, k)).collect();
        rules.step_batch(&mut batch, &xb);
    }
    let start: Vec<f64> = rules.learned(&rules.state()).iter().map(|v| v.1).collect();
    let end: Vec<f64> = rules.learned(&b).iter().map(|v| v.1).collect();
    assert_eq!(start, end, "rate 0 learns nothing");
    // The batch's first state had the same inputs as the lone state.
    assert_same(&batch.get(0).unwrap(), &b, "batch state 0");
    assert!(batch.is_finite());
}

/// [`busy`] with rules that do learn, and a short-term synapse.
fn learning() -> NetworkSpec {
    let mut spec = with_zero_rules(busy());
    for (i, r) in spec.plasticity.iter_mut().enumerate() {
        r.eta = 0.5 + i as f64;
        r.down = Some("n8".into());
    }
    spec.short_term.push(ShortTermSpec {
        from: "n3".into(),
        to: "n0".into(),
        tau_f: 0.1,
        tau_d: 0.3,
        base: 0.5,
        facilitation: 1.0,
        depression: 1.5,
    });
    spec
}

#[test]
fn batch_states_learn_like_lone_states() {
    let net = compile(&learning(), DT).unwrap();
    let mut batch = net.batch_state(5);
    let mut lone: Vec<State> = (0..5).map(|_| net.state()).collect();
    for t in 0..300 {
        let xb: Vec<f64> = (0..5).flat_map(|k| inputs(t, k)).collect();
        net.step_batch(&mut batch, &xb);
        for (k, s) in lone.iter_mut().enumerate() {
            net.step(s, &inputs(t, k));
        }
    }
    for (k, s) in lone.iter().enumerate() {
        assert_eq!(batch.get(k).unwrap(), *s, "state {k}");
    }
    let moved = net
        .learned(&lone[1])
        .iter()
        .zip(net.learned(&net.state()))
        .any(|(a, b)| a.1 != b.1);
    assert!(moved, "the rules learned something");
}

#[test]
fn saved_learned_network_reloads_bit_exactly() {
    let spec = learning();
    let net = compile(&spec, DT).unwrap();
    let mut s = net.state();
    for t in 0..250 {
        net.step(&mut s, &inputs(t, 1));
    }
    let text = spec
        .with_learned(&net, &s)
        .unwrap()
        .to_toml_string()
        .unwrap();
    let back = NetworkSpec::from_toml_str(&text).unwrap();
    let net2 = compile(&back, DT).unwrap();
    let fresh = net2.state();
    let bits = |v: Vec<(String, f64)>| {
        v.into_iter()
            .map(|(n, x)| (n, x.to_bits()))
            .collect::<Vec<_>>()
    };
    assert_eq!(bits(net2.learned(&fresh)), bits(net.learned(&s)));
    assert_eq!(bits(net2.traces(&fresh)), bits(net.traces(&s)));
    // The reloaded network continues exactly as the learned state carried over.
    let (mut a, mut b) = (net.carry_learned(&s), fresh);
    for t in 0..200 {
        net.step(&mut a, &inputs(t, 2));
        net2.step(&mut b, &inputs(t, 2));
    }
    assert_eq!(a, b);
    // Writing it again gives the same text.
    let again = back
        .with_learned(&net2, &net2.state())
        .unwrap()
        .to_toml_string()
        .unwrap();
    assert_eq!(again, text);
}

#[test]
fn set_learned_checks_name_and_bounds() {
    let net = compile(&learning(), DT).unwrap();
    let mut s = net.state();
    net.set_learned(&mut s, "n9.bias", 1.25).unwrap();
    assert_eq!(net.learned(&s)[2], ("n9.bias".to_string(), 1.25));
    let e = net
        .set_learned(&mut s, "n9.bias", 7.0)
        .unwrap_err()
        .to_string();
    assert_eq!(
        e,
        "plasticity #3 (n9.bias): the value 7 is outside [lo, hi] = [-5, 5]"
    );
    let e = net
        .set_learned(&mut s, "nope", 0.0)
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("no learned value is named \"nope\" (the network's are: n2.k, n6.tau"),
        "{e}"
    );
}

const BASE: &str = r#"
dt = 0.01
[[neuron]]
name = "a"
tau = 0.1
[[neuron]]
name = "b"
tau = 0.1
k = 1.0
[[synapse]]
from = "a"
to = "b"
w = 0.5
"#;

fn refused(extra: &str) -> String {
    NetworkSpec::from_toml_str(&format!("{BASE}{extra}"))
        .unwrap_err()
        .to_string()
}

const RULE: &str = "[[plasticity]]\nparam = \"k\"\nneuron = \"b\"\nup = \"a\"\n";

#[test]
fn bad_rules_are_refused_naming_rule_field_and_value() {
    let cases = [
        (format!("{RULE}eta = -1.0\ntau_e = 1.0\nlo = 0.0\nhi = 2.0\n"), "plasticity #1 (b.k): eta = -1 is not allowed (must be >= 0)"),
        (format!("{RULE}eta = 1.0\ntau_e = -0.5\nlo = 0.0\nhi = 2.0\n"), "plasticity #1 (b.k): tau_e = -0.5 is not allowed (must be >= 0 s)"),
        (format!("{RULE}eta = 1.0\ntau_e = 1.0\nlo = 3.0\nhi = 2.0\n"), "plasticity #1 (b.k): the bounds cross: lo = 3 > hi = 2"),
        (format!("{RULE}eta = 1.0\ntau_e = 1.0\nlo = 2.0\nhi = 3.0\n"), "plasticity #1 (b.k): the start value k = 1 is outside [lo, hi] = [2, 3]"),
        (format!("{RULE}eta = 1.0\ntau_e = 1.0\nlo = -1.0\nhi = 3.0\n"), "plasticity #1 (b.k): lo = -1 is not allowed (must be >= 0, like k)"),
        ("[[plasticity]]\nparam = \"gain\"\nneuron = \"b\"\nup = \"a\"\neta = 1.0\ntau_e = 1.0\nlo = 0.0\nhi = 2.0\n".into(), "plasticity #1 (b.gain): param = \"gain\" is not a plastic parameter (k, tau or bias of a neuron; w or v of a synapse)"),
        ("[[plasticity]]\nparam = \"k\"\nneuron = \"c\"\nup = \"a\"\neta = 1.0\ntau_e = 1.0\nlo = 0.0\nhi = 2.0\n".into(), "plasticity #1 (c.k): neuron = \"c\" names no neuron of this network"),
        ("[[plasticity]]\nparam = \"w\"\nfrom = \"b\"\nto = \"a\"\nup = \"a\"\neta = 1.0\ntau_e = 1.0\nlo = 0.0\nhi = 2.0\n".into(), "plasticity #1 (b->a.w): there is no synapse b -> a to learn"),
        ("[[plasticity]]\nparam = \"k\"\nneuron = \"b\"\neta = 1.0\ntau_e = 1.0\nlo = 0.0\nhi = 2.0\n".into(), "plasticity #1 (b.k): names no modulator neuron: give `up` (raises the value), `down` (lowers it) or both"),
        (format!("{RULE}eta = 1.0\ntau_e = 1.0\nlo = 0.0\nhi = 2.0\n{RULE}eta = 1.0\ntau_e = 1.0\nlo = 0.0\nhi = 2.0\nname = \"other\"\n"), "plasticity #2 (other): k of neuron b is already learned by plasticity #1"),
        ("[[short_term]]\nfrom = \"a\"\nto = \"b\"\ntau_f = -1.0\ntau_d = 1.0\n".into(), "short_term #1 (a -> b): tau_f = -1 is not allowed (must be >= 0 s)"),
        ("[[short_term]]\nfrom = \"a\"\nto = \"b\"\ntau_f = 1.0\ntau_d = 1.0\nbase = 0.0\n".into(), "short_term #1 (a -> b): base = 0 is not allowed (must be in (0, 1])"),
        ("[[short_term]]\nfrom = \"b\"\nto = \"b\"\ntau_f = 1.0\ntau_d = 1.0\n".into(), "short_term #1 (b -> b): there is no synapse b -> b to make plastic"),
    ];
    for (extra, want) in cases {
        assert_eq!(refused(&extra), want, "for\n{extra}");
    }
    // A misspelt field is refused by the schema.
    assert!(refused(&format!(
        "{RULE}eta = 1.0\ntau_e = 1.0\nlo = 0.0\nhi = 2.0\nrate = 3.0\n"
    ))
    .contains("unknown field `rate`"));
}

#[test]
fn a_bad_rule_in_a_file_names_the_file_and_line() {
    let dir = std::env::temp_dir().join(format!("sns-plastic-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("bad.toml");
    std::fs::write(
        &path,
        format!("{BASE}{RULE}eta = 1.0\ntau_e = -2.0\nlo = 0.0\nhi = 2.0\n"),
    )
    .unwrap();
    let e = NetworkSpec::load(&path).unwrap_err().to_string();
    assert_eq!(
        e,
        format!(
            "{}:19: plasticity #1 (b.k): tau_e = -2 is not allowed (must be >= 0 s)",
            path.display()
        )
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_network_without_plasticity_has_no_learned_values() {
    let net: Network = compile(&busy(), DT).unwrap();
    assert!(net.learned(&net.state()).is_empty() && net.learned_names().is_empty());
}
