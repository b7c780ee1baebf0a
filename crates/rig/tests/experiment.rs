//! The rig experiment as an experiment, on lockstep virtual rigs: an
//! interrupted run resumes to the same `trials.csv` as an uninterrupted
//! one and a finished folder is refused; a lockstep trial's `ticks.csv` is
//! the same at two time scales, byte for byte.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

use rig::experiment::{parse_conditions, run, ExperimentSpec, Operator, RigTarget};
use rig::{RigError, RigScene, RigTrial};

struct NoOperator;

impl Operator for NoOperator {
    fn prepare(&mut self, _: usize, _: &str) -> Result<(), RigError> {
        Ok(())
    }
    fn outcome(&mut self, _: usize, _: &str) -> Option<bool> {
        None
    }
}

/// Two trials per condition of 12 s (rig time), lockstep at `scale`.
fn spec(scale: f64) -> ExperimentSpec {
    let mut t = RigTrial::new(pnp::Variant::Modulated, RigScene::Hardware);
    t.host.time_scale = scale;
    t.host.lockstep = true;
    t.host.max_time_s = 12.0;
    ExperimentSpec {
        rig: RigTarget::Virtual,
        conditions: parse_conditions("k=29,k=0").unwrap(),
        trials: 2,
        mass_g: 173.4,
        seed: 7,
        scene: RigScene::Hardware,
        scene_set: Default::default(),
        host: t.host,
        params: t.params,
    }
}

/// The rows of a `ticks.csv` without the frame numbers.
fn without_seqs(p: &Path) -> Vec<Vec<String>> {
    let mut r = csv::Reader::from_path(p).unwrap();
    let head = r.headers().unwrap().clone();
    let keep: Vec<usize> = (0..head.len())
        .filter(|&i| !matches!(&head[i], "state_seq" | "state_ack" | "cmd_seq"))
        .collect();
    let rows: Vec<Vec<String>> = r
        .records()
        .map(|rec| {
            let rec = rec.unwrap();
            keep.iter().map(|&i| rec[i].to_string()).collect()
        })
        .collect();
    assert!(rows.len() > 100, "{}", p.display());
    rows
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn an_interrupted_rig_experiment_resumes_to_the_same_trials_and_a_finished_one_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let (whole, parts) = (d.path().join("whole"), d.path().join("parts"));
    let never = AtomicBool::new(false);
    let r = run(&spec(100.0), &whole, &mut NoOperator, &never, &mut |_| {}).unwrap();
    assert!(r.complete(), "{:?}", r.completion);
    // Ctrl-C after the second trial: two kept, the table marked incomplete.
    let stop = AtomicBool::new(false);
    let mut seen = 0;
    let r = run(&spec(100.0), &parts, &mut NoOperator, &stop, &mut |_| {
        seen += 1;
        if seen == 2 {
            stop.store(true, Ordering::SeqCst);
        }
    })
    .unwrap();
    assert!(
        r.completion.interrupted && r.completion.done == 2,
        "{:?}",
        r.completion
    );
    let table = String::from_utf8(read(&parts.join("table_hw.md"))).unwrap();
    assert!(table.contains("INCOMPLETE: 2 of 4"), "{table}");
    assert!(!table.contains("NaN") && !table.contains("p = "), "{table}");
    // trials/ holds the journaled trials only.
    let folders = |d: &Path| -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    };
    assert_eq!(folders(&parts.join("trials")), ["001_k29", "002_k0"]);
    // The stop came between trials: none was cut short.
    assert!(!parts.join("interrupted").exists());
    // The resume runs trials 3 and 4 only, to the same journal.
    let mut resumed = Vec::new();
    let r = run(&spec(100.0), &parts, &mut NoOperator, &never, &mut |row| {
        resumed.push(row.order)
    })
    .unwrap();
    assert_eq!(resumed, [3, 4]);
    assert_eq!(
        folders(&parts.join("trials")),
        ["001_k29", "002_k0", "003_k0", "004_k29"]
    );
    assert!(
        r.complete() && r.completion.resumed == 2,
        "{:?}",
        r.completion
    );
    assert_eq!(
        read(&whole.join("trials.csv")),
        read(&parts.join("trials.csv"))
    );
    // Each trial is independent of those run before it: the resumed
    // trials' logs are the same but for the frame numbers, which count
    // from the start of the rig session (a new one on resume).
    for t in ["003_k0", "004_k29"] {
        let ticks = |d: &Path| without_seqs(&d.join("trials").join(t).join("ticks.csv"));
        assert!(ticks(&whole) == ticks(&parts), "{t}/ticks.csv differs");
    }
    assert_eq!(
        read(&whole.join("table_hw.md")),
        read(&parts.join("table_hw.md"))
    );
    // A third run into the finished folder is refused and changes nothing.
    let before = read(&parts.join("trials.csv"));
    let e = run(&spec(100.0), &parts, &mut NoOperator, &never, &mut |_| {}).unwrap_err();
    assert!(matches!(e, RigError::Finished { trials: 4, .. }), "{e}");
    assert!(e.to_string().contains("use another --out"), "{e}");
    assert_eq!(before, read(&parts.join("trials.csv")));
    // Another plan is refused naming the field, old and new.
    let mut other = spec(100.0);
    other.seed = 8;
    let e = run(&other, &parts, &mut NoOperator, &never, &mut |_| {}).unwrap_err();
    assert!(e.to_string().contains("seed is 7 there but 8 now"), "{e}");
}

#[test]
fn a_lockstep_trial_logs_the_same_ticks_at_two_time_scales() {
    let d = tempfile::tempdir().unwrap();
    let never = AtomicBool::new(false);
    let mut one = spec(100.0);
    one.trials = 1;
    one.conditions = parse_conditions("k=29").unwrap();
    let mut slow = one.clone();
    slow.host.time_scale = 20.0;
    run(
        &one,
        &d.path().join("fast"),
        &mut NoOperator,
        &never,
        &mut |_| {},
    )
    .unwrap();
    run(
        &slow,
        &d.path().join("slow"),
        &mut NoOperator,
        &never,
        &mut |_| {},
    )
    .unwrap();
    let ticks = |f: &str| read(&d.path().join(f).join("trials/001_k29/ticks.csv"));
    let fast = ticks("fast");
    assert!(fast.iter().filter(|&&b| b == b'\n').count() > 200);
    assert!(
        fast == ticks("slow"),
        "ticks.csv differs between time scales 100 and 20"
    );
    assert!(!d.path().join("fast/trials/001_k29/RUNNING").exists());
}
