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
