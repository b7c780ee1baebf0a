//! A virtual rig: grasper's Rapier scene served over the rig protocol, as a
//! firmware would serve the physical grasper. On the wall clock the scene
//! advances in chunks of 4 physics steps (1/60 s of rig time) paced by the
//! wall clock divided by the time scale; between chunks it answers frames.
//! In lockstep (`VirtualParams::lockstep`) it advances one tick of rig
//! time per command, then answers with its state, and a reset restarts its
//! clock: a trial is then the same at any speed and load. It serves a full
//! [`SceneParams`] (a base and any settable value changed), with what a
//! real rig adds to the physics: a gantry servo limited to the commanded
//! feed (at most `gantry_max_speed_m_s`) and to `gantry_accel_m_s2`, the
//! closure muscle as a first-order lag (`muscle_tau_s`), pad and muscle
//! pressure sensors in psi (`pad_psi_per_n`, `pad_offset_psi`,
//! `pad_noise_psi`, `psi_quantum` counts, `muscle_full_psi`; the mean of
//! the samples since the last state), and the 300 ms
//! command watchdog that makes it SAFE (jaws open, gantry stopped) until
//! re-armed. It obeys one host at a time through a [`crate::gate::Gate`]
//! (sessions, an optional key; foreign frames are counted and logged). It
//! logs `events.csv` and every state it sent (`states.csv`).
//!
//! Not here: the physics (grasper) and the host (`crate::runner`).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use grasper::{Command, Env, Observation, SceneParams};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::Serialize;

use pnp::stuck::StuckOnTop;

use crate::experiment::STUCK_EVENT;

use crate::error::RigError;
use crate::frame::{Body, Frame, Role, SeqTracker, SeqVerdict, Status};
use crate::gate::{Admit, Gate};
use crate::link::{unit, Link};
use crate::rig_scene::{quantise, RigScene};
use crate::runner::{run_trial, CommandOut, RigSummary, RigTrial, Session, FLAG_ZEROING};

/// The rig watchdog: SAFE when no valid command has arrived for this long (s).
pub const COMMAND_TIMEOUT_S: f64 = 0.3;
/// The serving loop checks the watchdog at least this often (s of rig
/// time), besides waking at its exact deadline, so SAFE follows the 300 ms
/// of silence by no more than the loop's wake-up latency.
pub const WATCHDOG_POLL_S: f64 = 0.002;
/// Physics steps per serving chunk.
pub const CHUNK_STEPS: u64 = 4;

/// How to run a virtual rig.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VirtualParams {
    /// The base the scene started from (for the record and the `HELLO`).
    pub scene: RigScene,
    /// The scene served (its object mass is replaced by `mass_g`).
    pub scene_params: SceneParams,
    /// Object mass until a host's `ARM` asks for another (g).
    pub mass_g: f64,
    /// Seed of the sensor noise and offsets until a host's reset gives another.
    pub seed: u64,
    /// Rig time runs this many times faster than the wall clock.
    pub time_scale: f64,
    /// Lockstep with the host (`docs/rig.md`): the scene advances one tick
    /// of rig time per command (the tick the host's `HELLO` gives), never
    /// by the wall clock; `false`: paced by the wall clock.
    pub lockstep: bool,
}

impl VirtualParams {
    /// A rig serving the scene `scene` unchanged.
    pub fn of_scene(
        scene: RigScene,
        mass_g: f64,
        seed: u64,
        time_scale: f64,
        lockstep: bool,
    ) -> VirtualParams {
        VirtualParams {
            scene,
            scene_params: scene.base().params(),
            mass_g,
            seed,
            time_scale,
            lockstep,
        }
    }

    /// The settable values of the served scene that differ from its base's,
    /// as `NAME=VALUE`, in name order.
    pub fn changed(&self) -> Vec<String> {
        scene::SceneConfig::from_params(self.scene.base(), &self.scene_params)
            .set
            .iter()
            .map(|(k, v)| format!("{k}={v}"))
            .collect()
    }
}

/// A lockstep rig answers a host that announces no tick with this one (s),
/// so that the host sees the clocks differ.
const LOCKSTEP_DEFAULT_TICK_S: f64 = 0.06;

/// One row of `events.csv`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EventRow {
    /// Rig time (s).
    pub time_s: f64,
    pub event: String,
    pub detail: String,
}

/// One row of `states.csv`: every state the rig sent, as sent.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StateRow {
    pub seq: u64,
    pub ack: u64,
    pub rig_time_s: f64,
    pub gantry_x_mm: f64,
    pub gantry_y_mm: f64,
    pub gantry_z_mm: f64,
    pub p0_psi: f64,
    pub p1_psi: f64,
    pub p2_psi: f64,
    pub p3_psi: f64,
    pub samples: u32,
    pub status: Status,
}

/// The rig's counters over its life (also in the `stopped` event).
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct RigCounters {
    pub commands: u64,
    pub frames_corrupt: u64,
    pub frames_stale: u64,
    pub frames_duplicate: u64,
    /// Frames not of the rig's session, or with a wrong MAC (`crate::gate`).
    pub frames_foreign: u64,
    /// Chunks that started later than one chunk period behind the wall clock.
    pub overruns: u64,
}

/// A virtual rig.
pub struct VirtualRig {
    params: VirtualParams,
    scene: SceneParams,
    env: Env,
    obs: Observation,
    rng: ChaCha8Rng,
    noise: Normal<f64>,
    offsets_psi: [f64; 3],
    status: Status,
    servo_mm: [f64; 3],
    /// Servo velocity per axis (mm/s).
    servo_v_mm_s: [f64; 3],
    target_mm: [f64; 3],
    feed_mm_s: f64,
    closure_target_mm: f64,
    closure_mm: f64,
    pad_psi: f64,
    hold: bool,
    acc: [f64; 4],
    n: u32,
    /// The last physics step's sensor sample (psi).
    last_sample: [f64; 4],
    ack: u64,
    steps: u64,
    tx_seq: u64,
    rx: SeqTracker,
    last_command: Instant,
    last_command_s: f64,
    log_dir: Option<PathBuf>,
    events: Vec<EventRow>,
    states: Vec<StateRow>,
    pub counters: RigCounters,
    /// In lockstep: the tick agreed in the `HELLO`, the physics step count
    /// at the `ARM` and the ticks stepped since.
    lockstep_tick_s: Option<f64>,
    armed_at_step: u64,
    ticks_since_arm: u64,
    /// Who the rig answers: its session, its key (`crate::gate`).
    gate: Gate,
    /// The Fig. 7 failure's detector on the physics (`pnp::stuck`), the
    /// seed of the trial it watches, and whether the host was told.
    stuck: StuckOnTop,
    trial_seed: u64,
    stuck_told: bool,
}

impl VirtualRig {
    /// Builds the scene; `log_dir` (created) receives `events.csv` and `states.csv`.
    pub fn new(params: VirtualParams, log_dir: Option<&Path>) -> Result<VirtualRig, RigError> {
        if !(params.time_scale.is_finite() && (0.1..=100.0).contains(&params.time_scale)) {
            return Err(RigError::param(
                "--time-scale",
                params.time_scale,
                "must be in [0.1, 100]",
            ));
        }
        let scene = with_mass(&params.scene_params, params.mass_g)?;
        if let Some(d) = log_dir {
            std::fs::create_dir_all(d).map_err(|e| RigError::File {
                path: d.to_path_buf(),
                message: e.to_string(),
            })?;
        }
        let mut env = Env::new(physics_of(&scene))?;
        let obs = env.reset(params.seed);
        let noise = Normal::new(0.0, scene.pad_noise_psi)
            .map_err(|_| RigError::param("pad_noise_psi", scene.pad_noise_psi, "must be >= 0"))?;
        let mut rig = VirtualRig {
            rng: ChaCha8Rng::seed_from_u64(params.seed),
            noise,
            offsets_psi: [0.0; 3],
            status: Status::Safe,
            servo_mm: [0.0; 3],
            servo_v_mm_s: [0.0; 3],
            target_mm: [0.0; 3],
            feed_mm_s: 0.0,
            closure_target_mm: 0.0,
            closure_mm: 0.0,
            pad_psi: scene.pressure_psi,
            hold: true,
            acc: [0.0; 4],
            n: 0,
            last_sample: [0.0; 4],
            ack: 0,
            steps: 0,
            tx_seq: 0,
            rx: SeqTracker::default(),
            last_command: Instant::now(),
            last_command_s: 0.0,
            log_dir: log_dir.map(Path::to_path_buf),
            events: Vec::new(),
            states: Vec::new(),
            counters: RigCounters::default(),
            lockstep_tick_s: None,
            armed_at_step: 0,
            ticks_since_arm: 0,
            gate: Gate::new(None, params.time_scale),
            stuck: StuckOnTop::new(scene.dt_s),
            trial_seed: params.seed,
            stuck_told: false,
            params,
            scene,
            env,
            obs,
        };
        rig.reset_sensors(rig.params.seed);
        let changed = rig.params.changed();
        let with = if changed.is_empty() {
            String::new()
        } else {
            format!(" with {}", changed.join(" "))
        };
        rig.event("start", &format!("scene {}{with}", rig.params.scene.name()))?;
        Ok(rig)
    }

    /// Authenticates every frame with `key` (`docs/rig-protocol.md` §2a):
    /// frames without its MAC are foreign.
    pub fn set_key(&mut self, key: Option<crate::wire::Key>) {
        self.gate = Gate::new(key, self.params.time_scale);
    }

    fn reset_sensors(&mut self, seed: u64) {
        self.rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5eed_0ff5_e75e_ed00);
        let o = self.scene.pad_offset_psi;
        self.offsets_psi = std::array::from_fn(|_| o * (2.0 * unit(&mut self.rng) - 1.0));
        self.servo_mm = self.obs.gantry_m.map(|v| 1000.0 * v);
        self.target_mm = self.servo_mm;
        self.servo_v_mm_s = [0.0; 3];
        self.closure_mm = 0.0;
        self.closure_target_mm = 0.0;
        self.acc = [0.0; 4];
        self.n = 0;
    }

    /// Rig time (s).
    pub fn time_s(&self) -> f64 {
        self.steps as f64 * self.scene.dt_s
    }

    /// The events so far.
    pub fn events(&self) -> &[EventRow] {
        &self.events
    }

    fn event(&mut self, name: &str, detail: &str) -> Result<(), RigError> {
        self.events.push(EventRow {
            time_s: self.time_s(),
            event: name.to_string(),
            detail: detail.to_string(),
        });
        self.flush_events()
    }

    /// Rewrites `events.csv` while serving: a temporary file renamed over
    /// the log (atomic for readers) without the fsync of `report::files`,
    /// which can stall the serving loop past the watchdogs on a busy disk.
    fn flush_events(&self) -> Result<(), RigError> {
        if let Some(d) = &self.log_dir {
            write_live(&d.join("events.csv"), &self.events)?;
        }
        Ok(())
    }

    /// Writes `states.csv` (and `events.csv`) now.
    pub fn flush(&self) -> Result<(), RigError> {
        if let Some(d) = &self.log_dir {
            write_live(&d.join("states.csv"), &self.states)?;
        }
        self.flush_events()
    }

    /// Writes the logs durably (`report::files`, fsynced), at the end of serving.
    fn flush_durable(&self) -> Result<(), RigError> {
        if let Some(d) = &self.log_dir {
            report::files::write_csv_atomic(&d.join("states.csv"), &self.states)?;
            report::files::write_csv_atomic(&d.join("events.csv"), &self.events)?;
        }
        Ok(())
    }

    fn send<L: Link>(&mut self, link: &mut L, body: Body) -> Result<(), RigError> {
        self.tx_seq += 1;
        let f = Frame {
            seq: self.tx_seq,
            body,
        };
        let line = self.gate.wire.encode(&f);
        link.send_line(&line).map_err(|source| RigError::Link {
            address: link.describe(),
            source,
        })
    }

    fn go_safe<L: Link>(&mut self, link: &mut L, reason: &str) -> Result<(), RigError> {
        if self.status == Status::Safe {
            return Ok(());
        }
        self.status = Status::Safe;
        self.closure_target_mm = 0.0;
        self.target_mm = self.servo_mm;
        self.servo_v_mm_s = [0.0; 3];
        self.send(
            link,
            Body::SafeStop {
                reason: reason.to_string(),
            },
        )?;
        self.event("safe", reason)?;
        self.flush()
    }

    fn sample(&mut self) -> [f64; 4] {
        let p = sensor_reading(
            &self.scene,
            self.closure_mm,
            self.pad_psi,
            self.offsets_psi,
            self.obs.jaw_contact_forces_n,
        );
        let q = self.scene.psi_quantum;
        p.map(|v| quantise(v + self.noise.sample(&mut self.rng), q))
    }

    fn state_body(&mut self) -> Body {
        if self.n == 0 {
            self.acc = self.sample();
            self.n = 1;
        }
        let n = f64::from(self.n);
        let pressure_psi = self.acc.map(|a| a / n);
        let body = Body::State {
            ack: self.ack,
            rig_time_s: self.time_s(),
            gantry_mm: self.obs.gantry_m.map(|v| 1000.0 * v),
            pressure_psi,
            samples: self.n,
            status: self.status,
            object_mm: Some(self.obs.object_position_m.map(|v| 1000.0 * v)),
        };
        self.acc = [0.0; 4];
        self.n = 0;
        body
    }

    /// Receives one line within `wait` and passes it through the gate:
    /// the session's frames are acted on, others counted (and refused).
    fn receive<L: Link>(&mut self, link: &mut L, wait: Duration) -> Result<(), RigError> {
        let line = link.recv_line(wait).map_err(|source| RigError::Link {
            address: link.describe(),
            source,
        })?;
        let Some(line) = line else {
            return Ok(());
        };
        match self
            .gate
            .admit(&line, link.last_source(), self.status == Status::Armed)
        {
            Admit::Act {
                frame,
                claimed,
                address,
            } => {
                if claimed {
                    if let Some(a) = &address {
                        link.reply_to(a);
                    }
                    self.rx.restart();
                    self.tx_seq = 0;
                }
                self.handle(link, frame)
            }
            Admit::Corrupt => {
                self.counters.frames_corrupt += 1;
                Ok(())
            }
            Admit::Foreign { refusal, log } => {
                self.counters.frames_foreign += 1;
                if let Some((to, line)) = refusal {
                    self.send_aside(link, to.as_deref(), &line);
                }
                match log {
                    Some(text) => self.event("foreign", &text),
                    None => Ok(()),
                }
            }
        }
    }

    /// Sends `line` to `to` (best effort), then answers the session again.
    fn send_aside<L: Link>(&mut self, link: &mut L, to: Option<&str>, line: &[u8]) {
        if let Some(to) = to {
            link.reply_to(to);
        }
        let _ = link.send_line(line);
        if let Some(a) = self.gate.bound().and_then(|b| b.address.clone()) {
            link.reply_to(&a);
        }
    }

    /// Acts on one frame from the host: fresh frames by type, stale and
    /// duplicate ones only counted (the second copy of every `CMD` is a
    /// duplicate).
    fn handle<L: Link>(&mut self, link: &mut L, f: Frame) -> Result<(), RigError> {
        if !self.accept(&f) {
            return Ok(());
        }
        match f.body {
            Body::Hello {
                role: Role::Host,
                name,
                version,
                time_scale,
                lockstep_tick_s,
            } => {
                if self.params.lockstep {
                    self.lockstep_tick_s = Some(lockstep_tick_s.unwrap_or(LOCKSTEP_DEFAULT_TICK_S));
                }
                let clock =
                    lockstep_tick_s.map_or(String::new(), |t| format!(", lockstep at {t} s ticks"));
                self.on_hello(
                    link,
                    f.seq,
                    &format!("{name} {version} at time scale {time_scale}{clock}"),
                )
            }
            Body::Rearm {
                zero,
                reset_seed,
                mass_g,
            } => self.on_arm(link, zero, reset_seed.map(|s| (s, mass_g))),
            Body::Command {
                gantry_mm,
                feed_mm_s,
                closure_mm,
                pad_psi,
                flags,
            } => {
                let c = CommandOut {
                    gantry_mm,
                    feed_mm_s,
                    closure_mm,
                    pad_psi,
                };
                self.on_command(link, f.seq, &c, flags)
            }
            Body::SafeStop { reason } => self.go_safe(link, &format!("host: {reason}")),
            Body::Event { name, detail } => self.event(&format!("host {name}"), &detail),
            Body::Hello { .. } | Body::State { .. } => Ok(()),
        }
    }

    /// Checks the frame's sequence number; false for a stale or duplicate
    /// one (counted). A host's `HELLO` numbered 1 starts a new session,
    /// numbered from 1 again.
    fn accept(&mut self, f: &Frame) -> bool {
        if f.opens_session(Role::Host) {
            self.rx.restart();
        }
        match self.rx.check(f.seq) {
            SeqVerdict::Fresh => true,
            SeqVerdict::Stale => {
                self.counters.frames_stale += 1;
                false
            }
            SeqVerdict::Duplicate => {
                self.counters.frames_duplicate += 1;
                false
            }
        }
    }

    /// A host's `HELLO` (`who`: its name, version and time scale): logged
    /// and answered with the rig's own; the host's first frame restarts the
    /// rig's numbering too.
    fn on_hello<L: Link>(&mut self, link: &mut L, seq: u64, who: &str) -> Result<(), RigError> {
        self.event("hello", who)?;
        if seq == 1 {
            self.tx_seq = 0;
        }
        self.send(
            link,
            Body::Hello {
                role: Role::Rig,
                name: format!("virtual-{}", self.params.scene.name()),
                version: env!("CARGO_PKG_VERSION").into(),
                time_scale: self.params.time_scale,
                lockstep_tick_s: self.lockstep_tick_s,
            },
        )
    }

    /// `ARM`: with `reset` (seed, mass), the scene is rebuilt for another
    /// mass if needed and reset with the seed, as are the sensors; then
    /// ARMED, holding, the watchdog fed, answered with `EVENT armed`.
    fn on_arm<L: Link>(
        &mut self,
        link: &mut L,
        zero: bool,
        reset: Option<(u64, Option<f64>)>,
    ) -> Result<(), RigError> {
        if let Some((seed, mass_g)) = reset {
            let mass = mass_g.unwrap_or(self.params.mass_g);
            if mass.to_bits() != (1000.0 * self.scene.object_mass_kg).to_bits() {
                self.scene = with_mass(&self.params.scene_params, mass)?;
                self.env = Env::new(physics_of(&self.scene))?;
            }
            self.obs = self.env.reset(seed);
            self.reset_sensors(seed);
            self.stuck = StuckOnTop::new(self.scene.dt_s);
            self.trial_seed = seed;
            self.stuck_told = false;
            if self.params.lockstep {
                // Each trial from rig time 0: the same whatever ran before it.
                self.steps = 0;
            }
            self.event("reset", &format!("seed {seed} mass {mass} g"))?;
        }
        self.status = Status::Armed;
        self.hold = true;
        self.last_command = Instant::now();
        self.last_command_s = self.time_s();
        self.armed_at_step = self.steps;
        self.ticks_since_arm = 0;
        self.event("armed", if zero { "zeroing" } else { "" })?;
        self.send(
            link,
            Body::Event {
                name: "armed".into(),
                detail: String::new(),
            },
        )
    }

    /// A `CMD`: while ARMED it feeds the watchdog and sets the set-points
    /// (with HOLD, the gantry stays where it is and the jaws open; the feed
    /// and closure are capped to the rig's); SAFE, it is ignored. Either
    /// way it is answered with a state.
    fn on_command<L: Link>(
        &mut self,
        link: &mut L,
        seq: u64,
        c: &CommandOut,
        flags: u32,
    ) -> Result<(), RigError> {
        self.counters.commands += 1;
        if self.status == Status::Armed {
            self.ack = seq;
            self.last_command = Instant::now();
            self.last_command_s = self.time_s();
            self.hold = flags & FLAG_ZEROING != 0;
            self.pad_psi = c.pad_psi;
            // The command's pad pressure drives the pads (a pressure equal
            // to the scene's changes nothing, bit for bit).
            self.env.set_pad_pressure_psi(c.pad_psi);
            if self.hold {
                self.target_mm = self.servo_mm;
                self.servo_v_mm_s = [0.0; 3];
                self.closure_target_mm = 0.0;
            } else {
                self.target_mm = c.gantry_mm;
                self.feed_mm_s = c
                    .feed_mm_s
                    .clamp(0.0, 1000.0 * self.scene.gantry_max_speed_m_s);
                self.closure_target_mm = c.closure_mm.clamp(0.0, 1000.0 * self.scene.jaw_travel_m);
            }
        }
        if self.lockstep_tick_s.is_some() {
            self.step_tick(link)?;
        }
        self.send_state(link)
    }

    /// In lockstep: advances the scene to the end of the next tick since
    /// the `ARM` (14 or 15 physics steps of 1/240 s for a 60 ms tick, by
    /// rounding tick n's end to a whole step), SAFE if the physics diverges.
    fn step_tick<L: Link>(&mut self, link: &mut L) -> Result<(), RigError> {
        let Some(tick) = self.lockstep_tick_s else {
            return Ok(());
        };
        self.ticks_since_arm += 1;
        let end = self.armed_at_step
            + (self.ticks_since_arm as f64 * tick / self.scene.dt_s).round() as u64;
        while self.steps < end && !self.obs.diverged {
            self.physics_step();
        }
        if self.obs.diverged && self.status == Status::Armed {
            self.event("diverged", "the physics produced a non-finite state")?;
            self.go_safe(link, "diverged")?;
        }
        Ok(())
    }

    /// Once per trial, when the physics finds the jaws stuck on the box's
    /// top (`pnp::stuck`): `EVENT stuck_on_top` with the trial's seed and
    /// the scene time, so the rig experiment can count the cause (a virtual
    /// rig's physics truth, as the object pose it reports).
    fn tell_stuck<L: Link>(&mut self, link: &mut L) -> Result<(), RigError> {
        let Some(at) = self.stuck.at_s() else {
            return Ok(());
        };
        if self.stuck_told {
            return Ok(());
        }
        self.stuck_told = true;
        let detail = format!("seed {} at {at} s", self.trial_seed);
        self.event("stuck_on_top", &detail)?;
        self.send(
            link,
            Body::Event {
                name: STUCK_EVENT.into(),
                detail,
            },
        )
    }

    /// Sends a state (the mean of the samples since the last one) and logs
    /// it in `states.csv` as sent.
    fn send_state<L: Link>(&mut self, link: &mut L) -> Result<(), RigError> {
        self.tell_stuck(link)?;
        let body = self.state_body();
        if let Body::State {
            ack,
            rig_time_s,
            gantry_mm: g,
            pressure_psi: p,
            samples,
            status,
            ..
        } = &body
        {
            self.states.push(StateRow {
                seq: self.tx_seq + 1,
                ack: *ack,
                rig_time_s: *rig_time_s,
                gantry_x_mm: g[0],
                gantry_y_mm: g[1],
                gantry_z_mm: g[2],
                p0_psi: p[0],
                p1_psi: p[1],
                p2_psi: p[2],
                p3_psi: p[3],
                samples: *samples,
                status: *status,
            });
        }
        self.send(link, body)
    }

    /// Moves the gantry servo one physics step toward its set-point.
    fn servo_step(&mut self, dt: f64) {
        let a = servo_accel_mm_s2(&self.scene);
        for i in 0..3 {
            (self.servo_mm[i], self.servo_v_mm_s[i]) = servo_axis_step(
                self.servo_mm[i],
                self.servo_v_mm_s[i],
                self.target_mm[i],
                self.feed_mm_s,
                a,
                dt,
            );
        }
    }

    /// Advances the scene by one chunk.
    fn step_chunk(&mut self) {
        for _ in 0..CHUNK_STEPS {
            self.physics_step();
        }
    }

    /// One physics step: servo, closure lag, scene, one sensor sample.
    fn physics_step(&mut self) {
        let dt = self.scene.dt_s;
        self.servo_step(dt);
        self.closure_mm = scene::lag_step(
            self.closure_mm,
            self.closure_target_mm,
            self.scene.muscle_tau_s,
            dt,
        );
        let cmd = Command {
            gantry_m: self.servo_mm.map(|v| v / 1000.0),
            closure_m: self.closure_mm / 1000.0,
        };
        self.obs = self.env.step(&cmd);
        self.steps += 1;
        let f = self.obs.jaw_contact_forces_n;
        self.stuck
            .sample(self.obs.time_s, f[0] + f[1] + f[2], self.obs.floor_push_n);
        let s = self.sample();
        self.last_sample = s;
        for (a, v) in self.acc.iter_mut().zip(s) {
            *a += v;
        }
        self.n += 1;
    }

    /// Serves `link` until `stop` is set: answers frames, keeps the
    /// watchdog, advances the scene on the wall clock divided by the time
    /// scale or, with `lockstep`, a tick per command. On stop: SAFE, then
    /// the logs are written.
    pub fn serve<L: Link>(&mut self, link: &mut L, stop: &AtomicBool) -> Result<(), RigError> {
        if self.params.lockstep {
            self.serve_lockstep(link, stop)?;
        } else {
            self.serve_wall(link, stop)?;
        }
        self.go_safe(link, "rig stopped")?;
        if let Some(text) = self.gate.take_log() {
            self.event("foreign", &text)?;
        }
        let c = serde_json::to_string(&self.counters).unwrap_or_default();
        self.event("stopped", &c)?;
        self.flush_durable()
    }

    /// Serves in lockstep until `stop`: the scene advances only by a tick
    /// per command ([`VirtualRig::step_tick`]). Armed and without a command
    /// for [`crate::runner::LOCKSTEP_GRACE_S`] of wall clock (the host is
    /// gone or stalled), the rig lets the tick's deadline pass: it steps a
    /// tick without one, then one per tick period of wall clock, and its
    /// watchdog, counted in rig time, makes it SAFE after 300 ms of them.
    fn serve_lockstep<L: Link>(&mut self, link: &mut L, stop: &AtomicBool) -> Result<(), RigError> {
        let grace = Duration::from_secs_f64(crate::runner::LOCKSTEP_GRACE_S);
        let scale = self.params.time_scale;
        let tick_wall = |t: f64| Duration::from_secs_f64(t / scale);
        let mut deadline: Option<Instant> = None;
        while !stop.load(Ordering::SeqCst) {
            let now = Instant::now();
            let armed = self.status == Status::Armed;
            let due = deadline.unwrap_or(self.last_command + grace);
            if armed && now >= due {
                self.step_tick(link)?;
                let silent = self.time_s() - self.last_command_s;
                if silent >= COMMAND_TIMEOUT_S - 1e-9 {
                    self.event(
                        "disconnect",
                        &format!(
                            "no valid command for {silent:.3} s of rig time (last at rig time {:.3} s)",
                            self.last_command_s
                        ),
                    )?;
                    self.go_safe(link, &format!("watchdog silent_s={silent:.4}"))?;
                }
                let tick = self.lockstep_tick_s.unwrap_or(LOCKSTEP_DEFAULT_TICK_S);
                deadline = Some(now + tick_wall(tick));
                continue;
            }
            let wait = if armed {
                due.saturating_duration_since(now)
            } else {
                grace
            }
            .min(Duration::from_millis(50));
            let before = self.counters.commands;
            self.receive(link, wait)?;
            if self.counters.commands != before || self.status != Status::Armed {
                deadline = None;
            }
        }
        Ok(())
    }

    /// Serves on the wall clock until `stop`: answers frames, keeps the
    /// watchdog, advances the scene in real time divided by the time scale.
    fn serve_wall<L: Link>(&mut self, link: &mut L, stop: &AtomicBool) -> Result<(), RigError> {
        let scale = self.params.time_scale;
        let chunk = Duration::from_secs_f64(CHUNK_STEPS as f64 * self.scene.dt_s / scale);
        let watchdog = Duration::from_secs_f64(COMMAND_TIMEOUT_S / scale);
        let poll = Duration::from_secs_f64(WATCHDOG_POLL_S / scale);
        let mut next = Instant::now();
        let mut diverged = false;
        while !stop.load(Ordering::SeqCst) {
            next += chunk;
            loop {
                let now = Instant::now();
                if self.status == Status::Armed && now - self.last_command >= watchdog {
                    let silent = (now - self.last_command).as_secs_f64() * scale;
                    self.event(
                        "disconnect",
                        &format!(
                            "no valid command for {silent:.3} s (last at rig time {:.3} s)",
                            self.last_command_s
                        ),
                    )?;
                    // The wall clock of the SAFE, for a test that kills the host.
                    let unix_s = std::time::SystemTime::now()
                        .duration_since(std::time::UNIX_EPOCH)
                        .map_or(0.0, |d| d.as_secs_f64());
                    self.go_safe(
                        link,
                        &format!("watchdog silent_s={silent:.4} unix_s={unix_s:.6}"),
                    )?;
                }
                if now >= next {
                    break;
                }
                let mut wait = next - now;
                if self.status == Status::Armed {
                    let due = (self.last_command + watchdog).saturating_duration_since(now);
                    wait = wait.min(due).min(poll);
                }
                self.receive(link, wait)?;
            }
            if Instant::now() > next + chunk {
                // Behind the wall clock: the scene runs slower; never burst to catch up.
                self.counters.overruns += 1;
                next = Instant::now();
            }
            if !diverged {
                self.step_chunk();
                if self.obs.diverged {
                    diverged = true;
                    self.event("diverged", "the physics produced a non-finite state")?;
                    self.go_safe(link, "diverged")?;
                }
            }
        }
        Ok(())
    }
}

/// Direct drive, without the protocol: how the legacy emulators
/// (`crate::legacy::emulate`) stand a Marlin gantry and a Teensy board
/// in front of the scene. No watchdog: the devices they emulate have none.
impl VirtualRig {
    /// Sets the gantry set-point (mm, at most `feed_mm_s`), the closure
    /// (mm, clipped to the jaw travel) and the pad pressure (psi).
    pub fn drive(&mut self, target_mm: [f64; 3], feed_mm_s: f64, closure_mm: f64, pad_psi: f64) {
        self.status = Status::Armed;
        self.hold = false;
        self.target_mm = target_mm;
        self.feed_mm_s = feed_mm_s.clamp(0.0, 1000.0 * self.scene.gantry_max_speed_m_s);
        self.closure_target_mm = closure_mm.clamp(0.0, 1000.0 * self.scene.jaw_travel_m);
        self.pad_psi = pad_psi;
    }

    /// Stops the gantry servo where it is (a quick stop).
    pub fn halt(&mut self) {
        self.target_mm = self.servo_mm;
        self.servo_v_mm_s = [0.0; 3];
    }

    /// One physics step (1/240 s of rig time).
    pub fn step_physics(&mut self) {
        if !self.obs.diverged {
            self.physics_step();
        }
    }

    /// The gantry's position (mm, controller frame) and speed (mm/s).
    pub fn gantry_mm(&self) -> ([f64; 3], f64) {
        let v = self.servo_v_mm_s.iter().map(|v| v * v).sum::<f64>().sqrt();
        (self.obs.gantry_m.map(|v| 1000.0 * v), v)
    }

    /// The object's centre (mm, as a state reports it).
    pub fn object_mm(&self) -> [f64; 3] {
        self.obs.object_position_m.map(|v| 1000.0 * v)
    }

    /// The closure reached (mm, after the muscle's lag).
    pub fn closure_mm(&self) -> f64 {
        self.closure_mm
    }

    /// The last physics step's sensor sample (psi: muscle, pads 1-3).
    pub fn last_sample(&self) -> [f64; 4] {
        self.last_sample
    }

    /// Resets the scene (object back at its start) with `seed` and an
    /// object of `mass_g`, and the sensors.
    pub fn reset_scene(&mut self, seed: u64, mass_g: f64) -> Result<(), RigError> {
        if mass_g.to_bits() != (1000.0 * self.scene.object_mass_kg).to_bits() {
            self.scene = with_mass(&self.params.scene_params, mass_g)?;
            self.env = Env::new(physics_of(&self.scene))?;
        }
        self.obs = self.env.reset(seed);
        self.reset_sensors(seed);
        self.event("reset", &format!("seed {seed} mass {mass_g} g"))
    }
}

/// The servo law (in mm, mm/s and mm/s^2 here), shared with the lab's
/// scene: [`scene::servo_axis_step`].
pub use scene::servo_axis_step;

/// The scene of `params` with an object of `mass_g`, validated.
fn with_mass(params: &SceneParams, mass_g: f64) -> Result<SceneParams, RigError> {
    if !(mass_g.is_finite() && mass_g > 0.0) {
        return Err(RigError::param("--mass-g", mass_g, "must be > 0 g"));
    }
    let p = SceneParams {
        object_mass_kg: mass_g / 1000.0,
        ..params.clone()
    };
    p.validate()?;
    Ok(p)
}

/// The scene the rig's physics steps: `scene` without the gantry's
/// acceleration limit and the muscle's lag, which the rig applies itself
/// (at the feed of each host command) before the physics sees a set-point.
pub(crate) fn physics_of(scene: &SceneParams) -> SceneParams {
    SceneParams {
        gantry_accel_m_s2: 0.0,
        muscle_tau_s: 0.0,
        ..scene.clone()
    }
}

/// The gantry servo's acceleration limit of `scene` in mm/s^2; no limit
/// (0) is an infinite acceleration in the servo law.
pub(crate) fn servo_accel_mm_s2(scene: &SceneParams) -> f64 {
    match 1000.0 * scene.gantry_accel_m_s2 {
        a if a > 0.0 => a,
        _ => f64::INFINITY,
    }
}

/// One noise-free, unquantised sensor reading (psi): the closure muscle
/// (`muscle_full_psi` at full travel) and the three pads (the commanded
/// pad pressure, the pad's offset and `pad_psi_per_n` per newton of
/// contact force; a pad cannot be pulled, contact force pushes only).
/// The virtual rig adds its noise and counts; a calibration's replay
/// uses it as it is.
pub(crate) fn sensor_reading(
    scene: &SceneParams,
    closure_mm: f64,
    pad_psi: f64,
    offsets_psi: [f64; 3],
    forces_n: [f64; 3],
) -> [f64; 4] {
    let muscle = scene.muscle_full_psi * closure_mm / (1000.0 * scene.jaw_travel_m);
    let mut p = [muscle, 0.0, 0.0, 0.0];
    for i in 0..3 {
        p[i + 1] = pad_psi + offsets_psi[i] + scene.pad_psi_per_n * forces_n[i].max(0.0);
    }
    p
}

/// A virtual rig running on its own thread, reached through an in-memory link.
pub struct VirtualHandle {
    stop: std::sync::Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<Result<RigCounters, RigError>>>,
}

/// Starts a virtual rig on a thread; returns the host's end of its link.
pub fn spawn_in_memory(
    params: VirtualParams,
    log_dir: Option<&Path>,
) -> Result<(crate::link::MemoryLink, VirtualHandle), RigError> {
    let mut rig = VirtualRig::new(params, log_dir)?;
    let (host, mut end) = crate::link::memory_pair();
    let stop = std::sync::Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    let thread = std::thread::spawn(move || {
        rig.serve(&mut end, &flag)?;
        Ok(rig.counters.clone())
    });
    Ok((
        host,
        VirtualHandle {
            stop,
            thread: Some(thread),
        },
    ))
}

impl VirtualHandle {
    /// Stops the rig and waits for it; returns its counters.
    pub fn stop(mut self) -> Result<RigCounters, RigError> {
        self.stop.store(true, Ordering::SeqCst);
        match self.thread.take().map(|t| t.join()) {
            Some(Ok(r)) => r,
            Some(Err(_)) => Err(RigError::Protocol {
                address: "virtual".into(),
                message: "the virtual rig's thread panicked".into(),
            }),
            None => Ok(RigCounters::default()),
        }
    }
}

impl Drop for VirtualHandle {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Serves a virtual rig on `udp:HOST:PORT` until `stop`, authenticating
/// frames with `key` if given.
pub fn serve_udp(
    listen: &str,
    params: VirtualParams,
    key: Option<crate::wire::Key>,
    log_dir: &Path,
    stop: &AtomicBool,
) -> Result<RigCounters, RigError> {
    let at = match crate::address::Address::parse(listen)? {
        crate::address::Address::Udp(a) => a,
        crate::address::Address::Serial { .. } | crate::address::Address::Legacy(_) => {
            return Err(RigError::Address {
                value: listen.to_string(),
                rule: "a virtual rig listens on udp:HOST:PORT".into(),
            })
        }
    };
    let mut rig = VirtualRig::new(params, Some(log_dir))?;
    rig.set_key(key);
    let mut link = crate::link::UdpLink::listen(&at)?;
    rig.serve(&mut link, stop)?;
    Ok(rig.counters.clone())
}

/// CSV rows to `path` through a temporary name and a rename (no fsync).
fn write_live<S: Serialize>(path: &Path, rows: &[S]) -> Result<(), RigError> {
    let err = |e: String| RigError::File {
        path: path.to_path_buf(),
        message: e,
    };
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in rows {
        w.serialize(r).map_err(|e| err(e.to_string()))?;
    }
    let bytes = w.into_inner().map_err(|e| err(e.to_string()))?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.{}.live", std::process::id()));
    std::fs::write(&tmp, &bytes).map_err(|e| err(e.to_string()))?;
    std::fs::rename(&tmp, path).map_err(|e| err(e.to_string()))
}

/// Runs `trial` against a virtual rig of its scene started for it alone,
/// in lockstep on an in-memory link (no files), and stops the rig: the
/// summary is a function of the trial only (its seed, mass, scene,
/// controller and host parameters), whatever the machine's load. How
/// `rig experiment --rig virtual` runs a trial, without its logs; `tune
/// --path rig` evaluates candidates with it.
pub fn run_lockstep_trial(trial: &RigTrial) -> Result<RigSummary, RigError> {
    let mut trial = trial.clone();
    trial.host.lockstep = true;
    trial.reset = true;
    trial.validate()?;
    let (link, handle) = spawn_in_memory(
        VirtualParams {
            scene: trial.scene,
            scene_params: trial.scene_params()?,
            mass_g: trial.mass_g,
            seed: trial.seed,
            time_scale: trial.host.time_scale,
            lockstep: true,
        },
        None,
    )?;
    let mut session =
        Session::open_clock(link, trial.host.time_scale, trial.host.lockstep_tick_s())?;
    let log = run_trial(&mut session, &trial, &AtomicBool::new(false))?;
    drop(session);
    handle.stop()?;
    Ok(log.summary)
}
