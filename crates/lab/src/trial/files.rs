//! A trial's folder: `manifest.json`, the CSV tables, the summary and the figures.

use std::io::Write;
use std::path::Path;

use grasper::SceneParams;
use pnp::{ControllerParams, Variant, INPUTS};
use report::files::{write_csv_atomic, write_json_atomic};
use serde::Serialize;

use super::figures::{attempts_figure, trial_figure};
use super::record::{Recording, TrialSummary};
use super::run::run;
use super::spec::TrialSpec;
use crate::LabError;

/// `manifest.json` of a trial folder: everything that produced it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrialManifest {
    pub program: String,
    /// `CARGO_PKG_VERSION` of the program that ran the trial.
    pub version: String,
    pub controller: Variant,
    /// Every controller parameter in effect (those that do not act on this
    /// controller are listed in `not_acting`).
    pub params: ControllerParams,
    /// Controller parameters that do not change this controller's network.
    pub not_acting: Vec<String>,
    /// The whole scene as run (box mass and sensor noise included).
    pub scene: SceneParams,
    pub mass_kg: f64,
    pub seed: u64,
    pub noise_m: f64,
    pub max_time_s: f64,
    /// What differs from the defaults, as `NAME=VALUE` (also in the figure titles).
    pub differs_from_defaults: Vec<String>,
    /// The files this trial wrote, in this folder.
    pub files: Vec<String>,
}

/// The files [`write_trial`] writes, in order.
pub const TRIAL_FILES: [&str; 13] = [
    "trace.csv",
    "inputs.csv",
    "neurons.csv",
    "attempts.csv",
    "summary.json",
    "manifest.json",
    "trial.png",
    "trial.svg",
    "attempts.png",
    "attempts.svg",
    "snapshots.png",
    "snapshots.svg",
    "snapshots.csv",
];

impl TrialManifest {
    /// The manifest of `spec` as run by this program.
    pub fn of(spec: &TrialSpec) -> TrialManifest {
        TrialManifest {
            program: "snsgrasp".into(),
            version: env!("CARGO_PKG_VERSION").into(),
            controller: spec.variant,
            params: spec.params.clone(),
            not_acting: pnp::PARAM_NAMES
                .iter()
                .filter(|(n, _)| !crate::params::acts(n, spec.variant))
                .map(|(n, _)| n.to_string())
                .collect(),
            scene: spec.scene(),
            mass_kg: spec.mass_kg,
            seed: spec.seed,
            noise_m: spec.noise_m,
            max_time_s: spec.max_time_s,
            differs_from_defaults: spec.differences(),
            files: TRIAL_FILES.iter().map(|f| f.to_string()).collect(),
        }
    }
}

/// Runs a trial and writes [`TRIAL_FILES`] into `dir`; returns the summary
/// and the paths written.
pub fn write_trial(
    spec: &TrialSpec,
    dir: &Path,
) -> Result<(TrialSummary, Vec<std::path::PathBuf>), LabError> {
    let (summary, _, files) = write_trial_recorded(spec, dir)?;
    Ok((summary, files))
}

/// [`write_trial`], also returning the recording it wrote (one run for the
/// files and the caller, e.g. the Python module).
pub fn write_trial_recorded(
    spec: &TrialSpec,
    dir: &Path,
) -> Result<(TrialSummary, Recording, Vec<std::path::PathBuf>), LabError> {
    spec.validate()?; // before the folder is made
    std::fs::create_dir_all(dir).map_err(|source| LabError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let (summary, rec) = run(spec, true)?;
    let rec = rec.unwrap_or_default();
    write_csv_atomic(&dir.join("trace.csv"), &rec.trace)?;
    let built;
    let net = match &spec.network {
        Some(n) => &**n,
        None => {
            built = pnp::build(spec.variant, &spec.params);
            &built
        }
    };
    let names = net.neuron_names().join(",");
    write_table(
        &dir.join("inputs.csv"),
        &INPUTS.join(","),
        rec.inputs.iter().map(|r| &r[..]),
    )?;
    write_table(
        &dir.join("neurons.csv"),
        &names,
        rec.neurons.iter().map(|r| &r[..]),
    )?;
    write_csv_atomic(&dir.join("attempts.csv"), &summary.per_attempt)?;
    write_json_atomic(&dir.join("summary.json"), &summary)?;
    write_json_atomic(&dir.join("manifest.json"), &TrialManifest::of(spec))?;
    trial_figure(spec, &summary, &rec.trace).render(&dir.join("trial"))?;
    attempts_figure(spec, &summary).render(&dir.join("attempts"))?;
    let shots = super::snapshots::transitions(&rec);
    super::snapshots::write_snapshots(spec, &rec, &shots, &dir.join("snapshots"))?;
    let files = TRIAL_FILES.iter().map(|f| dir.join(f)).collect();
    Ok((summary, rec, files))
}

/// Writes `step,<header>` and one row per step in the `simulate` format.
fn write_table<'a>(
    path: &Path,
    header: &str,
    rows: impl Iterator<Item = &'a [f64]>,
) -> Result<(), LabError> {
    let io = |source| LabError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut out = report::files::AtomicFile::create(path).map_err(io)?;
    writeln!(out, "step,{header}").map_err(io)?;
    for (t, row) in rows.enumerate() {
        sns::io::write_row(&mut out, t as u64 + 1, row).map_err(io)?;
    }
    out.commit().map_err(io)
}
