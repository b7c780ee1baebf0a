//! The host's two device drivers of the legacy link, each on its own
//! thread: the gantry's (a move when the controller's set-point calls
//! for one and the queue bound allows it, then an `M114` position poll,
//! every third of a tick) and the grasper board's (a frame with the
//! set-points every `tick / polls`, its pressures summed for the next
//! state). They share [`Shared`] with the link; a device that stays
//! silent past its timeout or answers something malformed sets
//! [`Shared::fault`] and gets the safe action at once (best effort).

use std::io::{Read, Write};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use crate::error::RigError;
use crate::legacy::board::{self, Action, Reply, ReplyReader};
use crate::legacy::gantry::{self, MoveQueue};
use crate::legacy::spec::{LegacySpec, Port};

/// Longest wait for the emulator's reset (s of rig time): it answers
/// once its gantry is back at its start, as `G28` does after homing.
pub const RESET_WAIT_S: f64 = 30.0;

/// What the board is told.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BoardMode {
    /// Before the first `ARM`: every port HOLD (polls only).
    Idle,
    /// Closure muscle modulated to its set-point, pads inflated to theirs and held.
    Armed,
    /// Every port vented (after a SAFE, until the next `ARM`).
    Vented,
}

/// State shared by the link and the device threads.
#[derive(Debug)]
pub struct Shared {
    /// Gantry set-point (machine mm), `None` to stay.
    pub want_machine_mm: Option<[f64; 3]>,
    pub feed_mm_s: f64,
    pub closure_psi: f64,
    pub pad_psi: f64,
    pub mode: BoardMode,
    /// A quick stop to send (set by the link, cleared by the gantry thread).
    pub quick_stop: bool,
    /// An emulator reset to send (seed, mass g).
    pub reset: Option<(u64, f64)>,
    /// A reset asked and not yet answered with its first position poll.
    pub resetting: bool,
    /// Measured position (machine mm) and when it was polled.
    pub pos_machine_mm: [f64; 3],
    pub pos_at: Instant,
    pub object_mm: Option<[f64; 3]>,
    /// Pressures summed since the last state, their count, the last one.
    pub p_sum: [f64; 4],
    pub p_n: u32,
    pub p_last: [f64; 4],
    /// The first device fault (silence or a malformed answer), named.
    pub fault: Option<String>,
    /// The threads end (after their safe action).
    pub quit: bool,
    pub counts: Counts,
}

/// What the drivers counted.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct Counts {
    pub gantry_moves: u64,
    pub gantry_polls: u64,
    /// Moves the queue bound held back or shortened.
    pub moves_limited: u64,
    pub board_polls: u64,
    /// Slowest `ok` and board reply (ms of wall clock).
    pub gantry_ok_max_ms: f64,
    pub board_reply_max_ms: f64,
    /// Largest motion the bound let be queued (mm).
    pub queued_max_mm: f64,
}

pub(crate) fn lock(s: &Mutex<Shared>) -> MutexGuard<'_, Shared> {
    s.lock().unwrap_or_else(|e| e.into_inner())
}

/// One open serial port.
pub struct SerialPort {
    port: Box<dyn serialport::SerialPort>,
    pub name: String,
}

impl SerialPort {
    /// Opens `p` (8N1, no flow control), naming the port on failure.
    pub fn open(p: &Port) -> Result<SerialPort, RigError> {
        let port = serialport::new(&p.path, p.baud)
            .timeout(Duration::from_millis(10))
            .open()
            .map_err(|e| RigError::Serial {
                path: p.path.clone(),
                message: e.to_string(),
            })?;
        Ok(SerialPort {
            port,
            name: format!("serial:{}@{}", p.path, p.baud),
        })
    }

    pub fn write(&mut self, b: &[u8]) -> Result<(), String> {
        self.port
            .write_all(b)
            .and_then(|_| self.port.flush())
            .map_err(|e| format!("write failed: {e}"))
    }

    /// Bytes that arrive before `deadline` (at least one, or none at the deadline).
    pub fn read(&mut self, deadline: Instant) -> Result<Vec<u8>, String> {
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return Ok(Vec::new());
        }
        let _ = self.port.set_timeout(left);
        let mut buf = [0u8; 512];
        match self.port.read(&mut buf) {
            Ok(n) => Ok(buf[..n].to_vec()),
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => Ok(Vec::new()),
            Err(e) => Err(format!("read failed: {e}")),
        }
    }
}

/// The gantry's line-by-line conversation.
pub struct Gantry {
    pub port: SerialPort,
    buf: Vec<u8>,
    /// Wall-clock timeout of a line's `ok`.
    timeout: Duration,
    pub emulator: bool,
    pub firmware: String,
}

impl Gantry {
    pub fn new(port: SerialPort, timeout: Duration) -> Gantry {
        Gantry {
            port,
            buf: Vec::new(),
            timeout,
            emulator: false,
            firmware: String::new(),
        }
    }

    fn next_line(&mut self, deadline: Instant) -> Result<Option<String>, String> {
        loop {
            if let Some(i) = self.buf.iter().position(|&c| c == b'\n') {
                let raw: Vec<u8> = self.buf.drain(..=i).collect();
                let text = &raw[..raw.len() - 1];
                let text = text.strip_suffix(b"\r").unwrap_or(text);
                if !text.iter().all(|&c| (0x20..0x7F).contains(&c)) {
                    return Err(format!(
                        "malformed reply {:?} (not printable text)",
                        String::from_utf8_lossy(text)
                    ));
                }
                return Ok(Some(String::from_utf8_lossy(text).into_owned()));
            }
            if self.buf.len() > 4096 {
                return Err("malformed reply (a line of over 4096 bytes)".into());
            }
            let got = self.port.read(deadline)?;
            if got.is_empty() {
                return Ok(None);
            }
            self.buf.extend(got);
        }
    }

    /// Sends `line` and collects the lines before its `ok` within `wait`.
    pub fn command_within(&mut self, line: &str, wait: Duration) -> Result<Vec<String>, String> {
        let sent = Instant::now();
        self.port.write(line.as_bytes())?;
        let deadline = sent + wait;
        let mut lines = Vec::new();
        loop {
            match self.next_line(deadline)? {
                None => {
                    return Err(format!(
                        "silent: no ok to {:?} within {:.3} s",
                        line.trim_end(),
                        wait.as_secs_f64()
                    ))
                }
                Some(l) if l == "ok" || l.starts_with("ok ") => return Ok(lines),
                Some(l) if l.starts_with("Error") || l.starts_with("!!") => {
                    return Err(format!("answered {:?} to {:?}", l, line.trim_end()))
                }
                Some(l) => lines.push(l),
            }
        }
    }

    pub fn command(&mut self, line: &str) -> Result<Vec<String>, String> {
        self.command_within(line, self.timeout)
    }

    /// `M114`: the stepper counts.
    pub fn counts(&mut self) -> Result<[i64; 3], String> {
        let lines = self.command(gantry::POSITION)?;
        lines
            .iter()
            .find_map(|l| gantry::parse_counts(l))
            .ok_or_else(|| format!("malformed reply to M114: {lines:?}"))
    }

    /// The start-up check: discards what the firmware printed on its own,
    /// then asks `M115` (every second, for `wait`) for `FIRMWARE_NAME:`.
    pub fn identify(&mut self, wait: Duration) -> Result<(), String> {
        let give_up = Instant::now() + wait;
        let mut heard = Vec::new();
        while Instant::now() < give_up {
            let _ = self.port.read(Instant::now() + Duration::from_millis(20))?;
            self.buf.clear();
            let per = Duration::from_secs(1).min(give_up.saturating_duration_since(Instant::now()));
            match self.command_within(gantry::FIRMWARE_INFO, per) {
                Ok(lines) => {
                    if let Some(l) = lines.iter().find(|l| l.contains("FIRMWARE_NAME:")) {
                        self.emulator = l.contains(gantry::EMULATOR_MACHINE);
                        self.firmware = l.clone();
                        return Ok(());
                    }
                    heard.extend(lines);
                }
                Err(e) if e.starts_with("silent") => {}
                Err(e) => return Err(e),
            }
        }
        Err(if heard.is_empty() {
            format!(
                "no answer to M115 within {:.1} s: is this a Marlin gantry, and is it powered?",
                wait.as_secs_f64()
            )
        } else {
            format!("answered M115 with {heard:?}, no FIRMWARE_NAME: not a Marlin gantry")
        })
    }
}

/// The grasper board's frame-by-frame conversation.
pub struct Board {
    pub port: SerialPort,
    reader: ReplyReader,
    timeout: Duration,
    pub texts: Vec<String>,
}

impl Board {
    pub fn new(port: SerialPort, timeout: Duration) -> Board {
        Board {
            port,
            reader: ReplyReader::default(),
            timeout,
            texts: Vec::new(),
        }
    }

    /// Sends `frame` and waits for its pressures.
    pub fn exchange_within(&mut self, frame: &[u8], wait: Duration) -> Result<[f64; 4], String> {
        self.port.write(frame)?;
        let deadline = Instant::now() + wait;
        loop {
            let got = self.port.read(deadline)?;
            if got.is_empty() {
                return Err(format!(
                    "silent: no pressures within {:.3} s",
                    wait.as_secs_f64()
                ));
            }
            for r in self
                .reader
                .push(&got)
                .map_err(|e| format!("malformed reply: {e}"))?
            {
                match r {
                    Reply::Pressures(p) => return Ok(p),
                    Reply::Text(t) => self.texts.push(t),
                }
            }
        }
    }

    pub fn exchange(&mut self, frame: &[u8]) -> Result<[f64; 4], String> {
        self.exchange_within(frame, self.timeout)
    }

    /// The start-up check: an all-HOLD frame must get pressures (asked
    /// again every 0.5 s for `wait`: a board just plugged in boots first).
    pub fn identify(&mut self, wait: Duration) -> Result<[f64; 4], String> {
        let give_up = Instant::now() + wait;
        let hold = board::encode_command([Action::Hold; 4], [0.0; 4], board::FIRMWARE_FULL_PSI);
        let mut last = String::new();
        while Instant::now() < give_up {
            let per =
                Duration::from_millis(500).min(give_up.saturating_duration_since(Instant::now()));
            match self.exchange_within(&hold, per) {
                Ok(p) => return Ok(p),
                Err(e) if e.starts_with("silent") => last = e,
                Err(e) => return Err(format!("{e}: not the grasper board's firmware")),
            }
        }
        Err(format!(
            "no pressures answering an all-HOLD frame within {:.1} s ({last}): is this the grasper board?",
            wait.as_secs_f64()
        ))
    }
}

/// Pacing of a thread loop: sleeps to the next period.
struct Pace {
    next: Instant,
    period: Duration,
}

impl Pace {
    fn new(period: Duration) -> Pace {
        Pace {
            next: Instant::now() + period,
            period,
        }
    }
    fn wait(&mut self) {
        let now = Instant::now();
        if self.next > now {
            std::thread::sleep(self.next - now);
            self.next += self.period;
        } else {
            // Late: start again from now, never burst.
            self.next = now + self.period;
        }
    }
}

/// The gantry thread: until `quit`, a move when wanted and allowed, a
/// position poll, the emulator's object pose; quick stops and resets as
/// asked. On a fault: records it, quick-stops (best effort) and ends.
pub fn run_gantry(mut g: Gantry, spec: LegacySpec, scale: f64, shared: Arc<Mutex<Shared>>) {
    let start = lock(&shared).pos_machine_mm;
    let mut queue = MoveQueue::new(start, 0.05);
    let mut pace = Pace::new(Duration::from_secs_f64(spec.tick_s / 3.0 / scale));
    let result = loop {
        if lock(&shared).quit {
            break Ok(());
        }
        if let Err(e) = gantry_round(&mut g, &spec, scale, &mut queue, &shared) {
            break Err(e);
        }
        pace.wait();
    };
    let _ = g.port.write(gantry::QUICK_STOP.as_bytes());
    if let Err(e) = result {
        let mut s = lock(&shared);
        s.fault
            .get_or_insert_with(|| format!("gantry {}: {e}", g.port.name));
        // The other device's safe action at once, without waiting for the link.
        s.mode = BoardMode::Vented;
    }
}

fn gantry_round(
    g: &mut Gantry,
    spec: &LegacySpec,
    scale: f64,
    queue: &mut MoveQueue,
    shared: &Mutex<Shared>,
) -> Result<(), String> {
    let (stop, reset, want, feed, pos) = {
        let mut s = lock(shared);
        (
            std::mem::take(&mut s.quick_stop),
            s.reset.take(),
            s.want_machine_mm,
            s.feed_mm_s,
            s.pos_machine_mm,
        )
    };
    if stop {
        g.command(gantry::QUICK_STOP)?;
        queue.clear(pos);
    }
    if let (Some((seed, mass)), true) = (reset, g.emulator) {
        let wait = Duration::from_secs_f64(RESET_WAIT_S / scale);
        g.command_within(&gantry::emulator_reset(seed, mass), wait)?;
        queue.clear(poll_position(g, spec, shared)?);
        lock(shared).resetting = false;
    }
    let moved = match want.filter(|_| !stop) {
        Some(w) => {
            let w = spec.clip_machine(w);
            let target = queue.next_target(pos, w, spec.travel_mm, 0.01);
            let limited = target.is_none_or(|t| (0..3).any(|i| (t[i] - w[i]).abs() > 1e-9));
            if let Some(t) = target {
                let t0 = Instant::now();
                g.command(&gantry::move_line(t, feed))?;
                queue.push(t);
                let mut s = lock(shared);
                s.counts.gantry_moves += 1;
                s.counts.gantry_ok_max_ms = s.counts.gantry_ok_max_ms.max(ms(t0));
            }
            limited && queue.remaining(pos) > 0.0
        }
        None => false,
    };
    let t0 = Instant::now();
    let pos = poll_position(g, spec, shared)?;
    queue.observe(pos);
    let mut s = lock(shared);
    s.counts.gantry_ok_max_ms = s.counts.gantry_ok_max_ms.max(ms(t0));
    s.counts.moves_limited += u64::from(moved);
    s.counts.queued_max_mm = s.counts.queued_max_mm.max(queue.remaining(pos));
    Ok(())
}

fn ms(t0: Instant) -> f64 {
    t0.elapsed().as_secs_f64() * 1000.0
}

/// Polls the position (and the emulator's object pose) into `shared`.
fn poll_position(
    g: &mut Gantry,
    spec: &LegacySpec,
    shared: &Mutex<Shared>,
) -> Result<[f64; 3], String> {
    let c = g.counts()?;
    let pos: [f64; 3] = std::array::from_fn(|i| c[i] as f64 / spec.steps_per_mm[i]);
    let object = if g.emulator {
        let lines = g.command(gantry::EMULATOR_OBJECT)?;
        Some(
            lines
                .iter()
                .find_map(|l| gantry::parse_object(l))
                .ok_or_else(|| format!("malformed reply to M1199: {lines:?}"))?,
        )
    } else {
        None
    };
    let mut s = lock(shared);
    s.pos_machine_mm = pos;
    s.pos_at = Instant::now();
    s.object_mm = object;
    s.counts.gantry_polls += 1;
    Ok(pos)
}

/// The board frame for the shared set-points.
pub fn board_frame(s: &Shared, full_psi: f64) -> Vec<u8> {
    match s.mode {
        BoardMode::Idle => board::encode_command([Action::Hold; 4], [0.0; 4], full_psi),
        BoardMode::Vented => board::vent_frame(),
        BoardMode::Armed => board::encode_command(
            [
                Action::InflateAndModulate,
                Action::InflateAndStop,
                Action::InflateAndStop,
                Action::InflateAndStop,
            ],
            [s.closure_psi, s.pad_psi, s.pad_psi, s.pad_psi],
            full_psi,
        ),
    }
}

/// The board thread: a frame every `tick / polls`, its pressures summed.
/// On `quit` and on a fault: the all-vent frame (best effort).
pub fn run_board(mut b: Board, spec: LegacySpec, scale: f64, shared: Arc<Mutex<Shared>>) {
    let period = Duration::from_secs_f64(spec.tick_s / f64::from(spec.polls) / scale);
    let mut pace = Pace::new(period);
    let result = loop {
        let frame = {
            let s = lock(&shared);
            if s.quit {
                break Ok(());
            }
            board_frame(&s, spec.full_psi)
        };
        let t0 = Instant::now();
        match b.exchange(&frame) {
            Ok(p) => {
                let mut s = lock(&shared);
                for (a, v) in s.p_sum.iter_mut().zip(p) {
                    *a += v;
                }
                s.p_n += 1;
                s.p_last = p;
                s.counts.board_polls += 1;
                s.counts.board_reply_max_ms = s.counts.board_reply_max_ms.max(ms(t0));
            }
            Err(e) => break Err(e),
        }
        pace.wait();
    };
    let _ = b.port.write(&board::vent_frame());
    if let Err(e) = result {
        let mut s = lock(&shared);
        s.fault
            .get_or_insert_with(|| format!("grasper board {}: {e}", b.port.name));
        s.quick_stop = true;
        s.want_machine_mm = None;
    }
}
