//! The legacy link (the authors' Marlin gantry and Teensy board) against
//! their emulators over pseudo-terminal pairs: a trial completes at
//! 16.7 Hz; each failure ends the trial with the safe actions, in time;
//! bad addresses and foreign devices are refused by name.

use std::sync::atomic::AtomicBool;

use pnp::Variant;
use rig::legacy::emulate::{EmuEvent, Emulator, EmulatorParams, Failure};
use rig::runner::run_at;
use rig::{Address, RigScene, RigTrial, VirtualParams};

fn emulator(failures: &[&str]) -> Emulator {
    let mut p = EmulatorParams::new(VirtualParams::of_scene(
        RigScene::Hardware,
        173.4,
        1,
        1.0,
        false,
    ));
    p.failures = failures
        .iter()
        .map(|f| Failure::parse(f).unwrap())
        .collect();
    Emulator::start(p).unwrap()
}

fn trial(max_time_s: f64) -> RigTrial {
    let mut t = RigTrial::new(Variant::Modulated, RigScene::Hardware);
    t.host.max_time_s = max_time_s;
    t.seed = 1;
    t
}

fn has(events: &[EmuEvent], device: &str, event: &str) -> Option<f64> {
    events
        .iter()
        .find(|e| e.device == device && e.event == event)
        .map(|e| e.time_s)
}

#[test]
fn a_trial_runs_over_the_emulators_at_16_7_hz() {
    let emu = emulator(&[]);
    let dir = tempfile::tempdir().unwrap();
    let address = Address::parse(&emu.address()).unwrap();
    let t = trial(4.0);
    let (s, _) = run_at(
        &address,
        None,
        None,
        &t,
        &AtomicBool::new(false),
        dir.path(),
    )
    .unwrap();
    let events = emu.stop();
    eprintln!("{}", serde_json::to_string_pretty(&s).unwrap());
    assert!(s.aborted.is_none(), "{:?}", s.aborted);
    assert!((s.rate_hz - 16.667).abs() < 0.2, "{}", s.rate_hz);
    // The end of the trial vents the board and quick-stops the gantry.
    assert!(has(&events, "board", "vent").is_some(), "{events:?}");
    assert!(has(&events, "gantry", "quick_stop").is_some(), "{events:?}");
}
