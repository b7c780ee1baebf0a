use std::time::Instant;
fn time<F: FnMut()>(mut f: F, iters: usize, reps: usize) -> f64 {
    let mut best = f64::INFINITY;
    for _ in 0..reps {
        let t0 = Instant::now();
        for _ in 0..iters {
            f();
        }
        best = best.min(t0.elapsed().as_secs_f64() / iters as f64);
    }
    best
}
fn main() {
    let dt = 1.0 / 240.0;
    let net = sns::compile(&sns::bench::random_spec(60, 0.1, 1).unwrap(), dt).unwrap();
    let nin = net.input_names().len();
    let x: Vec<f64> = (0..nin * 32).map(|i| (i % 5) as f64 * 0.2).collect();
    let mut s = net.state();
    let t1 = time(|| net.step(&mut s, &x[..nin]), 100000, 7);
    let mut b = net.batch_state(32);
    let tb = time(|| net.step_batch(&mut b, &x), 5000, 7);
    let big = sns::compile(&sns::bench::random_spec(4000, 0.1, 1).unwrap(), dt).unwrap();
    let nin = big.input_names().len();
    let xb: Vec<f64> = (0..nin).map(|i| (i % 5) as f64 * 0.2).collect();
    let mut sb = big.state();
    let t4 = time(|| big.step(&mut sb, &xb), 100, 5);
    println!(
        "single60 {:.0} ns  batch32 {:.1} ns/state  n4000 {:.0} steps/s  {}",
        t1 * 1e9,
        tb * 1e9 / 32.0,
        1.0 / t4,
        std::hint::black_box(s.y()[0] + b.y()[0] + sb.y()[0])
    );
}
