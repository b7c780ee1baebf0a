//! The legacy link from the command line: `rig emulate --legacy` serves
//! the two devices, `rig run --rig legacy:...` drives them; a host killed
//! with SIGKILL leaves at most the travel limit (9 mm) of motion queued;
//! bad addresses, and a port whose device answers something else than
//! the authors' firmware, are one clear error naming it, exit 2.

mod common;

use std::io::{Read, Write};
use std::process::Stdio;
use std::time::Duration;

use common::{bin, emulate, interrupt};
use rig::legacy::emulate::{Emulator, EmulatorParams};
use rig::legacy::pty::Pty;
use rig::{RigScene, VirtualParams};

#[test]
fn a_host_killed_with_sigkill_leaves_at_most_the_travel_limit_queued() {
    let (mut emu, rig) = emulate();
    let dir = tempfile::tempdir().unwrap();
    let mut host = bin()
        .args([
            "rig",
            "run",
            "--rig",
            &rig,
            "--set",
            "max_time_s=30",
            "--out",
        ])
        .arg(dir.path())
        .stderr(Stdio::null())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    // Past zeroing, the gantry on its way to the object.
    std::thread::sleep(Duration::from_millis(2500));
    host.kill().unwrap();
    host.wait().unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    interrupt(&mut emu);
    let mut err = String::new();
    emu.stderr.take().unwrap().read_to_string(&mut err).unwrap();
    let line = err
        .lines()
        .find(|l| l.contains("host_silent"))
        .unwrap_or_else(|| panic!("no host_silent report: {err}"));
    let num = |key: &str| -> f64 {
        let rest = &line[line.find(key).unwrap() + key.len()..];
        rest.split(|c: char| c != '.' && !c.is_ascii_digit())
            .next()
            .unwrap()
            .parse()
            .unwrap()
    };
    let (queued, moved) = (num("queued_mm="), num("moved_after_last_line_mm="));
    assert!(moved > 0.0, "the gantry was moving: {line}");
    assert!(queued <= 9.0 + 1e-6 && moved <= 9.0 + 0.05, "{line}");
}

/// `rig run` and `rig experiment` with `rig` each fail with one line
/// that holds every one of `says`, exit 2 (ten times faster than real
/// time: the start-up checks wait 5 s of rig time).
fn refused(rig: &str, says: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    for cmd in ["run", "experiment"] {
        let out = bin()
            .args(["rig", cmd, "--rig", rig, "--time-scale", "10", "--out"])
            .arg(dir.path().join(cmd))
            .stdin(Stdio::null())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{cmd} {rig}: {err}");
        assert!(says.iter().all(|s| err.contains(s)), "{cmd} {rig}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
    }
}

#[test]
fn bad_legacy_addresses_are_one_clear_error_exit_2() {
    refused(
        "legacy:grasper=serial:/dev/ttyACM0",
        &["the gantry= part is missing"],
    );
    refused(
        "legacy:gantry=serial:/dev/ttyUSB0",
        &["the grasper= part is missing"],
    );
    refused(
        "legacy:gantry=serial:/dev/no-such-gantry,grasper=serial:/dev/no-such-board",
        &["/dev/no-such-gantry"],
    );
}

/// A pseudo-terminal whose far end answers every read with a 3D printer's chatter.
fn printer() -> Pty {
    let p = Pty::open().unwrap();
    let mut m = p.master.try_clone().unwrap();
    std::thread::spawn(move || {
        let mut b = [0u8; 256];
        while let Ok(n) = m.read(&mut b) {
            if n > 0 && m.write_all(b"echo:busy: processing\nok\n").is_err() {
                return;
            }
        }
    });
    p
}

#[test]
fn a_gantry_port_with_another_device_is_refused_by_name() {
    let (g, b) = (printer(), printer());
    let rig = format!("legacy:gantry=serial:{},grasper=serial:{}", g.path, b.path);
    refused(&rig, &[&g.path, "not a Marlin gantry"]);
}

#[test]
fn a_grasper_port_with_another_device_is_refused_by_name() {
    let emu = Emulator::start(EmulatorParams::new(VirtualParams::of_scene(
        RigScene::Hardware,
        173.4,
        1,
        10.0,
        false,
    )))
    .unwrap();
    let b = printer();
    let rig = format!(
        "legacy:gantry=serial:{},grasper=serial:{}",
        emu.gantry_path, b.path
    );
    refused(&rig, &[&b.path, "is this the grasper board?"]);
    drop(emu);
}
