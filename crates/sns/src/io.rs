//! CSV files of inputs and recordings.
//!
//! Inputs: a header of input names (other columns, such as `step`, are
//! ignored) and one row per step; row i is x_i. Recordings: a header
//! `step,<neuron names>` and one row per step, every value printed in
//! Rust's shortest round-trip form, so reading it back gives the same bits.

use std::fs::File;
use std::io::Write;
use std::path::Path;

use crate::error::CsvError;
use crate::network::{Network, State, Var};

/// Input rows for a network, `values[row * width + column]`.
#[derive(Debug, Clone, PartialEq)]
pub struct InputTable {
    /// Column count (the network's number of inputs).
    pub width: usize,
    /// Number of rows (steps); counted even when `width` is 0.
    pub rows: usize,
    /// Row-major values.
    pub values: Vec<f64>,
}

impl InputTable {
    /// Number of rows (steps).
    pub fn rows(&self) -> usize {
        self.rows
    }
    /// Row `i` (the inputs of step i + 1).
    ///
    /// Panics if `i >= self.rows()` or the table is not [`InputTable::check`]ed.
    pub fn row(&self, i: usize) -> &[f64] {
        &self.values[i * self.width..(i + 1) * self.width]
    }
    /// Checks that `values` holds exactly `rows x width` numbers.
    pub fn check(&self) -> Result<(), CsvError> {
        if self.rows.checked_mul(self.width) != Some(self.values.len()) {
            return Err(CsvError::BadTable {
                values: self.values.len(),
                rows: self.rows,
                width: self.width,
            });
        }
        Ok(())
    }
}

/// Reads an input CSV for inputs named `names`; errors name the file, row
/// (one-based, counting data rows) and column.
pub fn read_inputs(path: &Path, names: &[String]) -> Result<InputTable, CsvError> {
    let file = File::open(path).map_err(|source| CsvError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    read_inputs_from(file, path, names)
}

/// As [`read_inputs`], from any reader; `path` is only used in messages.
pub fn read_inputs_from<R: std::io::Read>(
    reader: R,
    path: &Path,
    names: &[String],
) -> Result<InputTable, CsvError> {
    let mut rdr = csv::ReaderBuilder::new()
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(reader);
    let syntax = |e: csv::Error| CsvError::Syntax {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let header: Vec<String> = rdr
        .headers()
        .map_err(syntax)?
        .iter()
        .map(str::to_string)
        .collect();
    for (i, h) in header.iter().enumerate() {
        if header[..i].contains(h) {
            return Err(CsvError::DuplicateColumn {
                path: path.to_path_buf(),
                column: h.clone(),
            });
        }
    }
    let mut columns = Vec::with_capacity(names.len());
    for n in names {
        match header.iter().position(|h| h == n) {
            Some(c) => columns.push(c),
            None => {
                return Err(CsvError::MissingColumn {
                    path: path.to_path_buf(),
                    column: n.clone(),
                    expected: names.join(", "),
                })
            }
        }
    }
    let mut values = Vec::new();
    let mut rows = 0;
    for (r, record) in rdr.records().enumerate() {
        rows += 1;
        let record = record.map_err(syntax)?;
        let row = r + 1;
        if record.len() != header.len() {
            return Err(CsvError::Ragged {
                path: path.to_path_buf(),
                row,
                found: record.len(),
                expected: header.len(),
            });
        }
        for (&c, name) in columns.iter().zip(names) {
            let cell = &record[c];
            match cell.parse::<f64>() {
                Ok(v) if v.is_finite() => values.push(v),
                _ => {
                    return Err(CsvError::BadCell {
                        path: path.to_path_buf(),
                        row,
                        column: name.clone(),
                        value: cell.to_string(),
                    })
                }
            }
        }
    }
    Ok(InputTable {
        width: names.len(),
        rows,
        values,
    })
}

/// Writes one CSV row: `step` then the values, shortest round-trip form.
pub fn write_row<W: Write>(out: &mut W, step: u64, values: &[f64]) -> std::io::Result<()> {
    // ryu: the shortest digits that round-trip (what `{:?}` prints, e.g.
    // `1e-7`, `0.5`, `NaN`, `inf`), several times faster than `fmt`.
    let mut buf = ryu::Buffer::new();
    write!(out, "{step}")?;
    for v in values {
        out.write_all(b",")?;
        out.write_all(buf.format(*v).as_bytes())?;
    }
    out.write_all(b"\n")
}

/// Runs `net` from its initial state through `steps` steps (input rows from
/// `inputs`, or zeros without them) and writes `step,<names>` rows of the
/// chosen variable to `out` (buffer it: one small write per value). Returns
/// the final state. A table of another width than the network's inputs,
/// or with fewer rows than `steps`, is refused before anything is written.
/// (Writing a file atomically is the caller's business: `lab::files`.)
pub fn simulate_csv<W: Write>(
    net: &Network,
    inputs: Option<&InputTable>,
    steps: usize,
    var: Var,
    mut out: W,
) -> Result<State, CsvError> {
    if let Some(t) = inputs {
        t.check()?;
        if t.width != net.input_names().len() {
            return Err(CsvError::WrongWidth {
                width: t.width,
                expected: net.input_names().len(),
            });
        }
        if steps > t.rows {
            return Err(CsvError::TooFewRows {
                steps,
                rows: t.rows,
            });
        }
    }
    let zeros = vec![0.0; net.input_names().len()];
    let mut state = net.state();
    let header: Vec<&str> = std::iter::once("step")
        .chain(net.names().iter().map(String::as_str))
        .collect();
    writeln!(out, "{}", header.join(",")).map_err(CsvError::Write)?;
    for t in 0..steps {
        let x = inputs.map(|i| i.row(t)).unwrap_or(&zeros);
        net.step(&mut state, x);
        write_row(&mut out, state.steps(), state.var(var)).map_err(CsvError::Write)?;
    }
    out.flush().map_err(CsvError::Write)?;
    Ok(state)
}
