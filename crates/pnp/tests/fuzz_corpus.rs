//! Replays the stored fuzz corpus `fuzz/corpus/controller_config` through
//! the check the `cargo fuzz` target runs (`pnp::fuzz`), on the stable
//! toolchain: no file panics, the corpus holds accepted and refused files,
//! and the hand-made seeds get the verdict they were written for.

use std::path::Path;

use sns::fuzz::{Replay, Verdict};

#[test]
fn controller_config_corpus() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fuzz/corpus/controller_config");
    Replay::run(&dir, pnp::fuzz::controller_config).check(
        "controller_config",
        &[
            ("modulation.toml", Verdict::Accepted),
            ("defaults.toml", Verdict::Accepted),
            ("bad_tau.toml", Verdict::Refused("range")),
            ("unknown_field.toml", Verdict::Refused("toml")),
            ("long_delay.toml", Verdict::Refused("compile")),
        ],
    );
}
