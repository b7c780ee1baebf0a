//! `cargo bench -p sns`: ns per step of random networks (10 % dense), from
//! the pick-and-place size (60 neurons, with modulation) to 4000 neurons,
//! the 4000-neuron network on one thread (`neurons_1thread/4000`; the
//! automatic setting steps it on one thread per core) and with the f32
//! storage of w and v (`neurons_f32/4000`), and a batch of 32 states of the 60-neuron network.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use sns::bench::random_spec;

fn steps(c: &mut Criterion) {
    let mut group = c.benchmark_group("sns_step");
    for n in [60usize, 100, 1000, 4000] {
        let net =
            sns::compile(&random_spec(n, 0.1, 1).expect("valid"), 1.0 / 240.0).expect("valid");
        let x: Vec<f64> = (0..net.input_names().len())
            .map(|i| i as f64 * 0.1)
            .collect();
        let mut s = net.state();
        group.throughput(Throughput::Elements(n as u64));
        if n >= 1000 {
            group.sample_size(10);
        }
        group.bench_with_input(BenchmarkId::new("neurons", n), &n, |b, _| {
            b.iter(|| net.step(&mut s, &x))
        });
    }
    // The large network on one thread (`neurons/4000` uses one per core),
    // and with the opt-in f32 storage of w and v (f64 arithmetic).
    for (name, threads, storage) in [
        ("neurons_1thread/4000", 1, sns::Storage::F64),
        ("neurons_f32/4000", 0, sns::Storage::F32),
    ] {
        let mut net =
            sns::compile(&random_spec(4000, 0.1, 1).expect("valid"), 1.0 / 240.0).expect("valid");
        net.set_threads(threads).expect("valid");
        net.set_storage(storage).expect("valid");
        let x: Vec<f64> = (0..net.input_names().len())
            .map(|i| i as f64 * 0.1)
            .collect();
        let mut s = net.state();
        group.throughput(Throughput::Elements(4000));
        group.sample_size(10);
        group.bench_function(name, |b| b.iter(|| net.step(&mut s, &x)));
    }
    let net = sns::compile(&random_spec(60, 0.1, 1).expect("valid"), 1.0 / 240.0).expect("valid");
    let batch = 32;
    let x = vec![0.3; net.input_names().len() * batch];
    let mut b32 = net.batch_state(batch);
    group.throughput(Throughput::Elements((60 * batch) as u64));
    group.bench_function("batch32_neurons60", |b| {
        b.iter(|| net.step_batch(&mut b32, &x))
    });
    group.finish();
}

criterion_group!(benches, steps);
criterion_main!(benches);
