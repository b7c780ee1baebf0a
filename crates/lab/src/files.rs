//! Atomic result-file writers: raw bytes, CSV rows and pretty JSON.
//!
//! Every writer renders the whole file in memory, writes it to a hidden
//! temporary file in the destination's directory, fsyncs it and renames it
//! over the destination, so a reader (or a crash) sees either the old file
//! or the complete new one, never a half-written file. Not a general
//! serialization layer: row and value types define their own format via
//! `serde`.

use std::path::Path;

use serde::Serialize;

use crate::LabError;

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> LabError + '_ {
    move |source| LabError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Writes `bytes` to `path` atomically (temp file, fsync, rename; see
/// [`sns::io::AtomicFile`]), replacing any existing file. On error the
/// temporary file is removed and the error names `path`.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), LabError> {
    sns::io::write_atomic(path, bytes).map_err(io_error(path))
}

/// Writes `rows` as CSV (a header from the first row's field names, then one
/// line per row) to `path` atomically. An empty slice writes an empty file.
pub fn write_csv_atomic<S: Serialize>(path: &Path, rows: &[S]) -> Result<(), LabError> {
    let csv_error = |source| LabError::Csv {
        path: path.to_path_buf(),
        source,
    };
    let mut w = csv::Writer::from_writer(Vec::new());
    for row in rows {
        w.serialize(row).map_err(csv_error)?;
    }
    let bytes = w.into_inner().map_err(|e| io_error(path)(e.into_error()))?;
    write_atomic(path, &bytes)
}

/// Writes `value` as pretty-printed JSON, with a trailing newline, to `path`
/// atomically.
pub fn write_json_atomic<T: Serialize>(path: &Path, value: &T) -> Result<(), LabError> {
    let mut bytes = serde_json::to_vec_pretty(value).map_err(|source| LabError::Json {
        path: path.to_path_buf(),
        source,
    })?;
    bytes.push(b'\n');
    write_atomic(path, &bytes)
}
