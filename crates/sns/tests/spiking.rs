//! Spiking neurons and synapses (docs/model.md, "Spiking neurons and
//! synapses") against hand-computed traces, analytic spike intervals,
//! invariants and the checks of every field.

use sns::{compile, NetworkSpec, NeuronSpec, SpikeSpec, Var};

const DT: f64 = 1e-4;

/// One spiking neuron driven by the constant input `x`.
fn lone_neuron(tau: f64, spike: SpikeSpec) -> NetworkSpec {
    let mut spec = NetworkSpec::default();
    spec.add_neuron(NeuronSpec::new("n", tau).spiking(spike));
    spec.add_input("x", "n", 1.0);
    spec
}

/// The steps (1-based) at which neuron `i` spiked, over `steps` steps.
fn spike_steps(spec: &NetworkSpec, x: &[f64], steps: usize, i: usize) -> Vec<usize> {
    let net = compile(spec, DT).unwrap();
    let mut s = net.state();
    (1..=steps)
        .filter(|_| {
            net.step(&mut s, x);
            s.var(Var::S)[i] == 1.0
        })
        .collect()
}

#[test]
fn constant_input_without_adaptation_spikes_at_the_analytic_interval() {
    // m = 0, leak 1: theta stays theta0 (to rounding). After a reset to
    // 0 the membrane is h_t = x (1 - (1 - z)^t), z = dt / (tau + dt), so
    // it crosses theta0 at the first t with (1 - z)^t < 1 - theta0 / x.
    let (tau, x, theta0) = (0.005, 0.5, 0.05);
    let spec = lone_neuron(tau, SpikeSpec::new(theta0, 0.005));
    let z = DT / (tau + DT);
    let period = ((1.0 - theta0 / x).ln() / (1.0 - z).ln()).floor() as usize + 1;
    let spikes = spike_steps(&spec, &[x], 2000, 0);
    assert!(spikes.len() > 10, "{spikes:?}");
    assert_eq!(spikes[0], period);
    for w in spikes.windows(2) {
        assert_eq!(w[1] - w[0], period, "{spikes:?}");
    }
}

/// The documented step of one spiking neuron with constant input `x`,
/// written out plainly: its spike steps, membrane and threshold traces.
fn hand_trace(tau: f64, x: f64, sp: &SpikeSpec, steps: usize) -> (Vec<usize>, Vec<f64>, Vec<f64>) {
    let (mut h, mut theta) = (0.0_f64, sp.theta0);
    let keep = sp.tau_theta / (sp.tau_theta + DT * sp.leak);
    let gain = DT / (sp.tau_theta + DT * sp.leak);
    let z0 = DT / (tau + DT);
    let (mut spikes, mut hs, mut ths) = (vec![], vec![], vec![]);
    for t in 1..=steps {
        theta = keep * theta + gain * (sp.leak * sp.theta0 + sp.m * h);
        h = (1.0 - z0) * h + z0 * x;
        if h > theta {
            h = sp.reset;
            theta = (theta + sp.increment).max(sp.floor.unwrap_or(f64::NEG_INFINITY));
            spikes.push(t);
        }
        hs.push(h);
        ths.push(theta);
    }
    (spikes, hs, ths)
}

#[test]
fn threshold_adaptation_follows_the_hand_computed_trace_and_slows_the_train() {
    // m > 0: the threshold rises with the membrane, so the intervals grow
    // from the first toward a longer steady interval.
    let (tau, x) = (0.005, 0.8);
    let mut sp = SpikeSpec::new(0.05, 0.02);
    sp.m = 1.0;
    sp.reset = -0.01;
    sp.increment = 0.004;
    sp.floor = Some(0.03);
    let spec = lone_neuron(tau, sp.clone());
    let net = compile(&spec, DT).unwrap();
    let mut s = net.state();
    let (spikes, hs, ths) = hand_trace(tau, x, &sp, 3000);
    let mut ours = vec![];
    for t in 1..=3000 {
        net.step(&mut s, &[x]);
        if s.var(Var::S)[0] == 1.0 {
            ours.push(t);
        }
        let th = net.thresholds(&s)[0];
        assert!((s.h()[0] - hs[t - 1]).abs() < 1e-13, "h at step {t}");
        assert!((th - ths[t - 1]).abs() < 1e-13, "theta at step {t}");
    }
    assert_eq!(ours, spikes);
    let isi: Vec<usize> = spikes.windows(2).map(|w| w[1] - w[0]).collect();
    assert!(isi.len() > 10);
    assert!(isi[0] < *isi.last().unwrap(), "{isi:?}");
}

#[test]
fn a_spiking_synapse_conducts_after_its_delay_with_the_hand_computed_conductance() {
    // pre spikes under a constant input; post is a non-spiking neuron of
    // the spiking synapse (g_max 0.4, increment 0.25: two quick spikes
    // saturate it at g_max), delay 7 steps, tau_s 2 ms.
    let (g_max, inc, tau_s, delay, e) = (0.4, 0.25, 0.002, 7_usize, 2.0);
    let mut spec = NetworkSpec::default();
    spec.add_neuron(NeuronSpec::new("pre", 0.001).spiking(SpikeSpec::new(0.05, 0.005)));
    spec.add_neuron(NeuronSpec::new("post", 0.01));
    spec.add_input("x", "pre", 1.0);
    spec.add_spiking_synapse("pre", "post", g_max, e, tau_s, delay as i64);
    spec.spiking_synapses[0].increment = Some(inc);
    let net = compile(&spec, DT).unwrap();
    let mut s = net.state();
    let (mut g, mut h) = (0.0_f64, 0.0_f64);
    let mut pre_spikes = vec![];
    let (decay, tau) = (tau_s / (tau_s + DT), 0.01);
    for t in 1..=600_usize {
        let x = if t < 300 { 0.6 } else { 0.0 };
        net.step(&mut s, &[x]);
        // The hand computation: decay, membrane with g (e - h), jump.
        g *= decay;
        h = (tau * h + DT * (g * e)) / (tau + DT * (1.0 + g));
        if s.var(Var::S)[0] == 1.0 {
            pre_spikes.push(t);
        }
        if pre_spikes.contains(&(t.wrapping_sub(delay))) {
            g = (g + inc).min(g_max);
        }
        assert!(
            (net.spike_conductance(&s, 1) - g).abs() < 1e-15,
            "g at step {t}"
        );
        assert!((s.h()[1] - h).abs() < 1e-12, "h at step {t}");
        if t < pre_spikes
            .first()
            .copied()
            .unwrap_or(usize::MAX)
            .saturating_add(delay)
        {
            assert_eq!(s.h()[1], 0.0, "no conductance before the delay, step {t}");
        }
    }
    assert!(pre_spikes.len() >= 3, "{pre_spikes:?}");
    assert!(g < 1e-6, "the conductance decays after the input stops");
}

/// `pre` (or two copies of it) driving `a` and `b` through spiking synapses
/// of equal tau_s, delay and increment / g_max, and `a` driving `b`.
fn fan_out(copies: bool) -> NetworkSpec {
    let mut spec = NetworkSpec::default();
    let pres: &[&str] = if copies { &["pre", "pre2"] } else { &["pre"] };
    for p in pres {
        spec.add_neuron(NeuronSpec::new(*p, 0.002).spiking(SpikeSpec::new(0.05, 0.005)));
        spec.add_input("x", p, 1.0);
    }
    for name in ["a", "b"] {
        let mut sp = SpikeSpec::new(0.1, 0.01);
        sp.m = 0.5;
        spec.add_neuron(NeuronSpec::new(name, 0.004).spiking(sp));
    }
    spec.add_spiking_synapse("pre", "a", 3.0, 3.0, 0.002, 3);
    spec.add_spiking_synapse(pres[pres.len() - 1], "b", 1.0, 3.0, 0.002, 3);
    spec.add_spiking_synapse("a", "b", 0.3, -1.0, 0.002, 0);
    spec
}

#[test]
fn synapses_sharing_a_presynaptic_train_share_one_trace_exactly() {
    // The shared trace is only a layout: a and b step the same bits as
    // with a copy of pre each. And a batch steps like its states alone.
    let shared = compile(&fan_out(false), DT).unwrap();
    let copied = compile(&fan_out(true), DT).unwrap();
    assert_eq!(shared.spiking_synapse_count(), 3);
    let (mut s1, mut s2) = (shared.state(), copied.state());
    let mut batch = shared.batch_state(5);
    let mut spikes = 0.0;
    for t in 0..2000 {
        let x: Vec<f64> = (0..5)
            .map(|k| 0.3 + 0.1 * k as f64 + (t % 7) as f64 * 0.01)
            .collect();
        shared.step_batch(&mut batch, &x);
        shared.step(&mut s1, &x[2..3]);
        copied.step(&mut s2, &x[2..3]);
        assert_eq!(&s1.h()[1..], &s2.h()[2..], "step {t}");
        spikes += s1.var(Var::S)[2];
    }
    assert!(spikes > 5.0, "a spikes ({spikes})");
    assert_eq!(batch.get(2).unwrap(), s1);
}

#[test]
fn random_spiking_networks_step_the_same_bits_in_any_batch_and_thread_count() {
    let spec = sns::bench::random_spiking_spec(60, 0.3, 3).unwrap();
    let mut net = compile(&spec, DT).unwrap();
    let mut a = net.state();
    let mut count = 0.0;
    for _ in 0..3000 {
        net.step(&mut a, &[]);
        count += a.var(Var::S).iter().sum::<f64>();
    }
    assert!(count > 100.0, "the network spikes ({count} spikes)");
    net.set_threads(3).unwrap();
    let mut b = net.state();
    for _ in 0..3000 {
        net.step(&mut b, &[]);
    }
    assert_eq!(a, b);
    net.limit_simd(false, false, false);
    let mut c = net.state();
    for _ in 0..3000 {
        net.step(&mut c, &[]);
    }
    assert_eq!(a, c);
}

#[test]
fn spiking_networks_read_back_from_toml_equal() {
    let text = r#"
[[neuron]]
name = "p"
tau = 0.005
spike = { theta0 = 0.05, tau_theta = 0.005, m = -1.0, reset = -0.005, leak = 2.0, increment = 0.01, floor = 0.0 }

[[neuron]]
name = "q"
tau = 0.005

[[input]]
name = "x"
to = "p"

[[spiking_synapse]]
from = "p"
to = "q"
g_max = 0.05
e = 9.7
tau_s = 0.001
delay = 5
increment = 0.01
"#;
    let spec = NetworkSpec::from_toml_str(text).unwrap();
    let sp = spec.neurons[0].spike.as_ref().unwrap();
    assert_eq!((sp.leak, sp.floor, sp.increment), (2.0, Some(0.0), 0.01));
    assert_eq!(spec.spiking_synapses[0].delay, 5);
    let back = NetworkSpec::from_toml_str(&spec.to_toml_string().unwrap()).unwrap();
    assert_eq!(back, spec);
    assert!(spec.has_spiking());
}

/// The error of `text` with the neuron table `spike` and the synapse
/// fields `syn` (a valid file otherwise).
fn error_of(spike: &str, syn: &str) -> String {
    let text = format!(
        "[[neuron]]\nname = \"p\"\ntau = 0.005\nspike = {{ {spike} }}\n\n\
         [[neuron]]\nname = \"q\"\ntau = 0.005\n\n\
         [[spiking_synapse]]\n{syn}\n"
    );
    let dir = std::env::temp_dir().join(format!("sns-spiking-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // One file per call: the tests run in parallel, and two texts of one
    // length would otherwise share a name.
    static CALLS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let call = CALLS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let path = dir.join(format!("net{call}.toml"));
    std::fs::write(&path, &text).unwrap();
    let e = NetworkSpec::load(&path).unwrap_err().to_string();
    std::fs::remove_file(&path).unwrap();
    e
}

const SPIKE: &str = "theta0 = 0.05, tau_theta = 0.005";
const SYN: &str = "from = \"p\"\nto = \"q\"\ng_max = 0.1\ne = 2.0\ntau_s = 0.001";

#[test]
fn every_spiking_field_is_checked_naming_the_item_field_and_value() {
    let cases = [
        (
            "theta0 = nan, tau_theta = 0.005",
            SYN,
            "neuron #1 (p): theta0 = NaN is not allowed (must be finite)",
        ),
        (
            "theta0 = 0.05, tau_theta = 0.0",
            SYN,
            "neuron #1 (p): tau_theta = 0 is not allowed (must be > 0 s)",
        ),
        (
            "theta0 = 0.05, tau_theta = 0.005, m = inf",
            SYN,
            "m = inf is not allowed (must be finite)",
        ),
        (
            "theta0 = 0.05, tau_theta = 0.005, reset = nan",
            SYN,
            "reset = NaN is not allowed",
        ),
        (
            "theta0 = 0.05, tau_theta = 0.005, leak = -1.0",
            SYN,
            "leak = -1 is not allowed (must be >= 0)",
        ),
        (
            "theta0 = 0.05, tau_theta = 0.005, increment = -inf",
            SYN,
            "increment = -inf is not allowed",
        ),
        (
            "theta0 = 0.05, tau_theta = 0.005, floor = nan",
            SYN,
            "floor = NaN is not allowed",
        ),
        ("theta0 = 0.05", SYN, "missing field `tau_theta`"),
        (
            "theta0 = 0.05, tau_theta = 0.005, gain = 1.0",
            SYN,
            "unknown field `gain`",
        ),
    ];
    for (spike, syn, want) in cases {
        let got = error_of(spike, syn);
        assert!(got.contains(want), "{got:?} lacks {want:?}");
        assert!(got.contains(".toml:"), "{got:?} names no file and line");
    }
}

#[test]
fn every_spiking_synapse_field_is_checked_naming_the_item_field_and_value() {
    let syn = |extra: &str| format!("{SYN}\n{extra}");
    let cases = [
        (
            SYN.replace("g_max = 0.1", "g_max = -0.1"),
            "spiking_synapse #1 (p -> q): g_max = -0.1 is not allowed (must be >= 0)",
        ),
        (SYN.replace("e = 2.0", "e = nan"), "e = NaN is not allowed"),
        (
            SYN.replace("tau_s = 0.001", "tau_s = 0.0"),
            "tau_s = 0 is not allowed (must be > 0 s)",
        ),
        (syn("delay = -1"), "delay = -1 is not allowed (whole steps"),
        (syn("delay = 2.5"), "delay"),
        (
            syn("increment = -0.5"),
            "increment = -0.5 is not allowed (must be >= 0)",
        ),
        (
            SYN.replace("from = \"p\"", "from = \"q\""),
            "from = \"q\" is not a spiking neuron",
        ),
        (
            SYN.replace("to = \"q\"", "to = \"r\""),
            "to = \"r\" names no neuron",
        ),
        (syn("weight = 1.0"), "unknown field `weight`"),
    ];
    for (syn, want) in cases {
        let got = error_of(SPIKE, &syn);
        assert!(got.contains(want), "{got:?} lacks {want:?}");
    }
}

#[test]
fn plasticity_in_a_spiking_network_is_refused_by_name() {
    let mut spec = lone_neuron(0.005, SpikeSpec::new(0.05, 0.005));
    spec.add_neuron(NeuronSpec::new("m", 0.01));
    spec.plasticity.push(
        toml::from_str(
            "param = \"bias\"\nneuron = \"m\"\nup = \"n\"\neta = 0.1\ntau_e = 1.0\nlo = -1.0\nhi = 1.0",
        )
        .unwrap(),
    );
    let e = compile(&spec, DT).unwrap_err().to_string();
    assert!(
        e.contains("plasticity is not supported in a network with spiking"),
        "{e}"
    );
}

#[test]
fn gradient_training_is_refused_for_spiking_networks_with_the_reason() {
    let spec = lone_neuron(0.005, SpikeSpec::new(0.05, 0.005));
    let e = spec.refuse_spiking().unwrap_err().to_string();
    assert!(
        e.starts_with("spiking neuron \"n\" is not differentiable"),
        "{e}"
    );
    assert!(e.contains("spike events"), "{e}");
    let mut plain = NetworkSpec::default();
    plain.add_neuron(NeuronSpec::new("a", 0.01));
    assert!(plain.refuse_spiking().is_ok());
    assert!(!compile(&plain, DT).unwrap().has_spiking());
}

#[test]
fn golden_digest_of_a_spiking_trace() {
    // h, y and the spikes of every step of a random spiking network with
    // delayed synapses: any changed bit of the 360,000 values changes it.
    let mut spec = sns::bench::random_spiking_spec(60, 0.2, 11).unwrap();
    for (k, s) in spec.spiking_synapses.iter_mut().enumerate() {
        s.delay = (k % 4) as i64 * 3;
        s.tau_s = 0.001 * (1 + k % 3) as f64;
    }
    let net = compile(&spec, DT).unwrap();
    let mut s = net.state();
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for _ in 0..2000 {
        net.step(&mut s, &[]);
        for v in s.h().iter().chain(s.y()).chain(s.var(Var::S)) {
            for b in v.to_bits().to_le_bytes() {
                h ^= b as u64;
                h = h.wrapping_mul(0x0100_0000_01b3);
            }
        }
    }
    assert_eq!(format!("{h:016x}"), "040b21bc95ec2d48");
}
