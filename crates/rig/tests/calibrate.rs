//! `rig calibrate` recovers known scene parameters from runs logged on an
//! in-process lockstep virtual rig, and refuses bad input by name.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use rig::calibrate::{calibrate, check_out, outputs, CalibrationSpec, Problem};
use rig::virtual_rig::{spawn_in_memory, VirtualParams};
use rig::{run_trial, write_trial, RigScene, RigTrial, Session};

/// Logs one lockstep trial of the hardware scene with controller gain `k`
/// and an object of `mass_g` into `dir`, cut at `max_time_s` of rig time;
/// the grasp closes in about 5 s (tau_grasp = 1 s) instead of 20 s, so a
/// short run holds a grasp and a lift.
fn log_run(dir: &Path, k: f64, mass_g: f64, seed: u64, max_time_s: f64) {
    let mut t = RigTrial::new(pnp::Variant::Modulated, RigScene::Hardware);
    rig::runner::apply_set(&mut t, &format!("k={k}")).unwrap();
    rig::runner::apply_set(&mut t, "tau_grasp=1").unwrap();
    t.host.lockstep = true;
    t.host.time_scale = 100.0;
    t.host.max_time_s = max_time_s;
    t.host.sns_dt_s = 1.0 / 240.0;
    t.mass_g = mass_g;
    t.seed = seed;
    let (link, handle) = spawn_in_memory(
        VirtualParams {
            scene: RigScene::Hardware,
            mass_g,
            seed,
            time_scale: 100.0,
            lockstep: true,
        },
        None,
    )
    .unwrap();
    let mut s = Session::open_clock(link, 100.0, t.host.lockstep_tick_s()).unwrap();
    let log = run_trial(&mut s, &t, &AtomicBool::new(false)).unwrap();
    write_trial(dir, &t, &log).unwrap();
    handle.stop().unwrap();
}

fn spec(runs: Vec<PathBuf>, fit: &[&str], config: Option<PathBuf>) -> CalibrationSpec {
    CalibrationSpec {
        runs,
        fit: fit.iter().map(|s| s.to_string()).collect(),
        scene: RigScene::Hardware,
        scene_config: config,
        seed: 3,
        budget: 280,
    }
}

#[test]
fn a_calibration_recovers_the_rig_from_a_start_away_from_it() {
    let d = tempfile::tempdir().unwrap();
    // Masses either side of the heaviest the first grip holds (about
    // 250 g), so that holding and slipping bracket the jaw friction.
    let runs: Vec<PathBuf> = [(0.0, 235.0), (29.0, 250.0), (0.0, 262.0), (29.0, 275.0)]
        .iter()
        .enumerate()
        .map(|(i, &(k, m))| {
            let dir = d.path().join(format!("run{i}"));
            log_run(&dir, k, m, 10 + i as u64, 24.0);
            dir
        })
        .collect();
    // The truth is the hardware scene; the fit starts 24-30 % away from it.
    let start = d.path().join("start.toml");
    std::fs::write(
        &start,
        "base = \"hardware\"\n[scene]\njaw_friction = 0.5\nmuscle_tau_s = 0.39\npad_psi_per_n = 0.05\n",
    )
    .unwrap();
    let truth = [
        ("jaw_friction", 0.66),
        ("muscle_tau_s", 0.3),
        ("pad_psi_per_n", 0.04),
    ];
    let names: Vec<&str> = truth.iter().map(|t| t.0).collect();
    let p = Problem::load(&spec(runs, &names, Some(start))).unwrap();
    let cal = calibrate(&p, &mut |xs| Ok(p.objectives(xs)), &mut |g| {
        eprintln!("{} {} {:?}", g.generation, g.best, g.best_x)
    })
    .unwrap();
    for (f, (name, t)) in cal.parameters.iter().zip(truth) {
        assert_eq!(f.name, name);
        assert!(
            (f.value - t).abs() <= 0.1 * t,
            "{name}: fitted {} truth {t}",
            f.value
        );
        assert!(
            f.ci95[0] <= t && t <= f.ci95[1],
            "{name}: truth {t} outside {:?}",
            f.ci95
        );
    }
    assert!(cal.objective_after < cal.objective_before);
    let out = d.path().join("out");
    outputs::write(&p, &cal, &out).unwrap();
    for f in ["scene.toml", "report.json", "fit.png", "fit.svg"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    // The written scene starts a calibration at the fitted values.
    let again = Problem::load(&spec(
        p.spec.runs.clone(),
        &names,
        Some(out.join("scene.toml")),
    ))
    .unwrap();
    let fitted: Vec<f64> = cal.parameters.iter().map(|f| f.value).collect();
    assert_eq!(again.x0, fitted);
    assert!(check_out(&out).is_err());
}

#[test]
fn bad_input_is_refused_by_name() {
    let d = tempfile::tempdir().unwrap();
    let run = d.path().join("run");
    log_run(&run, 0.0, 173.4, 1, 2.0);
    let err = |s: CalibrationSpec| Problem::load(&s).unwrap_err().to_string();
    let e = err(spec(vec![d.path().to_path_buf()], &["jaw_friction"], None));
    assert!(
        e.contains("not a finished `rig run` folder: no ticks.csv, no summary.json, no run.toml"),
        "{e}"
    );
    let e = err(spec(vec![run.clone()], &["gravity"], None));
    assert!(
        e.contains("--fit = gravity: is not a scene parameter that can be fitted"),
        "{e}"
    );
    let e = err(spec(vec![run.clone()], &["box_x_m"], None));
    assert!(
        e.contains("box_x_m: is fixed in a calibration: the object's size is measured"),
        "{e}"
    );
    let e = err(spec(
        vec![run.clone()],
        &["jaw_friction", "jaw_friction"],
        None,
    ));
    assert!(e.contains("named twice"), "{e}");
    let cfg = d.path().join("far.toml");
    std::fs::write(&cfg, "base = \"hardware\"\n[scene]\njaw_friction = 3.0\n").unwrap();
    let e = err(spec(vec![run.clone()], &["jaw_friction"], Some(cfg)));
    assert!(
        e.contains(
            "jaw_friction = 3: the starting value is outside the calibration's range [0.05, 2]"
        ),
        "{e}"
    );
    let mut s = spec(vec![run.clone()], &["jaw_friction"], None);
    s.budget = 4;
    let e = err(s);
    assert!(
        e.contains("--budget = 4: must be at least 45 evaluations"),
        "{e}"
    );
    let aborted = d.path().join("aborted");
    std::fs::create_dir(&aborted).unwrap();
    for f in ["ticks.csv", "run.toml"] {
        std::fs::copy(run.join(f), aborted.join(f)).unwrap();
    }
    let summary = std::fs::read_to_string(run.join("summary.json")).unwrap();
    let summary = summary.replace("\"aborted\": null", "\"aborted\": \"watchdog\"");
    std::fs::write(aborted.join("summary.json"), summary).unwrap();
    let e = err(spec(vec![run, aborted], &["jaw_friction"], None));
    assert!(
        e.contains("aborted: not a finished `rig run` folder: the run was aborted (watchdog)"),
        "{e}"
    );
}
