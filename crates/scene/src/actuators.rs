//! The step laws of the grasper's actuators that the scene parameters
//! model beyond the physics: the gantry servo's trapezoidal move
//! (`gantry_max_speed_m_s`, `gantry_accel_m_s2`) and the closure muscle's
//! first-order lag (`muscle_tau_s`). One implementation for the lab's
//! scene (`grasper::Env`) and the virtual rig, which steps them in its own
//! units (mm) with the feed each host command gives.

/// One servo axis over one step of `dt`: position and velocity toward
/// `target` at most at `feed`, changing speed by at most `accel` per unit
/// time (a trapezoidal move, as a G-code planner makes it) and slowing down
/// along v = sqrt(2 a d) to arrive without overshoot; it snaps to the
/// target when the step would reach it. Any consistent units (m or mm).
/// An infinite `accel` is no limit: the axis moves at the feed at once. In
/// the last steps the braking cannot follow the square root, so the final
/// stop is an instant change of up to about 12 mm/s at 500 mm/s^2 (a G-code
/// planner's "jerk", which Marlin sets to 10-20 mm/s, is of that size).
pub fn servo_axis_step(
    pos: f64,
    v: f64,
    target: f64,
    feed: f64,
    accel: f64,
    dt: f64,
) -> (f64, f64) {
    let d = target - pos;
    let v_want = d.signum() * feed.min((2.0 * accel * d.abs()).sqrt());
    let dv = accel * dt;
    let v = v + (v_want - v).clamp(-dv, dv);
    let step = v * dt;
    if (d >= 0.0 && step >= d) || (d <= 0.0 && step <= d) {
        (target, 0.0)
    } else {
        (pos + step, v)
    }
}

/// A first-order lag with time constant `tau_s` over one step of `dt_s`:
/// `x` moves toward `target` by the fraction `1 - exp(-dt / tau)`. A time
/// constant of 0 is no lag: the target itself.
pub fn lag_step(x: f64, target: f64, tau_s: f64, dt_s: f64) -> f64 {
    if tau_s > 0.0 {
        x + (target - x) * (1.0 - (-dt_s / tau_s).exp())
    } else {
        target
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_lag_reaches_63_percent_in_one_time_constant_and_none_is_the_target() {
        let (tau, dt) = (0.3, 1.0 / 240.0);
        let mut x = 0.0;
        for _ in 0..72 {
            x = lag_step(x, 1.0, tau, dt);
        }
        assert!((x - (1.0 - (-1.0_f64).exp())).abs() < 1e-12, "{x}");
        assert_eq!(lag_step(0.2, 0.7, 0.0, dt), 0.7);
    }

    #[test]
    fn without_an_acceleration_limit_the_axis_moves_at_the_feed_at_once() {
        let (x, v) = servo_axis_step(0.0, 0.0, 1.0, 0.1, f64::INFINITY, 0.01);
        assert_eq!((x, v), (0.1 * 0.01, 0.1));
    }
}
