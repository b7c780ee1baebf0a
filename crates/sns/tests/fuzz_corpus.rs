//! Replays the stored fuzz corpus of `sns` (`fuzz/corpus/network_toml`,
//! `fuzz/corpus/input_csv`) through the checks the `cargo fuzz` targets run
//! (`sns::fuzz`), on the stable toolchain: no file panics, each corpus holds
//! accepted and refused files, and the hand-made seeds get the verdict they
//! were written for.

use std::path::{Path, PathBuf};

use sns::fuzz::{self, Replay, Verdict};

fn corpus(target: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fuzz/corpus")
        .join(target)
}

#[test]
fn network_toml_corpus() {
    Replay::run(&corpus("network_toml"), fuzz::network_toml).check(
        "network_toml",
        &[
            ("one_neuron.toml", Verdict::Accepted),
            ("two_neurons.toml", Verdict::Accepted),
            ("negative_tau.toml", Verdict::Refused("spec")),
            ("unclosed_table.toml", Verdict::Refused("toml")),
            ("comments_only.toml", Verdict::Refused("empty")),
            ("no_neurons.toml", Verdict::Refused("spec")),
            ("delay_too_long.toml", Verdict::Refused("compile")),
        ],
    );
}

#[test]
fn input_csv_corpus() {
    Replay::run(&corpus("input_csv"), fuzz::input_csv).check(
        "input_csv",
        &[
            ("two_rows.csv", Verdict::Accepted),
            ("reordered.csv", Verdict::Accepted),
            ("not_a_number.csv", Verdict::Refused("read")),
            ("missing_column.csv", Verdict::Refused("read")),
            ("ragged.csv", Verdict::Refused("read")),
        ],
    );
}
