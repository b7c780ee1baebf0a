//! The line of protocol version 2 (`docs/rig-protocol.md` §2): a frame's
//! body ([`crate::frame::encode_body`]), then `;2;SESSION;MAC`, all under
//! the CRC-32: `$BODY;2;SESSION;MAC*CRC\n`. `SESSION` binds every frame to
//! the session the rig answered ([`SessionId`]: the host's half, then the
//! rig's); `MAC` is `-` without a key, else the first 16 bytes of the
//! HMAC-SHA-256 under the pre-shared [`Key`] of every byte from the type up
//! to and including the `;` before the MAC, as 32 uppercase hex digits.
//! [`Wire`] encodes and decodes such lines for one side.
//!
//! Not here: what a session allows (the rig, `virtual_rig`; the host,
//! [`crate::runner::Session`]).

use std::fmt::Write as _;
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};

use hmac::{Hmac, KeyInit, Mac};
use sha2::{Digest, Sha256};

use crate::error::{DecodeError, MacFault, RigError};
use crate::frame::{decode_body, encode_body, payload, seal, Frame};

/// The protocol version this crate speaks.
pub const PROTOCOL_VERSION: u32 = 2;
/// Bytes of the HMAC-SHA-256 kept as the MAC (32 hex digits on the line).
pub const MAC_BYTES: usize = 16;
/// The shortest key accepted (bytes): a shorter one could be guessed.
pub const MIN_KEY_BYTES: usize = 16;

/// A pre-shared key: the bytes of the key file, exactly (no newline is
/// stripped: `head -c 32 /dev/urandom > rig.key` makes one).
#[derive(Clone, PartialEq, Eq)]
pub struct Key(Vec<u8>);

impl std::fmt::Debug for Key {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Key({} bytes)", self.0.len())
    }
}

impl Key {
    /// A key of at least [`MIN_KEY_BYTES`] bytes.
    pub fn new(bytes: Vec<u8>) -> Result<Key, String> {
        match bytes.len() {
            0 => Err("the key file is empty".into()),
            n if n < MIN_KEY_BYTES => Err(format!(
                "the key is {n} bytes; give at least {MIN_KEY_BYTES} (e.g. head -c 32 /dev/urandom > FILE)"
            )),
            _ => Ok(Key(bytes)),
        }
    }

    /// Reads the key file given to `--key`, naming it on error.
    pub fn read(path: &Path) -> Result<Key, RigError> {
        let err = |message: String| RigError::File {
            path: path.to_path_buf(),
            message: format!("--key: {message}"),
        };
        let bytes =
            std::fs::read(path).map_err(|e| err(format!("cannot read the key file: {e}")))?;
        Key::new(bytes).map_err(err)
    }

    /// The full HMAC-SHA-256 of `data` under this key (RFC 2104, FIPS 180-4).
    pub fn hmac_sha256(&self, data: &[u8]) -> [u8; 32] {
        hmac_sha256(&self.0, data)
    }

    /// The MAC of a line: the first [`MAC_BYTES`] of [`Key::hmac_sha256`].
    pub fn mac(&self, data: &[u8]) -> [u8; MAC_BYTES] {
        let full = self.hmac_sha256(data);
        let mut out = [0u8; MAC_BYTES];
        out.copy_from_slice(&full[..MAC_BYTES]);
        out
    }
}

/// HMAC-SHA-256 of `data` under any key (no length rule: the RFC 4231 vectors).
pub fn hmac_sha256(key: &[u8], data: &[u8]) -> [u8; 32] {
    let mut m = <Hmac<Sha256> as KeyInit>::new_from_slice(key)
        .unwrap_or_else(|_| unreachable!("HMAC takes keys of any length"));
    m.update(data);
    m.finalize().into_bytes().into()
}

/// Uppercase hex of `bytes`.
pub fn hex(bytes: &[u8]) -> String {
    let mut s = String::with_capacity(2 * bytes.len());
    for b in bytes {
        let _ = write!(s, "{b:02X}");
    }
    s
}

/// A session identifier: the host's half, chosen per session by the host,
/// and the rig's half, chosen by the rig when it answers the host's
/// `HELLO` (0 in the host's `HELLO`s until then). On the line: 32
/// uppercase hex digits, the host's 16 first.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct SessionId {
    pub host: u64,
    pub rig: u64,
}

impl SessionId {
    /// A non-zero half that does not repeat: the SHA-256 of the clock, the
    /// process id and a counter. (Unpredictability is not needed: the MAC
    /// is what an intruder cannot forge; the half only has to differ from
    /// every earlier session's, so recorded frames do not replay.)
    pub fn fresh_half() -> u64 {
        static COUNTER: AtomicU64 = AtomicU64::new(0);
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos());
        let mut h = Sha256::new();
        h.update(nanos.to_le_bytes());
        h.update(std::process::id().to_le_bytes());
        h.update(COUNTER.fetch_add(1, Ordering::Relaxed).to_le_bytes());
        let d = h.finalize();
        let mut b = [0u8; 8];
        b.copy_from_slice(&d[..8]);
        u64::from_le_bytes(b).max(1)
    }

    /// The 32 hex digits of the line.
    pub fn text(&self) -> String {
        format!("{:016X}{:016X}", self.host, self.rig)
    }

    fn parse(s: &str) -> Option<SessionId> {
        let hexdigit = |c: u8| c.is_ascii_digit() || (b'A'..=b'F').contains(&c);
        if s.len() != 32 || !s.bytes().all(hexdigit) {
            return None;
        }
        Some(SessionId {
            host: u64::from_str_radix(&s[..16], 16).ok()?,
            rig: u64::from_str_radix(&s[16..], 16).ok()?,
        })
    }
}

/// Whether `text` is the 32 uppercase hex digits of `mac`, compared in a
/// time that does not depend on where they differ.
fn same_mac(text: &str, mac: &[u8; MAC_BYTES]) -> bool {
    let t = text.as_bytes();
    if t.len() != 2 * MAC_BYTES {
        return false;
    }
    let want = hex(mac);
    t.iter()
        .zip(want.as_bytes())
        .fold(0u8, |acc, (a, b)| acc | (a ^ b))
        == 0
}

/// A decoded version-2 line: the frame, the session it names and whether
/// its MAC is right for the receiving side.
#[derive(Debug, Clone, PartialEq)]
pub struct Sealed {
    pub frame: Frame,
    pub session: SessionId,
    pub mac: Result<(), MacFault>,
}

/// One side's encoder and decoder: its key (if any) and its session.
#[derive(Debug, Clone, Default)]
pub struct Wire {
    key: Option<Key>,
    /// The session this side's frames name.
    pub session: SessionId,
}

impl Wire {
    pub fn new(key: Option<Key>, session: SessionId) -> Wire {
        Wire { key, session }
    }

    /// Whether this side authenticates its frames.
    pub fn keyed(&self) -> bool {
        self.key.is_some()
    }

    /// The frame as a line in this side's session.
    pub fn encode(&self, frame: &Frame) -> Vec<u8> {
        self.encode_in(frame, self.session, true)
    }

    /// The frame as a line naming `session`, with a MAC when `authenticate`
    /// and this side has a key (`-` otherwise: the rig's refusals to a
    /// sender whose MAC is wrong).
    pub fn encode_in(&self, frame: &Frame, session: SessionId, authenticate: bool) -> Vec<u8> {
        let mut p = encode_body(frame);
        let _ = write!(p, ";{PROTOCOL_VERSION};{};", session.text());
        match (&self.key, authenticate) {
            (Some(k), true) => p.push_str(&hex(&k.mac(p.as_bytes()))),
            _ => p.push('-'),
        }
        seal(&p)
    }

    /// Decodes a line whatever its MAC (framing, CRC, version, session and
    /// body are checked); [`Sealed::mac`] says whether the MAC is right.
    pub fn open(&self, line: &[u8]) -> Result<Sealed, DecodeError> {
        let text = payload(line)?;
        let parts: Vec<&str> = text.split(';').collect();
        if parts.len() == 1 {
            return Err(DecodeError::Version { found: "1".into() });
        }
        if parts[1] != PROTOCOL_VERSION.to_string() {
            let found: String = parts[1].chars().take(12).collect();
            return Err(DecodeError::Version { found });
        }
        let [body, _, session, mac] = parts[..] else {
            return Err(DecodeError::Framing("expected BODY;2;SESSION;MAC"));
        };
        let session = SessionId::parse(session)
            .ok_or_else(|| DecodeError::Session(session.chars().take(40).collect()))?;
        let frame = decode_body(body)?;
        let signed = &text.as_bytes()[..text.len() - mac.len()];
        let mac = match (&self.key, mac) {
            (None, "-") => Ok(()),
            (None, _) => Err(MacFault::Unexpected),
            (Some(_), "-") => Err(MacFault::Missing),
            (Some(k), m) if same_mac(m, &k.mac(signed)) => Ok(()),
            (Some(_), _) => Err(MacFault::Wrong),
        };
        Ok(Sealed {
            frame,
            session,
            mac,
        })
    }

    /// Decodes a line whose MAC is right for this side.
    pub fn decode(&self, line: &[u8]) -> Result<Sealed, DecodeError> {
        let s = self.open(line)?;
        match s.mac {
            Ok(()) => Ok(s),
            Err(f) => Err(DecodeError::Mac(f)),
        }
    }
}
