//! Atomic result-file writers: raw bytes, CSV rows and pretty JSON.
//!
//! Every writer renders the whole file in memory, writes it to a hidden
//! temporary file in the destination's directory, fsyncs it and renames it
//! over the destination, so a reader (or a crash) sees either the old file
//! or the complete new one, never a half-written file. Not a general
//! serialization layer: row and value types define their own format via
//! `serde`.

use std::fs::{self, File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use serde::Serialize;

use crate::LabError;

/// Distinguishes temporary names of concurrent writes within one process.
static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> LabError + '_ {
    move |source| LabError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Writes `bytes` to `path` atomically (temp file, fsync, rename), replacing
/// any existing file. On error the temporary file is removed and the error
/// names `path`.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), LabError> {
    let file_name = path.file_name().ok_or_else(|| LabError::Io {
        path: path.to_path_buf(),
        source: std::io::Error::new(std::io::ErrorKind::InvalidInput, "path has no file name"),
    })?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let mut temp_name = std::ffi::OsString::from(".");
    temp_name.push(file_name);
    temp_name.push(format!(
        ".tmp.{}.{}",
        std::process::id(),
        TEMP_COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    let temp = dir.join(temp_name);

    let result = write_synced(&temp, bytes).and_then(|()| fs::rename(&temp, path));
    if let Err(source) = result {
        // Best effort: the temp file may not exist if creating it failed.
        let _ = fs::remove_file(&temp);
        return Err(io_error(path)(source));
    }
    // Persist the rename itself. Some filesystems refuse to fsync a
    // directory; the data is already complete and in place, so ignore that.
    if let Ok(d) = File::open(&dir) {
        let _ = d.sync_all();
    }
    Ok(())
}

fn write_synced(temp: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let mut f = OpenOptions::new().write(true).create_new(true).open(temp)?;
    f.write_all(bytes)?;
    f.sync_all()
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
