//! The logged `rig run` folders a calibration fits to: each must hold the
//! three files of a finished run (`ticks.csv`, `summary.json`, `run.toml`)
//! and a log that can be replayed.

use std::path::{Path, PathBuf};

use crate::error::RigError;
use crate::runner::{read_run, read_ticks, RigSummary, RigTrial, TickRow, TRIAL_FILES};

/// One logged run, read and checked.
#[derive(Debug, Clone)]
pub struct LoggedRun {
    pub dir: PathBuf,
    pub trial: RigTrial,
    pub rows: Vec<TickRow>,
    /// Each pad's reading at rest (psi): the mean of the fresh zeroing
    /// ticks, as the host computed its zero.
    pub zero_psi: [f64; 3],
}

impl LoggedRun {
    /// A short name for messages and figures: the folder's last component.
    pub fn name(&self) -> String {
        self.dir.file_name().map_or_else(
            || self.dir.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        )
    }
}

fn not_a_run(dir: &Path, what: String) -> RigError {
    RigError::File {
        path: dir.to_path_buf(),
        message: format!(
            "not a finished `rig run` folder: {what} (one holds {})",
            TRIAL_FILES.join(", ")
        ),
    }
}

/// Reads the run in `dir`; a folder that is not a finished run, an aborted
/// run, or a log without zeroing ticks or with rig times that go back is an
/// error naming the folder and what is wrong.
pub fn read_logged_run(dir: &Path) -> Result<LoggedRun, RigError> {
    if !dir.is_dir() {
        return Err(not_a_run(dir, "no such folder".into()));
    }
    let missing: Vec<&str> = TRIAL_FILES
        .iter()
        .copied()
        .filter(|f| !dir.join(f).is_file())
        .collect();
    if !missing.is_empty() {
        return Err(not_a_run(dir, format!("no {}", missing.join(", no "))));
    }
    if dir.join(crate::live::RUNNING).exists() {
        return Err(not_a_run(dir, "it is still running (live/RUNNING)".into()));
    }
    let trial = read_run(&dir.join("run.toml"))?;
    let summary = read_summary(&dir.join("summary.json"))?;
    if let Some(why) = &summary.aborted {
        return Err(not_a_run(
            dir,
            format!(
                "the run was aborted ({why}); after an abort the rig ignores the logged commands"
            ),
        ));
    }
    let rows = read_ticks(&dir.join("ticks.csv"))?;
    check_rows(dir, &rows)?;
    let zeroing: Vec<&TickRow> = rows
        .iter()
        .filter(|r| r.zeroing == 1 && r.fresh == 1)
        .collect();
    let n = zeroing.len() as f64;
    let zero_psi = [0, 1, 2].map(|i| {
        zeroing
            .iter()
            .map(|r| [r.p1_psi, r.p2_psi, r.p3_psi][i])
            .sum::<f64>()
            / n
    });
    Ok(LoggedRun {
        dir: dir.to_path_buf(),
        trial,
        rows,
        zero_psi,
    })
}

fn read_summary(path: &Path) -> Result<RigSummary, RigError> {
    let err = |message: String| RigError::File {
        path: path.to_path_buf(),
        message,
    };
    let text = std::fs::read_to_string(path).map_err(|e| err(e.to_string()))?;
    serde_json::from_str(&text).map_err(|e| err(e.to_string()))
}

/// Rig times finite and never going back, fresh zeroing ticks first, some
/// network ticks after them.
fn check_rows(dir: &Path, rows: &[TickRow]) -> Result<(), RigError> {
    let path = dir.join("ticks.csv");
    let bad = |message: String| RigError::Replay {
        path: path.clone(),
        message,
    };
    if !rows.iter().any(|r| r.zeroing == 1 && r.fresh == 1) {
        return Err(bad(
            "no fresh zeroing tick: the pads' offsets cannot be estimated".into(),
        ));
    }
    if !rows.iter().any(|r| r.zeroing == 0) {
        return Err(bad("no network tick after the zeroing".into()));
    }
    let mut last = 0.0;
    for r in rows {
        if !(r.rig_time_s.is_finite() && r.rig_time_s >= last) {
            return Err(bad(format!(
                "tick {}: rig_time_s = {} goes back (previous {last})",
                r.tick, r.rig_time_s
            )));
        }
        last = r.rig_time_s;
    }
    Ok(())
}

/// Reads every folder of `dirs`; the first that is not a usable run is the error.
pub fn read_logged_runs(dirs: &[PathBuf]) -> Result<Vec<LoggedRun>, RigError> {
    if dirs.is_empty() {
        return Err(RigError::param(
            "RUN_DIR",
            "(none)",
            "give at least one rig run folder",
        ));
    }
    dirs.iter().map(|d| read_logged_run(d)).collect()
}
