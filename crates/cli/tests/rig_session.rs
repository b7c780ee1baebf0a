//! Sessions and keys over real processes on the loopback address
//! (`docs/rig-protocol.md` §2a, 4a): while a lockstep trial runs, an
//! intruder sends valid `SAFE`, `HELLO`, `ARM` and `CMD` frames (right CRC;
//! with `--key`, a wrong MAC) from another port every 50 ms: the trial's
//! `ticks.csv` is byte for byte the one without it, the rig logs the
//! foreign frames, and the intruder gets the refusal and never a state. A
//! host killed mid-trial is replaced by one that gets the rig only after
//! the watchdog made it SAFE. A key file that cannot be read, or a key on
//! one side only, is one clear error with exit 2.
//!
//! Lockstep trials run at `--time-scale 10` (a trial is the same at any
//! speed); the restart test at 4 on the wall clock, like `tests/rig.rs`.

mod common;

use std::net::UdpSocket;
use std::path::Path;
use std::process::{Output, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use common::{bin, host, interrupt, ok, one_at_a_time, virtual_rig, wait_for};
use rig::{Body, Frame, Key, Role, SessionId, Wire};

/// What the intruder received.
#[derive(Debug, Default)]
struct Heard {
    refusals: Vec<String>,
    states: usize,
    sent: usize,
}

/// Every 50 ms, from its own port, `SAFE`, `HELLO`, `ARM` and `CMD` frames
/// with a right CRC (and `key`'s MAC, if given) to `rig_addr`, until `stop`.
fn intruder(
    rig_addr: &str,
    key: Option<Key>,
    stop: Arc<AtomicBool>,
) -> std::thread::JoinHandle<Heard> {
    let to = rig_addr.trim_start_matches("udp:").to_string();
    std::thread::spawn(move || {
        let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
        sock.set_read_timeout(Some(Duration::from_millis(5)))
            .unwrap();
        let wire = Wire::new(
            key,
            SessionId {
                host: 0xBAD_BAD,
                rig: 0,
            },
        );
        let (mut heard, mut seq, mut buf) = (Heard::default(), 0, [0u8; 2048]);
        let mut next = Instant::now();
        while !stop.load(Ordering::SeqCst) {
            if Instant::now() >= next {
                for body in bodies() {
                    seq += 1;
                    let _ = sock.send_to(&wire.encode(&Frame { seq, body }), &to);
                    heard.sent += 1;
                }
                next += Duration::from_millis(50);
            }
            let Ok(n) = sock.recv(&mut buf) else {
                continue;
            };
            match wire.open(&buf[..n]).map(|s| s.frame.body) {
                Ok(Body::Event { name, detail }) if name == "refused" => {
                    heard.refusals.push(detail)
                }
                Ok(Body::State { .. }) => heard.states += 1,
                _ => {}
            }
        }
        heard
    })
}

fn bodies() -> [Body; 4] {
    [
        Body::SafeStop {
            reason: "intruder".into(),
        },
        Body::Hello {
            role: Role::Host,
            name: "intruder".into(),
            version: "0".into(),
            time_scale: 10.0,
            lockstep_tick_s: Some(0.06),
        },
        Body::Rearm {
            zero: true,
            reset_seed: Some(9),
            mass_g: Some(50.0),
        },
        Body::Command {
            gantry_mm: [40.0, 40.0, -200.0],
            feed_mm_s: 50.0,
            closure_mm: 25.0,
            pad_psi: 2.5,
            flags: 0,
        },
    ]
}

/// One lockstep trial at time scale 10 (`key`: a file both sides get;
/// `intrude`: with the intruder's key, `None` for no intruder). Returns
/// the trial's ticks.csv, the rig's events.csv and what the intruder heard.
fn lockstep_trial(
    dir: &Path,
    key: Option<&Path>,
    intrude: Option<Option<Key>>,
) -> (Vec<u8>, String, Heard) {
    let key_args: Vec<String> = key
        .map(|k| vec!["--key".into(), k.display().to_string()])
        .unwrap_or_default();
    let key_args: Vec<&str> = key_args.iter().map(String::as_str).collect();
    let mut rig_args = vec!["--clock", "lockstep"];
    rig_args.extend(&key_args);
    let (mut rig, addr) = virtual_rig(&dir.join("rig"), "10", &rig_args);
    let stop = Arc::new(AtomicBool::new(false));
    let mut host_args = vec!["--clock", "lockstep"];
    host_args.extend(&key_args);
    let trial = host(&addr, &dir.join("host"), "10", &host_args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The intruder starts once the host has the rig (before, its HELLO
    // would be a host's like any other).
    let events = dir.join("rig/events.csv");
    if intrude.is_some() {
        wait_for(&events, ",hello,", Duration::from_secs(10));
    }
    let spy = intrude.map(|k| intruder(&addr, k, stop.clone()));
    let out = trial.wait_with_output().unwrap();
    stop.store(true, Ordering::SeqCst);
    let heard = spy.map(|h| h.join().unwrap()).unwrap_or_default();
    interrupt(&mut rig);
    ok(&out);
    let ticks = std::fs::read(dir.join("host/ticks.csv")).unwrap();
    let events = std::fs::read_to_string(dir.join("rig/events.csv")).unwrap();
    (ticks, events, heard)
}

/// The foreign frames the rig's `stopped` event counts.
fn foreign_count(events: &str) -> u64 {
    let line = events
        .lines()
        .find(|l| l.contains(",stopped,"))
        .unwrap_or_else(|| panic!("no stopped event in\n{events}"));
    let n = line.split("frames_foreign").nth(1).unwrap_or("");
    let digits: String = n
        .chars()
        .skip_while(|c| !c.is_ascii_digit())
        .take_while(char::is_ascii_digit)
        .collect();
    digits.parse().unwrap_or(0)
}

#[test]
fn an_intruder_changes_nothing_in_a_lockstep_trial_and_is_refused_with_or_without_a_key() {
    let _one = one_at_a_time();
    let d = tempfile::tempdir().unwrap();
    let (baseline, events, _) = lockstep_trial(&d.path().join("alone"), None, None);
    assert_eq!(foreign_count(&events), 0, "{events}");
    assert!(!events.contains(",foreign,"), "{events}");

    let (ticks, events, heard) = lockstep_trial(&d.path().join("intruded"), None, Some(None));
    assert!(ticks == baseline, "ticks.csv differs with the intruder");
    assert!(heard.sent >= 40, "{heard:?}");
    assert_eq!(heard.states, 0, "the intruder got states: {heard:?}");
    assert!(
        heard
            .refusals
            .iter()
            .any(|r| r.starts_with("busy: rig busy with host 127.0.0.1:")
                && r.contains("(snsgrasp ")
                && r.contains(" since ")),
        "{heard:?}"
    );
    let foreign = foreign_count(&events);
    eprintln!(
        "intruder: {} frames sent, {} refusals, {} states; rig: {foreign} foreign",
        heard.sent,
        heard.refusals.len(),
        heard.states
    );
    assert!(foreign >= heard.sent as u64 / 2, "{foreign} of {heard:?}");
    assert!(events.contains(",foreign,"), "{events}");
    assert!(events.contains("foreign frames dropped"), "{events}");
    // Rate-limited: at most one foreign event a second (and one at the end).
    let logged = events.matches(",foreign,").count();
    assert!(
        logged <= 2 + heard.sent / 4 / 20,
        "{logged} events\n{events}"
    );

    let key = d.path().join("rig.key");
    std::fs::write(&key, b"a pre-shared key of 32 bytes....").unwrap();
    let wrong = Key::new(b"not the rig's key, also 32 bytes".to_vec()).ok();
    let (ticks, events, heard) = lockstep_trial(&d.path().join("keyed"), Some(&key), Some(wrong));
    assert!(
        ticks == baseline,
        "ticks.csv differs with a key and the intruder"
    );
    assert_eq!(heard.states, 0, "{heard:?}");
    assert!(
        heard
            .refusals
            .iter()
            .any(|r| r.starts_with("key: wrong MAC")
                && r.contains("also rig busy with host 127.0.0.1:")),
        "{heard:?}"
    );
    eprintln!(
        "keyed intruder: {} frames sent, {} refusals, {} states; rig: {} foreign",
        heard.sent,
        heard.refusals.len(),
        heard.states,
        foreign_count(&events)
    );
    assert!(foreign_count(&events) >= heard.sent as u64 / 2, "{events}");
    assert!(events.contains(": MAC"), "{events}");
}

#[test]
fn a_host_killed_and_restarted_reclaims_the_rig_only_after_the_watchdog_made_it_safe() {
    let _one = one_at_a_time();
    let d = tempfile::tempdir().unwrap();
    let events = d.path().join("rig/events.csv");
    let (mut rig, addr) = virtual_rig(&d.path().join("rig"), "4", &[]);
    let mut first = host(&addr, &d.path().join("first"), "4", &[])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    wait_for(&events, ",armed,", Duration::from_secs(10));
    std::thread::sleep(Duration::from_millis(300));
    // The new host starts while the first still runs: it is refused...
    let second = host(&addr, &d.path().join("second"), "4", &[])
        .stderr(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let text = wait_for(&events, "rig busy", Duration::from_secs(10));
    assert!(text.contains("rig busy"), "{text}");
    // ...and once the first is killed, gets the rig after the watchdog.
    first.kill().unwrap();
    let _ = first.wait();
    let out = second.wait_with_output().unwrap();
    let text = std::fs::read_to_string(&events).unwrap();
    interrupt(&mut rig);
    ok(&out);
    let lines: Vec<&str> = text.lines().collect();
    let at = |needle: &str| {
        lines
            .iter()
            .position(|l| l.contains(needle))
            .unwrap_or_else(|| panic!("no {needle} in\n{text}"))
    };
    let hellos: Vec<usize> = (0..lines.len())
        .filter(|&i| lines[i].contains(",hello,"))
        .collect();
    assert_eq!(hellos.len(), 2, "{text}");
    let busy = at("rig busy");
    let watchdog = at(",safe,watchdog");
    assert!(hellos[0] < busy && busy < watchdog, "{text}");
    assert!(watchdog < hellos[1], "{text}");
    let s: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(d.path().join("second/summary.json")).unwrap(),
    )
    .unwrap();
    assert!(s["aborted"].is_null(), "{s}");
}

fn refused(out: &Output, needles: &[&str]) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    for n in needles {
        assert!(err.contains(n), "{n:?} not in {err}");
    }
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn bad_key_files_and_a_key_on_one_side_only_are_one_clear_error_with_exit_2() {
    let _one = one_at_a_time();
    let d = tempfile::tempdir().unwrap();
    let (missing, empty, key) = (
        d.path().join("absent.key"),
        d.path().join("empty.key"),
        d.path().join("rig.key"),
    );
    std::fs::write(&empty, b"").unwrap();
    std::fs::write(&key, b"a pre-shared key of 32 bytes....").unwrap();
    let out = host("udp:127.0.0.1:9", &d.path().join("h"), "4", &[])
        .arg("--key")
        .arg(&missing)
        .output()
        .unwrap();
    refused(&out, &["absent.key", "--key: cannot read the key file"]);
    let out = bin()
        .args(["rig", "virtual", "--listen", "udp:127.0.0.1:0", "--key"])
        .arg(&empty)
        .arg("--log")
        .arg(d.path().join("r"))
        .output()
        .unwrap();
    refused(&out, &["empty.key", "--key: the key file is empty"]);

    let key_arg = key.display().to_string();
    for (rig_key, host_key, needle) in [
        (true, false, "key: this rig requires a key"),
        (false, true, "key: this rig has no key"),
    ] {
        let rig_args: Vec<&str> = if rig_key {
            vec!["--key", &key_arg]
        } else {
            vec![]
        };
        let log = d.path().join(format!("rig{rig_key}"));
        let (mut rig, addr) = virtual_rig(&log, "4", &rig_args);
        let host_args: Vec<&str> = if host_key {
            vec!["--key", &key_arg]
        } else {
            vec![]
        };
        let out = host(
            &addr,
            &d.path().join(format!("h{rig_key}")),
            "4",
            &host_args,
        )
        .output()
        .unwrap();
        interrupt(&mut rig);
        refused(&out, &["the rig refused this host", needle]);
    }
}
