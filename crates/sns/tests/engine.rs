//! The engine against analytic solutions, invariants and goldens.

use proptest::prelude::*;
use sns::subnet::{self, Source};
use sns::{compile, delay_steps, Network, NetworkSpec, NeuronSpec, State};

const DT: f64 = 1.0 / 240.0;

fn run(net: &Network, s: &mut State, x: &[f64], steps: usize) {
    for _ in 0..steps {
        net.step(s, x);
    }
}

/// FNV-1a over the bits of a trace: a digest that changes with any bit.
fn fnv(values: impl IntoIterator<Item = f64>) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for v in values {
        for b in v.to_bits().to_le_bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    }
    h
}

#[test]
fn single_neuron_matches_exact_discrete_solution() {
    // tau dh/dt = -h + x, backward Euler: h_t = x + (h_0 - x) (1 - z)^t, z = dt/(tau+dt).
    let (tau, x, h0) = (0.05, 0.7, -0.3);
    let mut spec = NetworkSpec::default();
    spec.add_neuron(NeuronSpec::new("n", tau).init(h0));
    spec.add_input("x", "n", 1.0);
    let net = compile(&spec, DT).unwrap();
    let mut s = net.state();
    let z = DT / (tau + DT);
    for t in 1..=500 {
        net.step(&mut s, &[x]);
        let exact = x + (h0 - x) * (1.0 - z).powi(t);
        assert!(
            (s.h()[0] - exact).abs() < 1e-13,
            "t={t}: {} vs {exact}",
            s.h()[0]
        );
        assert_eq!(s.y()[0], s.h()[0].clamp(0.0, 1.0));
    }
}

#[test]
fn tau_zero_follows_h_hat_within_the_step() {
    let mut spec = NetworkSpec::default();
    spec.add_neuron(NeuronSpec::new("n", 0.0).bias(0.25));
    spec.add_input("x", "n", 2.0);
    let net = compile(&spec, DT).unwrap();
    let mut s = net.state();
    net.step(&mut s, &[0.1]);
    // h_1 = b + G x = 0.25 + 0.2
    assert!((s.h()[0] - 0.45).abs() < 1e-15);
}

#[test]
fn steady_state_current_synapse() {
    // h = b + W y + G x with a constant presynaptic y = 0.8 (bias 0.8).
    let mut spec = NetworkSpec::default();
    spec.add_neuron(NeuronSpec::new("pre", 0.01).init(0.8).bias(0.8));
    spec.add_neuron(NeuronSpec::new("post", 0.05).bias(0.1));
    spec.add_synapse("pre", "post", 0.5, 0.0);
    spec.add_input("x", "post", 0.25);
    let net = compile(&spec, DT).unwrap();
    let mut s = net.state();
    run(&net, &mut s, &[0.4], 3000);
    // 0.1 + 0.5 * 0.8 + 0.25 * 0.4 = 0.6
    assert!((s.h()[1] - 0.6).abs() < 1e-12, "{}", s.h()[1]);
}

#[test]
fn steady_state_conductance_synapses() {
    // h = (b + sum g E y) / (1 + sum g y); pre at y = 1 and y = 0.5,
    // synapse 1: g = 2, E = 0.9; synapse 2: g = 1, E = -0.5; b = 0.2.
    let mut spec = NetworkSpec::default();
    spec.add_neuron(NeuronSpec::new("a", 0.01).init(1.0).bias(1.0));
    spec.add_neuron(NeuronSpec::new("b", 0.01).init(0.5).bias(0.5));
    spec.add_neuron(NeuronSpec::new("post", 0.05).bias(0.2));
    spec.add_synapse("a", "post", 2.0 * 0.9, 2.0);
    spec.add_synapse("b", "post", 1.0 * -0.5, 1.0);
    let net = compile(&spec, DT).unwrap();
    let mut s = net.state();
    run(&net, &mut s, &[], 4000);
    let expected = (0.2 + 1.8 * 1.0 - 0.5 * 0.5) / (1.0 + 2.0 * 1.0 + 1.0 * 0.5);
    assert!((s.h()[2] - expected).abs() < 1e-12, "{}", s.h()[2]);
}

fn modulation_pair(tau_m: f64, beta: f64, delay: f64, k: f64, alpha: i64) -> NetworkSpec {
    // "pre" follows its input within the step (tau 0) and modulates "post".
    let mut spec = NetworkSpec::default();
    spec.modulation.tau_m = tau_m;
    spec.modulation.beta = beta;
    spec.modulation.delay = delay;
    spec.add_neuron(NeuronSpec::new("pre", 0.0));
    spec.add_neuron(NeuronSpec::new("post", 0.0).bias(0.5).modulated(k, alpha));
    spec.add_input("drive", "pre", 1.0);
    spec.add_modulatory("pre", "post", 1.0);
    spec
}

/// First time (s) at which `trace` crosses `level` (interpolated between steps).
fn crossing(trace: &[f64], level: f64, dt: f64) -> f64 {
    for t in 1..trace.len() {
        let (a, b) = (trace[t - 1], trace[t]);
        if (a - level) * (b - level) <= 0.0 && a != b {
            return dt * ((t - 1) as f64 + (level - a) / (b - a));
        }
    }
    f64::NAN
}

#[test]
fn modulation_builds_up_with_tau_m_and_decays_with_tau_m_over_beta() {
    let (tau_m, beta) = (1.2, 0.1);
    let dt = 0.001;
    let net = compile(&modulation_pair(tau_m, beta, 0.0, 4.0, -1), dt).unwrap();
    let post = net.index_of("post").unwrap();
    let mut s = net.state();
    // Build-up under u = 1: a -> 1 with time constant tau_m.
    let mut up = vec![0.0];
    for _ in 0..(8.0 * tau_m / dt) as usize {
        net.step(&mut s, &[1.0]);
        up.push(s.a()[post]);
    }
    let rise = crossing(&up, 1.0 - (-1.0f64).exp(), dt);
    assert!((rise - tau_m).abs() / tau_m < 0.02, "rise time {rise}");
    // Decay under u = 0: time constant tau_m / beta.
    let a0 = s.a()[post];
    let mut down = vec![a0];
    for _ in 0..(3.0 * tau_m / beta / dt) as usize {
        net.step(&mut s, &[0.0]);
        down.push(s.a()[post]);
    }
    // One step of delay: u is still 1 on the first step.
    let fall = crossing(&down[1..], down[1] * (-1.0f64).exp(), dt);
    let expected = tau_m / beta;
    assert!(
        (fall - expected).abs() / expected < 0.02,
        "decay time {fall}"
    );
    // alpha = -1 divides the output: y = 0.5 / (1 + k a).
    let y = s.y()[post];
    assert!((y - 0.5 / (1.0 + 4.0 * s.a()[post])).abs() < 1e-15);
}

#[test]
fn modulation_update_is_the_backward_euler_step() {
    // a_t = (u + (tau_m/dt) a_{t-1}) / (c + tau_m/dt), the authors' form.
    let (tau_m, beta, dt) = (1.0, 0.3, 0.01);
    let net = compile(&modulation_pair(tau_m, beta, 0.0, 1.0, 1), dt).unwrap();
    let post = net.index_of("post").unwrap();
    let mut s = net.state();
    let mut a_prev = 0.0;
    let mut u = 0.0; // pre's output one step ago
    for t in 0..300 {
        let drive = if t < 150 { 0.6 } else { 0.0 };
        net.step(&mut s, &[drive]);
        let c = beta + (1.0 - beta) * u;
        let expected = (u + tau_m / dt * a_prev) / (c + tau_m / dt);
        assert!((s.a()[post] - expected).abs() < 1e-14, "t={t}");
        a_prev = s.a()[post];
        u = s.y()[0];
    }
}

#[test]
fn delay_is_exactly_d_steps() {
    for (delay, dt) in [(2.0, 0.01), (1.0, DT), (0.0, DT), (0.0123, 0.001)] {
        let d = delay_steps(delay, dt);
        assert_eq!(d, ((delay / dt + 0.5).floor() as usize).max(1));
        let net = compile(&modulation_pair(1.0, 0.1, delay, 1.0, 1), dt).unwrap();
        let post = net.index_of("post").unwrap();
        let mut s = net.state();
        let on = 7; // pre switches on at step 7
        for t in 1..=on + d + 3 {
            net.step(&mut s, &[if t >= on { 1.0 } else { 0.0 }]);
            let a = s.a()[post];
            if t < on + d {
                assert_eq!(
                    a,
                    0.0,
                    "delay {delay}: a moved at step {t} before {}",
                    on + d
                );
            } else {
                assert!(a > 0.0, "delay {delay}: a still 0 at step {t}");
            }
        }
    }
}

#[test]
fn delays_shorter_than_the_history_depth_read_the_right_slot() {
    // Three modulated neurons with delays of 1, 5 and 12 steps share one
    // presynaptic neuron, so the history is 12 deep and two rows read it
    // at an offset.
    let dt = 0.01;
    let mut spec = NetworkSpec::default();
    spec.add_neuron(NeuronSpec::new("pre", 0.0));
    spec.add_input("drive", "pre", 1.0);
    for (name, delay) in [("d1", 0.01), ("d5", 0.05), ("d12", 0.12)] {
        spec.add_neuron(
            NeuronSpec::new(name, 0.0)
                .bias(0.5)
                .modulated(1.0, 1)
                .modulation(1.0, delay, 0.1),
        );
        spec.add_modulatory("pre", name, 1.0);
    }
    let net = compile(&spec, dt).unwrap();
    let mut s = net.state();
    let on = 20;
    for t in 1..=on + 15 {
        net.step(&mut s, &[if t >= on { 1.0 } else { 0.0 }]);
        for (name, d) in [("d1", 1), ("d5", 5), ("d12", 12)] {
            let a = s.a()[net.index_of(name).unwrap()];
            assert_eq!(a > 0.0, t >= on + d, "{name} at step {t}: a = {a}");
        }
    }
}

#[test]
fn beta_zero_and_no_input_holds_a() {
    let net = compile(&modulation_pair(1.0, 0.0, 0.0, 1.0, 1), 0.01).unwrap();
    let mut s = net.state();
    run(&net, &mut s, &[1.0], 100);
    let a = s.a()[1];
    run(&net, &mut s, &[0.0], 2);
    let held = s.a()[1];
    run(&net, &mut s, &[0.0], 1000);
    assert!(a > 0.0);
    assert_eq!(s.a()[1], held);
}

fn golden_network() -> NetworkSpec {
    let mut spec = modulation_pair(0.8, 0.2, 0.1, 3.0, 1);
    spec.add_neuron(NeuronSpec::new("c", 0.03).bias(-0.1).init(0.2));
    spec.add_synapse("post", "c", 1.5, 0.4);
    spec.add_synapse("c", "pre", -0.3, 0.1);
    spec.add_input("drive", "c", 0.5);
    spec
}

#[test]
fn golden_digest_of_a_fixed_trace() {
    let net = compile(&golden_network(), 0.005).unwrap();
    let mut s = net.state();
    let mut trace = Vec::new();
    for t in 0..2000 {
        let x = ((t as f64) * 0.01).sin().abs();
        net.step(&mut s, &[x]);
        trace.extend_from_slice(s.h());
        trace.extend_from_slice(s.y());
        trace.extend_from_slice(s.a());
    }
    // The digest of h, y and a of every step, with every sum of products
    // a fused multiply-add and inputs summed as row entries: any changed
    // bit of the 18,000 values changes it.
    assert_eq!(format!("{:016x}", fnv(trace)), "58fc922481e9d19c");
}

#[test]
fn batch_equals_single_bit_for_bit() {
    // One kernel serves both, so this guards the batch layout (neuron-major
    // indexing, chunks of states, the long-row partial sums) rather than a
    // second copy of the equations. 45 states: two chunks of 16, one of 8 and five alone.
    let spec = sns::bench::random_spec(60, 0.3, 7).unwrap();
    let net = compile(&spec, DT).unwrap();
    let (b, nin) = (45, net.input_names().len());
    let mut batch = net.batch_state(b);
    let mut singles: Vec<State> = (0..b).map(|_| net.state()).collect();
    for t in 0..600 {
        let x: Vec<f64> = (0..b * nin)
            .map(|i| ((t * 31 + i * 7) % 13) as f64 / 13.0)
            .collect();
        net.step_batch(&mut batch, &x);
        for (k, s) in singles.iter_mut().enumerate() {
            net.step(s, &x[k * nin..(k + 1) * nin]);
        }
    }
    for (k, s) in singles.iter().enumerate() {
        assert_eq!(&batch.get(k).unwrap(), s, "state {k} differs");
    }
}

#[test]
fn every_simd_path_steps_like_the_portable_kernel() {
    // AVX2 gathers of u16 and u32 columns, groups of short rows, AVX-512F
    // (batches), and the portable kernel: the same operations in the same
    // order, so the same bits. One state and a batch of 27 (chunks of 16,
    // 8 and 1) step side by side. A path the CPU lacks is skipped (and
    // reported), not run again as another path.
    // Rows of 0-40 entries: short and long classes, tails of every length.
    let spec = sns::bench::random_spec(90, 0.2, 5).unwrap();
    let portable = (false, false, false);
    let paths = [
        portable,
        (true, true, true),
        (true, true, false),
        (true, false, true),
        (true, false, false),
    ];
    let (mut ran, mut skipped) = (Vec::new(), Vec::new());
    let mut reference = None;
    for path in paths {
        let (avx2, avx512, u16_columns) = path;
        let mut net = compile(&spec, DT).unwrap();
        net.limit_simd(avx2, avx512, u16_columns);
        if net.simd_paths() != path {
            skipped.push(path);
            continue;
        }
        let nin = net.input_names().len();
        let (mut s, mut b) = (net.state(), net.batch_state(27));
        let mut trace = Vec::new();
        for t in 0..300 {
            let x: Vec<f64> = (0..27 * nin)
                .map(|m| ((t * 7 + m * 3) % 11) as f64 / 11.0)
                .collect();
            net.step(&mut s, &x[..nin]);
            net.step_batch(&mut b, &x);
            trace.extend_from_slice(s.h());
            trace.extend_from_slice(b.h());
            trace.extend_from_slice(b.a());
        }
        let reference = reference.get_or_insert(trace.clone());
        assert!(
            &trace == reference,
            "path {path:?} differs from the portable kernel"
        );
        ran.push(path);
    }
    eprintln!(
        "(avx2, avx512, u16 columns) paths that ran and agree: {ran:?}; skipped (not on this CPU): {skipped:?}"
    );
    assert_eq!(
        ran.first(),
        Some(&portable),
        "the portable kernel did not run"
    );
}

#[test]
fn every_term_of_a_sum_is_rounded_once() {
    // Sums of products are fused multiply-adds. With w = 1 + 2^-30 and
    // x = 1 - 2^-30, w x = 1 - 2^-60 exactly: added to -1 in one rounding
    // it gives -2^-60, rounded first it gives 1 and then 0. A short row
    // (the bias -1 plus one input) and a long one (21 entries: -1 and w x
    // both in partial sum 0), on every path and in chunks of 16, 8 and 1.
    let (w, x) = (1.0 + 2f64.powi(-30), 1.0 - 2f64.powi(-30));
    let expected = -(2f64.powi(-60));
    assert_eq!(w * x - 1.0, 0.0, "the unfused sum loses the term");
    let mut spec = NetworkSpec::default();
    spec.add_neuron(NeuronSpec::new("short", 0.0).bias(-1.0));
    spec.add_neuron(NeuronSpec::new("long", 0.0));
    spec.add_input("x0", "short", w);
    let mut inputs = vec![x];
    for m in 1..=21 {
        let gain = match m {
            1 => -1.0,
            9 => w,
            _ => 1.0,
        };
        spec.add_input(&format!("x{m}"), "long", gain);
        inputs.push(match m {
            1 => 1.0,
            9 => x,
            _ => 0.0,
        });
    }
    for (avx2, avx512) in [(true, true), (true, false), (false, false)] {
        let mut net = compile(&spec, DT).unwrap();
        net.limit_simd(avx2, avx512, true);
        for len in [1, 45] {
            let mut b = net.batch_state(len);
            net.step_batch(&mut b, &inputs.repeat(len));
            for (i, name) in ["short", "long"].iter().enumerate() {
                for (k, &h) in b.neuron(sns::Var::H, i).iter().enumerate() {
                    assert_eq!(
                        h, expected,
                        "{name}, state {k} of {len}, avx2 {avx2}, avx512 {avx512}"
                    );
                }
            }
        }
    }
}

#[test]
fn threads_change_nothing_but_speed() {
    // Parts of consecutive neurons step in parallel, each row with the
    // arithmetic it has in one part: the same bits for any number of parts,
    // one state or a batch, every SIMD path. 1000 parts of 90 neurons are
    // 90 parts of one row each.
    let spec = sns::bench::random_spec(90, 0.2, 5).unwrap();
    for (avx2, avx512) in [(true, true), (true, false), (false, false)] {
        for b in [1, 45] {
            let mut traces = Vec::new();
            for threads in [1, 2, 3, 1000] {
                let mut net = compile(&spec, DT).unwrap();
                net.limit_simd(avx2, avx512, true);
                net.set_threads(threads).unwrap();
                assert_eq!(net.threads(), threads.min(90));
                let nin = net.input_names().len();
                let mut s = net.batch_state(b);
                let mut trace = Vec::new();
                for t in 0..200 {
                    let x: Vec<f64> = (0..b * nin)
                        .map(|m| ((t * 7 + m * 3) % 11) as f64 / 11.0)
                        .collect();
                    net.step_batch(&mut s, &x);
                    trace.extend_from_slice(s.h());
                    trace.extend_from_slice(s.a());
                }
                traces.push(trace);
            }
            for (k, t) in traces.iter().enumerate().skip(1) {
                assert!(
                    t == &traces[0],
                    "{k}: avx2 {avx2}, avx512 {avx512}, batch {b}"
                );
            }
        }
    }
    // Automatic: below 2^18 entries one part, whatever the pool.
    let net = compile(&spec, DT).unwrap();
    assert_eq!(net.threads(), 1);
}

#[test]
fn f32_storage_is_the_f64_step_of_the_rounded_values() {
    // Storage::F32 reads every w and v rounded to f32 and keeps the f64
    // arithmetic: exactly the f64 step of a network holding those values,
    // alone and in a batch; back to F64 it is the f64 network again.
    let spec = sns::bench::random_spec(90, 0.2, 5).unwrap();
    let exact = compile(&spec, DT).unwrap();
    let mut f32 = compile(&spec, DT).unwrap();
    f32.set_storage(sns::Storage::F32).unwrap();
    assert_eq!(f32.params(), exact.params(), "the parameters stay f64");
    let mut rounded = compile(&spec, DT).unwrap();
    let p = rounded.params_mut();
    for (w, v) in p.w.iter_mut().zip(p.v.iter_mut()) {
        (*w, *v) = (*w as f32 as f64, *v as f32 as f64);
    }
    rounded.refresh().unwrap();
    let nin = exact.input_names().len();
    let (mut s32, mut sr) = (f32.state(), rounded.state());
    let (mut b32, mut br) = (f32.batch_state(3), rounded.batch_state(3));
    for t in 0..300 {
        let x: Vec<f64> = (0..3 * nin).map(|i| ((t + i) % 7) as f64 / 7.0).collect();
        f32.step(&mut s32, &x[..nin]);
        rounded.step(&mut sr, &x[..nin]);
        f32.step_batch(&mut b32, &x);
        rounded.step_batch(&mut br, &x);
    }
    assert_eq!(s32, sr);
    assert_eq!(b32, br);
    assert_ne!(
        s32.h(),
        run_fresh(&exact, 300, nin).h(),
        "the rounding shows"
    );
    f32.set_storage(sns::Storage::F64).unwrap();
    assert_eq!(run_fresh(&f32, 300, nin), run_fresh(&exact, 300, nin));
}

fn run_fresh(net: &Network, steps: usize, nin: usize) -> State {
    let mut s = net.state();
    for t in 0..steps {
        let x: Vec<f64> = (0..nin).map(|i| ((t + i) % 7) as f64 / 7.0).collect();
        net.step(&mut s, &x);
    }
    s
}

/// The bound `f32_storage_stays_close_to_f64` asserts (docs/model.md).
const F32_TOLERANCE: f64 = 1e-6;

#[test]
fn f32_storage_stays_close_to_f64() {
    // The random benchmark network (400 neurons, 10 %: rows of ~40
    // entries), 4000 steps of changing inputs: every h, y and a of the f32
    // storage within F32_TOLERANCE of the f64 step.
    let spec = sns::bench::random_spec(400, 0.1, 3).unwrap();
    let exact = compile(&spec, DT).unwrap();
    let mut f32 = compile(&spec, DT).unwrap();
    f32.set_storage(sns::Storage::F32).unwrap();
    let nin = exact.input_names().len();
    let (mut a, mut b) = (exact.state(), f32.state());
    let mut worst: f64 = 0.0;
    for t in 0..4000 {
        let x: Vec<f64> = (0..nin)
            .map(|m| (t as f64 * 0.01 + m as f64).sin().abs())
            .collect();
        exact.step(&mut a, &x);
        f32.step(&mut b, &x);
        for (p, q) in [(a.h(), b.h()), (a.y(), b.y()), (a.a(), b.a())] {
            for (p, q) in p.iter().zip(q) {
                worst = worst.max((p - q).abs());
            }
        }
    }
    eprintln!("f32 storage: largest difference {worst:e}");
    assert!(worst > 0.0 && worst <= F32_TOLERANCE, "{worst:e}");
}

#[test]
fn batch_get_and_set_refuse_bad_indices_and_other_networks() {
    let net = compile(&golden_network(), DT).unwrap();
    let mut b = net.batch_state(3);
    let e = b.get(3).unwrap_err();
    assert_eq!(e, sns::StateError::OutOfRange { index: 3, len: 3 });
    assert!(e.to_string().contains("state 3") && e.to_string().contains("3 states"));
    assert!(b.set(7, &net.state()).is_err());
    let other = compile(&sns::bench::random_spec(5, 0.5, 1).unwrap(), DT).unwrap();
    assert!(matches!(
        b.set(0, &other.state()),
        Err(sns::StateError::OtherNetwork { .. })
    ));
    // A state put in and taken out again is the same state.
    let mut s = net.state();
    run(&net, &mut s, &[0.4], 30);
    b.set(1, &s).unwrap();
    let back = b.get(1).unwrap();
    assert_eq!((back.h(), back.y(), back.a()), (s.h(), s.y(), s.a()));
    assert_eq!(back.steps(), 0, "the batch keeps its own step counter");
    assert_ne!(b.get(0).unwrap().h(), s.h());
}

#[test]
fn refresh_follows_parameter_updates_like_a_recompile() {
    // Changing tau, bias, w, v, a gain, k and beta through the parameters and
    // refreshing must step exactly like compiling the changed spec.
    let mut spec = golden_network();
    let mut net = compile(&spec, DT).unwrap();
    let (pre, post, c) = (0, 1, 2);
    let syn = net.synapse_entry(post, c).unwrap();
    let gain = net.input_entry(0, c).unwrap();
    {
        let p = net.params_mut();
        p.tau[c] = 0.0; // to the tau = 0 class
        p.bias[c] = 0.3;
        p.w[syn] = -0.7;
        p.v[syn] = 0.0; // to the current-only class
        p.w[gain] = 0.9;
        p.k[post] = 1.5;
        p.beta[post] = 0.6;
    }
    net.refresh().unwrap();
    spec.neurons[c].tau = 0.0;
    spec.neurons[c].bias = 0.3;
    spec.synapses[0].w = -0.7;
    spec.synapses[0].v = 0.0;
    spec.inputs[1].gain = 0.9;
    spec.neurons[post].k = 1.5;
    spec.modulation.beta = 0.6;
    spec.neurons[pre].beta = Some(0.2);
    let fresh = compile(&spec, DT).unwrap();
    let (mut s1, mut s2) = (net.state(), fresh.state());
    for t in 0..300 {
        let x = [(t as f64 * 0.05).sin().abs()];
        net.step(&mut s1, &x);
        fresh.step(&mut s2, &x);
    }
    assert_eq!(s1, s2);
    // A refused value is named.
    net.params_mut().v[syn] = -1.0;
    let e = net.refresh().unwrap_err().to_string();
    assert!(e.contains("post -> c") && e.contains("v = -1"), "{e}");
    net.params_mut().v[syn] = 0.0;
    net.params_mut().tau_m[post] = 0.0;
    let e = net.refresh().unwrap_err().to_string();
    assert!(e.contains("post") && e.contains("tau_m = 0"), "{e}");
}

#[test]
fn random_networks_refuse_bad_arguments() {
    let e = sns::bench::random_spec(0, 0.1, 1).unwrap_err().to_string();
    assert!(e.contains("neurons = 0"), "{e}");
    let e = sns::bench::random_spec(10, 1.5, 1).unwrap_err().to_string();
    assert!(e.contains("density = 1.5"), "{e}");
}

#[test]
fn toml_round_trip_is_lossless() {
    let mut spec = golden_network();
    spec.dt = Some(0.004166667);
    spec.neurons[2].tau_m = Some(0.3);
    spec.neurons[2].beta = Some(0.0);
    spec.synapses[0].w = 1.0 / 3.0;
    let text = spec.to_toml_string().unwrap();
    let back = NetworkSpec::from_toml_str(&text).unwrap();
    assert_eq!(back, spec);
    assert_eq!(back.to_toml_string().unwrap(), text);
}

#[test]
fn an_invalid_spec_is_not_written() {
    let mut spec = golden_network();
    spec.neurons[2].tau = -0.5;
    let e = spec.to_toml_string().unwrap_err().to_string();
    assert!(e.contains("tau = -0.5") && e.contains("(c)"), "{e}");
}

// ---- functional subnetworks -------------------------------------------------

fn settle(spec: &NetworkSpec, x: &[f64], steps: usize) -> (Network, State) {
    let net = compile(spec, DT).unwrap();
    let mut s = net.state();
    run(&net, &mut s, x, steps);
    (net, s)
}

fn source_neuron(spec: &mut NetworkSpec, name: &str, level: f64) {
    spec.add_neuron(NeuronSpec::new(name, 0.01).bias(level).init(level));
}

#[test]
fn subnet_transmission() {
    let mut spec = NetworkSpec::default();
    source_neuron(&mut spec, "a", 0.6);
    spec.add_neuron(NeuronSpec::new("cur", 0.05));
    spec.add_neuron(NeuronSpec::new("cond", 0.05));
    spec.add_neuron(NeuronSpec::new("full", 0.05));
    source_neuron(&mut spec, "one", 1.0);
    subnet::transmission(&mut spec, "a", "cur", 0.5);
    subnet::transmission_conductance(&mut spec, "a", "cond", 0.5, 2.0).unwrap();
    subnet::transmission_conductance(&mut spec, "one", "full", 0.5, 2.0).unwrap();
    assert!(subnet::transmission_conductance(&mut spec, "a", "cond", 0.5, 0.4).is_err());
    let (net, s) = settle(&spec, &[], 4000);
    let h = |n: &str| s.h()[net.index_of(n).unwrap()];
    assert!((h("cur") - 0.3).abs() < 1e-12); // k y = 0.5 * 0.6
    let g: f64 = 0.5 / (2.0 - 0.5);
    assert!((h("cond") - g * 2.0 * 0.6 / (1.0 + g * 0.6)).abs() < 1e-12);
    assert!((h("full") - 0.5).abs() < 1e-12); // exactly k at y = 1
}

#[test]
fn subnet_addition_subtraction_division_multiplication() {
    let mut spec = NetworkSpec::default();
    source_neuron(&mut spec, "a", 0.6);
    source_neuron(&mut spec, "b", 0.25);
    for n in ["sum", "diff", "div"] {
        spec.add_neuron(NeuronSpec::new(n, 0.05));
    }
    subnet::addition(&mut spec, "a", "b", "sum");
    subnet::subtraction(&mut spec, "a", "b", "diff");
    subnet::transmission(&mut spec, "a", "div", 1.0);
    subnet::division(&mut spec, "b", "div", 0.2).unwrap();
    subnet::multiplication(&mut spec, "a", "b", "prod", 0.05, 0.01).unwrap();
    assert!(subnet::division(&mut spec, "b", "div", 0.0).is_err());
    let (net, s) = settle(&spec, &[], 6000);
    let h = |n: &str| s.h()[net.index_of(n).unwrap()];
    assert!((h("sum") - 0.85).abs() < 1e-12);
    assert!((h("diff") - 0.35).abs() < 1e-12);
    // 0.6 / (1 + (1/0.2 - 1) * 0.25) = 0.3
    assert!((h("div") - 0.3).abs() < 1e-12);
    // 0.6 / (1 + 99 * (1 - 0.25))
    assert!((h("prod") - 0.6 / (1.0 + 99.0 * 0.75)).abs() < 1e-12);
}

#[test]
fn subnet_integrator_rate() {
    let tau = 3.3;
    let mut spec = NetworkSpec::default();
    let int = subnet::integrator(&mut spec, "jaw", tau, 0.0);
    subnet::connect(&mut spec, Source::Input("up"), &int.pos, 1.0);
    subnet::connect(&mut spec, Source::Input("down"), &int.neg, 1.0);
    let net = compile(&spec, DT).unwrap();
    let (p, n) = (
        net.index_of(&int.pos).unwrap(),
        net.index_of(&int.neg).unwrap(),
    );
    let mut s = net.state();
    let drive = 0.2;
    let steps = 240;
    run(&net, &mut s, &[drive, 0.0], steps);
    // d_t = d_{t-1} + z * drive exactly, z = dt/(tau+dt), while 0 < h < 1.
    let d = s.y()[p] - s.y()[n];
    let z = DT / (tau + DT);
    assert!((d - steps as f64 * z * drive).abs() < 1e-12, "{d}");
    // Hold: without drive the difference stays (line attractor).
    run(&net, &mut s, &[0.0, 0.0], 2000);
    let held = s.y()[p] - s.y()[n];
    assert!((held - d).abs() < 1e-12);
    assert!((s.y()[p] + s.y()[n] - 1.0).abs() < 1e-3);
}

#[test]
fn subnet_differentiator_ramp() {
    let (tf, ts, gain, r) = (0.02, 0.1, 5.0, 0.5);
    let mut spec = NetworkSpec::default();
    subnet::differentiator(&mut spec, "d", Source::Input("x"), tf, ts, gain);
    let net = compile(&spec, DT).unwrap();
    let mut s = net.state();
    let out = net.index_of("d").unwrap();
    for t in 1..=360 {
        net.step(&mut s, &[0.05 + r * t as f64 * DT]);
    }
    // gain * r * (tau_slow - tau_fast) = 5 * 0.5 * 0.08 = 0.2
    assert!((s.h()[out] - 0.2).abs() < 1e-6, "{}", s.h()[out]);
}

#[test]
fn subnet_threshold_is_steep() {
    let mut spec = NetworkSpec::default();
    subnet::threshold(
        &mut spec,
        "far",
        0.0,
        0.08,
        1000.0,
        &[(Source::Input("dx"), 1.0), (Source::Input("dy"), 1.0)],
    );
    let net = compile(&spec, DT).unwrap();
    for (dx, dy, expected) in [(0.05, 0.02, 0.0), (0.05, 0.0305, 0.5), (0.1, 0.0, 1.0)] {
        let mut s = net.state();
        net.step(&mut s, &[dx, dy]);
        // clip(1000 (dx + dy - 0.08), 0, 1)
        assert!(
            (s.y()[0] - expected).abs() < 1e-9,
            "{dx} {dy}: {}",
            s.y()[0]
        );
    }
}

// ---- invariants -------------------------------------------------------------

fn arb_spec() -> impl Strategy<Value = (NetworkSpec, f64)> {
    let n = 1usize..8;
    n.prop_flat_map(|n| {
        let neuron = (
            0.0f64..0.5,
            -2.0f64..2.0,
            -1.0f64..2.0,
            0.0f64..10.0,
            prop::bool::ANY,
            0.01f64..3.0,
            0.0f64..0.2,
            0.0f64..=1.0,
        );
        let syn = (0..n, 0..n, -3.0f64..3.0, 0.0f64..3.0);
        let modl = (0..n, 0..n, 0.0f64..2.0);
        (
            prop::collection::vec(neuron, n),
            prop::collection::vec(syn, 0..20),
            prop::collection::vec(modl, 0..6),
            prop::collection::vec((0..n, -2.0f64..2.0), 0..4),
            0.0005f64..0.05,
        )
            .prop_map(|(neurons, syns, mods, inputs, dt)| {
                let mut spec = NetworkSpec::default();
                for (i, (tau, bias, init, k, amp, tau_m, delay, beta)) in
                    neurons.into_iter().enumerate()
                {
                    spec.add_neuron(
                        NeuronSpec::new(format!("n{i}"), tau)
                            .bias(bias)
                            .init(init)
                            .modulated(k, if amp { 1 } else { -1 })
                            .modulation(tau_m, delay, beta),
                    );
                }
                for (f, t, w, v) in syns {
                    spec.add_synapse(&format!("n{f}"), &format!("n{t}"), w, v);
                }
                for (f, t, w) in mods {
                    spec.add_modulatory(&format!("n{f}"), &format!("n{t}"), w);
                }
                for (i, (t, g)) in inputs.into_iter().enumerate() {
                    spec.add_input(&format!("x{i}"), &format!("n{t}"), g);
                }
                (spec, dt)
            })
    })
}

/// A plain dense re-implementation of the equations of docs/model.md, for
/// comparison.
struct Reference {
    n: usize,
    w: Vec<Vec<f64>>,
    v: Vec<Vec<f64>>,
    wm: Vec<Vec<f64>>,
    g: Vec<Vec<f64>>,
    spec: NetworkSpec,
    dt: f64,
}

impl Reference {
    fn new(spec: &NetworkSpec, dt: f64) -> Reference {
        let n = spec.neurons.len();
        let idx = |name: &str| spec.neurons.iter().position(|x| x.name == name).unwrap();
        let inputs = spec.input_names();
        let mut r = Reference {
            n,
            w: vec![vec![0.0; n]; n],
            v: vec![vec![0.0; n]; n],
            wm: vec![vec![0.0; n]; n],
            g: vec![vec![0.0; inputs.len()]; n],
            spec: spec.clone(),
            dt,
        };
        for s in &spec.synapses {
            r.w[idx(&s.to)][idx(&s.from)] += s.w;
            r.v[idx(&s.to)][idx(&s.from)] += s.v;
        }
        for m in &spec.modulatory {
            r.wm[idx(&m.to)][idx(&m.from)] += m.weight;
        }
        for i in &spec.inputs {
            let k = inputs.iter().position(|x| *x == i.name).unwrap();
            r.g[idx(&i.to)][k] += i.gain;
        }
        r
    }

    /// One step from `(h, a)` and the outputs so far `ys` (`ys[s]` = y_s,
    /// the last one y_{t-1}) with inputs `x`: updates `h` and `a`, returns y_t.
    fn step(&self, h: &mut [f64], a: &mut [f64], ys: &[Vec<f64>], x: &[f64]) -> Vec<f64> {
        let (n, dt) = (self.n, self.dt);
        let t = ys.len();
        let y = &ys[t - 1];
        for i in 0..n {
            let nu = &self.spec.neurons[i];
            let g = 1.0 + (0..n).map(|j| self.v[i][j] * y[j]).sum::<f64>();
            let num = nu.bias
                + (0..n).map(|j| self.w[i][j] * y[j]).sum::<f64>()
                + (0..self.g[i].len())
                    .map(|k| self.g[i][k] * x[k])
                    .sum::<f64>();
            let z = dt * g / (nu.tau + dt * g);
            h[i] = (1.0 - z) * h[i] + z * num / g;
            let d = delay_steps(nu.delay.unwrap(), dt);
            let past = &ys[t.saturating_sub(d)];
            let u: f64 = (0..n).map(|j| self.wm[i][j] * past[j]).sum();
            let beta = nu.beta.unwrap();
            let c = beta + (1.0 - beta) * u;
            let ut = if u == 0.0 { 0.0 } else { u / c };
            let zt = dt * c / (nu.tau_m.unwrap() + dt * c);
            a[i] = (1.0 - zt) * a[i] + zt * ut;
        }
        (0..n)
            .map(|i| {
                let nu = &self.spec.neurons[i];
                let f = (1.0 + nu.k * a[i]).powi(nu.alpha as i32);
                // Only neurons with a modulatory row are scaled (a = 0 otherwise).
                f * h[i].clamp(0.0, 1.0)
            })
            .collect()
    }
}

/// Equal up to the rounding of one step: the engine evaluates Eq 5 as
/// `(tau h + dt num)/(tau + dt g)` and sums in its own order, the
/// reference literally; the two start each step from the engine's state,
/// so chaotic networks (which amplify any rounding difference over the
/// steps) cannot hide or fake a disagreement.
fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-10 * (1.0 + a.abs().max(b.abs()))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    #[test]
    fn the_engine_matches_a_dense_reference((spec, dt) in arb_spec()) {
        let net = compile(&spec, dt).unwrap();
        let nin = net.input_names().len();
        let x = |t: usize, k: usize| ((t * 3 + k * 5) % 11) as f64 / 5.0 - 1.0;
        let reference = Reference::new(&spec, dt);
        let mut s = net.state();
        let mut ys = vec![s.y().to_vec()];
        for t in 1..=150 {
            let xs: Vec<f64> = (0..nin).map(|k| x(t, k)).collect();
            let (mut h, mut a) = (s.h().to_vec(), s.a().to_vec());
            let y = reference.step(&mut h, &mut a, &ys, &xs);
            net.step(&mut s, &xs);
            for i in 0..net.len() {
                prop_assert!(close(s.h()[i], h[i]), "h[{}] at step {}: {} vs {}", i, t, s.h()[i], h[i]);
                prop_assert!(close(s.a()[i], a[i]), "a[{}] at step {}: {} vs {}", i, t, s.a()[i], a[i]);
                prop_assert!(close(s.y()[i], y[i]), "y[{}] at step {}: {} vs {}", i, t, s.y()[i], y[i]);
            }
            ys.push(s.y().to_vec());
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn any_valid_spec_steps_finite_with_bounded_a((spec, dt) in arb_spec()) {
        let net = compile(&spec, dt).unwrap();
        let n = net.len();
        let mut s = net.state();
        let nin = net.input_names().len();
        // y history to recompute u_t = Wm y_{t-d} independently.
        let mut ys: Vec<Vec<f64>> = vec![s.y().to_vec()];
        let mut max_u = vec![0.0f64; n];
        for t in 1..=1000usize {
            let x: Vec<f64> = (0..nin).map(|i| ((t + i) % 7) as f64 / 3.0 - 1.0).collect();
            net.step(&mut s, &x);
            prop_assert!(s.is_finite(), "non-finite at step {}", t);
            for (to, nspec) in spec.neurons.iter().enumerate() {
                let d = delay_steps(nspec.delay.unwrap(), dt);
                let past = &ys[t.saturating_sub(d)];
                let u: f64 = spec.modulatory.iter()
                    .filter(|m| m.to == nspec.name)
                    .map(|m| m.weight * past[net.index_of(&m.from).unwrap()])
                    .sum();
                max_u[to] = max_u[to].max(u);
                let a = s.a()[to];
                prop_assert!(a >= 0.0 && a <= max_u[to].max(1.0) * (1.0 + 1e-12),
                    "a = {} outside [0, {}] at step {}", a, max_u[to].max(1.0), t);
            }
            ys.push(s.y().to_vec());
        }
    }
}
