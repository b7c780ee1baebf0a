//! `tune`: a tiny search twice gives byte-identical files, a resumed run the
//! same as an uninterrupted one, a changed spec or a finished folder is
//! refused, bad options get one clear error and write nothing.

use std::path::Path;

use lab::tune::{self, TuneOptions, TuneRunOptions, TuneSpec};

/// Fit tau_grasp of the velocity controller: 2 generations of 2 candidates,
/// each 2 short trials of a 0.5 kg box.
fn tiny() -> TuneSpec {
    let mut o = TuneOptions::new("velocity", "tau_grasp", 4);
    o.popsize = Some(2);
    o.trials_per_eval = 2;
    o.max_time_s = Some(6.0);
    o.masses_g = Some("300,700".into());
    o.spec().unwrap()
}

fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    ["evals.csv", "params.toml", "convergence.svg", "tune.json"]
        .iter()
        .map(|f| (f.to_string(), std::fs::read(dir.join(f)).unwrap()))
        .collect()
}

#[test]
fn a_tiny_tune_is_reproducible_and_resumes_to_the_same_result() {
    let spec = tiny();
    let root = tempfile::tempdir().unwrap();
    let (a, b, c) = (
        root.path().join("a"),
        root.path().join("b"),
        root.path().join("c"),
    );
    let ra = tune::run(&spec, &a, &TuneRunOptions::default(), &|_| {}).unwrap();
    let rb = tune::run(
        &spec,
        &b,
        &TuneRunOptions {
            threads: Some(1),
            ..Default::default()
        },
        &|_| {},
    )
    .unwrap();
    assert!(
        ra.finished && ra.evaluations == 4 && ra.trials == 8,
        "{ra:?}"
    );
    assert_eq!(files(&a), files(&b));
    assert_eq!(ra.best, rb.best);
    // Interrupted after one evaluation, then after one more, then finished.
    for n in [1, 1] {
        let r = tune::run(
            &spec,
            &c,
            &TuneRunOptions {
                stop_after: Some(n),
                ..Default::default()
            },
            &|_| {},
        )
        .unwrap();
        assert!(!r.finished);
        assert!(c.join(tune::JOURNAL).exists() && !c.join(tune::REPORT).exists());
    }
    let rc = tune::run(&spec, &c, &TuneRunOptions::default(), &|_| {}).unwrap();
    assert_eq!((rc.resumed, rc.ran), (2, 2));
    assert_eq!(files(&a), files(&c));
    assert_eq!(ra.best, rc.best);
    assert!(!c.join(tune::JOURNAL).exists());
    // The evaluations differ (the search moved), the objective is the formula's.
    let evals = std::fs::read_to_string(a.join("evals.csv")).unwrap();
    assert_eq!(evals.lines().count(), 5, "{evals}");
    let best = ra.best.unwrap();
    let r = best.result;
    assert_eq!(
        r.objective,
        spec.objective
            .value(r.success_rate, r.mean_max_force_n, r.mean_attempts)
    );
    // params.toml is a config the experiment reads back to the best value.
    let cfg = lab::experiment::ExperimentConfig::from_toml_file(&a.join("params.toml")).unwrap();
    assert_eq!(cfg.params.tau_grasp, best.params["tau_grasp"]);
    // A finished folder is refused.
    let e = tune::run(&spec, &a, &TuneRunOptions::default(), &|_| {}).unwrap_err();
    assert!(e.to_string().contains("finished"), "{e}");
}

#[test]
fn a_changed_spec_is_refused_naming_the_difference() {
    let spec = tiny();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("t");
    tune::run(
        &spec,
        &out,
        &TuneRunOptions {
            stop_after: Some(1),
            ..Default::default()
        },
        &|_| {},
    )
    .unwrap();
    let mut other = spec.clone();
    other.seed = 2;
    let e = tune::run(&other, &out, &TuneRunOptions::default(), &|_| {}).unwrap_err();
    let text = e.to_string();
    assert!(text.contains("spec.seed: 1 there, 2 now"), "{text}");
    assert!(text.contains("holds a different tune"), "{text}");
}

/// A value `serde_json`'s best-effort float parser reads back one ulp off
/// (searched for, near `near`), if this version's parser has one.
fn misread_float(near: f64) -> Option<f64> {
    (1..200_000u64)
        .map(|i| near + i as f64 * 1.2345678901234567e-7)
        .find(|&x| serde_json::from_str::<f64>(&serde_json::to_string(&x).unwrap()).unwrap() != x)
}

#[test]
fn a_resume_compares_what_was_written_not_what_the_parser_reads() {
    let mut spec = tiny();
    spec.sigma0 = misread_float(0.3).unwrap_or(0.3);
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("t");
    let opened = TuneRunOptions {
        stop_after: Some(0),
        ..Default::default()
    };
    tune::run(&spec, &out, &opened, &|_| {}).unwrap();
    // The same spec again: its tune.json reads back one ulp off, still the same.
    tune::run(&spec, &out, &opened, &|_| {}).unwrap();
    let mut other = spec.clone();
    other.sigma0 = f64::from_bits(spec.sigma0.to_bits() + 1);
    let e = tune::run(&other, &out, &opened, &|_| {}).unwrap_err();
    let text = e.to_string();
    assert!(
        text.contains("holds a different tune") && text.contains("sigma0"),
        "{text}"
    );
}

#[test]
fn trial_seeds_depend_on_the_index_only_and_evaluation_is_pure() {
    let spec = tiny();
    let seeds: Vec<u64> = (0..4).map(|i| spec.trial_seed(i)).collect();
    let mut again = spec.clone();
    again.fit[0].upper = 9.0;
    assert_eq!(
        seeds,
        (0..4).map(|i| again.trial_seed(i)).collect::<Vec<_>>()
    );
    assert!(seeds.windows(2).all(|w| w[0] != w[1]));
    let x = tune::evaluate(&spec, &[2.0]).unwrap();
    assert_eq!(x, tune::evaluate(&spec, &[2.0]).unwrap());
}

#[test]
fn bad_options_get_one_clear_error() {
    let err = |f: &dyn Fn(&mut TuneOptions)| {
        let mut o = TuneOptions::new("modulated", "k,tau_grasp", 12);
        f(&mut o);
        o.spec().unwrap_err().to_string()
    };
    assert!(err(&|o| o.fit = "kk".into()).contains("--fit kk: unknown parameter"));
    assert!(err(&|o| o.fit = "lift_m".into()).contains("--fit lift_m: not a tunable parameter"));
    assert!(err(&|o| o.budget = 0).contains("--budget 0"));
    assert!(err(&|o| o.ranges = vec!["k=5:5".into()]).contains("--range k=5:5: the range is empty"));
    assert!(err(&|o| o.ranges = vec!["k=-3:5".into()]).contains("--range k=-3:5"));
    assert!(err(&|o| o.objective = "success-0.1*speed".into()).contains("unknown term speed"));
    assert!(err(&|o| o.controller = "velocity".into()).contains("--fit k:"));
    let mut o = TuneOptions::new("modulated", "k", 12);
    o.objective = "success-0.01*force-0.05*attempts".into();
    let s = o.spec().unwrap();
    assert_eq!(s.objective.value(0.5, 10.0, 2.0), 0.5 - 0.1 - 0.1);
    assert_eq!(s.objective, tune::Objective::parse("default").unwrap());
}

/// A session whose caller evaluates each generation's candidates in reverse
/// order, stopping after one result and resuming in a new session from the
/// journal, writes the same files as `tune::run`.
#[test]
fn a_session_driven_from_outside_equals_the_run() {
    let spec = tiny();
    let root = tempfile::tempdir().unwrap();
    let (a, s) = (root.path().join("a"), root.path().join("s"));
    let ra = tune::run(&spec, &a, &TuneRunOptions::default(), &|_| {}).unwrap();
    {
        let mut first = tune::Session::open(&spec, Some(&s)).unwrap();
        let (i, c) = first.pending().unwrap().pop().unwrap();
        first.put(i, tune::evaluate(&spec, &c).unwrap()).unwrap();
        // A result put twice is refused.
        let e = first.put(i, tune::evaluate(&spec, &c).unwrap());
        assert!(e.unwrap_err().to_string().contains("not pending"));
    }
    let mut session = tune::Session::open(&spec, Some(&s)).unwrap();
    while !session.finished() {
        for (i, c) in session.pending().unwrap().into_iter().rev() {
            session.put(i, tune::evaluate(&spec, &c).unwrap()).unwrap();
        }
    }
    let rs = session.finish().unwrap();
    assert_eq!((rs.resumed, rs.ran), (1, 3));
    assert_eq!(files(&a), files(&s));
    assert_eq!(ra.best, rs.best);
    assert!(!s.join(tune::JOURNAL).exists());
    // Without a folder: the same best, nothing written.
    let mut mem = tune::Session::open(&spec, None).unwrap();
    while !mem.finished() {
        for (i, c) in mem.pending().unwrap() {
            mem.put(i, tune::evaluate(&spec, &c).unwrap()).unwrap();
        }
    }
    assert_eq!(mem.tuner().rows().len(), 4);
    assert_eq!(mem.finish().unwrap().best, ra.best);
}
