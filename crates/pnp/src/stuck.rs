//! The paper's Fig. 7 failure as a cause of a trial's outcome: the jaws
//! stuck on the object's top during a re-attempt (docs/experiment.md,
//! "Stuck on top"). Detected from the physics alone, so one detector
//! serves the simulated trial (`lab`) and the virtual rig (`rig`): after
//! the pads have once gripped the box (the summed radial contact force
//! reached [`GRIPPED_N`]: a first attempt), the grasper pushes the box onto
//! the floor by more than [`TOP_PUSH_N`] while the radial force stays below
//! [`GRIPPED_N`], for [`STUCK_S`] without a break. A pad pushing down on the
//! box without squeezing it is a pad on its top: the pads sense radial
//! force only, so they report nearly nothing there. A grasper that gets
//! off the top and grips the box again (the radial force at [`GRIPPED_N`]
//! or more for [`STUCK_S`] without a break) was not stuck there: the
//! detection is cleared, and a later push without a grip is detected
//! afresh. So a failed trial counts as stuck on top when its last grasp
//! ended on the top (the touch controller's backed-off presses, followed
//! by a grip that slipped, are slips).

/// Summed radial pad force (N) that counts as a grip: the controller's
/// contact threshold (`contact_threshold_n`, 0.5 N).
pub const GRIPPED_N: f64 = 0.5;
/// Push of the box onto the floor beyond its weight (N) that counts as the
/// grasper pressing on its top.
pub const TOP_PUSH_N: f64 = 1.0;
/// How long the push without a grip must last (s).
pub const STUCK_S: f64 = 0.25;

/// The detector: feed it every physics step (or every rig state).
#[derive(Debug, Clone, PartialEq)]
pub struct StuckOnTop {
    need: usize,
    gripped: bool,
    run: usize,
    /// Samples in a row with a grip.
    grip_run: usize,
    since_s: f64,
    at_s: Option<f64>,
}

impl StuckOnTop {
    /// A detector for samples `step_s` apart (s).
    pub fn new(step_s: f64) -> StuckOnTop {
        StuckOnTop {
            need: ((STUCK_S / step_s).round() as usize).max(1),
            gripped: false,
            run: 0,
            grip_run: 0,
            since_s: 0.0,
            at_s: None,
        }
    }

    /// Reads one sample: its time (s), the summed radial pad force on the
    /// box (N, physics truth) and the push of the box onto the floor (N,
    /// `Observation::floor_push_n`).
    pub fn sample(&mut self, time_s: f64, radial_n: f64, floor_push_n: f64) {
        if radial_n >= GRIPPED_N {
            self.gripped = true;
            self.run = 0;
            self.grip_run += 1;
            if self.grip_run >= self.need {
                self.at_s = None;
            }
            return;
        }
        self.grip_run = 0;
        if self.gripped && floor_push_n > TOP_PUSH_N {
            if self.run == 0 {
                self.since_s = time_s;
            }
            self.run += 1;
            if self.run >= self.need && self.at_s.is_none() {
                self.at_s = Some(self.since_s);
            }
        } else {
            self.run = 0;
        }
    }

    /// When the jaws were first found stuck on top (s, the start of the
    /// window), `None` if never.
    pub fn at_s(&self) -> Option<f64> {
        self.at_s
    }

    /// Whether the jaws were found stuck on top.
    pub fn stuck(&self) -> bool {
        self.at_s.is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 1.0 / 240.0;

    #[test]
    fn a_push_without_a_grip_counts_only_after_a_grip_and_for_the_whole_window() {
        let mut d = StuckOnTop::new(DT);
        // A push before any grip (the first descent) is not a re-attempt.
        for i in 0..100 {
            d.sample(f64::from(i) * DT, 0.0, 5.0);
        }
        assert!(!d.stuck());
        d.sample(100.0 * DT, 3.0, 0.0);
        // 59 samples of push (< 0.25 s), a break, then 60.
        for i in 0..59 {
            d.sample(f64::from(101 + i) * DT, 0.1, 5.0);
        }
        d.sample(160.0 * DT, 0.1, 0.0);
        assert!(!d.stuck());
        for i in 0..60 {
            d.sample(f64::from(161 + i) * DT, 0.1, 5.0);
        }
        assert_eq!(d.at_s(), Some(161.0 * DT));
        // A grip of 59 samples (< 0.25 s) leaves it; one of 60 clears it.
        for i in 0..59 {
            d.sample(f64::from(221 + i) * DT, 3.0, 0.0);
        }
        assert_eq!(d.at_s(), Some(161.0 * DT));
        d.sample(280.0 * DT, 0.0, 0.0);
        for i in 0..60 {
            d.sample(f64::from(281 + i) * DT, 3.0, 0.0);
        }
        assert!(!d.stuck());
        // Stuck again afterwards: detected afresh.
        for i in 0..60 {
            d.sample(f64::from(341 + i) * DT, 0.1, 5.0);
        }
        assert_eq!(d.at_s(), Some(341.0 * DT));
    }
}
