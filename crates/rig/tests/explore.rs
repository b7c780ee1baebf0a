use std::sync::atomic::AtomicBool;
use pnp::Variant;
use rig::virtual_rig::spawn_in_memory;
use rig::{run_trial, write_trial, RigScene, RigTrial, Session, VirtualParams};

#[test]
#[ignore]
fn explore() {
    let var = |n: &str, d: f64| std::env::var(n).ok().and_then(|v| v.parse().ok()).unwrap_or(d);
    let scale = var("SCALE", 20.0);
    let (link, handle) = spawn_in_memory(
        VirtualParams { scene: RigScene::Hardware, mass_g: var("MASS", 173.4), seed: 1, time_scale: scale },
        None,
    ).unwrap();
    let mut s = Session::open(link, scale).unwrap();
    for seed in 0..var("N", 1.0) as u64 {
        let mut trial = RigTrial::new(Variant::Modulated, RigScene::Hardware);
        trial.host.time_scale = scale;
        trial.host.sns_dt_s = var("SNSDT", 0.0);
        trial.host.max_time_s = var("MAXT", 60.0);
        trial.params.k = var("K", 29.0);
        trial.seed = seed;
        let log = run_trial(&mut s, &trial, &AtomicBool::new(false)).unwrap();
        let sm = &log.summary;
        eprintln!("k={} seed={seed} success={:?} attempts={} t={:?} misses={} per_attempt={:?}", trial.params.k, sm.success, sm.attempts, sm.time_to_success_s, sm.deadline_misses,
            sm.per_attempt.iter().map(|a| (a.start_s, (a.max_pressure_psi*1e4).round()/1e4, (a.max_closure_mm*10.0).round()/10.0)).collect::<Vec<_>>());
        write_trial(std::path::Path::new("/tmp/rig_explore"), &trial, &log).unwrap();
    }
    handle.stop().unwrap();
}
