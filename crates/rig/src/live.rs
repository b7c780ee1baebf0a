//! The host's log while a trial runs: `ticks.csv` written row by row and
//! handed to the OS every few ticks and on every event (no fsync: it
//! survives the host being killed, not the machine losing power), beside
//! the marker `RUNNING` (written atomically when the trial starts) that
//! says the folder is unfinished. A finished trial's
//! [`crate::runner::write_trial`] replaces `ticks.csv` atomically and removes
//! the marker last; a folder that still has one was left by a host that
//! died (or an interrupted write) and holds every tick up to its last flush.

use std::fs::File;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::error::RigError;

/// The marker of an unfinished trial folder.
pub const RUNNING: &str = "RUNNING";

/// `ticks.csv` as it goes.
pub struct LiveLog {
    path: PathBuf,
    writer: csv::Writer<File>,
    /// Rig events seen so far (a new one flushes).
    pub events_seen: usize,
}

fn file_error(path: &Path, e: impl ToString) -> RigError {
    RigError::File {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

impl LiveLog {
    /// Creates `dir`, writes its `RUNNING` marker (the process, the wall
    /// clock of the start and the `key = value` lines of `about`) and
    /// starts `ticks.csv` afresh.
    pub fn start(dir: &Path, about: &str) -> Result<LiveLog, RigError> {
        std::fs::create_dir_all(dir).map_err(|e| file_error(dir, e))?;
        let unix_s = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0.0, |d| d.as_secs_f64());
        let marker = format!(
            "# This trial has not finished: ticks.csv holds its ticks up to the\n\
             # host's last flush. A finished trial removes this file.\n\
             pid = {}\nstarted_unix_s = {unix_s:.6}\n{about}",
            std::process::id(),
        );
        report::files::write_atomic(&dir.join(RUNNING), marker.as_bytes())?;
        let path = dir.join("ticks.csv");
        let file = File::create(&path).map_err(|e| file_error(&path, e))?;
        Ok(LiveLog {
            writer: csv::Writer::from_writer(file),
            path,
            events_seen: 0,
        })
    }

    /// Appends a row; with `flush`, hands everything so far to the OS.
    pub fn push<T: Serialize>(&mut self, row: &T, flush: bool) -> Result<(), RigError> {
        self.writer
            .serialize(row)
            .map_err(|e| file_error(&self.path, e))?;
        if flush {
            self.flush()?;
        }
        Ok(())
    }

    /// Hands every row so far to the OS.
    pub fn flush(&mut self) -> Result<(), RigError> {
        self.writer.flush().map_err(|e| file_error(&self.path, e))
    }
}
