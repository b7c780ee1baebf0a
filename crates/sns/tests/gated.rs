//! Electrical synapses and gated ion channels (docs/model.md, "Electrical
//! synapses and gated channels"): steady states against their analytic
//! values, the gates' activation curves against their formula, the file
//! format's checks and round trip, batches against single states.

use sns::{compile, ChannelSpec, GateSpec, NetworkSpec, NeuronSpec};

const DT: f64 = 0.001;

fn run(spec: &NetworkSpec, steps: usize) -> (sns::Network, sns::State) {
    let net = compile(spec, DT).unwrap();
    let mut s = net.state();
    let x = vec![0.0; net.input_names().len()];
    for _ in 0..steps {
        net.step(&mut s, &x);
    }
    (net, s)
}

/// `p` (bias b) and `q` joined by an electrical synapse of conductance g.
fn pair(b_p: f64, b_q: f64, g: f64, rectified: bool) -> NetworkSpec {
    let mut spec = NetworkSpec::default();
    spec.add_neuron(NeuronSpec::new("p", 0.01).bias(b_p));
    spec.add_neuron(NeuronSpec::new("q", 0.02).bias(b_q));
    spec.add_electrical("p", "q", g, rectified);
    spec
}

#[test]
fn electrical_synapse_reaches_its_analytic_steady_state() {
    // h_p (1 + g) = b + g h_q, h_q (1 + g) = g h_p:
    // h_p = b (1 + g) / (1 + 2g), h_q = g b / (1 + 2g).
    let (b, g) = (0.8, 0.7);
    for rectified in [false, true] {
        let (_, s) = run(&pair(b, 0.0, g, rectified), 2000);
        let (hp, hq) = (s.h()[0], s.h()[1]);
        assert!(
            (hp - b * (1.0 + g) / (1.0 + 2.0 * g)).abs() < 1e-12,
            "{rectified}: {hp}"
        );
        assert!(
            (hq - g * b / (1.0 + 2.0 * g)).abs() < 1e-12,
            "{rectified}: {hq}"
        );
    }
}

#[test]
fn rectified_synapse_does_not_conduct_backwards() {
    // Driven from `to`: h_to > h_from, so no current flows either way.
    let (_, s) = run(&pair(0.0, 0.6, 0.9, true), 2000);
    assert_eq!(s.h()[0], 0.0);
    assert!((s.h()[1] - 0.6).abs() < 1e-12);
    // The plain synapse does conduct backwards: h_from = g b / (1 + 2g).
    let (_, s) = run(&pair(0.0, 0.6, 0.9, false), 2000);
    assert!((s.h()[0] - 0.9 * 0.6 / 2.8).abs() < 1e-12);
}

fn sodium(g: f64) -> ChannelSpec {
    // Tutorial 8's persistent sodium in normalized units (R = 20 mV).
    ChannelSpec::persistent_sodium(
        g,
        5.5,
        GateSpec::new(1.0, 1.0, 1.0),
        GateSpec::new(0.5, -1.0, 0.0).tau_max(0.3),
    )
}

#[test]
fn slow_gate_settles_on_its_activation_curve() {
    // A channel of conductance 0 does not move its neuron, whose membrane
    // stays at its bias: the gate h settles on h_inf(bias).
    let mut spec = NetworkSpec::default();
    let levels: Vec<f64> = (0..11).map(|i| -0.5 + 0.2 * i as f64).collect();
    for (i, &v) in levels.iter().enumerate() {
        let mut n = NeuronSpec::new(format!("n{i}"), 0.005).bias(v).init(v);
        n.channels.push(sodium(0.0));
        spec.add_neuron(n);
    }
    let (net, s) = run(&spec, 20_000); // 20 s, over 100 times tau_max
    let gates = net.gates(&s);
    assert_eq!(net.gate_names()[3], "n3.channel1.b");
    for (i, &v) in levels.iter().enumerate() {
        let want = 1.0 / (1.0 + 0.5 * v.exp()); // slope -1, e 0: exp(-(0 - v))
        assert!(
            (gates[i] - want).abs() < 1e-12,
            "h = {v}: {} vs {want}",
            gates[i]
        );
        assert!((s.h()[i] - v).abs() < 1e-12);
    }
    // Across the curve: low at depolarized, high at hyperpolarized levels.
    assert!(gates[0] > 0.75 && gates[10] < 0.32);
}

#[test]
fn gated_neuron_settles_where_its_currents_balance() {
    // At rest: h (1 + g_c) = bias + g_c e with g_c = g m_inf(h) h_inf(h).
    let mut n = NeuronSpec::new("hc", 0.005).bias(0.1);
    n.channels.push(sodium(1.5));
    let mut spec = NetworkSpec::default();
    spec.add_neuron(n);
    let (net, s) = run(&spec, 30_000);
    let h = s.h()[0];
    let c = sodium(1.5);
    let gc = 1.5 * c.a.unwrap().steady(h) * c.b.unwrap().steady(h);
    assert!((h * (1.0 + gc) - (0.1 + gc * 5.5)).abs() < 1e-10, "h = {h}");
    assert!(h > 0.1, "sodium depolarizes: {h}");
    assert_eq!(net.gates(&s).len(), 1);
}

fn toml_net() -> String {
    r#"
[[neuron]]
name = "a"
tau = 0.005
bias = 0.3

[[neuron.channel]]
g = 1.2
e = 5.5
a = { slope = 1.0, e = 1.0 }
b = { k = 0.5, slope = -1.0, tau_max = 0.3, init = 0.6 }

[[neuron]]
name = "b"
tau = 0.005

[[electrical]]
from = "a"
to = "b"
g = 0.5

[[electrical]]
from = "b"
to = "a"
g = 0.25
rectified = true
"#
    .to_string()
}

#[test]
fn the_format_round_trips_and_batches_match_single_states() {
    let spec = NetworkSpec::from_toml_str(&toml_net()).unwrap();
    assert_eq!(
        spec.neurons[0].channels[0].b.as_ref().unwrap().init,
        Some(0.6)
    );
    let text = spec.to_toml_string().unwrap();
    assert_eq!(NetworkSpec::from_toml_str(&text).unwrap(), spec);
    let net = compile(&spec, DT).unwrap();
    let mut one = net.state();
    let mut batch = net.batch_state(3);
    assert_eq!(net.gates(&one), vec![0.6]);
    for _ in 0..500 {
        net.step(&mut one, &[]);
        net.step_batch(&mut batch, &[]);
    }
    for k in 0..3 {
        assert_eq!(batch.get(k).unwrap(), one);
    }
    assert!(one.h()[1] > 0.0 && one.h()[0] > 0.3);
}

fn refused(from: &str, to: &str) -> String {
    let text = toml_net().replacen(from, to, 1);
    NetworkSpec::from_toml_str(&text).unwrap_err().to_string()
}

#[test]
fn every_new_field_is_checked_by_name() {
    let cases = [
        (
            "g = 1.2",
            "g = -1",
            "neuron.channel #1 (a channel 1): g = -1",
        ),
        (
            "e = 5.5",
            "e = nan",
            "e = NaN is not allowed (must be finite)",
        ),
        (
            "a = { slope",
            "a = { k = 0, slope",
            "a.k = 0 is not allowed (must be > 0)",
        ),
        ("a = { slope = 1.0", "a = { slope = inf", "a.slope = inf"),
        (
            "a = { slope = 1.0, e = 1.0",
            "a = { slope = 1.0, e = 1.0, tau_max = 2",
            "a.tau_max = 2 is not allowed (must be 0 (gate a is instantaneous))",
        ),
        (
            "e = 1.0 }",
            "e = 1.0, init = 0.5 }",
            "a.init = 0.5 is not allowed (must be absent",
        ),
        (
            "e = 1.0 }",
            "e = 1.0, pow = -1 }",
            "a.pow = -1 is not allowed (must be >= 0)",
        ),
        (
            "tau_max = 0.3",
            "tau_max = -0.3",
            "b.tau_max = -0.3 is not allowed (must be >= 0 s)",
        ),
        (
            "init = 0.6",
            "init = 1.5",
            "b.init = 1.5 is not allowed (must be in [0, 1])",
        ),
        ("k = 0.5", "k = -0.5", "b.k = -0.5"),
        (
            "b = { k",
            "c = { k = 1, slope = 1, tau_max = -1 }\nb = { k",
            "c.tau_max = -1",
        ),
        (
            "g = 0.5",
            "g = -0.5",
            "electrical #1 (a -> b): g = -0.5 is not allowed (must be >= 0)",
        ),
        (
            "to = \"b\"\ng = 0.5",
            "to = \"x\"\ng = 0.5",
            "electrical #1 (a -> x): to = \"x\" names no neuron",
        ),
        (
            "to = \"b\"\ng = 0.5",
            "to = \"a\"\ng = 0.5",
            "an electrical synapse joins two different neurons",
        ),
        ("rectified = true", "rectified = 1", "rectified"),
        ("g = 1.2", "g = 1.2\ngate = 3", "unknown field `gate`"),
        ("init = 0.6", "init = 0.6, tau = 1", "unknown field `tau`"),
    ];
    for (from, to, want) in cases {
        let got = refused(from, to);
        assert!(got.contains(want), "{to}: {got}");
    }
}

#[test]
fn errors_in_a_file_name_the_line_of_the_channel() {
    let dir = std::env::temp_dir().join(format!("sns_gated_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("net.toml");
    std::fs::write(&path, toml_net().replacen("g = 1.2", "g = -1", 1)).unwrap();
    let err = NetworkSpec::load(&path).unwrap_err().to_string();
    assert!(err.contains("net.toml:8:"), "{err}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn gated_networks_refuse_plasticity_with_a_reason() {
    let mut spec = NetworkSpec::from_toml_str(&toml_net()).unwrap();
    spec.add_synapse("a", "b", 0.1, 0.0);
    spec.short_term.push(sns::ShortTermSpec {
        from: "a".into(),
        to: "b".into(),
        tau_f: 0.1,
        tau_d: 0.1,
        base: 1.0,
        facilitation: 0.0,
        depression: 0.0,
    });
    let err = compile(&spec, DT).unwrap_err().to_string();
    assert!(
        err.contains("plasticity with gated channels, electrical synapses or forward Euler"),
        "{err}"
    );
}

#[test]
fn forward_euler_is_the_explicit_step_and_is_checked() {
    let mut spec = pair(0.8, 0.0, 0.7, false);
    spec.neurons[0].channels.push(sodium(0.5));
    spec.integrator = sns::Integrator::ForwardEuler;
    let text = spec.to_toml_string().unwrap();
    assert!(text.contains("integrator = \"forward_euler\""), "{text}");
    assert_eq!(NetworkSpec::from_toml_str(&text).unwrap(), spec);
    let net = compile(&spec, DT).unwrap();
    let mut s = net.state();
    let (h0, b0) = (s.h().to_vec(), net.gates(&s)[0]);
    net.step(&mut s, &[]);
    // By hand: the gate, the channel, then h + dt/tau (num - g h), all from step 0.
    let c = sodium(0.5);
    let (a, bg) = (c.a.unwrap(), c.b.unwrap());
    let b1 = b0 + DT * ((bg.steady(h0[0]) - b0) / bg.tau(h0[0]));
    let gc = 0.5 * a.steady(h0[0]) * b1;
    let num = 0.8 + 0.7 * h0[1] + gc * 5.5;
    let g = 1.0 + 0.7 + gc;
    assert!((net.gates(&s)[0] - b1).abs() < 1e-15);
    assert!((s.h()[0] - (h0[0] + DT / 0.01 * (num - g * h0[0]))).abs() < 1e-15);
    // tau = 0 and tau_max = 0 have no explicit step.
    let mut bad = spec.clone();
    bad.neurons[1].tau = 0.0;
    let e = compile(&bad, DT).unwrap_err().to_string();
    assert!(e.contains("neuron #2 (q): tau = 0 is not allowed (must be > 0 s with integrator = \"forward_euler\")"), "{e}");
    let mut bad = spec;
    bad.neurons[0].channels[0].b.as_mut().unwrap().tau_max = 0.0;
    let e = compile(&bad, DT).unwrap_err().to_string();
    assert!(
        e.contains("b.tau_max = 0 is not allowed (must be > 0 s with integrator"),
        "{e}"
    );
    let e = NetworkSpec::from_toml_str("integrator = \"rk4\"\n[[neuron]]\nname = \"a\"\ntau = 1\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("unknown variant `rk4`"), "{e}");
}
