//! The rig line reader: `rig::fuzz::lines`.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    rig::fuzz::lines(data);
});
