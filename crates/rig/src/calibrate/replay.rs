//! One logged run replayed open-loop through a candidate model: the scene
//! is reset as the run's was (its seed and mass), the logged commands are
//! applied at the logged rig times (each held until the next), the physics
//! steps at its own 1/240 s, and the rig's observation is sampled at each
//! logged state's rig time as the virtual rig samples it (the servo, the
//! closure muscle's lag and the pad sensors of `crate::virtual_rig`), with
//! the sensor noise off so the replay is deterministic.
//!
//! The residual compares what the rig logged with what the replay predicts,
//! channel by channel, each divided by its scale ([`CHANNELS`]).

use std::collections::VecDeque;

use grasper::{Command, Env};

use scene::SceneParams;

use super::runs::LoggedRun;
use crate::error::RigError;
use crate::runner::{TickRow, FLAG_ZEROING};
use crate::virtual_rig::{physics_of, sensor_reading, servo_accel_mm_s2, servo_axis_step};

/// A group of observed numbers compared as one channel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Channel {
    pub name: &'static str,
    /// How many numbers of a row it holds (its columns in [`Observed`]).
    pub width: usize,
    /// The residual's unit: a difference of this size counts 1.
    pub scale: f64,
    pub unit: &'static str,
}

/// The channels and their scales: about the smallest mismatch worth
/// fitting away in each (a gantry off by half a millimetre, the muscle by
/// 0.05 psi, about 0.4 % of its 13.5 psi, a pad by 0.002 psi, the
/// sensor's noise in one sample and about a tenth of the pressure of a
/// grip, the object by a millimetre).
pub const CHANNELS: [Channel; 4] = [
    Channel {
        name: "gantry",
        width: 3,
        scale: 0.5,
        unit: "mm",
    },
    Channel {
        name: "muscle",
        width: 1,
        scale: 0.05,
        unit: "psi",
    },
    Channel {
        name: "pads",
        width: 3,
        scale: 0.002,
        unit: "psi",
    },
    Channel {
        name: "object",
        width: 3,
        scale: 1.0,
        unit: "mm",
    },
];

/// Numbers per row: gantry x, y, z (mm), muscle (psi), pads 1-3 (psi),
/// object x, y, z (mm).
pub const WIDTH: usize = 10;
/// One row's observation.
pub type Observed = [f64; WIDTH];

/// The logged observation of a row (object NaN where the rig reports none).
pub fn logged(r: &TickRow) -> Observed {
    [
        r.gantry_x_mm,
        r.gantry_y_mm,
        r.gantry_z_mm,
        r.p0_psi,
        r.p1_psi,
        r.p2_psi,
        r.p3_psi,
        r.object_x_mm,
        r.object_y_mm,
        r.object_z_mm,
    ]
}

/// The rig as the replay simulates it.
struct Plant {
    env: Env,
    model: SceneParams,
    offsets_psi: [f64; 3],
    servo_mm: [f64; 3],
    servo_v_mm_s: [f64; 3],
    target_mm: [f64; 3],
    feed_mm_s: f64,
    closure_target_mm: f64,
    closure_mm: f64,
    pad_psi: f64,
    steps: u64,
    gantry_mm: [f64; 3],
    object_mm: [f64; 3],
    /// The newest sensor samples (muscle, pads), newest last.
    samples: VecDeque<[f64; 4]>,
    diverged: bool,
}

/// Samples kept for a state's mean (a state averages the samples since the
/// previous one: 14 or 15 at 60 ms ticks).
const KEEP_SAMPLES: usize = 256;

impl Plant {
    fn new(model: &SceneParams, run: &LoggedRun) -> Result<Plant, RigError> {
        // As the virtual rig: the servo and the lag are applied here, not by the physics.
        let mut env = Env::new(physics_of(model))?;
        let obs = env.reset(run.trial.seed);
        let first_pad = run
            .rows
            .iter()
            .find(|r| r.zeroing == 1)
            .map_or(model.pressure_psi, |r| r.cmd_pad_psi);
        let gantry_mm = obs.gantry_m.map(|v| 1000.0 * v);
        Ok(Plant {
            env,
            model: model.clone(),
            // The host's zero is the pad at rest: the offset over the pad pressure.
            offsets_psi: run.zero_psi.map(|z| z - first_pad),
            servo_mm: gantry_mm,
            servo_v_mm_s: [0.0; 3],
            target_mm: gantry_mm,
            feed_mm_s: 0.0,
            closure_target_mm: 0.0,
            closure_mm: 0.0,
            pad_psi: first_pad,
            steps: 0,
            gantry_mm,
            object_mm: obs.object_position_m.map(|v| 1000.0 * v),
            samples: VecDeque::with_capacity(KEEP_SAMPLES),
            diverged: false,
        })
    }

    /// A command as the virtual rig applies it (HOLD keeps the gantry where
    /// it is and opens the jaws; feed and closure capped to the rig's).
    fn apply(&mut self, r: &TickRow) {
        self.pad_psi = r.cmd_pad_psi;
        if r.cmd_flags & FLAG_ZEROING != 0 {
            self.target_mm = self.servo_mm;
            self.servo_v_mm_s = [0.0; 3];
            self.closure_target_mm = 0.0;
        } else {
            self.target_mm = [r.cmd_x_mm, r.cmd_y_mm, r.cmd_z_mm];
            self.feed_mm_s = r
                .cmd_feed_mm_s
                .clamp(0.0, 1000.0 * self.model.gantry_max_speed_m_s);
            let travel = 1000.0 * self.model.jaw_travel_m;
            self.closure_target_mm = r.cmd_closure_mm.clamp(0.0, travel);
        }
    }

    /// One physics step as the virtual rig's: servo, closure lag, scene,
    /// one noise-free sample.
    fn step(&mut self) {
        let dt = self.model.dt_s;
        let accel = servo_accel_mm_s2(&self.model);
        for i in 0..3 {
            (self.servo_mm[i], self.servo_v_mm_s[i]) = servo_axis_step(
                self.servo_mm[i],
                self.servo_v_mm_s[i],
                self.target_mm[i],
                self.feed_mm_s,
                accel,
                dt,
            );
        }
        let (x, target) = (self.closure_mm, self.closure_target_mm);
        self.closure_mm = scene::lag_step(x, target, self.model.muscle_tau_toward_s(x, target), dt);
        let obs = self.env.step(&Command {
            gantry_m: self.servo_mm.map(|v| v / 1000.0),
            closure_m: self.closure_mm / 1000.0,
        });
        self.steps += 1;
        self.diverged |= obs.diverged;
        self.gantry_mm = obs.sensed_gantry_m.map(|v| 1000.0 * v);
        self.object_mm = obs.object_position_m.map(|v| 1000.0 * v);
        if self.samples.len() == KEEP_SAMPLES {
            self.samples.pop_front();
        }
        self.samples.push_back(sensor_reading(
            &self.model,
            self.closure_mm,
            self.pad_psi,
            self.offsets_psi,
            obs.jaw_contact_forces_n,
        ));
    }

    /// Steps to rig time `t` (s), whole physics steps.
    fn advance_to(&mut self, t: f64) {
        let end = (t / self.model.dt_s).round() as u64;
        while self.steps < end && !self.diverged {
            self.step();
        }
    }

    /// The state the rig sends now: gantry and object as they are, the
    /// pressures the mean of the newest `samples` samples.
    fn observe(&self, samples: u32) -> Observed {
        let n = (samples as usize).clamp(1, self.samples.len().max(1));
        let mut p = [0.0; 4];
        for s in self.samples.iter().rev().take(n) {
            for (a, v) in p.iter_mut().zip(s) {
                *a += v;
            }
        }
        let k = self.samples.len().min(n).max(1) as f64;
        let p = p.map(|a| a / k);
        let (g, o) = (self.gantry_mm, self.object_mm);
        [g[0], g[1], g[2], p[0], p[1], p[2], p[3], o[0], o[1], o[2]]
    }
}

/// The replay's observation at every logged row (a row whose state is not
/// fresh repeats the previous prediction, as the log repeats the state).
/// A command takes effect at its state's rig time; one sent on a stale
/// state (a wall-clock host that got no new state that tick), a tick
/// after the previous command. Non-finite where the physics diverged.
pub fn simulate(model: &SceneParams, run: &LoggedRun) -> Result<Vec<Observed>, RigError> {
    let mut plant = Plant::new(model, run)?;
    let tick = run.trial.host.tick_s;
    let mut out: Vec<Observed> = Vec::with_capacity(run.rows.len());
    let mut applied_at = 0.0_f64;
    for r in &run.rows {
        let at = if r.fresh == 1 || out.is_empty() {
            r.rig_time_s
        } else {
            applied_at + tick
        };
        if r.fresh == 1 || out.is_empty() {
            plant.advance_to(r.rig_time_s);
            out.push(plant.observe(r.samples));
        } else {
            let prev = out[out.len() - 1];
            out.push(prev);
        }
        plant.advance_to(at.max(applied_at));
        plant.apply(r);
        applied_at = at.max(applied_at);
        if plant.diverged {
            if let Some(o) = out.last_mut() {
                *o = [f64::NAN; WIDTH];
            }
        }
    }
    Ok(out)
}

/// The normalised residual of one run: per fresh row and channel number,
/// (predicted - logged) / scale, `None` where the rig logged nothing (an
/// object the rig does not report). A diverged replay counts as a large
/// mismatch (1e3 per number) rather than failing the fit.
pub fn residuals(run: &LoggedRun, predicted: &[Observed]) -> Vec<Option<f64>> {
    let mut out = Vec::with_capacity(run.rows.len() * WIDTH);
    for (r, p) in run.rows.iter().zip(predicted) {
        if r.fresh != 1 {
            continue;
        }
        let l = logged(r);
        let mut col = 0;
        for ch in &CHANNELS {
            for _ in 0..ch.width {
                out.push(if l[col].is_finite() {
                    let d = (p[col] - l[col]) / ch.scale;
                    Some(if d.is_finite() { d } else { 1e3 })
                } else {
                    None
                });
                col += 1;
            }
        }
    }
    out
}

/// The channel of column `col` of a row.
pub fn channel_of(col: usize) -> usize {
    let mut end = 0;
    for (i, ch) in CHANNELS.iter().enumerate() {
        end += ch.width;
        if col < end {
            return i;
        }
    }
    CHANNELS.len() - 1
}

/// The Huber loss at 1 (in scale units), doubled so that it is r^2 for a
/// small residual: quadratic (efficient) for residuals of the noise's
/// size, linear for the few large ones a discrete event makes (a slip one
/// tick earlier in the replay than on the rig), so those cannot outweigh
/// the rest of the log.
pub fn huber(r: f64) -> f64 {
    let a = r.abs();
    if a <= 1.0 {
        r * r
    } else {
        2.0 * a - 1.0
    }
}

/// The weight of residual `r` in the Gauss-Newton curvature of the Huber
/// loss (iteratively reweighted least squares): 1 inside, 1/|r| outside.
pub fn huber_weight(r: f64) -> f64 {
    let a = r.abs();
    if a <= 1.0 {
        1.0
    } else {
        1.0 / a
    }
}

/// Per channel: the sum of Huber losses, the sum of squares and the count.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ChannelSums {
    pub huber: f64,
    pub squares: f64,
    pub n: usize,
}

/// The per-channel sums of a run's residuals.
pub fn channel_sums(res: &[Option<f64>]) -> [ChannelSums; 4] {
    let mut s = [ChannelSums::default(); 4];
    for (i, r) in res.iter().enumerate() {
        if let Some(r) = r {
            let c = &mut s[channel_of(i % WIDTH)];
            c.huber += huber(*r);
            c.squares += r * r;
            c.n += 1;
        }
    }
    s
}
