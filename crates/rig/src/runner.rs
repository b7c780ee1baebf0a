//! The host side: a [`Session`] with a rig (hello, arm, safe stop) and
//! [`run_trial`], the 16.7 Hz loop on absolute deadlines that maps each
//! state through Eq 12 into the pnp network and its motor neurons into a
//! command, with the host's watchdog, per-tick logs (written as it goes
//! with [`run_trial_logged`]) and a scored summary. On the wall clock a
//! tick uses the newest state by its deadline; in lockstep with a virtual
//! rig (`HostParams::lockstep`, `docs/rig.md`) it waits for the state
//! answering the previous tick's command, so the trial is a function of
//! rig time only.
//! [`replay`] feeds a logged trial's states back through the controller and
//! checks the commands bit for bit.
//!
//! Every decision of the trial comes from the network: this module only maps
//! readings to inputs ([`Mapper::forces`], `pnp::sensed_inputs`) and outputs
//! to commands ([`Mapper::command`]), limits the set-point's lead (a safety
//! bound, not a decision), scores, and logs.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use pnp::score::{Sample, Scorer};
use pnp::{Controller, ControllerParams, Task, Variant};
use serde::{Deserialize, Serialize};

use crate::error::RigError;
use crate::frame::{Body, Frame, Role, SeqTracker, SeqVerdict, Status};
use crate::link::Link;
use crate::rig_scene::RigScene;
use crate::wire::{Key, SessionId, Wire};
use scene::SceneParams;

/// How many times the host sends each `CMD` (same sequence number; the rig
/// drops the later copies as duplicates). The rig's watchdog trips after
/// 300 ms, five ticks, without a valid command: when the commands of four
/// ticks in a row are all lost, the next one arrives just as the 300 ms
/// run out (a race); after five, it is too late. On a link that loses a
/// fraction p of frames independently, four lost ticks in a row start with
/// probability about p^4 per tick with one copy (p = 0.24: 1 in 300 ticks,
/// about one a trial) and p^8 with two (1 in 90,000 ticks).
pub const COMMAND_COPIES: usize = 2;

/// The paper's hardware-row controller parameters (Table 1): k = 29,
/// tau_grasp = 5 s, K_SNS = 10; the rest are the simulation's defaults.
pub fn hardware_controller_params() -> ControllerParams {
    ControllerParams {
        k: 29.0,
        tau_grasp: 5.0,
        k_sns: 10.0,
        ..ControllerParams::default()
    }
}

/// Knobs of the host loop. Times in rig seconds (divided by `time_scale` on
/// the wall clock), distances in mm, pressures in psi.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HostParams {
    /// Eq 12 gain K_p (force units per psi; the paper's 1750).
    pub k_p: f64,
    /// Eq 12 thresholds P_th per jaw (psi; the paper's 0.010, 0.020, 0.029).
    pub p_th_1: f64,
    pub p_th_2: f64,
    pub p_th_3: f64,
    /// Control period (s): 0.06 s = 16.7 Hz.
    pub tick_s: f64,
    /// Network time step per tick (s); 0 = the tick (the authors' code: 1/240).
    /// In files: `sns_dt = "tick"` or `sns_dt = SECONDS` (an older file's
    /// `sns_dt_s`, 0 for the tick, is read too).
    #[serde(rename = "sns_dt", alias = "sns_dt_s", with = "sns_dt_in_files")]
    pub sns_dt_s: f64,
    /// Gantry feed sent with every command (mm/s; the authors' F3000 = 50).
    pub feed_mm_s: f64,
    /// The set-point leads the reported position by at most this many ticks of travel at the feed.
    pub lead_ticks: f64,
    /// Jaw-pad pressure commanded (psi).
    pub pad_psi: f64,
    /// Ticks at the start of a trial, jaws open and gantry still, whose pad
    /// pressures are averaged into the zero.
    pub zero_ticks: f64,
    /// Abort when no valid state has arrived for this long (s).
    pub state_timeout_s: f64,
    /// Trial time limit (s of rig time after zeroing).
    pub max_time_s: f64,
    /// Wall clock runs this many times slower than rig time (1 on hardware).
    pub time_scale: f64,
    /// Lockstep with a virtual rig (`docs/rig.md`): the host waits for the
    /// rig's state of each tick and the rig steps only on the host's
    /// command, so a trial depends on rig time only; `false`: the wall
    /// clock (a real rig; timing and fault tests).
    pub lockstep: bool,
}

impl Default for HostParams {
    fn default() -> Self {
        HostParams {
            k_p: 1750.0,
            p_th_1: 0.010,
            p_th_2: 0.020,
            p_th_3: 0.029,
            tick_s: 0.06,
            sns_dt_s: 0.0,
            feed_mm_s: 50.0,
            lead_ticks: 3.0,
            pad_psi: 2.5,
            zero_ticks: 10.0,
            state_timeout_s: 0.5,
            max_time_s: 60.0,
            time_scale: 1.0,
            lockstep: false,
        }
    }
}

/// How files write the network's time step: `"tick"` for one tick (0 in
/// [`HostParams::sns_dt_s`]), else its seconds; reading also takes what
/// `--sns-dt` takes (`"1/240"`) and a plain 0 (the tick, as older files say).
mod sns_dt_in_files {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        if *v == 0.0 {
            s.serialize_str("tick")
        } else {
            s.serialize_f64(*v)
        }
    }

    #[derive(Deserialize)]
    #[serde(untagged)]
    enum Given {
        Seconds(f64),
        Text(String),
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        match Given::deserialize(d)? {
            Given::Seconds(v) => Ok(v),
            Given::Text(t) => super::parse_sns_dt(&t).map_err(|_| {
                serde::de::Error::custom(format!(
                    "sns_dt = {t:?}: expected \"tick\", SECONDS or \"N/M\" (e.g. \"1/240\"), > 0"
                ))
            }),
        }
    }

    #[cfg(test)]
    mod tests {
        use crate::HostParams;

        #[test]
        fn the_tick_is_written_as_tick_and_old_files_still_read() {
            let text = toml::to_string(&HostParams::default()).unwrap();
            assert!(text.contains("sns_dt = \"tick\"\n"), "{text}");
            assert!(!text.contains("sns_dt_s"), "{text}");
            let back: HostParams = toml::from_str(&text).unwrap();
            assert_eq!(back, HostParams::default());
            let old: HostParams = toml::from_str("sns_dt_s = 0.0\n").unwrap();
            assert_eq!(old.sns_dt_s, 0.0);
            let given: HostParams = toml::from_str("sns_dt = \"1/240\"\n").unwrap();
            assert_eq!(given.sns_dt_s, 1.0 / 240.0);
            let e = toml::from_str::<HostParams>("sns_dt = \"fast\"\n").unwrap_err();
            assert!(e.to_string().contains("sns_dt = \"fast\""), "{e}");
        }
    }
}

/// Names accepted by [`HostParams::set`] with their rules.
pub const HOST_PARAM_NAMES: &[(&str, &str)] = &[
    ("k_p", "> 0"),
    ("p_th_1", ">= 0 psi"),
    ("p_th_2", ">= 0 psi"),
    ("p_th_3", ">= 0 psi"),
    ("tick_s", "in (0, 10] s"),
    ("sns_dt_s", ">= 0 s (0 = the tick)"),
    ("feed_mm_s", "> 0 mm/s"),
    ("lead_ticks", ">= 1"),
    ("pad_psi", ">= 0 psi"),
    ("zero_ticks", "an integer in [1, 1000]"),
    ("state_timeout_s", "> 0 s"),
    ("max_time_s", "in (0, 3600] s"),
    ("time_scale", "in [0.1, 100]"),
];

impl HostParams {
    fn slot(&mut self, name: &str) -> Option<&mut f64> {
        Some(match name {
            "k_p" => &mut self.k_p,
            "p_th_1" => &mut self.p_th_1,
            "p_th_2" => &mut self.p_th_2,
            "p_th_3" => &mut self.p_th_3,
            "tick_s" => &mut self.tick_s,
            "sns_dt_s" => &mut self.sns_dt_s,
            "feed_mm_s" => &mut self.feed_mm_s,
            "lead_ticks" => &mut self.lead_ticks,
            "pad_psi" => &mut self.pad_psi,
            "zero_ticks" => &mut self.zero_ticks,
            "state_timeout_s" => &mut self.state_timeout_s,
            "max_time_s" => &mut self.max_time_s,
            "time_scale" => &mut self.time_scale,
            _ => return None,
        })
    }

    /// Whether `name` is a host parameter.
    pub fn has(name: &str) -> bool {
        HOST_PARAM_NAMES.iter().any(|(n, _)| *n == name)
    }

    /// Sets one parameter by name, checking its rule; unchanged on error.
    pub fn set(&mut self, name: &str, value: f64) -> Result<(), RigError> {
        let mut next = self.clone();
        *next
            .slot(name)
            .ok_or_else(|| RigError::param(name, value, "not a host parameter"))? = value;
        next.validate()?;
        *self = next;
        Ok(())
    }

    /// The thresholds P_th (psi).
    pub fn p_th(&self) -> [f64; 3] {
        [self.p_th_1, self.p_th_2, self.p_th_3]
    }

    /// The network's time step (s).
    pub fn sns_dt(&self) -> f64 {
        if self.sns_dt_s > 0.0 {
            self.sns_dt_s
        } else {
            self.tick_s
        }
    }

    /// A rig-time span on the wall clock.
    pub fn wall(&self, rig_s: f64) -> Duration {
        Duration::from_secs_f64((rig_s / self.time_scale).max(0.0))
    }

    /// The tick announced in the `HELLO` in lockstep, `None` on the wall clock.
    pub fn lockstep_tick_s(&self) -> Option<f64> {
        self.lockstep.then_some(self.tick_s)
    }

    /// Checks every parameter against its rule.
    pub fn validate(&self) -> Result<(), RigError> {
        for &(name, rule) in HOST_PARAM_NAMES {
            let v = self.clone().slot(name).map_or(f64::NAN, |v| *v);
            let ok = v.is_finite()
                && match name {
                    "k_p" | "feed_mm_s" | "state_timeout_s" => v > 0.0,
                    "tick_s" => v > 0.0 && v <= 10.0,
                    "lead_ticks" => v >= 1.0,
                    "zero_ticks" => v.fract() == 0.0 && (1.0..=1000.0).contains(&v),
                    "max_time_s" => v > 0.0 && v <= 3600.0,
                    "time_scale" => (0.1..=100.0).contains(&v),
                    _ => v >= 0.0,
                };
            if !ok {
                return Err(RigError::param(name, v, rule));
            }
        }
        Ok(())
    }
}

/// Everything that defines one trial on a rig.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RigTrial {
    pub variant: Variant,
    pub params: ControllerParams,
    pub host: HostParams,
    /// The scene whose grasp and release points the network is given (the
    /// object is not tracked); also the virtual rig's scene on reset.
    pub scene: RigScene,
    /// Settable scene values changed from the base's (`--scene-config`,
    /// `--scene-set`), applied in name order; none by default.
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub scene_set: std::collections::BTreeMap<String, f64>,
    /// Object mass (g), for a virtual rig's reset (a real rig ignores it).
    pub mass_g: f64,
    /// Seed of a virtual rig's reset.
    pub seed: u64,
    /// Ask a virtual rig to reset its scene before the trial.
    pub reset: bool,
}

impl RigTrial {
    /// The paper's hardware trial of `variant` with default host parameters.
    pub fn new(variant: Variant, scene: RigScene) -> RigTrial {
        RigTrial {
            variant,
            params: hardware_controller_params(),
            // The pads are commanded to the scene's pad pressure.
            host: HostParams {
                pad_psi: scene.pad_psi(),
                ..HostParams::default()
            },
            scene,
            scene_set: std::collections::BTreeMap::new(),
            mass_g: scene.default_mass_g(),
            seed: 0,
            reset: true,
        }
    }

    /// Refuses a trial that cannot run, naming the field and value.
    pub fn validate(&self) -> Result<(), RigError> {
        self.params.validate()?;
        self.host.validate()?;
        self.scene_params()?;
        Ok(())
    }

    /// The trial's scene: the base with the values of `scene_set`.
    pub fn scene_params(&self) -> Result<SceneParams, RigError> {
        self.scene.with_set(&self.scene_set, self.mass_g)
    }

    /// Replaces the changed scene values, and commands the pads to the
    /// scene's pad pressure (a `--set pad_psi` given after overrides it).
    pub fn set_scene(
        &mut self,
        set: std::collections::BTreeMap<String, f64>,
    ) -> Result<(), RigError> {
        let before = std::mem::replace(&mut self.scene_set, set);
        match self.scene_params() {
            Ok(p) => {
                self.host.pad_psi = p.pressure_psi;
                Ok(())
            }
            Err(e) => {
                self.scene_set = before;
                Err(e)
            }
        }
    }

    /// The nominal grasp and release points the network is given.
    pub fn task(&self) -> Result<Task, RigError> {
        Ok(Task::of_scene(&self.scene_params()?))
    }

    /// A fresh controller for this trial.
    pub fn controller(&self) -> Result<Controller, RigError> {
        Ok(Controller::new(
            self.variant,
            &self.params,
            self.task()?,
            self.host.sns_dt(),
        )?)
    }
}

/// A rig reading as the controller uses it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reading {
    pub gantry_mm: [f64; 3],
    pub pressure_psi: [f64; 4],
}

/// A command's numbers.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandOut {
    pub gantry_mm: [f64; 3],
    pub feed_mm_s: f64,
    pub closure_mm: f64,
    pub pad_psi: f64,
}

/// Sensors -> network inputs and network outputs -> commands, for one trial.
#[derive(Debug, Clone)]
pub struct Mapper {
    host: HostParams,
    /// Pad pressures at rest (psi), subtracted before Eq 12.
    pub zero_psi: [f64; 3],
    jaw_travel_mm: f64,
}

impl Mapper {
    /// A mapper with the pads' zero `zero_psi`.
    pub fn new(host: &HostParams, zero_psi: [f64; 3], jaw_travel_m: f64) -> Mapper {
        Mapper {
            host: host.clone(),
            zero_psi,
            jaw_travel_mm: 1000.0 * jaw_travel_m,
        }
    }

    /// Eq 12: F_C = max(K_p (P_C - P_th), 0) per jaw, P_C the pad pressure less its zero.
    pub fn forces(&self, p: &[f64; 4]) -> [f64; 3] {
        let th = self.host.p_th();
        std::array::from_fn(|i| (self.host.k_p * (p[i + 1] - self.zero_psi[i] - th[i])).max(0.0))
    }

    /// One network step on `r` and the command it encodes: the set-point
    /// led by at most `lead_ticks` of travel from the reported position,
    /// the closure clipped to the jaw travel, the pad pressure the
    /// network's `motor_pad` commands (the stiffness controller) or else
    /// the host's fixed `pad_psi`.
    pub fn command(&self, ctl: &mut Controller, r: &Reading) -> ([f64; 3], CommandOut) {
        let f = self.forces(&r.pressure_psi);
        let g = r.gantry_mm.map(|v| v / 1000.0);
        let cmd = ctl.step_sensed(g, f);
        let lead = self.host.lead_ticks * self.host.feed_mm_s * self.host.tick_s;
        let gantry_mm = std::array::from_fn(|i| {
            (1000.0 * cmd.gantry_m[i]).clamp(r.gantry_mm[i] - lead, r.gantry_mm[i] + lead)
        });
        (
            f,
            CommandOut {
                gantry_mm,
                feed_mm_s: self.host.feed_mm_s,
                closure_mm: (1000.0 * cmd.closure_m).clamp(0.0, self.jaw_travel_mm),
                pad_psi: ctl.pad_pressure_psi().unwrap_or(self.host.pad_psi),
            },
        )
    }
}

pub use crate::frame::{FLAG_LAST, FLAG_ZEROING};

/// An open conversation with a rig.
pub struct Session<L: Link> {
    link: L,
    tx_seq: u64,
    /// The rig's frames, by sequence number.
    pub rx: SeqTracker,
    /// The rig's `HELLO`: name and firmware version.
    pub rig_name: String,
    pub rig_version: String,
    time_scale: f64,
    address: String,
    /// Rig events received (`EVENT` frames): rig time unknown, so host order.
    pub events: Vec<(String, String)>,
    /// The rig has answered the hello.
    open: bool,
    /// In lockstep, the tick (s of rig time) both sides agreed on.
    lockstep_tick_s: Option<f64>,
    /// The session's identifier and the key (`docs/rig-protocol.md` §2).
    wire: Wire,
}

/// In lockstep, how long (wall clock, whatever the time scale) either side
/// waits for the other's frame of a tick before it lets the tick pass
/// without it, and the interval of the `HELLO` and `ARM` retries: long
/// enough that a loaded machine never reaches it (a retry would renumber
/// the frames and change the logs), short enough that a dead peer is seen.
pub const LOCKSTEP_GRACE_S: f64 = 2.0;

/// In lockstep, the `HELLO` and `ARM` are given up after this long (wall clock).
pub const LOCKSTEP_GIVE_UP_S: f64 = 30.0;

/// An error that means the peer is not there (UDP's ICMP "port unreachable").
fn gone(e: &std::io::Error) -> bool {
    matches!(
        e.kind(),
        std::io::ErrorKind::ConnectionRefused | std::io::ErrorKind::ConnectionReset
    )
}

impl<L: Link> Session<L> {
    /// Says hello until the rig answers (every 0.25 s, giving up after 5 s,
    /// both divided by `time_scale`); refuses a rig at another time scale.
    /// On the wall clock; [`Session::open_clock`] for lockstep.
    pub fn open(link: L, time_scale: f64) -> Result<Session<L>, RigError> {
        Session::open_clock(link, time_scale, None)
    }

    /// The retry interval and the time given up after of the `HELLO` and
    /// `ARM` (wall clock).
    fn retry(&self) -> (Duration, Duration) {
        match self.lockstep_tick_s {
            Some(_) => (
                Duration::from_secs_f64(LOCKSTEP_GRACE_S),
                Duration::from_secs_f64(LOCKSTEP_GIVE_UP_S),
            ),
            None => (
                Duration::from_secs_f64(0.25 / self.time_scale),
                Duration::from_secs_f64(5.0 / self.time_scale),
            ),
        }
    }

    /// As [`Session::open`], in lockstep at ticks of `lockstep_tick_s` when
    /// given (retries every [`LOCKSTEP_GRACE_S`] of wall clock); refuses a
    /// rig on the other clock.
    pub fn open_clock(
        link: L,
        time_scale: f64,
        lockstep_tick_s: Option<f64>,
    ) -> Result<Session<L>, RigError> {
        Session::open_keyed(link, time_scale, lockstep_tick_s, None)
    }

    /// As [`Session::open_clock`], authenticating every frame with `key`
    /// when given. A rig that refuses the host for its key or protocol
    /// version is an error at once; one busy with another host is asked
    /// again until the time given up after, then named in the error.
    pub fn open_keyed(
        link: L,
        time_scale: f64,
        lockstep_tick_s: Option<f64>,
        key: Option<Key>,
    ) -> Result<Session<L>, RigError> {
        let address = link.describe();
        let mut s = Session {
            tx_seq: 0,
            rx: SeqTracker::default(),
            rig_name: String::new(),
            rig_version: String::new(),
            time_scale,
            address: address.clone(),
            events: Vec::new(),
            open: false,
            lockstep_tick_s,
            link,
            wire: Wire::new(
                key,
                SessionId {
                    host: SessionId::fresh_half(),
                    rig: 0,
                },
            ),
        };
        let mut busy: Option<String> = None;
        let (every, give_up) = s.retry();
        // In rig seconds, or in lockstep of the wall clock.
        let give_up_s = match lockstep_tick_s {
            Some(_) => give_up.as_secs_f64(),
            None => give_up.as_secs_f64() * time_scale,
        };
        let start = Instant::now();
        let mut next_hello = start;
        loop {
            let now = Instant::now();
            if now - start > give_up {
                return Err(match busy {
                    Some(why) => RigError::Protocol {
                        address,
                        message: format!(
                            "the rig refused this host: {why} (still after {give_up_s} s)"
                        ),
                    },
                    None => RigError::Timeout {
                        address,
                        what: "HELLO",
                        seconds: give_up_s,
                    },
                });
            }
            if now >= next_hello {
                s.send(Body::Hello {
                    role: Role::Host,
                    name: "snsgrasp".into(),
                    version: env!("CARGO_PKG_VERSION").into(),
                    time_scale,
                    lockstep_tick_s,
                })?;
                next_hello = now + every;
            }
            if let Some(f) = s.recv_fresh(next_hello.saturating_duration_since(Instant::now()))? {
                s.on_refusal(&f, &mut busy)?;
                if let Body::Hello {
                    role: Role::Rig,
                    name,
                    version,
                    time_scale: ts,
                    lockstep_tick_s: rig_tick,
                } = f.body
                {
                    s.check_clock(ts, rig_tick)?;
                    s.rig_name = name;
                    s.rig_version = version;
                    s.open = true;
                    return Ok(s);
                }
            }
        }
    }

    /// A refusal of the rig (`EVENT refused`): an error at once, unless the
    /// rig is busy (kept in `busy`: the `HELLO` is asked again).
    fn on_refusal(&self, f: &Frame, busy: &mut Option<String>) -> Result<(), RigError> {
        if let Body::Event { name, detail } = &f.body {
            if name == "refused" {
                if !detail.starts_with("busy") {
                    return Err(RigError::Protocol {
                        address: self.address.clone(),
                        message: format!("the rig refused this host: {detail}"),
                    });
                }
                *busy = Some(detail.clone());
            }
        }
        Ok(())
    }

    /// Refuses a rig whose `HELLO` gives another time scale or clock.
    fn check_clock(&self, ts: f64, rig_tick: Option<f64>) -> Result<(), RigError> {
        let (time_scale, lockstep_tick_s) = (self.time_scale, self.lockstep_tick_s);
        if ts.to_bits() != time_scale.to_bits() {
            return Err(RigError::Protocol {
                address: self.address.clone(),
                message: format!(
                    "the rig runs at time scale {ts}, this host at {time_scale}: give both the same --time-scale"
                ),
            });
        }
        if rig_tick.map(f64::to_bits) != lockstep_tick_s.map(f64::to_bits) {
            let clock = |t: Option<f64>| {
                t.map_or("on the wall clock".to_string(), |t| {
                    format!("in lockstep at {t} s ticks")
                })
            };
            return Err(RigError::Protocol {
                address: self.address.clone(),
                message: format!(
                    "the rig runs {}, this host {}: give both the same --clock (and tick_s)",
                    clock(rig_tick),
                    clock(lockstep_tick_s)
                ),
            });
        }
        Ok(())
    }

    /// The link's address.
    pub fn address(&self) -> &str {
        &self.address
    }

    /// Sends a frame with the next sequence number; returns that number.
    /// A `CMD` goes out [`COMMAND_COPIES`] times with the same number.
    pub fn send(&mut self, body: Body) -> Result<u64, RigError> {
        self.tx_seq += 1;
        let copies = if matches!(body, Body::Command { .. }) {
            COMMAND_COPIES
        } else {
            1
        };
        let line = self.wire.encode(&Frame {
            seq: self.tx_seq,
            body,
        });
        for _ in 0..copies {
            match self.link.send_line(&line) {
                // Once open, a rig that went away is silence for the watchdog.
                Err(e) if self.open && gone(&e) => {}
                r => r.map_err(|source| RigError::Link {
                    address: self.address.clone(),
                    source,
                })?,
            }
        }
        Ok(self.tx_seq)
    }

    /// The next fresh frame within `timeout` (stale, duplicate and corrupt
    /// ones are counted and dropped; events are logged and returned).
    fn recv_fresh(&mut self, timeout: Duration) -> Result<Option<Frame>, RigError> {
        let got = match self.link.recv_line(timeout) {
            Err(e) if self.open && gone(&e) => {
                // The error returns at once: wait out the timeout as silence.
                std::thread::sleep(timeout);
                None
            }
            r => r.map_err(|source| RigError::Link {
                address: self.address.clone(),
                source,
            })?,
        };
        let Some(line) = got else {
            return Ok(None);
        };
        Ok(match self.admit(&line)? {
            None => {
                self.rx.corrupt += 1;
                None
            }
            Some(Admitted::Refusal(f)) => Some(f),
            Some(Admitted::Frame(f)) => {
                // A rig restarts its numbering with its HELLO.
                if f.opens_session(Role::Rig) {
                    self.rx.restart();
                }
                match self.rx.check(f.seq) {
                    SeqVerdict::Fresh => {
                        if let Body::Event { name, detail } = &f.body {
                            self.events.push((name.clone(), detail.clone()));
                        }
                        Some(f)
                    }
                    _ => None,
                }
            }
        })
    }

    /// Sorts a line from the rig: `None` for one that is not a frame of
    /// this session with a right MAC (counted with the corrupt ones); a
    /// refusal before the session is open (even one without a MAC: a rig
    /// refusing the key cannot sign it); an error for a rig of protocol
    /// version 1 answering the `HELLO`.
    fn admit(&mut self, line: &[u8]) -> Result<Option<Admitted>, RigError> {
        let s = match self.wire.open(line) {
            Ok(s) => s,
            Err(crate::error::DecodeError::Version { found }) if !self.open => {
                let v1_rig_hello = matches!(
                    crate::frame::decode(line),
                    Ok(Frame {
                        body: Body::Hello {
                            role: Role::Rig,
                            ..
                        },
                        ..
                    })
                );
                if !v1_rig_hello {
                    return Ok(None);
                }
                return Err(RigError::Protocol {
                    address: self.address.clone(),
                    message: format!(
                        "the rig speaks protocol version {found}; this host speaks version {}: update the rig's firmware (docs/rig-protocol.md)",
                        crate::wire::PROTOCOL_VERSION
                    ),
                });
            }
            Err(_) => return Ok(None),
        };
        if s.session.host != self.wire.session.host {
            return Ok(None);
        }
        let refusal = matches!(&s.frame.body, Body::Event { name, .. } if name == "refused");
        if refusal && !self.open {
            return Ok(Some(Admitted::Refusal(s.frame)));
        }
        if s.mac.is_err() {
            return Ok(None);
        }
        let rig_hello = matches!(
            s.frame.body,
            Body::Hello {
                role: Role::Rig,
                ..
            }
        );
        if !self.open && rig_hello && s.session.rig != 0 {
            // The rig's half of the session: every later frame names it.
            self.wire.session.rig = s.session.rig;
        }
        if s.session.rig != self.wire.session.rig {
            return Ok(None);
        }
        Ok(Some(Admitted::Frame(s.frame)))
    }

    /// Arms the rig (zeroing requested; with `reset`, a virtual rig resets
    /// its scene), retrying every 0.25 s for 5 s (both divided by the time
    /// scale; in lockstep every [`LOCKSTEP_GRACE_S`] for
    /// [`LOCKSTEP_GIVE_UP_S`] of wall clock).
    pub fn arm(&mut self, reset: Option<(u64, f64)>) -> Result<(), RigError> {
        let (every, give_up) = self.retry();
        let start = Instant::now();
        let mut next = start;
        loop {
            let now = Instant::now();
            if now - start > give_up {
                return Err(RigError::Timeout {
                    address: self.address.clone(),
                    what: "answer to ARM",
                    seconds: give_up.as_secs_f64() * self.time_scale,
                });
            }
            if now >= next {
                self.send(Body::Rearm {
                    zero: true,
                    reset_seed: reset.map(|r| r.0),
                    mass_g: reset.map(|r| r.1),
                })?;
                next = now + every;
            }
            if let Some(f) = self.recv_fresh(next.saturating_duration_since(Instant::now()))? {
                if matches!(&f.body, Body::Event { name, .. } if name == "armed") {
                    return Ok(());
                }
            }
        }
    }

    /// Sends a safe stop (best effort: the rig's own watchdog backs it up).
    pub fn safe_stop(&mut self, reason: &str) {
        let _ = self.send(Body::SafeStop {
            reason: reason.to_string(),
        });
    }
}

/// A line [`Session::admit`] lets through.
enum Admitted {
    /// A frame of the session (its sequence number still to be checked).
    Frame(Frame),
    /// The rig's refusal of this host (`EVENT refused`), outside the numbering.
    Refusal(Frame),
}

/// One row of `ticks.csv`: the state used (decoded), the network's force
/// inputs, the command sent (decoded), timing and counters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TickRow {
    pub tick: u64,
    /// 1 while zeroing (no network step; the command holds still, jaws open).
    pub zeroing: u8,
    /// 1 when a new state arrived since the previous tick.
    pub fresh: u8,
    /// Wall-clock lateness of the tick past its deadline (ms).
    pub late_ms: f64,
    pub state_seq: u64,
    pub state_ack: u64,
    pub rig_time_s: f64,
    pub gantry_x_mm: f64,
    pub gantry_y_mm: f64,
    pub gantry_z_mm: f64,
    pub p0_psi: f64,
    pub p1_psi: f64,
    pub p2_psi: f64,
    pub p3_psi: f64,
    pub samples: u32,
    pub object_x_mm: f64,
    pub object_y_mm: f64,
    pub object_z_mm: f64,
    /// Eq 12 forces given to the network (force units).
    pub force_1: f64,
    pub force_2: f64,
    pub force_3: f64,
    pub cmd_seq: u64,
    pub cmd_x_mm: f64,
    pub cmd_y_mm: f64,
    pub cmd_z_mm: f64,
    pub cmd_feed_mm_s: f64,
    pub cmd_closure_mm: f64,
    pub cmd_pad_psi: f64,
    pub cmd_flags: u32,
    /// The most active command neuron (0..8) after the step.
    pub phase: usize,
    /// Output of the grasp neuron N2.
    pub grasp: f64,
    /// Modulation activity of force neuron 1.
    pub mod_a_1: f64,
    pub frames_fresh: u64,
    pub frames_stale: u64,
    pub frames_duplicate: u64,
    pub frames_corrupt: u64,
    pub frames_lost: u64,
    pub deadline_misses: u64,
}

/// One grasp attempt (Fig. 6): from the grasp neuron rising through 1/2.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Attempt {
    pub attempt: u32,
    pub start_s: f64,
    /// Largest zeroed jaw-pad pressure during the attempt (psi, max over jaws).
    pub max_pressure_psi: f64,
    /// Largest commanded closure during the attempt (mm).
    pub max_closure_mm: f64,
}

/// `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RigSummary {
    /// Placed at the target (scored from the object pose); `null` where the
    /// rig cannot tell and no operator answered.
    pub success: Option<bool>,
    pub attempts: u32,
    pub ticks: u64,
    /// Ticks per second of rig time.
    pub rate_hz: f64,
    pub deadline_misses: u64,
    /// The rig's states that never arrived (sequence gaps).
    pub frames_dropped: u64,
    pub frames_corrupt: u64,
    pub frames_stale: u64,
    pub frames_duplicate: u64,
    /// `null`, or why the trial was aborted (watchdog, rig safe, Ctrl-C).
    pub aborted: Option<String>,
    /// For a watchdog abort: rig seconds from the last valid state to the abort.
    pub silent_s: Option<f64>,
    /// Rig time of the success (start of the settled window), s.
    pub time_to_success_s: Option<f64>,
    pub per_attempt: Vec<Attempt>,
    /// Pad zero (psi), from the zeroing ticks.
    pub zero_psi: [f64; 3],
    pub rig: String,
    pub rig_version: String,
    pub rig_events: Vec<String>,
    /// The rig's frames since the session opened (hello and arm included).
    pub session: SessionCounts,
}

/// Frame counts of a whole session.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SessionCounts {
    /// Newest sequence number received from the rig.
    pub newest: u64,
    pub fresh: u64,
    pub stale: u64,
    pub duplicate: u64,
    pub corrupt: u64,
    /// Sequence numbers up to `newest` that never arrived.
    pub lost: u64,
}

impl SessionCounts {
    fn of(t: &SeqTracker) -> SessionCounts {
        SessionCounts {
            newest: t.newest,
            fresh: t.fresh,
            stale: t.stale,
            duplicate: t.duplicate,
            corrupt: t.corrupt,
            lost: t.lost(),
        }
    }
}

/// A finished (or aborted) trial.
#[derive(Debug, Clone)]
pub struct TrialLog {
    pub rows: Vec<TickRow>,
    pub summary: RigSummary,
}

/// The rig's samples for the trial's scorer: the object pose where the rig
/// reports one (a virtual rig), the zeroed pad pressure as the attempts' load.
fn sample(t: f64, row: &TickRow, zero: &[f64; 3]) -> Sample {
    let pressure = [row.p1_psi, row.p2_psi, row.p3_psi]
        .iter()
        .zip(zero)
        .map(|(p, z)| p - z)
        .fold(f64::NEG_INFINITY, f64::max);
    Sample {
        time_s: t,
        phase: row.phase,
        grasp: row.grasp,
        load: pressure,
        closure_mm: row.cmd_closure_mm,
        object_m: row
            .object_x_mm
            .is_finite()
            .then(|| [row.object_x_mm, row.object_y_mm, row.object_z_mm].map(|v| v / 1000.0)),
        released: row.force_1 == 0.0 && row.force_2 == 0.0 && row.force_3 == 0.0,
    }
}

/// The latest state's numbers.
#[derive(Debug, Clone, Copy)]
struct StateSnap {
    seq: u64,
    ack: u64,
    rig_time_s: f64,
    reading: Reading,
    samples: u32,
    object_mm: Option<[f64; 3]>,
}

fn snap(f: &Frame) -> Option<(StateSnap, Status)> {
    match &f.body {
        Body::State {
            ack,
            rig_time_s,
            gantry_mm,
            pressure_psi,
            samples,
            status,
            object_mm,
        } => Some((
            StateSnap {
                seq: f.seq,
                ack: *ack,
                rig_time_s: *rig_time_s,
                reading: Reading {
                    gantry_mm: *gantry_mm,
                    pressure_psi: *pressure_psi,
                },
                samples: *samples,
                object_mm: *object_mm,
            },
            *status,
        )),
        _ => None,
    }
}

/// Runs one trial as `docs/rig-protocol.md` describes the host's side: arm
/// (and reset a virtual rig), zero the pads over `zero_ticks` (HOLD
/// commands), then tick at `tick_s` on absolute deadlines (receive, check the
/// watchdogs, step the network on the newest state, command, log, score)
/// until the object is placed (plus 0.5 s), the time limit, a watchdog abort
/// (no valid state for `state_timeout_s`), the rig going SAFE, or `stop`
/// (Ctrl-C). Always ends with a safe stop.
pub fn run_trial<L: Link>(
    session: &mut Session<L>,
    trial: &RigTrial,
    stop: &AtomicBool,
) -> Result<TrialLog, RigError> {
    run_trial_logged(session, trial, stop, None)
}

/// [`run_trial`], writing `live/ticks.csv` as it goes (flushed every
/// [`LIVE_FLUSH_TICKS`] ticks and on every event or abort) with the marker
/// `live/RUNNING` (see [`crate::live`]), so a host killed mid-trial leaves
/// its ticks. [`write_trial`] into the same folder replaces both.
pub fn run_trial_logged<L: Link>(
    session: &mut Session<L>,
    trial: &RigTrial,
    stop: &AtomicBool,
    live: Option<&Path>,
) -> Result<TrialLog, RigError> {
    let mut run = TrialRun::arm(session, trial)?;
    if let Some(dir) = live {
        let h = &trial.host;
        let about = format!(
            "tick_s = {}\ntime_scale = {}\nlockstep = {}\n",
            h.tick_s, h.time_scale, h.lockstep
        );
        run.live = Some(crate::live::LiveLog::start(dir, &about)?);
    }
    while run.clock.k < run.max_ticks {
        if run.host.lockstep {
            run.receive_lockstep()?;
        } else {
            run.receive()?;
        }
        let now = Instant::now();
        if run.watchdogs(now, stop) {
            break;
        }
        if !run.host.lockstep {
            run.clock.skip_late(now);
        }
        if run.tick(now)? == Step::Done {
            break;
        }
        run.clock.k += 1;
    }
    run.finish()
}

/// The live `ticks.csv` is flushed every this many ticks (0.24 s of rig time).
pub const LIVE_FLUSH_TICKS: u64 = 4;

/// The trial's absolute deadlines: tick `k` is due `k` periods after the
/// start. A late tick skips the deadlines it passed (each a miss) and is
/// never caught up.
struct Clock {
    start: Instant,
    /// One tick on the wall clock.
    period: Duration,
    /// The current tick.
    k: u64,
    /// Deadlines skipped so far.
    misses: u64,
}

impl Clock {
    fn deadline(&self) -> Instant {
        self.start + self.period.mul_f64(self.k as f64)
    }

    /// At `now`, skips the deadlines the current tick is late by.
    fn skip_late(&mut self, now: Instant) {
        let late = now - self.deadline();
        if late >= self.period {
            let skipped = (late.as_secs_f64() / self.period.as_secs_f64()).floor() as u64;
            self.misses += skipped;
            self.k += skipped;
        }
    }

    /// How late `now` is for the current tick (ms).
    fn late_ms(&self, now: Instant) -> f64 {
        (now - self.deadline()).as_secs_f64() * 1000.0
    }
}

/// The pads' zero: the mean of the pad pressures of the fresh states of the
/// zeroing ticks (jaws open, gantry still).
#[derive(Debug, Clone, Copy, Default)]
struct PadZero {
    sum_psi: [f64; 3],
    n: u32,
}

impl PadZero {
    fn add(&mut self, pads_psi: [f64; 3]) {
        for (z, p) in self.sum_psi.iter_mut().zip(pads_psi) {
            *z += p;
        }
        self.n += 1;
    }

    /// The mean (psi); `None` before any reading.
    fn mean(&self) -> Option<[f64; 3]> {
        (self.n > 0).then(|| self.sum_psi.map(|z| z / f64::from(self.n)))
    }
}

/// Whether the trial goes on after a tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Step {
    Next,
    Done,
}

/// What one tick used and sent: one row of `ticks.csv` with the controller's
/// state after it.
struct Tick {
    zeroing: bool,
    fresh: bool,
    late_ms: f64,
    state: StateSnap,
    forces: [f64; 3],
    cmd_seq: u64,
    out: CommandOut,
    flags: u32,
}

/// One trial in progress on a session: everything the host keeps between
/// ticks.
struct TrialRun<'a, L: Link> {
    session: &'a mut Session<L>,
    host: &'a HostParams,
    ctl: Controller,
    scorer: Scorer,
    jaw_travel_m: f64,
    /// The session's frame counts at the start (the logs count from them).
    rx0: SeqTracker,
    clock: Clock,
    zero_ticks: u64,
    max_ticks: u64,
    /// The newest state, whether it arrived since the last tick, and when
    /// the last valid one did.
    latest: Option<StateSnap>,
    fresh: bool,
    last_valid: Instant,
    zero: PadZero,
    /// Eq 12 with the pads' zero, from the first network tick on.
    mapper: Option<Mapper>,
    /// The sequence number of the trial's first command from a state.
    first_cmd: Option<u64>,
    /// The sequence number of the trial's latest command.
    last_cmd: Option<u64>,
    aborted: Option<String>,
    silent_s: Option<f64>,
    /// The tick that ends a placed trial (0.5 s after the success).
    done_at: Option<u64>,
    rows: Vec<TickRow>,
    /// In lockstep: the previous tick's command was answered by a state,
    /// the tick of the last valid state, and unanswered ticks in a row.
    answered: bool,
    last_valid_tick: u64,
    missed: u32,
    /// `ticks.csv` as it goes, when asked for.
    live: Option<crate::live::LiveLog>,
}

impl<'a, L: Link> TrialRun<'a, L> {
    /// Checks the trial, builds its controller and arms the rig (zeroing
    /// requested; with `reset`, a virtual rig resets its scene); the clock
    /// starts once the rig is armed.
    fn arm(session: &'a mut Session<L>, trial: &'a RigTrial) -> Result<Self, RigError> {
        trial.validate()?;
        let h = &trial.host;
        if session.lockstep_tick_s.map(f64::to_bits) != h.lockstep_tick_s().map(f64::to_bits) {
            return Err(RigError::Protocol {
                address: session.address.clone(),
                message: "the session was opened on another clock than the trial's \
                          (lockstep and tick_s)"
                    .into(),
            });
        }
        let scene = trial.scene_params()?;
        let ctl = trial.controller()?;
        session.arm(trial.reset.then_some((trial.seed, trial.mass_g)))?;
        let rx0 = session.rx.clone();
        let period = h.wall(h.tick_s);
        let zero_ticks = h.zero_ticks as u64;
        let scorer = Scorer::new(h.tick_s, scene.target_m, None, f64::NEG_INFINITY);
        let start = Instant::now();
        Ok(TrialRun {
            session,
            host: h,
            ctl,
            scorer,
            jaw_travel_m: scene.jaw_travel_m,
            rx0,
            clock: Clock {
                start,
                period,
                k: 0,
                misses: 0,
            },
            zero_ticks,
            max_ticks: zero_ticks + (h.max_time_s / h.tick_s).round() as u64,
            latest: None,
            fresh: false,
            last_valid: start,
            zero: PadZero::default(),
            mapper: None,
            first_cmd: None,
            last_cmd: None,
            aborted: None,
            silent_s: None,
            done_at: None,
            rows: Vec::new(),
            answered: false,
            last_valid_tick: 0,
            missed: 0,
            live: None,
        })
    }

    /// Receives the rig's frames until the current tick's deadline, keeping
    /// the newest state. A SAFE state answering one of this trial's commands,
    /// or a safe stop the rig sent of its own accord, aborts the trial
    /// (`"host: ..."` confirms a safe stop a host asked for, e.g. the
    /// previous trial's).
    fn receive(&mut self) -> Result<(), RigError> {
        let deadline = self.clock.deadline();
        loop {
            let now = Instant::now();
            if now >= deadline {
                return Ok(());
            }
            if let Some(f) = self.session.recv_fresh(deadline - now)? {
                self.on_frame(&f);
            }
        }
    }

    /// Keeps a state as the newest (a SAFE one answering this trial's
    /// commands aborts); a safe stop the rig sent of its own accord aborts.
    fn on_frame(&mut self, f: &Frame) {
        match (snap(f), &f.body) {
            (Some((s, status)), _) => {
                if status == Status::Safe && self.first_cmd.is_some_and(|c| s.ack >= c) {
                    self.aborted = Some("the rig went SAFE".into());
                }
                if self.last_cmd.is_some_and(|c| s.ack >= c) {
                    self.answered = true;
                }
                self.latest = Some(s);
                self.fresh = true;
                self.last_valid = Instant::now();
                self.last_valid_tick = self.clock.k;
            }
            (None, Body::SafeStop { reason }) if !reason.starts_with("host:") => {
                self.aborted = Some(format!("the rig went SAFE ({reason})"));
            }
            _ => {}
        }
    }

    /// In lockstep: waits for the state answering the previous tick's
    /// command (none before the first command), at most
    /// [`LOCKSTEP_GRACE_S`] of wall clock (one tick's period after a first
    /// unanswered one), then until the tick's wall-clock deadline (the pace
    /// of `--time-scale`; a late tick is not skipped). Whatever the wall
    /// clock does, the tick uses the same state.
    fn receive_lockstep(&mut self) -> Result<(), RigError> {
        if self.last_cmd.is_some() {
            let grace = if self.missed == 0 {
                Duration::from_secs_f64(LOCKSTEP_GRACE_S)
            } else {
                self.clock.period
            };
            let give_up = Instant::now() + grace;
            while !self.answered && self.aborted.is_none() {
                let now = Instant::now();
                if now >= give_up {
                    break;
                }
                if let Some(f) = self.session.recv_fresh(give_up - now)? {
                    self.on_frame(&f);
                }
            }
            self.missed = if self.answered { 0 } else { self.missed + 1 };
            self.answered = false;
        }
        let wait = self
            .clock
            .deadline()
            .saturating_duration_since(Instant::now());
        if !wait.is_zero() {
            std::thread::sleep(wait);
        }
        Ok(())
    }

    /// The host's watchdog (no valid state for `state_timeout_s`) and
    /// Ctrl-C at `now`; true when the trial is aborted, for either or for
    /// what [`TrialRun::receive`] saw.
    fn watchdogs(&mut self, now: Instant, stop: &AtomicBool) -> bool {
        let h = self.host;
        // In lockstep, silence is counted in ticks of rig time.
        let silent_s = if h.lockstep {
            (self.clock.k - self.last_valid_tick) as f64 * h.tick_s
        } else {
            (now - self.last_valid).as_secs_f64() * h.time_scale
        };
        if self.aborted.is_none() && silent_s > h.state_timeout_s {
            let s = silent_s;
            self.silent_s = Some(s);
            self.aborted = Some(format!(
                "watchdog: no valid state for {s:.3} s (limit {} s)",
                h.state_timeout_s
            ));
        }
        if self.aborted.is_none() && stop.load(Ordering::SeqCst) {
            self.aborted = Some("interrupted (Ctrl-C)".into());
        }
        self.aborted.is_some()
    }

    /// One tick at `now` on the newest state: a zeroing tick or a network
    /// step, the command, the log row and, after zeroing, the score. Before
    /// any state, a zeroing tick only asks for one with a HOLD command.
    fn tick(&mut self, now: Instant) -> Result<Step, RigError> {
        // In lockstep the wall clock is not part of the trial.
        let late_ms = if self.host.lockstep {
            0.0
        } else {
            self.clock.late_ms(now)
        };
        let zeroing = self.clock.k < self.zero_ticks;
        let Some(state) = self.latest else {
            if zeroing {
                let seq = self.session.send(Body::Command {
                    gantry_mm: [0.0, 0.0, 0.0],
                    feed_mm_s: 0.0,
                    closure_mm: 0.0,
                    pad_psi: self.host.pad_psi,
                    flags: FLAG_ZEROING,
                })?;
                self.last_cmd = Some(seq);
            }
            return Ok(Step::Next);
        };
        let fresh = std::mem::take(&mut self.fresh);
        let (forces, out, flags) = if zeroing {
            self.zero(&state, fresh)
        } else {
            self.step_network(&state)?
        };
        let cmd_seq = self.session.send(Body::Command {
            gantry_mm: out.gantry_mm,
            feed_mm_s: out.feed_mm_s,
            closure_mm: out.closure_mm,
            pad_psi: out.pad_psi,
            flags,
        })?;
        self.first_cmd.get_or_insert(cmd_seq);
        self.last_cmd = Some(cmd_seq);
        let row = self.row(&Tick {
            zeroing,
            fresh,
            late_ms,
            state,
            forces,
            cmd_seq,
            out,
            flags,
        });
        if !zeroing {
            self.score(&row);
        }
        if let Some(live) = &mut self.live {
            let event = self.session.events.len() != live.events_seen;
            live.events_seen = self.session.events.len();
            live.push(&row, event || row.tick.is_multiple_of(LIVE_FLUSH_TICKS))?;
        }
        self.rows.push(row);
        Ok(match self.done_at {
            Some(d) if self.clock.k >= d => Step::Done,
            _ => Step::Next,
        })
    }

    /// A zeroing tick: a fresh state's pad pressures go into the zero; the
    /// command holds the gantry where it is with the jaws open (HOLD), and
    /// the network gets no forces.
    fn zero(&mut self, s: &StateSnap, fresh: bool) -> ([f64; 3], CommandOut, u32) {
        if fresh {
            let p = s.reading.pressure_psi;
            self.zero.add([p[1], p[2], p[3]]);
        }
        let out = CommandOut {
            gantry_mm: s.reading.gantry_mm,
            feed_mm_s: self.host.feed_mm_s,
            closure_mm: 0.0,
            pad_psi: self.host.pad_psi,
        };
        ([0.0; 3], out, FLAG_ZEROING)
    }

    /// A network tick: Eq 12 on the zeroed pads, one network step, its
    /// command. The first one fixes the zero; without one it is an error.
    fn step_network(&mut self, s: &StateSnap) -> Result<([f64; 3], CommandOut, u32), RigError> {
        let mapper = match self.mapper.take() {
            Some(m) => m,
            None => {
                let zero = self.zero.mean().ok_or_else(|| RigError::Protocol {
                    address: self.session.address().to_string(),
                    message: "no state arrived while zeroing the pads".into(),
                })?;
                Mapper::new(self.host, zero, self.jaw_travel_m)
            }
        };
        let (f, out) = mapper.command(&mut self.ctl, &s.reading);
        self.mapper = Some(mapper);
        Ok((f, out, 0))
    }

    /// The tick's row of `ticks.csv`, frame counts since the trial started.
    fn row(&self, t: &Tick) -> TickRow {
        let s = &t.state;
        let o = s.object_mm.unwrap_or([f64::NAN; 3]);
        let (rx, rx0) = (&self.session.rx, &self.rx0);
        TickRow {
            tick: self.clock.k,
            zeroing: u8::from(t.zeroing),
            fresh: u8::from(t.fresh),
            late_ms: t.late_ms,
            state_seq: s.seq,
            state_ack: s.ack,
            rig_time_s: s.rig_time_s,
            gantry_x_mm: s.reading.gantry_mm[0],
            gantry_y_mm: s.reading.gantry_mm[1],
            gantry_z_mm: s.reading.gantry_mm[2],
            p0_psi: s.reading.pressure_psi[0],
            p1_psi: s.reading.pressure_psi[1],
            p2_psi: s.reading.pressure_psi[2],
            p3_psi: s.reading.pressure_psi[3],
            samples: s.samples,
            object_x_mm: o[0],
            object_y_mm: o[1],
            object_z_mm: o[2],
            force_1: t.forces[0],
            force_2: t.forces[1],
            force_3: t.forces[2],
            cmd_seq: t.cmd_seq,
            cmd_x_mm: t.out.gantry_mm[0],
            cmd_y_mm: t.out.gantry_mm[1],
            cmd_z_mm: t.out.gantry_mm[2],
            cmd_feed_mm_s: t.out.feed_mm_s,
            cmd_closure_mm: t.out.closure_mm,
            cmd_pad_psi: t.out.pad_psi,
            cmd_flags: t.flags,
            phase: self.ctl.phase(),
            grasp: self.ctl.phase_activity(2),
            mod_a_1: self.ctl.modulation()[0],
            frames_fresh: rx.fresh - rx0.fresh,
            frames_stale: rx.stale - rx0.stale,
            frames_duplicate: rx.duplicate - rx0.duplicate,
            frames_corrupt: rx.corrupt - rx0.corrupt,
            frames_lost: rx.lost().saturating_sub(rx0.lost()),
            deadline_misses: self.clock.misses,
        }
    }

    /// Scores a network tick (time from the end of zeroing); a success ends
    /// the trial 0.5 s later, so the log shows the object settled.
    fn score(&mut self, row: &TickRow) {
        let t = (row.tick - self.zero_ticks) as f64 * self.host.tick_s;
        self.scorer.sample(&sample(t, row, &self.zero_psi()));
        if self.scorer.success_at().is_some() && self.done_at.is_none() {
            self.done_at = Some(row.tick + (0.5 / self.host.tick_s).round() as u64);
        }
    }

    /// The pads' zero in use (zeros before the first network tick).
    fn zero_psi(&self) -> [f64; 3] {
        self.mapper.as_ref().map_or([0.0; 3], |m| m.zero_psi)
    }

    /// Ends the trial: a safe stop (with the abort's reason, if any) and the
    /// summary.
    fn finish(mut self) -> Result<TrialLog, RigError> {
        let elapsed = if self.host.lockstep {
            // Rig time: the same at any speed.
            match (self.rows.first(), self.rows.last()) {
                (Some(a), Some(b)) if self.rows.len() > 1 => {
                    (b.rig_time_s - a.rig_time_s) * self.rows.len() as f64
                        / (self.rows.len() - 1) as f64
                }
                _ => 0.0,
            }
        } else {
            self.clock.start.elapsed().as_secs_f64() * self.host.time_scale
        };
        self.session
            .safe_stop(self.aborted.as_deref().unwrap_or("trial done"));
        if let Some(live) = &mut self.live {
            live.flush()?;
        }
        let ticks = self.rows.len() as u64;
        let zero_psi = self.zero_psi();
        let (rx, rx0) = (&self.session.rx, &self.rx0);
        let sees_object = self.rows.iter().any(|r| r.object_x_mm.is_finite());
        let summary = RigSummary {
            success: sees_object.then_some(self.scorer.success_at().is_some()),
            attempts: self.scorer.attempts().len() as u32,
            ticks,
            rate_hz: if elapsed > 0.0 {
                ticks as f64 / elapsed
            } else {
                0.0
            },
            deadline_misses: self.clock.misses,
            frames_dropped: rx.lost().saturating_sub(rx0.lost()),
            frames_corrupt: rx.corrupt - rx0.corrupt,
            frames_stale: rx.stale - rx0.stale,
            frames_duplicate: rx.duplicate - rx0.duplicate,
            aborted: self.aborted,
            silent_s: self.silent_s,
            time_to_success_s: self.scorer.success_at(),
            per_attempt: self
                .scorer
                .attempts()
                .iter()
                .map(|a| Attempt {
                    attempt: a.attempt,
                    start_s: a.start_s,
                    max_pressure_psi: a.max_load,
                    max_closure_mm: a.max_closure_mm,
                })
                .collect(),
            zero_psi,
            rig: self.session.rig_name.clone(),
            rig_version: self.session.rig_version.clone(),
            rig_events: self
                .session
                .events
                .iter()
                .map(|(n, d)| format!("{n}: {d}"))
                .collect(),
            session: SessionCounts::of(&self.session.rx),
        };
        Ok(TrialLog {
            rows: self.rows,
            summary,
        })
    }
}

/// Files of a trial folder (while it runs, also [`crate::live::RUNNING`]).
pub const TRIAL_FILES: [&str; 3] = ["ticks.csv", "summary.json", "run.toml"];

#[derive(Serialize, Deserialize)]
struct RunFile {
    program: String,
    version: String,
    trial: RigTrial,
}

/// Writes `ticks.csv`, `summary.json` and `run.toml` (the trial as run,
/// read back by [`replay`]) into `dir`, each atomically, then removes the
/// marker `RUNNING` of a live log.
pub fn write_trial(dir: &Path, trial: &RigTrial, log: &TrialLog) -> Result<Vec<PathBuf>, RigError> {
    std::fs::create_dir_all(dir).map_err(|e| RigError::File {
        path: dir.to_path_buf(),
        message: e.to_string(),
    })?;
    let paths: Vec<PathBuf> = TRIAL_FILES.iter().map(|f| dir.join(f)).collect();
    report::files::write_csv_atomic(&paths[0], &log.rows)?;
    report::files::write_json_atomic(&paths[1], &log.summary)?;
    let run = RunFile {
        program: "snsgrasp".into(),
        version: env!("CARGO_PKG_VERSION").into(),
        trial: trial.clone(),
    };
    let text = toml::to_string(&run).map_err(|e| RigError::File {
        path: paths[2].clone(),
        message: e.to_string(),
    })?;
    report::files::write_atomic(&paths[2], text.as_bytes())?;
    // Last: the folder is finished.
    match std::fs::remove_file(dir.join(crate::live::RUNNING)) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
            return Err(RigError::File {
                path: dir.join(crate::live::RUNNING),
                message: e.to_string(),
            })
        }
        _ => {}
    }
    Ok(paths)
}

/// What [`replay`] found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReplayReport {
    /// Ticks compared (zeroing ticks included).
    pub ticks: usize,
    /// Ticks that stepped the network.
    pub network_ticks: usize,
}

/// The trial of a `run.toml`, validated.
pub(crate) fn read_run(path: &Path) -> Result<RigTrial, RigError> {
    let err = |message: String| RigError::File {
        path: path.to_path_buf(),
        message,
    };
    let text = std::fs::read_to_string(path).map_err(|e| err(e.to_string()))?;
    let run: RunFile = toml::from_str(&text).map_err(|e| err(e.to_string()))?;
    run.trial.validate()?;
    Ok(run.trial)
}

/// The rows of a `ticks.csv`; a bad row is an error naming it.
pub(crate) fn read_ticks(path: &Path) -> Result<Vec<TickRow>, RigError> {
    let err = |message: String| RigError::File {
        path: path.to_path_buf(),
        message,
    };
    let mut rd = csv::Reader::from_path(path).map_err(|e| err(e.to_string()))?;
    rd.deserialize::<TickRow>()
        .enumerate()
        .map(|(i, r)| r.map_err(|e| err(format!("row {}: {e}", i + 1))))
        .collect()
}

/// Feeds the states logged in `dir/ticks.csv` back through the controller
/// of `dir/run.toml` and checks every command and force, bit for bit.
/// The first difference is an error naming the tick, the column and both values.
pub fn replay(dir: &Path) -> Result<ReplayReport, RigError> {
    let trial = read_run(&dir.join("run.toml"))?;
    let ticks_path = dir.join("ticks.csv");
    let rows = read_ticks(&ticks_path)?;
    let scene = trial.scene_params()?;
    let mut ctl = trial.controller()?;
    let mut zero = PadZero::default();
    for r in rows.iter().filter(|r| r.zeroing == 1 && r.fresh == 1) {
        zero.add([r.p1_psi, r.p2_psi, r.p3_psi]);
    }
    let mapper = Mapper::new(
        &trial.host,
        zero.mean().unwrap_or([0.0; 3]),
        scene.jaw_travel_m,
    );
    let mut network_ticks = 0;
    for r in rows.iter().filter(|r| r.zeroing == 0) {
        let reading = Reading {
            gantry_mm: [r.gantry_x_mm, r.gantry_y_mm, r.gantry_z_mm],
            pressure_psi: [r.p0_psi, r.p1_psi, r.p2_psi, r.p3_psi],
        };
        let (f, out) = mapper.command(&mut ctl, &reading);
        let pairs = [
            ("force_1", f[0], r.force_1),
            ("force_2", f[1], r.force_2),
            ("force_3", f[2], r.force_3),
            ("cmd_x_mm", out.gantry_mm[0], r.cmd_x_mm),
            ("cmd_y_mm", out.gantry_mm[1], r.cmd_y_mm),
            ("cmd_z_mm", out.gantry_mm[2], r.cmd_z_mm),
            ("cmd_feed_mm_s", out.feed_mm_s, r.cmd_feed_mm_s),
            ("cmd_closure_mm", out.closure_mm, r.cmd_closure_mm),
            ("cmd_pad_psi", out.pad_psi, r.cmd_pad_psi),
        ];
        for (name, got, logged) in pairs {
            if got.to_bits() != logged.to_bits() {
                return Err(RigError::Replay {
                    path: ticks_path,
                    message: format!(
                        "tick {}: {name} replays as {got:?}, logged {logged:?}",
                        r.tick
                    ),
                });
            }
        }
        network_ticks += 1;
    }
    Ok(ReplayReport {
        ticks: rows.len(),
        network_ticks,
    })
}

/// Parses `--sns-dt`: `tick` (the default: the network advances one tick
/// per tick), a number of seconds, or a fraction such as `1/240`.
pub fn parse_sns_dt(s: &str) -> Result<f64, RigError> {
    let bad = || {
        RigError::param(
            "--sns-dt",
            s,
            "expected tick, SECONDS or N/M (e.g. 1/240), > 0",
        )
    };
    let v = if s == "tick" {
        return Ok(0.0);
    } else if let Some((a, b)) = s.split_once('/') {
        let (a, b): (f64, f64) = (
            a.trim().parse().map_err(|_| bad())?,
            b.trim().parse().map_err(|_| bad())?,
        );
        a / b
    } else {
        s.parse::<f64>().map_err(|_| bad())?
    };
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(bad())
    }
}

/// Applies `NAME=VALUE` to a host parameter ([`HOST_PARAM_NAMES`]) or, for
/// any other name, to the controller parameters.
pub fn apply_set(trial: &mut RigTrial, assignment: &str) -> Result<(), RigError> {
    let (name, value) = assignment
        .split_once('=')
        .ok_or_else(|| RigError::param("--set", assignment, "expected NAME=VALUE"))?;
    let name = name.trim();
    if HostParams::has(name) {
        let v: f64 = value
            .trim()
            .parse()
            .map_err(|_| RigError::param(&format!("--set {name}"), value, "not a number"))?;
        trial.host.set(name, v)
    } else {
        Ok(trial.params.set_assignment(assignment)?)
    }
}

/// Runs one trial on the rig at `address` (with `faults` injected on the
/// host's link when given, every frame authenticated with `key` when
/// given) and writes its folder `out`.
pub fn run_at(
    address: &crate::address::Address,
    faults: Option<crate::link::FaultParams>,
    key: Option<Key>,
    trial: &RigTrial,
    stop: &AtomicBool,
    out: &Path,
) -> Result<(RigSummary, Option<crate::link::FaultStats>), RigError> {
    trial.validate()?;
    let link = address.open_scaled(trial.host.time_scale)?;
    let (link, stats): (Box<dyn Link>, _) = match faults {
        Some(f) => {
            let l = crate::link::FaultLink::new(link, f, trial.host.time_scale);
            let s = l.stats();
            (Box::new(l), Some(s))
        }
        None => (link, None),
    };
    let mut session = Session::open_keyed(
        link,
        trial.host.time_scale,
        trial.host.lockstep_tick_s(),
        key,
    )?;
    let log = run_trial_logged(&mut session, trial, stop, Some(out))?;
    write_trial(out, trial, &log)?;
    let stats = stats.map(|s| s.lock().unwrap_or_else(|e| e.into_inner()).clone());
    if let Some(s) = &stats {
        report::files::write_json_atomic(&out.join("faults.json"), s)?;
    }
    Ok((log.summary, stats))
}
