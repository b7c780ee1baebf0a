//! Replays the stored fuzz corpus `fuzz/corpus/experiment_config` through
//! the check the `cargo fuzz` target runs (`lab::fuzz`), on the stable
//! toolchain: no file panics, the corpus holds accepted and refused files,
//! and the hand-made seeds get the verdict they were written for.

use std::path::Path;

use sns::fuzz::{Replay, Verdict};

#[test]
fn experiment_config_corpus() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fuzz/corpus/experiment_config");
    Replay::run(&dir, lab::fuzz::experiment_config).check(
        "experiment_config",
        &[
            ("full.toml", Verdict::Accepted),
            ("sweep.toml", Verdict::Accepted),
            ("zero_reps.toml", Verdict::Refused("validate")),
            ("negative_noise.toml", Verdict::Refused("validate")),
            ("unknown_controller.toml", Verdict::Refused("read")),
            ("unknown_field.toml", Verdict::Refused("toml")),
        ],
    );
}
