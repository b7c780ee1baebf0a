//! The rig protocol's frames (`docs/rig-protocol.md`): their bodies,
//! `TYPE,SEQ,FIELDS...` ([`encode_body`], [`decode_body`]), and the line of
//! a body alone, `$TYPE,SEQ,FIELDS...*CRC\n` (protocol version 1's layout;
//! version 2 adds a trailer, [`crate::wire`]), with a CRC-32 (IEEE 802.3, the one of zlib
//! and Ethernet) over the bytes between `$` and `*`, written as 8 uppercase
//! hex digits. [`encode`] and [`decode`] convert one frame; [`LineReader`]
//! cuts a byte stream into lines and resynchronises on the next newline;
//! [`SeqTracker`] counts stale, duplicate and lost frames by sequence number.
//!
//! Not here: transports ([`crate::link`]) and what the frames mean to either
//! side ([`crate::runner`], the virtual rig `virtual_rig`).

use std::collections::HashSet;

use crate::error::DecodeError;

/// Command flag bits: the pads are being zeroed (hold the gantry still).
pub const FLAG_ZEROING: u32 = 1;
/// Command flag bits: the trial's last command.
pub const FLAG_LAST: u32 = 2;

/// Longest accepted line, newline included (bytes). A longer line is dropped
/// as corrupt and the reader waits for the next newline.
pub const MAX_LINE: usize = 512;

/// Characters allowed in text fields (names, reasons, details). Others are
/// replaced by `_` when encoding and refused when decoding.
pub fn text_char_ok(c: u8) -> bool {
    c.is_ascii_alphanumeric() || b" ._:=/+-()%".contains(&c)
}

/// What the rig reports about itself.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    /// Executing commands.
    Armed,
    /// Jaws open, gantry stopped, commands ignored until re-armed.
    Safe,
}

impl Status {
    fn word(self) -> &'static str {
        match self {
            Status::Armed => "ARMED",
            Status::Safe => "SAFE",
        }
    }
}

/// Who sent a `HELLO`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    Host,
    Rig,
}

/// The contents of one frame.
#[derive(Debug, Clone, PartialEq)]
pub enum Body {
    /// `HELLO,seq,role,name,version,time_scale[,tick_s]`: who is speaking;
    /// the rig answers a host's hello with its own (rig name, firmware
    /// version). Both sides must run at the same time scale (1 on a real
    /// rig) and on the same clock: without `tick_s` on the wall clock, with
    /// it in lockstep at ticks of `tick_s` of rig time (a virtual rig only,
    /// see `docs/rig-protocol.md`).
    Hello {
        role: Role,
        name: String,
        version: String,
        time_scale: f64,
        lockstep_tick_s: Option<f64>,
    },
    /// `CMD,seq,x,y,z,feed,closure,pad,flags`: gantry set-point (mm, gantry
    /// frame), feed (mm/s), grasper closure (mm of jaw travel), pad pressure
    /// (psi), flags (bit field, see the protocol document).
    Command {
        gantry_mm: [f64; 3],
        feed_mm_s: f64,
        closure_mm: f64,
        pad_psi: f64,
        flags: u32,
    },
    /// `STATE,seq,ack,t,x,y,z,p0,p1,p2,p3,n,status,ox,oy,oz`: the last command
    /// sequence acted on, rig time (s), gantry position (mm), the four
    /// pressures (psi; port 0 closure muscle, 1-3 jaw pads) as the mean of
    /// the `n` samples since the previous state, status, and the object's
    /// centre (mm; `-` where the rig cannot see it).
    State {
        ack: u64,
        rig_time_s: f64,
        gantry_mm: [f64; 3],
        pressure_psi: [f64; 4],
        samples: u32,
        status: Status,
        object_mm: Option<[f64; 3]>,
    },
    /// `SAFE,seq,reason`: go safe now (host to rig), or "I went safe" (rig).
    SafeStop { reason: String },
    /// `ARM,seq,zero,reset,mass_g`: leave SAFE and accept commands. `zero`
    /// 1 re-zeroes the rig's sensors; `reset` (a seed) and `mass_g` reset a
    /// virtual rig's scene (`-`: keep it; a real rig ignores both).
    Rearm {
        zero: bool,
        reset_seed: Option<u64>,
        mass_g: Option<f64>,
    },
    /// `EVENT,seq,name,detail`: something the other side should log.
    Event { name: String, detail: String },
}

/// One frame: its sender's sequence number and its body.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// The sender's sequence number, 1, 2, 3, ... per direction.
    pub seq: u64,
    pub body: Body,
}

impl Frame {
    /// The frame's type word (`HELLO`, `CMD`, `STATE`, `SAFE`, `ARM`, `EVENT`).
    pub fn kind(&self) -> &'static str {
        match self.body {
            Body::Hello { .. } => "HELLO",
            Body::Command { .. } => "CMD",
            Body::State { .. } => "STATE",
            Body::SafeStop { .. } => "SAFE",
            Body::Rearm { .. } => "ARM",
            Body::Event { .. } => "EVENT",
        }
    }

    /// A `HELLO` numbered 1 from `sender`: the sender has started a new
    /// session and numbers its frames from 1 again, so the receiver's
    /// sequence check restarts.
    pub fn opens_session(&self, sender: Role) -> bool {
        self.seq == 1 && matches!(&self.body, Body::Hello { role, .. } if *role == sender)
    }
}

/// CRC-32 (IEEE) of `bytes`.
pub fn crc32(bytes: &[u8]) -> u32 {
    crc32fast::hash(bytes)
}

fn push_text(out: &mut String, s: &str) {
    out.push(',');
    out.extend(
        s.bytes()
            .map(|c| if text_char_ok(c) { c as char } else { '_' }),
    );
}

fn push_num(out: &mut String, x: impl std::fmt::Display) {
    use std::fmt::Write;
    // Rust prints f64 with the shortest digits that parse back to the same bits.
    let _ = write!(out, ",{x}");
}

fn push_opt<T: std::fmt::Display>(out: &mut String, x: Option<T>) {
    match x {
        Some(v) => push_num(out, v),
        None => out.push_str(",-"),
    }
}

/// The frame as one line of the body alone (`$BODY*CRC\n`, the layout of
/// protocol version 1), newline included; [`crate::wire::Wire::encode`]
/// writes the version-2 line the two sides exchange.
pub fn encode(frame: &Frame) -> Vec<u8> {
    seal(&encode_body(frame))
}

/// `$payload*CRC\n`.
pub(crate) fn seal(p: &str) -> Vec<u8> {
    let crc = crc32(p.as_bytes());
    let mut out = Vec::with_capacity(p.len() + 11);
    out.push(b'$');
    out.extend_from_slice(p.as_bytes());
    out.extend_from_slice(format!("*{crc:08X}\n").as_bytes());
    out
}

/// The frame's body: `TYPE,SEQ,FIELDS...` (no `$`, CRC or newline).
pub fn encode_body(frame: &Frame) -> String {
    let mut p = String::with_capacity(128);
    p.push_str(frame.kind());
    push_num(&mut p, frame.seq);
    match &frame.body {
        Body::Hello {
            role,
            name,
            version,
            time_scale,
            lockstep_tick_s,
        } => {
            p.push_str(match role {
                Role::Host => ",host",
                Role::Rig => ",rig",
            });
            push_text(&mut p, name);
            push_text(&mut p, version);
            push_num(&mut p, time_scale);
            if let Some(t) = lockstep_tick_s {
                push_num(&mut p, t);
            }
        }
        Body::Command {
            gantry_mm,
            feed_mm_s,
            closure_mm,
            pad_psi,
            flags,
        } => {
            for v in gantry_mm {
                push_num(&mut p, v);
            }
            push_num(&mut p, feed_mm_s);
            push_num(&mut p, closure_mm);
            push_num(&mut p, pad_psi);
            push_num(&mut p, flags);
        }
        Body::State {
            ack,
            rig_time_s,
            gantry_mm,
            pressure_psi,
            samples,
            status,
            object_mm,
        } => {
            push_num(&mut p, ack);
            push_num(&mut p, rig_time_s);
            for v in gantry_mm.iter().chain(pressure_psi) {
                push_num(&mut p, v);
            }
            push_num(&mut p, samples);
            p.push(',');
            p.push_str(status.word());
            for i in 0..3 {
                push_opt(&mut p, object_mm.map(|o| o[i]));
            }
        }
        Body::SafeStop { reason } => push_text(&mut p, reason),
        Body::Rearm {
            zero,
            reset_seed,
            mass_g,
        } => {
            push_num(&mut p, u8::from(*zero));
            push_opt(&mut p, *reset_seed);
            push_opt(&mut p, *mass_g);
        }
        Body::Event { name, detail } => {
            push_text(&mut p, name);
            push_text(&mut p, detail);
        }
    }
    p
}

struct Fields<'a> {
    it: std::str::Split<'a, char>,
    kind: &'static str,
    index: usize,
}

impl<'a> Fields<'a> {
    fn next(&mut self) -> Result<&'a str, DecodeError> {
        self.index += 1;
        self.it.next().ok_or(DecodeError::Fields {
            kind: self.kind,
            index: self.index,
        })
    }
    fn bad(&self, value: &str) -> DecodeError {
        DecodeError::Field {
            kind: self.kind,
            index: self.index,
            value: value.to_string(),
        }
    }
    fn f64(&mut self) -> Result<f64, DecodeError> {
        let s = self.next()?;
        match s.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(self.bad(s)),
        }
    }
    fn opt_f64(&mut self) -> Result<Option<f64>, DecodeError> {
        let s = self.next()?;
        if s == "-" {
            return Ok(None);
        }
        match s.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(Some(v)),
            _ => Err(self.bad(s)),
        }
    }
    fn uint<T: std::str::FromStr>(&mut self) -> Result<T, DecodeError> {
        let s = self.next()?;
        // Digits only: no sign, no spaces.
        if s.is_empty() || !s.bytes().all(|c| c.is_ascii_digit()) {
            return Err(self.bad(s));
        }
        s.parse::<T>().map_err(|_| self.bad(s))
    }
    fn opt_uint(&mut self) -> Result<Option<u64>, DecodeError> {
        let s = self.next()?;
        if s == "-" {
            return Ok(None);
        }
        if s.is_empty() || !s.bytes().all(|c| c.is_ascii_digit()) {
            return Err(self.bad(s));
        }
        s.parse().map(Some).map_err(|_| self.bad(s))
    }
    fn text(&mut self) -> Result<String, DecodeError> {
        let s = self.next()?;
        if s.bytes().all(text_char_ok) {
            Ok(s.to_string())
        } else {
            Err(self.bad(s))
        }
    }
    fn end(mut self) -> Result<(), DecodeError> {
        match self.it.next() {
            None => Ok(()),
            Some(extra) => {
                self.index += 1;
                Err(self.bad(extra))
            }
        }
    }
}

/// Decodes one line (newline included). Refuses anything that is not
/// exactly a frame as [`encode`] writes it: framing, CRC (uppercase hex),
/// type, field count, every field's syntax, non-finite numbers.
pub fn decode(line: &[u8]) -> Result<Frame, DecodeError> {
    decode_body(payload(line)?)
}

/// Decodes a frame's body (`TYPE,SEQ,FIELDS...`): type, field count,
/// every field's syntax, non-finite numbers.
pub fn decode_body(text: &str) -> Result<Frame, DecodeError> {
    let mut it = text.split(',');
    let kind_word = it.next().unwrap_or("");
    let kind: &'static str = match kind_word {
        "HELLO" => "HELLO",
        "CMD" => "CMD",
        "STATE" => "STATE",
        "SAFE" => "SAFE",
        "ARM" => "ARM",
        "EVENT" => "EVENT",
        other => return Err(DecodeError::Kind(other.to_string())),
    };
    let mut f = Fields { it, kind, index: 0 };
    let seq = f.uint::<u64>()?;
    let body = match kind {
        "HELLO" => f.hello()?,
        "CMD" => Body::Command {
            gantry_mm: [f.f64()?, f.f64()?, f.f64()?],
            feed_mm_s: f.f64()?,
            closure_mm: f.f64()?,
            pad_psi: f.f64()?,
            flags: f.uint()?,
        },
        "STATE" => f.state()?,
        "SAFE" => Body::SafeStop { reason: f.text()? },
        "ARM" => f.arm()?,
        _ => Body::Event {
            name: f.text()?,
            detail: f.text()?,
        },
    };
    f.end()?;
    Ok(Frame { seq, body })
}

/// The text between `$` and `*` of a line whose framing and CRC are right
/// and which is ASCII.
pub(crate) fn payload(line: &[u8]) -> Result<&str, DecodeError> {
    let body = line
        .strip_suffix(b"\n")
        .ok_or(DecodeError::Framing("no newline at the end"))?;
    let body = body
        .strip_prefix(b"$")
        .ok_or(DecodeError::Framing("no '$' at the start"))?;
    if body.len() < 9 || body[body.len() - 9] != b'*' {
        return Err(DecodeError::Framing("no '*' and 8 CRC digits at the end"));
    }
    let (payload, crc_text) = (&body[..body.len() - 9], &body[body.len() - 8..]);
    if !crc_text
        .iter()
        .all(|c| c.is_ascii_digit() || (b'A'..=b'F').contains(c))
    {
        return Err(DecodeError::Framing("CRC is not 8 uppercase hex digits"));
    }
    // Checked above: ASCII hex digits.
    let sent = u32::from_str_radix(std::str::from_utf8(crc_text).unwrap_or("x"), 16)
        .map_err(|_| DecodeError::Framing("CRC is not 8 uppercase hex digits"))?;
    let got = crc32(payload);
    if sent != got {
        return Err(DecodeError::Crc { sent, got });
    }
    let text = std::str::from_utf8(payload).map_err(|_| DecodeError::Framing("not ASCII"))?;
    if !text.is_ascii() {
        return Err(DecodeError::Framing("not ASCII"));
    }
    Ok(text)
}

impl Fields<'_> {
    /// `HELLO`'s fields: role, name, version, time scale and, in
    /// lockstep, the tick (a number > 0).
    fn hello(&mut self) -> Result<Body, DecodeError> {
        let role = match self.next()? {
            "host" => Role::Host,
            "rig" => Role::Rig,
            other => return Err(self.bad(other)),
        };
        let (name, version, time_scale) = (self.text()?, self.text()?, self.f64()?);
        let lockstep_tick_s = match self.it.clone().next() {
            None => None,
            Some(_) => {
                let t = self.f64()?;
                if t <= 0.0 {
                    return Err(self.bad(&t.to_string()));
                }
                Some(t)
            }
        };
        Ok(Body::Hello {
            role,
            name,
            version,
            time_scale,
            lockstep_tick_s,
        })
    }

    /// `STATE`'s fields; the object pose is all three numbers or all `-`.
    fn state(&mut self) -> Result<Body, DecodeError> {
        let ack = self.uint()?;
        let rig_time_s = self.f64()?;
        let gantry_mm = [self.f64()?, self.f64()?, self.f64()?];
        let pressure_psi = [self.f64()?, self.f64()?, self.f64()?, self.f64()?];
        let samples = self.uint()?;
        let status = match self.next()? {
            "ARMED" => Status::Armed,
            "SAFE" => Status::Safe,
            other => return Err(self.bad(other)),
        };
        let o = [self.opt_f64()?, self.opt_f64()?, self.opt_f64()?];
        let object_mm = match o {
            [Some(x), Some(y), Some(z)] => Some([x, y, z]),
            [None, None, None] => None,
            _ => return Err(self.bad("a partial object pose")),
        };
        Ok(Body::State {
            ack,
            rig_time_s,
            gantry_mm,
            pressure_psi,
            samples,
            status,
            object_mm,
        })
    }

    /// `ARM`'s fields: zero (`0`/`1`), reset seed, mass.
    fn arm(&mut self) -> Result<Body, DecodeError> {
        let zero = match self.next()? {
            "0" => false,
            "1" => true,
            other => return Err(self.bad(other)),
        };
        Ok(Body::Rearm {
            zero,
            reset_seed: self.opt_uint()?,
            mass_g: self.opt_f64()?,
        })
    }
}

/// Cuts a byte stream into lines. Bytes after an overlong line are dropped
/// up to and including the next newline (resynchronisation).
#[derive(Debug, Default)]
pub struct LineReader {
    buf: Vec<u8>,
    overflow: bool,
    /// Overlong lines dropped.
    pub overlong: u64,
}

impl LineReader {
    /// Feeds bytes; returns the complete lines they finish, each with its newline.
    pub fn push(&mut self, bytes: &[u8]) -> Vec<Vec<u8>> {
        let mut lines = Vec::new();
        for &b in bytes {
            if self.overflow {
                if b == b'\n' {
                    self.overflow = false;
                }
                continue;
            }
            self.buf.push(b);
            if b == b'\n' {
                lines.push(std::mem::take(&mut self.buf));
            } else if self.buf.len() >= MAX_LINE {
                self.buf.clear();
                self.overflow = true;
                self.overlong += 1;
            }
        }
        lines
    }
}

/// What the sequence number of an arriving frame says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SeqVerdict {
    /// Newer than every frame so far: use it.
    Fresh,
    /// A sequence number already received.
    Duplicate,
    /// Older than the newest received (arrived late, overtaken).
    Stale,
}

/// Counts frames by the peer's sequence numbers. `lost` is exact for a
/// sender that numbers 1, 2, 3, ...: every number up to the newest that
/// never arrived (late arrivals are counted stale, not lost).
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct SeqTracker {
    #[serde(skip)]
    seen: HashSet<u64>,
    /// Newest sequence number received (0: none).
    pub newest: u64,
    pub fresh: u64,
    pub stale: u64,
    pub duplicate: u64,
    /// Lines that did not decode (CRC, framing, syntax).
    pub corrupt: u64,
}

impl SeqTracker {
    /// Classifies and records `seq`.
    pub fn check(&mut self, seq: u64) -> SeqVerdict {
        if !self.seen.insert(seq) {
            self.duplicate += 1;
            SeqVerdict::Duplicate
        } else if seq <= self.newest {
            self.stale += 1;
            SeqVerdict::Stale
        } else {
            self.newest = seq;
            self.fresh += 1;
            SeqVerdict::Fresh
        }
    }

    /// Sequence numbers up to the newest that never arrived.
    pub fn lost(&self) -> u64 {
        self.newest - self.seen.iter().filter(|&&s| s <= self.newest).count() as u64
    }

    /// Forgets the peer (a new session: its numbering restarts).
    pub fn restart(&mut self) {
        *self = SeqTracker {
            corrupt: self.corrupt,
            ..SeqTracker::default()
        };
    }
}
