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
    emulator_at(failures, 1.0)
}

/// Emulators running `time_scale` times faster than real time.
fn emulator_at(failures: &[&str], time_scale: f64) -> Emulator {
    let mut p = EmulatorParams::new(VirtualParams::of_scene(
        RigScene::Hardware,
        173.4,
        1,
        time_scale,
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

/// Runs a trial against emulators failing as `failure` asks; returns the
/// abort reason and the emulators' events.
fn failing_trial(failure: &str) -> (String, Vec<EmuEvent>) {
    let emu = emulator(&[failure]);
    let dir = tempfile::tempdir().unwrap();
    let address = Address::parse(&emu.address()).unwrap();
    let (s, _) = run_at(
        &address,
        None,
        None,
        &trial(6.0),
        &AtomicBool::new(false),
        dir.path(),
    )
    .unwrap();
    // The link is closed: the emulators have seen everything it sent.
    let events = emu.stop();
    (s.aborted.expect("the trial aborts"), events)
}

/// The first event `event` of `device` at or after `t0`.
fn after(events: &[EmuEvent], device: &str, event: &str, t0: f64) -> f64 {
    events
        .iter()
        .find(|e| e.device == device && e.event == event && e.time_s >= t0)
        .unwrap_or_else(|| panic!("no {device} {event} after {t0}: {events:?}"))
        .time_s
}

#[test]
fn a_gantry_that_stops_answering_ends_the_trial_safely_within_its_timeout() {
    let (why, ev) = failing_trial("gantry-silent@1.5");
    assert!(why.contains("gantry") && why.contains("silent"), "{why}");
    let t0 = has(&ev, "gantry", "silent").expect("went silent");
    // The gantry's timeout (0.25 s) and a poll period.
    let vent = after(&ev, "board", "vent", t0);
    assert!(
        vent - t0 <= 0.35,
        "vented {:.3} s after the silence",
        vent - t0
    );
}

#[test]
fn a_board_that_stops_answering_ends_the_trial_safely_within_its_timeout() {
    let (why, ev) = failing_trial("board-silent@1.5");
    assert!(
        why.contains("grasper board") && why.contains("silent"),
        "{why}"
    );
    let t0 = has(&ev, "board", "silent").expect("went silent");
    // The board's timeout (0.05 s) and a gantry round (20 ms).
    let stop = after(&ev, "gantry", "quick_stop", t0);
    assert!(
        stop - t0 <= 0.15,
        "quick stop {:.3} s after the silence",
        stop - t0
    );
}

#[test]
fn garbled_replies_of_either_device_end_the_trial_safely() {
    for (fail, device) in [
        ("gantry-garble@1.5", "board"),
        ("board-garble@1.5", "gantry"),
    ] {
        let (why, ev) = failing_trial(fail);
        assert!(why.contains("malformed"), "{fail}: {why}");
        let (event, garbled) = if device == "board" {
            ("vent", "gantry")
        } else {
            ("quick_stop", "board")
        };
        let t0 = has(&ev, garbled, "garble").expect("garbled");
        // At once: the next poll of the garbling device, then the other's
        // next frame (board) or gantry round (20 ms).
        let safe = after(&ev, device, event, t0);
        assert!(safe - t0 <= 0.1, "{fail}: {event} {:.3} s after", safe - t0);
    }
}

#[test]
fn bad_ports_and_foreign_devices_are_refused_by_name() {
    let e = Address::parse("legacy:grasper=serial:/dev/null")
        .unwrap_err()
        .to_string();
    assert!(e.contains("gantry= part is missing"), "{e}");
    let gone =
        Address::parse("legacy:gantry=serial:/dev/no-such-tty,grasper=serial:/dev/no-such-tty2")
            .unwrap()
            .open_scaled(1.0)
            .err()
            .expect("refused")
            .to_string();
    assert!(gone.contains("/dev/no-such-tty"), "{gone}");
    // A device that answers every line with something else.
    let other = rig::legacy::pty::Pty::open().unwrap();
    let mut m = other.master.try_clone().unwrap();
    std::thread::spawn(move || {
        use std::io::{Read, Write};
        let mut b = [0u8; 256];
        while let Ok(n) = m.read(&mut b) {
            if n > 0 && m.write_all(b"hello from a printer\nok\n").is_err() {
                return;
            }
        }
    });
    let emu = emulator(&[]);
    let a = format!(
        "legacy:gantry=serial:{},grasper=serial:{}",
        other.path, emu.grasper_path
    );
    let e = Address::parse(&a)
        .unwrap()
        .open_scaled(1.0)
        .err()
        .expect("refused")
        .to_string();
    assert!(
        e.contains(&other.path) && e.contains("not a Marlin gantry"),
        "{e}"
    );
    drop(emu);
}

/// A column of `ticks.csv` as numbers.
fn column(ticks_csv: &str, name: &str) -> Vec<f64> {
    let mut lines = ticks_csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let i = header.iter().position(|h| *h == name).unwrap();
    lines
        .map(|l| l.split(',').nth(i).unwrap().parse().unwrap())
        .collect()
}

#[test]
fn a_k29_trial_over_the_emulators_grasps_lifts_and_places_the_box() {
    // Ten times faster than real time: the whole trial in a few seconds.
    let scale = 10.0;
    let emu = emulator_at(&[], scale);
    let dir = tempfile::tempdir().unwrap();
    // The timeouts are rig time: wide enough for a loaded machine's
    // wall clock at ten times real time.
    let address = format!("{},polls=5,board_timeout=2,gantry_timeout=5", emu.address());
    let address = Address::parse(&address).unwrap();
    let mut t = trial(60.0);
    t.host.time_scale = scale;
    let (s, _) = run_at(
        &address,
        None,
        None,
        &t,
        &AtomicBool::new(false),
        dir.path(),
    )
    .unwrap();
    emu.stop();
    let ticks = std::fs::read_to_string(dir.path().join("ticks.csv")).unwrap();
    let force: f64 = ["force_1", "force_2", "force_3"]
        .iter()
        .map(|f| column(&ticks, f).into_iter().fold(0.0, f64::max))
        .sum();
    let z = column(&ticks, "object_z_mm");
    let lifted = z.iter().fold(f64::MIN, |a, &b| a.max(b)) - z[0];
    let gantry_z = column(&ticks, "gantry_z_mm");
    let lowest = gantry_z.iter().fold(f64::MAX, |a, &b| a.min(b));
    assert!(s.aborted.is_none(), "{:?}", s.aborted);
    assert!(
        force > 0.0,
        "no contact with the box (lowest gantry z {lowest:.1} mm)"
    );
    assert!(lifted > 20.0, "the box rose {lifted:.1} mm");
    assert_eq!(
        s.success,
        Some(true),
        "{}",
        serde_json::to_string(&s).unwrap()
    );
}
