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
        VirtualParams::of_scene(RigScene::Hardware, 173.4, 1, scale, true),
        Some(&dir.path().join("rig")),
    )
    .unwrap();
    let mut trial = RigTrial::new(Variant::Modulated, RigScene::Hardware);
    trial.host.time_scale = scale;
    // Lockstep: the trial does not depend on the machine's load.
    trial.host.lockstep = true;
    let mut s = Session::open_clock(link, scale, trial.host.lockstep_tick_s()).unwrap();
    trial.seed = 3;
    let log = run_trial(&mut s, &trial, &AtomicBool::new(false)).unwrap();
    write_trial(&dir.path().join("host"), &trial, &log).unwrap();
    let rep = replay(&dir.path().join("host")).unwrap();
    assert!(rep.network_ticks > 100);
    handle.stop().unwrap();
    assert!(log.summary.aborted.is_none(), "{:?}", log.summary.aborted);
    assert_eq!(log.summary.success, Some(true), "{:?}", log.summary);
    // Zeroing took the pads' offsets (drawn within +-0.05 psi of the
    // scene's pad pressure, which the host commands).
    assert_eq!(trial.host.pad_psi, RigScene::Hardware.pad_psi());
    for z in log.summary.zero_psi {
        assert!((z - RigScene::Hardware.pad_psi()).abs() < 0.06, "{z}");
    }
}

#[test]
fn a_host_at_another_time_scale_is_refused() {
    let (link, handle) = spawn_in_memory(
        VirtualParams::of_scene(RigScene::Sim, 500.0, 1, 10.0, false),
        None,
    )
    .unwrap();
    let e = Session::open(link, 5.0).err().expect("refused");
    assert!(e.to_string().contains("time scale 10"), "{e}");
    handle.stop().unwrap();
}

#[test]
fn the_gantry_servo_keeps_feed_and_acceleration_and_arrives_without_overshoot() {
    use rig::virtual_rig::servo_axis_step;
    let (dt, feed, accel) = (1.0 / 240.0, 50.0, 500.0);
    for target in [100.0, -37.5, 0.4] {
        let (mut x, mut v) = (0.0_f64, 0.0_f64);
        let mut steps = 0;
        while x != target {
            let (x1, v1) = servo_axis_step(x, v, target, feed, accel, dt);
            assert!(v1.abs() <= feed + 1e-12, "speed {v1} above the feed");
            // The only larger change of speed is the final stop, a jerk of
            // a G-code planner's size (Marlin: 10-20 mm/s).
            if x1 != target {
                assert!((v1 - v).abs() <= accel * dt + 1e-9, "{v} -> {v1}");
            } else {
                assert!(v.abs() <= 15.0, "stop from {v} mm/s");
            }
            // Never beyond the target.
            assert!(
                (target - x1) * target.signum() >= -1e-12,
                "{x1} past {target}"
            );
            (x, v) = (x1, v1);
            steps += 1;
            assert!(steps < 10_000);
        }
        // A long move takes its distance at the feed plus one ramp's time.
        if target.abs() > 10.0 {
            let t = steps as f64 * dt;
            let ideal = target.abs() / feed + feed / accel;
            assert!((t - ideal).abs() < 0.02, "{t} s against {ideal} s");
        }
    }
}

#[test]
fn a_host_on_another_clock_is_refused() {
    for (rig_lockstep, host_tick) in [(false, Some(0.06)), (true, None)] {
        let (link, handle) = spawn_in_memory(
            VirtualParams::of_scene(RigScene::Sim, 500.0, 1, 10.0, rig_lockstep),
            None,
        )
        .unwrap();
        let e = Session::open_clock(link, 10.0, host_tick)
            .err()
            .expect("refused");
        assert!(e.to_string().contains("the same --clock"), "{e}");
        handle.stop().unwrap();
    }
}
