//! The check of the `experiment_config` fuzz target (`fuzz/fuzz_targets`),
//! also replayed over the stored corpus by `tests/fuzz_corpus.rs`: any bytes
//! are read or refused, never a panic; a configuration that validates is
//! checked further (a panic inside [`experiment_config`] is a finding).

use sns::fuzz::Verdict;

use crate::experiment::{ExperimentConfig, GROUPS};
use crate::LabError;

/// Most sweep points whose parameters are checked one by one.
const MAX_POINTS: usize = 256;

/// An experiment configuration: refused as not UTF-8 (`utf8`), not the
/// format (`toml`), a value refused while reading (`read`: an unknown
/// controller or parameter, a value out of its range) or a configuration
/// that does not validate (`validate`). An accepted configuration survives
/// the JSON round trip of `manifest.json` unchanged; with at most
/// [`MAX_POINTS`] sweep points, every point has valid controller parameters,
/// every trial's representative point is its own representative, and
/// `total_trials` is the product of controllers, points, repetitions,
/// groups and objects.
pub fn experiment_config(data: &[u8]) -> Verdict {
    let Ok(text) = std::str::from_utf8(data) else {
        return Verdict::Refused("utf8");
    };
    let cfg = match ExperimentConfig::from_toml_str(text) {
        Ok(cfg) => cfg,
        Err(LabError::ConfigFile { .. }) => return Verdict::Refused("toml"),
        Err(_) => return Verdict::Refused("read"),
    };
    if cfg.validate().is_err() {
        return Verdict::Refused("validate");
    }
    let json = serde_json::to_string(&cfg).expect("a configuration can be written as JSON");
    let again: ExperimentConfig = serde_json::from_str(&json).expect("its JSON reads back");
    assert_eq!(
        again, cfg,
        "the configuration read back from JSON differs:\n{json}"
    );

    let points = cfg
        .sweeps
        .iter()
        .try_fold(1usize, |n, s| n.checked_mul(s.values.len()));
    let Some(points) = points.filter(|&n| n <= MAX_POINTS) else {
        return Verdict::Accepted;
    };
    let all = cfg.sweep_points();
    assert_eq!(all.len(), points);
    for (p, point) in all.iter().enumerate() {
        let params = cfg
            .params_at(point)
            .unwrap_or_else(|e| panic!("sweep point {point:?}: {e}"));
        params
            .validate()
            .unwrap_or_else(|e| panic!("sweep point {point:?}: {e}"));
        for c in 0..cfg.controllers.len() {
            let r = cfg.representative(c, p);
            assert!(r < points, "representative {r} of point {p}");
            assert_eq!(cfg.representative(c, r), r, "controller {c}, point {p}");
        }
    }
    let total = [
        cfg.controllers.len(),
        points,
        cfg.reps as usize,
        GROUPS as usize,
        cfg.objects as usize,
    ]
    .iter()
    .try_fold(1usize, |n, &k| n.checked_mul(k))
    .expect("the trial count fits in usize");
    assert_eq!(cfg.total_trials(), total);
    Verdict::Accepted
}
