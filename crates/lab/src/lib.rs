//! Trials, protocols, metrics, result files and plots for snsgrasp.
//!
//! The result-file writers ([`files`]), the declarative chart layer that
//! draws the paper's figures ([`plot`]), the Fig. 2 modulation demo
//! ([`demo`]) and the SNS speed measurement ([`bench`]).

use std::path::PathBuf;

pub mod bench;
pub mod demo;
pub mod files;
pub mod plot;
pub mod trial;

/// Everything that can go wrong in `lab`; each variant names the culprit.
#[derive(thiserror::Error, Debug)]
pub enum LabError {
    /// Reading, writing, syncing or renaming a file failed.
    #[error("I/O error on {}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// Drawing a figure failed (a plotters backend or font error).
    #[error("cannot draw figure {}: {message}", path.display())]
    Plot { path: PathBuf, message: String },
    /// The grasper scene refused its parameters.
    #[error(transparent)]
    Grasper(#[from] grasper::GrasperError),
    /// The controller refused its parameters.
    #[error(transparent)]
    Pnp(#[from] pnp::PnpError),
    /// Serializing rows to CSV failed.
    #[error("cannot write CSV {}: {source}", path.display())]
    Csv { path: PathBuf, source: csv::Error },
    /// Serializing a value to JSON failed.
    #[error("cannot write JSON {}: {source}", path.display())]
    Json {
        path: PathBuf,
        source: serde_json::Error,
    },
}
