//! The controller configuration reader: `pnp::fuzz::controller_config`.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    pnp::fuzz::controller_config(data);
});
