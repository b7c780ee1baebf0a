//! The training data: a CSV with a `sequence` column, one column per
//! network input (by input name) and one `y:NEURON` column per target
//! neuron. Rows of a sequence are consecutive steps (row i of a sequence is
//! step i, inputs x_i and targets for y_i); every sequence starts from the
//! network's initial state. An empty target cell means "no target at this
//! step" (it is not scored; stored as NaN); every other cell must be a
//! finite number. The header, row and number rules are sns's
//! ([`sns::io::CsvTable`]), the ones of the network's input files.

use std::collections::{HashMap, HashSet};
use std::io::Read;
use std::path::{Path, PathBuf};

use sns::io::CsvTable;
use sns::CsvFault;

use crate::error::TrainError;
use crate::model::Model;

/// One sequence: `steps` rows of inputs (network input order) and targets
/// (the data set's target order), row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Sequence {
    pub label: String,
    pub steps: usize,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
}

/// A parsed data file for one network.
#[derive(Debug, Clone, PartialEq)]
pub struct Dataset {
    /// Target neurons (model indices), in column order.
    pub targets: Vec<usize>,
    /// Their names.
    pub target_names: Vec<String>,
    pub sequences: Vec<Sequence>,
}

impl Dataset {
    /// Reads and validates `path` against `model`'s inputs and neurons.
    pub fn load(path: &Path, model: &Model) -> Result<Self, TrainError> {
        let text = std::fs::read_to_string(path).map_err(|source| TrainError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::parse(&text, path, model)
    }

    /// Parses CSV `text` (named `path` in errors): the header's columns,
    /// then the rows, sequence by sequence.
    pub fn parse(text: &str, path: &Path, model: &Model) -> Result<Self, TrainError> {
        let error = |fault| data_error(path, model, fault);
        let mut table = CsvTable::new(text.as_bytes()).map_err(error)?;
        let cols = Columns::of(&table, path, model)?;
        let sequences = read_sequences(&mut table, &cols, path, model)?;
        if sequences.is_empty() {
            return Err(TrainError::NoSequences {
                path: path.to_path_buf(),
            });
        }
        Ok(Dataset {
            targets: cols.targets,
            target_names: cols.target_names,
            sequences,
        })
    }

    /// Number of scored target cells (non-empty, over every sequence).
    pub fn cells(&self) -> usize {
        self.sequences
            .iter()
            .map(|s| s.y.iter().filter(|v| !v.is_nan()).count())
            .sum()
    }

    /// Refuses `other` unless it has the same targets (for validation data).
    pub fn check_same_targets(&self, other: &Dataset, path: &Path) -> Result<(), TrainError> {
        if self.target_names != other.target_names {
            return Err(TrainError::OtherTargets {
                path: PathBuf::from(path),
                found: other.target_names.join(", "),
                expected: self.target_names.join(", "),
            });
        }
        Ok(())
    }
}

/// What each column of a data file is: the sequence label, network input
/// m, or the target of a neuron.
struct Columns {
    /// The `sequence` column.
    seq: usize,
    /// The column of each network input, in the network's input order.
    input: Vec<usize>,
    /// Target neurons (model indices), their names and columns, in column order.
    targets: Vec<usize>,
    target_names: Vec<String>,
    target_col: Vec<usize>,
}

impl Columns {
    /// The roles of `table`'s columns; refuses a header without
    /// `sequence`, with a column that is none of the three, without a
    /// column for an input of `model`, or without targets.
    fn of<R: Read>(table: &CsvTable<R>, path: &Path, model: &Model) -> Result<Self, TrainError> {
        let p = || path.to_path_buf();
        let header = table.header();
        let seq = header
            .iter()
            .position(|c| c == "sequence")
            .ok_or_else(|| TrainError::NoSequenceColumn { path: p() })?;
        let neuron: HashMap<&str, usize> = model
            .names
            .iter()
            .enumerate()
            .map(|(i, s)| (s.as_str(), i))
            .collect();
        let (mut targets, mut target_names, mut target_col) = (vec![], vec![], vec![]);
        for (c, name) in header.iter().enumerate() {
            if c == seq {
                continue;
            }
            if let Some(nm) = name.strip_prefix("y:") {
                let &i = neuron.get(nm).ok_or_else(|| TrainError::UnknownTarget {
                    path: p(),
                    column: name.clone(),
                })?;
                targets.push(i);
                target_names.push(nm.to_string());
                target_col.push(c);
            } else if !model.input_names.contains(name) {
                return Err(TrainError::UnknownColumn {
                    path: p(),
                    column: name.clone(),
                });
            }
        }
        let input = table
            .columns(&model.input_names)
            .map_err(|fault| data_error(path, model, fault))?;
        if targets.is_empty() {
            return Err(TrainError::NoTargets { path: p() });
        }
        Ok(Columns {
            seq,
            input,
            targets,
            target_names,
            target_col,
        })
    }
}

/// The rows of `table`, sequence by sequence: consecutive rows with one
/// label are one sequence; a label may not come back after another. An
/// empty target cell is NaN (not scored).
fn read_sequences<R: Read>(
    table: &mut CsvTable<R>,
    cols: &Columns,
    path: &Path,
    model: &Model,
) -> Result<Vec<Sequence>, TrainError> {
    let p = || path.to_path_buf();
    let error = |fault| data_error(path, model, fault);
    let mut sequences: Vec<Sequence> = Vec::new();
    let mut done: HashSet<String> = HashSet::new();
    while let Some(row) = table.next_row() {
        let row = row.map_err(error)?;
        let line = row.line;
        let label = row.cell(cols.seq);
        if label.is_empty() {
            return Err(TrainError::EmptySequenceLabel { path: p(), line });
        }
        let same = sequences.last().is_some_and(|s| s.label == label);
        if !same {
            if done.contains(label) {
                return Err(TrainError::SplitSequence {
                    path: p(),
                    line,
                    label: label.to_string(),
                });
            }
            if let Some(s) = sequences.last() {
                done.insert(s.label.clone());
            }
            sequences.push(Sequence {
                label: label.to_string(),
                steps: 0,
                x: Vec::new(),
                y: Vec::new(),
            });
        }
        let mut xs = Vec::with_capacity(cols.input.len());
        for &c in &cols.input {
            xs.push(table.number(&row, c).map_err(error)?);
        }
        let mut ys = Vec::with_capacity(cols.target_col.len());
        for &c in &cols.target_col {
            ys.push(if row.cell(c).is_empty() {
                f64::NAN
            } else {
                table.number(&row, c).map_err(error)?
            });
        }
        let s = sequences.last_mut().expect("pushed above");
        s.x.extend(xs);
        s.y.extend(ys);
        s.steps += 1;
    }
    Ok(sequences)
}

/// The data file's error for `fault` (rows named by their line).
fn data_error(path: &Path, model: &Model, fault: CsvFault) -> TrainError {
    let path = path.to_path_buf();
    match fault {
        CsvFault::Syntax(message) => TrainError::Csv { path, message },
        CsvFault::DuplicateColumn(column) => TrainError::DuplicateColumn { path, column },
        CsvFault::MissingColumn(column) => TrainError::MissingColumn {
            path,
            column,
            expected: model.input_names.join(", "),
        },
        CsvFault::Ragged {
            line,
            found,
            expected,
            ..
        } => TrainError::Ragged {
            path,
            line,
            found,
            expected,
        },
        CsvFault::BadCell {
            line,
            column,
            value,
            ..
        } => TrainError::BadCell {
            path,
            line,
            column,
            value,
        },
    }
}
