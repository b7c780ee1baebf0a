//! The controller configuration reader: any text is read or refused; read
//! parameters build a network that compiles or is refused, never a panic.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(params) = pnp::ControllerParams::from_toml_str(text) {
            for v in pnp::Variant::ALL {
                let _ = sns::compile(&pnp::build(v, &params), 1.0 / 240.0);
            }
        }
    }
});
