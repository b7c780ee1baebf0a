//! Resuming into a result folder, as `experiment` and `learn` do: the
//! check that the folder's manifest is the run's own, and the end of the
//! journal once the results it stood for are written.

use std::path::Path;

use serde::Serialize;
use serde_json::Value;

use crate::LabError;

/// Reads and parses a JSON file (a manifest); errors name the path.
pub(crate) fn read_json(path: &Path) -> Result<Value, LabError> {
    let text = std::fs::read_to_string(path).map_err(|source| LabError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    serde_json::from_str(&text).map_err(|source| LabError::JsonRead {
        path: path.to_path_buf(),
        source,
    })
}

/// What a folder's manifest is compared by: the manifest's file name, the
/// result files that may not exist without it, what of both manifests to
/// set aside or fill in before comparing (`prepare(there, now)`), and the
/// arrays compared as one value ([`report::diff::differences`]).
pub(crate) struct ManifestCheck<'a> {
    pub manifest: &'a str,
    pub results: &'a [&'a str],
    pub prepare: &'a dyn Fn(&mut Value, &mut Value),
    pub whole: &'a dyn Fn(&str) -> bool,
}

impl ManifestCheck<'_> {
    /// Refuses folder `out` when its manifest differs from `requested`,
    /// naming each difference, or when it has none but holds a result file.
    /// A folder with neither is new: nothing to compare.
    pub(crate) fn check<T: Serialize>(&self, out: &Path, requested: &T) -> Result<(), LabError> {
        let path = out.join(self.manifest);
        let mismatch = |differences| LabError::ManifestMismatch {
            dir: out.to_path_buf(),
            differences,
        };
        if !path.exists() {
            return match self.results.iter().find(|f| out.join(f).exists()) {
                Some(f) => Err(mismatch(vec![(
                    self.manifest.into(),
                    "missing".into(),
                    format!("present, since {f} exists"),
                )])),
                None => Ok(()),
            };
        }
        let mut there = read_json(&path)?;
        let mut now = serde_json::to_value(requested).map_err(|source| {
            LabError::Report(report::ReportError::Json {
                path: path.clone(),
                source,
            })
        })?;
        (self.prepare)(&mut there, &mut now);
        let differences = report::diff::differences(&there, &now, "manifest", self.whole);
        if differences.is_empty() {
            Ok(())
        } else {
            Err(mismatch(differences))
        }
    }
}

/// Removes the journal at `path`, if there is one: the results it stood
/// for are written.
pub(crate) fn remove_journal(path: &Path) -> Result<(), LabError> {
    if path.exists() {
        std::fs::remove_file(path).map_err(|source| LabError::Io {
            path: path.to_path_buf(),
            source,
        })?;
    }
    Ok(())
}
