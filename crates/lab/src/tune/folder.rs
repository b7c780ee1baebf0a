//! A tune's folder: the manifest a resume must match, the journal of
//! finished evaluations, the lock, and the checks of what a resume asks
//! again (`docs/tuning.md`, "Resuming").

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use super::outputs::{self, REPORT};
use super::spec::TuneSpec;
use super::tuner::EvalRow;
use crate::LabError;

/// The journal of finished evaluations while a run is in progress.
pub const JOURNAL: &str = "evals.journal.csv";

/// The spec a resume must match.
pub const MANIFEST: &str = "tune.json";

/// `tune.json`: program, version and spec.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub(super) struct Manifest {
    program: String,
    version: String,
    spec: TuneSpec,
}

/// Opens `out` for a run of `spec`: refused when it holds a finished run,
/// another spec or another process's lock; then `tune.json` is written and
/// the journaled evaluations read, and the journal opened for appending.
#[allow(clippy::type_complexity)]
pub(super) fn open_folder(
    spec: &TuneSpec,
    out: &Path,
) -> Result<
    (
        crate::experiment::FolderLock,
        BTreeMap<(u32, u32), EvalRow>,
        report::journal::Journal,
    ),
    LabError,
> {
    if out.join(REPORT).exists() {
        return Err(LabError::Usage(format!(
            "{} holds a finished tuning run ({REPORT}); use another --out",
            out.display()
        )));
    }
    std::fs::create_dir_all(out).map_err(|source| LabError::Io {
        path: out.to_path_buf(),
        source,
    })?;
    let lock = crate::experiment::FolderLock::acquire(out)?;
    let manifest = Manifest {
        program: "snsgrasp".into(),
        version: env!("CARGO_PKG_VERSION").into(),
        spec: spec.clone(),
    };
    check_manifest(out, &manifest)?;
    report::files::write_json_atomic(&out.join(MANIFEST), &manifest)?;
    let journaled = read_journal(spec, &out.join(JOURNAL))?;
    let journal = report::journal::Journal::open(&out.join(JOURNAL), &outputs::header(spec))?;
    Ok((lock, journaled, journal))
}

/// Refuses a journaled evaluation whose candidate is not the one asked now.
pub(super) fn check_candidate(
    journaled: &[f64],
    asked: &[f64],
    g: u32,
    i: usize,
) -> Result<(), LabError> {
    let same = journaled.len() == asked.len()
        && journaled
            .iter()
            .zip(asked)
            .all(|(a, b)| a.to_bits() == b.to_bits());
    if same {
        return Ok(());
    }
    Err(LabError::Journal {
        path: JOURNAL.into(),
        line: 0,
        message: format!(
            "generation {g} candidate {i} was {journaled:?} there, {asked:?} now (another optimiser build?); use another --out"
        ),
    })
}

/// Compiles the network of the start and of both ends of every range, so
/// a parameter value that makes the network impossible fails before files.
pub(super) fn check_networks(spec: &TuneSpec) -> Result<(), LabError> {
    let dt = spec.scene.dt_s;
    for c in [
        spec.x0(),
        spec.fit.iter().map(|f| f.lower).collect(),
        spec.fit.iter().map(|f| f.upper).collect(),
    ] {
        let p = spec.params_of(&c)?;
        sns::compile(&pnp::build(spec.controller, &p), dt)
            .map_err(|e| LabError::Pnp(pnp::PnpError::Network(e)))?;
    }
    Ok(())
}

/// Refuses a folder whose `tune.json` holds another spec, naming each
/// difference. The comparison is of what was written: the file's text
/// against the text `now` would be written as, so a value that the JSON
/// parser reads back one ulp off (a fitted scene value) is still the
/// same spec, and one that differs by one ulp is still another
/// ([`report::diff::text_differences`]).
pub(super) fn check_manifest(out: &Path, now: &Manifest) -> Result<(), LabError> {
    let path = out.join(MANIFEST);
    let Ok(text) = std::fs::read_to_string(&path) else {
        return Ok(());
    };
    let now = serde_json::to_string_pretty(now).map_err(|e| LabError::Usage(e.to_string()))?;
    let differences = report::diff::text_differences(&text, &now, "tune.json", &|_| false)
        .map_err(|source| LabError::JsonRead {
            path: path.clone(),
            source,
        })?;
    if differences.is_empty() {
        return Ok(());
    }
    Err(LabError::TuneMismatch {
        dir: out.to_path_buf(),
        differences,
    })
}

/// The journaled evaluations by (generation, index).
pub(super) fn read_journal(
    spec: &TuneSpec,
    path: &Path,
) -> Result<BTreeMap<(u32, u32), EvalRow>, LabError> {
    let Ok(bytes) = std::fs::read(path) else {
        return Ok(BTreeMap::new());
    };
    let keep = report::journal::complete_lines(&bytes);
    let mut rd = csv::Reader::from_reader(&bytes[..keep]);
    let mut rows = BTreeMap::new();
    for (n, rec) in rd.records().enumerate() {
        let bad = |message: String| LabError::Journal {
            path: path.to_path_buf(),
            line: n + 2,
            message,
        };
        let rec = rec.map_err(|e| bad(e.to_string()))?;
        let row = outputs::parse_row(spec, &rec).map_err(bad)?;
        rows.insert((row.generation, row.index), row);
    }
    Ok(rows)
}
