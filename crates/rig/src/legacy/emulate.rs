//! Emulators of the authors' two devices on pseudo-terminals, serving the
//! Rapier scene behind them (`snsgrasp rig emulate --legacy`,
//! `docs/rig-protocol.md` "Emulators"): a Marlin-like gantry (G-code
//! lines, `ok` after each, a first-in first-out planner of straight moves
//! at their feed, `M114` with stepper counts, `M410`) and a Teensy-like
//! grasper board (its frames, a pressure reply to each), each with its
//! serial line's byte time at its baud rate and a processing latency. The
//! scene is a [`VirtualRig`] driven directly (no protocol, no watchdog:
//! the devices have none). The closure muscle's set-point becomes a
//! closure through the inverse of the closure fit, so a host using the
//! same fit commands the closure it means. Failures on demand: a device
//! that stops answering or garbles its replies some seconds after the
//! first move. When the host falls silent the gantry reports how much
//! motion it still had queued and how far it moved after the host's last
//! line.
//!
//! Besides Marlin's G-code the gantry answers two emulator-only codes
//! (sent by the host only to a gantry whose `M115` names the emulator):
//! `M1199` (the object's pose, for scoring) and `M1198 S<seed> P<mass_g>`
//! (reset the scene).

use std::collections::VecDeque;
use std::io::{Read, Write};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{channel, Receiver, RecvTimeoutError};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crate::error::RigError;
use crate::legacy::board::{self, Action, BoardCommand, ClosureFit, CommandReader};
use crate::legacy::gantry;
use crate::legacy::pty::Pty;
use crate::virtual_rig::{VirtualParams, VirtualRig};

/// A failure to emulate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FailKind {
    GantrySilent,
    BoardSilent,
    GantryGarble,
    BoardGarble,
}

/// A failure and when it starts (s of rig time after the first move).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Failure {
    pub kind: FailKind,
    pub after_s: f64,
}

impl Failure {
    /// Parses `KIND@SECONDS`: gantry-silent, board-silent, gantry-garble, board-garble.
    pub fn parse(s: &str) -> Result<Failure, RigError> {
        let bad = || {
            RigError::param(
                "--fail",
                s,
                "expected KIND@SECONDS, KIND one of gantry-silent, board-silent, gantry-garble, board-garble",
            )
        };
        let (k, t) = s.split_once('@').ok_or_else(bad)?;
        let kind = match k {
            "gantry-silent" => FailKind::GantrySilent,
            "board-silent" => FailKind::BoardSilent,
            "gantry-garble" => FailKind::GantryGarble,
            "board-garble" => FailKind::BoardGarble,
            _ => return Err(bad()),
        };
        let after_s = t
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite() && *x >= 0.0)
            .ok_or_else(bad)?;
        Ok(Failure { kind, after_s })
    }
}

/// How to emulate.
#[derive(Debug, Clone)]
pub struct EmulatorParams {
    /// The scene (its `time_scale` paces everything; `lockstep` is ignored).
    pub rig: VirtualParams,
    pub fit: ClosureFit,
    /// Machine coordinates (mm) of the scene's gantry origin (its home).
    pub origin_mm: [f64; 3],
    /// The machine's travel (mm): targets are clipped to [0, size], as
    /// Marlin's software endstops do, and the gantry rests within it.
    pub size_mm: [f64; 3],
    pub steps_per_mm: [f64; 3],
    pub gantry_baud: u32,
    pub grasper_baud: u32,
    /// Processing latency per line (gantry) and per frame (board) (s).
    pub gantry_latency_s: f64,
    pub board_latency_s: f64,
    pub failures: Vec<Failure>,
}

impl EmulatorParams {
    /// The authors' devices in front of `rig`.
    pub fn new(rig: VirtualParams) -> EmulatorParams {
        EmulatorParams {
            rig,
            fit: ClosureFit::default(),
            origin_mm: crate::legacy::spec::ORIGIN_MM,
            size_mm: crate::legacy::spec::SIZE_MM,
            steps_per_mm: crate::legacy::spec::STEPS_PER_MM,
            gantry_baud: crate::legacy::spec::GANTRY_BAUD,
            grasper_baud: crate::legacy::spec::GRASPER_BAUD,
            gantry_latency_s: 0.002,
            board_latency_s: 0.0005,
            failures: Vec::new(),
        }
    }
}

/// Something an emulator did (also printed on stderr).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct EmuEvent {
    /// Rig time (s).
    pub time_s: f64,
    pub device: &'static str,
    pub event: String,
    pub detail: String,
}

/// The planner and the board's outputs, shared with the physics.
struct State {
    rig: VirtualRig,
    /// Queued targets (controller frame mm) and their feeds (mm/s).
    queue: VecDeque<([f64; 3], f64)>,
    target: [f64; 3],
    feed: f64,
    closure_mm: f64,
    pad_psi: f64,
    vented: bool,
    /// Rig time of the first move (the failures' clock), of the host's last gantry line.
    first_move_s: Option<f64>,
    last_line_s: f64,
    queued_at_last_line: f64,
    moved_since_last_line: f64,
    host_gone_reported: bool,
    events: Vec<EmuEvent>,
}

impl State {
    fn time_s(&self) -> f64 {
        self.rig.time_s()
    }

    fn event(&mut self, device: &'static str, event: &str, detail: String) {
        eprintln!("emulator {device}: {event} {detail}");
        let time_s = self.time_s();
        self.events.push(EmuEvent {
            time_s,
            device,
            event: event.to_string(),
            detail,
        });
    }

    /// The motion still queued (mm): to the front target, then along the queue.
    fn queued_mm(&self) -> f64 {
        let (mut from, _) = self.rig.gantry_mm();
        let mut total = 0.0;
        for (to, _) in &self.queue {
            total += dist(from, *to);
            from = *to;
        }
        total
    }

    /// Drives the gantry from the scene's home (where a reset puts it) to
    /// the nearest point within the machine's travel, stepping the physics
    /// at once (not paced: part of the reset, which a real rig does not
    /// have), jaws open.
    fn go_to_start(&mut self, p: &EmulatorParams) {
        let home = self.rig.gantry_mm().0;
        let start: [f64; 3] = std::array::from_fn(|i| {
            (home[i] + p.origin_mm[i]).clamp(0.0, p.size_mm[i]) - p.origin_mm[i]
        });
        self.target = home;
        self.closure_mm = 0.0;
        self.queue.clear();
        self.queue.push_back((start, START_FEED_MM_S));
        // At most a minute of rig time (the drive takes under a second).
        for _ in 0..240 * 60 {
            plan(self);
            if self.queue.is_empty() && self.rig.gantry_mm().1 < 1e-6 {
                break;
            }
            self.rig.step_physics();
        }
    }

    fn has_event(&self, device: &str, event: &str) -> bool {
        self.events
            .iter()
            .any(|e| e.device == device && e.event == event)
    }

    fn failing(&self, kind: FailKind, failures: &[Failure]) -> bool {
        self.first_move_s.is_some_and(|t0| {
            failures
                .iter()
                .any(|f| f.kind == kind && self.time_s() - t0 >= f.after_s)
        })
    }
}

/// The feed of the drive to the start after a reset (mm/s).
const START_FEED_MM_S: f64 = 50.0;

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt()
}

fn lock(s: &Mutex<State>) -> MutexGuard<'_, State> {
    s.lock().unwrap_or_else(|e| e.into_inner())
}

/// Running emulators.
pub struct Emulator {
    /// The paths a host opens.
    pub gantry_path: String,
    pub grasper_path: String,
    state: Arc<Mutex<State>>,
    stop: Arc<AtomicBool>,
    threads: Vec<JoinHandle<()>>,
    _ptys: Vec<Pty>,
}

impl Emulator {
    /// Opens the two pseudo-terminals and starts serving.
    pub fn start(params: EmulatorParams) -> Result<Emulator, RigError> {
        let pty_err = |e: std::io::Error| RigError::Serial {
            path: "a pseudo-terminal".into(),
            message: e.to_string(),
        };
        let g = Pty::open().map_err(pty_err)?;
        let b = Pty::open().map_err(pty_err)?;
        let mut rig = VirtualRig::new(params.rig.clone(), None)?;
        rig.step_physics();
        let target = rig.gantry_mm().0;
        let mut st = State {
            rig,
            queue: VecDeque::new(),
            target,
            feed: 50.0,
            closure_mm: 0.0,
            pad_psi: 0.0,
            vented: true,
            first_move_s: None,
            last_line_s: 0.0,
            queued_at_last_line: 0.0,
            moved_since_last_line: 0.0,
            host_gone_reported: true,
            events: Vec::new(),
        };
        st.go_to_start(&params);
        let state = Arc::new(Mutex::new(st));
        let stop = Arc::new(AtomicBool::new(false));
        let scale = params.rig.time_scale;
        let mut threads = Vec::new();
        let (s, f) = (state.clone(), stop.clone());
        threads.push(std::thread::spawn(move || physics(&s, &f, scale)));
        let io = |p: &Pty| p.master.try_clone().map_err(pty_err);
        let (gr, gw) = (io(&g)?, io(&g)?);
        let (br, bw) = (io(&b)?, io(&b)?);
        let (s, f, p) = (state.clone(), stop.clone(), params.clone());
        let rx = reader(gr, stop.clone());
        threads.push(std::thread::spawn(move || {
            GantryEmu::new(p, s, gw).serve(&rx, &f)
        }));
        let (s, f, p) = (state.clone(), stop.clone(), params);
        let rx = reader(br, stop.clone());
        threads.push(std::thread::spawn(move || serve_board(&p, &s, bw, &rx, &f)));
        Ok(Emulator {
            gantry_path: g.path.clone(),
            grasper_path: b.path.clone(),
            state,
            stop,
            threads,
            _ptys: vec![g, b],
        })
    }

    /// The `--rig` address of a host for these emulators.
    pub fn address(&self) -> String {
        format!(
            "legacy:gantry=serial:{},grasper=serial:{}",
            self.gantry_path, self.grasper_path
        )
    }

    /// What the emulators did so far.
    pub fn events(&self) -> Vec<EmuEvent> {
        lock(&self.state).events.clone()
    }

    /// Stops serving and waits for the threads.
    pub fn stop(mut self) -> Vec<EmuEvent> {
        self.stop.store(true, Ordering::SeqCst);
        for t in self.threads.drain(..) {
            let _ = t.join();
        }
        self.events()
    }
}

impl Drop for Emulator {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
    }
}

/// Bytes from a pseudo-terminal's master end, on their own thread.
fn reader(mut f: std::fs::File, stop: Arc<AtomicBool>) -> Receiver<Vec<u8>> {
    let (tx, rx) = channel();
    std::thread::spawn(move || {
        let mut buf = [0u8; 1024];
        while !stop.load(Ordering::SeqCst) {
            match f.read(&mut buf) {
                Ok(0) | Err(_) => std::thread::sleep(Duration::from_millis(5)),
                Ok(n) => {
                    if tx.send(buf[..n].to_vec()).is_err() {
                        return;
                    }
                }
            }
        }
    });
    rx
}

/// Sleeps for `bytes` at `baud` (10 bits a byte) plus `latency_s`, in rig time.
fn line_time(bytes: usize, baud: u32, latency_s: f64, scale: f64) {
    let s = bytes as f64 * 10.0 / f64::from(baud) + latency_s;
    std::thread::sleep(Duration::from_secs_f64(s / scale));
}

/// The physics on the wall clock: two steps at a time, the planner's
/// front target as the servo's set-point (taken as passed within the
/// braking distance when another follows), and the host-silence report.
fn physics(state: &Mutex<State>, stop: &AtomicBool, scale: f64) {
    let steps = 2;
    let mut next = Instant::now();
    while !stop.load(Ordering::SeqCst) {
        {
            let mut s = lock(state);
            let dt = s.rig_dt();
            next += Duration::from_secs_f64(steps as f64 * dt / scale);
            for _ in 0..steps {
                plan(&mut s);
                let (before, _) = s.rig.gantry_mm();
                s.rig.step_physics();
                let (after, _) = s.rig.gantry_mm();
                s.moved_since_last_line += dist(before, after);
            }
            report_host_gone(&mut s);
        }
        let now = Instant::now();
        if next > now {
            std::thread::sleep(next - now);
        } else {
            next = now;
        }
    }
}

impl State {
    fn rig_dt(&self) -> f64 {
        1.0 / 240.0
    }
}

fn plan(s: &mut State) {
    let (pos, speed) = s.rig.gantry_mm();
    // Braking distance at the acceleration of the hardware scene (500 mm/s^2).
    let braking = speed * speed / (2.0 * 500.0);
    while let Some(&(front, feed)) = s.queue.front() {
        let d = dist(pos, front);
        let passed = d <= 0.01 || (s.queue.len() > 1 && d <= braking);
        s.target = front;
        s.feed = feed;
        if !passed {
            break;
        }
        s.queue.pop_front();
    }
    let (t, f, c, p) = (s.target, s.feed, s.closure_mm, s.pad_psi);
    s.rig.drive(t, f, c, p);
}

/// After half a second of rig time without a gantry line and at rest:
/// the motion queued at the host's last line and the motion since.
fn report_host_gone(s: &mut State) {
    let (_, speed) = s.rig.gantry_mm();
    if s.host_gone_reported
        || s.time_s() - s.last_line_s < 0.5
        || speed > 1e-6
        || !s.queue.is_empty()
    {
        return;
    }
    s.host_gone_reported = true;
    let detail = format!(
        "no line for {:.2} s: queued_mm={:.3} at the last line, moved_after_last_line_mm={:.3}",
        s.time_s() - s.last_line_s,
        s.queued_at_last_line,
        s.moved_since_last_line
    );
    s.event("gantry", "host_silent", detail);
}

/// The gantry: a line at a time.
struct GantryEmu {
    p: EmulatorParams,
    state: Arc<Mutex<State>>,
    out: std::fs::File,
    buf: Vec<u8>,
}

impl GantryEmu {
    fn new(p: EmulatorParams, state: Arc<Mutex<State>>, out: std::fs::File) -> GantryEmu {
        GantryEmu {
            p,
            state,
            out,
            buf: Vec::new(),
        }
    }

    fn serve(mut self, rx: &Receiver<Vec<u8>>, stop: &AtomicBool) {
        while !stop.load(Ordering::SeqCst) {
            match rx.recv_timeout(Duration::from_millis(20)) {
                Ok(b) => self.buf.extend(b),
                Err(RecvTimeoutError::Timeout) => continue,
                Err(RecvTimeoutError::Disconnected) => return,
            }
            while let Some(i) = self.buf.iter().position(|&c| c == b'\n') {
                let raw: Vec<u8> = self.buf.drain(..=i).collect();
                let line = String::from_utf8_lossy(&raw).trim().to_string();
                self.on_line(&line, raw.len());
            }
        }
    }

    fn send(&mut self, text: &str) {
        let scale = self.p.rig.time_scale;
        line_time(text.len(), self.p.gantry_baud, 0.0, scale);
        let _ = self.out.write_all(text.as_bytes());
    }

    fn on_line(&mut self, line: &str, bytes: usize) {
        let scale = self.p.rig.time_scale;
        line_time(bytes, self.p.gantry_baud, self.p.gantry_latency_s, scale);
        let (silent, garble) = {
            let mut s = lock(&self.state);
            let f = &self.p.failures;
            let r = (
                s.failing(FailKind::GantrySilent, f),
                s.failing(FailKind::GantryGarble, f),
            );
            if r.0 && !s.events.iter().any(|e| e.event == "silent") {
                s.event("gantry", "silent", "stopped answering (as asked)".into());
            }
            if r.1 && !r.0 && !s.has_event("gantry", "garble") {
                s.event(
                    "gantry",
                    "garble",
                    "garbling position reports (as asked)".into(),
                );
            }
            r
        };
        if silent || line.is_empty() {
            return;
        }
        let reply = self.reply(line, garble);
        self.send(&reply);
        let mut s = lock(&self.state);
        s.last_line_s = s.time_s();
        s.queued_at_last_line = s.queued_mm();
        s.moved_since_last_line = 0.0;
        s.host_gone_reported = s.first_move_s.is_none();
    }

    fn machine(&self, scene_mm: [f64; 3]) -> [f64; 3] {
        std::array::from_fn(|i| scene_mm[i] + self.p.origin_mm[i])
    }

    /// The reply to one line, `ok` included.
    fn reply(&mut self, line: &str, garble: bool) -> String {
        let w = gantry::words(line);
        let code = w.first().map(|&(c, n)| format!("{c}{n}"));
        match code.as_deref() {
            Some("M115") => format!(
                "FIRMWARE_NAME:Marlin 2.1.2 (snsgrasp emulator) SOURCE_CODE_URL:github.com/MarlinFirmware/Marlin \
                 PROTOCOL_VERSION:1.0 MACHINE_TYPE:{} EXTRUDER_COUNT:0 TIME_SCALE:{}\nok\n",
                gantry::EMULATOR_MACHINE,
                self.p.rig.time_scale
            ),
            Some("G0" | "G1") => self.on_move(&w),
            Some("M114") => self.position(garble),
            Some("M410") => {
                let mut s = lock(&self.state);
                let q = s.queued_mm();
                s.queue.clear();
                s.rig.halt();
                s.target = s.rig.gantry_mm().0;
                s.event("gantry", "quick_stop", format!("M410 with {q:.3} mm queued"));
                "ok\n".into()
            }
            Some("M400") => {
                self.wait_idle();
                "ok\n".into()
            }
            Some("M1199") => {
                let o = lock(&self.state).rig.object_mm();
                format!("OBJ X:{:.4} Y:{:.4} Z:{:.4}\nok\n", o[0], o[1], o[2])
            }
            Some("M1198") => self.reset(&w),
            Some("G28" | "G90" | "G21" | "M280" | "M17" | "M18" | "M84") => "ok\n".into(),
            _ => format!("echo:Unknown command: \"{line}\"\nok\n"),
        }
    }

    fn on_move(&mut self, w: &[(char, f64)]) -> String {
        let mut s = lock(&self.state);
        let last = s.queue.back().map_or(s.target, |q| q.0);
        let mut m = self.machine(last);
        let mut feed = s.queue.back().map_or(s.feed, |q| q.1);
        for &(c, v) in w {
            match c {
                'X' => m[0] = v,
                'Y' => m[1] = v,
                'Z' => m[2] = v,
                'F' => feed = v / 60.0,
                _ => {}
            }
        }
        let t: [f64; 3] =
            std::array::from_fn(|i| m[i].clamp(0.0, self.p.size_mm[i]) - self.p.origin_mm[i]);
        s.queue.push_back((t, feed));
        if s.first_move_s.is_none() {
            s.first_move_s = Some(s.time_s());
        }
        "ok\n".into()
    }

    fn position(&mut self, garble: bool) -> String {
        let s = lock(&self.state);
        let last = self.machine(s.queue.back().map_or(s.target, |q| q.0));
        let pos = self.machine(s.rig.gantry_mm().0);
        let c: [i64; 3] = std::array::from_fn(|i| (pos[i] * self.p.steps_per_mm[i]).round() as i64);
        let line = format!(
            "X:{:.2} Y:{:.2} Z:{:.2} E:0.00 Count X:{} Y:{} Z:{}",
            last[0], last[1], last[2], c[0], c[1], c[2]
        );
        if garble {
            // Line noise: every fourth byte changed.
            let g: String = line
                .bytes()
                .enumerate()
                .map(|(i, b)| {
                    if i % 4 == 3 {
                        (b ^ 0x5A) as char
                    } else {
                        b as char
                    }
                })
                .filter(|c| *c != '\n')
                .collect();
            return format!("{g}\nok\n");
        }
        format!("{line}\nok\n")
    }

    fn wait_idle(&self) {
        for _ in 0..100_000 {
            {
                let s = lock(&self.state);
                if s.queue.is_empty() && s.rig.gantry_mm().1 < 1e-6 {
                    return;
                }
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    fn reset(&mut self, w: &[(char, f64)]) -> String {
        let get = |c: char| w.iter().find(|x| x.0 == c).map(|x| x.1);
        let seed = get('S').unwrap_or(0.0).max(0.0) as u64;
        let mass = get('P').unwrap_or(self.p.rig.mass_g);
        {
            let mut s = lock(&self.state);
            s.queue.clear();
            if let Err(e) = s.rig.reset_scene(seed, mass) {
                return format!("Error:{e}\nok\n");
            }
            s.rig.step_physics();
            s.go_to_start(&self.p);
            s.first_move_s = None;
        }
        "ok\n".into()
    }
}

/// The board: a frame at a time, a pressure reply to each.
fn serve_board(
    p: &EmulatorParams,
    state: &Mutex<State>,
    mut out: std::fs::File,
    rx: &Receiver<Vec<u8>>,
    stop: &AtomicBool,
) {
    let scale = p.rig.time_scale;
    let banner = board::encode_text("Teensy Ready!");
    let _ = out.write_all(&banner);
    let mut reader = CommandReader::default();
    while !stop.load(Ordering::SeqCst) {
        let bytes = match rx.recv_timeout(Duration::from_millis(20)) {
            Ok(b) => b,
            Err(RecvTimeoutError::Timeout) => continue,
            Err(RecvTimeoutError::Disconnected) => return,
        };
        for c in bytes {
            let Some(cmd) = reader.push(c) else {
                continue;
            };
            let n = 6 + cmd.setpoint_psi.iter().flatten().count();
            line_time(n, p.grasper_baud, p.board_latency_s, scale);
            let Some(reply) = on_frame(p, state, &cmd) else {
                continue;
            };
            line_time(reply.len(), p.grasper_baud, 0.0, scale);
            let _ = out.write_all(&reply);
        }
    }
}

/// Applies a frame's actions; the reply (`None`: silent).
fn on_frame(p: &EmulatorParams, state: &Mutex<State>, cmd: &BoardCommand) -> Option<Vec<u8>> {
    let mut s = lock(state);
    if s.failing(FailKind::BoardSilent, &p.failures) {
        if !s
            .events
            .iter()
            .any(|e| e.event == "silent" && e.device == "board")
        {
            s.event("board", "silent", "stopped answering (as asked)".into());
        }
        return None;
    }
    let vent = cmd.actions.iter().all(|&a| a == Action::Vacuum);
    if vent && !s.vented {
        s.event("board", "vent", "every port VACUUM".into());
    }
    s.vented = vent;
    match (cmd.actions[0], cmd.setpoint_psi[0]) {
        (_, Some(psi)) => s.closure_mm = p.fit.closure_of_psi(psi),
        (Action::Vacuum, _) => s.closure_mm = 0.0,
        _ => {}
    }
    match (cmd.actions[1], cmd.setpoint_psi[1]) {
        (_, Some(psi)) => s.pad_psi = psi,
        (Action::Vacuum, _) => s.pad_psi = 0.0,
        _ => {}
    }
    let sample = s.rig.last_sample();
    let muscle = if s.vented {
        sample[0]
    } else {
        p.fit.psi_of_closure(s.rig.closure_mm())
    };
    let r = [muscle, sample[1], sample[2], sample[3]].map(|v| v as f32);
    let mut reply = board::encode_pressures(r);
    if s.failing(FailKind::BoardGarble, &p.failures) {
        if !s.has_event("board", "garble") {
            s.event(
                "board",
                "garble",
                "losing a byte of every reply (as asked)".into(),
            );
        }
        // A lost byte: the trailer no longer where the size says.
        reply.remove(10);
        reply.push(b'?');
    }
    Some(reply)
}
