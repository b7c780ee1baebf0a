//! `cargo bench -p pnp`: ns per step of the pick-and-place controller
//! network (the modulated variant, with its modulatory links), at the
//! grasper's dt.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use pnp::{build, ControllerParams, Variant};

fn controller_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("pnp_network_step");
    for variant in Variant::ALL {
        let spec = build(variant, &ControllerParams::default());
        let net = sns::compile(&spec, 1.0 / 240.0).expect("the controller compiles");
        // Mid-task inputs: gripper near the object, jaws pressing.
        let x: Vec<f64> = net
            .input_names()
            .iter()
            .map(|n| match n.as_str() {
                "gz" => -0.3,
                "oz" | "tz" => -0.315,
                "tx" | "ty" => 0.15,
                n if n.starts_with('F') => 2.0,
                _ => 0.0,
            })
            .collect();
        let mut s = net.state();
        group.throughput(Throughput::Elements(net.len() as u64));
        group.bench_function(format!("{variant}_{}_neurons", net.len()), |b| {
            b.iter(|| net.step(&mut s, &x))
        });
    }
    group.finish();
}

criterion_group!(benches, controller_step);
criterion_main!(benches);
