//! Whole-system behaviour of the pick-and-place controllers (fixed seeds):
//! the paper's Fig. 4 story, the baselines, phase order, the velocity
//! baseline's fixed grip cap, and bit-exact replay through `simulate`.

use lab::trial::{run, write_trial, Recording, TrialSpec, TrialSummary};
use pnp::{Variant, PHASES};

fn trial(variant: Variant, mass: f64) -> (TrialSummary, Recording) {
    let spec = TrialSpec::new(variant, mass);
    let (summary, rec) = run(&spec, true).expect("trial runs");
    (summary, rec.expect("recorded"))
}

/// Index of a neuron in the recording's neuron order.
fn neuron(variant: Variant, name: &str) -> usize {
    let spec = pnp::build(variant, &pnp::ControllerParams::default());
    spec.neuron_names()
        .iter()
        .position(|n| *n == name)
        .expect("neuron exists")
}

/// One grasp attempt: from the grasp neuron rising through 1/2 to falling through it.
#[derive(Debug)]
struct Attempt {
    closure_at_start_m: f64,
    min_jaw_force_at_end_n: f64,
}

fn attempts(variant: Variant, rec: &Recording) -> Vec<Attempt> {
    let n2 = neuron(variant, "n2_grasp");
    let mut out = Vec::new();
    let mut open: Option<f64> = None;
    for (t, y) in rec.neurons.iter().enumerate() {
        let row = &rec.trace[t];
        match open {
            None if y[n2] > 0.5 => open = Some(row.closure_cmd_m),
            Some(c) if y[n2] <= 0.5 => {
                let f = [row.force_1_n, row.force_2_n, row.force_3_n];
                out.push(Attempt {
                    closure_at_start_m: c,
                    min_jaw_force_at_end_n: f.iter().cloned().fold(f64::INFINITY, f64::min),
                });
                open = None;
            }
            _ => {}
        }
    }
    out
}

#[test]
fn modulated_first_lift_slips_then_regrasp_holds_and_places_half_kilo() {
    let (s, rec) = trial(Variant::Modulated, 0.5);
    assert!(s.success, "{s:?}");
    assert_eq!(s.attempts, 2, "{s:?}");
    let a = attempts(Variant::Modulated, &rec);
    // The regrasp squeezes harder than the first grasp (the raised threshold).
    assert!(
        a[1].min_jaw_force_at_end_n > 1.2 * a[0].min_jaw_force_at_end_n,
        "{a:?}"
    );
    // The first lift lost the box: it was back on the floor before the regrasp.
    let second = rec
        .trace
        .iter()
        .position(|r| r.time_s > 4.5 && r.phase == 2)
        .expect("a second grasp");
    assert!(rec.trace[second].object_z_m < 0.5 * 0.0345 + 0.003);
    // The modulation activity rose after the failed lift.
    assert!(
        rec.trace[second].mod_a_1 > 0.02,
        "{}",
        rec.trace[second].mod_a_1
    );
}

#[test]
fn velocity_baseline_fails_half_kilo_with_a_fixed_grip() {
    let (s, rec) = trial(Variant::Velocity, 0.5);
    assert!(!s.success, "{s:?}");
    let a = attempts(Variant::Velocity, &rec);
    assert!(a.len() >= 4, "{a:?}");
    // Every attempt starts from the same open closure ...
    for at in &a {
        assert!(at.closure_at_start_m < 5e-4, "{a:?}");
    }
    // ... and stops closing at the same force (no growth without modulation).
    let first = a[0].min_jaw_force_at_end_n;
    for at in &a {
        assert!(
            (at.min_jaw_force_at_end_n - first).abs() < 0.15 * first,
            "{a:?}"
        );
    }
    // The cap is the threshold plus the neurons' reaction time: a few N.
    assert!(first > 1.2 && first < 3.5, "{first}");
}

#[test]
fn all_three_place_a_light_box_and_position_control_squeezes_hardest() {
    let results: Vec<TrialSummary> = Variant::ALL.iter().map(|&v| trial(v, 0.1).0).collect();
    for (v, s) in Variant::ALL.iter().zip(&results) {
        assert!(s.success, "{v}: {s:?}");
        assert_eq!(s.attempts, 1, "{v}: {s:?}");
        assert!(s.final_distance_m < 0.02);
    }
    let (position, modulated) = (&results[0], &results[2]);
    assert!(
        position.max_force_n >= 2.0 * modulated.max_force_n,
        "{} vs {}",
        position.max_force_n,
        modulated.max_force_n
    );
}

/// The phases visited up to the first post-release after success,
/// collapsed into runs, ignoring the network's first 0.1 s while the
/// sensory layers settle.
fn phase_runs(rec: &Recording, success_s: f64) -> Vec<usize> {
    let mut runs: Vec<usize> = Vec::new();
    for r in rec.trace.iter().filter(|r| r.time_s > 0.1) {
        if runs.last() != Some(&r.phase) {
            if r.time_s > success_s && runs.last() == Some(&7) {
                break;
            }
            runs.push(r.phase);
        }
    }
    runs
}

#[test]
fn a_success_visits_the_phases_in_order_with_repeats_for_regrasps() {
    for (v, m) in [(Variant::Position, 0.3), (Variant::Modulated, 0.7)] {
        let (s, rec) = trial(v, m);
        let runs = phase_runs(&rec, s.time_to_success_s.expect("success"));
        // 0 1 2 3 (1 2 3)* 4 5 6 7
        assert_eq!(&runs[..4], &[0, 1, 2, 3], "{v}: {runs:?}");
        assert_eq!(&runs[runs.len() - 4..], &[4, 5, 6, 7], "{v}: {runs:?}");
        let middle = &runs[4..runs.len() - 4];
        assert_eq!(middle.len() % 3, 0, "{v}: {runs:?}");
        for c in middle.chunks(3) {
            assert_eq!(c, &[1, 2, 3], "{v}: {runs:?}");
        }
        if v == Variant::Modulated {
            assert!(!middle.is_empty(), "a 0.7 kg box needs a regrasp: {runs:?}");
        }
        let names: Vec<&str> = runs.iter().map(|&p| PHASES[p]).collect();
        assert_eq!(names.last(), Some(&"n7_post_release"));
    }
}

#[test]
fn modulated_grip_rises_attempt_by_attempt_on_a_heavy_box() {
    let (_, rec) = trial(Variant::Modulated, 1.0);
    let a = attempts(Variant::Modulated, &rec);
    assert!(a.len() >= 4, "{a:?}");
    for w in a.windows(2).take(3) {
        assert!(
            w[1].min_jaw_force_at_end_n > w[0].min_jaw_force_at_end_n,
            "{a:?}"
        );
    }
}

#[test]
fn replaying_inputs_through_the_exported_network_reproduces_neurons_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let spec = TrialSpec::new(Variant::Modulated, 0.5);
    write_trial(&spec, dir.path()).unwrap();
    // The exported network: the same builder, with the scene's dt.
    let mut net_spec = pnp::build(spec.variant, &spec.params);
    net_spec.dt = Some(spec.scene().dt_s);
    let text = net_spec.to_toml_string().unwrap();
    let reread = sns::NetworkSpec::from_toml_str(&text).unwrap();
    let net = sns::compile(&reread, reread.dt.unwrap()).unwrap();
    let inputs = sns::io::read_inputs(&dir.path().join("inputs.csv"), net.input_names()).unwrap();
    let out = dir.path().join("replay.csv");
    lab::simulate::simulate_to_csv(&net, Some(&inputs), inputs.rows(), sns::Var::Y, &out).unwrap();
    let a = std::fs::read(dir.path().join("neurons.csv")).unwrap();
    let b = std::fs::read(&out).unwrap();
    assert!(a == b, "replay differs from the trial's neurons.csv");
    for f in ["trace.csv", "summary.json", "trial.png", "trial.svg"] {
        assert!(dir.path().join(f).exists(), "{f}");
    }
}

#[test]
fn trials_are_bit_identical_across_runs_and_threads() {
    let spec = TrialSpec {
        noise_m: 0.01,
        seed: 9,
        ..TrialSpec::new(Variant::Modulated, 0.6)
    };
    let (a, ra) = run(&spec, true).unwrap();
    let handle = std::thread::spawn({
        let spec = spec.clone();
        move || run(&spec, true).unwrap()
    });
    let (b, rb) = handle.join().unwrap();
    assert_eq!(a, b);
    let bits = |r: &Option<Recording>| -> Vec<u64> {
        r.as_ref()
            .unwrap()
            .neurons
            .iter()
            .flatten()
            .map(|v| v.to_bits())
            .collect()
    };
    assert_eq!(bits(&ra), bits(&rb));
}

/// A diverged scene stops the trial at once and is recorded as diverged,
/// never as a success (the fault is injected: the box's pose turns NaN).
#[test]
fn a_diverged_trial_stops_and_is_recorded_as_diverged() {
    let spec = TrialSpec::new(Variant::Position, 0.1);
    let mut env = grasper::Env::new(spec.scene()).unwrap();
    env.inject_fault_after(240);
    let (s, rec) = lab::trial::run_in(&spec, env, true).expect("trial runs");
    assert!(
        s.outcome == lab::Outcome::Diverged && !s.success && s.time_to_success_s.is_none(),
        "{s:?}"
    );
    // Stopped at the fault: 239 healthy steps recorded, none after.
    assert_eq!(rec.expect("recorded").trace.len(), 239);
    let (healthy, _) = run(&spec, false).unwrap();
    assert!(
        healthy.outcome == lab::Outcome::Placed && healthy.success,
        "{healthy:?}"
    );
}

/// A closed-loop trial with free flight (`grasper::flight`) and one with
/// every step solved by Rapier: the same outcome and attempts, the time to
/// success within a step and the peak force within 0.1 % (measured: the
/// same time, 0.01 and 0.05 %). With the resting box paused while the
/// jaws fly (the default), the same outcome and attempts, the time to
/// success within 0.05 s and the peak force within 1 % (measured: two
/// steps later, 0.3 and 0.2 %; docs/performance.md).
#[test]
fn a_closed_loop_trial_with_free_flight_equals_one_without() {
    for (variant, mass) in [(Variant::Modulated, 0.5), (Variant::Velocity, 0.8)] {
        let spec = TrialSpec::new(variant, mass);
        let run = |flight: bool, pausing: bool| {
            let mut env = grasper::Env::new(spec.scene()).unwrap();
            env.set_free_flight(flight);
            env.set_pausing(pausing);
            lab::trial::run_in(&spec, env, false).expect("trial runs").0
        };
        let solved = run(false, false);
        for (pausing, dt_bound, force_bound) in
            [(false, spec.scene().dt_s, 1e-3), (true, 0.05, 1e-2)]
        {
            let flown = run(true, pausing);
            assert_eq!(
                (flown.outcome, flown.attempts),
                (solved.outcome, solved.attempts),
                "pausing {pausing}: {flown:?} {solved:?}"
            );
            match (flown.time_to_success_s, solved.time_to_success_s) {
                (Some(a), Some(b)) => {
                    assert!(
                        (a - b).abs() <= dt_bound + 1e-9,
                        "pausing {pausing}: {a} {b}"
                    )
                }
                (a, b) => assert_eq!(a, b),
            }
            let f = (flown.max_force_n / solved.max_force_n - 1.0).abs();
            assert!(
                f < force_bound,
                "{variant:?}, pausing {pausing}: peak forces differ by {:.3} %",
                100.0 * f
            );
        }
    }
}

/// Bad trial specs are refused by name before anything runs or is written.
#[test]
fn bad_trial_specs_are_refused_naming_the_field() {
    let ok = TrialSpec::new(Variant::Modulated, 0.3);
    ok.validate().expect("the default spec is valid");
    let mut bad_params = ok.clone();
    assert!(bad_params.params.set("k", -1.0).is_err());
    let cases: Vec<(&str, TrialSpec)> = vec![
        (
            "mass_kg",
            TrialSpec {
                mass_kg: 0.0,
                ..ok.clone()
            },
        ),
        (
            "mass_kg",
            TrialSpec {
                mass_kg: f64::NAN,
                ..ok.clone()
            },
        ),
        (
            "noise_m",
            TrialSpec {
                noise_m: -1.0,
                ..ok.clone()
            },
        ),
        (
            "max_time_s",
            TrialSpec {
                max_time_s: f64::INFINITY,
                ..ok.clone()
            },
        ),
        (
            "max_time_s",
            TrialSpec {
                max_time_s: 0.0,
                ..ok.clone()
            },
        ),
        (
            "after_success_s",
            TrialSpec {
                after_success_s: -1.0,
                ..ok.clone()
            },
        ),
    ];
    let tmp = tempfile::tempdir().unwrap();
    for (field, spec) in cases {
        let err = spec.validate().expect_err(field).to_string();
        assert!(err.contains(field), "{field}: {err}");
        let dir = tmp.path().join(field);
        assert!(write_trial(&spec, &dir).is_err());
        assert!(!dir.exists(), "{field}: nothing may be written");
    }
    // A refused parameter does not stay in place.
    assert_eq!(bad_params, ok);
}

#[test]
fn fig4_says_the_outcome_and_draws_the_three_modulation_lines_apart() {
    use lab::trial::{outcome_phrase, trial_figure};
    use report::plot::SeriesStyle;
    let spec = TrialSpec::new(Variant::Modulated, 0.5);
    let (s, rec) = trial(Variant::Modulated, 0.5);
    let fig = trial_figure(&spec, &s, &rec.trace);
    let title = fig.title.clone().unwrap();
    let t = s.time_to_success_s.unwrap();
    assert!(
        title.contains(&format!(
            "success: placed at {t:.1} s, {} grasp attempts",
            s.attempts
        )),
        "{title}"
    );
    let d = &fig.panels[3];
    assert_eq!(d.series.len(), 3, "one modulation line per force neuron");
    let styles: Vec<SeriesStyle> = d.series.iter().map(|x| x.style).collect();
    assert_eq!(
        styles,
        [SeriesStyle::Line, SeriesStyle::Dashed, SeriesStyle::Dotted]
    );
    for (i, series) in d.series.iter().enumerate() {
        assert!(series.label.contains(&format!("force neuron {}", i + 1)));
        let a = |r: &lab::trial::TraceRow| [r.mod_a_1, r.mod_a_2, r.mod_a_3][i];
        assert!(series
            .points
            .iter()
            .zip(&rec.trace)
            .all(|(p, r)| p.1 == a(r)));
    }
    // The wrapped title is drawn in full.
    assert_eq!(fig.title_lines().join(" "), title);

    // A failure says so, with its reason and the count in its number.
    let vspec = TrialSpec::new(Variant::Velocity, 0.5);
    let (v, vrec) = trial(Variant::Velocity, 0.5);
    let vfig = trial_figure(&vspec, &v, &vrec.trace);
    let vt = vfig.title.unwrap();
    assert!(vt.contains("failure: "), "{vt}");
    assert!(vt.contains(v.outcome.name()), "{vt}");
    assert!(
        vt.ends_with(&format!("{} grasp attempts", v.attempts)),
        "{vt}"
    );
    let one = TrialSummary {
        attempts: 1,
        outcome: lab::Outcome::Dropped,
        success: false,
        ..v.clone()
    };
    assert_eq!(
        outcome_phrase(&vspec, &one),
        "failure: dropped (the box fell from the grip), 1 grasp attempt"
    );
}
