//! The soft grasper's vertical give (`grasper_z_yield_m`, docs/scene.md,
//! "The Fig. 7 preset"): between the gantry carriage and the jaws sits the
//! soft body of the grasper. While the vertical axis is stalled on the box
//! (the jaws pressed on something), the carriage, whose position the gantry
//! sensor reports (a stepper's counts), still moves on toward its
//! set-point by up to the body's give; once the stall ends the body
//! extends again. With no give (0, the default) the sensor reports where
//! the jaws are, as before.

/// The carriage's offset below the jaws' frame (m, <= 0) after one step:
/// toward the set-point's shortfall while `stalled`, limited to the give,
/// else back toward 0, at most `max_move` per step.
pub(crate) fn give_step(
    give_m: f64,
    yield_m: f64,
    stalled: bool,
    setpoint_z_m: f64,
    jaws_z_m: f64,
    max_move: f64,
) -> f64 {
    if yield_m <= 0.0 {
        return 0.0;
    }
    let want = if stalled {
        (setpoint_z_m - jaws_z_m).clamp(-yield_m, 0.0)
    } else {
        0.0
    };
    give_m + (want - give_m).clamp(-max_move, max_move)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_carriage_moves_on_by_at_most_the_give_and_returns_after_the_stall() {
        let mut g = 0.0;
        for _ in 0..1000 {
            g = give_step(g, 0.04, true, -0.3, -0.2, 0.001);
        }
        assert_eq!(g, -0.04);
        g = give_step(g, 0.04, false, -0.3, -0.2, 0.001);
        assert!((g + 0.039).abs() < 1e-12, "{g}");
        assert_eq!(give_step(-0.01, 0.0, true, -0.3, -0.2, 0.001), 0.0);
    }
}
