//! Integration tests of the grasper scene: physics (slip, the pads following
//! the soft-jaw law), limits, the scripted task, determinism and robustness.

use grasper::grip::{self, GripTest};
use grasper::scripted::pick_and_place;
use grasper::*;
use rayon::prelude::*;

const G: f64 = 9.81;

/// Every number of an observation, physics readings and sensor readings.
fn numbers(o: &Observation) -> impl Iterator<Item = f64> + '_ {
    std::iter::once(o.time_s)
        .chain(o.gantry_m)
        .chain(o.sensed_gantry_m)
        .chain(o.jaw_contact_forces_n)
        .chain(o.sensed_jaw_forces_n)
        .chain(o.jaw_positions_m)
        .chain(o.object_position_m)
        .chain(o.object_rotation)
        .chain([o.floor_push_n])
}

/// FNV-1a digest of every field of every observation, bit for bit.
fn digest(observations: &[Observation]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for o in observations {
        let flags = [
            f64::from(u8::from(o.z_stalled)),
            f64::from(u8::from(o.diverged)),
        ];
        for v in numbers(o).chain(flags) {
            for b in v.to_bits().to_le_bytes() {
                h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
            }
        }
    }
    h
}

/// Not diverged, and every physics and sensor number finite.
fn healthy(o: &Observation) -> bool {
    !o.diverged && numbers(o).all(f64::is_finite)
}

/// Descends onto the box and closes to `closure_m`, then settles; returns the last observation.
fn squeeze(params: &SceneParams, closure_m: f64) -> Observation {
    let mut env = Env::new(params.clone()).expect("valid params");
    env.reset(0);
    let g = params.object_grasp_point();
    let mut obs = env.step(&Command {
        gantry_m: g,
        closure_m: 0.0,
    });
    for _ in 0..800 {
        obs = env.step(&Command {
            gantry_m: g,
            closure_m: 0.0,
        });
    }
    for _ in 0..480 {
        obs = env.step(&Command {
            gantry_m: g,
            closure_m,
        });
    }
    obs
}

#[test]
fn slip_threshold_is_physical() {
    // mu_eff = jaw_friction x object_friction (Multiply rule); jaw friction is 1.0.
    // 1.0 kg uses mu 1.0: at mu 0.5 its 1.5x squeeze (9.8 N) is beyond what the
    // 28 mm jaw travel reaches on the 39 mm box at 2.5 psi.
    for (mass, mu) in [(0.05, 0.5), (0.5, 0.5), (1.0, 1.0)] {
        let base = mass * G / (3.0 * mu);
        let test = |factor: f64| {
            let t = GripTest {
                mass_kg: mass,
                squeeze_n: factor * base,
                friction: Some(mu),
                pressure_psi: 2.5,
            };
            grip::run(&SceneParams::default(), &t).expect("valid grip test")
        };
        let weak = test(0.8);
        assert!(
            !weak.held && weak.slip_mm > 50.0,
            "{mass} kg at 0.8x should slip: {weak:?}"
        );
        let strong = test(1.5);
        assert!(
            strong.held && strong.slip_mm < 10.0,
            "{mass} kg at 1.5x should hold: {strong:?}"
        );
    }
}

#[test]
fn static_squeeze_follows_soft_jaw_law() {
    // A light box slides until all three jaws press; at full closure every
    // pad's force must equal F(P, d) at its compression d = carrier - face
    // (carrier = the commanded closure once the ramp is done), within 5 %.
    for pressure_psi in [1.5, 2.5, 3.5] {
        let params = SceneParams {
            pressure_psi,
            object_mass_kg: 0.05,
            ..SceneParams::default()
        };
        let closure = params.jaw_travel_m;
        let obs = squeeze(&params, closure);
        for i in 0..3 {
            let compression = closure - obs.jaw_positions_m[i];
            let expected = soft_jaw_force_n(pressure_psi, compression);
            assert!(
                expected > 1.0,
                "P {pressure_psi} jaw {i} barely touches: {obs:?}"
            );
            let err = (obs.jaw_contact_forces_n[i] - expected).abs() / expected;
            assert!(
                err < 0.05,
                "P {pressure_psi} jaw {i}: {} N vs law {expected} N",
                obs.jaw_contact_forces_n[i]
            );
        }
        // The compression is in the pad, not in the contact: jaw 0's face
        // (0.0456 - q from the axis) penetrates the box's +x face by < 0.5 mm.
        let face = params.jaw_open_radius_m - obs.jaw_positions_m[0];
        let box_face = obs.object_position_m[0] + 0.5 * params.object_size_m[0];
        assert!(
            box_face - face < 5e-4,
            "P {pressure_psi}: penetration {} m",
            box_face - face
        );
    }
}

#[test]
fn gripper_noise_has_the_requested_std() {
    let params = SceneParams {
        gripper_noise_m: 0.01,
        ..SceneParams::default()
    };
    let mut env = Env::new(params).expect("valid params");
    env.reset(11);
    let n = 2000;
    let samples: Vec<f64> = (0..n)
        .map(|_| {
            let o = env.step(&Command {
                gantry_m: [0.0; 3],
                closure_m: 0.0,
            });
            // The noise is in the sensor only, never in the physics.
            assert_eq!(o.gantry_m, [0.0; 3]);
            o.sensed_gantry_m[0]
        })
        .collect();
    let mean = samples.iter().sum::<f64>() / n as f64;
    let std = (samples.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64).sqrt();
    // Standard error of the std over 2000 samples is about 1.6 %.
    assert!(
        mean.abs() < 1e-3 && (std - 0.01).abs() < 0.001,
        "mean {mean} std {std}"
    );
}

#[test]
fn gantry_speed_and_travel_limits_hold() {
    let params = SceneParams::default();
    let mut env = Env::new(params.clone()).expect("valid params");
    let mut prev = env.reset(0);
    let max_step = params.gantry_max_speed_m_s * params.dt_s * (1.0 + 1e-9);
    for _ in 0..2400 {
        let obs = env.step(&Command {
            gantry_m: [5.0, -5.0, -5.0],
            closure_m: 0.0,
        });
        for axis in 0..3 {
            assert!((obs.gantry_m[axis] - prev.gantry_m[axis]).abs() <= max_step);
        }
        assert!(obs.gantry_m[2] >= params.travel_z_m[0]);
        prev = obs;
    }
    // 0.5 m at 0.1 m/s takes 5 s < 10 s: every axis sits at its limit.
    assert_eq!(prev.gantry_m[0], params.travel_x_m[1]);
    assert_eq!(prev.gantry_m[1], params.travel_y_m[0]);
    assert!(prev.gantry_m[2] >= params.travel_z_m[0] && prev.gantry_m[2] < params.grasp_z_m);
}

#[test]
fn jaw_speed_travel_and_force_limits_hold() {
    // Free jaws (box out of reach): travel <= 0.028 m, speed <= 0.1 m/s.
    let params = SceneParams {
        object_start_m: [0.15, -0.15],
        ..SceneParams::default()
    };
    let mut env = Env::new(params.clone()).expect("valid params");
    let mut prev = env.reset(0);
    for _ in 0..240 {
        let obs = env.step(&Command {
            gantry_m: [0.0; 3],
            closure_m: 1.0,
        });
        for i in 0..3 {
            let q = obs.jaw_positions_m[i];
            assert!(q <= params.jaw_travel_m + 5e-4, "jaw {i} travel {q}");
            let v = (q - prev.jaw_positions_m[i]) / params.dt_s;
            assert!(v <= params.jaw_max_speed_m_s * 1.05, "jaw {i} speed {v}");
        }
        prev = obs;
    }
    assert!((prev.jaw_positions_m[0] - params.jaw_travel_m).abs() < 1e-3);
    // Stiff pads and full closure on a wide box: the soft-jaw law asks for
    // more than the 20 N carrier limit, and the force stays at the limit.
    let stiff = SceneParams {
        pressure_psi: 6.0,
        object_size_m: [0.06, 0.06, 0.0345],
        ..SceneParams::default()
    };
    let obs = squeeze(&stiff, 1.0);
    let asked = soft_jaw_force_n(6.0, stiff.jaw_travel_m - obs.jaw_positions_m[0]);
    assert!(
        asked > 1.2 * stiff.jaw_max_force_n,
        "the law asks {asked} N"
    );
    // The physics reading, not the (saturating) sensor: the servo's cap holds.
    assert!(
        obs.jaw_contact_forces_n
            .iter()
            .all(|f| *f <= stiff.jaw_max_force_n * 1.02),
        "{obs:?}"
    );
    assert!(
        obs.jaw_contact_forces_n.iter().any(|f| *f > 10.0),
        "{obs:?}"
    );
}

#[test]
fn scripted_pick_and_place_places_box_within_1_cm() {
    let params = SceneParams {
        object_mass_kg: 0.3,
        ..SceneParams::default()
    };
    let out = pick_and_place(&params, 3.0, 1).expect("valid script");
    assert!(out.placed, "{out:?}");
    assert!(out.final_distance_m < 0.01, "{out:?}");
    assert_eq!(out.steps, 3600);
    assert!(out.max_force_n > 3.0 && out.max_force_n < 60.0, "{out:?}");
}

/// A noisy scripted-style run, recorded.
fn record(seed: u64) -> Vec<Observation> {
    record_with(0.01, seed)
}

/// The scripted-style run with sensor noise `noise_m`, recorded.
fn record_with(noise_m: f64, seed: u64) -> Vec<Observation> {
    record_scene(noise_m, seed, true, true)
}

/// [`record_with`], with resting bodies falling asleep or never
/// (`sleeping`), and free flight on or off (`flight`).
fn record_scene(noise_m: f64, seed: u64, sleeping: bool, flight: bool) -> Vec<Observation> {
    let params = SceneParams {
        gripper_noise_m: noise_m,
        object_mass_kg: 0.3,
        ..SceneParams::default()
    };
    let mut env = Env::new(params.clone()).expect("valid params");
    env.set_sleeping(sleeping);
    env.set_free_flight(flight);
    let mut out = vec![env.reset(seed)];
    let g = params.object_grasp_point();
    for k in 0..1500 {
        let cmd = match k {
            0..=799 => Command {
                gantry_m: g,
                closure_m: 0.0,
            },
            800..=1099 => Command {
                gantry_m: g,
                closure_m: 0.025,
            },
            _ => Command {
                gantry_m: [0.05, 0.05, g[2] + 0.05],
                closure_m: 0.025,
            },
        };
        out.push(env.step(&cmd));
    }
    out
}

#[test]
fn same_seed_gives_bit_identical_observations_on_one_thread_and_under_rayon() {
    let reference = digest(&record(7));
    assert_eq!(reference, digest(&record(7)));
    assert_ne!(
        reference,
        digest(&record(8)),
        "the seed must drive the sensor noise"
    );
    let parallel: Vec<u64> = (0..4).into_par_iter().map(|_| digest(&record(7))).collect();
    assert!(
        parallel.iter().all(|d| *d == reference),
        "{parallel:?} vs {reference}"
    );
}

#[test]
fn extreme_commands_never_produce_nan() {
    let mut env = Env::new(SceneParams::default()).expect("valid params");
    env.reset(3);
    let weird = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e30, -1e30, 0.0];
    for k in 0..1800 {
        let w = weird[k % weird.len()];
        let cmd = match (k / 300) % 3 {
            0 => Command {
                gantry_m: [w, -w, w],
                closure_m: w,
            },
            1 => Command {
                gantry_m: [0.0, 0.0, -1.0],
                closure_m: 1.0,
            },
            _ => Command {
                gantry_m: [f64::NAN, 0.3, f64::NAN],
                closure_m: -1.0,
            },
        };
        let obs = env.step(&cmd);
        assert!(healthy(&obs), "step {k}: {obs:?}");
    }
}

#[test]
fn bad_parameters_are_refused_by_name() {
    let cases: [(&str, SceneParams); 5] = [
        (
            "dt_s",
            SceneParams {
                dt_s: 0.0,
                ..SceneParams::default()
            },
        ),
        (
            "dt_s",
            SceneParams {
                dt_s: f64::NAN,
                ..SceneParams::default()
            },
        ),
        (
            "object_mass_kg",
            SceneParams {
                object_mass_kg: -1.0,
                ..SceneParams::default()
            },
        ),
        (
            "pressure_psi",
            SceneParams {
                pressure_psi: 0.0,
                ..SceneParams::default()
            },
        ),
        (
            "object_size_m",
            SceneParams {
                object_size_m: [0.2, 0.039, 0.0345],
                ..SceneParams::default()
            },
        ),
    ];
    for (name, params) in cases {
        match Env::new(params) {
            Err(GrasperError::InvalidParameter { name: n, .. }) => assert_eq!(n, name),
            other => panic!("{name}: expected refusal, got {:?}", other.map(|_| ())),
        }
    }
    let p = SceneParams::default();
    let ok = GripTest {
        mass_kg: 0.5,
        squeeze_n: 5.0,
        friction: None,
        pressure_psi: 2.5,
    };
    for (name, bad) in [
        (
            "mass_kg",
            GripTest {
                mass_kg: -0.5,
                ..ok
            },
        ),
        (
            "squeeze_n",
            GripTest {
                squeeze_n: 25.0,
                ..ok
            },
        ),
        (
            "squeeze_n",
            GripTest {
                squeeze_n: f64::NAN,
                ..ok
            },
        ),
        (
            "friction",
            GripTest {
                friction: Some(-1.0),
                ..ok
            },
        ),
        (
            "pressure_psi",
            GripTest {
                pressure_psi: 0.0,
                ..ok
            },
        ),
    ] {
        let err = grip::run(&p, &bad).expect_err(name);
        assert!(err.to_string().contains(name), "{err}");
    }
}

#[test]
fn extreme_but_valid_scenes_step_without_nan() {
    let d = SceneParams::default();
    let scenes = [
        SceneParams {
            dt_s: 0.05,
            ..d.clone()
        },
        SceneParams {
            object_mass_kg: 1e-4,
            ..d.clone()
        },
        SceneParams {
            object_mass_kg: 50.0,
            ..d.clone()
        },
        SceneParams {
            jaw_friction: 0.0,
            object_friction: 0.0,
            ..d.clone()
        },
        SceneParams {
            pressure_psi: 10.0,
            solver_iterations: 1,
            ..d.clone()
        },
        SceneParams {
            gripper_noise_m: 0.1,
            object_size_m: [0.005, 0.06, 0.2],
            ..d.clone()
        },
    ];
    for (n, params) in scenes.into_iter().enumerate() {
        let mut env = Env::new(params.clone()).expect("valid params");
        env.reset(n as u64);
        let g = params.object_grasp_point();
        let steps = (6.0 / params.dt_s) as usize;
        for k in 0..steps {
            let t = k as f64 * params.dt_s;
            let cmd = if t < 3.5 {
                Command {
                    gantry_m: g,
                    closure_m: 0.0,
                }
            } else {
                Command {
                    gantry_m: [0.1, 0.1, g[2] + 0.05],
                    closure_m: 1.0,
                }
            };
            let obs = env.step(&cmd);
            assert!(healthy(&obs), "scene {n} step {k}: {obs:?}");
        }
    }
}

/// A rigid gantry driving the pads down onto the box's top would press with
/// thousands of N (and ruin the experiment's force normalization). The
/// vertical axis stalls at
/// `gantry_z_max_force_n` of push onto the floor: the pads come to rest on
/// the box's top, the push stays near the stall force, and the physics
/// contact force (not the saturating sensor) reads no squeeze.
#[test]
fn pads_driven_onto_the_box_top_stall_the_gantry() {
    let params = SceneParams {
        object_mass_kg: 0.5,
        ..SceneParams::default()
    };
    let mut env = Env::new(params.clone()).unwrap();
    env.reset(0);
    let g = params.object_grasp_point();
    // Jaws nearly closed above the box, then down onto its top.
    let closure = params.contact_closure_m() + 0.005;
    let (mut stalled, mut sums, mut pushes) = (0usize, Vec::new(), Vec::new());
    let mut last = None;
    for step in 0..(4.5 / params.dt_s) as usize {
        let z = if step < 240 { g[2] + 0.1 } else { g[2] };
        let o = env.step(&Command {
            gantry_m: [g[0], g[1], z],
            closure_m: closure,
        });
        assert!(healthy(&o), "step {step}: {o:?}");
        sums.push(o.jaw_contact_forces_n.iter().sum::<f64>());
        pushes.push(o.floor_push_n);
        stalled += usize::from(o.z_stalled);
        last = Some(o);
    }
    let o = last.unwrap();
    let median5 = |v: &[f64]| {
        v.windows(5)
            .map(|w| {
                let mut w = w.to_vec();
                w.sort_by(f64::total_cmp);
                w[2]
            })
            .fold(0.0, f64::max)
    };
    // The trial's force metric (max of 5-step medians) sees no squeeze (an
    // ordinary grip is about 20 N summed).
    let worst = median5(&sums);
    assert!(stalled > 100, "the axis must stall on the box: {stalled}");
    assert!(worst < 5.0, "radial force {worst} N");
    // Over the last second the push sits at the stall force.
    let tail = &pushes[pushes.len() - 240..];
    let limit = params.gantry_z_max_force_n;
    assert!(
        tail.iter().all(|p| (p - limit).abs() < 0.05 * limit),
        "push {:?} N",
        &tail[..10]
    );
    // The gantry stopped above the grasp height, the box rests on the floor.
    assert!(o.gantry_m[2] > g[2] + 0.01, "{o:?}");
    assert!((o.object_position_m[2] - 0.5 * 0.0345).abs() < 0.002);
}

/// A non-finite physics state is reported, never cleaned: the raw readings
/// carry the NaN, `diverged` is set and stays set, the scene stops, and a
/// reset clears it.
#[test]
fn a_diverged_scene_is_reported_as_diverged() {
    let params = SceneParams::default();
    let mut env = Env::new(params.clone()).unwrap();
    env.inject_fault_after(100);
    env.reset(0);
    let cmd = Command {
        gantry_m: params.object_grasp_point(),
        closure_m: 0.0,
    };
    for step in 1..100 {
        let o = env.step(&cmd);
        assert!(healthy(&o), "step {step}: {o:?}");
    }
    let o = env.step(&cmd);
    assert!(o.diverged, "{o:?}");
    assert!(o.object_position_m.iter().all(|v| v.is_nan()), "{o:?}");
    let later = env.step(&cmd);
    assert!(later.diverged && later.time_s > o.time_s, "{later:?}");
    let fresh = env.reset(0);
    assert!(healthy(&fresh), "{fresh:?}");
}

/// Golden digest of a fixed scripted scene (no noise): descend, squeeze,
/// lift and carry a 0.3 kg box for 1500 steps. A Rapier upgrade or any
/// change of the physics settings or of the observation changes it.
///
/// To re-record deliberately: check that the physics tests above still
/// pass, run `cargo test --release -p grasper --test grasper golden -- --nocapture`,
/// and paste the printed digest here, saying why in the commit message.
#[test]
fn golden_digest_of_a_fixed_scripted_scene() {
    let observations = record_with(0.0, 0);
    assert!(observations.iter().all(healthy));
    let d = digest(&observations);
    println!("golden digest: {d:#018x}");
    assert_eq!(
        d, 0xce95_3b31_69b9_8a07,
        "the scene's physics changed (see the doc comment to re-record)"
    );
}

/// With free flight off, the golden scene is Rapier's solution of every
/// step of the sleeping scene (a box with a pad near it kept awake,
/// `grasper::sleep`; recorded when that rule came with flight near the
/// box). Flight differs from it in the jaws' last bits of f32
/// (`tests/flight.rs`), so the two digests differ.
#[test]
fn golden_digest_without_flight() {
    let d = digest(&record_scene(0.0, 0, true, false));
    assert_eq!(d, 0xf5ec_6dd6_8e57_4565, "got {d:#018x}");
}

/// With sleeping off, the golden scene is the scene from before sleeping
/// (the digest recorded then), bit for bit: sleeping is the only change.
#[test]
fn golden_digest_without_sleeping_is_the_scene_before_sleeping() {
    let d = digest(&record_scene(0.0, 0, false, false));
    assert_eq!(d, 0xb4e5_64a2_3b7c_d2d1, "got {d:#018x}");
}
