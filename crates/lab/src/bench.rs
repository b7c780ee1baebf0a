//! The `bench sns` measurement: steps per second of a random network.
//!
//! Not a statistics package: one timed run after a short warm-up; run it
//! several times and quote the median (the machines are shared and noisy).

use std::time::Instant;

use serde::Serialize;

use crate::LabError;

/// The JSON object `snsgrasp bench sns` prints.
#[derive(Debug, Clone, Serialize)]
pub struct SnsBench {
    pub neurons: usize,
    pub synapses: usize,
    pub batch: usize,
    /// How the weights are stored: `f64` (the arithmetic of record) or
    /// `f32` ([`sns::Storage::F32`]: rounded to f32, f64 arithmetic).
    pub storage: &'static str,
    /// Threads that stepped the network ([`sns::Network::threads`]).
    pub threads: usize,
    pub steps: usize,
    pub seconds: f64,
    /// Network steps per second (a batch step counts once).
    pub steps_per_s: f64,
    /// neurons x batch x steps / seconds.
    pub neuron_updates_per_s: f64,
}

/// Times `steps` steps of [`sns::bench::random_spec`]`(neurons, density, seed)`
/// at dt = 1/240 s, one state (`batch` = 1, [`sns::Network::step`]) or a batch
/// ([`sns::Network::step_batch`]), with the weights stored as `storage`,
/// on `threads` threads ([`sns::Network::set_threads`]; 0 = automatic).
/// Inputs are a fixed pattern.
///
/// Refuses `neurons`, `steps` or `batch` of 0 and a density outside [0, 1],
/// naming the value.
pub fn sns_step(
    neurons: usize,
    density: f64,
    steps: usize,
    batch: usize,
    seed: u64,
    storage: sns::Storage,
    threads: usize,
) -> Result<SnsBench, LabError> {
    let size = (neurons, density, seed);
    timed(NetKind::Random, size, steps, batch, storage, threads)
}

/// The time step of the spiking benchmark: 0.1 ms, SNS-Toolbox's.
pub const SPIKING_DT: f64 = 1e-4;

/// [`sns_step`] of [`sns::bench::random_spiking_spec`]`(neurons, density,
/// seed)` at dt = [`SPIKING_DT`] (f64 storage); `synapses` counts its
/// spiking synapse entries.
pub fn sns_spiking_step(
    neurons: usize,
    density: f64,
    steps: usize,
    batch: usize,
    seed: u64,
    threads: usize,
) -> Result<SnsBench, LabError> {
    let size = (neurons, density, seed);
    timed(
        NetKind::Spiking,
        size,
        steps,
        batch,
        sns::Storage::F64,
        threads,
    )
}

/// Which random network a benchmark steps.
#[derive(Debug, Clone, Copy)]
enum NetKind {
    Random,
    Spiking,
}

/// The timed run of [`sns_step`] and [`sns_spiking_step`].
fn timed(
    kind: NetKind,
    (neurons, density, seed): (usize, f64, u64),
    steps: usize,
    batch: usize,
    storage: sns::Storage,
    threads: usize,
) -> Result<SnsBench, LabError> {
    for (field, value) in [("neurons", neurons), ("steps", steps), ("batch", batch)] {
        if value == 0 {
            return Err(LabError::Bench {
                field,
                value: value.to_string(),
                rule: "must be at least 1",
            });
        }
    }
    let bad = |e: sns::SpecError| match e {
        sns::SpecError::InvalidValue {
            field, value, rule, ..
        } => LabError::Bench {
            field,
            value: value.to_string(),
            rule,
        },
        other => LabError::Network(other),
    };
    let spec = match kind {
        NetKind::Random => sns::bench::random_spec(neurons, density, seed),
        NetKind::Spiking => sns::bench::random_spiking_spec(neurons, density, seed),
    }
    .map_err(bad)?;
    let dt = match kind {
        NetKind::Random => 1.0 / 240.0,
        NetKind::Spiking => SPIKING_DT,
    };
    let mut net = sns::compile(&spec, dt).map_err(bad)?;
    net.set_storage(storage).map_err(bad)?;
    net.set_threads(threads).map_err(bad)?;
    let nin = net.input_names().len();
    let x: Vec<f64> = (0..nin * batch).map(|i| (i % 5) as f64 * 0.2).collect();
    let warm = (steps / 10).max(1);
    let seconds = if batch == 1 {
        let mut s = net.state();
        for _ in 0..warm {
            net.step(&mut s, &x[..nin]);
        }
        let t0 = Instant::now();
        for _ in 0..steps {
            net.step(&mut s, &x[..nin]);
        }
        let el = t0.elapsed().as_secs_f64();
        std::hint::black_box(s.y()[0]);
        el
    } else {
        let mut b = net.batch_state(batch);
        for _ in 0..warm {
            net.step_batch(&mut b, &x);
        }
        let t0 = Instant::now();
        for _ in 0..steps {
            net.step_batch(&mut b, &x);
        }
        let el = t0.elapsed().as_secs_f64();
        std::hint::black_box(b.y()[0]);
        el
    };
    Ok(SnsBench {
        neurons,
        synapses: net.synapse_count() + net.spiking_synapse_count(),
        batch,
        storage: match storage {
            sns::Storage::F64 => "f64",
            sns::Storage::F32 => "f32",
        },
        threads: net.threads(),
        steps,
        seconds,
        steps_per_s: steps as f64 / seconds,
        neuron_updates_per_s: (neurons * batch * steps) as f64 / seconds,
    })
}

/// The JSON object `snsgrasp bench grasper` prints.
#[derive(Debug, Clone, Serialize)]
pub struct GrasperBench {
    pub trials: usize,
    /// Physics steps per trial.
    pub steps: usize,
    /// Median wall time of one trial, scene build included (s).
    pub seconds_per_trial: f64,
    /// Median wall time of one trial over its steps (s).
    pub seconds_per_step: f64,
    /// Whether every trial placed the box (the run did the task).
    pub all_placed: bool,
}

/// Times `trials` runs of [`grasper::scripted::pick_and_place`] (0.3 kg box,
/// 3 N squeeze, the default scene; the task of `bench/pybullet_pick_place.py`)
/// after one warm-up run, and reports the medians.
///
/// Refuses `trials` = 0, naming the value.
pub fn grasper_scripted(trials: usize) -> Result<GrasperBench, LabError> {
    if trials == 0 {
        return Err(LabError::Bench {
            field: "trials",
            value: trials.to_string(),
            rule: "must be at least 1",
        });
    }
    let params = grasper::SceneParams {
        object_mass_kg: 0.3,
        ..grasper::SceneParams::default()
    };
    let run = || grasper::scripted::pick_and_place(&params, 3.0, 1);
    let mut all_placed = run()?.placed;
    let mut times = Vec::with_capacity(trials);
    let mut steps = 0;
    for _ in 0..trials {
        let t0 = Instant::now();
        let out = run()?;
        times.push(t0.elapsed().as_secs_f64());
        all_placed &= out.placed;
        steps = out.steps;
    }
    times.sort_by(f64::total_cmp);
    let n = times.len();
    let median = if n % 2 == 1 {
        times[n / 2]
    } else {
        0.5 * (times[n / 2 - 1] + times[n / 2])
    };
    Ok(GrasperBench {
        trials,
        steps,
        seconds_per_trial: median,
        seconds_per_step: median / steps as f64,
        all_placed,
    })
}
