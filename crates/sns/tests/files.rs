//! The TOML network format and the CSV files: every bad input is refused
//! with a message naming the file, line or row, item and value.

use std::path::{Path, PathBuf};

use sns::{io, FileError, NetworkSpec};

const GOOD: &str = r#"
dt = 0.004166667

[modulation]
tau_m = 1.2
delay = 1.0
beta  = 0.1

[[neuron]]
name  = "lift"
tau   = 0.05

[[neuron]]
name  = "force_1"
tau   = 0
k     = 4.0
alpha = -1

[[synapse]]
from = "force_1"
to   = "lift"
w    = -1.0

[[modulatory]]
from = "lift"
to   = "force_1"

[[input]]
name = "F1"
to   = "force_1"
gain = 0.1
"#;

fn tmp(name: &str, text: &str) -> PathBuf {
    static N: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let k = N.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
    let dir = std::env::temp_dir().join(format!("sns-files-{}-{k}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn load_err(text: &str) -> String {
    let p = tmp("bad.toml", text);
    let e = NetworkSpec::load(&p).expect_err("must be refused");
    let msg = e.to_string();
    assert!(
        msg.contains("bad.toml"),
        "message must name the file: {msg}"
    );
    msg
}

#[test]
fn reads_the_documented_example() {
    let spec = NetworkSpec::from_toml_str(GOOD).unwrap();
    assert_eq!(spec.neuron_names(), ["lift", "force_1"]);
    assert_eq!(spec.neurons[1].alpha, -1);
    assert_eq!(spec.modulatory[0].weight, 1.0);
    assert_eq!(spec.dt, Some(0.004166667));
}

#[test]
fn bad_values_are_named_with_item_field_value_and_line() {
    let cases: &[(&str, &str, &[&str])] = &[
        (
            "tau   = 0.05",
            "tau   = -0.05",
            &[":11:", "lift", "tau", "-0.05"],
        ),
        ("tau_m = 1.2", "tau_m = 0", &[":5:", "tau_m", "0"]),
        ("beta  = 0.1", "beta  = 1.5", &["beta", "1.5"]),
        (
            "alpha = -1",
            "alpha = 2",
            &[":17:", "force_1", "alpha", "2"],
        ),
        (
            "w    = -1.0",
            "w    = -1.0\nv = -0.5",
            &[":23:", "synapse", "v", "-0.5"],
        ),
        ("k     = 4.0", "k     = -4.0", &["force_1", "k", "-4"]),
        (
            "to   = \"lift\"",
            "to   = \"lfit\"",
            &[":21:", "lfit", "to"],
        ),
        ("delay = 1.0", "delay = -1.0", &["delay", "-1"]),
        ("gain = 0.1", "gain = nan", &["gain", "NaN"]),
        (
            "name  = \"force_1\"",
            "name  = \"lift\"",
            &["duplicate", "lift"],
        ),
        ("tau   = 0.05", "tau   = \"fast\"", &[":11:", "tau"]),
        ("tau   = 0.05", "tua   = 0.05", &["tua"]),
        (
            "[[neuron]]\nname  = \"lift\"",
            "[[neuron]\nname  = \"lift\"",
            &[":9:"],
        ),
    ];
    for (from, to, needles) in cases {
        assert!(GOOD.contains(from), "{from}");
        let msg = load_err(&GOOD.replacen(from, to, 1));
        for n in *needles {
            assert!(msg.contains(n), "{to:?}: message {msg:?} lacks {n:?}");
        }
    }
    // Modulatory weight.
    let msg = load_err(&GOOD.replace(
        "to   = \"force_1\"\n\n[[input]]",
        "to   = \"force_1\"\nweight = -2\n\n[[input]]",
    ));
    assert!(msg.contains("weight") && msg.contains("-2"), "{msg}");
}

#[test]
fn a_given_time_step_wins_over_the_files_and_neither_is_refused() {
    let mut spec = NetworkSpec::from_toml_str(GOOD).unwrap();
    assert_eq!(spec.resolve_dt(Some(0.002)), Ok(0.002));
    assert_eq!(spec.resolve_dt(None), Ok(0.004166667));
    spec.dt = None;
    assert_eq!(spec.resolve_dt(Some(0.002)), Ok(0.002));
    assert_eq!(
        spec.resolve_dt(None).unwrap_err().to_string(),
        "no time step: the file has no `dt` and --dt was not given"
    );
}

#[test]
fn empty_files_and_missing_files_are_refused() {
    assert!(load_err("").contains("empty"));
    assert!(load_err("# only a comment\n\n").contains("empty"));
    assert!(load_err("dt = 0.01\n").contains("no neurons"));
    let e = NetworkSpec::load(Path::new("/nonexistent/net.toml")).unwrap_err();
    assert!(matches!(e, FileError::Io { .. }));
    assert!(e.to_string().contains("/nonexistent/net.toml"));
}

#[test]
fn input_csv_errors_name_row_and_column() {
    let names = vec!["F1".to_string(), "F2".to_string()];
    let ok = tmp("ok.csv", "step,F2,F1\n1,0.5,0.25\n2,1e-3,-2\n");
    let t = io::read_inputs(&ok, &names).unwrap();
    assert_eq!(t.rows(), 2);
    assert_eq!(t.row(0), [0.25, 0.5]);
    assert_eq!(t.row(1), [-2.0, 1e-3]);
    let cases = [
        ("F1\n0.1\n", vec!["F2"]),
        ("F1,F2\n0.1,0.2\n0.3\n", vec!["row 2", "1 cells", "2"]),
        ("F1,F2\n0.1,abc\n", vec!["row 1", "F2", "abc"]),
        ("F1,F2\n0.1,inf\n", vec!["row 1", "F2", "inf"]),
        ("F1,F2,F1\n0.1,0.2,0.3\n", vec!["F1", "twice"]),
    ];
    for (text, needles) in cases {
        let p = tmp("in.csv", text);
        let msg = io::read_inputs(&p, &names).unwrap_err().to_string();
        assert!(msg.contains("in.csv"), "{msg}");
        for n in needles {
            assert!(msg.contains(n), "{text:?}: {msg:?} lacks {n:?}");
        }
    }
}

#[test]
fn recordings_round_trip_exactly() {
    let spec = NetworkSpec::from_toml_str(GOOD).unwrap();
    let net = sns::compile(&spec, 0.01).unwrap();
    let inputs = io::InputTable {
        width: 1,
        rows: 50,
        values: (0..50).map(|i| (i as f64 * 0.37).sin() * 20.0).collect(),
    };
    let mut out = Vec::new();
    let last = io::simulate_csv(&net, Some(&inputs), 50, sns::Var::Y, &mut out).unwrap();
    let text = String::from_utf8(out).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("step,lift,force_1"));
    let final_row: Vec<f64> = text
        .lines()
        .last()
        .unwrap()
        .split(',')
        .skip(1)
        .map(|c| c.parse().unwrap())
        .collect();
    assert_eq!(final_row, last.y());
    assert_eq!(text.lines().count(), 51);
}

#[test]
fn simulate_refuses_short_or_misshapen_tables_before_writing() {
    let spec = NetworkSpec::from_toml_str(GOOD).unwrap();
    let net = sns::compile(&spec, 0.01).unwrap();
    let table = |width, rows| io::InputTable {
        width,
        rows,
        values: vec![0.5; width * rows],
    };
    let mut out = Vec::new();
    let e = io::simulate_csv(&net, Some(&table(1, 10)), 11, sns::Var::Y, &mut out).unwrap_err();
    assert!(
        e.to_string().contains("11 steps") && e.to_string().contains("10 rows"),
        "{e}"
    );
    let e = io::simulate_csv(&net, Some(&table(2, 10)), 5, sns::Var::Y, &mut out).unwrap_err();
    assert!(
        e.to_string().contains("2 columns") && e.to_string().contains("1 inputs"),
        "{e}"
    );
    let mut bad = table(1, 10);
    bad.values.pop();
    let e = io::simulate_csv(&net, Some(&bad), 5, sns::Var::Y, &mut out).unwrap_err();
    assert!(e.to_string().contains("9 values"), "{e}");
    assert!(out.is_empty(), "nothing is written before the checks");
}

#[test]
fn a_network_without_inputs_counts_the_rows_of_its_csv() {
    let p = tmp("three.csv", "step\n1\n2\n3\n");
    let t = io::read_inputs(&p, &[]).unwrap();
    assert_eq!(t.rows(), 3);
    assert!(t.row(2).is_empty());
}

#[test]
fn too_long_delays_are_refused_not_allocated() {
    let text = GOOD.replace("delay = 1.0", "delay = 1e12");
    let spec = NetworkSpec::from_toml_str(&text).unwrap();
    let e = sns::compile(&spec, 0.01).unwrap_err().to_string();
    assert!(e.contains("force_1") && e.contains("delay"), "{e}");
    let p = tmp("long.toml", &text);
    assert!(NetworkSpec::load(&p).is_ok());
}
