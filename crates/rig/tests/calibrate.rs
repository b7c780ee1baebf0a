//! `rig calibrate` recovers known scene parameters from runs logged on an
//! in-process lockstep virtual rig, and refuses bad input by name.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use rig::calibrate::{calibrate, check_out, outputs, CalibrationSpec, Problem};
use rig::virtual_rig::{spawn_in_memory, VirtualParams};
use rig::{run_trial, write_trial, RigScene, RigTrial, Session};

/// The rig's scene that the calibration does not know: the hardware scene
/// with the pad skin's friction, the closure muscle's lag and the pad
/// sensors' gain 25-33 % away from the hardware defaults (0.66, 0.3 s,
/// 0.04 psi/N).
const TRUTH: [(&str, f64); 3] = [
    ("jaw_friction", 0.85),
    ("muscle_tau_s", 0.4),
    ("pad_psi_per_n", 0.03),
];

/// Logs one lockstep trial on a virtual rig serving the hardware scene
/// with `set` changed, with controller gain `k` and an object of `mass_g`,
/// into `dir`, cut at `max_time_s` of rig time; the grasp closes in about
/// 5 s (tau_grasp = 1 s) instead of 20 s, so a short run holds a grasp and
/// a lift.
fn log_run(dir: &Path, set: &[(&str, f64)], k: f64, mass_g: f64, seed: u64, max_time_s: f64) {
    let mut t = RigTrial::new(pnp::Variant::Modulated, RigScene::Hardware);
    rig::runner::apply_set(&mut t, &format!("k={k}")).unwrap();
    rig::runner::apply_set(&mut t, "tau_grasp=1").unwrap();
    t.host.lockstep = true;
    t.host.time_scale = 100.0;
    t.host.max_time_s = max_time_s;
    t.host.sns_dt_s = 1.0 / 240.0;
    t.mass_g = mass_g;
    t.seed = seed;
    let set: BTreeMap<String, f64> = set.iter().map(|&(n, v)| (n.to_string(), v)).collect();
    let mut params = VirtualParams::of_scene(RigScene::Hardware, mass_g, seed, 100.0, true);
    params.scene_params = RigScene::Hardware.with_set(&set, mass_g).unwrap();
    let (link, handle) = spawn_in_memory(params, None).unwrap();
    let mut s = Session::open_clock(link, 100.0, t.host.lockstep_tick_s()).unwrap();
    let log = run_trial(&mut s, &t, &AtomicBool::new(false)).unwrap();
    let lifted = log
        .rows
        .iter()
        .map(|r| r.object_z_mm)
        .fold(f64::NEG_INFINITY, f64::max);
    let up_at = log
        .rows
        .iter()
        .find(|r| r.object_z_mm > 30.0)
        .map_or(f64::NAN, |r| r.rig_time_s);
    eprintln!(
        "k = {k}, {mass_g} g: {} attempts, object up to z = {lifted:.1} mm, above 30 mm at {up_at:.1} s",
        log.summary.attempts
    );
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
        budget: 150,
    }
}

/// Runs at the masses and gains of `RIG_CALIBRATE_MASSES` (`k:g,k:g,...`)
/// or the test's own.
fn plan() -> Vec<(f64, f64)> {
    match std::env::var("RIG_CALIBRATE_MASSES") {
        Ok(v) => v
            .split(',')
            .map(|kg| {
                let (k, g) = kg.split_once(':').unwrap();
                (k.parse().unwrap(), g.parse().unwrap())
            })
            .collect(),
        Err(_) => vec![(0.0, 300.0), (29.0, 310.0), (0.0, 318.0)],
    }
}

#[test]
fn a_calibration_recovers_a_rig_whose_scene_differs_from_the_start() {
    let d = tempfile::tempdir().unwrap();
    let t0 = std::time::Instant::now();
    // Masses either side of the heaviest the first grip holds, so that
    // holding and slipping bracket the jaw friction.
    let runs: Vec<PathBuf> = plan()
        .iter()
        .enumerate()
        .map(|(i, &(k, m))| {
            let dir = d.path().join(format!("run{i}"));
            log_run(&dir, &TRUTH, k, m, 10 + i as u64, 24.0);
            dir
        })
        .collect();
    eprintln!("logged in {:.1} s", t0.elapsed().as_secs_f64());
    // The start is the unmodified hardware scene.
    let truth = TRUTH;
    let names: Vec<&str> = truth.iter().map(|t| t.0).collect();
    let p = Problem::load(&spec(runs, &names, None)).unwrap();
    assert_eq!(p.x0, vec![0.66, 0.3, 0.04]);
    let truth_objective = p.objective(&truth.map(|t| t.1));
    eprintln!("objective at the truth {truth_objective}");
    let cal = calibrate(&p, &mut |xs| Ok(p.objectives(xs)), &mut |g| {
        eprintln!("{} {} {:?}", g.generation, g.best, g.best_x)
    })
    .unwrap();
    eprintln!(
        "objective: start {} fitted {} truth {truth_objective}; {:.1} s",
        cal.objective_before,
        cal.objective_after,
        t0.elapsed().as_secs_f64()
    );
    for (f, (name, t)) in cal.parameters.iter().zip(truth) {
        eprintln!(
            "{name}: truth {t} start {} fitted {} ci95 {:?}",
            f.start, f.value, f.ci95
        );
    }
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
    // The fit reaches the noise floor: about the truth's own mismatch.
    assert!(cal.objective_after <= 1.5 * truth_objective);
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
    log_run(&run, &[], 0.0, 173.4, 1, 2.0);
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
        e.contains("--budget = 4: must be at least 21 evaluations"),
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
