//! The network TOML reader: any text is parsed or refused, never a panic;
//! a parsed network compiles or is refused, and a compiled one steps.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(spec) = sns::NetworkSpec::from_toml_str(text) {
            let dt = spec.dt.unwrap_or(1e-3);
            if let Ok(net) = sns::compile(&spec, dt) {
                let mut state = net.state();
                let inputs = vec![0.5; spec.input_names().len()];
                for _ in 0..3 {
                    net.step(&mut state, &inputs);
                }
            }
        }
    }
});
