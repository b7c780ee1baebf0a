//! The error of every writer and drawer of the crate.
//!
//! Its own file so that `files` and `plot`, which return it, import
//! nothing from the crate root that re-exports them.

use std::path::PathBuf;

/// Everything that can go wrong writing a result; each variant names the file.
#[derive(thiserror::Error, Debug)]
pub enum ReportError {
    /// Reading, writing, syncing or renaming a file failed.
    #[error("I/O error on {}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// Serializing rows to CSV failed.
    #[error("cannot write CSV {}: {source}", path.display())]
    Csv { path: PathBuf, source: csv::Error },
    /// Serializing a value to JSON failed.
    #[error("cannot write JSON {}: {source}", path.display())]
    Json {
        path: PathBuf,
        source: serde_json::Error,
    },
    /// Drawing a figure failed (a plotters backend or font error).
    #[error("cannot draw figure {}: {message}", path.display())]
    Plot { path: PathBuf, message: String },
    /// Another live process holds the result folder (its `experiment.lock`).
    #[error(
        "{} is in use by another experiment (process {pid}, see its experiment.lock); \
         wait for it to finish or use another --out",
        dir.display()
    )]
    Locked { dir: PathBuf, pid: u32 },
}
