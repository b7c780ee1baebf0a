//! What a pick-and-place trial's result is: success (the box rests released
//! at the target), the grasp attempts, and why a trial ended as it did
//! ([`Outcome`]). One [`Scorer`] serves the simulated trial and the rig: it
//! reads one [`Sample`] per control step and knows nothing of where the
//! samples come from (`docs/experiment.md`, "Success and attempts").
//!
//! Success: the box rests on the floor within [`SUCCESS_RADIUS_M`] (xy) of
//! the target, released, for [`SETTLE_S`] without a break (counted in
//! samples, `round(SETTLE_S / step)`); the success time is the first sample
//! of that window. An attempt: the grasp neuron's output above 1/2 for
//! [`MIN_ATTEMPT_S`], counted until success.

use serde::{Deserialize, Serialize};

use crate::network::PHASES;

/// Success radius around the target (m, xy).
pub const SUCCESS_RADIUS_M: f64 = 0.02;
/// How long the success conditions must hold (s).
pub const SETTLE_S: f64 = 0.25;
/// Largest summed jaw force of a released box (N).
pub const RELEASED_FORCE_N: f64 = 0.05;
/// Largest height of the box centre above its resting height (m).
pub const RESTING_TOLERANCE_M: f64 = 0.003;
/// A grasp attempt counts when the grasp neuron's output stays above 1/2 for
/// at least this long (s): shorter excursions (the phase flicker of the
/// network's first steps) are not attempts.
pub const MIN_ATTEMPT_S: f64 = 0.1;
/// A phase shorter than this (s) is flicker: phase bands, snapshots and the
/// outcome ignore it.
pub const MIN_PHASE_S: f64 = 0.05;
/// The box counts as lifted when its centre is this far (m) above its resting height.
pub const LIFTED_M: f64 = 0.005;
/// Index of the grasp neuron in [`PHASES`], whose output marks attempts.
pub const GRASP_PHASE: usize = 2;
/// Index of the release neuron in [`PHASES`].
pub const RELEASE_PHASE: usize = 6;

const _: () = assert!(matches!(PHASES[GRASP_PHASE].as_bytes(), b"n2_grasp"));
const _: () = assert!(matches!(PHASES[RELEASE_PHASE].as_bytes(), b"n6_release"));

/// Why a trial ended as it did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// Success: the box rests released within the radius of the target.
    Placed,
    /// The box left the grip: it was lifted and fell back to the floor
    /// before the release phase, away from the target (and was not placed later).
    Dropped,
    /// Still trying at the time limit: the box slipped at every lift-off (it
    /// never rose off the floor), or is still being carried.
    Timeout,
    /// The controller reached its release phase but the jaws still hold the box at the end.
    NotReleased,
    /// The box was released but rests farther than the success radius from the target.
    MissedTarget,
    /// The physics produced a non-finite observation; the trial stopped there.
    Diverged,
}

impl Outcome {
    /// Every outcome, in the order of the columns that count them.
    pub const ALL: [Outcome; 6] = [
        Outcome::Placed,
        Outcome::Dropped,
        Outcome::Timeout,
        Outcome::NotReleased,
        Outcome::MissedTarget,
        Outcome::Diverged,
    ];

    /// The name used in files (`placed`, `not_released`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Placed => "placed",
            Outcome::Dropped => "dropped",
            Outcome::Timeout => "timeout",
            Outcome::NotReleased => "not_released",
            Outcome::MissedTarget => "missed_target",
            Outcome::Diverged => "diverged",
        }
    }
}

impl std::fmt::Display for Outcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Outcome {
    type Err = String;
    fn from_str(s: &str) -> Result<Outcome, String> {
        Outcome::ALL
            .into_iter()
            .find(|o| o.name() == s)
            .ok_or_else(|| format!("{s:?} is not an outcome"))
    }
}

/// What the scorer reads at one control step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Time of the sample (s).
    pub time_s: f64,
    /// The controller's phase (index into [`PHASES`]) after the step.
    pub phase: usize,
    /// Output of the grasp neuron after the step.
    pub grasp: f64,
    /// The grip load the attempts record as their maximum: the summed jaw
    /// force in simulation (N), the largest zeroed pad pressure on a rig (psi).
    pub load: f64,
    /// Commanded closure (mm of jaw travel).
    pub closure_mm: f64,
    /// Box centre (x, y in the gantry frame, z height; m), `None` where the
    /// rig cannot see the box (then there is no success and no outcome).
    pub object_m: Option<[f64; 3]>,
    /// The jaws hold nothing (the caller's test: physics force below
    /// [`RELEASED_FORCE_N`], or every sensed force zero).
    pub released: bool,
}

/// One grasp attempt (Fig. 6): from the grasp neuron rising through 1/2 to
/// the next attempt (or the end of the trial).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Attempt {
    /// One-based attempt number.
    pub attempt: u32,
    /// Time the grasp neuron rose through 1/2 (s).
    pub start_s: f64,
    /// Largest [`Sample::load`] during the attempt.
    pub max_load: f64,
    /// Largest commanded closure during the attempt (mm).
    pub max_closure_mm: f64,
}

/// A finished trial's score.
#[derive(Debug, Clone, PartialEq)]
pub struct Score {
    pub outcome: Outcome,
    /// Start of the settled window of the success (s), `None` without success.
    pub success_at_s: Option<f64>,
    pub attempts: Vec<Attempt>,
}

/// Scores a trial from one [`Sample`] per control step.
#[derive(Debug, Clone)]
pub struct Scorer {
    target_m: [f64; 2],
    load_floor: f64,
    rest_z_m: Option<f64>,
    settle_samples: usize,
    min_attempt_samples: usize,
    min_phase_samples: usize,
    // Success: consecutive samples at rest, since when, and the success time.
    ok_run: usize,
    ok_since: Option<f64>,
    success_at: Option<f64>,
    // Attempts: samples the grasp neuron has been above 1/2, the attempt
    // that is not yet long enough, the attempts and the one running.
    grasp_run: usize,
    candidate: Option<Attempt>,
    attempts: Vec<Attempt>,
    current: Option<usize>,
    // Outcome: the debounced phase, and what the box did.
    phase_run: usize,
    last_phase: usize,
    stable_phase: usize,
    reached_release: bool,
    lifted: bool,
    dropped: bool,
    last: Option<Sample>,
}

impl Scorer {
    /// A scorer for samples `step_s` apart (s), the box's target (m, xy in
    /// the gantry frame) and its resting height (m; `None`: the height of the
    /// first sample that sees the box). An attempt's max load starts at
    /// `load_floor`: 0 for forces, which are never negative, and
    /// `f64::NEG_INFINITY` for zeroed pressures, which can be.
    pub fn new(step_s: f64, target_m: [f64; 2], rest_z_m: Option<f64>, load_floor: f64) -> Scorer {
        let samples = |s: f64| (s / step_s).round() as usize;
        Scorer {
            target_m,
            load_floor,
            rest_z_m,
            settle_samples: samples(SETTLE_S),
            min_attempt_samples: samples(MIN_ATTEMPT_S).max(1),
            min_phase_samples: samples(MIN_PHASE_S),
            ok_run: 0,
            ok_since: None,
            success_at: None,
            grasp_run: 0,
            candidate: None,
            attempts: Vec::new(),
            current: None,
            phase_run: 0,
            last_phase: usize::MAX,
            stable_phase: 0,
            reached_release: false,
            lifted: false,
            dropped: false,
            last: None,
        }
    }

    /// Reads one control step.
    pub fn sample(&mut self, s: &Sample) {
        self.phase(s.phase);
        self.attempt(s);
        if let Some(o) = s.object_m {
            self.placement(s.time_s, o, s.released);
        }
        self.last = Some(*s);
    }

    /// The start of the settled window of the success (s), once there is one.
    pub fn success_at(&self) -> Option<f64> {
        self.success_at
    }

    /// The attempts counted so far.
    pub fn attempts(&self) -> &[Attempt] {
        &self.attempts
    }

    /// The score after the last sample; `diverged` when the trial stopped on
    /// a non-finite physics reading.
    pub fn finish(self, diverged: bool) -> Score {
        let object = self.last.and_then(|s| s.object_m);
        let final_distance_m = object.map_or(f64::NAN, |o| distance_xy(o, self.target_m));
        let released = self.last.is_none_or(|s| s.released);
        let outcome = if diverged {
            Outcome::Diverged
        } else if self.success_at.is_some() {
            Outcome::Placed
        } else if self.reached_release && !released {
            Outcome::NotReleased
        } else if self.reached_release && final_distance_m >= SUCCESS_RADIUS_M {
            Outcome::MissedTarget
        } else if self.dropped {
            Outcome::Dropped
        } else {
            Outcome::Timeout
        };
        Score {
            outcome,
            success_at_s: self.success_at,
            attempts: self.attempts,
        }
    }

    /// Debounces the phase: a phase counts once it has lasted [`MIN_PHASE_S`].
    fn phase(&mut self, phase: usize) {
        self.phase_run = if phase == self.last_phase {
            self.phase_run + 1
        } else {
            1
        };
        self.last_phase = phase;
        if self.phase_run >= self.min_phase_samples {
            self.stable_phase = phase;
            self.reached_release |= phase == RELEASE_PHASE;
        }
    }

    /// Counts an attempt once the grasp neuron has been above 1/2 for
    /// [`MIN_ATTEMPT_S`], and keeps the running attempt's maxima.
    fn attempt(&mut self, s: &Sample) {
        if s.grasp > 0.5 {
            self.grasp_run += 1;
            if self.grasp_run == 1 {
                self.current = None;
                self.candidate = Some(Attempt {
                    attempt: self.attempts.len() as u32 + 1,
                    start_s: s.time_s,
                    max_load: self.load_floor,
                    max_closure_mm: 0.0,
                });
            }
            if self.grasp_run == self.min_attempt_samples && self.success_at.is_none() {
                if let Some(c) = self.candidate.take() {
                    self.attempts.push(c);
                    self.current = Some(self.attempts.len() - 1);
                }
            }
        } else {
            self.grasp_run = 0;
        }
        let running = self.current.and_then(|i| self.attempts.get_mut(i));
        for a in self.candidate.iter_mut().chain(running) {
            a.max_load = a.max_load.max(s.load);
            a.max_closure_mm = a.max_closure_mm.max(s.closure_mm);
        }
    }

    /// Tracks lifts and drops, and the settled rest at the target.
    fn placement(&mut self, time_s: f64, o: [f64; 3], released: bool) {
        let rest_z = *self.rest_z_m.get_or_insert(o[2]);
        let dist = distance_xy(o, self.target_m);
        let on_floor = (o[2] - rest_z).abs() < RESTING_TOLERANCE_M;
        if o[2] > rest_z + LIFTED_M {
            self.lifted = true;
        } else if self.lifted && on_floor {
            self.lifted = false;
            self.dropped |= self.stable_phase < RELEASE_PHASE && dist > SUCCESS_RADIUS_M;
        }
        if dist < SUCCESS_RADIUS_M && on_floor && released {
            self.ok_since.get_or_insert(time_s);
            self.ok_run += 1;
        } else {
            self.ok_since = None;
            self.ok_run = 0;
        }
        if self.success_at.is_none() && self.ok_run >= self.settle_samples {
            self.success_at = self.ok_since;
        }
    }
}

/// Distance in the horizontal plane from the box centre `o` to `target` (m).
pub fn distance_xy(o: [f64; 3], target: [f64; 2]) -> f64 {
    ((o[0] - target[0]).powi(2) + (o[1] - target[1]).powi(2)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 1.0 / 240.0;

    fn at_rest(t: f64, object_m: [f64; 3]) -> Sample {
        Sample {
            time_s: t,
            phase: 7,
            grasp: 0.0,
            load: 0.0,
            closure_mm: 0.0,
            object_m: Some(object_m),
            released: true,
        }
    }

    #[test]
    fn success_needs_the_settle_window_and_starts_at_its_first_sample() {
        // round(0.25 * 240) = 60 samples at rest: success at the 60th, dated at the 1st.
        let mut s = Scorer::new(DT, [0.1, 0.0], Some(0.05), 0.0);
        for i in 0..59 {
            s.sample(&at_rest(f64::from(i) * DT, [0.1, 0.0, 0.05]));
        }
        assert_eq!(s.success_at(), None);
        s.sample(&at_rest(59.0 * DT, [0.1, 0.0, 0.05]));
        assert_eq!(s.success_at(), Some(0.0));
        assert_eq!(s.finish(false).outcome, Outcome::Placed);
    }

    #[test]
    fn a_break_in_the_rest_restarts_the_window() {
        let mut s = Scorer::new(DT, [0.0, 0.0], Some(0.05), 0.0);
        for i in 0..110 {
            // 2.5 cm away at sample 50: outside the radius.
            let x = if i == 50 { 0.025 } else { 0.0 };
            s.sample(&at_rest(f64::from(i) * DT, [x, 0.0, 0.05]));
        }
        assert_eq!(
            s.success_at(),
            None,
            "only 59 samples at rest since the break"
        );
        s.sample(&at_rest(110.0 * DT, [0.0, 0.0, 0.05]));
        assert_eq!(s.success_at(), Some(51.0 * DT));
    }

    #[test]
    fn attempts_count_only_after_min_attempt_and_until_success() {
        // 0.1 s = 24 samples above 1/2 make an attempt; 23 do not.
        let mut s = Scorer::new(DT, [1.0, 0.0], Some(0.05), 0.0);
        let mut t = 0.0;
        let mut run = |s: &mut Scorer, grasp: f64, n: usize, load: f64| {
            for _ in 0..n {
                s.sample(&Sample {
                    grasp,
                    load,
                    closure_mm: 3.0,
                    ..at_rest(t, [0.0, 0.0, 0.05])
                });
                t += DT;
            }
        };
        run(&mut s, 0.9, 23, 1.0);
        run(&mut s, 0.0, 5, 0.0);
        assert!(s.attempts().is_empty());
        run(&mut s, 0.9, 24, 2.0);
        run(&mut s, 0.0, 5, 7.0);
        let a = s.attempts();
        assert_eq!(a.len(), 1);
        assert_eq!(a[0].attempt, 1);
        // The running attempt keeps its maxima after the grasp neuron falls.
        assert_eq!(a[0].max_load, 7.0);
        assert_eq!(a[0].max_closure_mm, 3.0);
        assert_eq!(s.finish(false).outcome, Outcome::Timeout);
    }

    #[test]
    fn a_lift_that_falls_back_away_from_the_target_is_a_drop() {
        let mut s = Scorer::new(DT, [1.0, 0.0], Some(0.05), 0.0);
        let mut t = 0.0;
        for z in [0.05, 0.06, 0.08, 0.05, 0.05] {
            s.sample(&Sample {
                phase: 3,
                released: false,
                ..at_rest(t, [0.0, 0.0, z])
            });
            t += DT;
        }
        assert_eq!(s.finish(false).outcome, Outcome::Dropped);
    }

    #[test]
    fn release_phase_with_a_held_box_is_not_released_and_diverged_wins() {
        let mut s = Scorer::new(DT, [0.0, 0.0], Some(0.05), 0.0);
        for i in 0..30 {
            s.sample(&Sample {
                phase: RELEASE_PHASE,
                released: false,
                ..at_rest(f64::from(i) * DT, [0.0, 0.0, 0.05])
            });
        }
        let held = s.clone();
        assert_eq!(held.finish(false).outcome, Outcome::NotReleased);
        assert_eq!(s.finish(true).outcome, Outcome::Diverged);
    }

    #[test]
    fn without_a_view_of_the_box_there_is_no_success() {
        let mut s = Scorer::new(0.06, [0.0, 0.0], None, f64::NEG_INFINITY);
        for i in 0..100 {
            s.sample(&Sample {
                object_m: None,
                ..at_rest(f64::from(i) * 0.06, [0.0; 3])
            });
        }
        let score = s.finish(false);
        assert_eq!(score.success_at_s, None);
        assert_eq!(score.outcome, Outcome::Timeout);
    }

    #[test]
    fn outcome_names_round_trip() {
        for o in Outcome::ALL {
            assert_eq!(o.name().parse::<Outcome>(), Ok(o));
        }
        assert!("lost".parse::<Outcome>().is_err());
    }
}
