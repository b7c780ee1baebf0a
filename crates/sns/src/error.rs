//! Errors of the `sns` crate: every variant names the culprit (file, line,
//! item, field, value) so that a message alone tells the user what to fix.

use std::fmt;
use std::path::PathBuf;

/// Which item of a [`crate::NetworkSpec`] an error is about.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ItemRef {
    /// The TOML table name: `neuron`, `synapse`, `modulatory`, `input`,
    /// `short_term`, `plasticity`, `spiking_synapse`, `modulation` or `network`.
    pub kind: &'static str,
    /// Zero-based position within its kind (0 for `modulation` and `network`).
    pub index: usize,
    /// A human label, for example the neuron name or `grasp -> lift`.
    pub label: String,
}

impl fmt::Display for ItemRef {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.kind {
            "modulation" | "network" => write!(f, "[{}]", self.kind),
            _ if self.label.is_empty() => write!(f, "{} #{}", self.kind, self.index + 1),
            _ => write!(f, "{} #{} ({})", self.kind, self.index + 1, self.label),
        }
    }
}

/// A network description that cannot be compiled, or a TOML text that is not one.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SpecError {
    /// A number outside its allowed range (or not finite).
    #[error("{item}: {field} = {value} is not allowed ({rule})")]
    InvalidValue {
        item: ItemRef,
        field: &'static str,
        value: f64,
        rule: &'static str,
    },
    /// Two neurons share a name.
    #[error("{item}: duplicate neuron name {name:?}")]
    DuplicateName { item: ItemRef, name: String },
    /// A name that is empty or not usable as a CSV column.
    #[error("{item}: {field} {name:?} is not a valid name (non-empty, no commas, quotes or line breaks)")]
    BadName {
        item: ItemRef,
        field: &'static str,
        name: String,
    },
    /// A reference to a neuron that does not exist.
    #[error("{item}: {field} = {name:?} names no neuron of this network")]
    UnknownNeuron {
        item: ItemRef,
        field: &'static str,
        name: String,
    },
    /// A plasticity rule (`[[short_term]]`, `[[plasticity]]`) that cannot
    /// be compiled: `message` names the field and the value.
    #[error("{item}: {message}")]
    Plasticity {
        item: ItemRef,
        field: &'static str,
        message: String,
    },
    /// A learned value asked by a name no `[[plasticity]]` rule has.
    #[error("no learned value is named {name:?} (the network's are: {known})")]
    UnknownLearned { name: String, known: String },
    /// A network to write with learned values that is not the one they
    /// were learned in.
    #[error("the learned values are of another network ({found} rules, the file has {expected})")]
    OtherLearned { found: usize, expected: usize },
    /// A network with plasticity given to gradient training, whose
    /// gradients do not cover the plastic state.
    #[error("{kind} rule {number} ({target}) is not differentiable here: train's gradients do not cover plasticity (remove the network's [[plasticity]] and [[short_term]] entries to train it)")]
    NotDifferentiable {
        /// `plasticity` or `short_term`.
        kind: &'static str,
        /// One-based position among its kind.
        number: usize,
        /// The learned value's name, or the synapse `from -> to`.
        target: String,
    },
    /// A spiking neuron or synapse (docs/model.md, "Spiking neurons and
    /// synapses") that cannot be compiled: `message` names the field and
    /// the value.
    #[error("{item}: {message}")]
    Spiking {
        item: ItemRef,
        field: &'static str,
        message: String,
    },
    /// A spiking network given to gradient training.
    #[error("{what} not differentiable: a spike is a jump of h and of the synaptic conductances at a threshold crossing, whose derivative is 0 or undefined, so train's gradients cannot pass through spike events (train a network without spiking neurons and [[spiking_synapse]] entries)")]
    SpikesNotDifferentiable {
        /// Every spiking neuron and synapse, with `is` or `are`.
        what: String,
    },
    /// The network has no neurons at all.
    #[error("the network has no neurons (add at least one [[neuron]])")]
    NoNeurons,
    /// The time step is not a positive finite number.
    #[error("dt = {0} s is not allowed (must be finite and > 0)")]
    BadDt(f64),
    /// Neither the run nor the network file gives a time step.
    #[error("no time step: the file has no `dt` and --dt was not given")]
    NoDt,
    /// A modulation delay too long to keep the history of delayed outputs.
    #[error("{item}: delay = {delay} s at dt = {dt} s is {steps} steps; the history of delayed outputs would need more than {max} values")]
    DelayTooLong {
        item: ItemRef,
        delay: f64,
        dt: f64,
        steps: f64,
        max: usize,
    },
    /// More neurons, synapses or inputs than the compiled layout can index.
    #[error("the network has {count} {what}, more than the {max} it can hold")]
    TooLarge {
        what: &'static str,
        count: usize,
        max: usize,
    },
    /// [`crate::Params`] whose vectors no longer match the network's shape.
    #[error("the parameters do not match the network (a vector was resized)")]
    ParamsShape,
    /// The file is empty (or only whitespace and comments).
    #[error("the file is empty")]
    EmptyFile,
    /// TOML syntax or schema error (unknown field, wrong type ...).
    #[error("{message}")]
    Toml {
        message: String,
        /// One-based line of the error, when the parser knows it.
        line: Option<usize>,
    },
}

impl SpecError {
    /// The field the error is about, if it is about one.
    pub fn field(&self) -> Option<&'static str> {
        match self {
            SpecError::InvalidValue { field, .. }
            | SpecError::BadName { field, .. }
            | SpecError::UnknownNeuron { field, .. }
            | SpecError::Plasticity { field, .. }
            | SpecError::Spiking { field, .. } => Some(field),
            SpecError::DuplicateName { .. } => Some("name"),
            SpecError::DelayTooLong { .. } => Some("delay"),
            _ => None,
        }
    }

    /// The item the error is about, if it is about one.
    pub fn item(&self) -> Option<&ItemRef> {
        match self {
            SpecError::InvalidValue { item, .. }
            | SpecError::DelayTooLong { item, .. }
            | SpecError::DuplicateName { item, .. }
            | SpecError::BadName { item, .. }
            | SpecError::UnknownNeuron { item, .. }
            | SpecError::Plasticity { item, .. }
            | SpecError::Spiking { item, .. } => Some(item),
            _ => None,
        }
    }
}

/// A request for a state a batch does not hold.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum StateError {
    /// The index is not that of a state of the batch.
    #[error("state {index} asked of a batch of {len} states")]
    OutOfRange { index: usize, len: usize },
    /// A state of another network (another shape).
    #[error("a state of another network ({neurons} neurons, or another history; the batch's have {expected})")]
    OtherNetwork { neurons: usize, expected: usize },
}

/// An error while reading or writing a network file.
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    /// The file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// The file was read but its content is not a valid network.
    #[error("{}{}: {source}", path.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
    Spec {
        path: PathBuf,
        /// One-based line of the offending item, when known.
        line: Option<usize>,
        source: Box<SpecError>,
    },
}

/// An error in a CSV file of inputs or recorded outputs.
#[derive(Debug, thiserror::Error)]
pub enum CsvError {
    /// The file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// The header lacks a column the network needs.
    #[error("{path}: header has no column {column:?} (the network's inputs are: {expected})")]
    MissingColumn {
        path: PathBuf,
        column: String,
        expected: String,
    },
    /// A header names the same column twice.
    #[error("{path}: header names column {column:?} twice")]
    DuplicateColumn { path: PathBuf, column: String },
    /// A row whose cell count differs from the header's.
    #[error("{path}: row {row} has {found} cells, the header has {expected}")]
    Ragged {
        path: PathBuf,
        row: usize,
        found: usize,
        expected: usize,
    },
    /// A cell that is not a finite number.
    #[error("{path}: row {row}, column {column:?}: {value:?} is not a finite number")]
    BadCell {
        path: PathBuf,
        row: usize,
        column: String,
        value: String,
    },
    /// An input table with another number of columns than the network's inputs.
    #[error("the input table has {width} columns, the network has {expected} inputs")]
    WrongWidth { width: usize, expected: usize },
    /// More steps asked than the input table has rows.
    #[error("{steps} steps asked, the input table has only {rows} rows")]
    TooFewRows { steps: usize, rows: usize },
    /// An input table whose values do not fill `rows x width`.
    #[error("the input table holds {values} values, not rows x width = {rows} x {width}")]
    BadTable {
        values: usize,
        rows: usize,
        width: usize,
    },
    /// Writing the recording failed.
    #[error("cannot write the recording: {0}")]
    Write(#[source] std::io::Error),
    /// Any other CSV syntax problem.
    #[error("{path}: {message}")]
    Syntax { path: PathBuf, message: String },
}

/// A rule of the CSV tables broken ([`crate::io::CsvTable`]), without the
/// file: each reader turns it into its own error, naming the file and the
/// row (the input files count data rows) or the line (the training data).
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CsvFault {
    /// The CSV reader failed (bad UTF-8, quoting); its message says where.
    Syntax(String),
    /// The header names this column twice.
    DuplicateColumn(String),
    /// The header lacks this column.
    MissingColumn(String),
    /// A row with another number of cells than the header.
    Ragged {
        row: usize,
        line: u64,
        found: usize,
        expected: usize,
    },
    /// A cell that is not a finite number.
    BadCell {
        row: usize,
        line: u64,
        column: String,
        value: String,
    },
}
