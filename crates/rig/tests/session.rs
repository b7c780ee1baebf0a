//! Protocol version 2 (`docs/rig-protocol.md` §2a, 4a, 4b): the MAC is
//! HMAC-SHA-256 (RFC 4231's vectors) truncated to 16 bytes, the document's
//! frame vectors are what the encoder writes, key files are checked; the
//! rig's gate binds a session to the host it answered, refuses others
//! ("rig busy with host A since T", a key, a protocol version) and counts
//! their frames as foreign, frees the rig only once the session is SAFE
//! and quiet, and drops replayed frames of an old session; the host stops
//! on a version-1 rig and on a key refusal, naming it.

use std::time::Duration;

use rig::gate::{Admit, Gate};
use rig::link::memory_pair;
use rig::wire::{hex, hmac_sha256, Key, SessionId, Wire};
use rig::{Body, Frame, Link, MacFault, Role, Session};

const DOC_KEY: &[u8] = b"0123456789abcdef0123456789abcdef";
const DOC_SESSION: SessionId = SessionId {
    host: 0x0123_4567_89AB_CDEF,
    rig: 0xA5,
};

fn key(bytes: &[u8]) -> Option<Key> {
    Some(Key::new(bytes.to_vec()).unwrap())
}

fn hello(seq: u64, role: Role) -> Frame {
    Frame {
        seq,
        body: Body::Hello {
            role,
            name: "snsgrasp".into(),
            version: "0.1.0".into(),
            time_scale: 1.0,
            lockstep_tick_s: None,
        },
    }
}

fn safe(seq: u64) -> Frame {
    Frame {
        seq,
        body: Body::SafeStop {
            reason: "intruder".into(),
        },
    }
}

fn cmd(seq: u64) -> Frame {
    Frame {
        seq,
        body: Body::Command {
            gantry_mm: [-6.4, 0.0, -150.25],
            feed_mm_s: 50.0,
            closure_mm: 12.5,
            pad_psi: 2.5,
            flags: 0,
        },
    }
}

fn text(line: &[u8]) -> String {
    String::from_utf8_lossy(line).trim_end().to_string()
}

#[test]
fn hmac_sha256_matches_rfc_4231_and_the_mac_keeps_its_first_16_bytes() {
    let case1 = hmac_sha256(&[0x0b; 20], b"Hi There");
    assert_eq!(
        hex(&case1),
        "B0344C61D8DB38535CA8AFCEAF0BF12B881DC200C9833DA726E9376C2E32CFF7"
    );
    let case2 = hmac_sha256(b"Jefe", b"what do ya want for nothing?");
    assert_eq!(
        hex(&case2),
        "5BDCC146BF60754E6A042426089575C75A003F089D2739839DEC58B964EC3843"
    );
    let k = Key::new(DOC_KEY.to_vec()).unwrap();
    let full = k.hmac_sha256(b"SAFE,1,x;2;");
    assert_eq!(k.mac(b"SAFE,1,x;2;")[..], full[..16]);
    // The document states both vectors.
    let doc = include_str!("../../../docs/rig-protocol.md");
    assert!(doc.contains(&hex(&case1)) && doc.contains(&hex(&case2)));
}

/// The frames of the document's vectors, in its order.
fn doc_frames() -> Vec<(Frame, SessionId)> {
    let host_half = SessionId {
        rig: 0,
        ..DOC_SESSION
    };
    vec![
        (hello(1, Role::Host), host_half),
        (cmd(42), DOC_SESSION),
        (safe(43), DOC_SESSION),
    ]
}

#[test]
fn the_documents_frame_vectors_are_what_the_encoder_writes() {
    let doc = include_str!("../../../docs/rig-protocol.md");
    let mut missing = Vec::new();
    for (f, session) in doc_frames() {
        let keyed = Wire::new(key(DOC_KEY), session).encode(&f);
        let plain = Wire::new(None, session).encode(&f);
        for line in [&plain, &keyed] {
            let t = text(line);
            if !doc.lines().any(|l| l == t) {
                missing.push(t);
            }
        }
        let back = Wire::new(key(DOC_KEY), session).decode(&keyed).unwrap();
        assert_eq!((back.frame, back.session), (f, session));
    }
    assert!(
        missing.is_empty(),
        "the document lacks the vectors\n{}",
        missing.join("\n")
    );
    // The example of §2 (no key) decodes, and its version-1 form too.
    let example = doc
        .lines()
        .find(|l| l.starts_with("$CMD,42") && l.contains(";2;"))
        .expect("the example command");
    let line = format!("{}\n", example.trim_end_matches("\\n"));
    let s = Wire::default().decode(line.as_bytes()).unwrap();
    assert_eq!((s.frame, s.session), (cmd(42), DOC_SESSION));
}

#[test]
fn key_files_missing_empty_or_short_are_refused_naming_the_file() {
    let d = tempfile::tempdir().unwrap();
    let missing = d.path().join("absent.key");
    let empty = d.path().join("empty.key");
    let short = d.path().join("short.key");
    let good = d.path().join("good.key");
    std::fs::write(&empty, b"").unwrap();
    std::fs::write(&short, b"0123456789").unwrap();
    std::fs::write(&good, DOC_KEY).unwrap();
    for (p, needle) in [
        (&missing, "cannot read the key file"),
        (&empty, "the key file is empty"),
        (&short, "the key is 10 bytes; give at least 16"),
    ] {
        let e = Key::read(p).unwrap_err().to_string();
        assert!(e.contains(&p.display().to_string()), "{e}");
        assert!(e.contains("--key") && e.contains(needle), "{e}");
    }
    assert_eq!(Key::read(&good).unwrap(), key(DOC_KEY).unwrap());
}

/// A host's wire with host half `h`, before the rig answered.
fn host_wire(k: Option<Key>, h: u64) -> Wire {
    Wire::new(k, SessionId { host: h, rig: 0 })
}

/// Claims `gate` for a host at `from` with half `h`; returns its wire, now
/// naming the whole session.
fn claim(gate: &mut Gate, k: Option<Key>, h: u64, from: &str) -> Wire {
    let mut w = host_wire(k, h);
    match gate.admit(&w.encode(&hello(1, Role::Host)), Some(from.into()), false) {
        Admit::Act { claimed: true, .. } => {}
        other => panic!("not claimed: {other:?}"),
    }
    w.session = gate.bound().unwrap().session;
    assert_eq!(w.session.host, h);
    assert_ne!(w.session.rig, 0);
    w
}

/// The refusal's detail, decoded by the refused sender's wire.
fn refusal(a: &Admit, by: &Wire) -> Option<String> {
    let Admit::Foreign { refusal, .. } = a else {
        panic!("not foreign: {a:?}");
    };
    let (_, line) = refusal.as_ref()?;
    match by.open(line).unwrap().frame.body {
        Body::Event { name, detail } if name == "refused" => Some(detail),
        other => panic!("not a refusal: {other:?}"),
    }
}

fn acted(a: &Admit) -> bool {
    matches!(a, Admit::Act { claimed: false, .. })
}

#[test]
fn a_bound_rig_refuses_another_host_and_counts_its_frames_as_foreign() {
    let mut gate = Gate::new(None, 1.0);
    let a = claim(&mut gate, None, 1, "127.0.0.1:1000");
    let intruder = host_wire(None, 2);
    let b = Some("127.0.0.1:2000".to_string());
    let r = gate.admit(&intruder.encode(&hello(1, Role::Host)), b.clone(), false);
    let detail = refusal(&r, &intruder).expect("a refusal");
    assert!(
        detail.starts_with("busy: rig busy with host 127.0.0.1:1000 (snsgrasp 0.1.0) since "),
        "{detail}"
    );
    let Admit::Foreign { log, .. } = &r else {
        unreachable!()
    };
    assert!(log.as_deref().unwrap().contains("rig busy"), "{log:?}");
    // The session's own identifier from another address, another host half
    // at the session's address, an old rig half: all foreign, none refused.
    let at_a = Some("127.0.0.1:1000".to_string());
    let forged = Wire::new(None, a.session);
    let other_half = Wire::new(
        None,
        SessionId {
            host: 3,
            ..a.session
        },
    );
    let old_rig = Wire::new(
        None,
        SessionId {
            rig: a.session.rig ^ 1,
            ..a.session
        },
    );
    for (w, from) in [
        (&forged, b.clone()),
        (&other_half, at_a.clone()),
        (&old_rig, at_a.clone()),
    ] {
        for f in [safe(5), cmd(6), hello(7, Role::Host)] {
            let r = gate.admit(&w.encode(&f), from.clone(), true);
            assert!(matches!(r, Admit::Foreign { refusal: None, .. }), "{r:?}");
        }
    }
    assert_eq!(gate.foreign, 1 + 9);
    // The session's frames, and its repeated HELLO, are acted on.
    assert!(acted(&gate.admit(&a.encode(&cmd(2)), at_a.clone(), true)));
    let retry = host_wire(None, 1).encode(&hello(3, Role::Host));
    assert!(acted(&gate.admit(&retry, at_a, true)));
    // All but the first foreign frame wait for the next event (1 s).
    let log = gate.take_log().unwrap();
    assert!(log.starts_with("9 foreign frames dropped"), "{log}");
    assert!(log.ends_with("; 10 in all"), "{log}");
    assert!(gate.take_log().is_none());
}

#[test]
fn a_session_frees_the_rig_only_when_it_is_safe_and_quiet_for_the_hold() {
    // At time scale 100 the 1 s hold is 10 ms of wall clock.
    let mut gate = Gate::new(None, 100.0);
    let a = claim(&mut gate, None, 1, "127.0.0.1:1000");
    let b = host_wire(None, 2);
    let from_b = Some("127.0.0.1:2000".to_string());
    std::thread::sleep(Duration::from_millis(30));
    // Armed: live however long it has been quiet.
    let r = gate.admit(&b.encode(&hello(1, Role::Host)), from_b.clone(), true);
    assert!(refusal(&r, &b).unwrap().starts_with("busy"));
    // SAFE, but a frame of the session has just arrived.
    assert!(acted(&gate.admit(
        &a.encode(&safe(3)),
        Some("127.0.0.1:1000".into()),
        false
    )));
    std::thread::sleep(Duration::from_millis(150));
    let r = gate.admit(&b.encode(&hello(2, Role::Host)), from_b.clone(), false);
    assert!(matches!(r, Admit::Act { claimed: true, .. }), "{r:?}");
    assert_eq!(gate.bound().unwrap().address, from_b);
    // The old host's frames are now foreign.
    let r = gate.admit(&a.encode(&cmd(4)), Some("127.0.0.1:1000".into()), false);
    assert!(matches!(r, Admit::Foreign { .. }), "{r:?}");
}

#[test]
fn with_a_key_frames_without_its_mac_are_foreign_and_the_sender_is_told_why() {
    let k = b"the rig's key, 32 bytes long....";
    let mut gate = Gate::new(key(k), 1.0);
    let a = claim(&mut gate, key(k), 1, "127.0.0.1:1000");
    let at_a = Some("127.0.0.1:1000".to_string());
    let cases = [
        (
            host_wire(key(b"another key of 32 bytes, not it!"), 2),
            "key: wrong MAC",
        ),
        (host_wire(None, 2), "key: this rig requires a key"),
    ];
    for (w, needle) in &cases {
        let r = gate.admit(&w.encode(&hello(1, Role::Host)), Some("x:1".into()), false);
        let d = refusal(&r, &Wire::new(None, w.session)).expect("refused");
        assert!(d.starts_with(needle), "{d}");
        assert!(d.contains("also rig busy with host 127.0.0.1:1000"), "{d}");
        std::thread::sleep(Duration::from_millis(110));
    }
    // The session's own identifier and address with a wrong MAC: foreign.
    let forged = Wire::new(key(b"another key of 32 bytes, not it!"), a.session);
    let r = gate.admit(&forged.encode(&cmd(2)), at_a.clone(), true);
    assert!(matches!(r, Admit::Foreign { refusal: None, .. }), "{r:?}");
    assert!(acted(&gate.admit(&a.encode(&cmd(3)), at_a, true)));
    // A rig without a key tells a keyed host so.
    let mut plain = Gate::new(None, 1.0);
    let w = host_wire(key(k), 5);
    let r = plain.admit(&w.encode(&hello(1, Role::Host)), None, false);
    let d = refusal(&r, &Wire::new(key(k), w.session)).unwrap();
    assert!(d.starts_with("key: this rig has no key"), "{d}");
    assert!(plain.bound().is_none());
}

#[test]
fn frames_recorded_in_an_old_session_do_not_replay_into_a_new_one() {
    let k = b"the rig's key, 32 bytes long....";
    let mut gate = Gate::new(key(k), 100.0);
    let old = claim(&mut gate, key(k), 1, "127.0.0.1:1000");
    let hello_line = host_wire(key(k), 1).encode(&hello(1, Role::Host));
    let recorded: Vec<Vec<u8>> = (2..6).map(|s| old.encode(&cmd(s))).collect();
    std::thread::sleep(Duration::from_millis(30));
    claim(&mut gate, key(k), 2, "127.0.0.1:2000");
    std::thread::sleep(Duration::from_millis(30));
    // The recorded HELLO, replayed from the old address, claims a new
    // session (the rig is free)...
    let from = Some("127.0.0.1:1000".to_string());
    let r = gate.admit(&hello_line, from.clone(), false);
    assert!(matches!(r, Admit::Act { claimed: true, .. }), "{r:?}");
    assert_ne!(gate.bound().unwrap().session.rig, old.session.rig);
    // ...in which the recorded commands, MAC and all, are foreign.
    for line in &recorded {
        let r = gate.admit(line, from.clone(), true);
        assert!(matches!(r, Admit::Foreign { .. }), "{r:?}");
    }
}

#[test]
fn a_version_1_hosts_hello_is_refused_in_version_1_layout() {
    let mut gate = Gate::new(None, 1.0);
    let v1 = rig::encode(&hello(1, Role::Host));
    let r = gate.admit(&v1, Some("127.0.0.1:3000".into()), false);
    let Admit::Foreign {
        refusal: Some((to, line)),
        log,
    } = r
    else {
        panic!("{r:?}")
    };
    assert_eq!(to.as_deref(), Some("127.0.0.1:3000"));
    assert!(log.unwrap().contains("of protocol version 1"));
    let f = rig::decode(&line).expect("a version-1 line");
    let Body::Event { name, detail } = f.body else {
        panic!("{f:?}")
    };
    assert_eq!(name, "refused");
    assert!(
        detail.contains("this rig speaks protocol version 2"),
        "{detail}"
    );
    assert!(gate.bound().is_none());
    // A version-1 decoder drops every version-2 line.
    assert!(rig::decode(&Wire::default().encode(&hello(1, Role::Host))).is_err());
}

#[test]
fn the_host_stops_on_a_version_1_rig_and_on_a_key_refusal() {
    // A version-1 rig: it answers in version 1's layout.
    let (host, mut end) = memory_pair();
    let rig = std::thread::spawn(move || {
        let _ = end.recv_line(Duration::from_secs(5));
        end.send(&hello(1, Role::Rig)).unwrap();
        end
    });
    let e = Session::open(host, 1.0).err().expect("refused");
    assert!(
        e.to_string()
            .contains("the rig speaks protocol version 1; this host speaks version 2"),
        "{e}"
    );
    drop(rig.join());
    // A keyed rig and a host without the key.
    let (host, mut end) = memory_pair();
    let rig = std::thread::spawn(move || {
        let mut gate = Gate::new(key(b"the rig's key, 32 bytes long...."), 1.0);
        let line = end.recv_line(Duration::from_secs(5)).unwrap().unwrap();
        if let Admit::Foreign {
            refusal: Some((_, r)),
            ..
        } = gate.admit(&line, None, false)
        {
            end.send_line(&r).unwrap();
        }
        end
    });
    let e = Session::open_keyed(host, 1.0, None, None)
        .err()
        .expect("refused");
    assert!(
        e.to_string()
            .contains("the rig refused this host: key: this rig requires a key"),
        "{e}"
    );
    drop(rig.join());
}

#[test]
fn a_mac_fault_is_named() {
    let w = Wire::new(key(DOC_KEY), DOC_SESSION);
    let line = Wire::new(None, DOC_SESSION).encode(&cmd(1));
    let e = w.decode(&line).unwrap_err();
    assert_eq!(e, rig::DecodeError::Mac(MacFault::Missing));
    assert!(e.to_string().contains("missing"), "{e}");
}
