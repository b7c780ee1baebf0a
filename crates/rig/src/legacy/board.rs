//! The grasper board's wire format (the authors' Teensy 4.1 firmware,
//! `docs/rig-protocol.md` "The legacy link") and the closure calibration.
//!
//! Host to board: `>!`, two bytes of 4-bit port actions (port 0, the
//! closure muscle, in the low nibble of the first byte; port 1 in its high
//! nibble; ports 2 and 3 likewise in the second byte), one set-point byte
//! per port whose action is INFLATE_AND_STOP or INFLATE_AND_MODULATE (in
//! port order; the firmware reads byte b as 12 b / 255 psi), then `!<`.
//! The board answers every complete frame with `>!`, type 0, size 16, the
//! four pressures as little-endian float32 psi, `!<`; type 1 is text (its
//! `Teensy Ready!` banner at boot). Neither side has a checksum.

/// A port's valve action (the firmware's `PortAction_ENUM`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Action {
    /// Both valves closed.
    Hold = 0,
    Inflate = 1,
    /// Vent: inflation valve closed, vacuum (ambient) valve open.
    Vacuum = 2,
    Start = 3,
    Open = 4,
    /// Bang-bang to the set-point, then hold while the set-point is unchanged.
    InflateAndStop = 5,
    /// Bang-bang to the set-point, continuously.
    InflateAndModulate = 6,
    Ignore = 7,
}

impl Action {
    /// The action of a nibble (values above 7 are not actions).
    pub fn of(n: u8) -> Option<Action> {
        use Action::*;
        Some(match n {
            0 => Hold,
            1 => Inflate,
            2 => Vacuum,
            3 => Start,
            4 => Open,
            5 => InflateAndStop,
            6 => InflateAndModulate,
            7 => Ignore,
            _ => return None,
        })
    }

    /// Whether a set-point byte follows for this action.
    pub fn takes_setpoint(self) -> bool {
        matches!(self, Action::InflateAndStop | Action::InflateAndModulate)
    }
}

/// The firmware's set-point full scale: byte 255 is 12 psi.
pub const FIRMWARE_FULL_PSI: f64 = 12.0;

/// Frame delimiters.
pub const HEAD: [u8; 2] = *b">!";
pub const TAIL: [u8; 2] = *b"!<";

/// One host frame: the four ports' actions and set-points (psi; used only
/// for the actions that take one), set-points written as bytes of
/// `full_psi / 255`.
pub fn encode_command(actions: [Action; 4], setpoint_psi: [f64; 4], full_psi: f64) -> Vec<u8> {
    let mut out = HEAD.to_vec();
    out.push(actions[0] as u8 | (actions[1] as u8) << 4);
    out.push(actions[2] as u8 | (actions[3] as u8) << 4);
    for (a, p) in actions.iter().zip(setpoint_psi) {
        if a.takes_setpoint() {
            out.push(setpoint_byte(p, full_psi));
        }
    }
    out.extend_from_slice(&TAIL);
    out
}

/// A set-point as the byte the firmware reads (clipped to 0-255).
pub fn setpoint_byte(psi: f64, full_psi: f64) -> u8 {
    let b = (psi.max(0.0) * 255.0 / full_psi).round();
    if b.is_finite() {
        b.min(255.0) as u8
    } else {
        0
    }
}

/// The all-vent frame: every port VACUUM (the firmware's own deflate-all).
pub fn vent_frame() -> Vec<u8> {
    encode_command([Action::Vacuum; 4], [0.0; 4], FIRMWARE_FULL_PSI)
}

/// The board's pressure reply.
pub fn encode_pressures(p: [f32; 4]) -> Vec<u8> {
    let mut out = HEAD.to_vec();
    out.extend_from_slice(&[0, 16]);
    for v in p {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out.extend_from_slice(&TAIL);
    out
}

/// The board's text frame (type 1).
pub fn encode_text(text: &str) -> Vec<u8> {
    let b = &text.as_bytes()[..text.len().min(255)];
    let mut out = HEAD.to_vec();
    out.extend_from_slice(&[1, b.len() as u8]);
    out.extend_from_slice(b);
    out.extend_from_slice(&TAIL);
    out
}

/// A frame from the board.
#[derive(Debug, Clone, PartialEq)]
pub enum Reply {
    /// Type 0: the four pressures (psi).
    Pressures([f64; 4]),
    /// Type 1: text.
    Text(String),
}

/// Cuts the board's byte stream into replies by their size byte (the
/// float bytes may hold `>!` or `!<` themselves). Bytes before a `>!` are
/// skipped; a frame whose type is unknown, whose size disagrees with its
/// type, whose trailer is not `!<` or whose pressures are not finite is
/// malformed.
#[derive(Debug, Default)]
pub struct ReplyReader {
    buf: Vec<u8>,
}

impl ReplyReader {
    /// Adds bytes; returns the frames complete so far, or why one is malformed.
    pub fn push(&mut self, bytes: &[u8]) -> Result<Vec<Reply>, String> {
        self.buf.extend_from_slice(bytes);
        let mut out = Vec::new();
        loop {
            let Some(start) = self.buf.windows(2).position(|w| w == HEAD) else {
                // Keep a trailing `>` that may start the next header.
                let keep = usize::from(self.buf.last() == Some(&b'>'));
                self.buf.drain(..self.buf.len() - keep);
                return Ok(out);
            };
            self.buf.drain(..start);
            if self.buf.len() < 4 {
                return Ok(out);
            }
            let (kind, size) = (self.buf[2], usize::from(self.buf[3]));
            if self.buf.len() < 6 + size {
                return Ok(out);
            }
            let payload = self.buf[4..4 + size].to_vec();
            let tail = [self.buf[4 + size], self.buf[5 + size]];
            self.buf.drain(..6 + size);
            if tail != TAIL {
                return Err(format!(
                    "a frame of type {kind} and size {size} ends in {tail:02X?}, not \"!<\""
                ));
            }
            out.push(parse_reply(kind, &payload)?);
        }
    }
}

fn parse_reply(kind: u8, payload: &[u8]) -> Result<Reply, String> {
    match kind {
        0 if payload.len() == 16 => {
            let mut p = [0.0; 4];
            for (i, v) in p.iter_mut().enumerate() {
                let b: [u8; 4] = payload[4 * i..4 * i + 4].try_into().unwrap_or([0; 4]);
                *v = f64::from(f32::from_le_bytes(b));
                if !v.is_finite() {
                    return Err(format!("pressure {i} is not a finite number"));
                }
            }
            Ok(Reply::Pressures(p))
        }
        0 => Err(format!(
            "a pressure frame of {} bytes (expected 16)",
            payload.len()
        )),
        1 => Ok(Reply::Text(String::from_utf8_lossy(payload).into_owned())),
        k => Err(format!("a frame of unknown type {k}")),
    }
}

/// The firmware's receiver, byte by byte (the board emulator's): header,
/// the two action bytes, the set-point bytes they call for, the trailer.
/// A wrong trailer drops the frame, as the firmware does.
#[derive(Debug, Default)]
pub struct CommandReader {
    state: u8,
    idx: usize,
    actions: Vec<Action>,
    bytes: Vec<u8>,
}

/// A frame the board received: actions and set-points (psi, as the firmware decodes them).
#[derive(Debug, Clone, PartialEq)]
pub struct BoardCommand {
    pub actions: [Action; 4],
    pub setpoint_psi: [Option<f64>; 4],
}

impl CommandReader {
    /// Feeds one byte; a complete frame when its trailer ends.
    pub fn push(&mut self, c: u8) -> Option<BoardCommand> {
        match self.state {
            0 => {
                if c == HEAD[self.idx] {
                    self.idx += 1;
                    if self.idx == 2 {
                        (self.state, self.idx) = (1, 0);
                        self.actions.clear();
                        self.bytes.clear();
                    }
                } else {
                    self.idx = usize::from(c == HEAD[0]);
                }
                None
            }
            1 => {
                if self.actions.len() < 4 {
                    self.actions
                        .push(Action::of(c & 0x0F).unwrap_or(Action::Ignore));
                    self.actions
                        .push(Action::of(c >> 4).unwrap_or(Action::Ignore));
                } else {
                    self.bytes.push(c);
                }
                let need = self.actions.iter().filter(|a| a.takes_setpoint()).count();
                if self.actions.len() == 4 && self.bytes.len() == need {
                    self.state = 2;
                }
                None
            }
            _ => self.trailer(c),
        }
    }

    fn trailer(&mut self, c: u8) -> Option<BoardCommand> {
        if c != TAIL[self.idx] {
            (self.state, self.idx) = (0, 0);
            return None;
        }
        self.idx += 1;
        if self.idx < 2 {
            return None;
        }
        (self.state, self.idx) = (0, 0);
        let mut actions = [Action::Ignore; 4];
        actions.copy_from_slice(&self.actions);
        let mut setpoint_psi = [None; 4];
        let mut next = self.bytes.iter();
        for (a, s) in actions.iter().zip(setpoint_psi.iter_mut()) {
            if a.takes_setpoint() {
                *s = next
                    .next()
                    .map(|&b| FIRMWARE_FULL_PSI * f64::from(b) / 255.0);
            }
        }
        Some(BoardCommand {
            actions,
            setpoint_psi,
        })
    }
}

/// The closure calibration of the authors' host: the controller's closure
/// c (mm, 0 = open, `full_mm` = closed) is the authors' radial change
/// r = c (66.16 - 25) / 2 / `full_mm`, which gives the closure diameter
/// D = max(66.16 - 2 r, 25) mm, and a cubic fit of D (clipped to
/// 23-66.16 mm) gives the closure-muscle pressure, clipped to 0-13.5 psi.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClosureFit {
    /// Pressure (psi) = c[0] D^3 + c[1] D^2 + c[2] D + c[3].
    pub coeffs: [f64; 4],
    /// The controller's closure at the authors' smallest diameter (mm):
    /// the scene's jaw travel, 28 mm.
    pub full_mm: f64,
}

/// The authors' fit (`SoftGrasper.GetPressureFromPosition`).
pub const AUTHORS_FIT: [f64; 4] = [-0.000_416_774_1, 0.054_940_758, -2.522_227_2, 47.950_061];
/// Open diameter (mm): closure 0.
pub const OPEN_DIAMETER_MM: f64 = 66.16;
/// The authors' host never commands a smaller diameter (mm).
pub const MIN_DIAMETER_MM: f64 = 25.0;
/// The fit's range of diameters (mm).
pub const FIT_MIN_DIAMETER_MM: f64 = 23.0;
/// The fit's pressure cap (psi).
pub const MAX_CLOSURE_PSI: f64 = 13.5;

impl Default for ClosureFit {
    fn default() -> Self {
        ClosureFit {
            coeffs: AUTHORS_FIT,
            full_mm: 28.0,
        }
    }
}

impl ClosureFit {
    /// The closure-muscle pressure (psi) for a closure (mm).
    pub fn psi_of_closure(&self, closure_mm: f64) -> f64 {
        let c = if closure_mm.is_finite() {
            closure_mm.max(0.0)
        } else {
            0.0
        };
        let r = c * (OPEN_DIAMETER_MM - MIN_DIAMETER_MM) / 2.0 / self.full_mm;
        let d = (OPEN_DIAMETER_MM - 2.0 * r)
            .max(MIN_DIAMETER_MM)
            .clamp(FIT_MIN_DIAMETER_MM, OPEN_DIAMETER_MM);
        let [a, b, e, f] = self.coeffs;
        (((a * d + b) * d + e) * d + f).clamp(0.0, MAX_CLOSURE_PSI)
    }

    /// The largest closure the fit distinguishes (mm): at the smallest diameter.
    pub fn max_closure_mm(&self) -> f64 {
        self.full_mm
    }

    /// The closure (mm) whose pressure is `psi` (the emulator's grasper:
    /// the fit inverted by bisection; it must rise with the closure, as
    /// the authors' does over its range).
    pub fn closure_of_psi(&self, psi: f64) -> f64 {
        let (mut lo, mut hi) = (0.0, self.max_closure_mm());
        if psi <= self.psi_of_closure(lo) {
            return lo;
        }
        if psi >= self.psi_of_closure(hi) {
            return hi;
        }
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if self.psi_of_closure(mid) < psi {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }

    /// Checks that the pressure rises with the closure over the range
    /// (needed by [`ClosureFit::closure_of_psi`] and by a sane grasp).
    pub fn validate(&self) -> Result<(), String> {
        let n = 200;
        let top = self.max_closure_mm();
        let mut prev = self.psi_of_closure(0.0);
        if !self.coeffs.iter().all(|c| c.is_finite()) {
            return Err("the coefficients must be finite".into());
        }
        if !(self.full_mm.is_finite() && self.full_mm > 0.0) {
            return Err("the full closure must be > 0 mm".into());
        }
        for i in 1..=n {
            let p = self.psi_of_closure(top * i as f64 / n as f64);
            if p < prev {
                return Err(format!(
                    "the pressure must not fall as the closure rises (it does near {:.2} mm)",
                    top * i as f64 / n as f64
                ));
            }
            prev = p;
        }
        if prev <= self.psi_of_closure(0.0) {
            return Err("the pressure must rise with the closure".into());
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn command_frames_round_trip_through_the_firmware_reader() {
        let f = encode_command(
            [
                Action::InflateAndModulate,
                Action::InflateAndStop,
                Action::Hold,
                Action::InflateAndStop,
            ],
            [6.0, 1.5, 9.0, 12.0],
            FIRMWARE_FULL_PSI,
        );
        assert_eq!(&f[..4], &[b'>', b'!', 0x56, 0x50]);
        assert_eq!(f.len(), 2 + 2 + 3 + 2);
        let mut r = CommandReader::default();
        let got: Vec<_> = b"xx>".iter().chain(&f).filter_map(|&c| r.push(c)).collect();
        assert_eq!(got.len(), 1);
        let sp = got[0].setpoint_psi;
        assert!((sp[0].unwrap() - 6.0).abs() < 12.0 / 255.0);
        assert_eq!(sp[2], None);
        assert_eq!(sp[3], Some(12.0));
        let vent = vent_frame();
        assert_eq!(vent, vec![b'>', b'!', 0x22, 0x22, b'!', b'<']);
    }

    #[test]
    fn replies_are_cut_by_size_and_bad_ones_named() {
        let mut r = ReplyReader::default();
        // Pressures whose bytes hold the delimiters themselves.
        let p = [f32::from_le_bytes(*b">!!<"), 1.5, 0.0, -0.25];
        let mut bytes = encode_text("Teensy Ready!");
        bytes.extend(encode_pressures(p));
        let (a, b) = bytes.split_at(9);
        let mut got = r.push(a).unwrap();
        got.extend(r.push(b).unwrap());
        assert_eq!(got[0], Reply::Text("Teensy Ready!".into()));
        assert!(matches!(got[1], Reply::Pressures(q) if q[1] == 1.5 && q[3] == -0.25));
        let mut bad = encode_pressures([0.0; 4]);
        bad[21] = b'>';
        assert!(r.push(&bad).unwrap_err().contains("not \"!<\""));
    }

    #[test]
    fn the_authors_fit_rises_and_inverts() {
        let fit = ClosureFit::default();
        fit.validate().unwrap();
        // D = 66.16 mm (open) and 25 mm (the authors' smallest).
        assert!((fit.psi_of_closure(0.0) - 0.8688).abs() < 1e-3);
        assert!((fit.psi_of_closure(30.0) - 12.72).abs() < 0.01);
        for c in [0.5, 5.0, 12.0, 20.0, 27.0] {
            let back = fit.closure_of_psi(fit.psi_of_closure(c));
            assert!((back - c).abs() < 1e-9, "{c} -> {back}");
        }
        let falling = ClosureFit {
            coeffs: [0.0, 0.0, 1.0, 0.0],
            full_mm: 28.0,
        };
        assert!(falling.validate().is_err());
    }
}
