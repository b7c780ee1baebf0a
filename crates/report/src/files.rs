//! Atomic result-file writers: raw bytes, CSV rows and pretty JSON, the
//! [`AtomicFile`] under them.
//!
//! Every writer renders the whole file in memory, writes it to a hidden
//! temporary file in the destination's directory, fsyncs it and renames it
//! over the destination, so a reader (or a crash) sees either the old file
//! or the complete new one, never a half-written file. Not a general
//! serialization layer: row and value types define their own format via
//! `serde`.

use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use serde::Serialize;

use crate::ReportError;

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

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> ReportError + '_ {
    move |source| ReportError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Writes `bytes` to `path` atomically (temp file, fsync, rename; see
/// [`AtomicFile`]), replacing any existing file. On error the
/// temporary file is removed and the error names `path`.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ReportError> {
    let write = || {
        let mut f = AtomicFile::create(path)?;
        f.write_all(bytes)?;
        f.commit()
    };
    write().map_err(io_error(path))
}

/// Writes `rows` as CSV (a header from the first row's field names, then one
/// line per row) to `path` atomically. An empty slice writes an empty file.
pub fn write_csv_atomic<S: Serialize>(path: &Path, rows: &[S]) -> Result<(), ReportError> {
    let csv_error = |source| ReportError::Csv {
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
pub fn write_json_atomic<T: Serialize>(path: &Path, value: &T) -> Result<(), ReportError> {
    let mut bytes = serde_json::to_vec_pretty(value).map_err(|source| ReportError::Json {
        path: path.to_path_buf(),
        source,
    })?;
    bytes.push(b'\n');
    write_atomic(path, &bytes)
}
