//! The fault wrapper's pattern is a function of the seed alone: the same
//! seed over two links driven in different interleavings and timings drops,
//! corrupts and delays the same frames (by direction, type, number and
//! copy) and delivers the same bytes; another seed gives another pattern;
//! every recorded fault is the one `FaultParams::fate` names.

use std::time::Duration;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rig::link::{memory_pair, Direction, FaultCounts, FaultLink, FaultParams, FrameKey, Link};
use rig::{encode, Body, Frame, Role, Status};

const LAST: u64 = 150;

fn line(seq: u64, body: Body) -> Vec<u8> {
    encode(&Frame { seq, body })
}

/// What a host sends: hello, arm, every command twice (same number, as the
/// host does), a safe stop.
fn host_lines() -> Vec<Vec<u8>> {
    let mut v = vec![
        line(
            1,
            Body::Hello {
                role: Role::Host,
                name: "snsgrasp".into(),
                version: "0.1.0".into(),
                time_scale: 1.0,
                lockstep_tick_s: None,
            },
        ),
        line(
            2,
            Body::Rearm {
                zero: true,
                reset_seed: None,
                mass_g: None,
            },
        ),
    ];
    for seq in 3..LAST {
        let l = line(
            seq,
            Body::Command {
                gantry_mm: [seq as f64, -1.5, -20.0],
                feed_mm_s: 50.0,
                closure_mm: 0.25 * seq as f64,
                pad_psi: 2.5,
                flags: 0,
            },
        );
        v.push(l.clone());
        v.push(l);
    }
    v.push(line(
        LAST,
        Body::SafeStop {
            reason: "done".into(),
        },
    ));
    v
}

/// What a rig answers: hello, the armed event, one state per command.
fn rig_lines() -> Vec<Vec<u8>> {
    let mut v = vec![
        line(
            1,
            Body::Hello {
                role: Role::Rig,
                name: "virtual-hardware".into(),
                version: "0.1.0".into(),
                time_scale: 1.0,
                lockstep_tick_s: None,
            },
        ),
        line(
            2,
            Body::Event {
                name: "armed".into(),
                detail: String::new(),
            },
        ),
    ];
    for seq in 3..=LAST {
        v.push(line(
            seq,
            Body::State {
                ack: seq,
                rig_time_s: 0.06 * seq as f64,
                gantry_mm: [0.5 * seq as f64, 0.0, -10.0],
                pressure_psi: [0.1, 1.5, 1.5001, 1.4999],
                samples: 14,
                status: Status::Armed,
                object_mm: None,
                touch_n: None,
            },
        ));
    }
    v
}

/// What one drive of a link produced: both directions' records and the
/// lines delivered each way, in a comparable (sorted) form.
#[derive(Debug, PartialEq)]
struct Outcome {
    sent: FaultCounts,
    received: FaultCounts,
    delivered_to_rig: Vec<Vec<u8>>,
    delivered_to_host: Vec<Vec<u8>>,
}

fn sorted(mut c: FaultCounts) -> FaultCounts {
    assert!(c.held_seqs.is_empty(), "all delayed frames delivered");
    c.dropped_seqs.sort_unstable();
    c.corrupted_seqs.sort_unstable();
    c.delayed_seqs.sort_unstable();
    c.frames
        .sort_by(|a, b| (&a.kind, a.seq, a.copy).cmp(&(&b.kind, b.seq, b.copy)));
    c
}

/// Receives on `l` until nothing has come for `quiet` polls of 5 ms.
fn drain<L: Link>(l: &mut L, out: &mut Vec<Vec<u8>>, quiet: u32) {
    let mut idle = 0;
    while idle < quiet {
        match l.recv_line(Duration::from_millis(5)).unwrap() {
            Some(x) => {
                idle = 0;
                out.push(x);
            }
            None => idle += 1,
        }
    }
}

/// All host lines sent first, then all rig lines, one thread, delays of 20 ms.
fn drive_in_order(params: FaultParams) -> Outcome {
    let (host, mut rig) = memory_pair();
    let mut host = FaultLink::new(host, params, 1.0);
    let stats = host.stats();
    for l in host_lines() {
        host.send_line(&l).unwrap();
    }
    for l in rig_lines() {
        rig.send_line(&l).unwrap();
    }
    let (mut to_host, mut to_rig) = (Vec::new(), Vec::new());
    // Receiving also releases the held sends.
    drain(&mut host, &mut to_host, 10);
    drain(&mut rig, &mut to_rig, 2);
    finish(stats, to_rig, to_host)
}

/// The rig on its own thread answering as it goes, both sides pausing at
/// random, the host alternating sends and receives at random; delays of
/// 10 ms (another time scale).
fn drive_interleaved(params: FaultParams, jitter_seed: u64) -> Outcome {
    let (host, mut rig) = memory_pair();
    let mut host = FaultLink::new(host, params, 2.0);
    let stats = host.stats();
    let rig_thread = std::thread::spawn(move || {
        let mut rng = ChaCha8Rng::seed_from_u64(jitter_seed ^ 0xa5a5);
        let mut got = Vec::new();
        for l in rig_lines() {
            std::thread::sleep(Duration::from_micros(rng.next_u64() % 400));
            rig.send_line(&l).unwrap();
            if let Some(x) = rig
                .recv_line(Duration::from_micros(rng.next_u64() % 300))
                .unwrap()
            {
                got.push(x);
            }
        }
        drain(&mut rig, &mut got, 20);
        got
    });
    let mut rng = ChaCha8Rng::seed_from_u64(jitter_seed);
    let mut to_host = Vec::new();
    let mut pending = host_lines().into_iter().peekable();
    while pending.peek().is_some() {
        if rng.next_u64() % 3 == 0 {
            if let Some(x) = host
                .recv_line(Duration::from_micros(rng.next_u64() % 500))
                .unwrap()
            {
                to_host.push(x);
            }
        } else if let Some(l) = pending.next() {
            host.send_line(&l).unwrap();
        }
    }
    drain(&mut host, &mut to_host, 10);
    let to_rig = rig_thread.join().unwrap();
    finish(stats, to_rig, to_host)
}

fn finish(
    stats: std::sync::Arc<std::sync::Mutex<rig::link::FaultStats>>,
    mut to_rig: Vec<Vec<u8>>,
    mut to_host: Vec<Vec<u8>>,
) -> Outcome {
    let s = stats.lock().unwrap().clone();
    to_rig.sort();
    to_host.sort();
    Outcome {
        sent: sorted(s.sent),
        received: sorted(s.received),
        delivered_to_rig: to_rig,
        delivered_to_host: to_host,
    }
}

fn params(seed: u64) -> FaultParams {
    FaultParams {
        drop: 0.2,
        corrupt: 0.05,
        delayed: 0.1,
        delay_s: 0.02,
        seed,
    }
}

#[test]
fn the_fault_pattern_is_a_function_of_the_seed_only() {
    let a = drive_in_order(params(7));
    let b = drive_interleaved(params(7), 1);
    let c = drive_interleaved(params(7), 2);
    assert_eq!(a, b, "same seed, other interleaving");
    assert_eq!(a, c, "same seed, other timing");
    // The pattern has every kind of fault, on both directions and on
    // commands' second copies.
    for counts in [&a.sent, &a.received] {
        assert!(counts.dropped_seqs.len() > 20, "{counts:?}");
        assert!(!counts.corrupted_seqs.is_empty(), "{counts:?}");
        assert!(!counts.delayed_seqs.is_empty(), "{counts:?}");
    }
    assert!(a.sent.frames.iter().any(|f| f.kind == "CMD" && f.copy == 1));
    // What was delivered: everything not dropped, some of it corrupted.
    assert_eq!(
        a.delivered_to_rig.len() as u64,
        a.sent.passed,
        "every passed frame arrives"
    );
    assert_eq!(
        a.sent.passed + a.sent.dropped_seqs.len() as u64,
        host_lines().len() as u64
    );
    let d = drive_in_order(params(8));
    assert_ne!(a.sent, d.sent, "another seed, other faults");
    assert_ne!(a.received, d.received, "another seed, other faults");
}

#[test]
fn every_recorded_fault_is_the_fate_of_its_frame() {
    let p = params(7);
    let o = drive_in_order(p);
    for (dir, lines, counts) in [
        (Direction::Sent, host_lines(), &o.sent),
        (Direction::Received, rig_lines(), &o.received),
    ] {
        // Each line's copy index: how many times its key came before.
        let mut seen = std::collections::HashMap::new();
        let mut expected = Vec::new();
        for l in &lines {
            let key = FrameKey::of_line(l);
            let copy = seen.entry(key).or_insert(0u64);
            let fate = p.fate(dir, &key, *copy, l.len());
            if fate.faulty() {
                expected.push((key.kind().to_string(), key.seq, *copy, fate));
            }
            *copy += 1;
        }
        let recorded: Vec<_> = counts
            .frames
            .iter()
            .map(|f| {
                (
                    f.kind.clone(),
                    f.seq,
                    f.copy,
                    rig::Fate {
                        dropped: f.dropped,
                        corrupt_bit: f.corrupt_bit,
                        delayed: f.delayed,
                    },
                )
            })
            .collect();
        expected.sort_by(|a, b| (&a.0, a.1, a.2).cmp(&(&b.0, b.1, b.2)));
        assert_eq!(recorded, expected, "{dir:?}");
    }
}

#[test]
fn frames_are_keyed_by_type_and_number_and_garbage_by_its_bytes() {
    let l = &host_lines()[4];
    let k = FrameKey::of_line(l);
    assert_eq!((k.kind(), k.seq, k.record_seq()), ("CMD", 4, 4));
    assert_eq!(Some(k), FrameKey::new("CMD", 4));
    let g = FrameKey::of_line(b"$CMD,x4,1*00000000\n");
    assert_eq!((g.kind(), g.record_seq()), ("?", 0));
    assert_eq!(g, FrameKey::of_line(b"$CMD,x4,1*00000000\n"));
    assert_ne!(g, FrameKey::of_line(b"$CMD,x5,1*00000000\n"));
    assert_eq!(FrameKey::new("cmd", 1), None);
    assert_eq!(FrameKey::new("TOOLONGX", 1), None);
    // A frame's fate does not depend on its bytes, only the flipped bit's range.
    let p = params(3);
    let f = |len| p.fate(Direction::Sent, &k, 0, len);
    assert_eq!(f(40).dropped, f(90).dropped);
    assert_eq!(f(40).delayed, f(90).delayed);
}
