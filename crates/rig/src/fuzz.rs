//! The checks of the rig fuzz targets (`fuzz/fuzz_targets/rig_frame.rs`,
//! `rig_lines.rs`, `rig_wire.rs`), also replayed over the stored corpus by
//! `tests/fuzz_corpus.rs`: any bytes are decoded or refused, never a panic,
//! and what is decoded is checked further (a panic inside these functions
//! is a finding).

use sns::fuzz::Verdict;

use crate::error::{DecodeError, MacFault};
use crate::frame::{crc32, decode, encode, Frame, LineReader, MAX_LINE};
use crate::wire::{hex, Key, SessionId, Wire};

/// One line given to [`decode`]: refused at the stage its error names
/// (`framing`, `crc`, `kind`, `fields`: one missing, `field`: one invalid).
/// A decoded frame is encoded again, and that line decodes to the same
/// frame and encodes to the same bytes.
///
/// The same bytes are also decoded as the payload of a line with a correct
/// CRC (`$data*CRC\n`) and checked the same way when that decodes: random
/// bytes almost never carry their own CRC, so this is what reaches the
/// field syntax. The verdict is the one of `data` as a line.
pub fn frame(data: &[u8]) -> Verdict {
    let mut sealed = Vec::with_capacity(data.len() + 11);
    sealed.push(b'$');
    sealed.extend_from_slice(data);
    sealed.extend_from_slice(format!("*{:08X}\n", crc32(data)).as_bytes());
    if let Ok(f) = decode(&sealed) {
        round_trip(&f);
    }
    match decode(data) {
        Ok(f) => {
            round_trip(&f);
            Verdict::Accepted
        }
        Err(e) => Verdict::Refused(match e {
            DecodeError::Framing(_) => "framing",
            DecodeError::Crc { .. } => "crc",
            DecodeError::Kind(_) => "kind",
            DecodeError::Fields { .. } => "fields",
            DecodeError::Field { .. } => "field",
            DecodeError::Version { .. } => "version",
            DecodeError::Session(_) => "session",
            DecodeError::Mac(_) => "mac",
        }),
    }
}

/// A decoded frame encodes to one line that decodes to it and encodes to
/// the same bytes.
fn round_trip(f: &Frame) {
    let line = encode(f);
    assert_eq!(line.last(), Some(&b'\n'));
    assert_eq!(line.iter().filter(|&&b| b == b'\n').count(), 1);
    let again = decode(&line).unwrap_or_else(|e| {
        panic!(
            "{f:?} encodes to {:?}, which does not decode: {e}",
            String::from_utf8_lossy(&line)
        )
    });
    assert_eq!(&again, f, "{:?}", String::from_utf8_lossy(&line));
    assert_eq!(encode(&again), line);
}

/// A byte stream cut into chunks and fed to a [`LineReader`], then ended
/// with a newline. The first byte seeds the chunk lengths (1 to 600 bytes),
/// the rest is the stream. Whatever the cuts, the reader gives the lines a
/// whole-stream split at newlines gives, each newline-terminated and at most
/// [`MAX_LINE`] bytes, and drops the longer ones, counting each once: every
/// byte of the stream is in one line given or one line dropped. Refused
/// (`overlong`) when a line was dropped, accepted when none was.
pub fn lines(data: &[u8]) -> Verdict {
    let Some((&seed, stream)) = data.split_first() else {
        return Verdict::Accepted;
    };
    let mut reader = LineReader::default();
    let mut got: Vec<Vec<u8>> = Vec::new();
    let mut rest = stream;
    let mut state = u32::from(seed).wrapping_mul(2_654_435_761) | 1;
    while !rest.is_empty() {
        state ^= state << 13;
        state ^= state >> 17;
        state ^= state << 5;
        let n = (1 + state as usize % 600).min(rest.len());
        got.extend(reader.push(&rest[..n]));
        rest = &rest[n..];
    }
    got.extend(reader.push(b"\n"));

    let mut whole = stream.to_vec();
    whole.push(b'\n');
    let segments: Vec<&[u8]> = whole.split_inclusive(|&b| b == b'\n').collect();
    let kept: Vec<&[u8]> = segments
        .iter()
        .copied()
        .filter(|s| s.len() <= MAX_LINE)
        .collect();
    let dropped = segments.len() - kept.len();
    for line in &got {
        assert!(line.len() <= MAX_LINE, "a line of {} bytes", line.len());
        assert_eq!(line.iter().position(|&b| b == b'\n'), Some(line.len() - 1));
    }
    assert_eq!(got, kept, "the lines given differ from the stream's lines");
    assert_eq!(reader.overlong, dropped as u64, "overlong lines counted");
    let given: usize = got.iter().map(Vec::len).sum();
    let lost: usize = segments
        .iter()
        .filter(|s| s.len() > MAX_LINE)
        .map(|s| s.len())
        .sum();
    assert_eq!(given + lost, whole.len(), "bytes neither given nor dropped");
    if dropped == 0 {
        Verdict::Accepted
    } else {
        Verdict::Refused("overlong")
    }
}

/// The key of [`wire`]'s keyed side (32 bytes) and another one.
const FUZZ_KEY: &[u8; 32] = b"snsgrasp fuzz key, 32 bytes long";
const OTHER_KEY: &[u8; 32] = b"another key of 32 bytes, not it!";

/// One line given to the version-2 decoder ([`Wire::open`]) of a keyed
/// side, an unkeyed one and one with another key: refused at the stage its
/// error names, never a panic. A frame the keyed side accepts is encoded
/// again in its session and that line is accepted by the keyed side only
/// (the others find its MAC wrong or unexpected), and decodes to the same
/// frame and session.
///
/// The same bytes are also sealed as the body of a version-2 line with a
/// right CRC and MAC (`$data;2;SESSION;MAC*CRC\n`) and, when that decodes,
/// checked the same way; with any one MAC digit changed the keyed side
/// finds the MAC wrong; and a version-1 decoder ([`decode`]) refuses the
/// sealed line. The verdict is the keyed side's on `data` as a line.
pub fn wire(data: &[u8]) -> Verdict {
    let key = |k: &[u8]| Key::new(k.to_vec()).ok();
    let session = SessionId {
        host: 0x0123_4567_89AB_CDEF,
        rig: 0xFEDC_BA98_7654_3210,
    };
    let keyed = Wire::new(key(FUZZ_KEY), session);
    let sides = [
        keyed.clone(),
        Wire::new(None, session),
        Wire::new(key(OTHER_KEY), session),
    ];
    if !data.contains(&b';') && std::str::from_utf8(data).is_ok() {
        sealed_checks(data, &sides);
    }
    let verdicts: Vec<_> = sides.iter().map(|w| w.open(data)).collect();
    match &verdicts[0] {
        Ok(s) if s.mac.is_ok() => {
            re_encoded(&s.frame, s.session, &sides);
            Verdict::Accepted
        }
        Ok(_) => Verdict::Refused("mac"),
        Err(e) => Verdict::Refused(match e {
            DecodeError::Framing(_) => "framing",
            DecodeError::Crc { .. } => "crc",
            DecodeError::Kind(_) => "kind",
            DecodeError::Fields { .. } => "fields",
            DecodeError::Field { .. } => "field",
            DecodeError::Version { .. } => "version",
            DecodeError::Session(_) => "session",
            DecodeError::Mac(_) => "mac",
        }),
    }
}

/// `data` as the body of a version-2 line sealed with the keyed side's key.
fn sealed_checks(data: &[u8], sides: &[Wire; 3]) {
    let body = String::from_utf8_lossy(data);
    let mut p = format!("{body};2;{};", sides[0].session.text());
    let mac = Key::new(FUZZ_KEY.to_vec())
        .map(|k| hex(&k.mac(p.as_bytes())))
        .unwrap_or_default();
    p.push_str(&mac);
    let line = seal_line(&p);
    assert!(
        decode(&line).is_err(),
        "a version-1 decoder accepts {:?}",
        String::from_utf8_lossy(&line)
    );
    let Ok(s) = sides[0].open(&line) else {
        return;
    };
    assert_eq!(s.mac, Ok(()), "{:?}", String::from_utf8_lossy(&line));
    assert_eq!(s.session, sides[0].session);
    re_encoded(&s.frame, s.session, sides);
    // One MAC digit changed (to another uppercase hex digit).
    let at = p.len() - 1 - (data.len() % (2 * crate::wire::MAC_BYTES));
    let mut q = p.into_bytes();
    q[at] = if q[at] == b'0' { b'1' } else { b'0' };
    let bad = seal_line(&String::from_utf8_lossy(&q));
    let r = sides[0].open(&bad).expect("only the MAC differs");
    assert_eq!(r.mac, Err(MacFault::Wrong));
}

fn seal_line(p: &str) -> Vec<u8> {
    let mut line = Vec::with_capacity(p.len() + 11);
    line.push(b'$');
    line.extend_from_slice(p.as_bytes());
    line.extend_from_slice(format!("*{:08X}\n", crc32(p.as_bytes())).as_bytes());
    line
}

/// `frame` encoded in `session` by the keyed side: only that side's MAC
/// check passes, and it decodes to the same frame and session.
fn re_encoded(frame: &Frame, session: SessionId, sides: &[Wire; 3]) {
    let w = Wire::new(Key::new(FUZZ_KEY.to_vec()).ok(), session);
    let line = w.encode(frame);
    let back = w.decode(&line).unwrap_or_else(|e| {
        panic!(
            "{frame:?} encodes to {:?}, which does not decode: {e}",
            String::from_utf8_lossy(&line)
        )
    });
    assert_eq!(&back.frame, frame);
    assert_eq!(back.session, session);
    assert_eq!(w.encode(&back.frame), line);
    assert_eq!(
        sides[1].open(&line).map(|s| s.mac),
        Ok(Err(MacFault::Unexpected))
    );
    assert_eq!(
        sides[2].open(&line).map(|s| s.mac),
        Ok(Err(MacFault::Wrong))
    );
}
