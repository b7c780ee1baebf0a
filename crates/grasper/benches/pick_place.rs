//! Wall time of one scripted 15 s pick-and-place trial (3600 steps at 240 Hz).
//! Real-time factor = 15 s / wall time per trial.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use grasper::scripted::{pick_and_place, TRIAL_S};
use grasper::SceneParams;

fn bench(c: &mut Criterion) {
    let params = SceneParams {
        object_mass_kg: 0.3,
        ..SceneParams::default()
    };
    let mut group = c.benchmark_group("scripted");
    group.sample_size(20);
    group.throughput(Throughput::Elements((TRIAL_S / params.dt_s).round() as u64));
    group.bench_function("pick_and_place_15s", |b| {
        b.iter(|| pick_and_place(&params, 3.0, 1).map(|o| o.placed))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
