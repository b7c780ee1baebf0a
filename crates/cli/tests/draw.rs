//! `snsgrasp draw-network` end to end: the controller and a file drawn as
//! SVG (to a file and to stdout) and PNG; bad input refused with exit 2
//! and one message naming the culprit, and no file left behind.

use std::process::{Command, Output};

fn snsgrasp(args: &[&str], stdin: Option<&str>) -> Output {
    use std::io::Write;
    let mut child = Command::new(env!("CARGO_BIN_EXE_snsgrasp"))
        .args(args)
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("the binary runs");
    let mut input = child.stdin.take().unwrap();
    input.write_all(stdin.unwrap_or("").as_bytes()).unwrap();
    drop(input);
    child.wait_with_output().unwrap()
}

fn refused(args: &[&str], needles: &[&str]) {
    let out = snsgrasp(args, None);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: {err:?} lacks {n:?}");
    }
}

const NET: &str = "dt = 0.01\n[[neuron]]\nname = \"a\"\ntau = 0.1\n\
[[neuron]]\nname = \"b\"\ntau = 0.1\n[[synapse]]\nfrom = \"a\"\nto = \"b\"\nw = -1.0\n\
[[input]]\nname = \"x\"\nto = \"a\"\n";

#[test]
fn draws_the_controller_and_a_file() {
    let d = tempfile::tempdir().unwrap();
    let png = d.path().join("fig3.png");
    let out = snsgrasp(
        &[
            "draw-network",
            "--controller",
            "modulated",
            "--set",
            "k=10",
            "--out",
            png.to_str().unwrap(),
        ],
        None,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bytes = std::fs::read(&png).unwrap();
    assert_eq!(&bytes[1..4], b"PNG");
    let net = d.path().join("net.toml");
    std::fs::write(&net, NET).unwrap();
    let svg = d.path().join("net.svg");
    let out = snsgrasp(
        &[
            "draw-network",
            net.to_str().unwrap(),
            "--out",
            svg.to_str().unwrap(),
        ],
        None,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.starts_with("<svg") && text.contains("\nb\n</text>"));
    // From stdin to stdout, the same drawing but for its title.
    let out = snsgrasp(&["draw-network", "-", "--out", "-"], Some(NET));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8(out.stdout).unwrap();
    assert_eq!(
        stdout.replace("network -", ""),
        text.replace(&format!("network {}", net.display()), "")
    );
}

#[test]
fn bad_input_exits_2_naming_it() {
    let d = tempfile::tempdir().unwrap();
    let dir = d.path();
    let jpg = dir.join("fig3.jpg");
    let jpg = jpg.to_str().unwrap();
    refused(
        &["draw-network", "--controller", "modulated", "--out", jpg],
        &["fig3.jpg", ".svg or .png"],
    );
    assert!(!std::path::Path::new(jpg).exists());
    let missing = dir.join("missing.toml");
    let svg = dir.join("o.svg");
    let svg = svg.to_str().unwrap();
    refused(
        &["draw-network", missing.to_str().unwrap(), "--out", svg],
        &["missing.toml"],
    );
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, NET.replace("tau = 0.1", "tau = -1")).unwrap();
    refused(
        &["draw-network", bad.to_str().unwrap(), "--out", svg],
        &["bad.toml", "tau", "-1"],
    );
    refused(
        &["draw-network", "--controller", "fancy", "--out", svg],
        &["fancy"],
    );
    refused(
        &[
            "draw-network",
            "--controller",
            "modulated",
            "--set",
            "k=-3",
            "--out",
            svg,
        ],
        &["k"],
    );
    refused(&["draw-network", "--out", svg], &["--controller"]);
    let no_dir = dir.join("no/such/dir/o.svg");
    refused(
        &[
            "draw-network",
            "--controller",
            "position",
            "--out",
            no_dir.to_str().unwrap(),
        ],
        &["o.svg"],
    );
    assert!(!std::path::Path::new(svg).exists());
}
