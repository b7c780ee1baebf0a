//! The experiment configuration reader: any text is read or refused, and a
//! read configuration validates or is refused, never a panic.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(cfg) = lab::experiment::ExperimentConfig::from_toml_str(text) {
            if cfg.validate().is_ok() {
                let _ = cfg.params_at(&[]).expect("a valid config has its parameters");
                let _ = cfg.total_trials();
            }
        }
    }
});
