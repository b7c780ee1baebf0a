//! The rig frame decoder: `rig::fuzz::frame`.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    rig::fuzz::frame(data);
});
