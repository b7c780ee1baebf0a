//! The rig protocol's version-2 decoder with its MAC: `rig::fuzz::wire`.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    rig::fuzz::wire(data);
});
