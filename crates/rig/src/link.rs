//! Transports of the rig protocol: a [`Link`] sends one line and receives
//! one line with a timeout; [`Link::send`] and [`Link::recv`] encode and
//! decode frames over it. Links: [`UdpLink`] (one frame per datagram),
//! [`SerialLink`] (the `serialport` crate, a byte stream cut at newlines),
//! [`MemoryLink`] (an in-process pair) and [`FaultLink`], a seeded wrapper
//! that drops, delays and corrupts frames and counts what it did; each
//! frame's fate is [`FaultParams::fate`], a pure function of the seed and
//! the frame's direction, type, number and copy index.
//!
//! Not here: sequence numbers and what frames mean (the two sides do that).

use std::collections::VecDeque;
use std::io::{self, Read, Write};
use std::net::{SocketAddr, ToSocketAddrs, UdpSocket};
use std::sync::mpsc::{channel, Receiver, RecvTimeoutError, Sender};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::error::{DecodeError, RigError};
use crate::frame::{decode, encode, Frame, LineReader};

/// What one receive produced.
#[derive(Debug, Clone, PartialEq)]
pub enum Received {
    /// A frame that decoded (its sequence number still to be checked).
    Frame(Frame),
    /// A line that did not decode: count it and drop it.
    Corrupt(DecodeError),
    /// Nothing within the timeout.
    Timeout,
}

/// One end of a line-based transport.
pub trait Link: Send {
    /// Sends one line (newline included).
    fn send_line(&mut self, line: &[u8]) -> io::Result<()>;
    /// The next line (newline included), or `None` after `timeout`.
    fn recv_line(&mut self, timeout: Duration) -> io::Result<Option<Vec<u8>>>;
    /// Where the link goes, for messages.
    fn describe(&self) -> String;

    /// Where the last line received came from: the sender's address on a
    /// server UDP link, `None` on a point-to-point link (serial, memory,
    /// a client socket), where only one peer can speak.
    fn last_source(&self) -> Option<String> {
        None
    }

    /// Sends the following lines to `to` (an address [`Link::last_source`]
    /// gave) on a server UDP link; point-to-point links ignore it.
    fn reply_to(&mut self, _to: &str) {}

    /// Encodes and sends one frame as a line of its body alone (the
    /// version-1 layout; the two sides send [`crate::wire::Wire`] lines).
    fn send(&mut self, frame: &Frame) -> io::Result<()> {
        self.send_line(&encode(frame))
    }

    /// Receives one line and decodes it as a frame's body alone (see [`Link::send`]).
    fn recv(&mut self, timeout: Duration) -> io::Result<Received> {
        Ok(match self.recv_line(timeout)? {
            None => Received::Timeout,
            Some(line) => match decode(&line) {
                Ok(f) => Received::Frame(f),
                Err(e) => Received::Corrupt(e),
            },
        })
    }
}

impl<L: Link + ?Sized> Link for Box<L> {
    fn send_line(&mut self, line: &[u8]) -> io::Result<()> {
        (**self).send_line(line)
    }
    fn recv_line(&mut self, timeout: Duration) -> io::Result<Option<Vec<u8>>> {
        (**self).recv_line(timeout)
    }
    fn describe(&self) -> String {
        (**self).describe()
    }
    fn last_source(&self) -> Option<String> {
        (**self).last_source()
    }
    fn reply_to(&mut self, to: &str) {
        (**self).reply_to(to)
    }
}

fn resolve(address: &str) -> Result<SocketAddr, RigError> {
    let io_err = |source| RigError::Link {
        address: format!("udp:{address}"),
        source,
    };
    address
        .to_socket_addrs()
        .map_err(io_err)?
        .next()
        .ok_or_else(|| io_err(io::Error::other("the host resolves to no address")))
}

/// One frame per datagram. A client ([`UdpLink::connect`]) talks to one rig;
/// a server ([`UdpLink::listen`]) sends to the first address it heard from
/// until told another ([`Link::reply_to`]: the rig answers its session's
/// host), and says where each datagram came from ([`Link::last_source`]).
///
/// A reader thread blocks on the socket and hands datagrams over a channel:
/// a socket's own receive timeout is rounded to the kernel's scheduler tick
/// (4 ms and more), too coarse for a fast virtual rig; a channel's is not.
pub struct UdpLink {
    socket: UdpSocket,
    peer: Option<SocketAddr>,
    /// The sender of the last datagram received.
    from: Option<SocketAddr>,
    connected: bool,
    rx: Receiver<io::Result<(Vec<u8>, SocketAddr)>>,
    pending: VecDeque<Vec<u8>>,
    name: String,
}

fn reader(socket: UdpSocket, connected: bool) -> Receiver<io::Result<(Vec<u8>, SocketAddr)>> {
    let (tx, rx) = channel();
    std::thread::spawn(move || {
        let _ = socket.set_read_timeout(Some(Duration::from_millis(50)));
        let mut buf = [0u8; 2048];
        loop {
            let got = if connected {
                socket
                    .recv(&mut buf)
                    .and_then(|n| Ok((n, socket.peer_addr()?)))
            } else {
                socket.recv_from(&mut buf)
            };
            let msg = match got {
                Ok((n, from)) => Ok((buf[..n].to_vec(), from)),
                Err(e)
                    if matches!(
                        e.kind(),
                        io::ErrorKind::WouldBlock | io::ErrorKind::TimedOut
                    ) =>
                {
                    // Nothing: check that the link still exists.
                    continue_or_stop(&tx)?;
                    continue;
                }
                Err(e) => Err(e),
            };
            if tx.send(msg).is_err() {
                return Some(());
            }
        }
    });
    rx
}

/// `None` (stop the reader) once the link's end is gone.
fn continue_or_stop<T>(tx: &Sender<io::Result<T>>) -> Option<()> {
    // Sending nothing is not possible; probe with a timed-out marker.
    tx.send(Err(io::Error::from(io::ErrorKind::TimedOut))).ok()
}

impl UdpLink {
    /// A client socket connected to the rig at `HOST:PORT`.
    pub fn connect(address: &str) -> Result<UdpLink, RigError> {
        let peer = resolve(address)?;
        let io_err = |source| RigError::Link {
            address: format!("udp:{address}"),
            source,
        };
        let local: SocketAddr = if peer.is_ipv4() {
            "0.0.0.0:0"
        } else {
            "[::]:0"
        }
        .parse()
        .map_err(|_| io_err(io::Error::other("no local address")))?;
        let socket = UdpSocket::bind(local).map_err(io_err)?;
        socket.connect(peer).map_err(io_err)?;
        let rx = reader(socket.try_clone().map_err(io_err)?, true);
        Ok(UdpLink {
            socket,
            peer: Some(peer),
            from: None,
            connected: true,
            rx,
            pending: VecDeque::new(),
            name: format!("udp:{address}"),
        })
    }

    /// A server socket bound to `HOST:PORT`.
    pub fn listen(address: &str) -> Result<UdpLink, RigError> {
        let at = resolve(address)?;
        let io_err = |source| RigError::Link {
            address: format!("udp:{address}"),
            source,
        };
        let socket = UdpSocket::bind(at).map_err(io_err)?;
        let rx = reader(socket.try_clone().map_err(io_err)?, false);
        Ok(UdpLink {
            socket,
            peer: None,
            from: None,
            connected: false,
            rx,
            pending: VecDeque::new(),
            name: format!("udp:{address}"),
        })
    }

    /// The bound local address (to learn the port after binding port 0).
    pub fn local_addr(&self) -> io::Result<SocketAddr> {
        self.socket.local_addr()
    }
}

impl Link for UdpLink {
    fn send_line(&mut self, line: &[u8]) -> io::Result<()> {
        match (self.connected, self.peer) {
            (true, _) => self.socket.send(line).map(|_| ()),
            (false, Some(p)) => self.socket.send_to(line, p).map(|_| ()),
            // No peer yet: nobody to talk to.
            (false, None) => Ok(()),
        }
    }

    fn recv_line(&mut self, timeout: Duration) -> io::Result<Option<Vec<u8>>> {
        let until = Instant::now() + timeout;
        loop {
            if let Some(l) = self.pending.pop_front() {
                return Ok(Some(l));
            }
            let left = until.saturating_duration_since(Instant::now());
            match self.rx.recv_timeout(left) {
                Ok(Ok((bytes, from))) => {
                    if !self.connected {
                        self.from = Some(from);
                        self.peer.get_or_insert(from);
                    }
                    // A datagram may hold several lines; a tail without a
                    // newline is passed on as it is (and fails to decode).
                    let mut rest = &bytes[..];
                    while !rest.is_empty() {
                        let cut = rest
                            .iter()
                            .position(|&c| c == b'\n')
                            .map_or(rest.len(), |i| i + 1);
                        self.pending.push_back(rest[..cut].to_vec());
                        rest = &rest[cut..];
                    }
                }
                Ok(Err(e)) if e.kind() == io::ErrorKind::TimedOut => {}
                Ok(Err(e)) => return Err(e),
                Err(RecvTimeoutError::Timeout) => return Ok(None),
                Err(RecvTimeoutError::Disconnected) => {
                    return Err(io::Error::other("the UDP reader stopped"))
                }
            }
        }
    }

    fn describe(&self) -> String {
        self.name.clone()
    }

    fn last_source(&self) -> Option<String> {
        self.from.map(|a| a.to_string())
    }

    fn reply_to(&mut self, to: &str) {
        if let (false, Ok(a)) = (self.connected, to.parse()) {
            self.peer = Some(a);
        }
    }
}

/// A serial port (any path the OS opens: /dev/ttyACM0, a pseudo-terminal).
pub struct SerialLink {
    port: Box<dyn serialport::SerialPort>,
    reader: LineReader,
    pending: VecDeque<Vec<u8>>,
    name: String,
}

impl SerialLink {
    /// Opens `path` at `baud` (8N1, no flow control).
    pub fn open(path: &str, baud: u32) -> Result<SerialLink, RigError> {
        let port = serialport::new(path, baud)
            .timeout(Duration::from_millis(10))
            .open()
            .map_err(|e| RigError::Serial {
                path: path.to_string(),
                message: e.to_string(),
            })?;
        Ok(SerialLink::from_port(port, format!("serial:{path}@{baud}")))
    }

    /// Wraps an open port (tests: one end of a pseudo-terminal pair).
    pub fn from_port(port: Box<dyn serialport::SerialPort>, name: String) -> SerialLink {
        SerialLink {
            port,
            reader: LineReader::default(),
            pending: VecDeque::new(),
            name,
        }
    }
}

impl Link for SerialLink {
    fn send_line(&mut self, line: &[u8]) -> io::Result<()> {
        self.port.write_all(line)?;
        self.port.flush()
    }

    fn recv_line(&mut self, timeout: Duration) -> io::Result<Option<Vec<u8>>> {
        let until = Instant::now() + timeout;
        loop {
            if let Some(l) = self.pending.pop_front() {
                return Ok(Some(l));
            }
            let left = until.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Ok(None);
            }
            self.port
                .set_timeout(left.max(Duration::from_millis(1)))
                .map_err(io::Error::other)?;
            let mut buf = [0u8; 256];
            match self.port.read(&mut buf) {
                Ok(0) => {}
                Ok(n) => self.pending.extend(self.reader.push(&buf[..n])),
                Err(e) if e.kind() == io::ErrorKind::TimedOut => {}
                Err(e) => return Err(e),
            }
        }
    }

    fn describe(&self) -> String {
        self.name.clone()
    }
}

/// One end of an in-process pair ([`memory_pair`]). When the other end is
/// gone, receiving waits out the timeout and returns nothing, as a silent
/// wire would.
pub struct MemoryLink {
    tx: Sender<Vec<u8>>,
    rx: Receiver<Vec<u8>>,
    name: &'static str,
}

/// Two connected in-memory ends: (host end, rig end).
pub fn memory_pair() -> (MemoryLink, MemoryLink) {
    let (a_tx, a_rx) = channel();
    let (b_tx, b_rx) = channel();
    (
        MemoryLink {
            tx: a_tx,
            rx: b_rx,
            name: "memory:host",
        },
        MemoryLink {
            tx: b_tx,
            rx: a_rx,
            name: "memory:rig",
        },
    )
}

impl Link for MemoryLink {
    fn send_line(&mut self, line: &[u8]) -> io::Result<()> {
        // A gone peer is a silent wire, not an error.
        let _ = self.tx.send(line.to_vec());
        Ok(())
    }
    fn recv_line(&mut self, timeout: Duration) -> io::Result<Option<Vec<u8>>> {
        match self.rx.recv_timeout(timeout) {
            Ok(l) => Ok(Some(l)),
            Err(RecvTimeoutError::Timeout) => Ok(None),
            Err(RecvTimeoutError::Disconnected) => {
                std::thread::sleep(timeout);
                Ok(None)
            }
        }
    }
    fn describe(&self) -> String {
        self.name.to_string()
    }
}

/// Faults to inject, per direction, as probabilities per frame.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct FaultParams {
    /// Probability a frame is dropped.
    pub drop: f64,
    /// Probability a frame has one bit flipped.
    pub corrupt: f64,
    /// Probability a frame is held back by `delay_s`.
    pub delayed: f64,
    /// The delay (s of rig time; divided by the time scale on the wall clock).
    pub delay_s: f64,
    pub seed: u64,
}

impl Default for FaultParams {
    fn default() -> Self {
        FaultParams {
            drop: 0.0,
            corrupt: 0.0,
            delayed: 0.0,
            delay_s: 0.0,
            seed: 0,
        }
    }
}

impl FaultParams {
    /// Parses `drop=0.2,delay=0.1,delayed=0.1,corrupt=0.05,seed=1` (any
    /// subset; unknown keys and out-of-range values are refused by name).
    pub fn parse(s: &str) -> Result<FaultParams, RigError> {
        let mut p = FaultParams::default();
        for item in s.split(',').filter(|i| !i.is_empty()) {
            let (k, v) = item
                .split_once('=')
                .ok_or_else(|| RigError::param("--faults", item, "expected NAME=VALUE"))?;
            let x: f64 = v
                .parse()
                .map_err(|_| RigError::param(&format!("--faults {k}"), v, "not a number"))?;
            let prob = |x: f64| {
                if (0.0..=1.0).contains(&x) {
                    Ok(x)
                } else {
                    Err(RigError::param(
                        &format!("--faults {k}"),
                        x,
                        "must be a probability in [0, 1]",
                    ))
                }
            };
            match k {
                "drop" => p.drop = prob(x)?,
                "corrupt" => p.corrupt = prob(x)?,
                "delayed" => p.delayed = prob(x)?,
                "delay" if x.is_finite() && (0.0..=10.0).contains(&x) => p.delay_s = x,
                "delay" => {
                    return Err(RigError::param("--faults delay", x, "must be in [0, 10] s"))
                }
                "seed" if x >= 0.0 && x.fract() == 0.0 => p.seed = x as u64,
                "seed" => {
                    return Err(RigError::param(
                        "--faults seed",
                        x,
                        "must be a non-negative integer",
                    ))
                }
                _ => {
                    return Err(RigError::param(
                        "--faults",
                        k,
                        "unknown fault (drop, corrupt, delayed, delay, seed)",
                    ))
                }
            }
        }
        Ok(p)
    }
}

/// Which way a frame crosses a [`FaultLink`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Direction {
    /// Sent by the wrapped side (the host's commands).
    Sent,
    /// Received by the wrapped side (the rig's states).
    Received,
}

/// What identifies a frame for fault injection: the type and sequence
/// number at the head of its line (`$TYPE,SEQ,`), as sent, before any fault.
/// A line without both (garbage, which neither side sends) has the type `?`
/// and, as its number, the FNV-1a hash of the whole line: a deterministic
/// key, so that its fate too depends on nothing but the seed and its bytes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct FrameKey {
    /// The type's ASCII bytes, zero-padded (`?` for a line without one).
    kind: [u8; 7],
    /// The sequence number (the line's hash for a line without one).
    pub seq: u64,
    /// Whether the line had a type and a number.
    parsed: bool,
}

impl FrameKey {
    /// The key of a `kind` frame (1-7 upper-case letters, as on the line)
    /// numbered `seq`; `None` for another `kind`.
    pub fn new(kind: &str, seq: u64) -> Option<FrameKey> {
        let b = kind.as_bytes();
        if b.is_empty() || b.len() > 7 || !b.iter().all(u8::is_ascii_uppercase) {
            return None;
        }
        let mut k = [0u8; 7];
        k[..b.len()].copy_from_slice(b);
        Some(FrameKey {
            kind: k,
            seq,
            parsed: true,
        })
    }

    /// The key of a line (newline included or not).
    pub fn of_line(line: &[u8]) -> FrameKey {
        let parsed = (|| {
            let rest = line.strip_prefix(b"$")?;
            let comma = rest.iter().position(|&c| c == b',')?;
            let digits = &rest[comma + 1..];
            let end = digits
                .iter()
                .position(|c| !c.is_ascii_digit())
                .unwrap_or(digits.len());
            if end == 0 || !matches!(digits.get(end), Some(b',' | b'*')) {
                return None;
            }
            let seq = std::str::from_utf8(&digits[..end]).ok()?.parse().ok()?;
            FrameKey::new(std::str::from_utf8(&rest[..comma]).ok()?, seq)
        })();
        parsed.unwrap_or_else(|| {
            // FNV-1a, 64 bits.
            let hash = line.iter().fold(0xcbf2_9ce4_8422_2325_u64, |h, &c| {
                (h ^ u64::from(c)).wrapping_mul(0x0100_0000_01b3)
            });
            FrameKey {
                kind: *b"?\0\0\0\0\0\0",
                seq: hash,
                parsed: false,
            }
        })
    }

    /// The type (`?` for a line without one).
    pub fn kind(&self) -> &str {
        let n = self.kind.iter().position(|&c| c == 0).unwrap_or(7);
        std::str::from_utf8(&self.kind[..n]).unwrap_or("?")
    }

    /// The sequence number as the records by number list it: 0 for a line without one.
    pub fn record_seq(&self) -> u64 {
        if self.parsed {
            self.seq
        } else {
            0
        }
    }
}

/// What happens to one frame in a [`FaultLink`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Fate {
    /// Never delivered.
    pub dropped: bool,
    /// Delivered with this bit flipped (bit `b % 8` of byte `b / 8`); never
    /// for a dropped frame.
    pub corrupt_bit: Option<usize>,
    /// Held back by the delay; never for a dropped frame, nor with no delay.
    pub delayed: bool,
}

impl Fate {
    /// Dropped, corrupted or delayed.
    pub fn faulty(&self) -> bool {
        self.dropped || self.corrupt_bit.is_some() || self.delayed
    }
}

impl FaultParams {
    /// The fate of a frame: a pure function of the seed, the direction, the
    /// frame's type and number ([`FrameKey`]) and its copy index (0 for the
    /// first frame with that key, 1 for the next: the host sends every
    /// `CMD` twice), so the fault pattern is fixed by the seed whatever the
    /// threads' timing. `line_len` (bytes) only bounds the flipped bit.
    ///
    /// ChaCha8 keyed by all five (the seed, a direction byte, the type's 7
    /// bytes, the number, the copy index: 32 bytes, one key per frame)
    /// gives the draws in this order: drop, corrupt, delay (each uniform in
    /// [0, 1) against its probability), then the bit.
    pub fn fate(&self, direction: Direction, key: &FrameKey, copy: u64, line_len: usize) -> Fate {
        let mut k = [0u8; 32];
        k[..8].copy_from_slice(&self.seed.to_le_bytes());
        k[8] = match direction {
            Direction::Sent => 0,
            Direction::Received => 1,
        };
        k[9..16].copy_from_slice(&key.kind);
        k[16..24].copy_from_slice(&key.seq.to_le_bytes());
        k[24..].copy_from_slice(&copy.to_le_bytes());
        let mut rng = ChaCha8Rng::from_seed(k);
        let dropped = unit(&mut rng) < self.drop;
        let corrupt = unit(&mut rng) < self.corrupt;
        let delayed = unit(&mut rng) < self.delayed;
        let bit = (rng.next_u64() % (line_len.max(1) * 8) as u64) as usize;
        Fate {
            dropped,
            corrupt_bit: (!dropped && corrupt && line_len > 0).then_some(bit),
            delayed: !dropped && delayed && self.delay_s > 0.0,
        }
    }
}

/// One faulty frame, as [`FaultLink`] recorded it.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct FrameFault {
    /// The frame's type (`?` for a line without one).
    pub kind: String,
    /// Its sequence number (the line's hash for a line without one).
    pub seq: u64,
    /// Its copy index (see [`FaultParams::fate`]).
    pub copy: u64,
    pub dropped: bool,
    pub corrupt_bit: Option<usize>,
    pub delayed: bool,
}

/// What a [`FaultLink`] did in one direction.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct FaultCounts {
    /// Frames passed through (including corrupted and delayed ones).
    pub passed: u64,
    /// Sequence numbers of the frames dropped (0 for a line without one).
    pub dropped_seqs: Vec<u64>,
    /// Sequence numbers of the frames corrupted.
    pub corrupted_seqs: Vec<u64>,
    /// Sequence numbers of the frames delayed.
    pub delayed_seqs: Vec<u64>,
    /// Sequence numbers of the delayed frames not yet delivered.
    pub held_seqs: Vec<u64>,
    /// Every faulty frame with its type, number, copy index and fate, in
    /// the order the link saw them.
    pub frames: Vec<FrameFault>,
}

/// Both directions' counts, shared so tests can read them while the link runs.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct FaultStats {
    pub sent: FaultCounts,
    pub received: FaultCounts,
}

/// How many earlier frames of one direction a [`FaultLink`] searches for
/// an earlier copy of a frame (the copy index): copies are sent back to
/// back, and both sides number their frames afresh each time, so a key
/// seen again further back than this is a new session's frame (copy 0 again).
pub const COPY_WINDOW: usize = 64;

/// A link that drops, delays and corrupts frames on both directions, each
/// frame's fate drawn by [`FaultParams::fate`] from the seed and the frame's
/// direction, type, number and copy index (so the pattern does not depend
/// on the order in which the two directions' frames interleave), and that
/// records each fault by the frame's sequence number.
pub struct FaultLink<L: Link> {
    inner: L,
    params: FaultParams,
    delay: Duration,
    /// The last [`COPY_WINDOW`] keys per direction with their copy index.
    recent_sent: VecDeque<(FrameKey, u64)>,
    recent_received: VecDeque<(FrameKey, u64)>,
    /// Delayed lines: when they fall due, the number recorded, the line.
    send_held: VecDeque<(Instant, u64, Vec<u8>)>,
    recv_held: VecDeque<(Instant, u64, Vec<u8>)>,
    stats: Arc<Mutex<FaultStats>>,
}

/// A uniform draw in [0, 1) (53 bits).
pub(crate) fn unit(rng: &mut ChaCha8Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64
}

/// The copy index of `key` given the keys before it, which it joins.
fn copy_index(recent: &mut VecDeque<(FrameKey, u64)>, key: FrameKey) -> u64 {
    let copy = recent
        .iter()
        .rev()
        .find(|(k, _)| *k == key)
        .map_or(0, |(_, c)| c + 1);
    if recent.len() == COPY_WINDOW {
        recent.pop_front();
    }
    recent.push_back((key, copy));
    copy
}

enum Outcome {
    Drop,
    /// Held back: the number recorded and the line.
    Hold(u64, Vec<u8>),
    Pass(Vec<u8>),
}

impl<L: Link> FaultLink<L> {
    /// Wraps `inner`; delays are `params.delay_s / time_scale` on the wall clock.
    pub fn new(inner: L, params: FaultParams, time_scale: f64) -> FaultLink<L> {
        FaultLink {
            inner,
            delay: Duration::from_secs_f64(params.delay_s / time_scale.max(1e-9)),
            params,
            recent_sent: VecDeque::new(),
            recent_received: VecDeque::new(),
            send_held: VecDeque::new(),
            recv_held: VecDeque::new(),
            stats: Arc::new(Mutex::new(FaultStats::default())),
        }
    }

    /// The shared counters.
    pub fn stats(&self) -> Arc<Mutex<FaultStats>> {
        self.stats.clone()
    }

    fn fate(&mut self, line: &[u8], sending: bool) -> Outcome {
        let key = FrameKey::of_line(line);
        let (direction, recent) = if sending {
            (Direction::Sent, &mut self.recent_sent)
        } else {
            (Direction::Received, &mut self.recent_received)
        };
        let copy = copy_index(recent, key);
        let fate = self.params.fate(direction, &key, copy, line.len());
        let seq = key.record_seq();
        let mut stats = self.stats.lock().unwrap_or_else(|e| e.into_inner());
        let c = if sending {
            &mut stats.sent
        } else {
            &mut stats.received
        };
        if fate.faulty() {
            c.frames.push(FrameFault {
                kind: key.kind().to_string(),
                seq: key.seq,
                copy,
                dropped: fate.dropped,
                corrupt_bit: fate.corrupt_bit,
                delayed: fate.delayed,
            });
        }
        if fate.dropped {
            c.dropped_seqs.push(seq);
            return Outcome::Drop;
        }
        c.passed += 1;
        let mut out = line.to_vec();
        if let Some(bit) = fate.corrupt_bit {
            out[bit / 8] ^= 1 << (bit % 8);
            c.corrupted_seqs.push(seq);
        }
        if fate.delayed {
            c.delayed_seqs.push(seq);
            c.held_seqs.push(seq);
            Outcome::Hold(seq, out)
        } else {
            Outcome::Pass(out)
        }
    }

    fn release(&mut self, sending: bool) -> Option<Vec<u8>> {
        let q = if sending {
            &mut self.send_held
        } else {
            &mut self.recv_held
        };
        if q.front().is_none_or(|(t, _, _)| *t > Instant::now()) {
            return None;
        }
        let (_, seq, line) = q.pop_front()?;
        let mut stats = self.stats.lock().unwrap_or_else(|e| e.into_inner());
        let c = if sending {
            &mut stats.sent
        } else {
            &mut stats.received
        };
        // By the number recorded when it was held, not one parsed from the
        // line: a corrupted line may carry another.
        if let Some(i) = c.held_seqs.iter().position(|&s| s == seq) {
            c.held_seqs.remove(i);
        }
        Some(line)
    }

    fn flush_sends(&mut self) -> io::Result<()> {
        while let Some(l) = self.release(true) {
            self.inner.send_line(&l)?;
        }
        Ok(())
    }
}

impl<L: Link> Link for FaultLink<L> {
    fn send_line(&mut self, line: &[u8]) -> io::Result<()> {
        self.flush_sends()?;
        match self.fate(line, true) {
            Outcome::Drop => Ok(()),
            Outcome::Hold(seq, l) => {
                self.send_held
                    .push_back((Instant::now() + self.delay, seq, l));
                Ok(())
            }
            Outcome::Pass(l) => self.inner.send_line(&l),
        }
    }

    fn recv_line(&mut self, timeout: Duration) -> io::Result<Option<Vec<u8>>> {
        let until = Instant::now() + timeout;
        loop {
            self.flush_sends()?;
            if let Some(l) = self.release(false) {
                return Ok(Some(l));
            }
            let now = Instant::now();
            if now >= until {
                return Ok(None);
            }
            // Wake for the first held frame that falls due before the timeout.
            let mut wait = until - now;
            for (t, _, _) in self.recv_held.iter().chain(&self.send_held) {
                wait = wait.min(t.saturating_duration_since(now));
            }
            match self.inner.recv_line(wait.max(Duration::from_micros(200)))? {
                None => {}
                Some(l) => match self.fate(&l, false) {
                    Outcome::Drop => {}
                    Outcome::Hold(seq, l) => {
                        self.recv_held
                            .push_back((Instant::now() + self.delay, seq, l))
                    }
                    Outcome::Pass(l) => return Ok(Some(l)),
                },
            }
        }
    }

    fn describe(&self) -> String {
        format!("{} (with faults)", self.inner.describe())
    }

    fn last_source(&self) -> Option<String> {
        self.inner.last_source()
    }

    fn reply_to(&mut self, to: &str) {
        self.inner.reply_to(to)
    }
}

/// A random bit flip helper for tests of receivers: `line` with bit `bit` flipped.
pub fn flip_bit(line: &[u8], bit: usize) -> Vec<u8> {
    let mut out = line.to_vec();
    out[bit / 8] ^= 1 << (bit % 8);
    out
}
