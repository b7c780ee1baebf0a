//! What `lab` and `rig` both write: result files written atomically
//! ([`files`]), where two plans or manifests differ ([`diff`]), the append-only journal of finished trials ([`journal`]),
//! the one-process-per-folder lock ([`lock`]), the declarative chart layer that draws every figure
//! ([`plot`]), and the build that produced a folder ([`BuildInfo`]).
//!
//! It knows nothing of networks, scenes or trials: rows and values bring
//! their own format through `serde`, figures are plain data.

use serde::{Deserialize, Serialize};

pub mod diff;
mod error;
pub mod files;
pub mod journal;
pub mod lock;
pub mod plot;

pub use error::ReportError;
pub use files::{write_atomic, write_csv_atomic, write_json_atomic, AtomicFile};

/// The build of the program that wrote a folder (`manifest.json`'s `build`):
/// a resume or merge by another build is refused naming the field.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct BuildInfo {
    /// The package version (`CARGO_PKG_VERSION`).
    pub version: String,
    /// The git commit the program was built from, `null` when unknown.
    pub commit: Option<String>,
    /// FNV-1a 64 digest (hex) of the default scene and controller
    /// parameters as JSON: changes with any default of the physics or the controller.
    pub defaults_digest: String,
}

impl BuildInfo {
    /// This build, with `defaults` (the default parameters its results
    /// depend on, serialized to JSON) digested into `defaults_digest`.
    pub fn current<D: Serialize>(defaults: &D) -> BuildInfo {
        let commit = env!("SNSGRASP_GIT_COMMIT");
        // Plain structs of numbers: serializing cannot fail.
        let defaults = serde_json::to_string(defaults).unwrap_or_default();
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for b in defaults.bytes() {
            h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
        }
        BuildInfo {
            version: env!("CARGO_PKG_VERSION").into(),
            commit: (!commit.is_empty()).then(|| commit.to_string()),
            defaults_digest: format!("{h:016x}"),
        }
    }
}
