//! A virtual rig serves any scene: its closure muscle follows the commanded
//! closure with the lag `muscle_tau_s` set, and a scene equal to its base's
//! (however it was built) is served bit for bit the same.

use std::collections::BTreeMap;
use std::time::Duration;

use rig::virtual_rig::spawn_in_memory;
use rig::{Body, Frame, Link, RigScene, Role, SessionId, VirtualParams, Wire};

/// Waits for the next frame the test asks for and returns its body; the
/// host's wire takes the session the rig's frames name (protocol version 2,
/// docs/rig-protocol.md section 4a).
fn next(link: &mut impl Link, wire: &mut Wire, want: impl Fn(&Body) -> bool) -> Body {
    for _ in 0..1000 {
        if let Some(line) = link.recv_line(Duration::from_secs(5)).unwrap() {
            if let Ok(sealed) = wire.open(&line) {
                wire.session = sealed.session;
                if want(&sealed.frame.body) {
                    return sealed.frame.body;
                }
            }
        }
    }
    panic!("the rig did not answer");
}

/// Closes the jaws fully (in the air, gantry at home) for `ticks` lockstep
/// ticks of 60 ms and returns each state's (rig time s, muscle psi, pad 1 psi).
fn close_in_air(params: VirtualParams, ticks: usize) -> Vec<(f64, f64, f64)> {
    let (mut link, handle) = spawn_in_memory(params, None).unwrap();
    let mut wire = Wire::new(None, SessionId { host: 7, rig: 0 });
    let mut seq = 0;
    let mut send = |link: &mut rig::link::MemoryLink, wire: &Wire, body: Body| {
        seq += 1;
        link.send_line(&wire.encode(&Frame { seq, body })).unwrap();
    };
    send(
        &mut link,
        &wire,
        Body::Hello {
            role: Role::Host,
            name: "test".into(),
            version: "0".into(),
            time_scale: 10.0,
            lockstep_tick_s: Some(0.06),
        },
    );
    next(&mut link, &mut wire, |b| matches!(b, Body::Hello { .. }));
    send(
        &mut link,
        &wire,
        Body::Rearm {
            zero: false,
            reset_seed: Some(4),
            mass_g: None,
        },
    );
    next(
        &mut link,
        &mut wire,
        |b| matches!(b, Body::Event { name, .. } if name == "armed"),
    );
    let mut trace = Vec::new();
    for _ in 0..ticks {
        send(
            &mut link,
            &wire,
            Body::Command {
                gantry_mm: [0.0; 3],
                feed_mm_s: 50.0,
                closure_mm: 28.0,
                pad_psi: 1.5,
                flags: 0,
            },
        );
        if let Body::State {
            rig_time_s,
            pressure_psi: p,
            ..
        } = next(&mut link, &mut wire, |b| matches!(b, Body::State { .. }))
        {
            trace.push((rig_time_s, p[0], p[1]));
        }
    }
    handle.stop().unwrap();
    trace
}

/// The hardware rig with the scene values `set` changed.
fn hardware(set: &[(&str, f64)]) -> VirtualParams {
    let set: BTreeMap<String, f64> = set.iter().map(|&(k, v)| (k.to_string(), v)).collect();
    let mut p = VirtualParams::of_scene(RigScene::Hardware, 173.4, 1, 10.0, true);
    p.scene_params = RigScene::Hardware.with_set(&set, 173.4).unwrap();
    p
}

/// Rig time (s) at which the muscle first reads 63 % of its full 13.5 psi.
fn rise_time_s(trace: &[(f64, f64, f64)]) -> f64 {
    let full = 13.5;
    trace
        .iter()
        .find(|t| t.1 >= (1.0 - (-1.0_f64).exp()) * full)
        .map_or(f64::INFINITY, |t| t.0)
}

#[test]
fn the_muscle_rises_with_the_lag_set_and_the_base_scene_is_served_bit_for_bit() {
    let base = close_in_air(
        VirtualParams::of_scene(RigScene::Hardware, 173.4, 1, 10.0, true),
        30,
    );
    // The same scene built by name, with its own values set: the same bits.
    let same = close_in_air(
        hardware(&[("muscle_tau_s", 0.3), ("psi_quantum", 0.0023)]),
        30,
    );
    let bits = |t: &[(f64, f64, f64)]| -> Vec<[u64; 3]> {
        t.iter()
            .map(|x| [x.0.to_bits(), x.1.to_bits(), x.2.to_bits()])
            .collect()
    };
    assert_eq!(bits(&base), bits(&same));
    // A first-order lag reaches 63 % in one time constant; each state is
    // the mean of the samples of its tick, about half a tick late.
    let (t3, t9) = (
        rise_time_s(&base),
        rise_time_s(&close_in_air(hardware(&[("muscle_tau_s", 0.9)]), 30)),
    );
    assert!((0.3..=0.42).contains(&t3), "tau 0.3 s: {t3} s");
    assert!((0.9..=1.02).contains(&t9), "tau 0.9 s: {t9} s");
    // No lag: full closure within the first tick.
    let none = close_in_air(hardware(&[("muscle_tau_s", 0.0)]), 3);
    assert!(none[1].1 > 13.4, "{none:?}");
    // The pad sensors follow their gain and counts: in the air a pad reads
    // its pressure plus offset, a whole number of counts.
    let q = close_in_air(
        hardware(&[("psi_quantum", 0.01), ("pad_noise_psi", 0.0)]),
        3,
    );
    for t in q {
        assert!(((t.2 / 0.01).round() * 0.01 - t.2).abs() < 1e-12, "{}", t.2);
        assert!((t.2 - 1.5).abs() <= 0.05 + 0.005, "{}", t.2);
    }
}

#[test]
fn a_trial_on_a_changed_scene_records_it_in_run_toml_and_replays() {
    use std::sync::atomic::AtomicBool;
    let set: BTreeMap<String, f64> = [("muscle_tau_s".to_string(), 0.5)].into();
    let mut rig = VirtualParams::of_scene(RigScene::Hardware, 173.4, 1, 10.0, true);
    rig.scene_params = RigScene::Hardware.with_set(&set, 173.4).unwrap();
    let (link, handle) = spawn_in_memory(rig, None).unwrap();
    let mut trial = rig::RigTrial::new(pnp::Variant::Modulated, RigScene::Hardware);
    trial.set_scene(set).unwrap();
    trial.host.time_scale = 10.0;
    trial.host.lockstep = true;
    trial.host.max_time_s = 6.0;
    let mut s = rig::Session::open_clock(link, 10.0, trial.host.lockstep_tick_s()).unwrap();
    let log = rig::run_trial(&mut s, &trial, &AtomicBool::new(false)).unwrap();
    handle.stop().unwrap();
    let dir = tempfile::tempdir().unwrap();
    rig::write_trial(dir.path(), &trial, &log).unwrap();
    let run = std::fs::read_to_string(dir.path().join("run.toml")).unwrap();
    assert!(run.contains("muscle_tau_s = 0.5"), "{run}");
    assert!(rig::replay(dir.path()).unwrap().network_ticks > 10);
}
