//! The `snsgrasp` binary end to end: bad input exits 2 with one clear
//! message and no panic; `trial` + `export-network` + `simulate` replay.

use std::path::Path;
use std::process::{Command, Output};

fn snsgrasp(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_snsgrasp"))
        .args(args)
        .output()
        .expect("the binary runs")
}

/// Asserts exit code 2, no panic, and a message containing every needle.
macro_rules! refused {
    ($args:expr, $($needle:expr),+) => {{
        let out = snsgrasp($args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{:?}: {err}", $args);
        assert!(!err.contains("panicked"), "{:?}: {err}", $args);
        $( assert!(err.contains($needle), "{:?}: {err:?} lacks {:?}", $args, $needle); )+
    }};
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_string_lossy().into_owned()
}

const NET: &str =
    "dt = 0.01\n[[neuron]]\nname = \"a\"\ntau = 0.1\n[[input]]\nname = \"x\"\nto = \"a\"\n";

#[test]
fn simulate_refuses_bad_files_with_exit_2() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o.csv").to_string_lossy().into_owned();
    let good = write(d.path(), "good.toml", NET);
    let bad_tau = write(d.path(), "bad.toml", &NET.replace("tau = 0.1", "tau = -1"));
    let syntax = write(d.path(), "syntax.toml", "[[neuron]\nname = 1");
    let empty = write(d.path(), "empty.toml", "");
    let ragged = write(d.path(), "ragged.csv", "x\n0.1\n0.2,0.3\n");
    let cell = write(d.path(), "cell.csv", "x\n0.1\nfoo\n");
    let missing = write(d.path(), "missing.csv", "y\n0.1\n");
    refused!(
        &["simulate", &bad_tau, "--steps", "3", "--out", &out],
        "bad.toml",
        "tau",
        "-1"
    );
    refused!(
        &["simulate", &syntax, "--steps", "3", "--out", &out],
        "syntax.toml:1"
    );
    refused!(
        &["simulate", &empty, "--steps", "3", "--out", &out],
        "empty"
    );
    refused!(
        &["simulate", &good, "--input", &ragged, "--out", &out],
        "ragged.csv",
        "row 2"
    );
    refused!(
        &["simulate", &good, "--input", &cell, "--out", &out],
        "row 2",
        "\"x\"",
        "foo"
    );
    refused!(
        &["simulate", &good, "--input", &missing, "--out", &out],
        "missing.csv",
        "x"
    );
    refused!(&["simulate", &good, "--out", &out], "--steps");
    refused!(
        &["simulate", &good, "--steps", "3", "--dt", "0", "--out", &out],
        "dt"
    );
    // A negative value reaches its check (it is not taken for a flag).
    refused!(
        &["simulate", &good, "--steps", "3", "--dt", "-1", "--out", &out],
        "good.toml",
        "dt = -1 s"
    );
    refused!(
        &["simulate", &good, "--steps", "-3", "--out", &out],
        "invalid value '-3' for '--steps"
    );
    refused!(
        &[
            "simulate",
            "/nonexistent.toml",
            "--steps",
            "3",
            "--out",
            &out
        ],
        "/nonexistent.toml"
    );
    assert!(!Path::new(&out).exists(), "no output after errors");
    let biased = write(
        d.path(),
        "biased.toml",
        &NET.replace("tau = 0.1", "tau = 0.1\nbias = 0.5"),
    );
    let ok = snsgrasp(&[
        "simulate", &biased, "--steps", "3", "--record", "h", "--out", &out,
    ]);
    assert!(ok.status.success());
    let text = std::fs::read_to_string(&out).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("step,a"));
    // Zero input, bias 1/2: h_t = 0.5 (1 - (1 - z)^t) with z = 0.01 / 0.11.
    let z: f64 = 0.01 / 0.11;
    let mut rows = 0;
    for (t, line) in lines.enumerate() {
        let (step, h) = line.split_once(',').unwrap();
        assert_eq!(step, (t + 1).to_string());
        let exact = 0.5 * (1.0 - (1.0 - z).powi(t as i32 + 1));
        assert!((h.parse::<f64>().unwrap() - exact).abs() < 1e-15, "{line}");
        rows += 1;
    }
    assert_eq!(rows, 3);
}

#[test]
fn trial_and_grip_test_refuse_bad_values_with_exit_2() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("t").to_string_lossy().into_owned();
    // A velocity trial of a 0.5 kg box with `extra` arguments.
    let trial = |extra: &[&'static str]| {
        let mut a = vec!["trial", "--mass", "0.5", "--out", out.as_str()];
        a.extend_from_slice(extra);
        a
    };
    refused!(&trial(&["--controller", "fast"]), "fast");
    refused!(
        &trial(&["--controller", "velocity", "--set", "k"]),
        "NAME=VALUE"
    );
    refused!(&trial(&["--controller", "velocity", "--set", "kk=2"]), "kk");
    refused!(
        &trial(&["--controller", "velocity", "--set", "beta=2"]),
        "beta",
        "2"
    );
    refused!(
        &trial(&["--controller", "velocity", "--set", "tau_grasp=abc"]),
        "tau_grasp",
        "abc"
    );
    refused!(
        &[
            "trial",
            "--controller",
            "velocity",
            "--mass=-1",
            "--out",
            &out
        ],
        "mass",
        "-1"
    );
    refused!(
        &["grip-test", "--mass", "0.5", "--squeeze", "25"],
        "squeeze",
        "25"
    );
    // Negative numbers are values: the range message, not "unexpected argument".
    refused!(
        &[
            "trial",
            "--controller",
            "velocity",
            "--mass",
            "-1",
            "--out",
            &out
        ],
        "--mass = -1 must be a positive number"
    );
    refused!(
        &trial(&["--controller", "velocity", "--noise", "-0.1"]),
        "--noise = -0.1 must be >= 0"
    );
    refused!(
        &trial(&["--controller", "velocity", "--scene-set", "pressure_psi=-2"]),
        "pressure_psi = -2"
    );
    // The name typed, its value, the limit; an unknown name is unknown.
    refused!(
        &trial(&["--controller", "velocity", "--scene-set", "box_x_m=0.1"]),
        "invalid box_x_m = 0.1: must be < 0.0912 m"
    );
    refused!(
        &trial(&["--controller", "velocity", "--scene-set", "shape=cylinder"]),
        "--scene-set shape: unknown parameter",
        "box_x_m"
    );
    let err = snsgrasp(&trial(&["--controller", "velocity", "--set", "k=NaNx"])).stderr;
    assert!(!String::from_utf8_lossy(&err).contains("experiment configuration"));
    refused!(
        &["experiment", "--noise", "-1", "--out", &out],
        "noise",
        "-1"
    );
    // A parameter that does not act on the controller is refused.
    refused!(
        &trial(&["--controller", "velocity", "--set", "k=8"]),
        "acts on modulated"
    );
    // A squeeze beyond what the pads give at this pressure: the achievable maximum.
    refused!(
        &[
            "grip-test",
            "--mass",
            "0.5",
            "--squeeze",
            "15",
            "--pressure",
            "0.5"
        ],
        "at most",
        "per jaw"
    );
    refused!(
        &["grip-test", "--mass", "NaN", "--squeeze", "2"],
        "mass",
        "NaN"
    );
    refused!(
        &["export-network", "--controller", "nope", "--out", &out],
        "nope"
    );
    refused!(&["experiment", "--reps", "0", "--out", &out], "reps");
    refused!(&["experiment", "--shard", "3/2", "--out", &out], "3/2");
    // A folder held by a live process (this test) is refused naming it.
    let held = d.path().join("held");
    std::fs::create_dir_all(&held).unwrap();
    let me = std::process::id().to_string();
    std::fs::write(held.join("experiment.lock"), format!("{me}\n")).unwrap();
    let held = held.to_string_lossy().into_owned();
    refused!(
        &[
            "experiment",
            "--controllers",
            "position",
            "--reps",
            "1",
            "--objects",
            "1",
            "--out",
            &held
        ],
        "in use",
        &me
    );
}

#[test]
fn exported_network_replays_a_trial_bit_for_bit() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("trial");
    let dir_s = dir.to_string_lossy().into_owned();
    let net = d.path().join("net.toml").to_string_lossy().into_owned();
    let replay = d.path().join("replay.csv").to_string_lossy().into_owned();
    let set = ["--set", "k=3", "--set", "tau_grasp=2.5"];
    let mut trial = vec![
        "trial",
        "--controller",
        "modulated",
        "--mass",
        "0.6",
        "--out",
        &dir_s,
    ];
    trial.extend(set);
    assert!(snsgrasp(&trial).status.success());
    let mut export = vec!["export-network", "--controller", "modulated", "--out", &net];
    export.extend(set);
    assert!(snsgrasp(&export).status.success());
    let inputs = dir.join("inputs.csv").to_string_lossy().into_owned();
    let sim = snsgrasp(&["simulate", &net, "--input", &inputs, "--out", &replay]);
    assert!(
        sim.status.success(),
        "{}",
        String::from_utf8_lossy(&sim.stderr)
    );
    let a = std::fs::read(dir.join("neurons.csv")).unwrap();
    let b = std::fs::read(&replay).unwrap();
    assert!(a == b, "simulate does not reproduce neurons.csv");
    // One order of the inputs: inputs.csv's columns are the file's inputs.
    let file = sns::NetworkSpec::load(Path::new(&net)).unwrap();
    let header = std::fs::read_to_string(dir.join("inputs.csv")).unwrap();
    let header = header.lines().next().unwrap();
    assert_eq!(header, format!("step,{}", file.input_names().join(",")));
    let compiled = sns::compile(&file, 1.0 / 240.0).unwrap();
    assert_eq!(compiled.input_names(), pnp::INPUTS);
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("summary.json")).unwrap()).unwrap();
    for key in [
        "success",
        "time_to_success_s",
        "attempts",
        "max_force_n",
        "final_distance_m",
        "outcome",
    ] {
        assert!(summary.get(key).is_some(), "{key}");
    }
}

#[test]
fn params_lists_the_parameters_acting_on_a_controller() {
    let out = snsgrasp(&["params", "--controller", "position"]);
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("| `force_threshold_n` | `--set`, `[params]` | 12 | N |"),
        "{text}"
    );
    assert!(text.contains("`pressure_psi`"));
    assert!(
        !text.contains("`tau_grasp`") && !text.contains("`k`"),
        "{text}"
    );
}

/// A controller network file with one input more than the controller
/// drives: refused naming it, before any output folder is made, from
/// `trial` and `experiment` (the engine used to panic on the input count).
#[test]
fn a_network_with_an_extra_input_is_refused_before_any_output() {
    let d = tempfile::tempdir().unwrap();
    let net = d.path().join("velocity.toml");
    let out = snsgrasp(&[
        "export-network",
        "--controller",
        "velocity",
        "--out",
        &net.to_string_lossy(),
    ]);
    assert!(out.status.success());
    let mut text = std::fs::read_to_string(&net).unwrap();
    text.push_str("\n[[input]]\nname = \"light\"\nto = \"d_go_x\"\ngain = 1.0\n");
    std::fs::write(&net, text).unwrap();
    let arg = format!("velocity={}", net.display());
    let trial_out = d.path().join("trial");
    refused!(
        &[
            "trial",
            "--controller",
            "velocity",
            "--mass",
            "0.5",
            "--network",
            &arg,
            "--out",
            &trial_out.to_string_lossy()
        ],
        "velocity.toml",
        "light",
        "does not drive"
    );
    let exp_out = d.path().join("exp");
    refused!(
        &[
            "experiment",
            "--controllers",
            "velocity",
            "--network",
            &arg,
            "--out",
            &exp_out.to_string_lossy()
        ],
        "light"
    );
    assert!(!trial_out.exists() && !exp_out.exists());
}

/// A reader that goes away (`snsgrasp params | head -1`) ends the program
/// quietly with success, not a broken-pipe panic.
#[test]
fn a_closed_stdout_ends_quietly_with_success() {
    for args in [
        &["params"][..],
        &["export-network", "--controller", "modulated", "--out", "-"],
    ] {
        // A pipe whose read end is closed before the program starts.
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        let out = Command::new(env!("CARGO_BIN_EXE_snsgrasp"))
            .args(args)
            .stdout(writer)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(0), "{args:?}: {err}");
        assert!(err.is_empty(), "{args:?}: {err}");
    }
}

/// `-` is standard output for a single output file and standard input for
/// a network or input file: no file named `-` is made.
#[test]
fn dash_is_stdout_and_stdin() {
    let d = tempfile::tempdir().unwrap();
    let run = |args: &[&str], stdin: &[u8]| {
        let mut child = Command::new(env!("CARGO_BIN_EXE_snsgrasp"))
            .current_dir(d.path())
            .args(args)
            .stdin(std::process::Stdio::piped())
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        use std::io::Write as _;
        child.stdin.take().unwrap().write_all(stdin).unwrap();
        let out = child.wait_with_output().unwrap();
        assert!(
            out.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8(out.stdout).unwrap()
    };
    let net = run(
        &["export-network", "--controller", "position", "--out", "-"],
        b"",
    );
    assert!(net.contains("[[neuron]]"), "{net}");
    let csv = run(
        &["simulate", "-", "--steps", "3", "--out", "-"],
        NET.as_bytes(),
    );
    assert_eq!(csv.lines().count(), 4, "{csv}");
    assert!(csv.starts_with("step,a\n"), "{csv}");
    let file = write(d.path(), "net.toml", NET);
    let csv = run(
        &["simulate", &file, "--input", "-", "--out", "-"],
        b"x\n0.1\n0.2\n",
    );
    assert_eq!(csv.lines().count(), 3, "{csv}");
    assert!(!d.path().join("-").exists());
}

#[test]
fn a_box_heavier_than_the_jaws_can_hold_is_warned_of_with_the_range() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("t").to_string_lossy().into_owned();
    // Grams typed as kg: the trial runs (and fails), said beforehand.
    let o = snsgrasp(&[
        "trial",
        "--controller",
        "position",
        "--mass",
        "500",
        "--out",
        &out,
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("warning: --mass 500: a box of 500 kg is above the 3.06 kg")
            && err.contains("(0, 3.06] kg")
            && err.contains("500 g is 0.5 kg"),
        "{err}"
    );
}

#[cfg(unix)]
#[test]
fn ctrl_c_on_experiment_keeps_the_journal_and_says_how_to_resume() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("e");
    let args = [
        "experiment",
        "--controllers",
        "position",
        "--reps",
        "1",
        "--objects",
        "2",
        "--threads",
        "1",
        "--out",
    ];
    let child = Command::new(env!("CARGO_BIN_EXE_snsgrasp"))
        .args(args)
        .arg(&out)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let journal = out.join("trials.journal.csv");
    let start = std::time::Instant::now();
    while std::fs::read_to_string(&journal).map_or(0, |t| t.lines().count()) < 2 {
        assert!(start.elapsed().as_secs() < 120, "no trial journaled");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{err}");
    let kept = std::fs::read_to_string(&journal).unwrap().lines().count() - 1;
    assert!(
        err.contains(&format!("interrupted: {kept} of 22 trials are kept in"))
            && err.contains(&format!(
                "experiment {} {}",
                args[1..].join(" "),
                out.display()
            )),
        "{err}"
    );
    assert!(!out.join("trials.csv").exists());
    // The command it gives resumes to the end.
    let o = Command::new(env!("CARGO_BIN_EXE_snsgrasp"))
        .args(args)
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rows = std::fs::read_to_string(out.join("trials.csv"))
        .unwrap()
        .lines()
        .count();
    assert_eq!(rows, 23);
}

#[test]
fn learn_refuses_a_bad_sequence_with_exit_2_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = out.to_string_lossy().into_owned();
    for (seq, trials, needle) in [
        ("", None, "--sequence"),
        ("mix:2", Some("4"), "P_H = 2"),
        ("light*3+medium", None, "medium"),
        ("light*3", Some("4"), "has 3 trials"),
    ] {
        let mut args = vec![
            "learn",
            "--controller",
            "plastic",
            "--sequence",
            seq,
            "--out",
            &o,
        ];
        if let Some(n) = trials {
            args.extend(["--trials", n]);
        }
        refused!(&args, needle);
        assert!(!out.exists(), "{seq:?} left {}", out.display());
    }
    refused!(
        &[
            "learn",
            "--controller",
            "plastic",
            "--sequence",
            "light*1",
            "--set",
            "k_start=20",
            "--out",
            &o
        ],
        "k_start"
    );
    assert!(!out.exists());
}
