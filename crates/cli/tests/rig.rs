//! The hardware path over real processes on the loopback address: a virtual
//! rig and a host as two `snsgrasp` processes complete a trial (and replay
//! it bit for bit); with 20 % dropped, 10 % delayed (100 ms) and 5 %
//! corrupted frames, in a pattern fixed by the seed and checked to leave
//! both watchdogs room, the trial still completes, the faults recorded are
//! the pattern's, the host's counts equal them and every state the network
//! saw is one the rig sent;
//! killing the host puts the rig SAFE within 300 ms of the kill; killing
//! the rig makes the host abort within 500 ms plus one tick; a host killed
//! mid-trial (SIGKILL) leaves every tick up to a second before the kill and
//! its RUNNING marker. Bad input exits 2.
//!
//! All but the kill test run at `--time-scale 4` (every period and watchdog divided by 4 on
//! the wall clock, both sides alike), so a 30 s trial takes about 8 s, one
//! test at a time (the watchdogs are 75 and 125 ms of wall clock: running
//! four rig-host pairs at once on a busy 2-core machine would trip them).

mod common;

use std::net::UdpSocket;
use std::path::Path;
use std::process::Stdio;
use std::time::{Duration, Instant};

use common::{bin, free_port, host, interrupt, ok, one_at_a_time, virtual_rig, wait_for};

const SCALE: &str = "4";

fn json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

fn csv_rows(p: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(p).unwrap();
    let mut lines = text.lines();
    let head: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    (head, rows)
}

fn col(head: &[String], name: &str) -> usize {
    head.iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name}"))
}

#[test]
fn two_processes_complete_a_trial_that_replays_bit_for_bit() {
    let _one = one_at_a_time();
    let d = tempfile::tempdir().unwrap();
    let (mut rig, addr) = virtual_rig(&d.path().join("rig"), SCALE, &[]);
    let out = host(&addr, &d.path().join("host"), SCALE, &[])
        .output()
        .unwrap();
    interrupt(&mut rig);
    ok(&out);
    let s = json(&d.path().join("host/summary.json"));
    assert_eq!(s["success"], true, "{s}");
    assert!(s["aborted"].is_null());
    assert!(s["attempts"].as_u64().unwrap() >= 1);
    assert_eq!(s["frames_corrupt"], 0);
    let rate = s["rate_hz"].as_f64().unwrap();
    assert!((rate - 1.0 / 0.06).abs() < 1.0, "rate {rate} Hz");
    for k in ["ticks", "deadline_misses", "frames_dropped"] {
        assert!(s[k].is_u64(), "{k}");
    }
    let rep = bin()
        .args(["rig", "replay"])
        .arg(d.path().join("host"))
        .output()
        .unwrap();
    ok(&rep);
    assert!(String::from_utf8_lossy(&rep.stdout).contains("bit for bit"));
    // The rig's log: hello, armed, and SAFE at the host's request.
    let events = std::fs::read_to_string(d.path().join("rig/events.csv")).unwrap();
    for e in [",hello,", ",armed,", ",safe,host: trial done"] {
        assert!(events.contains(e), "{e} missing from\n{events}");
    }
}

/// The fault test's faults on both directions of the host's link: 20 % of
/// frames dropped, 10 % delayed by 100 ms, 5 % corrupted. Each frame's fate
/// is a pure function of the seed and the frame (`rig::FaultParams::fate`),
/// so the pattern is fixed by the seed; this one was picked, among seeds
/// 0-80,000, for the margins [`FaultMargins`] asserts.
const FAULTS: &str = "drop=0.2,delay=0.1,delayed=0.1,corrupt=0.05,seed=13703";

/// Ticks of the longest trial `host` runs: 10 zeroing ticks and 45 s at 60 ms.
const MAX_TICKS: usize = 10 + 750;

fn fate(p: &rig::FaultParams, dir: rig::Direction, kind: &str, seq: u64, copy: u64) -> rig::Fate {
    // The length only bounds the flipped bit.
    p.fate(dir, &rig::FrameKey::new(kind, seq).unwrap(), copy, 100)
}

/// What a fault pattern leaves of the two watchdogs, over `ticks` ticks of
/// a trial whose handshake is clean (hello and arm, and the rig's answers,
/// each get through at once, so the host's commands are numbered 3, 4, ...
/// one per tick and the rig's states 3, 4, ... one per command it accepts).
/// Gaps in ticks (60 ms); frames arrive at once or 100 ms (1.67 ticks) late.
#[derive(Debug)]
struct FaultMargins {
    handshake_clean: bool,
    /// Longest run of commands with no copy through clean.
    commands_lost_in_a_row: usize,
    /// Longest time between commands the rig accepts (the rig's 300 ms
    /// watchdog is 5 ticks). A command whose only intact copy is late is
    /// accepted when no newer one came first.
    rig_gap: f64,
    /// Longest time between valid states at the host (its 500 ms watchdog
    /// is 8.33 ticks). A late state counts when it arrives; so does one
    /// answering a late command. Where a late command may or may not be
    /// accepted (a clean one two ticks on arrives 20 ms after it), which
    /// shifts the rig's numbering of every later state, both are tried.
    host_gap: f64,
}

fn fault_margins(p: &rig::FaultParams, ticks: usize) -> FaultMargins {
    use rig::Direction::{Received, Sent};
    let late_by = p.delay_s / 0.06;
    let handshake_clean = [
        (Sent, "HELLO", 1),
        (Sent, "ARM", 2),
        (Received, "HELLO", 1),
        (Received, "EVENT", 2),
    ]
    .iter()
    .all(|&(dir, kind, seq)| !fate(p, dir, kind, seq, 0).faulty());
    // Per tick k (command 3 + k): a copy through clean; else one only late.
    let (mut clean, mut late) = (Vec::new(), Vec::new());
    for k in 0..ticks + 2 {
        let copies = [0, 1].map(|c| fate(p, Sent, "CMD", 3 + k as u64, c));
        let through = copies.iter().any(|f| !f.faulty());
        clean.push(through);
        late.push(!through && copies.iter().any(|f| f.delayed && f.corrupt_bit.is_none()));
    }
    let mut run = 0;
    let mut commands_lost_in_a_row = 0;
    for &c in &clean[..ticks] {
        run = if c { 0 } else { run + 1 };
        commands_lost_in_a_row = commands_lost_in_a_row.max(run);
    }
    let maybe: Vec<usize> = (0..ticks)
        .filter(|&k| late[k] && !clean[k + 1] && clean[k + 2])
        .collect();
    assert!(maybe.len() <= 12, "{} undecided late commands", maybe.len());
    let gap = |t: &[f64]| t.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max);
    let (mut rig_gap, mut host_gap) = (0.0_f64, 0.0_f64);
    for choice in 0..1u32 << maybe.len() {
        // When the rig accepts a command (the arm at 0).
        let mut accepted = vec![0.0];
        for k in 0..ticks {
            if clean[k] {
                accepted.push(k as f64);
            } else if late[k] && !clean[k + 1] {
                let undecided = maybe.iter().position(|&m| m == k);
                if undecided.is_none_or(|i| choice & (1 << i) != 0) {
                    accepted.push(k as f64 + late_by);
                }
            }
        }
        accepted.sort_by(f64::total_cmp);
        rig_gap = rig_gap.max(gap(&accepted));
        // When valid states reach the host (the start at 0).
        let mut valid = vec![0.0];
        for (i, &t) in accepted[1..].iter().enumerate() {
            let f = fate(p, Received, "STATE", 3 + i as u64, 0);
            if !f.faulty() {
                valid.push(t);
            } else if !f.dropped && f.corrupt_bit.is_none() {
                valid.push(t + late_by);
            }
        }
        valid.sort_by(f64::total_cmp);
        host_gap = host_gap.max(gap(&valid));
    }
    FaultMargins {
        handshake_clean,
        commands_lost_in_a_row,
        rig_gap,
        host_gap,
    }
}

/// The longest run of consecutive numbers in `seqs` (sorted, distinct).
fn longest_run(seqs: &[u64]) -> usize {
    let (mut best, mut run) = (0, 0);
    for (i, &q) in seqs.iter().enumerate() {
        run = if i > 0 && seqs[i - 1] + 1 == q {
            run + 1
        } else {
            1
        };
        best = best.max(run);
    }
    best
}

#[test]
fn faults_are_survived_counted_exactly_and_never_reach_the_network() {
    let _one = one_at_a_time();
    // By construction: this seed's pattern never starves either watchdog,
    // with room for late ticks. The rig's is 5 ticks, the host's 8.33.
    let params = rig::FaultParams::parse(FAULTS).unwrap();
    let m = fault_margins(&params, MAX_TICKS);
    assert!(m.handshake_clean, "{m:?}");
    assert!(m.commands_lost_in_a_row <= 1 && m.rig_gap <= 2.0, "{m:?}");
    assert!(m.host_gap <= 5.0, "{m:?}");
    let d = tempfile::tempdir().unwrap();
    let (mut rig, addr) = virtual_rig(&d.path().join("rig"), SCALE, &[]);
    let out = host(&addr, &d.path().join("host"), SCALE, &["--faults", FAULTS])
        .output()
        .unwrap();
    interrupt(&mut rig);
    ok(&out);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("summary.json, run.toml, faults.json"), "{err}");
    let s = json(&d.path().join("host/summary.json"));
    assert_eq!(s["success"], true, "{s}");
    let f = json(&d.path().join("host/faults.json"));
    // The faults recorded are the pattern's, frame for frame: every frame
    // the host sent (hello 1, arm 2, two copies of commands 3.., the safe
    // stop) and every frame of the rig's up to the newest it received
    // (hello 1, the armed event 2, states 3..).
    let recorded = |dir: &str| -> Vec<(String, u64, u64)> {
        let mut v: Vec<_> = f[dir]["frames"]
            .as_array()
            .unwrap()
            .iter()
            .map(|r| {
                (
                    r["kind"].as_str().unwrap().to_string(),
                    r["seq"].as_u64().unwrap(),
                    r["copy"].as_u64().unwrap(),
                )
            })
            .collect();
        v.sort();
        v
    };
    let (th, trows) = csv_rows(&d.path().join("host/ticks.csv"));
    let last_cmd: u64 = trows
        .iter()
        .map(|t| t[col(&th, "cmd_seq")].parse::<u64>().unwrap())
        .max()
        .unwrap();
    let newest_state = s["session"]["newest"].as_u64().unwrap();
    let predicted = |frames: Vec<(&str, u64, u64)>, dir| -> Vec<(String, u64, u64)> {
        let mut v: Vec<_> = frames
            .into_iter()
            .filter(|&(k, q, c)| fate(&params, dir, k, q, c).faulty())
            .map(|(k, q, c)| (k.to_string(), q, c))
            .collect();
        v.sort();
        v
    };
    let mut sent = vec![("HELLO", 1, 0), ("ARM", 2, 0), ("SAFE", last_cmd + 1, 0)];
    sent.extend((3..=last_cmd).flat_map(|q| [("CMD", q, 0), ("CMD", q, 1)]));
    assert_eq!(recorded("sent"), predicted(sent, rig::Direction::Sent));
    let mut got = vec![("HELLO", 1, 0), ("EVENT", 2, 0)];
    got.extend((3..=newest_state).map(|q| ("STATE", q, 0)));
    let received: Vec<_> = recorded("received")
        .into_iter()
        .filter(|r| r.1 <= newest_state)
        .collect();
    assert_eq!(received, predicted(got, rig::Direction::Received));
    // And from the records: no two commands in a row lost every copy.
    let cmds = recorded("sent");
    let lost: Vec<u64> = (3..=last_cmd)
        .filter(|&q| (0..2).all(|c| cmds.contains(&("CMD".to_string(), q, c))))
        .collect();
    assert!(!lost.is_empty() && longest_run(&lost) <= 1, "{lost:?}");
    let seqs = |k: &str| -> Vec<u64> {
        f["received"][k]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap())
            .collect()
    };
    let (dropped, corrupted, held) = (
        seqs("dropped_seqs"),
        seqs("corrupted_seqs"),
        seqs("held_seqs"),
    );
    assert!(dropped.len() > 20 && corrupted.len() >= 3, "{f}");
    assert!(!seqs("delayed_seqs").is_empty());
    let sess = &s["session"];
    let newest = sess["newest"].as_u64().unwrap();
    // Lost = numbers up to the newest that never decoded: dropped,
    // corrupted (every single-bit flip is refused) or still held back.
    let mut unseen: Vec<u64> = dropped
        .iter()
        .chain(&corrupted)
        .chain(&held)
        .copied()
        .filter(|&q| q <= newest)
        .collect();
    unseen.sort_unstable();
    unseen.dedup();
    assert_eq!(
        sess["lost"].as_u64().unwrap(),
        unseen.len() as u64,
        "{sess}"
    );
    let corrupt_seen = corrupted.iter().filter(|q| !held.contains(q)).count() as u64;
    assert_eq!(sess["corrupt"].as_u64().unwrap(), corrupt_seen, "{sess}");
    assert!(
        sess["stale"].as_u64().unwrap() > 0,
        "delayed frames arrive late: {sess}"
    );
    // Every state the network used is, field for field, one the rig sent.
    let (rh, rrows) = csv_rows(&d.path().join("rig/states.csv"));
    let sent: std::collections::HashMap<String, &Vec<String>> = rrows
        .iter()
        .map(|r| (r[col(&rh, "seq")].clone(), r))
        .collect();
    let fields = [
        "gantry_x_mm",
        "gantry_y_mm",
        "gantry_z_mm",
        "p0_psi",
        "p1_psi",
        "p2_psi",
        "p3_psi",
    ];
    for t in &trows {
        let r = sent
            .get(&t[col(&th, "state_seq")])
            .unwrap_or_else(|| panic!("state {} was never sent", t[col(&th, "state_seq")]));
        for name in fields {
            let a: f64 = t[col(&th, name)].parse().unwrap();
            let b: f64 = r[col(&rh, name)].parse().unwrap();
            assert_eq!(
                a.to_bits(),
                b.to_bits(),
                "{name} of state {}",
                t[col(&th, "state_seq")]
            );
        }
    }
}

/// A UDP relay between a host and a rig (`rig_addr` = `udp:IP:PORT`): it
/// forwards every datagram and notes when it last passed one of the host's
/// commands. Returns the address the host should use.
fn relay(rig_addr: &str) -> (String, std::sync::Arc<std::sync::Mutex<Option<Instant>>>) {
    let rig: std::net::SocketAddr = rig_addr.trim_start_matches("udp:").parse().unwrap();
    let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
    sock.set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    let addr = format!("udp:{}", sock.local_addr().unwrap());
    let last_cmd = std::sync::Arc::new(std::sync::Mutex::new(None));
    let noted = last_cmd.clone();
    std::thread::spawn(move || {
        let (mut host, mut buf) = (None, [0u8; 2048]);
        // Ends with the test process (the host and rig die first).
        loop {
            let Ok((n, from)) = sock.recv_from(&mut buf) else {
                continue;
            };
            if from == rig {
                if let Some(h) = host {
                    let _ = sock.send_to(&buf[..n], h);
                }
            } else {
                host = Some(from);
                let _ = sock.send_to(&buf[..n], rig);
                if buf[..n].starts_with(b"$CMD,") {
                    *noted.lock().unwrap() = Some(Instant::now());
                }
            }
        }
    });
    (addr, last_cmd)
}

#[test]
fn killing_the_host_puts_the_rig_safe_within_300_ms_of_the_kill() {
    let _one = one_at_a_time();
    let d = tempfile::tempdir().unwrap();
    let events = d.path().join("rig/events.csv");
    // At time scale 1, so that the 300 ms are 300 ms of the wall clock on
    // which the kill and the SAFE are compared.
    let (mut rig, rig_addr) = virtual_rig(&d.path().join("rig"), "1", &[]);
    let (addr, last_cmd) = relay(&rig_addr);
    let mut h = host(&addr, &d.path().join("host"), "1", &[])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    wait_for(&events, ",armed,", Duration::from_secs(10));
    std::thread::sleep(Duration::from_millis(600));
    // Kill 20 ms after a command has passed (a third of a tick): a rig can
    // only promise SAFE within 300 ms of a death that is not at the very
    // instant of a send, since it times the silence from the last command.
    let t0 = Instant::now();
    loop {
        let c = last_cmd.lock().unwrap().expect("commands pass the relay");
        if c.elapsed() >= Duration::from_millis(20) && c.elapsed() < Duration::from_millis(30) {
            break;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(5),
            "no command phase found"
        );
        std::thread::sleep(Duration::from_micros(500));
    }
    h.kill().unwrap();
    let killed = unix_now();
    let _ = h.wait();
    let text = wait_for(&events, "watchdog", Duration::from_secs(3));
    interrupt(&mut rig);
    let line = text
        .lines()
        .find(|l| l.contains(",safe,watchdog"))
        .unwrap_or_else(|| panic!("no watchdog SAFE in\n{text}"));
    // The rig stamps its SAFE with the system clock, the test's clock too.
    let field = |name: &str| -> f64 {
        let v = line.split(name).nth(1).unwrap_or_else(|| panic!("{line}"));
        v.split(' ').next().unwrap().parse().unwrap()
    };
    let kill_to_safe = field("unix_s=") - killed;
    assert!(
        (0.2..=0.300).contains(&kill_to_safe),
        "SAFE {kill_to_safe:.4} s after the kill: {line}"
    );
    // The watchdog tripped after 300 ms of silence, within its 2 ms polling
    // (and a loaded machine's scheduling).
    let silent = field("silent_s=");
    assert!((0.300..=0.315).contains(&silent), "{line}");
    assert!(text.contains(",disconnect,"), "{text}");
}

fn unix_now() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs_f64()
}

#[test]
fn a_host_killed_mid_trial_leaves_its_ticks_up_to_a_second_before_and_the_unfinished_marker() {
    let _one = one_at_a_time();
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("exp");
    // Lockstep at real time: tick k is due k * 60 ms after the trial starts.
    let mut host = bin()
        .args([
            "rig",
            "experiment",
            "--rig",
            "virtual",
            "--conditions",
            "k=29",
        ])
        .args(["--trials", "1", "--time-scale", "1", "--out"])
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let trial = out.join("trials/001_k29");
    wait_for(
        &trial.join("RUNNING"),
        "started_unix_s",
        Duration::from_secs(60),
    );
    std::thread::sleep(Duration::from_secs(3));
    let killed_at = unix_now();
    host.kill().unwrap(); // SIGKILL
    host.wait().unwrap();
    let marker = std::fs::read_to_string(trial.join("RUNNING")).unwrap();
    let started: f64 = marker
        .lines()
        .find_map(|l| l.strip_prefix("started_unix_s = "))
        .unwrap_or_else(|| panic!("{marker}"))
        .parse()
        .unwrap();
    assert!(
        !trial.join("summary.json").exists(),
        "the trial never finished"
    );
    // A row the kill cut short (no newline yet) is not a tick on disk.
    let text = std::fs::read_to_string(trial.join("ticks.csv")).unwrap();
    let whole = &text[..text.rfind('\n').map_or(0, |i| i + 1)];
    let mut lines = whole.lines();
    let head: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let rows: Vec<Vec<String>> = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    let ticks: Vec<u64> = rows
        .iter()
        .map(|r| r[col(&head, "tick")].parse().unwrap())
        .collect();
    // Every tick from the first, none missing.
    assert!(ticks.iter().zip(1..).all(|(&t, k)| t == k), "{ticks:?}");
    let last = *ticks.last().expect("no tick on disk") as f64;
    let last_due = started + last * 0.06;
    assert!(
        last_due >= killed_at - 1.0,
        "the last tick on disk was due {:.3} s before the kill",
        killed_at - last_due
    );
    // No trial journaled: the folder says the experiment is unfinished.
    let (_, journaled) = csv_rows(&out.join("trials.csv"));
    assert!(journaled.is_empty());
}

#[test]
fn killing_the_rig_makes_the_host_abort_within_500_ms_and_a_tick() {
    let _one = one_at_a_time();
    let d = tempfile::tempdir().unwrap();
    let events = d.path().join("rig/events.csv");
    let (mut rig, addr) = virtual_rig(&d.path().join("rig"), SCALE, &[]);
    let mut h = host(&addr, &d.path().join("host"), SCALE, &[])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    wait_for(&events, ",armed,", Duration::from_secs(10));
    std::thread::sleep(Duration::from_millis(1500));
    rig.kill().unwrap();
    let killed = Instant::now();
    let _ = rig.wait();
    let status = h.wait().unwrap();
    let wall = killed.elapsed().as_secs_f64();
    assert_eq!(status.code(), Some(1), "an aborted trial exits 1");
    let s = json(&d.path().join("host/summary.json"));
    let why = s["aborted"].as_str().unwrap();
    assert!(why.starts_with("watchdog"), "{why}");
    let silent = s["silent_s"].as_f64().unwrap();
    assert!((0.5..=0.5 + 0.06 + 0.01).contains(&silent), "{s}");
    // On the wall clock: (500 ms + one tick) / 4, plus writing the logs and exiting.
    assert!(wall < 0.56 / 4.0 + 1.0, "{wall} s");
}

fn refused(args: &[&str], needles: &[&str]) {
    let out = bin().args(args).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    assert_eq!(err.lines().count(), 1, "one message: {err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: {err:?} lacks {n:?}");
    }
}

#[test]
fn a_bad_scene_config_or_scene_set_is_one_clear_error_with_exit_2() {
    let d = tempfile::tempdir().unwrap();
    let log = d.path().join("log");
    let (log, o) = (log.to_str().unwrap(), d.path().join("o"));
    let o = o.to_str().unwrap();
    let file = |name: &str, text: &str| {
        let p = d.path().join(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };
    let lag = file(
        "lag.toml",
        "base = \"hardware\"\n[scene]\nmuscle_tau_s = 12\n",
    );
    let virt = |extra: &[&str]| {
        let mut v = vec![
            "rig",
            "virtual",
            "--listen",
            "udp:127.0.0.1:9",
            "--log",
            log,
        ];
        v.extend_from_slice(extra);
        v.iter().map(|s| s.to_string()).collect::<Vec<String>>()
    };
    let args = virt(&["--scene-config", &lag]);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    refused(
        &args,
        &[
            &lag,
            "[scene] muscle_tau_s",
            "invalid muscle_tau_s = 12",
            "[0, 10] s",
        ],
    );
    let name = file("name.toml", "[scene]\nmuscle_lag = 0.3\n");
    let args = virt(&["--scene-config", &name]);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    refused(
        &args,
        &[&name, "[scene] muscle_lag", "unknown scene parameter"],
    );
    let missing = d.path().join("none.toml");
    let args = virt(&["--scene-config", missing.to_str().unwrap()]);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    refused(&args, &["none.toml", "file"]);
    let sim = file("sim.toml", "base = \"sim\"\n");
    let args = virt(&["--scene", "hardware", "--scene-config", &sim]);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    refused(
        &args,
        &["--scene", "hardware", "contradicts base = \"sim\""],
    );
    let args = virt(&["--scene-set", "pad_psi_per_n=0"]);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    refused(
        &args,
        &["invalid pad_psi_per_n = 0: must be in (0, 1] psi/N"],
    );
    refused(
        &[
            "rig",
            "experiment",
            "--rig",
            "virtual",
            "--scene-config",
            &lag,
            "--out",
            o,
        ],
        &[&lag, "[scene] muscle_tau_s"],
    );
    refused(
        &[
            "rig",
            "run",
            "--rig",
            "udp:127.0.0.1:9",
            "--scene-set",
            "gantry_accel_m_s2=-1",
            "--out",
            o,
        ],
        &["invalid gantry_accel_m_s2 = -1"],
    );
    assert!(!Path::new(o).exists(), "no output is left");
    assert!(!Path::new(log).exists(), "no log is left");
}

#[test]
fn bad_rig_input_is_one_clear_error_with_exit_2() {
    let d = tempfile::tempdir().unwrap();
    let o = d.path().join("o");
    let o = o.to_str().unwrap();
    refused(
        &["rig", "run", "--rig", "tcp:1.2.3.4:5", "--out", o],
        &["tcp:1.2.3.4:5", "udp:HOST:PORT"],
    );
    refused(
        &["rig", "run", "--rig", "udp:localhost:99999", "--out", o],
        &["udp:localhost:99999", "port"],
    );
    refused(
        &["rig", "run", "--rig", "serial:/dev/no-such-rig", "--out", o],
        &["/dev/no-such-rig"],
    );
    refused(
        &[
            "rig",
            "run",
            "--rig",
            "udp:127.0.0.1:9",
            "--clock",
            "sundial",
            "--out",
            o,
        ],
        &["--clock", "sundial", "wall or lockstep"],
    );
    refused(
        &[
            "rig",
            "experiment",
            "--rig",
            "virtual",
            "--clock",
            "tick",
            "--out",
            o,
        ],
        &["--clock", "tick", "wall or lockstep"],
    );
    // A UDP port nobody listens on: the host's hello is refused.
    let port = free_port();
    refused(
        &[
            "rig",
            "run",
            "--rig",
            &format!("udp:127.0.0.1:{port}"),
            "--out",
            o,
        ],
        &[&format!("127.0.0.1:{port}")],
    );
    refused(
        &[
            "rig",
            "experiment",
            "--rig",
            "virtual",
            "--conditions",
            "k=29,q=1",
            "--out",
            o,
        ],
        &["q=1", "--conditions"],
    );
    refused(
        &[
            "rig",
            "experiment",
            "--rig",
            "virtual",
            "--conditions",
            "k=abc",
            "--out",
            o,
        ],
        &["k=abc"],
    );
    refused(
        &[
            "rig",
            "experiment",
            "--rig",
            "virtual",
            "--mass-g",
            "-5",
            "--out",
            o,
        ],
        &["--mass-g", "-5"],
    );
    refused(
        &["rig", "experiment", "--rig", "bogus", "--out", o],
        &["bogus", "virtual"],
    );
    refused(
        &[
            "rig",
            "virtual",
            "--listen",
            "udp:127.0.0.1:1",
            "--mass-g",
            "-1",
            "--log",
            o,
        ],
        &["-1"],
    );
    refused(
        &[
            "rig",
            "run",
            "--rig",
            "udp:127.0.0.1:1",
            "--sns-dt",
            "fast",
            "--out",
            o,
        ],
        &["--sns-dt", "fast"],
    );
    refused(
        &[
            "rig",
            "run",
            "--rig",
            "udp:127.0.0.1:1",
            "--set",
            "k_p=-3",
            "--out",
            o,
        ],
        &["k_p", "-3"],
    );
    refused(&["rig", "replay", o], &[o]);
}

/// `rig run --config FILE` takes the `[params]` table of the `params.toml`
/// that `tune` writes (a `--set` after it wins), against a lockstep virtual
/// rig; the run's `run.toml` records the values run. A sweep is refused.
#[test]
fn rig_run_takes_the_params_toml_of_tune_as_config() {
    let _one = one_at_a_time();
    let d = tempfile::tempdir().unwrap();
    let cfg = d.path().join("params.toml");
    std::fs::write(
        &cfg,
        "# Tuned by `snsgrasp tune`\n[params]\nk = 12.5\ntau_grasp = 3.25\n",
    )
    .unwrap();
    let (mut rig, addr) = virtual_rig(&d.path().join("rig"), "50", &["--clock", "lockstep"]);
    let out = host(
        &addr,
        &d.path().join("host"),
        "50",
        &["--clock", "lockstep", "--config"],
    )
    .arg(&cfg)
    .args(["--set", "tau_grasp=4.5"])
    .output()
    .unwrap();
    interrupt(&mut rig);
    ok(&out);
    let run = std::fs::read_to_string(d.path().join("host/run.toml")).unwrap();
    let params = &run[run.find("[trial.params]").expect("a [trial.params] table")..];
    let value = |name: &str| {
        params
            .lines()
            .find_map(|l| l.strip_prefix(&format!("{name} = ")))
            .unwrap_or_else(|| panic!("{name} not in {params}"))
            .to_string()
    };
    assert_eq!(value("k"), "12.5", "{run}");
    assert_eq!(value("tau_grasp"), "4.5", "{run}");
    std::fs::write(&cfg, "[params]\nk = [1.0, 2.0]\n").unwrap();
    let o = d.path().join("o");
    let (o, cfg) = (o.to_str().unwrap(), cfg.to_str().unwrap());
    refused(
        &[
            "rig",
            "run",
            "--rig",
            "udp:127.0.0.1:9",
            "--config",
            cfg,
            "--out",
            o,
        ],
        &[cfg, "k", "sweeps are for `snsgrasp experiment`"],
    );
    assert!(!Path::new(o).exists());
}

/// `rig experiment` against a virtual rig over a link (not in process)
/// asks it for a reset before every trial, with the trial's seed and mass:
/// each trial starts with the object at its start and the box of
/// `--mass-g`, as `rig calibrate`'s replay of the trial assumes.
#[test]
fn rig_experiment_resets_a_virtual_rig_over_a_link_before_every_trial() {
    let _one = one_at_a_time();
    let d = tempfile::tempdir().unwrap();
    let log = d.path().join("rig");
    let rig_args = ["--clock", "lockstep", "--mass-g", "300"];
    let (mut rig, addr) = virtual_rig(&log, "50", &rig_args);
    let out = bin()
        .args(["rig", "experiment", "--rig", &addr, "--clock", "lockstep"])
        .args([
            "--time-scale",
            "50",
            "--conditions",
            "k=29",
            "--trials",
            "2",
        ])
        .args(["--mass-g", "100", "--seed", "4", "--set", "max_time_s=45"])
        .arg("--out")
        .arg(d.path().join("x"))
        .stdin(Stdio::null())
        .output()
        .unwrap();
    interrupt(&mut rig);
    ok(&out);
    let events = std::fs::read_to_string(log.join("events.csv")).unwrap();
    let resets: Vec<&str> = events.lines().filter(|l| l.contains(",reset,")).collect();
    assert_eq!(
        resets,
        [
            "0.0,reset,seed 4000 mass 100 g",
            "0.0,reset,seed 4001 mass 100 g"
        ],
        "{events}"
    );
    // The first trial moved the box (here it lifts the 100 g box and
    // carries it about 15 cm; a heavier one slips and barely moves), the
    // second starts with it back at its start, bit for bit.
    let first_pose = |n: &str| {
        let text =
            std::fs::read_to_string(d.path().join(format!("x/trials/{n}/ticks.csv"))).unwrap();
        let rows: Vec<Vec<&str>> = text.lines().map(|l| l.split(',').collect()).collect();
        let col = |name: &str| rows[0].iter().position(|h| *h == name).unwrap();
        let cols = [col("object_x_mm"), col("object_y_mm"), col("object_z_mm")];
        let pose = |r: &[&str]| cols.map(|c| r[c].parse::<f64>().unwrap());
        (pose(&rows[1]), pose(rows.last().unwrap()))
    };
    let (start_1, end_1) = first_pose("001_k29");
    let (start_2, _) = first_pose("002_k29");
    assert_eq!(start_1, start_2);
    assert!(
        (0..3).any(|i| (end_1[i] - start_1[i]).abs() > 0.1),
        "the first trial did not move the box: {start_1:?} to {end_1:?}"
    );
}
