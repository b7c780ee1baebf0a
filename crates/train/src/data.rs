//! The training data: a CSV with a `sequence` column, one column per
//! network input (by input name) and one `y:NEURON` column per target
//! neuron. Rows of a sequence are consecutive steps (row i of a sequence is
//! step i, inputs x_i and targets for y_i); every sequence starts from the
//! network's initial state. An empty target cell means "no target at this
//! step" (it is not scored; stored as NaN); every other cell must be a
//! finite number.

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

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

    /// Parses CSV `text` (named `path` in errors).
    pub fn parse(text: &str, path: &Path, model: &Model) -> Result<Self, TrainError> {
        let p = || path.to_path_buf();
        let csv_err = |e: csv::Error| TrainError::Csv {
            path: p(),
            message: e.to_string(),
        };
        let mut rdr = csv::ReaderBuilder::new()
            .flexible(true)
            .trim(csv::Trim::All)
            .from_reader(text.as_bytes());
        let header: Vec<String> = rdr
            .headers()
            .map_err(csv_err)?
            .iter()
            .map(str::to_string)
            .collect();
        let mut seen = HashSet::new();
        for c in &header {
            if !seen.insert(c.as_str()) {
                return Err(TrainError::DuplicateColumn {
                    path: p(),
                    column: c.clone(),
                });
            }
        }
        let seq_col = header
            .iter()
            .position(|c| c == "sequence")
            .ok_or_else(|| TrainError::NoSequenceColumn { path: p() })?;
        let neuron: HashMap<&str, usize> = model
            .names
            .iter()
            .enumerate()
            .map(|(i, s)| (s.as_str(), i))
            .collect();
        let input: HashMap<&str, usize> = model
            .input_names
            .iter()
            .enumerate()
            .map(|(i, s)| (s.as_str(), i))
            .collect();
        // Column roles: input m, target t, or the sequence label.
        let mut input_col = vec![usize::MAX; model.input_names.len()];
        let (mut targets, mut target_names, mut target_col) = (vec![], vec![], vec![]);
        for (c, name) in header.iter().enumerate() {
            if c == seq_col {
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
            } else if let Some(&m) = input.get(name.as_str()) {
                input_col[m] = c;
            } else {
                return Err(TrainError::UnknownColumn {
                    path: p(),
                    column: name.clone(),
                });
            }
        }
        if let Some(m) = input_col.iter().position(|&c| c == usize::MAX) {
            return Err(TrainError::MissingColumn {
                path: p(),
                column: model.input_names[m].clone(),
                expected: model.input_names.join(", "),
            });
        }
        if targets.is_empty() {
            return Err(TrainError::NoTargets { path: p() });
        }

        let mut sequences: Vec<Sequence> = Vec::new();
        let mut done: HashSet<String> = HashSet::new();
        for rec in rdr.records() {
            let rec = rec.map_err(csv_err)?;
            let line = rec.position().map(|q| q.line()).unwrap_or(0);
            if rec.len() != header.len() {
                return Err(TrainError::Ragged {
                    path: p(),
                    line,
                    found: rec.len(),
                    expected: header.len(),
                });
            }
            let label = &rec[seq_col];
            if label.is_empty() {
                return Err(TrainError::EmptySequenceLabel { path: p(), line });
            }
            let cell = |c: usize| -> Result<f64, TrainError> {
                rec[c]
                    .parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| TrainError::BadCell {
                        path: p(),
                        line,
                        column: header[c].clone(),
                        value: rec[c].to_string(),
                    })
            };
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
            let mut xs = Vec::with_capacity(input_col.len());
            for &c in &input_col {
                xs.push(cell(c)?);
            }
            let mut ys = Vec::with_capacity(target_col.len());
            for &c in &target_col {
                ys.push(if rec[c].is_empty() {
                    f64::NAN
                } else {
                    cell(c)?
                });
            }
            let s = sequences.last_mut().expect("pushed above");
            s.x.extend(xs);
            s.y.extend(ys);
            s.steps += 1;
        }
        if sequences.is_empty() {
            return Err(TrainError::NoSequences { path: p() });
        }
        Ok(Dataset {
            targets,
            target_names,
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
