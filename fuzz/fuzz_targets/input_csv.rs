//! The input CSV reader (`sns::io`): any bytes are read or refused, never a panic.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let names = ["a".to_string(), "b".to_string()];
    if let Ok(table) = sns::io::read_inputs_from(data, std::path::Path::new("<fuzz>"), &names) {
        for i in 0..table.rows() {
            assert_eq!(table.row(i).len(), names.len());
        }
    }
});
