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
    write_trial(&dir.path().join("host"), &trial, &log).unwrap();
    let rep = replay(&dir.path().join("host")).unwrap();
    assert!(rep.network_ticks > 100);
    handle.stop().unwrap();
    assert!(log.summary.aborted.is_none());
    assert_eq!(log.summary.success, Some(true), "{:?}", log.summary);
    // Zeroing took the pads' offsets (drawn within +-0.05 psi of 2.5 psi).
    for z in log.summary.zero_psi {
        assert!((z - 2.5).abs() < 0.06, "{z}");
    }
}

#[test]
fn a_host_at_another_time_scale_is_refused() {
    let (link, handle) = spawn_in_memory(
        VirtualParams {
            scene: RigScene::Sim,
            mass_g: 500.0,
            seed: 1,
            time_scale: 10.0,
        },
        None,
    )
    .unwrap();
    let e = Session::open(link, 5.0).err().expect("refused");
    assert!(e.to_string().contains("time scale 10"), "{e}");
    handle.stop().unwrap();
}
