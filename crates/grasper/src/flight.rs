//! Free flight: the jaws of a step in which no pad can touch the box are
//! not handed to Rapier. What moves a jaw then is its servo alone: the pad
//! law's spring toward the carrier, its damping and force cap, the travel
//! limits, and the gantry's velocity changes, which the joint's lateral
//! locks pass on to the jaw while its travel keeps its own momentum.
//! `Flight::step` integrates exactly that (implicit Euler over the same
//! substeps as the solver). A step flies when no pad touched the box at
//! the last step and every pad is apart from it by more than the pad's
//! sweep over the step, the box's motion over it ([`body_move_m`]) and
//! [`margin_m`]. Rapier builds contacts within its prediction distance
//! (2 cm), but those of a pad that stays apart over the step are
//! speculative: no impulse, and a pair's friction is bounded by its
//! points' impulses, so the pad exerts nothing on the box. What the pads'
//! contacts do change is the box's island, and so its sleep: a pad within
//! [`clearance_m`] keeps the box awake whether the jaws fly or not
//! (`crate::sleep`). While they fly the jaws are out of Rapier (kinematic
//! bodies, their joints and pad colliders disabled) and `Env::step` sets
//! their poses; Rapier steps the box alone while it is awake and nothing
//! while it sleeps, and takes the jaws over again, from the flight's
//! states, as soon as a pad comes that near the box.
//!
//! A box that has rested for [`PAUSE_AFTER_S`] (no point of it faster
//! than [`PAUSE_SPEED_M_S`], untouched) is paused while the jaws fly:
//! Rapier does not step it, and it keeps its pose, its velocities and its
//! contacts with the floor, so when Rapier next steps it (a pad coming
//! near, the flight ending) it goes on from where it stopped. Unlike
//! Rapier's sleep, which zeroes the velocities and forgets the contact
//! impulses (a woken box drops 0.13 mm onto the floor and resettles), a
//! pause takes nothing from the box but its jitter, under 1 um/s: over a
//! pause of a second, under a micrometre of motion.
//!
//! Why: the box sleeps for most of the approach to it and after it is
//! placed, and rests awake while the pads close on it, between a slip and
//! the regrasp, for its first second and after a release; Rapier solves
//! the three jaw joints at every substep of those steps
//! (docs/performance.md). Until it is paused the box is bit for bit what
//! Rapier would leave (`tests/flight.rs`); the jaws differ from Rapier's
//! solution of their joints in the last bits of f32, 2e-8 m (bounded there
//! at 1e-6 m). [`crate::Env::set_free_flight`] turns it off.

use rapier3d::glamx::DVec3;
use rapier3d::prelude::*;
use scene::SceneParams;

/// The gap (m) between a pad and the box within which the box is kept
/// awake, in the scene `p` whose contact prediction distance is
/// `prediction_m`: Rapier builds contacts (and joins the box to the jaws'
/// island) within the prediction distance, and a pad can close on the box
/// by at most the gantry's and the jaw's speed limits times a step (0.83 mm
/// at the defaults) before Rapier would next look.
pub fn clearance_m(p: &SceneParams, prediction_m: f64) -> f64 {
    prediction_m + closing_m(p)
}

/// The most (m) a pad closes on the box in one step under the gantry's and
/// the jaw's speed limits (0.83 mm at the defaults).
fn closing_m(p: &SceneParams) -> f64 {
    (p.gantry_max_speed_m_s + p.jaw_max_speed_m_s) * p.dt_s
}

/// The margin (m) a flying pad keeps from the box beyond its own sweep
/// over the step and the box's motion: a step's closing.
pub fn margin_m(p: &SceneParams) -> f64 {
    closing_m(p)
}

/// A bound (m) on how far any point of a body moves over a step of `dt_s`
/// that starts at velocity `v` and angular velocity `w`, `reach_m` the
/// largest distance of a point from its centre: twice its speed (the step
/// may change it) and a free fall.
pub fn body_move_m(v: DVec3, w: DVec3, reach_m: f64, gravity_m_s2: f64, dt_s: f64) -> f64 {
    2.0 * point_speed_m_s(v, w, reach_m) * dt_s + gravity_m_s2 * dt_s * dt_s
}

/// A bound (m/s) on the speed of any point within `reach_m` of the centre
/// of a body moving at `v` and turning at `w`.
fn point_speed_m_s(v: DVec3, w: DVec3, reach_m: f64) -> f64 {
    v.length() + w.length() * reach_m
}

/// Speed (m/s) under which the box counts as resting for a pause: 1 um/s,
/// a thousandth of [`crate::sleep::SLEEP_SPEED_M_S`]. A box resting on the
/// floor jitters at 0.1-1 um/s in Rapier (docs/performance.md).
pub const PAUSE_SPEED_M_S: f64 = 1.0e-6;

/// Time (s) the box must rest before it is paused (144 steps at 240 Hz):
/// its velocity falls under [`PAUSE_SPEED_M_S`] within 0.1 s of coming to
/// rest, but the floor's contact impulses settle among its four corners
/// for about 0.4 s more, and a box paused before they have grasps
/// differently (a 2.3 % higher peak force after 0.1 s: `tests/flight.rs`).
/// After 0.5 s the grasps agreed too, but `rig calibrate`'s recovery test
/// then missed its noise floor (docs/performance.md).
pub const PAUSE_AFTER_S: f64 = 0.6;

/// Rapier steps of rest before a pause in steps of `dt_s`.
pub(crate) fn pause_steps(dt_s: f64) -> u64 {
    (PAUSE_AFTER_S / dt_s).round() as u64
}

/// Whether a body moving at `v` and turning at `w` rests for a pause: no
/// point within `reach_m` of its centre faster than [`PAUSE_SPEED_M_S`].
pub(crate) fn resting(v: DVec3, w: DVec3, reach_m: f64) -> bool {
    point_speed_m_s(v, w, reach_m) < PAUSE_SPEED_M_S
}

/// The jaws' state while flying: travel (m, inward from open) and its rate
/// (m/s) relative to the gantry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Flight {
    pub(crate) travel_m: [f64; 3],
    pub(crate) rate_m_s: [f64; 3],
}

/// What the servo of one jaw is at for a step.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Servo {
    /// The carrier position = servo target (m of travel).
    pub(crate) target_m: f64,
    /// Stiffness (N/m) and damping (N s/m) set for this step.
    pub(crate) stiffness_n_m: f64,
    pub(crate) damping_n_s_m: f64,
}

/// The jaw constants a flight needs.
#[derive(Debug, Clone, Copy)]
pub(crate) struct JawLimits {
    pub(crate) mass_kg: f64,
    pub(crate) max_force_n: f64,
    pub(crate) travel_m: f64,
}

impl Flight {
    /// Advances every jaw one step of `dt_s` in `substeps` substeps, after
    /// the gantry's velocity changed by `dv_gantry` (m/s, world) at the
    /// step's start; `radials` are the jaws' outward unit vectors.
    pub(crate) fn step(
        &mut self,
        servos: &[Servo; 3],
        jaw: &JawLimits,
        dv_gantry: DVec3,
        radials: &[DVec3; 3],
        dt_s: f64,
        substeps: usize,
    ) {
        let h = dt_s / substeps.max(1) as f64;
        for i in 0..3 {
            let r = radials[i];
            // The travel axis points inward (-r): the jaw's world velocity
            // along it is unchanged by the gantry's change, so its rate
            // relative to the gantry takes the opposite change.
            let mut v = self.rate_m_s[i] + dv_gantry.dot(r);
            let mut q = self.travel_m[i];
            let (s, m) = (servos[i], jaw.mass_kg);
            for _ in 0..substeps.max(1) {
                let k = s.stiffness_n_m;
                let c = s.damping_n_s_m;
                // Implicit Euler of m v' = k (target - q - h v') - c v'.
                let mut next =
                    (v + h * k * (s.target_m - q) / m) / (1.0 + h * c / m + h * h * k / m);
                let cap = jaw.max_force_n * h / m;
                next = v + (next - v).clamp(-cap, cap);
                q += h * next;
                v = next;
                if q < 0.0 {
                    q = 0.0;
                    v = v.max(0.0);
                } else if q > jaw.travel_m {
                    q = jaw.travel_m;
                    v = v.min(0.0);
                }
            }
            self.travel_m[i] = q;
            self.rate_m_s[i] = v;
        }
    }
}

/// A box (cuboid) in the world: centre (m), unit axes, half extents (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Cube {
    pub(crate) centre: DVec3,
    pub(crate) axes: [DVec3; 3],
    pub(crate) half_m: DVec3,
}

impl Cube {
    /// The cuboid of half extents `half_m` at `pose`.
    pub(crate) fn at(pose: &Pose, half_m: Vec3) -> Cube {
        let axis = |v: Vec3| (pose.rotation * v).as_dvec3();
        Cube {
            centre: pose.translation.as_dvec3(),
            axes: [axis(Vec3::X), axis(Vec3::Y), axis(Vec3::Z)],
            half_m: half_m.as_dvec3(),
        }
    }
}

/// A lower bound on the distance (m) between two cuboids: the largest gap
/// between their projections on the separating-axis candidates (the six
/// face normals and the nine edge cross products). Exact when a face
/// separates them; never more than the distance, so a pad it clears is
/// clear. Negative when they overlap. Computed in `a`'s frame (the
/// classic oriented-box test): `r[i][j]` is `a`'s axis `i` on `b`'s axis `j`.
pub(crate) fn gap_m(a: &Cube, b: &Cube) -> f64 {
    let d = b.centre - a.centre;
    let t = a.axes.map(|u| d.dot(u));
    let r = a.axes.map(|u| b.axes.map(|v| u.dot(v)));
    let (ha, hb) = (a.half_m.to_array(), b.half_m.to_array());
    let mut best = f64::NEG_INFINITY;
    // `a`'s face normals, then `b`'s.
    for i in 0..3 {
        let rb: f64 = (0..3).map(|j| hb[j] * r[i][j].abs()).sum();
        best = best.max(t[i].abs() - ha[i] - rb);
    }
    for j in 0..3 {
        let ra: f64 = (0..3).map(|i| ha[i] * r[i][j].abs()).sum();
        let tj: f64 = (0..3).map(|i| t[i] * r[i][j]).sum();
        best = best.max(tj.abs() - ra - hb[j]);
    }
    // The edge pairs: l = a_i x b_j in `a`'s frame, b's axis j being
    // column j of `r`.
    for i in 0..3 {
        for j in 0..3 {
            let c = DVec3::new(r[0][j], r[1][j], r[2][j]);
            let l = [DVec3::X, DVec3::Y, DVec3::Z][i].cross(c);
            let n = l.length();
            // Parallel edges add nothing the face normals do not.
            if n <= 1e-9 {
                continue;
            }
            let ra = ha[0] * l.x.abs() + ha[1] * l.y.abs() + ha[2] * l.z.abs();
            let rb: f64 = (0..3)
                .map(|k| hb[k] * (r[0][k] * l.x + r[1][k] * l.y + r[2][k] * l.z).abs())
                .sum();
            let tl = t[0] * l.x + t[1] * l.y + t[2] * l.z;
            best = best.max((tl.abs() - ra - rb) / n);
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Half the length of the cuboid `c`'s projection on the unit axis `l`.
    fn reach(c: &Cube, l: DVec3) -> f64 {
        (0..3).map(|i| c.half_m[i] * c.axes[i].dot(l).abs()).sum()
    }

    /// The gap of [`gap_m`] over the same axes in world coordinates: the largest gap
    /// between their projections on the separating-axis candidates (the six
    /// face normals and the nine edge cross products). Exact when a face
    /// separates them; never more than the distance, so a pad it clears is
    /// clear. Negative when they overlap.
    fn world_gap_m(a: &Cube, b: &Cube) -> f64 {
        let d = b.centre - a.centre;
        let gap = |l: DVec3| d.dot(l).abs() - reach(a, l) - reach(b, l);
        let faces = a.axes.iter().chain(&b.axes).copied();
        let edges = a.axes.iter().flat_map(|&u| {
            b.axes.iter().filter_map(move |&v| {
                let c = u.cross(v);
                let n = c.length();
                // Parallel edges add nothing the face normals do not.
                (n > 1e-9).then(|| c / n)
            })
        });
        faces
            .chain(edges)
            .map(gap)
            .fold(f64::NEG_INFINITY, f64::max)
    }

    #[test]
    fn the_gap_in_the_first_boxs_frame_equals_the_gap_in_the_world() {
        let mut rng = 12345u64;
        let mut next = || {
            rng = rng
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (rng >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for _ in 0..2000 {
            let mut cube = || {
                let axis = Vec3::new(next() as f32, next() as f32, next() as f32);
                let turn = Pose::rotation(axis * 6.0);
                let at = Pose::from_translation(Vec3::new(
                    0.1 * next() as f32,
                    0.1 * next() as f32,
                    0.1 * next() as f32,
                )) * turn;
                let half = Vec3::new(
                    0.03 * (next() + 0.6) as f32,
                    0.03 * (next() + 0.6) as f32,
                    0.03 * (next() + 0.6) as f32,
                );
                Cube::at(&at, half)
            };
            let (a, b) = (cube(), cube());
            // The axes come from f32 rotations, orthonormal to about 1e-7:
            // the two frames agree to that times the 0.1 m of the poses.
            let (g, w) = (gap_m(&a, &b), world_gap_m(&a, &b));
            assert!((g - w).abs() < 1e-7, "{g} against {w}");
        }
    }

    fn jaw() -> JawLimits {
        JawLimits {
            mass_kg: 0.05,
            max_force_n: 20.0,
            travel_m: 0.028,
        }
    }

    #[test]
    fn a_free_jaw_settles_on_its_target_and_stays_in_its_travel() {
        let servo = Servo {
            target_m: 0.01,
            stiffness_n_m: 1000.0,
            damping_n_s_m: 2.0 * (1000.0f64 * 0.05).sqrt(),
        };
        let radials = [DVec3::X, DVec3::Y, DVec3::Z];
        let mut f = Flight {
            travel_m: [0.0; 3],
            rate_m_s: [0.0; 3],
        };
        for _ in 0..480 {
            f.step(&[servo; 3], &jaw(), DVec3::ZERO, &radials, 1.0 / 240.0, 2);
        }
        for q in f.travel_m {
            assert!((q - 0.01).abs() < 1e-9, "{q}");
        }
        // The gantry speeding up by 0.5 m/s along jaw 0's outward axis
        // leaves the jaw behind, so its travel (inward) grows; the other
        // way it shrinks; the other jaws are not moved.
        let kick = |dv: f64, substeps: usize| {
            let mut g = f;
            g.step(
                &[servo; 3],
                &jaw(),
                DVec3::new(dv, 0.0, 0.0),
                &radials,
                1.0 / 240.0,
                substeps,
            );
            g
        };
        let (left, ahead) = (kick(0.5, 2), kick(-0.5, 2));
        assert!(
            left.rate_m_s[0] > 0.0 && left.travel_m[0] > 0.01,
            "{left:?}"
        );
        assert!(
            ahead.rate_m_s[0] < 0.0 && ahead.travel_m[0] < 0.01,
            "{ahead:?}"
        );
        assert_eq!(ahead.travel_m[1], f.travel_m[1]);
        // Twenty times harder, the travel stops at its limits (in one
        // substep; with two the servo then pulls it back from there).
        let (left, ahead) = (kick(10.0, 1), kick(-10.0, 1));
        assert_eq!((left.travel_m[0], ahead.travel_m[0]), (0.028, 0.0));
        assert_eq!((left.rate_m_s[0], ahead.rate_m_s[0]), (0.0, 0.0));
        let (left, ahead) = (kick(10.0, 2), kick(-10.0, 2));
        assert!(left.travel_m[0] < 0.028 && ahead.travel_m[0] > 0.0);
    }

    #[test]
    fn the_force_cap_limits_the_servo() {
        let servo = Servo {
            target_m: 0.028,
            stiffness_n_m: 1.0e6,
            damping_n_s_m: 0.0,
        };
        let radials = [DVec3::X; 3];
        let mut f = Flight {
            travel_m: [0.0; 3],
            rate_m_s: [0.0; 3],
        };
        f.step(&[servo; 3], &jaw(), DVec3::ZERO, &radials, 1.0 / 240.0, 2);
        // At most 20 N on 0.05 kg for 1/240 s: 1.67 m/s.
        assert!(
            (f.rate_m_s[0] - 20.0 / 0.05 / 240.0).abs() < 1e-9,
            "{:?}",
            f.rate_m_s
        );
    }

    /// The distance of two cuboids by brute force: the least distance from
    /// a grid of points on `a`'s surface to `b` (exact for a vertex or
    /// edge of `a` nearest `b`, to the grid's spacing otherwise).
    fn brute_gap(a: &Cube, b: &Cube) -> f64 {
        let n = 40;
        let mut best = f64::INFINITY;
        for i in 0..=n {
            for j in 0..=n {
                for k in 0..=n {
                    let on_face = [i, j, k].iter().any(|&c| c == 0 || c == n);
                    if !on_face {
                        continue;
                    }
                    let t = [i, j, k].map(|c| 2.0 * c as f64 / n as f64 - 1.0);
                    let p = (0..3).fold(a.centre, |p, m| p + t[m] * a.half_m[m] * a.axes[m]);
                    // Distance from p to b: clamp in b's frame.
                    let q = p - b.centre;
                    let out = DVec3::from_array(
                        [0, 1, 2].map(|m| (q.dot(b.axes[m]).abs() - b.half_m[m]).max(0.0)),
                    );
                    best = best.min(out.length());
                }
            }
        }
        best
    }

    #[test]
    fn the_gap_bounds_the_distance_between_turned_cuboids_from_below() {
        let pad_half = Vec3::new(0.0085, 0.0175, 0.0165);
        let object = Cube::at(
            &Pose::from_translation(Vec3::new(0.0, 0.0, 0.05)),
            Vec3::new(0.1, 0.1, 0.05),
        );
        let pad = |x: f32, turn: f32| {
            Cube::at(
                &(Pose::from_translation(Vec3::new(x, 0.01, 0.06))
                    * Pose::rotation(Vec3::new(0.0, 0.0, turn))),
                pad_half,
            )
        };
        // Face to face: exact.
        assert!((gap_m(&object, &pad(0.1195, 0.0)) - 0.011).abs() < 1e-6);
        // Turned (the jaws sit at 120 and 240 degrees), the nearer edge
        // counts: 45 degrees brings it to 1.1 mm, where parry's cuboid
        // distance (rapier3d 0.36.1, parry3d 0.31.1) reports 25.9 mm with
        // the pad first.
        for turn in [0.3f32, 0.785, 2.094, 4.189] {
            for x in [0.105f32, 0.1195, 0.13, 0.16] {
                let (a, b) = (object, pad(x, turn));
                let (g, brute) = (gap_m(&a, &b), brute_gap(&b, &a).min(brute_gap(&a, &b)));
                assert!(
                    g <= brute + 1e-9,
                    "turn {turn} x {x}: gap {g} above the distance {brute}"
                );
                if brute > 0.0 {
                    // And not far below it (the grid's spacing is 0.9 mm).
                    assert!(
                        g >= brute - 0.002,
                        "turn {turn} x {x}: gap {g}, distance {brute}"
                    );
                } else {
                    assert!(g <= 0.0, "turn {turn} x {x}: overlapping, gap {g}");
                }
            }
        }
        // Overlapping: negative.
        assert!(gap_m(&object, &pad(0.09, 0.5)) < 0.0);
    }

    #[test]
    fn the_clearance_is_the_prediction_distance_and_a_steps_closing() {
        let p = SceneParams::default();
        let c = clearance_m(&p, 0.02);
        assert!((c - (0.02 + 0.2 / 240.0)).abs() < 1e-12, "{c}");
        assert!((margin_m(&p) - 0.2 / 240.0).abs() < 1e-12);
    }

    #[test]
    fn a_bodys_move_bounds_its_points_over_a_step() {
        let dt = 1.0 / 240.0;
        // At rest: a free fall only.
        let rest = body_move_m(DVec3::ZERO, DVec3::ZERO, 0.03, 9.81, dt);
        assert!((rest - 9.81 * dt * dt).abs() < 1e-15);
        // A point 3 cm out on a body turning at 2 rad/s and moving at
        // 0.1 m/s moves 0.16 m/s at most: twice that over the step.
        let m = body_move_m(
            DVec3::new(0.1, 0.0, 0.0),
            DVec3::new(0.0, 0.0, 2.0),
            0.03,
            0.0,
            dt,
        );
        assert!((m - 2.0 * 0.16 * dt).abs() < 1e-12, "{m}");
    }
}
