//! Trials, experiments, training workflows, demos and benchmarks for snsgrasp.
//!
//! Single closed-loop trials ([`trial`]) and the Fig. 5 / Table 1
//! experiment ([`experiment`]); the table of every settable parameter
//! ([`params`]); training runs as files ([`fit`]) and the authors' training
//! of sensory layer 2 ([`layer2`]); the Fig. 2 modulation demo ([`demo`]),
//! the SNS speed measurement ([`bench`](mod@bench)), network runs recorded to CSV
//! ([`simulate`]) and the commented network files of `export-network`
//! ([`network_doc`]).
//!
//! Not here: writing result files and drawing figures (crate `report`), the
//! network, scene and controller themselves (crates `sns`, `scene` and
//! `grasper`, `pnp`).

use std::path::PathBuf;

pub mod bench;
pub mod demo;
pub mod experiment;
pub mod fit;
pub mod fuzz;
pub mod layer2;
pub mod learn;
pub mod network_doc;
pub mod network_figure;
pub mod params;
mod resume;
pub mod simulate;
pub mod trial;
pub mod tune;

pub use pnp::Outcome;

/// Everything that can go wrong in `lab`; each variant names the culprit.
#[derive(thiserror::Error, Debug)]
pub enum LabError {
    /// Reading, writing, syncing or renaming a file failed.
    #[error("I/O error on {}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// A benchmark argument out of its range.
    #[error("bench: {field} = {value} is not allowed ({rule})")]
    Bench {
        field: &'static str,
        value: String,
        rule: &'static str,
    },
    /// A network that does not compile.
    #[error(transparent)]
    Network(sns::SpecError),
    /// A network run refused its inputs (the table's width or length).
    #[error(transparent)]
    Simulate(sns::CsvError),
    /// Writing a result file or drawing a figure failed.
    #[error(transparent)]
    Report(#[from] report::ReportError),
    /// The grasper scene refused its parameters.
    #[error(transparent)]
    Grasper(#[from] grasper::GrasperError),
    /// The controller refused its parameters.
    #[error(transparent)]
    Pnp(#[from] pnp::PnpError),
    /// Reading a CSV file failed.
    #[error("cannot read CSV {}: {source}", path.display())]
    CsvRead { path: PathBuf, source: csv::Error },
    /// Reading a JSON file failed.
    #[error("cannot read JSON {}: {source}", path.display())]
    JsonRead {
        path: PathBuf,
        source: serde_json::Error,
    },
    /// A value of a trial's or an experiment's configuration (an option, a
    /// config file entry) breaks its rule.
    #[error("invalid {field} = {value}: {rule}")]
    Config {
        field: String,
        value: String,
        rule: String,
    },
    /// A config file (`--config` of `experiment` or `trial`) cannot be parsed.
    #[error("cannot read config file {}: {message}", path.display())]
    ConfigFile { path: PathBuf, message: String },
    /// The output folder holds another experiment: each field that
    /// differs (a path such as `config.params.k`), its value there and now.
    #[error(
        "{} holds a different experiment ({}); use another --out or the same configuration",
        dir.display(),
        list_differences(differences)
    )]
    ManifestMismatch {
        dir: PathBuf,
        differences: Vec<(String, String, String)>,
    },
    /// The output folder holds another tune: each field of its `tune.json`
    /// that differs (a path such as `spec.seed`), its value there and now.
    #[error(
        "{} holds a different tune ({}); use another --out or the same options",
        dir.display(),
        list_differences(differences)
    )]
    TuneMismatch {
        dir: PathBuf,
        differences: Vec<(String, String, String)>,
    },
    /// A row of a trials file or journal does not fit the experiment.
    #[error("{}, line {line}: {message}", path.display())]
    Journal {
        path: PathBuf,
        line: usize,
        message: String,
    },
    /// Another live process holds the experiment folder.
    #[error(
        "{} is in use by another experiment (process {pid}, see its experiment.lock); \
         wait for it to finish or use another --out",
        dir.display()
    )]
    Locked { dir: PathBuf, pid: u32 },
    /// Writing failed during a run; the journal keeps the finished trials.
    #[error(
        "{source}; the {done} finished trials are kept in {}: fix the cause (disk space, \
         permissions) and run the same command again to resume",
        journal.display()
    )]
    Interrupted {
        source: Box<LabError>,
        journal: PathBuf,
        done: usize,
    },
    /// Shards cannot be merged.
    #[error("cannot merge: {0}")]
    Merge(String),
    /// The worker thread pool cannot be started.
    #[error("cannot start the thread pool: {0}")]
    ThreadPool(String),
    /// A network file cannot be read or parsed.
    #[error(transparent)]
    NetworkFile(#[from] sns::FileError),
    /// A network file is invalid as a whole (e.g. at its dt).
    #[error("{}: {message}", path.display())]
    NetworkInvalid { path: PathBuf, message: String },
    /// A network file without `dt` where the file's dt is required.
    #[error("{}: no time step: the file has no `dt`", path.display())]
    NoDt { path: PathBuf },
    /// A training request or its data is refused.
    #[error(transparent)]
    Train(#[from] train::TrainError),
    /// An option's value refused by the check that follows it (the
    /// message names the option, its cause says why).
    #[error("{flag}")]
    Flag {
        flag: String,
        #[source]
        source: Box<LabError>,
    },
    /// Options that cannot go together or a value out of range; the
    /// message names them.
    #[error("{0}")]
    Usage(String),
}

/// `field: X there, Y now; ...`, at most 12 of them.
fn list_differences(d: &[(String, String, String)]) -> String {
    const SHOWN: usize = 12;
    let mut s: Vec<String> = d
        .iter()
        .take(SHOWN)
        .map(|(f, there, now)| format!("{f}: {there} there, {now} now"))
        .collect();
    if d.len() > SHOWN {
        s.push(format!("and {} more", d.len() - SHOWN));
    }
    s.join("; ")
}

/// An error and its causes, once each, joined by `: ` (how the `snsgrasp`
/// command line prints an error, and the text of the Python module's
/// `ValueError`): a cause whose text the message so far already contains
/// is not repeated.
pub fn error_chain(e: &(dyn std::error::Error + 'static)) -> String {
    let mut msg = String::new();
    let mut cause = Some(e);
    while let Some(c) = cause {
        let text = c.to_string();
        if !msg.contains(&text) {
            if !msg.is_empty() {
                msg.push_str(": ");
            }
            msg.push_str(&text);
        }
        cause = c.source();
    }
    msg
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn error_chain_joins_causes_once_each() {
        let inner = LabError::Usage("k = -5 is out of range".into());
        let e = LabError::Flag {
            flag: "--set k=-5".into(),
            source: Box::new(inner),
        };
        assert_eq!(error_chain(&e), "--set k=-5: k = -5 is out of range");
        // A cause its parent already quotes is not repeated.
        let e = LabError::Interrupted {
            source: Box::new(LabError::Usage("disk full".into())),
            journal: "j.csv".into(),
            done: 3,
        };
        let text = error_chain(&e);
        assert_eq!(text.matches("disk full").count(), 1, "{text}");
        assert_eq!(text, e.to_string());
    }
}
