//! The host loop against a scripted rig (no physics, so this runs in a
//! hardware-only build too): a trial's frames follow `docs/rig-protocol.md`
//! (HELLO, ARM, HOLD commands while zeroing, every command twice, a safe
//! stop last), the pads' zero is the mean of the zeroing ticks' fresh
//! readings, the network gets Eq 12 of the zeroed pads, and a rig that falls
//! silent or goes SAFE aborts the trial.

use std::sync::atomic::AtomicBool;
use std::thread::JoinHandle;
use std::time::Duration;

use pnp::Variant;
use rig::link::{memory_pair, MemoryLink};
use rig::runner::{Mapper, FLAG_ZEROING};
use rig::{
    Body, Frame, Link, RigScene, RigTrial, Role, SeqTracker, SeqVerdict, Session, SessionId, Wire,
};

const SCALE: f64 = 10.0;
const GANTRY_MM: [f64; 3] = [1.5, -2.0, -30.0];

/// What the scripted rig does after its first `answer` commands.
#[derive(Clone, Copy)]
enum Then {
    /// Stops answering.
    Silence,
    /// Sends `SAFE,...,watchdog` of its own accord (and stops answering).
    GoSafe,
    /// As `GoSafe`, then a SAFE state answering the same command (as a
    /// legacy link does when a device fails while the host ticks).
    GoSafeThenSafeState,
}

/// The scripted rig's `n`-th state, answering command `ack`: one sample
/// averaged while armed, none once safe.
fn state(ack: u64, n: u64, status: rig::Status) -> Body {
    Body::State {
        ack,
        rig_time_s: 0.06 * n as f64,
        gantry_mm: GANTRY_MM,
        pressure_psi: pads(n),
        samples: u32::from(matches!(status, rig::Status::Armed)),
        status,
        object_mm: None,
        touch_n: None,
    }
}

/// The pad pressures the rig reports with its `n`-th state (1-based):
/// different every state, 0.05 psi more from state 15 on (after zeroing).
fn pads(n: u64) -> [f64; 4] {
    let lift = if n >= 15 { 0.05 } else { 0.0 };
    [
        0.0,
        1.5 + 0.001 * n as f64 + lift,
        1.6 + lift,
        1.7 - 0.0005 * n as f64 + lift,
    ]
}

/// A rig that answers HELLO, ARM and the first `answer` commands (one
/// state each, from the same gantry position), then does `then`. It ends at
/// the host's safe stop; returns every fresh frame it received and how many
/// duplicates it dropped.
fn scripted_rig(mut end: MemoryLink, answer: u64, then: Then) -> JoinHandle<(Vec<Frame>, u64)> {
    std::thread::spawn(move || {
        let (mut rx, mut got, mut tx_seq, mut states) = (SeqTracker::default(), Vec::new(), 0, 0);
        // The rig's half of the session, added to the host's (protocol version 2).
        let mut wire = Wire::default();
        let mut send = |end: &mut MemoryLink, wire: &Wire, body| {
            tx_seq += 1;
            end.send_line(&wire.encode(&Frame { seq: tx_seq, body }))
                .unwrap();
        };
        loop {
            let line = end.recv_line(Duration::from_secs(5)).unwrap();
            let s = wire
                .decode(&line.expect("the host went quiet without a safe stop"))
                .unwrap();
            wire.session = SessionId {
                host: s.session.host,
                rig: 7,
            };
            let f = s.frame;
            if rx.check(f.seq) != SeqVerdict::Fresh {
                continue;
            }
            got.push(f.clone());
            match f.body {
                Body::Hello { .. } => send(
                    &mut end,
                    &wire,
                    Body::Hello {
                        role: Role::Rig,
                        name: "scripted".into(),
                        version: "1".into(),
                        time_scale: SCALE,
                        lockstep_tick_s: None,
                    },
                ),
                Body::Rearm { .. } => send(
                    &mut end,
                    &wire,
                    Body::Event {
                        name: "armed".into(),
                        detail: String::new(),
                    },
                ),
                Body::Command { .. } if states < answer => {
                    states += 1;
                    send(&mut end, &wire, state(f.seq, states, rig::Status::Armed));
                    if states == answer && !matches!(then, Then::Silence) {
                        send(
                            &mut end,
                            &wire,
                            Body::SafeStop {
                                reason: "watchdog".into(),
                            },
                        );
                    }
                    if states == answer && matches!(then, Then::GoSafeThenSafeState) {
                        send(&mut end, &wire, state(f.seq, states, rig::Status::Safe));
                    }
                }
                Body::SafeStop { .. } => return (got, rx.duplicate),
                _ => {}
            }
        }
    })
}

fn run(answer: u64, then: Then) -> (rig::runner::TrialLog, RigTrial, Vec<Frame>, u64) {
    let (host, end) = memory_pair();
    let rig = scripted_rig(end, answer, then);
    let mut session = Session::open(host, SCALE).unwrap();
    assert_eq!(session.rig_name, "scripted");
    let mut trial = RigTrial::new(Variant::Modulated, RigScene::Hardware);
    trial.host.time_scale = SCALE;
    let log = rig::run_trial(&mut session, &trial, &AtomicBool::new(false)).unwrap();
    let (frames, duplicates) = rig.join().unwrap();
    (log, trial, frames, duplicates)
}

#[test]
fn a_trial_speaks_the_protocol_and_zeroes_the_pads() {
    let (log, trial, frames, duplicates) = run(40, Then::Silence);
    let h = &trial.host;

    // HELLO, ARM (zeroing, the virtual rig's reset), commands, a safe stop.
    assert!(matches!(
        frames[0].body,
        Body::Hello {
            role: Role::Host,
            ..
        }
    ));
    assert_eq!(
        frames[1].body,
        Body::Rearm {
            zero: true,
            reset_seed: Some(trial.seed),
            mass_g: Some(trial.mass_g)
        }
    );
    let last = frames.last().unwrap();
    assert!(
        matches!(&last.body, Body::SafeStop { reason } if reason.starts_with("watchdog: no valid state")),
        "{last:?}"
    );
    let commands: Vec<(u64, [f64; 3], f64, f64, u32)> = frames[2..frames.len() - 1]
        .iter()
        .map(|f| match f.body {
            Body::Command {
                gantry_mm,
                feed_mm_s,
                closure_mm,
                flags,
                ..
            } => (f.seq, gantry_mm, feed_mm_s, closure_mm, flags),
            ref b => panic!("not a command: {b:?}"),
        })
        .collect();
    assert!(commands.len() as u64 > 40);
    assert_eq!(
        duplicates,
        commands.len() as u64,
        "every command sent twice"
    );
    // Before any state, HOLD in place; then HOLD at the reported position.
    assert_eq!(commands[0].1, [0.0; 3]);
    assert_eq!((commands[0].2, commands[0].4), (0.0, FLAG_ZEROING));

    // The log: zeroing ticks (HOLD, no forces), then network ticks.
    let rows = &log.rows;
    let zeroing: Vec<_> = rows.iter().filter(|r| r.zeroing == 1).collect();
    assert!(!zeroing.is_empty() && zeroing.len() <= h.zero_ticks as usize);
    assert!(rows.iter().skip(zeroing.len()).all(|r| r.zeroing == 0));
    for r in &zeroing {
        assert_eq!(r.cmd_flags, FLAG_ZEROING);
        assert_eq!([r.cmd_x_mm, r.cmd_y_mm, r.cmd_z_mm], GANTRY_MM);
        assert_eq!(
            (r.cmd_closure_mm, r.force_1 + r.force_2 + r.force_3),
            (0.0, 0.0)
        );
    }
    // The zero is the mean of the fresh zeroing readings.
    let fresh: Vec<_> = zeroing.iter().filter(|r| r.fresh == 1).collect();
    let mean = |p: fn(&&&rig::runner::TickRow) -> f64| {
        fresh.iter().map(p).sum::<f64>() / fresh.len() as f64
    };
    let zero = [mean(|r| r.p1_psi), mean(|r| r.p2_psi), mean(|r| r.p3_psi)];
    assert_eq!(log.summary.zero_psi, zero);
    // The network gets Eq 12 of the zeroed pads; the commands are logged as sent.
    let mapper = Mapper::new(h, zero, 0.028);
    let sent: std::collections::HashMap<u64, _> = commands.iter().map(|c| (c.0, *c)).collect();
    for r in rows.iter().filter(|r| r.zeroing == 0) {
        let f = mapper.forces(&[r.p0_psi, r.p1_psi, r.p2_psi, r.p3_psi]);
        assert_eq!([r.force_1, r.force_2, r.force_3], f, "tick {}", r.tick);
        let c = sent[&r.cmd_seq];
        assert_eq!(
            (c.1, c.2, c.3, c.4),
            (
                [r.cmd_x_mm, r.cmd_y_mm, r.cmd_z_mm],
                r.cmd_feed_mm_s,
                r.cmd_closure_mm,
                0
            )
        );
    }
    assert!(
        rows.iter().any(|r| r.force_1 > 0.0),
        "the lifted pads give force"
    );

    // No object pose, so no score; the watchdog's abort and silence.
    let s = &log.summary;
    assert_eq!(s.success, None);
    assert_eq!(s.ticks, rows.len() as u64);
    assert!(
        s.aborted.as_deref().unwrap().starts_with("watchdog"),
        "{s:?}"
    );
    assert!(s.silent_s.unwrap() > h.state_timeout_s);
    assert_eq!((s.rig.as_str(), s.rig_version.as_str()), ("scripted", "1"));
}

#[test]
fn a_rig_that_goes_safe_of_its_own_accord_aborts_the_trial() {
    let (log, _, frames, _) = run(30, Then::GoSafe);
    let s = &log.summary;
    assert_eq!(
        s.aborted.as_deref(),
        Some("the rig went SAFE (watchdog)"),
        "{s:?}"
    );
    // The SAFE state that follows the safe stop in the same wait keeps
    // its reason.
    let (log, _, _, _) = run(30, Then::GoSafeThenSafeState);
    assert_eq!(
        log.summary.aborted.as_deref(),
        Some("the rig went SAFE (watchdog)"),
        "{:?}",
        log.summary
    );
    assert_eq!(s.silent_s, None);
    assert!(
        matches!(&frames.last().unwrap().body, Body::SafeStop { reason } if reason == "the rig went SAFE (watchdog)")
    );
}
