//! CSV files of inputs and recordings, and atomic file writing.
//!
//! Inputs: a header of input names (other columns, such as `step`, are
//! ignored) and one row per step; row i is x_i. Recordings: a header
//! `step,<neuron names>` and one row per step, every value printed in
//! Rust's shortest round-trip form, so reading it back gives the same bits.
//! Files are written under a temporary name and renamed when complete.

use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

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
    pub fn row(&self, i: usize) -> &[f64] {
        &self.values[i * self.width..(i + 1) * self.width]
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

/// A file written under a temporary name in the same folder and renamed to
/// its final name by [`AtomicFile::commit`]; dropped uncommitted, the
/// temporary file is removed, so no half-written result is ever left.
pub struct AtomicFile {
    tmp: PathBuf,
    path: PathBuf,
    out: Option<BufWriter<File>>,
    committed: bool,
}

impl AtomicFile {
    /// Creates the temporary file for `path` (a hidden name in the same
    /// folder, unique within and across processes).
    pub fn create(path: &Path) -> std::io::Result<AtomicFile> {
        static COUNTER: AtomicU64 = AtomicU64::new(0);
        let name = path.file_name().ok_or_else(|| {
            std::io::Error::new(std::io::ErrorKind::InvalidInput, "path has no file name")
        })?;
        let tmp = path.with_file_name(format!(
            ".{}.{}.{}.tmp",
            name.to_string_lossy(),
            std::process::id(),
            COUNTER.fetch_add(1, Ordering::Relaxed)
        ));
        let out = BufWriter::new(OpenOptions::new().write(true).create_new(true).open(&tmp)?);
        Ok(AtomicFile {
            tmp,
            path: path.to_path_buf(),
            out: Some(out),
            committed: false,
        })
    }
    /// The final path.
    pub fn path(&self) -> &Path {
        &self.path
    }
    /// Flushes, syncs and renames to the final name.
    pub fn commit(mut self) -> std::io::Result<()> {
        if let Some(out) = self.out.take() {
            let file = out.into_inner().map_err(|e| e.into_error())?;
            file.sync_all()?;
        }
        std::fs::rename(&self.tmp, &self.path)?;
        self.committed = true;
        // Persist the rename; some filesystems refuse to sync a folder, and
        // the data is complete and in place by now, so that is not an error.
        let dir = match self.path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        if let Ok(d) = File::open(dir) {
            let _ = d.sync_all();
        }
        Ok(())
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match self.out.as_mut() {
            Some(o) => o.write(buf),
            None => Err(std::io::Error::other("file already committed")),
        }
    }
    fn flush(&mut self) -> std::io::Result<()> {
        match self.out.as_mut() {
            Some(o) => o.flush(),
            None => Ok(()),
        }
    }
}

impl Drop for AtomicFile {
    /// An uncommitted (or failed) file is removed, never left half written.
    fn drop(&mut self) {
        drop(self.out.take());
        if !self.committed {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// Writes `bytes` to `path` atomically.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut f = AtomicFile::create(path)?;
    f.write_all(bytes)?;
    f.commit()
}

/// Writes one CSV row: `step` then the values, shortest round-trip form.
pub fn write_row<W: Write>(out: &mut W, step: u64, values: &[f64]) -> std::io::Result<()> {
    write!(out, "{step}")?;
    for v in values {
        write!(out, ",{v:?}")?;
    }
    writeln!(out)
}

/// Runs `net` from its initial state through `steps` steps (input rows from
/// `inputs`, or zeros without them) and writes `step,<names>` rows of the
/// chosen variable to `path`, atomically. Returns the final state.
pub fn simulate_to_csv(
    net: &Network,
    inputs: Option<&InputTable>,
    steps: usize,
    var: Var,
    path: &Path,
) -> Result<State, CsvError> {
    let io = |source| CsvError::Io {
        path: path.to_path_buf(),
        source,
    };
    let zeros = vec![0.0; net.input_names().len()];
    let mut state = net.state();
    let mut out = AtomicFile::create(path).map_err(io)?;
    let header: Vec<&str> = std::iter::once("step")
        .chain(net.names().iter().map(String::as_str))
        .collect();
    writeln!(out, "{}", header.join(",")).map_err(io)?;
    for t in 0..steps {
        let x = inputs.map(|i| i.row(t)).unwrap_or(&zeros);
        net.step(&mut state, x);
        write_row(&mut out, state.steps(), state.var(var)).map_err(io)?;
    }
    out.commit().map_err(io)?;
    Ok(state)
}
