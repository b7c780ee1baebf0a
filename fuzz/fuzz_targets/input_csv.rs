//! The input CSV reader: `sns::fuzz::input_csv`.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    sns::fuzz::input_csv(data);
});
