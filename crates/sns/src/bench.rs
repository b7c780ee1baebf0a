//! Reproducible random networks for benchmarks and comparisons (the
//! `bench` cargo feature; not part of the model API).
//!
//! Not a model of anything: `n` neurons, each ordered pair `i != j`
//! connected with probability `density` by a conductance synapse, a few
//! modulated neurons, and one input per 10 neurons. The generator is a
//! SplitMix64 stream, so the same `(n, density, seed)` always gives the
//! same network on every platform.

use crate::error::{ItemRef, SpecError};
use crate::spec::{NetworkSpec, NeuronSpec};

/// SplitMix64: a tiny, well-mixed 64-bit generator.
#[derive(Debug, Clone)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    /// A stream from `seed`.
    pub fn new(seed: u64) -> Self {
        SplitMix64(seed)
    }
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next_f64()
    }
}

/// Refuses `n = 0` and a density outside [0, 1], naming the value.
fn check_size(n: usize, density: f64) -> Result<(), SpecError> {
    let item = ItemRef {
        kind: "network",
        index: 0,
        label: String::new(),
    };
    if n == 0 {
        return Err(SpecError::InvalidValue {
            item,
            field: "neurons",
            value: 0.0,
            rule: "a random network needs at least 1 neuron",
        });
    }
    if !(0.0..=1.0).contains(&density) {
        return Err(SpecError::InvalidValue {
            item,
            field: "density",
            value: density,
            rule: "must be in [0, 1]",
        });
    }
    Ok(())
}

/// A random network of `n` neurons with connection `density` in [0, 1].
/// Synapses: gain `g ~ U(0, 0.5)`, reversal `E ~ U(-1, 2)` (`V = g`,
/// `W = g E`); tau ~ U(0.02, 0.2) s; bias ~ U(-0.2, 0.5). Every 20th
/// neuron is modulated (k = 2, alpha alternating) by its predecessor with
/// delay 0.05 s. Inputs `x0, x1, ...` feed every 10th neuron.
///
/// Refuses `n = 0` and a density outside [0, 1], naming the value.
pub fn random_spec(n: usize, density: f64, seed: u64) -> Result<NetworkSpec, SpecError> {
    check_size(n, density)?;
    let mut rng = SplitMix64::new(seed);
    let mut spec = NetworkSpec::default();
    spec.modulation.delay = 0.05;
    spec.modulation.tau_m = 0.5;
    for i in 0..n {
        let mut neuron =
            NeuronSpec::new(format!("n{i}"), rng.uniform(0.02, 0.2)).bias(rng.uniform(-0.2, 0.5));
        if i % 20 == 19 {
            neuron = neuron.modulated(2.0, if i % 40 == 19 { 1 } else { -1 });
        }
        spec.add_neuron(neuron);
    }
    for i in 0..n {
        for j in 0..n {
            if i != j && rng.next_f64() < density {
                let g = rng.uniform(0.0, 0.5);
                let e = rng.uniform(-1.0, 2.0);
                spec.add_synapse(&format!("n{j}"), &format!("n{i}"), g * e, g);
            }
        }
        if i % 20 == 19 {
            spec.add_modulatory(&format!("n{}", i - 1), &format!("n{i}"), 1.0);
        }
        if i % 10 == 0 {
            spec.add_input(&format!("x{}", i / 10), &format!("n{i}"), 1.0);
        }
    }
    Ok(spec)
}

/// A random network of `n` spiking neurons with spiking synapses of
/// connection `density` in [0, 1], in the units of SNS-Toolbox's spiking
/// benchmark read with R = 20 mV: every neuron tau = 5 ms, bias 0.5
/// (10 nA), threshold theta0 = 0.05 (1 mV), tau_theta = 5 ms, m = -1,
/// floor 0, reset 0, h_0 ~ U(0, 0.05); each ordered pair `i != j`
/// connected with probability `density` by a synapse of
/// `g_max ~ U(0, 1) / (n density)`, reversal `e ~ U(-2, 9.7)`, tau_s =
/// 1 ms, no delay, increment `g_max`. The draws, in order: each neuron's
/// h_0, then for each target `i` and source `j` the connection draw and,
/// when connected, g_max and e. No inputs.
///
/// Refuses `n = 0` and a density outside [0, 1], naming the value.
pub fn random_spiking_spec(n: usize, density: f64, seed: u64) -> Result<NetworkSpec, SpecError> {
    check_size(n, density)?;
    let mut rng = SplitMix64::new(seed);
    let mut spec = NetworkSpec::default();
    let mut spike = crate::spiking::SpikeSpec::new(0.05, 0.005);
    spike.m = -1.0;
    spike.floor = Some(0.0);
    for i in 0..n {
        let neuron = NeuronSpec::new(format!("n{i}"), 0.005)
            .bias(0.5)
            .init(rng.uniform(0.0, 0.05))
            .spiking(spike.clone());
        spec.add_neuron(neuron);
    }
    let scale = 1.0 / (n as f64 * density.max(f64::MIN_POSITIVE));
    for i in 0..n {
        for j in 0..n {
            if i != j && rng.next_f64() < density {
                let g = rng.uniform(0.0, 1.0) * scale;
                let e = rng.uniform(-2.0, 9.7);
                spec.add_spiking_synapse(&format!("n{j}"), &format!("n{i}"), g, e, 0.001, 0);
            }
        }
    }
    Ok(spec)
}
