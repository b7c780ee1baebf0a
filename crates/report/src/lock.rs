//! A result folder's lock: `experiment.lock` holds the process id of the
//! run (or merge) that writes the folder. A second one is refused, naming
//! the holder; the lock of a process that no longer exists (killed, machine
//! rebooted) is taken over. Released when dropped.
//!
//! Liveness is read from `/proc/<pid>` (Linux). Where `/proc` is absent a
//! lock is always taken as held: remove it by hand after a crash.

use std::fs::OpenOptions;
use std::io::{ErrorKind, Write};
use std::path::{Path, PathBuf};

use crate::error::ReportError;

/// The lock file of a result folder: the process id of the holder.
pub const LOCK: &str = "experiment.lock";

/// A held folder lock; the file is removed on drop.
#[derive(Debug)]
pub struct FolderLock {
    path: PathBuf,
}

/// Whether process `pid` exists (`true` when this cannot be known).
fn alive(pid: u32) -> bool {
    let proc = Path::new("/proc");
    !proc.is_dir() || proc.join(pid.to_string()).exists()
}

impl FolderLock {
    /// Takes the lock of folder `dir` (which must exist) for this process;
    /// [`ReportError::Locked`] when another live process holds it.
    pub fn acquire(dir: &Path) -> Result<FolderLock, ReportError> {
        let path = dir.join(LOCK);
        let io = |source| ReportError::Io {
            path: path.clone(),
            source,
        };
        let me = std::process::id();
        // Two attempts: the second after removing a stale lock.
        for _ in 0..2 {
            match OpenOptions::new().write(true).create_new(true).open(&path) {
                Ok(mut f) => {
                    f.write_all(format!("{me}\n").as_bytes()).map_err(io)?;
                    f.sync_all().map_err(io)?;
                    return Ok(FolderLock { path });
                }
                Err(e) if e.kind() == ErrorKind::AlreadyExists => {
                    let text = std::fs::read_to_string(&path).map_err(io)?;
                    let holder = text.trim().parse::<u32>().ok();
                    match holder {
                        Some(pid) if pid != me && alive(pid) => {
                            return Err(ReportError::Locked {
                                dir: dir.to_path_buf(),
                                pid,
                            })
                        }
                        // Stale (dead holder, unreadable content) or our own: take it over.
                        _ => match std::fs::remove_file(&path) {
                            Ok(()) => {}
                            Err(e) if e.kind() == ErrorKind::NotFound => {}
                            Err(e) => return Err(io(e)),
                        },
                    }
                }
                Err(e) => return Err(io(e)),
            }
        }
        Err(ReportError::Io {
            path: path.clone(),
            source: std::io::Error::new(
                ErrorKind::WouldBlock,
                "the lock changed hands while taken",
            ),
        })
    }
}

impl Drop for FolderLock {
    fn drop(&mut self) {
        // Best effort: a lock left behind is stale and will be taken over.
        let _ = std::fs::remove_file(&self.path);
    }
}
