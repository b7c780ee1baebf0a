//! `snsgrasp gradient` and `snsgrasp train` end to end: bad input exits 2
//! naming file, line and column (or the id / the value) and leaves no
//! output; the same seed gives the same bytes; the trained network loads.

use std::path::Path;
use std::process::{Command, Output};

fn snsgrasp(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_snsgrasp"))
        .args(args)
        .output()
        .expect("the binary runs")
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_string_lossy().into_owned()
}

const NET: &str = "dt = 0.01
[[neuron]]
name = \"a\"
tau = 0.05
bias = 0.2
[[neuron]]
name = \"b\"
tau = 0.0
bias = 0.1
k = 2.0
alpha = -1
[[synapse]]
from = \"a\"
to = \"b\"
w = 0.5
v = 0.3
[[modulatory]]
from = \"a\"
to = \"b\"
[[input]]
name = \"x\"
to = \"a\"
gain = 0.5
";

fn data() -> String {
    let mut s = String::from("sequence,x,y:b\n");
    for q in 0..6 {
        for t in 0..20 {
            let x = ((q * 7 + t * 3) % 11) as f64 / 11.0;
            s.push_str(&format!("s{q},{x},{}\n", 0.3 + 0.01 * (t % 5) as f64));
        }
    }
    s
}

#[test]
fn gradient_and_train_refuse_bad_input_and_leave_no_output() {
    let d = tempfile::tempdir().unwrap();
    let net = write(d.path(), "net.toml", NET);
    let good = write(d.path(), "good.csv", &data());
    let out = d.path().join("out");
    let out_s = out.to_string_lossy().into_owned();
    let cases: [(&str, &str, &[&str]); 6] = [
        ("sequence,y:b\ns,0\n", "no column \"x\"", &[]),
        (
            "sequence,x,y:zz\ns,0,0\n",
            "column \"y:zz\" names no neuron",
            &[],
        ),
        (
            "sequence,x,y:b\ns,0,0\ns,oops,0\n",
            "line 3, column \"x\": \"oops\"",
            &[],
        ),
        (
            "sequence,x,y:b\ns,0,nan\n",
            "line 2, column \"y:b\": \"nan\"",
            &[],
        ),
        ("sequence,x,y:b\ns,0,0\ns,0\n", "line 3 has 2 cells", &[]),
        ("sequence,x,y:b\n,0,0\n", "line 2, column \"sequence\"", &[]),
    ];
    for (i, (text, needle, _)) in cases.iter().enumerate() {
        let f = write(d.path(), &format!("bad{i}.csv"), text);
        for cmd in ["gradient", "train"] {
            let mut args = vec![cmd, &net, "--data", &f, "--learn", "neuron.*.bias"];
            if cmd == "train" {
                args.extend([
                    "--epochs", "2", "--batch", "2", "--lr", "0.01", "--out", &out_s,
                ]);
            }
            let o = snsgrasp(&args);
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
            assert!(
                err.contains(&format!("bad{i}.csv")) && err.contains(needle),
                "{err}"
            );
            assert!(!err.contains("panicked") && !out.exists(), "{err}");
        }
    }
    for (learn, lr, needle) in [
        (
            "neuron.zz.*",
            "0.1",
            "--learn \"neuron.zz.*\" matches no parameter",
        ),
        (
            "neuron.a.k",
            "0.1",
            "--learn \"neuron.a.k\" matches no parameter",
        ),
        ("neuron.*.bias", "-0.1", "--lr = -0.1 is not allowed"),
    ] {
        let args = [
            "train", &net, "--data", &good, "--learn", learn, "--epochs", "2", "--batch", "2",
            "--lr", lr, "--out", &out_s,
        ];
        let o = snsgrasp(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle) && !out.exists(), "{err}");
    }
}

#[test]
fn gradient_prints_one_json_object_and_train_is_reproducible() {
    let d = tempfile::tempdir().unwrap();
    let net = write(d.path(), "net.toml", NET);
    let good = write(d.path(), "good.csv", &data());
    let o = snsgrasp(&[
        "gradient",
        &net,
        "--data",
        &good,
        "--learn",
        "neuron.b.*,synapse.*",
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let keys: Vec<&str> = v["grad"]
        .as_object()
        .unwrap()
        .keys()
        .map(|k| k.as_str())
        .collect();
    assert_eq!(keys.len(), 7, "{keys:?}"); // b: tau bias k tau_m beta; a->b: w v
    assert!(v["loss"].as_f64().unwrap() > 0.0);

    let run = |name: &str| {
        let dir = d.path().join(name);
        let args = [
            "train",
            &net,
            "--data",
            &good,
            "--val",
            &good,
            "--learn",
            "neuron.*.bias,synapse.*",
            "--epochs",
            "4",
            "--batch",
            "4",
            "--lr",
            "0.02",
            "--optimizer",
            "nadam",
            "--lr-decay",
            "0.9",
            "--clip-grad",
            "0.5",
            "--seed",
            "7",
            "--out",
            &dir.to_string_lossy(),
        ];
        let o = snsgrasp(&args);
        assert_eq!(
            o.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
        dir
    };
    let (a, b) = (run("a"), run("b"));
    for f in ["network.toml", "report.json", "loss.svg", "loss.png"] {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{f}"
        );
    }
    // history.csv: identical but for the wall-clock `seconds` column.
    let strip = |p: &Path| -> Vec<String> {
        std::fs::read_to_string(p.join("history.csv"))
            .unwrap()
            .lines()
            .map(|l| l.rsplit_once(',').unwrap().0.to_string())
            .collect()
    };
    assert_eq!(strip(&a), strip(&b));
    assert_eq!(strip(&a)[0], "epoch,loss,val_loss,batch_loss,lr,kept");
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(a.join("report.json")).unwrap()).unwrap();
    assert!(report["final_loss"].as_f64() < report["initial_loss"].as_f64());
    // The trained network is an ordinary network file.
    let sim = d.path().join("sim.csv");
    let o = snsgrasp(&[
        "simulate",
        &a.join("network.toml").to_string_lossy(),
        "--steps",
        "5",
        "--out",
        &sim.to_string_lossy(),
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn a_network_file_replaces_the_built_controller() {
    let d = tempfile::tempdir().unwrap();
    let p = |n: &str| d.path().join(n).to_string_lossy().into_owned();
    let net = write(d.path(), "net.toml", NET);
    let o = snsgrasp(&[
        "export-network",
        "--controller",
        "modulated",
        "--out",
        &p("hand.toml"),
    ]);
    assert_eq!(o.status.code(), Some(0));
    // The exported network run as a file replays the built controller bit for bit.
    for (dir, extra) in [
        ("built", vec![]),
        (
            "file",
            vec![
                "--network".to_string(),
                format!("modulated={}", p("hand.toml")),
            ],
        ),
    ] {
        let mut args = vec![
            "trial",
            "--controller",
            "modulated",
            "--mass",
            "0.2",
            "--out",
        ];
        let out = p(dir);
        args.push(&out);
        args.extend(extra.iter().map(String::as_str));
        let o = snsgrasp(&args);
        assert_eq!(
            o.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    let read = |dir: &str| std::fs::read(d.path().join(dir).join("trace.csv")).unwrap();
    assert_eq!(read("built"), read("file"));
    // A file without the controller's inputs and neurons is refused, naming them.
    let arg = format!("modulated={net}");
    for cmd in [
        vec![
            "trial",
            "--controller",
            "modulated",
            "--mass",
            "0.2",
            "--network",
            &arg,
            "--out",
        ],
        vec![
            "experiment",
            "--controllers",
            "modulated",
            "--objects",
            "1",
            "--reps",
            "1",
            "--network",
            &arg,
            "--out",
        ],
    ] {
        let out = p("refused");
        let mut args = cmd.clone();
        args.push(&out);
        let o = snsgrasp(&args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(
            err.contains("net.toml")
                && err.contains("input gx")
                && err.contains("neuron motor_jaw"),
            "{err}"
        );
        assert!(!d.path().join("refused").exists());
    }
}

/// Data whose targets are `level` (plus a small ripple): training data and
/// validation data of two levels make the validation loss fall while the
/// output passes the validation level, then rise.
fn data_at(level: f64) -> String {
    let mut s = String::from("sequence,x,y:b\n");
    for q in 0..6 {
        for t in 0..20 {
            let x = ((q * 7 + t * 3) % 11) as f64 / 11.0;
            s.push_str(&format!("s{q},{x},{}\n", level + 0.01 * (t % 5) as f64));
        }
    }
    s
}

/// The rows of `history.csv` as cells, the header apart.
fn history(dir: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(dir.join("history.csv")).unwrap();
    let mut lines = text
        .lines()
        .map(|l| l.split(',').map(String::from).collect());
    (lines.next().unwrap(), lines.collect())
}

/// The number after `"key": ` in JSON text, parsed by Rust (exact for
/// shortest round-trip digits; serde_json's default parser may be off by
/// one unit in the last place).
fn json_number(text: &str, key: &str) -> f64 {
    let at = text.find(&format!("\"{key}\": ")).expect(key) + key.len() + 4;
    let rest = &text[at..];
    let end = rest.find([',', '}', '\n']).unwrap_or(rest.len());
    rest[..end].trim().parse().unwrap()
}

fn loss_json(net: &Path, data: &str) -> f64 {
    let o = snsgrasp(&[
        "gradient",
        &net.to_string_lossy(),
        "--data",
        data,
        "--learn",
        "neuron.b.bias",
    ]);
    assert_eq!(o.status.code(), Some(0));
    json_number(&String::from_utf8_lossy(&o.stdout), "loss")
}

#[test]
fn printed_losses_are_the_files_and_keep_best_keeps_the_least_validation_loss() {
    let d = tempfile::tempdir().unwrap();
    let net = write(d.path(), "net.toml", NET);
    let data = write(d.path(), "d.csv", &data_at(0.6));
    let val = write(d.path(), "v.csv", &data_at(0.45));
    let run = |name: &str, epochs: &str, keep: &str| {
        let dir = d.path().join(name);
        let args = [
            "train",
            &net,
            "--data",
            &data,
            "--val",
            &val,
            "--learn",
            "neuron.b.bias",
            "--epochs",
            epochs,
            "--batch",
            "2",
            "--lr",
            "0.03",
            "--keep",
            keep,
            "--out",
            &dir.to_string_lossy(),
        ];
        let o = snsgrasp(&args);
        let err = String::from_utf8_lossy(&o.stderr).into_owned();
        assert_eq!(o.status.code(), Some(0), "{err}");
        (dir, err)
    };
    let (best, best_err) = run("best", "10", "best");
    let (header, rows) = history(&best);
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let num = |row: &[String], name: &str| row[col(name)].parse::<f64>().unwrap();
    // The validation loss has its minimum inside the run (the constructed case).
    let vals: Vec<f64> = rows.iter().map(|r| num(r, "val_loss")).collect();
    let k = (0..vals.len()).fold(0, |b, i| if vals[i] < vals[b] { i } else { b });
    assert!(k > 0 && k + 1 < vals.len(), "{vals:?}");
    let kept: Vec<&str> = rows.iter().map(|r| r[col("kept")].as_str()).collect();
    assert_eq!(kept.iter().filter(|&&c| c == "1").count(), 1);
    assert_eq!(kept[k], "1", "{kept:?}");
    // report.json, the printed summary and network.toml all say epoch k + 1.
    let text = std::fs::read_to_string(best.join("report.json")).unwrap();
    let report: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(report["kept_epoch"].as_u64(), Some(k as u64 + 1));
    assert_eq!(report["keep"].as_str(), Some("best"));
    let (loss, val_loss) = (num(&rows[k], "loss"), num(&rows[k], "val_loss"));
    assert_eq!(json_number(&text, "final_loss").to_bits(), loss.to_bits());
    assert_eq!(
        json_number(&text, "final_val_loss").to_bits(),
        val_loss.to_bits()
    );
    for needle in [
        format!(
            "loss {loss:.3e}, val_loss {val_loss:.3e} at epoch {}",
            k + 1
        ),
        format!("(epoch {})", k + 1),
    ] {
        assert!(best_err.contains(&needle), "{needle:?} in {best_err}");
    }
    // The saved network's losses are that row's, to the bit ...
    let saved = best.join("network.toml");
    assert_eq!(loss_json(&saved, &data).to_bits(), loss.to_bits());
    assert_eq!(loss_json(&saved, &val).to_bits(), val_loss.to_bits());
    // ... and it is the network of a run stopped at that epoch, byte for byte,
    // whose history is the first k + 1 rows of the longer run's.
    let (stopped, _) = run("stopped", &(k + 1).to_string(), "last");
    assert_eq!(
        std::fs::read(&saved).unwrap(),
        std::fs::read(stopped.join("network.toml")).unwrap()
    );
    let no_time = |rows: &[Vec<String>]| -> Vec<Vec<String>> {
        rows.iter().map(|r| r[..col("kept")].to_vec()).collect()
    };
    assert_eq!(no_time(&history(&stopped).1), no_time(&rows[..=k]));
    // --keep last keeps the last epoch: its row's losses, not the best's.
    let (last, last_err) = run("last", "10", "last");
    let (_, last_rows) = history(&last);
    assert_eq!(no_time(&last_rows), no_time(&rows));
    let end = last_rows.last().unwrap();
    assert_eq!(end[col("kept")], "1");
    assert_eq!(
        loss_json(&last.join("network.toml"), &data).to_bits(),
        num(end, "loss").to_bits()
    );
    assert!(last_err.contains("at epoch 10 (history.csv, kept by --keep last)"));
    assert_ne!(
        std::fs::read(&saved).unwrap(),
        std::fs::read(last.join("network.toml")).unwrap()
    );
    // --keep best needs validation data: refused before any work.
    let out = d.path().join("refused");
    let o = snsgrasp(&[
        "train",
        &net,
        "--data",
        &data,
        "--learn",
        "neuron.b.bias",
        "--epochs",
        "2",
        "--batch",
        "2",
        "--lr",
        "0.03",
        "--keep",
        "best",
        "--out",
        &out.to_string_lossy(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--keep best") && err.contains("--val") && !out.exists(),
        "{err}"
    );
}
