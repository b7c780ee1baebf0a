//! The legacy link's start-up checks from the command line: a port whose
//! device answers something else than the authors' firmware is one clear
//! error naming the port, exit 2, for `rig run` and `rig experiment`
//! (ten times faster than real time: the checks wait 5 s of rig time).

use std::io::{Read, Write};
use std::process::{Command, Stdio};

use rig::legacy::emulate::{Emulator, EmulatorParams};
use rig::legacy::pty::Pty;
use rig::{RigScene, VirtualParams};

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

fn refused(rig: &str, port: &str, says: &str) {
    let dir = tempfile::tempdir().unwrap();
    for cmd in ["run", "experiment"] {
        let out = Command::new(env!("CARGO_BIN_EXE_snsgrasp"))
            .args(["rig", cmd, "--rig", rig, "--time-scale", "10", "--out"])
            .arg(dir.path().join(cmd))
            .stdin(Stdio::null())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{cmd} {rig}: {err}");
        assert!(err.contains(port) && err.contains(says), "{cmd}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
    }
}

#[test]
fn a_gantry_port_with_another_device_is_refused_by_name() {
    let (g, b) = (printer(), printer());
    let rig = format!("legacy:gantry=serial:{},grasper=serial:{}", g.path, b.path);
    refused(&rig, &g.path, "not a Marlin gantry");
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
    refused(&rig, &b.path, "is this the grasper board?");
    drop(emu);
}
