//! The network TOML reader: `sns::fuzz::network_toml`.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    sns::fuzz::network_toml(data);
});
