//! The rig protocol: frames round-trip bit for bit, every single-bit flip of
//! an encoded frame is refused, the reader resynchronises on the next
//! newline, sequence numbers sort fresh/stale/duplicate/lost, and the links
//! (memory, UDP, serial over a pseudo-terminal pair, the fault wrapper)
//! carry frames.

use std::time::Duration;

use proptest::prelude::*;
use rig::frame::{LineReader, SeqTracker, SeqVerdict};
use rig::link::{memory_pair, FaultLink, FaultParams, Link, Received, UdpLink};
use rig::{decode, encode, Body, Frame, Role, Status};

fn finite() -> impl Strategy<Value = f64> {
    prop_oneof![
        -1e6f64..1e6,
        any::<f64>().prop_filter("finite", |x| x.is_finite()),
        Just(0.0),
        Just(-0.0),
        Just(1e-300),
    ]
}

fn text() -> impl Strategy<Value = String> {
    "[A-Za-z0-9 ._:=/+()%-]{0,24}"
}

fn body() -> impl Strategy<Value = Body> {
    prop_oneof![
        (
            text(),
            text(),
            0.01f64..100.0,
            any::<bool>(),
            proptest::option::of(0.001f64..10.0)
        )
            .prop_map(|(name, version, time_scale, host, lockstep_tick_s)| {
                Body::Hello {
                    role: if host { Role::Host } else { Role::Rig },
                    name,
                    version,
                    time_scale,
                    lockstep_tick_s,
                }
            }),
        (
            [finite(), finite(), finite()],
            finite(),
            finite(),
            finite(),
            any::<u32>()
        )
            .prop_map(
                |(gantry_mm, feed_mm_s, closure_mm, pad_psi, flags)| Body::Command {
                    gantry_mm,
                    feed_mm_s,
                    closure_mm,
                    pad_psi,
                    flags
                }
            ),
        (
            any::<u64>(),
            finite(),
            [finite(), finite(), finite()],
            [finite(), finite(), finite(), finite()],
            any::<u32>(),
            any::<bool>(),
            proptest::option::of([finite(), finite(), finite()])
        )
            .prop_map(
                |(ack, rig_time_s, gantry_mm, pressure_psi, samples, safe, object_mm)| {
                    Body::State {
                        ack,
                        rig_time_s,
                        gantry_mm,
                        pressure_psi,
                        samples,
                        status: if safe { Status::Safe } else { Status::Armed },
                        object_mm,
                        touch_n: None,
                    }
                }
            ),
        text().prop_map(|reason| Body::SafeStop { reason }),
        (
            any::<bool>(),
            proptest::option::of(any::<u64>()),
            proptest::option::of(finite())
        )
            .prop_map(|(zero, reset_seed, mass_g)| Body::Rearm {
                zero,
                reset_seed,
                mass_g
            }),
        (text(), text()).prop_map(|(name, detail)| Body::Event { name, detail }),
    ]
}

fn frame() -> impl Strategy<Value = Frame> {
    (any::<u64>(), body()).prop_map(|(seq, body)| Frame { seq, body })
}

/// Equality of frames by the bits of their numbers (so -0.0 != 0.0).
fn same_bits(a: &Frame, b: &Frame) -> bool {
    format!("{a:?}") == format!("{b:?}") && encode(a) == encode(b)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn encode_decode_round_trips_bit_for_bit(f in frame()) {
        let line = encode(&f);
        prop_assert!(line.is_ascii());
        prop_assert_eq!(line.iter().filter(|&&c| c == b'\n').count(), 1);
        let back = decode(&line).unwrap();
        prop_assert!(same_bits(&f, &back), "{:?} -> {:?}", f, back);
        if let (Body::Command { gantry_mm: a, .. }, Body::Command { gantry_mm: b, .. }) = (&f.body, &back.body) {
            for (x, y) in a.iter().zip(b) {
                prop_assert_eq!(x.to_bits(), y.to_bits());
            }
        }
    }

    #[test]
    fn every_single_bit_flip_is_refused(f in frame()) {
        let line = encode(&f);
        for bit in 0..line.len() * 8 {
            let bad = rig::link::flip_bit(&line, bit);
            prop_assert!(decode(&bad).is_err(), "flip of bit {} accepted: {:?}", bit, String::from_utf8_lossy(&bad));
        }
    }
}

fn state(seq: u64, ack: u64) -> Frame {
    Frame {
        seq,
        body: Body::State {
            ack,
            rig_time_s: 0.25,
            gantry_mm: [1.0, -2.5, -315.0],
            pressure_psi: [3.0, 2.5, 2.5023, 2.5046],
            samples: 14,
            status: Status::Armed,
            object_mm: None,
            touch_n: None,
        },
    }
}

#[test]
fn text_fields_are_sanitised_not_injected() {
    // A comma or star in a reason would otherwise add a field or end the frame.
    let f = Frame {
        seq: 3,
        body: Body::SafeStop {
            reason: "a,b*c\n$d".into(),
        },
    };
    let back = decode(&encode(&f)).unwrap();
    assert_eq!(
        back.body,
        Body::SafeStop {
            reason: "a_b_c__d".into()
        }
    );
}

#[test]
fn decoder_refuses_lowercase_crc_extra_fields_and_nonfinite_numbers() {
    let line = encode(&state(1, 0));
    let text = String::from_utf8(line.clone()).unwrap();
    let lower = text
        .to_lowercase()
        .replace("$state", "$STATE")
        .replace("armed", "ARMED");
    assert!(decode(lower.as_bytes()).is_err(), "{lower}");
    // A valid CRC over a payload with one more field.
    let forge =
        |payload: &str| format!("${payload}*{:08X}\n", rig::frame::crc32(payload.as_bytes()));
    assert!(decode(forge("SAFE,1,x").as_bytes()).is_ok());
    assert!(decode(forge("SAFE,1,x,y").as_bytes()).is_err());
    assert!(decode(forge("CMD,1,0,0,NaN,50,0,2.5,0").as_bytes()).is_err());
    assert!(decode(forge("CMD,1,0,0,inf,50,0,2.5,0").as_bytes()).is_err());
    assert!(decode(forge("CMD,1,0,0,0,50,0,2.5,-1").as_bytes()).is_err());
    assert!(decode(forge("CMD,-1,0,0,0,50,0,2.5,0").as_bytes()).is_err());
    assert!(decode(forge("NOPE,1").as_bytes()).is_err());
}

#[test]
fn reader_resynchronises_on_the_next_newline() {
    let good = encode(&state(7, 3));
    let mut stream = b"garbage without end".to_vec();
    stream.extend_from_slice(&[b'x'; 600]);
    stream.push(b'\n');
    stream.extend_from_slice(&good);
    stream.extend_from_slice(b"$STATE,half");
    stream.push(b'\n');
    stream.extend_from_slice(&good);
    let mut r = LineReader::default();
    // Fed in odd-sized chunks, as a serial port delivers them.
    let mut lines = Vec::new();
    for chunk in stream.chunks(7) {
        lines.extend(r.push(chunk));
    }
    assert_eq!(r.overlong, 1, "the 600-byte line is dropped whole");
    let decoded: Vec<bool> = lines.iter().map(|l| decode(l).is_ok()).collect();
    assert_eq!(decoded, vec![true, false, true]);
}

#[test]
fn sequence_tracker_counts_stale_duplicate_and_lost() {
    let mut t = SeqTracker::default();
    let v: Vec<SeqVerdict> = [1, 2, 5, 5, 3, 6, 2].iter().map(|&s| t.check(s)).collect();
    use SeqVerdict::*;
    assert_eq!(
        v,
        vec![Fresh, Fresh, Fresh, Duplicate, Stale, Fresh, Duplicate]
    );
    // 4 never arrived; 3 arrived late (stale, not lost).
    assert_eq!(t.lost(), 1);
    assert_eq!((t.fresh, t.stale, t.duplicate), (4, 1, 2));
}

fn recv_frame(l: &mut dyn Link) -> Frame {
    for _ in 0..50 {
        if let Received::Frame(f) = l.recv(Duration::from_millis(100)).unwrap() {
            return f;
        }
    }
    panic!("no frame on {}", l.describe());
}

#[test]
fn memory_and_udp_links_carry_frames_both_ways() {
    let (mut a, mut b) = memory_pair();
    a.send(&state(1, 0)).unwrap();
    assert_eq!(recv_frame(&mut b), state(1, 0));
    b.send(&state(2, 1)).unwrap();
    assert_eq!(recv_frame(&mut a), state(2, 1));
    assert_eq!(a.recv(Duration::from_millis(5)).unwrap(), Received::Timeout);

    let mut server = UdpLink::listen("127.0.0.1:0").unwrap();
    let port = server.local_addr().unwrap().port();
    let mut client = UdpLink::connect(&format!("127.0.0.1:{port}")).unwrap();
    client.send(&state(1, 0)).unwrap();
    assert_eq!(recv_frame(&mut server), state(1, 0));
    // The server answers the first address it heard from.
    server.send(&state(9, 1)).unwrap();
    assert_eq!(recv_frame(&mut client), state(9, 1));
}

#[cfg(unix)]
#[test]
fn serial_link_over_a_pseudo_terminal_pair() {
    use rig::link::SerialLink;
    use serialport::SerialPort;
    let (master, slave) = serialport::TTYPort::pair().expect("a pty pair");
    let slave_name = slave.name().unwrap_or_default();
    let mut host = SerialLink::from_port(Box::new(master), "pty master".into());
    let mut dev = SerialLink::from_port(Box::new(slave), format!("pty {slave_name}"));
    for i in 1..=20 {
        host.send(&state(i, i - 1)).unwrap();
    }
    for i in 1..=20 {
        assert_eq!(recv_frame(&mut dev), state(i, i - 1));
    }
    dev.send(&state(100, 20)).unwrap();
    assert_eq!(recv_frame(&mut host), state(100, 20));
}

#[cfg(unix)]
#[test]
fn serial_port_that_does_not_exist_is_refused_by_name() {
    let e = rig::link::SerialLink::open("/dev/does-not-exist-rig", 115_200)
        .err()
        .expect("refused");
    assert!(e.to_string().contains("/dev/does-not-exist-rig"), "{e}");
}

#[test]
fn fault_link_counts_equal_what_the_receiver_sees() {
    let (mut a, b) = memory_pair();
    let params = FaultParams {
        drop: 0.2,
        corrupt: 0.05,
        delayed: 0.1,
        delay_s: 0.02,
        seed: 11,
    };
    let mut b = FaultLink::new(b, params, 1.0);
    let stats = b.stats();
    let n = 400u64;
    for i in 1..=n {
        a.send(&state(i, 0)).unwrap();
    }
    let mut t = SeqTracker::default();
    let mut idle = 0;
    while idle < 5 {
        match b.recv(Duration::from_millis(10)).unwrap() {
            Received::Frame(f) => {
                idle = 0;
                t.check(f.seq);
            }
            Received::Corrupt(_) => {
                idle = 0;
                t.corrupt += 1;
            }
            Received::Timeout => idle += 1,
        }
    }
    let s = stats.lock().unwrap().clone().received;
    assert!(s.held_seqs.is_empty());
    let dropped = s.dropped_seqs.iter().filter(|&&q| q <= t.newest).count() as u64;
    assert!(
        s.dropped_seqs.len() > 40,
        "{} drops of {n}",
        s.dropped_seqs.len()
    );
    // A corrupted frame is refused, so its number also counts as lost.
    let corrupt_lost = s
        .corrupted_seqs
        .iter()
        .filter(|&&q| q <= t.newest && !s.dropped_seqs.contains(&q))
        .count() as u64;
    assert_eq!(t.corrupt, s.corrupted_seqs.len() as u64);
    assert_eq!(t.lost(), dropped + corrupt_lost);
    assert!(t.stale > 0, "delayed frames arrive after newer ones");
    assert_eq!(t.fresh + t.stale + t.corrupt, s.passed);
}

#[test]
fn crc_check_value_and_the_documents_example_decode() {
    assert_eq!(rig::frame::crc32(b"123456789"), 0xCBF4_3926);
    let doc = include_str!("../../../docs/rig-protocol.md");
    // The body of the example (version 2's line ends in a trailer,
    // `tests/session.rs`), and its version-1 line with its CRC.
    let line = doc
        .lines()
        .find(|l| l.starts_with("$CMD,42"))
        .expect("the example command");
    let body = line[1..].split(';').next().unwrap();
    let f = rig::frame::decode_body(body).expect("the example decodes");
    assert_eq!(f.seq, 42);
    let v1 = format!("${body}*{:08X}\n", rig::frame::crc32(body.as_bytes()));
    assert!(doc.contains(v1.trim_end()), "{v1}");
    assert_eq!(decode(v1.as_bytes()).unwrap(), f);
}
