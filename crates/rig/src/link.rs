//! Transports of the rig protocol: a [`Link`] sends one line and receives
//! one line with a timeout; [`Link::send`] and [`Link::recv`] encode and
//! decode frames over it. Links: [`UdpLink`] (one frame per datagram),
//! [`SerialLink`] (the `serialport` crate, a byte stream cut at newlines),
//! [`MemoryLink`] (an in-process pair) and [`FaultLink`], a seeded wrapper
//! that drops, delays and corrupts frames and counts what it did.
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

    /// Encodes and sends one frame.
    fn send(&mut self, frame: &Frame) -> io::Result<()> {
        self.send_line(&encode(frame))
    }

    /// Receives and decodes one frame.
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
}

/// A parsed rig address.
#[derive(Debug, Clone, PartialEq)]
pub enum Address {
    /// `udp:HOST:PORT`.
    Udp(String),
    /// `serial:PATH[@BAUD]` (default 460800 baud, the authors' Teensy).
    Serial { path: String, baud: u32 },
}

/// Default serial speed (baud).
pub const DEFAULT_BAUD: u32 = 460_800;

impl Address {
    /// Parses `udp:HOST:PORT` or `serial:PATH[@BAUD]`, naming the value on error.
    pub fn parse(s: &str) -> Result<Address, RigError> {
        let bad = |rule: &str| RigError::Address {
            value: s.to_string(),
            rule: rule.to_string(),
        };
        if let Some(rest) = s.strip_prefix("udp:") {
            let (host, port) = rest
                .rsplit_once(':')
                .ok_or_else(|| bad("expected udp:HOST:PORT"))?;
            if host.is_empty() {
                return Err(bad("expected udp:HOST:PORT (the host is empty)"));
            }
            port.parse::<u16>()
                .map_err(|_| bad("the port must be a number 0-65535"))?;
            Ok(Address::Udp(rest.to_string()))
        } else if let Some(rest) = s.strip_prefix("serial:") {
            let (path, baud) = match rest.rsplit_once('@') {
                Some((p, b)) => (
                    p,
                    b.parse::<u32>()
                        .ok()
                        .filter(|&b| b > 0)
                        .ok_or_else(|| bad("the baud rate after @ must be a positive integer"))?,
                ),
                None => (rest, DEFAULT_BAUD),
            };
            if path.is_empty() {
                return Err(bad("expected serial:PATH[@BAUD] (the path is empty)"));
            }
            Ok(Address::Serial {
                path: path.to_string(),
                baud,
            })
        } else {
            Err(bad("expected udp:HOST:PORT or serial:PATH[@BAUD]"))
        }
    }

    /// Opens the host's end of the link.
    pub fn open(&self) -> Result<Box<dyn Link>, RigError> {
        Ok(match self {
            Address::Udp(a) => Box::new(UdpLink::connect(a)?),
            Address::Serial { path, baud } => Box::new(SerialLink::open(path, *baud)?),
        })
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
/// a server ([`UdpLink::listen`]) answers whoever sent the last datagram.
///
/// A reader thread blocks on the socket and hands datagrams over a channel:
/// a socket's own receive timeout is rounded to the kernel's scheduler tick
/// (4 ms and more), too coarse for a fast virtual rig; a channel's is not.
pub struct UdpLink {
    socket: UdpSocket,
    peer: Option<SocketAddr>,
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
                        self.peer = Some(from);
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

/// What a [`FaultLink`] did in one direction.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct FaultCounts {
    /// Frames passed through (including corrupted and delayed ones).
    pub passed: u64,
    /// Sequence numbers of the frames dropped.
    pub dropped_seqs: Vec<u64>,
    /// Sequence numbers of the frames corrupted.
    pub corrupted_seqs: Vec<u64>,
    /// Sequence numbers of the frames delayed.
    pub delayed_seqs: Vec<u64>,
    /// Sequence numbers of the delayed frames not yet delivered.
    pub held_seqs: Vec<u64>,
}

/// Both directions' counts, shared so tests can read them while the link runs.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct FaultStats {
    pub sent: FaultCounts,
    pub received: FaultCounts,
}

/// A link that drops, delays and corrupts frames on both directions with a
/// seeded generator, and records each fault by the frame's sequence number.
pub struct FaultLink<L: Link> {
    inner: L,
    params: FaultParams,
    delay: Duration,
    rng: ChaCha8Rng,
    send_held: VecDeque<(Instant, Vec<u8>)>,
    recv_held: VecDeque<(Instant, Vec<u8>)>,
    stats: Arc<Mutex<FaultStats>>,
}

/// A uniform draw in [0, 1) (53 bits).
pub(crate) fn unit(rng: &mut ChaCha8Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64
}

/// The sequence number field of a line (0 when it has none).
fn seq_of(line: &[u8]) -> u64 {
    std::str::from_utf8(line)
        .ok()
        .and_then(|s| s.split(',').nth(1))
        .and_then(|s| s.parse().ok())
        .unwrap_or(0)
}

enum Fate {
    Drop,
    Hold(Vec<u8>),
    Pass(Vec<u8>),
}

impl<L: Link> FaultLink<L> {
    /// Wraps `inner`; delays are `params.delay_s / time_scale` on the wall clock.
    pub fn new(inner: L, params: FaultParams, time_scale: f64) -> FaultLink<L> {
        FaultLink {
            inner,
            delay: Duration::from_secs_f64(params.delay_s / time_scale.max(1e-9)),
            rng: ChaCha8Rng::seed_from_u64(params.seed),
            params,
            send_held: VecDeque::new(),
            recv_held: VecDeque::new(),
            stats: Arc::new(Mutex::new(FaultStats::default())),
        }
    }

    /// The shared counters.
    pub fn stats(&self) -> Arc<Mutex<FaultStats>> {
        self.stats.clone()
    }

    fn fate(&mut self, line: &[u8], sending: bool) -> Fate {
        let seq = seq_of(line);
        let (drop, corrupt, delayed) = (
            unit(&mut self.rng) < self.params.drop,
            unit(&mut self.rng) < self.params.corrupt,
            unit(&mut self.rng) < self.params.delayed,
        );
        let bit = (self.rng.next_u64() % (line.len().max(1) * 8) as u64) as usize;
        let mut stats = self.stats.lock().unwrap_or_else(|e| e.into_inner());
        let c = if sending {
            &mut stats.sent
        } else {
            &mut stats.received
        };
        if drop {
            c.dropped_seqs.push(seq);
            return Fate::Drop;
        }
        c.passed += 1;
        let mut out = line.to_vec();
        if corrupt && !out.is_empty() {
            out[bit / 8] ^= 1 << (bit % 8);
            c.corrupted_seqs.push(seq);
        }
        if delayed && !self.delay.is_zero() {
            c.delayed_seqs.push(seq);
            c.held_seqs.push(seq);
            Fate::Hold(out)
        } else {
            Fate::Pass(out)
        }
    }

    fn release(&mut self, sending: bool) -> Option<Vec<u8>> {
        let q = if sending {
            &mut self.send_held
        } else {
            &mut self.recv_held
        };
        if q.front().is_some_and(|(t, _)| *t <= Instant::now()) {
            let line = q.pop_front().map(|(_, l)| l);
            let mut stats = self.stats.lock().unwrap_or_else(|e| e.into_inner());
            let c = if sending {
                &mut stats.sent
            } else {
                &mut stats.received
            };
            if let Some(l) = &line {
                let seq = seq_of(l);
                if let Some(i) = c.held_seqs.iter().position(|&s| s == seq) {
                    c.held_seqs.remove(i);
                }
            }
            line
        } else {
            None
        }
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
            Fate::Drop => Ok(()),
            Fate::Hold(l) => {
                self.send_held.push_back((Instant::now() + self.delay, l));
                Ok(())
            }
            Fate::Pass(l) => self.inner.send_line(&l),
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
            for (t, _) in self.recv_held.iter().chain(&self.send_held) {
                wait = wait.min(t.saturating_duration_since(now));
            }
            match self.inner.recv_line(wait.max(Duration::from_micros(200)))? {
                None => {}
                Some(l) => match self.fate(&l, false) {
                    Fate::Drop => {}
                    Fate::Hold(l) => self.recv_held.push_back((Instant::now() + self.delay, l)),
                    Fate::Pass(l) => return Ok(Some(l)),
                },
            }
        }
    }

    fn describe(&self) -> String {
        format!("{} (with faults)", self.inner.describe())
    }
}

/// A random bit flip helper for tests of receivers: `line` with bit `bit` flipped.
pub fn flip_bit(line: &[u8], bit: usize) -> Vec<u8> {
    let mut out = line.to_vec();
    out[bit / 8] ^= 1 << (bit % 8);
    out
}
