//! The experiment configuration reader: `lab::fuzz::experiment_config`.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    lab::fuzz::experiment_config(data);
});
