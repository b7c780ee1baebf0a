//! The host/rig setup the process tests share (`tests/rig.rs`,
//! `tests/rig_session.rs`, `tests/legacy.rs`): the binary, a free loopback
//! port, a virtual rig or the legacy emulators as a child process, a host
//! command, waiting for a log line, and stopping a child.
//!
//! Each test file includes this module and uses part of it, so the parts
//! another file uses are dead code in this one.
#![allow(dead_code)]

use std::io::{BufRead, BufReader};
use std::net::UdpSocket;
use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::sync::{Mutex, MutexGuard};
use std::time::{Duration, Instant};

/// One process test at a time (per test file).
static SERIAL: Mutex<()> = Mutex::new(());

/// Holds the test's turn: the watchdogs are tens of milliseconds of wall
/// clock, which several rig-host pairs at once on a busy machine would trip.
pub fn one_at_a_time() -> MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

/// The `snsgrasp` binary under test.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_snsgrasp"))
}

/// A UDP port on the loopback address that nobody listens on just now.
pub fn free_port() -> u16 {
    UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// A virtual rig process (`extra`: clock, key, mass, ...) on a free
/// loopback port at time scale `scale`, logging into `log`; returns it and
/// its `udp:` address once it listens.
pub fn virtual_rig(log: &Path, scale: &str, extra: &[&str]) -> (Child, String) {
    let addr = format!("udp:127.0.0.1:{}", free_port());
    let child = bin()
        .args(["rig", "virtual", "--listen", &addr, "--time-scale", scale])
        .args(extra)
        .arg("--log")
        .arg(log)
        .stderr(Stdio::null())
        .spawn()
        .expect("the virtual rig starts");
    // Until its first event is on disk, it is not listening yet.
    let t0 = Instant::now();
    while !log.join("events.csv").exists() && t0.elapsed() < Duration::from_secs(10) {
        std::thread::sleep(Duration::from_millis(20));
    }
    (child, addr)
}

/// Starts the legacy emulators (`rig emulate --legacy`); returns the
/// process and the `--rig` address it printed.
pub fn emulate() -> (Child, String) {
    let mut emu = bin()
        .args(["rig", "emulate", "--legacy"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let out = emu.stdout.take().unwrap();
    let mut lines = BufReader::new(out).lines();
    let rig = loop {
        let l = lines
            .next()
            .expect("the emulator prints its ports")
            .unwrap();
        if let Some(a) = l.strip_prefix("--rig ") {
            break a.to_string();
        }
    };
    (emu, rig)
}

/// A host's `rig run` against `addr` at time scale `scale` (45 s at the
/// most, seed 2), writing into `out`, with `extra` arguments.
pub fn host(addr: &str, out: &Path, scale: &str, extra: &[&str]) -> Command {
    let mut c = bin();
    c.args(["rig", "run", "--rig", addr, "--time-scale", scale])
        .args(["--set", "max_time_s=45", "--seed", "2", "--out"])
        .arg(out)
        .args(extra);
    c
}

/// Stops `child` with SIGINT, as Ctrl-C would; kills it if it has not
/// exited within 5 s.
pub fn interrupt(child: &mut Child) {
    let _ = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status();
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(5) {
        if child.try_wait().unwrap().is_some() {
            return;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let _ = child.kill();
}

/// Waits until `path` contains `needle` (or `limit` passes); returns the text.
pub fn wait_for(path: &Path, needle: &str, limit: Duration) -> String {
    let t0 = Instant::now();
    loop {
        let text = std::fs::read_to_string(path).unwrap_or_default();
        if text.contains(needle) || t0.elapsed() > limit {
            return text;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Asserts that the process succeeded, showing its output if not.
pub fn ok(out: &Output) {
    assert!(
        out.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}
