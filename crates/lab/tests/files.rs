//! The lab's own files: a network run recorded to CSV, and the benchmarks' argument checks.

use std::fs;
use std::path::Path;

fn names_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

fn one_neuron_network() -> sns::Network {
    let mut spec = sns::NetworkSpec::default();
    spec.add_neuron(sns::NeuronSpec::new("n", 0.05));
    spec.add_input("x", "n", 1.0);
    sns::compile(&spec, 0.01).unwrap()
}

#[test]
fn a_recording_is_written_whole_or_not_at_all() {
    let net = one_neuron_network();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("rec.csv");
    let inputs = sns::io::InputTable {
        width: 1,
        rows: 4,
        values: vec![0.5; 4],
    };
    let last = lab::simulate::simulate_to_csv(&net, Some(&inputs), 4, sns::Var::H, &path).unwrap();
    let text = fs::read_to_string(&path).unwrap();
    assert_eq!(text.lines().count(), 5);
    assert!(text.ends_with(&format!("4,{:?}\n", last.h()[0])));
    // Too many steps for the table: refused, nothing left behind.
    let short = dir.path().join("short.csv");
    let err =
        lab::simulate::simulate_to_csv(&net, Some(&inputs), 5, sns::Var::H, &short).unwrap_err();
    assert!(err.to_string().contains("5 steps"), "{err}");
    // The final name is an existing non-empty folder: the rename fails.
    let occupied = dir.path().join("occupied");
    fs::create_dir_all(occupied.join("inside")).unwrap();
    assert!(lab::simulate::simulate_to_csv(&net, None, 5, sns::Var::Y, &occupied).is_err());
    assert_eq!(names_in(dir.path()), vec!["occupied", "rec.csv"]);
}

#[test]
fn the_benchmark_refuses_empty_networks_and_bad_densities() {
    for (neurons, density, steps, batch, named) in [
        (0, 0.1, 10, 1, "neurons = 0"),
        (10, 1.5, 10, 1, "density = 1.5"),
        (10, 0.1, 0, 1, "steps = 0"),
        (10, 0.1, 10, 0, "batch = 0"),
    ] {
        let e = lab::bench::sns_step(neurons, density, steps, batch, 1, sns::Storage::F64, 0)
            .unwrap_err();
        assert!(e.to_string().contains(named), "{e}");
    }
    let ok = lab::bench::sns_step(10, 0.2, 20, 3, 1, sns::Storage::F32, 2).unwrap();
    assert_eq!(
        (ok.neurons, ok.batch, ok.steps, ok.storage, ok.threads),
        (10, 3, 20, "f32", 2)
    );
}

#[test]
fn the_grasper_benchmark_refuses_zero_trials_and_times_a_placing_trial() {
    let e = lab::bench::grasper_scripted(0).unwrap_err();
    assert!(e.to_string().contains("trials = 0"), "{e}");
    let ok = lab::bench::grasper_scripted(1).unwrap();
    assert_eq!((ok.trials, ok.steps), (1, 3600));
    assert!(ok.all_placed);
    assert!(
        ok.seconds_per_trial > 0.0
            && (ok.seconds_per_step * 3600.0 - ok.seconds_per_trial).abs() < 1e-12
    );
}
