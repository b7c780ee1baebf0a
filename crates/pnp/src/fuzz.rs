//! The check of the `controller_config` fuzz target (`fuzz/fuzz_targets`),
//! also replayed over the stored corpus by `tests/fuzz_corpus.rs`: any bytes
//! are read or refused, never a panic; read parameters are written back and
//! read equal, and build the controller of every variant or are refused
//! with an error (a panic inside [`controller_config`] is a finding).

use sns::fuzz::Verdict;

use crate::{Controller, ControllerParams, PnpError, Task, Variant};

/// A controller configuration: refused as not UTF-8 (`utf8`), not the
/// format (`toml`), a parameter out of its range (`range`), or parameters
/// some variant's network does not compile with (`compile`, e.g. a delay
/// longer than the network can hold). Parameters that were read serialize to
/// TOML that reads back equal; accepted ones give a controller of each
/// variant on the default scene at 1/240 s.
pub fn controller_config(data: &[u8]) -> Verdict {
    let Ok(text) = std::str::from_utf8(data) else {
        return Verdict::Refused("utf8");
    };
    let params = match ControllerParams::from_toml_str(text) {
        Ok(p) => p,
        Err(PnpError::Config(_)) => return Verdict::Refused("toml"),
        Err(_) => return Verdict::Refused("range"),
    };
    let written = toml::to_string(&params).expect("parameters that were read can be written");
    let again = ControllerParams::from_toml_str(&written).expect("written parameters read back");
    assert_eq!(again, params, "the parameters read back differ:\n{written}");
    let scene = scene::SceneParams::default();
    for v in Variant::ALL {
        if Controller::new(v, &params, Task::of_scene(&scene), scene.dt_s).is_err() {
            return Verdict::Refused("compile");
        }
    }
    Verdict::Accepted
}
