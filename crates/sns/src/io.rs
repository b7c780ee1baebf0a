//! CSV files of inputs and recordings.
//!
//! Inputs: a header of input names (other columns, such as `step`, are
//! ignored) and one row per step; row i is x_i. Recordings: a header
//! `step,<neuron names>` and one row per step, every value printed in
//! Rust's shortest round-trip form, so reading it back gives the same bits.
//!
//! [`CsvTable`] holds the rules of every CSV table read here and by
//! `train` (header, row length, numbers), so both refuse the same cells.

use std::fs::File;
use std::io::{Read, Write};
use std::path::Path;

use crate::error::{CsvError, CsvFault};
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
pub fn read_inputs_from<R: Read>(
    reader: R,
    path: &Path,
    names: &[String],
) -> Result<InputTable, CsvError> {
    let error = |fault| input_error(path, names, fault);
    let mut table = CsvTable::new(reader).map_err(error)?;
    let columns = table.columns(names).map_err(error)?;
    let mut values = Vec::new();
    let mut rows = 0;
    while let Some(row) = table.next_row() {
        rows += 1;
        let row = row.map_err(error)?;
        for &c in &columns {
            values.push(table.number(&row, c).map_err(error)?);
        }
    }
    Ok(InputTable {
        width: names.len(),
        rows,
        values,
    })
}

/// The input CSV's error for `fault` (rows counted among the data rows).
fn input_error(path: &Path, names: &[String], fault: CsvFault) -> CsvError {
    let path = path.to_path_buf();
    match fault {
        CsvFault::Syntax(message) => CsvError::Syntax { path, message },
        CsvFault::DuplicateColumn(column) => CsvError::DuplicateColumn { path, column },
        CsvFault::MissingColumn(column) => CsvError::MissingColumn {
            path,
            column,
            expected: names.join(", "),
        },
        CsvFault::Ragged {
            row,
            found,
            expected,
            ..
        } => CsvError::Ragged {
            path,
            row,
            found,
            expected,
        },
        CsvFault::BadCell {
            row, column, value, ..
        } => CsvError::BadCell {
            path,
            row,
            column,
            value,
        },
    }
}

/// A CSV table read by the rules every table of this project follows
/// (the input files here, the training data of `train`): cells trimmed of
/// surrounding spaces, a header of distinct column names, every row as
/// many cells as the header, every number a finite f64. Violations are
/// [`CsvFault`]s, which each reader turns into its own error with the file.
pub struct CsvTable<R> {
    rdr: csv::Reader<R>,
    header: Vec<String>,
    rows: usize,
}

/// One data row of a [`CsvTable`], with where it is.
#[derive(Debug, Clone)]
pub struct CsvRow {
    /// One-based, counting data rows.
    pub row: usize,
    /// One-based line of the file, as the CSV reader counts it.
    pub line: u64,
    record: csv::StringRecord,
}

impl CsvRow {
    /// Cell `c` (trimmed).
    ///
    /// Panics if `c` is not a column of the header.
    pub fn cell(&self, c: usize) -> &str {
        &self.record[c]
    }
}

impl<R: Read> CsvTable<R> {
    /// Reads the header; refuses a column named twice.
    pub fn new(reader: R) -> Result<Self, CsvFault> {
        let mut rdr = csv::ReaderBuilder::new()
            .flexible(true)
            .trim(csv::Trim::All)
            .from_reader(reader);
        let header: Vec<String> = rdr
            .headers()
            .map_err(syntax)?
            .iter()
            .map(str::to_string)
            .collect();
        for (i, h) in header.iter().enumerate() {
            if header[..i].contains(h) {
                return Err(CsvFault::DuplicateColumn(h.clone()));
            }
        }
        Ok(CsvTable {
            rdr,
            header,
            rows: 0,
        })
    }

    /// The column names, in file order.
    pub fn header(&self) -> &[String] {
        &self.header
    }

    /// The column of each of `names`; refuses the first name the header lacks.
    pub fn columns(&self, names: &[String]) -> Result<Vec<usize>, CsvFault> {
        names
            .iter()
            .map(|n| {
                self.header
                    .iter()
                    .position(|h| h == n)
                    .ok_or_else(|| CsvFault::MissingColumn(n.clone()))
            })
            .collect()
    }

    /// The next data row; refuses one with another number of cells than
    /// the header. `None` after the last row.
    pub fn next_row(&mut self) -> Option<Result<CsvRow, CsvFault>> {
        let mut record = csv::StringRecord::new();
        match self.rdr.read_record(&mut record) {
            Ok(false) => return None,
            Ok(true) => {}
            Err(e) => return Some(Err(syntax(e))),
        }
        self.rows += 1;
        let row = CsvRow {
            row: self.rows,
            line: record.position().map(|q| q.line()).unwrap_or(0),
            record,
        };
        if row.record.len() != self.header.len() {
            return Some(Err(CsvFault::Ragged {
                row: row.row,
                line: row.line,
                found: row.record.len(),
                expected: self.header.len(),
            }));
        }
        Some(Ok(row))
    }

    /// Cell `c` of `row` as a number; refuses one that is not a finite f64.
    pub fn number(&self, row: &CsvRow, c: usize) -> Result<f64, CsvFault> {
        let cell = row.cell(c);
        match cell.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(CsvFault::BadCell {
                row: row.row,
                line: row.line,
                column: self.header[c].clone(),
                value: cell.to_string(),
            }),
        }
    }
}

/// The CSV reader's own error (bad UTF-8, quoting); its message says where.
fn syntax(e: csv::Error) -> CsvFault {
    CsvFault::Syntax(e.to_string())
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
