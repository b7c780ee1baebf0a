//! Errors of the `train` crate: every variant names the culprit (file, line,
//! column, parameter id or hyper-parameter and its value).

use std::path::PathBuf;

/// Everything that can be wrong with a training request.
#[derive(Debug, thiserror::Error)]
pub enum TrainError {
    /// The data file could not be read.
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// The CSV reader failed (bad UTF-8, quoting).
    #[error("{}: {message}", path.display())]
    Csv { path: PathBuf, message: String },
    /// No `sequence` column in the header.
    #[error("{}: header has no column \"sequence\"", path.display())]
    NoSequenceColumn { path: PathBuf },
    /// A network input has no column.
    #[error("{}: header has no column {column:?} (an input of the network; its inputs are: {expected})", path.display())]
    MissingColumn {
        path: PathBuf,
        column: String,
        expected: String,
    },
    /// A `y:NEURON` column names no neuron of the network.
    #[error("{}: column {column:?} names no neuron of the network", path.display())]
    UnknownTarget { path: PathBuf, column: String },
    /// A column that is neither `sequence`, an input nor `y:NEURON`.
    #[error("{}: column {column:?} is not \"sequence\", an input of the network or \"y:NEURON\"", path.display())]
    UnknownColumn { path: PathBuf, column: String },
    /// A column named twice.
    #[error("{}: header names column {column:?} twice", path.display())]
    DuplicateColumn { path: PathBuf, column: String },
    /// No `y:NEURON` column.
    #[error("{}: header has no target column (\"y:NEURON\")", path.display())]
    NoTargets { path: PathBuf },
    /// A row with another number of cells than the header.
    #[error("{}: line {line} has {found} cells, the header has {expected}", path.display())]
    Ragged {
        path: PathBuf,
        line: u64,
        found: usize,
        expected: usize,
    },
    /// A cell that is not a finite number.
    #[error("{}: line {line}, column {column:?}: {value:?} is not a finite number", path.display())]
    BadCell {
        path: PathBuf,
        line: u64,
        column: String,
        value: String,
    },
    /// An empty `sequence` label.
    #[error("{}: line {line}, column \"sequence\": the sequence label is empty", path.display())]
    EmptySequenceLabel { path: PathBuf, line: u64 },
    /// A sequence label seen again after another sequence.
    #[error("{}: line {line}, column \"sequence\": sequence {label:?} continues after another sequence (rows of a sequence must be consecutive)", path.display())]
    SplitSequence {
        path: PathBuf,
        line: u64,
        label: String,
    },
    /// A file with a header but no rows.
    #[error("{}: no data rows (every sequence needs at least one step)", path.display())]
    NoSequences { path: PathBuf },
    /// Training and validation data with different columns.
    #[error("{}: its target columns ({found}) differ from the training data's ({expected})", path.display())]
    OtherTargets {
        path: PathBuf,
        found: String,
        expected: String,
    },
    /// A `--learn` pattern that matches no parameter.
    #[error("--learn {pattern:?} matches no parameter of the network (ids: neuron.NAME.tau|bias|k|tau_m|beta, synapse.FROM->TO.w|v, input.INPUT->TO.gain, electrical.FROM->TO.g, neuron.NAME.channelJ.g|e, neuron.NAME.channelJ.a|b|c.k|slope|e|tau_max; k, tau_m, beta exist for neurons with a modulatory link)")]
    NoMatch { pattern: String },
    /// An empty `--learn` list or item.
    #[error("--learn {list:?}: empty parameter pattern")]
    EmptyPattern { list: String },
    /// A bad hyper-parameter.
    #[error("{name} = {value} is not allowed ({rule})")]
    BadHyper {
        name: &'static str,
        value: f64,
        rule: &'static str,
    },
    /// `--keep best` without validation data to choose the epoch by.
    #[error(
        "--keep best chooses the epoch by its validation loss: give --val V.csv (or --keep last)"
    )]
    KeepBestWithoutVal,
    /// The loss or a gradient became non-finite.
    #[error("the loss became non-finite at epoch {epoch} (lower --lr or clip gradients with --clip-grad)")]
    NonFinite { epoch: usize },
    /// The network file itself (or the trained parameters) are invalid.
    #[error(transparent)]
    Spec(#[from] sns::SpecError),
}
