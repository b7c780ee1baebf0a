//! `lab::learn`: the sequence SPEC, determinism, resume, and the plastic
//! controller learning k from failed lifts (docs/learning.md).

use std::path::Path;

use lab::learn::{self, Block, LearnConfig, LearnOptions, LearnRunOptions, Sequence};

fn config(controller: &str, sequence: &str, sets: &[&str]) -> LearnConfig {
    LearnConfig::from_options(&LearnOptions {
        controller: controller.into(),
        sequence: sequence.into(),
        set: sets.iter().map(|s| s.to_string()).collect(),
        ..LearnOptions::default()
    })
    .unwrap()
}

fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .map(|p| {
            let name = p.file_name().unwrap().to_string_lossy().to_string();
            (name, std::fs::read(&p).unwrap())
        })
        .collect();
    v.sort();
    v
}

#[test]
fn the_sequence_spec_parses_into_blocks_and_refuses_bad_ones() {
    let s = Sequence::parse("light*2+heavy*3+list:0.1,0.2*2").unwrap();
    assert_eq!(
        s.blocks,
        vec![
            Block::Mix {
                p_heavy: 0.0,
                count: Some(2)
            },
            Block::Mix {
                p_heavy: 1.0,
                count: Some(3)
            },
            Block::List {
                masses_kg: vec![0.1, 0.2],
                repeat: 2
            },
        ]
    );
    assert_eq!(s.resolve_trials(None).unwrap(), 9);
    assert!(s
        .resolve_trials(Some(8))
        .unwrap_err()
        .to_string()
        .contains("has 9 trials"));
    let plan = s.plan(9, 7, [0.05, 0.3], [0.5, 1.0]);
    assert!(plan[..2].iter().all(|t| (0.05..0.3).contains(&t.mass_kg)));
    assert!(plan[2..5].iter().all(|t| (0.5..1.0).contains(&t.mass_kg)));
    let listed: Vec<f64> = plan[5..].iter().map(|t| t.mass_kg).collect();
    assert_eq!(listed, vec![0.1, 0.2, 0.1, 0.2]);
    assert_eq!(
        plan.iter().map(|t| t.trial).collect::<Vec<_>>(),
        (1..=9).collect::<Vec<_>>()
    );
    // mix:P without a count takes --trials; its heavy share follows P.
    let m = Sequence::parse("mix:0.25").unwrap();
    assert!(m.resolve_trials(None).is_err());
    let plan = m.plan(
        m.resolve_trials(Some(2000)).unwrap(),
        1,
        [0.05, 0.3],
        [0.5, 1.0],
    );
    let heavy = plan.iter().filter(|t| t.heavy == Some(true)).count() as f64 / 2000.0;
    assert!((heavy - 0.25).abs() < 0.03, "{heavy}");
    for (bad, says) in [
        ("", "is empty"),
        ("  ", "is empty"),
        ("mix:1.5", "P_H = 1.5"),
        ("mix:x", "\"x\" is not a number"),
        ("light*0", "count after *"),
        ("list:0.1,-2", "mass -2 kg"),
        ("medium", "a block is"),
        ("light*2+mix:0.5", "without *COUNT: give --trials"),
        ("light+heavy", "at most one block"),
    ] {
        let e = Sequence::parse(bad).and_then(|s| s.resolve_trials(None).map(|_| s));
        let text = e.unwrap_err().to_string();
        assert!(
            text.contains("--sequence") && text.contains(says),
            "{bad:?}: {text}"
        );
    }
}

#[test]
fn a_run_twice_gives_byte_identical_outputs_and_a_resume_equals_it() {
    let cfg = config("plastic", "list:0.9,0.1,0.8", &[]);
    let root = tempfile::tempdir().unwrap();
    let (a, b, c) = (
        root.path().join("a"),
        root.path().join("b"),
        root.path().join("c"),
    );
    let opts = LearnRunOptions::default();
    let ra = learn::run(&cfg, &a, &opts, &|_| {}).unwrap();
    learn::run(&cfg, &b, &opts, &|_| {}).unwrap();
    assert!(ra.finished && ra.ran == 3);
    let fa = files(&a);
    let names: Vec<&str> = fa.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(
        names,
        [
            "curve.csv",
            "curve.png",
            "curve.svg",
            "learned.toml",
            "manifest.json"
        ]
    );
    assert_eq!(fa, files(&b));
    // Interrupted after one trial, then resumed: the same bytes.
    let stop = LearnRunOptions {
        stop_after: Some(1),
        ..LearnRunOptions::default()
    };
    let r1 = learn::run(&cfg, &c, &stop, &|_| {}).unwrap();
    assert!(!r1.finished && c.join(learn::JOURNAL).exists());
    let r2 = learn::run(&cfg, &c, &opts, &|_| {}).unwrap();
    assert_eq!((r2.resumed, r2.ran), (1, 2));
    assert_eq!(fa, files(&c));
    // The learned network runs as a trial's network file and holds the last row's values.
    let learned = sns::NetworkSpec::load(&a.join(learn::LEARNED)).unwrap();
    pnp::check_network(&learned).unwrap();
    let curve = std::fs::read_to_string(a.join(learn::CURVE)).unwrap();
    let last: Vec<&str> = curve.lines().last().unwrap().split(',').collect();
    let k: f64 = last[6].parse().unwrap();
    assert_eq!(
        learned
            .neurons
            .iter()
            .find(|n| n.name == "force_3")
            .unwrap()
            .k,
        k
    );
}

#[test]
fn the_plastic_controller_raises_k_after_a_failed_lift_and_only_then() {
    // Heavy boxes from k = 0: the first attempts slip; each slip raises k.
    let cfg = config("plastic", "heavy*3+light*2", &[]);
    let dir = tempfile::tempdir().unwrap();
    learn::run(&cfg, dir.path(), &LearnRunOptions::default(), &|_| {}).unwrap();
    let curve = std::fs::read_to_string(dir.path().join(learn::CURVE)).unwrap();
    let mut k_before = 0.0;
    let mut rose = 0;
    for line in curve.lines().skip(1) {
        let c: Vec<&str> = line.split(',').collect();
        let (attempts, k): (u32, f64) = (c[4].parse().unwrap(), c[6].parse().unwrap());
        if attempts > 1 {
            assert!(
                k > k_before,
                "{line}: a re-attempt must raise k above {k_before}"
            );
            rose += 1;
        } else {
            assert_eq!(k, k_before, "{line}: no failed lift, k must not move");
        }
        k_before = k;
    }
    assert!(rose >= 1, "no trial with a failed lift:\n{curve}");
    // A fixed controller under learn has nothing to learn.
    let fixed = config("modulated", "heavy*1", &[]);
    let d2 = tempfile::tempdir().unwrap();
    let r = learn::run(&fixed, d2.path(), &LearnRunOptions::default(), &|_| {}).unwrap();
    assert!(r.learned.is_empty());
}

#[test]
fn bad_input_is_refused_before_any_output() {
    for (controller, seq, trials, says) in [
        ("plastic", "", None, "--sequence"),
        ("plastic", "light*3", Some(4), "--trials"),
        ("nosuch", "light*3", None, "nosuch"),
    ] {
        let e = LearnConfig::from_options(&LearnOptions {
            controller: controller.into(),
            sequence: seq.into(),
            trials,
            ..LearnOptions::default()
        })
        .unwrap_err();
        assert!(e.to_string().contains(says), "{e}");
    }
}
