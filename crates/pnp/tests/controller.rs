//! The controller's network interface: a network file must have exactly the
//! inputs the controller drives; its input buffer is the network's own size.

use pnp::{Controller, ControllerParams, PnpError, Task, Variant, INPUTS};

fn task() -> Task {
    Task::of_scene(&scene::SceneParams::default())
}

#[test]
fn an_input_the_controller_does_not_drive_is_refused_naming_it() {
    let mut spec = pnp::build(Variant::Velocity, &ControllerParams::default());
    spec.add_input("light", "d_go_x", 1.0);
    spec.add_input("sound", "d_go_x", 1.0);
    spec.add_input("light", "d_go_y", 1.0);
    let e = Controller::from_spec(Variant::Velocity, spec, task(), 1.0 / 240.0).unwrap_err();
    assert_eq!(e, PnpError::UnknownInputs("light, sound".into()), "{e}");
    assert!(e.to_string().contains("it drives gx, gy, gz"), "{e}");
}

#[test]
fn a_missing_input_is_named_and_a_full_network_steps() {
    let spec = pnp::build(Variant::Modulated, &ControllerParams::default());
    let mut ctl = Controller::from_spec(Variant::Modulated, spec.clone(), task(), 1.0 / 240.0)
        .expect("the built network has every input");
    assert_eq!(ctl.network().input_names().len(), INPUTS.len());
    let cmd = ctl.step_sensed([0.0; 3], [0.0; 3]);
    assert!(cmd.closure_m.is_finite());
    let mut text = spec.to_toml_string().unwrap();
    text = text.replace("name = \"F3\"", "name = \"F4\"");
    let renamed = sns::NetworkSpec::from_toml_str(&text).unwrap();
    let e = pnp::check_network(&renamed).unwrap_err();
    assert_eq!(e, PnpError::MissingNames("input F3".into()), "{e}");
}

/// The order in which the build used to list its inputs (order of first
/// appearance: per axis the gripper, object and target, then the forces).
const FIRST_APPEARANCE: [&str; 12] = [
    "gx", "ox", "tx", "gy", "oy", "ty", "gz", "oz", "tz", "F1", "F2", "F3",
];

#[test]
fn the_inputs_are_in_inputs_order_in_the_spec_its_file_and_the_compiled_network() {
    for v in Variant::ALL {
        let spec = pnp::build(v, &ControllerParams::default());
        assert_eq!(spec.input_names(), INPUTS, "{v}");
        let file = sns::NetworkSpec::from_toml_str(&spec.to_toml_string().unwrap()).unwrap();
        let net = sns::compile(&file, 1.0 / 240.0).unwrap();
        assert_eq!(net.input_names(), INPUTS, "{v}");
        // A file listing its inputs in another order runs in INPUTS order.
        let mut shuffled = spec.clone();
        shuffled.inputs.reverse();
        let ctl = Controller::from_spec(v, shuffled, task(), 1.0 / 240.0).unwrap();
        assert_eq!(ctl.network().input_names(), INPUTS, "{v}");
        assert_eq!(ctl.spec().input_names(), INPUTS, "{v}");
    }
}

#[test]
fn ordering_the_inputs_changes_no_number_of_a_run() {
    let spec = pnp::build(Variant::Modulated, &ControllerParams::default());
    let mut old = spec.clone();
    let rank = |n: &str| FIRST_APPEARANCE.iter().position(|m| *m == n).unwrap();
    old.inputs.sort_by_key(|i| rank(&i.name));
    assert_eq!(old.input_names(), FIRST_APPEARANCE);
    let dt = 1.0 / 240.0;
    let (a, b) = (
        sns::compile(&spec, dt).unwrap(),
        sns::compile(&old, dt).unwrap(),
    );
    let (mut sa, mut sb) = (a.state(), b.state());
    for t in 0..2000 {
        // Gantry sweeping over the object, forces rising: every row moves.
        let s = t as f64 / 2000.0;
        let x: Vec<f64> = INPUTS
            .iter()
            .enumerate()
            .map(|(i, _)| (s * (i as f64 + 1.0)).sin() * if i < 9 { 0.3 } else { 9.0 })
            .collect();
        let by_name = |net: &sns::Network| -> Vec<f64> {
            let names = net.input_names();
            names
                .iter()
                .map(|n| x[INPUTS.iter().position(|m| m == n).unwrap()])
                .collect()
        };
        a.step(&mut sa, &by_name(&a));
        b.step(&mut sb, &by_name(&b));
        let (ya, yb) = (sa.y(), sb.y());
        assert!(
            ya.iter().zip(yb).all(|(p, q)| p.to_bits() == q.to_bits()),
            "step {t}"
        );
    }
}
