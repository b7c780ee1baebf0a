//! The researcher's workflow: self-describing trial folders, the parameter
//! table, refusal of parameters that do not act, one configuration format
//! for `trial` and `experiment`, outcomes, raw forces and sweep de-duplication.

use std::path::Path;

use lab::experiment::configure_trial as configure;
use lab::experiment::{self, plan, trial_spec, ExperimentConfig, RunOptions};
use lab::trial::{run, write_trial, TrialSpec, TRIAL_FILES};
use lab::Outcome;
use pnp::Variant;

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn a_trial_folder_says_what_produced_it() {
    let dir = tempfile::tempdir().unwrap();
    let mut spec = configure(
        Variant::Modulated,
        None,
        &["k=8".into()],
        &["pressure_psi=3".into()],
    )
    .unwrap();
    spec.mass_kg = 0.4;
    spec.seed = 7;
    spec.max_time_s = 3.0;
    let (_, files) = write_trial(&spec, dir.path()).unwrap();
    assert_eq!(files.len(), TRIAL_FILES.len());
    for f in &files {
        assert!(f.exists(), "{}", f.display());
    }
    let m = json(&dir.path().join("manifest.json"));
    assert_eq!(m["controller"], "modulated");
    assert_eq!(m["params"]["k"], 8.0);
    assert_eq!(m["params"]["tau_grasp"], 3.3);
    assert_eq!(m["scene"]["pressure_psi"], 3.0);
    assert_eq!(m["scene"]["object_mass_kg"], 0.4);
    assert_eq!(
        (m["mass_kg"].as_f64(), m["seed"].as_u64()),
        (Some(0.4), Some(7))
    );
    assert_eq!(m["noise_m"], 0.0);
    assert_eq!(m["version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(
        m["differs_from_defaults"],
        serde_json::json!(["k=8", "pressure_psi=3"])
    );
    assert_eq!(m["files"].as_array().unwrap().len(), TRIAL_FILES.len());
    assert!(
        spec.title().contains("k=8, pressure_psi=3"),
        "{}",
        spec.title()
    );
    // A velocity trial lists the modulation and learning parameters as not acting.
    let v = lab::trial::TrialManifest::of(&TrialSpec::new(Variant::Velocity, 0.5));
    assert_eq!(
        v.not_acting,
        [
            "k",
            "tau_m",
            "delay",
            "beta",
            "k_start",
            "k_max",
            "eta_k",
            "eta_tau",
            "pad_soft_psi",
            "pad_stiff_psi",
            "tau_stiffen"
        ]
    );
    assert!(v.differs_from_defaults.is_empty());
}

#[test]
fn a_parameter_that_does_not_act_on_the_controller_is_refused() {
    let e = configure(Variant::Velocity, None, &["k=8".into()], &[]).unwrap_err();
    let msg = e.to_string();
    assert!(
        msg.contains("k") && msg.contains("acts on modulated"),
        "{msg}"
    );
    let e = configure(Variant::Position, None, &["tau_grasp=2".into()], &[]).unwrap_err();
    assert!(e.to_string().contains("velocity, modulated"), "{e}");
    let cfg = ExperimentConfig {
        controllers: vec![Variant::Position],
        sweeps: vec![experiment::Sweep {
            name: "k".into(),
            values: vec![0.0, 4.0],
        }],
        ..ExperimentConfig::default()
    };
    assert!(cfg.validate().is_err());
    // Acting on some of the controllers: reported, not refused.
    let cfg = ExperimentConfig {
        sweeps: cfg.sweeps,
        ..ExperimentConfig::default()
    };
    cfg.validate().unwrap();
    assert_eq!(cfg.notes().len(), 1);
    assert_eq!(
        experiment::label(&cfg, Variant::Velocity, &[4.0]),
        "velocity (k not used)"
    );
    assert_eq!(
        experiment::label(&cfg, Variant::Modulated, &[4.0]),
        "modulated k=4"
    );
}

#[test]
fn trial_and_experiment_read_the_same_config_file_alike() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("exp.toml");
    std::fs::write(
        &path,
        "controllers = [\"modulated\"]\nnoise = 0.001\n[params]\nk = 6\ntau_grasp = 2.5\n\
         [scene]\npressure_psi = 3\nobject_friction = 0.6\ntarget_x_m = 0.12\n",
    )
    .unwrap();
    let t = configure(Variant::Modulated, Some(&path), &[], &[]).unwrap();
    let cfg = ExperimentConfig::from_toml_file(&path).unwrap();
    cfg.validate().unwrap();
    let planned = &plan(&cfg)[0];
    let e = trial_spec(&cfg, &cfg.sweep_points(), planned).unwrap();
    assert_eq!(t.params, e.params);
    assert_eq!(t.scene, e.scene);
    assert_eq!(t.noise_m, e.noise_m);
    assert_eq!((t.params.k, t.scene.target_m[0]), (6.0, 0.12));
    // The same bad value gets the same message from the file and from a flag.
    std::fs::write(&path, "[scene]\npressure_psi = -1\n").unwrap();
    let from_file = configure(Variant::Modulated, Some(&path), &[], &[])
        .unwrap_err()
        .to_string();
    let from_flag = configure(Variant::Modulated, None, &[], &["pressure_psi=-1".into()])
        .unwrap_err()
        .to_string();
    assert!(from_flag.contains("pressure_psi = -1"), "{from_flag}");
    assert!(from_file.contains(&from_flag), "{from_file} vs {from_flag}");
    // A sweep in the file is an experiment's; a trial refuses it.
    std::fs::write(&path, "[params]\nk = [0, 4, 8]\n").unwrap();
    let e = configure(Variant::Modulated, Some(&path), &[], &[]).unwrap_err();
    assert!(e.to_string().contains("sweeps are for"), "{e}");
    let cfg = ExperimentConfig::from_toml_file(&path).unwrap();
    assert_eq!(cfg.sweeps[0].values, [0.0, 4.0, 8.0]);
}

#[test]
fn outcomes_of_a_placed_a_dropped_and_a_timed_out_trial() {
    let outcome = |v, m: f64, t: f64| {
        let spec = TrialSpec {
            max_time_s: t,
            after_success_s: 0.0,
            ..TrialSpec::new(v, m)
        };
        run(&spec, false).unwrap().0
    };
    let placed = outcome(Variant::Modulated, 0.5, 15.0);
    assert_eq!((placed.outcome, placed.success), (Outcome::Placed, true));
    // Lifted at the sixth attempt, slips out in the carry at about 10.6 s.
    let dropped = outcome(Variant::Modulated, 0.85, 15.0);
    assert_eq!(dropped.outcome, Outcome::Dropped, "{dropped:?}");
    // The velocity baseline slips at every lift-off of a 0.5 kg box.
    let timeout = outcome(Variant::Velocity, 0.5, 15.0);
    assert_eq!(timeout.outcome, Outcome::Timeout, "{timeout:?}");
    assert!(timeout.attempts >= 3, "{timeout:?}");
    // Attempts: the start-up flicker of the phase neurons is not one.
    assert_eq!(placed.attempts, 2);
    assert_eq!(placed.per_attempt.len(), 2);
    assert!(placed.per_attempt[1].max_force_n > placed.per_attempt[0].max_force_n);
    assert!(placed.per_attempt[0].start_s > 1.0);
    // Cut at 2 s, before any grasp: still trying.
    assert_eq!(
        outcome(Variant::Position, 0.5, 2.0).outcome,
        Outcome::Timeout
    );
}

#[test]
fn sweeps_run_each_distinct_trial_once_and_summaries_carry_raw_forces() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = ExperimentConfig {
        controllers: vec![Variant::Velocity, Variant::Modulated],
        reps: 1,
        objects: 1,
        sweeps: vec![experiment::Sweep {
            name: "k".into(),
            values: vec![0.0, 4.0],
        }],
        ..ExperimentConfig::default()
    };
    let r = experiment::run(&cfg, dir.path(), &RunOptions::default(), &|_| {}).unwrap();
    // Velocity ignores k: 11 velocity trials, 22 modulated; 44 rows.
    assert_eq!((r.ran, r.trials), (33, 44));
    let mut rd = csv::Reader::from_path(dir.path().join("trials.csv")).unwrap();
    let h = rd.headers().unwrap().clone();
    let col = |n: &str| h.iter().position(|x| x == n).unwrap();
    let rows: Vec<csv::StringRecord> = rd.records().map(Result::unwrap).collect();
    assert_eq!(rows.len(), 44);
    let vel: Vec<&csv::StringRecord> = rows.iter().filter(|r| &r[0] == "velocity").collect();
    for (a, b) in vel[..11].iter().zip(&vel[11..]) {
        for c in ["mass_kg", "max_force_n", "outcome", "attempt_max_force_n"] {
            assert_eq!(a[col(c)], b[col(c)], "{c}");
        }
    }
    // summary.csv's raw force is the mean of trials.csv's max_force_n (one rep).
    let mut sd = csv::Reader::from_path(dir.path().join("summary.csv")).unwrap();
    let sh = sd.headers().unwrap().clone();
    let scol = |n: &str| sh.iter().position(|x| x == n).unwrap();
    let srows: Vec<csv::StringRecord> = sd.records().map(Result::unwrap).collect();
    assert_eq!(srows.len(), 44);
    for (s, t) in srows.iter().zip(&rows) {
        assert_eq!(s[scol("force_n_mean")], t[col("max_force_n")]);
        assert_eq!(&s[scol(t[col("outcome")].as_ref())], "1");
    }
    let m = json(&dir.path().join("manifest.json"));
    let max = rows
        .iter()
        .map(|r| r[col("max_force_n")].parse::<f64>().unwrap())
        .fold(0.0, f64::max);
    assert_eq!(m["force_normaliser_n"].as_f64(), Some(max));
    for f in ["fig5.png", "fig6.png", "sweep.png"] {
        assert!(dir.path().join(f).exists(), "{f}");
    }
    // Resuming the finished run runs nothing and accepts the manifest.
    let again = experiment::run(&cfg, dir.path(), &RunOptions::default(), &|_| {}).unwrap();
    assert_eq!(again.ran, 0);
}

#[test]
fn the_parameters_doc_is_the_generated_table() {
    let doc = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/parameters.md"),
    )
    .unwrap();
    let start = doc
        .find(lab::params::README_BEGIN)
        .expect("docs/parameters.md has the PARAMETERS markers");
    let end = doc[start..]
        .find(lab::params::README_END)
        .map(|e| start + e + lab::params::README_END.len() + 1)
        .expect("end marker in docs/parameters.md");
    assert_eq!(
        &doc[start..end],
        lab::params::readme_section(),
        "regenerate docs/parameters.md: README_BEGIN, `snsgrasp params`, README_END"
    );
}
