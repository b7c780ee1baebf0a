//! The legacy link: the authors' rig as it is, a Marlin G-code gantry and
//! the Teensy grasper board on two serial ports (`--rig
//! legacy:gantry=serial:PATH,grasper=serial:PATH`, `docs/rig-protocol.md`
//! "The legacy link"). [`LegacyLink`] is a [`Link`] whose far end is a
//! rig side of our protocol running in the host's process: the runner
//! speaks frames to it as to any rig, and it drives the two devices with
//! their own commands on two threads ([`devices`]), answering every
//! command at once from the newest position poll and the mean of the
//! board's pressure polls since the last state (the devices' latency
//! never enters the 16.7 Hz loop). It adds the safety the firmware lacks:
//! a device silent past its timeout or answering something malformed, a
//! host SAFE (abort, Ctrl-C, end of trial) and the link's drop each send
//! the gantry its quick stop (`M410`) and the board its all-vent frame,
//! logged; the gantry never has more than `travel_mm` of motion queued
//! ([`gantry::MoveQueue`]).
//!
//! Not here: the emulators of the two devices (`emulate`, feature `virtual`).

pub mod board;
pub mod devices;
#[cfg(feature = "virtual")]
pub mod emulate;
pub mod gantry;
pub mod pty;
pub mod spec;

use std::collections::VecDeque;
use std::io;
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::error::RigError;
use crate::frame::FLAG_ZEROING;
use crate::frame::{text_char_ok, Body, Frame, Role, SeqTracker, SeqVerdict, Status};
use crate::gate::{Admit, Gate};
use crate::link::Link;
use devices::{lock, Board, BoardMode, Gantry, SerialPort, Shared};
pub use spec::LegacySpec;

/// The rig name in the `HELLO` of a legacy link to the emulators (whose
/// gantry resets the scene and reports the object, so trials reset and
/// score themselves as on a virtual rig); `legacy` otherwise.
pub const EMULATOR_NAME: &str = "legacy-emulator";

/// The pads' pressure at the first `ARM`, before a command gives one
/// (psi: the hardware scene's).
pub const DEFAULT_PAD_PSI: f64 = 1.5;

/// How long the start-up checks wait for each device (s of rig time).
pub const STARTUP_WAIT_S: f64 = 5.0;
/// Homing's longest wait (s of rig time).
pub const HOMING_WAIT_S: f64 = 120.0;

/// The host's end of the legacy link (see the module).
pub struct LegacyLink {
    spec: LegacySpec,
    scale: f64,
    shared: Arc<Mutex<Shared>>,
    threads: Vec<JoinHandle<()>>,
    gate: Gate,
    rx: SeqTracker,
    tx_seq: u64,
    out: VecDeque<Vec<u8>>,
    start: Instant,
    status: Status,
    ack: u64,
    fault_reported: bool,
    name: String,
    firmware: String,
    emulator: bool,
}

fn startup_error(port: &str, message: String) -> RigError {
    RigError::Protocol {
        address: port.to_string(),
        message,
    }
}

/// Only the characters a text field of a frame may hold.
fn text(s: &str) -> String {
    s.bytes()
        .map(|c| if text_char_ok(c) { c as char } else { ' ' })
        .collect::<String>()
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
}

impl LegacyLink {
    /// Opens both ports, checks that each answers as its firmware does
    /// (the gantry `M115` with `FIRMWARE_NAME:`, the board an all-HOLD
    /// frame with its pressures) and refuses the link otherwise, naming the
    /// port; homes if asked; starts the two drivers.
    pub fn open(spec: &LegacySpec, time_scale: f64) -> Result<LegacyLink, RigError> {
        let scale = time_scale.max(1e-9);
        let wall = |s: f64| Duration::from_secs_f64(s / scale);
        let gport = SerialPort::open(&spec.gantry)?;
        let bport = SerialPort::open(&spec.grasper)?;
        let gname = gport.name.clone();
        let bname = bport.name.clone();
        let mut g = Gantry::new(gport, wall(spec.gantry_timeout_s));
        g.identify(wall(STARTUP_WAIT_S))
            .map_err(|m| startup_error(&gname, format!("the gantry {m}")))?;
        if g.emulator {
            check_emulator_scale(&g.firmware, scale).map_err(|m| startup_error(&gname, m))?;
        }
        let mut b = Board::new(bport, wall(spec.board_timeout_s));
        let p = b
            .identify(wall(STARTUP_WAIT_S))
            .map_err(|m| startup_error(&bname, format!("the grasper board: {m}")))?;
        let pos = start_gantry(&mut g, spec, wall(HOMING_WAIT_S))
            .map_err(|m| startup_error(&gname, format!("the gantry {m}")))?;
        let shared = Arc::new(Mutex::new(Shared {
            want_machine_mm: None,
            feed_mm_s: 50.0,
            closure_psi: 0.0,
            pad_psi: DEFAULT_PAD_PSI,
            mode: BoardMode::Idle,
            quick_stop: false,
            reset: None,
            resetting: false,
            pos_machine_mm: pos,
            pos_at: Instant::now(),
            object_mm: None,
            p_sum: [0.0; 4],
            p_n: 0,
            p_last: p,
            fault: None,
            quit: false,
            counts: Default::default(),
        }));
        let emulator = g.emulator;
        let firmware = format!(
            "{} + grasper board",
            text(g.firmware.split("SOURCE_CODE_URL").next().unwrap_or(""))
        );
        let (s1, s2) = (shared.clone(), shared.clone());
        let (sp1, sp2) = (spec.clone(), spec.clone());
        let threads = vec![
            std::thread::spawn(move || devices::run_gantry(g, sp1, scale, s1)),
            std::thread::spawn(move || devices::run_board(b, sp2, scale, s2)),
        ];
        Ok(LegacyLink {
            spec: spec.clone(),
            scale,
            shared,
            threads,
            gate: Gate::new(None, scale),
            rx: SeqTracker::default(),
            tx_seq: 0,
            out: VecDeque::new(),
            start: Instant::now(),
            status: Status::Safe,
            ack: 0,
            fault_reported: false,
            name: format!("legacy:{gname}+{bname}"),
            firmware,
            emulator,
        })
    }

    /// What the drivers counted so far.
    pub fn counts(&self) -> devices::Counts {
        lock(&self.shared).counts.clone()
    }

    fn push(&mut self, body: Body) {
        self.tx_seq += 1;
        let line = self.gate.wire.encode(&Frame {
            seq: self.tx_seq,
            body,
        });
        self.out.push_back(line);
    }

    fn event(&mut self, name: &str, detail: &str) {
        self.push(Body::Event {
            name: name.into(),
            detail: text(detail),
        });
    }

    /// SAFE: quick stop, all-vent, logged (stderr and a rig event), and a
    /// rig SAFE frame naming the reason.
    fn go_safe(&mut self, reason: &str) {
        let counts = {
            let mut s = lock(&self.shared);
            s.quick_stop = true;
            s.want_machine_mm = None;
            s.mode = BoardMode::Vented;
            serde_json::to_string(&s.counts).unwrap_or_default()
        };
        let was = self.status;
        self.status = Status::Safe;
        eprintln!("legacy link: SAFE ({reason}): gantry quick stop (M410), grasper all-vent");
        self.event(
            "safe",
            &format!("{reason}: gantry quick stop M410 and grasper all-vent sent"),
        );
        self.event("counts", &counts.replace(['{', '}', '"', ','], " "));
        if was == Status::Armed || !reason.starts_with("host") {
            self.push(Body::SafeStop {
                reason: text(reason),
            });
        }
    }

    /// Reports a device fault once, as a SAFE.
    fn check_fault(&mut self) {
        if self.fault_reported {
            return;
        }
        let fault = lock(&self.shared).fault.clone();
        if let Some(f) = fault {
            self.fault_reported = true;
            self.go_safe(&f);
        }
    }

    fn state(&mut self) -> Body {
        let mut s = lock(&self.shared);
        let n = s.p_n;
        let pressure_psi = if n == 0 {
            s.p_last
        } else {
            s.p_sum.map(|v| v / f64::from(n))
        };
        s.p_sum = [0.0; 4];
        s.p_n = 0;
        Body::State {
            ack: self.ack,
            rig_time_s: self.start.elapsed().as_secs_f64() * self.scale,
            gantry_mm: self.spec.from_machine(s.pos_machine_mm),
            pressure_psi,
            samples: n,
            status: self.status,
            object_mm: s.object_mm,
        }
    }

    fn handle(&mut self, f: Frame) {
        if f.opens_session(Role::Host) {
            self.rx.restart();
            self.tx_seq = 0;
        }
        if self.rx.check(f.seq) != SeqVerdict::Fresh {
            return;
        }
        match f.body {
            Body::Hello {
                role: Role::Host, ..
            } => self.push(Body::Hello {
                role: Role::Rig,
                name: if self.emulator {
                    EMULATOR_NAME
                } else {
                    "legacy"
                }
                .into(),
                version: self.firmware.clone(),
                time_scale: self.scale,
                lockstep_tick_s: None,
            }),
            Body::Rearm {
                reset_seed, mass_g, ..
            } => self.arm(reset_seed.map(|s| (s, mass_g))),
            Body::Command {
                gantry_mm,
                feed_mm_s,
                closure_mm,
                pad_psi,
                flags,
            } => {
                if self.status == Status::Armed {
                    self.ack = f.seq;
                    let hold = flags & FLAG_ZEROING != 0;
                    let machine = self.spec.to_machine(gantry_mm);
                    let psi = self
                        .spec
                        .fit
                        .psi_of_closure(if hold { 0.0 } else { closure_mm });
                    let mut s = lock(&self.shared);
                    s.want_machine_mm = (!hold).then_some(machine);
                    s.feed_mm_s = feed_mm_s.clamp(0.1, 300.0);
                    s.closure_psi = psi;
                    s.pad_psi = pad_psi.clamp(0.0, 2.0);
                }
                let st = self.state();
                self.push(st);
            }
            Body::SafeStop { reason } => self.go_safe(&format!("host: {reason}")),
            _ => {}
        }
    }

    fn arm(&mut self, reset: Option<(u64, Option<f64>)>) {
        {
            let mut s = lock(&self.shared);
            if let Some((seed, mass)) = reset {
                s.reset = Some((seed, mass.unwrap_or(173.4)));
                s.resetting = self.emulator;
            }
            if s.fault.is_none() {
                s.mode = BoardMode::Armed;
                s.want_machine_mm = None;
                s.closure_psi = self.spec.fit.psi_of_closure(0.0);
                s.p_sum = [0.0; 4];
                s.p_n = 0;
            }
        }
        self.await_reset();
        self.settle_pads();
        if !self.fault_reported {
            self.status = Status::Armed;
        }
        self.event("armed", "");
    }
}

/// The emulators run at the time scale their `M115` names; the host must too.
fn check_emulator_scale(m115: &str, scale: f64) -> Result<(), String> {
    let theirs = m115
        .split_whitespace()
        .find_map(|w| w.strip_prefix("TIME_SCALE:"))
        .and_then(|v| v.parse::<f64>().ok())
        .unwrap_or(1.0);
    if theirs.to_bits() == scale.to_bits() {
        Ok(())
    } else {
        Err(format!(
            "the emulators run at time scale {theirs}, this host at {scale}: give both the same --time-scale"
        ))
    }
}

impl LegacyLink {
    /// Before answering an `ARM` with a reset: the emulator's gantry back
    /// at its start and polled there (at most [`devices::RESET_WAIT_S`]),
    /// so the trial's first state is of the reset scene.
    fn await_reset(&mut self) {
        let wait = Duration::from_secs_f64(devices::RESET_WAIT_S / self.scale);
        let until = Instant::now() + wait;
        while Instant::now() < until {
            let s = lock(&self.shared);
            if !s.resetting || s.fault.is_some() {
                break;
            }
            drop(s);
            std::thread::sleep(Duration::from_micros(500));
        }
    }

    /// Before answering an `ARM`: the pads inflated to their last
    /// commanded pressure (at most [`PAD_SETTLE_S`]), so the host's
    /// zeroing averages inflated pads; then the sums start afresh.
    fn settle_pads(&mut self) {
        let until = Instant::now() + Duration::from_secs_f64(PAD_SETTLE_S / self.scale);
        loop {
            let done = {
                let s = lock(&self.shared);
                s.fault.is_some() || s.p_last[1..].iter().all(|&p| p >= s.pad_psi - 0.05)
            };
            if done || Instant::now() >= until {
                break;
            }
            std::thread::sleep(Duration::from_micros(500));
        }
        let mut s = lock(&self.shared);
        s.p_sum = [0.0; 4];
        s.p_n = 0;
    }
}

/// Longest wait for the pads to inflate at an `ARM` (s of rig time).
pub const PAD_SETTLE_S: f64 = 2.0;

/// `G90` (absolute), homing if asked, the first position.
fn start_gantry(g: &mut Gantry, spec: &LegacySpec, homing: Duration) -> Result<[f64; 3], String> {
    g.command("G90\n")?;
    if spec.home {
        g.command_within("G28\n", homing)?;
        let start = spec.clip_machine(spec.to_machine([0.0; 3]));
        g.command(&gantry::move_line(start, 25.0))?;
        g.command_within("M400\n", homing)?;
    }
    let c = g.counts()?;
    Ok(std::array::from_fn(|i| c[i] as f64 / spec.steps_per_mm[i]))
}

impl Link for LegacyLink {
    fn send_line(&mut self, line: &[u8]) -> io::Result<()> {
        self.check_fault();
        let armed = self.status == Status::Armed;
        match self.gate.admit(line, None, armed) {
            Admit::Act { frame, .. } => self.handle(frame),
            Admit::Foreign {
                refusal: Some((_, l)),
                ..
            } => self.out.push_back(l),
            _ => {}
        }
        Ok(())
    }

    fn recv_line(&mut self, timeout: Duration) -> io::Result<Option<Vec<u8>>> {
        let until = Instant::now() + timeout;
        loop {
            self.check_fault();
            if let Some(l) = self.out.pop_front() {
                return Ok(Some(l));
            }
            let now = Instant::now();
            if now >= until {
                return Ok(None);
            }
            std::thread::sleep((until - now).min(Duration::from_micros(500)));
        }
    }

    fn describe(&self) -> String {
        self.name.clone()
    }
}

impl Drop for LegacyLink {
    /// Quick stop and all-vent (the threads' last actions), then waits for them.
    fn drop(&mut self) {
        {
            let mut s = lock(&self.shared);
            s.quick_stop = true;
            s.mode = BoardMode::Vented;
            s.quit = true;
        }
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
    }
}
