//! A network run recorded to a CSV file (`snsgrasp simulate`).

use std::path::Path;

use report::AtomicFile;

use crate::LabError;

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> LabError + '_ {
    move |source| LabError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Runs `net` from its initial state through `steps` steps and writes the
/// recording ([`sns::io::simulate_csv`]) to `path` atomically. Returns the
/// final state; on any error nothing is left at `path`.
pub fn simulate_to_csv(
    net: &sns::Network,
    inputs: Option<&sns::io::InputTable>,
    steps: usize,
    var: sns::Var,
    path: &Path,
) -> Result<sns::State, LabError> {
    let mut out = AtomicFile::create(path).map_err(io_error(path))?;
    let state = sns::io::simulate_csv(net, inputs, steps, var, &mut out).map_err(|e| match e {
        sns::CsvError::Write(source) => LabError::Io {
            path: path.to_path_buf(),
            source,
        },
        other => LabError::Simulate(other),
    })?;
    out.commit().map_err(io_error(path))?;
    Ok(state)
}
