//! Sleeping of resting bodies: the jaws fall asleep (Rapier stops solving
//! them) once they have moved less than [`SLEEP_SPEED_M_S`] for
//! [`SLEEP_AFTER_S`], the box after [`OBJECT_SLEEP_AFTER_S`] of such rest
//! with no pad touching it; they wake up when the commands move them again
//! or a jaw touches the box. A box the pads touch never sleeps: it is held,
//! pushed or slipping, and a slow slip frozen by sleep would be a change
//! of the physics (and one a calibration's replay would see jump). Nor
//! does a box with a pad within [`crate::flight::clearance_m`] (it wakes
//! when one comes that near): Rapier joins it to the jaws' island there,
//! and an island sleeps only as a whole, so with the rule the box sleeps
//! at the same step whether the jaws are solved or fly.
//!
//! Why: the box rests on the floor for most of a trial (while the gantry
//! travels to it, and after it is placed), and the jaws rest with the
//! gantry once a trial's moves are done; solving them while they rest is
//! most of a trial's physics (docs/performance.md). Rapier wakes a sleeping
//! body when an awake one starts touching it (a jaw reaching the box); what
//! it cannot see is a new command, since the jaw servos' targets and the
//! kinematic gantry's moves are set by [`crate::Env::step`]: so the step
//! wakes the jaws (and with them whatever they hold) whenever the gantry
//! target or the jaw carrier changes.
//!
//! A sleeping body has zero velocity where an awake resting one keeps a
//! jitter of well under [`SLEEP_SPEED_M_S`], so results differ from the
//! scene without sleeping by about that much (the tests in
//! `tests/sleep.rs` bound it); [`crate::Env::set_sleeping`] turns it off.

use rapier3d::prelude::*;

/// Speed (m/s) below which a body counts as resting: 1 mm/s, a fiftieth
/// of Rapier's default, so a box slipping in the grip never falls asleep.
pub const SLEEP_SPEED_M_S: f32 = 1.0e-3;

/// Time (s) a jaw must rest before it falls asleep (24 steps at 240 Hz).
pub const SLEEP_AFTER_S: f32 = 0.1;

/// Time (s) the box must rest before it falls asleep (240 steps): a box
/// set down settles for about half a second, and one frozen earlier than
/// a second (0.1 or 0.5 s) grasps measurably differently from the awake
/// box (the slip of a marginal grip by millimetres, docs/performance.md),
/// where one frozen after a second grasps as the awake one does.
pub const OBJECT_SLEEP_AFTER_S: f32 = 1.0;

/// The activation of a box or jaw body: sleeping after `after_s` of
/// rest as above, or never.
pub(crate) fn activation(sleeping: bool, after_s: f32) -> RigidBodyActivation {
    if !sleeping {
        return RigidBodyActivation::cannot_sleep();
    }
    let mut a = RigidBodyActivation::active();
    a.normalized_linear_threshold = SLEEP_SPEED_M_S;
    a.time_until_sleep = after_s;
    a
}

/// Sets the activation of the box `object` and the `jaws` in `world`;
/// turning sleeping off wakes them.
pub(crate) fn set_activation(
    world: &mut PhysicsWorld,
    object: RigidBodyHandle,
    jaws: &[RigidBodyHandle],
    sleeping: bool,
) {
    let bodies = std::iter::once((object, OBJECT_SLEEP_AFTER_S))
        .chain(jaws.iter().map(|&h| (h, SLEEP_AFTER_S)));
    for (h, after_s) in bodies {
        if let Some(b) = world.bodies.get_mut(h) {
            *b.activation_mut() = activation(sleeping, after_s);
        }
        if !sleeping {
            world.islands.wake_up(&mut world.bodies, h, true);
        }
    }
}

/// Wakes the jaws (and the island they form with a held box) and restarts
/// their rest timers: the step's commands are about to move them, so none
/// may fall asleep while they change (a jaw stalled on the box rests while
/// its carrier still advances).
pub(crate) fn wake(world: &mut PhysicsWorld, jaws: &[RigidBodyHandle]) {
    for &h in jaws {
        world.islands.wake_up(&mut world.bodies, h, true);
    }
}

/// Wakes `body` (and the island it is in) and restarts its rest timer: it
/// can fall asleep only after its full rest time from now.
pub(crate) fn keep_awake(world: &mut PhysicsWorld, body: RigidBodyHandle) {
    world.islands.wake_up(&mut world.bodies, body, true);
}
