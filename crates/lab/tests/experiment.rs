//! Integration tests for `lab::experiment`: determinism across thread
//! counts, kill-and-resume, shards and merge, config validation, and the
//! summary statistics. Each protocol here is small (one controller, 1-2
//! objects, 1-2 repetitions: 11-44 trials of about 0.1 s).

use std::fs;
use std::path::{Path, PathBuf};

use lab::experiment::{
    self, header, mean_sem, plan, summarize, ExperimentConfig, ForceUnits, Outcome, RunOptions,
    Shard, Sweep, JOURNAL,
};
use lab::LabError;
use pnp::Variant;

const OUTPUTS: [&str; 6] = [
    "trials.csv",
    "summary.csv",
    "table1.md",
    "fig5.png",
    "fig5.svg",
    "manifest.json",
];

/// One controller, 2 repetitions x 11 groups x 1 object = 22 trials, with
/// sensor noise so that the per-trial seeds matter.
fn small() -> ExperimentConfig {
    ExperimentConfig {
        controllers: vec![Variant::Modulated],
        reps: 2,
        objects: 1,
        noise_m: 0.0005,
        ..ExperimentConfig::default()
    }
}

fn run(cfg: &ExperimentConfig, dir: &Path, threads: usize) -> experiment::ExperimentReport {
    let opts = RunOptions {
        threads: Some(threads),
        stop_after: None,
        ..RunOptions::default()
    };
    experiment::run(cfg, dir, &opts, &|_| {}).expect("experiment runs")
}

fn assert_same_files(a: &Path, b: &Path, files: &[&str]) {
    for f in files {
        let x = fs::read(a.join(f)).unwrap_or_else(|e| panic!("{}: {e}", a.join(f).display()));
        let y = fs::read(b.join(f)).unwrap_or_else(|e| panic!("{}: {e}", b.join(f).display()));
        assert!(
            x == y,
            "{f} differs between {} and {}",
            a.display(),
            b.display()
        );
    }
}

#[test]
fn one_and_two_threads_write_identical_files() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("t1"), tmp.path().join("t2"));
    let cfg = small();
    let r = run(&cfg, &a, 1);
    assert_eq!((r.trials, r.ran, r.resumed, r.finished), (22, 22, 0, true));
    run(&cfg, &b, 2);
    assert_same_files(&a, &b, &OUTPUTS);
    assert!(
        !a.join(JOURNAL).exists(),
        "the journal is removed when done"
    );
}

#[test]
fn kill_and_resume_writes_the_same_files() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("whole"), tmp.path().join("resumed"));
    let cfg = small();
    run(&cfg, &a, 2);

    // "Kill" after 7 trials: the journal holds them, no final outputs yet.
    let stop = RunOptions {
        threads: Some(2),
        stop_after: Some(7),
        ..RunOptions::default()
    };
    let r = experiment::run(&cfg, &b, &stop, &|_| {}).unwrap();
    assert_eq!((r.ran, r.finished), (7, false));
    assert!(!b.join("trials.csv").exists());
    let journal = fs::read_to_string(b.join(JOURNAL)).unwrap();
    assert_eq!(journal.lines().count(), 1 + 7, "header + 7 rows");
    // A row cut short by the kill, without its newline, is dropped on resume.
    let cut = journal.lines().nth(1).unwrap();
    fs::write(
        b.join(JOURNAL),
        format!("{journal}{}", &cut[..cut.len() / 2]),
    )
    .unwrap();

    let seen = std::cell::RefCell::new(Vec::new());
    let opts = RunOptions {
        threads: Some(2),
        stop_after: None,
        ..RunOptions::default()
    };
    let r = experiment::run(&cfg, &b, &opts, &|p| seen.borrow_mut().push(p)).unwrap();
    assert_eq!((r.resumed, r.ran, r.finished), (7, 15, true));
    let seen = seen.into_inner();
    assert_eq!(seen.first().map(|p| (p.done, p.total)), Some((7, 22)));
    assert_eq!(seen.last().map(|p| p.done), Some(22));
    assert_same_files(&a, &b, &OUTPUTS);
    assert!(!b.join(JOURNAL).exists());

    // Running a finished experiment again runs nothing and rewrites the same files.
    let r = run(&cfg, &b, 1);
    assert_eq!((r.resumed, r.ran), (22, 0));
    assert_same_files(&a, &b, &OUTPUTS);
}

#[test]
fn a_changed_configuration_is_refused_naming_the_field() {
    let tmp = tempfile::tempdir().unwrap();
    let mut cfg = small();
    cfg.reps = 1;
    let stop = RunOptions {
        threads: Some(1),
        stop_after: Some(1),
        ..RunOptions::default()
    };
    experiment::run(&cfg, tmp.path(), &stop, &|_| {}).unwrap();
    let mut other = cfg.clone();
    other.params.k = 2.0;
    let e = experiment::run(&other, tmp.path(), &stop, &|_| {}).unwrap_err();
    assert!(matches!(e, LabError::ManifestMismatch { .. }), "{e}");
    let msg = e.to_string();
    assert!(
        msg.contains("config.params.k") && msg.contains("4.0") && msg.contains("2.0"),
        "{msg}"
    );
    other = cfg.clone();
    other.seed = 7;
    let msg = experiment::run(&other, tmp.path(), &stop, &|_| {})
        .unwrap_err()
        .to_string();
    assert!(msg.contains("config.seed"), "{msg}");
}

#[test]
fn merged_shards_equal_one_run() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = small();
    let whole = tmp.path().join("whole");
    run(&cfg, &whole, 2);
    let mut shards: Vec<PathBuf> = Vec::new();
    for i in 1..=3 {
        let mut c = cfg.clone();
        c.shard = Some(Shard { index: i, count: 3 });
        let dir = tmp.path().join(format!("shard{i}"));
        let r = run(&c, &dir, 2);
        // 22 trials: indices 0..22 with i % 3 == I - 1 -> 8, 7, 7.
        assert_eq!(r.trials, [8, 7, 7][i as usize - 1]);
        shards.push(dir);
    }
    let merged = tmp.path().join("merged");
    let r = experiment::merge(&shards, &merged, ForceUnits::Norm).unwrap();
    assert_eq!(r.trials, 22);
    // All outputs, the manifest (shard = null) and figures included.
    assert_same_files(&whole, &merged, &OUTPUTS);

    let e = experiment::merge(&shards[..2], &tmp.path().join("m2"), ForceUnits::Norm).unwrap_err();
    assert!(e.to_string().contains("7 of 22 trials are in none"), "{e}");
    let twice = [
        shards[0].clone(),
        shards[0].clone(),
        shards[1].clone(),
        shards[2].clone(),
    ];
    let e = experiment::merge(&twice, &tmp.path().join("m3"), ForceUnits::Norm).unwrap_err();
    assert!(e.to_string().contains("is in both"), "{e}");
    // A shard of another experiment.
    let mut c = cfg.clone();
    c.seed = 99;
    c.shard = Some(Shard { index: 3, count: 3 });
    let stray = tmp.path().join("stray");
    run(&c, &stray, 2);
    let mixed = [shards[0].clone(), shards[1].clone(), stray];
    let e = experiment::merge(&mixed, &tmp.path().join("m4"), ForceUnits::Norm).unwrap_err();
    assert!(e.to_string().contains("config.seed"), "{e}");
}

#[test]
fn bad_configurations_give_clear_errors() {
    let check = |edit: &dyn Fn(&mut ExperimentConfig), needle: &str| {
        let mut cfg = ExperimentConfig::default();
        edit(&mut cfg);
        let msg = cfg.validate().expect_err(needle).to_string();
        assert!(msg.contains(needle), "{msg:?} lacks {needle:?}");
    };
    check(&|c| c.reps = 0, "reps");
    check(&|c| c.objects = 0, "objects");
    check(&|c| c.noise_m = -0.1, "noise");
    check(&|c| c.heavy_kg = [1.0, 0.5], "heavy_kg");
    check(&|c| c.light_kg = [-0.05, 0.3], "light_kg");
    check(&|c| c.controllers.clear(), "controllers");
    check(
        &|c| c.controllers = vec![Variant::Velocity, Variant::Velocity],
        "twice",
    );
    check(&|c| c.shard = Some(Shard { index: 3, count: 2 }), "shard");
    check(
        &|c| c.sweeps = vec!["nope=1,2".parse().unwrap()],
        "unknown controller parameter \"nope\"",
    );
    check(&|c| c.sweeps = vec!["k=1,-1".parse().unwrap()], "k = -1");
    check(&|c| c.sweeps = vec!["k=1,1".parse().unwrap()], "twice");
    assert!(ExperimentConfig::default().validate().is_ok());

    for s in ["3/2", "0/2", "1/0", "a/2", "2"] {
        let msg = s.parse::<Shard>().unwrap_err().to_string();
        assert!(msg.contains("shard") && msg.contains(s), "{msg}");
    }
    assert_eq!(
        "2/8".parse::<Shard>().unwrap(),
        Shard { index: 2, count: 8 }
    );
    let msg = "k=1,two".parse::<Sweep>().unwrap_err().to_string();
    assert!(
        msg.contains("k") && msg.contains("two") && msg.contains("not a number"),
        "{msg}"
    );
    let msg = experiment::parse_controllers(&["velocity", "force"])
        .unwrap_err()
        .to_string();
    assert!(msg.contains("controllers = force"), "{msg}");

    // The config file.
    let cfg = ExperimentConfig::from_toml_str(
        "controllers = [\"modulated\"]\nreps = 2\nnoise = 0.001\nheavy_kg = [0.6, 0.9]\n[params]\nk = 2\n",
    )
    .unwrap();
    assert_eq!(cfg.controllers, vec![Variant::Modulated]);
    assert_eq!((cfg.reps, cfg.objects, cfg.noise_m), (2, 20, 0.001));
    assert_eq!((cfg.heavy_kg, cfg.params.k), ([0.6, 0.9], 2.0));
    let msg = ExperimentConfig::from_toml_str("[params]\nkk = 2\n")
        .unwrap_err()
        .to_string();
    assert!(msg.contains("[params] kk: unknown parameter"), "{msg}");
    let msg = ExperimentConfig::from_toml_str("repetitions = 2\n")
        .unwrap_err()
        .to_string();
    assert!(msg.contains("repetitions"), "{msg}");
    let msg = ExperimentConfig::from_toml_str("controllers = [\"pos\"]\n")
        .unwrap_err()
        .to_string();
    assert!(msg.contains("controllers = pos"), "{msg}");
}

/// A trial's outcome made up for a summary or figure test: one attempt
/// with the largest force `max_force_n`, placed at 8 s or timed out.
fn made_up(success: bool, max_force_n: f64) -> Outcome {
    Outcome {
        success,
        time_to_success_s: success.then_some(8.0),
        attempts: 1,
        max_force_n,
        outcome: if success {
            lab::Outcome::Placed
        } else {
            lab::Outcome::Timeout
        },
        stuck_on_top: false,
        per_attempt: vec![(max_force_n, 20.0)],
    }
}

#[test]
fn mean_and_sem_match_hand_computation() {
    // 2, 4, 9: mean 5, sample variance (9 + 1 + 16) / 2 = 13, SEM sqrt(13 / 3).
    let (m, s) = mean_sem(&[2.0, 4.0, 9.0]);
    assert_eq!(m, 5.0);
    assert!((s.unwrap() - (13.0f64 / 3.0).sqrt()).abs() < 1e-12);
    // One repetition: the SEM is undefined, not 0.
    assert_eq!(mean_sem(&[0.7]), (0.7, None));
    // Repetitions that agree: exactly 0 (summing 0.1 three times and
    // dividing by 3 would leave a residue of about 1e-17).
    assert_eq!(mean_sem(&[0.1, 0.1, 0.1]), (0.1, Some(0.0)));
    assert_eq!(mean_sem(&[0.7, 0.7]), (0.7, Some(0.0)));

    // 2 repetitions x 2 objects. Group 0: repetition 1 succeeds twice with
    // forces 10, 20 N; repetition 2 succeeds once with 30, 40 N. Every other
    // trial fails with 0 N, so the largest force is 40 N.
    // Success per repetition 1.0, 0.5 -> mean 0.75, SEM = std / sqrt(2) =
    // (0.25 * sqrt(2)) / sqrt(2) = 0.25. Force per repetition
    // (0.25 + 0.5) / 2 = 0.375 and (0.75 + 1) / 2 = 0.875 -> mean 0.625, SEM 0.25.
    let cfg = ExperimentConfig {
        controllers: vec![Variant::Velocity],
        reps: 2,
        objects: 2,
        ..ExperimentConfig::default()
    };
    let trials: Vec<(experiment::PlannedTrial, Outcome)> = plan(&cfg)
        .into_iter()
        .map(|t| {
            let (success, f) = match (t.group, t.repetition, t.object) {
                (0, 1, o) => (true, 10.0 * f64::from(o)),
                (0, 2, o) => (o == 1, 20.0 + 10.0 * f64::from(o)),
                _ => (false, 0.0),
            };
            (t, made_up(success, f))
        })
        .collect();
    let rows = summarize(&cfg, &trials);
    assert_eq!(rows.len(), 11);
    let g0 = &rows[0];
    assert_eq!((g0.heavy_fraction, g0.reps), (0.0, 2));
    assert!((g0.success_mean - 0.75).abs() < 1e-12);
    assert!((g0.success_sem.unwrap() - 0.25).abs() < 1e-12);
    assert!((g0.force_mean - 0.625).abs() < 1e-12);
    assert!((g0.force_sem.unwrap() - 0.25).abs() < 1e-12);
    // Raw forces: repetition means 15 N and 35 N.
    assert!((g0.force_n_mean - 25.0).abs() < 1e-12);
    assert!((g0.force_n_sem.unwrap() - 10.0).abs() < 1e-12);
    assert_eq!(g0.outcomes, [3, 0, 1, 0, 0, 0]);
    for r in &rows[1..] {
        assert_eq!(
            (r.success_mean, r.success_sem, r.force_mean, r.force_sem),
            (0.0, Some(0.0), 0.0, Some(0.0))
        );
    }
    assert!((rows[10].heavy_fraction - 1.0).abs() < 1e-15);
    // 3 successes of 2 x 11 x 2 = 44 trials: 6.8 %.
    let table = experiment::table1(&cfg, &trials).unwrap();
    assert!(
        table.contains("| velocity | 0 | 3.3 | 10 | — | 6.8 % (n = 44) |"),
        "{table}"
    );
    // The paper's row beside ours, K_p as Eq 12's scale, counts in their number.
    assert!(table.contains("| The paper's Table 1 |"), "{table}");
    assert!(
        table.contains("| 6.8 % (n = 44) | k 0, τ_grasp 3.3 s, K_SNS 10: 48.3 % (n = 660) |"),
        "{table}"
    );
    assert!(
        table.contains("Eq 12") && !table.contains("position gain"),
        "{table}"
    );
    assert!(
        table.contains("2 repetitions x 11 groups x 2 objects")
            && !table.contains("repetition(s)")
            && !table.contains("object(s)"),
        "{table}"
    );

    // Fig. 5 names its normaliser (the largest force, 40 N) or is in newtons.
    let dir = tempfile::tempdir().unwrap();
    let norm = experiment::fig5(&cfg, &rows, ForceUnits::Norm, 40.0);
    assert_eq!(norm.panels[0].y_label, "normalized max force (1 = 40.00 N)");
    norm.render_svg(&dir.path().join("fig5.svg")).unwrap();
    let svg = fs::read_to_string(dir.path().join("fig5.svg")).unwrap();
    assert!(
        svg.contains("(1 = 40.00 N)"),
        "the SVG lacks the normaliser"
    );
    assert!(svg.contains("Fig. 5: 2 repetitions x 11 groups x 2 objects, seed 1"));
    let newton = experiment::fig5(&cfg, &rows, ForceUnits::N, 40.0);
    assert_eq!(newton.panels[0].y_label, "max summed jaw force (N)");
    assert!(newton.panels[0].series[0].points[0].1 == 25.0);
    let one = ExperimentConfig {
        reps: 1,
        objects: 1,
        ..cfg.clone()
    };
    let title = experiment::fig5(&one, &rows, ForceUnits::N, 40.0)
        .title
        .unwrap();
    assert!(
        title.contains("1 repetition x 11 groups x 1 object,"),
        "{title}"
    );
}

#[test]
fn the_plan_follows_the_protocol() {
    let cfg = ExperimentConfig::default();
    let p = plan(&cfg);
    assert_eq!(
        p.len(),
        1980,
        "3 controllers x 3 reps x 11 groups x 20 objects"
    );
    for t in &p {
        // Each controller sees the same boxes and noise seeds.
        let same = &p[t.index % 660];
        assert_eq!((t.mass_kg, t.seed), (same.mass_kg, same.seed));
        let heavy = t.object <= experiment::heavy_count(20, t.group);
        let [lo, hi] = if heavy { cfg.heavy_kg } else { cfg.light_kg };
        assert!((lo..hi).contains(&t.mass_kg), "{t:?}");
    }
    assert_eq!(experiment::heavy_count(20, 3), 6);
    assert_eq!(experiment::heavy_count(1, 5), 1, "0.5 rounds up");
    // Repetitions draw fresh masses.
    assert_ne!(
        experiment::masses(&cfg, 1, 5),
        experiment::masses(&cfg, 2, 5)
    );
    // Sweep points: the cartesian product, first sweep outermost.
    let mut c = cfg.clone();
    c.sweeps = vec!["k=0,2".parse().unwrap(), "tau_grasp=2,5".parse().unwrap()];
    assert_eq!(
        c.sweep_points(),
        vec![
            vec![0.0, 2.0],
            vec![0.0, 5.0],
            vec![2.0, 2.0],
            vec![2.0, 5.0]
        ]
    );
    assert_eq!(c.total_trials(), 4 * 1980);
    let h = header(&c, true);
    assert_eq!(h[..4], ["controller", "k", "tau_grasp", "repetition"]);
}

#[test]
fn rows_deserialize_with_serde_and_sweeps_add_columns() {
    #[derive(serde::Deserialize)]
    #[allow(dead_code)]
    struct Row {
        controller: String,
        k: f64,
        repetition: u32,
        heavy_fraction: f64,
        object: u32,
        mass_kg: f64,
        seed: u64,
        success: u8,
        time_to_success_s: Option<f64>,
        attempts: u32,
        max_force_n: f64,
        outcome: String,
        attempt_max_force_n: String,
        attempt_max_closure_mm: String,
        force_norm: f64,
    }
    let tmp = tempfile::tempdir().unwrap();
    let cfg = ExperimentConfig {
        controllers: vec![Variant::Modulated],
        reps: 1,
        objects: 1,
        sweeps: vec!["k=0,4".parse().unwrap()],
        ..ExperimentConfig::default()
    };
    run(&cfg, tmp.path(), 2);
    let mut r = csv::Reader::from_path(tmp.path().join("trials.csv")).unwrap();
    let rows: Vec<Row> = r.deserialize().collect::<Result<_, _>>().unwrap();
    assert_eq!(rows.len(), 22);
    assert!(rows[..11].iter().all(|r| r.k == 0.0) && rows[11..].iter().all(|r| r.k == 4.0));
    assert!(rows.iter().any(|r| r.force_norm == 1.0));
    assert!(rows
        .iter()
        .all(|r| (r.success == 1) == r.time_to_success_s.is_some() && r.success <= 1));
    let summary = fs::read_to_string(tmp.path().join("summary.csv")).unwrap();
    assert!(summary.starts_with(
        "controller,k,heavy_fraction,success_mean,success_sem,force_mean,force_sem,\
         force_n_mean,force_n_sem,placed,dropped,timeout,not_released,missed_target,diverged,stuck_on_top\n"
    ));
    assert_eq!(summary.lines().count(), 1 + 22);
    // One repetition: every SEM cell is empty (undefined), never 0.
    for line in summary.lines().skip(1) {
        let cells: Vec<&str> = line.split(',').collect();
        assert_eq!((cells[4], cells[6]), ("", ""), "{line}");
    }
    assert!(rows.iter().all(|r| r.outcome != "diverged"));
    let table = fs::read_to_string(tmp.path().join("table1.md")).unwrap();
    assert!(
        table.contains("| modulated k=0 | 0 |") && table.contains("| modulated k=4 | 4 |"),
        "{table}"
    );
}

/// One controller, one repetition, one object: 11 short trials.
fn tiny() -> ExperimentConfig {
    ExperimentConfig {
        controllers: vec![Variant::Position],
        reps: 1,
        objects: 1,
        ..ExperimentConfig::default()
    }
}

#[test]
fn a_held_folder_is_refused_naming_the_holder_and_a_stale_lock_is_taken_over() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    // A live holder: a sleeping child process.
    let mut child = std::process::Command::new("sleep")
        .arg("30")
        .spawn()
        .unwrap();
    fs::write(dir.join(experiment::LOCK), format!("{}\n", child.id())).unwrap();
    let e = experiment::run(&tiny(), dir, &RunOptions::default(), &|_| {}).unwrap_err();
    assert!(
        matches!(e, LabError::Locked { pid, .. } if pid == child.id()),
        "{e}"
    );
    assert!(e.to_string().contains(&child.id().to_string()), "{e}");
    assert!(!dir.join(JOURNAL).exists() && !dir.join("manifest.json").exists());
    child.kill().unwrap();
    child.wait().unwrap();
    // The holder is dead now: its lock is stale and taken over.
    let r = experiment::run(&tiny(), dir, &RunOptions::default(), &|_| {}).unwrap();
    assert!(r.finished);
    assert!(!dir.join(experiment::LOCK).exists(), "released when done");
}

#[test]
fn a_resume_by_another_build_is_refused_naming_the_field() {
    let tmp = tempfile::tempdir().unwrap();
    let stop = RunOptions {
        stop_after: Some(2),
        ..RunOptions::default()
    };
    experiment::run(&tiny(), tmp.path(), &stop, &|_| {}).unwrap();
    let path = tmp.path().join("manifest.json");
    let text = fs::read_to_string(&path).unwrap();
    let m: serde_json::Value = serde_json::from_str(&text).unwrap();
    let build = &m["build"];
    assert_eq!(build["version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(build["defaults_digest"].as_str().map(str::len), Some(16));
    for (field, value) in [
        ("commit", serde_json::json!("0123abcd")),
        ("defaults_digest", serde_json::json!("ffffffffffffffff")),
    ] {
        let mut other = m.clone();
        other["build"][field] = value;
        fs::write(&path, serde_json::to_string_pretty(&other).unwrap()).unwrap();
        let e = experiment::run(&tiny(), tmp.path(), &stop, &|_| {}).unwrap_err();
        assert!(matches!(e, LabError::ManifestMismatch { .. }), "{e}");
        assert!(e.to_string().contains(&format!("build.{field}")), "{e}");
    }
    fs::write(&path, text).unwrap();
    let r = experiment::run(&tiny(), tmp.path(), &RunOptions::default(), &|_| {}).unwrap();
    assert_eq!((r.resumed, r.finished), (2, true));
}

#[test]
fn a_full_disk_gives_one_clear_error_and_keeps_the_journal_for_the_resume() {
    let tmp = tempfile::tempdir().unwrap();
    let (whole, full) = (tmp.path().join("whole"), tmp.path().join("full"));
    run(&tiny(), &whole, 1);
    let opts = RunOptions {
        threads: Some(1),
        full_disk_after: Some(4),
        ..RunOptions::default()
    };
    let e = experiment::run(&tiny(), &full, &opts, &|_| {}).unwrap_err();
    assert!(matches!(e, LabError::Interrupted { done: 4, .. }), "{e}");
    let msg = e.to_string();
    assert!(
        msg.contains("no space left") && msg.contains(JOURNAL) && msg.contains("resume"),
        "{msg}"
    );
    let journal = fs::read_to_string(full.join(JOURNAL)).unwrap();
    assert_eq!(journal.lines().count(), 1 + 4, "{journal}");
    assert!(!full.join("trials.csv").exists());
    // Every trial done, but the outputs cannot be written: the journal stays.
    let late = RunOptions {
        full_disk_after: Some(100),
        ..RunOptions::default()
    };
    let e = experiment::run(&tiny(), &full, &late, &|_| {}).unwrap_err();
    assert!(matches!(e, LabError::Interrupted { done: 11, .. }), "{e}");
    let journal = fs::read_to_string(full.join(JOURNAL)).unwrap();
    assert_eq!(journal.lines().count(), 1 + 11);
    assert!(!full.join("trials.csv").exists());
    let r = experiment::run(&tiny(), &full, &RunOptions::default(), &|_| {}).unwrap();
    assert_eq!((r.resumed, r.ran, r.finished), (11, 0, true));
    assert_same_files(&whole, &full, &OUTPUTS);
}

#[cfg(unix)]
#[test]
fn a_read_only_folder_gives_one_clear_error_and_keeps_the_journal() {
    use std::os::unix::fs::PermissionsExt;
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("ro");
    let stop = RunOptions {
        threads: Some(1),
        stop_after: Some(3),
        ..RunOptions::default()
    };
    experiment::run(&tiny(), &dir, &stop, &|_| {}).unwrap();
    let journal = fs::read(dir.join(JOURNAL)).unwrap();
    fs::set_permissions(&dir, fs::Permissions::from_mode(0o555)).unwrap();
    // Root ignores permission bits: then there is nothing to test here.
    let enforced = fs::write(dir.join("probe"), b"").is_err();
    if enforced {
        let e = experiment::run(&tiny(), &dir, &RunOptions::default(), &|_| {}).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains(&dir.display().to_string()), "{msg}");
        assert!(msg.to_lowercase().contains("permission denied"), "{msg}");
    } else {
        eprintln!("permissions are not enforced for this user (root?): skipped");
        let _ = fs::remove_file(dir.join("probe"));
    }
    fs::set_permissions(&dir, fs::Permissions::from_mode(0o755)).unwrap();
    assert_eq!(
        fs::read(dir.join(JOURNAL)).unwrap(),
        journal,
        "journal intact"
    );
    let r = experiment::run(&tiny(), &dir, &RunOptions::default(), &|_| {}).unwrap();
    assert_eq!((r.resumed, r.finished), (3, true));
}

#[test]
fn a_zero_shard_count_and_a_bad_sweep_point_are_errors_naming_the_value() {
    let e = Shard::new(1, 0).unwrap_err();
    assert!(e.to_string().contains("1/0"), "{e}");
    assert!(Shard::new(3, 2).is_err() && Shard::new(0, 2).is_err());
    // A shard built by hand with a zero count holds nothing (no division by zero).
    assert!(!Shard { index: 1, count: 0 }.holds(5));
    let mut cfg = tiny();
    cfg.shard = Some(Shard { index: 1, count: 0 });
    assert!(cfg.validate().unwrap_err().to_string().contains("1/0"));
    cfg.shard = None;
    cfg.sweeps = vec!["k=1,2".parse().unwrap()];
    assert!(cfg.params_at(&[2.0]).is_ok());
    let e = cfg.params_at(&[-1.0]).unwrap_err();
    assert!(e.to_string().contains("k = -1"), "{e}");
    let e = cfg.params_at(&[]).unwrap_err();
    assert!(e.to_string().contains("sweep point"), "{e}");
    cfg.sweeps = vec![Sweep {
        name: "nope".into(),
        values: vec![1.0],
    }];
    let e = cfg.params_at(&[1.0]).unwrap_err();
    assert!(e.to_string().contains("nope"), "{e}");
}

#[test]
fn a_network_file_for_a_controller_not_run_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let path = d.path().join("velocity.toml");
    let spec = pnp::build(Variant::Velocity, &pnp::ControllerParams::default());
    fs::write(&path, spec.to_toml_string().unwrap()).unwrap();
    let arg = format!("velocity={}", path.display());
    let opts = |controllers: &str| experiment::ExperimentOptions {
        controllers: Some(controllers.into()),
        network: vec![arg.clone()],
        ..Default::default()
    };
    let msg = opts("modulated").resolve().unwrap_err().to_string();
    assert!(
        msg.contains(&format!("--network {arg}"))
            && msg.contains("not among the controllers run (modulated)"),
        "{msg}"
    );
    let cfg = opts("velocity,modulated").resolve().unwrap();
    assert_eq!(cfg.networks.len(), 1);
}

#[test]
fn a_scene_parameter_is_swept_like_a_controller_one_and_reaches_every_trial() {
    let tmp = tempfile::tempdir().unwrap();
    let opts = experiment::ExperimentOptions {
        controllers: Some("position".into()),
        reps: Some(1),
        objects: Some(1),
        scene_set: vec!["object_friction=0.3,0.5,0.7".into()],
        ..Default::default()
    };
    let cfg = opts.resolve().expect("a scene sweep is a sweep");
    assert_eq!(cfg.sweeps.len(), 1);
    assert_eq!(cfg.scene, grasper::SceneParams::default());
    let points = cfg.sweep_points();
    for t in plan(&cfg) {
        let spec = experiment::trial_spec(&cfg, &points, &t).unwrap();
        assert_eq!(spec.scene.object_friction, points[t.point][0]);
    }
    run(&cfg, tmp.path(), 2);
    let mut r = csv::Reader::from_path(tmp.path().join("trials.csv")).unwrap();
    assert_eq!(&r.headers().unwrap()[1], "object_friction");
    let rows: Vec<csv::StringRecord> = r.records().collect::<Result<_, _>>().unwrap();
    assert_eq!(rows.len(), 33);
    let frictions: Vec<&str> = rows.iter().map(|r| &r[1]).collect();
    assert_eq!(frictions[..11], ["0.3"; 11]);
    assert_eq!(frictions[11..22], ["0.5"; 11]);
    assert_eq!(frictions[22..], ["0.7"; 11]);
    // The same boxes at three frictions: the physics differs.
    let col = r.headers().unwrap().iter().position(|h| h == "max_force_n");
    let force = |i: usize| rows[i][col.unwrap()].to_string();
    assert!((0..11).any(|i| force(i) != force(i + 11) || force(i + 11) != force(i + 22)));
    let summary = fs::read_to_string(tmp.path().join("summary.csv")).unwrap();
    assert!(
        summary.starts_with("controller,object_friction,heavy_fraction,"),
        "{summary}"
    );
    // In a config file: a list in [scene] sweeps too.
    let file =
        ExperimentConfig::from_toml_str("[scene]\nobject_friction = [0.3, 0.5, 0.7]\n").unwrap();
    assert_eq!(file.sweeps, cfg.sweeps);
}

#[test]
fn scene_settings_are_refused_naming_what_was_typed_and_the_known_names() {
    let resolve = |s: &str| {
        experiment::ExperimentOptions {
            scene_set: vec![s.into()],
            ..Default::default()
        }
        .resolve()
        .unwrap_err()
        .to_string()
    };
    let msg = resolve("shape=cylinder");
    assert!(
        msg.contains("--scene-set shape: unknown parameter") && msg.contains("box_x_m, box_y_m"),
        "{msg}"
    );
    let msg = resolve("box_x_m=0.1");
    assert!(
        msg.starts_with("invalid box_x_m = 0.1: must be < 0.0912 m"),
        "{msg}"
    );
    let msg = resolve("object_friction=0.3,-1");
    assert!(
        msg.starts_with("invalid object_friction = -1: must be >= 0"),
        "{msg}"
    );
    let msg = resolve("k=2");
    assert!(msg.contains("it is a controller parameter"), "{msg}");
    let e = ExperimentConfig::from_toml_str("[scene]\nshape = 1\n").unwrap_err();
    assert!(
        e.to_string().contains("[scene] shape: unknown parameter"),
        "{e}"
    );
}

#[test]
fn the_rig_models_are_set_by_name_and_a_scene_config_file_is_a_config() {
    let cfg = experiment::ExperimentOptions {
        scene_set: vec!["muscle_tau_s=0.3".into(), "gantry_accel_m_s2=0.5".into()],
        ..Default::default()
    }
    .resolve()
    .unwrap();
    assert_eq!(
        (cfg.scene.muscle_tau_s, cfg.scene.gantry_accel_m_s2),
        (0.3, 0.5)
    );
    let msg = experiment::ExperimentOptions {
        scene_set: vec!["muscle_tau_s=-1".into()],
        ..Default::default()
    }
    .resolve()
    .unwrap_err()
    .to_string();
    assert_eq!(
        msg,
        "invalid muscle_tau_s = -1: must be in [0, 10] s (0 = no lag)"
    );
    // A scene file (base and [scene]) as `rig calibrate` writes it.
    let mut set = grasper::SceneBase::Hardware.params();
    set.set_named("jaw_friction", 0.5).unwrap().unwrap();
    let text = grasper::SceneConfig::from_params(grasper::SceneBase::Hardware, &set).to_toml();
    let cfg = ExperimentConfig::from_toml_str(&text).unwrap();
    assert_eq!(cfg.scene.jaw_friction, 0.5);
    assert_eq!(
        (cfg.scene.muscle_tau_s, cfg.scene.jaw_max_force_n),
        (0.3, 2.5)
    );
    let e = ExperimentConfig::from_toml_str("base = \"real\"\n").unwrap_err();
    assert!(
        e.to_string().contains("base") && e.to_string().contains("real"),
        "{e}"
    );
    let e = ExperimentConfig::from_toml_str("[scene]\npsi_quantum = 0\n").unwrap_err();
    assert!(
        e.to_string()
            .contains("invalid psi_quantum = 0: must be in (0, 0.1] psi"),
        "{e}"
    );
}

#[test]
fn a_folder_whose_manifest_predates_a_scene_parameter_resumes_with_its_default() {
    let tmp = tempfile::tempdir().unwrap();
    let stop = RunOptions {
        stop_after: Some(2),
        ..RunOptions::default()
    };
    experiment::run(&tiny(), tmp.path(), &stop, &|_| {}).unwrap();
    let path = tmp.path().join("manifest.json");
    let mut m: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(&path).unwrap()).unwrap();
    let scene = m["config"]["scene"].as_object_mut().unwrap();
    assert!(scene.remove("muscle_tau_s").is_some());
    assert!(scene.remove("psi_quantum").is_some());
    fs::write(&path, serde_json::to_string_pretty(&m).unwrap()).unwrap();
    // Another value than the default is a difference.
    let mut other = tiny();
    other.scene.muscle_tau_s = 0.3;
    let e = experiment::run(&other, tmp.path(), &stop, &|_| {}).unwrap_err();
    assert!(e.to_string().contains("config.scene.muscle_tau_s"), "{e}");
    let r = experiment::run(&tiny(), tmp.path(), &RunOptions::default(), &|_| {}).unwrap();
    assert_eq!((r.resumed, r.finished), (2, true));
}

#[test]
fn a_refused_resume_names_only_the_fields_that_differ() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tiny();
    let stop = RunOptions {
        threads: Some(1),
        stop_after: Some(1),
        ..RunOptions::default()
    };
    experiment::run(&cfg, tmp.path(), &stop, &|_| {}).unwrap();
    let mut other = cfg.clone();
    other.seed = 7;
    other.params.lift_m = 0.2;
    let msg = experiment::run(&other, tmp.path(), &stop, &|_| {})
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("config.seed: 1 there, 7 now") && msg.contains("config.params.lift_m: "),
        "{msg}"
    );
    assert!(msg.len() < 400, "{} characters: {msg}", msg.len());
}

#[test]
fn a_two_parameter_sweep_figure_wraps_its_title_and_shares_one_legend() {
    let cfg = ExperimentConfig {
        controllers: vec![Variant::Velocity, Variant::Modulated],
        reps: 3,
        objects: 1,
        noise_m: 0.001,
        sweeps: vec![
            "k=0,2,4,8,16".parse().unwrap(),
            "tau_grasp=1.5,3.3,5".parse().unwrap(),
        ],
        ..ExperimentConfig::default()
    };
    let trials: Vec<(experiment::PlannedTrial, Outcome)> = plan(&cfg)
        .into_iter()
        .map(|t| {
            let o = made_up(t.object % 2 == 1, 5.0 + t.point as f64);
            (t, o)
        })
        .collect();
    let fig = experiment::sweep_figure(&cfg, &trials);
    let title = fig.title.clone().unwrap();
    assert!(
        title.contains("3 repetitions x 11 groups x 1 object,"),
        "{title}"
    );
    assert!(title.contains("tau_grasp = 1.5, 3.3, 5"), "{title}");
    let lines = fig.title_lines();
    assert!(lines.len() >= 2, "{lines:?}");
    assert_eq!(lines.join(" "), title);
    let (width, _) = fig.canvas_size();
    for l in &lines {
        let w = report::plot::text_width(l, f64::from(report::plot::TITLE_FONT_PX));
        assert!(w < f64::from(width) - 24.0, "{l:?} is {w} px of {width}");
    }
    // One line per controller and tau_grasp (velocity ignores k): 2 x 3,
    // in one legend over both panels.
    let shared = fig.shared_series_labels();
    assert_eq!(shared.len(), 6, "{shared:?}");
    assert!(
        shared.contains(&"modulated tau_grasp=5".to_string()),
        "{shared:?}"
    );
    assert!(fig.legend_height() >= report::plot::LEGEND_HEIGHT);
}
