//! The gantry's acceleration limit and the closure muscle's lag in the
//! lab's scene: off by default (the scene of before, bit for bit), and when
//! set, the laws of `scene::servo_axis_step` and `scene::lag_step`.

use grasper::{Command, Env, SceneParams};

/// Steps `env` `n` times under `cmd`; the gantry x and jaw-0 travel after each.
fn run(env: &mut Env, cmd: &Command, n: usize) -> Vec<(f64, f64)> {
    env.reset(1);
    (0..n)
        .map(|_| {
            let o = env.step(cmd);
            (o.gantry_m[0], o.jaw_positions_m[0])
        })
        .collect()
}

fn scene(set: &[(&str, f64)]) -> Env {
    let mut p = SceneParams::default();
    for &(name, v) in set {
        p.set_named(name, v).unwrap().unwrap();
    }
    Env::new(p).unwrap()
}

#[test]
fn the_gantry_ramps_at_its_acceleration_limit() {
    let cmd = Command {
        gantry_m: [0.1, 0.0, 0.0],
        closure_m: 0.0,
    };
    let (dt, a, feed) = (1.0 / 240.0, 0.5, 0.1);
    let got = run(&mut scene(&[("gantry_accel_m_s2", a)]), &cmd, 120);
    let (mut x, mut v) = (0.0, 0.0);
    for (i, &(gx, _)) in got.iter().enumerate() {
        (x, v) = scene::servo_axis_step(x, v, 0.1, feed, a, dt);
        assert_eq!(gx.to_bits(), x.to_bits(), "step {i}");
    }
    // Half a second: a ramp to the speed limit in feed / a = 0.2 s, then
    // at the speed limit (to within the discrete steps' half step).
    let (t, t1) = (120.0 * dt, feed / a);
    let ideal = 0.5 * a * t1 * t1 + feed * (t - t1);
    assert!((x - ideal).abs() < feed * dt, "{x} vs {ideal}");
    // Without the limit the axis is at its speed at once.
    let free = run(&mut scene(&[]), &cmd, 2);
    assert!((free[1].0 - 2.0 * feed * dt).abs() < 1e-15, "{:?}", free[1]);
}

#[test]
fn the_jaws_follow_the_closure_through_the_muscle_lag() {
    let cmd = Command {
        gantry_m: [0.0; 3],
        closure_m: 0.02,
    };
    let tau = 0.5;
    // One time constant: the lagged closure is 63 % of the command, and
    // the jaws (in the air, on their servo springs) follow it closely.
    let lagged = run(&mut scene(&[("muscle_tau_s", tau)]), &cmd, 120);
    let travel = lagged[119].1;
    let expect = 0.02 * (1.0 - (-1.0_f64).exp());
    assert!(
        (travel - expect).abs() < 0.1 * expect,
        "{travel} vs {expect}"
    );
    // Without the lag the carrier moves at the jaw speed limit and is there
    // after 0.2 s.
    let fast = run(&mut scene(&[]), &cmd, 120);
    assert!(fast[119].1 > 0.019, "{}", fast[119].1);
}

#[test]
fn zero_limit_and_zero_lag_are_the_scene_without_them_bit_for_bit() {
    let cmd = Command {
        gantry_m: [0.05, -0.03, -0.2],
        closure_m: 0.01,
    };
    let d = run(&mut scene(&[]), &cmd, 200);
    let z = run(
        &mut scene(&[("gantry_accel_m_s2", 0.0), ("muscle_tau_s", 0.0)]),
        &cmd,
        200,
    );
    let bits = |v: &[(f64, f64)]| -> Vec<(u64, u64)> {
        v.iter().map(|x| (x.0.to_bits(), x.1.to_bits())).collect()
    };
    assert_eq!(bits(&d), bits(&z));
    assert_ne!(
        bits(&d),
        bits(&run(&mut scene(&[("muscle_tau_s", 0.2)]), &cmd, 200))
    );
}
