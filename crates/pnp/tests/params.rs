//! Controller parameters: setting by name never leaves a refused value in
//! place, and the configuration reader refuses bad input by name.

use pnp::{ControllerParams, PnpError};

#[test]
fn a_refused_value_leaves_the_parameters_unchanged() {
    let before = ControllerParams::default();
    for (name, value) in [("k", -1.0), ("tau_grasp", f64::NAN), ("beta", 2.0)] {
        let mut p = before.clone();
        let err = p.set(name, value).expect_err(name);
        match &err {
            PnpError::OutOfRange {
                name: n, value: v, ..
            } => {
                assert_eq!(n, name);
                assert!(v.to_bits() == value.to_bits(), "{err}");
            }
            other => panic!("{name}: {other:?}"),
        }
        assert_eq!(p, before, "{name} = {value} stayed in place");
        let mut q = before.clone();
        assert!(q.set_assignment(&format!("{name}={value}")).is_err());
        assert_eq!(q, before);
    }
    let mut p = before.clone();
    assert!(matches!(p.set("no_such", 1.0), Err(PnpError::UnknownParam(n)) if n == "no_such"));
    assert_eq!(p, before);
    p.set("k", 2.0).unwrap();
    assert_eq!(p.get("k"), Some(2.0));
}

#[test]
fn the_controller_configuration_reader_refuses_by_name() {
    let p = ControllerParams::from_toml_str("k = 2.0\n").unwrap();
    assert_eq!(p.get("k"), Some(2.0));
    let err = ControllerParams::from_toml_str("k = -3.0\n").unwrap_err();
    assert!(err.to_string().contains("k = -3"), "{err}");
    let err = ControllerParams::from_toml_str("kk = 1.0\n").unwrap_err();
    assert!(err.to_string().contains("kk"), "{err}");
    let err = ControllerParams::from_toml_str("k = \"x\"\n").unwrap_err();
    assert!(matches!(err, PnpError::Config(_)), "{err}");
}
