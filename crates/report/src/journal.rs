//! An append-only CSV journal: one line per finished item (a trial),
//! written with a single `write` call as soon as it ends, so a killed
//! process loses at most the line it was writing, which the next open cuts
//! off. Readers use [`complete_lines`] to ignore such a line.

use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::ReportError;

/// Length of the prefix of `bytes` made of complete (newline-ended) lines.
pub fn complete_lines(bytes: &[u8]) -> usize {
    bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1)
}

/// One CSV record as bytes, newline included.
fn record(path: &Path, cells: &[String]) -> Result<Vec<u8>, ReportError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(cells).map_err(|source| ReportError::Csv {
        path: path.to_path_buf(),
        source,
    })?;
    w.into_inner().map_err(|e| ReportError::Io {
        path: path.to_path_buf(),
        source: e.into_error(),
    })
}

/// The journal file, open for appending.
pub struct Journal {
    path: PathBuf,
    file: File,
}

impl Journal {
    /// Opens `path` for appending, first cutting off a partial last line; a
    /// new or empty journal gets the header.
    pub fn open(path: &Path, header: &[String]) -> Result<Journal, ReportError> {
        let io = |source| ReportError::Io {
            path: path.to_path_buf(),
            source,
        };
        let mut file = OpenOptions::new()
            .read(true)
            .append(true)
            .create(true)
            .open(path)
            .map_err(io)?;
        let bytes = std::fs::read(path).map_err(io)?;
        let keep = complete_lines(&bytes);
        if keep < bytes.len() {
            file.set_len(keep as u64).map_err(io)?;
        }
        if keep == 0 {
            file.write_all(&record(path, header)?).map_err(io)?;
        }
        Ok(Journal {
            path: path.to_path_buf(),
            file,
        })
    }

    /// Appends one row and hands it to the OS (survives a killed process).
    pub fn append(&mut self, cells: &[String]) -> Result<(), ReportError> {
        let bytes = record(&self.path, cells)?;
        let io = |source| ReportError::Io {
            path: self.path.clone(),
            source,
        };
        self.file.write_all(&bytes).map_err(io)?;
        self.file.flush().map_err(io)
    }
}
