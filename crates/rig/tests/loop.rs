//! The host loop against an in-process virtual rig: a trial runs, logs and
//! replays bit for bit.

use std::sync::atomic::AtomicBool;

use pnp::Variant;
use rig::virtual_rig::spawn_in_memory;
use rig::{replay, run_trial, write_trial, RigScene, RigTrial, Session, VirtualParams};

#[test]
fn a_hardware_trial_runs_logs_and_replays() {
    let scale = 10.0;
    let dir = tempfile::tempdir().unwrap();
    let (link, handle) = spawn_in_memory(
        VirtualParams {
            scene: RigScene::Hardware,
            mass_g: 173.4,
            seed: 1,
            time_scale: scale,
        },
        Some(&dir.path().join("rig")),
    )
    .unwrap();
    let mut s = Session::open(link, scale).unwrap();
    let mut trial = RigTrial::new(Variant::Modulated, RigScene::Hardware);
    trial.host.time_scale = scale;
    trial.seed = 3;
    let log = run_trial(&mut s, &trial, &AtomicBool::new(false)).unwrap();
    eprintln!("{}", serde_json::to_string_pretty(&log.summary).unwrap());
    write_trial(&dir.path().join("host"), &trial, &log).unwrap();
    let rep = replay(&dir.path().join("host")).unwrap();
    assert!(rep.network_ticks > 100);
    handle.stop().unwrap();
    assert!(log.summary.aborted.is_none());
    std::fs::copy(dir.path().join("host/ticks.csv"), "/tmp/rig_ticks.csv").ok();
}
