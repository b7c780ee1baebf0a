//! The experiment folder's lock (`experiment.lock`, [`report::lock`]): one
//! process per folder, a dead holder's lock taken over. Its refusal is
//! [`LabError::Locked`].

use std::path::Path;

use crate::LabError;

pub use report::lock::LOCK;

/// A held folder lock; the file is removed on drop.
#[derive(Debug)]
pub struct FolderLock {
    _held: report::lock::FolderLock,
}

impl FolderLock {
    /// Takes the lock of folder `dir` (which must exist) for this process.
    pub fn acquire(dir: &Path) -> Result<FolderLock, LabError> {
        report::lock::FolderLock::acquire(dir)
            .map(|held| FolderLock { _held: held })
            .map_err(|e| match e {
                report::ReportError::Locked { dir, pid } => LabError::Locked { dir, pid },
                e => LabError::Report(e),
            })
    }
}
