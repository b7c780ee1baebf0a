//! Replays the fuzz corpus (`fuzz/corpus/<target>/*`, kept small and
//! minimised) through the same readers as the `cargo fuzz` targets, on the
//! stable toolchain: every file is read or refused with an error, never a
//! panic, and what is accepted goes one step further (compiles, validates).

use std::path::{Path, PathBuf};

fn corpus(target: &str) -> Vec<(PathBuf, Vec<u8>)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fuzz/corpus")
        .join(target);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.expect("directory entry").path())
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    assert!(!files.is_empty(), "{} is empty", dir.display());
    files
        .into_iter()
        .map(|p| {
            let bytes = std::fs::read(&p).expect("readable corpus file");
            (p, bytes)
        })
        .collect()
}

#[test]
fn network_toml_corpus() {
    let mut accepted = 0;
    for (_, data) in corpus("network_toml") {
        let Ok(text) = std::str::from_utf8(&data) else {
            continue;
        };
        if let Ok(spec) = sns::NetworkSpec::from_toml_str(text) {
            let dt = spec.dt.unwrap_or(1e-3);
            if let Ok(net) = sns::compile(&spec, dt) {
                accepted += 1;
                let mut state = net.state();
                let inputs = vec![0.5; spec.input_names().len()];
                for _ in 0..3 {
                    net.step(&mut state, &inputs);
                }
            }
        }
    }
    assert!(accepted > 0, "the corpus should hold valid networks too");
}

#[test]
fn input_csv_corpus() {
    let names = ["a".to_string(), "b".to_string()];
    for (path, data) in corpus("input_csv") {
        if let Ok(table) = sns::io::read_inputs_from(&data[..], &path, &names) {
            for i in 0..table.rows() {
                assert_eq!(table.row(i).len(), names.len(), "{}", path.display());
            }
        }
    }
}

#[test]
fn experiment_config_corpus() {
    for (path, data) in corpus("experiment_config") {
        let Ok(text) = std::str::from_utf8(&data) else {
            continue;
        };
        if let Ok(cfg) = lab::experiment::ExperimentConfig::from_toml_str(text) {
            if cfg.validate().is_ok() {
                cfg.params_at(&[])
                    .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
                let _ = cfg.total_trials();
            }
        }
    }
}

#[test]
fn controller_config_corpus() {
    for (_, data) in corpus("controller_config") {
        let Ok(text) = std::str::from_utf8(&data) else {
            continue;
        };
        if let Ok(params) = pnp::ControllerParams::from_toml_str(text) {
            for v in pnp::Variant::ALL {
                let _ = sns::compile(&pnp::build(v, &params), 1.0 / 240.0);
            }
        }
    }
}
