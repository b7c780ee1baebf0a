//! The pads' cavity pressure as an actuator (docs/scene.md, "Pad pressure
//! as an actuator"): its first-order dynamics against their closed form,
//! and the static squeeze at several commanded pressures against the
//! soft-jaw law at those pressures.

use grasper::{soft_jaw_force_n, Command, Env, SceneParams};

#[test]
fn the_commanded_pressure_follows_the_closed_form_of_the_lag() {
    let p = SceneParams::default();
    let (p0, target, tau, dt) = (p.pressure_psi, 1.5, p.pad_tau_s, p.dt_s);
    let mut env = Env::new(p.clone()).unwrap();
    env.reset(0);
    let hold = Command {
        gantry_m: [0.0; 3],
        closure_m: 0.0,
    };
    // Nothing commanded: the scene's pressure, untouched.
    env.step(&hold);
    assert_eq!(env.pad_pressure_psi().to_bits(), p0.to_bits());
    env.set_pad_pressure_psi(target);
    for n in 1..=240 {
        env.step(&hold);
        let t = f64::from(n) * dt;
        let exact = target + (p0 - target) * (-t / tau).exp();
        let got = env.pad_pressure_psi();
        assert!((got - exact).abs() < 1e-12, "step {n}: {got} vs {exact}");
    }
    // Out of range: clamped to [1 psi, pad_psi_max]; a reset restores the scene's.
    env.set_pad_pressure_psi(0.1);
    for _ in 0..2400 {
        env.step(&hold);
    }
    assert!((env.pad_pressure_psi() - 1.0).abs() < 1e-9);
    env.reset(0);
    assert_eq!(env.pad_pressure_psi(), p0);
}

/// Descends onto a light box with the pads commanded to `psi`, closes
/// fully and settles; the last observation.
fn squeeze_at(psi: f64) -> grasper::Observation {
    let params = SceneParams {
        object_mass_kg: 0.05,
        ..SceneParams::default()
    };
    let mut env = Env::new(params.clone()).unwrap();
    env.reset(0);
    env.set_pad_pressure_psi(psi);
    let g = params.object_grasp_point();
    let mut obs = env.step(&Command {
        gantry_m: g,
        closure_m: 0.0,
    });
    for step in 0..1280 {
        let closure_m = if step < 800 { 0.0 } else { params.jaw_travel_m };
        obs = env.step(&Command {
            gantry_m: g,
            closure_m,
        });
    }
    assert!((env.pad_pressure_psi() - psi).abs() < 1e-9);
    obs
}

#[test]
fn the_squeeze_at_a_commanded_pressure_follows_the_law_at_that_pressure() {
    let travel = SceneParams::default().jaw_travel_m;
    let mut totals = Vec::new();
    for psi in [1.2, 2.0, 3.0] {
        let obs = squeeze_at(psi);
        for i in 0..3 {
            let compression = travel - obs.jaw_positions_m[i];
            let expected = soft_jaw_force_n(psi, compression);
            assert!(expected > 0.5, "{psi} psi jaw {i} barely touches");
            let err = (obs.jaw_contact_forces_n[i] - expected).abs() / expected;
            assert!(
                err < 0.05,
                "{psi} psi jaw {i}: {} N vs the law's {expected} N",
                obs.jaw_contact_forces_n[i]
            );
        }
        totals.push(obs.jaw_contact_forces_n.iter().sum::<f64>());
    }
    // Stiffer pads squeeze harder at the same full closure.
    assert!(totals[0] < totals[1] && totals[1] < totals[2], "{totals:?}");
}
